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

/// Heap entry: the time's bits and the particle id. Event times are never negative (they are
/// at or after `now ≥ 0`), and for non-negative floats (and +∞) the IEEE bit patterns order
/// exactly as `total_cmp` does, so one integer comparison of (bits, id) is the total order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct Entry {
    key: u64,
    id: u32,
}

#[inline(always)]
fn key_of(t: Real) -> u64 {
    debug_assert!(!(t < 0.0), "event times are never negative");
    // `+ 0.0` turns a −0 into +0.
    (t + 0.0).to_bits()
}

/// Indexed 4-ary min-heap over particles.
#[derive(Debug, Clone)]
pub struct EventQueue {
    heap: Vec<Entry>,
    slot: Vec<u32>,
}

impl EventQueue {
    #[inline(always)]
    fn place(&mut self, k: usize, e: Entry) {
        self.heap[k] = e;
        self.slot[e.id as usize] = k as u32;
    }

    #[inline]
    fn sift_up(&mut self, mut k: usize, e: Entry) {
        while k > 0 {
            let parent = (k - 1) / ARITY;
            let p = self.heap[parent];
            if e < p {
                self.place(k, p);
                k = parent;
            } else {
                break;
            }
        }
        self.place(k, e);
    }

    #[inline]
    fn sift_down(&mut self, mut k: usize, e: Entry) {
        let n = self.heap.len();
        loop {
            let first = ARITY * k + 1;
            if first >= n {
                break;
            }
            let last = (first + ARITY).min(n);
            let mut best = first;
            let mut be = self.heap[first];
            for c in first + 1..last {
                let ce = self.heap[c];
                if ce < be {
                    best = c;
                    be = ce;
                }
            }
            if be < e {
                self.place(k, be);
                k = best;
            } else {
                break;
            }
        }
        self.place(k, e);
    }

    pub fn len(&self) -> usize {
        self.heap.len()
    }

    pub fn is_empty(&self) -> bool {
        self.heap.is_empty()
    }

    /// Time currently stored for particle `i`.
    pub fn time_of(&self, i: u32) -> Real {
        Real::from_bits(self.heap[self.slot[i as usize] as usize].key)
    }
}

impl Calendar for EventQueue {
    fn with_len(n: usize) -> Self {
        EventQueue {
            heap: (0..n as u32).map(|id| Entry { key: key_of(Real::INFINITY), id }).collect(),
            slot: (0..n as u32).collect(),
        }
    }

    #[inline]
    fn set(&mut self, i: u32, t: Real) {
        let k = self.slot[i as usize] as usize;
        let e = Entry { key: key_of(t), id: i };
        if e < self.heap[k] {
            self.sift_up(k, e);
        } else {
            self.sift_down(k, e);
        }
    }

    #[inline(always)]
    fn peek(&self) -> (u32, Real) {
        let e = self.heap[0];
        (e.id, Real::from_bits(e.key))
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
                let t = match rng.random_range(0..5) {
                    0 => Real::INFINITY,
                    1 => 0.0,
                    2 => rng.random_range(0..8) as Real, // many ties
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
