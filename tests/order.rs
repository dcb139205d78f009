//! Storing the state in spatial order (engine/src/order.rs) renumbers spheres and bodies but must
//! not change the physics: the same scene run with and without periodic sorts ends with every
//! scene particle where the unsorted run puts it, to round-off (the sort changes only the order
//! of the per-sphere force sums). A tangential stretch lost or not turned round for a pair whose
//! ends swap would change the tangential forces of sustained contacts and the end state by many
//! orders of magnitude more. The sorted state keeps its bookkeeping consistent, and a sorted run
//! does not depend on the thread count.
use granalign::engine::glam::{DQuat, DVec3};
use granalign::engine::integrate::RotationScheme;
use granalign::engine::state::{Motion, NO_BODY};
use granalign::engine::{Particle, Simulation};
use granalign::scenarios::scene::Scene;
use granalign::scenarios::shear::GrainOrder;
mod common;

/// The quick rod cell with its grains in the shuffled order they are drawn in (see
/// `common::sheared_quick_cell`).
fn shuffled_cell() -> Simulation {
    common::sheared_quick_cell(150, RotationScheme::NoSquish, GrainOrder::Drawn)
}

fn copy(sim: &Simulation) -> Simulation {
    serde_json::from_slice(&serde_json::to_vec(sim).unwrap()).unwrap()
}

/// The largest difference of position (m), velocity (m/s) and orientation (quaternion
/// components) over the scene particles of two runs of one scene.
fn largest_difference(a: &Simulation, b: &Simulation) -> (f64, f64, f64) {
    assert_eq!(a.particles.len(), b.particles.len());
    let (mut dx, mut dv, mut dq) = (0.0f64, 0.0f64, 0.0f64);
    for p in 0..a.particles.len() {
        let (xa, va, _, qa) = a.particle_state(p);
        let (xb, vb, _, qb) = b.particle_state(p);
        // Positions are wrapped at rebuilds: two runs may wrap a grain at the box edge differently.
        let mut d = xa - xb;
        let l = a.domain.length();
        for k in 0..3 {
            if a.domain.periodic[k] {
                d[k] -= l[k] * (d[k] / l[k]).round();
            }
        }
        dx = dx.max(d.abs().max_element());
        dv = dv.max((va - vb).abs().max_element());
        // q and -q are one rotation.
        let q = if qa.dot(qb) < 0.0 { -qb } else { qb };
        dq = dq.max((DQuat::from_vec4(qa.into()) - q).length());
    }
    (dx, dv, dq)
}

/// Every sphere of every body where the body says, scene particles a bijection onto the units,
/// the free and prescribed lists ascending and of the right motion, walls over prescribed spheres.
fn assert_consistent(sim: &Simulation) {
    let (sp, bd) = (&sim.spheres, &sim.bodies);
    for k in 0..bd.len() {
        for s in bd.first[k]..bd.first[k] + bd.count[k] {
            assert_eq!(sp.body[s as usize], k as u32, "sphere {s} of body {k}");
            assert_eq!(sp.motion[s as usize], Motion::Clump);
        }
    }
    let clump_spheres = sp.body.iter().filter(|b| **b != NO_BODY).count();
    assert_eq!(clump_spheres, bd.count.iter().map(|c| *c as usize).sum::<usize>());
    let (mut seen_b, mut seen_s) = (vec![false; bd.len()], vec![false; sp.len()]);
    for p in &sim.particles {
        match *p {
            Particle::Body(b) => assert!(!std::mem::replace(&mut seen_b[b as usize], true), "body {b} twice"),
            Particle::Sphere(s) => assert!(!std::mem::replace(&mut seen_s[s as usize], true), "sphere {s} twice"),
        }
    }
    assert!(seen_b.iter().all(|s| *s), "a body is no scene particle");
    for (list, motion) in [(&sim.free, Motion::Free), (&sim.prescribed, Motion::Prescribed)] {
        assert!(list.windows(2).all(|w| w[0] < w[1]), "{motion:?} list not ascending");
        assert!(list.iter().all(|s| sp.motion[*s as usize] == motion));
    }
    for w in &sim.walls {
        assert!((w.first..w.first + w.count).all(|s| sp.motion[s as usize] == Motion::Prescribed));
    }
}

#[test]
fn sorted_shear_cell_follows_the_unsorted_one_to_round_off() {
    let unsorted = shuffled_cell();
    let mut sorted = copy(&unsorted);
    let mut unsorted = unsorted;
    sorted.sort_every = 100;
    let touching = unsorted.touching().0;
    assert!(touching > 150, "a dense packing expected, {touching} touching pairs");
    unsorted.run(600).unwrap();
    sorted.run(600).unwrap();
    assert_consistent(&sorted);
    assert!(sorted.sorted_at.unwrap() >= 100, "sorted at {:?}: expected sorts after the first", sorted.sorted_at);
    let moved = (0..sorted.particles.len()).filter(|&p| sorted.particles[p] != unsorted.particles[p]).count();
    assert!(moved > 100, "only {moved} of {} particles renumbered: the drawn order should be shuffled", sorted.particles.len());
    assert!(unsorted.list.builds >= 4, "{} builds: the run should rebuild its list", unsorted.list.builds);
    // Round-off of the sums (1e-16 relative on mm positions, 1e-19 m) grows by the collisions'
    // amplification over 600 steps; a contact law that differs (a lost or reversed stretch of
    // ~1e-6 m at k_t ~ 1e5 N/m^1.5) moves grains by ~1e-9 m and more within the run.
    let (dx, dv, dq) = largest_difference(&unsorted, &sorted);
    eprintln!("shear cell: |dx| {dx:e} m, |dv| {dv:e} m/s, |dq| {dq:e}");
    assert!(dx < 1e-13 && dv < 1e-10 && dq < 1e-10, "sorted run departs: |dx| {dx:e} m, |dv| {dv:e} m/s, |dq| {dq:e}");
}

#[test]
fn sorted_free_spheres_between_prescribed_ones_follow_the_unsorted_run() {
    // A frozen floor first (kept at the front), free spheres in shuffled order settling on it
    // under gravity, and one frozen sphere added last (kept at the back).
    // (Built twice: a frozen sphere's infinite contact mass does not survive JSON.)
    let build = |sort_every: u64| {
        let dom = granalign::engine::domain::Domain::new(DVec3::ZERO, DVec3::new(0.02, 0.02, 0.04), [true, true, false]);
        let law = Scene::from_toml("[domain]\nlo=[0,0,0]\nhi=[1,1,1]\n[time]\n").unwrap().law().unwrap();
        let mut sim = Simulation::new(dom, law, RotationScheme::NoSquish, 2e-4);
        let r = 7.5e-4;
        for i in 0..13 {
            for j in 0..13 {
                sim.add_sphere(DVec3::new((i as f64 + 0.5) * 0.02 / 13.0, (j as f64 + 0.5) * 0.02 / 13.0, 0.0), DVec3::ZERO, DVec3::ZERO, r, 2500.0, Motion::Prescribed);
            }
        }
        // Spheres on a lattice (layers 1.45 mm apart: overlapping by 0.05 mm, so they push off
        // at once), visited in a scrambled order (a multiplicative permutation: 97 is prime to
        // 13 x 13 x 4).
        let (nx, nz) = (13usize, 4usize);
        let count = nx * nx * nz;
        for k in 0..count {
            let c = (k * 97) % count;
            let (i, j, l) = (c % nx, (c / nx) % nx, c / (nx * nx));
            let x = DVec3::new((i as f64 + 0.5) * 0.02 / nx as f64, (j as f64 + 0.5) * 0.02 / nx as f64, 0.00147 + l as f64 * 0.00145);
            let v = DVec3::new(((c * 31) % 7) as f64 - 3.0, ((c * 17) % 5) as f64 - 2.0, 0.0) * 0.01;
            sim.add_sphere(x, v, DVec3::ZERO, r, 2500.0, Motion::Free);
        }
        sim.add_sphere(DVec3::new(0.01, 0.01, 0.035), DVec3::ZERO, DVec3::ZERO, r, 2500.0, Motion::Prescribed);
        // A strong gravity packs the pile within the run (sustained, sliding contacts).
        sim.gravity = DVec3::new(0.0, 0.0, -300.0);
        sim.dt = 2e-6;
        sim.sort_every = sort_every;
        sim.setup().unwrap();
        sim
    };
    let (mut sim, mut sorted) = (build(0), build(1000));
    // The first sort at set-up keeps the floor in front and the last sphere at the back.
    assert_eq!(sorted.particles[0], Particle::Sphere(0));
    assert_eq!(sorted.particles[168], Particle::Sphere(168));
    assert_eq!(*sorted.particles.last().unwrap(), Particle::Sphere(sorted.spheres.len() as u32 - 1));
    assert_ne!(sorted.particles, sim.particles, "the scrambled spheres should be renumbered");
    sim.run(3000).unwrap();
    sorted.run(3000).unwrap();
    assert_consistent(&sorted);
    assert!(sorted.sorted_at.unwrap() >= 2000, "expected sorts during the run, last at {:?}", sorted.sorted_at);
    assert!(sim.touching().0 > 400, "the spheres should have settled into contact");
    // The two runs part by round-off that the collisions amplify about tenfold every 500
    // steps (1e-19 m at step 2000, 1e-15 at 3000, 1e-10 at 6000, then chaos: measured); a
    // stretch lost or reversed at a sort departs by ~1e-9 m within a few hundred steps.
    let (dx, dv, _) = largest_difference(&sim, &sorted);
    eprintln!("free spheres: |dx| {dx:e} m, |dv| {dv:e} m/s");
    assert!(dx < 1e-13 && dv < 1e-10, "sorted run departs: |dx| {dx:e} m, |dv| {dv:e} m/s");
}

#[test]
fn sorted_runs_do_not_depend_on_the_thread_count() {
    let mut base = shuffled_cell();
    base.sort_every = 100;
    let run = |threads: usize| {
        let mut s = copy(&base);
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| s.run(400)).unwrap();
        s
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.particles, two.particles);
    let bits = |s: &Simulation| -> Vec<u64> { s.spheres.x.iter().chain(&s.spheres.v).chain(&s.list.xi).flat_map(|a| a.to_array()).map(f64::to_bits).collect() };
    assert!(bits(&one) == bits(&two), "1 and 2 threads differ after sorted runs");
}
