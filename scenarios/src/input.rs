//! The size caps of the files granalign reads, and the one reader that applies them
//! ([`granalign_model::io::read_capped`]: regular files and pipes only, at most cap + 1 bytes
//! read, so `/dev/zero` and `/dev/urandom` are refused at once and a huge file after its cap).
//!
//! Each cap is far above what a real file of its kind holds (the numbers in each [`Cap`]), so
//! only a wrong path, a device or a runaway file meets it; docs/input-limits.md lists them.
use crate::scene::SceneError;
use granalign_model::io::ReadError;
use std::path::Path;

/// What a file is read as, its cap (bytes) and how large a real one is.
#[derive(Clone, Copy, Debug)]
pub struct Cap {
    pub what: &'static str,
    pub bytes: u64,
    pub typical: &'static str,
}

/// A scene file: 64 MiB, about 6e5 `[[particle]]` tables of ~100 bytes (a plain scene of 1e5
/// particles is ~10 MB; a shear scene is a few hundred bytes whatever its size).
pub const SCENE: Cap = Cap { what: "scene file", bytes: 64 << 20, typical: "a scene of 1e5 particles is about 10 MB" };

/// A LIGGGHTS dump (`dump custom` / `dump local`): 1 GiB. The committed references are at most
/// 1.9 MB; a dump is parsed into rows of f64 (about 3 times its text), so this is a few GB of
/// memory at most.
pub const DUMP: Cap = Cap { what: "LIGGGHTS dump", bytes: 1 << 30, typical: "the committed reference dumps are at most 2 MB" };

/// A LIGGGHTS log (thermo tables, "Loop time" lines): 256 MiB (the committed shear-box log, a
/// thermo row every step for 5000 steps, is 0.96 MB).
pub const LOG: Cap = Cap { what: "LIGGGHTS log", bytes: 256 << 20, typical: "the committed shear-box log, a thermo row every step, is 1 MB" };

/// A committed reference table or state (state.json, timeseries.csv, walls.avg, seeds.json):
/// 256 MiB (the largest committed one, a 30-strain-unit timeseries, is 3.1 MB).
pub const REFERENCE: Cap = Cap { what: "reference file", bytes: 256 << 20, typical: "the largest committed reference, a timeseries, is 3.1 MB" };

/// A short text a child process wrote (the LIGGGHTS probe's output): 16 MiB.
pub const CHILD_OUTPUT: Cap = Cap { what: "child output", bytes: 16 << 20, typical: "the probe prints a few lines" };

impl Cap {
    /// The text of `path`, refused past this cap (or as a device, a directory, not UTF-8).
    pub fn read(&self, path: &Path) -> Result<String, ReadError> {
        granalign_model::io::read_capped(path, self.bytes, self.what, self.typical)
    }

    /// [`Cap::read`] with the refusal as bad input (exit 2), naming the file.
    pub fn read_input(&self, path: &Path) -> Result<String, SceneError> {
        self.read(path).map_err(|e| SceneError(e.to_string()))
    }

    /// [`Cap::read`] with the refusal as text naming the file.
    pub fn read_text(&self, path: &Path) -> Result<String, String> {
        self.read(path).map_err(|e| e.to_string())
    }
}

/// Whether `path` is a regular file of at most `cap.bytes` (its metadata only): for checking the
/// reference files of a command before any work.
pub fn check_file(cap: &Cap, path: &Path) -> Result<(), SceneError> {
    let fail = |reason: String| SceneError(ReadError { what: cap.what.into(), path: path.to_path_buf(), reason }.to_string());
    let meta = std::fs::metadata(path).map_err(|e| fail(e.to_string()))?;
    if !meta.is_file() {
        return Err(fail("not a regular file".into()));
    }
    if meta.len() > cap.bytes {
        return Err(fail(format!("its size, {}, is more than the cap of {} ({})", granalign_model::io::bytes_text(meta.len()), granalign_model::io::bytes_text(cap.bytes), cap.typical)));
    }
    Ok(())
}
