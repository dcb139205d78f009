//! VTK output (legacy ASCII polydata, opened by ParaView): per frame, the spheres (centres, with
//! radius, body id and the body's orientation vector as point data) and the grains (centres of
//! mass with their symmetry axis k).
use granalign_engine::observe::body_axis;
use granalign_engine::state::NO_BODY;
use granalign_engine::Simulation;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

pub fn write_frame(sim: &Simulation, dir: &Path, step: u64) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let sp = &sim.spheres;
    let mut w = BufWriter::new(File::create(dir.join(format!("spheres_{step:010}.vtk")))?);
    writeln!(w, "# vtk DataFile Version 3.0\ngranalign spheres step {step}\nASCII\nDATASET POLYDATA\nPOINTS {} double", sp.len())?;
    for x in &sp.x {
        writeln!(w, "{} {} {}", x.x, x.y, x.z)?;
    }
    writeln!(w, "VERTICES {} {}", sp.len(), 2 * sp.len())?;
    for s in 0..sp.len() {
        writeln!(w, "1 {s}")?;
    }
    writeln!(w, "POINT_DATA {}\nSCALARS radius double 1\nLOOKUP_TABLE default", sp.len())?;
    for r in &sp.radius {
        writeln!(w, "{r}")?;
    }
    writeln!(w, "SCALARS body_id int 1\nLOOKUP_TABLE default")?;
    for b in &sp.body {
        writeln!(w, "{}", if *b == NO_BODY { -1 } else { *b as i64 })?;
    }
    writeln!(w, "VECTORS orientation double")?;
    for b in &sp.body {
        let k = if *b == NO_BODY { granalign_engine::glam::DVec3::ZERO } else { body_axis(sim, *b as usize) };
        writeln!(w, "{} {} {}", k.x, k.y, k.z)?;
    }
    w.flush()?;
    let n = sim.bodies.len();
    let mut g = BufWriter::new(File::create(dir.join(format!("grains_{step:010}.vtk")))?);
    writeln!(g, "# vtk DataFile Version 3.0\ngranalign grains step {step}\nASCII\nDATASET POLYDATA\nPOINTS {n} double")?;
    for x in &sim.bodies.x {
        writeln!(g, "{} {} {}", x.x, x.y, x.z)?;
    }
    writeln!(g, "VERTICES {n} {}", 2 * n)?;
    for b in 0..n {
        writeln!(g, "1 {b}")?;
    }
    writeln!(g, "POINT_DATA {n}\nVECTORS orientation double")?;
    for b in 0..n {
        let k = body_axis(sim, b);
        writeln!(g, "{} {} {}", k.x, k.y, k.z)?;
    }
    g.flush()
}
