//! The far partners' copies (engine/src/far.rs) must not change a single bit: the quick rod cell
//! (clumps, two load-controlled walls, periodic x and y, list rebuilds during the run) with every
//! pair copied whose j is stored more than 64 spheres before i ends, step by step and as team runs
//! on 1, 2 and 3 threads, exactly where the same cell without copies ends, and records the same
//! contacts. The cell is far below the default `far_from` (32768), so the tests lower it: the
//! copying is the same code at any distance.
use granalign::engine::glam::DVec3;
use granalign::engine::integrate::RotationScheme;
use granalign::engine::state::Motion;
use granalign::engine::Simulation;
use granalign::scenarios::shear::GrainOrder;
mod common;

const STEPS: u64 = 400;
const FROM: usize = 64;

/// The cell with copies from `from` on, made at once (a rebuild at the set-up positions, which
/// keeps every stretch: all its pairs are where the set-up's list found them).
fn cell(from: usize) -> Simulation {
    let mut sim = common::sheared_quick_cell(123, RotationScheme::NoSquish, GrainOrder::Lattice);
    sim.list.far_from = from;
    sim.list.build(&sim.spheres, &sim.domain).unwrap();
    sim.record_every = 5;
    sim
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(f)
}

/// The state's bits and the last recorded contacts.
type Outcome = (Vec<u64>, Vec<granalign::engine::contact::Contact>);

fn outcome(sim: &Simulation) -> Outcome {
    (common::fingerprint(sim), sim.contacts.iter().copied().collect())
}

#[test]
fn far_copies_change_no_bit() {
    let plain = in_pool(1, || {
        let mut sim = cell(usize::MAX);
        for _ in 0..STEPS {
            sim.step().unwrap();
        }
        assert!(sim.list.far.is_empty(), "copies made with far_from = usize::MAX");
        outcome(&sim)
    });
    assert!(!plain.1.is_empty(), "no contact recorded: the comparison of records tests nothing");
    // Single steps, watched: the copies must be there and some must touch, and none may be of a
    // prescribed (wall) sphere j.
    let (serial, copied, touching) = in_pool(1, || {
        let mut sim = cell(FROM);
        let (mut copied, mut touching) = (0usize, 0usize);
        for _ in 0..STEPS {
            sim.step().unwrap();
            let far = &sim.list.far;
            copied = copied.max(far.len());
            touching = touching.max(far.back.iter().filter(|b| b.f != DVec3::ZERO).count());
            let rows = sim.list.row_starts();
            for &[j, s] in &far.by_j {
                let p = far.pair[s as usize];
                let i = rows.partition_point(|&r| r as usize <= p as usize) - 1;
                assert!(i - j as usize > FROM, "pair {p} ({i}, {j}) copied but only {} apart", i - j as usize);
                assert!(sim.spheres.motion[j as usize] != Motion::Prescribed, "pair {p}: a copy of a prescribed sphere {j}");
            }
        }
        (outcome(&sim), copied, touching)
    });
    assert!(copied > 500 && touching > 100, "{copied} copies, {touching} touching: the test tests too little");
    assert!(serial.0 == plain.0, "single steps with far copies differ from those without");
    assert!(serial.1 == plain.1, "single steps with far copies record other contacts");
    for threads in [1, 2, 3] {
        let team = in_pool(threads, || {
            let mut sim = cell(FROM);
            if threads == 3 {
                sim.run_with(STEPS, |_| {}).unwrap();
            } else {
                sim.run(STEPS).unwrap();
            }
            outcome(&sim)
        });
        assert!(team.0 == plain.0, "a {threads}-thread team run with far copies differs from single steps without");
        assert!(team.1 == plain.1, "a {threads}-thread team run with far copies records other contacts");
    }
}
