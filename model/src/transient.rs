//! Transients of simple shear: the paper's shear reversal (its Fig. 5).

use crate::eq3::simple_shear;
use crate::error::{num_text, ModelError};
use crate::integrate::{check_work, integrate_const, Options};
use crate::params::Params;
use crate::steady::steady_shear;
use crate::tensor::Tensor;

/// The most output intervals (rows after the first) of [`shear_reversal`]: each row is kept, and
/// the command line prints ~150 bytes per row; 1e7 rows took 26 s and 2.3 GB, 1e6 3 s and 240 MB.
pub const MAX_ROWS: f64 = 1e6;

/// Shear reversal: A starts at the steady state of simple shear with gamma_dot > 0 and is
/// sheared with -gamma_dot from t_hat = 0. t_hat = t |gamma_dot| (paper's gamma_dot, so the
/// shear strain of v_1 = G x_3 is G t = 2 t_hat). Returns (t_hat, A) at t_hat = 0, every,
/// 2 every, ..., n every (the multiples of `every` below `until`) and a last row at exactly
/// `until`, whether or not `every` divides it (a multiple within 1e-12 relative of `until` is
/// that last row). Adaptive integration (rtol 1e-10) between outputs.
pub fn shear_reversal(p: &Params, until: f64, every: f64) -> Result<Vec<(f64, Tensor)>, ModelError> {
    if !(until.is_finite() && until >= 0.0) {
        return Err(ModelError::invalid("until", until, "finite and >= 0"));
    }
    if !(every.is_finite() && every > 0.0) {
        return Err(ModelError::invalid("every", every, "finite and > 0"));
    }
    // t_hat = t |gamma_dot| is the strain (|L| t is twice it: the bound has room for that).
    check_work("until", until, p)?;
    let n = (until / every * (1.0 + 1e-12)).floor();
    if !(n <= MAX_ROWS) {
        return Err(ModelError::invalid("until/every", num_text(n), "at most 1e6 output rows (1e7 took 26 s and 2.3 GB of memory; a plot needs far fewer)"));
    }
    let n = n as usize;
    // the output times: 0, every, ..., and until itself (n every is until up to rounding when
    // every divides until; otherwise until - n every in (0, every) is a last, shorter interval)
    let mut times: Vec<f64> = (0..=n).map(|i| i as f64 * every).collect();
    let last = times[n];
    if until - last > 1e-12 * until {
        times.push(until);
    } else {
        times[n] = until;
    }
    let a0 = steady_shear(1.0, p)?.a;
    let l = simple_shear(-1.0);
    let opts = Options::default();
    let mut out = Vec::with_capacity(times.len());
    out.push((0.0, a0));
    let mut a = a0;
    for i in 1..times.len() {
        // a regular interval is integrated over exactly `every`, the last one over what is left
        let dt = if i <= n { every } else { until - last };
        let (a1, _) = integrate_const(a, l, dt, p, &opts)?;
        a = a1;
        out.push((times[i], a));
    }
    Ok(out)
}
