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

/// First half kick and drift of the free spheres (indices in `free`).
pub fn free_first_half(sp: &mut Spheres, free: &[u32], dt: f64, gravity: DVec3) {
    for &s in free {
        let s = s as usize;
        let m = sp.mass[s];
        let inertia = 0.4 * m * sp.radius[s] * sp.radius[s];
        sp.v[s] += 0.5 * dt * (sp.f[s] / m + gravity);
        sp.w[s] += 0.5 * dt * sp.t[s] / inertia;
        sp.x[s] += dt * sp.v[s];
    }
}

/// Second half kick of the free spheres.
pub fn free_second_half(sp: &mut Spheres, free: &[u32], dt: f64, gravity: DVec3) {
    for &s in free {
        let s = s as usize;
        let m = sp.mass[s];
        let inertia = 0.4 * m * sp.radius[s] * sp.radius[s];
        sp.v[s] += 0.5 * dt * (sp.f[s] / m + gravity);
        sp.w[s] += 0.5 * dt * sp.t[s] / inertia;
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
#[inline]
fn principal_rotation(q: DQuat, lb: DVec3, inertia: DVec3, k: usize, h: f64) -> (DQuat, DVec3) {
    let theta = lb[k] / inertia[k] * h;
    let (s, c) = theta.sin_cos();
    let (a, b) = ((k + 1) % 3, (k + 2) % 3);
    let mut out = lb;
    out[a] = c * lb[a] + s * lb[b];
    out[b] = -s * lb[a] + c * lb[b];
    let axis = [DVec3::X, DVec3::Y, DVec3::Z][k];
    (q * DQuat::from_axis_angle(axis, theta), out)
}

/// One NO_SQUISH free-rotor step of length h: the new orientation.
pub fn no_squish(q: DQuat, inertia: DVec3, l: DVec3, h: f64) -> DQuat {
    let mut lb = q.inverse() * l;
    let mut q = q;
    for (k, f) in [(2usize, 0.5), (1, 0.5), (0, 1.0), (1, 0.5), (2, 0.5)] {
        (q, lb) = principal_rotation(q, lb, inertia, k, f * h);
    }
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

/// First half kick, drift and rotation of every body; `w` gets the spin the contacts will see.
pub fn bodies_first_half(b: &mut Bodies, dt: f64, gravity: DVec3, scheme: RotationScheme) {
    let n = b.len();
    let (x, v, q, l, w) = (&mut b.x, &mut b.v, &mut b.q, &mut b.l, &mut b.w);
    let (f, t, m, inertia) = (&b.f, &b.t, &b.mass, &b.inertia);
    (0..n).for_each(|k| {
        v[k] += 0.5 * dt * (f[k] / m[k] + gravity);
        x[k] += dt * v[k];
        l[k] += 0.5 * dt * t[k];
        match scheme {
            RotationScheme::NoSquish => {
                q[k] = no_squish(q[k], inertia[k], l[k], dt);
                w[k] = spin_from_momentum(q[k], inertia[k], l[k]);
            }
            RotationScheme::Liggghts => {
                let (qn, wh) = liggghts_richardson(q[k], inertia[k], l[k], dt);
                q[k] = qn;
                w[k] = wh;
            }
        }
    });
}

/// Place each clump sphere from its body: x = x_b + R d, v = v_b + w x (R d), spin w.
pub fn place_body_spheres(b: &Bodies, sp: &mut Spheres) {
    let (x, v, w) = (&mut sp.x, &mut sp.v, &mut sp.w);
    let offset = &sp.offset;
    for k in 0..b.len() {
        let (first, count) = (b.first[k] as usize, b.count[k] as usize);
        for s in first..first + count {
            let r = b.q[k] * offset[s];
            x[s] = b.x[k] + r;
            v[s] = b.v[k] + b.w[k].cross(r);
            w[s] = b.w[k];
        }
    }
}

/// Sum sphere forces and torques into their bodies, in sphere order: F = sum f_s,
/// T = sum (x_s - x_b) x f_s + t_s.
pub fn sum_body_forces(b: &mut Bodies, sp: &Spheres) {
    let (bf, bt) = (&mut b.f, &mut b.t);
    bf.par_iter_mut().zip(bt.par_iter_mut()).enumerate().for_each(|(k, (fk, tk))| {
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
    for k in 0..b.len() {
        b.v[k] += 0.5 * dt * (b.f[k] / b.mass[k] + gravity);
        b.l[k] += 0.5 * dt * b.t[k];
        b.w[k] = spin_from_momentum(b.q[k], b.inertia[k], b.l[k]);
        let (first, count) = (b.first[k] as usize, b.count[k] as usize);
        for s in first..first + count {
            let r = b.q[k] * sp.offset[s];
            sp.v[s] = b.v[k] + b.w[k].cross(r);
            sp.w[s] = b.w[k];
        }
    }
}
