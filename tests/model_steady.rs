//! Steady states of simple shear: the small-r_g analytic limit, zeta at r_g = 0.6 (paper
//! Fig. 3/4), Newton against long integration, and the mirror symmetry of reversed shear.

use granalign_model::{
    integrate_const, invariants, simple_shear, small_rg_limit, steady_shear, steady_state, Options, Params,
    SteadyOptions, Tensor,
};

/// r_g -> 0+: alpha -> (1/2) atan(psi(0)) = 20.18° and zeta -> |lambda|/sqrt(3(1+psi^2)) -> 0.
/// The analytic limit (derived in `granalign_model::steady`'s docs) neglects O(lambda^2)
/// terms, i.e. relative corrections O(lambda) to B = A - I/3: at r_g = 1e-3, lambda = 3.5e-3,
/// so alpha may differ by about lambda rad = 0.2° and zeta by a relative 0.35 %. We test
/// within 0.5° and 1 % (and that the error shrinks with r_g, which a wrong limit would not do).
#[test]
fn small_rg_limit_alpha_about_20_degrees() {
    let mut prev_err = f64::INFINITY;
    for rg in [3e-2, 1e-2, 1e-3] {
        let p = Params::from_rg(rg).unwrap();
        let s = steady_shear(1.0, &p).unwrap();
        let inv = invariants(&s.a);
        let (alpha_lim, zeta_lim) = small_rg_limit(&p);
        let err = (inv.alpha_deg - alpha_lim).abs();
        println!("rg = {rg}: alpha = {:.5}° (limit {alpha_lim:.5}°), zeta = {:.6e} (limit {zeta_lim:.6e})", inv.alpha_deg, inv.zeta);
        assert!(err < prev_err, "alpha error must shrink as r_g -> 0");
        prev_err = err;
        if rg == 1e-3 {
            assert!(err < 0.5, "alpha {} vs limit {alpha_lim}", inv.alpha_deg);
            assert!((inv.zeta / zeta_lim - 1.0).abs() < 1e-2);
            assert!(inv.zeta < 1e-2);
        }
    }
    // the limit itself: (1/2) atan(0.85) in degrees, "about 20 degrees" in the paper
    let (alpha0, _) = small_rg_limit(&Params::from_rg(0.0).unwrap());
    assert!((alpha0 - 0.5 * 0.85f64.atan() * 180.0 / std::f64::consts::PI).abs() < 1e-12);
    assert!((alpha0 - 20.0).abs() < 0.5);
}

/// Oblate small-r_g: the leading eigenvector is perpendicular to the prolate one: alpha -> 20.18° - 90°.
#[test]
fn small_rg_limit_oblate() {
    let p = Params::from_rg(-1e-3).unwrap();
    let inv = invariants(&steady_shear(1.0, &p).unwrap().a);
    let (alpha_lim, _) = small_rg_limit(&p);
    assert!((inv.alpha_deg - alpha_lim).abs() < 0.5, "{} vs {alpha_lim}", inv.alpha_deg);
}

/// Paper Fig. 4 (b): r_g = 0.6 has zeta ≈ 0.6 (we accept 0.5-0.7), and its Fig. 3(d): the
/// misalignment of elongated grains is small and positive (between streamline and extension axis).
#[test]
fn rg_06_ordering_about_06() {
    let p = Params::from_rg(0.6).unwrap();
    let inv = invariants(&steady_shear(1.0, &p).unwrap().a);
    println!("rg = 0.6: zeta = {:.4}, zeta1 = {:.4}, alpha = {:.3}°", inv.zeta, inv.zeta1, inv.alpha_deg);
    assert!(inv.zeta > 0.5 && inv.zeta < 0.7, "zeta = {}", inv.zeta);
    assert!(inv.alpha_deg > 0.0 && inv.alpha_deg < 20.0);
    // a1 lies in the e1-e3 plane (paper: "as expected")
    assert!(inv.eigenvectors[0][1].abs() < 1e-10);
    // r_g = 0.2: low ordering ~0.2 (paper Fig. 4(a)); accept 0.1-0.3
    let z2 = invariants(&steady_shear(1.0, &Params::from_rg(0.2).unwrap()).unwrap().a).zeta;
    assert!(z2 > 0.1 && z2 < 0.3, "zeta(0.2) = {z2}");
}

/// Newton's steady state equals the end of a long adaptive integration from I/3. The
/// transient decays at least as fast as exp(-psi |D'| t) (psi = 0.2 here at r_g = 0.6 is the
/// slowest case tested); 400 strain units give exp(-80): the difference is integrator error
/// (rtol 1e-12) only, so 1e-9 is a safe bound.
#[test]
fn newton_equals_long_integration() {
    for rg in [0.6, 0.3, -0.4, 0.05] {
        let p = Params::from_rg(rg).unwrap();
        let s = steady_shear(1.0, &p).unwrap();
        assert!(s.residual < 1e-12);
        let strain = 400.0; // G t with G = 2 gamma_dot = 2
        let (a, _) = integrate_const(Tensor::isotropic(), simple_shear(1.0), strain / 2.0, &p, &Options { rtol: 1e-12, atol: 1e-14, ..Options::default() }).unwrap();
        let d = (a - s.a).max_abs();
        assert!(d < 1e-9, "rg = {rg}: |Newton - integration| = {d:e}");
    }
}

/// Reversed shear: the steady state for -gamma_dot is the mirror image (reflection x1 -> -x1):
/// A12, A13 flip sign, alpha -> -alpha, zeta and zeta1 unchanged (1e-8: both are Newton
/// solutions converged to 1e-12 residual).
#[test]
fn reversed_steady_state_is_mirror_image() {
    let r = Tensor::diag([-1.0, 1.0, 1.0]);
    for rg in [0.6, -0.4, 0.2] {
        let p = Params::from_rg(rg).unwrap();
        let ap = steady_shear(1.0, &p).unwrap().a;
        let am = steady_shear(-1.0, &p).unwrap().a;
        let (ip, im) = (invariants(&ap), invariants(&am));
        assert!((am - ap.rotated(&r)).max_abs() < 1e-8);
        assert!((ip.alpha_deg + im.alpha_deg).abs() < 1e-8 || (ip.alpha_deg - 90.0).abs() < 1e-6);
        assert!((ip.zeta - im.zeta).abs() < 1e-8 && (ip.zeta1 - im.zeta1).abs() < 1e-8);
    }
}

/// A non-simple-shear flow (shear plus extension) has a steady state too; it is a root of
/// Eq. 3, PSD with unit trace, and the rate independence holds (L and 7 L: same steady state).
#[test]
fn general_flow_steady_state_and_rate_independence() {
    let l = Tensor([[0.3, 1.0, 0.0], [0.0, -0.1, 0.2], [0.4, 0.0, -0.2]]);
    let p = Params::new(0.8, 0.3).unwrap();
    let s1 = steady_state(l, &p, &SteadyOptions::default()).unwrap();
    let s7 = steady_state(l * 7.0, &p, &SteadyOptions::default()).unwrap();
    assert!((s1.a - s7.a).max_abs() < 1e-10);
    assert!((s1.a.trace() - 1.0).abs() < 1e-14);
    assert!(s1.a.eigen_sym().values[2] >= 0.0);
    let f = granalign_model::Flow::new(l);
    assert!(granalign_model::rate(&s1.a, &f, &p).norm() < 1e-10);
}

/// Flows without an isolated, attracting steady state give an Err, never a panic or NaN: pure
/// rotation (D = 0, every A commuting with W is steady), the zero gradient, psi = 0.
#[test]
fn no_steady_state_is_an_error() {
    let p = Params::from_rg(0.5).unwrap();
    let w = Tensor([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]);
    assert!(steady_state(w, &p, &SteadyOptions::default()).is_err());
    assert!(steady_state(Tensor::ZERO, &p, &SteadyOptions::default()).is_err());
    assert!(steady_state(Tensor([[f64::NAN; 3]; 3]), &p, &SteadyOptions::default()).is_err());
    // psi = 0 in simple shear: the root of Eq. 3 is a neutral centre (Jeffery-like orbits), not
    // an attractor; the solver says so instead of returning it
    let e = steady_shear(1.0, &Params::new(0.5, 0.0).unwrap()).unwrap_err();
    assert!(e.to_string().contains("not attracting"), "{e}");
    // A tiny psi is named with its relaxation strain (it read as if psi were 0).
    let e = steady_shear(1.0, &Params::new(0.5, 1e-6).unwrap()).unwrap_err();
    assert!(e.to_string().contains("psi = 1e-6") && e.to_string().contains("1/psi = 1e6"), "{e}");
}
