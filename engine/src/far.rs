//! Copies of the far partners: the pairs whose sphere j is stored far before their sphere i.
//!
//! Why: the force kernel sweeps the rows in storage order, so a pair's sphere j is usually one
//! it passed a little earlier, still in cache; but in a large state some partners lie a brick
//! (`order`) or a tile face back, out of the caches, and each such pair then touches seven
//! lines of seven columns (x, r, v, w, m read; f, t read and written). On the tiled 1e6-sphere
//! bench state the 8% of pairs whose j lies more than 32768 spheres back cost the step 18% of
//! its time, and prefetching their lines recovered nothing (BENCHMARKS.md, eighteenth session).
//! So such a pair reads j's kinematics from a copy stored with the pair, in pair order (one
//! stream the kernel walks as it walks the pairs), and writes j's force and torque to a slot
//! beside it; the slots are added to j's sums after the sweep.
//!
//! Which pairs: those with i - j > `from` ([`FAR_FROM`] by default) whose sphere j is not
//! prescribed (a prescribed sphere's force is summed into its wall by thread 0 of a team,
//! possibly before the thread that owns the sphere could add the slots; walls are a few
//! spheres' worth of pairs). A state of at most `from + 1` spheres has none, and nothing of
//! this runs there.
//!
//! Same bits: a sphere j's sums are its pairs' additions in ascending pair order (see
//! [`crate::contact::ForceKernel`]). For a fixed j the copied pairs are those with
//! i > j + `from`, the last ones in pair order, so adding their slots after the sweep, in pair
//! order, keeps every addition in its place; and the slot holds -F (a - b and a + (-b) are the
//! same IEEE operation) and the torque term as the kernel would have added it. A slot of a pair
//! that does not touch holds +0, whose addition changes no sum (a sum that starts at +0 never
//! becomes -0 by additions, and x + 0 = x otherwise). So a run gives the same state to the
//! last bit with or without the copies, at any thread count (`tests/far.rs`).
//!
//! The copy's radius and contact mass are set at the build (they do not change in a run); its
//! position, velocity and spin are filled by the team's drift right after it moved the sphere
//! (its lines are still in cache then), and the slots are added by the kick right before it sums
//! the sphere's force into its body, walking the spheres forwards in both ([`FarCopies::by_j`]).
//! A gather in pair order before the sweep and an addition in pair order after it, each touching
//! the spheres' lines again, took back all that the copies saved: 1.009 of the rate without
//! copies at 1e6 spheres (BENCHMARKS.md, nineteenth session).
use crate::neighbor::Partner;
use crate::state::{Motion, Spheres};
use crate::team::Col;
use glam::DVec3;

/// Default least storage distance i - j of a copied pair (spheres): twice the spheres of a brick
/// of the storage order ([`crate::order::BRICK_SPHERES`]); at 4096 the 1e6 step was 1.08 times
/// faster than without copies, at 32768 1.09 (upper bounds, BENCHMARKS.md eighteenth session),
/// with 3 times fewer copies.
pub const FAR_FROM: usize = 32768;

/// What the kernel reads of a far partner j: as [`crate::contact::SphereKin`] for one sphere, in
/// one 88-byte record.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct FarKin {
    pub x: DVec3,
    pub v: DVec3,
    pub w: DVec3,
    pub r: f64,
    pub m: f64,
}

/// What a copied pair adds to its sphere j: -F (N) and -c_j e_n x F_t (N m); +0 when apart.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct FarBack {
    pub f: DVec3,
    pub t: DVec3,
}

/// The copied pairs of a list, in pair order (see the module doc).
#[derive(Clone, Debug, Default)]
pub struct FarCopies {
    /// Pair index of each copy, ascending.
    pub pair: Vec<u32>,
    pub kin: Vec<FarKin>,
    pub back: Vec<FarBack>,
    /// (sphere j, slot) of every copy, in order of j, then of the slot: the order in which the
    /// copies are filled and their slots added to their spheres ([`FarCopies::fill`],
    /// [`FarCopies::fold`]), which walks the sphere columns forwards.
    pub by_j: Vec<[u32; 2]>,
}

impl FarCopies {
    pub fn len(&self) -> usize {
        self.pair.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pair.is_empty()
    }

    /// Drop every copy (the list's pairs changed).
    pub fn clear(&mut self) {
        *self = Self::default();
    }

    /// The copies of the list with rows `start` and `partners` over the spheres `sp`: every pair
    /// with i - j > `from` and j not prescribed. Rows are sorted by j, so a row's far pairs are
    /// a prefix of it.
    pub fn select(&mut self, start: &[u32], partners: &[Partner], sp: &Spheres, from: usize) {
        self.clear();
        let n = start.len().saturating_sub(1);
        for i in from.saturating_add(1)..n {
            for (p, q) in partners.iter().enumerate().take(start[i + 1] as usize).skip(start[i] as usize) {
                let j = q.j as usize;
                if j + from >= i {
                    break;
                }
                if sp.motion[j] != Motion::Prescribed {
                    self.by_j.push([q.j, self.pair.len() as u32]);
                    self.pair.push(p as u32);
                }
            }
        }
        self.pair.shrink_to_fit();
        self.by_j.shrink_to_fit();
        self.by_j.sort_unstable();
        self.kin = vec![FarKin::default(); self.pair.len()];
        for &[j, s] in &self.by_j {
            let j = j as usize;
            self.kin[s as usize] = FarKin { r: sp.radius[j], m: sp.contact_mass[j], ..Default::default() };
        }
        self.back = vec![FarBack::default(); self.pair.len()];
    }

    /// The copies of the pairs `pairs` (a range of pair indices): their range of slots.
    pub fn slots_of(&self, pairs: std::ops::Range<usize>) -> std::ops::Range<usize> {
        self.pair.partition_point(|&p| (p as usize) < pairs.start)..self.pair.partition_point(|&p| (p as usize) < pairs.end)
    }

    /// The entries of [`FarCopies::by_j`] whose sphere j is in `spheres`.
    pub fn of_spheres(&self, spheres: std::ops::Range<usize>) -> std::ops::Range<usize> {
        let at = |s: usize| self.by_j.partition_point(|e| (e[0] as usize) < s);
        at(spheres.start)..at(spheres.end)
    }

    /// The slots of copies `slots`, for one sweep.
    pub fn rows(&mut self, slots: std::ops::Range<usize>) -> FarRows<'_> {
        FarRows { pair: &self.pair[slots.clone()], kin: &mut self.kin[slots.clone()], back: &mut self.back[slots] }
    }

    /// The columns that [`FarCopies::fill`] and [`FarCopies::fold`] write.
    pub fn cols(&mut self) -> FarCols {
        FarCols { kin: Col::new(&mut self.kin), back: Col::new(&mut self.back) }
    }

    /// Copy the position, velocity and spin of the spheres j of entries `e` of
    /// [`FarCopies::by_j`] into their copies, `now(j)` giving them (a team's drift, right after
    /// it moved the spheres; or before a serial sweep).
    /// # Safety
    /// `kin` is this list's ([`FarCopies::cols`]); no other thread touches these copies until
    /// the next barrier.
    #[inline(always)]
    pub unsafe fn fill(&self, kin: Col<FarKin>, e: std::ops::Range<usize>, now: impl Fn(usize) -> [DVec3; 3]) {
        for &[j, s] in &self.by_j[e] {
            let k = kin.at_mut(s as usize);
            [k.x, k.v, k.w] = now(j as usize);
        }
    }

    /// Add the slots of entries `e` of [`FarCopies::by_j`] to their spheres j through
    /// `add(j, slot)`: sphere by sphere forwards, each sphere's slots in pair order (the order
    /// that keeps the bits; after every sweep, before the force sums).
    /// # Safety
    /// `back` is this list's ([`FarCopies::cols`]); no thread writes these slots until the next
    /// barrier.
    #[inline(always)]
    pub unsafe fn fold(&self, back: Col<FarBack>, e: std::ops::Range<usize>, mut add: impl FnMut(usize, FarBack)) {
        for &[j, s] in &self.by_j[e] {
            add(j as usize, back.get(s as usize));
        }
    }
}

/// Raw columns of the copies, for [`FarCopies::fill`] and [`FarCopies::fold`] (see [`Col`]).
#[derive(Clone, Copy)]
pub struct FarCols {
    pub kin: Col<FarKin>,
    pub back: Col<FarBack>,
}

/// One sweep's copies (those of its rows), see [`FarCopies`].
#[derive(Default)]
pub struct FarRows<'a> {
    pub pair: &'a [u32],
    pub kin: &'a mut [FarKin],
    pub back: &'a mut [FarBack],
}
