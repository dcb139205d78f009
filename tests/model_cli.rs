//! The `granalign model ...` subcommands, through the same clap definitions the main binary
//! mounts (`cli::parse_args`) and the function behind `run` (`cli::execute`).

use granalign_model::cli::{execute, execute_with_warnings, leg_json, parse_args};
use granalign_model::{invariants, steady_shear, Measurement, Params};
use serde_json::Value;

fn out(args: &[&str]) -> Result<String, String> {
    let cmd = parse_args(args.iter().copied()).map_err(|e| e.to_string())?;
    execute(&cmd).map_err(|e| e.to_string())
}

fn json(args: &[&str]) -> Value {
    serde_json::from_str(&out(args).unwrap()).unwrap()
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn tensor(v: &Value) -> [[f64; 3]; 3] {
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 3);
    std::array::from_fn(|i| {
        let r = rows[i].as_array().unwrap();
        assert_eq!(r.len(), 3);
        std::array::from_fn(|j| num(&r[j]))
    })
}

#[test]
fn steady_json_matches_library() {
    let v = json(&["steady", "--rg", "0.6", "--json"]);
    for k in ["rg", "lambda", "psi", "A", "zeta", "zeta1", "alpha_deg"] {
        assert!(v.get(k).is_some(), "missing key {k}");
    }
    let p = Params::from_rg(0.6).unwrap();
    let inv = invariants(&steady_shear(1.0, &p).unwrap().a);
    assert!((num(&v["zeta"]) - inv.zeta).abs() < 1e-12);
    assert!((num(&v["alpha_deg"]) - inv.alpha_deg).abs() < 1e-10);
    assert!((num(&v["lambda"]) - p.lambda).abs() < 1e-15 && (num(&v["psi"]) - p.psi).abs() < 1e-15);
    let a = tensor(&v["A"]);
    assert!((a[0][0] + a[1][1] + a[2][2] - 1.0).abs() < 1e-12 && a[0][2] == a[2][0]);
    // overrides, negative values, and the readable table
    let v = json(&["steady", "--rg", "-0.4", "--lambda", "-0.5", "--psi", "0.3", "--json"]);
    assert_eq!((num(&v["lambda"]), num(&v["psi"]), num(&v["rg"])), (-0.5, 0.3, -0.4));
    let t = out(&["steady", "--rg", "0.6"]).unwrap();
    assert!(t.contains("zeta") && t.contains("alpha_deg") && t.contains(&format!("{:.6}", inv.zeta)));
}

/// Spheres (r_g = 0): A = I/3, zeta = 0, and zeta1, alpha by convention 0, not NaN.
#[test]
fn steady_for_spheres_is_nan_free() {
    let s = out(&["steady", "--rg", "0", "--json"]).unwrap();
    assert!(!s.contains("NaN") && !s.contains("null"), "{s}");
    let v: Value = serde_json::from_str(&s).unwrap();
    assert!(num(&v["zeta"]).abs() < 1e-12 && num(&v["zeta1"]) == 0.0 && num(&v["alpha_deg"]) == 0.0);
}

#[test]
fn reversal_csv() {
    let s = out(&["reversal", "--rg", "0.6", "--until", "5", "--every", "0.5"]).unwrap();
    let lines: Vec<&str> = s.lines().collect();
    assert_eq!(lines[0], "t_hat,A11,A22,A33,A12,A13,A23,zeta,zeta1,alpha_deg");
    assert_eq!(lines.len(), 1 + 11);
    let rows: Vec<Vec<f64>> = lines[1..].iter().map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    let inv = invariants(&steady_shear(1.0, &Params::from_rg(0.6).unwrap()).unwrap().a);
    assert_eq!(rows[0][0], 0.0);
    assert!((rows[0][7] - inv.zeta).abs() < 1e-12);
    assert!((rows[10][0] - 5.0).abs() < 1e-12);
    assert!(rows.iter().all(|r| r.len() == 10 && r.iter().all(|x| x.is_finite())));
    // the ordering dips after the reversal (see model_reversal)
    assert!(rows.iter().any(|r| r[7] < 0.9 * inv.zeta));
    // --until is the last row also when --every does not divide it (it ended at 0.9, or at 0)
    for (every, n) in [("0.3", 5), ("3", 2)] {
        let s = out(&["reversal", "--rg", "0.6", "--until", "1", "--every", every]).unwrap();
        assert_eq!(s.lines().count(), 1 + n, "{s}");
        assert!(s.lines().last().unwrap().starts_with("1,"), "{s}");
    }
}

/// `run` under simple shear L13 = 1 (v1 = x3, gamma_dot = 1/2) for 200 time units reaches the
/// steady state (Eq. 3 is rate independent).
#[test]
fn run_constant_gradient() {
    let v = json(&["run", "--grad", "0,0,1,0,0,0,0,0,0", "--rg", "0.6", "--until", "200", "--json"]);
    let inv = invariants(&steady_shear(1.0, &Params::from_rg(0.6).unwrap()).unwrap().a);
    assert!((num(&v["zeta"]) - inv.zeta).abs() < 1e-8);
    assert!((num(&v["alpha_deg"]) - inv.alpha_deg).abs() < 1e-6);
    tensor(&v["A"]);
    // a gradient with negative entries (hyphen values) and a non-zero trace
    let v = json(&["run", "--grad", "-1,0,0,0,0.5,0,0,0,0.5", "--rg", "0.3", "--until", "2", "--json"]);
    assert!(num(&v["zeta"]) > 0.0 && num(&v["zeta"]) < 1.0);
    // the readable output rounds as its format says (it printed every digit of zeta), and a tiny
    // --until is not printed as 320 digits
    let t = out(&["run", "--grad", "0,0,1,0,0,0,0,0,0", "--rg", "0.6", "--until", "200"]).unwrap();
    assert!(t.contains(&format!("zeta = {:.6}, zeta1 = {:.6}, alpha_deg = {:.4}\n", inv.zeta, inv.zeta1, inv.alpha_deg)), "{t}");
    let t = out(&["run", "--grad", "0,0,1,0,0,0,0,0,0", "--rg", "0.6", "--until", "1e-320"]).unwrap();
    assert!(t.starts_with("A at t = 1e-320 from A = I/3:"), "{t}");
}

#[test]
fn fit_summary_file() {
    let truth = Params::new(0.8, 0.3).unwrap();
    let legs: Vec<Value> = [1.0, -1.0]
        .iter()
        .map(|&d| {
            let a = steady_shear(d, &truth).unwrap().a;
            let mut v = leg_json(&Measurement { direction: d, mean: a.sym6(), se: [0.003; 6] });
            v["zeta"] = serde_json::json!({"mean": 0.5, "se": 0.01});
            v["gap"] = serde_json::json!({"mean": 0.02, "se": 0.0001});
            v
        })
        .collect();
    let summary = serde_json::json!({"pressure": 900.0, "rg": 0.6, "legs": legs, "cost": {"wall_s": 10}});
    let dir = std::env::temp_dir().join(format!("granalign-model-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("summary.json");
    std::fs::write(&path, summary.to_string()).unwrap();
    let p = path.to_str().unwrap();
    let v = json(&["fit", p, "--json"]);
    assert_eq!(v["legs"].as_array().unwrap().len(), 2);
    for f in v["legs"].as_array().unwrap().iter().chain(std::iter::once(&v["joint"])) {
        assert!((num(&f["lambda"]["value"]) - 0.8).abs() < 1e-6 && (num(&f["psi"]["value"]) - 0.3).abs() < 1e-6);
        let ci = f["lambda"]["ci"].as_array().unwrap();
        assert!(num(&ci[0]) < 0.8 && 0.8 < num(&ci[1]));
        assert!(num(&f["relative_residual"]) < 1e-8);
    }
    assert!((num(&v["paper"]["lambda"]) - granalign_model::paper_lambda(0.6)).abs() < 1e-15);
    let text = out(&["fit", p]).unwrap();
    assert!(text.contains("joint") && text.contains("paper at r_g = 0.6"));
    // malformed JSON and a missing file
    std::fs::write(&path, "{\"legs\": [").unwrap();
    assert!(out(&["fit", p]).unwrap_err().contains("malformed JSON"));
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(out(&["fit", p]).unwrap_err().contains("cannot read summary"));
}

/// Bad input gives a message naming the field and the limit, never a panic or a NaN.
#[test]
fn bad_input_messages() {
    let e = out(&["steady", "--rg", "1.5"]).unwrap_err();
    assert!(e.contains("rg") && e.contains("-1 < rg < 1"), "{e}");
    let e = out(&["steady", "--rg", "0.5", "--psi", "-0.1"]).unwrap_err();
    assert!(e.contains("--psi") && e.contains("psi >= 0"), "{e}");
    let e = out(&["steady", "--rg", "0.5", "--lambda", "1.2"]).unwrap_err();
    assert!(e.contains("lambda") && e.contains("-1 <= lambda <= 1"), "{e}");
    let e = out(&["run", "--grad", "0,0,x,0,0,0,0,0,0", "--rg", "0.5", "--until", "1"]).unwrap_err();
    assert!(e.contains("L13"), "{e}");
    let e = out(&["run", "--grad", "0,0,1", "--rg", "0.5", "--until", "1"]).unwrap_err();
    assert!(e.contains("--grad") && e.contains("9"), "{e}");
    let e = out(&["run", "--grad", "0,0,1,0,0,0,0,0,inf", "--rg", "0.5", "--until", "1"]).unwrap_err();
    assert!(e.contains("L33") && e.contains("finite"), "{e}");
    let e = out(&["run", "--grad", "0,0,1,0,0,0,0,0,0", "--rg", "0.5", "--until", "-1"]).unwrap_err();
    assert!(e.contains("--until"), "{e}");
    // A duration past the work bound is refused up front (it ran ~75 s into the step limit).
    let e = out(&["run", "--grad", "0,1,0,0,0,0,0,0,0", "--rg", "0.6", "--until", "1e9"]).unwrap_err();
    assert!(e.contains("--until") && e.contains("1e7"), "{e}");
    let e = out(&["run", "--grad", "0,1,0,0,0,0,0,0,0", "--rg", "0.6", "--until", "2e4", "--psi", "1000"]).unwrap_err();
    assert!(e.contains("--until") && e.contains("psi = 1000"), "{e}");
    let e = out(&["reversal", "--rg", "0.6", "--until", "1e9", "--every", "1e6"]).unwrap_err();
    assert!(e.contains("until") && e.contains("1e7"), "{e}");
    let e = out(&["reversal", "--rg", "0.5", "--until", "5", "--every", "0"]).unwrap_err();
    assert!(e.contains("every") && e.contains("> 0"), "{e}");
    assert!(out(&["steady", "--rg", "abc"]).is_err());
    assert!(out(&["steady", "--rg", "NaN"]).unwrap_err().contains("finite"));
    // psi = 0 in simple shear has no attracting steady state: an error or a finite answer
    match out(&["steady", "--rg", "0.5", "--psi", "0", "--json"]) {
        Ok(s) => assert!(!s.contains("NaN") && !s.contains("null")),
        Err(e) => assert!(e.contains("steady state"), "{e}"),
    }
}

/// A large psi is refused up front, naming `--psi` and the limit, in every subcommand that takes
/// it (it took 50 s and then failed at 1e5, ran > 60 s at 1e6, and gave "non-finite state at
/// t = 0" at 1e10); the limit itself is admissible and fast.
#[test]
fn large_psi_is_refused_up_front() {
    for psi in ["1000.001", "1e5", "1e10"] {
        for args in [
            vec!["steady", "--rg", "0.6", "--psi", psi],
            vec!["reversal", "--rg", "0.6", "--until", "1", "--every", "0.5", "--psi", psi],
            vec!["run", "--grad", "0,0,1,0,0,0,0,0,0", "--rg", "0.6", "--until", "1", "--psi", psi],
        ] {
            let t = std::time::Instant::now();
            let e = out(&args).unwrap_err();
            assert!(e.contains("--psi") && e.contains("psi <= 1000"), "{args:?}: {e}");
            assert!(t.elapsed().as_secs_f64() < 0.1, "{args:?} took {:?}", t.elapsed());
        }
    }
    let t = std::time::Instant::now();
    let v = json(&["steady", "--rg", "0.6", "--psi", "1000", "--json"]);
    // zeta = |lambda| / sqrt(3 (1 + psi^2)) to O(1/psi^3) for large psi
    let z = granalign_model::paper_lambda(0.6) / (3.0f64 * (1.0 + 1e6)).sqrt();
    assert!((num(&v["zeta"]) - z).abs() < 1e-3 * z, "{} vs {z}", v["zeta"]);
    let s = out(&["reversal", "--rg", "0.6", "--until", "1", "--every", "0.5", "--psi", "1000"]).unwrap();
    assert_eq!(s.lines().count(), 1 + 3);
    assert!(t.elapsed().as_secs_f64() < 0.5, "psi = 1000 took {:?}", t.elapsed());
    let e = out(&["steady", "--rg", "0.5", "--lambda", "1.2"]).unwrap_err();
    assert!(e.contains("--lambda"), "{e}");
}

/// `fit FILE` on the LIGGGHTS reference summary, edited: an impossible A is refused naming the
/// field with the summary's index (the per-leg fits see one leg each), a repeated direction is
/// refused naming the leg, and a leg marked `"steady": false` is fitted with a warning naming it
/// (stderr, JSON `warnings`, the leg's `steady`, and the text line).
#[test]
fn fit_checks_the_summary_legs() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/liggghts/quick_rods/liggghts_summary.json");
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(summary["legs"][0]["steady"], Value::Bool(false));
    let dir = std::env::temp_dir().join(format!("granalign-model-cli-legs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, v: &Value| {
        let p = dir.join(name);
        std::fs::write(&p, v.to_string()).unwrap();
        p.to_str().unwrap().to_string()
    };
    let mut bad = summary.clone();
    bad["legs"][1]["A11"]["mean"] = 5.0.into();
    let e = out(&["fit", &write("a11.json", &bad)]).unwrap_err();
    assert!(e.contains("legs[1].A11.mean") && e.contains("<= 1"), "{e}");
    let mut dup = summary.clone();
    dup["legs"][1]["direction"] = 1.0.into();
    let e = out(&["fit", &write("dup.json", &dup)]).unwrap_err();
    assert!(e.contains("legs[1].direction"), "{e}");
    let p = write("ok.json", &summary);
    let cmd = parse_args(["fit", p.as_str()]).unwrap();
    let (text, warnings) = execute_with_warnings(&cmd).unwrap();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(warnings[0].contains("legs[0]") && warnings[0].contains("steady"), "{}", warnings[0]);
    let leg0 = text.lines().find(|l| l.starts_with("leg 0")).unwrap();
    assert!(leg0.contains("not steady"), "{leg0}");
    assert!(!text.lines().find(|l| l.starts_with("leg 1")).unwrap().contains("not steady"));
    let v = json(&["fit", p.as_str(), "--json"]);
    assert_eq!(v["legs"][0]["steady"], Value::Bool(false));
    assert_eq!(v["legs"][1]["steady"], Value::Bool(true));
    assert_eq!(v["warnings"].as_array().unwrap().len(), 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A synthetic two-leg summary (model steady states at lambda = 0.8, psi = 0.3, se = 0.003),
/// written to `name` in a fresh directory; returns (directory, path).
fn synthetic_summary(name: &str) -> (std::path::PathBuf, String) {
    let truth = Params::new(0.8, 0.3).unwrap();
    let legs: Vec<Value> = [1.0, -1.0]
        .iter()
        .map(|&d| leg_json(&Measurement { direction: d, mean: steady_shear(d, &truth).unwrap().a.sym6(), se: [0.003; 6] }))
        .collect();
    let dir = std::env::temp_dir().join(format!("granalign-model-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("summary.json");
    std::fs::write(&path, serde_json::json!({"rg": 0.6, "legs": legs}).to_string()).unwrap();
    let p = path.to_str().unwrap().to_string();
    (dir, p)
}

/// `fit --bootstrap N` is bounded on both sides, up front, naming `--bootstrap` and the limits:
/// usize::MAX panicked (capacity overflow), 1e11 aborted on allocation, 1e7 ran for minutes, and
/// 0..9 were reported as a failure of "leg 0" after that leg's fit.
#[test]
fn bootstrap_count_is_bounded_up_front() {
    let (dir, p) = synthetic_summary("bootstrap");
    for n in ["18446744073709551615", "100000000000", "10000000", "2001", "0", "9"] {
        let e = out(&["fit", &p, "--bootstrap", n]).unwrap_err();
        assert!(e.contains(&format!("--bootstrap = {n}")) && e.contains("10 <= resamples <= 2000"), "{n}: {e}");
        assert!(!e.contains("leg 0"), "{n}: {e}");
    }
    // checked before the file is read
    let e = out(&["fit", "/nonexistent/summary.json", "--bootstrap", "0"]).unwrap_err();
    assert!(e.contains("--bootstrap"), "{e}");
    let v = json(&["fit", &p, "--json", "--bootstrap", "10"]);
    assert!(v["joint"]["lambda"]["ci_bootstrap"].as_array().is_some_and(|b| b.len() == 2), "{v}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `fit FILE` names the file in the summary's errors: a leg without standard errors (a shear run
/// writes none for fewer than two blocks after the steady start) and a plain run's summary.
#[test]
fn fit_names_the_file_and_what_is_missing() {
    let (dir, p) = synthetic_summary("no-se");
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    for k in ["A11", "A22", "A33", "A12", "A13", "A23"] {
        v["legs"][1][k]["se"] = Value::Null;
    }
    std::fs::write(&p, v.to_string()).unwrap();
    let e = out(&["fit", &p]).unwrap_err();
    assert!(e.contains(&format!("summary {p}:")) && e.contains("legs[1] (direction -1) has no standard error"), "{e}");
    assert!(e.contains("observe.block_strain"), "{e}");
    std::fs::write(&p, r#"{"steps": 1000, "time": 0.001, "spheres": 2, "particles": 2}"#).unwrap();
    let e = out(&["fit", &p]).unwrap_err();
    assert!(e.contains(&format!("summary {p}:")) && e.contains("plain run's summary"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `run`: the work is |L| x --until, and the message names both (|L| = 1e10 for one time unit
/// was reported as "--until = 1e10"); an |L| whose squares overflow (an entry of 1e300 gave
/// "--until = inf") or underflow (|L| = 1e-300 dropped the relaxation term and answered a
/// different A) is refused naming --grad. Between, Eq. 3 is rate independent.
#[test]
fn run_names_grad_and_until_in_the_work_bound() {
    let run = |g: &str, until: &str| out(&["run", "--grad", &format!("0,0,{g},0,0,0,0,0,0"), "--rg", "0.6", "--until", until, "--json"]);
    for (g, until) in [("1e300", "1"), ("1e300", "0"), ("1e-300", "1e300"), ("1e101", "1e-101")] {
        let e = run(g, until).unwrap_err();
        assert!(e.contains("--grad") && e.contains(&format!("|L| = {g}")) && e.contains("1e-100 <= |L| <= 1e100"), "{g} {until}: {e}");
        assert!(!e.contains("inf") && !e.contains("NaN"), "{e}");
    }
    let e = run("1e10", "1").unwrap_err();
    assert!(e.contains("|L| = 1e10 from --grad") && e.contains("--until = 1)") && e.contains("= 1e10 strain units") && e.contains("1e7"), "{e}");
    let e = run("1e-3", "1e12").unwrap_err();
    assert!(e.contains("|L| = 0.001 from --grad") && e.contains("--until = 1e12") && e.contains("= 1e9 strain units"), "{e}");
    let a = |v: &Value| tensor(&v["A"]);
    let unit: Value = serde_json::from_str(&run("1", "1").unwrap()).unwrap();
    for (g, until) in [("1e100", "1e-100"), ("1e-100", "1e100")] {
        let v: Value = serde_json::from_str(&run(g, until).unwrap()).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                assert!((a(&v)[i][j] - a(&unit)[i][j]).abs() < 1e-9, "{g} x {until}: {v} vs {unit}");
            }
        }
    }
}

/// `reversal`: the row count is printed in scientific notation (--every 1e-300 printed a
/// 301-digit number), bounded at 1e6 rows (1e7 took 26 s and 2.3 GB), and the errors name the
/// options (`--until`, `--every`), not the library's fields.
#[test]
fn reversal_rows_are_bounded_and_named() {
    let e = out(&["reversal", "--rg", "0.6", "--until", "1", "--every", "1e-300"]).unwrap_err();
    assert!(e.contains("--until/--every = 1.0000000000009999e300") && e.contains("at most 1e6 output rows"), "{e}");
    let e = out(&["reversal", "--rg", "0.6", "--until", "1", "--every", "5e-324"]).unwrap_err();
    assert!(e.contains("--until/--every = inf") && e.contains("1e6"), "{e}");
    let e = out(&["reversal", "--rg", "0.6", "--until", "1e6", "--every", "0.5"]).unwrap_err();
    assert!(e.contains("--until/--every = 2e6") && e.contains("1e6"), "{e}");
    let e = out(&["reversal", "--rg", "0.6", "--until", "1e9", "--every", "1e6"]).unwrap_err();
    assert!(e.contains("--until = 1e9"), "{e}");
    let e = out(&["reversal", "--rg", "0.6", "--until", "1", "--every", "-1"]).unwrap_err();
    assert!(e.contains("--every = -1"), "{e}");
}

/// `run` of an L with a trace (a compressible flow) is accepted with a warning on stderr: Eq. 3
/// ignores the volumetric rate exactly (it was accepted silently), so A is that of the deviator.
#[test]
fn run_warns_that_the_trace_is_ignored() {
    let run = |g: &str| execute_with_warnings(&parse_args(["run", "--grad", g, "--rg", "0.6", "--until", "1", "--json"]).unwrap()).unwrap();
    let (s, w) = run("1,0,0,0,0,0,0,0,0");
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("--grad has tr L = 1") && w[0].contains("ignores it") && w[0].contains("L - (tr L/3) I"), "{}", w[0]);
    let (d, wd) = run("0.6666666666666666,0,0,0,-0.3333333333333333,0,0,0,-0.3333333333333334");
    assert!(wd.is_empty(), "{wd:?}");
    let (a, b): (Value, Value) = (serde_json::from_str(&s).unwrap(), serde_json::from_str(&d).unwrap());
    let (a, b) = (tensor(&a["A"]), tensor(&b["A"]));
    for i in 0..3 {
        for j in 0..3 {
            assert!((a[i][j] - b[i][j]).abs() < 1e-9, "{a:?} vs {b:?}"); // the integrator's rtol 1e-10
        }
    }
    assert!(run("0,0,1,0,0,0,0,0,0").1.is_empty());
    assert!(run("-1,0,0,0,0.5,0,0,0,0.5").1.is_empty());
}
