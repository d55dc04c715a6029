//! The event calendar: one pending event per particle, keyed by (time, particle id) in a total
//! order (`f64::total_cmp`, then the id), so the pop sequence is the same for every
//! implementation and every run.
//!
//! [`EventQueue`] is a calendar (bucket) queue after Paul (2007, "A complexity O(1) priority
//! queue for event driven molecular dynamics simulations", J. Comput. Phys. 221, 615), as in
//! Smallenburg's EDMD: time is cut into buckets of width `w`; an event in a future bucket sits
//! unsorted in that bucket's doubly linked list (O(1) insert and delete), events beyond the
//! calendar's window wait in an overflow list, and only the events of the *current* bucket are
//! kept sorted, in a small indexed binary heap. Buckets are ordered by time and the heap orders
//! exactly by (time bits, id), so the pop sequence is the same total order as the reference's:
//! the bucket width only changes the work, never the order. It replaced an indexed 4-ary heap
//! over all particles (O(log N) per update, ~25% of the run time at N = 4096 and growing with N).
//!
//! The lists are cheap in instructions but their natural code is branchy in data-dependent,
//! unpredictable ways (is the particle first in its list? last? does the new time fall in the
//! window or in the overflow list?): a couple of mispredictions (~15–20 cycles each) per set,
//! more than the list work itself. So they are written without those branches: every list
//! ends at a scratch record (`nil`, one past the particles), so "set the next particle's
//! `prev`" needs no test; a particle's `prev` names the *slot* that links to it (the previous
//! particle's `next`, or a list head, tagged by `HEAD_TAG`), and the store goes to an address
//! chosen with a conditional move; the overflow list is simply one more head slot, chosen
//! against the bucket's slot the same way. This costs one record (24 bytes) and one head, not
//! a sentinel record per bucket (which would add ~50 bytes per particle).
//!
//! [`ReferenceQueue`] is the slow, obviously correct version (a linear scan) that the
//! differential tests compare it against.

use super::prefetch_line as prefetch;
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
    /// Set the time of particle `i` (never negative).
    fn set(&mut self, i: u32, t: Real);
    /// The earliest (particle, time). Takes `&mut self`: the calendar may advance its current
    /// bucket (which changes no order).
    fn peek(&mut self) -> (u32, Real);
}

/// Time key: event times are never negative (they are at or after `now ≥ 0`), and for
/// non-negative floats (and +∞) the IEEE bit patterns order exactly as `total_cmp` does, so one
/// integer comparison of (bits, id) is the total order.
#[inline(always)]
fn key_of(t: Real) -> u64 {
    debug_assert!(!(t < 0.0), "event times are never negative");
    // `+ 0.0` turns a −0 into +0.
    (t + 0.0).to_bits()
}

/// `loc` of a particle in the current-bucket heap or at +∞ (a particle in a list has the
/// list's slot in `head` as its `loc`: a bucket slot, or `nb` for the overflow list).
const LOC_HEAP: u32 = u32::MAX;
const LOC_NEVER: u32 = u32::MAX - 1;
/// A `prev` with this bit set names a list head (`head[prev & !HEAD_TAG]`), otherwise the
/// previous particle: either way the `u32` slot that holds the link to this particle.
const HEAD_TAG: u32 = 1 << 31;

/// Where bucket indices saturate (2⁶², exact in f64 and in i64).
const BUCKET_MAX: f64 = (1u64 << 62) as f64;

/// Target mean number of events per bucket popped; the width is re-tuned towards it.
const TARGET_PER_BUCKET: f64 = 4.0;

/// One particle's entry: time key, list links, and where it is (`loc`: a bucket slot or
/// `LOC_*`). One record (24 bytes) instead of four arrays: a set or a list step touches one
/// cache line per particle, which matters once N outgrows the caches (list neighbours are
/// random particles).
#[derive(Debug, Clone, Copy)]
struct Node {
    key: u64,
    /// In a list: the next particle (the scratch node `nil` at the end).
    next: u32,
    /// In a list: the slot that links to this particle (the previous particle, or
    /// `HEAD_TAG | s` for `head[s]`). In the heap: the heap slot.
    prev: u32,
    loc: u32,
    /// The particle's external id: ties in time are broken by it (see [`EventQueue::renumber`]).
    ext: u32,
}

/// A heap entry: time key, external id and particle packed as `key·2⁶⁴ + ext·2³² + particle`,
/// so one `u128` comparison (`cmp` + `sbb`) is the order by (key, external id); the particle is
/// a function of the external id, so it never decides. (A `(u64, u32, u32)` tuple compares
/// field by field.)
type Entry = u128;

#[inline(always)]
fn entry(key: u64, ext: u32, i: u32) -> Entry {
    ((key as u128) << 64) | ((ext as u128) << 32) | i as u128
}

#[inline(always)]
fn entry_key(e: Entry) -> u64 {
    (e >> 64) as u64
}

#[inline(always)]
fn entry_particle(e: Entry) -> u32 {
    e as u32
}

/// Calendar queue over particles (see the module docs).
#[derive(Debug, Clone)]
pub struct EventQueue {
    /// The particles' records, then one scratch record (index `nil`, = the number of
    /// particles) that ends every list: its `prev` is written (never read) by the branch-free
    /// list operations.
    node: Vec<Node>,
    /// First particle of each bucket's list (slots `0..nb`), then of the overflow list
    /// (slot `nb`); `nil` for an empty list.
    head: Vec<u32>,
    nil: u32,
    /// Current bucket's events, a binary min-heap of (key, external id, particle).
    heap: Vec<Entry>,
    /// Absolute index of the current bucket, and the end of the calendar's window (events with
    /// bucket index ≥ `end` wait in the overflow list; `end` moves by `nb` at each revolution).
    cur: u64,
    end: u64,
    inv_w: f64,
    mask: u64,
    /// Events in bucket lists and in the overflow list.
    in_buckets: usize,
    in_overflow: usize,
    /// Pops since the last re-tune (and the bucket where that revolution started).
    pops: u64,
    rev_start: u64,
    /// Where [`EventQueue::look_ahead`] is: a record of bucket `ahead_bucket`'s list, or
    /// `nil` at a list's end.
    ahead: u32,
    ahead_bucket: u64,
}

impl EventQueue {
    /// Absolute bucket index of a time key (+∞ and huge times saturate at [`BUCKET_MAX`], far
    /// beyond any window: `tune` and `retune` keep the current bucket below 10¹⁵). Monotone in
    /// the key, which is all the order needs. Clamped first, then converted with one
    /// `cvttsd2si`: a saturating `as u64` is a dozen instructions, on every file.
    #[inline(always)]
    fn bucket(&self, key: u64) -> u64 {
        let b = Real::from_bits(key) * self.inv_w;
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::*;
            // SAFETY: SSE2 is part of x86-64. `minsd` gives BUCKET_MAX for b ≥ BUCKET_MAX (and
            // NaN, which no time is); a time is never negative, so the result is in range.
            unsafe { _mm_cvttsd_si64(_mm_min_sd(_mm_set_sd(b), _mm_set_sd(BUCKET_MAX))) as u64 }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            b.min(BUCKET_MAX) as u64
        }
    }

    #[inline(always)]
    fn heap_place(&mut self, k: usize, e: Entry) {
        self.heap[k] = e;
        self.node[entry_particle(e) as usize].prev = k as u32;
    }

    #[inline]
    fn sift_up(&mut self, mut k: usize, e: Entry) {
        while k > 0 {
            let parent = (k - 1) / 2;
            let p = self.heap[parent];
            if e < p {
                self.heap_place(k, p);
                k = parent;
            } else {
                break;
            }
        }
        self.heap_place(k, e);
    }

    #[inline]
    fn sift_down(&mut self, mut k: usize, e: Entry) {
        let n = self.heap.len();
        loop {
            let l = 2 * k + 1;
            if l >= n {
                break;
            }
            let mut c = l;
            if l + 1 < n && self.heap[l + 1] < self.heap[l] {
                c = l + 1;
            }
            let ce = self.heap[c];
            if ce < e {
                self.heap_place(k, ce);
                k = c;
            } else {
                break;
            }
        }
        self.heap_place(k, e);
    }

    #[inline]
    fn heap_push(&mut self, e: Entry) {
        self.heap.push(e);
        let k = self.heap.len() - 1;
        self.sift_up(k, e);
    }

    #[inline]
    fn heap_remove(&mut self, k: usize) {
        let last = self.heap.pop().expect("heap entry exists");
        if k < self.heap.len() {
            if last < self.heap[k] {
                self.sift_up(k, last);
            } else {
                self.sift_down(k, last);
            }
        }
    }

    /// Slot of the overflow list in `head`.
    #[inline(always)]
    fn overflow_slot(&self) -> u32 {
        (self.head.len() - 1) as u32
    }

    /// Push particle `i` on list `s` (a slot of `head`). No branch: an empty list's head is
    /// `nil`, whose `prev` is scratch.
    #[inline(always)]
    fn list_push(&mut self, s: u32, i: u32) {
        let h = self.head[s as usize];
        self.node[i as usize].next = h;
        self.node[i as usize].prev = HEAD_TAG | s;
        self.node[h as usize].prev = i;
        self.head[s as usize] = i;
    }

    /// Store `v` in the link slot `p` (a `prev` value: a particle's `next`, or a list head).
    /// The two addresses are computed and one is chosen without a branch: whether a particle
    /// is first in its list is a coin flip, a misprediction every other unlink.
    #[inline(always)]
    fn write_link(&mut self, p: u32, v: u32) {
        let in_node = (self.node.as_mut_ptr() as *mut u8).wrapping_add(
            (p as usize) * std::mem::size_of::<Node>() + std::mem::offset_of!(Node, next),
        ) as *mut u32;
        let in_head = self
            .head
            .as_mut_ptr()
            .wrapping_add((p & !HEAD_TAG) as usize);
        let dst = std::hint::select_unpredictable(p & HEAD_TAG != 0, in_head, in_node);
        debug_assert!(if p & HEAD_TAG != 0 {
            ((p & !HEAD_TAG) as usize) < self.head.len()
        } else {
            (p as usize) < self.node.len()
        });
        // SAFETY: `p` is the `prev` of a particle in a list, which by the list invariant is
        // either a record index below `node.len()` (then `dst` is that record's `next` field)
        // or `HEAD_TAG | s` with `s < head.len()` (then `dst` is `head[s]`); the other,
        // unchosen address is never dereferenced. No reference into either vector is live.
        unsafe { *dst = v }
    }

    /// Take particle `i` out of wherever it is.
    #[inline(always)]
    fn unlink(&mut self, i: u32) {
        let loc = self.node[i as usize].loc;
        if loc < LOC_NEVER {
            // In a list: no branch on the neighbours or on which list.
            let (n, p) = (self.node[i as usize].next, self.node[i as usize].prev);
            self.write_link(p, n);
            self.node[n as usize].prev = p;
            let over = (loc == self.overflow_slot()) as usize;
            self.in_overflow -= over;
            self.in_buckets -= 1 - over;
        } else if loc == LOC_HEAP {
            let k = self.node[i as usize].prev as usize;
            self.heap_remove(k);
        }
    }

    /// File particle `i` (whose key is set) by its bucket.
    #[inline(always)]
    fn file(&mut self, i: u32) {
        let key = self.node[i as usize].key;
        if key == Real::INFINITY.to_bits() {
            self.node[i as usize].loc = LOC_NEVER;
            return;
        }
        let a = self.bucket(key);
        if a <= self.cur {
            self.node[i as usize].loc = LOC_HEAP;
            let ext = self.node[i as usize].ext;
            self.heap_push(entry(key, ext, i));
        } else {
            // A future bucket or the overflow list (one set in six): chosen without a branch.
            let in_window = a < self.end;
            let s = std::hint::select_unpredictable(
                in_window,
                (a & self.mask) as u32,
                self.overflow_slot(),
            );
            self.node[i as usize].loc = s;
            self.list_push(s, i);
            self.in_buckets += in_window as usize;
            self.in_overflow += !in_window as usize;
        }
    }

    /// Move the overflow events that now fall inside the window into their buckets.
    fn drain_overflow(&mut self) {
        let o = self.overflow_slot() as usize;
        let mut i = std::mem::replace(&mut self.head[o], self.nil);
        self.in_overflow = 0;
        while i != self.nil {
            let n = self.node[i as usize].next;
            self.file(i);
            i = n;
        }
    }

    /// Re-file every particle with bucket width `w` (changes no order, only the work).
    fn rebuild(&mut self, w: f64, cur_time: f64) {
        let n = self.len();
        self.inv_w = 1.0 / w;
        let nb = self.mask + 1;
        let nil = self.nil;
        self.head.iter_mut().for_each(|h| *h = nil);
        self.heap.clear();
        self.in_buckets = 0;
        self.in_overflow = 0;
        self.cur = (cur_time * self.inv_w) as u64;
        self.end = (self.cur / nb + 1) * nb;
        self.pops = 0;
        self.rev_start = self.cur;
        for i in 0..n as u32 {
            self.file(i);
        }
    }

    /// Advance to the next bucket holding events and load it into the heap. Called with an
    /// empty heap and at least one finite event.
    fn advance(&mut self) {
        let nb = self.mask + 1;
        loop {
            if self.in_buckets == 0 {
                // Nothing in the window: jump straight to the earliest overflow event's bucket.
                let mut a_min = u64::MAX;
                let mut i = self.head[self.overflow_slot() as usize];
                while i != self.nil {
                    a_min = a_min.min(self.bucket(self.node[i as usize].key));
                    i = self.node[i as usize].next;
                }
                self.cur = a_min;
                self.end = (a_min / nb + 1) * nb;
                self.pops = 0;
                self.rev_start = a_min;
                self.drain_overflow();
                if !self.heap.is_empty() {
                    return;
                }
                continue;
            }
            self.cur += 1;
            if self.cur >= self.end {
                self.end += nb;
                self.retune();
                self.drain_overflow();
            }
            let s = (self.cur & self.mask) as usize;
            let mut i = std::mem::replace(&mut self.head[s], self.nil);
            while i != self.nil {
                let n = self.node[i as usize].next;
                self.in_buckets -= 1;
                self.node[i as usize].loc = LOC_HEAP;
                let (key, ext) = (self.node[i as usize].key, self.node[i as usize].ext);
                self.heap_push(entry(key, ext, i));
                i = n;
            }
            if !self.heap.is_empty() {
                // The next bucket's list is a pointer chase from its head: start it now (and
                // `look_ahead` goes on with it).
                self.ahead_bucket = self.cur + 1;
                self.ahead = self.head[(self.ahead_bucket & self.mask) as usize];
                prefetch(self.record_ptr(self.ahead));
                return;
            }
        }
    }

    /// At the end of a revolution: if the buckets served held far more or far fewer events than
    /// the target, change the width (a full re-file, O(N), at most once per revolution).
    fn retune(&mut self) {
        let buckets = (self.cur - self.rev_start).max(1) as f64;
        let per = self.pops as f64 / buckets;
        let w = 1.0 / self.inv_w;
        if self.pops > 64 && !(0.25 * TARGET_PER_BUCKET..=4.0 * TARGET_PER_BUCKET).contains(&per) {
            let t = self.cur as f64 * w;
            let new_w = w * TARGET_PER_BUCKET / per.max(1e-3);
            if new_w.is_finite() && new_w > 0.0 && (t / new_w) < 1e15 {
                self.rebuild(new_w, t);
                return;
            }
        }
        self.pops = 0;
        self.rev_start = self.cur;
    }

    /// Choose the bucket width from the pending events (mean time ahead of `now` over the
    /// number of particles, times the target), then re-file everything.
    pub fn tune(&mut self, now: Real) {
        let mut sum = 0.0;
        let mut count = 0usize;
        for nd in &self.node[..self.len()] {
            let t = Real::from_bits(nd.key);
            if t.is_finite() {
                sum += (t - now).max(0.0);
                count += 1;
            }
        }
        let n = self.len().max(1) as f64;
        let mean = if count > 0 { sum / count as f64 } else { 0.0 };
        let mut w = TARGET_PER_BUCKET * mean / n;
        if !(w.is_finite() && w > 0.0) || now / w > 1e15 {
            w = 1.0;
        }
        self.rebuild(w, now);
        // Before the first tuning every event may have sat in the current bucket's heap;
        // give that memory back (the heap holds a few events per bucket from now on).
        self.heap.shrink_to((4 * self.heap.len()).max(64));
    }

    pub fn len(&self) -> usize {
        self.nil as usize
    }

    pub fn is_empty(&self) -> bool {
        self.nil == 0
    }

    /// Time currently stored for particle `i`.
    pub fn time_of(&self, i: u32) -> Real {
        Real::from_bits(self.node[i as usize].key)
    }

    /// Heap bytes held.
    pub fn bytes(&self) -> usize {
        self.node.capacity() * std::mem::size_of::<Node>()
            + self.head.capacity() * 4
            + self.heap.capacity() * 16
    }
}

impl Calendar for EventQueue {
    fn with_len(n: usize) -> Self {
        // Twice as many buckets as particles: the window then reaches ~8 mean event horizons
        // ahead (with as many buckets as particles, a quarter of all sets went to the
        // overflow list, and came back out of it at every revolution).
        let nb = (2 * n).next_power_of_two().max(64);
        assert!(
            n < HEAD_TAG as usize - 1,
            "particle indices fit below HEAD_TAG"
        );
        let nil = n as u32;
        let mut q = EventQueue {
            node: super::huge::filled(
                n + 1,
                Node {
                    key: key_of(Real::INFINITY),
                    next: nil,
                    prev: nil,
                    loc: LOC_NEVER,
                    ext: 0,
                },
            ),
            head: super::huge::filled(nb + 1, nil),
            nil,
            heap: Vec::with_capacity(64),
            cur: 0,
            end: nb as u64,
            inv_w: 1.0,
            mask: nb as u64 - 1,
            in_buckets: 0,
            in_overflow: 0,
            pops: 0,
            rev_start: 0,
            ahead: nil,
            ahead_bucket: 0,
        };
        for (i, nd) in q.node.iter_mut().enumerate() {
            nd.ext = i as u32;
        }
        q.rebuild(1.0, 0.0);
        q
    }

    #[inline]
    fn set(&mut self, i: u32, t: Real) {
        self.unlink(i);
        self.node[i as usize].key = key_of(t);
        self.file(i);
    }

    #[inline]
    fn peek(&mut self) -> (u32, Real) {
        if self.heap.is_empty() {
            if self.in_buckets + self.in_overflow == 0 {
                // Everything at +∞: the lowest id, as the total order says.
                return (
                    if self.is_empty() {
                        0
                    } else {
                        self.lowest_never()
                    },
                    Real::INFINITY,
                );
            }
            self.advance();
        }
        let e = self.heap[0];
        (entry_particle(e), Real::from_bits(entry_key(e)))
    }
}

impl EventQueue {
    /// The particle with the lowest external id at +∞ (only asked when nothing finite is
    /// left).
    fn lowest_never(&self) -> u32 {
        let mut best: Option<(u32, u32)> = None;
        for (i, nd) in self.node[..self.len()].iter().enumerate() {
            if nd.loc == LOC_NEVER && best.is_none_or(|(e, _)| nd.ext < e) {
                best = Some((nd.ext, i as u32));
            }
        }
        best.map_or(0, |(_, i)| i)
    }

    /// Rename the particles: particle `old` becomes `new_of_old[old]` (a permutation), keeping
    /// its time and external id, so the pop sequence (by time, then external id) is unchanged;
    /// then re-file everything from `now` (no pending time is earlier) at the same width.
    pub fn renumber(&mut self, new_of_old: &[u32], now: Real) {
        assert_eq!(new_of_old.len(), self.len());
        // Permute in place from a copy: `self.node` keeps its (huge-page) allocation (the
        // scratch record at the end stays where it is).
        let old = self.node[..self.len()].to_vec();
        for (o, &new) in new_of_old.iter().enumerate() {
            self.node[new as usize] = old[o];
        }
        let (pops, rev_start) = (self.pops, self.rev_start);
        self.rebuild(1.0 / self.inv_w, now);
        // Keep the width tuning's count going (the work changes, never the order).
        self.pops = pops;
        self.rev_start = rev_start.min(self.cur);
    }

    /// The particles at heap positions `1..k` of the current bucket (the top, `heap[0]`, is
    /// the event being processed; the next one sits at position 1 or 2, the few after it in
    /// the levels below). Only a hint for prefetching: it says nothing certain about the order.
    #[inline(always)]
    pub fn upcoming(&self, k: usize) -> impl Iterator<Item = u32> + '_ {
        let end = self.heap.len().min(k);
        self.heap
            .get(1..end)
            .unwrap_or(&[])
            .iter()
            .map(|&e| entry_particle(e))
    }

    /// The particle that comes after the current bucket's earliest: the earlier of the heap
    /// top's two children (unless the current event schedules an earlier one). A hint.
    #[inline(always)]
    pub fn next_after_top(&self) -> Option<u32> {
        match self.heap.get(1..self.heap.len().min(3)) {
            Some([a]) => Some(entry_particle(*a)),
            Some([a, b]) => Some(entry_particle(*a.min(b))),
            _ => None,
        }
    }

    /// The address of particle `i`'s record, for prefetching.
    #[inline(always)]
    pub fn record_ptr(&self, i: u32) -> *const u8 {
        self.node.as_ptr().wrapping_add(i as usize) as *const u8
    }

    /// One more step of the look-ahead walk through the coming buckets' lists (one record a
    /// call, the engine makes one an event at large N): the record the last step requested
    /// has arrived by now, so reading its link does not wait, and the next one is requested.
    /// When the bucket currently loaded runs out, the next bucket's list is then mostly in
    /// cache instead of a chain of misses. Only a hint: lists change under the walk (a record
    /// moved to another list or to the heap just sends it elsewhere), and it never reads past
    /// the records.
    #[inline(always)]
    pub fn look_ahead(&mut self) {
        let x = self.ahead;
        let next = if x == self.nil {
            if self.ahead_bucket + 1 >= self.end.min(self.cur + 8) {
                return;
            }
            self.ahead_bucket += 1;
            self.head[(self.ahead_bucket & self.mask) as usize]
        } else {
            self.node[x as usize].next
        };
        self.ahead = next;
        prefetch(self.record_ptr(next));
    }

    /// Count one pop (for the width tuning). The engine calls it once per processed event.
    #[inline(always)]
    pub fn popped(&mut self) {
        self.pops += 1;
    }
}

/// The reference calendar: a plain array and a linear scan.
#[derive(Debug, Clone)]
pub struct ReferenceQueue {
    times: Vec<Real>,
}

impl Calendar for ReferenceQueue {
    fn with_len(n: usize) -> Self {
        ReferenceQueue {
            times: vec![Real::INFINITY; n],
        }
    }
    fn set(&mut self, i: u32, t: Real) {
        self.times[i as usize] = t;
    }
    fn peek(&mut self) -> (u32, Real) {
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

    /// Differential test: random updates (including ties, +∞, zero and repeated times, times
    /// before the current minimum, times far beyond the calendar's window) give the same minimum
    /// in the calendar and in the linear-scan reference after every operation.
    #[test]
    fn calendar_agrees_with_reference_on_random_updates() {
        for &n in &[1usize, 2, 5, 17, 300] {
            let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
            let mut fast = EventQueue::with_len(n);
            let mut slow = ReferenceQueue::with_len(n);
            for step in 0..20_000 {
                let i = rng.random_range(0..n) as u32;
                let t = match rng.random_range(0..7) {
                    0 => Real::INFINITY,
                    1 => 0.0,
                    2 => rng.random_range(0..8) as Real, // many ties
                    3 => rng.random::<Real>() * 1e6,     // far beyond the window
                    _ => rng.random::<Real>() * 100.0,
                };
                fast.set(i, t);
                slow.set(i, t);
                if step % 3000 == 0 {
                    fast.tune(rng.random::<Real>() * 10.0);
                }
                let (a, ta) = fast.peek();
                let (b, tb) = slow.peek();
                assert_eq!((a, ta.to_bits()), (b, tb.to_bits()));
                assert_eq!(fast.time_of(i).to_bits(), t.to_bits());
            }
        }
    }

    /// Renumbering (a random permutation of the particles, at random moments) changes no pop:
    /// ties in time are broken by external id, whatever the internal numbers.
    #[test]
    fn renumbered_calendar_agrees_with_reference() {
        use rand::seq::SliceRandom;
        for &n in &[1usize, 2, 17, 300] {
            let mut rng = ChaCha8Rng::seed_from_u64(n as u64 + 5);
            let mut fast = EventQueue::with_len(n);
            let mut slow = ReferenceQueue::with_len(n);
            // internal -> external, as the engine keeps it.
            let mut ext: Vec<u32> = (0..n as u32).collect();
            let mut int_of_ext: Vec<u32> = (0..n as u32).collect();
            let mut now = 0.0;
            for step in 0..20_000 {
                let e = rng.random_range(0..n) as u32;
                let t = match rng.random_range(0..5) {
                    0 => Real::INFINITY,
                    1 => now,                                  // ties with now
                    2 => now + rng.random_range(0..4) as Real, // many ties
                    _ => now + rng.random::<Real>() * 10.0,
                };
                fast.set(int_of_ext[e as usize], t);
                slow.set(e, t);
                if step % 500 == 0 {
                    let mut new_of_old: Vec<u32> = (0..n as u32).collect();
                    new_of_old.shuffle(&mut rng);
                    fast.renumber(&new_of_old, now);
                    let mut e2 = vec![0; n];
                    for (old, &new) in new_of_old.iter().enumerate() {
                        e2[new as usize] = ext[old];
                    }
                    ext = e2;
                    for (i, &x) in ext.iter().enumerate() {
                        int_of_ext[x as usize] = i as u32;
                    }
                }
                let (a, ta) = fast.peek();
                let (b, tb) = slow.peek();
                assert_eq!((ext[a as usize], ta.to_bits()), (b, tb.to_bits()));
                if ta.is_finite() && rng.random_range(0..2) == 0 {
                    // Pop it (a monotone clock).
                    now = ta;
                    fast.popped();
                    let t = now + rng.random::<Real>();
                    fast.set(a, t);
                    slow.set(b, t);
                }
            }
        }
    }

    /// The engine's use: pop the minimum and push it later (a monotone simulation clock), with
    /// widths far too small and far too large, so the re-tuning and overflow paths run.
    #[test]
    fn calendar_agrees_with_reference_as_a_clock() {
        for &(n, w) in &[(1usize, 1.0), (7, 1e-9), (100, 1e3), (1000, 0.01)] {
            let mut rng = ChaCha8Rng::seed_from_u64(n as u64 + 99);
            let mut fast = EventQueue::with_len(n);
            let mut slow = ReferenceQueue::with_len(n);
            for i in 0..n as u32 {
                let t = rng.random::<Real>();
                fast.set(i, t);
                slow.set(i, t);
            }
            fast.rebuild(w, 0.0);
            for _ in 0..50_000 {
                let (a, ta) = fast.peek();
                let (b, tb) = slow.peek();
                assert_eq!((a, ta.to_bits()), (b, tb.to_bits()));
                fast.popped();
                let t = match rng.random_range(0..10) {
                    0 => Real::INFINITY,
                    1 => ta, // a tie with now
                    2 => ta + rng.random::<Real>() * 100.0,
                    _ => ta + rng.random::<Real>() * 0.01,
                };
                // Sometimes move another particle too (a partner's re-prediction).
                let j = rng.random_range(0..n) as u32;
                let tj = ta + rng.random::<Real>() * 0.1;
                fast.set(a, t);
                slow.set(a, t);
                fast.set(j, tj);
                slow.set(j, tj);
            }
        }
    }
}
