//! Dense linear solves for the small systems of the Newton and least-squares solvers.

/// Solves M x = b by Gaussian elimination with partial pivoting. Returns None if M is
/// singular to working precision (pivot < 1e-14 times the largest entry).
pub fn solve<const N: usize>(mut m: [[f64; N]; N], mut b: [f64; N]) -> Option<[f64; N]> {
    let scale = m.iter().flatten().fold(0.0_f64, |a, &v| a.max(v.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return None;
    }
    for col in 0..N {
        let piv = (col..N).max_by(|&i, &j| m[i][col].abs().partial_cmp(&m[j][col].abs()).unwrap())?;
        if m[piv][col].abs() < 1e-14 * scale {
            return None;
        }
        m.swap(col, piv);
        b.swap(col, piv);
        for r in col + 1..N {
            let f = m[r][col] / m[col][col];
            for c in col..N {
                m[r][c] -= f * m[col][c];
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = [0.0; N];
    for r in (0..N).rev() {
        let s: f64 = (r + 1..N).map(|c| m[r][c] * x[c]).sum();
        x[r] = (b[r] - s) / m[r][r];
    }
    Some(x)
}

/// Inverse of a symmetric positive-definite 2x2 matrix, None if singular.
pub fn inv2(m: [[f64; 2]; 2]) -> Option<[[f64; 2]; 2]> {
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let scale = m[0][0].abs().max(m[1][1].abs());
    if !(det.abs() > 1e-300 && det.abs() > 1e-15 * scale * scale) {
        return None;
    }
    Some([[m[1][1] / det, -m[0][1] / det], [-m[1][0] / det, m[0][0] / det]])
}

/// Matrix product of two N x N matrices.
pub fn matmul<const N: usize>(a: &[[f64; N]; N], b: &[[f64; N]; N]) -> [[f64; N]; N] {
    let mut c = [[0.0; N]; N];
    for i in 0..N {
        for k in 0..N {
            let aik = a[i][k];
            for j in 0..N {
                c[i][j] += aik * b[k][j];
            }
        }
    }
    c
}

/// max-row-sum norm.
pub fn norm_inf<const N: usize>(a: &[[f64; N]; N]) -> f64 {
    a.iter().map(|r| r.iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// Whether the linear system dx/dt = J x decays: |exp(J T)| < 1/2 for T = 2^k h up to
/// `t_max` (exp by a Taylor series over the small step h, then repeated squaring). All
/// eigenvalues of J have negative real parts iff |exp(J t)| -> 0; a neutral (centre) or
/// unstable root keeps |exp(J t)| >= O(1).
pub fn decays<const N: usize>(j: &[[f64; N]; N], t_max: f64) -> bool {
    let n = norm_inf(j);
    if n == 0.0 || !n.is_finite() {
        return false;
    }
    let h = 0.05 / n;
    let mut e = [[0.0; N]; N];
    let mut term = [[0.0; N]; N];
    for i in 0..N {
        e[i][i] = 1.0;
        term[i][i] = 1.0;
    }
    let jh = j.map(|r| r.map(|v| v * h));
    for k in 1..20 {
        term = matmul(&term, &jh).map(|r| r.map(|v| v / k as f64));
        for i in 0..N {
            for c in 0..N {
                e[i][c] += term[i][c];
            }
        }
    }
    let mut t = h;
    while t < t_max {
        e = matmul(&e, &e);
        t *= 2.0;
        let en = norm_inf(&e);
        if en < 0.5 {
            return true;
        }
        if !en.is_finite() || en > 1e12 {
            return false;
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_and_detects_singular() {
        let m = [[2.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 4.0]];
        let x = solve(m, [1.0, 2.0, 3.0]).unwrap();
        for i in 0..3 {
            let r: f64 = (0..3).map(|j| m[i][j] * x[j]).sum();
            assert!((r - [1.0, 2.0, 3.0][i]).abs() < 1e-14);
        }
        assert!(solve([[1.0, 2.0], [2.0, 4.0]], [1.0, 1.0]).is_none());
    }
}
