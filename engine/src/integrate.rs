//! Time integration: velocity Verlet for translation, two rotation schemes for clumps.
//!
//! Translation (free spheres, body centres of mass), step dt (s):
//!   v += (dt/2) F/m;  x += dt v;  [forces];  v += (dt/2) F/m
//! Free-sphere spin the same way with I = (2/5) m r^2.
//!
//! Clump rotation integrates the space-frame angular momentum L (kg m^2/s) with the same half
//! kicks, L += (dt/2) T, so with no torque L is conserved to the last bit. The orientation q is
//! advanced between the kicks by one of:
//!
//! * [`RotationScheme::NoSquish`] (default): the free-rotor flow split into exact rotations about
//!   the principal axes, T3(dt/2) T2(dt/2) T1(dt) T2(dt/2) T3(dt/2) (Dullweber, Leimkuhler &
//!   McLachlan 1997; Miller et al. 2002 "NO_SQUISH"). Each sub-flow of T_k = L_k^2/(2 I_k) turns
//!   the body about principal axis k by theta = (L_k/I_k) h and turns the body-frame momentum by
//!   -theta, so the space-frame L is untouched; the composition is symplectic and time
//!   reversible, so the kinetic energy error stays bounded, O(dt^2), with no drift, and the
//!   intermediate-axis instability (Dzhanibekov flips) is reproduced.
//! * [`RotationScheme::Liggghts`]: LIGGGHTS's `fix multisphere` step (src/multisphere.cpp): a
//!   Richardson iteration for dq/dt = 1/2 (0, w) (x) q with the spin re-derived at the half step.
//!   Not symplectic: its energy drifts slowly. Kept to reproduce LIGGGHTS number by number; the
//!   contact forces then see the mid-rotation spin w_h, as LIGGGHTS's do.
use crate::state::{spin_from_momentum, Bodies, Spheres};
use glam::{DQuat, DVec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum RotationScheme {
    #[default]
    NoSquish,
    Liggghts,
}

/// Half kick of free sphere `s`: v += (dt/2)(F/m + g), w += (dt/2) T/I with I = (2/5) m r^2.
#[inline]
fn half_kick_sphere(sp: &mut Spheres, s: usize, dt: f64, gravity: DVec3) {
    let m = sp.mass[s];
    let inertia = 0.4 * m * sp.radius[s] * sp.radius[s];
    sp.v[s] += 0.5 * dt * (sp.f[s] / m + gravity);
    sp.w[s] += 0.5 * dt * sp.t[s] / inertia;
}

/// First half kick and drift of the free spheres (indices in `free`).
pub fn free_first_half(sp: &mut Spheres, free: &[u32], dt: f64, gravity: DVec3) {
    for &s in free {
        let s = s as usize;
        half_kick_sphere(sp, s, dt, gravity);
        sp.x[s] += dt * sp.v[s];
    }
}

/// Second half kick of the free spheres.
pub fn free_second_half(sp: &mut Spheres, free: &[u32], dt: f64, gravity: DVec3) {
    for &s in free {
        half_kick_sphere(sp, s as usize, dt, gravity);
    }
}

/// Drift of the prescribed spheres at their imposed velocity.
pub fn prescribed_drift(sp: &mut Spheres, prescribed: &[u32], dt: f64) {
    for &s in prescribed {
        let s = s as usize;
        sp.x[s] += dt * sp.v[s];
    }
}

/// Exact rotation of a free rotor about principal axis `k` for time `h`: returns the new
/// orientation and body-frame momentum.
///
/// One `sin_cos`, of the half angle: the quaternion factor needs (sin, cos)(theta/2) and the
/// momentum rotation gets sin theta = 2 s c and cos theta = 1 - 2 s^2 from it (within an ulp of
/// the library values; half the trigonometric calls of a NO_SQUISH step). The product with the
/// axis quaternion skips its three zero components.
/// `K` is a constant so the component selections fold away.
#[inline(always)]
fn principal_rotation<const K: usize>(q: DQuat, lb: DVec3, inertia: DVec3, h: f64) -> (DQuat, DVec3) {
    let k = K;
    let theta = lb[k] / inertia[k] * h;
    let (sh, ch) = (0.5 * theta).sin_cos();
    let s = 2.0 * sh * ch;
    let c = 1.0 - 2.0 * sh * sh;
    let (a, b) = ((k + 1) % 3, (k + 2) % 3);
    let mut out = lb;
    out[a] = c * lb[a] + s * lb[b];
    out[b] = -s * lb[a] + c * lb[b];
    // q * (sh e_k, ch): the Hamilton product with a quaternion whose other vector parts are 0.
    let (qv, qw) = (DVec3::new(q.x, q.y, q.z), q.w);
    let mut v = qv * ch;
    v[k] += qw * sh;
    // + qv x (sh e_k)
    v[a] += qv[b] * sh;
    v[b] -= qv[a] * sh;
    let w = qw * ch - qv[k] * sh;
    (DQuat::from_xyzw(v.x, v.y, v.z, w), out)
}

/// One NO_SQUISH free-rotor step of length h: the new orientation.
pub fn no_squish(q: DQuat, inertia: DVec3, l: DVec3, h: f64) -> DQuat {
    let lb = q.inverse() * l;
    let (q, lb) = principal_rotation::<2>(q, lb, inertia, 0.5 * h);
    let (q, lb) = principal_rotation::<1>(q, lb, inertia, 0.5 * h);
    let (q, lb) = principal_rotation::<0>(q, lb, inertia, h);
    let (q, lb) = principal_rotation::<1>(q, lb, inertia, 0.5 * h);
    let (q, _) = principal_rotation::<2>(q, lb, inertia, 0.5 * h);
    q.normalize()
}

#[inline]
fn omega_times(w: DVec3, q: DQuat) -> DQuat {
    DQuat::from_xyzw(w.x, w.y, w.z, 0.0) * q
}

#[inline]
fn add_scaled(q: DQuat, s: f64, d: DQuat) -> DQuat {
    DQuat::from_xyzw(q.x + s * d.x, q.y + s * d.y, q.z + s * d.z, q.w + s * d.w)
}

/// LIGGGHTS's Richardson quaternion step; returns (q_new, w_h), w_h the mid-rotation spin.
pub fn liggghts_richardson(q: DQuat, inertia: DVec3, l: DVec3, dt: f64) -> (DQuat, DVec3) {
    let w0 = spin_from_momentum(q, inertia, l);
    let q_full = add_scaled(q, 0.5 * dt, omega_times(w0, q)).normalize();
    let q_h = add_scaled(q, 0.25 * dt, omega_times(w0, q)).normalize();
    let w_h = spin_from_momentum(q_h, inertia, l);
    let q_h = add_scaled(q_h, 0.25 * dt, omega_times(w_h, q_h)).normalize();
    let q_new = DQuat::from_xyzw(2.0 * q_h.x - q_full.x, 2.0 * q_h.y - q_full.y, 2.0 * q_h.z - q_full.z, 2.0 * q_h.w - q_full.w).normalize();
    (q_new, w_h)
}

/// Bodies per rayon task in the body loops (below this a loop runs on one thread: a dispatch
/// costs about as much as integrating a few hundred bodies).
const BODY_CHUNK: usize = 256;

/// First half kick, drift and rotation of every body; `w` gets the spin the contacts will see.
/// Each body on its own, so the result does not depend on the thread count.
pub fn bodies_first_half(b: &mut Bodies, dt: f64, gravity: DVec3, scheme: RotationScheme) {
    let (f, t, m, inertia) = (&b.f, &b.t, &b.mass, &b.inertia);
    b.x.par_iter_mut()
        .zip(b.v.par_iter_mut())
        .zip(b.q.par_iter_mut())
        .zip(b.l.par_iter_mut())
        .zip(b.w.par_iter_mut())
        .enumerate()
        .with_min_len(BODY_CHUNK)
        .for_each(|(k, ((((x, v), q), l), w))| {
            *v += 0.5 * dt * (f[k] / m[k] + gravity);
            *x += dt * *v;
            *l += 0.5 * dt * t[k];
            match scheme {
                RotationScheme::NoSquish => {
                    *q = no_squish(*q, inertia[k], *l, dt);
                    *w = spin_from_momentum(*q, inertia[k], *l);
                }
                RotationScheme::Liggghts => {
                    let (qn, wh) = liggghts_richardson(*q, inertia[k], *l, dt);
                    *q = qn;
                    *w = wh;
                }
            }
        });
}

/// Raw access to a sphere array for the body loops, where each body writes only its own
/// spheres `first..first + count` (disjoint ranges, one grain each).
#[derive(Clone, Copy)]
struct Disjoint(*mut DVec3);
unsafe impl Send for Disjoint {}
unsafe impl Sync for Disjoint {}
impl Disjoint {
    /// # Safety
    /// No two threads may write the same index; `s` must be in bounds.
    #[inline(always)]
    unsafe fn set(self, s: usize, value: DVec3) {
        *self.0.add(s) = value;
    }
}

/// Check once per call that the bodies' sphere ranges lie in bounds and do not overlap (they
/// are laid out contiguously, in body order, by `Simulation::add_clump`).
fn check_ranges(b: &Bodies, n: usize) {
    let mut end = 0usize;
    for k in 0..b.len() {
        let (first, count) = (b.first[k] as usize, b.count[k] as usize);
        assert!(first >= end && first + count <= n, "body {k}: sphere range {first}..{} overlaps another body or is out of bounds", first + count);
        end = first + count;
    }
}

/// Place each clump sphere from its body: x = x_b + R d, v = v_b + w x (R d), spin w.
pub fn place_body_spheres(b: &Bodies, sp: &mut Spheres) {
    check_ranges(b, sp.len());
    let (x, v, w) = (Disjoint(sp.x.as_mut_ptr()), Disjoint(sp.v.as_mut_ptr()), Disjoint(sp.w.as_mut_ptr()));
    let offset = &sp.offset;
    (0..b.len()).into_par_iter().with_min_len(BODY_CHUNK).for_each(|k| {
        let (first, count) = (b.first[k] as usize, b.count[k] as usize);
        let (q, xb, vb, wb) = (b.q[k], b.x[k], b.v[k], b.w[k]);
        for s in first..first + count {
            let r = q * offset[s];
            // SAFETY: body k alone writes first..first + count (check_ranges).
            unsafe {
                x.set(s, xb + r);
                v.set(s, vb + wb.cross(r));
                w.set(s, wb);
            }
        }
    });
}

/// Sum sphere forces and torques into their bodies, in sphere order: F = sum f_s,
/// T = sum (x_s - x_b) x f_s + t_s.
pub fn sum_body_forces(b: &mut Bodies, sp: &Spheres) {
    let (bf, bt) = (&mut b.f, &mut b.t);
    bf.par_iter_mut().zip(bt.par_iter_mut()).enumerate().with_min_len(BODY_CHUNK).for_each(|(k, (fk, tk))| {
        let (first, count) = (b.first[k] as usize, b.count[k] as usize);
        let mut fa = DVec3::ZERO;
        let mut ta = DVec3::ZERO;
        for s in first..first + count {
            fa += sp.f[s];
            ta += (sp.x[s] - b.x[k]).cross(sp.f[s]) + sp.t[s];
        }
        *fk = fa;
        *tk = ta;
    });
}

/// Second half kick of every body, and the spin and sphere velocities at the end of the step.
pub fn bodies_second_half(b: &mut Bodies, sp: &mut Spheres, dt: f64, gravity: DVec3) {
    check_ranges(b, sp.len());
    let (v, w) = (Disjoint(sp.v.as_mut_ptr()), Disjoint(sp.w.as_mut_ptr()));
    let offset = &sp.offset;
    let (f, t, m, q, inertia, first, count) = (&b.f, &b.t, &b.mass, &b.q, &b.inertia, &b.first, &b.count);
    b.v.par_iter_mut().zip(b.l.par_iter_mut()).zip(b.w.par_iter_mut()).enumerate().with_min_len(BODY_CHUNK).for_each(|(k, ((bv, bl), bw))| {
        *bv += 0.5 * dt * (f[k] / m[k] + gravity);
        *bl += 0.5 * dt * t[k];
        *bw = spin_from_momentum(q[k], inertia[k], *bl);
        let (s0, n) = (first[k] as usize, count[k] as usize);
        for s in s0..s0 + n {
            let r = q[k] * offset[s];
            // SAFETY: body k alone writes s0..s0 + n (check_ranges).
            unsafe {
                v.set(s, *bv + bw.cross(r));
                w.set(s, *bw);
            }
        }
    });
}
