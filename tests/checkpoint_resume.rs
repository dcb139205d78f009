//! Checkpoints and resume (scenarios/src/checkpoint.rs, docs/reliability.md): a run stopped at
//! an arbitrary step (by the test hook, which acts as a signal arriving then, or by a real
//! SIGINT, SIGTERM or SIGKILL sent to a child process) and resumed ends with the same bytes as
//! the uninterrupted run in every output (trajectory, time series, profile, VTK frames, the
//! summary less its wall-clock fields), with no row lost or doubled; a checkpoint of another
//! version or scene, or a damaged one, is refused with its reason and exit 2.
use granalign::scenarios::checkpoint::{self, RunOptions};
use granalign::scenarios::error::RunError;
use granalign::scenarios::run::run_plain_with;
use granalign::scenarios::scene::Scene;
use granalign::scenarios::shear_run::run_shear_with;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

mod common;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("granalign-ckpt-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

/// Two rods with friction colliding off-centre (sustained contact, stretch and spin), a
/// trajectory row every 10 steps and VTK frames every 250 (set in code: the scene record
/// keeps what the code set), 3000 steps.
fn two_rods() -> Scene {
    let mut scene = Scene::from_toml(&std::fs::read_to_string(root().join("validation/cases/two_rods.toml")).unwrap()).unwrap();
    scene.output.vtk_every = 250;
    scene
}

/// The quick rod preset cut to a few seconds (`common::tiny_shear_text`), with VTK frames.
fn tiny_shear() -> String {
    common::tiny_shear_text() + "\n[output]\nvtk_every = 400\n"
}

/// Every file of a finished run, by path relative to `dir`: the outputs and VTK frames
/// byte for byte, summary.json with its wall-clock fields (wall_s, sphere_steps_per_s) removed.
fn outputs(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut files = BTreeMap::new();
    for name in ["trajectory.csv", "timeseries.csv", "profile.csv"] {
        if let Ok(b) = std::fs::read(dir.join(name)) {
            files.insert(name.to_string(), b);
        }
    }
    if let Ok(frames) = std::fs::read_dir(dir.join("vtk")) {
        for e in frames.flatten() {
            files.insert(format!("vtk/{}", e.file_name().to_string_lossy()), std::fs::read(e.path()).unwrap());
        }
    }
    let mut summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    strip_wall_clock(&mut summary);
    files.insert("summary.json".into(), serde_json::to_vec_pretty(&summary).unwrap());
    files
}

fn strip_wall_clock(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            m.remove("wall_s");
            m.remove("sphere_steps_per_s");
            m.values_mut().for_each(strip_wall_clock);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(strip_wall_clock),
        _ => {}
    }
}

fn assert_same(a: &BTreeMap<String, Vec<u8>>, b: &BTreeMap<String, Vec<u8>>, what: &str) {
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>(), "{what}: other files");
    for (k, v) in a {
        assert!(v == &b[k], "{what}: {k} differs ({} against {} bytes)", v.len(), b[k].len());
    }
}

fn stop_after(n: u64) -> RunOptions {
    RunOptions { quiet: true, stop_after_steps: Some(n) }
}

fn interrupted_at(r: Result<impl Sized, RunError>) -> String {
    match r {
        Err(e @ RunError::Interrupted { .. }) => {
            assert_eq!(e.exit_code(), 130);
            e.to_string()
        }
        Err(e) => panic!("stopped by something else: {e}"),
        Ok(_) => panic!("the run was not stopped"),
    }
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn granalign() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_granalign"));
    c.env_remove(checkpoint::STOP_AFTER_ENV).env_remove("RAYON_NUM_THREADS");
    c
}

/// The plain scene uninterrupted, and stopped at steps 1234 and then 2001 (neither on a chunk
/// boundary), resumed each time: the same bytes. Rows written after the last checkpoint by a
/// run that was killed (here appended by hand) are cut off at resume, so none is doubled.
#[test]
fn a_plain_run_resumed_twice_is_bit_identical() {
    let scene = two_rods();
    let (a, b) = (out_dir("plain-a"), out_dir("plain-b"));
    run_plain_with(&scene, &a, &RunOptions::new(true)).unwrap();
    let m = interrupted_at(run_plain_with(&scene, &b, &stop_after(1234)));
    assert!(m.contains("step 1234") && m.contains("granalign resume"), "{m}");
    let s = summary(&b);
    assert_eq!(s["complete"], false);
    assert_eq!(s["step"], 1234);
    assert!(s["reason"].as_str().unwrap().contains("interrupted"), "{s}");
    // The trajectory holds every row up to the stop, complete lines only.
    let traj = std::fs::read_to_string(b.join("trajectory.csv")).unwrap();
    assert!(traj.ends_with('\n'));
    assert!(traj.lines().last().unwrap().starts_with("1230,"), "last row: {}", traj.lines().last().unwrap());
    interrupted_at(checkpoint::resume(&b, &stop_after(2001)));
    // A killed run's rows after its last checkpoint.
    use std::io::Write;
    std::fs::OpenOptions::new().append(true).open(b.join("trajectory.csv")).unwrap().write_all(b"2010,0.00201,0,1,2,3\n2020,0.0").unwrap();
    assert!(checkpoint::resumable(&b).is_some());
    let Ok(checkpoint::Finished::Plain(done)) = checkpoint::resume(&b, &RunOptions::new(true)) else { panic!("the resume of a plain run failed or was not plain") };
    assert_eq!(done.steps, 3000);
    assert!(checkpoint::resumable(&b).is_none(), "a completed run is not resumable");
    let (oa, ob) = (outputs(&a), outputs(&b));
    assert!(oa.contains_key("vtk/spheres_0000003000.vtk") && oa["trajectory.csv"].len() > 50_000);
    assert_same(&oa, &ob, "plain run resumed at 1234 and 2001");
    assert_eq!(summary(&b)["complete"], true);
    assert!(checkpoint::newest_checkpoint(&b.join("checkpoint")).is_none(), "a completed run keeps no checkpoint");
    std::fs::remove_dir_all(&a).ok();
    std::fs::remove_dir_all(&b).ok();
}

/// The tiny shear cell's uninterrupted outputs (computed once for the tests that compare).
fn shear_reference() -> &'static BTreeMap<String, Vec<u8>> {
    static REF: OnceLock<BTreeMap<String, Vec<u8>>> = OnceLock::new();
    REF.get_or_init(|| {
        let dir = out_dir("shear-ref");
        run_shear_with(&Scene::from_toml(&tiny_shear()).unwrap(), &dir, &RunOptions::new(true)).unwrap();
        let o = outputs(&dir);
        std::fs::remove_dir_all(&dir).ok();
        o
    })
}

/// The shear cell stopped in its forward leg, resumed and stopped again in its reversed leg
/// (with periodic checkpoints on), resumed to the end: the same bytes as the uninterrupted run.
#[test]
fn a_shear_run_resumed_in_each_leg_is_bit_identical() {
    let text = tiny_shear() + "\n[checkpoint]\nevery = 700\n";
    let scene = Scene::from_toml(&text).unwrap();
    let dir = out_dir("shear-legs");
    // The preparation and settling take 3940 steps, the forward leg to ~6900, the reversed to ~8300.
    interrupted_at(run_shear_with(&scene, &dir, &stop_after(5100)));
    let rows = |d: &Path| std::fs::read_to_string(d.join("timeseries.csv")).unwrap().lines().skip(1).map(|l| l.split(',').nth(31).unwrap().to_string()).collect::<Vec<_>>();
    let first = rows(&dir);
    assert!(!first.is_empty() && first.iter().all(|d| d == "1"), "the first stop should be in the forward leg");
    interrupted_at(checkpoint::resume(&dir, &stop_after(7500)));
    let second = rows(&dir);
    assert!(second.len() > first.len() && second.last().unwrap() == "-1", "the second stop should be in the reversed leg");
    checkpoint::resume(&dir, &RunOptions::new(true)).unwrap();
    let mut got = outputs(&dir);
    std::fs::remove_dir_all(&dir).ok();
    // The reference has no [checkpoint] table: its scene record differs, its outputs must not.
    got.remove("summary.json");
    let mut want = shear_reference().clone();
    let want_summary = want.remove("summary.json").unwrap();
    assert_same(&want, &got, "shear run resumed in both legs");
    assert!(want["timeseries.csv"].len() > 30_000 && want.keys().any(|k| k.starts_with("vtk/")));
    let _ = want_summary;
}

/// The summary of a resumed shear run, less its wall-clock fields, is the uninterrupted one's.
#[test]
fn a_resumed_shear_summary_is_the_uninterrupted_one() {
    let dir = out_dir("shear-summary");
    interrupted_at(run_shear_with(&Scene::from_toml(&tiny_shear()).unwrap(), &dir, &stop_after(4500)));
    checkpoint::resume(&dir, &RunOptions::new(true)).unwrap();
    let got = outputs(&dir);
    std::fs::remove_dir_all(&dir).ok();
    assert_same(shear_reference(), &got, "shear run resumed at 4500");
}

/// Wait until `dir` holds a checkpoint (the shear run checkpoints its prepared cell).
fn wait_for_checkpoint(dir: &Path, child: &mut std::process::Child) {
    let t0 = Instant::now();
    while checkpoint::newest_checkpoint(&dir.join("checkpoint")).is_none() {
        assert!(child.try_wait().unwrap().is_none(), "the run ended before its first checkpoint");
        assert!(t0.elapsed() < Duration::from_secs(300), "no checkpoint after 300 s");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Wait until `file` is longer than `len` bytes (the child still running).
fn wait_for_rows(file: &Path, len: u64, child: &mut std::process::Child) {
    let t0 = Instant::now();
    while std::fs::metadata(file).map(|m| m.len()).unwrap_or(0) <= len {
        assert!(child.try_wait().unwrap().is_none(), "the run ended before {} reached {len} bytes", file.display());
        assert!(t0.elapsed() < Duration::from_secs(300), "{} not past {len} bytes after 300 s", file.display());
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn kill(child: &std::process::Child, signal: &str) {
    let ok = Command::new("kill").args(["-s", signal, &child.id().to_string()]).status().unwrap().success();
    assert!(ok, "kill -s {signal} failed");
}

/// A real SIGTERM and then SIGINT sent to child processes (the run, then its resume), each
/// stopping with 143 and 130 and a message naming the checkpoint; a last resume ends with the
/// uninterrupted run's bytes.
#[test]
fn signals_stop_a_child_run_and_resume_gives_the_same_bytes() {
    let dir = out_dir("signals");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, tiny_shear()).unwrap();
    // An earlier (plain) run's results in the same directory.
    run_plain_with(&Scene::from_toml(common::TWO_SPHERES).unwrap(), &dir, &RunOptions::new(true)).unwrap();
    let earlier = outputs(&dir);
    let mut child = granalign().arg("run").arg(&scene).arg("--out").arg(&dir).arg("--quiet").stderr(std::process::Stdio::piped()).spawn().unwrap();
    // Once the new run holds the lock it prepares its cell (about a second): the earlier
    // results stay until its first checkpoint replaces them.
    wait_for_lock(&dir, &child);
    let kept = outputs(&dir);
    assert!(checkpoint::newest_checkpoint(&dir.join("checkpoint")).is_some() || kept == earlier, "the earlier results went before the new run had anything to replace them");
    wait_for_checkpoint(&dir, &mut child);
    // Early in the shear (a few rows of the ~160 kB the tiny run writes in about a second), so
    // that the resume below still has most of the run ahead of it on a fast machine.
    wait_for_rows(&dir.join("timeseries.csv"), 8192, &mut child);
    kill(&child, "TERM");
    let out = child.wait_with_output().unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(143), "{e}");
    assert!(e.contains("SIGTERM") && e.contains("granalign resume"), "{e}");
    assert_eq!(summary(&dir)["complete"], false);
    assert!(!dir.join("trajectory.csv").exists(), "the earlier run's trajectory is mixed with the new run's files");
    for f in ["timeseries.csv", "profile.csv"] {
        assert!(std::fs::read_to_string(dir.join(f)).unwrap().ends_with('\n'), "{f} ends in a cut line");
    }
    // The resume, interrupted in its turn once it has run a little.
    let before = std::fs::metadata(dir.join("timeseries.csv")).unwrap().len();
    let mut child = granalign().arg("resume").arg(&dir).arg("--quiet").stderr(std::process::Stdio::piped()).spawn().unwrap();
    wait_for_rows(&dir.join("timeseries.csv"), before + 4096, &mut child);
    kill(&child, "INT");
    let out = child.wait_with_output().unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{e}");
    assert!(e.contains("SIGINT"), "{e}");
    let out = granalign().arg("resume").arg(&dir).arg("--quiet").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let got = outputs(&dir);
    let kept = std::fs::read_to_string(&scene).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    assert_same(shear_reference(), &got, "run stopped by SIGTERM and SIGINT");
    assert_eq!(kept, tiny_shear(), "the scene file inside --out was changed");
}

/// A run killed outright (SIGKILL: no checkpoint at the stop, rows written after the last one)
/// resumes from its last checkpoint, the later rows cut off: the same bytes.
#[test]
fn a_killed_run_resumes_from_its_last_checkpoint() {
    let dir = out_dir("sigkill");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("cell.toml");
    std::fs::write(&scene, tiny_shear()).unwrap();
    let mut child = granalign().arg("run").arg(&scene).arg("--out").arg(&dir).arg("--quiet").spawn().unwrap();
    wait_for_checkpoint(&dir, &mut child);
    wait_for_rows(&dir.join("timeseries.csv"), 8192, &mut child);
    kill(&child, "KILL");
    child.wait().unwrap();
    let s = summary(&dir);
    assert_eq!(s["complete"], false, "a killed run's summary should say it is incomplete: {s}");
    let out = granalign().arg("resume").arg(&dir).arg("--quiet").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let got = outputs(&dir);
    std::fs::remove_dir_all(&dir).ok();
    assert_same(shear_reference(), &got, "run killed and resumed");
}

/// A stopped two-sphere run: its directory, with one checkpoint.
fn stopped_plain(name: &str, text: &str) -> PathBuf {
    let dir = out_dir(name);
    interrupted_at(run_plain_with(&Scene::from_toml(text).unwrap(), &dir, &stop_after(300)));
    dir
}

fn resume_error(dir: &Path) -> String {
    let out = granalign().arg("resume").arg(dir).output().unwrap();
    let e = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{e}");
    e
}

/// Damaged, cut, foreign and other-version checkpoints, and a scene record of another scene,
/// are refused with their reason (exit 2), and the outputs are left as they were.
#[test]
fn bad_checkpoints_are_refused_with_their_reason() {
    let dir = stopped_plain("bad", common::TWO_SPHERES);
    let ck = checkpoint::newest_checkpoint(&dir.join("checkpoint")).unwrap();
    let good = std::fs::read(&ck).unwrap();
    let traj = std::fs::read(dir.join("trajectory.csv")).unwrap();
    let try_with = |bytes: &[u8]| {
        std::fs::write(&ck, bytes).unwrap();
        resume_error(&dir)
    };
    let e = try_with(&good[..good.len() - 7]);
    assert!(e.contains("cut short"), "{e}");
    let mut flipped = good.clone();
    let at = flipped.len() / 2;
    flipped[at] ^= 0x10;
    let e = try_with(&flipped);
    assert!(e.contains("damaged"), "{e}");
    let e = try_with(b"# not a checkpoint at all\n");
    assert!(e.contains("not a granalign checkpoint"), "{e}");
    let mut later = good.clone();
    later[8] = 9;
    let e = try_with(&later);
    assert!(e.contains("format version 9"), "{e}");
    // Another granalign version: the version string in the payload, the seal made anew.
    let payload = checkpoint::unseal(&good).unwrap().to_vec();
    let v = env!("CARGO_PKG_VERSION").as_bytes();
    let p = payload.windows(v.len()).position(|w| w == v).unwrap();
    let mut other = payload.clone();
    other[p..p + v.len()].copy_from_slice(&vec![b'9'; v.len()]);
    let e = try_with(&checkpoint::seal(&other));
    assert!(e.contains("written by granalign 99") && e.contains(&format!("this is granalign {}", env!("CARGO_PKG_VERSION"))), "{e}");
    std::fs::write(&ck, &good).unwrap();
    // A scene record of another scene.
    let scene_file = dir.join("checkpoint/scene.json");
    let scene_json = std::fs::read_to_string(&scene_file).unwrap();
    let other = stopped_plain("bad-other", &common::TWO_SPHERES.replace("v = [0.25, 0.0, 0.0]", "v = [0.3, 0.0, 0.0]"));
    std::fs::copy(other.join("checkpoint/scene.json"), &scene_file).unwrap();
    let e = resume_error(&dir);
    assert!(e.contains("belongs to another scene"), "{e}");
    std::fs::write(&scene_file, "{ not json").unwrap();
    let e = resume_error(&dir);
    assert!(e.contains("scene record"), "{e}");
    std::fs::write(&scene_file, &scene_json).unwrap();
    // Too large to be read (a sparse file: nothing is read).
    let big = std::fs::OpenOptions::new().write(true).open(&ck).unwrap();
    big.set_len(checkpoint::MAX_CHECKPOINT_BYTES + 1).unwrap();
    drop(big);
    let e = resume_error(&dir);
    assert!(e.contains("longer than"), "{e}");
    std::fs::remove_file(&ck).unwrap();
    let e = resume_error(&dir);
    assert!(e.contains("no checkpoint"), "{e}");
    let e = resume_error(&dir.join("missing"));
    assert!(e.contains("no such directory"), "{e}");
    let traj_after = std::fs::read(dir.join("trajectory.csv")).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    std::fs::remove_dir_all(&other).ok();
    assert!(traj_after == traj, "a refused resume changed the outputs");
}

/// A second run or a resume into a directory that a run holds is refused, naming the lock and
/// the process holding it; the first run's files are untouched.
#[test]
fn a_locked_output_directory_is_refused() {
    let dir = out_dir("lock");
    run_plain_with(&Scene::from_toml(common::TWO_SPHERES).unwrap(), &dir, &RunOptions::new(true)).unwrap();
    let before = outputs(&dir);
    let scene = std::env::temp_dir().join(format!("granalign-ckpt-lock-scene-{}.toml", std::process::id()));
    std::fs::write(&scene, common::TWO_SPHERES).unwrap();
    let held = granalign::scenarios::outdir::OutDir::lock(&dir).unwrap();
    for args in [vec!["run".into(), scene.display().to_string(), "--out".into(), dir.display().to_string()], vec!["resume".into(), dir.display().to_string()]] {
        let out = granalign().args(&args).output().unwrap();
        let e = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{e}");
        assert!(e.contains("another granalign run") && e.contains(".granalign.lock") && e.contains(&format!("process {}", std::process::id())), "{e}");
    }
    drop(held);
    let after = outputs(&dir);
    // Free again: a run goes through.
    let ok = granalign().args(["run", &scene.display().to_string(), "--out", &dir.display().to_string(), "--quiet"]).status().unwrap().success();
    std::fs::remove_dir_all(&dir).ok();
    std::fs::remove_file(&scene).ok();
    assert_same(&before, &after, "refused runs into a locked directory");
    assert!(ok, "the directory stayed locked after its holder let go");
}

/// A run refused or failing before it writes anything (here: a preparation that cannot reach
/// the pressure, after seconds of work) leaves the earlier run's results as they were, with
/// the scene file and any other file of the user's in --out; a scene file that is one of the
/// run's own outputs is refused.
#[test]
fn earlier_results_and_input_files_survive() {
    let dir = out_dir("keep");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, common::TWO_SPHERES).unwrap();
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    let run = |scene: &Path| granalign().arg("run").arg(scene).arg("--out").arg(&dir).arg("--quiet").output().unwrap();
    assert!(run(&scene).status.success());
    assert!(run(&scene).status.success(), "a second run over the first");
    let before = outputs(&dir);
    assert_eq!(std::fs::read_to_string(&scene).unwrap(), common::TWO_SPHERES);
    // Fails in its preparation: prep_max_time far too short for the pressure.
    let failing = dir.join("failing.toml");
    std::fs::write(&failing, tiny_shear().replace("prep_max_time = 0.05", "prep_max_time = 0.0002")).unwrap();
    let out = run(&failing);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("did not reach shear.pressure"));
    assert_same(&before, &outputs(&dir), "a run that failed in its preparation");
    // The scene file at one of the outputs' names.
    let inside = dir.join("summary.json");
    let out = run(&inside);
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("is one of the files a run"), "{e}");
    assert_same(&before, &outputs(&dir), "a refused scene that is an output");
    let kept = (std::fs::read_to_string(&scene).unwrap(), std::fs::read_to_string(dir.join("notes.txt")).unwrap());
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(kept, (common::TWO_SPHERES.to_string(), "mine".to_string()));
}

/// A run that fails part way (its trajectory cannot be written past a file-size limit) leaves
/// its own files, summary.json marked incomplete with the reason.
#[test]
fn a_run_that_fails_part_way_marks_its_summary_incomplete() {
    let dir = out_dir("fail-mid");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, common::TWO_SPHERES.replace("every = 100", "every = 1")).unwrap();
    let out = Command::new("sh")
        .args(["-c", "trap '' XFSZ; ulimit -f 4; exec \"$0\" \"$@\"", env!("CARGO_BIN_EXE_granalign"), "run"])
        .arg(&scene)
        .arg("--out")
        .arg(dir.join("out"))
        .arg("--quiet")
        .env_remove(checkpoint::STOP_AFTER_ENV)
        .output()
        .unwrap();
    let s = summary(&dir.join("out"));
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(s["complete"], false);
    assert!(s["reason"].as_str().unwrap().contains("trajectory.csv"), "{s}");
}

/// The test hook through the command line: exit 130, like SIGINT.
#[test]
fn the_stop_hook_exits_like_sigint() {
    let dir = out_dir("hook");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, common::TWO_SPHERES).unwrap();
    let out = granalign().env(checkpoint::STOP_AFTER_ENV, "250").arg("run").arg(&scene).arg("--out").arg(dir.join("out")).output().unwrap();
    let bad = granalign().env(checkpoint::STOP_AFTER_ENV, "soon").arg("run").arg(&scene).arg("--out").arg(dir.join("out2")).output().unwrap();
    let s = summary(&dir.join("out"));
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(s["step"], 250);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains(checkpoint::STOP_AFTER_ENV));
}

/// Start `granalign run` of the tiny shear cell into `dir` and wait until it holds the lock (its
/// signal handlers are installed by then); it is then preparing its cell for about a second.
fn run_preparing(dir: &Path) -> std::process::Child {
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, tiny_shear()).unwrap();
    let child = granalign().arg("run").arg(&scene).arg("--out").arg(dir).arg("--quiet").stderr(std::process::Stdio::piped()).spawn().unwrap();
    wait_for_lock(dir, &child);
    child
}

/// Wait until `child` holds the lock of `dir` (it names itself in the lock file).
fn wait_for_lock(dir: &Path, child: &std::process::Child) {
    let t0 = Instant::now();
    while !std::fs::read_to_string(dir.join(".granalign.lock")).unwrap_or_default().contains(&format!("process {}", child.id())) {
        assert!(t0.elapsed() < Duration::from_secs(60), "the run did not take the lock");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A SIGINT during the preparation stops the run once the cell is prepared, at its first
/// checkpoint (the start of shear); a second SIGINT ends it at once, with no checkpoint, the
/// earlier results left as they were.
#[test]
fn a_signal_during_the_preparation_stops_at_the_start_of_shear() {
    let dir = out_dir("prep-once");
    std::fs::create_dir_all(&dir).unwrap();
    let child = run_preparing(&dir);
    kill(&child, "INT");
    let out = child.wait_with_output().unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{e}");
    let s = summary(&dir);
    let step = s["step"].as_u64().unwrap();
    let rows = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap().lines().count() - 1;
    std::fs::remove_dir_all(&dir).ok();
    assert!((3000..5000).contains(&step) && rows <= 1, "stopped at step {step} after {rows} rows: {e}");

    let dir = out_dir("prep-twice");
    run_plain_with(&Scene::from_toml(common::TWO_SPHERES).unwrap(), &dir, &RunOptions::new(true)).unwrap();
    let earlier = outputs(&dir);
    let child = run_preparing(&dir);
    kill(&child, "INT");
    std::thread::sleep(Duration::from_millis(50));
    kill(&child, "INT");
    let out = child.wait_with_output().unwrap();
    let after = outputs(&dir);
    let ckpt = checkpoint::newest_checkpoint(&dir.join("checkpoint"));
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(ckpt.is_none(), "a second signal should end the preparation at once, not at a checkpoint");
    assert_same(&earlier, &after, "a run ended during its preparation");
}
