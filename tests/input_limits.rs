//! Inputs a run must refuse with the field and the limit named, found by a user probe: each of
//! these once crashed, hung, wrote NaN, ran on with an impossible state or
//! blamed another field. And an undefined mu_eff (walls without load over a row) is an empty
//! field, never "NaN", and is left out of the leg's statistics rather than spoiling them.
mod common;
use granalign::scenarios::observe_shear::{read_timeseries, Row};
use granalign::scenarios::scene::Scene;
use granalign::scenarios::shear::ObserveSpec;
use granalign::scenarios::shear_run::run_shear;
use granalign::scenarios::steady::analyse_leg;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A 100-rod cell whose preparation takes a few seconds (the probe's base scene).
const SHEAR: &str = r#"
[time]
dt = 1.5e-5
[shear]
shape_ratio = 0.6
grains = 100
cell = [8.0, 8.0]
velocity = 0.38
pressure = 900.0
strain_forward = 1.0
strain_reverse = 0.5
[observe]
every = 20
profile_every = 2
block_strain = 0.1
"#;

/// The shared two-sphere scene (tests/common), 200 steps of 1 us.
fn plain() -> String {
    common::TWO_SPHERES.replace("steps = 1000", "steps = 200\ndt = 1e-6")
}

fn out_dir(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("granalign-limits-{name}-{}", std::process::id()))
}

/// `SHEAR` with `line` added under `[shear]` (or replacing the line of the same key).
fn shear_with(line: &str) -> String {
    let key = line.split('=').next().unwrap().trim();
    let mut replaced = false;
    let mut out: Vec<String> = SHEAR
        .lines()
        .map(|l| {
            if l.split('=').next().unwrap().trim() == key {
                replaced = true;
                line.to_string()
            } else {
                l.to_string()
            }
        })
        .collect();
    if !replaced {
        let at = out.iter().position(|l| l == "[shear]").unwrap() + 1;
        out.insert(at, line.to_string());
    }
    out.join("\n")
}

fn shear_err(text: &str, name: &str) -> String {
    let dir = out_dir(name);
    let r = run_shear(&Scene::from_toml(text).unwrap(), &dir, true);
    std::fs::remove_dir_all(&dir).ok();
    match r {
        Ok(_) => panic!("{name}: the scene ran"),
        Err(e) => e.to_string(),
    }
}

fn granalign(args: &[&str], env: &[(&str, &str)]) -> (bool, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_granalign"));
    c.args(args).env_remove("RAYON_NUM_THREADS");
    for (k, v) in env {
        c.env(k, v);
    }
    let o = c.output().unwrap();
    (o.status.success(), String::from_utf8_lossy(&o.stderr).into_owned())
}

fn write(name: &str, text: &str) -> PathBuf {
    let p = std::env::temp_dir().join(format!("granalign-limits-{name}-{}.toml", std::process::id()));
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn shear_fields_out_of_range_are_refused_before_anything_is_built() {
    for (line, field, limit) in [
        // Aborted allocating 109 GB.
        ("grains = 100000000000", "shear.grains", "10000000"),
        // Said "must lie in (-1, 1)", then the shape refused 0.99 with 0.8.
        ("shape_ratio = 0.99", "shear.shape_ratio", "[-0.8, 0.8]"),
        // Ran, and fitted the model to the "alignment" of spheres.
        ("shape_ratio = 0.0", "shear.shape_ratio = 0", "no axis"),
        // Came apart with the gap at -3.9e8 m, blamed on shear.grains.
        ("wall_mass = 1e-12", "shear.wall_mass", "a tenth of the default"),
        // 1e4/s packed past 0.74 (blamed on shear.grains); 1e9/s blew up.
        ("prep_rate = 1e4", "shear.prep_rate", "at most 6.6667e1 1/s"),
    ] {
        let e = shear_err(&shear_with(line), field);
        assert!(e.contains(field) && e.contains(limit), "{line}: {e}");
    }
    // 20 rods of the largest shape: more spheres than the memory bound.
    let many = shear_with("grains = 2000000");
    let e = shear_err(&many.replace("shape_ratio = 0.6", "shape_ratio = 0.8"), "spheres");
    assert!(e.contains("shear.grains") && e.contains("20000000"), "{e}");
}

#[test]
fn a_preparation_or_settling_far_from_the_pressure_is_refused_naming_its_field() {
    // 10 steps of compaction: no contact pressure at all (ran on, then "the core holds 0 grains").
    let e = shear_err(&shear_with("prep_max_time = 1e-5"), "prep-time");
    assert!(e.contains("shear.prep_max_time") && e.contains("did not reach shear.pressure"), "{e}");
    // 1e6 Pa on grains of 81e3 N m^-3/2: "solid fraction 1.404", then blamed on shear.grains.
    let e = shear_err(&shear_with("pressure = 1e6"), "pressure");
    assert!(e.contains("shear.pressure") && e.contains("densest packing"), "{e}");
    // A wall of 1e12 kg never takes up the load: sigma/P = 0.004 for the whole run.
    let e = shear_err(&shear_with("wall_mass = 1e12"), "heavy-wall");
    assert!(e.contains("shear.wall_mass") && e.contains("did not take up shear.pressure"), "{e}");
    // A wall speed of 1e-6 m/s: 1.3e8 rows (~100 GB), each kept in memory.
    let e = shear_err(&shear_with("velocity = 1e-6"), "slow");
    assert!(e.contains("observe.every") && e.contains("shear.velocity") && e.contains("1e6"), "{e}");
}

#[test]
fn damping_past_the_explicit_limit_is_refused() {
    // gamma_n = 20 at dt = t_c/11 sent a pair that met at 0.25 m/s apart at 2.3 m/s.
    let e = Scene::from_toml(&plain().replace("law = \"paper\"", "law = \"paper\"\ngamma_n = 20.0").replace("dt = 1e-6", "dt = 2e-5")).and_then(|s| s.build().map(|_| ())).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("contact.gamma_n") && e.contains("2 m*/gamma"), "{e}");
    // The paper's damping, and the same dt, pass: the check is not a blanket refusal.
    Scene::from_toml(&plain().replace("dt = 1e-6", "dt = 2e-5")).unwrap().build().unwrap();
    // The shear cell's step choice too (its own path: step_for_grains).
    let e = shear_err(&SHEAR.replace("[shear]", "[contact]\nlaw = \"paper\"\ngamma_t = 20.0\n[shear]"), "damped");
    assert!(e.contains("contact.gamma_t"), "{e}");
}

#[test]
fn a_deep_start_overlap_is_refused_naming_the_particles() {
    // 93% of a radius: they flew apart at 84 times their speed.
    let text = plain().replace("x = [-8.0e-4, 0.0, 0.0]", "x = [7.0e-4, 0.0, 0.0]");
    let dir = out_dir("overlap");
    let e = granalign::scenarios::run::run_plain(&Scene::from_toml(&text).unwrap(), &dir, true).err().map(|e| e.to_string()).unwrap_or_default();
    std::fs::remove_dir_all(&dir).ok();
    assert!(e.contains("particle[0]") && e.contains("particle[1]") && e.contains("0.5"), "{e}");
}

#[test]
fn a_vtk_path_that_is_a_file_is_refused_before_the_earlier_outputs_go() {
    let scene = write("vtk", &plain().replace("every = 100", "every = 100\nvtk_every = 50"));
    let dir = out_dir("vtk");
    let first = granalign(&["run", write("novtk", &plain()).to_str().unwrap(), "--out", dir.to_str().unwrap(), "--quiet"], &[]);
    assert!(first.0, "{}", first.1);
    std::fs::write(dir.join("vtk"), "a file").unwrap();
    let (ok, err) = granalign(&["run", scene.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--quiet"], &[]);
    let kept = dir.join("summary.json").exists();
    std::fs::remove_dir_all(&dir).ok();
    assert!(!ok && err.contains("output.vtk_every") && err.contains("is not a directory"), "{err}");
    assert!(kept, "the earlier run's summary.json is gone");
}

#[test]
fn thread_counts_are_whole_and_bounded() {
    use granalign::scenarios::cli::check_thread_count;
    assert!(check_thread_count(None, 2).is_ok());
    assert!(check_thread_count(Some("0"), 2).is_ok());
    assert!(check_thread_count(Some("8"), 2).is_ok());
    for bad in ["9", "10000", "abc", "-1", "1e3", ""] {
        let e = check_thread_count(Some(bad), 2).err().unwrap_or_default();
        assert!(e.contains("RAYON_NUM_THREADS"), "{bad:?}: {e}");
    }
    // The command refuses before it starts (10000 threads hung a 0-step run for over a minute).
    let (ok, err) = granalign(&["run", write("threads", &plain()).to_str().unwrap(), "--out", out_dir("threads").to_str().unwrap(), "--quiet"], &[("RAYON_NUM_THREADS", "100000")]);
    std::fs::remove_dir_all(out_dir("threads")).ok();
    assert!(!ok && err.contains("RAYON_NUM_THREADS = 100000"), "{err}");
}

/// The committed granalign quick-rods timeseries, a real leg's rows.
fn committed_rows() -> Vec<Row> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/liggghts/quick_rods");
    read_timeseries(&std::fs::read_to_string(d.join("granalign_timeseries.csv")).unwrap()).unwrap()
}

#[test]
fn an_undefined_mu_eff_is_an_empty_field_and_left_out_of_the_statistics() {
    let mut rows = committed_rows();
    assert!(rows.len() > 40 && rows.iter().all(|r| r.mu_eff.is_finite()));
    // The walls lost the load over every seventh row.
    for r in rows.iter_mut().step_by(7) {
        r.mu_eff = f64::NAN;
    }
    let mut csv = Vec::new();
    for r in &rows {
        r.write(&mut csv).unwrap();
    }
    let csv = String::from_utf8(csv).unwrap();
    assert!(!csv.to_ascii_lowercase().contains("nan"), "a NaN was written");
    assert_eq!(csv.lines().next().unwrap().split(',').nth(6), Some(""), "mu_eff is not the empty 7th field");
    let header = granalign::scenarios::observe_shear::TIMESERIES_HEADER;
    let back = read_timeseries(&format!("{header}\n{csv}")).unwrap();
    assert!(back[0].mu_eff.is_nan() && back[1].mu_eff == rows[1].mu_eff);
    // The leg's mean mu_eff is over the defined rows: finite, within their range.
    let obs = ObserveSpec { every: 1, profile_every: 1, block_strain: 0.5 };
    let leg0: Vec<&Row> = rows.iter().filter(|r| r.leg == 0).collect();
    let s = analyse_leg(&leg0, leg0[0].direction, &obs, &[], 0.0).get("mu_eff");
    let defined: Vec<f64> = leg0.iter().map(|r| r.mu_eff).filter(|m| m.is_finite()).collect();
    let (lo, hi) = defined.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &m| (a.min(m), b.max(m)));
    assert!(s.mean.is_finite() && s.mean >= lo && s.mean <= hi && s.se.is_finite(), "{s:?}");
    // A leg where it is never defined has no mu_eff (left out of summary.json), not a number.
    let none: Vec<Row> = leg0.iter().map(|r| Row { mu_eff: f64::NAN, ..(*r).clone() }).collect();
    let none: Vec<&Row> = none.iter().collect();
    assert!(analyse_leg(&none, none[0].direction, &obs, &[], 0.0).get("mu_eff").mean.is_nan());
}

#[test]
fn absurd_particle_speeds_and_sizes_are_refused_naming_the_particle() {
    let build_err = |text: String| Scene::from_toml(&text).and_then(|s| s.build().map(|_| ())).err().map(|e| e.to_string()).unwrap_or_default();
    // 1e150 m/s made a step of 3e-36 s; 1e160 an "inf" v_ref that named time.v_ref.
    for v in ["1e150", "1e160", "2e4"] {
        let e = build_err(plain().replace("v = [0.25, 0.0, 0.0]", &format!("v = [{v}, 0.0, 0.0]")));
        assert!(e.contains("particle[0].v") && e.contains("1e4"), "{v}: {e}");
    }
    // A spin whose surface speed is past the bound names w as well.
    let e = build_err(plain().replace("v = [0.25, 0.0, 0.0]", "v = [0.25, 0.0, 0.0]\nw = [1e12, 0.0, 0.0]"));
    assert!(e.contains("particle[0].w"), "{e}");
    // A sphere wider than its closed 2 cm box (radius 1e3 m launched the other to 7e8 m/s; that
    // radius is now past the bound of 10 m, tests/bad_input.rs).
    let e = build_err(plain().replacen("radius = 7.5e-4", "radius = 1.5e-2", 1));
    assert!(e.contains("particle[0].radius") && e.contains("wider than the closed box"), "{e}");
    // Gravity of 1e30 m/s^2 ran a sphere to z = 2e22 m.
    let e = build_err(plain().replace("[contact]", "gravity = [0.0, 0.0, -1e30]\n[contact]"));
    assert!(e.contains("domain.gravity") && e.contains("1e5"), "{e}");
    Scene::from_toml(&plain().replace("[contact]", "gravity = [0.0, 0.0, -9.81]\n[contact]")).unwrap().build().unwrap();
    // The speeds the scenes use pass.
    Scene::from_toml(&plain().replace("v = [0.25, 0.0, 0.0]", "v = [50.0, 0.0, 0.0]")).unwrap().build().unwrap();
}

/// Under gravity the step is checked at the speed of a fall through the box, sqrt(2 |g| h), not
/// only at the particles' start speeds: a sphere at rest in a box 1 m tall reaches 4.43 m/s,
/// whose Hertz contact time is (4.43 / 0.1)^(1/5) = 2.13 times shorter than at the 0.1 m/s floor
/// it was checked at before (a dt of 0.8 t_c/10 at the floor then passed, 1.7 times the real
/// limit).
#[test]
fn gravity_adds_the_fall_through_the_box_to_the_step_check() {
    let scene = |g: f64, time: &str| {
        format!(
            "[domain]\nlo = [-0.01, -0.01, -0.5]\nhi = [0.01, 0.01, 0.5]\ngravity = [0.0, 0.0, {g:?}]\n[contact]\nlaw = \"paper\"\n[time]\nsteps = 10\n{time}\n[output]\nevery = 10\n[[particle]]\nradius = 7.5e-4\nx = [0.0, 0.0, 0.4]\n"
        )
    };
    let build = |g: f64, time: &str| Scene::from_toml(&scene(g, time)).unwrap().build().map(|(_, c)| c).map_err(|e| e.to_string());
    let calm = build(0.0, "").unwrap();
    let fall = build(-9.81, "").unwrap();
    let v_fall = (2.0f64 * 9.81 * 1.0).sqrt();
    assert_eq!(calm.v_ref, granalign::engine::timestep::MIN_V_REF, "a sphere at rest, no gravity: the floor");
    assert!((fall.v_ref - v_fall).abs() <= 1e-12 * v_fall, "v_ref {} against sqrt(2 g h) = {v_fall}", fall.v_ref);
    // t_c ~ v_ref^(-1/5) (the chosen step follows it at the same steps per contact).
    let expect = (v_fall / calm.v_ref).powf(0.2);
    assert!((calm.t_c / fall.t_c - expect).abs() <= 1e-9 * expect, "t_c ratio {} against {expect}", calm.t_c / fall.t_c);
    assert!((calm.dt / fall.dt - expect).abs() <= 1e-9 * expect, "dt ratio {}", calm.dt / fall.dt);
    // A dt between the two limits: accepted without gravity, refused with it, naming the fall.
    let dt = format!("dt = {:e}", 0.8 * calm.t_c / 10.0);
    build(0.0, &dt).unwrap();
    let e = build(-9.81, &dt).unwrap_err();
    assert!(e.contains("past the stability limit") && e.contains("domain.gravity") && e.contains("h = 1 m"), "{e}");
    // A given v_ref below the fall's speed is refused, naming it; one above it is taken.
    let e = build(-9.81, "v_ref = 1.0").unwrap_err();
    assert!(e.contains("time.v_ref = 1 m/s") && e.contains("domain.gravity"), "{e}");
    assert_eq!(build(-9.81, "v_ref = 5.0").unwrap().v_ref, 5.0);
    // Gravity along x, across a 2 cm box: the drop is the box's extent along g.
    let sideways = Scene::from_toml(&scene(0.0, "").replace("gravity = [0.0, 0.0, 0.0]", "gravity = [-9.81, 0.0, 0.0]")).unwrap().build().unwrap().1;
    let v_side = (2.0f64 * 9.81 * 0.02).sqrt();
    assert!((sideways.v_ref - v_side).abs() <= 1e-12 * v_side, "{} against {v_side}", sideways.v_ref);
}
