//! Child processes (LIGGGHTS in `bench` and `validate`) under a time-out, each in a process group
//! of its own that is ended whole.
//!
//! [`run`] starts the command as the leader of a new process group (`setpgid(0, 0)` in the
//! child), so that whatever it starts (an `mpirun`'s ranks, a wrapper script's LIGGGHTS) is in
//! that group too, and waits for it, polling every [`POLL`]. The whole group is ended (SIGTERM,
//! then SIGKILL after [`GRACE`]) when
//! - the time-out passes: [`ChildError::TimedOut`];
//! - granalign gets SIGINT or SIGTERM while it waits: [`ChildError::Interrupted`], which the
//!   command turns into its exit 128 + signal. A child in its own group does not get the
//!   terminal's Ctrl-C itself, so without this it would run on after granalign.
//!
//! The SIGINT/SIGTERM handler is installed only while a child runs (and the one before it put
//! back afterwards), so the rest of a command keeps its own handling of signals. The handler only
//! stores the signal's number (async-signal-safe); the waiting loop acts on it.
use std::process::{Command, ExitStatus};
use std::sync::atomic::{AtomicI32, Ordering};
use std::time::{Duration, Instant};

/// How often [`run`] looks at the child, the time-out and the signal.
pub const POLL: Duration = Duration::from_millis(20);

/// How long an ended group has between SIGTERM and SIGKILL.
pub const GRACE: Duration = Duration::from_secs(1);

/// Why a child did not finish on its own.
#[derive(Debug)]
pub enum ChildError {
    /// It could not be started.
    Spawn(std::io::Error),
    /// Waiting for it failed.
    Wait(std::io::Error),
    /// It ran past its time-out (s); its process group was ended.
    TimedOut(f64),
    /// granalign got this signal while it ran; its process group was ended.
    Interrupted(i32),
}

impl std::fmt::Display for ChildError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ChildError::Spawn(e) => write!(f, "cannot run it: {e}"),
            ChildError::Wait(e) => write!(f, "waiting for it: {e}"),
            ChildError::TimedOut(s) => write!(f, "it ran past its time-out of {s} s, so it and every process it started were ended"),
            ChildError::Interrupted(sig) => write!(f, "granalign got signal {sig} ({}), so it and every process it started were ended", signal_name(*sig)),
        }
    }
}

/// "SIGINT", "SIGTERM" or "signal N".
pub fn signal_name(sig: i32) -> String {
    match sig {
        libc::SIGINT => "SIGINT".into(),
        libc::SIGTERM => "SIGTERM".into(),
        n => format!("signal {n}"),
    }
}

/// The signal caught while a child ran (0: none).
static CAUGHT: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_signal(sig: libc::c_int) {
    CAUGHT.store(sig, Ordering::SeqCst);
}

/// The SIGINT and SIGTERM handlers in force before [`Handlers::install`], put back on drop.
struct Handlers([(libc::c_int, libc::sigaction); 2]);

impl Handlers {
    fn install() -> Self {
        CAUGHT.store(0, Ordering::SeqCst);
        let old = [libc::SIGINT, libc::SIGTERM].map(|sig| {
            // SAFETY: sigaction with a zeroed struct filled in as documented; the handler only
            // stores to an atomic.
            unsafe {
                let mut new: libc::sigaction = std::mem::zeroed();
                new.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
                libc::sigemptyset(&mut new.sa_mask);
                let mut old: libc::sigaction = std::mem::zeroed();
                libc::sigaction(sig, &new, &mut old);
                (sig, old)
            }
        });
        Handlers(old)
    }
}

impl Drop for Handlers {
    fn drop(&mut self) {
        for (sig, old) in &self.0 {
            // SAFETY: restores the handler saved by `install`.
            unsafe {
                libc::sigaction(*sig, old, std::ptr::null_mut());
            }
        }
    }
}

/// End the process group `pgid`: SIGTERM, then SIGKILL once [`GRACE`] has passed with the
/// leader `child` not yet gone (the group is killed either way, for what the leader started).
fn end_group(child: &mut std::process::Child, pgid: i32) {
    // SAFETY: kill(2) on a negative pid signals the group; no memory is involved.
    unsafe {
        libc::kill(-pgid, libc::SIGTERM);
    }
    let start = Instant::now();
    while start.elapsed() < GRACE {
        if let Ok(Some(_)) = child.try_wait() {
            break;
        }
        std::thread::sleep(POLL);
    }
    // SAFETY: as above.
    unsafe {
        libc::kill(-pgid, libc::SIGKILL);
    }
    let _ = child.wait();
}

/// Run `cmd` in a process group of its own and wait for it at most `timeout` (see the module
/// documentation). Its standard streams are as `cmd` sets them: give files or null, not pipes
/// nobody reads while waiting.
pub fn run(cmd: &mut Command, timeout: Duration) -> Result<ExitStatus, ChildError> {
    use std::os::unix::process::CommandExt;
    let handlers = Handlers::install();
    let mut child = cmd.process_group(0).spawn().map_err(ChildError::Spawn)?;
    let pgid = child.id() as i32;
    let start = Instant::now();
    let result = loop {
        match child.try_wait() {
            Ok(Some(status)) => break Ok(status),
            Ok(None) => {}
            Err(e) => {
                end_group(&mut child, pgid);
                break Err(ChildError::Wait(e));
            }
        }
        let sig = CAUGHT.load(Ordering::SeqCst);
        if sig != 0 {
            end_group(&mut child, pgid);
            break Err(ChildError::Interrupted(sig));
        }
        if start.elapsed() >= timeout {
            end_group(&mut child, pgid);
            break Err(ChildError::TimedOut(timeout.as_secs_f64()));
        }
        std::thread::sleep(POLL);
    };
    // The leader has exited: end whatever of its group is left (a grandchild it left running).
    // SAFETY: kill(2) on the group; ESRCH when it is empty is ignored.
    unsafe {
        libc::kill(-pgid, libc::SIGKILL);
    }
    drop(handlers);
    result
}

/// A time-out in seconds from an option, checked: positive and finite (`option` names it).
pub fn timeout_secs(option: &str, secs: f64) -> Result<Duration, crate::scene::SceneError> {
    if secs > 0.0 && secs.is_finite() && secs <= MAX_TIMEOUT_S {
        Ok(Duration::from_secs_f64(secs))
    } else {
        Err(crate::scene::SceneError(format!("{option} {secs}: a time-out must be more than 0 s and at most {MAX_TIMEOUT_S:e} s (a year)")))
    }
}

/// The longest time-out an option may give (s): a year.
pub const MAX_TIMEOUT_S: f64 = 3.2e7;

#[cfg(test)]
mod tests {
    use super::*;

    /// A child that sleeps and leaves a grandchild sleeping: both are gone after the time-out.
    #[test]
    fn a_timed_out_child_is_ended_with_its_group() {
        let dir = std::env::temp_dir().join(format!("granalign-child-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let pid_file = dir.join("grandchild.pid");
        let mut cmd = Command::new("sh");
        cmd.arg("-c").arg(format!("sleep 300 & echo $! > {}; sleep 300", pid_file.display()));
        let e = run(&mut cmd, Duration::from_millis(500)).unwrap_err();
        assert!(matches!(e, ChildError::TimedOut(_)), "{e}");
        let pid: i32 = std::fs::read_to_string(&pid_file).unwrap().trim().parse().unwrap();
        assert!(!alive(pid), "the grandchild {pid} outlived the time-out");
        let _ = std::fs::remove_dir_all(&dir);
        // A child that ends in time gives its status.
        assert!(run(Command::new("sh").args(["-c", "exit 3"]), Duration::from_secs(60)).unwrap().code() == Some(3));
    }

    /// Whether process `pid` is running (not gone and not a zombie).
    pub(crate) fn alive(pid: i32) -> bool {
        // A killed process is reaped by its new parent shortly after.
        for _ in 0..100 {
            match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
                Err(_) => return false,
                Ok(s) if s.rsplit(')').next().is_some_and(|r| r.trim_start().starts_with('Z')) => return false,
                Ok(_) => std::thread::sleep(Duration::from_millis(20)),
            }
        }
        true
    }
}
