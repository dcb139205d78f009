//! Run time against error for the quick rod shear cell (issue 6, item 1).
//!
//!     cargo run --release --example pareto            # runs what is not cached, ~15 min on 1 thread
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
//! Writes docs/pareto.csv and docs/pareto.svg (run time vs error, Pareto front marked); runs
//! are cached in target/pareto/<name>/ (summary.json, timeseries.csv, cpu.txt).
use granalign::scenarios::scene::Scene;
use granalign::scenarios::shear_run::run_shear;
use plotters::prelude::*;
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

#[derive(Clone, Debug)]
struct Config {
    name: String,
    spc: f64,
    skin: f64,
    cell: f64,
    grains: usize,
    strain: f64,
    seed: u64,
}

impl Config {
    fn base(name: &str) -> Self {
        Self { name: name.into(), spc: DEFAULT_SPC, skin: DEFAULT_SKIN, cell: DEFAULT_CELL, grains: DEFAULT_GRAINS, strain: RUN_STRAIN, seed: 1 }
    }
    fn key(&self) -> String {
        format!("spc={} skin={:e} cell={} grains={} strain={} seed={}", self.spc, self.skin, self.cell, self.grains, self.strain, self.seed)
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
        let mut scene = Scene::from_file(&root().join("scenarios/presets/quick-rods-0.6.toml")).expect("preset");
        scene.time.dt = None;
        scene.time.steps_per_contact = cfg.spc;
        scene.neighbor.skin = cfg.skin;
        let sh = scene.shear.as_mut().expect("[shear]");
        // The sweep's base is the preset as it was when the sweep ran (2026-12-14): default
        // walls, V = 0.4 m/s.
        sh.velocity = 0.4;
        sh.wall_spacing = 1.0;
        sh.wall_jitter = 0.25;
        sh.cell = [cfg.cell, cfg.cell];
        sh.grains = cfg.grains;
        sh.strain_forward = cfg.strain;
        sh.strain_reverse = 0.0;
        sh.seed = cfg.seed;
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

/// User + system CPU time of this process (s), from /proc/self/stat (clock ticks of 1/100 s).
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").expect("/proc/self/stat");
    let after = &s[s.rfind(')').expect("comm") + 2..];
    let f: Vec<&str> = after.split_whitespace().collect();
    // Fields 14 and 15 of stat(5) are utime and stime; `after` starts at field 3.
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / 100.0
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

    let weight = [1.0, 1.0, 1.0, 2.0, 2.0, 2.0];
    let mut points: Vec<Point> = plan
        .iter()
        .map(|(axis, label, c, w)| {
            let r = &results[&c.name];
            let (a, mu) = average(r, TRANSIENT, TRANSIENT + w);
            let d: Vec<f64> = (0..6).map(|k| a[k].0 - aref[k].0).collect();
            let var: Vec<f64> = (0..6).map(|k| a[k].1.powi(2) + aref[k].1.powi(2)).collect();
            let err_a = (0..6).map(|k| weight[k] * d[k] * d[k]).sum::<f64>().sqrt();
            let err_a_se = (0..6).map(|k| (weight[k] * d[k] / err_a).powi(2) * var[k]).sum::<f64>().sqrt();
            let a_noise = (0..6).map(|k| weight[k] * var[k]).sum::<f64>().sqrt();
            // Wall time: the whole run, or for a shorter window the preparation plus the shear
            // up to the window's end (linear in strain).
            let part = |total: f64| if *w == WINDOW { total } else { total * r.prep_s / r.wall_s + total * (1.0 - r.prep_s / r.wall_s) * (TRANSIENT + w) / c.strain };
            let (wall_s, cpu_s) = (part(r.wall_s), part(r.cpu_s));
            Point {
                axis,
                label: label.clone(),
                spc: c.spc,
                dt: r.dt,
                skin: c.skin,
                cell: c.cell,
                grains: c.grains,
                window: *w,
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
        })
        .collect();
    let fa = front(&points.iter().map(|p| (p.cpu_s, p.err_a)).collect::<Vec<_>>());
    let fm = front(&points.iter().map(|p| (p.cpu_s, p.err_mu)).collect::<Vec<_>>());
    for (k, p) in points.iter_mut().enumerate() {
        p.front_a = fa[k];
        p.front_mu = fm[k];
    }

    let mut csv = String::from("axis,label,steps_per_contact,dt,skin_mm,cell_d,grains,window_strain,wall_s,cpu_s,err_A,err_A_se,A_noise,err_mu,err_mu_se,A11,A22,A33,A12,A13,A23,mu_eff,mu_eff_se,front_A,front_mu\n");
    csv += &format!(
        "reference,seed 2 t_c/46 window {REF_WINDOW},46,{:e},0.2,8,250,{REF_WINDOW},{:.2},{:.2},0,0,0,0,0,{},{},{},{},{},{},{},{},false,false\n",
        rref.dt, rref.wall_s, rref.cpu_s, aref[0].0, aref[1].0, aref[2].0, aref[3].0, aref[4].0, aref[5].0, muref.0, muref.1
    );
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
        let tmax = points.iter().map(|p| p.cpu_s).fold(0.0, f64::max) * 1.1;
        let emax = points.iter().map(|p| err(p) + se(p)).fold(0.0, f64::max) * 1.1;
        let title = if which == 0 { "|A - A_ref|_F against run time" } else { "|mu_eff - mu_eff,ref| against run time" };
        let mut chart = ChartBuilder::on(&area).caption(title, ("sans-serif", 18)).margin(12).x_label_area_size(40).y_label_area_size(60).build_cartesian_2d(0.0..tmax, 0.0..emax)?;
        chart.configure_mesh().x_desc("run time (CPU s, 1 thread)").y_desc(if which == 0 { "error of steady A" } else { "error of steady mu_eff" }).draw()?;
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
        let mut f: Vec<(f64, f64)> = points.iter().filter(|p| on_front(p)).map(|p| (p.cpu_s, err(p))).collect();
        f.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
        f.dedup();
        chart.draw_series(LineSeries::new(f.clone(), BLACK.stroke_width(2)))?.label("Pareto front").legend(|(x, y)| PathElement::new(vec![(x - 8, y), (x + 8, y)], BLACK.stroke_width(2)));
        chart.draw_series(f.iter().map(|&(x, y)| Circle::new((x, y), 7, BLACK.stroke_width(2))))?;
        chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).position(SeriesLabelPosition::UpperRight).draw()?;
    }
    root.present()?;
    Ok(())
}
