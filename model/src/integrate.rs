//! Time integration of Eq. 3.
//!
//! Two modes:
//! * [`integrate`]: adaptive Dormand–Prince 5(4) (embedded pair, FSAL, local extrapolation)
//!   with a rotation-invariant error norm, for a velocity gradient given as a function of time.
//! * [`integrate_fixed`] / [`integrate_along`]: classical fixed-step RK4, for coupling to a
//!   DEM time series (velocity gradient sampled at given times, held piecewise constant or
//!   linearly interpolated between samples).
//!
//! # How the constraints on A are kept
//! * **Symmetry**: the right-hand side of Eq. 3 is symmetric for symmetric A (W is exactly
//!   antisymmetric, D symmetric). After every step the state is re-symmetrised to its 6
//!   independent components (A11, A22, A33, A12, A13, A23).
//! * **Unit trace**: on tr A = 1, tr(dA/dt) = (1 - tr A)(2 lambda A:D + psi |D'|) = 0 and the
//!   plane tr A = 1 is affine, so every Runge–Kutta stage stays on it: the trace is conserved
//!   to rounding by the method itself. Rounding drift is removed after each step by the
//!   projection A <- A + (1 - tr A)/3 I; [`Stats::max_trace_drift`] reports the largest drift
//!   removed (it is at the 1e-15 level).
//! * **Positive semi-definiteness**: the exact flow preserves it. Write Eq. 3 as
//!   dA/dt = M A + A M^T + (psi |D'|/3) I with M(t) = W + lambda D - (lambda A:D + psi|D'|/2) I
//!   (a known function of time along the solution). Then
//!   A(t) = F(t,0) A0 F(t,0)^T + ∫_0^t (psi|D'|/3) F(t,s) F(t,s)^T ds with dF/dt = M F,
//!   a congruence of a PSD tensor plus a PSD integral, hence PSD. Numerically, an eigenvalue
//!   that tends to 0 (rank-one limit, |lambda| = 1, psi = 0) can cross zero by rounding.
//!   After each step all principal minors are checked; if one is negative the tensor is
//!   projected onto the PSD cone (eigenvalues clipped at 0, trace renormalised to 1) and
//!   [`Stats::psd_projections`] counts it.
//!
//! The error norm |E|/(atol + rtol |A|) (Frobenius norms) is invariant under A -> Q A Q^T,
//! so the step-size sequence, and hence the discrete solution, is frame indifferent to rounding.

use crate::eq3::{rate, Flow};
use crate::error::ModelError;
use crate::params::Params;
use crate::tensor::Tensor;

/// Tolerances and limits of the adaptive integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// Relative tolerance on the Frobenius norm of A (dimensionless).
    pub rtol: f64,
    /// Absolute tolerance on the Frobenius norm of the local error (dimensionless).
    pub atol: f64,
    /// Maximum number of attempted steps.
    pub max_steps: usize,
}

impl Default for Options {
    fn default() -> Self {
        Options { rtol: 1e-10, atol: 1e-12, max_steps: 50_000_000 }
    }
}

/// The most work one integration may be asked for, as (1 + psi) x strain units (dimensionless).
///
/// An explicit step must stay below ~3/(psi |D'|) (see [`crate::params::PSI_MAX`]), so a unit of
/// strain costs ~(1 + psi)/3 steps: at this bound ~3e6 steps, seconds at most, while
/// [`Options::max_steps`] would only stop a run after 5e7 steps (a minute or more). Eq. 3 comes
/// to its steady state within ~100 strain units at any admissible psi, so nothing a user can
/// see lies beyond the bound.
pub const MAX_WORK: f64 = 1e7;

/// Refuses an integration of `strain` strain units (|L| times the duration, or t_hat) under `p` past
/// [`MAX_WORK`]; `field` names what set the duration.
pub fn check_work(field: &str, strain: f64, p: &Params) -> Result<(), ModelError> {
    let work = strain * (1.0 + p.psi);
    if work > MAX_WORK {
        return Err(ModelError::invalid(
            field,
            format!("{strain:e} strain units at psi = {}", p.psi),
            "(1 + psi) x strain <= 1e7 (Eq. 3 reaches its steady state within ~100 strain units; a longer run only costs steps)",
        ));
    }
    Ok(())
}

/// Counters of one integration.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    pub accepted: usize,
    pub rejected: usize,
    /// How many times the state was projected back onto the PSD cone.
    pub psd_projections: usize,
    /// Largest |tr A - 1| removed by the trace projection after a step.
    pub max_trace_drift: f64,
    /// Largest asymmetry max|A_ij - A_ji| removed by re-symmetrisation.
    pub max_asymmetry: f64,
}

impl Stats {
    fn absorb(&mut self, o: &Stats) {
        self.accepted += o.accepted;
        self.rejected += o.rejected;
        self.psd_projections += o.psd_projections;
        self.max_trace_drift = self.max_trace_drift.max(o.max_trace_drift);
        self.max_asymmetry = self.max_asymmetry.max(o.max_asymmetry);
    }
}

/// True if all principal minors of the symmetric `a` are >= -tol (Sylvester's criterion
/// for semi-definiteness needs all principal minors, not only the leading ones).
pub fn is_psd(a: &Tensor, tol: f64) -> bool {
    let m = &a.0;
    let d = [m[0][0], m[1][1], m[2][2]];
    let minors2 = [
        m[0][0] * m[1][1] - m[0][1] * m[1][0],
        m[0][0] * m[2][2] - m[0][2] * m[2][0],
        m[1][1] * m[2][2] - m[1][2] * m[2][1],
    ];
    d.iter().all(|&v| v >= -tol) && minors2.iter().all(|&v| v >= -tol) && a.det() >= -tol
}

/// Symmetrise, project the trace to 1, and project onto the PSD cone if needed.
fn constrain(a: Tensor, st: &mut Stats) -> Tensor {
    let asym = (a - a.transpose()).max_abs();
    st.max_asymmetry = st.max_asymmetry.max(asym);
    let mut a = Tensor::from_sym6(a.sym6());
    let drift = 1.0 - a.trace();
    st.max_trace_drift = st.max_trace_drift.max(drift.abs());
    a += Tensor::IDENTITY * (drift / 3.0);
    if !is_psd(&a, 0.0) {
        let e = a.eigen_sym();
        if e.values[2] < 0.0 {
            st.psd_projections += 1;
            let v = e.values.map(|x| x.max(0.0));
            let s: f64 = v.iter().sum();
            let mut b = Tensor::ZERO;
            for k in 0..3 {
                b += Tensor::outer(e.vectors[k], e.vectors[k]) * (v[k] / s);
            }
            a = Tensor::from_sym6(b.sym6());
        }
    }
    a
}

/// Checks that `a` is a valid orientation tensor: finite, symmetric (1e-9), unit trace
/// (1e-6) and PSD (eigenvalues >= -1e-9). `field` names it in the error.
pub fn check_orientation(a: &Tensor, field: &str) -> Result<(), ModelError> {
    if !a.is_finite() {
        return Err(ModelError::invalid(field, format!("{:?}", a.0), "finite entries"));
    }
    let asym = (*a - a.transpose()).max_abs();
    if asym > 1e-9 {
        return Err(ModelError::invalid(field, format!("asymmetry {asym:.3e}"), "symmetric to 1e-9"));
    }
    let tr = a.trace();
    if (tr - 1.0).abs() > 1e-6 {
        return Err(ModelError::invalid(&format!("{field} trace"), tr, "trace = 1 (to 1e-6)"));
    }
    let lmin = a.eigen_sym().values[2];
    if lmin < -1e-9 {
        return Err(ModelError::invalid(&format!("{field} smallest eigenvalue"), lmin, ">= 0 (positive semi-definite)"));
    }
    Ok(())
}

fn check_gradient(l: &Tensor, field: &str) -> Result<(), ModelError> {
    if l.is_finite() {
        Ok(())
    } else {
        Err(ModelError::invalid(field, format!("{:?}", l.0), "finite entries"))
    }
}

// Dormand–Prince 5(4) tableau.
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
    [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
];
/// 5th-order weights (= last row of A, FSAL).
const B5: [f64; 7] = [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0];
/// 4th-order embedded weights.
const B4: [f64; 7] =
    [5179.0 / 57600.0, 0.0, 7571.0 / 16695.0, 393.0 / 640.0, -92097.0 / 339200.0, 187.0 / 2100.0, 1.0 / 40.0];

/// Integrates Eq. 3 from `a0` at time `t0` to `t1` (same time unit as 1/L) under the velocity
/// gradient `l(t)` with the adaptive Dormand–Prince 5(4) pair. `l` should be smooth on
/// [t0, t1]; integrate piecewise across jumps. Returns A(t1) and counters.
pub fn integrate(
    a0: Tensor,
    l: &dyn Fn(f64) -> Tensor,
    t0: f64,
    t1: f64,
    p: &Params,
    opts: &Options,
) -> Result<(Tensor, Stats), ModelError> {
    p.validate()?;
    let mut st = Stats::default();
    if !(t0.is_finite() && t1.is_finite()) || t1 < t0 {
        return Err(ModelError::invalid("time interval", format!("[{t0}, {t1}]"), "finite with t1 >= t0"));
    }
    let mut a = constrain(a0, &mut st);
    if t1 == t0 {
        return Ok((a, st));
    }
    let span = t1 - t0;
    let l0 = l(t0);
    check_gradient(&l0, "velocity gradient")?;
    let scale = l0.norm();
    let mut h = if scale > 0.0 { (0.05 / scale).min(span) } else { span };
    let mut t = t0;
    let mut k = [Tensor::ZERO; 7];
    k[0] = rate(&a, &Flow::new(l0), p);
    let mut attempts = 0usize;
    while t < t1 {
        attempts += 1;
        if attempts > opts.max_steps {
            return Err(ModelError::Integration(format!("more than {} steps at t = {t}", opts.max_steps)));
        }
        let last = t + h >= t1 || (t1 - (t + h)) < 1e-12 * span;
        if last {
            h = t1 - t;
        }
        for s in 1..7 {
            let mut y = a;
            for (j, kj) in k.iter().enumerate().take(s) {
                if A[s][j] != 0.0 {
                    y += *kj * (h * A[s][j]);
                }
            }
            let ls = l(t + C[s] * h);
            check_gradient(&ls, "velocity gradient")?;
            k[s] = rate(&y, &Flow::new(ls), p);
        }
        let mut y5 = a;
        let mut err = Tensor::ZERO;
        for s in 0..7 {
            if B5[s] != 0.0 {
                y5 += k[s] * (h * B5[s]);
            }
            err += k[s] * (h * (B5[s] - B4[s]));
        }
        let tol = opts.atol + opts.rtol * a.norm().max(y5.norm());
        let e = err.norm() / tol;
        if !e.is_finite() || !y5.is_finite() {
            return Err(ModelError::Integration(format!("non-finite state at t = {t}")));
        }
        if e <= 1.0 {
            t = if last { t1 } else { t + h };
            let projected = constrain(y5, &mut st);
            st.accepted += 1;
            // FSAL: k[6] is the rate at y5; recompute only if the projection moved the state.
            k[0] = if projected == y5 { k[6] } else { rate(&projected, &Flow::new(l(t)), p) };
            a = projected;
            let fac = if e == 0.0 { 5.0 } else { (0.9 * e.powf(-0.2)).clamp(0.2, 5.0) };
            h *= fac;
        } else {
            st.rejected += 1;
            h *= (0.9 * e.powf(-0.2)).clamp(0.1, 0.9);
        }
        if h < 1e-14 * span.max(1e-300) && t < t1 {
            return Err(ModelError::Integration(format!("step size underflow at t = {t}")));
        }
    }
    Ok((a, st))
}

/// [`integrate`] under a constant velocity gradient for a duration `duration`.
pub fn integrate_const(a0: Tensor, l: Tensor, duration: f64, p: &Params, opts: &Options) -> Result<(Tensor, Stats), ModelError> {
    check_gradient(&l, "velocity gradient")?;
    integrate(a0, &|_| l, 0.0, duration, p, opts)
}

/// One classical RK4 step of size `h` from (t, a) under l(t), followed by the constraint
/// projections (symmetry, trace, PSD).
pub fn step_rk4(a: &Tensor, l: &dyn Fn(f64) -> Tensor, t: f64, h: f64, p: &Params, st: &mut Stats) -> Tensor {
    let f = |tt: f64, y: &Tensor| rate(y, &Flow::new(l(tt)), p);
    let k1 = f(t, a);
    let k2 = f(t + 0.5 * h, &(*a + k1 * (0.5 * h)));
    let k3 = f(t + 0.5 * h, &(*a + k2 * (0.5 * h)));
    let k4 = f(t + h, &(*a + k3 * h));
    let y = *a + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    st.accepted += 1;
    constrain(y, st)
}

/// Fixed-step RK4 from t0 to t1 in `n` equal steps (n >= 1).
pub fn integrate_fixed(
    a0: Tensor,
    l: &dyn Fn(f64) -> Tensor,
    t0: f64,
    t1: f64,
    n: usize,
    p: &Params,
) -> Result<(Tensor, Stats), ModelError> {
    p.validate()?;
    let mut st = Stats::default();
    if n == 0 {
        return Err(ModelError::invalid("number of steps", n, ">= 1"));
    }
    let h = (t1 - t0) / n as f64;
    let mut a = constrain(a0, &mut st);
    for i in 0..n {
        a = step_rk4(&a, l, t0 + i as f64 * h, h, p, &mut st);
        if !a.is_finite() {
            return Err(ModelError::Integration(format!("non-finite state at step {i}")));
        }
    }
    Ok((a, st))
}

/// How the velocity gradient is reconstructed between DEM samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interp {
    /// Zero-order hold: L(t) = L_i on [t_i, t_{i+1}).
    PiecewiseConstant,
    /// L(t) = L_i + (t - t_i)/(t_{i+1} - t_i) (L_{i+1} - L_i).
    Linear,
}

/// Options of [`integrate_along`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlongOptions {
    pub interp: Interp,
    /// Largest max(1, psi) |L| dt of one RK4 sub-step (dimensionless strain; |L| the Frobenius
    /// norm). Each sample interval is cut into ceil(max(1, psi) max|L| dt / max_strain_step)
    /// equal sub-steps. The default 1e-2 gives a global error ~1e-9 per unit strain. The factor
    /// max(1, psi) keeps the relaxation term's rate psi |D'| <= sqrt(2) psi |L| inside RK4's
    /// stability region (|h rate| < 2.78) for any admissible psi; it is 1 for psi <= 1, the
    /// paper's range.
    pub max_strain_step: f64,
}

impl Default for AlongOptions {
    fn default() -> Self {
        AlongOptions { interp: Interp::PiecewiseConstant, max_strain_step: 1e-2 }
    }
}

/// Integrates Eq. 3 along a measured time series, so that model and DEM share one time
/// (strain) axis.
///
/// `samples[i] = (t_i, L_i)`: time (any unit, non-decreasing) and velocity gradient
/// L_ij = dv_i/dx_j (1/time unit) at that time. `a0` is A at t_0: pass the measured A of the
/// first sample, or `Tensor::isotropic()`. Returns A(t_i) for every sample (`out[0]` = a0
/// after the constraint projection). Fixed-step RK4 within each interval (see [`AlongOptions`]).
pub fn integrate_along(
    samples: &[(f64, Tensor)],
    a0: Tensor,
    p: &Params,
    opts: &AlongOptions,
) -> Result<Vec<Tensor>, ModelError> {
    integrate_along_stats(samples, a0, p, opts).map(|(v, _)| v)
}

/// [`integrate_along`] also returning the integration counters.
pub fn integrate_along_stats(
    samples: &[(f64, Tensor)],
    a0: Tensor,
    p: &Params,
    opts: &AlongOptions,
) -> Result<(Vec<Tensor>, Stats), ModelError> {
    p.validate()?;
    check_orientation(&a0, "a0")?;
    if !(opts.max_strain_step > 0.0 && opts.max_strain_step.is_finite()) {
        return Err(ModelError::invalid("max_strain_step", opts.max_strain_step, "> 0"));
    }
    let mut st = Stats::default();
    let mut out = Vec::with_capacity(samples.len());
    if samples.is_empty() {
        return Ok((out, st));
    }
    for (i, (t, l)) in samples.iter().enumerate() {
        if !t.is_finite() {
            return Err(ModelError::invalid(&format!("samples[{i}].t"), t, "finite"));
        }
        check_gradient(l, &format!("samples[{i}].L"))?;
        if i > 0 && *t < samples[i - 1].0 {
            return Err(ModelError::invalid(&format!("samples[{i}].t"), t, "non-decreasing sample times"));
        }
    }
    let mut a = constrain(a0, &mut st);
    out.push(a);
    for w in samples.windows(2) {
        let ((ta, la), (tb, lb)) = (w[0], w[1]);
        let dt = tb - ta;
        if dt > 0.0 {
            let lmax = match opts.interp {
                Interp::PiecewiseConstant => la.norm(),
                Interp::Linear => la.norm().max(lb.norm()),
            };
            let n = ((p.psi.max(1.0) * lmax * dt / opts.max_strain_step).ceil() as usize).max(1);
            let (a1, s) = match opts.interp {
                Interp::PiecewiseConstant => integrate_fixed(a, &|_| la, ta, tb, n, p)?,
                Interp::Linear => integrate_fixed(a, &|t| la + (lb - la) * ((t - ta) / dt), ta, tb, n, p)?,
            };
            st.absorb(&s);
            a = a1;
        }
        out.push(a);
    }
    Ok((out, st))
}

/// [`integrate_along`] for simple shear: `samples[i] = (t_i, gamma_dot_i)` with the paper's
/// gamma_dot = V/(2H) (signed; L = 2 gamma_dot e1⊗e3, see [`crate::eq3::simple_shear`]).
pub fn integrate_along_shear(
    samples: &[(f64, f64)],
    a0: Tensor,
    p: &Params,
    opts: &AlongOptions,
) -> Result<Vec<Tensor>, ModelError> {
    let s: Vec<(f64, Tensor)> = samples.iter().map(|&(t, g)| (t, crate::eq3::simple_shear(g))).collect();
    integrate_along(&s, a0, p, opts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eq3::simple_shear;

    #[test]
    fn adaptive_and_fixed_agree() {
        let p = Params { lambda: 0.7, psi: 0.3 };
        let l = simple_shear(0.5);
        let (a, st) = integrate_const(Tensor::isotropic(), l, 7.0, &p, &Options::default()).unwrap();
        let (b, _) = integrate_fixed(Tensor::isotropic(), &|_| l, 0.0, 7.0, 2000, &p).unwrap();
        assert!((a - b).max_abs() < 1e-9, "{:e}", (a - b).max_abs());
        assert!(st.max_trace_drift < 1e-13);
    }

    /// A large psi (stiff relaxation) along a DEM-like series: the sub-steps shrink with psi, so
    /// RK4 stays stable and agrees with the adaptive integrator. (With sub-steps of |L| dt = 1e-2
    /// alone, h psi |D'| = 7 at psi = 500: RK4 diverges.)
    #[test]
    fn along_is_stable_for_large_psi() {
        let p = Params { lambda: 0.8, psi: 500.0 };
        let l = simple_shear(0.5);
        let samples: Vec<(f64, Tensor)> = (0..=4).map(|i| (0.5 * i as f64, l)).collect();
        let out = integrate_along(&samples, Tensor::isotropic(), &p, &AlongOptions::default()).unwrap();
        let (a, _) = integrate_const(Tensor::isotropic(), l, 2.0, &p, &Options::default()).unwrap();
        assert!((out[4] - a).max_abs() < 1e-9, "{:e}", (out[4] - a).max_abs());
        // an out-of-range psi in a struct literal is refused, naming psi
        let bad = Params { lambda: 0.8, psi: 1e10 };
        let e = integrate_along(&samples, Tensor::isotropic(), &bad, &AlongOptions::default()).unwrap_err();
        assert!(e.to_string().contains("psi <= 1000"), "{e}");
        assert!(integrate_const(Tensor::isotropic(), l, 2.0, &bad, &Options::default()).is_err());
    }

    #[test]
    fn along_rejects_bad_input() {
        let p = Params { lambda: 0.5, psi: 0.5 };
        let s = [(0.0, Tensor::ZERO), (-1.0, Tensor::ZERO)];
        assert!(integrate_along(&s, Tensor::isotropic(), &p, &AlongOptions::default()).is_err());
        let s = [(0.0, Tensor::ZERO), (1.0, Tensor::ZERO)];
        assert!(integrate_along(&s, Tensor::IDENTITY, &p, &AlongOptions::default()).is_err());
    }
}
