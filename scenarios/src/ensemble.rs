//! Ensembles of runs that resume: a run list, one directory per run, finished runs skipped,
//! results gathered.
//!
//! A run is named by its setting and its replica, and lives in `DIR/runs/<setting>/<replica>/`.
//! It is finished when its result file ([`RESULT_FILE`]) is there: the runner writes that file
//! last, in one `rename` from a temporary name, so a run that was stopped part way (killed, the
//! machine taken away) has none and is run again from its start the next time, while a finished
//! one is never run twice. Gathering reads the result files only, so the small result files alone
//! (committed to a repository, without the runs' time series) resume the study.
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The file that marks a run finished and holds its result.
pub const RESULT_FILE: &str = "result.json";

/// One run of the list: its setting and its replica (a seed, a packing).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunId {
    pub setting: String,
    pub replica: u64,
}

impl RunId {
    /// `root/runs/<setting>/<replica>`.
    pub fn dir(&self, root: &Path) -> PathBuf {
        root.join("runs").join(&self.setting).join(self.replica.to_string())
    }
}

/// How a run did not give its result.
#[derive(Debug)]
pub enum Failure<T> {
    /// The run failed for a reason that running it again would not change (a setting past a
    /// limit, an unstable run): its result, holding the error, is written, so it counts as
    /// finished.
    Failed(T, String),
    /// The run was stopped from outside (a signal): no result is written, the list stops, and
    /// the next invocation runs it again.
    Aborted(String),
}

/// What [`run_all`] did with the list.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Progress {
    /// Runs executed now.
    pub ran: usize,
    /// Runs skipped because their result was already there.
    pub skipped: usize,
    /// Runs that failed now (their error is in their result: a failed run is finished too, so
    /// that a setting past a limit is not re-run on every invocation).
    pub failed: usize,
}

/// Whether the run has a result.
pub fn finished(root: &Path, id: &RunId) -> bool {
    id.dir(root).join(RESULT_FILE).is_file()
}

/// Write `value` as `dir/RESULT_FILE` through a temporary file and a rename.
pub fn write_result<T: Serialize>(dir: &Path, value: &T) -> Result<(), String> {
    let tmp = dir.join(format!("{RESULT_FILE}.tmp"));
    let json = serde_json::to_string_pretty(value).map_err(|e| format!("result of {}: {e}", dir.display()))?;
    std::fs::write(&tmp, json + "\n").map_err(|e| format!("writing {}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, dir.join(RESULT_FILE)).map_err(|e| format!("renaming {} to {RESULT_FILE}: {e}", tmp.display()))
}

/// Read a run's result, if it is finished.
pub fn read_result<T: DeserializeOwned>(root: &Path, id: &RunId) -> Result<Option<T>, String> {
    let path = id.dir(root).join(RESULT_FILE);
    match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text).map(Some).map_err(|e| format!("{}: {e}", path.display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(format!("reading {}: {e}", path.display())),
    }
}

/// Run every unfinished run of `list` on `jobs` worker threads, each with a one-thread rayon
/// pool of its own (so a run's CPU time is its thread's, see [`thread_cpu_seconds`], and a run
/// steps exactly as a one-thread `granalign run` does). `run` gets the run and its directory
/// (created) and returns its result, or a [`Failure`]. Runs start in list order. An aborted run
/// or a result that cannot be written stops the whole list (returned as the error) after the
/// runs in flight end.
pub fn run_all<T, F>(root: &Path, list: &[RunId], jobs: usize, run: F, mut report: impl FnMut(&RunId, &Result<&T, &str>, &Progress) + Send) -> Result<Progress, String>
where
    T: Serialize + Send,
    F: Fn(&RunId, &Path) -> Result<T, Failure<T>> + Sync,
{
    let todo: Vec<&RunId> = list.iter().filter(|id| !finished(root, id)).collect();
    let progress = Mutex::new(Progress { skipped: list.len() - todo.len(), ..Progress::default() });
    let next = Mutex::new(0usize);
    let stop: Mutex<Option<String>> = Mutex::new(None);
    let report = Mutex::new(&mut report);
    let worker = || -> Result<(), String> {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().map_err(|e| format!("thread pool: {e}"))?;
        loop {
            if stop.lock().map_err(|_| "a worker panicked")?.is_some() {
                return Ok(());
            }
            let k = {
                let mut n = next.lock().map_err(|_| "a worker panicked")?;
                *n += 1;
                *n - 1
            };
            let Some(id) = todo.get(k) else { return Ok(()) };
            let dir = id.dir(root);
            std::fs::create_dir_all(&dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
            let outcome = pool.install(|| run(id, &dir));
            let (value, msg) = match outcome {
                Ok(v) => (v, None),
                Err(Failure::Failed(v, m)) => (v, Some(m)),
                Err(Failure::Aborted(m)) => {
                    *stop.lock().map_err(|_| "a worker panicked")? = Some(format!("{}/{}: {m}", id.setting, id.replica));
                    return Ok(());
                }
            };
            if let Err(e) = write_result(&dir, &value) {
                *stop.lock().map_err(|_| "a worker panicked")? = Some(e);
                return Ok(());
            }
            let mut p = progress.lock().map_err(|_| "a worker panicked")?;
            match msg {
                None => p.ran += 1,
                Some(_) => {
                    p.ran += 1;
                    p.failed += 1
                }
            }
            let shown: Result<&T, &str> = match &msg {
                None => Ok(&value),
                Some(m) => Err(m.as_str()),
            };
            (report.lock().map_err(|_| "a worker panicked")?)(id, &shown, &p);
        }
    };
    let results: Vec<Result<(), String>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..jobs.max(1)).map(|_| s.spawn(worker)).collect();
        handles.into_iter().map(|h| h.join().unwrap_or_else(|_| Err("a run panicked".to_string()))).collect()
    });
    results.into_iter().collect::<Result<Vec<()>, String>>()?;
    if let Some(e) = stop.into_inner().map_err(|_| "a worker panicked")? {
        return Err(e);
    }
    progress.into_inner().map_err(|_| "a worker panicked".to_string())
}

/// CPU time (user + system, s) of the calling thread, from `/proc/thread-self/stat` (fields 14
/// and 15, in clock ticks of 1/100 s on Linux): a run's cost on a shared machine, which other
/// jobs disturb far less than its wall time.
pub fn thread_cpu_seconds() -> Result<f64, String> {
    let s = std::fs::read_to_string("/proc/thread-self/stat").map_err(|e| format!("/proc/thread-self/stat (CPU time of a run; Linux only): {e}"))?;
    // The command name (field 2) is in parentheses and may hold spaces: fields after its ')'.
    let rest = s.rfind(')').map(|k| &s[k + 1..]).ok_or("/proc/thread-self/stat: no command field")?;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |k: usize| f.get(k).and_then(|v| v.parse::<f64>().ok()).ok_or_else(|| format!("/proc/thread-self/stat: field {} unreadable", k + 3));
    // After ')' the state is field 3, so field n is f[n - 3]: utime 14, stime 15.
    Ok((tick(11)? + tick(12)?) / 100.0)
}
