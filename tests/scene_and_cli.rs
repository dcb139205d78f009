//! Scene files and the command line: clear errors for bad input, the plain-run outputs, and a
//! serialised state that resumes bit for bit.
use granalign::scenarios::scene::Scene;
use std::path::Path;
use std::process::Command;

use common::TWO_SPHERES;
mod common;

fn build_err(text: &str) -> String {
    match Scene::from_toml(text).and_then(|s| s.build().map(|_| ())) {
        Ok(()) => panic!("scene should have been refused"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_scenes_are_refused_with_the_field_and_the_limit() {
    let e = build_err(&TWO_SPHERES.replace("[output]", "[output]\nevry = 3"));
    assert!(e.contains("evry"), "unknown key not named: {e}");
    let e = build_err(&TWO_SPHERES.replacen("radius = 7.5e-4", "radius = -7.5e-4", 1));
    assert!(e.contains("particle[0].radius") && e.contains("must lie in [1e-6, 1e1] m"), "{e}");
    let e = build_err(&TWO_SPHERES.replace("steps = 1000", "steps = 1000\ndt = 1e-4"));
    assert!(e.contains("time.dt") && e.contains("stability limit"), "{e}");
    let e = build_err(&TWO_SPHERES.replace("law = \"paper\"", "law = \"paper\"\nmu = -1.0"));
    assert!(e.contains("contact.mu"), "{e}");
    let e = build_err(&TWO_SPHERES.replace("law = \"paper\"", "law = \"paper\"\nrestitution = 0.5"));
    assert!(e.contains("contact.restitution") && e.contains("paper"), "{e}");
    let e = build_err(&TWO_SPHERES.replace("hi = [0.01, 0.01, 0.01]", "hi = [0.01, -0.02, 0.01]"));
    assert!(e.contains("domain.hi[1]"), "{e}");
    let e = build_err(&TWO_SPHERES.replace("x = [8.0e-4, 0.0, 0.0]", "x = [8.0e-4, nan, 0.0]"));
    assert!(e.contains("particle[1].x"), "{e}");
    let e = build_err("[domain]\nlo = [0, 0, 0]\n");
    assert!(e.contains("hi") || e.contains("time"), "missing tables not named: {e}");
    // The quick preset without its wall keys, so that each can be set once below.
    let shear: String = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/presets/quick-rods-0.6.toml")).unwrap().lines().filter(|l| !l.starts_with("wall_")).map(|l| format!("{l}\n")).collect();
    let scene = Scene::from_toml(&shear.replace("shape_ratio = 0.6", "shape_ratio = 1.3")).unwrap();
    let e = granalign::scenarios::shear_run::run_shear(&scene, &std::env::temp_dir().join("granalign-never"), true).err().unwrap().to_string();
    assert!(e.contains("shear.shape_ratio") && e.contains("[-0.8, 0.8]"), "{e}");
    // Wall grids: too wide a pitch lets grain spheres through (limit sqrt 2 for d_w = d).
    for (key, bad, limit) in [("wall_spacing", "1.5", "1.4142"), ("wall_spacing", "0.9", "[1,"), ("wall_jitter", "0.6", "[0, 0.5]")] {
        let scene = Scene::from_toml(&shear.replace("seed = 1", &format!("seed = 1\n{key} = {bad}"))).unwrap();
        let e = granalign::scenarios::shear_run::run_shear(&scene, &std::env::temp_dir().join("granalign-never"), true).err().unwrap().to_string();
        assert!(e.contains(&format!("shear.{key}")) && e.contains(limit), "{key} = {bad}: {e}");
    }
    // The shear path checks the skin and the density itself (a negative skin listed no contact
    // and the grains passed through each other; a zero density was blamed on shear.shape_ratio).
    for (line, bad, field, limit) in [
        ("skin = 2e-4", "skin = -1e-4", "neighbor.skin = -0.0001", "positive"),
        ("skin = 2e-4", "skin = 0", "neighbor.skin = 0", "positive"),
        ("density = 2500.0", "density = 0", "material.density = 0", "must lie in [1e0, 1e5] kg/m^3"),
    ] {
        assert!(shear.contains(line), "the preset has no line {line}");
        let scene = Scene::from_toml(&shear.replace(line, bad)).unwrap();
        let e = granalign::scenarios::shear_run::run_shear(&scene, &std::env::temp_dir().join("granalign-never"), true).err().unwrap().to_string();
        assert!(e.contains(field) && e.contains(limit), "{bad}: {e}");
    }
    // A gravity in a shear scene would be ignored (the cell builder makes the box): refused.
    let scene = Scene::from_toml(&format!("{shear}\n[domain]\ngravity = [0.0, 0.0, -9.81]\n")).unwrap();
    let e = granalign::scenarios::shear_run::run_shear(&scene, &std::env::temp_dir().join("granalign-never"), true).err().unwrap().to_string();
    assert!(e.contains("domain.gravity") && e.contains("without gravity"), "{e}");
    let e = Scene::from_toml(&shear.replace("seed = 1", "seed = 1\ngrain_order = \"random\"")).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("grain_order") || e.contains("lattice"), "an unknown grain_order must be refused: {e}");
}

#[test]
fn run_writes_the_trajectory_and_summary_and_fails_cleanly() {
    let dir = std::env::temp_dir().join(format!("granalign-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("two.toml");
    std::fs::write(&scene, TWO_SPHERES).unwrap();
    let out = dir.join("out");
    let st = Command::new(env!("CARGO_BIN_EXE_granalign")).args(["run"]).arg(&scene).arg("--out").arg(&out).arg("--quiet").status().unwrap();
    assert!(st.success());
    let traj = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let mut lines = traj.lines();
    assert_eq!(lines.next().unwrap(), "step,time,id,x,y,z,vx,vy,vz,wx,wy,wz,qw,qx,qy,qz");
    // 11 output steps (0, 100, ..., 1000) of 2 particles.
    assert_eq!(lines.clone().count(), 22);
    let last: Vec<f64> = traj.lines().last().unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!(last[0], 1000.0);
    assert!(last[6] > 0.0, "particle 1 should have bounced back (+x): vx = {}", last[6]);
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"], 1000);
    assert!(summary["kinetic_energy_end"].as_f64().unwrap() < summary["kinetic_energy_start"].as_f64().unwrap());
    // Malformed input: exit status 2 (bad input), a message naming the problem, no panic.
    std::fs::write(&scene, "[domain\nlo = 3").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_granalign")).args(["run"]).arg(&scene).arg("--out").arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("error") && err.contains("two.toml") && !err.contains("panicked"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_serialised_state_resumes_bit_for_bit() {
    // Two rods with friction colliding off-centre: history, spin and the neighbour list matter.
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/cases/two_rods.toml")).unwrap();
    let scene = Scene::from_toml(&text).unwrap();
    let (mut a, _) = scene.build().unwrap();
    let (mut b, _) = scene.build().unwrap();
    a.setup().unwrap();
    b.setup().unwrap();
    a.run(1500).unwrap();
    b.run(700).unwrap();
    assert!(b.touching().0 > 0, "the rods should be touching at the checkpoint");
    let json = serde_json::to_string(&b).unwrap();
    let mut c: granalign::engine::Simulation = serde_json::from_str(&json).unwrap();
    c.run(800).unwrap();
    assert_eq!(serde_json::to_string(&a).unwrap(), serde_json::to_string(&c).unwrap());
}

#[test]
fn the_model_subcommands_are_mounted() {
    let o = Command::new(env!("CARGO_BIN_EXE_granalign")).args(["model", "steady", "--rg", "0.6", "--json"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let lib = granalign::model::steady_shear(1.0, &granalign::model::Params::from_rg(0.6).unwrap()).unwrap();
    assert!((v["zeta"].as_f64().unwrap() - granalign::model::invariants(&lib.a).zeta).abs() < 1e-12);
    let o = Command::new(env!("CARGO_BIN_EXE_granalign")).args(["model", "steady", "--rg", "1.5"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "a parameter out of range is bad input");
    assert!(String::from_utf8_lossy(&o.stderr).contains("rg"));
}

#[test]
fn bench_refuses_scenes_it_cannot_run_with_the_field() {
    let val = granalign::scenarios::validate::validation_dir().unwrap();
    let bench = |scene: &Path| {
        let o = Command::new(env!("CARGO_BIN_EXE_granalign")).args(["bench", "--quick", "--scene"]).arg(scene).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "a scene bench cannot run is bad input: {}", String::from_utf8_lossy(&o.stdout));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    // Not a shear scene.
    let e = bench(&val.join("cases/head_on.toml"));
    assert!(e.contains("shear:") && e.contains("[shear]"), "{e}");
    // A shear scene whose step is chosen by granalign: LIGGGHTS needs the same explicit step.
    let d = std::env::temp_dir().join(format!("granalign-bench-scene-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let text = std::fs::read_to_string(val.join("cases/paper_rods_liggghts.toml")).unwrap();
    let no_dt: String = text.lines().filter(|l| !l.starts_with("dt =")).map(|l| format!("{l}\n")).collect();
    std::fs::write(d.join("no_dt.toml"), no_dt).unwrap();
    let e = bench(&d.join("no_dt.toml"));
    assert!(e.contains("time.dt"), "{e}");
    let _ = std::fs::remove_dir_all(&d);
    // Impossible counts: named, with the limit, before any work (no NaN rate, no silent repeat).
    for (flag, field) in [("--steps", "--steps: a run needs at least 1 step"), ("--repeats", "--repeats: at least 1 repeat")] {
        let o = Command::new(env!("CARGO_BIN_EXE_granalign")).args(["bench", "--quick", flag, "0"]).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{flag} 0 is bad input: {}", String::from_utf8_lossy(&o.stdout));
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains(field), "{flag} 0: {e}");
    }
}

/// `bench --json` (granalign only, the quick cell, 20 steps): the fields, each run's rate
/// from its own wall time, the speed-up from the two medians, and the machine's own two-thread
/// speed-ups (arithmetic and streaming) on the 2-thread run only, each equal to the report's
/// (one repeat) and no more than two threads can give (2, plus the timing's scatter).
#[test]
fn bench_json_reports_rates_speed_up_and_the_machines_own() {
    let o = Command::new(env!("CARGO_BIN_EXE_granalign")).args(["bench", "--quick", "--json", "--steps", "20"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2, "one granalign run per thread count without LIGGGHTS");
    let rate = |t: u64| {
        let r = runs.iter().find(|r| r["engine"] == "granalign" && r["threads"] == t).unwrap();
        let (n, steps, wall) = (r["spheres"].as_f64().unwrap(), r["steps"].as_f64().unwrap(), r["wall_s"].as_f64().unwrap());
        assert_eq!(steps, 20.0);
        assert!(n > 1000.0 && wall > 0.0, "{r}");
        let s = r["sphere_steps_per_s"].as_f64().unwrap();
        assert!((s - n * steps / wall).abs() <= 1e-9 * s, "{r}");
        (s, ["machine_speedup_2", "machine_stream_speedup_2"].map(|k| r.get(k).and_then(|m| m.as_f64())))
    };
    let ((g1, m1), (g2, m2)) = (rate(1), rate(2));
    assert!((v["speedup_2"].as_f64().unwrap() - g2 / g1).abs() < 1e-12);
    for (k, key) in ["machine_speedup_2", "machine_stream_speedup_2"].iter().enumerate() {
        assert!(m1[k].is_none(), "{key}: the machine's speed-up is measured before 2-thread runs only");
        let m = m2[k].unwrap_or_else(|| panic!("the 2-thread run carries {key}"));
        assert!(m > 0.0 && m <= 2.5, "{key} {m}");
        assert_eq!(v[*key].as_f64(), Some(m), "{key}");
    }
    assert!(v["ratio_1"].is_null() && v["ratio_2"].is_null());
}

/// The engine stores grains in spatial order (engine/src/order.rs); VTK frames list them in scene
/// order whatever the storage order, as the trajectory does: the two rods of `two_rods` given
/// top one first are stored bottom one first after the first sort, and frame and trajectory
/// still agree grain by grain, and `body_id` is the clump's place in the scene.
#[test]
fn vtk_frames_list_grains_in_scene_order_after_a_sort() {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/cases/two_rods.toml")).unwrap();
    let mut scene = Scene::from_toml(&text).unwrap();
    scene.particles.reverse();
    scene.particles[0].x[2] = 4e-3;
    scene.time.steps = 20;
    scene.output.every = 10;
    scene.output.vtk_every = 10;
    scene.neighbor.sort_every = Some(1);
    let (mut sim, _) = scene.build().unwrap();
    sim.setup().unwrap();
    assert_eq!(sim.particles[0], granalign::engine::Particle::Body(1), "the sort should store the lower rod (scene particle 1) first");
    let dir = std::env::temp_dir().join(format!("granalign-vtk-order-{}", std::process::id()));
    granalign::scenarios::run::run_plain(&scene, &dir, true).unwrap();
    let traj = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let spheres = std::fs::read_to_string(dir.join("vtk/spheres_0000000020.vtk")).unwrap();
    let grains = std::fs::read_to_string(dir.join("vtk/grains_0000000020.vtk")).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    let rows: Vec<Vec<f64>> = traj.lines().skip(1).map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).filter(|r: &Vec<f64>| r[0] == 20.0).collect();
    assert_eq!(rows.len(), 2);
    let points: Vec<Vec<f64>> = grains.lines().skip(5).take(2).map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect()).collect();
    for (id, p) in points.iter().enumerate() {
        let row = rows.iter().find(|r| r[2] == id as f64).unwrap();
        assert_eq!(p[..], row[3..6], "grain {id}: VTK point against the trajectory");
    }
    let lines: Vec<&str> = spheres.lines().collect();
    let at = lines.iter().position(|l| l.starts_with("SCALARS body_id")).unwrap();
    let ids: Vec<i64> = lines[at + 2..at + 16].iter().map(|l| l.parse().unwrap()).collect();
    assert_eq!(ids, [[0i64; 7], [1; 7]].concat(), "body_id in scene order");
}

#[test]
fn vtk_frames_are_well_formed_legacy_polydata() {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/cases/two_rods.toml")).unwrap();
    let mut scene = Scene::from_toml(&text).unwrap();
    scene.time.steps = 20;
    scene.output.every = 0;
    scene.output.vtk_every = 10;
    let dir = std::env::temp_dir().join(format!("granalign-vtk-{}", std::process::id()));
    granalign::scenarios::run::run_plain(&scene, &dir, true).unwrap();
    let spheres = std::fs::read_to_string(dir.join("vtk/spheres_0000000020.vtk")).unwrap();
    let grains = std::fs::read_to_string(dir.join("vtk/grains_0000000020.vtk")).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    // Legacy VTK: header, POINTS n, VERTICES n 2n, POINT_DATA n with one value (or vector) per point.
    for (text, n, arrays) in [(&spheres, 14usize, vec!["SCALARS radius", "SCALARS body_id", "VECTORS orientation"]), (&grains, 2, vec!["VECTORS orientation"])] {
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "# vtk DataFile Version 3.0");
        assert_eq!(lines[2], "ASCII");
        assert_eq!(lines[3], "DATASET POLYDATA");
        assert_eq!(lines[4], format!("POINTS {n} double"));
        assert_eq!(lines[5 + n], format!("VERTICES {n} {}", 2 * n));
        assert_eq!(lines[6 + 2 * n], format!("POINT_DATA {n}"));
        for a in arrays {
            let at = lines.iter().position(|l| l.starts_with(a)).unwrap_or_else(|| panic!("{a} missing"));
            let skip = if a.starts_with("SCALARS") { 2 } else { 1 };
            let vals = &lines[at + skip..at + skip + n];
            let width = if a.starts_with("VECTORS") { 3 } else { 1 };
            assert!(vals.iter().all(|l| l.split_whitespace().count() == width && l.split_whitespace().all(|v| v.parse::<f64>().is_ok())), "{a}");
        }
        // Orientation vectors are unit vectors (the clumps' symmetry axes).
        let at = lines.iter().position(|l| l.starts_with("VECTORS orientation")).unwrap();
        for l in &lines[at + 1..at + 1 + n] {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            assert!(((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() - 1.0).abs() < 1e-12);
        }
    }
}
