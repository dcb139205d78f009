//! Normal spring and damping coefficients of the Hertz-type laws, one type per law.
//!
//! Every law here has the form, per sphere pair with overlap delta (m), normal relative velocity
//! v_n = (v_i - v_j).e_n (m/s, negative on approach), tangential contact-point velocity v_t (m/s)
//! and tangential stretch xi (m):
//!
//!   F_n = k_n,eff delta - gamma_n,eff v_n          (N, along e_n, on sphere i)
//!   F_t = -k_t,eff xi - gamma_t,eff v_t            (N, before the Coulomb cap)
//!
//! A law only says how the four effective coefficients depend on delta, the reduced radius
//! R* = r_i r_j / (r_i + r_j) (m) and the effective mass m* (kg). Each is a `Copy` type with an
//! `#[inline]` method so the contact loop is specialised per law with no dispatch per contact.
use serde::{Deserialize, Serialize};

/// Effective coefficients of one contact: spring stiffnesses in N/m, damping in kg/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefficients {
    pub kn: f64,
    pub gn: f64,
    pub kt: f64,
    pub gt: f64,
}

/// A normal/tangential coefficient law.
pub trait Stiffness: Copy + Send + Sync + 'static {
    /// Whether the law reads m* (if not, the kernel does not load the masses).
    const USES_MSTAR: bool;
    /// Whether the law has damping terms (if not, the kernel skips gamma_n,eff v_n; gamma_t,eff
    /// is then 0 and still passed to the tangential part).
    const DAMPED: bool = true;
    fn coefficients(&self, delta: f64, rstar: f64, mstar: f64) -> Coefficients;
    /// The Hertz prefactor K of F = K delta^(3/2) for this pair (N m^-3/2), for contact-time estimates.
    fn hertz_prefactor(&self, rstar: f64) -> f64;
}

/// The law as the paper writes it (Nadler et al. 2018, after Silbert et al. 2001):
///
///   F_n = k_n delta^(3/2) + gamma_n delta^(1/4) d(delta)/dt
///   F_t = -(k_t delta^(1/2) xi + gamma_t delta^(1/4) v_t)
///
/// with constant k_n, k_t (N m^-3/2) and gamma_n, gamma_t (kg s^-1 m^-1/4). The constants are the
/// sphere-scale values of the scene's grains: they do not rescale with R*. Since d(delta)/dt = -v_n,
/// k_n,eff = k_n sqrt(delta), gamma_n,eff = gamma_n delta^(1/4), and likewise tangentially.
/// For a fixed pair this damping gives a restitution coefficient independent of impact speed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PaperHertz {
    pub kn: f64,
    pub kt: f64,
    pub gamma_n: f64,
    pub gamma_t: f64,
}

impl Default for PaperHertz {
    /// The paper's constants: k_n = 81e3 N m^-3/2, k_t = 86e3 N m^-3/2, gamma_n = gamma_t = 0.06 kg s^-1 m^-1/4.
    fn default() -> Self {
        Self { kn: 81e3, kt: 86e3, gamma_n: 0.06, gamma_t: 0.06 }
    }
}

impl Stiffness for PaperHertz {
    const USES_MSTAR: bool = false;
    #[inline(always)]
    fn coefficients(&self, delta: f64, _rstar: f64, _mstar: f64) -> Coefficients {
        let s = delta.sqrt();
        let q = s.sqrt();
        Coefficients { kn: self.kn * s, gn: self.gamma_n * q, kt: self.kt * s, gt: self.gamma_t * q }
    }
    fn hertz_prefactor(&self, _rstar: f64) -> f64 {
        self.kn
    }
}

/// The paper law with gamma_n = gamma_t = 0, chosen by [`crate::contact::LawSpec::kernel`] at
/// set-up for such a scene: no delta^(1/4) (one square root less per touching pair) and no normal
/// damping product. Bit for bit the damped law at gamma = 0: there gamma_n,eff = 0 delta^(1/4) = +0
/// and k_n,eff delta - (+-0) = k_n,eff delta exactly (delta > 0), and gamma_t,eff = +0 in both.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PaperHertzUndamped {
    pub kn: f64,
    pub kt: f64,
}

impl Stiffness for PaperHertzUndamped {
    const USES_MSTAR: bool = false;
    const DAMPED: bool = false;
    #[inline(always)]
    fn coefficients(&self, delta: f64, _rstar: f64, _mstar: f64) -> Coefficients {
        let s = delta.sqrt();
        Coefficients { kn: self.kn * s, gn: 0.0, kt: self.kt * s, gt: 0.0 }
    }
    fn hertz_prefactor(&self, _rstar: f64) -> f64 {
        self.kn
    }
}

/// LIGGGHTS `model hertz` (src/normal_model_hertz.h), from Young's modulus Y (Pa), Poisson ratio nu
/// and restitution e, for identical materials:
///
///   Y* = Y / (2 (1 - nu^2)),  G* = Y / (4 (2 - nu)(1 + nu))
///   S_n = 2 Y* sqrt(R* delta), S_t = 8 G* sqrt(R* delta)           (N/m)
///   k_n,eff = (4/3) Y* sqrt(R* delta), k_t,eff = S_t               (N/m)
///   beta = ln e / sqrt(ln^2 e + pi^2)
///   gamma_n,eff = -2 sqrt(5/6) beta sqrt(S_n m*), gamma_t,eff = -2 sqrt(5/6) beta sqrt(S_t m*)   (kg/s)
///
/// The damping scales as delta^(1/4) sqrt(m*), so the restitution is e for every mass pair.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LiggghtsHertz {
    /// Effective modulus Y* (Pa).
    pub y_star: f64,
    /// Effective shear modulus G* (Pa).
    pub g_star: f64,
    /// -2 sqrt(5/6) beta (dimensionless, >= 0).
    pub damp: f64,
}

impl LiggghtsHertz {
    /// From Y (Pa), nu and e, both partners of the same material, with LIGGGHTS's mixing rules
    /// 1/Y* = (1-nu1^2)/Y1 + (1-nu2^2)/Y2 and 1/G* = 2(2-nu1)(1+nu1)/Y1 + 2(2-nu2)(1+nu2)/Y2.
    pub fn from_material(youngs_modulus: f64, poisson_ratio: f64, restitution: f64) -> Self {
        let (y, nu) = (youngs_modulus, poisson_ratio);
        let y_star = 1.0 / ((1.0 - nu * nu) / y + (1.0 - nu * nu) / y);
        let g_star = 1.0 / (2.0 * (2.0 - nu) * (1.0 + nu) / y + 2.0 * (2.0 - nu) * (1.0 + nu) / y);
        let ln_e = restitution.ln();
        let beta = ln_e / (ln_e * ln_e + std::f64::consts::PI * std::f64::consts::PI).sqrt();
        Self { y_star, g_star, damp: -2.0 * (5.0f64 / 6.0).sqrt() * beta }
    }
}

impl Stiffness for LiggghtsHertz {
    const USES_MSTAR: bool = true;
    #[inline(always)]
    fn coefficients(&self, delta: f64, rstar: f64, mstar: f64) -> Coefficients {
        let sqrt_rd = (rstar * delta).sqrt();
        let sn = 2.0 * self.y_star * sqrt_rd;
        let st = 8.0 * self.g_star * sqrt_rd;
        // Both damping square roots in two lanes of one instruction (the same bits).
        let g = crate::lanes::F2::new(sn * mstar, st * mstar).sqrt();
        Coefficients { kn: 4.0 / 3.0 * self.y_star * sqrt_rd, gn: self.damp * g.a(), kt: st, gt: self.damp * g.b() }
    }
    fn hertz_prefactor(&self, rstar: f64) -> f64 {
        4.0 / 3.0 * self.y_star * rstar.sqrt()
    }
}

/// LIGGGHTS `model hertz/stiffness` (src/normal_model_hertz_stiffness.h), from given constants:
///
///   k_n,eff = k_n sqrt(R* delta), k_t,eff = k_t sqrt(R* delta)          (k_n, k_t in N/m^2)
///   gamma_n,eff = gamma_n m* sqrt(R* delta), gamma_t,eff = gamma_t m* sqrt(R* delta)  (gamma in 1/(m s))
///
/// Note the damping scales as delta^(1/2) m*, unlike `hertz`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LiggghtsHertzStiffness {
    pub kn: f64,
    pub kt: f64,
    pub gamma_n: f64,
    pub gamma_t: f64,
}

impl Stiffness for LiggghtsHertzStiffness {
    const USES_MSTAR: bool = true;
    #[inline(always)]
    fn coefficients(&self, delta: f64, rstar: f64, mstar: f64) -> Coefficients {
        let sqrt_rd = (rstar * delta).sqrt();
        Coefficients {
            kn: self.kn * sqrt_rd,
            gn: self.gamma_n * mstar * sqrt_rd,
            kt: self.kt * sqrt_rd,
            gt: self.gamma_t * mstar * sqrt_rd,
        }
    }
    fn hertz_prefactor(&self, rstar: f64) -> f64 {
        self.kn * rstar.sqrt()
    }
}
