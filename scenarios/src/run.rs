//! `granalign run` for plain scenes: step, write the trajectory and the summary.
use crate::checkpoint::{Kind, RunControl, RunOptions, Start};
use crate::error::RunError;
use crate::scene::{Scene, SceneError};
use granalign_engine::timestep::StepChoice;
use granalign_engine::Simulation;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;
use std::time::Instant;

/// The trajectory header (one row per scene particle per output step).
pub const TRAJECTORY_HEADER: &str = "step,time,id,x,y,z,vx,vy,vz,wx,wy,wz,qw,qx,qy,qz";

/// Append one output step of every scene particle. Numbers are written in Rust's shortest
/// round-trip form, so the file is exact and byte-identical for identical states.
pub fn write_trajectory_rows(sim: &Simulation, out: &mut impl Write) -> std::io::Result<()> {
    for p in 0..sim.particles.len() {
        let (x, v, w, q) = sim.particle_state(p);
        writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            sim.step, sim.time, p, x.x, x.y, x.z, v.x, v.y, v.z, w.x, w.y, w.z, q.w, q.x, q.y, q.z
        )?;
    }
    Ok(())
}

#[derive(Serialize)]
pub struct RunSummary {
    pub steps: u64,
    pub time: f64,
    pub dt: f64,
    pub contact_time: f64,
    pub steps_per_contact: f64,
    pub spheres: usize,
    pub bodies: usize,
    pub particles: usize,
    pub neighbor_builds: u64,
    pub kinetic_energy_start: f64,
    pub kinetic_energy_end: f64,
    pub wall_s: f64,
    pub sphere_steps_per_s: f64,
}

/// The files a run writes into its output directory. A new run writes its own beside them and
/// they replace the earlier run's only when the run publishes (`crate::outdir`), so a refused
/// or early-failing run leaves an earlier run's results untouched and the directory never
/// mixes two runs' results.
pub const OUTPUT_FILES: [&str; 4] = ["summary.json", "trajectory.csv", "timeseries.csv", "profile.csv"];

pub use crate::error::writing;

/// Create `out_dir` if needed (nothing in it is touched): done first, so that a bad `--out`
/// is named before any work.
pub fn ensure_out_dir(out_dir: &Path) -> Result<(), SceneError> {
    if out_dir.exists() && !out_dir.is_dir() {
        return Err(SceneError(format!("--out {}: exists and is not a directory", out_dir.display())));
    }
    std::fs::create_dir_all(out_dir).map_err(|e| SceneError(format!("--out {}: cannot create the output directory: {e}", out_dir.display())))
}

/// With VTK frames asked for (`output.vtk_every` > 0), their directory `out_dir/vtk` must be
/// one or not exist yet: checked before the run starts (a file there failed the run at its
/// first frame).
pub fn ensure_vtk_dir(out_dir: &Path, vtk_every: u64) -> Result<(), SceneError> {
    let dir = out_dir.join("vtk");
    if vtk_every > 0 && dir.exists() && !dir.is_dir() {
        return Err(SceneError(format!("output.vtk_every = {vtk_every}: {} exists and is not a directory (the VTK frames go there)", dir.display())));
    }
    Ok(())
}

/// The deepest overlap a plain scene may start with, as a fraction of the smaller radius
/// ([`granalign_engine::Simulation::deepest_overlap`]): far past the small overlaps the contact
/// laws model (93% flung two spheres apart at 84 times their speed).
pub const MAX_START_OVERLAP: f64 = 0.5;

/// Run a plain scene into `out_dir` (trajectory.csv, summary.json).
pub fn run_plain(scene: &Scene, out_dir: &Path, quiet: bool) -> Result<RunSummary, RunError> {
    plain(scene, Start::Fresh(out_dir), &RunOptions::new(quiet))
}

/// [`run_plain`] with the options of [`RunOptions`] (a stop after some steps).
pub fn run_plain_with(scene: &Scene, out_dir: &Path, opts: &RunOptions) -> Result<RunSummary, RunError> {
    plain(scene, Start::Fresh(out_dir), opts)
}

/// The loop state of a plain run beyond the engine's (for its checkpoints).
#[derive(Serialize, Deserialize)]
pub struct PlainState {
    pub kinetic_energy_start: f64,
}

/// Steps between two safe points of a plain run (checkpoints due and stop requests are looked
/// at there).
pub const PLAIN_CHUNK: u64 = 200;

/// [`run_plain`] of the simulation `scene` built (`Scene::build`) and then changed, for tests
/// that set a state no scene file can give (e.g. moments of inertia past the scene's bounds).
pub fn run_plain_built(scene: &Scene, sim: Simulation, choice: StepChoice, out_dir: &Path, quiet: bool) -> Result<RunSummary, RunError> {
    plain_from(scene, sim, choice, Start::Fresh(out_dir), &RunOptions::new(quiet))
}

/// A plain run, new or resumed from a checkpoint ([`crate::checkpoint::resume`]).
pub(crate) fn plain(scene: &Scene, start: Start<'_, PlainState>, opts: &RunOptions) -> Result<RunSummary, RunError> {
    let (sim, choice) = scene.build()?;
    plain_from(scene, sim, choice, start, opts)
}

fn plain_from(scene: &Scene, mut sim: Simulation, choice: StepChoice, start: Start<'_, PlainState>, opts: &RunOptions) -> Result<RunSummary, RunError> {
    if !opts.quiet {
        eprintln!("granalign: {choice}");
    }
    let (mut ctl, state) = match start {
        Start::Fresh(out_dir) => {
            let ctl = RunControl::open(out_dir, scene, Kind::Plain, opts)?;
            ensure_vtk_dir(out_dir, scene.output.vtk_every)?;
            sim.setup().map_err(|e| SceneError(e.to_string()))?;
            // A sphere by the scene particle it belongs to.
            let name = |s: usize| sim.particle_of_spheres()[s].map(|p| format!("particle[{p}]")).unwrap_or(format!("sphere {s}"));
            if let Some((i, j)) = sim.coincident_spheres() {
                return Err(SceneError(format!("{} and {} have spheres at the same point: their contact has no normal direction; move them apart", name(i), name(j))).into());
            }
            if let Some((i, j, depth)) = sim.deepest_overlap().filter(|o| o.2 > MAX_START_OVERLAP) {
                return Err(SceneError(format!(
                    "{} and {} start overlapping by {depth:.3} of the smaller sphere's radius, more than {MAX_START_OVERLAP}: the contact law is meant for small overlaps, and this one would fling them apart far faster than the time step was chosen for; move them apart",
                    name(i),
                    name(j)
                ))
                .into());
            }
            (ctl, PlainState { kinetic_energy_start: sim.kinetic_energy() })
        }
        Start::Resumed(r) => {
            let r = *r;
            sim = r.sim;
            (r.control, r.state)
        }
    };
    let result = plain_steps(scene, &mut sim, &choice, &mut ctl, &state);
    ctl.finish(result)
}

/// The steps of a plain run from `sim` (new: at step 0, set up and checked) to the end.
fn plain_steps(scene: &Scene, sim: &mut Simulation, choice: &StepChoice, ctl: &mut RunControl, state: &PlainState) -> Result<RunSummary, RunError> {
    let resumed = ctl.is_resumed();
    ctl.begin()?;
    let traj_path = ctl.dir().join("trajectory.csv");
    let io = writing(&traj_path);
    let mut traj = ctl.output("trajectory.csv")?;
    let every = scene.output.every;
    // The guards (scenarios/src/guard.rs): set up from the state the steps start from; every
    // row written has passed them, and so has every checkpoint (taken after a chunk's check).
    let mut guard = crate::guard::Guard::plain(sim, choice);
    if !resumed {
        writeln!(traj, "{TRAJECTORY_HEADER}").map_err(&io)?;
        if every > 0 {
            crate::guard::trajectory_rows_finite(sim).map_err(RunError::Guard)?;
            write_trajectory_rows(sim, &mut traj).map_err(&io)?;
        }
    }
    let e0 = state.kinetic_energy_start;
    let t0 = Instant::now();
    while sim.step < scene.time.steps {
        let end = ctl.chunk_end(sim.step, scene.time.steps, PLAIN_CHUNK);
        let vtk_dir = ctl.vtk_dir();
        // The whole state only at the steps written or guarded (so the team steps between them
        // in one pass per step, `Simulation::run_watching`).
        let seen_every = gcd(gcd(every, scene.output.vtk_every), guard.start_chunk());
        // The first write error (naming the file) or the guard's stop; the run then stops writing.
        let mut failed: Option<RunError> = None;
        sim.run_watching(end - sim.step, seen_every, |_| {}, |s| {
            if failed.is_some() {
                return;
            }
            let writes = every > 0 && s.step % every == 0;
            if guard.due(s.step) || writes {
                failed = guard.check(s).and_then(|_| if writes { crate::guard::trajectory_rows_finite(s) } else { Ok(()) }).err().map(RunError::Guard);
            }
            if failed.is_none() && writes {
                failed = write_trajectory_rows(s, &mut traj).err().map(&io);
            }
            if failed.is_none() && scene.output.vtk_every > 0 && s.step % scene.output.vtk_every == 0 {
                failed = crate::vtk::write_frame(s, &vtk_dir, s.step).err().map(|e| RunError::Failed(format!("writing a VTK frame: {e}")));
            }
        })
        .map_err(|e| guard.step_error(sim, e))?;
        if failed.is_none() {
            failed = guard.check(sim).err().map(RunError::Guard);
        }
        if let Some(e) = failed {
            ctl.note_step(sim.step);
            traj.flush().map_err(&io)?;
            return Err(e);
        }
        ctl.safe_point(sim, state, &mut [&mut traj])?;
    }
    traj.flush().map_err(&io)?;
    let wall_s = t0.elapsed().as_secs_f64();
    let e1 = sim.kinetic_energy();
    Ok(RunSummary {
        steps: sim.step,
        time: sim.time,
        dt: sim.dt,
        contact_time: choice.t_c,
        steps_per_contact: choice.steps_per_contact,
        spheres: sim.spheres.len(),
        bodies: sim.bodies.len(),
        particles: sim.particles.len(),
        neighbor_builds: sim.list.builds,
        kinetic_energy_start: e0,
        kinetic_energy_end: e1,
        wall_s,
        sphere_steps_per_s: if wall_s > 0.0 { sim.spheres.len() as f64 * sim.step as f64 / wall_s } else { 0.0 },
    })
}

/// Greatest common divisor, gcd(a, 0) = a: the steps that are multiples of both periods'
/// divisor include every step either writes at.
pub fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 { a } else { gcd(b, a % b) }
}
