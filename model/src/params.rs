//! The two model parameters of Eq. 3 and the paper's empirical laws in the shape ratio.

use crate::error::{finite, ModelError};
use serde::{Deserialize, Serialize};

/// The constitutive parameters of Eq. 3 (both dimensionless).
///
/// * `lambda`: attachment of the orientation to the rate of deformation D, |lambda| <= 1
///   (lambda > 0 prolate, < 0 oblate, 0 spheres; |lambda| = 1: k convects as a material line).
/// * `psi`: relaxation toward isotropy per unit shear rate |D'|, 0 <= psi <= [`PSI_MAX`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Params {
    pub lambda: f64,
    pub psi: f64,
}

/// The largest admissible psi (dimensionless).
///
/// Why a bound: the relaxation term -psi |D'| (A - I/3) has the rate psi |D'|, so every explicit
/// integrator here (Dormand–Prince, RK4) needs a step below ~3/(psi |D'|): the cost of a unit of
/// strain grows like psi/3 steps (psi = 1e5 took 50 s for one steady state and then failed,
/// psi = 1e10 overflowed in the first step). Nothing measurable is lost: in simple shear the
/// steady state is A = I/3 + O(lambda/psi) with zeta <= |lambda|/(sqrt(3) psi) (< 6e-4 at psi =
/// 1000, ten times below the standard error of a DEM's block-averaged zeta), while the paper's
/// psi(r_g) <= 0.85. At psi = 1000 a steady state costs a few milliseconds.
pub const PSI_MAX: f64 = 1000.0;

/// The limit text of psi's upper bound (for error messages).
pub const PSI_MAX_LIMIT: &str = "psi <= 1000 (beyond, A = I/3 to zeta < 6e-4 and the explicit integration needs ~psi/3 steps per unit strain)";

/// Shape ratio r_g = (l - d)/(l + d), -1 < r_g < 1 (l: length along the symmetry axis, d: diameter).
pub fn check_rg(rg: f64) -> Result<f64, ModelError> {
    let rg = finite("rg", rg)?;
    if rg.abs() >= 1.0 {
        return Err(ModelError::invalid("rg", rg, "-1 < rg < 1"));
    }
    Ok(rg)
}

/// The largest |r_g| at which the command line takes the paper's lambda(r_g), psi(r_g) without a
/// warning. The paper fitted them to data in r_g in [-0.6, -0.2] and [0.2, 0.7] ("might not be
/// accurate for small or large values of |r_g|"); 0.8 is also the largest |r_g| a granalign scene
/// builds (`engine::shape::RG_LIMIT`), so beyond it no DEM run here can check them either.
pub const PAPER_RG_EXTRAPOLATED: f64 = 0.8;

/// The paper's fit lambda(r_g) = (2/pi) atan(5.5 r_g) (fitted on r_g in [-0.6,-0.2] and [0.2,0.7]).
pub fn paper_lambda(rg: f64) -> f64 {
    2.0 / std::f64::consts::PI * (5.5 * rg).atan()
}

/// The paper's fit psi(r_g) = 0.85 exp(-4 r_g^2).
pub fn paper_psi(rg: f64) -> f64 {
    0.85 * (-4.0 * rg * rg).exp()
}

impl Params {
    /// Parameters after validation: |lambda| <= 1, 0 <= psi <= [`PSI_MAX`], both finite.
    pub fn new(lambda: f64, psi: f64) -> Result<Params, ModelError> {
        let lambda = finite("lambda", lambda)?;
        let psi = finite("psi", psi)?;
        if lambda.abs() > 1.0 {
            return Err(ModelError::invalid("lambda", lambda, "-1 <= lambda <= 1"));
        }
        if psi < 0.0 {
            return Err(ModelError::invalid("psi", psi, "psi >= 0"));
        }
        if psi > PSI_MAX {
            return Err(ModelError::invalid("psi", psi, PSI_MAX_LIMIT));
        }
        Ok(Params { lambda, psi })
    }

    /// Checks parameters built as a struct literal (the fields are public) as [`Params::new`] does.
    pub fn validate(&self) -> Result<(), ModelError> {
        Params::new(self.lambda, self.psi).map(|_| ())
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
        // the cost of the explicit integration grows like psi: bounded, named, up front
        assert!(Params::new(0.5, PSI_MAX).is_ok());
        let e = Params::new(0.5, 1.0001 * PSI_MAX).unwrap_err().to_string();
        assert!(e.contains("psi") && e.contains("psi <= 1000"), "{e}");
        assert!(Params { lambda: 0.5, psi: 1e10 }.validate().is_err());
        // the paper takes lambda odd and psi even in r_g
        let m = Params::from_rg(-0.6).unwrap();
        assert_eq!(m.lambda, -p.lambda);
        assert_eq!(m.psi, p.psi);
    }
}
