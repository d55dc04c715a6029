//! Observables as sinks: the live quantities of a run (pressure on lid and piston, wall
//! collision rates, granular temperature, energy bookkeeping), computed from the event stream
//! alone, so a replay of a recording computes the same numbers bit for bit.
//!
//! Definitions (SI; 2-D, so pressures are forces per unit length, N/m):
//! - pressure on the lid: Σ over lid hits after the transient of the momentum the lid receives,
//!   m·(v_y − v_y'), divided by (measured time × L); on the piston, the momentum it gives,
//!   m·(v_y' − v_y), likewise. In steady state without gravity they are equal (momentum balance).
//! - rates C_up, C_low: lid and piston hits per second (whole box, 1/s).
//! - temperature T: mean kinetic energy per disk, averaged over the samples (20 per cycle by
//!   default) taken at or after the transient and before the end.
//! - energy injected: Σ of the disks' kinetic-energy change at piston hits; dissipated:
//!   Σ of the losses at disk–disk and lid hits. E(end) − E(start) = injected − dissipated,
//!   E = kinetic (+ potential m·g·y with gravity).
//! - errors: standard errors from block averages over cycles (20 blocks when there are at least
//!   20 measured cycles, one block per cycle otherwise).

use crate::math::{Real, Vec2};
use crate::model::event::{Collision, CollisionKind, Sample};
use crate::model::scene::{Scene, Walls};
use crate::model::state::Geometry;
use crate::sink::{Flow, Sink};
use serde::{Deserialize, Serialize};

use crate::record::cycle::CycleStats;

/// `null` read back as NaN (see [`crate::record::cycle::nan`]).
pub use crate::record::cycle::nan;

/// Mean and standard error.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq)]
pub struct Estimate {
    pub value: Real,
    pub error: Real,
}

/// Collision counts by kind.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq, Eq)]
pub struct Counts {
    pub disk_disk: u64,
    pub disk_lid: u64,
    pub disk_piston: u64,
    pub total: u64,
}

/// What a run measured (after the transient).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Measurements {
    /// Pressure on the lid and on the piston (N/m).
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub pressure_lid: Real,
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub pressure_lid_err: Real,
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub pressure_piston: Real,
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub pressure_piston_err: Real,
    /// Lid and piston collision rates C_up, C_low (1/s).
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub rate_lid: Real,
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub rate_lid_err: Real,
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub rate_piston: Real,
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub rate_piston_err: Real,
    /// Mean impulse per lid hit ΔI = P·L/C_up (kg·m/s).
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub mean_impulse_lid: Real,
    /// Granular temperature: mean kinetic energy per disk (J).
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub temperature: Real,
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub temperature_err: Real,
    /// Bulk pressure from the collision virial, P = (N·T + Σ r·Δp / (2τ)) / A (N/m), for
    /// periodic boxes; `None` (JSON null) for a vibrated box, whose walls it does not count.
    #[serde(default)]
    pub pressure_virial: Option<Real>,
    /// Collisions after the transient, by kind.
    pub collisions: Counts,
    /// Collisions made elastic by the collapse guard (after the transient).
    pub guarded_collisions: u64,
    /// Energy given by the piston and lost in disk–disk and lid collisions (J).
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub energy_injected: Real,
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub energy_dissipated: Real,
    /// Mechanical energy at the start of the measurement and at the end (J); NaN (null in
    /// JSON) when the stream has no such instant (nothing measured; a recording cut before
    /// its final snapshot).
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub energy_start: Real,
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub energy_end: Real,
    /// (E_end − E_start) − (injected − dissipated) (J): round-off only; NaN without an end.
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub energy_balance_error: Real,
    /// Largest overlap seen at any contact, whole run (m); positive means overlap.
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub max_overlap: Real,
    /// Measured time span (s) and drive cycles in it.
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub measured_time: Real,
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub measured_cycles: Real,
    /// Samples averaged into the temperature.
    pub samples: u64,
}

impl Measurements {
    /// Share of the measured collisions the collapse guard made elastic.
    pub fn guarded_share(&self) -> Real {
        self.guarded_collisions as Real / self.collisions.total.max(1) as Real
    }
}

/// The live-quantities observer.
#[derive(Debug, Clone)]
pub struct Observer {
    geometry: Geometry,
    lid: Option<Real>,
    frequency: Option<Real>,
    n: usize,
    skip: Real,
    duration: Real,
    sample_interval: Real,
    /// Block length (s): one drive period, or one sample interval.
    block: Real,
    first_block: u64,
    blocks: Vec<CycleStats>,
    /// The block of the last event, `blocks[at]`, and the exact span of times that fall in it,
    /// `lo ≤ t < hi` (NaN when not found: every lookup then computes the index).
    at: Block,
    max_overlap: Real,
    guarded: u64,
    energy_start: Option<Real>,
    energy_end: Option<Real>,
    t_start: Option<Real>,
    t_end: Real,
}

/// A block of the observer and the exact span of times in it.
#[derive(Debug, Clone, Copy)]
struct Block {
    k: usize,
    lo: Real,
    hi: Real,
}

impl Block {
    /// No span: every comparison with NaN is false.
    const NONE: Block = Block {
        k: 0,
        lo: Real::NAN,
        hi: Real::NAN,
    };
}

impl Observer {
    pub fn new(scene: &Scene) -> Observer {
        let (lid, frequency) = match scene.walls {
            Walls::Vibrated { lid, drive } => (Some(lid), Some(drive.frequency)),
            Walls::Periodic { .. } => (None, None),
        };
        let block = frequency.map_or(scene.sample_interval, |f| 1.0 / f);
        Observer {
            geometry: scene.geometry(),
            lid,
            frequency,
            n: scene.count,
            skip: scene.skip,
            duration: scene.duration,
            sample_interval: scene.sample_interval,
            block,
            first_block: (scene.skip / block + 1e-9).floor() as u64,
            blocks: Vec::new(),
            at: Block::NONE,
            max_overlap: Real::NEG_INFINITY,
            guarded: 0,
            energy_start: None,
            energy_end: None,
            t_start: None,
            t_end: 0.0,
        }
    }

    /// The block a time falls in: `max(⌊t / block⌋, first_block) − first_block`.
    #[inline(always)]
    fn block_index(&self, t: Real) -> usize {
        let b = ((t / self.block).floor() as u64).max(self.first_block);
        (b - self.first_block) as usize
    }

    /// The accumulators of the block `t` falls in. Events come in time order, so nearly every
    /// lookup falls in the last block's span, which is checked with two comparisons instead of
    /// the division, floor and conversion of [`Observer::block_index`] (the same block: the
    /// span is that of `block_index` itself, see [`Observer::locate`]).
    #[inline(always)]
    fn block_mut(&mut self, t: Real) -> &mut CycleStats {
        let k = if self.at.lo <= t && t < self.at.hi {
            self.at.k
        } else {
            self.locate(t)
        };
        // `locate` has grown `blocks` to hold block `k` (and `at.k` is a block it located).
        &mut self.blocks[k]
    }

    /// [`Observer::block_index`] of `t`, growing `blocks` to hold it and remembering the exact
    /// span of times with that index. `block_index` is monotone in `t` (IEEE division by a
    /// positive number, floor, the saturating conversion and `max` all are), so its span is an
    /// interval; its ends are found by stepping one representable time at a time from `k·block`
    /// until the index changes, and then checked. Should the check fail (only where the times
    /// are too coarse to tell neighbouring blocks apart), the span is NaN and every lookup
    /// computes the index.
    #[cold]
    #[inline(never)]
    fn locate(&mut self, t: Real) -> usize {
        let k = self.block_index(t);
        while self.blocks.len() <= k {
            let cycle = self.first_block + self.blocks.len() as u64;
            self.blocks.push(CycleStats {
                cycle,
                ..Default::default()
            });
        }
        let lo = if k == 0 {
            Real::NEG_INFINITY
        } else {
            self.first_time(k)
        };
        let hi = self.first_time(k + 1);
        // (A NaN end, not found, fails `lo <= t && t < hi` first.)
        let exact = |x: Real, want: usize| self.block_index(x) == want;
        self.at = if lo <= t
            && t < hi
            && exact(lo, k)
            && (k == 0 || exact(lo.next_down(), k - 1))
            && exact(hi, k + 1)
            && exact(hi.next_down(), k)
        {
            Block { k, lo, hi }
        } else {
            Block::NONE
        };
        k
    }

    /// The smallest time whose [`Observer::block_index`] is `k` or more (NaN if not found within
    /// 64 steps of `(first_block + k)·block`).
    fn first_time(&self, k: usize) -> Real {
        let mut x = (self.first_block + k as u64) as Real * self.block;
        for _ in 0..64 {
            let here = self.block_index(x) >= k;
            let below = self.block_index(x.next_down()) >= k;
            match (here, below) {
                (true, false) => return x,
                (true, true) => x = x.next_down(),
                (false, _) => x = x.next_up(),
            }
        }
        Real::NAN
    }

    /// Per-block accumulators (one per cycle for vibrated boxes).
    pub fn cycles(&self) -> &[CycleStats] {
        &self.blocks
    }

    /// The overlap at a contact (m; positive means overlap) and, for a disk–disk collision, the
    /// pair's separation, which the virial needs too (computed once).
    #[inline(always)]
    fn overlap(&self, c: &Collision) -> (Real, Option<Vec2>) {
        let r = 0.5 * self.geometry.diameter;
        match c.kind {
            CollisionKind::Disk => {
                let d = self.geometry.separation(c.pos_i, c.pos_j);
                (self.geometry.diameter - d.norm(), Some(d))
            }
            CollisionKind::Lid => (c.pos_i.y + r - self.lid.unwrap_or(Real::INFINITY), None),
            CollisionKind::Piston => (c.pos_j.y - (c.pos_i.y - r), None),
        }
    }

    /// The measured quantities so far.
    pub fn measurements(&self) -> Measurements {
        let t0 = self.t_start.unwrap_or(self.skip);
        let tau = (self.t_end - t0).max(0.0);
        let l = self.geometry.width;
        let sum = |f: &dyn Fn(&CycleStats) -> Real| self.blocks.iter().map(f).sum::<Real>();
        let lid_p = sum(&|b| b.lid_momentum);
        let pis_p = sum(&|b| b.piston_momentum);
        let lid_n = self.blocks.iter().map(|b| b.lid_hits).sum::<u64>();
        let pis_n = self.blocks.iter().map(|b| b.piston_hits).sum::<u64>();
        let dd_n = self.blocks.iter().map(|b| b.disk_collisions).sum::<u64>();
        let ke_sum = sum(&|b| b.kinetic_energy_sum);
        let samples = self.blocks.iter().map(|b| b.samples).sum::<u64>();
        let per = |x: Real| if tau > 0.0 { x / tau } else { 0.0 };
        let n = self.n as Real;
        let temperature = if samples > 0 {
            ke_sum / samples as Real / n
        } else {
            0.0
        };
        let area = l * self.geometry.periodic_height.unwrap_or(Real::NAN);
        let virial = sum(&|b| b.virial);
        let pressure_virial = area.is_finite().then(|| {
            if tau > 0.0 {
                (n * temperature + virial / (2.0 * tau)) / area
            } else {
                0.0
            }
        });
        let injected = sum(&|b| b.energy_injected);
        let dissipated = sum(&|b| b.energy_dissipated);
        // A stream without its end (a recording cut short, its final snapshot lost) has no
        // final energy: NaN (null in JSON), never the start's energy, which would make the
        // balance report −(injected − dissipated) as its error (issue 32, row 6).
        let e0 = self.energy_start.unwrap_or(Real::NAN);
        let e1 = self.energy_end.unwrap_or(Real::NAN);
        Measurements {
            pressure_lid: per(lid_p) / l,
            pressure_lid_err: self.block_error(|b| b.lid_momentum / (self.block * l)),
            pressure_piston: per(pis_p) / l,
            pressure_piston_err: self.block_error(|b| b.piston_momentum / (self.block * l)),
            rate_lid: per(lid_n as Real),
            rate_lid_err: self.block_error(|b| b.lid_hits as Real / self.block),
            rate_piston: per(pis_n as Real),
            rate_piston_err: self.block_error(|b| b.piston_hits as Real / self.block),
            mean_impulse_lid: if lid_n > 0 {
                lid_p / lid_n as Real
            } else {
                0.0
            },
            temperature,
            temperature_err: self.block_error(|b| {
                if b.samples > 0 {
                    b.kinetic_energy_sum / b.samples as Real / n
                } else {
                    Real::NAN
                }
            }),
            pressure_virial,
            collisions: Counts {
                disk_disk: dd_n,
                disk_lid: lid_n,
                disk_piston: pis_n,
                total: dd_n + lid_n + pis_n,
            },
            guarded_collisions: self.guarded,
            energy_injected: injected,
            energy_dissipated: dissipated,
            energy_start: e0,
            energy_end: e1,
            energy_balance_error: (e1 - e0) - (injected - dissipated),
            max_overlap: if self.max_overlap.is_finite() {
                self.max_overlap
            } else {
                0.0
            },
            measured_time: tau,
            measured_cycles: self.frequency.map_or(0.0, |f| tau * f),
            samples,
        }
    }

    /// Standard error of the mean of a per-block quantity, from block averages: complete
    /// blocks only, grouped into 20 super-blocks when there are at least 20 of them, from
    /// the block of the first instant measured (a continuation read on its own starts after
    /// the transient: the blocks before it hold nothing, and are not zeros of the series).
    fn block_error(&self, f: impl Fn(&CycleStats) -> Real) -> Real {
        let complete = ((self.t_end / self.block + 1e-9).floor() as u64)
            .saturating_sub(self.first_block) as usize;
        let from = self.t_start.map_or(0, |t| {
            ((t / self.block + 1e-9).floor() as u64).saturating_sub(self.first_block) as usize
        });
        let vals: Vec<Real> = self
            .blocks
            .iter()
            .take(complete)
            .skip(from)
            .map(&f)
            .filter(|v| v.is_finite())
            .collect();
        block_error(&vals)
    }
}

/// Standard error of the mean of per-cycle values from block averages: 20 blocks when there
/// are at least 20 values, one block per value otherwise; NaN with fewer than two.
pub fn block_error(values: &[Real]) -> Real {
    let nb = values.len().min(20);
    if nb < 2 {
        return Real::NAN;
    }
    let per = values.len() / nb;
    let means: Vec<Real> = (0..nb)
        .map(|k| values[k * per..(k + 1) * per].iter().sum::<Real>() / per as Real)
        .collect();
    let mean = means.iter().sum::<Real>() / nb as Real;
    let var = means.iter().map(|m| (m - mean).powi(2)).sum::<Real>() / (nb - 1) as Real;
    (var / nb as Real).sqrt()
}

impl Sink for Observer {
    #[inline(always)]
    fn collision(&mut self, c: &Collision) -> Flow {
        let (ov, separation) = self.overlap(c);
        if ov > self.max_overlap {
            self.max_overlap = ov;
        }
        if c.time < self.skip {
            return Flow::Continue;
        }
        self.guarded += c.guarded as u64;
        let geometry = self.geometry;
        let block = self.block_mut(c.time);
        match separation {
            Some(d) => block.add_disk(c, d),
            None => block.add(c, &geometry),
        }
        Flow::Continue
    }

    fn sample(&mut self, s: &Sample) -> Flow {
        let half = 0.5 * self.sample_interval;
        if s.time + half < self.skip {
            return Flow::Continue;
        }
        if self.t_start.is_none() {
            self.t_start = Some(s.time);
            self.energy_start = Some(s.kinetic_energy() + s.state.potential_energy_at(s.time));
        }
        self.t_end = s.time;
        if s.time < self.duration - half {
            self.block_mut(s.time).add_sample(s);
        }
        Flow::Continue
    }

    fn end(&mut self, s: &Sample) -> Result<(), crate::sink::SinkError> {
        if s.time + 0.5 * self.sample_interval < self.skip {
            return Ok(());
        }
        if self.t_start.is_none() {
            self.t_start = Some(s.time);
            self.energy_start = Some(s.kinetic_energy() + s.state.potential_energy_at(s.time));
        }
        self.t_end = s.time;
        self.energy_end = Some(s.kinetic_energy() + s.state.potential_energy_at(s.time));
        Ok(())
    }
}

impl crate::sink::Merge for Observer {
    /// The start of the next block (cycle; sample interval in a periodic box) of
    /// the observer's block index, or `t` if a block starts there: every block's sums are made
    /// event by event, so a cut must fall between two blocks for each to see its events in
    /// the sequential order. `None` where the times are too coarse to find the boundary.
    fn cut(&self, t: Real) -> Option<Real> {
        let k = self.block_index(t);
        if k > 0 && self.first_time(k) == t {
            return Some(t);
        }
        let c = self.first_time(k + 1);
        (c.is_finite() && c >= t).then_some(c)
    }

    /// The blocks of `later` follow this one's (a cut falls between blocks, so no block holds
    /// events of both); the largest overlap is the larger; the measurement starts at this
    /// part's first instant and ends at the later part's last.
    fn merge(&mut self, later: Observer) {
        let mine = self.blocks.len().min(later.blocks.len());
        debug_assert!(
            later.blocks[..mine].iter().all(|b| *b
                == CycleStats {
                    cycle: b.cycle,
                    ..Default::default()
                }),
            "a later part touched an earlier part's block"
        );
        self.blocks.extend_from_slice(&later.blocks[mine..]);
        self.at = Block::NONE;
        if later.max_overlap > self.max_overlap {
            self.max_overlap = later.max_overlap;
        }
        self.guarded += later.guarded;
        if self.t_start.is_none() {
            self.t_start = later.t_start;
            self.energy_start = later.energy_start;
        }
        if later.t_start.is_some() {
            self.t_end = later.t_end;
        }
        if later.energy_end.is_some() {
            self.energy_end = later.energy_end;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{block_error, Observer};
    use crate::model::scene::Scene;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The remembered span of the last block gives the block the index formula gives, at every
    /// time: on both sides of each block boundary (within 8 ulps of k·period, where the
    /// division rounds either way), and at random times in order and out of order, for the
    /// paper's drive (V = 2 m/s, A = 2.5 cm: f = 20 Hz, a block of 0.05 s, not exact in
    /// binary) with a skip of 100 cycles and without one. Fails if the span is off by one
    /// representable time at any boundary.
    #[test]
    fn remembered_block_span_is_the_index_formula() {
        for skip in [0, 100] {
            let scene = Scene::from_toml(&format!("[run]\ncycles = 400\nskip_cycles = {skip}\n"))
                .expect("the paper's scene");
            let mut o = Observer::new(&scene);
            let check = |o: &mut Observer, t: f64| {
                let want = o.block_index(t);
                let got = o.block_mut(t).cycle - o.first_block;
                assert_eq!(got, want as u64, "t = {t:e} (skip {skip})");
            };
            let mut times = Vec::new();
            for k in 0..400u64 {
                let mut x = k as f64 * o.block;
                for _ in 0..8 {
                    x = x.next_down();
                }
                for _ in 0..16 {
                    times.push(x);
                    x = x.next_up();
                }
            }
            for &t in &times {
                check(&mut o, t);
            }
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let mut t = 0.0;
            for _ in 0..100_000 {
                t += rng.random::<f64>() * 1e-4;
                check(&mut o, t);
            }
            for _ in 0..10_000 {
                let i = rng.random_range(0..times.len());
                check(&mut o, times[i]);
            }
        }
    }

    /// A cut ([`Merge::cut`]) is the first instant of a block at or after the time asked: at
    /// every time near the boundaries of the paper's drive (f = 20 Hz, a period not exact in
    /// binary) and at random ones, the cut is not earlier, its block is one past the block of
    /// the time just below it, and a cut asked at a cut is itself.
    #[test]
    fn cuts_fall_on_block_boundaries() {
        use crate::sink::Merge;
        use rand::{Rng, SeedableRng};
        let scene = Scene::from_toml("[run]\ncycles = 400\nskip_cycles = 2.5\n").unwrap();
        let o = Observer::new(&scene);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(30);
        let mut times: Vec<f64> = (0..400)
            .flat_map(|k| {
                let x = k as f64 * o.block;
                [x.next_down().next_down(), x.next_down(), x, x.next_up()]
            })
            .collect();
        times.extend((0..10_000).map(|_| rng.random::<f64>() * 20.0));
        for t in times {
            let c = o.cut(t).expect("a boundary near every time");
            assert!(c >= t, "t = {t:e}: cut {c:e}");
            assert_eq!(
                o.block_index(c),
                o.block_index(c.next_down()) + 1,
                "t = {t:e}"
            );
            assert!(o.block_index(c) <= o.block_index(t) + 1);
            assert_eq!(o.cut(c), Some(c));
        }
    }

    /// Block errors: 0..19 (one value per block) gives the standard error of the mean
    /// √(35/20) (sample variance of 0..19 is 35); pairs (0, 2) repeated average to 1 in every
    /// block of two, so the error is 0; fewer than two values give NaN.
    #[test]
    fn block_error_of_known_series() {
        let v: Vec<f64> = (0..20).map(|k| k as f64).collect();
        assert!((block_error(&v) - (35.0f64 / 20.0).sqrt()).abs() < 1e-12);
        let pairs: Vec<f64> = (0..40)
            .map(|k| if k % 2 == 0 { 0.0 } else { 2.0 })
            .collect();
        assert!(block_error(&pairs).abs() < 1e-15);
        assert!(block_error(&[1.0]).is_nan());
    }
}
