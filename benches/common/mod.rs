//! Scenes shared by the benchmarks, built through the engine API and `scenarios::shear`, and
//! cached as JSON under `target/bench-scenes/` (the first run prepares them: about a minute).
//!
//! * `spheres`: 7000 free spheres of d = 1.5 mm, compacted isotropically (triply periodic) to
//!   the paper's pressure, 900 Pa, with the paper law (mu = 0.5).
//! * `rods`: 1000 r_g = 0.6 rods of 7 spheres, compacted the same way (7000 spheres).
//! * `peers`: the peers' scene (shared/notes/peers.md): those 1000 rods in a 10d x 10d cell
//!   between two walls of 10 x 10 d-spheres, +-0.25 m/s, P = 900 Pa, dt = 5e-6 s, skin 0.2 mm,
//!   sheared for `PEERS_WARM` steps before it is cached.
#![allow(dead_code)]
use granalign::engine::contact::LawSpec;
use granalign::engine::domain::Domain;
use granalign::engine::glam::DVec3;
use granalign::engine::shape::ClumpTemplate;
use granalign::engine::state::Motion;
use granalign::engine::{integrate::RotationScheme, Simulation};
use granalign::scenarios::scene::body_shape;
use granalign::scenarios::shear::{add_walls, prepare, ShearSpec};
use std::path::PathBuf;

pub const D: f64 = 1.5e-3;
pub const RHO: f64 = 2500.0;
pub const DT: f64 = 5e-6;
pub const SKIN: f64 = 2e-4;
pub const PEERS_WARM: u64 = 6000;

pub fn law() -> LawSpec {
    LawSpec::default() // the paper law, rotate-strict tangential part, mu = 0.5, clipped
}

pub fn spec(rg: f64, grains: usize) -> ShearSpec {
    let s = format!(
        "shape_ratio = {rg}\ngrains = {grains}\ncell = [10.0, 10.0]\nvelocity = 0.5\npressure = 900.0\n\
         strain_forward = 1.0\nseed = 1\nprep_rate = 40.0\nprep_quiet = 1e-3\nprep_max_time = 0.06\n"
    );
    toml::from_str(&s).expect("bench shear spec")
}

pub fn template(rg: f64) -> ClumpTemplate {
    ClumpTemplate::from_shape_ratio(rg, D, RHO).expect("template")
}

fn cache_dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target").join("bench-scenes");
    std::fs::create_dir_all(&d).expect("cache dir");
    d
}

fn cached(name: &str, make: impl FnOnce() -> Simulation) -> Simulation {
    let p = cache_dir().join(format!("{name}.json"));
    if let Ok(s) = std::fs::read(&p) {
        if let Ok(sim) = serde_json::from_slice::<Simulation>(&s) {
            return sim;
        }
    }
    eprintln!("bench: preparing scene `{name}` (cached in {})", p.display());
    let sim = make();
    std::fs::write(&p, serde_json::to_vec(&sim).expect("serialise")).expect("write cache");
    sim
}

fn packed(rg: f64, grains: usize) -> Simulation {
    let (sim, rep) = prepare(&spec(rg, grains), law(), RotationScheme::NoSquish, SKIN, &template(rg), DT, |_| {}).expect("prepare");
    eprintln!("bench: prepared {grains} grains (r_g = {rg}): {} steps, p = {:.0} Pa, phi = {:.3}", rep.steps, rep.pressure, rep.solid_fraction);
    sim
}

/// Dense rod packing (triply periodic, no walls).
pub fn rods() -> Simulation {
    cached("rods", || packed(0.6, 1000))
}

/// Dense packing of free spheres (triply periodic, no walls).
pub fn spheres() -> Simulation {
    cached("spheres", || {
        let clumps = packed(0.0, 7000);
        let mut sim = Simulation::new(clumps.domain, law(), RotationScheme::NoSquish, SKIN);
        for k in 0..clumps.bodies.len() {
            let s = clumps.bodies.first[k] as usize;
            sim.add_sphere(clumps.spheres.x[s], clumps.spheres.v[s], clumps.spheres.w[s], clumps.spheres.radius[s], RHO, Motion::Free);
        }
        sim.dt = DT;
        sim
    })
}

/// The peers' shear cell, sheared for `PEERS_WARM` steps.
pub fn peers() -> Simulation {
    cached("peers", || {
        let sp = spec(0.6, 1000);
        let mut sim = packed(0.6, 1000);
        let (bottom, top) = add_walls(&mut sim, &sp, RHO);
        sim.set_law(law());
        sim.walls[top].vx = 0.25;
        sim.walls[bottom].vx = -0.25;
        sim.run(PEERS_WARM).expect("warm-up shear");
        sim
    })
}

/// Storage order of the bodies of [`tiled_in_order`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Order {
    /// Copy after copy (each copy's bodies in the base packing's order).
    Tiles,
    /// By cells of one rod length, z slowest, then y, then x (as `shear.grain_order = "lattice"`
    /// with coarser layers).
    Lattice,
    /// By the Morton (Z-order) code of those cells.
    Morton,
    /// Shuffled (seeded): what a long run's mixing tends towards.
    Random,
}

impl Order {
    pub fn from_env() -> Self {
        match std::env::var("SCALING_ORDER").as_deref() {
            Ok("lattice") => Order::Lattice,
            Ok("morton") => Order::Morton,
            Ok("random") => Order::Random,
            Ok("tiles") | Err(_) => Order::Tiles,
            Ok(other) => panic!("SCALING_ORDER={other}: expected tiles, lattice, morton or random"),
        }
    }
}

/// `k x k x k` periodic copies of a triply periodic clump packing `base` (all bodies of the
/// shape `tpl`): the same local structure, and so the same contacts per sphere, at any size;
/// the bodies stored in `order`.
pub fn tiled_in_order(base: &Simulation, tpl: &ClumpTemplate, k: usize, order: Order) -> Simulation {
    let l = base.domain.length();
    let dom = Domain::new(base.domain.lo, base.domain.lo + l * k as f64, [true; 3]);
    let mut sim = Simulation::new(dom, base.law, base.rotation, base.list.skin);
    let shape = body_shape(tpl);
    let b = &base.bodies;
    let mut items = Vec::with_capacity(k * k * k * b.len());
    for a in 0..k {
        for bb in 0..k {
            for c in 0..k {
                let shift = DVec3::new(a as f64, bb as f64, c as f64) * l;
                for n in 0..b.len() {
                    items.push((base.domain.wrap(b.x[n]) + shift, n));
                }
            }
        }
    }
    let cell = tpl.extents().0.max(1e-12);
    let coords = |x: DVec3| [0, 1, 2].map(|d| ((x[d] - dom.lo[d]) / cell) as u64);
    match order {
        Order::Tiles => {}
        Order::Lattice => items.sort_by_key(|(x, _)| {
            let c = coords(*x);
            (c[2] << 42) | (c[1] << 21) | c[0]
        }),
        Order::Morton => items.sort_by_key(|(x, _)| {
            let c = coords(*x);
            (0..21).fold(0u64, |m, bit| m | (0..3).fold(0u64, |m, d| m | (((c[d] >> bit) & 1) << (3 * bit + d))))
        }),
        Order::Random => {
            use rand::seq::SliceRandom;
            use rand::SeedableRng;
            items.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(1));
        }
    }
    for (x, n) in items {
        let w = granalign::engine::state::spin_from_momentum(b.q[n], b.inertia[n], b.l[n]);
        sim.add_clump(&shape, x, b.v[n], w, b.q[n]);
    }
    sim.dt = base.dt;
    sim
}

/// Touching pairs after a force evaluation.
pub fn touching(sim: &Simulation) -> usize {
    sim.touching().0
}

pub fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool")
}

/// Small dense rod packing (144 rods, 1008 spheres) for the size-scaling bench.
pub fn rods_small() -> Simulation {
    cached("rods-small", || packed(0.6, 144))
}

/// A copy of a simulation (it is not `Clone`: its kernel is chosen again at the next step).
pub fn copy(sim: &Simulation) -> Simulation {
    serde_json::from_slice(&serde_json::to_vec(sim).expect("serialise")).expect("deserialise")
}

/// One force evaluation by kernel `k` (serial, as a step outside a team does): every listed
/// pair, summed into the spheres' force and torque.
#[allow(dead_code)]
pub fn kernel_pass(sim: &mut Simulation, k: &dyn granalign::engine::contact::ForceKernel, dt: f64) {
    let (kin, f, t) = granalign::engine::contact::SphereKin::split(&mut sim.spheres);
    k.compute(&kin, &mut sim.list, f, t, None, dt);
}
