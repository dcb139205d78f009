//! Torque-free rigid clumps: conservation of kinetic energy and angular momentum, and the
//! intermediate-axis (Dzhanibekov) instability.
use granalign::engine::contact::LawSpec;
use granalign::engine::domain::Domain;
use granalign::engine::glam::{DQuat, DVec3};
use granalign::engine::integrate::RotationScheme;
use granalign::engine::state::{rotational_energy, spin_from_momentum};
use granalign::engine::{BodyShape, MemberSphere, Simulation};

/// An asymmetric body with principal moments in the ratio 1 : 2 : 3 (kg m^2 scale of a grain).
fn asymmetric() -> BodyShape {
    BodyShape { spheres: vec![MemberSphere { offset: DVec3::ZERO, radius: 7.5e-4 }], mass: 2e-5, inertia: DVec3::new(1e-11, 2e-11, 3e-11), axis: DVec3::X }
}

fn spin_up(w_body: DVec3, q0: DQuat, scheme: RotationScheme, dt: f64) -> Simulation {
    let mut sim = Simulation::new(Domain::new(DVec3::splat(-1.0), DVec3::splat(1.0), [false; 3]), LawSpec::default(), scheme, 1e-4);
    sim.add_clump(&asymmetric(), DVec3::ZERO, DVec3::ZERO, q0 * w_body, q0);
    sim.dt = dt;
    sim.setup().unwrap();
    sim
}

fn energy(sim: &Simulation) -> f64 {
    let b = &sim.bodies;
    rotational_energy(b.q[0], b.inertia[0], b.l[0])
}

#[test]
fn torque_free_clump_keeps_energy_and_angular_momentum() {
    // 1e5 steps at |w| dt = 1e-3 rad per step, tumbling about a generic axis.
    let q0 = DQuat::from_euler(granalign::engine::glam::EulerRot::ZYX, 0.3, -0.7, 1.1);
    for scheme in [RotationScheme::NoSquish, RotationScheme::Liggghts] {
        let mut sim = spin_up(DVec3::new(60.0, 50.0, 40.0), q0, scheme, 1e-5);
        let (e0, l0) = (energy(&sim), sim.bodies.l[0]);
        let mut worst_e: f64 = 0.0;
        for _ in 0..100 {
            sim.run(1000).unwrap();
            worst_e = worst_e.max((energy(&sim) - e0).abs() / e0);
        }
        let dl = (sim.bodies.l[0] - l0).length() / l0.length();
        assert!(dl < 1e-12, "{scheme:?}: angular momentum drifted by {dl:e}");
        // NO_SQUISH is symplectic: a bounded O(dt^2) error, here ~1e-7. LIGGGHTS's Richardson step is
        // not; it is held to the same 1e-6 bound at this step.
        assert!(worst_e < 1e-6, "{scheme:?}: kinetic energy error {worst_e:e}");
    }
}

#[test]
fn spin_about_intermediate_axis_flips_and_major_axis_is_stable() {
    let q0 = DQuat::IDENTITY;
    let body_spin = |sim: &Simulation| {
        let b = &sim.bodies;
        b.q[0].inverse() * spin_from_momentum(b.q[0], b.inertia[0], b.l[0])
    };
    // Near the intermediate axis (y): the growth rate is w sqrt((I2-I1)(I3-I2)/(I1 I3)) = 57.7/s at
    // w = 100 rad/s, so a 1e-3 perturbation grows to order one in ~0.12 s: run 0.3 s.
    let mut sim = spin_up(DVec3::new(1e-3, 100.0, 1e-3), q0, RotationScheme::NoSquish, 3e-6);
    let mut flips = 0;
    let mut sign = body_spin(&sim).y.signum();
    for _ in 0..1000 {
        sim.run(100).unwrap();
        let s = body_spin(&sim).y.signum();
        if s != sign {
            flips += 1;
            sign = s;
        }
    }
    assert!(flips >= 1, "no Dzhanibekov flip about the intermediate axis");
    // Near the major axis (z) the same perturbation stays small.
    let mut sim = spin_up(DVec3::new(1e-3, 1e-3, 100.0), q0, RotationScheme::NoSquish, 3e-6);
    let mut worst: f64 = 0.0;
    for _ in 0..1000 {
        sim.run(100).unwrap();
        let w = body_spin(&sim);
        worst = worst.max((w.x * w.x + w.y * w.y).sqrt() / w.z.abs());
    }
    assert!(worst < 1e-2, "spin about the major axis wandered: transverse/axial = {worst:e}");
}

#[test]
fn end_of_step_sphere_velocity_is_the_rigid_motion() {
    // A dumbbell falling under gravity while it spins about its principal z axis: nothing touches,
    // so v_b(t) = v0 + g t and w stays w0 (an exact rotation about a principal axis), and each
    // sphere moves with v_b + w x (x_s - x_b). The stored clump-sphere velocity lags by the
    // second half kick, g dt/2 = 4.9e-5 m/s here: `sphere_velocity` must not.
    let shape = BodyShape {
        spheres: vec![MemberSphere { offset: DVec3::new(-1e-3, 0.0, 0.0), radius: 7.5e-4 }, MemberSphere { offset: DVec3::new(1e-3, 0.0, 0.0), radius: 7.5e-4 }],
        mass: 2e-5,
        inertia: DVec3::new(1e-12, 2e-11, 2e-11),
        axis: DVec3::X,
    };
    let (v0, w0, g, dt) = (DVec3::new(0.1, -0.05, 0.02), DVec3::new(0.0, 0.0, 40.0), DVec3::new(0.0, 0.0, -9.81), 1e-5);
    for scheme in [RotationScheme::NoSquish, RotationScheme::Liggghts] {
        let mut sim = Simulation::new(Domain::new(DVec3::splat(-1.0), DVec3::splat(1.0), [false; 3]), LawSpec::default(), scheme, 1e-4);
        sim.gravity = g;
        sim.add_clump(&shape, DVec3::ZERO, v0, w0, DQuat::IDENTITY);
        sim.dt = dt;
        sim.setup().unwrap();
        sim.run(1000).unwrap();
        let (xb, vb) = (sim.bodies.x[0], v0 + g * sim.time);
        for s in 0..2 {
            let (v, w) = sim.sphere_velocity(s);
            let expect = vb + w0.cross(sim.spheres.x[s] - xb);
            assert!((v - expect).length() < 1e-12, "{scheme:?}, sphere {s}: v = {v}, rigid motion {expect}");
            assert!((w - w0).length() < 1e-9, "{scheme:?}, sphere {s}: w = {w}, expected {w0}");
        }
        // The stored value is the drift's (a half kick earlier), as documented.
        assert!((sim.spheres.v[0] - (vb + w0.cross(sim.spheres.x[0] - xb))).length() > 1e-5, "{scheme:?}: stored clump-sphere velocity is already the end-of-step one");
    }
}
