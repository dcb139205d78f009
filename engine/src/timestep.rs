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

/// The damping limit of the step ([`choose`] checks it). The explicit update of a damped pair, v <- v - (gamma/m*) v dt,
/// grows instead of decaying once gamma dt / m* > 2, whatever the stiffness: so
/// dt <= 2 m* / gamma_eff, with gamma_eff (kg/s) the law's normal and tangential damping at the
/// overlap of an impact at v_ref ([`hertz_max_overlap`]), for the binding pair (m*, K, R*).
/// The paper's gamma = 0.06 kg s^-1 m^-1/4 sits far inside it; gamma_n = 20 at dt = t_c/11 made
/// a collision at 0.25 m/s leave at 2.3 m/s.
fn check_damping(law: &crate::contact::LawSpec, mstar: f64, k: f64, rstar: f64, v_ref: f64, dt: f64) -> Result<(), String> {
    let delta = hertz_max_overlap(mstar, k, v_ref);
    let c = law.coefficients(delta, rstar, mstar);
    for (name, g) in [("gamma_n", c.gn), ("gamma_t", c.gt)] {
        let limit = 2.0 * mstar / g;
        if g > 0.0 && !(dt <= limit) {
            return Err(format!(
                "contact.{name}: its damping at an impact overlap of {delta:.3e} m (v_ref = {v_ref} m/s), {g:.4e} kg/s on a pair of m* = {mstar:.4e} kg, makes the step unstable past 2 m*/gamma = {limit:.4e} s, and time.dt = {dt:e} s; give a smaller contact.{name} (or time.dt)"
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
}

impl std::fmt::Display for StepChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "dt = {:.4e} s ({}; Hertz contact time t_c = {:.4e} s of the lightest pair m* = {:.4e} kg, K = {:.4e} N m^-3/2 at v_ref = {:.3} m/s: {:.1} steps per contact)",
            self.dt,
            if self.explicit { "from the scene file" } else { "t_c / steps_per_contact" },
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
    let dt = explicit_dt.unwrap_or(t_c / steps_per_contact);
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(format!("time.dt = {dt:e} s must be positive and finite"));
    }
    let limit = t_c / MIN_STEPS_PER_CONTACT;
    if dt > limit {
        return Err(format!(
            "time.dt = {dt:e} s is past the stability limit t_c/{MIN_STEPS_PER_CONTACT} = {limit:e} s (Hertz contact time t_c = {t_c:e} s for m* = {mstar:e} kg, K = {k:e} N m^-3/2, v_ref = {v_ref} m/s); use a smaller dt"
        ));
    }
    let floor = t_c / MAX_STEPS_PER_CONTACT;
    if dt < floor {
        return Err(format!(
            "time.dt = {dt:e} s is t_c/{:.3e}, finer than the finest step accepted, t_c/{MAX_STEPS_PER_CONTACT:e} = {floor:e} s (Hertz contact time t_c = {t_c:e} s at v_ref = {v_ref} m/s): the run would take {:.1e} times as many steps as at t_c/50 for no accuracy gained; use a larger dt",
            t_c / dt,
            t_c / dt / 50.0
        ));
    }
    check_damping(law, mstar, k, rstar, v_ref, dt)?;
    Ok(StepChoice { t_c, mstar, k, v_ref, dt, steps_per_contact: t_c / dt, explicit: explicit_dt.is_some() })
}
