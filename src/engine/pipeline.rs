//! Event selection and the prefetch pipeline: the run loop pops the calendar's next event,
//! checks for collapse, hints the next events' data (from `PREFETCH_MIN_DISKS` disks on) and
//! hands the event to processing; samples fall between events at k·Δt.

use super::*;

/// Prefetching pays from this many disks on: measured on these machines (2 MiB of L2 a core),
/// +25–38% at N = 65536 and 262144 with the huge pages, within noise (±5%) at N = 16384, where
/// the arrays (2.9 MB) are mostly in cache and the hints only cost instructions.
pub(super) const PREFETCH_MIN_DISKS: usize = 24_000;

/// Heap positions whose disks' own records are prefetched (positions 1..7: three heap levels,
/// the next few events), and those whose cells and partner are prefetched too (1..3: the next
/// event is one of them unless the events just scheduled come first).
pub(super) const PREFETCH_NEAR: usize = 7;

pub(super) const PREFETCH_NEXT: usize = 3;

/// Ask for the cache line holding `p` (a hint: any address is allowed, none is read).
#[inline(always)]
pub(super) fn prefetch_line(p: *const u8) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        // SAFETY: a prefetch never faults and changes no value, whatever the address.
        unsafe { _mm_prefetch::<_MM_HINT_T0>(p as *const i8) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// [`prefetch_line`] for both lines a record may straddle (its first and its last byte): a
/// 40-byte flight starting in the last 24 bytes of a line ends in the next one.
#[inline(always)]
pub(super) fn prefetch_record<T>(p: *const T) {
    prefetch_line(p as *const u8);
    prefetch_line((p as *const u8).wrapping_add(std::mem::size_of::<T>() - 1));
}

/// Piston pieces a prediction scans before it schedules a re-check instead.
pub(super) const PISTON_PIECES: usize = 6;

impl Engine {
    /// Run until simulated time `until`, feeding `sink`. Samples fall at k·Δt for every k with
    /// k·Δt ≤ `until`; at each one every disk is synchronised first. However the run ends
    /// (completed, stopped by the sink, or an error), [`Engine::state`] then holds every
    /// disk's current flight.
    pub fn run<S: Sink>(&mut self, until: Real, sink: &mut S) -> Result<RunEnd, EngineError> {
        let end = self.run_events(until, sink);
        self.publish();
        end
    }

    pub(super) fn run_events<S: Sink>(
        &mut self,
        until: Real,
        sink: &mut S,
    ) -> Result<RunEnd, EngineError> {
        let dt = self.scene.sample_interval;
        let last_k = (until / dt * (1.0 + 1e-12)).floor() as u64;
        // The next sample's time, kept between events (not recomputed from its index).
        let sample_after = |e: &Engine| {
            if e.next_sample <= last_k {
                e.sample_time(e.next_sample)
            } else {
                Real::INFINITY
            }
        };
        let mut t_sample = sample_after(self);
        loop {
            if self.stats.popped >= self.next_renumber {
                self.renumber();
            }
            let (i, t_ev) = self.queue.peek();
            if t_sample <= t_ev && t_sample.is_finite() {
                let k = self.next_sample;
                self.next_sample += 1;
                self.now = t_sample.max(self.now);
                self.synchronise(self.now);
                t_sample = sample_after(self);
                if sink.sample(&self.sample_view(k, self.now)) == Flow::Stop {
                    return Ok(RunEnd::Stopped);
                }
                continue;
            }
            if t_ev > until {
                self.now = self.now.max(until);
                return Ok(RunEnd::Completed);
            }
            self.now = t_ev;
            // Collapse detection: simulated time must advance by `stall_progress` within
            // `stall_window` events; an inelastic collapse piles up collisions at one instant.
            self.stall_events += 1;
            if t_ev - self.stall_anchor > self.stall_progress {
                self.stall_anchor = t_ev;
                self.stall_events = 0;
            } else if self.stall_events > self.stall_window {
                return Err(EngineError::Stalled {
                    time: t_ev,
                    events: self.stall_events,
                    progress: self.stall_progress,
                    guard: self.scene.guard,
                });
            }
            self.queue.popped();
            if self.prefetch {
                self.queue.look_ahead();
                self.prefetch_upcoming();
            } else {
                self.prefetch_next_records();
            }
            if self.process(i as usize, t_ev, sink)? == Flow::Stop {
                return Ok(RunEnd::Stopped);
            }
        }
    }

    /// Software pipelining for large N. Events come in time order, which is random in space, so
    /// at large N nearly everything an event reads is a cache miss, and the misses form chains
    /// (a disk's record gives its cell, the cell its members, a member its flight) that the
    /// processor cannot overlap on its own. The calendar's current-bucket heap says which
    /// disks come next: their records are requested a few events ahead, and for the next one
    /// or two, whose records have arrived by then, the cells of their block and their
    /// candidate partner. When an event is processed its data is mostly in cache, and the
    /// misses that remain overlap. Only hints: no value and no order depends on them.
    #[inline(always)]
    pub(super) fn prefetch_upcoming(&self) {
        for p in self.queue.upcoming(PREFETCH_NEAR) {
            let p = p as usize;
            prefetch_line(self.hot.as_ptr().wrapping_add(p) as *const u8);
            prefetch_record(self.origin.as_ptr().wrapping_add(p));
            prefetch_line(self.ext.as_ptr().wrapping_add(p) as *const u8);
            prefetch_line(self.queue.record_ptr(p as u32));
        }
        for p in self.queue.upcoming(PREFETCH_NEXT) {
            let p = p as usize;
            let h = self.hot[p];
            // The block's three rows, from the cell left of centre (no wrap at the row ends
            // and none below the first row or above the last: a hint may miss).
            let (nx, ny) = (self.cells.nx, self.cells.ny);
            let y = if self.cells.periodic_y {
                wrap_cell(h.cy, ny)
            } else {
                h.cy.clamp(0, ny - 1)
            };
            let c = (y * nx + wrap_cell(h.cx, nx)) as isize;
            for row in [c - nx as isize, c, c + nx as isize] {
                let (count, members) = self.cells.cell_ptrs(row - 1);
                prefetch_line(count);
                prefetch_line(members);
                prefetch_line(members.wrapping_add(47));
            }
            if h.synced {
                let ext = self.ext[p] as usize;
                prefetch_line(self.state.disks.as_ptr().wrapping_add(ext) as *const u8);
            }
            if h.pending == Kind::Disk {
                let j = h.cand_partner as usize;
                prefetch_line(self.hot.as_ptr().wrapping_add(j) as *const u8);
                prefetch_record(self.origin.as_ptr().wrapping_add(j));
                prefetch_line(self.ext.as_ptr().wrapping_add(j) as *const u8);
            }
        }
    }

    /// The small-N hint: the records (`hot`, `ext`, calendar record) of the disks at heap
    /// positions 1 and 2, one of which is usually the next event, and for the earlier of the
    /// two, if it holds a collision, its partner's record and flight origin (its own record was
    /// hinted an event ago). Below [`PREFETCH_MIN_DISKS`] everything is in L2 but not in L1, and an event
    /// starts with a chain of dependent loads (its record, its partner's, their flights);
    /// this takes the first links off the chain, where the full pipeline's extra work does
    /// not pay. Measured in interleaved runs (best and upper quartile of 12 at N = 4096, of 8
    /// at 16384): the records alone +0.5–1% and +2–4%; the partner's on top, +1–2.5% and
    /// +1–3%; the calendar records on top, neutral (upper quartile and median +0.5–1%).
    /// Hinting the partner's `ext` instead of its origin, all three disks' origins, or the
    /// kept candidate's partner before a crossing measured slower.
    #[inline(always)]
    pub(super) fn prefetch_next_records(&self) {
        for p in self.queue.upcoming(3) {
            let p = p as usize;
            prefetch_line(self.hot.as_ptr().wrapping_add(p) as *const u8);
            prefetch_line(self.ext.as_ptr().wrapping_add(p) as *const u8);
            prefetch_line(self.queue.record_ptr(p as u32));
        }
        if let Some(p) = self.queue.next_after_top() {
            let h = self.hot[p as usize];
            if h.pending == Kind::Disk {
                let j = h.cand_partner as usize;
                prefetch_line(self.hot.as_ptr().wrapping_add(j) as *const u8);
                prefetch_record(self.origin.as_ptr().wrapping_add(j));
            }
        }
    }
}
