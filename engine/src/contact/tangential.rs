//! Tangential contact parts: how the stretch xi is carried and capped by Coulomb friction.
//!
//! All variants integrate the stretch from the tangential contact-point velocity,
//! xi <- xi + v_t dt (m), keep it in the current tangent plane, compute the trial force
//! F_t = -k_t,eff xi - gamma_t,eff v_t (N), and cap it at mu |F_n|. They differ in how the stretch
//! is brought into the new tangent plane and in what the Coulomb test looks at.
use glam::DVec3;

/// A tangential part. `force` updates the stretch in place and returns F_t on sphere i (N).
pub trait Tangential: Copy + Send + Sync + 'static {
    /// Whether the part keeps a per-pair stretch (if not, the kernel neither reads nor writes it).
    const HAS_HISTORY: bool;
    /// Whether the stretch outlives the contact: kept when the pair separates, dropped only at
    /// the next neighbour-list rebuild if the spheres are apart at the rebuild's positions
    /// (LIGGGHTS 3.8.0's behaviour, see [`ProjectLiggghts`]). If false the stretch is zeroed the moment
    /// the spheres part, so every new contact starts unstretched.
    const HISTORY_OUTLIVES_CONTACT: bool = false;
    /// `n` is the unit normal e_n, `vt` the tangential contact-point velocity (m/s), `kt`, `gt`
    /// the effective coefficients, `fn_abs` = |F_n| (N), `mu` the friction coefficient, `dt` the
    /// step (s; 0 for an evaluation that must not advance the stretch).
    #[allow(clippy::too_many_arguments)]
    fn force(&self, xi: &mut DVec3, n: DVec3, vt: DVec3, kt: f64, gt: f64, fn_abs: f64, mu: f64, dt: f64) -> DVec3;
}

/// The stretch is rotated rigidly into the new tangent plane (its length kept), then advanced;
/// the Coulomb test looks at the whole trial force (spring and damping), so |F_t| <= mu |F_n|
/// always holds; when capped, the stretch is reset to the value whose spring-plus-damping force is
/// the capped one, xi = -(F_t + gamma_t v_t)/k_t (as LAMMPS's `mindlin` does).
///
/// This is granalign's default: a projection shortens the stretch each time the contact rolls,
/// so the stored elastic energy leaks out under rotation and depends on the time step; a
/// rotation is frame-indifferent.
#[derive(Clone, Copy, Debug, Default)]
pub struct RotateStrict;

impl Tangential for RotateStrict {
    const HAS_HISTORY: bool = true;
    #[inline(always)]
    fn force(&self, xi: &mut DVec3, n: DVec3, vt: DVec3, kt: f64, gt: f64, fn_abs: f64, mu: f64, dt: f64) -> DVec3 {
        let old2 = xi.length_squared();
        if old2 > 0.0 {
            let p = *xi - xi.dot(n) * n;
            let p2 = p.length_squared();
            *xi = if p2 > 0.0 { p * (old2 / p2).sqrt() } else { DVec3::ZERO };
        }
        *xi += vt * dt;
        let trial = -kt * *xi - gt * vt;
        let cap = mu * fn_abs;
        let t2 = trial.length_squared();
        if t2 > cap * cap {
            let ft = trial * (cap / t2.sqrt());
            *xi = if kt > 0.0 { -(ft + gt * vt) / kt } else { DVec3::ZERO };
            ft
        } else {
            trial
        }
    }
}

/// LIGGGHTS `tangential history` (src/tangential_model_history.h), exactly:
/// xi += v_t dt, then its normal component is removed (projection); F_t = -k_t xi; if
/// k_t |xi| > mu |F_n| the force is scaled to mu |F_n|, xi = -F_t/k_t and no damping is added,
/// otherwise F_t -= gamma_t v_t. The test looks at the spring part only, so in sticking steps the
/// total can exceed mu |F_n|.
///
/// The stretch's lifetime is LIGGGHTS 3.8.0's too (found in validation case (e), difference 11 of
/// docs/validation.md): when two spheres part, the stretch is *not* reset; it stays with the pair
/// while the pair stays in the neighbour list, so a pair that touches again before the next
/// rebuild starts from its old stretch (projected into the new tangent plane). At a rebuild
/// (`fix contacthistory`'s `pre_exchange`) only pairs that overlap at the rebuild's positions
/// keep theirs (`NeighborList::build`; "touching at the last force evaluation" instead parts from
/// LIGGGHTS at step 377 of case (e)). The result depends on the skin and on when the list happens to be
/// rebuilt, a numerical accident rather than physics, which is why granalign's own part
/// ([`RotateStrict`]) resets the stretch at separation.
///
/// `OUTLIVES` selects the lifetime: `true` is LIGGGHTS's ([`ProjectLiggghts`]), `false` resets the
/// stretch at separation like every other part ([`ProjectReset`]: LIGGGHTS's force law with a
/// physical history, and the negative control of validation case (e)).
#[derive(Clone, Copy, Debug, Default)]
pub struct Project<const OUTLIVES: bool>;

/// LIGGGHTS 3.8.0's `tangential history`, stretch lifetime included.
pub type ProjectLiggghts = Project<true>;
/// LIGGGHTS's projection and Coulomb test with the stretch reset when the spheres part.
pub type ProjectReset = Project<false>;

impl<const OUTLIVES: bool> Tangential for Project<OUTLIVES> {
    const HAS_HISTORY: bool = true;
    const HISTORY_OUTLIVES_CONTACT: bool = OUTLIVES;
    #[inline(always)]
    fn force(&self, xi: &mut DVec3, n: DVec3, vt: DVec3, kt: f64, gt: f64, fn_abs: f64, mu: f64, dt: f64) -> DVec3 {
        if dt != 0.0 {
            *xi += vt * dt;
            let r = xi.dot(n);
            *xi -= r * n;
        }
        let shrmag = xi.length();
        let mut ft = -kt * *xi;
        let f_shear = kt * shrmag;
        let f_friction = mu * fn_abs;
        if f_shear > f_friction {
            if shrmag != 0.0 {
                ft *= f_friction / f_shear;
                *xi = -ft / kt;
            } else {
                ft = DVec3::ZERO;
            }
        } else {
            ft -= gt * vt;
        }
        ft
    }
}

/// No tangential force at all (mu = 0): no history is kept.
#[derive(Clone, Copy, Debug, Default)]
pub struct Frictionless;

impl Tangential for Frictionless {
    const HAS_HISTORY: bool = false;
    #[inline(always)]
    fn force(&self, _xi: &mut DVec3, _n: DVec3, _vt: DVec3, _kt: f64, _gt: f64, _fn: f64, _mu: f64, _dt: f64) -> DVec3 {
        DVec3::ZERO
    }
}
