//! Constraints kept along long, strong integrations (trace, symmetry, PSD), analytic
//! solutions of special cases, and the quadratic orientation density.

use granalign_model::integrate::{integrate_along_stats, Stats};
use granalign_model::{
    density_check, integrate_along_shear, integrate_const, invariants, simple_shear, steady_shear, AlongOptions, Flow,
    Options, Params, Tensor,
};

fn tight() -> Options {
    Options { rtol: 1e-12, atol: 1e-14, ..Options::default() }
}

fn check_constraints(a: &Tensor, what: &str) {
    // symmetric exactly (the state is stored by its 6 components), trace to rounding,
    // eigenvalues >= 0 up to the rounding of the eigen-solver (~1e-16 of |A|)
    assert_eq!(*a, a.transpose(), "{what}: asymmetric");
    assert!((a.trace() - 1.0).abs() < 1e-13, "{what}: trace {}", a.trace());
    assert!(a.eigen_sym().values[2] > -1e-15, "{what}: eigenvalues {:?}", a.eigen_sym().values);
}

/// 1e4 strain units (G t, G = 2 gamma_dot) of simple shear for a prolate, an oblate and a
/// near-sphere; checkpoints every 500 strain units, and the end equals the steady state.
#[test]
fn long_simple_shear_keeps_constraints() {
    for rg in [0.6, -0.4, 0.05] {
        let p = Params::from_rg(rg).unwrap();
        let mut a = Tensor::isotropic();
        let mut total = Stats::default();
        for _ in 0..20 {
            let (a1, st) = integrate_const(a, simple_shear(0.5), 500.0, &p, &Options::default()).unwrap();
            check_constraints(&a1, &format!("rg {rg}"));
            total.max_trace_drift = total.max_trace_drift.max(st.max_trace_drift);
            total.accepted += st.accepted;
            a = a1;
        }
        // the trace is conserved by the RK stages themselves: the projection only removes rounding
        assert!(total.max_trace_drift < 1e-13, "trace drift {:e}", total.max_trace_drift);
        let s = steady_shear(1.0, &p).unwrap().a;
        assert!((a - s).max_abs() < 1e-8, "rg {rg}: long-time A differs from Newton by {:e}", (a - s).max_abs());
        println!("rg {rg}: {} accepted steps over 1e4 strain", total.accepted);
    }
}

/// Uniaxial extension L = diag(1, -1/2, -1/2) with lambda = 1, psi = 0: k convects as a material
/// line, so A(t) = F A0 F^T / tr(F A0 F^T), F = exp(L t), and A -> e1⊗e1 (rank one).
/// Relative accuracy 1e-8 against the analytic solution (rtol 1e-10, errors accumulate over
/// ~30 e-folds); the eigenvalues that decay like exp(-3t) must stay >= 0.
#[test]
fn extensional_flow_tends_to_rank_one_and_stays_psd() {
    let p = Params::new(1.0, 0.0).unwrap();
    let l = Tensor::diag([1.0, -0.5, -0.5]) + Tensor([[0.0, 0.0, 0.0], [0.0, 0.0, 0.3], [0.0, 0.3, 0.0]]);
    let a0 = Tensor::from_sym6([0.2, 0.5, 0.3, 0.1, 0.05, -0.1]);
    let mut a = a0;
    let mut t = 0.0;
    let mut projections = 0;
    for _ in 0..30 {
        let (a1, st) = integrate_const(a, l, 1.0, &p, &Options::default()).unwrap();
        projections += st.psd_projections;
        a = a1;
        t += 1.0;
        check_constraints(&a, &format!("t = {t}"));
        let f = (l * t).exp();
        let b = f * a0 * f.transpose();
        let exact = b * (1.0 / b.trace());
        assert!((a - exact).max_abs() < 1e-8, "t = {t}: {:e}", (a - exact).max_abs());
    }
    let inv = invariants(&a);
    assert!(inv.eigenvalues[0] > 1.0 - 1e-12 && inv.zeta > 1.0 - 1e-12, "{:?}", inv.eigenvalues);
    println!("extension: a = {:?}, PSD projections {projections}", inv.eigenvalues);
}

/// lambda = 0, psi = 0: A rotates rigidly with the vorticity, A(t) = exp(W t) A0 exp(-W t),
/// whatever D is. Tolerance 1e-10 with the integrator at rtol 1e-12 (~1e3 steps over ~10 radians).
#[test]
fn rigid_rotation_with_vorticity() {
    let p = Params::new(0.0, 0.0).unwrap();
    let l = Tensor([[0.3, 0.9, -0.2], [-0.4, -0.1, 0.6], [0.5, 0.1, -0.2]]);
    let w = Flow::new(l).w;
    let a0 = Tensor::from_sym6([0.6, 0.3, 0.1, 0.1, 0.02, -0.05]);
    for t in [0.5, 3.0, 10.0] {
        let (a, _) = integrate_const(a0, l, t, &p, &tight()).unwrap();
        let r = (w * t).exp();
        let exact = r * a0 * r.transpose();
        assert!((a - exact).max_abs() < 1e-10, "t = {t}: {:e}", (a - exact).max_abs());
    }
}

/// lambda = 0: B = A - I/3 obeys dB/dt = W B - B W - psi |D'| B, so
/// B(t) = exp(-psi |D'| t) exp(W t) B0 exp(-W t) and |B| decays exactly as exp(-psi |D'| t).
#[test]
fn psi_relaxation_decays_exponentially() {
    let p = Params::new(0.0, 0.7).unwrap();
    let l = Tensor([[0.3, 0.9, -0.2], [-0.4, -0.1, 0.6], [0.5, 0.1, -0.2]]);
    let f = Flow::new(l);
    let a0 = Tensor::from_sym6([0.6, 0.3, 0.1, 0.1, 0.02, -0.05]);
    let b0 = a0 - Tensor::isotropic();
    for t in [0.5, 2.0, 6.0] {
        let (a, _) = integrate_const(a0, l, t, &p, &tight()).unwrap();
        let r = (f.w * t).exp();
        let decay = (-p.psi * f.rate * t).exp();
        let exact = (r * b0 * r.transpose()) * decay;
        let b = a - Tensor::isotropic();
        assert!((b - exact).max_abs() < 1e-11, "t = {t}: {:e}", (b - exact).max_abs());
        assert!((b.norm() / b0.norm() / decay - 1.0).abs() < 1e-9);
    }
}

/// The DEM-coupling integrator along a sampled shear-rate series (sign change in the middle)
/// agrees with the adaptive integrator on the same piecewise-constant flow (1e-8: RK4 with
/// strain sub-steps <= 1e-2 has a global error ~1e-9 per unit strain), and keeps the constraints.
#[test]
fn integrate_along_matches_adaptive() {
    let p = Params::from_rg(0.5).unwrap();
    let samples: Vec<(f64, f64)> = (0..=40).map(|i| (0.25 * i as f64, if i < 20 { 0.8 } else { -0.5 })).collect();
    let out = integrate_along_shear(&samples, Tensor::isotropic(), &p, &AlongOptions::default()).unwrap();
    assert_eq!(out.len(), samples.len());
    let mut a = Tensor::isotropic();
    for i in 1..samples.len() {
        let (t0, g) = samples[i - 1];
        let (a1, _) = integrate_const(a, simple_shear(g), samples[i].0 - t0, &p, &Options::default()).unwrap();
        a = a1;
        assert!((out[i] - a).max_abs() < 1e-8, "sample {i}: {:e}", (out[i] - a).max_abs());
        check_constraints(&out[i], "along");
    }
    // linear interpolation differs from the zero-order hold where the gradient jumps
    let lin = AlongOptions { interp: granalign_model::Interp::Linear, ..AlongOptions::default() };
    let s2: Vec<(f64, Tensor)> = samples.iter().map(|&(t, g)| (t, simple_shear(g))).collect();
    let (outl, _) = integrate_along_stats(&s2, Tensor::isotropic(), &p, &lin).unwrap();
    assert!((outl[19] - out[19]).max_abs() < 1e-8 && (outl[20] - out[20]).max_abs() > 1e-4);
}

/// Paper Fig. 4: the quadratic density (15/(8 pi))[k·Ak - 1/5] is acceptable for r_g = 0.2 and has
/// unphysical negative lobes perpendicular to the major axis for r_g = 0.6. The minimum is
/// (15/(8 pi))(a3 - 1/5) at ±a3, and every reported negative direction has k·Ak < 1/5.
#[test]
fn quadratic_density_negative_lobes() {
    let a6 = steady_shear(1.0, &Params::from_rg(0.6).unwrap()).unwrap().a;
    let c = density_check(&a6, 20000);
    let inv = invariants(&a6);
    println!("rg 0.6: min f = {:.4}, negative area fraction {:.4}", c.min_value, c.negative_area_fraction);
    assert!(c.negative && c.min_value < 0.0 && c.negative_area_fraction > 0.01);
    let a1 = inv.eigenvectors[0];
    assert!(a1.iter().zip(c.min_direction).map(|(x, y)| x * y).sum::<f64>().abs() < 1e-10, "minimum not ⟂ a1");
    for k in &c.negative_directions {
        let ak = a6.apply(*k);
        assert!(k.iter().zip(ak).map(|(x, y)| x * y).sum::<f64>() < 0.2);
    }
    let lattice_min = c.negative_directions.first().map(|k| granalign_model::quadratic_density(&a6, *k)).unwrap();
    assert!(lattice_min >= c.min_value - 1e-12 && lattice_min < c.min_value + 1e-3);
    let c2 = density_check(&steady_shear(1.0, &Params::from_rg(0.2).unwrap()).unwrap().a, 20000);
    println!("rg 0.2: min f = {:.4}", c2.min_value);
    assert!(!c2.negative && c2.negative_area_fraction == 0.0);
}
