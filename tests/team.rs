//! The team of threads (engine/src/team.rs) must not change a single bit: the quick rod cell
//! (clumps, two load-controlled walls, periodic x and y, list rebuilds during the run) run step
//! by step on one thread, as one team run on 1 thread (the fused passes) and on 2 threads, and as
//! an observed run on 3 threads ends in the same state, and the observer sees every step. The
//! cell is below the default `parallel_min_spheres`, which the tests lower to 0.
use granalign::engine::integrate::RotationScheme;
use granalign::engine::Simulation;
use granalign::scenarios::shear::GrainOrder;
mod common;

const STEPS: u64 = 400;

fn cell_with(rotation: RotationScheme) -> Simulation {
    // 123 bodies: every thread count's ranges leave a remainder past the four-body lanes, so the
    // two-body and one-body paths of the drift and kick run too.
    common::sheared_quick_cell(123, rotation, GrainOrder::Lattice)
}

fn cell() -> Simulation {
    cell_with(RotationScheme::NoSquish)
}

/// Every evolving number of the state, as bits.
fn fingerprint(sim: &Simulation) -> Vec<u64> {
    let mut v = Vec::new();
    let mut put = |x: f64| v.push(x.to_bits());
    let sp = &sim.spheres;
    for s in 0..sp.len() {
        for a in [sp.x[s], sp.v[s], sp.w[s], sp.f[s], sp.t[s]] {
            a.to_array().into_iter().for_each(&mut put);
        }
    }
    let b = &sim.bodies;
    for k in 0..b.len() {
        b.q[k].to_array().into_iter().for_each(&mut put);
        for a in [b.x[k], b.l[k], b.w[k], b.f[k], b.t[k]] {
            a.to_array().into_iter().for_each(&mut put);
        }
    }
    for xi in &sim.list.xi {
        xi.to_array().into_iter().for_each(&mut put);
    }
    for w in &sim.walls {
        put(w.vz);
        w.force.to_array().into_iter().for_each(&mut put);
    }
    put(sim.time);
    v.push(sim.step);
    v
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(f)
}

#[test]
fn team_runs_are_bit_identical_to_single_steps() {
    team_runs_match_single_steps(cell);
}

/// The team integrates bodies two at a time in two f64 lanes (engine/src/lanes.rs), the single
/// steps one at a time: LIGGGHTS's rotation step has its own lane version.
#[test]
fn team_runs_with_liggghts_rotation_are_bit_identical_to_single_steps() {
    team_runs_match_single_steps(|| cell_with(RotationScheme::Liggghts));
}

fn team_runs_match_single_steps(cell: impl Fn() -> Simulation + Sync) {
    let start = cell();
    assert!(start.spheres.len() >= granalign::engine::step::TEAM_MIN_SPHERES, "the cell is too small to run on a team");
    let reference = in_pool(1, || {
        let mut sim = cell();
        let b0 = sim.list.builds;
        for _ in 0..STEPS {
            sim.step().unwrap();
        }
        assert!(sim.list.builds >= b0 + 3, "only {} rebuilds: the run does not test the team's rebuild hand-over", sim.list.builds - b0);
        fingerprint(&sim)
    });
    let team1 = in_pool(1, || {
        let mut sim = cell();
        sim.run(STEPS).unwrap();
        fingerprint(&sim)
    });
    assert!(reference == team1, "a 1-thread team run differs from the single steps");
    let team2 = in_pool(2, || {
        let mut sim = cell();
        sim.run(STEPS).unwrap();
        fingerprint(&sim)
    });
    assert!(reference == team2, "a 2-thread team run differs from the single steps");
    let (team3, seen, first) = in_pool(3, || {
        let mut sim = cell();
        let first = sim.step + 1;
        let mut seen = Vec::new();
        sim.run_with(STEPS, |s| seen.push((s.step, s.walls[1].force.z))).unwrap();
        (fingerprint(&sim), seen, first)
    });
    assert!(reference == team3, "a 3-thread observed team run differs from the single steps");
    let steps: Vec<u64> = seen.iter().map(|s| s.0).collect();
    assert_eq!(steps, (first..first + STEPS).collect::<Vec<_>>(), "the observer must see every step once, in order");
    assert!(seen.iter().any(|s| s.1 != 0.0), "the observer saw no wall force");
}

#[test]
fn team_run_keeps_the_profile() {
    let p = in_pool(2, || {
        let mut sim = cell();
        sim.profile = Some(Default::default());
        sim.run(STEPS).unwrap();
        sim.profile.take().unwrap()
    });
    assert_eq!(p.steps, STEPS);
    assert!(p.rebuilds >= 3 && p.kernel > 0.0 && p.team_wait > 0.0 && p.first_half > 0.0, "{p:?}");
}

/// A set-up after steps (a new law, LIGGGHTS's start without stretch) evaluates the forces of
/// the end-of-step state: the clump spheres' velocities there are their bodies' (the stored ones
/// are the last drift's, before the second half kick), so it gives the forces of a state whose
/// sphere velocities are set to `Simulation::sphere_velocity`, bit for bit.
#[test]
fn set_up_after_steps_sees_end_of_step_velocities() {
    for scheme in [RotationScheme::NoSquish, RotationScheme::Liggghts] {
        let mut sim = cell();
        sim.rotation = scheme;
        sim.run(100).unwrap();
        let mut want = serde_json::from_str::<Simulation>(&serde_json::to_string(&sim).unwrap()).unwrap();
        for s in 0..want.spheres.len() {
            let (v, w) = sim.sphere_velocity(s);
            (want.spheres.v[s], want.spheres.w[s]) = (v, w);
        }
        sim.setup().unwrap();
        want.setup().unwrap();
        let (f, g): (Vec<u64>, Vec<u64>) = (sim.spheres.f.iter().flat_map(|x| x.to_array().map(f64::to_bits)).collect(), want.spheres.f.iter().flat_map(|x| x.to_array().map(f64::to_bits)).collect());
        assert!(f == g, "{scheme:?}: set-up forces differ from those at the end-of-step velocities");
    }
}
