//! The `granalign model ...` subcommands. Mount [`ModelCommand`] in a clap parser:
//!
//! ```text
//! #[derive(clap::Subcommand)]
//! enum Command {
//!     /// The kinematic model (Eq. 3)
//!     #[command(subcommand)]
//!     Model(granalign_model::cli::ModelCommand),
//! }
//! // ... Command::Model(m) => granalign_model::cli::run(&m).map_err(|e| e.to_string()),
//! ```
//!
//! [`execute`] returns the text that [`run`] prints, so the commands can be tested without a
//! process. Every bad input is an `Err` naming the field and the limit.

use crate::error::{num_text, ModelError};
use crate::fit::{fit, parse_summary, Estimate, FitOptions, FitResult, Measurement, Weighting, NO_INTERVAL_ALL_SE_ZERO};
use crate::integrate::{check_orientation, check_work, integrate_const, Options};
use crate::invariants::invariants;
use crate::params::{paper_lambda, paper_psi, Params, PAPER_RG_EXTRAPOLATED};
use crate::steady::steady_shear;
use crate::tensor::Tensor;
use crate::transient::shear_reversal;
use clap::{Args, Subcommand};
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::path::PathBuf;

/// The grain shape and the model's parameters, as `steady`, `reversal` and `run` take them.
#[derive(Args, Debug, Clone, Copy, PartialEq)]
pub struct Shape {
    /// Shape ratio r_g = (l-d)/(l+d), -1 < r_g < 1; sets lambda(r_g), psi(r_g).
    #[arg(long, allow_negative_numbers = true)]
    pub rg: f64,
    /// Override lambda (|lambda| <= 1).
    #[arg(long, allow_negative_numbers = true)]
    pub lambda: Option<f64>,
    /// Override psi (0 <= psi <= 1000).
    #[arg(long, allow_negative_numbers = true)]
    pub psi: Option<f64>,
}

/// The model's subcommands.
#[derive(Subcommand, Debug, Clone, PartialEq)]
pub enum ModelCommand {
    /// Steady state of simple shear (gamma_dot > 0): A, zeta, zeta1, alpha.
    Steady {
        #[command(flatten)]
        shape: Shape,
        /// Print JSON {"rg","lambda","psi","A","zeta","zeta1","alpha_deg"}.
        #[arg(long)]
        json: bool,
    },
    /// Shear reversal from the steady state at t_hat = 0 (t_hat = t |gamma_dot|); CSV output.
    Reversal {
        #[command(flatten)]
        shape: Shape,
        /// Last t_hat (always the last row, also when --every does not divide it).
        #[arg(long, allow_negative_numbers = true)]
        until: f64,
        /// Output interval in t_hat (rows at 0, every, 2 every, ... below --until, then --until).
        #[arg(long, allow_negative_numbers = true)]
        every: f64,
    },
    /// Integrate from A = I/3 under a constant velocity gradient L (L_ij = dv_i/dx_j).
    Run {
        /// L11,L12,L13,L21,L22,L23,L31,L32,L33 (row-major, 1/time).
        #[arg(long, allow_hyphen_values = true)]
        grad: String,
        #[command(flatten)]
        shape: Shape,
        /// End time (in the time unit of 1/L).
        #[arg(long, allow_negative_numbers = true)]
        until: f64,
        #[arg(long)]
        json: bool,
    },
    /// Fit (lambda, psi) to a shear-cell summary (per leg and jointly).
    Fit {
        /// The summary JSON file.
        summary: PathBuf,
        #[arg(long)]
        json: bool,
        /// Weight the components by 1/se (chi-square) instead of the paper's plain Frobenius norm.
        #[arg(long)]
        weighted: bool,
        /// Also compute parametric-bootstrap intervals with this many resamples.
        #[arg(long)]
        bootstrap: Option<usize>,
        /// Seed of the bootstrap.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
}

/// Runs a subcommand, prints its output to stdout and its warnings to stderr.
pub fn run(cmd: &ModelCommand) -> Result<(), ModelError> {
    let (out, warnings) = execute_with_warnings(cmd)?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    crate::io::write_stdout(&out).map_err(ModelError::Output)
}

/// Runs a subcommand and returns what [`run`] prints to stdout.
pub fn execute(cmd: &ModelCommand) -> Result<String, ModelError> {
    execute_with_warnings(cmd).map(|(s, _)| s)
}

/// Runs a subcommand and returns what [`run`] prints to stdout and, separately, the warnings it
/// prints to stderr (e.g. `fit` of a leg the shear run did not find steady, `run` of an L with a
/// trace).
pub fn execute_with_warnings(cmd: &ModelCommand) -> Result<(String, Vec<String>), ModelError> {
    match cmd {
        ModelCommand::Steady { shape: Shape { rg, lambda, psi }, json } => {
            steady_cmd(*rg, *lambda, *psi, *json).map(|s| (s, extrapolation_warning(*rg, *lambda, *psi).into_iter().collect()))
        }
        ModelCommand::Reversal { shape: Shape { rg, lambda, psi }, until, every } => reversal_cmd(*rg, *until, *every, *lambda, *psi)
            .map(|s| (s, extrapolation_warning(*rg, *lambda, *psi).into_iter().collect())),
        ModelCommand::Run { grad, shape: Shape { rg, lambda, psi }, until, json } => run_cmd(grad, *rg, *until, *lambda, *psi, *json).map(|(s, mut w)| {
            w.extend(extrapolation_warning(*rg, *lambda, *psi));
            (s, w)
        }),
        ModelCommand::Fit { summary, json, weighted, bootstrap, seed } => {
            fit_cmd(summary, *json, *weighted, bootstrap.map(|n| (n, *seed)))
        }
    }
}

fn mat(a: &Tensor) -> Value {
    json!(a.0)
}

/// [`Params::from_rg_with`] with the errors naming the command-line options (`--rg`, `--lambda`,
/// `--psi`) rather than the library's field names.
fn cli_params(rg: f64, lambda: Option<f64>, psi: Option<f64>) -> Result<Params, ModelError> {
    Params::from_rg_with(rg, lambda, psi).map_err(|e| cli_names(e, &["rg", "lambda", "psi"]))
}

/// The warning for |--rg| > [`PAPER_RG_EXTRAPOLATED`] when lambda or psi comes from the paper's
/// law: Eq. 3 is defined for |r_g| < 1, so this is no error, but the laws are curve fits to data in
/// r_g in [-0.6, -0.2] and [0.2, 0.7], and `steady --rg 0.99` used them without a word while a
/// scene refuses |r_g| > 0.8. None once both --lambda and --psi are given.
fn extrapolation_warning(rg: f64, lambda: Option<f64>, psi: Option<f64>) -> Option<String> {
    let laws: Vec<&str> = [(lambda, "lambda(r_g) = (2/pi) atan(5.5 r_g)"), (psi, "psi(r_g) = 0.85 exp(-4 r_g^2)")]
        .into_iter()
        .filter_map(|(given, law)| given.is_none().then_some(law))
        .collect();
    if laws.is_empty() || !(rg.abs() > PAPER_RG_EXTRAPOLATED) {
        return None;
    }
    let (what, options) = match (lambda, psi) {
        (None, None) => ("the paper's fits", "--lambda and --psi"),
        (None, Some(_)) => ("the paper's fit", "--lambda"),
        _ => ("the paper's fit", "--psi"),
    };
    Some(format!(
        "--rg = {rg}: {} {} {what} to its simple-shear data in r_g in [-0.6, -0.2] and [0.2, 0.7] (\"might not be accurate for small or large values of |r_g|\"), extrapolated here beyond |r_g| = {PAPER_RG_EXTRAPOLATED} (also the largest |r_g| a granalign scene builds, so no DEM run here checks it); give {options} to set {}",
        laws.join(" and "),
        if laws.len() == 2 { "are" } else { "is" },
        if laws.len() == 2 { "them" } else { "it" },
    ))
}

/// An error naming one of the library's `fields` renamed to the command-line option (`rg` ->
/// `--rg`, `until/every` -> `--until/--every`).
fn cli_names(e: ModelError, fields: &[&str]) -> ModelError {
    match e {
        ModelError::Invalid { field, value, limit } if fields.contains(&field.as_str()) => {
            let field = field.split('/').map(|f| format!("--{f}")).collect::<Vec<_>>().join("/");
            ModelError::Invalid { field, value, limit }
        }
        e => e,
    }
}

/// The JSON object of `steady`: {"rg","lambda","psi","A","zeta","zeta1","alpha_deg"}.
pub fn steady_json(rg: f64, lambda: Option<f64>, psi: Option<f64>) -> Result<Value, ModelError> {
    let p = cli_params(rg, lambda, psi)?;
    let s = steady_shear(1.0, &p)?;
    let inv = invariants(&s.a);
    Ok(json!({
        "rg": rg, "lambda": p.lambda, "psi": p.psi, "A": mat(&s.a),
        "zeta": inv.zeta, "zeta1": inv.zeta1, "alpha_deg": inv.alpha_deg,
    }))
}

fn steady_cmd(rg: f64, lambda: Option<f64>, psi: Option<f64>, as_json: bool) -> Result<String, ModelError> {
    let v = steady_json(rg, lambda, psi)?;
    if as_json {
        return Ok(format!("{v}\n"));
    }
    let p = cli_params(rg, lambda, psi)?;
    let a = steady_shear(1.0, &p)?.a;
    let inv = invariants(&a);
    let mut s = String::new();
    let _ = writeln!(s, "steady simple shear (gamma_dot > 0), r_g = {rg}: lambda = {:.6}, psi = {:.6}", p.lambda, p.psi);
    for row in a.0 {
        let _ = writeln!(s, "  A = [{:>10.6} {:>10.6} {:>10.6}]", row[0], row[1], row[2]);
    }
    let e = inv.eigenvalues;
    let _ = writeln!(s, "  eigenvalues a1, a2, a3 = {:.6}, {:.6}, {:.6}", e[0], e[1], e[2]);
    let _ = writeln!(s, "  zeta      = {:.6}", inv.zeta);
    let _ = writeln!(s, "  zeta1     = {:.6}", inv.zeta1);
    let _ = writeln!(s, "  alpha_deg = {:.4}", inv.alpha_deg);
    Ok(s)
}

/// The rows of `reversal`: (t_hat, A) and their invariants.
fn reversal_cmd(rg: f64, until: f64, every: f64, lambda: Option<f64>, psi: Option<f64>) -> Result<String, ModelError> {
    let p = cli_params(rg, lambda, psi)?;
    let rows = shear_reversal(&p, until, every).map_err(|e| cli_names(e, &["until", "every", "until/every"]))?;
    let mut s = String::from("t_hat,A11,A22,A33,A12,A13,A23,zeta,zeta1,alpha_deg\n");
    for (t, a) in rows {
        let c = a.sym6();
        let inv = invariants(&a);
        let _ = writeln!(
            s,
            "{t},{},{},{},{},{},{},{},{},{}",
            c[0], c[1], c[2], c[3], c[4], c[5], inv.zeta, inv.zeta1, inv.alpha_deg
        );
    }
    Ok(s)
}

/// Parses "L11,L12,...,L33" (9 finite numbers, row-major) into a velocity gradient.
pub fn parse_grad(s: &str) -> Result<Tensor, ModelError> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 9 {
        return Err(ModelError::invalid("--grad", format!("{s:?} ({} values)", parts.len()), "9 comma-separated numbers L11,L12,L13,L21,L22,L23,L31,L32,L33"));
    }
    let mut l = Tensor::ZERO;
    for (k, p) in parts.iter().enumerate() {
        let v: f64 = p.parse().map_err(|_| {
            ModelError::invalid(&format!("--grad entry L{}{}", k / 3 + 1, k % 3 + 1), format!("{p:?}"), "a number")
        })?;
        if !v.is_finite() {
            return Err(ModelError::invalid(&format!("--grad entry L{}{}", k / 3 + 1, k % 3 + 1), v, "finite"));
        }
        l.0[k / 3][k % 3] = v;
    }
    Ok(l)
}

/// The range of a non-zero |L| (Frobenius norm, 1/time) `run` accepts. Eq. 3 is rate independent
/// (A depends on the strain |L| t only), so nothing is lost by rescaling the time unit, while
/// Eq. 3 squares entries of L (|D'| = sqrt(2 D':D')): near 1e154 that overflowed, and below
/// ~1e-154 |D'| underflowed to 0, silently dropping the relaxation term (|L| = 1e-300 for 1e300
/// time units gave a different A than |L| = 1 for one).
const GRAD_NORM_MIN: f64 = 1e-100;
const GRAD_NORM_MAX: f64 = 1e100;

/// |L| without overflow in the squares (an entry of 1e300 gives 1e300, not inf).
fn grad_norm(l: &Tensor) -> f64 {
    let m = l.max_abs();
    if m > 0.0 {
        m * l.0.iter().flatten().map(|x| (x / m).powi(2)).sum::<f64>().sqrt()
    } else {
        0.0
    }
}

/// The JSON object of `run`: {"t","A","zeta","zeta1","alpha_deg"}.
pub fn run_json(grad: &str, rg: f64, until: f64, lambda: Option<f64>, psi: Option<f64>) -> Result<Value, ModelError> {
    let l = parse_grad(grad)?;
    let p = cli_params(rg, lambda, psi)?;
    if !(until.is_finite() && until >= 0.0) {
        return Err(ModelError::invalid("--until", until, "finite and >= 0"));
    }
    let norm = grad_norm(&l);
    if !(norm == 0.0 || (GRAD_NORM_MIN..=GRAD_NORM_MAX).contains(&norm)) {
        return Err(ModelError::invalid(
            "--grad",
            format!("{grad:?} (|L| = {norm:e})"),
            "|L| = 0 or 1e-100 <= |L| <= 1e100 per time unit (Eq. 3 is rate independent: only the strain |L| x --until matters, so rescale the time unit; its products of L overflow near 1e154 and underflow near 1e-154)",
        ));
    }
    // The work is |L| x --until: name both, not only the one that happens to be large.
    let field = format!("strain |L| x --until (|L| = {} from --grad, --until = {})", num_text(norm), num_text(until));
    check_work(&field, norm * until, &p)?;
    let (a, _) = integrate_const(Tensor::isotropic(), l, until, &p, &Options::default())?;
    check_orientation(&a, "A(until)")?;
    let inv = invariants(&a);
    Ok(json!({ "t": until, "A": mat(&a), "zeta": inv.zeta, "zeta1": inv.zeta1, "alpha_deg": inv.alpha_deg }))
}

/// The warning of `run` for a gradient with a volumetric part: Eq. 3 does not see it. With
/// D = D' + (tr L/3) I, the lambda term gains (2 tr L/3) (1 - tr A) A = 0 on tr A = 1, |D'| is
/// deviatoric and W has no trace, so A evolves exactly as under L - (tr L/3) I. Accepted (a
/// measured L of a dilating or compacting flow has a trace, and dropping it is the model), but
/// said, since a compressible L typed on purpose might be expected to matter.
fn trace_warning(l: &Tensor) -> Option<String> {
    let tr = l.trace();
    (tr.abs() > 1e-9 * grad_norm(l)).then(|| {
        format!(
            "--grad has tr L = {} (a volumetric rate): Eq. 3 ignores it (its isotropic part of D cancels in lambda [D A + A D - 2 (A:D) A] on tr A = 1, and |D'| is deviatoric), so A is that of L - (tr L/3) I",
            num_text(tr)
        )
    })
}

fn run_cmd(grad: &str, rg: f64, until: f64, lambda: Option<f64>, psi: Option<f64>, as_json: bool) -> Result<(String, Vec<String>), ModelError> {
    let v = run_json(grad, rg, until, lambda, psi)?;
    let warnings: Vec<String> = trace_warning(&parse_grad(grad)?).into_iter().collect();
    if as_json {
        return Ok((format!("{v}\n"), warnings));
    }
    let mut s = format!("A at t = {} from A = I/3:\n", num_text(until));
    for row in v["A"].as_array().into_iter().flatten() {
        let r: Vec<String> = row.as_array().into_iter().flatten().map(|x| format!("{:>10.6}", x.as_f64().unwrap_or(0.0))).collect();
        let _ = writeln!(s, "  [{}]", r.join(" "));
    }
    // (a serde_json Value ignores the precision: read the numbers out)
    let f = |k: &str| v[k].as_f64().unwrap_or(0.0);
    let _ = writeln!(s, "  zeta = {:.6}, zeta1 = {:.6}, alpha_deg = {:.4}", f("zeta"), f("zeta1"), f("alpha_deg"));
    Ok((s, warnings))
}

/// {value, sd, ci, ci_bootstrap, no_interval}: with a reason in `no_interval` (the standard errors
/// give sd = 0), `ci` and `ci_bootstrap` are null, not a zero-width interval.
fn estimate_value(e: &Estimate) -> Value {
    match e.no_interval {
        None => json!({"value": e.value, "sd": e.sd, "ci": e.ci, "ci_bootstrap": e.ci_bootstrap, "no_interval": null}),
        Some(why) => json!({"value": e.value, "sd": e.sd, "ci": null, "ci_bootstrap": null, "no_interval": why}),
    }
}

/// Whether `v` lies in the estimate's interval; None if it has none.
fn in_ci(e: &Estimate, v: f64) -> Option<bool> {
    e.no_interval.is_none().then(|| e.ci[0] <= v && v <= e.ci[1])
}

fn fit_value(r: &FitResult) -> Value {
    json!({
        "lambda": estimate_value(&r.lambda),
        "psi": estimate_value(&r.psi),
        "correlation": r.correlation,
        "confidence": r.confidence,
        "residual_norm": r.residual_norm,
        "relative_residual": r.relative_residual,
        "at_bound": r.at_bound,
        "model_A": r.model.iter().map(mat).collect::<Vec<_>>(),
    })
}

/// The JSON object of `fit`: {"rg", "paper": {"lambda","psi"} | null, "legs": [fit per leg],
/// "joint": fit of all legs, "warnings": [text]}; each fit has lambda/psi {value, sd, ci,
/// ci_bootstrap, no_interval}, correlation, residual_norm, relative_residual, at_bound, model_A;
/// each leg also its direction and `steady` (the summary's flag, null if absent). An estimate
/// whose standard errors give it sd = 0 (e.g. a summary with every se = 0) has `ci` and
/// `ci_bootstrap` null and the reason in `no_interval`; the paper's `*_in_joint_ci` are then null.
///
/// A leg marked `"steady": false` is fitted but warned about: the plateau detector of the shear
/// run is a threshold on a noisy series, and short runs (the quick preset, the LIGGGHTS
/// reference) flag legs that are close to their plateau; refusing would leave no way to fit them
/// short of editing the file, while the warning and the flag keep the caveat in the output.
pub fn fit_json(summary: &Value, weighted: bool, bootstrap: Option<(usize, u64)>) -> Result<Value, ModelError> {
    cli_bootstrap(bootstrap)?;
    let s = parse_summary(summary)?;
    let opts = FitOptions {
        weighting: if weighted { Weighting::InverseVariance } else { Weighting::Frobenius },
        bootstrap,
        ..FitOptions::default()
    };
    // checked once with the summary's indices (the per-leg fits see one leg each)
    crate::fit::validate(&s.legs, opts.weighting)?;
    let mut warnings = Vec::new();
    for (i, st) in s.steady.iter().enumerate() {
        if *st == Some(false) {
            warnings.push(format!(
                "legs[{i}] (direction {:+}) is marked \"steady\": false (no plateau found in the shear run); its fit, and the joint fit, treat a transient as a steady state",
                s.legs[i].direction
            ));
        }
    }
    let mut legs = Vec::new();
    for (i, m) in s.legs.iter().enumerate() {
        let r = fit(std::slice::from_ref(m), &opts).map_err(|e| ModelError::Fit(format!("leg {i}: {e}")))?;
        let mut v = fit_value(&r);
        v["direction"] = json!(m.direction);
        v["steady"] = json!(s.steady[i]);
        legs.push(v);
    }
    let joint = fit(&s.legs, &opts).map_err(|e| ModelError::Fit(format!("joint: {e}")))?;
    let paper = s.rg.map(|rg| {
        let (l, p) = (paper_lambda(rg), paper_psi(rg));
        json!({
            "lambda": l, "psi": p,
            "lambda_in_joint_ci": in_ci(&joint.lambda, l),
            "psi_in_joint_ci": in_ci(&joint.psi, p),
        })
    });
    Ok(json!({
        "rg": s.rg, "pressure": s.pressure,
        "weighting": if weighted { "inverse_variance" } else { "frobenius" },
        "paper": paper, "legs": legs, "joint": fit_value(&joint), "warnings": warnings,
    }))
}

/// [`crate::fit::check_bootstrap`] naming `--bootstrap`: checked before the summary is read, so a
/// bad count is refused once, not as a failure of the first leg's fit.
fn cli_bootstrap(bootstrap: Option<(usize, u64)>) -> Result<(), ModelError> {
    match bootstrap {
        Some((n, _)) => crate::fit::check_bootstrap(n).map_err(|e| match e {
            ModelError::Invalid { value, limit, .. } => ModelError::Invalid { field: "--bootstrap".into(), value, limit },
            e => e,
        }),
        None => Ok(()),
    }
}

/// The most bytes [`read_summary`] reads from a summary file (64 MiB). A shear run's
/// summary.json is tens of kB; without a bound `model fit /dev/zero` (or /dev/urandom, or a large
/// file given by mistake) read until memory ran out.
pub const SUMMARY_MAX_BYTES: u64 = 64 << 20;

/// Reads and parses a summary file; errors name the file (also one of more than
/// [`SUMMARY_MAX_BYTES`], of which no more than that is read).
pub fn read_summary(path: &std::path::Path) -> Result<Value, ModelError> {
    let text = read_capped(path, SUMMARY_MAX_BYTES, "summary")?;
    serde_json::from_str(&text).map_err(|e| ModelError::Input(format!("malformed JSON in {}: {e}", path.display())))
}

/// [`crate::io::read_capped`] as a [`ModelError::Input`].
fn read_capped(path: &std::path::Path, limit: u64, what: &str) -> Result<String, ModelError> {
    crate::io::read_capped(path, limit, what, "a shear run's summary.json is tens of kB").map_err(|e| ModelError::Input(e.to_string()))
}

fn fit_cmd(path: &std::path::Path, as_json: bool, weighted: bool, bootstrap: Option<(usize, u64)>) -> Result<(String, Vec<String>), ModelError> {
    cli_bootstrap(bootstrap)?;
    let summary = read_summary(path)?;
    // the summary's errors ("summary: ...") name the file
    let v = fit_json(&summary, weighted, bootstrap).map_err(|e| match e {
        ModelError::Input(m) => match m.strip_prefix("summary: ") {
            Some(rest) => ModelError::Input(format!("summary {}: {rest}", path.display())),
            None => ModelError::Input(m),
        },
        e => e,
    })?;
    let warnings: Vec<String> = v["warnings"].as_array().into_iter().flatten().filter_map(|w| w.as_str().map(String::from)).collect();
    if as_json {
        return Ok((format!("{v}\n"), warnings));
    }
    let mut s = String::new();
    // `of`: whose standard errors ("of leg 0 " or ""), for the reason of a missing interval
    let line = |s: &mut String, name: &str, of: &str, f: &Value| {
        let est = |k: &str| {
            let e = &f[k];
            let mut t = format!("{k} = {:.4}", e["value"].as_f64().unwrap_or(0.0));
            if let Some(c) = e["ci"].as_array() {
                let _ = write!(t, " [{:.4}, {:.4}]", c[0].as_f64().unwrap_or(0.0), c[1].as_f64().unwrap_or(0.0));
            }
            if let Some(b) = e["ci_bootstrap"].as_array() {
                let _ = write!(t, " (bootstrap [{:.4}, {:.4}])", b[0].as_f64().unwrap_or(0.0), b[1].as_f64().unwrap_or(0.0));
            }
            t
        };
        // a zero-width interval from sd = 0 is no interval: say so and why
        let why = |k: &str| {
            f[k]["no_interval"].as_str().map(|r| {
                if r == NO_INTERVAL_ALL_SE_ZERO {
                    format!("every standard error {of}in {} is 0", path.display())
                } else {
                    format!("the standard errors {of}in {} are 0 (or underflow when squared) on every component of A it moves", path.display())
                }
            })
        };
        let note = match (why("lambda"), why("psi")) {
            (Some(a), Some(b)) if a == b => format!("  (no interval for lambda, psi: {a})"),
            (a, b) => [("lambda", a), ("psi", b)].into_iter().filter_map(|(k, r)| r.map(|r| format!("  (no interval for {k}: {r})"))).collect(),
        };
        let _ = writeln!(
            s,
            "{name:<12} {}  {}  |A_M-A_D|/|A_D| = {:.3e}{}{}{note}",
            est("lambda"),
            est("psi"),
            f["relative_residual"].as_f64().unwrap_or(0.0),
            if f["at_bound"].as_bool() == Some(true) { "  (at a bound)" } else { "" },
            if f["steady"].as_bool() == Some(false) { "  (leg not steady)" } else { "" }
        );
    };
    let _ = writeln!(s, "fit of (lambda, psi) to {} ({}% intervals, linearised):", path.display(), 95);
    for (i, leg) in v["legs"].as_array().into_iter().flatten().enumerate() {
        line(&mut s, &format!("leg {i} ({:+})", leg["direction"].as_f64().unwrap_or(0.0)), &format!("of leg {i} "), leg);
    }
    line(&mut s, "joint", "", &v["joint"]);
    if let Some(rg) = v["rg"].as_f64() {
        let place = |k: &str| match v["paper"][k].as_bool() {
            Some(true) => "inside the joint interval",
            Some(false) => "outside the joint interval",
            None => "no joint interval",
        };
        let _ = writeln!(
            s,
            "paper at r_g = {rg}: lambda = {:.4} ({}), psi = {:.4} ({})",
            v["paper"]["lambda"].as_f64().unwrap_or(0.0),
            place("lambda_in_joint_ci"),
            v["paper"]["psi"].as_f64().unwrap_or(0.0),
            place("psi_in_joint_ci"),
        );
    } else {
        let _ = writeln!(s, "(no rg in the summary: no comparison with the paper's lambda(r_g), psi(r_g))");
    }
    Ok((s, warnings))
}

/// A measurement as a summary leg (for tests and the shear cell): the JSON shape [`parse_summary`] reads.
pub fn leg_json(m: &Measurement) -> Value {
    let mut v = json!({ "direction": m.direction });
    for (k, name) in crate::tensor::SYM6_NAMES.iter().enumerate() {
        v[*name] = json!({ "mean": m.mean[k], "se": m.se[k] });
    }
    v
}

#[derive(clap::Parser, Debug)]
#[command(name = "model", about = "The kinematic model of Nadler, Guillard & Einav (PRL 2018, Eq. 3)")]
struct Standalone {
    #[command(subcommand)]
    cmd: ModelCommand,
}

/// Parses the words after `model` (e.g. `["steady", "--rg", "0.6", "--json"]`) into a
/// [`ModelCommand`], as the mounted subcommand would; clap's message on error.
pub fn parse_args<I, T>(args: I) -> Result<ModelCommand, ModelError>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    use clap::Parser;
    let words = std::iter::once(std::ffi::OsString::from("model")).chain(args.into_iter().map(Into::into));
    Standalone::try_parse_from(words).map(|s| s.cmd).map_err(|e| ModelError::Input(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_file(name: &str, bytes: &[u8]) -> std::path::PathBuf {
        let p = std::env::temp_dir().join(format!("granalign-model-cli-{}-{name}", std::process::id()));
        std::fs::write(&p, bytes).unwrap();
        p
    }

    /// A file of more than the limit is refused naming the file and the limit; one of exactly
    /// the limit is read whole.
    #[test]
    fn capped_read_refuses_a_file_over_the_limit() {
        let p = temp_file("cap", &[b' '; 101]);
        let e = read_capped(&p, 100, "summary").unwrap_err().to_string();
        assert!(e.contains(&p.display().to_string()) && e.contains("cap of 100 bytes"), "{e}");
        assert_eq!(read_capped(&p, 101, "summary").unwrap().len(), 101);
        let _ = std::fs::remove_file(&p);
    }

    /// A measured leg no steady state of Eq. 3 is near (a1 along the vorticity e2), with the
    /// standard errors `se`.
    fn misfit_summary(se: [f64; 6]) -> Value {
        let mean = [0.3, 0.5, 0.2, 0.0, 0.05, 0.0];
        json!({ "rg": 0.6, "legs": [leg_json(&Measurement { direction: 1.0, mean, se })] })
    }

    /// Intervals come from the standard errors alone: with all of them 0 they were printed as
    /// `lambda = x [x, x]` beside a large residual, also by the bootstrap. Now they are null with
    /// the reason, in the JSON and in the text naming the file; with se > 0 they are intervals.
    #[test]
    fn zero_standard_errors_give_no_interval() {
        let v = fit_json(&misfit_summary([0.0; 6]), false, Some((10, 1))).unwrap();
        for f in [&v["joint"], &v["legs"][0]] {
            assert!(f["relative_residual"].as_f64().unwrap() > 0.05, "{f}");
            for k in ["lambda", "psi"] {
                assert!(f[k]["ci"].is_null() && f[k]["ci_bootstrap"].is_null(), "{k}: {f}");
                assert_eq!(f[k]["no_interval"].as_str(), Some(NO_INTERVAL_ALL_SE_ZERO), "{k}: {f}");
            }
        }
        assert!(v["paper"]["lambda_in_joint_ci"].is_null() && v["paper"]["psi_in_joint_ci"].is_null(), "{v}");
        let path = temp_file("se0.json", misfit_summary([0.0; 6]).to_string().as_bytes());
        let (text, _) = fit_cmd(&path, false, false, Some((10, 1))).unwrap();
        let _ = std::fs::remove_file(&path);
        let p = path.display().to_string();
        assert!(text.contains(&format!("(no interval for lambda, psi: every standard error in {p} is 0)")), "{text}");
        assert!(text.contains(&format!("(no interval for lambda, psi: every standard error of leg 0 in {p} is 0)")), "{text}");
        assert!(!text.contains(" [") && !text.contains("bootstrap") && text.contains("no joint interval"), "{text}");
        // the same leg with standard errors: intervals of non-zero width, no reason
        let v = fit_json(&misfit_summary([0.003; 6]), false, Some((10, 1))).unwrap();
        for k in ["lambda", "psi"] {
            let e = &v["joint"][k];
            let (c, b) = (e["ci"].as_array().unwrap(), e["ci_bootstrap"].as_array().unwrap());
            assert!(c[1].as_f64().unwrap() > c[0].as_f64().unwrap() && b[1].as_f64().unwrap() > b[0].as_f64().unwrap(), "{e}");
            assert!(e["no_interval"].is_null(), "{e}");
        }
        // standard errors only on A12, A23 (the steady A12 = A23 = 0 whatever lambda, psi) give no variance either
        let v = fit_json(&misfit_summary([0.0, 0.0, 0.0, 0.003, 0.0, 0.003]), false, None).unwrap();
        for k in ["lambda", "psi"] {
            assert_eq!(v["joint"][k]["no_interval"].as_str(), Some(crate::fit::NO_INTERVAL_NO_VARIANCE), "{}", v["joint"]);
        }
    }

    fn warnings(args: &[&str]) -> Vec<String> {
        execute_with_warnings(&parse_args(args.iter().copied()).unwrap()).unwrap().1
    }

    /// |--rg| > 0.8 with a parameter from the paper's laws warns in every subcommand that takes
    /// --rg (it ran without a word); at 0.8, or with both --lambda and --psi, it does not.
    #[test]
    fn paper_laws_beyond_rg_08_are_warned_about() {
        let cmds: [&[&str]; 3] = [
            &["steady", "--json"],
            &["reversal", "--until", "0.5", "--every", "0.25"],
            &["run", "--grad", "0,0,1,0,0,0,0,0,0", "--until", "1"],
        ];
        for cmd in cmds {
            let with = |rg: &str, extra: &[&str]| warnings(&[cmd, &["--rg", rg], extra].concat());
            for rg in ["0.99", "-0.999", "0.81"] {
                let w = with(rg, &[]);
                assert_eq!(w.len(), 1, "{cmd:?} --rg {rg}: {w:?}");
                assert!(w[0].contains(&format!("--rg = {rg}")) && w[0].contains("lambda(r_g)") && w[0].contains("psi(r_g)"), "{w:?}");
                assert!(w[0].contains("[-0.6, -0.2] and [0.2, 0.7]") && w[0].contains("--lambda and --psi"), "{w:?}");
                // one parameter given: the warning names the other
                let w = with(rg, &["--psi", "0.3"]);
                assert!(w.len() == 1 && w[0].contains("lambda(r_g)") && !w[0].contains("psi(r_g)") && w[0].contains("give --lambda "), "{w:?}");
                let w = with(rg, &["--lambda", "0.9"]);
                assert!(w.len() == 1 && w[0].contains("psi(r_g)") && !w[0].contains("lambda(r_g)") && w[0].contains("give --psi "), "{w:?}");
                assert!(with(rg, &["--lambda", "0.9", "--psi", "0.3"]).is_empty(), "{cmd:?} --rg {rg}");
            }
            for rg in ["0.8", "-0.8", "0.6", "0"] {
                assert!(with(rg, &[]).is_empty(), "{cmd:?} --rg {rg}");
            }
        }
        // the warning of run's trace is kept beside it
        let w = warnings(&["run", "--grad", "1,0,0,0,0,0,0,0,0", "--rg", "0.9", "--until", "1"]);
        assert!(w.len() == 2 && w.iter().any(|x| x.contains("tr L")) && w.iter().any(|x| x.contains("extrapolated")), "{w:?}");
    }

    /// `model fit /dev/zero` read until memory ran out; it is refused before it is opened.
    #[cfg(target_os = "linux")]
    #[test]
    fn endless_summary_is_refused() {
        let e = read_summary(std::path::Path::new("/dev/zero")).unwrap_err().to_string();
        assert!(e.contains("/dev/zero") && e.contains("character device") && e.contains(&SUMMARY_MAX_BYTES.to_string()), "{e}");
    }
}
