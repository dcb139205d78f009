//! Invariants and observables of an orientation tensor A.

use crate::tensor::{Eigen, Tensor};
use serde::Serialize;
use std::f64::consts::PI;

/// Below this ordering zeta, A is treated as isotropic: zeta1 = 0 and alpha = 0 by convention.
pub const ZETA_ISOTROPIC: f64 = 1e-12;

/// The observables of one orientation tensor.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Invariants {
    /// Eigenvalues a1 >= a2 >= a3 (sum 1).
    pub eigenvalues: [f64; 3],
    /// Matching unit eigenvectors a1, a2, a3; a1 has a1·e1 >= 0 (see [`alpha_deg`]).
    pub eigenvectors: [[f64; 3]; 3],
    /// Ordering, Eq. 2.
    pub zeta: f64,
    /// Second invariant (27/2) det[(A - I/3)/zeta], in [-1, 1]; 0 when zeta < [`ZETA_ISOTROPIC`].
    pub zeta1: f64,
    /// Misalignment of a1 from the streamline e1 in the e1-e3 plane, degrees, in (-90, 90].
    pub alpha_deg: f64,
}

/// Eigen-decomposition with a1 >= a2 >= a3.
pub fn eigen(a: &Tensor) -> Eigen {
    a.eigen_sym()
}

/// Ordering, Eq. 2: zeta = sqrt(((a1-a2)^2 + (a2-a3)^2 + (a3-a1)^2)/2), 0 (isotropic) to 1
/// (all k along a1). Computed without eigenvalues as zeta = sqrt(3/2) |A - I/3|, which is
/// the same because for traceless B with eigenvalues b_i: sum_{i<j} (b_i-b_j)^2 = 3 sum b_i^2.
pub fn zeta(a: &Tensor) -> f64 {
    let b = *a - Tensor::IDENTITY * (a.trace() / 3.0);
    (1.5 * b.ddot(&b)).sqrt()
}

/// zeta1 = (27/2) det[(A - I/3)/zeta] = (27/2) det(A - I/3) / zeta^3: +1 for uniaxial
/// prolate order (a2 = a3), -1 for planar order (a1 = a2), 0 for a2 = 1/3 (biaxial midway).
/// Defined as 0 when zeta < [`ZETA_ISOTROPIC`] (isotropic A, where it is 0/0), so never NaN.
pub fn zeta1(a: &Tensor) -> f64 {
    let z = zeta(a);
    if z < ZETA_ISOTROPIC {
        return 0.0;
    }
    let b = *a - Tensor::IDENTITY * (a.trace() / 3.0);
    (13.5 * b.det() / (z * z * z)).clamp(-1.0, 1.0)
}

/// Misalignment angle of a unit vector v from e1 in the e1-e3 plane, degrees:
/// alpha = atan((v·e3)/(v·e1)), with the sign of v chosen so that v·e1 >= 0, in (-90, 90]
/// (v·e1 = 0 gives +90). Returns 0 if v has no e1-e3 component (v = ±e2).
pub fn angle_in_13_plane_deg(v: [f64; 3]) -> f64 {
    let (mut x, mut z) = (v[0], v[2]);
    if x.hypot(z) < 1e-12 {
        return 0.0;
    }
    if x < 0.0 {
        x = -x;
        z = -z;
    }
    let deg = z.atan2(x) * 180.0 / PI;
    if deg <= -90.0 {
        90.0
    } else {
        deg
    }
}

/// The paper's misalignment angle alpha = atan((a1·e3)/(a1·e1)) (degrees, (-90, 90]) of the
/// leading eigenvector a1 from the streamline e1, with a1's sign ambiguity removed. It is
/// positive when a1 is tilted from e1 toward +e3, i.e. toward the extension direction
/// (e1 + e3)/√2 of simple shear with gamma_dot > 0. 0 for isotropic A (zeta < 1e-12).
pub fn alpha_deg(a: &Tensor) -> f64 {
    if zeta(a) < ZETA_ISOTROPIC {
        return 0.0;
    }
    angle_in_13_plane_deg(eigen(a).vectors[0])
}

/// All observables of `a`.
pub fn invariants(a: &Tensor) -> Invariants {
    let e = eigen(a);
    let mut vectors = e.vectors;
    if vectors[0][0] < 0.0 {
        vectors[0] = vectors[0].map(|c| -c);
        vectors[2] = vectors[2].map(|c| -c); // keep the triad right-handed
    }
    Invariants { eigenvalues: e.values, eigenvectors: vectors, zeta: zeta(a), zeta1: zeta1(a), alpha_deg: alpha_deg(a) }
}

/// The quadratic (optimal in L2) approximation of the orientation density on the unit sphere
/// from A alone: f(k) = (15/(8 pi)) [k·(A k) - 1/5] (per steradian). It integrates to 1 and
/// reproduces A as its second moment, for any A with tr A = 1.
pub fn quadratic_density(a: &Tensor, k: [f64; 3]) -> f64 {
    let n2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2];
    let ak = a.apply(k);
    let q = (k[0] * ak[0] + k[1] * ak[1] + k[2] * ak[2]) / n2;
    15.0 / (8.0 * PI) * (q - 0.2)
}

/// Where the quadratic density goes negative (unphysical), see [`density_check`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DensityCheck {
    /// min_k f(k) = (15/(8 pi)) (a3 - 1/5), attained at k = ±a3.
    pub min_value: f64,
    /// The direction of the minimum (eigenvector a3).
    pub min_direction: [f64; 3],
    /// True iff min_value < 0, i.e. a3 < 1/5.
    pub negative: bool,
    /// Fraction of the sphere's area where f < 0 (quadrature on a Fibonacci lattice).
    pub negative_area_fraction: f64,
    /// Directions (on the lattice) where f < 0, up to 64 of them, most negative first.
    pub negative_directions: Vec<[f64; 3]>,
}

/// Checks the quadratic approximation f(k) = (15/(8 pi))[k·(A k) - 1/5] for negative values:
/// f < 0 exactly where k·(A k) < 1/5, a (possibly empty) pair of caps/bands around ±a3;
/// negative somewhere iff a3 < 1/5. The negative area is estimated with `n` points of a
/// Fibonacci lattice (n = 20000 gives ~1e-4 absolute accuracy).
pub fn density_check(a: &Tensor, n: usize) -> DensityCheck {
    let e = eigen(a);
    let min_value = 15.0 / (8.0 * PI) * (e.values[2] - 0.2);
    let n = n.max(1);
    let golden = PI * (3.0 - 5f64.sqrt());
    let mut neg: Vec<(f64, [f64; 3])> = Vec::new();
    let mut count = 0usize;
    for i in 0..n {
        let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = golden * i as f64;
        let k = [r * phi.cos(), r * phi.sin(), z];
        let f = quadratic_density(a, k);
        if f < 0.0 {
            count += 1;
            neg.push((f, k));
        }
    }
    neg.sort_by(|x, y| x.0.partial_cmp(&y.0).unwrap_or(std::cmp::Ordering::Equal));
    DensityCheck {
        min_value,
        min_direction: e.vectors[2],
        negative: min_value < 0.0,
        negative_area_fraction: count as f64 / n as f64,
        negative_directions: neg.into_iter().take(64).map(|(_, k)| k).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zeta_matches_eq2_and_zeta1_limits() {
        let a = Tensor::from_sym6([0.5, 0.3, 0.2, 0.05, 0.1, 0.0]);
        let v = eigen(&a).values;
        let eq2 = (0.5 * ((v[0] - v[1]).powi(2) + (v[1] - v[2]).powi(2) + (v[2] - v[0]).powi(2))).sqrt();
        assert!((zeta(&a) - eq2).abs() < 1e-14);
        assert!((zeta1(&Tensor::diag([0.6, 0.2, 0.2])) - 1.0).abs() < 1e-12);
        assert!((zeta1(&Tensor::diag([0.4, 0.4, 0.2])) + 1.0).abs() < 1e-12);
        assert_eq!(zeta1(&Tensor::isotropic()), 0.0);
        assert_eq!(alpha_deg(&Tensor::isotropic()), 0.0);
        assert!((zeta(&Tensor::diag([1.0, 0.0, 0.0])) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn alpha_sign_and_range() {
        let c = 30f64.to_radians();
        let a1 = [c.cos(), 0.0, c.sin()];
        let a = Tensor::outer(a1, a1) * 0.5 + Tensor::isotropic() * 0.5;
        assert!((alpha_deg(&a) - 30.0).abs() < 1e-10);
        assert!((angle_in_13_plane_deg([-a1[0], 0.0, -a1[2]]) - 30.0).abs() < 1e-10);
        assert_eq!(angle_in_13_plane_deg([0.0, 0.0, -1.0]), 90.0);
    }

    #[test]
    fn density_normalised_and_negative_caps() {
        // integrate f over the sphere by the lattice: mean * 4 pi = 1
        let a = Tensor::from_sym6([0.6, 0.25, 0.15, 0.0, 0.1, 0.0]);
        let n = 20000;
        let golden = PI * (3.0 - 5f64.sqrt());
        let mut s = 0.0;
        for i in 0..n {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let phi = golden * i as f64;
            s += quadratic_density(&a, [r * phi.cos(), r * phi.sin(), z]);
        }
        assert!((s / n as f64 * 4.0 * PI - 1.0).abs() < 1e-6);
        let c = density_check(&a, n);
        assert!(c.negative && c.negative_area_fraction > 0.0);
        assert!(!density_check(&Tensor::isotropic(), 1000).negative);
    }
}
