//! One time step, in order. Each line is one module's job:
//!
//! 1. `integrate`: first half kick and drift of free spheres and bodies; `wall`: half kick of the
//!    wall's normal motion; prescribed spheres (walls included) drift;
//! 2. `integrate::place_body_spheres`: clump spheres follow their bodies;
//! 3. `neighbor`: rebuild the Verlet list if a sphere moved more than skin/2 (wrapping positions
//!    into the periodic box first);
//! 4. `contact`: pair forces (tangential stretch advanced), added to both spheres of each pair,
//!    each sphere's sum in pair order;
//! 5. `integrate`: body force sums and second half kicks; `wall`: second half kick.
use crate::domain::Domain;
use crate::integrate::{self, RotationScheme};
use crate::neighbor::{NeighborError, Partner};
use crate::simulation::Simulation;
use crate::state::Motion;
use crate::wall::WallsNow;
use crate::{contact, timestep};
use serde::Serialize;
use std::time::Instant;

/// Why a run stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum StepError {
    Neighbor(NeighborError),
    NotReady(String),
}

impl std::fmt::Display for StepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StepError::Neighbor(e) => write!(f, "{e}"),
            StepError::NotReady(s) => write!(f, "{s}"),
        }
    }
}
impl std::error::Error for StepError {}
impl From<NeighborError> for StepError {
    fn from(e: NeighborError) -> Self {
        StepError::Neighbor(e)
    }
}

impl Simulation {
    /// The lightest, stiffest likely contact of the scene: (m*, K) for two single spheres of the
    /// smallest own mass, K for the largest sphere pair (see [`timestep`]).
    pub fn binding_contact(&self) -> (f64, f64) {
        let sp = &self.spheres;
        let mut mmin = f64::INFINITY;
        let mut rmin = f64::INFINITY;
        let mut rmax: f64 = 0.0;
        for s in 0..sp.len() {
            // Own mass: a free sphere's contact mass, a clump sphere's share of its body's.
            match sp.motion[s] {
                Motion::Free => mmin = mmin.min(sp.contact_mass[s]),
                Motion::Clump => {
                    let b = sp.body[s] as usize;
                    mmin = mmin.min(self.bodies.mass[b] / self.bodies.count[b] as f64);
                }
                Motion::Prescribed => {}
            }
            rmin = rmin.min(sp.radius[s]);
            rmax = rmax.max(sp.radius[s]);
        }
        // Sphere mass of a clump sphere: its own volume at the body's density is not stored, so
        // bound it by the body mass over its sphere count (<= a full sphere's mass).
        let k = self.law.hertz_prefactor(rmax * rmax / (rmax + rmax)).max(self.law.hertz_prefactor(rmin * rmin / (rmin + rmin)));
        (0.5 * mmin, k)
    }

    /// Choose the step (see [`timestep::choose`]) and store it.
    pub fn choose_dt(&mut self, v_ref: f64, explicit_dt: Option<f64>, steps_per_contact: f64) -> Result<timestep::StepChoice, String> {
        let (m, k) = self.binding_contact();
        // The largest reduced radius damps most in the laws whose damping grows with R*.
        let rmax = self.spheres.radius.iter().copied().fold(0.0, f64::max);
        let c = timestep::choose(&self.law, m, k, 0.5 * rmax, v_ref, explicit_dt, steps_per_contact)?;
        self.dt = c.dt;
        Ok(c)
    }

    /// Pick the kernel, build the first list and evaluate the forces of the initial state
    /// (the stretch is not advanced), as LIGGGHTS's `setup` does.
    pub fn setup(&mut self) -> Result<(), StepError> {
        if !(self.dt > 0.0) {
            return Err(StepError::NotReady("time step not set: call choose_dt first".into()));
        }
        self.kernel = Some(self.law.kernel_with(self.domain.boundary(), self.keep_damping_terms));
        // A scene built grain by grain leaves its columns up to twice their length; set-up is
        // where the scene is complete.
        self.spheres.shrink_to_fit();
        self.bodies.shrink_to_fit();
        self.particles.shrink_to_fit();
        self.free.shrink_to_fit();
        self.prescribed.shrink_to_fit();
        // Clump spheres from their bodies: after steps their stored velocities are the last
        // drift's (the second half kick does not write them), and this evaluation must see the
        // end-of-step ones (a no-op for spheres just added by `add_clump`).
        integrate::place_body_spheres(&mut self.bodies, &mut self.spheres);
        self.rebuild()?;
        self.forces(0.0, self.step);
        self.ready = true;
        Ok(())
    }

    /// Re-choose the kernel after a change of box or law, or after the state was deserialised,
    /// keeping forces and history: the next step continues the Verlet scheme with the forces of
    /// the last one, so a resumed run is bit-identical to an uninterrupted one. A simulation that
    /// never ran gets the full [`Simulation::setup`].
    fn refresh(&mut self) -> Result<(), StepError> {
        if self.list.builds == 0 {
            return self.setup();
        }
        self.kernel = Some(self.law.kernel_with(self.domain.boundary(), self.keep_damping_terms));
        self.ready = true;
        Ok(())
    }

    /// Wrap into the box, store the state in spatial order when a sort is due (see
    /// [`Simulation::sort_every`]), and rebuild the list (timed into the profile when there is
    /// one, the sort included).
    fn rebuild(&mut self) -> Result<(), StepError> {
        self.rebuild_on(None)
    }

    /// [`Simulation::rebuild`], the list build's parallel passes on `crew` when given (else on
    /// rayon's pool).
    fn rebuild_on(&mut self, crew: Option<&crate::team::Crew>) -> Result<(), StepError> {
        let mut clock = PhaseClock::start(self.profile.is_some());
        wrap_into_box(self);
        if self.sort_every > 0 && self.sorted_at.is_none_or(|at| self.step >= at + self.sort_every) {
            crate::order::sort(self);
            self.sorted_at = Some(self.step);
        }
        self.list.build_on(&self.spheres, &self.domain, crew)?;
        clock.lap(&mut self.profile, |p| {
            p.rebuilds += 1;
            &mut p.rebuild
        });
        Ok(())
    }

    /// Forces on every sphere, body and wall from the current positions and velocities, the
    /// forces of step `at_step` (recorded if [`Simulation::record_every`] asks).
    fn forces(&mut self, dt: f64, at_step: u64) {
        let mut clock = PhaseClock::start(self.profile.is_some());
        let kernel = self.kernel.as_ref().expect("kernel chosen in setup");
        let record = if self.records(at_step) {
            self.contacts.start(1, at_step);
            Some(&mut self.contacts.parts[0])
        } else {
            None
        };
        let (kin, f, t) = contact::SphereKin::split(&mut self.spheres);
        kernel.compute(&kin, &mut self.list, f, t, record, dt);
        clock.lap(&mut self.profile, |p| &mut p.kernel);
        integrate::sum_body_forces(&mut self.bodies, &mut self.spheres);
        for w in &mut self.walls {
            w.gather_force(&self.spheres);
        }
        clock.lap(&mut self.profile, |p| &mut p.body_sums);
    }

    /// Advance one step of length `self.dt`.
    pub fn step(&mut self) -> Result<(), StepError> {
        if !self.ready {
            self.refresh()?;
        }
        let (dt, g) = (self.dt, self.gravity);
        let mut clock = PhaseClock::start(self.profile.is_some());
        integrate::free_first_half(&mut self.spheres, &self.free, dt, g);
        integrate::bodies_first_half(&mut self.bodies, dt, g, self.rotation);
        for w in &mut self.walls {
            w.half_kick(&mut self.spheres, dt);
        }
        integrate::prescribed_drift(&mut self.spheres, &self.prescribed, dt);
        clock.lap(&mut self.profile, |p| &mut p.first_half);
        integrate::place_body_spheres(&mut self.bodies, &mut self.spheres);
        clock.lap(&mut self.profile, |p| &mut p.place_spheres);
        let rebuild = self.list.needs_rebuild(&self.spheres.x);
        clock.lap(&mut self.profile, |p| &mut p.rebuild_check);
        if rebuild {
            self.rebuild()?;
        }
        self.forces(dt, self.step + 1);
        clock.restart();
        integrate::bodies_second_half(&mut self.bodies, dt, g);
        integrate::free_second_half(&mut self.spheres, &self.free, dt, g);
        for w in &mut self.walls {
            w.half_kick(&mut self.spheres, dt);
        }
        clock.lap(&mut self.profile, |p| {
            p.steps += 1;
            &mut p.second_half
        });
        self.step += 1;
        self.time += dt;
        Ok(())
    }

    /// Advance `n` steps.
    pub fn run(&mut self, n: u64) -> Result<(), StepError> {
        self.run_steps(n, Watch { walls: None, every: 0, whole: None })
    }

    /// Advance `n` steps, calling `after_step` with the state after each one (on the calling
    /// thread, while the state is quiet). Observers that need every step use this rather than
    /// `step` in a loop, so that the run can keep a team busy; those that need the walls at
    /// every step and the whole state seldom use [`Simulation::run_watching`], which is faster.
    pub fn run_with(&mut self, n: u64, mut after_step: impl FnMut(&Simulation)) -> Result<(), StepError> {
        self.run_steps(n, Watch { walls: None, every: 1, whole: Some(&mut after_step) })
    }

    /// Advance `n` steps, calling `walls` after every step with the walls and the clock
    /// ([`WallsNow`]) and `whole` after each step whose number is a multiple of `every` (0:
    /// never) with the whole state at rest, both on the calling thread. Between two calls of
    /// `whole` a team ends each step and starts the next in one pass over its bodies
    /// ([`integrate::kick_drift_bodies`]) and calls `walls` from thread 0 without stopping the
    /// others; the states are the same to the last bit as [`Simulation::run_with`]'s.
    pub fn run_watching(&mut self, n: u64, every: u64, mut walls: impl FnMut(&WallsNow), mut whole: impl FnMut(&Simulation)) -> Result<(), StepError> {
        self.run_steps(n, Watch { walls: Some(&mut walls), every, whole: Some(&mut whole) })
    }

    /// The walls and the clock as they are now (the state at rest).
    pub fn walls_now(&self) -> WallsNow<'_> {
        WallsNow::of(&self.walls, &self.spheres, self.step, self.time, self.dt)
    }

    /// With at least [`TEAM_MIN_SPHERES`] spheres and [`TEAM_MIN_STEPS`] steps, the steps run
    /// as a team ([`crate::team`], its helpers one [`crate::team::Crew`] for the whole call,
    /// which also takes the list rebuilds' row pass): on `rayon::current_num_threads()` threads (e.g.
    /// `RAYON_NUM_THREADS` or a pool's `install`) when the scene has at least
    /// [`Simulation::parallel_min_spheres`] spheres, else on the calling thread alone, whose
    /// team step still fuses the passes over memory (drift with placing and the rebuild test,
    /// force sums with the kick and, between observations of the whole state, with the next
    /// drift). Otherwise one [`Simulation::step`] at a time. All give the same state to the last bit.
    fn run_steps(&mut self, n: u64, mut watch: Watch<'_>) -> Result<(), StepError> {
        let threads = if self.spheres.len() >= self.parallel_min_spheres { rayon::current_num_threads().max(1) } else { 1 };
        if n >= TEAM_MIN_STEPS && self.spheres.len() >= TEAM_MIN_SPHERES {
            // One crew for the whole run: its helpers take part in every team run and in the
            // list builds between them, awake (`team::Crew`).
            return crate::team::with_crew(threads, |crew| {
                let mut done = 0;
                let mut at_forces = false;
                while done < n {
                    if !self.ready || self.list.reference_positions().len() != self.spheres.len() {
                        // Set-up, or a changed scene: one plain step builds what the team needs.
                        self.step()?;
                        watch.after_step(self);
                        done += 1;
                        continue;
                    }
                    let (k, rebuild) = self.team_steps(n - done, at_forces, crew, &mut watch);
                    done += k;
                    at_forces = rebuild;
                    if rebuild {
                        self.rebuild_on(Some(crew))?;
                    }
                }
                Ok(())
            });
        }
        for _ in 0..n {
            self.step()?;
            watch.after_step(self);
        }
        Ok(())
    }

    /// Up to `n` steps on a team of `threads` (see [`crate::team`] and the phase plan below).
    /// Returns the steps completed and whether the list must be rebuilt before the next
    /// force evaluation: the step in progress then stopped after its drift, and the next call
    /// (`at_forces`) resumes it at the forces.
    ///
    /// Phases of a step, each thread on its own parts (`TeamParts`), barrier after the first two:
    /// 1. drift: copies of the stretch of its behind pairs (for the earlier threads' sweeps), then
    ///    half kick, drift and placing of its free spheres and bodies (thread 0: the walls and
    ///    the prescribed spheres), each moved sphere tested against the rebuild limit;
    /// 2. kernel: its rows of pairs, each sphere's sums starting at its row, then the later
    ///    threads' pairs that reach its spheres (evaluated again from the copies; see
    ///    [`contact::ForceKernel`] for why the sums do not depend on the split);
    /// 3. kick: force sums and second half kick of its bodies, of its free spheres (thread 0: the
    ///    walls' force sums and half kicks, then the walls' observer), then, where the whole
    ///    state is observed, a barrier, that observer on thread 0, and a barrier. Phase 1 of the
    ///    next step needs no barrier before it: each thread's phase 1 reads only what its own
    ///    phases 2 and 3 wrote. So, except before an observation of the whole state and at the
    ///    last step, each thread does its phase 3 and its share of the next step's phase 1 in
    ///    one pass ([`integrate::kick_drift_bodies`]; thread 0's wall duties stay apart).
    fn team_steps(&mut self, n: u64, at_forces: bool, crew: &crate::team::Crew, watch: &mut Watch<'_>) -> (u64, bool) {
        let threads = crew.threads();
        use crate::team::{BreakOnUnwind, Col, SpinBarrier};
        use std::sync::atomic::{AtomicU64, Ordering};
        use crate::neighbor::farther;
        let (dt, g, scheme) = (self.dt, self.gravity, self.rotation);
        let ns = self.spheres.len();
        let parts = TeamParts::new(self, threads);
        let first_step = self.step;
        let record_every = self.record_every;
        self.contacts.parts.resize_with(threads, Vec::new);
        let records = Col::new(&mut self.contacts.parts);
        // Copies of the behind pairs' stretch for the sweeps of their spheres j (see
        // `contact::Incoming`), in `incoming` order (thread u's copies contiguous), taken by the
        // owner of row i before its sweep advances it.
        let mut incoming_xi = vec![glam::DVec3::ZERO; parts.incoming.len()];
        let incoming_xi = Col::new(&mut incoming_xi);
        let sc = integrate::SphereCols::new(&mut self.spheres);
        let bc = integrate::BodyCols::new(&mut self.bodies, ns);
        let xi = Col::new(&mut self.list.xi);
        // Thread 0 reaches the walls, the step counters, the profile and (for the observer) the
        // whole state through this pointer, never while another thread could touch them.
        let sim: *mut Simulation = self;
        let barrier = SpinBarrier::new(threads);
        // Each thread's largest squared displacement since the build (f64 bits), for the rebuild
        // test and the asleep pairs' level after the drift's barrier.
        let farthest2: Vec<AtomicU64> = (0..threads).map(|_| AtomicU64::new(0)).collect();
        let list = &self.list;
        let (free, prescribed) = (&self.free[..], &self.prescribed[..]);
        let kernel: &dyn contact::ForceKernel = self.kernel.as_deref().expect("kernel chosen in setup");
        let lim2 = list.displacement_limit2();
        // `Watch::whole_at` for every thread.
        let (every, watched) = (watch.every, watch.whole.is_some());
        let whole_at = |step_no: u64| seen_whole(watched, every, step_no);
        // Phase 1 for thread k (thread 0's extra duties are in its own loop). Returns the largest
        // squared displacement since the build of the spheres it moved (a NaN kept).
        // SAFETY (all phases): thread k writes only its parts (free spheres, bodies and their
        // spheres, pairs) and, for thread 0, the walls and prescribed spheres;
        // each phase reads only what earlier phases wrote before a barrier, or its own writes.
        // With `kicked`, its phase 3 of the step before in the same pass (the same numbers as
        // `kick` first; see `integrate::kick_drift_bodies`).
        let drift = |k: usize, kicked: bool| -> f64 {
            let x_ref = list.reference_positions();
            let mut m = 0.0;
            for &s in &free[parts.free(k)] {
                let s = s as usize;
                unsafe {
                    if kicked {
                        integrate::half_kick_sphere(sc, s, dt, g);
                    }
                    integrate::free_first_half_one(sc, s, dt, g);
                    m = farther(m, (sc.x.get(s) - x_ref[s]).length_squared());
                }
            }
            let bodies = parts.bodies(k);
            farther(m, unsafe {
                if kicked {
                    integrate::kick_drift_bodies(bc, sc, bodies, dt, g, scheme, x_ref)
                } else {
                    integrate::drift_bodies(bc, sc, bodies, dt, g, scheme, x_ref)
                }
            })
        };
        let kin = || unsafe { contact::SphereKin { x: sc.x.all(), v: sc.v.all(), w: sc.w.all(), r: sc.radius.all(), m: sc.mass.all() } };
        // Thread k's copies of the stretch of its behind pairs (rows it owns, stable since its
        // last sweep), for the earlier threads' sweeps after the next barrier.
        let snapshot = |k: usize| {
            for e in parts.behind_range(k) {
                unsafe { incoming_xi.set(parts.incoming_slot[e] as usize, xi.get(parts.behind[e] as usize)) };
            }
        };
        let forces = |k: usize, record: bool, level: u8| {
            let r = parts.pairs(k);
            let sr = parts.spheres(k);
            unsafe {
                let record = record.then(|| {
                    let v = records.at_mut(k);
                    v.clear();
                    v
                });
                let sweep = contact::Sweep {
                    lo: sr.start,
                    hi: sr.end,
                    xi: xi.range_mut(r),
                    f: sc.f.range_mut(sr.clone()),
                    t: sc.t.range_mut(sr),
                    incoming: contact::Incoming { order: parts.incoming(k), pairs: &parts.behind, firsts: &parts.behind_first, xi: incoming_xi.range_mut(parts.incoming_range(k)) },
                    record,
                };
                kernel.sweep(&kin(), contact::PairIndex { level, ..contact::PairIndex::of(list) }, sweep, dt);
            }
        };
        let kick = |k: usize| {
            unsafe { integrate::kick_bodies(bc, sc, parts.bodies(k), dt, g) };
            for &s in &free[parts.free(k)] {
                unsafe { integrate::half_kick_sphere(sc, s as usize, dt, g) };
            }
        };
        // One member's steps; `lead` runs thread 0's duties through `on_lead`. Returns the steps
        // done, whether the list must be rebuilt, and the asleep pairs' level reached.
        let member = |k: usize, mut on_lead: Option<&mut dyn FnMut(Duty) -> f64>| -> (u64, bool, u8) {
            let _guard = BreakOnUnwind(&barrier);
            let mut lead = |d: Duty| on_lead.as_mut().map_or(0.0, |f| f(d));
            // The level never falls between builds (`NeighborList::needs_rebuild`); a step resumed
            // at the forces after a rebuild has nobody moved since the build, and the list's
            // level is 0 then.
            let mut level = list.level;
            // This thread's drift of the coming step when its last kick did it too.
            let mut drifted: Option<f64> = None;
            for step in 0..n {
                // The stretch is as the last sweep left it, so the copies can be taken first.
                snapshot(k);
                if !(step == 0 && at_forces) {
                    let mine = match drifted.take() {
                        Some(m) => m,
                        None => drift(k, false),
                    };
                    let m = farther(mine, lead(Duty::Drift));
                    farthest2[k].store(m.to_bits(), Ordering::Relaxed);
                    lead(Duty::Lap(Phase::Drift));
                    barrier.wait();
                    lead(Duty::Lap(Phase::Wait));
                    let d2 = farthest2.iter().fold(0.0, |m, f| farther(m, f64::from_bits(f.load(Ordering::Relaxed))));
                    if crate::neighbor::past_limit(d2, lim2) {
                        return (step, true, level);
                    }
                    level = list.raised_level(level, d2);
                } else {
                    // Resumed at the forces after a rebuild: the copies must be visible.
                    barrier.wait();
                }
                let step_no = first_step + step + 1;
                let record = contact::records_at(record_every, step_no);
                forces(k, record, level);
                lead(Duty::Lap(Phase::Kernel));
                barrier.wait();
                lead(Duty::Lap(Phase::Wait));
                let whole = whole_at(step_no);
                let fused = !(whole || step + 1 == n);
                if fused {
                    drifted = Some(drift(k, true));
                } else {
                    kick(k);
                }
                lead(Duty::Kick { recorded: record.then_some(step_no), fused });
                if whole {
                    barrier.wait();
                    lead(Duty::Observe);
                    barrier.wait();
                }
            }
            (n, false, level)
        };
        let lead = || {
            // SAFETY: only thread 0 touches walls, counters and profile.
            let mut clock = PhaseClock::start(unsafe { (*sim).profile.is_some() });
            let mut duties = |d: Duty| -> f64 {
                match d {
                    Duty::Drift => {
                        let walls = unsafe { &mut (*sim).walls };
                        let mut m = 0.0;
                        let x_ref = list.reference_positions();
                        for w in walls.iter_mut() {
                            unsafe { w.half_kick_velocities(sc.v.range_mut(w.spheres()), dt) };
                        }
                        for &s in prescribed {
                            let s = s as usize;
                            let x = unsafe { integrate::prescribed_drift_one(sc, s, dt) };
                            m = farther(m, (x - x_ref[s]).length_squared());
                        }
                        m
                    }

                    Duty::Lap(p) => {
                        clock.lap(unsafe { &mut (*sim).profile }, |q| match p {
                            Phase::Drift => &mut q.first_half,
                            Phase::Kernel => &mut q.kernel,
                            Phase::Wait => &mut q.team_wait,
                        });
                        0.0
                    }
                    Duty::Kick { recorded, fused } => {
                        if recorded.is_some() {
                            unsafe { (*sim).contacts.step = recorded };
                        }
                        let walls = unsafe { &mut (*sim).walls };
                        for w in walls.iter_mut() {
                            unsafe {
                                w.sum_forces(sc.f.range(w.spheres()));
                                w.half_kick_velocities(sc.v.range_mut(w.spheres()), dt);
                            }
                        }
                        unsafe {
                            (*sim).step += 1;
                            (*sim).time += dt;
                        }
                        if let Some(f) = watch.walls.as_mut() {
                            // SAFETY: only thread 0 writes the walls, their spheres and the
                            // clock, and not while the view lives.
                            let (walls, step, time): (&Vec<crate::wall::Wall>, u64, f64) = unsafe { (&(*sim).walls, (*sim).step, (*sim).time) };
                            f(&unsafe { WallsNow::during_team(walls, sc.x.as_ptr(), ns, step, time, dt) });
                        }
                        clock.lap(unsafe { &mut (*sim).profile }, |q| {
                            q.steps += 1;
                            if fused {
                                &mut q.kick_drift
                            } else {
                                &mut q.second_half
                            }
                        });
                        0.0
                    }
                    Duty::Observe => {
                        if let Some(f) = watch.whole.as_mut() {
                            // SAFETY: every other thread waits at the barrier; the observer
                            // only reads.
                            f(unsafe { &*sim });
                        }
                        clock.restart();
                        0.0
                    }
                }
            };
            member(0, Some(&mut duties))
        };
        let (done, rebuild, level) = crew.run(
            &|k| {
                member(k, None);
            },
            lead,
        );
        self.list.level = level;
        (done, rebuild)
    }

    pub fn rotation_scheme(&self) -> RotationScheme {
        self.rotation
    }
}

/// Below this many spheres, or steps in one call, `run` steps one at a time (a team run
/// re-cuts its parts at every list rebuild, and starting threads costs about 0.1 ms here).
pub const TEAM_MIN_SPHERES: usize = 512;
/// The default of [`Simulation::parallel_min_spheres`]: below it a second thread costs more
/// than it gains on this kind of machine (two vCPUs; `cargo bench --bench scaling` and the
/// quick rod cell: 0.87 to 0.9 of the 1-thread rate at 1008 spheres, 0.77 to 1.0 at 1912, 1.05
/// to 1.5 from 7242 up).
pub const PARALLEL_MIN_SPHERES: usize = 4096;
pub const TEAM_MIN_STEPS: u64 = 8;

/// Each team thread's share, cut twice, as the two halves of a step are separated by barriers:
/// for the kernel, a contiguous range of spheres with the pairs whose first sphere is in it
/// (pairs are stored by rows i), balancing listed pairs (weight 0.94) and spheres (0.06, the
/// sums' store and row loop), a range's incoming pairs counted as its own (on the paper
/// scene the cut without them left the second thread 3.8% more pair evaluations, with them
/// 0.8%); for the drift and kick, a contiguous range of whole bodies and
/// free spheres, balancing bodies (0.8 each, a free sphere counting as one) and clump spheres
/// (0.2, placing). The weights are the shares measured at one thread on the paper scene
/// (`granalign bench --phases --scene validation/cases/paper_rods_liggghts.toml`: kernel 62% of
/// a step, drift and kick 38%, placing the spheres 19% of those). The two ranges of a thread
/// overlap all but a few boundary spheres when the spheres are in spatial order, so most of
/// what a thread reads stays in its own cache.
///
/// The pairs of thread k whose sphere j belongs to an earlier thread's kernel range are its
/// behind pairs (`behind[behind_at[k]..behind_at[k + 1]]`, all in pair order, their spheres i in
/// `behind_first`); `incoming[incoming_at[u]..incoming_at[u + 1]]` are the indices into `behind`
/// of those whose j belongs to thread u.
struct TeamParts {
    /// Kernel cuts (sphere indices).
    spheres: Vec<usize>,
    bodies: Vec<usize>,
    free: Vec<usize>,
    pairs: Vec<usize>,
    behind: Vec<u32>,
    behind_first: Vec<u32>,
    behind_at: Vec<usize>,
    incoming: Vec<u32>,
    incoming_at: Vec<usize>,
    /// Position in `incoming` of each behind pair.
    incoming_slot: Vec<u32>,
}

/// A run's observers (see [`Simulation::run_watching`]).
struct Watch<'w> {
    walls: Option<&'w mut dyn FnMut(&WallsNow)>,
    /// `whole` sees the steps whose number is a multiple of this (0: none).
    every: u64,
    whole: Option<&'w mut dyn FnMut(&Simulation)>,
}

/// Does an observer of the whole state (if `watched`) looking every `every` steps (0: never)
/// see the end of step `step_no`?
fn seen_whole(watched: bool, every: u64, step_no: u64) -> bool {
    watched && every > 0 && step_no.is_multiple_of(every)
}

impl Watch<'_> {
    /// Does `whole` see the end of step `step_no`?
    fn whole_at(&self, step_no: u64) -> bool {
        seen_whole(self.whole.is_some(), self.every, step_no)
    }

    /// Both observers after a step done at rest.
    fn after_step(&mut self, sim: &Simulation) {
        if let Some(f) = self.walls.as_mut() {
            f(&sim.walls_now());
        }
        if self.whole_at(sim.step) {
            if let Some(f) = self.whole.as_mut() {
                f(sim);
            }
        }
    }
}

/// Cuts of `0..n` into `threads` contiguous ranges of about equal summed `cost` plus each
/// range's `extra` (work that comes with the range but is not in `cost`: a kernel range's
/// incoming pairs), each cut moved by `align` (to the start of the body it falls in, for the
/// mover cuts).
fn balanced_cuts(n: usize, threads: usize, cost: impl Fn(usize) -> f64, align: impl Fn(usize) -> usize, extra: &[f64]) -> Vec<usize> {
    debug_assert_eq!(extra.len(), threads);
    let total: f64 = (0..n).map(&cost).sum();
    let all = total + extra.iter().sum::<f64>();
    let mut cuts = vec![0usize; threads + 1];
    let (mut s, mut acc, mut before) = (0usize, 0.0, 0.0);
    for k in 1..threads {
        // Ranges 0..k carry k shares of the whole, their extras included.
        before += extra[k - 1];
        let target = all * k as f64 / threads as f64 - before;
        while s < n && acc < target {
            acc += cost(s);
            s += 1;
        }
        cuts[k] = if s < n { align(s) } else { s }.max(cuts[k - 1]);
    }
    cuts[threads] = n;
    cuts
}

/// The pairs of each kernel range (`spheres` cuts) whose sphere j lies before it, in pair order
/// with their spheres i and each range's start in them; then, per range u, the indices into
/// those of the ones whose j lies in u (see [`TeamParts`]).
#[allow(clippy::type_complexity)]
fn behind_and_incoming(spheres: &[usize], rows: &[u32], partners: &[Partner]) -> ((Vec<u32>, Vec<u32>, Vec<usize>), (Vec<u32>, Vec<usize>)) {
    let threads = spheres.len() - 1;
    let (mut behind, mut behind_first, mut behind_at) = (Vec::new(), Vec::new(), vec![0]);
    for k in 0..threads {
        let lo = spheres[k] as u32;
        for i in spheres[k]..spheres[k + 1] {
            // A row is sorted by j: its behind pairs are a prefix of it (most rows have none;
            // scanning every pair was 130 us a rebuild on the paper scene).
            for p in rows[i] as usize..rows[i + 1] as usize {
                if partners[p].j >= lo {
                    break;
                }
                behind.push(p as u32);
                behind_first.push(i as u32);
            }
        }
        behind_at.push(behind.len());
    }
    let (mut incoming, mut incoming_at) = (Vec::new(), vec![0]);
    for u in 0..threads {
        let (lo, hi) = (spheres[u] as u32, spheres[u + 1] as u32);
        incoming.extend(behind.iter().enumerate().filter(|(_, &p)| (lo..hi).contains(&partners[p as usize].j)).map(|(e, _)| e as u32));
        incoming_at.push(incoming.len());
    }
    ((behind, behind_first, behind_at), (incoming, incoming_at))
}

impl TeamParts {
    fn new(sim: &Simulation, threads: usize) -> Self {
        use crate::state::{Motion, NO_BODY};
        let ns = sim.spheres.len();
        let rows = sim.list.row_starts();
        let np = sim.list.len();
        let first = &sim.bodies.first;
        let (body, motion) = (&sim.spheres.body, &sim.spheres.motion);
        let per = |share: f64, count: usize| if count > 0 { share / count as f64 } else { 0.0 };
        let (w_pair, w_sphere) = (per(0.94, np), per(0.06, ns));
        let partners = &sim.list.partners;
        // The kernel cuts, twice: a range also evaluates its incoming pairs again (a later
        // range's pairs that reach its spheres; on the paper scene 450-480 of 25,000 at 2
        // threads, nearly all the bottom wall's contacts: the wall's spheres are stored last, so
        // their rows are the last range's, and the grains they touch are the first range's), so
        // the second cut gives each range its first cut's incoming pairs as extra work.
        let kernel_cost = |s: usize| w_sphere + w_pair * (rows[s + 1] - rows[s]) as f64;
        let first_cut = balanced_cuts(ns, threads, kernel_cost, |s| s, &vec![0.0; threads]);
        let (_, (_, incoming_at)) = behind_and_incoming(&first_cut, rows, partners);
        let extra: Vec<f64> = incoming_at.windows(2).map(|w| w_pair * (w[1] - w[0]) as f64).collect();
        let spheres = balanced_cuts(ns, threads, kernel_cost, |s| s, &extra);
        let movers = sim.bodies.len() + sim.free.len();
        let clump_spheres = motion.iter().filter(|m| **m == Motion::Clump).count();
        let (w_mover, w_placed) = (per(0.8, movers), per(0.2, clump_spheres));
        let mover_cost = |s: usize| match motion[s] {
            Motion::Free => w_mover,
            Motion::Clump => w_placed + if first[body[s] as usize] as usize == s { w_mover } else { 0.0 },
            Motion::Prescribed => 0.0,
        };
        // Do not split a body: move the cut to the start of the body it falls in.
        let body_start = |s: usize| if body[s] != NO_BODY { first[body[s] as usize] as usize } else { s };
        let mover_cuts = balanced_cuts(ns, threads, mover_cost, body_start, &vec![0.0; threads]);
        let bodies = mover_cuts.iter().map(|&c| first.partition_point(|&f| (f as usize) < c)).collect();
        debug_assert!(sim.free.windows(2).all(|w| w[0] < w[1]), "free spheres out of order");
        let free = mover_cuts.iter().map(|&c| sim.free.partition_point(|&f| (f as usize) < c)).collect();
        let pairs: Vec<usize> = spheres.iter().map(|&c| rows[c] as usize).collect();
        let ((behind, behind_first, behind_at), (incoming, incoming_at)) = behind_and_incoming(&spheres, rows, partners);
        let mut incoming_slot = vec![0u32; behind.len()];
        for (m, &e) in incoming.iter().enumerate() {
            incoming_slot[e as usize] = m as u32;
        }
        Self { spheres, bodies, free, pairs, behind, behind_first, behind_at, incoming, incoming_at, incoming_slot }
    }
    fn behind_range(&self, k: usize) -> std::ops::Range<usize> {
        self.behind_at[k]..self.behind_at[k + 1]
    }
    fn incoming_range(&self, k: usize) -> std::ops::Range<usize> {
        self.incoming_at[k]..self.incoming_at[k + 1]
    }
    fn incoming(&self, k: usize) -> &[u32] {
        &self.incoming[self.incoming_range(k)]
    }
    fn spheres(&self, k: usize) -> std::ops::Range<usize> {
        self.spheres[k]..self.spheres[k + 1]
    }
    fn bodies(&self, k: usize) -> std::ops::Range<usize> {
        self.bodies[k]..self.bodies[k + 1]
    }
    fn free(&self, k: usize) -> std::ops::Range<usize> {
        self.free[k]..self.free[k + 1]
    }
    fn pairs(&self, k: usize) -> std::ops::Range<usize> {
        self.pairs[k]..self.pairs[k + 1]
    }
}

/// Thread 0's duties in a team step, besides its share of the items.
#[derive(Clone, Copy)]
enum Duty {
    Drift,
    Lap(Phase),
    /// The end of a step: its number if its contacts were recorded, and whether the members'
    /// kicks did the next step's drift too (for the profile).
    Kick { recorded: Option<u64>, fused: bool },
    Observe,
}
#[derive(Clone, Copy)]
enum Phase {
    Drift,
    Kernel,
    Wait,
}

/// Wall-clock seconds spent in each phase of [`Simulation::step`], summed over the steps run
/// while `Simulation::profile` is `Some` (off by default: then each phase costs one branch).
/// For finding what binds a run, e.g. the serial parts at 2 threads (`granalign bench --phases`).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct StepProfile {
    pub steps: u64,
    pub rebuilds: u64,
    /// Half kick and drift of free spheres, bodies and walls; prescribed drift.
    pub first_half: f64,
    /// Clump spheres follow their bodies.
    pub place_spheres: f64,
    /// The displacement test against skin/2.
    pub rebuild_check: f64,
    /// Wrapping into the box and the Verlet list build with its history carry.
    pub rebuild: f64,
    /// Pair forces (the contact law, added to both spheres; on a team a pair between two
    /// threads' spheres is evaluated by both, each adding to its own sphere).
    pub kernel: f64,
    /// Body and wall force sums.
    pub body_sums: f64,
    /// Second half kicks.
    pub second_half: f64,
    /// On a team between observations of the whole state: second half kicks with the next
    /// step's drift in one pass (the first half then holds only the walls' drift).
    pub kick_drift: f64,
    /// On a team: thread 0's time waiting at the barriers (the others' excess work, and the
    /// barrier itself). In a team the drift includes placing the spheres and the rebuild test,
    /// the second half the body force sums.
    pub team_wait: f64,
}

impl StepProfile {
    /// (phase name, seconds) in step order.
    pub fn phases(&self) -> [(&'static str, f64); 9] {
        [
            ("first_half", self.first_half),
            ("place_spheres", self.place_spheres),
            ("rebuild_check", self.rebuild_check),
            ("rebuild", self.rebuild),
            ("kernel", self.kernel),
            ("body_sums", self.body_sums),
            ("second_half", self.second_half),
            ("kick_drift", self.kick_drift),
            ("team_wait", self.team_wait),
        ]
    }
}

/// A lap timer that does nothing when profiling is off.
struct PhaseClock(Option<Instant>);

impl PhaseClock {
    fn start(on: bool) -> Self {
        PhaseClock(on.then(Instant::now))
    }
    fn restart(&mut self) {
        if let Some(t) = &mut self.0 {
            *t = Instant::now();
        }
    }
    /// Add the time since the last lap to the field `pick` chooses, and start the next lap.
    #[inline]
    fn lap(&mut self, profile: &mut Option<StepProfile>, pick: impl FnOnce(&mut StepProfile) -> &mut f64) {
        if let (Some(t), Some(p)) = (&mut self.0, profile.as_mut()) {
            let now = Instant::now();
            *pick(p) += (now - *t).as_secs_f64();
            *t = now;
        }
    }
}

/// Wrap free spheres and body centres into the periodic box (bodies carry their spheres along).
fn wrap_into_box(sim: &mut Simulation) {
    let d: Domain = sim.domain;
    if !d.periodic.iter().any(|p| *p) {
        return;
    }
    for &s in sim.free.iter().chain(sim.prescribed.iter()) {
        let s = s as usize;
        sim.spheres.x[s] = d.wrap(sim.spheres.x[s]);
    }
    // Only the bodies that wrapped are placed again (a few per rebuild in a shear cell; placing
    // the others would rewrite their spheres with the same bits, as nothing moved them since
    // the drift placed them).
    let bc = integrate::BodyCols::new(&mut sim.bodies, sim.spheres.len());
    let sc = integrate::SphereCols::new(&mut sim.spheres);
    for k in 0..bc.len() {
        // SAFETY: one thread; body k and its spheres are in range (checked by BodyCols).
        unsafe {
            let x = bc.x.get(k);
            let y = d.wrap(x);
            if y != x {
                bc.x.set(k, y);
                integrate::place_body(bc, sc, k, &[]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::balanced_cuts;

    #[test]
    fn cuts_balance_cost_plus_each_ranges_extra() {
        // 100 items of cost 1: equal shares without extras.
        let unit = |_: usize| 1.0;
        assert_eq!(balanced_cuts(100, 2, unit, |s| s, &[0.0, 0.0]), vec![0, 50, 100]);
        assert_eq!(balanced_cuts(100, 4, unit, |s| s, &[0.0; 4]), vec![0, 25, 50, 75, 100]);
        // The second range brings 10 units of its own: loads (55, 45 + 10).
        assert_eq!(balanced_cuts(100, 2, unit, |s| s, &[0.0, 10.0]), vec![0, 55, 100]);
        // Three ranges, extras 0, 6, 3: total 109, each ~36.3: cuts where 0..k holds k shares
        // minus the extras before k.
        let c = balanced_cuts(100, 3, unit, |s| s, &[0.0, 6.0, 3.0]);
        let load = |k: usize, extra: f64| (c[k + 1] - c[k]) as f64 + extra;
        let loads = [load(0, 0.0), load(1, 6.0), load(2, 3.0)];
        assert!(loads.iter().all(|l| (l - 109.0 / 3.0).abs() <= 1.0), "{c:?}: loads {loads:?}");
        // Alignment moves a cut to the start of its block (bodies of 8 items).
        assert_eq!(balanced_cuts(100, 2, unit, |s| s - s % 8, &[0.0, 10.0]), vec![0, 48, 100]);
    }
}
