//! What a run refuses or stops on instead of writing numbers that mean nothing: observation
//! settings that cannot fit the legs, a core without grains, spheres at the same point, a state
//! that blows up (the run stops at that step, never writing a NaN row), and an earlier run's
//! files left beside a new run's; and what must not change a run's numbers (its VTK frames).
use granalign::engine::glam::DVec3;
use granalign::scenarios::scene::Scene;
use granalign::scenarios::shear_run::run_shear;
mod common;
use common::tiny_shear_text;
use std::path::PathBuf;

fn out_dir(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("granalign-guard-{name}-{}", std::process::id()))
}

fn shear_err(text: &str, name: &str) -> String {
    let dir = out_dir(name);
    let e = run_shear(&Scene::from_toml(text).unwrap(), &dir, true).err().map(|e| e.to_string()).unwrap_or_default();
    std::fs::remove_dir_all(&dir).ok();
    e
}

/// A run that starts removes an earlier run's outputs (a frame it will not write again too),
/// and nothing else.
#[test]
fn the_tiny_cell_runs() {
    let dir = out_dir("ok");
    std::fs::create_dir_all(dir.join("vtk")).unwrap();
    std::fs::write(dir.join("vtk/grains_0000000007.vtk"), "old").unwrap();
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    let s = run_shear(&Scene::from_toml(&tiny_shear_text()).unwrap(), &dir, true).unwrap();
    let stale_frame = dir.join("vtk/grains_0000000007.vtk").exists();
    let kept = std::fs::read_to_string(dir.join("notes.txt")).ok();
    let written = ["summary.json", "timeseries.csv", "profile.csv"].map(|f| dir.join(f).exists());
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(s.legs.len(), 2);
    assert!(!stale_frame, "an earlier run's frame survived a new run");
    assert_eq!(kept.as_deref(), Some("mine"), "a file granalign did not write was touched");
    assert_eq!(written, [true; 3]);
}

#[test]
fn observation_settings_must_fit_the_legs() {
    let tiny = tiny_shear_text();
    // A row longer than a tenth of the shortest leg (3000 steps here are ~0.6 strain; the leg
    // ran 0.64 strain against 0.3 before, and 1e8 steps never ended it).
    let e = shear_err(&tiny.replace("every = 20", "every = 3000"), "every");
    assert!(e.contains("observe.every = 3000") && e.contains("shear.strain_reverse") && e.contains("at most"), "{e}");
    // A block shorter than one row (1e-9 strain hung the blocking analysis).
    let e = shear_err(&tiny.replace("block_strain = 0.05", "block_strain = 1e-9"), "block-short");
    assert!(e.contains("observe.block_strain") && e.contains("one row"), "{e}");
    // A profile window longer than a leg never completes (profile.csv had only its header).
    let e = shear_err(&tiny.replace("profile_every = 3", "profile_every = 100000"), "profile");
    assert!(e.contains("observe.profile_every = 100000") && e.contains("at most"), "{e}");
}

/// A block longer than the legs leaves them without standard errors: the run still writes its
/// rows and summary, but reports no fit (before, every se was null and the fit weighed the legs
/// with a 1e-6 floor: "lambda = -0.0723 [-0.0723, -0.0723]").
#[test]
fn legs_without_standard_errors_get_no_fit() {
    let dir = out_dir("block-long");
    let s = run_shear(&Scene::from_toml(&tiny_shear_text().replace("block_strain = 0.05", "block_strain = 100.0")).unwrap(), &dir, true).unwrap();
    let json = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    // A standard error that could not be estimated is left out (it was written as null).
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let a11 = &v["legs"][0]["A11"];
    assert!(a11["mean"].is_f64() && a11.get("se").is_none(), "{a11}");
    assert!(!json.contains("\"se\": null"), "a null standard error in summary.json");
    assert!(s.model.fit.is_none(), "a fit without standard errors");
    let why = s.model.fit_error.clone().unwrap_or_default();
    assert!(why.contains("standard error") && why.contains("observe.block_strain"), "{why}");
}

#[test]
fn an_empty_core_stops_the_run() {
    // The gap here is about 19 mm: an exclusion of 9.4 mm at each wall leaves no core (the run
    // wrote a NaN row and failed with the model's "invalid a0 trace = 0").
    let tiny = tiny_shear_text();
    let dir = out_dir("core");
    std::fs::create_dir_all(&dir).unwrap();
    // A refused scene leaves an earlier run's outputs as they were (they were removed before
    // the checks, leaving an empty directory).
    std::fs::write(dir.join("summary.json"), "{}").unwrap();
    std::fs::create_dir_all(dir.join("vtk")).unwrap();
    std::fs::write(dir.join("vtk/grains_0000000100.vtk"), "old").unwrap();
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    let scene = Scene::from_toml(&tiny.replace("seed = 1", "seed = 1\ncore_exclusion = 0.0094")).unwrap();
    let e = run_shear(&scene, &dir, true).err().map(|e| e.to_string()).unwrap_or_default();
    let summary = std::fs::read_to_string(dir.join("summary.json")).ok();
    let frame = std::fs::read_to_string(dir.join("vtk/grains_0000000100.vtk")).ok();
    let kept = std::fs::read_to_string(dir.join("notes.txt")).ok();
    let rows = dir.join("timeseries.csv").exists();
    std::fs::remove_dir_all(&dir).ok();
    assert!(e.contains("core") && e.contains("shear.core_exclusion") && e.contains("shear.grains"), "{e}");
    assert_eq!((summary.as_deref(), frame.as_deref()), (Some("{}"), Some("old")), "a refused scene removed an earlier run's outputs");
    assert_eq!(kept.as_deref(), Some("mine"), "a file granalign did not write was touched");
    assert!(!rows, "a refused scene wrote a timeseries");
}

/// `common::TWO_SPHERES` in a periodic box.
fn two_spheres() -> String {
    common::TWO_SPHERES.replace("hi = [0.01, 0.01, 0.01]", "hi = [0.01, 0.01, 0.01]\nperiodic = [true, true, true]")
}

#[test]
fn coincident_spheres_are_refused_before_the_first_step() {
    // Both at the same point: e_n = 0/0, every row of the trajectory was NaN from step 10 and the
    // run blamed the time step after its last step.
    let scene = Scene::from_toml(&two_spheres().replace("x = [8.0e-4, 0.0, 0.0]", "x = [-8.0e-4, 0.0, 0.0]")).unwrap();
    let dir = out_dir("coincident");
    let e = granalign::scenarios::run::run_plain(&scene, &dir, true).err().map(|e| e.to_string()).unwrap_or_default();
    let traj = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap_or_default();
    std::fs::remove_dir_all(&dir).ok();
    assert!(e.contains("particle[0]") && e.contains("particle[1]") && e.contains("same point"), "{e}");
    assert!(!traj.to_lowercase().contains("nan"), "{traj}");
    // One period apart is the same point too (minimum image).
    let scene = Scene::from_toml(&two_spheres().replace("x = [8.0e-4, 0.0, 0.0]", "x = [-8.0e-4, 0.01, 0.0]").replace("x = [-8.0e-4, 0.0, 0.0]", "x = [-8.0e-4, -0.01, 0.0]")).unwrap();
    let e = granalign::scenarios::run::run_plain(&scene, &dir, true).err().map(|e| e.to_string()).unwrap_or_default();
    std::fs::remove_dir_all(&dir).ok();
    assert!(e.contains("same point"), "{e}");
}

#[test]
fn a_state_that_blows_up_stops_the_run_at_that_step() {
    // A NaN velocity stands for a blow-up: the next drift makes the position NaN, and the
    // rebuild test (NaN is never within the skin) sends it to the list build, which refuses it.
    // Before, NaN failed every `>` test, no rebuild came, and the run went to its end.
    let scene = Scene::from_toml(&two_spheres()).unwrap();
    let (mut sim, _) = scene.build().unwrap();
    sim.setup().unwrap();
    sim.run(5).unwrap();
    sim.spheres.v[1] = DVec3::new(f64::NAN, 0.0, 0.0);
    let e = sim.run(100).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("non-finite position"), "{e}");
    assert_eq!(sim.step, 5, "the run should stop in the first step after the blow-up");
    // The same on a team of threads (bodies drift in lanes there).
    let mut cell = common::sheared_quick_cell(123, granalign::engine::integrate::RotationScheme::NoSquish, granalign::scenarios::shear::GrainOrder::Lattice);
    cell.run(20).unwrap();
    let at = cell.step;
    cell.bodies.v[40] = DVec3::new(0.0, f64::NAN, 0.0);
    let e = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap().install(|| cell.run(200)).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("non-finite position"), "{e}");
    assert!(cell.step <= at + 1, "the team ran on from step {at} to {}", cell.step);
}

#[test]
fn a_failed_write_names_the_file() {
    // `vtk` is a file here, so the frames' directory cannot be made; before, a write failure
    // named only the output directory.
    let mut scene = Scene::from_toml(&two_spheres()).unwrap();
    scene.output.vtk_every = 10;
    let dir = out_dir("write");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("vtk"), "not a directory").unwrap();
    let e = granalign::scenarios::run::run_plain(&scene, &dir, true).err().map(|e| e.to_string()).unwrap_or_default();
    std::fs::remove_dir_all(&dir).ok();
    assert!(e.contains("VTK") && e.contains(&dir.join("vtk").display().to_string()), "{e}");
}

#[test]
fn a_failed_trajectory_write_names_the_trajectory() {
    // The trajectory's write errors were reported as "writing a VTK frame". A file-size limit
    // (RLIMIT_FSIZE, with SIGXFSZ ignored so that the write fails with EFBIG instead of
    // killing the process) makes the trajectory's first buffer flush fail mid-run.
    let dir = out_dir("fsize");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("scene.toml");
    // A row every step: ~1000 rows, far past the limit.
    std::fs::write(&scene, two_spheres().replace("every = 100", "every = 1")).unwrap();
    let out = std::process::Command::new("sh")
        .args(["-c", "trap '' XFSZ; ulimit -f 4; exec \"$0\" \"$@\"", env!("CARGO_BIN_EXE_granalign"), "run"])
        .arg(&scene)
        .arg("--out")
        .arg(dir.join("out"))
        .arg("--quiet")
        .output()
        .unwrap();
    std::fs::remove_dir_all(&dir).ok();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "the run went through under a 2-4 KB file-size limit: {e}");
    assert!(e.contains("trajectory.csv") && !e.contains("VTK"), "{e}");
}

/// A refused plain scene (checks that need the built state: coincident spheres, a periodic box
/// too short for the list) leaves an earlier run's outputs as they were; they were removed
/// first and a header-only trajectory.csv was left.
#[test]
fn a_refused_plain_scene_keeps_the_earlier_outputs() {
    let dir = out_dir("plain-keep");
    granalign::scenarios::run::run_plain(&Scene::from_toml(&two_spheres()).unwrap(), &dir, true).unwrap();
    let before = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let coincident = two_spheres().replace("x = [8.0e-4, 0.0, 0.0]", "x = [-8.0e-4, 0.0, 0.0]");
    let short_box = common::TWO_SPHERES.replace("hi = [0.01, 0.01, 0.01]", "hi = [0.01, 0.01, 0.01]\nperiodic = [false, false, true]").replace("lo = [-0.01, -0.01, -0.01]", "lo = [-0.01, -0.01, -0.0005]").replace("hi = [0.01, 0.01, 0.01]", "hi = [0.01, 0.01, 0.0005]");
    let mut errors = Vec::new();
    for text in [coincident, short_box] {
        errors.push(granalign::scenarios::run::run_plain(&Scene::from_toml(&text).unwrap(), &dir, true).err().map(|e| e.to_string()).unwrap_or_default());
    }
    let after = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap_or_default();
    let summary = dir.join("summary.json").exists();
    std::fs::remove_dir_all(&dir).ok();
    assert!(errors[0].contains("same point"), "{}", errors[0]);
    assert!(errors[1].contains("periodic length along z"), "{}", errors[1]);
    assert!(after == before && summary, "a refused scene changed the earlier run's outputs");
}

#[test]
fn an_out_path_that_is_a_file_is_named() {
    let file = out_dir("out-file");
    std::fs::write(&file, "mine").unwrap();
    let e = granalign::scenarios::run::run_plain(&Scene::from_toml(&two_spheres()).unwrap(), &file, true).err().map(|e| e.to_string()).unwrap_or_default();
    let kept = std::fs::read_to_string(&file).ok();
    std::fs::remove_file(&file).ok();
    assert!(e.contains("--out") && e.contains("not a directory"), "{e}");
    assert_eq!(kept.as_deref(), Some("mine"));
}

/// A shear run looks at the whole state only for its VTK frames; between them a team ends each
/// step and starts the next in one pass (`Simulation::run_watching`), at the frames in two. The
/// numbers must not depend on that: the tiny cell (80 rods, enough spheres for a team) writes the
/// same timeseries.csv and profile.csv, byte for byte, with frames every 37 steps and without.
#[test]
fn vtk_frames_change_no_number_of_a_shear_run() {
    let text = tiny_shear_text().replace("grains = 60", "grains = 80");
    let run = |vtk_every: u64| {
        let dir = out_dir(&format!("vtk-{vtk_every}"));
        let scene = Scene::from_toml(&format!("{text}\n[output]\nvtk_every = {vtk_every}\n")).unwrap();
        let s = run_shear(&scene, &dir, true).unwrap();
        let read = |f: &str| std::fs::read(dir.join(f)).unwrap();
        let (rows, profile) = (read("timeseries.csv"), read("profile.csv"));
        let frames = std::fs::read_dir(dir.join("vtk")).map(|d| d.count()).unwrap_or(0);
        std::fs::remove_dir_all(&dir).ok();
        (s.grains * s.spheres_per_grain, rows, profile, frames)
    };
    let (spheres, rows, profile, frames) = run(0);
    let (_, rows_vtk, profile_vtk, frames_vtk) = run(37);
    assert!(spheres >= granalign::engine::step::TEAM_MIN_SPHERES, "{spheres} grain spheres: too few for a team");
    assert_eq!(frames, 0);
    assert!(frames_vtk > 10, "only {frames_vtk} frame files");
    assert!(rows.len() > 1000, "a timeseries of {} bytes", rows.len());
    assert!(rows == rows_vtk, "timeseries.csv differs with VTK frames");
    assert!(profile == profile_vtk, "profile.csv differs with VTK frames");
}
