//! A run's output directory (`--out DIR`): its lock, the staging of a new run's files beside the
//! earlier run's results, and the files' publication.
//!
//! * `DIR/.granalign.lock` is held (an exclusive `flock`) for the whole of a run or resume; a
//!   second run or resume into DIR is refused naming the process that holds it. The file stays
//!   (an empty lock file is harmless; removing a held lock file would let a third run lock a
//!   new one).
//! * A new run writes its files into `DIR/.granalign-new/` ([`STAGING_DIR`]); the earlier run's
//!   results in DIR stay as they were until the new run publishes: at its first checkpoint, or
//!   when it ends (completed or stopped). Publishing removes the earlier run's outputs (the
//!   names in [`crate::run::OUTPUT_FILES`], its VTK frames and checkpoints) and renames the new
//!   files into DIR. Open files keep being written through the rename (same inode).
//! * Only files granalign writes are ever removed: any other file in DIR (a scene file kept
//!   there, notes) is never touched.
use crate::error::RunError;
use crate::scene::SceneError;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// The lock file in DIR.
pub const LOCK_FILE: &str = ".granalign.lock";
/// Where a new run's files are written until they replace the earlier run's.
pub const STAGING_DIR: &str = ".granalign-new";
/// The checkpoints and the scene they belong to.
pub const CHECKPOINT_DIR: &str = "checkpoint";
/// The most bytes read of a lock file (it names its holder in one line).
const MAX_LOCK_TEXT: u64 = 4096;

/// An output file of a run: a buffered writer that knows its name (for the checkpoint's table
/// of output lengths).
pub struct Output {
    pub name: &'static str,
    w: BufWriter<File>,
}

impl Output {
    /// Flush and give the file's length (bytes): every complete line written so far.
    pub fn flushed_len(&mut self) -> std::io::Result<u64> {
        self.w.flush()?;
        Ok(self.w.get_ref().metadata()?.len())
    }
}

impl Write for Output {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.w.write(buf)
    }
    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        self.w.write_all(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}

/// A locked output directory.
pub struct OutDir {
    dir: PathBuf,
    /// Held open: the lock lasts as long as the file (and ends with the process).
    _lock: File,
    /// Whether this run's files are in DIR (after [`OutDir::publish`], and always on resume).
    published: bool,
}

fn refused(msg: String) -> RunError {
    RunError::Input(SceneError(msg))
}

impl OutDir {
    /// Create DIR if needed and take its lock. A DIR locked by another run is refused (exit 2),
    /// naming the lock file and what its holder wrote in it (process id and command line).
    pub fn lock(dir: &Path) -> Result<Self, RunError> {
        crate::run::ensure_out_dir(dir)?;
        let path = dir.join(LOCK_FILE);
        let mut f = OpenOptions::new().read(true).write(true).create(true).truncate(false).open(&path).map_err(|e| RunError::Failed(format!("--out {}: cannot open the lock {}: {e}", dir.display(), path.display())))?;
        match f.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = (&f).take(MAX_LOCK_TEXT).read_to_string(&mut holder);
                let holder = holder.trim();
                let holder = if holder.is_empty() { "a process that has not written its name yet".to_string() } else { holder.to_string() };
                return Err(refused(format!(
                    "--out {}: another granalign run is using it ({holder}; it holds the lock {}): wait for it to end, or give another --out",
                    dir.display(),
                    path.display()
                )));
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(RunError::Failed(format!("--out {}: cannot lock {}: {e}", dir.display(), path.display()))),
        }
        let args: Vec<String> = std::env::args().collect();
        let me = format!("process {}: {}\n", std::process::id(), args.join(" "));
        f.set_len(0).and_then(|_| f.seek(SeekFrom::Start(0))).and_then(|_| f.write_all(me.as_bytes())).map_err(crate::error::writing(&path))?;
        Ok(Self { dir: dir.to_path_buf(), _lock: f, published: false })
    }

    /// Lock an existing DIR holding a published run (for resume: its files are in DIR).
    pub fn lock_existing(dir: &Path) -> Result<Self, RunError> {
        if !dir.is_dir() {
            return Err(refused(format!("resume {}: no such directory", dir.display())));
        }
        let mut d = Self::lock(dir)?;
        d.published = true;
        Ok(d)
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Whether this run's files are in DIR.
    pub fn is_published(&self) -> bool {
        self.published
    }

    /// Where this run's file `name` is now: in the staging directory before publication, in DIR after.
    pub fn path(&self, name: &str) -> PathBuf {
        if self.published {
            self.dir.join(name)
        } else {
            self.dir.join(STAGING_DIR).join(name)
        }
    }

    /// The checkpoint directory (always in DIR: the first checkpoint publishes).
    pub fn checkpoint_dir(&self) -> PathBuf {
        self.dir.join(CHECKPOINT_DIR)
    }

    /// The run starts writing: a fresh staging directory (granalign's files left there by a
    /// killed run removed).
    pub fn begin(&mut self) -> Result<(), RunError> {
        if self.published {
            return Ok(());
        }
        let staging = self.dir.join(STAGING_DIR);
        if staging.is_dir() {
            remove_outputs(&staging).map_err(|e| RunError::Failed(e.0))?;
        }
        std::fs::create_dir_all(&staging).map_err(|e| RunError::Failed(format!("cannot create {}: {e}", staging.display())))
    }

    /// Create this run's output `name` (empty).
    pub fn create(&self, name: &'static str) -> Result<Output, RunError> {
        let path = self.path(name);
        let f = File::create(&path).map_err(crate::error::writing(&self.dir.join(name)))?;
        Ok(Output { name, w: BufWriter::new(f) })
    }

    /// Open the published output `name` to go on writing it after its first `len` bytes (the
    /// rest, written after the checkpoint being resumed, is cut off).
    pub fn reopen(&self, name: &'static str, len: u64) -> Result<Output, RunError> {
        let path = self.dir.join(name);
        let mut f = OpenOptions::new().write(true).open(&path).map_err(|e| refused(format!("cannot resume: {}: {e} (the checkpoint needs its first {len} bytes)", path.display())))?;
        let now = f.metadata().map_err(|e| RunError::Failed(format!("{}: {e}", path.display())))?.len();
        if now < len {
            return Err(refused(format!("cannot resume: {} holds {now} bytes, fewer than the {len} it held at the checkpoint (it was cut or replaced)", path.display())));
        }
        f.set_len(len).and_then(|_| f.seek(SeekFrom::End(0))).map_err(crate::error::writing(&path))?;
        Ok(Output { name, w: BufWriter::new(f) })
    }

    /// Replace the earlier run's results by this run's files: remove the earlier outputs, VTK
    /// frames and checkpoints from DIR, move the staged files in. Done once.
    pub fn publish(&mut self) -> Result<(), RunError> {
        if self.published {
            return Ok(());
        }
        let staging = self.dir.join(STAGING_DIR);
        remove_outputs(&self.dir).map_err(|e| RunError::Failed(e.0))?;
        remove_checkpoints(&self.checkpoint_dir()).map_err(RunError::Failed)?;
        let moved = |from: &Path, to: &Path| std::fs::rename(from, to).map_err(|e| RunError::Failed(format!("cannot move {} to {}: {e}", from.display(), to.display())));
        for f in crate::run::OUTPUT_FILES {
            let from = staging.join(f);
            if from.exists() {
                moved(&from, &self.dir.join(f))?;
            }
        }
        if let Ok(frames) = std::fs::read_dir(staging.join("vtk")) {
            let vtk = self.dir.join("vtk");
            std::fs::create_dir_all(&vtk).map_err(|e| RunError::Failed(format!("cannot create {}: {e}", vtk.display())))?;
            for e in frames.flatten() {
                if is_frame(&e.file_name().to_string_lossy()) {
                    moved(&e.path(), &vtk.join(e.file_name()))?;
                }
            }
            std::fs::remove_dir(staging.join("vtk")).ok();
        }
        // Empty now unless someone put a file of their own there: then it stays.
        std::fs::remove_dir(&staging).ok();
        self.published = true;
        Ok(())
    }

    /// Write `text` to this run's `name` through a temporary file and a rename (a reader never
    /// sees half of it).
    pub fn write_atomic(&self, name: &str, text: &[u8]) -> Result<PathBuf, RunError> {
        let path = self.path(name);
        write_atomic(&path, text)?;
        Ok(path)
    }
}

/// Write `bytes` to `path` through `path.tmp` (synced) and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), RunError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let io = crate::error::writing(path);
    let mut f = File::create(&tmp).map_err(&io)?;
    f.write_all(bytes).and_then(|_| f.sync_all()).map_err(&io)?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(&io)
}

/// A VTK frame's file name (`spheres_*.vtk`, `grains_*.vtk`).
fn is_frame(name: &str) -> bool {
    name.ends_with(".vtk") && (name.starts_with("spheres_") || name.starts_with("grains_"))
}

/// Remove what a run wrote into `dir` ([`crate::run::OUTPUT_FILES`] and the VTK frames
/// `vtk/spheres_*.vtk`, `vtk/grains_*.vtk`); nothing else is touched.
pub fn remove_outputs(dir: &Path) -> Result<(), SceneError> {
    let remove = |p: &Path| match std::fs::remove_file(p) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(SceneError(format!("cannot remove the earlier run's {}: {e}", p.display()))),
        _ => Ok(()),
    };
    for f in crate::run::OUTPUT_FILES {
        remove(&dir.join(f))?;
    }
    if let Ok(frames) = std::fs::read_dir(dir.join("vtk")) {
        for e in frames.flatten() {
            if is_frame(&e.file_name().to_string_lossy()) {
                remove(&e.path())?;
            }
        }
    }
    Ok(())
}

/// Remove the checkpoint files (`*.ckpt`) in `dir`; the rest (the scene record) stays.
pub fn remove_checkpoints(dir: &Path) -> Result<(), String> {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().ends_with(crate::checkpoint::EXTENSION) {
                std::fs::remove_file(e.path()).map_err(|err| format!("cannot remove the earlier checkpoint {}: {err}", e.path().display()))?;
            }
        }
    }
    Ok(())
}
