//! Engine benchmarks: contact forces, neighbour-list build and a whole step, 1 and 2 threads.
//!
//! `cargo bench --bench engine` (about 2 minutes; the first run also prepares the scenes, see
//! benches/common). Throughputs: `contact/*` in touching contacts per second (ns per contact =
//! 1e9 / thrpt), `neighbor/*` in spheres per second, `step/*` in sphere-steps per second
//! (`run(STEPS)` per iteration, so that 2 threads run as a team).
mod common;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::time::Duration;

fn contact(c: &mut Criterion) {
    let mut g = c.benchmark_group("contact");
    for (name, mut sim) in [("spheres", common::spheres()), ("rods", common::rods())] {
        sim.setup().unwrap();
        let kernel = sim.law.kernel(sim.domain.boundary());
        let n_touch = common::touching(&sim);
        eprintln!("contact/{name}: {} spheres, {} listed pairs, {} touching ({:.2} per sphere)", sim.spheres.len(), sim.list.len(), n_touch, n_touch as f64 / sim.spheres.len() as f64);
        g.throughput(Throughput::Elements(n_touch as u64));
        // The kernel adds each pair to both spheres as it goes (no separate gather); it runs on
        // one thread outside a team (a team's share is the same loop over its rows).
        let dt = sim.dt;
        g.bench_function(BenchmarkId::new(name, 1), |b| b.iter(|| common::kernel_pass(&mut sim, &*kernel, dt)));
    }
    g.finish();
}

fn neighbor(c: &mut Criterion) {
    let mut g = c.benchmark_group("neighbor");
    for (name, mut sim) in [("spheres", common::spheres()), ("rods", common::rods()), ("peers", common::peers())] {
        sim.setup().unwrap();
        g.throughput(Throughput::Elements(sim.spheres.len() as u64));
        for threads in [1, 2] {
            let pool = common::pool(threads);
            let mut list = sim.list.clone();
            g.bench_with_input(BenchmarkId::new(name, threads), &threads, |b, _| pool.install(|| b.iter(|| list.build(&sim.spheres, &sim.domain).unwrap())));
        }
    }
    g.finish();
}

/// Steps per timed iteration of `step/*` (at least `TEAM_MIN_STEPS`).
const STEPS: u64 = 10;

fn step(c: &mut Criterion) {
    let mut g = c.benchmark_group("step");
    for (name, base) in [("peers", common::peers()), ("spheres", common::spheres()), ("rods", common::rods())] {
        let mut probe = common::copy(&base);
        probe.setup().unwrap();
        let n_touch = common::touching(&probe);
        eprintln!("step/{name}: {} spheres, {} bodies, {} touching pairs ({:.2} per sphere), dt = {:e}", probe.spheres.len(), probe.bodies.len(), n_touch, n_touch as f64 / probe.spheres.len() as f64, probe.dt);
        g.throughput(Throughput::Elements(base.spheres.len() as u64 * STEPS));
        for threads in [1, 2] {
            let pool = common::pool(threads);
            let mut sim = common::copy(&base);
            pool.install(|| sim.setup().unwrap());
            g.bench_with_input(BenchmarkId::new(name, threads), &threads, |b, _| pool.install(|| b.iter(|| sim.run(STEPS).unwrap())));
        }
    }
    g.finish();
}

fn config() -> Criterion {
    Criterion::default().sample_size(20).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3))
}

criterion_group! { name = benches; config = config(); targets = contact, neighbor, step }
criterion_main!(benches);
