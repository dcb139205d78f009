//! The step rule's tangential limit, the bounds on mu and k_t/k_n, the guards that stop a run
//! that stopped being physical (naming the step, the particle and the cause, exit 3), and the
//! stability map's command.
use granalign::engine::glam::DVec3;
use granalign::scenarios::error::RunError;
use granalign::scenarios::guard::{Guard, MAX_OVERLAP};
use granalign::scenarios::scene::Scene;
use granalign::scenarios::stress;
use std::path::{Path, PathBuf};

mod common;

fn out_dir(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("granalign-stability-{name}-{}", std::process::id()))
}

/// `granalign run` of `text`: (exit code, stderr, trajectory.csv).
fn run_cli(name: &str, text: &str) -> (i32, String, String) {
    let dir = out_dir(name);
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_granalign")).arg("run").arg(&scene).arg("--out").arg(dir.join("out")).arg("--quiet").output().unwrap();
    let traj = std::fs::read_to_string(dir.join("out/trajectory.csv")).unwrap_or_default();
    std::fs::remove_dir_all(&dir).ok();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned(), traj)
}

/// Two paper-grain spheres meeting obliquely (impact parameter one radius) at 2 m/s relative.
fn oblique(contact: &str, time: &str) -> String {
    format!(
        r#"
[domain]
lo = [-0.01, -0.01, -0.01]
hi = [0.01, 0.01, 0.01]
[material]
density = 2500.0
[contact]
law = "paper"
gamma_n = 0.0
gamma_t = 0.0
{contact}
[time]
steps = 400
{time}
[output]
every = 1
[[particle]]
radius = 7.5e-4
x = [-7.0e-4, -3.75e-4, 0.0]
v = [1.0, 0.0, 0.0]
[[particle]]
radius = 7.5e-4
x = [7.0e-4, 3.75e-4, 0.0]
v = [-1.0, 0.0, 0.0]
"#
    )
}

/// Kinetic energy (J) of the two spheres of `oblique` in the last trajectory row pair.
fn last_energy(traj: &str) -> f64 {
    let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * 7.5e-4f64.powi(3);
    let i = 0.4 * m * 7.5e-4f64.powi(2);
    let rows: Vec<Vec<f64>> = traj.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    rows[rows.len() - 2..].iter().map(|r| 0.5 * m * (r[6] * r[6] + r[7] * r[7] + r[8] * r[8]) + 0.5 * i * (r[9] * r[9] + r[10] * r[10] + r[11] * r[11])).sum()
}

/// The defect: with k_t = 1000 k_n and no slip, the step chosen from k_n alone (t_c/50) lets the
/// oblique pair leave with many times its energy. The raw impact reproduces it; the rule's step
/// (its tangential limit) keeps the energy; and the scene bounds refuse such k_t and mu.
#[test]
fn a_stiff_tangential_spring_is_refused_or_stable() {
    let raw = stress::impact_point(1.0 / 50.0, 1.0, 1000.0, 1e3, 2500.0, 81e3);
    assert!(raw.energy_ratio > 1.1 && !raw.physical(), "the raw impact at t_c/50 with k_t = 1000 k_n did not gain energy: {raw:?}");
    // The rule's step for the same pair: the tangential limit binds.
    let law = granalign::engine::contact::LawSpec {
        stiffness: granalign::engine::contact::StiffnessSpec::Paper(granalign::engine::contact::PaperHertz { kn: 81e3, kt: 81e6, gamma_n: 0.0, gamma_t: 0.0 }),
        mu: 1e3,
        ..Default::default()
    };
    let m = 2500.0 * std::f64::consts::PI / 6.0 * 1.5e-3f64.powi(3);
    let c = granalign::engine::timestep::choose(&law, 0.5 * m, 81e3, 3.75e-4, 1.0, None, 50.0).unwrap();
    assert!(c.tangential_binds && (c.tangential_phase - granalign::engine::timestep::MAX_TANGENTIAL_PHASE).abs() < 1e-12, "{c:?}");
    let ruled = stress::impact_point(c.dt / c.t_c, 1.0, 1000.0, 1e3, 2500.0, 81e3);
    assert!(ruled.energy_ratio <= stress::MAX_ENERGY_RATIO && ruled.physical(), "at the rule's step: {ruled:?}");
    // The scene bounds name the field and the limit (exit 2).
    let (code, e, _) = run_cli("kt", &oblique("kt = 8.1e7\nmu = 0.5", ""));
    assert_eq!(code, 2, "{e}");
    assert!(e.contains("contact.kt") && e.contains(&format!("{}", granalign::scenarios::scene::MAX_KT_OVER_KN)), "{e}");
    let (code, e, _) = run_cli("mu", &oblique("mu = 1000.0", ""));
    assert_eq!(code, 2, "{e}");
    assert!(e.contains("contact.mu = 1000") && e.contains(&format!("{}", granalign::scenarios::scene::MAX_MU)), "{e}");
    // At the bounds (k_t = 10 k_n, mu = 10) the chosen step keeps the energy (undamped: only slip
    // and the stretch left at separation take energy away).
    let (code, e, traj) = run_cli("bounds", &oblique("kt = 8.1e5\nmu = 10.0", ""));
    assert_eq!(code, 0, "{e}");
    let m_e0 = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * 7.5e-4f64.powi(3);
    let e0 = 2.0 * 0.5 * m_e0 * 1.0;
    let e1 = last_energy(&traj);
    assert!(e1 <= e0 * stress::MAX_ENERGY_RATIO && e1 > 0.5 * e0, "energy {e0:e} -> {e1:e}");
    // An explicit step past the tangential limit is refused, naming time.dt and contact.kt.
    let (code, e, _) = run_cli("dt", &oblique("kt = 8.1e5\nmu = 10.0", "dt = 8e-6"));
    assert_eq!(code, 2, "{e}");
    assert!(e.contains("time.dt") && e.contains("contact.kt") && e.contains("tangential"), "{e}");
}

/// The step rule keeps every preset's and validation case's step as it was: all give time.dt,
/// and none is past the tangential limit.
#[test]
fn presets_and_validation_cases_stay_inside_the_tangential_limit() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut n = 0;
    for dir in ["scenarios/presets", "validation/cases"] {
        for f in std::fs::read_dir(root.join(dir)).unwrap() {
            let path = f.unwrap().path();
            let s = Scene::from_file(&path).unwrap();
            let c = match &s.shear {
                Some(spec) => granalign::scenarios::scene::step_for_grains(&s.law().unwrap(), spec.sphere_diameter, s.density().unwrap(), s.shear_v_ref(spec).unwrap(), s.time.dt, s.time.steps_per_contact).unwrap(),
                None => s.build().unwrap().1,
            };
            assert_eq!(Some(c.dt), s.time.dt, "{}", path.display());
            assert!(c.tangential_phase > 0.0 && c.tangential_phase < 0.5, "{}: omega_t dt = {}", path.display(), c.tangential_phase);
            n += 1;
        }
    }
    assert!(n >= 11, "{n} scenes");
}

/// The defect: two spheres meeting head on at 100 m/s (each) pass through each other and the run
/// ended with exit 0. The overlap guard stops it, naming both particles and the cause.
#[test]
fn a_head_on_pass_through_is_stopped() {
    let text = common::TWO_SPHERES.replace("v = [0.25, 0.0, 0.0]", "v = [100.0, 0.0, 0.0]").replace("v = [-0.25, 0.0, 0.0]", "v = [-100.0, 0.0, 0.0]").replace("every = 100", "every = 1");
    let (code, e, traj) = run_cli("head-on", &text);
    assert_eq!(code, 3, "{e}");
    assert!(e.contains("particle[0]") && e.contains("particle[1]") && e.contains("overlap"), "{e}");
    assert!(e.contains("stiffness too low for the impact speed") && e.contains("step "), "{e}");
    // The trajectory holds whole rows only, up to the stop, and no pair in it passed.
    assert!(traj.ends_with('\n') && !traj.contains("NaN"));
    let xs: Vec<(f64, f64)> = traj.lines().skip(1).map(|l| l.split(',').nth(3).unwrap().parse::<f64>().unwrap()).collect::<Vec<_>>().chunks(2).map(|c| (c[0], c[1])).collect();
    assert!(xs.iter().all(|&(a, b)| a < b), "the centres crossed in the written rows");
}

/// The defect: the shear cell at 20 m/s ran at overlaps of 0.67 radii. The overlap guard stops
/// it, naming a grain (or a wall) and the cause; the rows written before hold no NaN.
#[test]
fn a_shear_cell_at_20_m_s_is_stopped_by_the_overlap_guard() {
    let dir = out_dir("shear-20");
    let scene = Scene::from_toml(&stress::tiny_cell_text(20.0, 0.6)).unwrap();
    let r = granalign::scenarios::shear_run::run_shear(&scene, &dir, true);
    let rows = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap_or_default();
    std::fs::remove_dir_all(&dir).ok();
    let e = match r {
        Err(RunError::Guard(e)) => e,
        other => panic!("not stopped by a guard: {:?}", other.map(|s| s.legs.len())),
    };
    assert!(e.contains("overlap") && e.contains("grain ") && e.contains("step "), "{e}");
    assert!(e.contains("stiffness too low for the pressure or the wall speed"), "{e}");
    assert!(!rows.contains("NaN") && !rows.contains("inf"));
    // The rows before the stop stay below the guard's limit (max_overlap is column 10, in m).
    for l in rows.lines().skip(1) {
        let o: f64 = l.split(',').nth(9).unwrap().parse().unwrap();
        assert!(o / 7.5e-4 <= MAX_OVERLAP * 1.5, "a row at overlap {} r", o / 7.5e-4);
    }
}

/// The defect: under gravity in a periodic box a fall never ends, and the speed grew far past
/// the v_ref the step was checked at. The speed guard stops it and names the cause.
#[test]
fn gravity_in_a_periodic_box_is_stopped_by_the_speed_guard() {
    let text = common::TWO_SPHERES
        .replace("hi = [0.01, 0.01, 0.01]", "hi = [0.01, 0.01, 0.01]\nperiodic = [true, true, true]\ngravity = [0.0, 0.0, -1000.0]")
        .replace("x = [-8.0e-4, 0.0, 0.0]", "x = [-8.0e-4, 0.0, 0.005]")
        .replace("steps = 1000", "steps = 400000")
        .replace("every = 100", "every = 10000");
    let (code, e, traj) = run_cli("gravity", &text);
    assert_eq!(code, 3, "{e}");
    assert!(e.contains("speed guard") && e.contains("particle[") && e.contains("periodic axis"), "{e}");
    assert!(!traj.contains("NaN"));
}

/// A rod of two spheres with the given moments of inertia.
fn rods(inertia: &str) -> String {
    format!(
        r#"
[domain]
lo = [-0.01, -0.01, -0.01]
hi = [0.01, 0.01, 0.01]
[contact]
law = "paper"
[time]
steps = 2000
[output]
every = 1
[[template]]
name = "rod"
spheres = [[0.0, 0.0, -4.0e-4, 5.0e-4], [0.0, 0.0, 4.0e-4, 5.0e-4]]
mass = 2.0e-6
inertia = {inertia}
[[particle]]
template = "rod"
x = [-1.1e-3, 0.0, 0.0]
v = [0.3, 0.0, 0.0]
[[particle]]
template = "rod"
x = [1.1e-3, 0.2e-3, 0.0]
v = [-0.3, 0.0, 0.0]
"#
    )
}

/// The defect: extreme masses or inertias gave NaN, NaN rows reached trajectory.csv and the stop
/// named an internal sphere index. With one rod's moments at 1e-300 kg m^2 (set in the built
/// state: the scene's own bounds are the input checks'), the finite-state guard stops the run,
/// names the particle and its moments, and trajectory.csv holds whole, finite rows only.
#[test]
fn a_non_finite_state_is_stopped_before_any_nan_row() {
    let scene = Scene::from_toml(&rods("[2.0e-13, 2.0e-13, 5.0e-14]")).unwrap();
    // The scene as given runs through.
    let dir = out_dir("rods-ok");
    granalign::scenarios::run::run_plain(&scene, &dir, true).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    let (mut sim, choice) = scene.build().unwrap();
    sim.bodies.inertia[0] = DVec3::splat(1e-300);
    let dir = out_dir("rods-nan");
    let r = granalign::scenarios::run::run_plain_built(&scene, sim, choice, &dir, true);
    let traj = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap_or_default();
    std::fs::remove_dir_all(&dir).ok();
    let e = match r {
        Err(RunError::Guard(e)) => e,
        Err(other) => panic!("stopped, but not by a guard: {other}"),
        Ok(_) => panic!("ran through with moments of 1e-300"),
    };
    assert!(e.contains("particle[0]") && e.contains("non-finite") && e.contains("step ") && e.contains("1e-300"), "{e}");
    assert!(!e.contains("sphere 0 ") && !e.contains("reduce time.dt"), "{e}");
    let lower = traj.to_lowercase();
    assert!(!lower.contains("nan") && !lower.contains("inf"), "a non-finite row in trajectory.csv");
    assert!(traj.ends_with('\n') && traj.lines().skip(1).all(|l| l.split(',').count() == 16), "a half row in trajectory.csv");
    assert!(traj.lines().count() > 3, "no rows before the stop");
}

/// The energy guard in a load-free scene: a contact that creates energy (a step far past the
/// tangential limit, set in the built state) is stopped with the step named as the cause.
#[test]
fn energy_growth_in_a_load_free_scene_is_stopped() {
    let scene = Scene::from_toml(&oblique("kt = 8.1e5\nmu = 10.0", "")).unwrap();
    let (mut sim, mut choice) = scene.build().unwrap();
    // Twelve times the chosen step: omega_t dt = 8.4, t_c/4.
    sim.dt *= 12.0;
    choice.dt = sim.dt;
    let dir = out_dir("energy");
    let r = granalign::scenarios::run::run_plain_built(&scene, sim, choice, &dir, true);
    std::fs::remove_dir_all(&dir).ok();
    match r {
        Err(RunError::Guard(e)) => assert!(e.contains("energy guard") && e.contains("time step too coarse"), "{e}"),
        Err(other) => panic!("stopped, but not by a guard: {other}"),
        Ok(s) => panic!("ran through: kinetic energy {} -> {}", s.kinetic_energy_start, s.kinetic_energy_end),
    }
}

/// The guards do not fire on what granalign ships: every plain validation case runs through, and
/// each shear preset's cell (cut to few grains, its own law and step) its first few thousand steps
/// of shear, checked at the guard's cadence.
#[test]
fn the_guards_stay_quiet_on_the_presets_and_validation_cases() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for f in std::fs::read_dir(root.join("validation/cases")).unwrap() {
        let path = f.unwrap().path();
        let s = Scene::from_file(&path).unwrap();
        if s.shear.is_none() {
            let dir = out_dir("case");
            let r = granalign::scenarios::run::run_plain(&s, &dir, true);
            std::fs::remove_dir_all(&dir).ok();
            assert!(r.is_ok(), "{}: {:?}", path.display(), r.err().map(|e| e.to_string()));
        }
    }
    for (preset, grains, cell) in [("quick-rods-0.6", 60, [6.0, 6.0]), ("quick-discs--0.4", 40, [6.0, 6.0]), ("paper-rods-0.6", 60, [6.0, 6.0])] {
        let scene = Scene::from_file(&root.join(format!("scenarios/presets/{preset}.toml"))).unwrap();
        let mut spec = scene.shear.clone().unwrap();
        spec.grains = grains;
        spec.cell = cell;
        spec.prep_max_time = spec.prep_max_time.min(0.05);
        let law = scene.law().unwrap();
        let rho = scene.density().unwrap();
        let tpl = granalign::engine::shape::ClumpTemplate::from_shape_ratio(spec.shape_ratio, spec.sphere_diameter, rho).unwrap();
        let choice = granalign::scenarios::scene::step_for_grains(&law, spec.sphere_diameter, rho, scene.shear_v_ref(&spec).unwrap(), scene.time.dt, scene.time.steps_per_contact).unwrap();
        let (mut sim, _) = granalign::scenarios::shear::prepare(&spec, law, scene.rotation(), scene.skin().unwrap(), &tpl, choice.dt, |_| {}).unwrap();
        let (bottom, top) = granalign::scenarios::shear::add_walls(&mut sim, &spec, rho);
        sim.set_law(law);
        let mut guard = Guard::shear(&sim, &choice, bottom, top);
        assert!(guard.every >= 1 && guard.every as f64 <= choice.steps_per_contact, "{preset}: a check every {} steps", guard.every);
        sim.walls[top].vx = 0.5 * spec.velocity;
        sim.walls[bottom].vx = -0.5 * spec.velocity;
        let mut checks = 0;
        let mut fired = None;
        let start = sim.step;
        while sim.step < start + 3000 && fired.is_none() {
            let every = guard.start_chunk();
            sim.run_watching(100, every, |_| {}, |s| {
                if fired.is_none() && guard.due(s.step) {
                    checks += 1;
                    fired = guard.check(s).err();
                }
            })
            .unwrap();
        }
        assert!(fired.is_none(), "{preset}: {}", fired.unwrap());
        assert!(checks >= 3000 / guard.every.max(1) / 2, "{preset}: {checks} checks");
    }
}

/// The guard's overlap scan (stored image counts, asleep pairs skipped) finds the same deepest
/// pair as the scan of every listed pair at its minimum image.
#[test]
fn the_deepest_touching_pair_matches_the_full_scan() {
    let mut cell = common::sheared_quick_cell(60, granalign::engine::integrate::RotationScheme::NoSquish, granalign::scenarios::shear::GrainOrder::Lattice);
    for _ in 0..5 {
        cell.run(37).unwrap();
        let mut full: Option<(usize, usize, f64)> = None;
        granalign::engine::observe::for_touching(&cell, |_, i, j, delta| {
            let d = delta / cell.spheres.radius[i].min(cell.spheres.radius[j]);
            if full.is_none_or(|w| d > w.2) {
                full = Some((i, j, d));
            }
        });
        let fast = granalign::engine::observe::deepest_touching(&cell);
        let (a, b) = (full.unwrap(), fast.unwrap());
        assert_eq!((a.0, a.1), (b.0, b.1));
        assert!((a.2 - b.2).abs() <= 1e-9 * a.2, "{a:?} {b:?}");
    }
}

/// `granalign stress` on the impact scene alone, quick: the table has the header and a row per
/// point, the figure files are written, and the map finds both physical and unphysical points
/// where the theory puts them (velocity Verlet's normal limit omega_n dt = 2 is dt = t_c/2).
#[test]
fn the_stress_command_writes_the_map() {
    if !Path::new(granalign::scenarios::plot::FONT_PATH).exists() {
        // Without the font the command must fail with a message naming the package (exit 1).
        let dir = out_dir("stress-nofont");
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_granalign")).args(["stress", "--quick", "--impact-only", "--out"]).arg(&dir).output().unwrap();
        std::fs::remove_dir_all(&dir).ok();
        assert_eq!(out.status.code(), Some(1));
        assert!(String::from_utf8_lossy(&out.stderr).contains("fonts-dejavu-core"));
        return;
    }
    let dir = out_dir("stress");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_granalign")).args(["stress", "--quick", "--impact-only", "--out"]).arg(&dir).output().unwrap();
    let csv = std::fs::read_to_string(dir.join("stability.csv")).unwrap_or_default();
    let svg = std::fs::read_to_string(dir.join("stability.svg")).unwrap_or_default();
    let png = std::fs::read(dir.join("stability.png")).unwrap_or_default();
    std::fs::remove_dir_all(&dir).ok();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(stress::CSV_HEADER));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert!(rows.len() > 50, "{} rows", rows.len());
    let col = |name: &str| stress::CSV_HEADER.split(',').position(|c| c == name).unwrap();
    let (dt, phys, sweep) = (col("dt_over_tc"), col("physical"), col("sweep"));
    let at_half: Vec<&Vec<&str>> = rows.iter().filter(|r| r[sweep] == "dt-kt" && r[dt].parse::<f64>().unwrap() >= 0.49).collect();
    assert!(!at_half.is_empty() && at_half.iter().all(|r| r[phys] == "false"), "dt = t_c/2 stayed physical");
    assert!(rows.iter().any(|r| r[phys] == "true") && rows.iter().all(|r| r.len() == rows[0].len()));
    assert!(svg.contains("<svg") && svg.contains("k_t / k_n"));
    assert!(png.starts_with(&[0x89, b'P', b'N', b'G']) && png.len() > 10_000, "{} bytes of PNG", png.len());
}
