//! Eq. 3 of Nadler, Guillard & Einav (PRL 2018): the evolution of the orientation tensor.
//!
//! ```text
//! dA/dt = W A - A W + lambda [D A + A D - 2 (A:D) A] - psi |D'| (A - I/3)
//! ```
//!
//! * L_ij = dv_i/dx_j is the velocity gradient (1/time), D = (L + L^T)/2 the rate of
//!   deformation, W = (L - L^T)/2 the vorticity tensor, D' = D - (tr D / 3) I.
//! * |D'| = sqrt(2 D':D') (1/time). For simple shear v_1 = G x_3 (L = G e1⊗e3) this is
//!   |G|, the shear rate. The paper writes simple shear (its Eq. 4) as
//!   D = gamma_dot (e1⊗e3 + e3⊗e1), W = gamma_dot (e1⊗e3 - e3⊗e1), gamma_dot = V/(2H), so
//!   G = 2 gamma_dot and |D'| = 2 |gamma_dot|. This is the convention under which the
//!   misalignment tends to (1/2) atan(psi(0)) ≈ 20.2° as r_g -> 0 (see [`crate::steady`]).
//! * A:D = tr(A D^T) = sum_ij A_ij D_ij.
//!
//! The equation is rate independent: scaling L by c > 0 scales dA/dt by c, so steady
//! states depend only on the direction of L, and transients only on the strain.

use crate::params::Params;
use crate::tensor::Tensor;

/// A velocity gradient split into the parts Eq. 3 uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flow {
    /// L_ij = dv_i/dx_j (1/time).
    pub l: Tensor,
    /// D = (L + L^T)/2.
    pub d: Tensor,
    /// W = (L - L^T)/2.
    pub w: Tensor,
    /// |D'| = sqrt(2 D':D') (1/time).
    pub rate: f64,
}

impl Flow {
    pub fn new(l: Tensor) -> Flow {
        let d = l.sym();
        let dev = d.deviator();
        Flow { l, d, w: l.skew(), rate: (2.0 * dev.ddot(&dev)).sqrt() }
    }
}

/// The velocity gradient of simple shear in the paper's convention (Eq. 4):
/// L = 2 gamma_dot e1⊗e3, i.e. v_1 = 2 gamma_dot x_3, D = gamma_dot (e1⊗e3 + e3⊗e1),
/// W = gamma_dot (e1⊗e3 - e3⊗e1), |D'| = 2 |gamma_dot|. `gamma_dot` = V/(2H) (1/time),
/// V the relative wall velocity and H the gap; its sign is the shear direction.
pub fn simple_shear(gamma_dot: f64) -> Tensor {
    let mut l = Tensor::ZERO;
    l.0[0][2] = 2.0 * gamma_dot;
    l
}

/// The right-hand side of Eq. 3, dA/dt (1/time), for orientation tensor `a` and flow `f`.
pub fn rate(a: &Tensor, f: &Flow, p: &Params) -> Tensor {
    let i3 = Tensor::isotropic();
    let corot = f.w * *a - *a * f.w;
    let stretch = f.d * *a + *a * f.d - *a * (2.0 * a.ddot(&f.d));
    corot + stretch * p.lambda - (*a - i3) * (p.psi * f.rate)
}

/// The directional derivative of [`rate`] with respect to A in the direction H:
/// dF[H] = W H - H W + lambda [D H + H D - 2 (H:D) A - 2 (A:D) H] - psi |D'| H.
/// (Eq. 3 is quadratic in A, so this is exact.)
pub fn rate_derivative(a: &Tensor, h: &Tensor, f: &Flow, p: &Params) -> Tensor {
    let corot = f.w * *h - *h * f.w;
    let stretch = f.d * *h + *h * f.d - *a * (2.0 * h.ddot(&f.d)) - *h * (2.0 * a.ddot(&f.d));
    corot + stretch * p.lambda - *h * (p.psi * f.rate)
}

/// dF/dlambda = D A + A D - 2 (A:D) A.
pub fn rate_dlambda(a: &Tensor, f: &Flow) -> Tensor {
    f.d * *a + *a * f.d - *a * (2.0 * a.ddot(&f.d))
}

/// dF/dpsi = -|D'| (A - I/3).
pub fn rate_dpsi(a: &Tensor, f: &Flow) -> Tensor {
    (*a - Tensor::isotropic()) * (-f.rate)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simple_shear_rate_is_twice_gamma_dot() {
        let f = Flow::new(simple_shear(0.25));
        assert!((f.rate - 0.5).abs() < 1e-15);
        assert!((f.d.0[0][2] - 0.25).abs() < 1e-15 && (f.w.0[0][2] - 0.25).abs() < 1e-15);
        assert!((f.w.0[2][0] + 0.25).abs() < 1e-15);
    }

    #[test]
    fn isotropic_rate_and_trace() {
        // at A = I/3: dA/dt = (2 lambda / 3) D' ... for isochoric D: (2 lambda/3) D
        let f = Flow::new(simple_shear(1.0));
        let p = Params { lambda: 0.4, psi: 0.7 };
        let r = rate(&Tensor::isotropic(), &f, &p);
        assert!((r - f.d * (2.0 * 0.4 / 3.0)).max_abs() < 1e-15);
        // the trace of dA/dt vanishes on tr A = 1
        let a = Tensor::from_sym6([0.5, 0.2, 0.3, 0.05, 0.1, -0.02]);
        assert!(rate(&a, &f, &p).trace().abs() < 1e-15);
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let f = Flow::new(Tensor([[0.1, 0.9, -0.3], [0.2, -0.4, 0.5], [0.7, 0.0, 0.3]]));
        let p = Params { lambda: 0.6, psi: 0.3 };
        let a = Tensor::from_sym6([0.5, 0.2, 0.3, 0.05, 0.1, -0.02]);
        let h = Tensor::from_sym6([0.1, -0.3, 0.2, 0.4, -0.1, 0.3]);
        let eps = 1e-6;
        let fd = (rate(&(a + h * eps), &f, &p) - rate(&(a - h * eps), &f, &p)) * (0.5 / eps);
        assert!((fd - rate_derivative(&a, &h, &f, &p)).max_abs() < 1e-9);
    }
}
