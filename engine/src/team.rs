//! A team of threads that stays busy through a run of steps (SPMD, as OpenMP's parallel region).
//!
//! Why: on this kind of machine (a VM) waking a sleeping thread costs 20 to 100 us, and a
//! rayon loop whose workers fell asleep between two loops pays that once per loop: a step of the
//! quick rod cell has seven such loops and is 0.15 ms long (measured: a 20 us loop split over two
//! threads took 39 us with a 20 us serial gap before it, 113 us with a 100 us gap). A team keeps
//! its threads spinning between the phases of a step; a phase ends at a [`SpinBarrier`] (0.3 to
//! 0.6 us for two threads here).
//!
//! Each thread owns a fixed, contiguous part of every item list (`step::TeamParts`): its free
//! spheres, its bodies, its pairs, its spheres for the gather. Each item is computed as in the serial
//! step, so the results do not depend on the thread count, and sums over items (wall forces)
//! stay on one thread in item order.
//!
//! Data the threads share are reached through [`Col`], a raw column pointer: the step's phase
//! structure (see `step::Simulation::run_with`) guarantees that within one phase an element is
//! written by at most one thread and then read by no other.
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// A barrier for a fixed number of threads that spins, then yields: a waiting thread never
/// sleeps in the kernel, so the last arrival releases the others within a microsecond, and
/// on an oversubscribed machine (tests in parallel) a waiter still gives its core away.
pub struct SpinBarrier {
    n: usize,
    count: AtomicUsize,
    generation: AtomicUsize,
    /// Set when a member unwinds (a panic in its phase, or in the run's observer on thread 0):
    /// it will never arrive, so the waiters must not wait for it.
    broken: AtomicBool,
}

/// How long a waiter spins before it starts yielding its time slice on every check (a pause
/// instruction costs 10 to 140 cycles depending on the processor, so the limit is in time).
/// Long enough to cover a phase's usual imbalance between two threads, short enough that
/// two teams sharing two cores (tests in parallel) hand the cores over quickly.
const SPIN_BEFORE_YIELD: std::time::Duration = std::time::Duration::from_micros(20);

impl SpinBarrier {
    pub fn new(n: usize) -> Self {
        Self { n, count: AtomicUsize::new(0), generation: AtomicUsize::new(0), broken: AtomicBool::new(false) }
    }

    /// Tell the waiters, present and future, that a member will not arrive.
    pub fn break_off(&self) {
        self.broken.store(true, Ordering::Release);
    }

    /// Wait until all `n` threads have called `wait` for this generation. Writes made before
    /// `wait` by any thread are visible after it to all (release on arrival, acquire on leave).
    ///
    /// # Panics
    /// When the barrier was broken off ([`SpinBarrier::break_off`], by a member's
    /// [`BreakOnUnwind`]) while this thread waits: the member that panicked never arrives, so
    /// the waiter unwinds too and the team's scope can end and pass the first panic on.
    pub fn wait(&self) {
        let gen = self.generation.load(Ordering::Acquire);
        if self.count.fetch_add(1, Ordering::AcqRel) + 1 == self.n {
            self.count.store(0, Ordering::Relaxed);
            self.generation.fetch_add(1, Ordering::AcqRel);
            return;
        }
        let mut since: Option<std::time::Instant> = None;
        let mut spins = 0u32;
        while self.generation.load(Ordering::Acquire) == gen {
            spins = spins.wrapping_add(1);
            if !spins.is_multiple_of(32) {
                std::hint::spin_loop();
                continue;
            }
            if self.broken.load(Ordering::Acquire) {
                panic!("a thread of this team panicked, so this one stops waiting for it");
            }
            let t0 = *since.get_or_insert_with(std::time::Instant::now);
            if t0.elapsed() > SPIN_BEFORE_YIELD {
                std::thread::yield_now();
            }
        }
    }
}

/// Held by each member of a team for the length of its run: if the member unwinds, the barrier
/// is broken off, so the others stop waiting for it instead of spinning for ever.
pub struct BreakOnUnwind<'a>(pub &'a SpinBarrier);

impl Drop for BreakOnUnwind<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.break_off();
        }
    }
}

/// A raw pointer to one column (array) of the state, shared by the threads of a team or by a
/// rayon loop whose iterations write disjoint elements.
///
/// Every access is `unsafe`: the caller promises that no other thread writes the elements it
/// reads, or touches the elements it writes, until the next barrier.
pub struct Col<T> {
    ptr: *mut T,
    len: usize,
}

impl<T> Clone for Col<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for Col<T> {}
// SAFETY: a Col is only a pointer; the access rules above are the caller's (see the type doc).
unsafe impl<T: Send> Send for Col<T> {}
unsafe impl<T: Send + Sync> Sync for Col<T> {}

impl<T> Col<T> {
    pub fn new(v: &mut [T]) -> Self {
        Self { ptr: v.as_mut_ptr(), len: v.len() }
    }
    pub fn len(&self) -> usize {
        self.len
    }
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// # Safety
    /// `i < len`; no other thread writes element `i` until the next barrier.
    #[inline(always)]
    pub unsafe fn get(self, i: usize) -> T
    where
        T: Copy,
    {
        debug_assert!(i < self.len);
        *self.ptr.add(i)
    }
    /// # Safety
    /// `i < len`; no other thread reads or writes element `i` until the next barrier.
    #[inline(always)]
    pub unsafe fn set(self, i: usize, value: T) {
        debug_assert!(i < self.len);
        *self.ptr.add(i) = value;
    }
    /// # Safety
    /// `i < len`; as [`Col::set`], for the lifetime of the reference.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn at_mut<'a>(self, i: usize) -> &'a mut T {
        debug_assert!(i < self.len);
        &mut *self.ptr.add(i)
    }
    /// The whole column for reading.
    /// # Safety
    /// No thread writes any element while the slice lives.
    #[inline(always)]
    pub unsafe fn all<'a>(self) -> &'a [T] {
        std::slice::from_raw_parts(self.ptr, self.len)
    }
    /// Elements `r` for reading.
    /// # Safety
    /// `r` in bounds; no thread writes them while the slice lives.
    #[inline(always)]
    pub unsafe fn range<'a>(self, r: std::ops::Range<usize>) -> &'a [T] {
        assert!(r.start <= r.end && r.end <= self.len, "Col::range: {r:?} outside 0..{}", self.len);
        std::slice::from_raw_parts(self.ptr.add(r.start), r.end - r.start)
    }
    /// Elements `r` for writing.
    /// # Safety
    /// `r` in bounds; no other thread reads or writes them while the slice lives.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn range_mut<'a>(self, r: std::ops::Range<usize>) -> &'a mut [T] {
        assert!(r.start <= r.end && r.end <= self.len, "Col::range_mut: {r:?} outside 0..{}", self.len);
        std::slice::from_raw_parts_mut(self.ptr.add(r.start), r.end - r.start)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn barrier_orders_phases() {
        // Each thread writes its slot in phase 1; after the barrier every thread must see all of
        // them; repeated so that a barrier that let a thread through early would show.
        let t = 3;
        let b = SpinBarrier::new(t);
        let mut slots = vec![0usize; t];
        let col = Col::new(&mut slots);
        std::thread::scope(|s| {
            for k in 0..t {
                let b = &b;
                s.spawn(move || {
                    for round in 1..=2000usize {
                        unsafe { col.set(k, round) };
                        b.wait();
                        for j in 0..t {
                            assert_eq!(unsafe { col.get(j) }, round, "thread {k} saw slot {j} stale in round {round}");
                        }
                        b.wait();
                    }
                });
            }
        });
    }
}
