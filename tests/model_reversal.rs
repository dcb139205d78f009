//! The shear-reversal transient (paper Fig. 5): from the steady state of gamma_dot > 0, shear
//! with -gamma_dot. The paper's model curves show (i) a marked dip of the ordering zeta as the
//! grains realign, (ii) an overshoot of zeta above its steady value before it settles, (iii)
//! alpha passing through the mirror line (0 for prolate grains, ±90° for oblate ones, whose
//! a1 is the lens normal) and overshooting the mirrored steady angle -alpha0 before settling;
//! and the rotation of a1 is clockwise (alpha decreasing), against the new vorticity.
//! Measured: r_g = 0.6: zeta 0.592 -> min 0.355 -> max 0.614, alpha overshoot 6.1°;
//! r_g = -0.4: zeta 0.432 -> min 0.186 -> max 0.448, alpha overshoot 7.3°.

use granalign_model::{invariants, shear_reversal, steady_shear, Params};

struct Transient {
    zeta0: f64,
    alpha0: f64,
    zeta: Vec<f64>,
    alpha: Vec<f64>,
}

fn transient(rg: f64) -> Transient {
    let p = Params::from_rg(rg).unwrap();
    let s = invariants(&steady_shear(1.0, &p).unwrap().a);
    let rows = shear_reversal(&p, 30.0, 0.01).unwrap();
    let inv: Vec<_> = rows.iter().map(|(_, a)| invariants(a)).collect();
    Transient { zeta0: s.zeta, alpha0: s.alpha_deg, zeta: inv.iter().map(|i| i.zeta).collect(), alpha: inv.iter().map(|i| i.alpha_deg).collect() }
}

/// Unwraps the alpha series (a1 is an axis: alpha is defined modulo 180°) so that it is continuous.
fn unwrap(alpha: &[f64]) -> Vec<f64> {
    let mut out = vec![alpha[0]];
    for w in alpha.windows(2) {
        let mut d = w[1] - w[0];
        while d > 90.0 {
            d -= 180.0;
        }
        while d < -90.0 {
            d += 180.0;
        }
        out.push(out.last().unwrap() + d);
    }
    out
}

fn check(rg: f64, t: &Transient) {
    let n = t.zeta.len();
    // index of the minimum of zeta
    let (imin, zmin) = t.zeta.iter().enumerate().fold((0, f64::INFINITY), |b, (i, &z)| if z < b.1 { (i, z) } else { b });
    let zmax_after = t.zeta[imin..].iter().cloned().fold(f64::MIN, f64::max);
    let al = unwrap(&t.alpha);
    // the mirrored steady angle, on the unwrapped branch reached at the end
    let target = *al.last().unwrap();
    let dir = (target - t.alpha0).signum();
    let overshoot = al.iter().map(|&a| (a - target) * dir).fold(f64::MIN, f64::max);
    println!(
        "rg {rg}: zeta0 {:.4}, min zeta {:.4} at t_hat {:.2}, max after {:.4}; alpha0 {:.3} -> {:.3} (unwrapped), overshoot {:.3} deg",
        t.zeta0,
        zmin,
        imin as f64 * 0.01,
        zmax_after,
        t.alpha0,
        target,
        overshoot
    );
    // it settles to the mirror image: zeta back to zeta0, alpha at -alpha0 (mod 180°)
    assert!((t.zeta[n - 1] - t.zeta0).abs() < 1e-3);
    let m = (target + t.alpha0).rem_euclid(180.0);
    assert!(m.min(180.0 - m) < 0.1, "end angle {target} is not -alpha0 = {}", -t.alpha0);
    // (i) a clear dip: at least 10 % of zeta0 (the paper's curves dip by a third or more)
    assert!(zmin < 0.9 * t.zeta0, "dip {zmin} vs {}", t.zeta0);
    assert!(imin > 0 && imin < n / 2);
    // (ii) overshoot of zeta after the dip, by more than the settling tolerance (1e-3)
    assert!(zmax_after > t.zeta0 + 2e-3, "no zeta overshoot: {zmax_after} vs {}", t.zeta0);
    // (iii) a1 turns the short way through the mirror line of x1 -> -x1, which is alpha = 0
    // for prolate grains (a1 near the streamline) and alpha = ±90° for oblate ones (a1, the
    // lens normal, near e3): the midpoint of the unwrapped path is 0 mod 90°, and the
    // path is shorter than 90°
    let mid = 0.5 * (t.alpha0 + target);
    assert!((mid / 90.0 - (mid / 90.0).round()).abs() < 1e-3 && (target - t.alpha0).abs() < 90.0);
    if rg > 0.0 {
        assert!(al.iter().any(|&a| a < 0.0) && t.alpha0 > 0.0, "alpha never crosses 0");
    }
    // ... rotating clockwise (alpha decreasing) against the new vorticity, which alone would
    // turn a1 from e1 toward e3 (alpha increasing)
    assert!(dir < 0.0, "rotation is not clockwise");
    // ... and overshoots -alpha0 before settling (by more than 0.5°)
    assert!(overshoot > 0.5, "no alpha overshoot ({overshoot}°)");
}

#[test]
fn reversal_prolate_rg_06() {
    let t = transient(0.6);
    // clockwise rotation: alpha decreases first (a1 turns toward -e3), against the new vorticity
    assert!(t.alpha[10] < t.alpha[0]);
    check(0.6, &t);
}

#[test]
fn reversal_oblate_rg_minus_04() {
    let t = transient(-0.4);
    check(-0.4, &t);
}

/// The last row is at exactly `until` (the help's "Last t_hat"), also when `every` does not
/// divide it: `--until 1 --every 0.3` ended at 0.9 and `--every 3` printed only t_hat = 0. The
/// extra row continues the same solution: it equals a run whose grid contains that time.
#[test]
fn the_last_row_is_at_until() {
    let p = Params::from_rg(0.6).unwrap();
    let t = |rows: &[(f64, granalign_model::Tensor)]| rows.iter().map(|r| r.0).collect::<Vec<_>>();
    let rows = shear_reversal(&p, 1.0, 0.3).unwrap();
    let ts = t(&rows);
    assert_eq!(ts.len(), 5, "{ts:?}");
    assert!((ts[3] - 0.9).abs() < 1e-12 && ts[4] == 1.0, "{ts:?}");
    let fine = shear_reversal(&p, 1.0, 0.1).unwrap();
    assert_eq!(*fine.last().map(|r| &r.0).unwrap(), 1.0);
    assert!((rows[4].1 - fine[10].1).max_abs() < 1e-9, "{:e}", (rows[4].1 - fine[10].1).max_abs());
    assert!((rows[3].1 - fine[9].1).max_abs() < 1e-9);
    let rows = shear_reversal(&p, 1.0, 3.0).unwrap();
    assert_eq!(t(&rows), vec![0.0, 1.0]);
    assert!((rows[1].1 - fine[10].1).max_abs() < 1e-9);
    // a dividing every: no duplicate row, the end point exactly until (3 x 0.1 = 0.30000000000000004)
    let rows = shear_reversal(&p, 0.3, 0.1).unwrap();
    assert_eq!(rows.len(), 4);
    assert_eq!(rows[3].0, 0.3);
    assert_eq!(t(&shear_reversal(&p, 0.0, 0.5).unwrap()), vec![0.0]);
}
