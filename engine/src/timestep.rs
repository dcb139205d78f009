//! The time step from the Hertz contact time.
//!
//! Two bodies of effective mass m* (kg) meeting at speed v0 (m/s) under F = K delta^(3/2)
//! (K in N m^-3/2) stay in contact for
//!
//!   t_c = C (m*/K)^(2/5) v0^(-1/5),  C = 2 (5/4)^(2/5) (2/5) B(2/5, 1/2) = 3.2180654597...
//!
//! (energy conservation gives delta_max = (5 m* v0^2 / (4 K))^(2/5); t_c = 2 delta_max/v0 times
//! the integral of (1 - x^(5/2))^(-1/2) over [0, 1]).
//!
//! The scene's step is t_c of its stiffest, lightest likely contact divided by a number of steps
//! per contact (50 by default). The lightest contact is taken as two single spheres of the
//! smallest mass: a sphere of a clump is never lighter than that locally, and a rod tip meeting a
//! wall sphere (the binding case in LIGGGHTS runs) has a larger effective mass. A step longer than
//! t_c/10 is refused: velocity Verlet on the stiffest part of a Hertz contact is unstable near
//! t_c/pi, and below ten steps per contact the rebound is already wrong by percents. A step
//! shorter than t_c/1e4 is refused too (see [`MAX_STEPS_PER_CONTACT`]), and so is a reference
//! speed below [`MIN_V_REF`].
//!
//! The tangential spring binds too when it is much stiffer than the normal one
//! ([`tangential_frequency`]): the step is the smaller of t_c/steps_per_contact and
//! [`MAX_TANGENTIAL_PHASE`]/omega_t, and an explicit step past the latter is refused.
use serde::{Deserialize, Serialize};

/// C in t_c = C (m*/K)^(2/5) v0^(-1/5).
pub const HERTZ_TC: f64 = 3.218_065_459_719_043;

/// Fewest steps per contact accepted.
pub const MIN_STEPS_PER_CONTACT: f64 = 10.0;

/// Most steps per contact accepted (for `steps_per_contact` and for t_c/dt of a given dt).
/// Velocity Verlet's error of a rebound falls as (dt/t_c)^2: percents at 10 steps per contact,
/// about 1e-8 at 1e4, where nothing but round-off is left to gain. LIGGGHTS users run 10-100;
/// granalign's presets t_c/15 to t_c/44, its Pareto sweep t_c/11 to t_c/46, its validation cases
/// a few hundred. A finer step only multiplies the cost (the quick rod preset at t_c/1e4 would
/// take 10 hours instead of a minute; dt = 1e-30 s would never end): it is a mistake of units
/// or of a digit.
pub const MAX_STEPS_PER_CONTACT: f64 = 1e4;

/// Slowest reference impact speed accepted (m/s). t_c grows as v_ref^(-1/5) without bound as
/// v_ref -> 0, so a tiny v_ref (e.g. 1e-9 m/s: t_c 63 times longer) would let any step pass
/// the t_c/10 check; 0.1 m/s is the floor the scenes' default v_ref already has.
pub const MIN_V_REF: f64 = 0.1;

/// Duration (s) of a Hertz contact F = K delta^(3/2), undamped.
pub fn hertz_contact_time(mstar: f64, k: f64, v0: f64) -> f64 {
    HERTZ_TC * (mstar / k).powf(0.4) * v0.powf(-0.2)
}

/// The overlap (m) at which a Hertz pair, F = K delta^(3/2) (K in N m^-3/2), of mass m* (kg)
/// stops a head-on impact at v (m/s): (1/2) m* v^2 = (2/5) K delta^(5/2).
pub fn hertz_max_overlap(mstar: f64, k: f64, v: f64) -> f64 {
    (1.25 * mstar * v * v / k).powf(0.4)
}

/// Largest tangential phase per step accepted, omega_t dt (rad), see [`tangential_frequency`].
/// Velocity Verlet on an undamped spring is stable for omega dt < 2; the stability map
/// (`granalign stress`, docs/stability.md) finds the two-sphere oblique impact without slip
/// gaining energy from omega_t dt of 1.4 on (by 240 times and more from 2.2); with slip the
/// Coulomb cap bounds the spring. 0.7 keeps a margin of 2 to that, and accepts
/// every scene whose k_t/k_n is near the elastic value (about 1) at any steps_per_contact >= 10:
/// there omega_t dt = 4.03 x 1.57 / steps_per_contact <= 0.63 (the presets and the validation
/// cases sit at 0.03-0.41), so their steps are unchanged.
pub const MAX_TANGENTIAL_PHASE: f64 = 0.7;

/// omega t_c of the normal Hertz contact at its deepest overlap: omega_n = sqrt(1.5 K
/// delta_max^(1/2) / m*) (rad/s, the slope dF/d(delta) over m*) times t_c gives
/// C sqrt(1.5) (5/4)^(1/10) = 4.0303..., the same for every m*, K and v0.
pub const NORMAL_PHASE_PER_CONTACT: f64 = 4.030_3;

/// Effective mass (kg) of the tangential spring of two solid spheres of effective mass m* (kg):
/// a tangential force F at the contact point accelerates the contact points apart by
/// F sum_s (1/m_s + c_s^2/I_s), with c_s = r_s (the lever arm) and I_s = (2/5) m_s r_s^2, so
///
///   1/m_t = (7/2) (1/m_i + 1/m_j),  m_t = (2/7) m*.
///
/// The spin makes the tangential spring 3.5 times lighter than the normal one. A sphere of a
/// clump is heavier tangentially than a single sphere of its share of the mass (the body's
/// inertia about the contact is larger), so the spheres' m_t bounds it from below.
pub fn tangential_mass(mstar: f64) -> f64 {
    2.0 / 7.0 * mstar
}

/// Angular frequency (rad/s) of the tangential spring of the binding pair at the deepest overlap
/// of an impact at v_ref, delta_max ([`hertz_max_overlap`]):
///
///   omega_t = sqrt(k_t,eff(delta_max) / m_t)   (k_t,eff in N/m, m_t in kg, [`tangential_mass`])
///
/// with k_t,eff the law's tangential stiffness there (the paper law's k_t delta^(1/2), LIGGGHTS's
/// 8 G* (R* delta)^(1/2)). With k_t = k_n (paper law) omega_t/omega_n = sqrt(3.5/1.5) = 1.53:
/// the tangential spring is the faster one, by sqrt(2.33 k_t/k_n). 0 for a frictionless law
/// (mu = 0: no tangential spring).
pub fn tangential_frequency(law: &crate::contact::LawSpec, mstar: f64, k: f64, rstar: f64, v_ref: f64) -> f64 {
    if law.mu == 0.0 {
        return 0.0;
    }
    let c = law.coefficients(hertz_max_overlap(mstar, k, v_ref), rstar, mstar);
    (c.kt / tangential_mass(mstar)).sqrt()
}

/// The damping limit of the step ([`choose`] checks it). The explicit update of a damped pair, v <- v - (gamma/m*) v dt,
/// grows instead of decaying once gamma dt / m* > 2, whatever the stiffness: so
/// dt <= 2 m* / gamma_eff, with gamma_eff (kg/s) the law's normal and tangential damping at the
/// overlap of an impact at v_ref ([`hertz_max_overlap`]), for the binding pair (m*, K, R*).
/// The tangential damping acts on the tangential spring's mass m_t ([`tangential_mass`]), so its
/// limit is 2 m_t / gamma_t. The paper's gamma = 0.06 kg s^-1 m^-1/4 sits far inside both;
/// gamma_n = 20 at dt = t_c/11 made a collision at 0.25 m/s leave at 2.3 m/s.
fn check_damping(law: &crate::contact::LawSpec, mstar: f64, k: f64, rstar: f64, v_ref: f64, dt: f64) -> Result<(), String> {
    let delta = hertz_max_overlap(mstar, k, v_ref);
    let c = law.coefficients(delta, rstar, mstar);
    for (name, g, m, what) in [("gamma_n", c.gn, mstar, "m*"), ("gamma_t", c.gt, tangential_mass(mstar), "m_t = (2/7) m*")] {
        let limit = 2.0 * m / g;
        if g > 0.0 && !(dt <= limit) {
            return Err(format!(
                "contact.{name}: its damping at an impact overlap of {delta:.3e} m (v_ref = {v_ref} m/s), {g:.4e} kg/s on a pair of {what} = {m:.4e} kg, makes the step unstable past 2 {}/gamma = {limit:.4e} s, and time.dt = {dt:e} s; give a smaller contact.{name} (or time.dt)",
                what.split(' ').next().unwrap_or(what)
            ));
        }
    }
    Ok(())
}

/// How a scene's step was chosen, for printing and the summary.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct StepChoice {
    /// Contact time of the binding pair (s).
    pub t_c: f64,
    /// Its effective mass (kg), Hertz prefactor (N m^-3/2) and reference speed (m/s).
    pub mstar: f64,
    pub k: f64,
    pub v_ref: f64,
    /// The step used (s) and t_c / dt.
    pub dt: f64,
    pub steps_per_contact: f64,
    /// True when the scene file gave dt.
    pub explicit: bool,
    /// The tangential spring's angular frequency (rad/s, [`tangential_frequency`]) and its
    /// phase per step omega_t dt (at most [`MAX_TANGENTIAL_PHASE`]).
    #[serde(default)]
    pub omega_t: f64,
    #[serde(default)]
    pub tangential_phase: f64,
    /// True when the tangential limit chose the step (it was shorter than t_c/steps_per_contact).
    #[serde(default)]
    pub tangential_binds: bool,
}

impl std::fmt::Display for StepChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "dt = {:.4e} s ({}; Hertz contact time t_c = {:.4e} s of the lightest pair m* = {:.4e} kg, K = {:.4e} N m^-3/2 at v_ref = {:.3} m/s: {:.1} steps per contact)",
            self.dt,
            if self.explicit {
                "from the scene file"
            } else if self.tangential_binds {
                "the tangential spring's limit MAX_TANGENTIAL_PHASE / omega_t"
            } else {
                "t_c / steps_per_contact"
            },
            self.t_c,
            self.mstar,
            self.k,
            self.v_ref,
            self.steps_per_contact
        )
    }
}

/// Choose (or check) the step for the binding pair (m*, K, and the reduced radius R* its law's
/// damping is evaluated at). `explicit_dt` from the scene; `steps_per_contact` otherwise. The
/// step must also keep the law's damping stable ([`check_damping`]).
#[allow(clippy::too_many_arguments)]
pub fn choose(law: &crate::contact::LawSpec, mstar: f64, k: f64, rstar: f64, v_ref: f64, explicit_dt: Option<f64>, steps_per_contact: f64) -> Result<StepChoice, String> {
    if !(mstar > 0.0 && mstar.is_finite() && k > 0.0 && k.is_finite() && v_ref > 0.0 && v_ref.is_finite()) {
        return Err(format!("time: cannot estimate the contact time from m* = {mstar:e} kg, K = {k:e} N m^-3/2, v_ref = {v_ref:e} m/s (all must be positive and finite)"));
    }
    if v_ref < MIN_V_REF {
        return Err(format!(
            "time.v_ref = {v_ref} m/s is below the floor of {MIN_V_REF} m/s: a slower reference impact lengthens the contact time t_c and so weakens the time.dt stability check (t_c/{MIN_STEPS_PER_CONTACT})"
        ));
    }
    let t_c = hertz_contact_time(mstar, k, v_ref);
    // Checked whether or not an explicit dt makes it unused (a NaN or a 0 is never accepted).
    if !(MIN_STEPS_PER_CONTACT..=MAX_STEPS_PER_CONTACT).contains(&steps_per_contact) {
        return Err(format!("time.steps_per_contact = {steps_per_contact} must lie in [{MIN_STEPS_PER_CONTACT}, {MAX_STEPS_PER_CONTACT:e}]"));
    }
    let omega_t = tangential_frequency(law, mstar, k, rstar, v_ref);
    let dt_t = MAX_TANGENTIAL_PHASE / omega_t;
    let tangential_binds = explicit_dt.is_none() && dt_t < t_c / steps_per_contact;
    let dt = explicit_dt.unwrap_or(if tangential_binds { dt_t } else { t_c / steps_per_contact });
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(format!("time.dt = {dt:e} s must be positive and finite"));
    }
    let limit = t_c / MIN_STEPS_PER_CONTACT;
    if dt > limit {
        return Err(format!(
            "time.dt = {dt:e} s is past the stability limit t_c/{MIN_STEPS_PER_CONTACT} = {limit:e} s (Hertz contact time t_c = {t_c:e} s for m* = {mstar:e} kg, K = {k:e} N m^-3/2, v_ref = {v_ref} m/s); use a smaller dt"
        ));
    }
    if !(omega_t * dt <= MAX_TANGENTIAL_PHASE) {
        return Err(format!(
            "time.dt = {dt:e} s is past the tangential spring's stability limit {MAX_TANGENTIAL_PHASE}/omega_t = {dt_t:e} s: contact.kt makes it ring at omega_t = {omega_t:.4e} rad/s on its mass m_t = (2/7) m* = {:.4e} kg (omega_t dt = {:.3}, unstable near 2); use a smaller dt (or omit it), or a smaller contact.kt",
            tangential_mass(mstar),
            omega_t * dt
        ));
    }
    let floor = t_c / MAX_STEPS_PER_CONTACT;
    if tangential_binds && dt < floor {
        return Err(format!(
            "contact.kt: the tangential spring (omega_t = {omega_t:.4e} rad/s on m_t = (2/7) m* = {:.4e} kg) needs dt <= {MAX_TANGENTIAL_PHASE}/omega_t = {dt:e} s, t_c/{:.3e}, finer than the finest step accepted, t_c/{MAX_STEPS_PER_CONTACT:e} (Hertz contact time t_c = {t_c:e} s): give a smaller contact.kt",
            tangential_mass(mstar),
            t_c / dt
        ));
    }
    if dt < floor {
        return Err(format!(
            "time.dt = {dt:e} s is t_c/{:.3e}, finer than the finest step accepted, t_c/{MAX_STEPS_PER_CONTACT:e} = {floor:e} s (Hertz contact time t_c = {t_c:e} s at v_ref = {v_ref} m/s): the run would take {:.1e} times as many steps as at t_c/50 for no accuracy gained; use a larger dt",
            t_c / dt,
            t_c / dt / 50.0
        ));
    }
    check_damping(law, mstar, k, rstar, v_ref, dt)?;
    Ok(StepChoice { t_c, mstar, k, v_ref, dt, steps_per_contact: t_c / dt, explicit: explicit_dt.is_some(), omega_t, tangential_phase: omega_t * dt, tangential_binds })
}
