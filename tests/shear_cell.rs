//! The quick shear-cell presets end to end (release mode): preparation, constant pressure,
//! reversal and the transient the paper describes. Each test runs one preset (about 2 minutes).
use granalign::scenarios::scene::Scene;
use granalign::scenarios::shear_run::{run_shear, ShearSummary};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn run_preset(name: &str) -> (ShearSummary, Vec<HashMap<String, f64>>) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene = Scene::from_file(&root.join("scenarios/presets").join(name)).unwrap();
    let out: PathBuf = std::env::temp_dir().join(format!("granalign-test-{}-{}", name, std::process::id()));
    let summary = run_shear(&scene, &out, true).unwrap();
    let text = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| header.iter().cloned().zip(l.split(',').map(|v| v.parse::<f64>().unwrap())).collect::<HashMap<_, _>>())
        .collect();
    assert!(out.join("profile.csv").exists() && out.join("summary.json").exists());
    std::fs::remove_dir_all(&out).ok();
    (summary, rows)
}

/// Net rotation of the leading eigenvector after the reversal, unwrapped (alpha is defined modulo
/// 180 degrees): from the mean of the last rows before the reversal to the mean of the last rows.
fn unwrapped_rotation(rows: &[HashMap<String, f64>]) -> (f64, f64, f64) {
    let before: Vec<f64> = rows.iter().filter(|r| r["direction"] > 0.0).map(|r| r["alpha_deg"]).collect();
    let after: Vec<f64> = rows.iter().filter(|r| r["direction"] < 0.0).map(|r| r["alpha_deg"]).collect();
    let a0 = before[before.len() - 20..].iter().sum::<f64>() / 20.0;
    let mut prev = *before.last().unwrap();
    let mut un = prev;
    let mut path = Vec::new();
    for &a in &after {
        let mut v = a;
        while v - prev > 90.0 {
            v -= 180.0;
        }
        while v - prev < -90.0 {
            v += 180.0;
        }
        un += v - prev;
        prev = v;
        path.push(un);
    }
    let end = path[path.len() - 20..].iter().sum::<f64>() / 20.0;
    (a0, end, path.iter().cloned().fold(f64::NEG_INFINITY, f64::max))
}

fn common_checks(s: &ShearSummary, rows: &[HashMap<String, f64>]) {
    // Preparation: isotropic compaction keeps A at I/3. For N axes uniform on the sphere each
    // diagonal component has standard error sqrt(4/(45 N)), each off-diagonal sqrt(1/(15 N));
    // the largest of six deviations stays below 3.5 of the larger (false alarm < 0.5%).
    let n = s.grains as f64;
    let se = (4.0 / (45.0 * n)).sqrt();
    assert!(s.preparation.converged, "compaction did not converge: {:?}", s.preparation);
    assert!(s.preparation.max_deviation_from_isotropic < 3.5 * se, "A after compaction is not isotropic: max |A - I/3| = {} (s.e. {se})", s.preparation.max_deviation_from_isotropic);
    assert!(s.settle.converged, "walls did not take up the load: {:?}", s.settle);
    assert_eq!(s.legs.len(), 2);
    for leg in &s.legs {
        // Constant pressure: the walls hold P to 2% in shear.
        let sigma = leg.get("normal_stress").mean;
        assert!((sigma / s.pressure - 1.0).abs() < 0.02, "leg {}: wall normal stress {sigma} Pa vs P = {}", leg.direction, s.pressure);
        // Dense flow: the preset's inertial number stays at or below 0.05.
        let i = leg.get("inertial_number").mean;
        assert!(i > 0.0 && i <= 0.05, "leg {}: inertial number {i}", leg.direction);
        assert!(leg.blocks >= 8, "leg {}: only {} blocks after the steady start", leg.direction, leg.blocks);
    }
    // Every row is finite, and the model columns follow Eq. 3 along the run: at the end of each
    // leg the model has relaxed to its steady state for that direction (psi |D'| t >> 1).
    for r in rows {
        for (k, v) in r {
            assert!(v.is_finite(), "column {k} is not finite at step {}", r["step"]);
        }
    }
    for (leg, ml) in s.legs.iter().zip(&s.model.legs) {
        let last = rows.iter().rfind(|r| r["direction"] == leg.direction).unwrap();
        assert!((last["model_zeta"] - ml.paper_zeta).abs() < 5e-3, "model zeta {} at the end of leg {} vs its steady {}", last["model_zeta"], leg.direction, ml.paper_zeta);
    }
    // `granalign model fit` reads this run's summary and fits both legs; the fitted model's
    // steady states are those reported side by side.
    let v = serde_json::to_value(s).unwrap();
    let fit = granalign::model::cli::fit_json(&v, false, None).unwrap();
    let joint = &fit["joint"];
    let lambda = joint["lambda"]["value"].as_f64().unwrap();
    let summary_fit = s.model.fit.as_ref().expect("the run's own fit succeeded");
    assert!((lambda - summary_fit.lambda.value).abs() < 1e-6, "fit from summary.json {lambda} vs the run's {}", summary_fit.lambda.value);
    assert!(summary_fit.lambda.value.signum() == s.rg.signum(), "lambda must have the sign of r_g: {}", summary_fit.lambda.value);
    // Reversal transient: zeta drops after the reversal, then recovers.
    let before: Vec<f64> = rows.iter().filter(|r| r["direction"] > 0.0).map(|r| r["zeta"]).collect();
    let after: Vec<&HashMap<String, f64>> = rows.iter().filter(|r| r["direction"] < 0.0).collect();
    let s_rev = rows.iter().rfind(|r| r["direction"] > 0.0).unwrap()["strain"];
    let z_before = before[before.len() - 20..].iter().sum::<f64>() / 20.0;
    let dip = after.iter().filter(|r| r["strain"] < s_rev + 4.0).map(|r| r["zeta"]).fold(f64::INFINITY, f64::min);
    let z_end = after[after.len() - 20..].iter().map(|r| r["zeta"]).sum::<f64>() / 20.0;
    // Row-to-row noise of zeta is about 0.02 here; ask for a drop and a recovery of 0.05.
    assert!(dip < z_before - 0.05, "no zeta dip after the reversal: before {z_before}, min {dip}");
    assert!(z_end > dip + 0.05, "zeta did not recover: min {dip}, end {z_end}");
}

/// Both legs steady, homogeneous and mirror images of each other: the core's layer means lie
/// within 10% of the span of their least-squares line, and after the reversal zeta returns to
/// its steady value and alpha changes sign, within two standard errors (the blocking-plateau
/// ones: the 0.5-strain blocks are correlated and understate the error, see steady.rs).
fn steady_mirror_checks(s: &ShearSummary) {
    let (l0, l1) = (&s.legs[0], &s.legs[1]);
    assert!(l0.steady && l1.steady, "both legs should reach a steady state: {} {}", l0.steady, l1.steady);
    for l in [l0, l1] {
        let p = l.profile.as_ref().expect("a core velocity profile");
        assert!(p.linearity < 0.10 && p.layers >= 5, "leg {}: core profile linear only to {:.1}% over {} layers", l.direction, 100.0 * p.linearity, p.layers);
    }
    let tol = |k: &str| 2.0 * (l0.se_plateau[k].powi(2) + l1.se_plateau[k].powi(2)).sqrt();
    let (z0, z1) = (l0.get("zeta").mean, l1.get("zeta").mean);
    assert!((z0 - z1).abs() < tol("zeta"), "zeta {z0} vs {z1} after reversal (2 s.e. = {})", tol("zeta"));
    let (a, b) = (l0.get("alpha_deg").mean, l1.get("alpha_deg").mean);
    assert!(a * b < 0.0 && (a + b).abs() < tol("alpha_deg"), "alpha {a} vs {b} is not mirrored (2 s.e. = {})", tol("alpha_deg"));
}

#[test]
fn quick_rods_shear_reverse_and_realign_clockwise() {
    let (s, rows) = run_preset("quick-rods-0.6.toml");
    common_checks(&s, &rows);
    let (a, b) = (s.legs[0].get("alpha_deg").mean, s.legs[1].get("alpha_deg").mean);
    assert!(a > 0.0 && b < a, "alpha should be positive in forward shear and swing negative: {a}, {b}");
    // Steady ordering in the band of the paper's Fig. 3(c) for r_g = 0.6 (about 0.5 to 0.7;
    // measured 0.681 and 0.653, seed 1), homogeneous core (9.0% and 5.9%), mirrored legs.
    for l in &s.legs {
        let z = l.get("zeta").mean;
        assert!((0.5..=0.7).contains(&z), "leg {}: steady zeta {z} outside the paper's band 0.5-0.7", l.direction);
    }
    steady_mirror_checks(&s);
    // The leading eigenvector turns clockwise (alpha decreasing) through the streamline, the
    // short way (less than 90 degrees), not counter-clockwise with the new vorticity.
    let (a0, end, max) = unwrapped_rotation(&rows);
    assert!(end < a0 && a0 - end < 90.0, "rotation after reversal: from {a0} to {end}");
    assert!(end < 0.0 && a0 > 0.0, "alpha did not pass through 0: from {a0} to {end}");
    assert!(max < a0 + 10.0, "alpha first turned the wrong way: max {max} from {a0}");
}

#[test]
fn quick_discs_shear_reverse_and_realign_clockwise() {
    let (s, rows) = run_preset("quick-discs--0.4.toml");
    common_checks(&s, &rows);
    // For discs k is the normal, a1 sits near -70 degrees; reversal mirrors it to about +70.
    let (a, b) = (s.legs[0].get("alpha_deg").mean, s.legs[1].get("alpha_deg").mean);
    assert!(a < -45.0 && b > 45.0, "disc normals should mirror: {a}, {b}");
    // Steady ordering near the paper's Fig. 3(c) at r_g = -0.4 (the model with the paper's
    // parameters: 0.432), within the same +-0.1 as the rods' band 0.5-0.7 around 0.6.
    for l in &s.legs {
        let z = l.get("zeta").mean;
        assert!((0.33..=0.53).contains(&z), "leg {}: steady disc zeta {z} outside 0.33-0.53", l.direction);
    }
    // Steady, homogeneous (core linear to 2.5% and 3.2%, seed 1) and mirrored.
    steady_mirror_checks(&s);
    let (a0, end, max) = unwrapped_rotation(&rows);
    // Clockwise means alpha decreasing modulo 180: -70 -> -90 = +90 -> +70.
    assert!(end < a0 && a0 - end < 90.0, "rotation after reversal: from {a0} to {end}");
    assert!(max < a0 + 10.0, "normals first turned the wrong way: max {max} from {a0}");
}
