//! A fixed amount of work for instruction-count profiling (not a timing bench):
//!
//!   cargo bench --no-run && RAYON_NUM_THREADS=1 valgrind --tool=callgrind \
//!     --collect-atstart=no --toggle-collect='*Simulation*run*' target/release/deps/profile_step-HASH
//!
//! runs `PROFILE_STEPS` (default 200) whole steps of the cached `PROFILE_SCENE` (peers, rods,
//! spheres, or tiled: k^3 copies of the scaling bench's packing, k = `PROFILE_TILES`, default 7;
//! default peers) after the set-up, with `PROFILE_ROTATION=liggghts` in fix multisphere's
//! rotation step instead of NO_SQUISH. Instructions per sphere-step = Ir / (spheres x steps).
//! The kernel's cache misses past the caches (BENCHMARKS.md, the limit):
//!
//!   RAYON_NUM_THREADS=1 PROFILE_SCENE=tiled PROFILE_STEPS=16 valgrind --tool=callgrind \
//!     --cache-sim=yes --D1=49152,12,64 --LL=2097152,16,64 --toggle-collect='*ForceKernel*sweep*' \
//!     target/release/deps/profile_step-HASH
//!
//! (17 force evaluations: the set-up's and 16 steps'.)
//! With `PROFILE_BUILDS=n` it runs n neighbour-list builds of the set-up state instead (the
//! build's cost per sphere: Ir(n) - Ir(0), over spheres x n).
mod common;

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let steps: u64 = std::env::var("PROFILE_STEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(200);
    let scene = std::env::var("PROFILE_SCENE").unwrap_or_else(|_| "peers".into());
    let mut sim = match scene.as_str() {
        "rods" => common::rods(),
        "spheres" => common::spheres(),
        // `PROFILE_TILES` (default 7) ^3 copies of the scaling bench's 144-rod packing, in tile
        // order: 345,744 spheres, past the caches.
        "tiled" => {
            let k = std::env::var("PROFILE_TILES").ok().and_then(|s| s.parse().ok()).unwrap_or(7);
            common::tiled_in_order(&common::rods_small(), &common::template(0.6), k, common::Order::Tiles)
        }
        _ => common::peers(),
    };
    // `PROFILE_ROTATION=liggghts`: fix multisphere's rotation step instead of NO_SQUISH.
    if std::env::var("PROFILE_ROTATION").as_deref() == Ok("liggghts") {
        sim.rotation = granalign::engine::integrate::RotationScheme::Liggghts;
    }
    sim.setup().unwrap();
    // `PROFILE_BUILDS=n`: n list builds of the set-up state instead of steps (the build alone).
    if let Some(builds) = std::env::var("PROFILE_BUILDS").ok().and_then(|s| s.parse::<u32>().ok()) {
        let t0 = std::time::Instant::now();
        for _ in 0..builds {
            sim.list.build(&sim.spheres, &sim.domain).unwrap();
        }
        println!("{scene}: {} spheres, {builds} builds, {:.1} us per build", sim.spheres.len(), t0.elapsed().as_secs_f64() * 1e6 / builds.max(1) as f64);
        return;
    }
    let b0 = sim.list.builds;
    let t0 = std::time::Instant::now();
    // On a pool's worker, as `granalign run` and `bench` do: from outside a pool every parallel
    // loop would be injected and its caller put to sleep, and on this VM waking a thread on the
    // other core costs more than a one-thread step's parallel loops do.
    let pool = rayon::ThreadPoolBuilder::new().build().expect("thread pool");
    pool.install(|| sim.run(steps)).unwrap();
    let s = t0.elapsed().as_secs_f64();
    let (n, c) = (sim.spheres.len(), common::touching(&sim));
    println!("{scene}: {n} spheres, {c} touching, {} listed, {steps} steps, {} builds, {:.3e} sphere-steps/s", sim.list.len(), sim.list.builds - b0, (n as u64 * steps) as f64 / s);
}
