//! The simulation box: extents and periodicity, and the minimum-image convention.
//!
//! A periodic direction wraps positions into `[lo, hi)` and measures pair separations by the
//! minimum image, `d - L round(d / L)`, which is exact as long as the box is longer than twice the
//! largest interaction range in that direction (checked when a neighbour list is built).
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Axis-aligned box, lengths in metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Domain {
    pub lo: DVec3,
    pub hi: DVec3,
    pub periodic: [bool; 3],
}

impl Domain {
    pub fn new(lo: DVec3, hi: DVec3, periodic: [bool; 3]) -> Self {
        Self { lo, hi, periodic }
    }
    pub fn length(&self) -> DVec3 {
        self.hi - self.lo
    }
    /// The boundary kind used by the force kernels, chosen once at set-up.
    pub fn boundary(&self) -> BoundaryKind {
        let l = self.length();
        match self.periodic {
            [false, false, false] => BoundaryKind::Open(Open),
            [true, true, false] => BoundaryKind::PeriodicXY(PeriodicXY { lx: l.x, ly: l.y, inv_lx: 1.0 / l.x, inv_ly: 1.0 / l.y }),
            p => BoundaryKind::General(General {
                l,
                inv_l: DVec3::ONE / l,
                mask: DVec3::new(p[0] as u8 as f64, p[1] as u8 as f64, p[2] as u8 as f64),
            }),
        }
    }
    /// Wrap a position into the box along the periodic directions.
    pub fn wrap(&self, x: DVec3) -> DVec3 {
        let (l, lo) = (self.length().to_array(), self.lo.to_array());
        let mut y = x.to_array();
        for k in 0..3 {
            if self.periodic[k] {
                let s = floor_exact((y[k] - lo[k]) / l[k]);
                y[k] -= s * l[k];
            }
        }
        DVec3::from_array(y)
    }
}

/// How a pair separation is mapped to its minimum image. Implemented by zero-sized or tiny types
/// so the force loop is specialised per boundary kind and has no per-contact branch on it.
pub trait Boundary: Copy + Send + Sync + 'static {
    /// Whether any direction is periodic (if not, the kernel never reads image counts).
    const PERIODIC: bool;
    fn image(&self, d: DVec3) -> DVec3;
    /// The image `d - n L` for counts `n` found by [`image_counts`] when the pair was listed:
    /// bit for bit `image(d)` for every pair that can touch before the next rebuild (see
    /// `neighbor`), without the rounding.
    fn shifted(&self, d: DVec3, n: [i8; 3]) -> DVec3;
    /// [`image_counts`] of `d` for this boundary, bit for bit (the list build's, per pair).
    fn counts(&self, d: DVec3) -> [i8; 3];
}

/// The image counts `round(d / L)` along the periodic directions of `domain` (0 elsewhere).
pub fn image_counts(domain: &Domain, d: DVec3) -> [i8; 3] {
    let l = domain.length();
    let mut n = [0i8; 3];
    for k in 0..3 {
        if domain.periodic[k] {
            n[k] = round_image(d[k] * (1.0 / l[k])) as i8;
        }
    }
    n
}

/// `t.round()` (half away from zero, signed zero kept) for the image counts of a minimum image,
/// bit for bit, without the library call that `f64::round` is on the x86-64 baseline target (it
/// was about 9% of a shear-cell step). Separations of wrapped positions give |t| < 2.5; beyond,
/// and for NaN, it falls back to `round`.
#[inline(always)]
pub fn round_image(t: f64) -> f64 {
    // Branch-free: round half to even by the 2^52 trick, then ties moved away from zero.
    const BIG: f64 = 4503599627370496.0; // 2^52
    let a = t.abs();
    if a < 2.5 {
        let e = (a + BIG) - BIG;
        let r = if a - e == 0.5 { e + 1.0 } else { e };
        r.copysign(t)
    } else {
        t.round()
    }
}

/// `t.floor()` bit for bit (signed zero kept), without the library call that `f64::floor` is on
/// the x86-64 baseline target (no SSE4.1 `roundsd`): a truncating conversion, one step down for
/// negative non-integers, the sign copied back for -0.0 and -0.x. Beyond 2^52 (where every f64
/// is an integer) and for NaN, it falls back to `floor`.
#[inline(always)]
pub fn floor_exact(t: f64) -> f64 {
    const BIG: f64 = 4503599627370496.0; // 2^52
    if t.abs() < BIG {
        let s = (t as i64) as f64;
        let s = if s > t { s - 1.0 } else { s };
        s.copysign(t)
    } else {
        t.floor()
    }
}

/// No periodic direction: the separation is used as it is.
#[derive(Clone, Copy, Debug)]
pub struct Open;
impl Boundary for Open {
    const PERIODIC: bool = false;
    #[inline(always)]
    fn image(&self, d: DVec3) -> DVec3 {
        d
    }
    #[inline(always)]
    fn shifted(&self, d: DVec3, _n: [i8; 3]) -> DVec3 {
        d
    }
    #[inline(always)]
    fn counts(&self, _d: DVec3) -> [i8; 3] {
        [0; 3]
    }
}

/// Periodic in x and y (the shear cell).
#[derive(Clone, Copy, Debug)]
pub struct PeriodicXY {
    lx: f64,
    ly: f64,
    inv_lx: f64,
    inv_ly: f64,
}
impl Boundary for PeriodicXY {
    const PERIODIC: bool = true;
    #[inline(always)]
    fn shifted(&self, d: DVec3, n: [i8; 3]) -> DVec3 {
        DVec3::new(d.x - self.lx * n[0] as f64, d.y - self.ly * n[1] as f64, d.z)
    }
    #[inline(always)]
    fn image(&self, d: DVec3) -> DVec3 {
        DVec3::new(d.x - self.lx * round_image(d.x * self.inv_lx), d.y - self.ly * round_image(d.y * self.inv_ly), d.z)
    }
    #[inline(always)]
    fn counts(&self, d: DVec3) -> [i8; 3] {
        [round_image(d.x * self.inv_lx) as i8, round_image(d.y * self.inv_ly) as i8, 0]
    }
}

/// Any other combination of periodic directions.
#[derive(Clone, Copy, Debug)]
pub struct General {
    l: DVec3,
    inv_l: DVec3,
    mask: DVec3,
}
impl Boundary for General {
    const PERIODIC: bool = true;
    #[inline(always)]
    fn shifted(&self, d: DVec3, n: [i8; 3]) -> DVec3 {
        d - self.mask * self.l * DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64)
    }
    #[inline(always)]
    fn image(&self, d: DVec3) -> DVec3 {
        let t = d * self.inv_l;
        d - self.mask * self.l * DVec3::new(round_image(t.x), round_image(t.y), round_image(t.z))
    }
    #[inline(always)]
    fn counts(&self, d: DVec3) -> [i8; 3] {
        let t = d * self.inv_l;
        let c = |k: usize| if self.mask[k] != 0.0 { round_image(t[k]) as i8 } else { 0 };
        [c(0), c(1), c(2)]
    }
}

/// The boundary kinds, matched once when the force kernel is chosen.
#[derive(Clone, Copy, Debug)]
pub enum BoundaryKind {
    Open(Open),
    PeriodicXY(PeriodicXY),
    General(General),
}

#[cfg(test)]
mod tests {
    use super::*;
    /// `ours` and `lib` give the same bits at the `special` values, at every step of 1e-4 from
    /// `from` for `steps` steps and one ulp either side, and both NaN at NaN.
    fn agrees_bitwise(name: &str, ours: fn(f64) -> f64, lib: fn(f64) -> f64, special: &[f64], from: f64, steps: u32) {
        let grid = (0..=steps).flat_map(|k| {
            let t = from + 1e-4 * k as f64;
            [t, t.next_up(), t.next_down()]
        });
        for u in special.iter().copied().chain(grid) {
            assert_eq!(ours(u).to_bits(), lib(u).to_bits(), "{name}({u})");
        }
        assert!(ours(f64::NAN).is_nan(), "{name}(NaN)");
    }

    #[test]
    fn minimum_image_matches_general() {
        let d = Domain::new(DVec3::ZERO, DVec3::new(1.0, 2.0, 3.0), [true, true, false]);
        let g = General { l: d.length(), inv_l: DVec3::ONE / d.length(), mask: DVec3::new(1.0, 1.0, 0.0) };
        let BoundaryKind::PeriodicXY(p) = d.boundary() else { panic!("expected PeriodicXY") };
        for v in [DVec3::new(0.9, -1.7, 2.5), DVec3::new(-0.4, 0.6, -2.9)] {
            assert_eq!(p.image(v), g.image(v));
            let w = p.image(v);
            assert!(w.x.abs() <= 0.5 && w.y.abs() <= 1.0 && w.z == v.z);
        }
        let special = [0.0, -0.0, 0.3, -0.3, 0.49999999999999994, 0.5, -0.5, 1.4999999999999998, 1.5, -1.5, 2.4999999999999996, 2.5, -3.7, 1e300, f64::INFINITY];
        agrees_bitwise("round_image", round_image, f64::round, &special, -3.0, 60000);
        assert!((d.wrap(DVec3::new(-0.25, 4.5, 7.0)) - DVec3::new(0.75, 0.5, 7.0)).length() < 1e-15);
    }

    #[test]
    fn floor_exact_is_floor() {
        let special = [0.0, -0.0, 0.3, -0.3, 1.0, -1.0, 1.0 - f64::EPSILON / 2.0, -(1.0 - f64::EPSILON / 2.0), -1e-300, 1e-300, 2.5, -2.5, 4503599627370495.5, -4503599627370495.5, 4503599627370496.0, -4503599627370497.0, 1e300, -1e300, f64::INFINITY, f64::NEG_INFINITY, f64::MIN_POSITIVE, -f64::MIN_POSITIVE];
        agrees_bitwise("floor_exact", floor_exact, f64::floor, &special, -10.0, 200000);
    }

    #[test]
    fn boundary_counts_are_image_counts() {
        let l = DVec3::new(1.0, 2.0, 3.0);
        let ds = [DVec3::new(0.9, -1.7, 2.5), DVec3::new(-0.4, 0.6, -2.9), DVec3::new(0.5, -1.0, 1.5), DVec3::new(-0.5, 1.0, -1.5), DVec3::new(2.2, -3.3, 4.4)];
        for p in [[false; 3], [true, true, false], [true, false, true], [true; 3]] {
            let dom = Domain::new(DVec3::ZERO, l, p);
            for d in ds {
                let want = image_counts(&dom, d);
                let got = match dom.boundary() {
                    BoundaryKind::Open(b) => b.counts(d),
                    BoundaryKind::PeriodicXY(b) => b.counts(d),
                    BoundaryKind::General(b) => b.counts(d),
                };
                assert_eq!(got, want, "{p:?} {d}");
            }
        }
    }
}
