//! Run time against error for the quick rod shear cell (issue 6, item 1).
//!
//!     cargo run --release --example pareto            # runs what is not cached, ~20 min on 1 thread
//!     PARETO_THREADS=2 PARETO_FRESH=1 cargo run ...   # threads of each run; ignore the cache
//!
//! One axis at a time around the preset `scenarios/presets/quick-rods-0.6.toml` as it was on
//! 2026-12-14 (default walls, V = 0.4 m/s, 250 rods, 8d x
//! 8d, dt = t_c/23, skin 0.2 mm), single forward legs (`strain_reverse = 0`) of `RUN_STRAIN`:
//!
//! * time step t_c/46, t_c/23, t_c/15, t_c/11 (`time.steps_per_contact`, `time.dt` unset);
//! * Verlet skin 0.05, 0.1, 0.2, 0.4 mm;
//! * cell 6d, 8d, 10d with the grain count scaled by the cell area (same gap-to-grain ratio);
//! * averaging window 1, 2, 3, 5 strain after the transient (taken from the default run; its wall
//!   time is the preparation plus the shear up to the window's end, linear in strain).
//!
//! Every point is averaged the same way: rows with strain in [`TRANSIENT`, `TRANSIENT` + window],
//! blocks of 0.5 strain, mean and standard error of the block means. The reference is an
//! independent run (seed 2, a different packing) at t_c/46 averaged over `REF_WINDOW` strain.
//! Errors: |A - A_ref|_F over the six components (off-diagonals counted twice, as in the full
//! tensor) and |mu_eff - mu_eff,ref|, with standard errors propagated from both runs; `a_noise`
//! is the Frobenius norm the difference would have from the statistical errors alone.
//!
//! Cost: wall time and CPU time (user + system) of each run; the machine is shared, so the front
//! is taken on CPU time, which other jobs disturb far less. Window points: the preparation plus
//! the shear up to the window's end, linear in strain.
//!
//! LIGGGHTS's points (issue 6: "add LIGGGHTS's points at its usual settings"): LIGGGHTS cannot
//! run the paper's law, so they are on the same cell with LIGGGHTS's law (`LIG_SCENE`, validation
//! case (f)), at its usual step and at half of it, next to granalign at the same two steps, all
//! from one prepared start, against a granalign reference of that law; they are drawn on the
//! same axes (squares: granalign, triangles: LIGGGHTS) but not put on the front. They need
//! `liggghts` on PATH (LIGGGHTS 3.8.0, 1 rank, ~5.5 min); they run first, so a missing LIGGGHTS
//! fails before the sweep.
//!
//! Writes docs/pareto.csv and docs/pareto.svg (run time vs error, Pareto front marked); runs
//! are cached in target/pareto/<name>/ (summary.json, timeseries.csv, cpu.txt).
use granalign::scenarios::scene::Scene;
use granalign::scenarios::shear_run::run_shear;
use granalign::scenarios::plot::plotters::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};

const RUN_STRAIN: f64 = 10.0;
const TRANSIENT: f64 = 5.0;
const WINDOW: f64 = 5.0;
const REF_WINDOW: f64 = 15.0;
const BLOCK: f64 = 0.5;
const DEFAULT_SPC: f64 = 23.0;
const DEFAULT_SKIN: f64 = 2e-4;
const DEFAULT_CELL: f64 = 8.0;
const DEFAULT_GRAINS: usize = 250;

/// Which scene a run shears.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Law {
    /// The sweep's: the quick rod preset with the paper's law (as it was on 2026-12-14).
    Paper,
    /// `LIG_SCENE`: the same cell with LIGGGHTS's law and rotation step, explicit `dt`.
    Liggghts,
}

/// The quick rod cell with LIGGGHTS's law (validation case (f)), which both engines run.
const LIG_SCENE: &str = "validation/cases/quick_rods_liggghts.toml";
/// LIGGGHTS's time steps for the LIGGGHTS-law points: its usual one (the case's, 1e-5 s:
/// 10.6% of the Rayleigh time pi r sqrt(rho/G)/(0.1631 nu + 0.8766) = 9.45e-5 s of a d = 1.5 mm
/// sphere of Y = 5 MPa, nu = 0.45, the fraction 0.1 of the example in LIGGGHTS's
/// `fix check/timestep/gran` documentation) and half of it, the reference's.
const LIG_DTS: [f64; 2] = [1e-5, 5e-6];

#[derive(Clone, Debug)]
struct Config {
    name: String,
    law: Law,
    /// Explicit time step (s) of a `Law::Liggghts` run (the sweep's runs use `spc`).
    dt: f64,
    spc: f64,
    skin: f64,
    cell: f64,
    grains: usize,
    strain: f64,
    seed: u64,
}

impl Config {
    fn base(name: &str) -> Self {
        Self { name: name.into(), law: Law::Paper, dt: 0.0, spc: DEFAULT_SPC, skin: DEFAULT_SKIN, cell: DEFAULT_CELL, grains: DEFAULT_GRAINS, strain: RUN_STRAIN, seed: 1 }
    }
    /// A granalign run of `LIG_SCENE` at time step `dt`.
    fn liggghts_law(name: &str, dt: f64, strain: f64, seed: u64) -> Self {
        Self { name: name.into(), law: Law::Liggghts, dt, strain, seed, ..Self::base(name) }
    }
    fn key(&self) -> String {
        match self.law {
            Law::Paper => format!("spc={} skin={:e} cell={} grains={} strain={} seed={}", self.spc, self.skin, self.cell, self.grains, self.strain, self.seed),
            Law::Liggghts => format!("scene={LIG_SCENE} dt={:e} strain={} seed={}", self.dt, self.strain, self.seed),
        }
    }
    /// The scene this run shears.
    fn scene(&self) -> Scene {
        let mut scene = match self.law {
            Law::Paper => {
                let mut scene = Scene::from_file(&root().join("scenarios/presets/quick-rods-0.6.toml")).expect("preset");
                scene.time.dt = None;
                scene.time.steps_per_contact = self.spc;
                scene.neighbor.skin = self.skin;
                let sh = scene.shear.as_mut().expect("[shear]");
                // The sweep's base is the preset as it was when the sweep ran (2026-12-14):
                // default walls, V = 0.4 m/s.
                sh.velocity = 0.4;
                sh.wall_spacing = 1.0;
                sh.wall_jitter = 0.25;
                sh.cell = [self.cell, self.cell];
                sh.grains = self.grains;
                scene
            }
            Law::Liggghts => {
                let mut scene = Scene::from_file(&root().join(LIG_SCENE)).expect("LIGGGHTS-law scene");
                scene.time.dt = Some(self.dt);
                scene
            }
        };
        let sh = scene.shear.as_mut().expect("[shear]");
        sh.strain_forward = self.strain;
        sh.strain_reverse = 0.0;
        sh.seed = self.seed;
        scene
    }
}

/// What one run gave: wall time (s), preparation wall time (s), contact time, dt, and the
/// timeseries rows (strain, A11 A22 A33 A12 A13 A23, mu_eff).
struct RunResult {
    wall_s: f64,
    /// CPU time of the run (s, user + system of the process; the machine is shared, so this is
    /// the cost measure of the front).
    cpu_s: f64,
    prep_s: f64,
    dt: f64,
    t_c: f64,
    rows: Vec<(f64, [f64; 6], f64)>,
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(cfg: &Config, threads: usize, fresh: bool) -> RunResult {
    let dir = root().join("target").join("pareto").join(&cfg.name);
    let key_file = dir.join("config.txt");
    let cached = !fresh && std::fs::read_to_string(&key_file).map(|k| k == cfg.key()).unwrap_or(false) && dir.join("summary.json").exists();
    if !cached {
        let scene = cfg.scene();
        eprintln!("pareto: running {} ({})", cfg.name, cfg.key());
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
        let t = std::time::Instant::now();
        let c0 = cpu_seconds();
        pool.install(|| run_shear(&scene, &dir, true)).expect("shear run");
        let cpu = cpu_seconds() - c0;
        eprintln!("pareto: {} took {:.1} s wall, {cpu:.1} s CPU", cfg.name, t.elapsed().as_secs_f64());
        std::fs::write(dir.join("cpu.txt"), format!("{cpu}")).expect("cpu.txt");
        std::fs::write(&key_file, cfg.key()).expect("config.txt");
    }
    read_run(&dir)
}

/// LIGGGHTS 3.8.0 (1 rank) shearing `LIG_SCENE` (seed 1) at time step `dt` from granalign's
/// prepared start, exactly as validation case (f) does (same start, deck and read-back through
/// granalign's observer), for one forward leg long enough to pass strain `RUN_STRAIN`.
/// Cost: granalign's preparation (the start both engines shear from) plus LIGGGHTS's CPU time
/// (user + system of the child, output every 100 steps included) pro rata up to the last row
/// before `RUN_STRAIN`. Cached in target/pareto/<name>/ like the granalign runs; the body dump
/// (~300 MB) is deleted after the read-back.
fn run_liggghts(name: &str, dt: f64, fresh: bool) -> RunResult {
    use granalign::scenarios::liggghts::shear_box::{deck_text, liggghts_shear_rows, prepared_start, Leg, QUICK_RODS_OUTPUT};
    let dir = root().join("target").join("pareto").join(name);
    let key = format!("liggghts scene={LIG_SCENE} dt={dt:e} strain={RUN_STRAIN} seed=1");
    let key_file = dir.join("config.txt");
    let cached = !fresh && std::fs::read_to_string(&key_file).map(|k| k == key).unwrap_or(false) && dir.join("summary.json").exists();
    if !cached {
        let cfg = Config::liggghts_law(name, dt, RUN_STRAIN, 1);
        let scene = cfg.scene();
        let sh = scene.shear.clone().expect("[shear]");
        let (w0, c0) = (std::time::Instant::now(), cpu_seconds());
        let (mut state, sim) = prepared_start(&scene).expect("prepared start");
        let (prep_wall, prep_cpu) = (w0.elapsed().as_secs_f64(), cpu_seconds() - c0);
        state.dt = dt;
        // Steps to strain RUN_STRAIN at the start's gap (strain rate V / (2 H), as the rows
        // sum it), plus 15% for the dilation under shear.
        let zw = |k: usize| state.walls[k].spheres.iter().map(|x| x[2]).sum::<f64>() / state.walls[k].spheres.len() as f64;
        let gap = zw(1) - zw(0);
        let every = scene.observe.as_ref().map_or(100, |o| o.every);
        let steps = ((1.15 * RUN_STRAIN * 2.0 * gap / sh.velocity / dt) as u64).div_ceil(every) * every;
        let legs = [Leg { steps, vx: [-0.5 * sh.velocity, 0.5 * sh.velocity] }];
        let (deck, tpl) = deck_text(&state, &legs, &QUICK_RODS_OUTPUT, "granalign pareto: LIGGGHTS point of the quick rod cell").expect("deck");
        let run_dir = dir.join("run");
        std::fs::create_dir_all(&run_dir).expect("run dir");
        std::fs::write(run_dir.join("in.deck"), deck).expect("in.deck");
        std::fs::write(run_dir.join("rod.multisphere"), tpl).expect("rod.multisphere");
        eprintln!("pareto: running LIGGGHTS {name} (dt {dt:e}, {steps} steps, {} spheres)", sim.spheres.len());
        let (w1, k1) = (std::time::Instant::now(), child_cpu_seconds());
        granalign::scenarios::validate::run_liggghts(&run_dir).expect("LIGGGHTS run");
        let (wall, cpu) = (w1.elapsed().as_secs_f64(), child_cpu_seconds() - k1);
        eprintln!("pareto: LIGGGHTS {name} took {wall:.1} s wall, {cpu:.1} s CPU");
        let (rows, _) = liggghts_shear_rows(&scene, &state, &run_dir, &legs).expect("LIGGGHTS rows");
        // Pro rata to the last row below RUN_STRAIN (the granalign runs stop there).
        let used = rows.iter().take_while(|r| r.strain < RUN_STRAIN).count();
        assert!(used < rows.len(), "LIGGGHTS {name}: the leg ended at strain {:.2} < {RUN_STRAIN}", rows.last().map_or(0.0, |r| r.strain));
        let frac = (used as u64 * every) as f64 / steps as f64;
        let mut ts = Vec::new();
        writeln!(ts, "{}", granalign::scenarios::observe_shear::TIMESERIES_HEADER).unwrap();
        for r in &rows[..used] {
            r.write(&mut ts).expect("row");
        }
        std::fs::write(dir.join("timeseries.csv"), ts).expect("timeseries.csv");
        let summary = serde_json::json!({
            "engine": "LIGGGHTS 3.8.0, 1 rank",
            "steps": steps, "steps_used": used as u64 * every, "liggghts_wall_s": wall, "liggghts_cpu_s": cpu,
            "cost": { "wall_s": prep_wall + frac * wall },
            "preparation": { "wall_s": prep_wall, "cpu_s": prep_cpu },
            "dt": dt, "contact_time": 0.0, // not used for a LIGGGHTS point
        });
        std::fs::write(dir.join("summary.json"), serde_json::to_string_pretty(&summary).unwrap()).expect("summary.json");
        std::fs::write(dir.join("cpu.txt"), format!("{}", prep_cpu + frac * cpu)).expect("cpu.txt");
        std::fs::write(&key_file, key).expect("config.txt");
        let _ = std::fs::remove_dir_all(&run_dir);
    }
    read_run(&dir)
}

/// User + system CPU time of this process (s), from /proc/self/stat (clock ticks of 1/100 s).
fn cpu_seconds() -> f64 {
    let f = stat_fields();
    // Fields 14 and 15 of stat(5) are utime and stime; the list starts at field 3.
    (f[11] + f[12]) / 100.0
}

/// User + system CPU time of this process's waited-for children (s; stat(5) fields 16, 17).
fn child_cpu_seconds() -> f64 {
    let f = stat_fields();
    (f[13] + f[14]) / 100.0
}

/// /proc/self/stat from field 3 on, as numbers (the state letter as NaN).
fn stat_fields() -> Vec<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").expect("/proc/self/stat");
    let after = &s[s.rfind(')').expect("comm") + 2..];
    after.split_whitespace().map(|x| x.parse().unwrap_or(f64::NAN)).collect()
}

fn read_run(dir: &Path) -> RunResult {
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary.json")).expect("json");
    let text = std::fs::read_to_string(dir.join("timeseries.csv")).expect("timeseries.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap_or_else(|| panic!("column {n}"));
    let (cs, cm) = (col("strain"), col("mu_eff"));
    let ca: Vec<usize> = ["A11", "A22", "A33", "A12", "A13", "A23"].iter().map(|n| col(n)).collect();
    let rows = lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap_or(f64::NAN)).collect();
            (v[cs], std::array::from_fn(|k| v[ca[k]]), v[cm])
        })
        .collect();
    RunResult {
        wall_s: s["cost"]["wall_s"].as_f64().unwrap(),
        cpu_s: std::fs::read_to_string(dir.join("cpu.txt")).expect("cpu.txt").trim().parse().expect("cpu seconds"),
        prep_s: s["preparation"]["wall_s"].as_f64().unwrap(),
        dt: s["dt"].as_f64().unwrap(),
        t_c: s["contact_time"].as_f64().unwrap(),
        rows,
    }
}

/// Block means of A (6) and mu_eff over strain [from, to]: (mean, se) each.
fn average(r: &RunResult, from: f64, to: f64) -> ([(f64, f64); 6], (f64, f64)) {
    let nb = ((to - from) / BLOCK).round() as usize;
    let mut sums = vec![([0.0; 6], 0.0, 0usize); nb];
    for (s, a, m) in &r.rows {
        if *s < from || *s >= to {
            continue;
        }
        let b = (((s - from) / BLOCK) as usize).min(nb - 1);
        for k in 0..6 {
            sums[b].0[k] += a[k];
        }
        sums[b].1 += m;
        sums[b].2 += 1;
    }
    let blocks: Vec<([f64; 6], f64)> = sums.iter().filter(|b| b.2 > 0).map(|b| (b.0.map(|x| x / b.2 as f64), b.1 / b.2 as f64)).collect();
    assert!(blocks.len() >= 2, "fewer than 2 blocks in [{from}, {to}]");
    let ms = |v: &[f64]| {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt())
    };
    let a = std::array::from_fn(|k| ms(&blocks.iter().map(|b| b.0[k]).collect::<Vec<_>>()));
    (a, ms(&blocks.iter().map(|b| b.1).collect::<Vec<_>>()))
}

struct Point {
    axis: &'static str,
    label: String,
    spc: f64,
    dt: f64,
    skin: f64,
    cell: f64,
    grains: usize,
    window: f64,
    wall_s: f64,
    cpu_s: f64,
    a: [(f64, f64); 6],
    mu: (f64, f64),
    err_a: f64,
    err_a_se: f64,
    a_noise: f64,
    err_mu: f64,
    err_mu_se: f64,
    front_a: bool,
    front_mu: bool,
}

/// The point of run `r` (configuration `c`) averaged over strain [TRANSIENT, TRANSIENT + w],
/// against the reference means `aref`, `muref`.
fn point(axis: &'static str, label: String, c: &Config, r: &RunResult, w: f64, aref: &[(f64, f64); 6], muref: (f64, f64)) -> Point {
    let weight = [1.0, 1.0, 1.0, 2.0, 2.0, 2.0];
    let (a, mu) = average(r, TRANSIENT, TRANSIENT + w);
    let d: Vec<f64> = (0..6).map(|k| a[k].0 - aref[k].0).collect();
    let var: Vec<f64> = (0..6).map(|k| a[k].1.powi(2) + aref[k].1.powi(2)).collect();
    let err_a = (0..6).map(|k| weight[k] * d[k] * d[k]).sum::<f64>().sqrt();
    let err_a_se = (0..6).map(|k| (weight[k] * d[k] / err_a).powi(2) * var[k]).sum::<f64>().sqrt();
    let a_noise = (0..6).map(|k| weight[k] * var[k]).sum::<f64>().sqrt();
    // Wall time: the whole run, or for a shorter window the preparation plus the shear up to
    // the window's end (linear in strain).
    let part = |total: f64| if w == WINDOW { total } else { total * r.prep_s / r.wall_s + total * (1.0 - r.prep_s / r.wall_s) * (TRANSIENT + w) / c.strain };
    let (wall_s, cpu_s) = (part(r.wall_s), part(r.cpu_s));
    Point {
        axis,
        label,
        spc: if c.law == Law::Paper { c.spc } else { r.t_c / r.dt },
        dt: r.dt,
        skin: c.skin,
        cell: c.cell,
        grains: c.grains,
        window: w,
        wall_s,
        cpu_s,
        a,
        mu,
        err_a,
        err_a_se,
        a_noise,
        err_mu: (mu.0 - muref.0).abs(),
        err_mu_se: (mu.1.powi(2) + muref.1.powi(2)).sqrt(),
        front_a: false,
        front_mu: false,
    }
}

/// The CSV row of a reference run `r` (steps per contact `spc`) with its means `aref`, `muref`.
fn reference_row(axis: &str, label: &str, spc: f64, r: &RunResult, aref: &[(f64, f64); 6], muref: (f64, f64)) -> String {
    format!(
        "{axis},{label},{spc},{:e},0.2,8,250,{REF_WINDOW},{:.2},{:.2},0,0,0,0,0,{},{},{},{},{},{},{},{},false,false\n",
        r.dt, r.wall_s, r.cpu_s, aref[0].0, aref[1].0, aref[2].0, aref[3].0, aref[4].0, aref[5].0, muref.0, muref.1
    )
}

/// Points not dominated in (wall time, error).
fn front(pts: &[(f64, f64)]) -> Vec<bool> {
    pts.iter().map(|p| !pts.iter().any(|q| q.0 <= p.0 && q.1 <= p.1 && (q.0 < p.0 || q.1 < p.1))).collect()
}

fn main() {
    let threads: usize = std::env::var("PARETO_THREADS").ok().and_then(|s| s.parse().ok()).unwrap_or(1);
    let fresh = std::env::var("PARETO_FRESH").is_ok();
    // (axis, label, config, window)
    let mut plan: Vec<(&'static str, String, Config, f64)> = Vec::new();
    let default = Config::base("default");
    for spc in [46.0, 23.0, 15.0, 11.0] {
        let c = if spc == DEFAULT_SPC { default.clone() } else { Config { name: format!("dt-tc{spc}"), spc, ..default.clone() } };
        plan.push(("dt", format!("t_c/{spc}"), c, WINDOW));
    }
    for skin in [0.05e-3, 0.1e-3, 0.2e-3, 0.4e-3] {
        let c = if skin == DEFAULT_SKIN { default.clone() } else { Config { name: format!("skin-{}mm", skin * 1e3), skin, ..default.clone() } };
        plan.push(("skin", format!("skin {} mm", skin * 1e3), c, WINDOW));
    }
    for cell in [6.0, 8.0, 10.0] {
        let grains = (DEFAULT_GRAINS as f64 * (cell / DEFAULT_CELL).powi(2)).round() as usize;
        let c = if cell == DEFAULT_CELL { default.clone() } else { Config { name: format!("cell-{cell}d"), cell, grains, ..default.clone() } };
        plan.push(("cell", format!("cell {cell}d ({grains} rods)"), c, WINDOW));
    }
    for w in [1.0, 2.0, 3.0, 5.0] {
        plan.push(("window", format!("window {w}"), default.clone(), w));
    }
    let reference = Config { name: "reference".into(), spc: 46.0, strain: TRANSIENT + REF_WINDOW, seed: 2, ..default.clone() };

    // First (LIGGGHTS may be missing: fail before the long sweep).
    // The LIGGGHTS-law group (validation case (f)'s scene, the same cell with LIGGGHTS's law and
    // rotation step): LIGGGHTS at its usual step and at half of it, granalign at the same two
    // steps, all seed 1 from the same prepared start, against a granalign reference of that law
    // (seed 2, at the finer step, strain 5 to 20). Not on the front: another law, another
    // reference.
    let lig_runs = LIG_DTS.map(|dt| run_liggghts(&format!("lig-liggghts-dt{dt:e}"), dt, fresh));
    let lig_reference = Config::liggghts_law("lig-reference", LIG_DTS[1], TRANSIENT + REF_WINDOW, 2);
    let lig_rref = run(&lig_reference, threads, fresh);
    let (lig_aref, lig_muref) = average(&lig_rref, TRANSIENT, TRANSIENT + REF_WINDOW);
    eprintln!("pareto: LIGGGHTS-law reference ({}; {:.0} s): A = {:?}, mu_eff = {:.4} +- {:.4}", lig_reference.key(), lig_rref.wall_s, lig_aref.map(|x| x.0), lig_muref.0, lig_muref.1);
    let mut lig_points = Vec::new();
    for (dt, rl) in LIG_DTS.into_iter().zip(&lig_runs) {
        let c = Config::liggghts_law(&format!("lig-granalign-dt{dt:e}"), dt, RUN_STRAIN, 1);
        let g = point("granalign-liggghts-law", format!("granalign dt {dt:e}"), &c, &run(&c, threads, fresh), WINDOW, &lig_aref, lig_muref);
        let mut l = point("liggghts", format!("LIGGGHTS dt {dt:e}"), &c, rl, WINDOW, &lig_aref, lig_muref);
        l.spc = g.spc;
        eprintln!("pareto: dt {dt:e}: granalign {:.1} s CPU, err A {:.3}, err mu {:.3}; LIGGGHTS {:.1} s CPU, err A {:.3}, err mu {:.3}", g.cpu_s, g.err_a, g.err_mu, l.cpu_s, l.err_a, l.err_mu);
        lig_points.push(g);
        lig_points.push(l);
    }

    let mut results: std::collections::BTreeMap<String, RunResult> = std::collections::BTreeMap::new();
    for (_, _, c, _) in &plan {
        if !results.contains_key(&c.name) {
            let r = run(c, threads, fresh);
            results.insert(c.name.clone(), r);
        }
    }
    let rref = run(&reference, threads, fresh);
    let (aref, muref) = average(&rref, TRANSIENT, TRANSIENT + REF_WINDOW);
    eprintln!("pareto: reference ({}; {:.0} s): A = {:?}, mu_eff = {:.4} +- {:.4}", reference.key(), rref.wall_s, aref.map(|x| x.0), muref.0, muref.1);

    let mut points: Vec<Point> = plan.iter().map(|(axis, label, c, w)| point(axis, label.clone(), c, &results[&c.name], *w, &aref, muref)).collect();
    let fa = front(&points.iter().map(|p| (p.cpu_s, p.err_a)).collect::<Vec<_>>());
    let fm = front(&points.iter().map(|p| (p.cpu_s, p.err_mu)).collect::<Vec<_>>());
    for (k, p) in points.iter_mut().enumerate() {
        p.front_a = fa[k];
        p.front_mu = fm[k];
    }
    points.extend(lig_points);


    let mut csv = String::from("axis,label,steps_per_contact,dt,skin_mm,cell_d,grains,window_strain,wall_s,cpu_s,err_A,err_A_se,A_noise,err_mu,err_mu_se,A11,A22,A33,A12,A13,A23,mu_eff,mu_eff_se,front_A,front_mu\n");
    csv += &reference_row("reference", &format!("seed 2 t_c/46 window {REF_WINDOW}"), 46.0, &rref, &aref, muref);
    csv += &reference_row("lig-reference", &format!("LIGGGHTS law seed 2 dt {:e} window {REF_WINDOW}", lig_rref.dt), lig_rref.t_c / lig_rref.dt, &lig_rref, &lig_aref, lig_muref);
    for p in &points {
        csv += &format!(
            "{},{},{},{:e},{},{},{},{},{:.2},{:.2},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{},{}\n",
            p.axis, p.label, p.spc, p.dt, p.skin * 1e3, p.cell, p.grains, p.window, p.wall_s, p.cpu_s, p.err_a, p.err_a_se, p.a_noise, p.err_mu, p.err_mu_se, p.a[0].0, p.a[1].0, p.a[2].0, p.a[3].0, p.a[4].0, p.a[5].0, p.mu.0, p.mu.1, p.front_a, p.front_mu
        );
    }
    let docs = root().join("docs");
    std::fs::write(docs.join("pareto.csv"), &csv).expect("docs/pareto.csv");
    print!("{csv}");
    eprintln!("pareto: t_c = {:e} s; wrote docs/pareto.csv", rref.t_c);
    plot(&points, &docs.join("pareto.svg")).expect("plot");
    eprintln!("pareto: wrote docs/pareto.svg");
}

fn plot(points: &[Point], path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::new(path, (1200, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let (left, right) = root.split_horizontally(600);
    let axes: [(&str, &'static str); 4] = [("dt", "time step"), ("skin", "skin"), ("cell", "cell size"), ("window", "averaging window")];
    let colours = [RED, BLUE, GREEN, MAGENTA];
    for (area, which) in [(left, 0), (right, 1)] {
        let err = |p: &Point| if which == 0 { p.err_a } else { p.err_mu };
        let se = |p: &Point| if which == 0 { p.err_a_se } else { p.err_mu_se };
        let on_front = |p: &Point| if which == 0 { p.front_a } else { p.front_mu };
        let tmax = points.iter().map(|p| p.cpu_s).fold(0.0, f64::max) * 1.8;
        let tmin = points.iter().map(|p| p.cpu_s).fold(f64::INFINITY, f64::min) * 0.8;
        let emax = points.iter().map(|p| err(p) + se(p)).fold(0.0, f64::max) * 1.1;
        let title = if which == 0 { "|A - A_ref|_F against run time" } else { "|mu_eff - mu_eff,ref| against run time" };
        let mut chart = ChartBuilder::on(&area).caption(title, ("sans-serif", 18)).margin(12).x_label_area_size(40).y_label_area_size(60).build_cartesian_2d((tmin..tmax).log_scale(), 0.0..emax)?;
        chart.configure_mesh().x_labels(12).x_label_formatter(&|x| format!("{x:.0}")).x_desc("run time (CPU s, 1 thread / 1 rank; log scale)").y_desc(if which == 0 { "error of steady A" } else { "error of steady mu_eff" }).draw()?;
        for (k, (axis, name)) in axes.iter().enumerate() {
            let c = colours[k];
            let pts: Vec<&Point> = points.iter().filter(|p| p.axis == *axis).collect();
            chart
                .draw_series(pts.iter().map(|p| ErrorBar::new_vertical(p.cpu_s, (err(p) - se(p)).max(0.0), err(p), err(p) + se(p), c.filled(), 6)))?
                .label(*name)
                .legend(move |(x, y)| Circle::new((x, y), 4, c.filled()));
            chart.draw_series(pts.iter().map(|p| Circle::new((p.cpu_s, err(p)), 4, c.filled())))?;
            chart.draw_series(pts.iter().map(|p| Text::new(p.label.clone(), (p.cpu_s, err(p)), ("sans-serif", 11).into_font().color(&c))))?;
        }
        // The LIGGGHTS-law group: granalign (squares) and LIGGGHTS (triangles), against their own
        // reference.
        let groups: [(&str, &str, RGBColor); 2] = [("granalign-liggghts-law", "granalign, LIGGGHTS law", BLACK), ("liggghts", "LIGGGHTS 3.8.0, LIGGGHTS law", RGBColor(230, 120, 0))];
        for (gi, (axis, name, c)) in groups.into_iter().enumerate() {
            let pts: Vec<&Point> = points.iter().filter(|p| p.axis == axis).collect();
            chart.draw_series(pts.iter().map(|p| ErrorBar::new_vertical(p.cpu_s, (err(p) - se(p)).max(0.0), err(p), err(p) + se(p), c.filled(), 6)))?;
            if gi == 0 {
                chart
                    .draw_series(pts.iter().map(|p| EmptyElement::at((p.cpu_s, err(p))) + Rectangle::new([(-4, -4), (4, 4)], c.filled())))?
                    .label(name)
                    .legend(move |(x, y)| Rectangle::new([(x - 4, y - 4), (x + 4, y + 4)], c.filled()));
            } else {
                chart.draw_series(pts.iter().map(|p| TriangleMarker::new((p.cpu_s, err(p)), 7, c.filled())))?.label(name).legend(move |(x, y)| TriangleMarker::new((x, y), 7, c.filled()));
            }
            chart.draw_series(pts.iter().map(|p| Text::new(p.label.clone(), (p.cpu_s, err(p)), ("sans-serif", 11).into_font().color(&c))))?;
        }
        let mut f: Vec<(f64, f64)> = points.iter().filter(|p| on_front(p)).map(|p| (p.cpu_s, err(p))).collect();
        f.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
        f.dedup();
        chart.draw_series(LineSeries::new(f.clone(), BLACK.stroke_width(2)))?.label("Pareto front").legend(|(x, y)| PathElement::new(vec![(x - 8, y), (x + 8, y)], BLACK.stroke_width(2)));
        chart.draw_series(f.iter().map(|&(x, y)| Circle::new((x, y), 7, BLACK.stroke_width(2))))?;
        chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).position(SeriesLabelPosition::UpperLeft).draw()?;
    }
    root.present()?;
    Ok(())
}
