//! Scene input validation: every impossible or ignored value is refused before anything runs,
//! with a message that names the field and the limit (never a panic, NaN rows, a hang or a
//! silently ignored field). Each test only parses and checks scenes: no simulation runs.
use granalign::scenarios::scene::Scene;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn file(rel: &str) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap()
}

/// `text` with `line` (which must occur) replaced by `by`.
fn edit(text: &str, line: &str, by: &str) -> String {
    assert!(text.contains(line), "the scene has no line {line:?}");
    text.replacen(line, by, 1)
}

/// The error of building a plain scene (parsing included).
fn plain_err(text: &str) -> String {
    match Scene::from_toml(text).and_then(|s| s.build().map(|_| ())) {
        Ok(()) => panic!("the plain scene should have been refused"),
        Err(e) => e.to_string(),
    }
}

/// The error of starting a shear scene (parsing included): `run_shear` into a directory it never
/// creates, since every check comes before the preparation.
fn shear_err(text: &str) -> String {
    let out = std::env::temp_dir().join(format!("granalign-scene-input-never-{}", std::process::id()));
    let r: Result<(), granalign::scenarios::error::RunError> = Scene::from_toml(text).map_err(Into::into).and_then(|s| granalign::scenarios::shear_run::run_shear(&s, &out, true).map(|_| ()));
    assert!(!out.exists(), "a refused scene must not start a run");
    match r {
        Ok(()) => panic!("the shear scene should have been refused"),
        Err(e) => e.to_string(),
    }
}

fn quick_rods() -> String {
    file("scenarios/presets/quick-rods-0.6.toml")
}

/// Defect: a user-set `time.v_ref` switched the stability check off (t_c ~ v_ref^(-1/5): 1e-9
/// m/s made t_c 63 times longer, so dt = 1e-3 s passed in the quick rod cell and the run blew
/// up into NaN rows).
#[test]
fn a_tiny_v_ref_cannot_defeat_the_stability_check() {
    let e = shear_err(&edit(&quick_rods(), "dt = 1.5e-5", "dt = 1e-3\nv_ref = 1e-9"));
    assert!(e.contains("time.v_ref = 1e-9") && e.contains("at least 0.38 m/s") && e.contains("shear.velocity"), "{e}");
    // At the floor the stability check bites.
    let e = shear_err(&edit(&quick_rods(), "dt = 1.5e-5", "dt = 1e-3\nv_ref = 0.38"));
    assert!(e.contains("time.dt") && e.contains("stability limit"), "{e}");
    // A plain scene: floor at the fastest particle (0.25 m/s here).
    let two = file("validation/cases/head_on.toml");
    let e = plain_err(&edit(&two, "dt = 1e-6", "dt = 1e-6\nv_ref = 0.2"));
    assert!(e.contains("time.v_ref = 0.2") && e.contains("at least 0.25 m/s"), "{e}");
    // A spinning particle's surface counts: 0.25 m/s + 1000 rad/s x 7.5e-4 m = 1.0 m/s (the
    // floor was the centre's 0.25 m/s, so v_ref = 0.5 passed).
    let spin = edit(&two, "v = [-0.25, 0.0, 0.0]", "v = [-0.25, 0.0, 0.0]\nw = [0.0, 0.0, 1000.0]");
    let e = plain_err(&edit(&spin, "dt = 1e-6", "dt = 1e-6\nv_ref = 0.5"));
    assert!(e.contains("time.v_ref = 0.5") && e.contains("at least 1 m/s") && e.contains("|w|"), "{e}");
    // ... and a clump's reach is its farthest sphere surface (two_rods: 7 spheres of d = 1.5 mm).
    let rods = file("validation/cases/two_rods.toml");
    let (sim, _) = Scene::from_toml(&rods).unwrap().build().unwrap();
    let (first, count) = (sim.bodies.first[0] as usize, sim.bodies.count[0] as usize);
    let reach = (first..first + count).map(|s| (sim.spheres.x[s] - sim.bodies.x[0]).length() + sim.spheres.radius[s]).fold(0.0, f64::max);
    assert!(reach > 2e-3, "a rod's reach {reach}");
    // 1 m/s at the tips, on top of its centre's 0.2 m/s: floor 1.2 m/s.
    let spun = rods.replacen("[[particle]]\n", &format!("[[particle]]\nw = [0.0, {:e}, 0.0]\n", 1.0 / reach), 1);
    let e = plain_err(&spun.replacen("[time]\n", "[time]\nv_ref = 0.9\n", 1));
    assert!(e.contains("time.v_ref = 0.9") && e.contains("at least 1.2"), "{e}");
    // Slow particles: the documented floor of 0.1 m/s.
    let slow = two.replace("0.25", "0.01");
    let e = plain_err(&edit(&slow, "dt = 1e-6", "dt = 1e-6\nv_ref = 0.05"));
    assert!(e.contains("time.v_ref = 0.05") && e.contains("at least 0.1 m/s"), "{e}");
    // Other routes to the step choice (e.g. the LIGGGHTS comparison's) hit the engine's floor.
    let law = granalign::engine::contact::LawSpec::default();
    let e = granalign::scenarios::scene::step_for_grains(&law, 1.5e-3, 2500.0, 1e-9, Some(1e-3), 50.0).unwrap_err().to_string();
    assert!(e.contains("time.v_ref") && e.contains("0.1 m/s"), "{e}");
    // Allowed values still work.
    Scene::from_toml(&edit(&two, "dt = 1e-6", "dt = 1e-6\nv_ref = 0.5")).unwrap().build().unwrap();
}

/// Defect: absurd step counts ran without a word (dt = 1e-30 s, or steps_per_contact = 1e9
/// without dt, and the shear run hung), and `time.steps_per_contact` was ignored when `time.dt`
/// was given, even as nan or 0.
#[test]
fn step_counts_past_the_finest_step_and_unused_steps_per_contact_are_refused() {
    let e = shear_err(&edit(&quick_rods(), "dt = 1.5e-5", "dt = 1e-30"));
    assert!(e.contains("time.dt = 1e-30") && e.contains("t_c/1e4"), "{e}");
    let e = shear_err(&edit(&quick_rods(), "dt = 1.5e-5", "steps_per_contact = 1e9"));
    assert!(e.contains("time.steps_per_contact = 1000000000") && e.contains("[10, 1e4]"), "{e}");
    let head_on = file("validation/cases/head_on.toml");
    let e = plain_err(&edit(&head_on, "dt = 1e-6", "dt = 1e-30"));
    assert!(e.contains("time.dt = 1e-30") && e.contains("t_c/1e4"), "{e}");
    // Given beside dt, steps_per_contact would be ignored: refused, whatever its value.
    for spc in ["nan", "0", "50"] {
        let e = shear_err(&edit(&quick_rods(), "dt = 1.5e-5", &format!("dt = 1.5e-5\nsteps_per_contact = {spc}")));
        assert!(e.contains("time.steps_per_contact") && e.contains("not used when time.dt"), "{spc}: {e}");
        let e = plain_err(&edit(&head_on, "dt = 1e-6", &format!("dt = 1e-6\nsteps_per_contact = {spc}")));
        assert!(e.contains("time.steps_per_contact") && e.contains("not used when time.dt"), "{spc}: {e}");
    }
    // A scene made in code is range-checked even with dt set.
    let mut scene = Scene::from_toml(&head_on).unwrap();
    for spc in [f64::NAN, 0.0, 1e9] {
        scene.time.steps_per_contact = spc;
        let e = scene.build().err().unwrap().to_string();
        assert!(e.contains("time.steps_per_contact") && e.contains("[10, 1e4]"), "{spc}: {e}");
    }
    // The shipped steps (a few hundred per contact in the validation cases) stay accepted.
    Scene::from_toml(&head_on).unwrap().build().unwrap();
    Scene::from_toml(&edit(&head_on, "dt = 1e-6", "steps_per_contact = 1e4")).unwrap().build().unwrap();
}

/// Defect: fixed-length arrays silently dropped extra values (the toml deserializer does not
/// check that serde's array visitor used the whole array); shorter arrays were refused.
#[test]
fn arrays_of_the_wrong_length_are_refused() {
    let head_on = file("validation/cases/head_on.toml");
    let two_rods = file("validation/cases/two_rods.toml");
    let cases = [
        (edit(&head_on, "lo = [-0.01, -0.01, -0.01]", "lo = [-0.01, -0.01, -0.01, 5.0]"), "lo = ", 4, 3),
        (edit(&head_on, "hi = [0.01, 0.01, 0.01]", "hi = [0.01, 0.01, 0.01, 0.01]"), "hi = ", 4, 3),
        (edit(&head_on, "[domain]", "[domain]\nperiodic = [true, true, true, true]"), "periodic = ", 4, 3),
        (edit(&head_on, "[domain]", "[domain]\ngravity = [0.0, 0.0]"), "gravity = ", 2, 3),
        (edit(&head_on, "x = [8.0e-4, 0.0, 0.0]", "x = [8e-4, 0, 0, 9.0]"), "x = ", 4, 3),
        (edit(&head_on, "v = [-0.25, 0.0, 0.0]", "v = [-0.25, 0.0, 0.0, 1.0]"), "v = ", 4, 3),
        (edit(&head_on, "v = [-0.25, 0.0, 0.0]", "v = [-0.25, 0.0, 0.0]\nw = [0.0, 0.0, 0.0, 1.0]"), "w = ", 4, 3),
        (edit(&two_rods, "q = [1.0, 0.0, 0.0, 0.0]", "q = [1, 0, 0, 0, 7.0]"), "q = ", 5, 4),
        (edit(&two_rods, "[-2.25e-3, 0.0, 0.0, 7.5e-4]", "[-2.25e-3, 0.0, 0.0, 7.5e-4, 9.0]"), "spheres = ", 5, 4),
        (edit(&two_rods, "inertia = [5.7233781934005705e-12, 6.2122339020499139e-11, 6.2122339020499139e-11]", "inertia = [5.7233781934005705e-12, 6.2122339020499139e-11, 6.2122339020499139e-11, 1.0]"), "inertia = ", 4, 3),
        (edit(&two_rods, "axis = [1.0, 0.0, 0.0]", "axis = [1.0, 0.0, 0.0, 0.0]"), "axis = ", 4, 3),
        (edit(&quick_rods(), "cell = [12.0, 8.0]", "cell = [6.0, 6.0, 6.0]"), "cell = ", 3, 2),
        (edit(&quick_rods(), "cell = [12.0, 8.0]", "cell = [6.0]"), "cell = ", 1, 2),
    ];
    for (text, field, got, want) in cases {
        let e = Scene::from_toml(&text).err().unwrap_or_else(|| panic!("{field}: {got} values accepted")).to_string();
        assert!(e.contains(&format!("invalid length {got}, expected an array of length {want}")), "{field}: {e}");
        // The toml error quotes the offending line, which names the field.
        assert!(e.lines().any(|l| l.contains(field)), "{field}: {e}");
    }
    // The shipped files still parse.
    for t in [&head_on, &two_rods, &quick_rods()] {
        Scene::from_toml(t).unwrap();
    }
}

/// Defect: fields that were parsed and then ignored. Each is refused with the field and why
/// it does not apply.
#[test]
fn fields_that_do_not_apply_are_refused() {
    let q = quick_rods();
    let sphere_particle = "[[particle]]\nradius = 7.5e-4\nx = [0.0, 0.0, 0.0]\n";
    let template = "[[template]]\nname = \"t\"\nshape_ratio = 5.0\n";
    for (text, field, why) in [
        (edit(&q, "dt = 1.5e-5", "dt = 1.5e-5\nsteps = 1000"), "time.steps = 1000", "strain_forward"),
        (edit(&q, "dt = 1.5e-5", "dt = 1.5e-5\nsteps = 0"), "time.steps = 0", "strain_forward"),
        (format!("{q}\n[output]\nevery = 10\n"), "output.every = 10", "observe.every"),
        (format!("{q}\n[domain]\nperiodic = [true, true, false]\n"), "domain.periodic", "its own box"),
        (format!("{q}\n[domain]\nlo = [0.0, 0.0, 0.0]\n"), "domain.lo = [0.0, 0.0, 0.0]", "its own box"),
        (format!("{q}\n[domain]\nhi = [1.0, 1.0, 1.0]\n"), "domain.hi = [1.0, 1.0, 1.0]", "its own box"),
        (format!("{q}\n{sphere_particle}"), "particle[0]", "shear.shape_ratio"),
        (format!("{q}\n{template}"), "template[0] (\"t\")", "shear.shape_ratio"),
    ] {
        let e = shear_err(&text);
        assert!(e.contains(field) && e.contains("apply to a [shear] scene") && e.contains(why), "{field}: {e}");
    }
    // The trajectory's output.vtk_every does apply to shear scenes (VTK frames).
    Scene::from_toml(&format!("{q}\n[output]\nvtk_every = 0\n")).unwrap().shear_checked().unwrap();

    let head_on = file("validation/cases/head_on.toml");
    let two_rods = file("validation/cases/two_rods.toml");
    // A plain scene needs its box: each corner missing is named.
    for key in ["lo", "hi"] {
        let without: String = head_on.lines().filter(|l| !l.starts_with(&format!("{key} ="))).map(|l| format!("{l}\n")).collect();
        let e = plain_err(&without);
        assert!(e.contains(&format!("domain.{key}: missing")) && e.contains("plain scene"), "{key}: {e}");
    }
    let e = plain_err(&format!("{head_on}\n[observe]\nevery = 10\n"));
    assert!(e.contains("[observe] does not apply to a plain scene"), "{e}");
    for (v, w) in [("[1.0, 0.0, 0.0]", "[0.0, 0.0, 0.0]"), ("[0.0, 0.0, 0.0]", "[0.0, 0.0, 5.0]")] {
        let e = plain_err(&edit(&head_on, "v = [-0.25, 0.0, 0.0]", &format!("v = {v}\nw = {w}\nmotion = \"frozen\"")));
        assert!(e.contains("particle[1]") && e.contains("frozen") && e.contains("ignored"), "{e}");
    }
    Scene::from_toml(&edit(&head_on, "v = [-0.25, 0.0, 0.0]", "motion = \"frozen\"")).unwrap().build().unwrap();
    let e = plain_err(&edit(&head_on, "v = [-0.25, 0.0, 0.0]", "v = [-0.25, 0.0, 0.0]\nq = [1.0, 0.0, 0.0, 0.0]"));
    assert!(e.contains("particle[1].q does not apply to a single sphere"), "{e}");
    // Template axis: used only with explicit mass and inertia.
    let no_mass = two_rods.replacen("mass = 2.2641556429192065e-05\n", "", 1).replacen("inertia = [5.7233781934005705e-12, 6.2122339020499139e-11, 6.2122339020499139e-11]\n", "", 1);
    let e = plain_err(&no_mass);
    assert!(e.contains("template[0] (\"rod_x\").axis applies only with explicit mass and inertia"), "{e}");
    let rule = format!("{head_on}\n[[template]]\nname = \"r\"\nshape_ratio = 0.6\naxis = [0.0, 0.0, 1.0]\n");
    let e = plain_err(&rule);
    assert!(e.contains("template[0] (\"r\").axis does not apply with shape_ratio"), "{e}");
    let e = plain_err(&edit(&two_rods, "name = \"rod_x\"", "name = \"rod_x\"\nsphere_diameter = 1.5e-3"));
    assert!(e.contains("template[0] (\"rod_x\").sphere_diameter = 0.0015 does not apply with spheres"), "{e}");
}

/// Every shipped scene (presets, validation cases) loads and passes every check its runs make.
#[test]
fn every_shipped_scene_passes_its_checks() {
    let mut n = 0;
    for dir in ["scenarios/presets", "validation/cases"] {
        for entry in std::fs::read_dir(root().join(dir)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().and_then(|e| e.to_str()) != Some("toml") {
                continue;
            }
            let scene = Scene::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
            if scene.shear.is_some() {
                scene.shear_checked().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            } else {
                scene.build().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            }
            n += 1;
        }
    }
    assert!(n >= 11, "{n} scenes");
}

/// Defect: a particle outside the box was accepted (head_on with x = [0.5, 0, 0] in a box of
/// +-0.01): wrapped unseen along a periodic axis, dropped by the LIGGGHTS deck along an open one.
#[test]
fn particles_must_start_inside_the_box() {
    let head_on = file("validation/cases/head_on.toml");
    let far = edit(&head_on, "x = [8.0e-4, 0.0, 0.0]", "x = [0.5, 0.0, 0.0]");
    let e = plain_err(&far);
    assert!(e.contains("particle[1].x = [0.5, 0.0, 0.0] lies outside the box along x: [-0.01, 0.01] (domain.lo[0], domain.hi[0])") && e.contains("open"), "{e}");
    let e = plain_err(&edit(&far, "[domain]", "[domain]\nperiodic = [true, true, true]"));
    assert!(e.contains("particle[1].x") && e.contains("periodic"), "{e}");
    let e = plain_err(&edit(&head_on, "x = [-8.0e-4, 0.0, 0.0]", "x = [-8.0e-4, 0.0, -0.0100001]"));
    assert!(e.contains("particle[0].x") && e.contains("along z"), "{e}");
    // A clump whose centre is inside but whose end sphere is not (rod_x is 6 mm long).
    let two_rods = file("validation/cases/two_rods.toml");
    let e = plain_err(&edit(&two_rods, "x = [8.8041421532650213e-101, 1.2171699252059544e-101, 6.9749329364741843e-101]", "x = [-0.009, 0.0, 0.0]"));
    assert!(e.contains("particle[0]: the centre of its sphere 0") && e.contains("along x"), "{e}");
    // ... which a periodic x allows (the clump straddles the boundary).
    let periodic = edit(&two_rods, "[domain]", "[domain]\nperiodic = [true, false, false]");
    Scene::from_toml(&edit(&periodic, "x = [8.8041421532650213e-101, 1.2171699252059544e-101, 6.9749329364741843e-101]", "x = [-0.009, 0.0, 0.0]")).unwrap().build().unwrap();
    // On the boundary is inside.
    Scene::from_toml(&edit(&head_on, "x = [8.0e-4, 0.0, 0.0]", "x = [0.01, 0.0, 0.0]")).unwrap().build().unwrap();
}

/// Defect: a cell too small for its grains failed mid-preparation with an error blaming
/// `domain` (which a shear scene does not set), and a wall-sphere diameter past its limit was
/// reported as an empty `wall_spacing` range. Now `shear.cell` / `shear.grains` /
/// `shear.wall_sphere_diameter` are named up front with the limit.
#[test]
fn cells_too_small_for_the_neighbour_list_name_the_shear_fields() {
    let q = quick_rods();
    // Short rods (r_g = 0.2, 2.25 mm long), so that the cutoff, not the grain length, binds.
    let e = shear_err(&edit(&edit(&edit(&q, "grains = 375", "grains = 2"), "cell = [12.0, 8.0]", "cell = [1.0, 1.0]"), "shape_ratio = 0.6", "shape_ratio = 0.2"));
    assert!(e.contains("shear.cell[0] = 1 is too small") && e.contains("at least 3.4000e-3 m") && e.contains("give shear.cell[0] >= 2.43"), "{e}");
    assert!(!e.contains("domain"), "{e}");
    let e = shear_err(&edit(&q, "cell = [12.0, 8.0]", "cell = [12.0, 2.0]"));
    assert!(e.contains("shear.cell[1] = 2 is too small"), "{e}");
    // Too few (or too small) grains for the cell: the compacted gap is thinner than 2 cutoffs
    // (40 rods here failed at preparation step 2770, 53 prepare).
    let e = shear_err(&edit(&q, "grains = 375", "grains = 40"));
    assert!(e.contains("shear.grains = 40 grains") && e.contains("give at least"), "{e}");
    let few = edit(&q, "grains = 375", "grains = 100");
    Scene::from_toml(&few).unwrap().shear_checked().unwrap();
    for rg in ["1e-9", "0.05"] {
        let e = shear_err(&edit(&few, "shape_ratio = 0.6", &format!("shape_ratio = {rg}")));
        assert!(e.contains("shear.grains = 100 grains of shear.shape_ratio") && e.contains("shear.cell of [12, 8]") && e.contains("at least 3.4000e-3 m") && e.contains("give at least"), "{rg}: {e}");
    }
    // The limit follows neighbor.skin.
    let e = shear_err(&edit(&few, "skin = 2e-4", "skin = 2e-3"));
    assert!(e.contains("shear.grains = 100") && e.contains("at least 7.0000e-3 m"), "{e}");
    // Wall spheres so large that even touching ones let grain spheres through.
    let e = shear_err(&edit(&q, "wall_spacing = 1.3", "wall_spacing = 1.3\nwall_sphere_diameter = 0.1"));
    assert!(e.contains("shear.wall_sphere_diameter = 0.1 m must be at most") && e.contains("3.6213e-3 m"), "{e}");
    // Wall spheres so small that a wall's sphere count explodes (1e-7 m exhausted the memory).
    let e = shear_err(&edit(&q, "wall_spacing = 1.3", "wall_spacing = 1.3\nwall_sphere_diameter = 1e-7"));
    assert!(e.contains("shear.wall_sphere_diameter = 1e-7 m must be at least") && e.contains("1.5000e-4 m"), "{e}");
    // Large wall spheres (allowed) need a longer cell: 2 (d_w + skin) in x and y.
    let e = shear_err(&edit(&edit(&q, "wall_spacing = 1.3", "wall_spacing = 1.0\nwall_sphere_diameter = 3.5e-3"), "cell = [12.0, 8.0]", "cell = [12.0, 4.0]"));
    assert!(e.contains("shear.cell[1] = 4 is too small") && e.contains("at least 7.4000e-3 m"), "{e}");
    // prepare() itself checks too (the bench and the LIGGGHTS comparison call it directly).
    let scene = Scene::from_toml(&edit(&q, "cell = [12.0, 8.0]", "cell = [1.0, 1.0]")).unwrap();
    let spec = scene.shear.clone().unwrap();
    let tpl = granalign::engine::shape::ClumpTemplate::from_shape_ratio(0.6, 1.5e-3, 2500.0).unwrap();
    let e = granalign::scenarios::shear::prepare(&spec, scene.law().unwrap(), scene.rotation(), 2e-4, &tpl, 1.5e-5, |_| {}).err().unwrap();
    assert!(e.contains("shear.cell[0] = 1 is too small"), "{e}");
}

/// Defect: a cell the grains cannot fill had no bound (60 grains in cell = [3000, 3000] or
/// [1e9, 1e9] made the preparation's insertion lattice take gigabytes in seconds), and a cell or
/// gap shorter than one grain (a grain then reaches its own periodic image) was accepted.
#[test]
fn cells_the_grains_cannot_fill_are_refused() {
    let q = quick_rods();
    let sixty = edit(&q, "grains = 375", "grains = 60");
    for cell in ["[3000.0, 3000.0]", "[1e9, 1e9]"] {
        let e = shear_err(&edit(&sixty, "cell = [12.0, 8.0]", &format!("cell = {cell}")));
        assert!(e.contains("shear.grains = 60 grains") && e.contains("shear.cell of [") && e.contains("give at least"), "{cell}: {e}");
    }
    // 60 rods 6 mm long in the quick cell: a 3.9 mm gap, above twice the cutoff (3.4 mm) but
    // less than one rod.
    let e = shear_err(&sixty);
    assert!(e.contains("shear.grains = 60") && e.contains("at least 6.0000e-3 m") && e.contains("one grain layer") && e.contains("give at least 93 grains"), "{e}");
    // A cell narrower than one rod in y (3 d = 4.5 mm against 6 mm).
    let e = shear_err(&edit(&q, "cell = [12.0, 8.0]", "cell = [12.0, 4.0]"));
    assert!(e.contains("shear.cell[1] = 4 is too small") && e.contains("own periodic image") && e.contains("give shear.cell[1] >= 4.29"), "{e}");
    // Discs (r_g = -0.4, 3.5 mm across) in the disc preset's cell pass; in a 2 d one they do not.
    let discs = file("scenarios/presets/quick-discs--0.4.toml");
    Scene::from_toml(&discs).unwrap().shear_checked().unwrap();
    let e = shear_err(&edit(&discs, "cell = [8.0, 8.0]", "cell = [8.0, 2.0]"));
    assert!(e.contains("shear.cell[1] = 2 is too small") && e.contains("3.5000e-3 m"), "{e}");
}

/// Defect: template names became file names and LIGGGHTS tokens unchecked ("../escape" wrote a
/// template file outside the deck's directory; "my rod" gave a deck LIGGGHTS rejects). Also: run
/// lengths past any sensible run were accepted and ran for ever.
#[test]
fn template_names_and_run_lengths_are_checked() {
    let head_on = file("validation/cases/head_on.toml");
    for name in ["../escape", "sub/dir", "my rod", "a#b", ""] {
        let text = format!("{head_on}\n[[template]]\nname = {name:?}\nshape_ratio = 0.6\n");
        let e = plain_err(&text);
        assert!(e.contains(&format!("template[0].name = {name:?}")) && e.contains("ASCII letters"), "{name:?}: {e}");
    }
    let ok = format!("{head_on}\n[[template]]\nname = \"rod_0-6\"\nshape_ratio = 0.6\n");
    Scene::from_toml(&ok).unwrap().build().unwrap();
    let e = plain_err(&edit(&head_on, "steps = 1000", "steps = 9000000000000000000"));
    assert!(e.contains("time.steps = 9e18") && e.contains("1e12"), "{e}");
    for (key, line) in [("strain_forward", "strain_forward = 16.0"), ("strain_reverse", "strain_reverse = 10.0")] {
        let e = shear_err(&edit(&quick_rods(), line, &format!("{key} = 1e15")));
        assert!(e.contains(&format!("shear.{key} = 1000000000000000")) && e.contains("1e4"), "{e}");
    }
}

/// Defect: a scene without a free particle failed with "cannot estimate the contact time from
/// m* = inf kg, K = NaN".
#[test]
fn a_scene_without_free_particles_is_named() {
    let head_on = file("validation/cases/head_on.toml");
    let bare = head_on[..head_on.find("[[particle]]").unwrap()].to_string();
    let e = plain_err(&bare);
    assert!(e.contains("no [[particle]]"), "{e}");
    let frozen = head_on.replace("v = [0.25, 0.0, 0.0]", "motion = \"frozen\"").replace("v = [-0.25, 0.0, 0.0]", "motion = \"prescribed\"\nv = [-0.25, 0.0, 0.0]");
    let e = plain_err(&frozen);
    assert!(e.contains("all 2 particles are frozen or prescribed"), "{e}");
}

/// Values far from 1 come back in the exponent form they were given in: Rust's `{}` of an f64
/// never uses an exponent (1e300 was echoed as 301 digits, 5e-324 as 324 decimals).
#[test]
fn extreme_values_are_echoed_in_exponent_form() {
    use granalign::scenarios::scene::tidy_numbers;
    let head_on = file("validation/cases/head_on.toml");
    let e = plain_err(&edit(&head_on, "lo = [-0.01, -0.01, -0.01]", "lo = [-0.01, -0.01, 1e300]"));
    assert!(e.contains("domain.lo[2] = 1e300") && e.len() < 200, "{e}");
    let e = plain_err(&edit(&head_on, "dt = 1e-6", "dt = 5e-324"));
    assert!(e.contains("time.dt = 5e-324") && !e.contains("0.0000"), "{e}");
    // Exactly the f64 `{}` would have printed, and only such numerals.
    assert_eq!(tidy_numbers(&format!("x = {} and {} and -{}", 1e300, 2.5e-7, 1e17)), "x = 1e300 and 2.5e-7 and -1e17");
    // Moderate values, integers no f64 holds, numerals inside names or exponents, and versions: unchanged.
    for s in ["r = 0.0005 m, 81000 N, 9007199254740992", "n = 9007199254740993", "99999999999999999 rows", "abc1000000000000000000", "1.5e-3", "LIGGGHTS 3.8.0"] {
        assert_eq!(tidy_numbers(s), s);
    }
}
