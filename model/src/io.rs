//! Input files read with a size cap, and standard output written so that a closed pipe or a full
//! disk is an error, shared by every command (the model's here; the scene files, LIGGGHTS dumps,
//! logs and states through `granalign_scenarios::input`, which sets their caps).
//!
//! ## Reading
//! A file is read only if it is a regular file or a pipe (a FIFO: `<(...)`, a here-document via
//! `/dev/stdin`), and never more than its cap plus one byte of it ([`std::io::Read::take`]): a
//! character device that never ends (`/dev/zero`, `/dev/urandom`), a block device, a socket or a
//! directory is refused before it is opened, and a file or pipe longer than the cap is refused
//! after cap + 1 bytes. Every refusal names the file, its size (as far as read) and the cap.
//!
//! ## Writing
//! [`write_stdout`]: the commands' results go through it, never through `print!`.
use std::fmt;
use std::path::{Path, PathBuf};

/// Write `text` to standard output and flush it. A write error is returned as text naming
/// standard output and saying the output is incomplete: a closed pipe (EPIPE: Rust ignores
/// SIGPIPE, so `println!` panicked there with exit 101), a full disk (ENOSPC, `> /dev/full`)
/// or any other. The caller exits non-zero with it (see docs/input-limits.md).
pub fn write_stdout(text: &str) -> Result<(), String> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes()).and_then(|_| out.flush()).map_err(|e| {
        let why = if e.kind() == std::io::ErrorKind::BrokenPipe { "the reader closed the pipe".to_string() } else { e.to_string() };
        format!("writing to standard output: {why}; the output is incomplete")
    })
}

/// A refused or failed read: the file, what it was read as, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReadError {
    /// What the file was read as ("scene file", "summary", "LIGGGHTS dump", ...).
    pub what: String,
    pub path: PathBuf,
    pub reason: String,
}

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cannot read {} {}: {}", self.what, self.path.display(), self.reason)
    }
}

impl std::error::Error for ReadError {}

/// A byte count as "N bytes (X MiB)".
pub fn bytes_text(n: u64) -> String {
    format!("{n} bytes ({:.4} MiB)", n as f64 / (1u64 << 20) as f64)
}

/// The text of the file `path` read as `what`, if it is a regular file or a pipe of at most
/// `cap` bytes of UTF-8 (see the module documentation). `typical` says how large a real one is,
/// for the message of a file over the cap.
pub fn read_capped(path: &Path, cap: u64, what: &str, typical: &str) -> Result<String, ReadError> {
    use std::io::Read;
    use std::os::unix::fs::FileTypeExt;
    let fail = |reason: String| ReadError { what: what.to_string(), path: path.to_path_buf(), reason };
    let meta = std::fs::metadata(path).map_err(|e| fail(e.to_string()))?;
    let ft = meta.file_type();
    let kind = if ft.is_dir() {
        Some("a directory")
    } else if ft.is_char_device() {
        Some("a character device (such as /dev/zero or /dev/urandom, which never end)")
    } else if ft.is_block_device() {
        Some("a block device")
    } else if ft.is_socket() {
        Some("a socket")
    } else {
        None
    };
    if let Some(kind) = kind {
        return Err(fail(format!("it is {kind}, not a file; give a regular file (or a pipe) of at most {}", bytes_text(cap))));
    }
    if ft.is_file() && meta.len() > cap {
        return Err(fail(format!("its size, {}, is more than the cap of {} ({typical})", bytes_text(meta.len()), bytes_text(cap))));
    }
    let mut bytes = Vec::new();
    let file = std::fs::File::open(path).map_err(|e| fail(e.to_string()))?;
    file.take(cap + 1).read_to_end(&mut bytes).map_err(|e| fail(e.to_string()))?;
    if bytes.len() as u64 > cap {
        return Err(fail(format!("it holds more than the cap of {} ({typical}); no more than that was read", bytes_text(cap))));
    }
    String::from_utf8(bytes).map_err(|e| fail(format!("it is not UTF-8 text (invalid byte at offset {})", e.utf8_error().valid_up_to())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn caps_and_kinds() {
        let p = std::env::temp_dir().join(format!("granalign-model-input-{}", std::process::id()));
        std::fs::write(&p, [b' '; 101]).unwrap();
        let e = read_capped(&p, 100, "summary", "tens of kB").unwrap_err().to_string();
        assert!(e.contains(&p.display().to_string()) && e.contains("101 bytes") && e.contains("cap of 100 bytes"), "{e}");
        assert_eq!(read_capped(&p, 101, "summary", "").unwrap().len(), 101);
        std::fs::write(&p, [0xff, 0xfe]).unwrap();
        assert!(read_capped(&p, 100, "summary", "").unwrap_err().reason.contains("not UTF-8"));
        let _ = std::fs::remove_file(&p);
        for dev in ["/dev/zero", "/dev/urandom"] {
            let e = read_capped(Path::new(dev), 1 << 30, "summary", "").unwrap_err().to_string();
            assert!(e.contains(dev) && e.contains("character device"), "{e}");
        }
        let e = read_capped(&std::env::temp_dir(), 100, "summary", "").unwrap_err().to_string();
        assert!(e.contains("a directory"), "{e}");
    }
}
