//! The streamer: turns the event stream (collisions, samples, snapshots) into Rerun frames.
//!
//! A frame is the **exact state at the frame time** t_k = k / fps: every disk is brought from
//! its last event to t_k with the core's canonical flight law ([`State::advance`]), exactly as
//! `vibrobox state --at t_k` does ([`vibrobox::record::state_at`]). The streamer is
//! told about each event *before* it is applied ([`Streamer::before`]), emits every frame
//! earlier than the event from the state it is given, and so never looks ahead.
//!
//! Bulk data goes out with `send_columns`, [`BATCH_FRAMES`] frames per call (fewer for large
//! N), so the chunks, and the `.rrd`, do not depend on wall-clock timing.

use crate::colour::EnergyScale;
use crate::error::ViewError;
use crate::layout::{self, paths};
use rerun::external::arrow::array::{ArrayRef, Float32Array, UInt32Array};
use rerun::{
    AsComponents, DynamicArchetype, LineStrips2D, Points2D, RecordingStream, Scalars,
    SerializedComponentColumn, TimeColumn,
};
use std::sync::Arc;
use vibrobox::model::drive::Drive;
use vibrobox::model::event::{Collision, CollisionKind};
use vibrobox::model::state::{Geometry, State};
use vibrobox::observe::CycleRecord;

/// A per-cycle series: entity path and the value it plots.
type Series = (&'static str, fn(&CycleRecord) -> f64);

/// Frames per `send_columns` call (fewer for large N: at most [`BATCH_POINTS`] disks a call).
pub const BATCH_FRAMES: usize = 50;
/// Disk positions per `send_columns` call, at most (unless one frame holds more).
pub const BATCH_POINTS: usize = 2_000_000;
/// Per-cycle rows per `send_columns` call.
pub const BATCH_CYCLES: usize = 10;
/// Time-series samples (kinetic energy, phase, piston height) per `send_columns` call.
pub const BATCH_SERIES: usize = 500;
/// Time-series samples per simulated second, at least (more when `--fps` is higher): 50 per
/// 20 Hz drive cycle, so the kinetic energy's peaks are resolved, and every sample falls on a
/// whole millisecond (the `time_ms` timeline).
pub const SERIES_RATE: f64 = 1000.0;
/// The archetype name of the per-disk hover fields on `world/box/disks`.
pub const DISK_FIELDS: &str = "vibrobox.Disk";

/// The box a recording or live run happens in.
#[derive(Debug, Clone, Copy)]
pub struct BoxSpec {
    pub geometry: Geometry,
    pub drive: Option<Drive>,
    /// Lid height h (m), vibrated boxes.
    pub lid: Option<f64>,
    /// Length of one cycle (s): the drive period, or the sample interval in periodic boxes
    /// (the blocks of the per-cycle statistics).
    pub block: f64,
    /// End of the transient (s) the scene leaves out of its averages (`run.skip_*`).
    pub transient: f64,
}

impl BoxSpec {
    pub fn cycle_of(&self, t: f64) -> i64 {
        (t / self.block).floor() as i64
    }
}

/// What to show.
#[derive(Debug, Clone, Copy)]
pub struct FrameOptions {
    /// Frames per simulated second.
    pub fps: f64,
    /// First and last frame time (s); `to` may be infinite.
    pub from: f64,
    pub to: f64,
    /// Collision markers on or off.
    pub collisions: bool,
    pub scale: EnergyScale,
    /// Time-series samples per simulated second (≥ `fps`).
    pub series_rate: f64,
}

#[derive(Default)]
struct FrameBatch {
    times: Vec<f64>,
    positions: Vec<[f32; 2]>,
    colours: Vec<rerun::Color>,
    piston: Vec<[[f32; 2]; 2]>,
    /// The frame's clock, drawn above the box: its time, and for a vibrated box its cycle,
    /// drive phase and piston height.
    clock: Vec<String>,
    /// Per disk: velocity components (m/s) and kinetic energy (J), shown on hover.
    vx: Vec<f32>,
    vy: Vec<f32>,
    energy: Vec<f32>,
    ids: Vec<u32>,
    markers: [Vec<[f32; 2]>; 3],
    marker_counts: [Vec<usize>; 3],
}

/// Time-series samples on their own grid (finer than the frames).
#[derive(Default)]
struct SeriesBatch {
    times: Vec<f64>,
    kinetic: Vec<f64>,
    phase: Vec<f64>,
    height: Vec<f64>,
}

/// The clock of the frame at `t`, as drawn above the box: `t` to the frame grid's resolution
/// and, for a vibrated box, the cycle ⌊f·t⌋, the drive phase φ = f·t mod 1 and the piston's
/// height y (mm, 0 at its top).
pub fn clock(spec: &BoxSpec, t: f64, fps: f64) -> String {
    let decimals = (fps.log10().ceil().max(0.0) as usize + 1).max(3);
    match spec.drive {
        Some(d) => format!(
            "t = {t:.decimals$} s   cycle {}   φ = {:.3}   piston y = {:.2} mm",
            spec.cycle_of(t),
            d.phase(t),
            1e3 * d.state(t).0
        ),
        None => format!("t = {t:.decimals$} s"),
    }
}

impl FrameBatch {
    fn len(&self) -> usize {
        self.times.len()
    }
    fn clear(&mut self) {
        self.times.clear();
        self.positions.clear();
        self.colours.clear();
        self.piston.clear();
        self.clock.clear();
        self.vx.clear();
        self.vy.clear();
        self.energy.clear();
        self.ids.clear();
        for k in 0..3 {
            self.markers[k].clear();
            self.marker_counts[k].clear();
        }
    }
}

/// Counts of what was sent.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Sent {
    pub frames: u64,
    pub markers: u64,
    pub cycles: u64,
    /// Time-series samples (kinetic energy, phase, piston height).
    pub series: u64,
}

/// Frames and per-cycle rows, out to one Rerun recording stream.
pub struct Streamer {
    rec: RecordingStream,
    spec: BoxSpec,
    opts: FrameOptions,
    /// Next frame to emit, and the last frame wanted.
    next_k: i64,
    last_k: i64,
    /// Next and last time-series sample (on the grid k / `series_rate`).
    next_s: i64,
    last_s: i64,
    scratch: State,
    /// Disks N (for T = E/N per cycle).
    count: usize,
    batch: FrameBatch,
    series: SeriesBatch,
    /// Disk–disk collisions of the open frame: the pairs, placed when the frame is drawn.
    open_pairs: Vec<(usize, usize)>,
    /// Markers of the open frame (the next one), by kind, are at the end of `batch.markers`;
    /// this is where they start.
    open_from: [usize; 3],
    cycles: Vec<CycleRecord>,
    /// Frames per `send_columns` call for this N.
    batch_frames: usize,
    /// False for snapshot-only recordings: frames only at the snapshot instants.
    grid: bool,
    /// The end-of-run snapshot repeats the last sample's instant: one frame for both.
    last_snapshot_frame: Option<f64>,
    pub sent: Sent,
}

/// Frame indices stay below this (2⁵⁰), far from i64 overflow; times beyond are unbounded.
const FRAME_LIMIT: f64 = 1_125_899_906_842_624.0;

/// First frame index k with k / fps ≥ t.
pub fn first_frame(t: f64, fps: f64) -> i64 {
    let x = t * fps;
    if x.is_nan() || x >= FRAME_LIMIT {
        return i64::MAX; // no frame: beyond any recording
    }
    let mut k = (t * fps).ceil() as i64;
    while k > i64::MIN && ((k - 1) as f64 / fps) >= t {
        k -= 1;
    }
    while (k as f64 / fps) < t {
        k += 1;
    }
    k
}

/// Last frame index k with k / fps ≤ t (`i64::MAX` for an infinite `t`).
pub fn last_frame(t: f64, fps: f64) -> i64 {
    let x = t * fps;
    if x.is_nan() || x >= FRAME_LIMIT {
        return i64::MAX; // unbounded
    }
    let mut k = (t * fps).floor() as i64;
    while ((k + 1) as f64 / fps) <= t {
        k += 1;
    }
    while (k as f64 / fps) > t {
        k -= 1;
    }
    k
}

impl Streamer {
    pub fn new(rec: RecordingStream, spec: BoxSpec, opts: FrameOptions, count: usize) -> Streamer {
        Streamer {
            rec,
            spec,
            opts,
            next_k: first_frame(opts.from, opts.fps),
            last_k: last_frame(opts.to, opts.fps),
            next_s: first_frame(opts.from, opts.series_rate),
            last_s: last_frame(opts.to, opts.series_rate),
            count,
            scratch: State {
                geometry: spec.geometry,
                disks: Vec::with_capacity(count),
            },
            batch: FrameBatch::default(),
            series: SeriesBatch::default(),
            open_pairs: Vec::new(),
            open_from: [0; 3],
            cycles: Vec::new(),
            batch_frames: (BATCH_POINTS / count.max(1)).clamp(1, BATCH_FRAMES),
            grid: true,
            last_snapshot_frame: None,
            sent: Sent::default(),
        }
    }

    pub fn recording(&self) -> &RecordingStream {
        &self.rec
    }

    pub fn spec(&self) -> &BoxSpec {
        &self.spec
    }

    fn time_of(&self, k: i64) -> f64 {
        k as f64 / self.opts.fps
    }

    /// Snapshot-only recordings cannot be rebuilt between snapshots: show the snapshots alone.
    pub fn snapshot_frames_only(&mut self) {
        self.grid = false;
        self.opts.collisions = false;
    }

    /// True when no frame is left to emit at or after `t`: a replay may stop reading.
    pub fn done_before(&self, t: f64) -> bool {
        if !self.grid {
            return t > self.opts.to;
        }
        let frames =
            self.next_k > self.last_k || (self.last_k != i64::MAX && t > self.time_of(self.last_k));
        let series = self.next_s > self.last_s
            || (self.last_s != i64::MAX && t > self.series_time(self.last_s));
        frames && series
    }

    fn series_time(&self, k: i64) -> f64 {
        k as f64 / self.opts.series_rate
    }

    /// Emit, in time order, every frame and time-series sample before `t` (through `t` when
    /// `inclusive`), from `state`.
    fn emit_until(&mut self, t: f64, inclusive: bool, state: &State) -> Result<(), ViewError> {
        let wanted = |x: f64| if inclusive { x <= t } else { x < t };
        while self.grid {
            let frame = (self.next_k <= self.last_k)
                .then(|| self.time_of(self.next_k))
                .filter(|&x| wanted(x));
            let sample = (self.next_s <= self.last_s)
                .then(|| self.series_time(self.next_s))
                .filter(|&x| wanted(x));
            match (frame, sample) {
                (None, None) => break,
                (Some(tf), ts) if ts.is_none_or(|ts| tf <= ts) => {
                    self.emit(tf, state)?;
                    self.next_k += 1;
                }
                (_, Some(ts)) => {
                    self.emit_series(ts, state)?;
                    self.next_s += 1;
                }
                (Some(_), None) => unreachable!("the first arm takes a frame without a sample"),
            }
        }
        Ok(())
    }

    /// An event at time `t` is about to change `state`: emit every frame earlier than `t`.
    pub fn before(&mut self, t: f64, state: &State) -> Result<(), ViewError> {
        self.emit_until(t, false, state)
    }

    /// A frame at a snapshot instant (snapshot-only recordings).
    pub fn snapshot_frame(&mut self, t: f64, state: &State) -> Result<(), ViewError> {
        let later = self.last_snapshot_frame.is_none_or(|last| t > last);
        if !self.grid && later && t >= self.opts.from && t <= self.opts.to {
            self.emit(t, state)?;
            self.emit_series(t, state)?;
            self.last_snapshot_frame = Some(t);
        }
        Ok(())
    }

    /// The stream ends at `t` with `state`: emit the frames up to and including `t`, then send
    /// everything buffered.
    pub fn finish(&mut self, t: f64, state: &State) -> Result<(), ViewError> {
        self.emit_until(t, true, state)?;
        self.flush_frames()?;
        self.flush_series()?;
        self.flush_cycles()?;
        Ok(())
    }

    /// A collision that was just applied: a marker at its contact point, shown in the first
    /// frame at or after it (so a frame shows the collisions since the previous frame).
    pub fn collision(&mut self, c: &Collision) {
        if !self.opts.collisions || self.next_k > self.last_k {
            return;
        }
        if c.time <= self.time_of(self.next_k - 1) {
            return; // before the first frame's interval
        }
        // A disk–disk collision is drawn between the pair where the frame shows them (they
        // moved on since the contact, by up to |v|/fps: drawn at the contact, a marker could
        // fall below the piston that has risen since).
        if c.kind == CollisionKind::Disk {
            self.open_pairs.push((c.i as usize, c.j as usize));
            return;
        }
        let mut p = contact_point(&self.spec.geometry, c);
        // A piston hit is drawn on the piston line of the frame that shows it (the piston
        // moves up to V/fps between the hit and the frame): at the hit's x, the frame's y.
        if let (CollisionKind::Piston, Some(d)) = (c.kind, self.spec.drive) {
            p.1 = d.state(self.time_of(self.next_k)).0;
        }
        self.batch.markers[c.kind as usize].push([p.0 as f32, p.1 as f32]);
    }

    /// One cycle's statistics, as on the recording's `/stats` channel (kept when its end lies
    /// in the frame window; vibrated boxes).
    pub fn cycle(&mut self, row: CycleRecord) -> Result<(), ViewError> {
        // Periodic boxes have no walls: their per-interval rows hold no pressure or rate.
        if self.spec.drive.is_none() || row.time < self.opts.from || row.time > self.opts.to {
            return Ok(());
        }
        self.cycles.push(row);
        if self.cycles.len() >= BATCH_CYCLES {
            self.flush_cycles()?;
        }
        Ok(())
    }

    fn emit(&mut self, t: f64, state: &State) -> Result<(), ViewError> {
        // Exactly `state_at`: bring every disk to t with the canonical update, then read it.
        self.scratch.disks.clone_from(&state.disks);
        for i in 0..self.scratch.len() {
            self.scratch.advance(i, t);
        }
        let m = self.spec.geometry.mass;
        let b = &mut self.batch;
        for i in 0..self.scratch.len() {
            let (p, v) = self.scratch.wrapped_at(i, t);
            b.positions.push([p.x as f32, p.y as f32]);
            let e = 0.5 * m * v.norm_squared();
            b.colours
                .push(rerun::Color::from_u32(self.opts.scale.colour(e)));
            b.vx.push(v.x as f32);
            b.vy.push(v.y as f32);
            b.energy.push(e as f32);
            b.ids.push(i as u32);
        }
        let g = self.spec.geometry;
        for (i, j) in self.open_pairs.drain(..) {
            let (pi, _) = self.scratch.wrapped_at(i, t);
            let (pj, _) = self.scratch.wrapped_at(j, t);
            let m = midpoint(&g, pi, pj);
            b.markers[CollisionKind::Disk as usize].push([m.0 as f32, m.1 as f32]);
        }
        b.times.push(t);
        b.clock.push(clock(&self.spec, t, self.opts.fps));
        if let Some(d) = self.spec.drive {
            let y = d.state(t).0 as f32;
            b.piston
                .push([[0.0, y], [self.spec.geometry.width as f32, y]]);
        }
        for kind in 0..3 {
            let n = b.markers[kind].len() - self.open_from[kind];
            b.marker_counts[kind].push(n);
            self.open_from[kind] = b.markers[kind].len();
        }
        self.sent.frames += 1;
        if self.batch.len() >= self.batch_frames {
            self.flush_frames()?;
        }
        Ok(())
    }

    /// One time-series sample at `t`: the total kinetic energy (the state brought to `t`
    /// exactly as for a frame), the drive phase and the piston's height.
    fn emit_series(&mut self, t: f64, state: &State) -> Result<(), ViewError> {
        self.scratch.disks.clone_from(&state.disks);
        for i in 0..self.scratch.len() {
            self.scratch.advance(i, t);
        }
        let ke = self.scratch.kinetic_energy_at(t);
        let s = &mut self.series;
        s.times.push(t);
        s.kinetic.push(ke);
        if let Some(d) = self.spec.drive {
            s.phase.push(d.phase(t));
            s.height.push(d.state(t).0);
        }
        self.sent.series += 1;
        if self.series.times.len() >= BATCH_SERIES {
            self.flush_series()?;
        }
        Ok(())
    }

    /// The time columns of rows at `times`: `sim_time` and (vibrated boxes) `time_ms`.
    /// There is no `cycle` timeline: Rerun 0.36's views are not per timeline, so on an integer
    /// cycle axis every series that varies within a cycle (kinetic energy, piston height,
    /// phase) was an empty view with an error icon, and the box showed whichever frame closed
    /// the cycle. A per-cycle row sits at its cycle's end; the box's clock names the cycle.
    fn index(&self, times: &[f64]) -> Vec<TimeColumn> {
        let mut cols = vec![TimeColumn::new_duration_secs(
            layout::SIM_TIME,
            times.iter().copied(),
        )];
        if self.spec.drive.is_some() {
            cols.push(TimeColumn::new_sequence(
                layout::TIME_MS,
                times.iter().map(|&t| layout::millis(t)),
            ));
        }
        cols
    }

    fn flush_series(&mut self) -> Result<(), ViewError> {
        let s = std::mem::take(&mut self.series);
        if s.times.is_empty() {
            return Ok(());
        }
        let index = self.index(&s.times);
        self.rec.send_columns(
            paths::KINETIC,
            index.clone(),
            Scalars::new(s.kinetic.iter().copied()).columns_of_unit_batches()?,
        )?;
        if self.spec.drive.is_some() {
            self.rec.send_columns(
                paths::PHASE,
                index.clone(),
                Scalars::new(s.phase.iter().copied()).columns_of_unit_batches()?,
            )?;
            self.rec.send_columns(
                paths::HEIGHT,
                index,
                Scalars::new(s.height.iter().copied()).columns_of_unit_batches()?,
            )?;
        }
        Ok(())
    }

    fn flush_frames(&mut self) -> Result<(), ViewError> {
        let b = &mut self.batch;
        let frames = b.len();
        if frames == 0 {
            return Ok(());
        }
        let n = b.positions.len() / frames;
        let times = std::mem::take(&mut b.times);
        let index_cols = self.index(&times);
        let b = &mut self.batch;
        b.times = times;
        let index = || index_cols.clone();
        let lengths = || std::iter::repeat_n(n, frames);
        let f32s = |v: &[f32]| -> ArrayRef { Arc::new(Float32Array::from(v.to_vec())) };
        let fields = DynamicArchetype::new(DISK_FIELDS)
            .with_component_from_data("disk", Arc::new(UInt32Array::from(b.ids.clone())))
            .with_component_from_data("vx_m_per_s", f32s(&b.vx))
            .with_component_from_data("vy_m_per_s", f32s(&b.vy))
            .with_component_from_data("kinetic_energy_J", f32s(&b.energy));
        let mut columns: Vec<SerializedComponentColumn> =
            Points2D::new(b.positions.iter().copied())
                .with_colors(b.colours.iter().copied())
                .columns(lengths())?
                .collect();
        for batch in fields.as_serialized_batches() {
            columns.push(batch.partitioned(lengths())?);
        }
        self.rec.send_columns(paths::DISKS, index(), columns)?;
        if self.spec.drive.is_some() {
            self.rec.send_columns(
                paths::PISTON,
                index(),
                LineStrips2D::new(b.piston.iter().copied()).columns_of_unit_batches()?,
            )?;
        }
        let at = layout::clock_position(&self.spec);
        self.rec.send_columns(
            paths::CLOCK,
            index(),
            Points2D::new(std::iter::repeat_n(at, frames))
                .with_labels(b.clock.iter().cloned())
                .columns_of_unit_batches()?,
        )?;
        if self.opts.collisions {
            for kind in CollisionKind::ALL {
                let k = kind as usize;
                // Markers of the open frame stay for the next batch.
                let closed = self.open_from[k];
                let open: Vec<[f32; 2]> = b.markers[k].drain(closed..).collect();
                self.sent.markers += closed as u64;
                self.rec.send_columns(
                    layout::marker_path(kind),
                    index(),
                    Points2D::new(b.markers[k].iter().copied())
                        .columns(b.marker_counts[k].iter().copied())?,
                )?;
                b.markers[k] = open;
                self.open_from[k] = 0;
            }
        }
        let open = std::mem::take(&mut b.markers);
        b.clear();
        b.markers = open;
        Ok(())
    }

    fn flush_cycles(&mut self) -> Result<(), ViewError> {
        if self.cycles.is_empty() {
            return Ok(());
        }
        let rows = std::mem::take(&mut self.cycles);
        let times: Vec<f64> = rows.iter().map(|r| r.time).collect();
        let index = self.index(&times);
        let series: [Series; 7] = [
            (paths::PRESSURE_LID, |r| r.pressure_lid),
            (paths::PRESSURE_PISTON, |r| r.pressure_piston),
            (paths::RATE_LID, |r| r.rate_lid),
            (paths::RATE_PISTON, |r| r.rate_piston),
            (paths::ENERGY_INJECTED, |r| r.energy_injected),
            (paths::ENERGY_DISSIPATED, |r| r.energy_dissipated),
            (paths::ENERGY_NET, |r| {
                r.energy_injected - r.energy_dissipated
            }),
        ];
        for (path, f) in series {
            self.rec.send_columns(
                path,
                index.clone(),
                Scalars::new(rows.iter().map(f)).columns_of_unit_batches()?,
            )?;
        }
        // The granular temperature, T = E/N (2-D, k_B = 1: the kinetic energy per disk,
        // averaged over the cycle's samples), as `/stats` gives it to `simulate`'s T; in µJ,
        // where its tick labels read (1.4, not 0.000 0014).
        let n = self.count.max(1) as f64 * 1e-6;
        self.rec.send_columns(
            paths::TEMPERATURE,
            index,
            Scalars::new(rows.iter().map(|r| r.kinetic_energy / n)).columns_of_unit_batches()?,
        )?;
        self.sent.cycles += rows.len() as u64;
        Ok(())
    }
}

/// The midpoint of two disk centres (minimum image), wrapped into the box.
pub fn midpoint(g: &Geometry, a: vibrobox::math::Vec2, b: vibrobox::math::Vec2) -> (f64, f64) {
    let d = g.separation(a, b);
    let x = vibrobox::math::wrap(a.x - 0.5 * d.x, g.width);
    let mut y = a.y - 0.5 * d.y;
    if let Some(h) = g.periodic_height {
        y = vibrobox::math::wrap(y, h);
    }
    (x, y)
}

/// Where a collision touched: the midpoint of the two centres (minimum image, wrapped into
/// the box) for disk–disk, the point on the wall for the lid and the piston.
pub fn contact_point(g: &Geometry, c: &Collision) -> (f64, f64) {
    match c.kind {
        CollisionKind::Disk => {
            let d = g.separation(c.pos_i, c.pos_j);
            let x = vibrobox::math::wrap(c.pos_i.x - 0.5 * d.x, g.width);
            let mut y = c.pos_i.y - 0.5 * d.y;
            if let Some(h) = g.periodic_height {
                y = vibrobox::math::wrap(y, h);
            }
            (x, y)
        }
        CollisionKind::Lid | CollisionKind::Piston => (c.pos_j.x, c.pos_j.y),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_indices_bracket_the_window_exactly() {
        assert_eq!(first_frame(0.0, 200.0), 0);
        assert_eq!(first_frame(0.021, 500.0), 11);
        assert_eq!(last_frame(0.079, 500.0), 39);
        assert_eq!(first_frame(0.02, 500.0), 10);
        assert_eq!(last_frame(0.08, 500.0), 40);
        assert_eq!(last_frame(f64::INFINITY, 200.0), i64::MAX);
        assert_eq!(last_frame(1e300, 200.0), i64::MAX);
        assert_eq!(first_frame(1e300, 200.0), i64::MAX);
        for k in 0..2000 {
            let t = k as f64 / 200.0;
            assert_eq!(first_frame(t, 200.0), k);
            assert_eq!(last_frame(t, 200.0), k);
        }
    }
}
