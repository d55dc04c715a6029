//! The event calendar: one pending event per particle, keyed by (time, particle id) in a total
//! order (`f64::total_cmp`, then the id), so the pop sequence is the same for every
//! implementation and every run.
//!
//! [`EventQueue`] is an indexed 4-ary min-heap: a particle's entry moves in place when its
//! prediction changes (no stale entries, no deletions). [`ReferenceQueue`] is the slow, obviously
//! correct version (a linear scan) that the differential tests compare it against.

use crate::math::Real;
use std::cmp::Ordering;

/// Total order on (time, id).
#[inline(always)]
pub fn before(ta: Real, ia: u32, tb: Real, ib: u32) -> bool {
    match ta.total_cmp(&tb) {
        Ordering::Less => true,
        Ordering::Greater => false,
        Ordering::Equal => ia < ib,
    }
}

/// Behaviour shared by the fast and the reference calendar.
pub trait Calendar {
    /// A calendar holding particles `0..n`, all at time +∞.
    fn with_len(n: usize) -> Self;
    /// Set the time of particle `i`.
    fn set(&mut self, i: u32, t: Real);
    /// The earliest (particle, time).
    fn peek(&self) -> (u32, Real);
}

const ARITY: usize = 4;

/// Indexed 4-ary min-heap over particles.
#[derive(Debug, Clone)]
pub struct EventQueue {
    heap: Vec<(Real, u32)>,
    slot: Vec<u32>,
}

impl EventQueue {
    #[inline(always)]
    fn less(&self, a: usize, b: usize) -> bool {
        let (ta, ia) = self.heap[a];
        let (tb, ib) = self.heap[b];
        before(ta, ia, tb, ib)
    }

    #[inline(always)]
    fn swap(&mut self, a: usize, b: usize) {
        self.heap.swap(a, b);
        self.slot[self.heap[a].1 as usize] = a as u32;
        self.slot[self.heap[b].1 as usize] = b as u32;
    }

    #[inline]
    fn sift_up(&mut self, mut k: usize) {
        while k > 0 {
            let parent = (k - 1) / ARITY;
            if self.less(k, parent) {
                self.swap(k, parent);
                k = parent;
            } else {
                break;
            }
        }
    }

    #[inline]
    fn sift_down(&mut self, mut k: usize) {
        let n = self.heap.len();
        loop {
            let first = ARITY * k + 1;
            if first >= n {
                break;
            }
            let last = (first + ARITY).min(n);
            let mut best = first;
            for c in first + 1..last {
                if self.less(c, best) {
                    best = c;
                }
            }
            if self.less(best, k) {
                self.swap(best, k);
                k = best;
            } else {
                break;
            }
        }
    }

    pub fn len(&self) -> usize {
        self.heap.len()
    }

    pub fn is_empty(&self) -> bool {
        self.heap.is_empty()
    }

    /// Time currently stored for particle `i`.
    pub fn time_of(&self, i: u32) -> Real {
        self.heap[self.slot[i as usize] as usize].0
    }
}

impl Calendar for EventQueue {
    fn with_len(n: usize) -> Self {
        EventQueue { heap: (0..n as u32).map(|i| (Real::INFINITY, i)).collect(), slot: (0..n as u32).collect() }
    }

    #[inline]
    fn set(&mut self, i: u32, t: Real) {
        let k = self.slot[i as usize] as usize;
        let old = self.heap[k].0;
        self.heap[k].0 = t;
        if before(t, i, old, i) {
            self.sift_up(k);
        } else {
            self.sift_down(k);
        }
    }

    #[inline(always)]
    fn peek(&self) -> (u32, Real) {
        let (t, i) = self.heap[0];
        (i, t)
    }
}

/// The reference calendar: a plain array and a linear scan.
#[derive(Debug, Clone)]
pub struct ReferenceQueue {
    times: Vec<Real>,
}

impl Calendar for ReferenceQueue {
    fn with_len(n: usize) -> Self {
        ReferenceQueue { times: vec![Real::INFINITY; n] }
    }
    fn set(&mut self, i: u32, t: Real) {
        self.times[i as usize] = t;
    }
    fn peek(&self) -> (u32, Real) {
        let mut best = 0u32;
        for (i, &t) in self.times.iter().enumerate() {
            if before(t, i as u32, self.times[best as usize], best) {
                best = i as u32;
            }
        }
        (best, self.times[best as usize])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Differential test: random updates (including ties, +∞ and repeated times) give the same
    /// minimum in the heap and in the linear-scan reference after every operation.
    #[test]
    fn heap_agrees_with_reference_on_random_updates() {
        for &n in &[1usize, 2, 5, 17, 300] {
            let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
            let mut fast = EventQueue::with_len(n);
            let mut slow = ReferenceQueue::with_len(n);
            for _ in 0..20_000 {
                let i = rng.random_range(0..n) as u32;
                let t = match rng.random_range(0..4) {
                    0 => Real::INFINITY,
                    1 => rng.random_range(0..8) as Real, // many ties
                    _ => rng.random::<Real>() * 100.0,
                };
                fast.set(i, t);
                slow.set(i, t);
                let (a, ta) = fast.peek();
                let (b, tb) = slow.peek();
                assert_eq!((a, ta.to_bits()), (b, tb.to_bits()));
                assert_eq!(fast.time_of(i).to_bits(), t.to_bits());
            }
        }
    }
}
