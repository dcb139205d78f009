//! The two model parameters of Eq. 3 and the paper's empirical laws in the shape ratio.

use crate::error::{finite, ModelError};
use serde::{Deserialize, Serialize};

/// The constitutive parameters of Eq. 3 (both dimensionless).
///
/// * `lambda`: attachment of the orientation to the rate of deformation D, |lambda| <= 1
///   (lambda > 0 prolate, < 0 oblate, 0 spheres; |lambda| = 1: k convects as a material line).
/// * `psi`: relaxation toward isotropy per unit shear rate |D'|, psi >= 0.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Params {
    pub lambda: f64,
    pub psi: f64,
}

/// Shape ratio r_g = (l - d)/(l + d), -1 < r_g < 1 (l: length along the symmetry axis, d: diameter).
pub fn check_rg(rg: f64) -> Result<f64, ModelError> {
    let rg = finite("rg", rg)?;
    if rg.abs() >= 1.0 {
        return Err(ModelError::invalid("rg", rg, "-1 < rg < 1"));
    }
    Ok(rg)
}

/// The paper's fit lambda(r_g) = (2/pi) atan(5.5 r_g) (fitted on r_g in [-0.6,-0.2] and [0.2,0.7]).
pub fn paper_lambda(rg: f64) -> f64 {
    2.0 / std::f64::consts::PI * (5.5 * rg).atan()
}

/// The paper's fit psi(r_g) = 0.85 exp(-4 r_g^2).
pub fn paper_psi(rg: f64) -> f64 {
    0.85 * (-4.0 * rg * rg).exp()
}

impl Params {
    /// Parameters after validation: |lambda| <= 1, psi >= 0, both finite.
    pub fn new(lambda: f64, psi: f64) -> Result<Params, ModelError> {
        let lambda = finite("lambda", lambda)?;
        let psi = finite("psi", psi)?;
        if lambda.abs() > 1.0 {
            return Err(ModelError::invalid("lambda", lambda, "-1 <= lambda <= 1"));
        }
        if psi < 0.0 {
            return Err(ModelError::invalid("psi", psi, "psi >= 0"));
        }
        Ok(Params { lambda, psi })
    }

    /// The paper's defaults lambda(r_g), psi(r_g); error if |r_g| >= 1.
    pub fn from_rg(rg: f64) -> Result<Params, ModelError> {
        let rg = check_rg(rg)?;
        Ok(Params { lambda: paper_lambda(rg), psi: paper_psi(rg) })
    }

    /// The paper's defaults with optional overrides of either parameter (validated).
    pub fn from_rg_with(rg: f64, lambda: Option<f64>, psi: Option<f64>) -> Result<Params, ModelError> {
        let d = Params::from_rg(rg)?;
        Params::new(lambda.unwrap_or(d.lambda), psi.unwrap_or(d.psi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn laws_and_limits() {
        let p = Params::from_rg(0.6).unwrap();
        assert!((p.lambda - 2.0 / std::f64::consts::PI * 3.3f64.atan()).abs() < 1e-15);
        assert!((p.psi - 0.85 * (-1.44f64).exp()).abs() < 1e-15);
        assert!(Params::from_rg(1.0).is_err());
        assert!(Params::from_rg(f64::NAN).is_err());
        assert!(Params::new(0.5, -0.1).is_err());
        assert!(Params::new(1.1, 0.1).is_err());
        // the paper takes lambda odd and psi even in r_g
        let m = Params::from_rg(-0.6).unwrap();
        assert_eq!(m.lambda, -p.lambda);
        assert_eq!(m.psi, p.psi);
    }
}
