//! Scenes shared by integration tests.
use granalign::engine::integrate::RotationScheme;
use granalign::engine::shape::ClumpTemplate;
use granalign::engine::Simulation;
use granalign::scenarios::scene::Scene;
use granalign::scenarios::shear::{self, GrainOrder};

/// Two spheres of d = 1.5 mm, 1.6 mm apart and approaching at 0.5 m/s, in a closed 2 cm box:
/// the smallest plain scene, for tests to mutate.
#[allow(dead_code)]
pub const TWO_SPHERES: &str = r#"
[domain]
lo = [-0.01, -0.01, -0.01]
hi = [0.01, 0.01, 0.01]
[contact]
law = "paper"
[time]
steps = 1000
[output]
every = 100
[[particle]]
radius = 7.5e-4
x = [-8.0e-4, 0.0, 0.0]
v = [0.25, 0.0, 0.0]
[[particle]]
radius = 7.5e-4
x = [8.0e-4, 0.0, 0.0]
v = [-0.25, 0.0, 0.0]
"#;

/// The quick rod preset's cell with `grains` rods stored in `order`, prepared, with its walls
/// sliding at +-1 m/s (fast, so that the list is rebuilt several times within a short run), set
/// up, and lowered `parallel_min_spheres` so that a team of threads steps it.
#[allow(dead_code)]
pub fn sheared_quick_cell(grains: usize, rotation: RotationScheme, order: GrainOrder) -> Simulation {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene = Scene::from_file(&root.join("scenarios/presets/quick-rods-0.6.toml")).unwrap();
    let mut spec = scene.shear.clone().unwrap();
    spec.grains = grains;
    spec.grain_order = order;
    let law = scene.law().unwrap();
    let tpl = ClumpTemplate::from_shape_ratio(spec.shape_ratio, spec.sphere_diameter, scene.material.density).unwrap();
    let (mut sim, _) = shear::prepare(&spec, law, rotation, scene.neighbor.skin, &tpl, 1e-5, |_| {}).unwrap();
    let (bottom, top) = shear::add_walls(&mut sim, &spec, scene.material.density);
    sim.set_law(law);
    sim.walls[top].vx = 1.0;
    sim.walls[bottom].vx = -1.0;
    sim.setup().unwrap();
    sim.parallel_min_spheres = 0;
    sim
}

/// The quick rod preset cut to about a second: 60 rods in a 6d x 6d cell, 0.6 + 0.3 strain.
#[allow(dead_code)]
pub fn tiny_shear_text() -> String {
    let text = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/presets/quick-rods-0.6.toml")).unwrap();
    let mut out = String::new();
    for l in text.lines() {
        let l = match l.split('#').next().unwrap().trim() {
            "grains = 375" => "grains = 60",
            "cell = [12.0, 8.0]" => "cell = [6.0, 6.0]",
            "strain_forward = 16.0" => "strain_forward = 0.6\nprep_max_time = 0.05",
            "strain_reverse = 10.0" => "strain_reverse = 0.3",
            "every = 100" => "every = 20",
            "profile_every = 10" => "profile_every = 3",
            "block_strain = 0.5" => "block_strain = 0.05",
            _ => l,
        };
        out += l;
        out += "\n";
    }
    for cut in ["grains = 60", "cell = [6.0, 6.0]", "strain_reverse = 0.3", "every = 20", "block_strain = 0.05"] {
        assert!(out.contains(cut), "the preset changed: no line for {cut}");
    }
    out
}
