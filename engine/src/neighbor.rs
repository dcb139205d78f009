//! Neighbour search: a cell list feeding a Verlet list with a skin.
//!
//! The list holds each candidate pair (i < j) once, sorted by i then j, for every two spheres of
//! different grains that are not both prescribed and whose minimum-image distance is below
//! r_i + r_j + skin. It is rebuilt only when some sphere has moved more than skin/2 since the last
//! build, so no contact can be missed in between. The tangential stretch of each pair lives next
//! to it and is carried across rebuilds by matching (i, j).
//!
//! Pairs are stored by rows (all pairs of sphere i together, `row_starts`), the order in which
//! the force kernel sums them (see [`crate::contact::ForceKernel`]).
use crate::domain::Domain;
use crate::state::{Motion, Spheres};
use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct NeighborList {
    /// Second member j of each pair (the first, i < j, is the row: see `row_starts`).
    pub j: Vec<u32>,
    /// Tangential stretch per pair (m), as seen from i.
    pub xi: Vec<DVec3>,
    /// Image counts of each pair at the build, `round((x_i - x_j) / L)` per periodic axis: the
    /// kernels use `x_i - x_j - n L` instead of rounding every step. Between rebuilds every
    /// sphere moves less than skin/2 and the box is at least twice the cutoff 2 r_max + skin
    /// long, so for any pair that can touch (|d| < r_i + r_j) the counts stay the rounding's
    /// (two images of one pair are L apart, and L >= 2 cutoff > (cutoff + skin) + 2 r_max)
    /// and the separation is bit for bit the minimum image.
    #[serde(default)]
    pub shift: Vec<[i8; 3]>,
    /// First pair of sphere i in (i, j): pairs of i are `start[i]..start[i+1]`.
    start: Vec<u32>,
    /// Positions at the last build.
    x_ref: Vec<DVec3>,
    /// Skin (m).
    pub skin: f64,
    /// Number of builds so far.
    pub builds: u64,
}

/// Why a list cannot be built.
#[derive(Clone, Debug, PartialEq)]
pub enum NeighborError {
    /// A periodic box shorter than two interaction ranges would make the minimum image ambiguous.
    BoxTooSmall { axis: usize, length: f64, needed: f64 },
    /// A position is not finite (the simulation blew up).
    NonFinite { sphere: usize },
}

impl std::fmt::Display for NeighborError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NeighborError::BoxTooSmall { axis, length, needed } => write!(
                f,
                "domain: the periodic length along {} is {length:e} m but must be at least {needed:e} m (twice the largest pair cutoff 2 r_max + skin)",
                ["x", "y", "z"][*axis]
            ),
            NeighborError::NonFinite { sphere } => write!(f, "sphere {sphere} has a non-finite position (the run became unstable)"),
        }
    }
}

impl NeighborList {
    pub fn new(skin: f64) -> Self {
        Self { skin, ..Default::default() }
    }

    pub fn len(&self) -> usize {
        self.j.len()
    }
    pub fn is_empty(&self) -> bool {
        self.j.is_empty()
    }

    /// The pairs for a force kernel to read, and their stretch to advance.
    pub fn split_stretch(&mut self) -> (crate::contact::PairIndex<'_>, &mut [DVec3]) {
        (crate::contact::PairIndex { rows: &self.start, j: &self.j, shift: &self.shift }, &mut self.xi)
    }

    /// The spheres (i, j) of pair p (a binary search of the rows: for observers, not loops
    /// over every pair; those use [`NeighborList::for_each_pair`]).
    pub fn pair(&self, p: usize) -> (u32, u32) {
        let i = self.start.partition_point(|&r| r as usize <= p) - 1;
        (i as u32, self.j[p])
    }

    /// Call `f(p, i, j)` for every pair in order.
    pub fn for_each_pair(&self, mut f: impl FnMut(usize, usize, usize)) {
        for i in 0..self.start.len().saturating_sub(1) {
            for p in self.start[i] as usize..self.start[i + 1] as usize {
                f(p, i, self.j[p] as usize);
            }
        }
    }

    /// Row starts: the pairs (i, j) of sphere i are `row_starts()[i]..row_starts()[i + 1]`.
    pub fn row_starts(&self) -> &[u32] {
        &self.start
    }

    /// Positions at the last build (empty before it), against which `needs_rebuild` measures.
    pub fn reference_positions(&self) -> &[DVec3] {
        &self.x_ref
    }

    /// The square of the largest displacement that keeps the list valid, (skin/2)^2 (m^2).
    pub fn displacement_limit2(&self) -> f64 {
        0.25 * self.skin * self.skin
    }

    /// True when the list must be rebuilt: a size change, or a displacement above skin/2.
    pub fn needs_rebuild(&self, x: &[DVec3]) -> bool {
        if self.x_ref.len() != x.len() {
            return true;
        }
        let lim2 = self.displacement_limit2();
        // max is exact and order-free, so this is thread-count independent.
        // Chunks of 16384 spheres (~10 us, worth a thread wake-up), each a plain loop: rayon's
        // per-item `any` checks a shared flag at every sphere (27 instructions a sphere, callgrind).
        const CHUNK: usize = 16384;
        let moved = |a: &[DVec3], b: &[DVec3]| a.iter().zip(b).fold(false, |m, (a, b)| m | ((*a - *b).length_squared() > lim2));
        if x.len() <= CHUNK {
            return moved(x, &self.x_ref);
        }
        x.par_chunks(CHUNK).zip(self.x_ref.par_chunks(CHUNK)).any(|(a, b)| moved(a, b))
    }

    /// Rebuild from scratch, carrying the stretch of pairs present before and after that overlap
    /// at the positions of the rebuild. A pair apart there does not carry its stretch: for
    /// granalign's own tangential part it is zero already (reset at separation); for LIGGGHTS's
    /// ([`crate::contact::ProjectLiggghts`], whose stretch outlives the contact) this is where
    /// LIGGGHTS 3.8.0 drops it (validation case (e) agrees over all 4000 steps with this rule,
    /// and parts from step 377 with "apart at the last force evaluation" instead).
    pub fn build(&mut self, sp: &Spheres, domain: &Domain) -> Result<(), NeighborError> {
        let n = sp.len();
        if let Some(s) = sp.x.iter().position(|x| !x.is_finite()) {
            return Err(NeighborError::NonFinite { sphere: s });
        }
        let rmax = sp.radius.iter().cloned().fold(0.0, f64::max);
        let cutoff = (2.0 * rmax + self.skin).max(f64::MIN_POSITIVE);
        let l = domain.length();
        // Bounds of the binning grid: the box along periodic axes, the spheres' extent otherwise.
        let mut lo = domain.lo;
        let mut hi = domain.hi;
        for k in 0..3 {
            if domain.periodic[k] {
                if l[k] < 2.0 * cutoff {
                    return Err(NeighborError::BoxTooSmall { axis: k, length: l[k], needed: 2.0 * cutoff });
                }
            } else {
                lo[k] = sp.x.iter().map(|x| x[k]).fold(f64::INFINITY, f64::min);
                hi[k] = sp.x.iter().map(|x| x[k]).fold(f64::NEG_INFINITY, f64::max);
                if n == 0 {
                    lo[k] = 0.0;
                    hi[k] = 0.0;
                }
            }
        }
        let span = hi - lo;
        let mut nc = [1usize; 3];
        for k in 0..3 {
            nc[k] = ((span[k] / cutoff).floor() as usize).clamp(1, 1 << 20);
        }
        let csize = DVec3::new(span.x / nc[0] as f64, span.y / nc[1] as f64, span.z / nc[2] as f64);
        let cell_of = |x: DVec3| -> [usize; 3] {
            let y = domain.wrap(x);
            let mut c = [0usize; 3];
            for k in 0..3 {
                let t = if csize[k] > 0.0 { ((y[k] - lo[k]) / csize[k]).floor() } else { 0.0 };
                c[k] = (t.max(0.0) as usize).min(nc[k] - 1);
            }
            c
        };
        let flat = |c: [usize; 3]| (c[2] * nc[1] + c[1]) * nc[0] + c[0];
        let ncell = nc[0] * nc[1] * nc[2];
        // Counting sort of spheres into cells (stable: ascending sphere index within a cell).
        let cells: Vec<[usize; 3]> = sp.x.par_iter().map(|&x| cell_of(x)).collect();
        let mut cstart = vec![0u32; ncell + 1];
        for c in &cells {
            cstart[flat(*c) + 1] += 1;
        }
        for c in 0..ncell {
            cstart[c + 1] += cstart[c];
        }
        let mut fill = cstart.clone();
        let mut members = vec![0u32; n];
        for (s, c) in cells.iter().enumerate() {
            let f = &mut fill[flat(*c)];
            members[*f as usize] = s as u32;
            *f += 1;
        }
        // Distinct neighbour cells along each axis (periodic wrap, no duplicates on short axes).
        let axis_neighbors = |k: usize, c: usize| -> ([usize; 3], usize) {
            let mut out = [0usize; 3];
            let mut m = 0;
            for o in [-1i64, 0, 1] {
                let t = c as i64 + o;
                let t = if domain.periodic[k] {
                    t.rem_euclid(nc[k] as i64)
                } else if t < 0 || t >= nc[k] as i64 {
                    continue;
                } else {
                    t
                } as usize;
                if !out[..m].contains(&t) {
                    out[m] = t;
                    m += 1;
                }
            }
            (out, m)
        };
        let boundary = domain.boundary();
        let image = move |d: DVec3| -> DVec3 {
            use crate::domain::{Boundary, BoundaryKind};
            match boundary {
                BoundaryKind::Open(b) => b.image(d),
                BoundaryKind::PeriodicXY(b) => b.image(d),
                BoundaryKind::General(b) => b.image(d),
            }
        };
        let skin = self.skin;
        let per_sphere: Vec<Vec<u32>> = (0..n)
            .into_par_iter()
            .map(|i| {
                let mut js = Vec::new();
                let c = cells[i];
                let (nx, mx) = axis_neighbors(0, c[0]);
                let (ny, my) = axis_neighbors(1, c[1]);
                let (nz, mz) = axis_neighbors(2, c[2]);
                let prescribed_i = sp.motion[i] == Motion::Prescribed;
                for &cz in &nz[..mz] {
                    for &cy in &ny[..my] {
                        for &cx in &nx[..mx] {
                            let cf = flat([cx, cy, cz]);
                            for &j in &members[cstart[cf] as usize..cstart[cf + 1] as usize] {
                                let ju = j as usize;
                                if ju <= i || sp.grain[ju] == sp.grain[i] {
                                    continue;
                                }
                                if prescribed_i && sp.motion[ju] == Motion::Prescribed {
                                    continue;
                                }
                                let rc = sp.radius[i] + sp.radius[ju] + skin;
                                if image(sp.x[i] - sp.x[ju]).length_squared() < rc * rc {
                                    js.push(j);
                                }
                            }
                        }
                    }
                }
                js.sort_unstable();
                js
            })
            .collect();
        // Flatten, carrying history from the old list.
        let mut start = vec![0u32; n + 1];
        for i in 0..n {
            start[i + 1] = start[i] + per_sphere[i].len() as u32;
        }
        let npairs = start[n] as usize;
        let mut new_i = Vec::with_capacity(npairs);
        let mut new_j = Vec::with_capacity(npairs);
        for (i, js) in per_sphere.iter().enumerate() {
            new_i.extend(std::iter::repeat_n(i as u32, js.len()));
            new_j.extend_from_slice(js);
        }
        let shift: Vec<[i8; 3]> = (0..npairs)
            .into_par_iter()
            .with_min_len(1024)
            .map(|p| crate::domain::image_counts(domain, sp.x[new_i[p] as usize] - sp.x[new_j[p] as usize]))
            .collect();
        let mut new_xi = vec![DVec3::ZERO; npairs];
        if !self.xi.is_empty() && self.start.len() == n + 1 {
            let (old_start, old_j, old_xi) = (&self.start, &self.j, &self.xi);
            new_xi.par_chunks_mut(1024).enumerate().for_each(|(c, chunk)| {
                for (k, h) in chunk.iter_mut().enumerate() {
                    let p = c * 1024 + k;
                    let i = new_i[p] as usize;
                    let olds = &old_j[old_start[i] as usize..old_start[i + 1] as usize];
                    if let Ok(q) = olds.binary_search(&new_j[p]) {
                        let j = new_j[p] as usize;
                        let rsum = sp.radius[i] + sp.radius[j];
                        if image(sp.x[i] - sp.x[j]).length_squared() < rsum * rsum {
                            *h = old_xi[old_start[i] as usize + q];
                        }
                    }
                }
            });
        }
        self.j = new_j;
        self.xi = new_xi;
        self.shift = shift;
        self.start = start;
        self.x_ref = sp.x.clone();
        self.builds += 1;
        Ok(())
    }
}
