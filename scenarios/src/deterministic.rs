//! Deterministic accuracy: errors against analytic results (or a fine-step reference) as a
//! function of the time step, with the convergence order each halving of the step shows,
//! p = log2(e(dt) / e(dt/2)).
//!
//! Cases (the paper's law, k_n = 81e3 N m^-3/2; spheres of d = 1.5 mm at 2500 kg/m^3):
//! * **Hertz impact**: two equal free spheres head on at v = 0.5 m/s. Undamped (gamma = 0), the
//!   exact results are the peak overlap delta_max = (5 m* v^2 / (4 k_n))^(2/5) (= (15 m* v^2 /
//!   (16 E* sqrt(R*)))^(2/5) with k_n = (4/3) E* sqrt(R*)), the duration
//!   t_c = 2.9432 delta_max / v and the restitution e = 1. With the paper's damping
//!   (gamma_n = gamma_t = 0.06 kg s^-1 m^-1/4) there is no closed form: the reference is the same
//!   impact at t_c/[`FINE_SPC`]. The peak overlap is the vertex of the parabola through the
//!   deepest sampled step and its two neighbours (sampling error O(dt^3)); the duration from
//!   the gap's zero crossings, interpolated linearly; e = -v_rel,after / v.
//! * **Dense packing**: [`PACKING_SIDE`]^3 spheres on a jittered cubic lattice in a periodic box,
//!   pressed into 1% overlaps, undamped and frictionless, random velocities of +-0.25 m/s; the
//!   error is the largest |E(t) - E(0)| / E(0) over the run (checked every [`PACKING_EVERY`]
//!   steps), E the kinetic energy plus the contacts' elastic energy (2/5) k_n delta^(5/2) (J).
//! * **Torque-free clump**: a body of principal moments 1 : 2 : 3 tumbling at |w| = 88 rad/s
//!   about a generic axis for 0.1 s, for each rotation scheme; errors: the largest relative
//!   change of the rotational energy and the final relative change of |L| (conserved to
//!   round-off by both schemes, which rotate L exactly: no order).
use crate::error::RunError;
use granalign_engine::contact::{LawSpec, PaperHertz, StiffnessSpec, TangentialSpec};
use granalign_engine::domain::Domain;
use granalign_engine::glam::{DQuat, DVec3};
use granalign_engine::integrate::RotationScheme;
use granalign_engine::state::{rotational_energy, Motion};
use granalign_engine::timestep::{hertz_contact_time, hertz_max_overlap};
use granalign_engine::{BodyShape, MemberSphere, Simulation};
use rand::{RngExt, SeedableRng};
use serde::Serialize;
use std::path::Path;

const R: f64 = 7.5e-4;
const RHO: f64 = 2500.0;
const KN: f64 = 81e3;
/// Impact speed of the Hertz impacts (m/s).
pub const V_IMPACT: f64 = 0.5;
/// Steps per contact time of the damped impact's reference.
pub const FINE_SPC: f64 = 5120.0;
/// Spheres per side of the dense packing (125 spheres).
pub const PACKING_SIDE: usize = 5;
/// Steps between two energy checks of the dense packing.
pub const PACKING_EVERY: u64 = 100;

fn law(gamma: f64, mu: f64) -> LawSpec {
    LawSpec { stiffness: StiffnessSpec::Paper(PaperHertz { kn: KN, kt: 86e3, gamma_n: gamma, gamma_t: gamma }), tangential: TangentialSpec::Rotate, mu, clip_tensile: true }
}

fn sphere_mass() -> f64 {
    RHO * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3)
}

/// The undamped impact's contact time t_c (s) at [`V_IMPACT`]: the step unit of the impacts.
pub fn impact_contact_time() -> f64 {
    hertz_contact_time(0.5 * sphere_mass(), KN, V_IMPACT)
}

/// What one head-on impact measured.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Impact {
    pub duration: f64,
    pub peak_overlap: f64,
    pub restitution: f64,
}

/// A head-on impact of two equal spheres at [`V_IMPACT`], damping `gamma`, step `dt`.
pub fn impact(gamma: f64, dt: f64) -> Result<Impact, String> {
    let mut sim = Simulation::new(Domain::new(DVec3::splat(-1.0), DVec3::splat(1.0), [false; 3]), law(gamma, 0.5), RotationScheme::NoSquish, 1e-4);
    let gap0 = 1e-6;
    let a = sim.add_sphere(DVec3::new(-R - gap0, 0.0, 0.0), DVec3::new(0.5 * V_IMPACT, 0.0, 0.0), DVec3::ZERO, R, RHO, Motion::Free);
    let b = sim.add_sphere(DVec3::new(R + gap0, 0.0, 0.0), DVec3::new(-0.5 * V_IMPACT, 0.0, 0.0), DVec3::ZERO, R, RHO, Motion::Free);
    sim.dt = dt;
    sim.setup().map_err(|e| e.to_string())?;
    let gap = |s: &Simulation| (s.particle_state(b).0 - s.particle_state(a).0).length() - 2.0 * R;
    let (mut start, mut end) = (None, None);
    let mut g = [gap(&sim); 3];
    let mut t_prev = sim.time;
    let mut peak: Option<f64> = None;
    let limit = 10 * (impact_contact_time() / dt) as u64 + 1000;
    while end.is_none() {
        sim.step().map_err(|e| e.to_string())?;
        let gn = gap(&sim);
        if g[2] > 0.0 && gn <= 0.0 {
            start = Some(t_prev + dt * g[2] / (g[2] - gn));
        }
        if g[2] <= 0.0 && gn > 0.0 && start.is_some() {
            end = Some(t_prev + dt * (-g[2]) / (gn - g[2]));
        }
        g = [g[1], g[2], gn];
        // The deepest sample is g[1] once it is below both neighbours: the parabola's vertex
        // through (-1, g0), (0, g1), (1, g2) is g1 - (g2 - g0)^2 / (8 (g0 - 2 g1 + g2)).
        if peak.is_none() && start.is_some() && g[1] < g[0] && g[1] <= g[2] {
            let c = g[0] - 2.0 * g[1] + g[2];
            peak = Some(-(g[1] - if c > 0.0 { (g[2] - g[0]).powi(2) / (8.0 * c) } else { 0.0 }));
        }
        t_prev = sim.time;
        if sim.step > limit {
            return Err(format!("impact at dt = {dt:e} s: no rebound within {limit} steps"));
        }
    }
    for _ in 0..5 {
        sim.step().map_err(|e| e.to_string())?;
    }
    let rel = sim.particle_state(b).1 - sim.particle_state(a).1;
    let (s, e) = (start.ok_or("no contact")?, end.ok_or("no rebound")?);
    Ok(Impact { duration: e - s, peak_overlap: peak.ok_or("no peak")?, restitution: rel.x / V_IMPACT })
}

/// One row of the table.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub case: String,
    pub quantity: String,
    /// What the error is measured against.
    pub against: String,
    /// The step as a fraction of the case's time unit ("t_c/20", "|w| dt = 0.05").
    pub step: String,
    pub dt: f64,
    /// Relative error (absolute for the restitution).
    pub error: f64,
    /// log2 of the error's ratio to the next finer step's (None on the finest).
    pub order: Option<f64>,
}

/// Rows of one quantity over halving steps, with the observed orders.
fn rows(case: &str, quantity: &str, against: &str, steps: &[(String, f64)], errors: &[f64]) -> Vec<Row> {
    (0..errors.len())
        .map(|k| Row {
            case: case.into(),
            quantity: quantity.into(),
            against: against.into(),
            step: steps[k].0.clone(),
            dt: steps[k].1,
            error: errors[k],
            order: errors.get(k + 1).map(|e1| (errors[k] / e1).log2()),
        })
        .collect()
}

/// The Hertz impact rows at t_c/`spc` for each of `spcs` (halving).
pub fn impact_rows(spcs: &[f64]) -> Result<Vec<Row>, String> {
    let tc = impact_contact_time();
    let mstar = 0.5 * sphere_mass();
    let dmax = hertz_max_overlap(mstar, KN, V_IMPACT);
    let steps: Vec<(String, f64)> = spcs.iter().map(|k| (format!("t_c/{k}"), tc / k)).collect();
    let undamped: Vec<Impact> = steps.iter().map(|s| impact(0.0, s.1)).collect::<Result<_, _>>()?;
    let damped: Vec<Impact> = steps.iter().map(|s| impact(0.06, s.1)).collect::<Result<_, _>>()?;
    let fine = impact(0.06, tc / FINE_SPC)?;
    let rel = |v: &[Impact], f: &dyn Fn(&Impact) -> f64, exact: f64| v.iter().map(|i| (f(i) / exact - 1.0).abs()).collect::<Vec<f64>>();
    let mut out = Vec::new();
    let exact = "analytic (Hertz)";
    out.extend(rows("Hertz impact, undamped", "peak overlap", exact, &steps, &rel(&undamped, &|i| i.peak_overlap, dmax)));
    out.extend(rows("Hertz impact, undamped", "contact duration", exact, &steps, &rel(&undamped, &|i| i.duration, tc)));
    out.extend(rows("Hertz impact, undamped", "restitution", "analytic: e = 1", &steps, &undamped.iter().map(|i| (i.restitution - 1.0).abs()).collect::<Vec<_>>()));
    let against = format!("t_c/{FINE_SPC}");
    out.extend(rows("Hertz impact, damped", "peak overlap", &against, &steps, &rel(&damped, &|i| i.peak_overlap, fine.peak_overlap)));
    out.extend(rows("Hertz impact, damped", "contact duration", &against, &steps, &rel(&damped, &|i| i.duration, fine.duration)));
    out.extend(rows("Hertz impact, damped", "restitution", &against, &steps, &damped.iter().map(|i| (i.restitution - fine.restitution).abs()).collect::<Vec<_>>()));
    Ok(out)
}

/// The dense packing (module docs) at t_c/`spc` (t_c of the binding pair at 1 m/s).
pub fn packing(spc: f64) -> Result<Simulation, String> {
    let a = 1.98 * R;
    let n = PACKING_SIDE;
    let l = n as f64 * a;
    let mut sim = Simulation::new(Domain::new(DVec3::ZERO, DVec3::splat(l), [true; 3]), law(0.0, 0.0), RotationScheme::NoSquish, 1e-4);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut u = || DVec3::new(rng.random::<f64>(), rng.random::<f64>(), rng.random::<f64>()) - 0.5;
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let x = (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * a + 0.02 * R * u();
                let v = 0.5 * u();
                let r = R * (1.0 - 0.01 * (u().x + 0.5));
                sim.add_sphere(x, v, DVec3::ZERO, r, RHO, Motion::Free);
            }
        }
    }
    sim.choose_dt(1.0, None, spc)?;
    sim.setup().map_err(|e| e.to_string())?;
    Ok(sim)
}

/// Kinetic energy plus the elastic energy (2/5) k_n delta^(5/2) of every overlapping pair
/// (minimum image in the periodic box), J.
pub fn packing_energy(sim: &Simulation) -> f64 {
    let sp = &sim.spheres;
    let l = sim.domain.hi - sim.domain.lo;
    let mut e = sim.kinetic_energy();
    for i in 0..sp.x.len() {
        for j in i + 1..sp.x.len() {
            let mut d = sp.x[j] - sp.x[i];
            d -= l * (d / l).round();
            let delta = sp.radius[i] + sp.radius[j] - d.length();
            if delta > 0.0 {
                e += 0.4 * KN * delta.powf(2.5);
            }
        }
    }
    e
}

/// Largest |E(t) - E(0)| / E(0) of the dense packing over `steps` steps at t_c/`spc`.
pub fn packing_drift(spc: f64, steps: u64) -> Result<(f64, f64), String> {
    let mut sim = packing(spc)?;
    let e0 = packing_energy(&sim);
    let mut worst: f64 = 0.0;
    let mut done = 0;
    while done < steps {
        let n = PACKING_EVERY.min(steps - done);
        sim.run(n).map_err(|e| e.to_string())?;
        done += n;
        worst = worst.max((packing_energy(&sim) / e0 - 1.0).abs());
    }
    Ok((sim.dt, worst))
}

pub fn packing_rows(spcs: &[f64], steps: u64) -> Result<Vec<Row>, String> {
    let res: Vec<(f64, f64)> = spcs.iter().map(|&k| packing_drift(k, steps)).collect::<Result<_, _>>()?;
    let steps_l: Vec<(String, f64)> = spcs.iter().zip(&res).map(|(k, r)| (format!("t_c/{k}"), r.0)).collect();
    let case = format!("dense packing, undamped, frictionless ({} spheres, {steps} steps)", PACKING_SIDE.pow(3));
    Ok(rows(&case, "energy, largest relative change", "conservation", &steps_l, &res.iter().map(|r| r.1).collect::<Vec<_>>()))
}

/// The torque-free clump's body: principal moments 1 : 2 : 3 (kg m^2 of a grain's scale).
fn asymmetric() -> BodyShape {
    BodyShape { spheres: vec![MemberSphere { offset: DVec3::ZERO, radius: R }], mass: 2e-5, inertia: DVec3::new(1e-11, 2e-11, 3e-11), axis: DVec3::X }
}

/// Body-frame spin of the clump (rad/s) and its start orientation.
const CLUMP_W: [f64; 3] = [60.0, 50.0, 40.0];
/// Simulated time of each clump run (s).
pub const CLUMP_TIME: f64 = 0.1;

/// Largest relative change of the rotational energy, and the final relative change of L, of the
/// torque-free clump stepped at `dt` for [`CLUMP_TIME`].
pub fn clump(scheme: RotationScheme, dt: f64) -> Result<(f64, f64), String> {
    let mut sim = Simulation::new(Domain::new(DVec3::splat(-1.0), DVec3::splat(1.0), [false; 3]), LawSpec::default(), scheme, 1e-4);
    let q0 = DQuat::from_euler(granalign_engine::glam::EulerRot::ZYX, 0.3, -0.7, 1.1);
    sim.add_clump(&asymmetric(), DVec3::ZERO, DVec3::ZERO, q0 * DVec3::from_array(CLUMP_W), q0);
    sim.dt = dt;
    sim.setup().map_err(|e| e.to_string())?;
    let energy = |s: &Simulation| rotational_energy(s.bodies.q[0], s.bodies.inertia[0], s.bodies.l[0]);
    let (e0, l0) = (energy(&sim), sim.bodies.l[0]);
    let steps = (CLUMP_TIME / dt).round() as u64;
    let every = (steps / 100).max(1);
    let mut worst: f64 = 0.0;
    let mut done = 0;
    while done < steps {
        let n = every.min(steps - done);
        sim.run(n).map_err(|e| e.to_string())?;
        done += n;
        worst = worst.max((energy(&sim) / e0 - 1.0).abs());
    }
    Ok((worst, (sim.bodies.l[0] - l0).length() / l0.length()))
}

/// The clump rows for |w| dt = each of `angles` (rad per step, halving), both schemes.
pub fn clump_rows(angles: &[f64]) -> Result<Vec<Row>, String> {
    let w = DVec3::from_array(CLUMP_W).length();
    let steps: Vec<(String, f64)> = angles.iter().map(|a| (format!("|w| dt = {a}"), a / w)).collect();
    let mut out = Vec::new();
    for (scheme, name) in [(RotationScheme::NoSquish, "no-squish"), (RotationScheme::Liggghts, "liggghts")] {
        let res: Vec<(f64, f64)> = steps.iter().map(|s| clump(scheme, s.1)).collect::<Result<_, _>>()?;
        let case = format!("torque-free clump, time.rotation = \"{name}\"");
        out.extend(rows(&case, "rotational energy, largest relative change", "conservation", &steps, &res.iter().map(|r| r.0).collect::<Vec<_>>()));
        let mut l = rows(&case, "angular momentum, relative change", "conservation", &steps, &res.iter().map(|r| r.1).collect::<Vec<_>>());
        // Round-off, not truncation: no order.
        l.iter_mut().for_each(|r| r.order = None);
        out.extend(l);
    }
    Ok(out)
}

/// The whole table at the study's steps (a few seconds).
pub fn run_all(verbose: bool) -> Result<Vec<Row>, String> {
    let mut out = impact_rows(&[10.0, 20.0, 40.0, 80.0, 160.0, 320.0])?;
    if verbose {
        eprintln!("granalign: accuracy: Hertz impacts done");
    }
    out.extend(packing_rows(&[10.0, 20.0, 40.0, 80.0], 100_000)?);
    if verbose {
        eprintln!("granalign: accuracy: dense packing done");
    }
    out.extend(clump_rows(&[0.1, 0.05, 0.025, 0.0125, 0.00625])?);
    Ok(out)
}

pub fn to_markdown(rows: &[Row]) -> String {
    let mut out = String::from("| case | quantity | against | step | dt (s) | error | observed order |\n|---|---|---|---|---|---|---|\n");
    for r in rows {
        out.push_str(&format!("| {} | {} | {} | {} | {:.3e} | {:.3e} | {} |\n", r.case, r.quantity, r.against, r.step, r.dt, r.error, r.order.map(|p| format!("{p:.2}")).unwrap_or("–".into())));
    }
    out
}

pub fn to_csv(rows: &[Row]) -> String {
    let mut out = String::from("case,quantity,against,step,dt,error,order\n");
    for r in rows {
        out.push_str(&format!("\"{}\",{},{},{},{},{},{}\n", r.case.replace('"', "'"), r.quantity, r.against, r.step, r.dt, r.error, r.order.map(|p| p.to_string()).unwrap_or_default()));
    }
    out
}

/// `deterministic.json`, `.csv`, `.md` in `dir`.
pub fn write(rows: &[Row], dir: &Path) -> Result<(), RunError> {
    for (name, text) in [
        ("deterministic.json", serde_json::to_string_pretty(rows).map_err(|e| RunError::Failed(e.to_string()))? + "\n"),
        ("deterministic.csv", to_csv(rows)),
        ("deterministic.md", to_markdown(rows)),
    ] {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(crate::error::writing(&p))?;
    }
    Ok(())
}

/// The least-squares slope of log(error) against log(dt): the order over a whole range of
/// steps, steadier than a single halving's when the error's constant wanders with the phase of
/// the first touch within a step.
pub fn fitted_order(dts: &[f64], errors: &[f64]) -> f64 {
    let pts: Vec<(f64, f64)> = dts.iter().zip(errors).map(|(d, e)| (d.ln(), e.ln())).collect();
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}
