//! Cost against size and memory per sphere: tiled copies of a dense 144-rod packing (1008 spheres,
//! triply periodic, paper law) from 1e3 to 1e6 spheres, whole steps at 1 and 2 threads.
//!
//! `cargo bench --bench scaling` (about 2 minutes). For each size: spheres, steps timed,
//! the median over 5 repeats of sphere-steps/s per thread count, and the live heap bytes per
//! sphere after set-up and the steps (counted by a global allocator wrapper: state, Verlet list
//! with history, pair buffers, incident CSR).
//! `SCALING_SIZES=1,2,4` picks the tiling factors k (k^3 copies); `SCALING_PHASES=1` adds, per
//! size, where one more repeat at 1 and at 2 threads spends its time (`StepProfile`, ns per
//! sphere-step; on a team, thread 0's).
//! `SCALING_ORDER=tiles|lattice|morton|random` stores the bodies copy after copy (default), by
//! cells of one rod length (z slowest), in Morton order of those cells, or shuffled: how much
//! the storage order costs once the state leaves the caches. `SCALING_SORT=1000` lets the engine
//! sort the state in space at set-up and every 1000 steps (engine/src/order.rs).
//! Pinned to one vCPU (`taskset -c 1`, as the interleaved timings should be) the 2-thread column
//! is two threads on that one vCPU: read it from an unpinned run.
//! `SCALING_REACH=1` prints, per size, how far in storage each listed pair's j lies from its i
//! (fractions of the pairs by |j - i|): what a storage order leaves for the caches to bridge.
//! `SCALING_ISLANDS=R` (R rounds, pinned as the interleaved mode is) separates what the size
//! costs from what the coupling of distant storage costs: for the largest size k of
//! `SCALING_SIZES` it steps k^3 separate copies of the 1008-sphere state ("islands": the
//! monolith's footprint, but every pair within one contiguous 300 kB state) in turn, one step
//! (or 8, the team's path) of each island at a time, against one island stepped as often, and
//! the tiled monolith of k^3 copies against that island (the target's measure); per round,
//! each rate relative to its one-island counterpart, and the medians.
//! `SCALING_AGE=N` steps the 1008-sphere state N steps before it is tiled, so that every size
//! starts from a settled packing (the prepared one is still relaxing: its first 20000 steps
//! rebuild the list 26 times, later ones 1-2 times). The interleaved mode prints each round's
//! list builds per size and, beside the medians, each size's whole-run rate (all its sphere-steps
//! over all its time, rebuild rounds included, which the median of short rounds leaves out).
mod common;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use granalign::engine::shape::ClumpTemplate;
use granalign::engine::Simulation;
use std::time::Instant;

struct Counting;
static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = System.alloc(l);
        let now = LIVE.fetch_add(l.size(), Ordering::Relaxed) + l.size();
        PEAK.fetch_max(now, Ordering::Relaxed);
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        LIVE.fetch_sub(l.size(), Ordering::Relaxed);
        System.dealloc(p, l)
    }
}
#[global_allocator]
static A: Counting = Counting;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return; // cargo bench -- --list
    }
    let sizes: Vec<usize> = std::env::var("SCALING_SIZES").ok().map(|s| s.split(',').map(|x| x.trim().parse().unwrap()).collect()).unwrap_or(vec![1, 2, 4, 7, 10]);
    let order = common::Order::from_env();
    let mut base = common::rods_small();
    if let Some(age) = std::env::var("SCALING_AGE").ok().map(|s| s.trim().parse::<u64>().expect("SCALING_AGE: a step count")) {
        base.setup().unwrap();
        let builds = base.list.builds;
        base.run(age).unwrap();
        println!("the 1008-sphere state stepped {age} steps before tiling ({} list builds)", base.list.builds - builds);
    }
    let tpl = common::template(0.6);
    if order != common::Order::Tiles {
        println!("bodies stored in {order:?} order");
    }
    // `SCALING_SORT=N`: the engine sorts the state in space at set-up and every N steps after
    // (`Simulation::sort_every`, engine/src/order.rs; 0, the default here, never).
    let sort_every: u64 = std::env::var("SCALING_SORT").ok().map(|s| s.trim().parse().expect("SCALING_SORT: a step count")).unwrap_or(0);
    if sort_every > 0 {
        println!("sorted in space at set-up and every {sort_every} steps");
    }
    if let Some(rounds) = std::env::var("SCALING_ISLANDS").ok().map(|s| s.trim().parse::<usize>().expect("SCALING_ISLANDS: a round count")) {
        return islands(&base, &tpl, *sizes.last().expect("a size"), rounds);
    }
    if let Some(rounds) = std::env::var("SCALING_ROUNDS").ok().map(|s| s.trim().parse::<usize>().expect("SCALING_ROUNDS: a round count")) {
        return interleaved(&base, &tpl, &sizes, order, sort_every, rounds);
    }
    println!("| spheres | contacts/sphere | steps | 1 thread (sphere-steps/s) | 2 threads | speed-up | live bytes/sphere | peak bytes/sphere |");
    println!("|---|---|---|---|---|---|---|---|");
    for k in sizes {
        let before = LIVE.load(Ordering::Relaxed);
        let mut sim = common::tiled_in_order(&base, &tpl, k, order);
        sim.sort_every = sort_every;
        let n = sim.spheres.len();
        PEAK.store(LIVE.load(Ordering::Relaxed), Ordering::Relaxed);
        sim.setup().unwrap();
        sim.run(3).unwrap();
        let live = LIVE.load(Ordering::Relaxed) - before;
        let peak = PEAK.load(Ordering::Relaxed) - before;
        let contacts = common::touching(&sim) as f64 / n as f64;
        if std::env::var_os("SCALING_REACH").is_some() {
            let mut h = [0usize; 6];
            let mut tot = 0;
            sim.list.for_each_pair(|_, i, j| {
                let r = (j as i64 - i as i64).unsigned_abs() as usize;
                let b = match r { 0..256 => 0, 256..2048 => 1, 2048..16384 => 2, 16384..65536 => 3, 65536..262144 => 4, _ => 5 };
                h[b] += 1;
                tot += 1;
            });
            println!("reach |j-i| <256, <2k, <16k, <64k, <256k, more: {:?} of {tot} pairs ({:.2}/sphere)", h.map(|c| format!("{:.3}", c as f64 / tot as f64)), tot as f64 / n as f64);
        }
        let steps = repeat_steps(n);
        let mut rate = [0.0; 2];
        for (ti, threads) in [1usize, 2].into_iter().enumerate() {
            let pool = common::pool(threads);
            let mut s = common::copy(&sim);
            let reps: Vec<f64> = (0..5).map(|_| timed(&pool, &mut s, steps)).collect();
            rate[ti] = median(reps);
        }
        println!("| {n} | {contacts:.2} | {steps} x 5 | {:.3e} | {:.3e} | {:.2} | {:.0} | {:.0} |", rate[0], rate[1], rate[1] / rate[0], live as f64 / n as f64, peak as f64 / n as f64);
        if std::env::var_os("SCALING_PHASES").is_some() {
            // Where the time of one more repeat at each thread count goes, in ns per sphere-step
            // (on a team, thread 0's).
            for threads in [1, 2] {
                let mut s = common::copy(&sim);
                s.profile = Some(Default::default());
                common::pool(threads).install(|| s.run(steps)).unwrap();
                let p = s.profile.take().unwrap();
                let per = 1e9 / (n as f64 * steps as f64);
                let line: Vec<String> = p.phases().iter().filter(|(_, t)| *t * per >= 0.05).map(|(name, t)| format!("{name} {:.1}", t * per)).collect();
                println!("|   phases, {threads} thread(s), ns per sphere-step: {} ({} rebuilds) | | | | | | | |", line.join(", "), p.rebuilds);
            }
        }
    }
}

/// About 2e7 sphere-steps per repeat of a state of `n` spheres, at least 3 steps.
fn repeat_steps(n: usize) -> u64 {
    ((2e7 / n as f64) as u64).max(3)
}

/// Sphere-steps per second of `steps` steps of `sim` on `pool`.
fn timed(pool: &rayon::ThreadPool, sim: &mut Simulation, steps: u64) -> f64 {
    let n = sim.spheres.len() as u64;
    pool.install(|| {
        let t0 = Instant::now();
        sim.run(steps).unwrap();
        (n * steps) as f64 / t0.elapsed().as_secs_f64()
    })
}

/// `SCALING_ROUNDS=R`: every size's state is built first; then R rounds, each timing one repeat
/// ([`repeat_steps`]) of every size at 1 thread, the sizes taken small to large and large to
/// small in turn, so that every round sees one window of this host, whose speed drifts by up to
/// 1.8x within minutes (BENCHMARKS.md, Noise). Printed: each round's rates and its
/// fastest over slowest (biased upwards by the drift within the round), the medians over the
/// rounds, and their largest over smallest: the target's measure (the last line; not the
/// median of the rounds' spreads, which the drift within a round biases upwards). Beside
/// them, each round's list builds per size and each size's whole-run rate: a large state's
/// rounds are a few of its steps, so its median leaves out the rounds that rebuild its list.
fn interleaved(base: &Simulation, tpl: &ClumpTemplate, sizes: &[usize], order: common::Order, sort_every: u64, rounds: usize) {
    let mut sims: Vec<(u64, Simulation)> = sizes
        .iter()
        .map(|&k| {
            let mut sim = common::tiled_in_order(base, tpl, k, order);
            sim.sort_every = sort_every;
            sim.setup().unwrap();
            sim.run(3).unwrap();
            (repeat_steps(sim.spheres.len()), sim)
        })
        .collect();
    let pool = common::pool(1);
    let mut rates = vec![Vec::new(); sims.len()];
    // Each size's sphere-steps and seconds over all rounds, for its whole-run rate.
    let mut work = vec![(0.0, 0.0); sims.len()];
    let mut spreads = Vec::new();
    let names: Vec<String> = sims.iter().map(|(_, sim)| format!("{} spheres", sim.spheres.len())).collect();
    println!("| round | {} | fastest / slowest | list builds ({}) |", names.join(" | "), names.join(", "));
    println!("|---|{}---|---|", "---|".repeat(sims.len()));
    // The target's measure is the largest over the smallest of the sizes' medians (bold below);
    // the rounds' own spreads are printed beside it, their median and range.
    for round in 0..rounds {
        let mut this = vec![0.0; sims.len()];
        let mut builds = vec![0; sims.len()];
        let ks: Vec<usize> = if round % 2 == 0 { (0..sims.len()).collect() } else { (0..sims.len()).rev().collect() };
        for k in ks {
            let (steps, sim) = &mut sims[k];
            let before = sim.list.builds;
            this[k] = timed(&pool, sim, *steps);
            builds[k] = sim.list.builds - before;
            rates[k].push(this[k]);
            let sphere_steps = (sim.spheres.len() as u64 * *steps) as f64;
            work[k].0 += sphere_steps;
            work[k].1 += sphere_steps / this[k];
        }
        let spread = this.iter().cloned().fold(0.0, f64::max) / this.iter().cloned().fold(f64::INFINITY, f64::min);
        spreads.push(spread);
        println!(
            "| {round} | {} | {spread:.2} | {} |",
            this.iter().map(|r| format!("{r:.3e}")).collect::<Vec<_>>().join(" | "),
            builds.iter().map(|b| b.to_string()).collect::<Vec<_>>().join(", ")
        );
    }
    let (least, most) = (spreads.iter().cloned().fold(f64::INFINITY, f64::min), spreads.iter().cloned().fold(0.0, f64::max));
    let medians: Vec<f64> = rates.iter().map(|r| median(r.clone())).collect();
    let flatness = medians.iter().cloned().fold(0.0, f64::max) / medians.iter().cloned().fold(f64::INFINITY, f64::min);
    println!(
        "| median | {} | per round {:.2} ({least:.2}-{most:.2}) |",
        medians.iter().map(|r| format!("{r:.3e}")).collect::<Vec<_>>().join(" | "),
        median(spreads)
    );
    let whole: Vec<f64> = work.iter().map(|(w, t)| w / t).collect();
    println!("| whole run | {} | | |", whole.iter().map(|r| format!("{r:.3e}")).collect::<Vec<_>>().join(" | "));
    let whole_flat = whole.iter().cloned().fold(0.0, f64::max) / whole.iter().cloned().fold(f64::INFINITY, f64::min);
    println!("largest over smallest whole-run rate: {whole_flat:.2}");
    println!("largest over smallest median rate: **{flatness:.2}** (target: at most 1.20)");
}

/// `SCALING_ISLANDS=R`: see the module doc. Per round, in alternating order: one island and the
/// k^3 islands stepped in blocks of 1 step (`Simulation::step`'s path) and of 8 (the team of
/// one's path), each island advanced one block in turn, and the monolith of k^3 tiles for the
/// same steps in one `run`, against one island's `run` of as many.
fn islands(base: &Simulation, tpl: &ClumpTemplate, k: usize, rounds: usize) {
    let ready = |mut s: Simulation| {
        s.setup().unwrap();
        s.run(3).unwrap();
        s
    };
    let m = k * k * k;
    let mut one = ready(common::copy(base));
    let mut many: Vec<Simulation> = (0..m).map(|_| ready(common::copy(base))).collect();
    let mut mono = ready(common::tiled_in_order(base, tpl, k, common::Order::Tiles));
    let n = one.spheres.len() as f64;
    assert_eq!(mono.spheres.len(), m * one.spheres.len());
    // 24 steps per island and round (a multiple of both blocks), about 2.4e7 sphere-steps at 1e6.
    const STEPS: u64 = 24;
    let work = n * m as f64 * STEPS as f64;
    let pool = common::pool(1);
    // Columns: one island / islands at blocks of 1 and of 8, and one island's run / the monolith.
    let mut ratios: Vec<Vec<f64>> = vec![Vec::new(); 3];
    let mut rates: Vec<Vec<f64>> = vec![Vec::new(); 6];
    println!("{m} islands of {} spheres against the monolith of {} (1 thread; rates in sphere-steps/s):", one.spheres.len(), mono.spheres.len());
    println!("| round | one island, blocks of 1 | islands, blocks of 1 | ratio | one island, blocks of 8 | islands, blocks of 8 | ratio | one island, one run | monolith, one run | ratio |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let timed_work = |f: &mut dyn FnMut()| {
        let t0 = Instant::now();
        f();
        work / t0.elapsed().as_secs_f64()
    };
    pool.install(|| {
        for round in 0..rounds {
            let mut r = [0.0; 6];
            let mut jobs: Vec<usize> = (0..6).collect();
            if round % 2 == 1 {
                jobs.reverse();
            }
            for j in jobs {
                // Jobs 0 and 1 in blocks of 1 step, 2 and 3 in blocks of 8.
                let block = if j < 2 { 1 } else { 8 };
                r[j] = match j {
                    0 | 2 => timed_work(&mut || (0..m as u64 * STEPS / block).for_each(|_| one.run(block).unwrap())),
                    1 | 3 => timed_work(&mut || (0..STEPS / block).for_each(|_| many.iter_mut().for_each(|s| s.run(block).unwrap()))),
                    4 => timed_work(&mut || one.run(m as u64 * STEPS).unwrap()),
                    _ => timed_work(&mut || mono.run(STEPS).unwrap()),
                };
            }
            for c in 0..3 {
                ratios[c].push(r[2 * c] / r[2 * c + 1]);
            }
            for (c, v) in r.iter().enumerate() {
                rates[c].push(*v);
            }
            println!("| {round} | {:.3e} | {:.3e} | {:.3} | {:.3e} | {:.3e} | {:.3} | {:.3e} | {:.3e} | {:.3} |", r[0], r[1], r[0] / r[1], r[2], r[3], r[2] / r[3], r[4], r[5], r[4] / r[5]);
        }
    });
    let med: Vec<f64> = rates.iter().map(|v| median(v.clone())).collect();
    let mr: Vec<f64> = ratios.iter().map(|v| median(v.clone())).collect();
    println!("| median | {:.3e} | {:.3e} | {:.3} | {:.3e} | {:.3e} | {:.3} | {:.3e} | {:.3e} | {:.3} |", med[0], med[1], mr[0], med[2], med[3], mr[1], med[4], med[5], mr[2]);
    println!("one island over the islands (the footprint alone): {:.2} at blocks of 1, {:.2} at blocks of 8; over the monolith (footprint and coupling): **{:.2}**", mr[0], mr[1], mr[2]);
}
