//! VTK output (legacy ASCII polydata, opened by ParaView): per frame, the spheres (centres, with
//! radius, body id and the body's orientation vector as point data) and the grains (centres of
//! mass with their symmetry axis k), both in scene order from frame to frame.
use granalign_engine::observe::body_axis;
use granalign_engine::state::NO_BODY;
use granalign_engine::{Particle, Simulation};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// The spheres and the bodies in scene order, whatever order the engine stores them in (it
/// sorts them in space, see `granalign_engine::order`): the scene particles' spheres (a clump's
/// in its template's order), then the walls' spheres; the clumps in scene order; and each
/// stored body's place in that order (its `body_id`: the same from frame to frame).
struct SceneOrder {
    spheres: Vec<usize>,
    bodies: Vec<usize>,
    body_id: Vec<i64>,
}

impl SceneOrder {
    fn of(sim: &Simulation) -> Self {
        let (sp, bd) = (&sim.spheres, &sim.bodies);
        let mut spheres = Vec::with_capacity(sp.len());
        let mut bodies = Vec::with_capacity(bd.len());
        let mut listed = vec![false; sp.len()];
        for p in &sim.particles {
            match *p {
                Particle::Sphere(s) => spheres.push(s as usize),
                Particle::Body(b) => {
                    bodies.push(b as usize);
                    spheres.extend(bd.first[b as usize] as usize..(bd.first[b as usize] + bd.count[b as usize]) as usize);
                }
            }
        }
        for &s in &spheres {
            listed[s] = true;
        }
        spheres.extend((0..sp.len()).filter(|&s| !listed[s]));
        let mut body_id = vec![-1i64; bd.len()];
        for (k, &b) in bodies.iter().enumerate() {
            body_id[b] = k as i64;
        }
        Self { spheres, bodies, body_id }
    }
}

/// Write the frame of step `step` into `dir` (`spheres_*.vtk`, `grains_*.vtk`); an error names
/// the file.
pub fn write_frame(sim: &Simulation, dir: &Path, step: u64) -> std::io::Result<()> {
    let named = |p: std::path::PathBuf| move |e: std::io::Error| std::io::Error::new(e.kind(), format!("{}: {e}", p.display()));
    std::fs::create_dir_all(dir).map_err(named(dir.to_path_buf()))?;
    let order = SceneOrder::of(sim);
    let spheres = dir.join(format!("spheres_{step:010}.vtk"));
    write_spheres(sim, &order, &spheres, step).map_err(named(spheres.clone()))?;
    let grains = dir.join(format!("grains_{step:010}.vtk"));
    write_grains(sim, &order, &grains, step).map_err(named(grains.clone()))
}

fn write_spheres(sim: &Simulation, order: &SceneOrder, path: &Path, step: u64) -> std::io::Result<()> {
    let sp = &sim.spheres;
    let mut w = BufWriter::new(File::create(path)?);
    writeln!(w, "# vtk DataFile Version 3.0\ngranalign spheres step {step}\nASCII\nDATASET POLYDATA\nPOINTS {} double", sp.len())?;
    for &s in &order.spheres {
        let x = sp.x[s];
        writeln!(w, "{} {} {}", x.x, x.y, x.z)?;
    }
    writeln!(w, "VERTICES {} {}", sp.len(), 2 * sp.len())?;
    for s in 0..sp.len() {
        writeln!(w, "1 {s}")?;
    }
    writeln!(w, "POINT_DATA {}\nSCALARS radius double 1\nLOOKUP_TABLE default", sp.len())?;
    for &s in &order.spheres {
        writeln!(w, "{}", sp.radius[s])?;
    }
    writeln!(w, "SCALARS body_id int 1\nLOOKUP_TABLE default")?;
    for &s in &order.spheres {
        let b = sp.body[s];
        writeln!(w, "{}", if b == NO_BODY { -1 } else { order.body_id[b as usize] })?;
    }
    writeln!(w, "VECTORS orientation double")?;
    for &s in &order.spheres {
        let b = sp.body[s];
        let k = if b == NO_BODY { granalign_engine::glam::DVec3::ZERO } else { body_axis(sim, b as usize) };
        writeln!(w, "{} {} {}", k.x, k.y, k.z)?;
    }
    w.flush()
}

fn write_grains(sim: &Simulation, order: &SceneOrder, path: &Path, step: u64) -> std::io::Result<()> {
    let n = order.bodies.len();
    let mut g = BufWriter::new(File::create(path)?);
    writeln!(g, "# vtk DataFile Version 3.0\ngranalign grains step {step}\nASCII\nDATASET POLYDATA\nPOINTS {n} double")?;
    for &b in &order.bodies {
        let x = sim.bodies.x[b];
        writeln!(g, "{} {} {}", x.x, x.y, x.z)?;
    }
    writeln!(g, "VERTICES {n} {}", 2 * n)?;
    for b in 0..n {
        writeln!(g, "1 {b}")?;
    }
    writeln!(g, "POINT_DATA {n}\nVECTORS orientation double")?;
    for &b in &order.bodies {
        let k = body_axis(sim, b);
        writeln!(g, "{} {} {}", k.x, k.y, k.z)?;
    }
    g.flush()
}
