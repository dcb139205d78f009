//! What a scene does not need, it does not pay for (issue 6): each skip against the work it
//! avoids, on the bench scenes of benches/common (1 thread; `cargo bench --bench skips`, ~1 min
//! once the scenes are cached).
//!
//! * `skip/tangential-*`: the rotate-strict tangential part (mu = 0.5) against the frictionless
//!   part (mu = 0: no stretch read or written), same packing and list;
//! * `skip/damping-*`: the paper law at gamma_n = gamma_t = 0 evaluated by the damped kernel
//!   against the undamped specialisation chosen at set-up (bit-identical, tests/undamped.rs);
//! * `skip/image-*`: the same list (built in a box twice as large, so every image count is 0)
//!   through the triply periodic kernel and through the open-box kernel;
//! * `skip/bodies-*`: the rigid-body part of a step (first half with the rotation, sphere
//!   placement, force sums, second half) for 1000 rods of 7 spheres, against the free-sphere
//!   half kicks for 7000 spheres;
//! * `skip/walls-*`: the wall work of a step (force gather and two half kicks) in the peers cell;
//! * `skip/observe-*`: a peers step alone, with the shear runner's per-step work (gap, wall force
//!   sums) and with a full observation row.
//!
//! The intra-clump pairs that the list never holds are counted, not timed (printed).
mod common;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use granalign::engine::contact::{LawSpec, PaperHertz, StiffnessSpec};
use granalign::engine::domain::{BoundaryKind, Domain, Open};
use granalign::engine::integrate;
use granalign::engine::Simulation;
use granalign::scenarios::observe_shear::Observer;
use granalign::scenarios::shear::ObserveSpec;
use std::time::Duration;

fn ready(mut sim: Simulation, law: LawSpec) -> Simulation {
    sim.law = law;
    sim.setup().unwrap();
    sim
}

fn kernels(c: &mut Criterion) {
    let pool = common::pool(1);
    let mut g = c.benchmark_group("skip");
    for (name, base) in [("rods", common::rods()), ("spheres", common::spheres())] {
        // Tangential history against frictionless.
        for (label, mu) in [("tangential-rotate", 0.5), ("tangential-frictionless", 0.0)] {
            let mut sim = ready(common::copy(&base), LawSpec { mu, ..common::law() });
            let k = sim.law.kernel(sim.domain.boundary());
            let dt = sim.dt;
            g.bench_function(BenchmarkId::new(label, name), |b| pool.install(|| b.iter(|| common::kernel_pass(&mut sim, &*k, dt))));
        }
        // Damping terms at gamma = 0 against the undamped specialisation.
        let undamped = LawSpec { stiffness: StiffnessSpec::Paper(PaperHertz { gamma_n: 0.0, gamma_t: 0.0, ..PaperHertz::default() }), ..common::law() };
        for (label, keep) in [("damping-kept", true), ("damping-skipped", false)] {
            let mut sim = ready(common::copy(&base), undamped);
            let k = sim.law.kernel_with(sim.domain.boundary(), keep);
            assert_eq!(k.damped(), keep);
            let dt = sim.dt;
            g.bench_function(BenchmarkId::new(label, name), |b| pool.install(|| b.iter(|| common::kernel_pass(&mut sim, &*k, dt))));
        }
        // Minimum image against the open box, on one list whose image counts are all 0.
        let mut sim = common::copy(&base);
        let l = sim.domain.length();
        for s in 0..sim.spheres.len() {
            sim.spheres.x[s] = sim.domain.wrap(sim.spheres.x[s]);
        }
        sim.domain = Domain::new(sim.domain.lo - 0.5 * l, sim.domain.hi + 0.5 * l, [true; 3]);
        let mut sim = ready(sim, common::law());
        assert!(sim.list.partners.iter().all(|p| p.shift == [0, 0, 0]));
        let dt = sim.dt;
        for (label, kind) in [("image-periodic", sim.domain.boundary()), ("image-open", BoundaryKind::Open(Open))] {
            let k = sim.law.kernel(kind);
            g.bench_function(BenchmarkId::new(label, name), |b| pool.install(|| b.iter(|| common::kernel_pass(&mut sim, &*k, dt))));
        }
        eprintln!("skip/{name}: {} spheres, {} listed pairs, {} touching", sim.spheres.len(), sim.list.len(), common::touching(&sim));
    }
    g.finish();
}

/// Same-grain sphere pairs within the list cut-off r_i + r_j + skin, which the list build
/// excludes by the grain check.
fn intra_clump_pairs(sim: &Simulation) -> (usize, usize) {
    let (sp, b) = (&sim.spheres, &sim.bodies);
    let (mut within, mut touching) = (0, 0);
    for k in 0..b.len() {
        let (f, n) = (b.first[k] as usize, b.count[k] as usize);
        for i in f..f + n {
            for j in i + 1..f + n {
                let d = (sp.x[i] - sp.x[j]).length();
                if d < sp.radius[i] + sp.radius[j] + sim.list.skin {
                    within += 1;
                }
                if d < sp.radius[i] + sp.radius[j] {
                    touching += 1;
                }
            }
        }
    }
    (within, touching)
}

fn parts(c: &mut Criterion) {
    let pool = common::pool(1);
    let mut g = c.benchmark_group("skip");
    let rods = ready(common::rods(), common::law());
    let (within, touching) = intra_clump_pairs(&rods);
    eprintln!(
        "skip/intra-clump: rods scene: {within} same-grain pairs within the cut-off ({touching} overlapping) never listed, against {} listed pairs ({} touching): the list would be {:.2}x longer",
        rods.list.len(),
        common::touching(&rods),
        (rods.list.len() + within) as f64 / rods.list.len() as f64
    );
    // Rigid bodies against free spheres: the integration work of one step.
    let mut r = rods;
    let dt = r.dt;
    g.bench_function(BenchmarkId::new("bodies-update", "rods"), |b| {
        pool.install(|| {
            b.iter(|| {
                integrate::bodies_first_half(&mut r.bodies, dt, r.gravity, r.rotation);
                integrate::place_body_spheres(&mut r.bodies, &mut r.spheres);
                integrate::sum_body_forces(&mut r.bodies, &mut r.spheres);
                integrate::bodies_second_half(&mut r.bodies, dt, r.gravity);
            })
        })
    });
    let mut s = ready(common::spheres(), common::law());
    let dt = s.dt;
    g.bench_function(BenchmarkId::new("bodies-free-spheres", "spheres"), |b| {
        pool.install(|| {
            b.iter(|| {
                integrate::free_first_half(&mut s.spheres, &s.free, dt, s.gravity);
                integrate::free_second_half(&mut s.spheres, &s.free, dt, s.gravity);
            })
        })
    });
    // Walls: their work in one step of the peers cell.
    let mut p = ready(common::peers(), common::law());
    let dt = p.dt;
    g.bench_function(BenchmarkId::new("walls-work", "peers"), |b| {
        pool.install(|| {
            b.iter(|| {
                for w in &mut p.walls {
                    w.gather_force(&p.spheres);
                }
                for w in &mut p.walls {
                    w.half_kick(&mut p.spheres, dt);
                }
                for w in &mut p.walls {
                    w.half_kick(&mut p.spheres, -dt);
                }
            })
        })
    });
    // Observation: a step alone, with the runner's per-step work, with a full row.
    let spec = common::spec(0.6, 1000);
    let tpl = common::template(0.6);
    let obs = ObserveSpec::default();
    let mut observer = Observer::new(&p, 0, 1, tpl.extents().0, &spec, &tpl, common::RHO, &obs).unwrap();
    g.bench_function(BenchmarkId::new("observe-step-only", "peers"), |b| pool.install(|| b.iter(|| p.step().unwrap())));
    g.bench_function(BenchmarkId::new("observe-step-and-wall-sums", "peers"), |b| {
        pool.install(|| {
            b.iter(|| {
                p.step().unwrap();
                std::hint::black_box(observer.gap(&p.walls_now()));
                observer.accumulate_walls(&p.walls_now());
            })
        })
    });
    g.bench_function(BenchmarkId::new("observe-step-and-row", "peers"), |b| {
        pool.install(|| {
            b.iter(|| {
                p.step().unwrap();
                std::hint::black_box(observer.row(&p, 1.0, 1.0, 0));
            })
        })
    });
    g.finish();
}

fn config() -> Criterion {
    Criterion::default().sample_size(10).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2))
}

criterion_group! { name = benches; config = config(); targets = kernels, parts }
criterion_main!(benches);
