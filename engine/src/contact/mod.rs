//! Sphere-sphere contacts: the law, composed of parts, and the force kernel.
//!
//! A law is a [`Stiffness`] (normal spring and damping coefficients, and the tangential ones) and
//! a [`Tangential`] part (how the stretch is carried and capped), plus the friction coefficient
//! and the treatment of the tensile tail. [`LawSpec`] names one at set-up; [`LawSpec::kernel`]
//! turns it, with the boundary kind, into one monomorphised [`ForceKernel`], so a scene pays only
//! for the parts it uses and the contact loop has no branch on configuration.
//!
//! Geometry of a pair (i, j), both spheres of different grains:
//!   d = x_i - x_j (minimum image), e_n = d/|d|, delta = r_i + r_j - |d| (m, > 0 when touching),
//!   R* = r_i r_j/(r_i + r_j), m* = m_i m_j/(m_i + m_j) with the contact masses,
//!   lever arms c_i = r_i - delta/2, c_j = r_j - delta/2 (LIGGGHTS's, src/surface_model_default.h),
//!   v_r = v_i - v_j, v_n = v_r.e_n, v_t = v_r - v_n e_n - (c_i w_i + c_j w_j) x e_n.
//! Force on i: F = F_n e_n + F_t, on j: -F; torques -c_i e_n x F_t on i and -c_j e_n x F_t on j.
pub mod stiffness;
pub mod tangential;

pub use stiffness::{Coefficients, LiggghtsHertz, LiggghtsHertzStiffness, PaperHertz, PaperHertzUndamped, Stiffness};
pub use tangential::{Frictionless, Project, ProjectLiggghts, ProjectReset, RotateStrict, Tangential};

use crate::domain::{Boundary, BoundaryKind};
use crate::neighbor::NeighborList;
use crate::state::Spheres;
use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The coefficient law of a scene.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum StiffnessSpec {
    Paper(PaperHertz),
    LiggghtsHertz(LiggghtsHertz),
    LiggghtsHertzStiffness(LiggghtsHertzStiffness),
}

/// How the tangential stretch is carried.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum TangentialSpec {
    /// Rigid rotation into the new tangent plane, strict Coulomb cap (default of the paper law).
    Rotate,
    /// LIGGGHTS's projection and spring-only Coulomb test, and its stretch lifetime (kept after
    /// separation until the next list rebuild).
    Project,
    /// LIGGGHTS's projection and Coulomb test, stretch reset at separation.
    ProjectReset,
}

/// A complete contact law.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LawSpec {
    pub stiffness: StiffnessSpec,
    pub tangential: TangentialSpec,
    /// Coulomb friction coefficient (dimensionless). 0 selects the frictionless part (no history).
    pub mu: f64,
    /// Clip the normal force at zero (no attraction from the damping term as the pair separates).
    /// The paper's law is repulsive only; LIGGGHTS clips only with `limitForce on`.
    pub clip_tensile: bool,
}

impl Default for LawSpec {
    fn default() -> Self {
        Self { stiffness: StiffnessSpec::Paper(PaperHertz::default()), tangential: TangentialSpec::Rotate, mu: 0.5, clip_tensile: true }
    }
}

impl LawSpec {
    /// Hertz prefactor K of F = K delta^(3/2) for a pair of reduced radius R* (N m^-3/2).
    pub fn hertz_prefactor(&self, rstar: f64) -> f64 {
        match self.stiffness {
            StiffnessSpec::Paper(s) => s.hertz_prefactor(rstar),
            StiffnessSpec::LiggghtsHertz(s) => s.hertz_prefactor(rstar),
            StiffnessSpec::LiggghtsHertzStiffness(s) => s.hertz_prefactor(rstar),
        }
    }

    /// The one `match` that picks the specialised kernel for this law and boundary; the paper law
    /// with gamma_n = gamma_t = 0 gets the undamped stiffness ([`PaperHertzUndamped`]).
    pub fn kernel(&self, boundary: BoundaryKind) -> Box<dyn ForceKernel> {
        self.kernel_with(boundary, false)
    }

    /// As [`LawSpec::kernel`]; `keep_damping_terms` keeps the damped paper stiffness even when
    /// gamma_n = gamma_t = 0 (for the test and the benchmark of that skip).
    pub fn kernel_with(&self, boundary: BoundaryKind, keep_damping_terms: bool) -> Box<dyn ForceKernel> {
        fn with_boundary<S: Stiffness, T: Tangential>(s: S, t: T, law: &LawSpec, b: BoundaryKind) -> Box<dyn ForceKernel> {
            let (mu, clip) = (law.mu, law.clip_tensile);
            match b {
                BoundaryKind::Open(b) => Box::new(Kernel { s, t, b, mu, clip }),
                BoundaryKind::PeriodicXY(b) => Box::new(Kernel { s, t, b, mu, clip }),
                BoundaryKind::General(b) => Box::new(Kernel { s, t, b, mu, clip }),
            }
        }
        fn with_tangential<S: Stiffness>(s: S, law: &LawSpec, b: BoundaryKind) -> Box<dyn ForceKernel> {
            if law.mu == 0.0 {
                return with_boundary(s, Frictionless, law, b);
            }
            match law.tangential {
                TangentialSpec::Rotate => with_boundary(s, RotateStrict, law, b),
                TangentialSpec::Project => with_boundary(s, ProjectLiggghts::default(), law, b),
                TangentialSpec::ProjectReset => with_boundary(s, ProjectReset::default(), law, b),
            }
        }
        match self.stiffness {
            StiffnessSpec::Paper(s) if s.gamma_n == 0.0 && s.gamma_t == 0.0 && !keep_damping_terms => with_tangential(PaperHertzUndamped { kn: s.kn, kt: s.kt }, self, boundary),
            StiffnessSpec::Paper(s) => with_tangential(s, self, boundary),
            StiffnessSpec::LiggghtsHertz(s) => with_tangential(s, self, boundary),
            StiffnessSpec::LiggghtsHertzStiffness(s) => with_tangential(s, self, boundary),
        }
    }
}

/// Per-pair results of one force evaluation, aligned with the neighbour list's pairs (zeros for
/// pairs that are apart).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PairForces {
    /// Force on sphere i (N); sphere j gets the opposite.
    pub f: Vec<DVec3>,
    /// e_n x F_t (N): the torque on i is -c_i e_n x F_t and on j -c_j e_n x F_t, with the lever
    /// arms c = r - delta/2 recomputed where they are summed.
    pub tor: Vec<DVec3>,
    /// Overlap (m), 0 when apart.
    pub delta: Vec<f64>,
}

impl PairForces {
    /// Resize to `n` pairs, growing by exactly what is needed (these are the largest per-pair
    /// arrays; amortised doubling would leave up to half of them unused).
    pub fn resize(&mut self, n: usize) {
        if n > self.f.capacity() {
            self.f.reserve_exact(n - self.f.len());
            self.tor.reserve_exact(n - self.tor.len());
            self.delta.reserve_exact(n - self.delta.len());
        }
        self.f.resize(n, DVec3::ZERO);
        self.tor.resize(n, DVec3::ZERO);
        self.delta.resize(n, 0.0);
    }
}

/// What the force kernel reads of the spheres: centre, velocity, spin, radius, contact mass.
#[derive(Clone, Copy)]
pub struct SphereKin<'a> {
    pub x: &'a [DVec3],
    pub v: &'a [DVec3],
    pub w: &'a [DVec3],
    pub r: &'a [f64],
    pub m: &'a [f64],
}

impl<'a> SphereKin<'a> {
    pub fn of(sp: &'a Spheres) -> Self {
        Self { x: &sp.x, v: &sp.v, w: &sp.w, r: &sp.radius, m: &sp.contact_mass }
    }
}

/// The listed pairs a kernel reads: sphere indices and image counts, all pairs.
#[derive(Clone, Copy)]
pub struct PairIndex<'a> {
    pub i: &'a [u32],
    pub j: &'a [u32],
    pub shift: &'a [[i8; 3]],
}

/// What a kernel writes for the pairs `base..base + f.len()`: force, e_n x F_t, overlap, and the
/// tangential stretch it advances.
pub struct PairOut<'a> {
    pub base: usize,
    pub f: &'a mut [DVec3],
    pub tor: &'a mut [DVec3],
    pub delta: &'a mut [f64],
    pub xi: &'a mut [DVec3],
}

/// A specialised force loop. `compute` evaluates every listed pair, advancing the tangential
/// stretch by `dt` (0 for a set-up evaluation that must leave it unchanged); `compute_pairs`
/// evaluates the pairs of one [`PairOut`] (the loop body of `compute`, for a team's share).
pub trait ForceKernel: Send + Sync {
    fn compute(&self, spheres: &Spheres, list: &mut NeighborList, out: &mut PairForces, dt: f64) {
        let n = list.i.len();
        out.resize(n);
        assert_eq!(list.shift.len(), n, "neighbour list without image counts");
        let kin = SphereKin::of(spheres);
        let idx = PairIndex { i: &list.i, j: &list.j, shift: &list.shift };
        out.f
            .par_chunks_mut(CHUNK)
            .zip(out.tor.par_chunks_mut(CHUNK))
            .zip(out.delta.par_chunks_mut(CHUNK))
            .zip(list.xi.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, (((f, tor), delta), xi))| self.compute_pairs(&kin, idx, PairOut { base: c * CHUNK, f, tor, delta, xi }, dt));
    }
    fn compute_pairs(&self, kin: &SphereKin, idx: PairIndex, out: PairOut, dt: f64);
    /// Whether this kernel keeps tangential history.
    fn has_history(&self) -> bool;
    /// Whether this kernel evaluates damping terms.
    fn damped(&self) -> bool;
}

struct Kernel<S, T, B> {
    s: S,
    t: T,
    b: B,
    mu: f64,
    clip: bool,
}

/// Pairs per rayon task: large enough to amortise scheduling, small enough to balance 2 cores.
const CHUNK: usize = 1024;

impl<S: Stiffness, T: Tangential, B: Boundary> ForceKernel for Kernel<S, T, B> {
    fn has_history(&self) -> bool {
        T::HAS_HISTORY
    }
    fn damped(&self) -> bool {
        S::DAMPED
    }
    fn compute_pairs(&self, kin: &SphereKin, idx: PairIndex, out: PairOut, dt: f64) {
        let SphereKin { x, v, w, r, m } = *kin;
        let PairOut { base, f, tor: tq, delta: dl, xi } = out;
        let n = f.len();
        let (li, lj, sh) = (&idx.i[base..base + n], &idx.j[base..base + n], &idx.shift[base..base + n]);
        let (tq, dl, xi) = (&mut tq[..n], &mut dl[..n], &mut xi[..n]);
        for k in 0..n {
            let (i, j) = (li[k] as usize, lj[k] as usize);
            let d = if B::PERIODIC { self.b.shifted(x[i] - x[j], sh[k]) } else { x[i] - x[j] };
            let rsum = r[i] + r[j];
            let d2 = d.length_squared();
            if d2 >= rsum * rsum {
                // Apart: the stretch is reset (or, for a part whose history outlives the
                // contact, left for the next list rebuild to drop if still apart there).
                if T::HAS_HISTORY && !T::HISTORY_OUTLIVES_CONTACT {
                    xi[k] = DVec3::ZERO;
                }
                f[k] = DVec3::ZERO;
                tq[k] = DVec3::ZERO;
                dl[k] = 0.0;
                continue;
            }
            // The stored image counts give the minimum image of every pair that can touch.
            debug_assert!(d == self.b.image(x[i] - x[j]), "pair ({i}, {j}): stale image counts");
            let dist = d2.sqrt();
            let en = d / dist;
            let delta = rsum - dist;
            let rstar = r[i] * r[j] / rsum;
            let mstar = if S::USES_MSTAR { m[i] * m[j] / (m[i] + m[j]) } else { 0.0 };
            let mstar = if S::USES_MSTAR && !mstar.is_finite() { m[i].min(m[j]) } else { mstar };
            // Lever arms to the contact point (the same expression is used in `gather`).
            let ci = r[i] - 0.5 * delta;
            let cj = r[j] - 0.5 * delta;
            let vr = v[i] - v[j];
            let vn = vr.dot(en);
            let vt = vr - vn * en - (ci * w[i] + cj * w[j]).cross(en);
            let c = self.s.coefficients(delta, rstar, mstar);
            let mut fnorm = if S::DAMPED { c.kn * delta - c.gn * vn } else { c.kn * delta };
            if self.clip {
                fnorm = fnorm.max(0.0);
            }
            let ft = self.t.force(&mut xi[k], en, vt, c.kt, c.gt, fnorm.abs(), self.mu, dt);
            f[k] = fnorm * en + ft;
            tq[k] = en.cross(ft);
            dl[k] = delta;
        }
    }
}

/// Sum the pair results into per-sphere forces and torques, each sphere in a fixed order (its
/// incident pairs as listed), so the result does not depend on the thread count. The torque on
/// sphere s from pair p is -c_s (e_n x F_t) with c_s = r_s - delta_p/2, the lever arm of the kernel.
pub fn gather(list: &NeighborList, pf: &PairForces, radius: &[f64], f: &mut [DVec3], t: &mut [DVec3]) {
    let (inc_start, inc) = list.incidence();
    let pairs = PairResults { f: &pf.f, tor: &pf.tor, delta: &pf.delta };
    f.par_chunks_mut(GATHER_CHUNK).zip(t.par_chunks_mut(GATHER_CHUNK)).enumerate().for_each(|(c, (fs, ts))| gather_spheres(inc_start, inc, pairs, radius, c * GATHER_CHUNK, fs, ts));
}

/// What the gather reads of the pairs (see [`PairForces`]).
#[derive(Clone, Copy)]
pub struct PairResults<'a> {
    pub f: &'a [DVec3],
    pub tor: &'a [DVec3],
    pub delta: &'a [f64],
}

/// Spheres per rayon task of the gather.
const GATHER_CHUNK: usize = 256;

/// [`gather`] for the spheres `s0..s0 + f.len()` (`f`, `t` hold exactly those spheres), given
/// the list's incidence rows ([`NeighborList::incidence`]).
pub fn gather_spheres(inc_start: &[u32], inc: &[u32], pf: PairResults, radius: &[f64], s0: usize, f: &mut [DVec3], t: &mut [DVec3]) {
    if inc_start.is_empty() {
        f.fill(DVec3::ZERO);
        t.fill(DVec3::ZERO);
        return;
    }
    for (k, (fs, ts)) in f.iter_mut().zip(t.iter_mut()).enumerate() {
        let s = s0 + k;
        let mut fa = DVec3::ZERO;
        let mut ta = DVec3::ZERO;
        for &e in &inc[inc_start[s] as usize..inc_start[s + 1] as usize] {
            let p = (e >> 1) as usize;
            // Pairs that are apart hold zeros: adding them keeps the loop free of
            // data-dependent branches.
            let c = radius[s] - 0.5 * pf.delta[p];
            if e & 1 == 0 {
                fa += pf.f[p];
            } else {
                fa -= pf.f[p];
            }
            ta += -c * pf.tor[p];
        }
        *fs = fa;
        *ts = ta;
    }
}
