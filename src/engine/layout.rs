//! Memory layout: renumbering the disks in cell order, and publishing flight origins into
//! the public state (every collision below `LAZY_PUBLIC_MIN_DISKS` disks, at samples and run
//! ends above). Neither changes an event.

use super::*;

/// Renumbering in cell order pays from this many disks on (below, everything is in cache).
pub(super) const RENUMBER_MIN: usize = 1;

/// Processed events per disk between renumberings: disks drift a few cells in that time.
pub(super) const RENUMBER_EVENTS_PER_DISK: u64 = 50;

/// From this many disks on, a collision writes only the flight origin and the public state
/// catches up at samples and at the end of a run ([`Engine::publish`]): at N = 262144 the
/// public state's write was 3 of the 42 cache lines a collision fetched from beyond L2, and
/// leaving it out ran +9% (best of 6 interleaved runs; +5% at 10⁶); at N = 16384, where the
/// arrays (2.9 MB) just outgrow a core's 2 MiB of L2, 6.1 against 1.2 lines a collision from
/// beyond L2 (callgrind) and +6–8% (best, upper quartile and median of two sets of 12
/// interleaved runs). Below, everything sits in L2 and the write costs little, while the
/// catching up is an extra gather at every sample: the paper's scene (500 disks, a sample
/// every ~200 collisions) ran 3–5% slower with it.
pub(super) const LAZY_PUBLIC_MIN_DISKS: usize = 8_000;

impl Engine {
    /// Bring every disk to time `t` (the canonical update), so the stored state is
    /// synchronised. Flight origins, and so every prediction and cell coordinate, stay as they
    /// are.
    pub(super) fn synchronise(&mut self, t: Real) {
        self.publish();
        for i in 0..self.state.len() {
            self.state.advance(i, t);
        }
        for h in &mut self.hot {
            h.synced = true;
        }
    }

    /// Copy into the public state every flight that began since the disk was last
    /// synchronised, moving no disk. With `lazy_public` (large N) only the flight origin
    /// (internal order) is written at a collision: writing the public state too (external
    /// order, another random cache line) was 3 of the 42 cache lines a collision fetched from
    /// beyond L2 at N = 262144 (callgrind's cache simulation). Runs and samples end with this,
    /// so [`Engine::state`] and every [`Sample`] are exact. Without it there is nothing to do.
    pub(super) fn publish(&mut self) {
        if !self.lazy_public {
            return;
        }
        for i in 0..self.hot.len() {
            if !self.hot[i].synced {
                self.state.disks[self.ext[i] as usize] = self.origin[i];
            }
        }
    }

    /// Renumber the disks in cell order (cells by index, members by slot), so a prediction's
    /// partners, which sit in three runs of adjacent cells, are close in memory. Only internal
    /// numbers change: every array indexed by them is permuted, each cell keeps its members in
    /// the same slots (scans visit the same disks in the same order), the queue breaks ties by
    /// external id, and everything reported or stored in `state` uses external ids. So the
    /// event stream is the same bit for bit, with or without renumbering.
    pub(super) fn renumber(&mut self) {
        self.next_renumber = self.stats.popped.saturating_add(self.renumber_period);
        let order = self.cells.order();
        let n = order.len();
        debug_assert_eq!(n, self.hot.len());
        let mut new_of_old = vec![0u32; n];
        for (new, &old) in order.iter().enumerate() {
            new_of_old[old as usize] = new as u32;
        }
        let origin: Vec<Disk> = order.iter().map(|&o| self.origin[o as usize]).collect();
        let ext: Vec<u32> = order.iter().map(|&o| self.ext[o as usize]).collect();
        let hot: Vec<Hot> = order
            .iter()
            .map(|&o| {
                let mut h = self.hot[o as usize];
                if h.cand_kind == Kind::Disk {
                    h.cand_partner = new_of_old[h.cand_partner as usize];
                }
                h
            })
            .collect();
        self.origin[..n].copy_from_slice(&origin);
        self.ext.copy_from_slice(&ext);
        self.hot.copy_from_slice(&hot);
        self.cells.renumber(&new_of_old);
        self.queue.renumber(&new_of_old, self.now);
    }

    /// Renumber the disks in cell order every `events` processed events (`None`: never). Only
    /// the work changes, never an event (the default is a period of
    /// `RENUMBER_EVENTS_PER_DISK` events per disk; tests use short ones).
    pub fn set_renumber_period(&mut self, events: Option<u64>) {
        if self.search != NeighbourSearch::Cells {
            return;
        }
        self.renumber_period = events.unwrap_or(u64::MAX).max(1);
        self.next_renumber = self.stats.popped.saturating_add(self.renumber_period);
    }

    /// Switch the prefetching pipeline for upcoming events' data on or off (on by default from
    /// `PREFETCH_MIN_DISKS` disks; benchmarks switch it to measure it; off, only the next
    /// records are hinted, `Engine::prefetch_next_records`). Changes no event.
    pub fn set_prefetch(&mut self, on: bool) {
        self.prefetch = on && self.search == NeighbourSearch::Cells;
    }
}
