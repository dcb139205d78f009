//! The undamped paper stiffness (chosen at set-up when gamma_n = gamma_t = 0) gives results
//! bit-identical to the damped paper law run with gamma = 0, on a dense sphere packing and on a
//! colliding rod gas, with friction and without.
use granalign::engine::contact::{LawSpec, PaperHertz, StiffnessSpec};
use granalign::engine::domain::Domain;
use granalign::engine::glam::{DQuat, DVec3};
use granalign::engine::integrate::RotationScheme;
use granalign::engine::shape::ClumpTemplate;
use granalign::engine::state::Motion;
use granalign::engine::Simulation;
use granalign::scenarios::scene::body_shape;
use rand::{RngExt, SeedableRng};

fn undamped_law(mu: f64) -> LawSpec {
    LawSpec { stiffness: StiffnessSpec::Paper(PaperHertz { gamma_n: 0.0, gamma_t: 0.0, ..PaperHertz::default() }), mu, ..LawSpec::default() }
}

fn spheres(mu: f64) -> Simulation {
    let r = 7.5e-4;
    let a = 2.05 * r;
    let n = 7;
    let l = n as f64 * a;
    let mut sim = Simulation::new(Domain::new(DVec3::ZERO, DVec3::splat(l), [true; 3]), undamped_law(mu), RotationScheme::NoSquish, 2e-4);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let jitter = DVec3::new(rng.random::<f64>(), rng.random::<f64>(), rng.random::<f64>()) - 0.5;
                let x = (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * a + 0.04 * r * jitter;
                let v = DVec3::new(rng.random::<f64>(), rng.random::<f64>(), rng.random::<f64>()) - 0.5;
                let w = 100.0 * (DVec3::new(rng.random::<f64>(), rng.random::<f64>(), rng.random::<f64>()) - 0.5);
                sim.add_sphere(x, v, w, r * (0.95 + 0.05 * rng.random::<f64>()), 2500.0, Motion::Free);
            }
        }
    }
    sim.choose_dt(1.0, None, 50.0).unwrap();
    sim
}

fn rods(mu: f64) -> Simulation {
    let tpl = ClumpTemplate::from_shape_ratio(0.6, 1.5e-3, 2500.0).unwrap();
    let shape = body_shape(&tpl);
    let (len, _) = tpl.extents();
    let a = 0.8 * len;
    let n = 4;
    let mut sim = Simulation::new(Domain::new(DVec3::ZERO, DVec3::splat(n as f64 * a), [true; 3]), undamped_law(mu), RotationScheme::NoSquish, 2e-4);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                // Axes along x, y or z in turn so that neighbours do not overlap at the start.
                let q = [DQuat::IDENTITY, DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2), DQuat::from_rotation_y(std::f64::consts::FRAC_PI_2)][(i + j + k) % 3];
                let x = (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * a;
                let v = 2.0 * (DVec3::new(rng.random::<f64>(), rng.random::<f64>(), rng.random::<f64>()) - 0.5);
                let w = 200.0 * (DVec3::new(rng.random::<f64>(), rng.random::<f64>(), rng.random::<f64>()) - 0.5);
                sim.add_clump(&shape, x, v, w, q);
            }
        }
    }
    sim.choose_dt(2.0, None, 50.0).unwrap();
    sim
}

/// Every state bit after `steps`, and the most touching pairs seen.
fn run(mut sim: Simulation, keep_damping_terms: bool, steps: u64) -> (Vec<u64>, usize) {
    sim.keep_damping_terms = keep_damping_terms;
    sim.setup().unwrap();
    let mut touching = 0;
    for _ in 0..steps / 50 {
        sim.run(50).unwrap();
        touching = touching.max(sim.touching().0);
    }
    let mut bits = Vec::new();
    let mut push = |v: &DVec3| bits.extend(v.to_array().map(f64::to_bits));
    let sp = &sim.spheres;
    sp.x.iter().chain(&sp.v).chain(&sp.w).chain(&sp.f).chain(&sp.t).for_each(&mut push);
    let b = &sim.bodies;
    b.x.iter().chain(&b.v).chain(&b.l).chain(&b.w).for_each(&mut push);
    sim.list.xi.iter().for_each(&mut push);
    for q in &b.q {
        bits.extend(q.to_array().map(f64::to_bits));
    }
    (bits, touching)
}

fn check(make: fn(f64) -> Simulation, mu: f64, steps: u64, min_touching: usize) {
    let sim = make(mu);
    assert!(!sim.law.kernel_with(sim.domain.boundary(), false).damped(), "gamma = 0 must select the undamped kernel");
    assert!(sim.law.kernel_with(sim.domain.boundary(), true).damped());
    let (a, touching) = run(make(mu), false, steps);
    let (b, _) = run(make(mu), true, steps);
    assert!(touching >= min_touching, "only {touching} touching pairs: the comparison says little");
    assert_eq!(a.len(), b.len());
    let first = a.iter().zip(&b).position(|(x, y)| x != y);
    assert!(first.is_none(), "undamped and damped-at-gamma-0 kernels differ at state word {first:?}");
}

#[test]
fn undamped_spheres_bit_identical_with_friction() {
    check(spheres, 0.5, 2000, 100);
}

#[test]
fn undamped_spheres_bit_identical_frictionless() {
    check(spheres, 0.0, 2000, 100);
}

#[test]
fn undamped_rods_bit_identical_with_friction() {
    check(rods, 0.5, 3000, 5);
}

#[test]
fn damped_law_keeps_the_damped_kernel() {
    let sim = spheres(0.5);
    let law = LawSpec::default();
    assert!(law.kernel_with(sim.domain.boundary(), false).damped());
}
