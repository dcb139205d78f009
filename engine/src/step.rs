//! One time step, in order. Each line is one module's job:
//!
//! 1. `integrate`: first half kick and drift of free spheres and bodies; `wall`: half kick of the
//!    wall's normal motion; prescribed spheres (walls included) drift;
//! 2. `integrate::place_body_spheres`: clump spheres follow their bodies;
//! 3. `neighbor`: rebuild the Verlet list if a sphere moved more than skin/2 (wrapping positions
//!    into the periodic box first);
//! 4. `contact`: pair forces (tangential stretch advanced), gathered per sphere in fixed order;
//! 5. `integrate`: body force sums and second half kicks; `wall`: second half kick.
use crate::domain::Domain;
use crate::integrate::{self, RotationScheme};
use crate::neighbor::NeighborError;
use crate::simulation::Simulation;
use crate::state::Motion;
use crate::{contact, timestep};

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
            if sp.motion[s] != Motion::Prescribed {
                mmin = mmin.min(sp.mass[s]);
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
        let c = timestep::choose(m, k, v_ref, explicit_dt, steps_per_contact)?;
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
        self.spheres.shrink_to_fit();
        self.rebuild()?;
        self.forces(0.0);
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

    fn rebuild(&mut self) -> Result<(), StepError> {
        wrap_into_box(self);
        self.list.build(&self.spheres, &self.domain)?;
        Ok(())
    }

    /// Forces on every sphere, body and wall from the current positions and velocities.
    fn forces(&mut self, dt: f64) {
        let kernel = self.kernel.as_ref().expect("kernel chosen in setup");
        kernel.compute(&self.spheres, &mut self.list, &mut self.pair, dt);
        contact::gather(&self.list, &self.pair, &self.spheres.radius, &mut self.spheres.f, &mut self.spheres.t);
        integrate::sum_body_forces(&mut self.bodies, &self.spheres);
        for w in &mut self.walls {
            w.gather_force(&self.spheres);
        }
    }

    /// Advance one step of length `self.dt`.
    pub fn step(&mut self) -> Result<(), StepError> {
        if !self.ready {
            self.refresh()?;
        }
        let (dt, g) = (self.dt, self.gravity);
        integrate::free_first_half(&mut self.spheres, &self.free, dt, g);
        integrate::bodies_first_half(&mut self.bodies, dt, g, self.rotation);
        for w in &mut self.walls {
            w.half_kick(&mut self.spheres, dt);
        }
        integrate::prescribed_drift(&mut self.spheres, &self.prescribed, dt);
        integrate::place_body_spheres(&self.bodies, &mut self.spheres);
        if self.list.needs_rebuild(&self.spheres.x) {
            self.rebuild()?;
        }
        self.forces(dt);
        integrate::bodies_second_half(&mut self.bodies, &mut self.spheres, dt, g);
        integrate::free_second_half(&mut self.spheres, &self.free, dt, g);
        for w in &mut self.walls {
            w.half_kick(&mut self.spheres, dt);
        }
        self.step += 1;
        self.time += dt;
        Ok(())
    }

    /// Advance `n` steps.
    pub fn run(&mut self, n: u64) -> Result<(), StepError> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    pub fn rotation_scheme(&self) -> RotationScheme {
        self.rotation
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
    let mut moved = false;
    for k in 0..sim.bodies.len() {
        let y = d.wrap(sim.bodies.x[k]);
        if y != sim.bodies.x[k] {
            sim.bodies.x[k] = y;
            moved = true;
        }
    }
    if moved {
        integrate::place_body_spheres(&sim.bodies, &mut sim.spheres);
    }
}
