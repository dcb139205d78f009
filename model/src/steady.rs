//! Steady states of Eq. 3 under a constant velocity gradient, solved directly by Newton's
//! method on the 5 independent components of A (tr A = 1 eliminates A33).
//!
//! Unknowns x = (A11, A22, A12, A13, A23), A33 = 1 - A11 - A22; residual
//! r(x) = (F11, F22, F12, F13, F23) of F(A) = dA/dt (Eq. 3, [`crate::eq3::rate`]); F33 = -F11 - F22
//! on tr A = 1, so r = 0 is F = 0. The Jacobian is analytic ([`crate::eq3::rate_derivative`],
//! exact because F is quadratic in A) in the tangent basis
//! H = (e1e1 - e3e3, e2e2 - e3e3, e1e2 + e2e1, e1e3 + e3e1, e2e3 + e3e2).
//!
//! Eq. 3 is rate independent, so L is normalised to |L| = 1 and the residual is reported
//! as |F(A)| / |L| (dimensionless, Frobenius norms).
//!
//! # Small-r_g limit (simple shear)
//! Linearising around A = I/3 with B = A - I/3 = O(lambda) and dropping O(lambda^2):
//! dB/dt = W B - B W + (2 lambda/3) D - psi |D'| B. For L = G e1⊗e3 (W_13 = -W_31 = G/2,
//! |D'| = |G|, G > 0), B lives in the e1-e3 plane with B11 = -B33 = b, B13 = c, and
//! db/dt = G c - psi G b, dc/dt = -G b + lambda G/3 - psi G c. The steady state is
//! b = lambda / (3 (1 + psi^2)), c = psi b, whose eigenvector of the largest eigenvalue
//! (for lambda > 0) is at alpha = (1/2) atan(c/b) = (1/2) atan(psi), and whose eigenvalues are
//! (+s, 0, -s) with s = |lambda| / (3 sqrt(1 + psi^2)), so zeta = sqrt(3) s =
//! |lambda| / sqrt(3 (1 + psi^2)) and zeta1 = 0. With psi(0) = 0.85: alpha -> 20.18°, zeta -> 0.
//! See [`small_rg_limit`].

use crate::eq3::{rate, rate_derivative, rate_dlambda, rate_dpsi, simple_shear, Flow};
use crate::error::ModelError;
use crate::integrate::{integrate_const, Options};
use crate::linalg::{decays, solve};
use crate::params::Params;
use crate::tensor::Tensor;

/// Options of the Newton solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SteadyOptions {
    /// Convergence: |F(A)| / |L| below this (dimensionless).
    pub tol: f64,
    /// Newton iterations per attempt.
    pub max_iter: usize,
    /// Strain |L| t of the first integration from I/3 that provides the Newton start; it is
    /// doubled (up to `max_warmup_strain`) while Newton fails or lands on a non-PSD root.
    pub warmup_strain: f64,
    pub max_warmup_strain: f64,
}

impl Default for SteadyOptions {
    fn default() -> Self {
        SteadyOptions { tol: 1e-12, max_iter: 50, warmup_strain: 10.0, max_warmup_strain: 5000.0 }
    }
}

/// A converged steady state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Steady {
    pub a: Tensor,
    /// |F(A)| / |L| at the solution.
    pub residual: f64,
    /// Total Newton iterations.
    pub iterations: usize,
}

const BASIS: [[f64; 6]; 5] = [
    [1.0, 0.0, -1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, -1.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
];

fn to_x(a: &Tensor) -> [f64; 5] {
    let c = a.sym6();
    [c[0], c[1], c[3], c[4], c[5]]
}

fn from_x(x: &[f64; 5]) -> Tensor {
    Tensor::from_sym6([x[0], x[1], 1.0 - x[0] - x[1], x[2], x[3], x[4]])
}

fn residual5(f: &Tensor) -> [f64; 5] {
    to_x(f)
}

fn norm5(r: &[f64; 5]) -> f64 {
    r.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// The 5x5 Jacobian dr/dx at A (columns: derivatives along the basis directions).
pub fn jacobian5(a: &Tensor, f: &Flow, p: &Params) -> [[f64; 5]; 5] {
    let mut j = [[0.0; 5]; 5];
    for (col, h) in BASIS.iter().enumerate() {
        let d = residual5(&rate_derivative(a, &Tensor::from_sym6(*h), f, p));
        for row in 0..5 {
            j[row][col] = d[row];
        }
    }
    j
}

/// Newton iterations from `start` (line search on |r|); Ok if |r| < tol.
fn newton(start: Tensor, f: &Flow, p: &Params, opts: &SteadyOptions) -> Result<Steady, ModelError> {
    let mut x = to_x(&start);
    let mut a = from_x(&x);
    let mut r = residual5(&rate(&a, f, p));
    let mut rn = norm5(&r);
    for it in 0..=opts.max_iter {
        if rn < opts.tol {
            // an isolated root needs a regular Jacobian; otherwise the steady state is not
            // unique (e.g. pure rotation, where every A commuting with W is steady)
            if solve(jacobian5(&a, f, p), [1.0; 5]).is_none() {
                return Err(ModelError::NoSteadyState {
                    residual: rn,
                    iterations: it,
                    reason: "the root is not isolated (singular Jacobian): the steady state is not unique for this flow".into(),
                });
            }
            return Ok(Steady { a, residual: rate(&a, f, p).norm(), iterations: it });
        }
        if it == opts.max_iter {
            break;
        }
        let j = jacobian5(&a, f, p);
        let dx = solve(j, r.map(|v| -v)).ok_or_else(|| ModelError::NoSteadyState {
            residual: rn,
            iterations: it,
            reason: "singular Jacobian (no isolated steady state for this flow and these parameters)".into(),
        })?;
        let mut step = 1.0;
        loop {
            let xn: [f64; 5] = std::array::from_fn(|k| x[k] + step * dx[k]);
            let an = from_x(&xn);
            let rr = residual5(&rate(&an, f, p));
            let rrn = norm5(&rr);
            if rrn.is_finite() && (rrn < (1.0 - 1e-4 * step) * rn || step < 1e-6) {
                x = xn;
                a = an;
                r = rr;
                rn = rrn;
                break;
            }
            step *= 0.5;
        }
    }
    Err(ModelError::NoSteadyState { residual: rn, iterations: opts.max_iter, reason: "Newton did not converge".into() })
}

fn normalised(l: &Tensor) -> Result<Tensor, ModelError> {
    if !l.is_finite() {
        return Err(ModelError::invalid("velocity gradient", format!("{:?}", l.0), "finite entries"));
    }
    let n = l.norm();
    if n == 0.0 {
        return Err(ModelError::invalid("velocity gradient", "0", "non-zero (A is then constant: every A is steady)"));
    }
    Ok(*l * (1.0 / n))
}

/// The steady state of Eq. 3 under the constant velocity gradient `l` (any scale; Eq. 3 is
/// rate independent). Start: integration from I/3 over `warmup_strain`; then Newton. Error
/// (never a panic) if Newton does not converge to a positive semi-definite, isolated and
/// attracting root (all eigenvalues of the 5x5 Jacobian with negative real part, checked as
/// |exp(J T)| < 1/2 for a strain T <= 1e4).
pub fn steady_state(l: Tensor, p: &Params, opts: &SteadyOptions) -> Result<Steady, ModelError> {
    p.validate()?;
    let ln = normalised(&l)?;
    let f = Flow::new(ln);
    let mut a = Tensor::isotropic();
    let mut strain = 0.0;
    let mut seg = opts.warmup_strain;
    let mut iters = 0;
    let mut last_err = None;
    while strain < opts.max_warmup_strain {
        let (a1, _) = integrate_const(a, ln, seg, p, &Options { rtol: 1e-8, atol: 1e-10, ..Options::default() })?;
        a = a1;
        strain += seg;
        match newton(a, &f, p, opts) {
            Ok(s) if is_physical(&s.a) => return check_attracting(Steady { iterations: iters + s.iterations, ..s }, &f, p),
            Ok(s) => {
                iters += s.iterations;
                last_err = Some(ModelError::NoSteadyState {
                    residual: s.residual,
                    iterations: iters,
                    reason: "Newton converged to a non-positive-semi-definite root".into(),
                })
            }
            Err(e) => {
                if let ModelError::NoSteadyState { iterations, .. } = &e {
                    iters += iterations;
                }
                last_err = Some(e)
            }
        }
        seg = strain; // double the total warm-up strain
    }
    Err(last_err.unwrap_or(ModelError::NoSteadyState {
        residual: f64::INFINITY,
        iterations: iters,
        reason: "no warm-up performed".into(),
    }))
}

/// Newton from a given start (e.g. a nearby steady state), without warm-up.
pub fn steady_state_from(l: Tensor, p: &Params, start: Tensor, opts: &SteadyOptions) -> Result<Steady, ModelError> {
    p.validate()?;
    let ln = normalised(&l)?;
    let f = Flow::new(ln);
    let s = newton(start, &f, p, opts)?;
    if !is_physical(&s.a) {
        return Err(ModelError::NoSteadyState {
            residual: s.residual,
            iterations: s.iterations,
            reason: "Newton converged to a non-positive-semi-definite root".into(),
        });
    }
    check_attracting(s, &f, p)
}

fn is_physical(a: &Tensor) -> bool {
    a.is_finite() && a.eigen_sym().values[2] >= -1e-10
}

/// Strain |L| t over which perturbations of an attracting steady state must have decayed
/// by half (a relaxation rate >= ~1e-4 |L|; psi = 0 gives neutral Jeffery-like orbits).
const STABILITY_STRAIN: f64 = 1e4;

fn check_attracting(s: Steady, f: &Flow, p: &Params) -> Result<Steady, ModelError> {
    if decays(&jacobian5(&s.a, f, p), STABILITY_STRAIN) {
        Ok(s)
    } else {
        Err(ModelError::NoSteadyState {
            residual: s.residual,
            iterations: s.iterations,
            reason: format!(
                "the root of Eq. 3 is not attracting (perturbations do not decay within {STABILITY_STRAIN} strain units; e.g. psi = 0 in shear){}",
                if p.psi > 0.0 && p.psi < 10.0 / STABILITY_STRAIN { format!("; psi = {:e} relaxes A towards its steady state only over ~1/psi = {:.0e} strain units", p.psi, 1.0 / p.psi) } else { String::new() }
            ),
        })
    }
}

/// Steady state of simple shear in the paper's convention (L = 2 gamma_dot e1⊗e3); only the
/// sign `direction` (+1 or -1) of gamma_dot matters.
pub fn steady_shear(direction: f64, p: &Params) -> Result<Steady, ModelError> {
    if !(direction == 1.0 || direction == -1.0) {
        return Err(ModelError::invalid("direction", direction, "+1 or -1"));
    }
    steady_state(simple_shear(direction), p, &SteadyOptions::default())
}

/// Sensitivities dA/dlambda and dA/dpsi of the steady state `a` under `l` (implicit function
/// theorem: dA/dθ = -J^{-1} dF/dθ restricted to the 5 unknowns). Error if J is singular.
pub fn steady_sensitivities(a: &Tensor, l: Tensor, p: &Params) -> Result<[Tensor; 2], ModelError> {
    let f = Flow::new(normalised(&l)?);
    let j = jacobian5(a, &f, p);
    let mut out = [Tensor::ZERO; 2];
    for (k, dfd) in [rate_dlambda(a, &f), rate_dpsi(a, &f)].iter().enumerate() {
        let rhs = residual5(dfd).map(|v| -v);
        let dx = solve(j, rhs).ok_or_else(|| ModelError::NoSteadyState {
            residual: 0.0,
            iterations: 0,
            reason: "singular Jacobian in the sensitivity solve".into(),
        })?;
        out[k] = Tensor::from_sym6([dx[0], dx[1], -dx[0] - dx[1], dx[2], dx[3], dx[4]]);
    }
    Ok(out)
}

/// The analytic small-r_g (small-lambda) steady state of simple shear with gamma_dot > 0,
/// to first order in lambda (see the module docs): returns (alpha_deg, zeta).
/// alpha = (1/2) atan(psi) for lambda > 0 (alpha - 90° for lambda < 0), zeta = |lambda|/sqrt(3(1+psi^2)).
pub fn small_rg_limit(p: &Params) -> (f64, f64) {
    let half = 0.5 * p.psi.atan().to_degrees();
    let alpha = if p.lambda >= 0.0 { half } else { half - 90.0 };
    (alpha, p.lambda.abs() / (3.0 * (1.0 + p.psi * p.psi)).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn newton_residual_and_sensitivity() {
        let p = Params::from_rg(0.4).unwrap();
        let s = steady_shear(1.0, &p).unwrap();
        assert!(s.residual < 1e-12);
        // finite-difference check of dA/dlambda
        let eps = 1e-6;
        let up = steady_shear(1.0, &Params { lambda: p.lambda + eps, ..p }).unwrap().a;
        let dn = steady_shear(1.0, &Params { lambda: p.lambda - eps, ..p }).unwrap().a;
        let fd = (up - dn) * (0.5 / eps);
        let sens = steady_sensitivities(&s.a, simple_shear(1.0), &p).unwrap();
        assert!((fd - sens[0]).max_abs() < 1e-6);
    }

    #[test]
    fn zero_flow_is_an_error() {
        let p = Params::from_rg(0.4).unwrap();
        assert!(steady_state(Tensor::ZERO, &p, &SteadyOptions::default()).is_err());
    }
}
