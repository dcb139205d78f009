//! Results must not depend on the thread count: a dense 600-sphere packing run with 1 and with
//! 2 threads writes byte-identical trajectories (600 >= `TEAM_MIN_SPHERES`, and
//! `parallel_min_spheres` lowered to 0, so the 2-thread run integrates free spheres on a team of
//! two; tests/team.rs does clumps and walls).
use granalign::engine::contact::LawSpec;
use granalign::engine::domain::Domain;
use granalign::engine::glam::DVec3;
use granalign::engine::integrate::RotationScheme;
use granalign::engine::state::Motion;
use granalign::engine::Simulation;
use granalign::scenarios::run::write_trajectory_rows;
use rand::{RngExt, SeedableRng};

fn packing() -> Simulation {
    let r = 7.5e-4;
    let a = 2.05 * r; // lattice spacing: solid fraction 0.49 before the jitter
    let n = 9;
    let l = n as f64 * a;
    let mut sim = Simulation::new(Domain::new(DVec3::ZERO, DVec3::splat(l), [true; 3]), LawSpec::default(), RotationScheme::NoSquish, 2e-4);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut count = 0;
    'fill: for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                if count == 600 {
                    break 'fill;
                }
                let jitter = DVec3::new(rng.random::<f64>(), rng.random::<f64>(), rng.random::<f64>()) - 0.5;
                let x = (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * a + 0.04 * r * jitter;
                let v = DVec3::new(rng.random::<f64>(), rng.random::<f64>(), rng.random::<f64>()) - 0.5;
                let radius = r * (0.95 + 0.05 * rng.random::<f64>());
                sim.add_sphere(x, v, DVec3::ZERO, radius, 2500.0, Motion::Free);
                count += 1;
            }
        }
    }
    sim.choose_dt(1.0, None, 50.0).unwrap();
    sim.parallel_min_spheres = 0;
    sim
}

fn trajectory(threads: usize) -> (Vec<u8>, usize) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut sim = packing();
        sim.setup().unwrap();
        let mut out = Vec::new();
        let mut touching = 0;
        for _ in 0..20 {
            sim.run(100).unwrap();
            write_trajectory_rows(&sim, &mut out).unwrap();
            touching = touching.max(sim.touching().0);
        }
        (out, touching)
    })
}

#[test]
fn one_and_two_threads_give_identical_trajectories() {
    assert!(packing().spheres.len() >= granalign::engine::step::TEAM_MIN_SPHERES, "the packing must be large enough for a team");
    let (a, contacts) = trajectory(1);
    let (b, _) = trajectory(2);
    // The scene must actually collide, or the comparison says nothing about the force sums.
    assert!(contacts > 50, "only {contacts} contacts: the packing is not dense");
    assert_eq!(a.len(), b.len());
    assert!(a == b, "trajectories differ between 1 and 2 threads");
}
