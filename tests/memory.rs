//! The state keeps no spare capacity once set up. A scene is built grain by grain, and a column
//! grown by pushes holds up to twice its length: the bodies' columns of the 1e6-sphere rod tiles
//! held 29.5 bytes per sphere unused (`cargo bench --bench scaling`,
//! docs/decisions/0009-pair-and-state-memory.md), a tenth of the memory target of 300 bytes per sphere.
use granalign::engine::contact::LawSpec;
use granalign::engine::domain::Domain;
use granalign::engine::glam::{DQuat, DVec3};
use granalign::engine::integrate::RotationScheme;
use granalign::engine::state::Motion;
use granalign::engine::{BodyShape, MemberSphere, Simulation};

#[test]
fn set_up_gives_back_the_spare_capacity_of_every_column() {
    let mut sim = Simulation::new(Domain::new(DVec3::splat(-1.0), DVec3::splat(1.0), [false; 3]), LawSpec::default(), RotationScheme::NoSquish, 1e-4);
    let member = |x: f64| MemberSphere { offset: DVec3::new(x, 0.0, 0.0), radius: 7.5e-4 };
    let rod = BodyShape { spheres: vec![member(-7.5e-4), member(7.5e-4)], mass: 1e-5, inertia: DVec3::new(2e-12, 5e-12, 5e-12), axis: DVec3::X };
    // 1000 two-sphere clumps and 100 free spheres on a lattice of 5 mm, apart.
    for k in 0..1100 {
        let x = 5e-3 * DVec3::new((k % 10) as f64, ((k / 10) % 10) as f64, (k / 100) as f64);
        if k < 1000 {
            sim.add_clump(&rod, x, DVec3::ZERO, DVec3::ZERO, DQuat::IDENTITY);
        } else {
            sim.add_sphere(x, DVec3::ZERO, DVec3::ZERO, 7.5e-4, 2500.0, Motion::Free);
        }
    }
    sim.dt = 1e-6;
    sim.setup().unwrap();
    let (sp, b) = (&sim.spheres, &sim.bodies);
    let cols = [
        ("spheres.x", sp.x.capacity(), sp.x.len()),
        ("spheres.v", sp.v.capacity(), sp.v.len()),
        ("spheres.w", sp.w.capacity(), sp.w.len()),
        ("spheres.f", sp.f.capacity(), sp.f.len()),
        ("spheres.t", sp.t.capacity(), sp.t.len()),
        ("spheres.radius", sp.radius.capacity(), sp.radius.len()),
        ("spheres.contact_mass", sp.contact_mass.capacity(), sp.contact_mass.len()),
        ("spheres.grain", sp.grain.capacity(), sp.grain.len()),
        ("spheres.body", sp.body.capacity(), sp.body.len()),
        ("spheres.motion", sp.motion.capacity(), sp.motion.len()),
        ("bodies.x", b.x.capacity(), b.x.len()),
        ("bodies.v", b.v.capacity(), b.v.len()),
        ("bodies.q", b.q.capacity(), b.q.len()),
        ("bodies.l", b.l.capacity(), b.l.len()),
        ("bodies.w", b.w.capacity(), b.w.len()),
        ("bodies.f", b.f.capacity(), b.f.len()),
        ("bodies.t", b.t.capacity(), b.t.len()),
        ("bodies.mass", b.mass.capacity(), b.mass.len()),
        ("bodies.inertia", b.inertia.capacity(), b.inertia.len()),
        ("bodies.axis", b.axis.capacity(), b.axis.len()),
        ("bodies.first", b.first.capacity(), b.first.len()),
        ("bodies.count", b.count.capacity(), b.count.len()),
        ("bodies.shape_start", b.shape_start.capacity(), b.shape_start.len()),
        ("particles", sim.particles.capacity(), sim.particles.len()),
        ("free", sim.free.capacity(), sim.free.len()),
    ];
    assert_eq!((sp.len(), b.len(), sim.free.len()), (2100, 1000, 100));
    for (name, capacity, len) in cols {
        assert_eq!(capacity, len, "{name}: capacity {capacity} for {len} elements after set-up");
    }
}
