//! Spatial storage order of the state (what LAMMPS's `atom_modify sort` does).
//!
//! The force kernel reads each pair's second sphere j wherever it is stored, and a team of
//! threads splits the spheres into contiguous index ranges. Both want spheres that are close in
//! space to be close in memory: a shuffled state of 1e6 spheres costs the kernel 2.2x the tiled
//! one, and at 27,216 spheres it takes the second thread's gain away (most pairs then cross
//! between the threads' ranges and are evaluated twice; docs/decisions/0011-storage-order.md). A scene
//! whose grains mix, or that lists them in no particular order, drifts towards the shuffled
//! state; [`sort`] puts it back, at a list rebuild every `Simulation::sort_every` steps.
//!
//! The order: the bodies and free spheres (the units that move by forces; a body's spheres stay
//! contiguous, in their order) by the cell of their centre on a grid of edge h = 2 r_max + skin
//! (the neighbour list's cutoff, so the list build then bins them almost in storage order), z
//! slowest, then y, then x. A state of more than [`BRICK_SPHERES`] spheres is first cut into
//! cubic bricks of cells holding about that many spheres, stored brick after brick (z, y, x)
//! and each brick in that cell order: the kernel reads a pair's partner where the list stored it
//! (its rows list the partners stored before their sphere, `neighbor`), and in the plain cell
//! order of a 1e6-sphere state the partners one cell layer down lie 16k-64k spheres back, out of
//! the last-level cache; within a brick a layer holds a few thousand spheres. Measured on the
//! 1e6-sphere tiled bench state sorted by the engine (docs/decisions/0011-storage-order.md): whole
//! steps at 1 thread 2.02-2.05 times slower than at 1008 spheres in the plain order, 1.60-1.67
//! in bricks of 65536 (1.67-1.78 in bricks of 1024 to 16384 and of 262144), 1.72-1.76 in the
//! bench's own tiles (two runs of 15 interleaved rounds, the host in a slow window).
//!
//! A team's contiguous ranges are then slabs across z (of bricks, in a large state), whose pairs
//! cross between threads only at the slab faces; a sphere's partners lie in its own cell layer
//! or the next, so the kernel reads them as a second stream one layer behind. (Measured against
//! cubic blocks of ~1000 spheres, the order of the tiled bench scenes: at 27,216 spheres 8.5% of
//! the pairs cross the 2-thread cut against 10.7% in blocks and 2337 pairs reach more than 4096
//! spheres ahead (the list then ran the other way) against 7429; at 1e6 the 1-thread rates were within this host's noise.) Ties
//! keep the stored order, so the sort is deterministic and does not depend on the thread count.
//! Prescribed spheres (walls, frozen spheres) are not reordered: those stored before the first
//! moving sphere stay at the front, the others follow the moving units, each in its order.
//!
//! Renumbering is exact: positions, velocities, forces and the tangential stretch move with
//! their spheres (a pair whose ends swap sees its stretch from the other side, -xi; see
//! [`crate::neighbor::NeighborList::permute`]), so the next force evaluation gives each pair the
//! same force to the last bit; only the order of the per-sphere sums changes, and with it
//! their round-off.
use crate::simulation::{Particle, Simulation};
use crate::state::{Motion, NO_BODY};
use glam::DVec3;

/// Default interval of the sort in scenes (steps; 0 never), as LAMMPS's default `atom_modify
/// sort 1000`. A sort of the paper scene (14,288 spheres) costs about one list build.
pub const DEFAULT_SORT_EVERY: u64 = 1000;

/// A unit that moves by forces: a body (all its spheres) or a free sphere.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Unit {
    Body(u32),
    Free(u32),
}

/// Spheres per brick that the order aims at (see the module doc); a state of at most this many
/// spheres is one brick, i.e. the plain cell order.
pub const BRICK_SPHERES: usize = 65536;

/// The sort key of each unit from the units' centres `y` and the cell edge `h` (m), for `spheres`
/// spheres in all: (brick z, y, x, cell z, y, x), the cells of edge `h` counted from the lowest
/// centre and grouped into cubic bricks of b cells a side, b = ceil(cbrt(BRICK_SPHERES / spheres
/// per cell)) (one brick when `spheres` <= [`BRICK_SPHERES`] or b reaches across the extent).
fn keys(y: &[DVec3], h: f64, spheres: usize) -> Vec<[u32; 6]> {
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for p in y {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    // Cells per axis over the units' extent (at least one; far below u32::MAX for any box the
    // list can bin).
    let cells = (((hi - lo) / h).floor() + 1.0).clamp(DVec3::ONE, DVec3::splat(f64::from(u32::MAX / 2)));
    let b = brick_edge(cells, spheres);
    y.iter()
        .map(|p| {
            let c = ((*p - lo) / h).floor().clamp(DVec3::ZERO, cells - 1.0);
            cell_key([c.x as u32, c.y as u32, c.z as u32], b)
        })
        .collect()
}

/// The edge b (in cells) of the bricks that `spheres` spheres on a grid of `cells` cells per axis
/// are stored in, b = ceil(cbrt(BRICK_SPHERES / spheres per cell)); `None` (one brick, the plain
/// cell order) when `spheres` <= [`BRICK_SPHERES`] or a brick would reach across the grid.
pub fn brick_edge(cells: DVec3, spheres: usize) -> Option<u32> {
    let per_cell = spheres as f64 / (cells.x * cells.y * cells.z);
    let b = (BRICK_SPHERES as f64 / per_cell).cbrt().ceil().max(1.0);
    (spheres > BRICK_SPHERES && b < cells.max_element()).then_some(b as u32)
}

/// The storage key of the cell with integer coordinates `c` (x, y, z) for bricks of edge `b`
/// ([`brick_edge`]): (brick z, y, x, cell z, y, x). Also the order of a shear cell's lattice.
pub fn cell_key(c: [u32; 3], b: Option<u32>) -> [u32; 6] {
    let b = b.unwrap_or(u32::MAX);
    [c[2] / b, c[1] / b, c[0] / b, c[2], c[1], c[0]]
}

/// Store the state in spatial order (see the module doc). Returns whether anything moved (a
/// state already in this order is left untouched, bit for bit).
pub fn sort(sim: &mut Simulation) -> bool {
    let n = sim.spheres.len();
    let sp = &sim.spheres;
    // The units in stored order, and the prescribed spheres before and after the first one.
    let (mut head, mut tail, mut units) = (Vec::new(), Vec::new(), Vec::new());
    let mut s = 0;
    while s < n {
        match sp.motion[s] {
            Motion::Clump => {
                let b = sp.body[s];
                debug_assert_eq!(sim.bodies.first[b as usize] as usize, s, "body {b} does not start at its first sphere");
                units.push(Unit::Body(b));
                s += sim.bodies.count[b as usize] as usize;
            }
            Motion::Free => {
                units.push(Unit::Free(s as u32));
                s += 1;
            }
            Motion::Prescribed => {
                if units.is_empty() { &mut head } else { &mut tail }.push(s as u32);
                s += 1;
            }
        }
    }
    if units.len() < 2 {
        return false;
    }
    let centre = |u: &Unit| match *u {
        Unit::Body(b) => sim.bodies.x[b as usize],
        Unit::Free(s) => sp.x[s as usize],
    };
    let y: Vec<DVec3> = units.iter().map(centre).collect();
    let rmax = sp.radius.iter().cloned().fold(0.0, f64::max);
    let h = (2.0 * rmax + sim.list.skin).max(f64::MIN_POSITIVE);
    let key = keys(&y, h, n);
    let mut order: Vec<u32> = (0..units.len() as u32).collect();
    // Stable: ties keep the stored order.
    order.sort_by_key(|&u| key[u as usize]);
    if order.iter().enumerate().all(|(k, &u)| k == u as usize) {
        return false;
    }
    // The new sphere order, and the new number of each old sphere and body.
    let mut old_of_new: Vec<u32> = Vec::with_capacity(n);
    old_of_new.extend_from_slice(&head);
    let mut old_of_new_body: Vec<u32> = Vec::with_capacity(sim.bodies.len());
    for &u in &order {
        match units[u as usize] {
            Unit::Body(b) => {
                let first = sim.bodies.first[b as usize];
                old_of_new.extend(first..first + sim.bodies.count[b as usize]);
                old_of_new_body.push(b);
            }
            Unit::Free(s) => old_of_new.push(s),
        }
    }
    old_of_new.extend_from_slice(&tail);
    debug_assert_eq!(old_of_new.len(), n);
    debug_assert_eq!(old_of_new_body.len(), sim.bodies.len());
    let new_of_old = inverse(&old_of_new);
    let new_of_old_body = inverse(&old_of_new_body);
    renumber_spheres(sim, &old_of_new, &new_of_old_body);
    renumber_bodies(sim, &old_of_new_body, &new_of_old);
    for p in &mut sim.particles {
        *p = match *p {
            Particle::Sphere(s) => Particle::Sphere(new_of_old[s as usize]),
            Particle::Body(b) => Particle::Body(new_of_old_body[b as usize]),
        };
    }
    for list in [&mut sim.free, &mut sim.prescribed] {
        for s in list.iter_mut() {
            *s = new_of_old[*s as usize];
        }
        list.sort_unstable();
    }
    for w in &mut sim.walls {
        // A wall's spheres are prescribed and contiguous, so they stay contiguous.
        w.first = new_of_old[w.first as usize];
    }
    sim.list.permute(&new_of_old);
    true
}

/// The inverse of a permutation.
fn inverse(p: &[u32]) -> Vec<u32> {
    let mut inv = vec![0u32; p.len()];
    for (new, &old) in p.iter().enumerate() {
        inv[old as usize] = new as u32;
    }
    inv
}

/// `v[new] = v[old_of_new[new]]`.
fn gather<T: Copy>(v: &mut Vec<T>, old_of_new: &[u32]) {
    *v = old_of_new.iter().map(|&o| v[o as usize]).collect();
}

fn renumber_spheres(sim: &mut Simulation, old_of_new: &[u32], new_of_old_body: &[u32]) {
    let sp = &mut sim.spheres;
    gather(&mut sp.x, old_of_new);
    gather(&mut sp.v, old_of_new);
    gather(&mut sp.w, old_of_new);
    gather(&mut sp.f, old_of_new);
    gather(&mut sp.t, old_of_new);
    gather(&mut sp.radius, old_of_new);
    gather(&mut sp.contact_mass, old_of_new);
    gather(&mut sp.grain, old_of_new);
    gather(&mut sp.motion, old_of_new);
    gather(&mut sp.body, old_of_new);
    for b in &mut sp.body {
        if *b != NO_BODY {
            *b = new_of_old_body[*b as usize];
        }
    }
}

fn renumber_bodies(sim: &mut Simulation, old_of_new_body: &[u32], new_of_old: &[u32]) {
    let bd = &mut sim.bodies;
    gather(&mut bd.x, old_of_new_body);
    gather(&mut bd.v, old_of_new_body);
    gather(&mut bd.q, old_of_new_body);
    gather(&mut bd.l, old_of_new_body);
    gather(&mut bd.w, old_of_new_body);
    gather(&mut bd.f, old_of_new_body);
    gather(&mut bd.t, old_of_new_body);
    gather(&mut bd.mass, old_of_new_body);
    gather(&mut bd.inertia, old_of_new_body);
    gather(&mut bd.axis, old_of_new_body);
    gather(&mut bd.count, old_of_new_body);
    gather(&mut bd.shape_start, old_of_new_body);
    gather(&mut bd.first, old_of_new_body);
    for f in &mut bd.first {
        *f = new_of_old[*f as usize];
    }
}

#[cfg(test)]
mod tests {
    use super::{inverse, keys};
    use glam::DVec3;

    #[test]
    fn keys_are_cells_z_slowest_over_the_extent() {
        // Centres on a unit lattice from 0.5 to 7.5: cells of edge 1 from the lowest centre; a
        // small state is one brick.
        let y: Vec<DVec3> = (0..512).map(|k| DVec3::new((k % 8) as f64, ((k / 8) % 8) as f64, (k / 64) as f64) + 0.5).collect();
        assert_eq!(keys(&y, 1.0, 512)[1 + 8 * 2 + 64 * 3], [0, 0, 0, 3, 2, 1]);
        // Cells of edge 2.5: (1.5, 2.5, 3.5) is 1, 2, 3 above the lowest centre.
        assert_eq!(keys(&y, 2.5, 512)[1 + 8 * 2 + 64 * 3], [0, 0, 0, 1, 0, 0]);
        // One cell for everything when the cell is larger than the extent.
        assert!(keys(&y, 100.0, 512).iter().all(|k| *k == [0; 6]));
    }

    #[test]
    fn a_large_state_is_ordered_in_bricks() {
        use super::BRICK_SPHERES;
        // 96^3 unit cells, 2 spheres per cell: bricks of b = ceil(cbrt(BRICK_SPHERES / 2)) cells.
        let m = 96usize;
        let y: Vec<DVec3> = (0..m * m * m).map(|k| DVec3::new((k % m) as f64, ((k / m) % m) as f64, (k / (m * m)) as f64) + 0.5).collect();
        let spheres = 2 * y.len();
        let b = (BRICK_SPHERES as f64 / 2.0).cbrt().ceil() as usize;
        assert!(b < m, "the test wants several bricks per axis");
        let at = |x: usize, yy: usize, z: usize| x + m * yy + m * m * z;
        let k = keys(&y, 1.0, spheres);
        assert_eq!(k[at(b, 1, 2)], [0, 0, 1, 2, 1, b as u32]);
        // The whole first brick (all its cell layers) comes before the next brick along x.
        assert!(k[at(b - 1, b - 1, b - 1)] < k[at(b, 0, 0)]);
        // The same centres as a state of one brick's spheres keep the plain cell order.
        let plain = keys(&y, 1.0, BRICK_SPHERES);
        assert_eq!(plain[at(b, 1, 2)], [0, 0, 0, 2, 1, b as u32]);
        assert!(plain[at(b, 0, 0)] < plain[at(b - 1, b - 1, b - 1)]);
    }

    #[test]
    fn inverse_inverts() {
        let p = [3u32, 0, 2, 1];
        let q = inverse(&p);
        for (new, &old) in p.iter().enumerate() {
            assert_eq!(q[old as usize] as usize, new);
        }
    }
}
