//! `granalign run` for plain scenes: step, write the trajectory and the summary.
use crate::error::RunError;
use crate::scene::{Scene, SceneError};
use granalign_engine::Simulation;
use serde::Serialize;
use std::fs::File;
use std::io::{BufWriter, Write};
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

/// The files a run writes into its output directory: `clear_outputs` removes them when a run
/// starts (after every check of the scene has passed: a refused scene leaves an earlier run's
/// results untouched), so that the directory never mixes two runs' results (a run that fails
/// part way leaves only its own partial files, never an older run's summary).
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
/// one or not exist yet: checked before anything is cleared (a file there failed the run at its
/// first frame, after the earlier run's outputs were gone).
pub fn ensure_vtk_dir(out_dir: &Path, vtk_every: u64) -> Result<(), SceneError> {
    let dir = out_dir.join("vtk");
    if vtk_every > 0 && dir.exists() && !dir.is_dir() {
        return Err(SceneError(format!("output.vtk_every = {vtk_every}: {} exists and is not a directory (the VTK frames go there)", dir.display())));
    }
    Ok(())
}

/// Create `out_dir` and remove what an earlier run wrote there ([`OUTPUT_FILES`] and the VTK
/// frames `vtk/spheres_*.vtk`, `vtk/grains_*.vtk`); nothing else is touched. Called when the
/// run starts, once every check of the scene has passed.
pub fn clear_outputs(out_dir: &Path) -> Result<(), SceneError> {
    ensure_out_dir(out_dir)?;
    let remove = |p: &Path| match std::fs::remove_file(p) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(SceneError(format!("cannot remove the earlier run's {}: {e}", p.display()))),
        _ => Ok(()),
    };
    for f in OUTPUT_FILES {
        remove(&out_dir.join(f))?;
    }
    if let Ok(frames) = std::fs::read_dir(out_dir.join("vtk")) {
        for e in frames.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.ends_with(".vtk") && (name.starts_with("spheres_") || name.starts_with("grains_")) {
                remove(&e.path())?;
            }
        }
    }
    Ok(())
}

/// The deepest overlap a plain scene may start with, as a fraction of the smaller radius
/// ([`granalign_engine::Simulation::deepest_overlap`]): far past the small overlaps the contact
/// laws model (93% flung two spheres apart at 84 times their speed).
pub const MAX_START_OVERLAP: f64 = 0.5;

/// Run a plain scene into `out_dir` (trajectory.csv, summary.json).
pub fn run_plain(scene: &Scene, out_dir: &Path, quiet: bool) -> Result<RunSummary, RunError> {
    let (sim, choice) = scene.build()?;
    run_plain_built(scene, sim, choice, out_dir, quiet)
}

/// [`run_plain`] of the simulation `scene` built (`Scene::build`), for tests that change the
/// built state first.
pub fn run_plain_built(scene: &Scene, mut sim: Simulation, choice: granalign_engine::timestep::StepChoice, out_dir: &Path, quiet: bool) -> Result<RunSummary, RunError> {
    if !quiet {
        eprintln!("granalign: {choice}");
    }
    ensure_out_dir(out_dir)?;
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
    clear_outputs(out_dir)?;
    let traj_path = out_dir.join("trajectory.csv");
    let io = writing(&traj_path);
    let mut traj = BufWriter::new(File::create(&traj_path).map_err(&io)?);
    writeln!(traj, "{TRAJECTORY_HEADER}").map_err(&io)?;
    let e0 = sim.kinetic_energy();
    let every = scene.output.every;
    let t0 = Instant::now();
    let mut guard = crate::guard::Guard::plain(&sim, &choice);
    if every > 0 {
        crate::guard::trajectory_rows_finite(&sim).map_err(RunError::Guard)?;
        write_trajectory_rows(&sim, &mut traj).map_err(&io)?;
    }
    // The first write error, as its message (naming the file), or the guard's stop: the run
    // then stops at the end of its chunk of steps, writing nothing more.
    let mut failed: Option<RunError> = None;
    while sim.step < scene.time.steps && failed.is_none() {
        // The whole state only at the steps written or guarded (so the team steps between them
        // in one pass per step, `Simulation::run_watching`).
        let seen_every = gcd(gcd(every, scene.output.vtk_every), guard.start_chunk());
        sim.run_watching(GUARD_CHUNK.min(scene.time.steps - sim.step), seen_every, |_| {}, |s| {
            if failed.is_some() {
                return;
            }
            let writes = every > 0 && s.step % every == 0;
            if guard.due(s.step) || writes {
                failed = guard.check(s).and_then(|_| if writes { crate::guard::trajectory_rows_finite(s) } else { Ok(()) }).err().map(RunError::Guard);
            }
            if failed.is_none() && writes {
                failed = write_trajectory_rows(s, &mut traj).err().map(|e| io(e));
            }
            if failed.is_none() && scene.output.vtk_every > 0 && s.step % scene.output.vtk_every == 0 {
                failed = crate::vtk::write_frame(s, &out_dir.join("vtk"), s.step).err().map(|e| RunError::Failed(format!("writing a VTK frame: {e}")));
            }
        })
        .map_err(|e| guard.step_error(&sim, e))?;
    }
    if let Some(e) = failed {
        traj.flush().map_err(&io)?;
        if matches!(e, RunError::Guard(_)) {
            crate::guard::checkpoint_on_guard_stop(&sim, &guard, out_dir);
        }
        return Err(e);
    }
    traj.flush().map_err(&io)?;
    let wall_s = t0.elapsed().as_secs_f64();
    let e1 = sim.kinetic_energy();
    let summary = RunSummary {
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
    };
    let json = serde_json::to_string_pretty(&summary).expect("summary serialises");
    let summary_path = out_dir.join("summary.json");
    std::fs::write(&summary_path, json).map_err(writing(&summary_path))?;
    Ok(summary)
}

/// The most steps a plain run takes between two looks at whether a guard stopped it (and
/// between two updates of the guard's cadence).
const GUARD_CHUNK: u64 = 200;

/// Greatest common divisor, gcd(a, 0) = a: the steps that are multiples of both periods'
/// divisor include every step either writes at.
pub fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 { a } else { gcd(b, a % b) }
}
