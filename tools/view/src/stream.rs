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

/// Counts of what was sent.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Sent {
    pub frames: u64,
    pub markers: u64,
    pub cycles: u64,
    /// Time-series samples (kinetic energy, phase, piston height).
    pub series: u64,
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

/// One frame, drawn: the exact state at its time, with the collisions since the frame before.
#[derive(Debug, Clone, Default)]
pub struct Frame {
    pub time: f64,
    pub positions: Vec<[f32; 2]>,
    pub colours: Vec<rerun::Color>,
    /// Per disk: velocity components (m/s) and kinetic energy (J), shown on hover.
    pub vx: Vec<f32>,
    pub vy: Vec<f32>,
    pub energy: Vec<f32>,
    /// Collision markers by kind ([`CollisionKind`] order): the collisions since the frame
    /// before, a disk–disk one between the pair where this frame shows them.
    pub markers: [Vec<[f32; 2]>; 3],
    /// The frame's clock, drawn above the box.
    pub clock: String,
    /// The piston line (vibrated boxes).
    pub piston: Option<[[f32; 2]; 2]>,
}

/// One time-series sample: the total kinetic energy (J) and, in a vibrated box, the drive
/// phase and the piston's height (m).
#[derive(Debug, Clone, Copy)]
pub struct SeriesSample {
    pub time: f64,
    pub kinetic: f64,
    pub phase: Option<f64>,
    pub height: Option<f64>,
}

/// What the renderer hands on, in stream order: the batcher makes the Rerun chunks of it.
#[derive(Debug, Clone)]
pub enum Drawn {
    Frame(Box<Frame>),
    Sample(SeriesSample),
    /// One cycle's statistics, as on the recording's `/stats` channel.
    Row(CycleRecord),
}

/// Where the renderer's output goes: the batcher (one stream), or a part's channel to it.
pub trait Out {
    fn put(&mut self, drawn: Drawn) -> Result<(), ViewError>;
}

/// Turns the event stream into frames, time-series samples and per-cycle rows ([`Drawn`]),
/// in stream order: the expensive half of the viewer (every disk brought to every frame's
/// time), which runs in parts side by side ([`crate::parts`]).
#[derive(Debug, Clone)]
pub struct Renderer {
    spec: BoxSpec,
    opts: FrameOptions,
    /// Next frame to emit, and the last frame wanted.
    next_k: i64,
    last_k: i64,
    /// Next and last time-series sample (on the grid k / `series_rate`).
    next_s: i64,
    last_s: i64,
    scratch: State,
    /// Disk–disk collisions of the open frame (the next one): the pairs, placed when the
    /// frame is drawn.
    open_pairs: Vec<(usize, usize)>,
    /// Wall markers of the open frame, by kind.
    open_walls: [Vec<[f32; 2]>; 3],
    /// False for snapshot-only recordings: frames only at the snapshot instants.
    grid: bool,
    /// The end-of-run snapshot repeats the last sample's instant: one frame for both.
    last_snapshot_frame: Option<f64>,
}

impl Renderer {
    pub fn new(spec: BoxSpec, opts: FrameOptions, count: usize) -> Renderer {
        Renderer {
            spec,
            opts,
            next_k: first_frame(opts.from, opts.fps),
            last_k: last_frame(opts.to, opts.fps),
            next_s: first_frame(opts.from, opts.series_rate),
            last_s: last_frame(opts.to, opts.series_rate),
            scratch: State {
                geometry: spec.geometry,
                disks: Vec::with_capacity(count),
            },
            open_pairs: Vec::new(),
            open_walls: Default::default(),
            grid: true,
            last_snapshot_frame: None,
        }
    }

    pub fn spec(&self) -> &BoxSpec {
        &self.spec
    }

    pub fn options(&self) -> &FrameOptions {
        &self.opts
    }

    fn time_of(&self, k: i64) -> f64 {
        k as f64 / self.opts.fps
    }

    fn series_time(&self, k: i64) -> f64 {
        k as f64 / self.opts.series_rate
    }

    /// Snapshot-only recordings cannot be rebuilt between snapshots: show the snapshots alone.
    pub fn snapshot_frames_only(&mut self) {
        self.grid = false;
        self.opts.collisions = false;
    }

    /// Keep only the frames and time-series samples later than `after` and not later than
    /// `through` (one part of a run, [`crate::parts`]).
    pub fn limit(&mut self, after: f64, through: f64) {
        let above = |t: f64, rate: f64| {
            let k = first_frame(t, rate);
            if k != i64::MAX && k as f64 / rate <= t {
                k + 1
            } else {
                k
            }
        };
        if after > f64::NEG_INFINITY {
            self.next_k = self.next_k.max(above(after, self.opts.fps));
            self.next_s = self.next_s.max(above(after, self.opts.series_rate));
        }
        if through < f64::INFINITY {
            self.last_k = self.last_k.min(last_frame(through, self.opts.fps));
            self.last_s = self.last_s.min(last_frame(through, self.opts.series_rate));
        }
    }

    /// The first frame time later than `t` at which the frames may be cut (a part's frames
    /// then start after it, with every collision since it), if one lies before the last
    /// frame and the last time-series sample: what [`crate::parts`] cuts a run at.
    pub fn cut_after(&self, t: f64) -> Option<f64> {
        if !self.grid {
            return None;
        }
        let k = first_frame(t, self.opts.fps).max(self.next_k);
        if k == i64::MAX || k >= self.last_k {
            return None;
        }
        let c = self.time_of(k);
        let series_end = self.series_time(self.last_s);
        (c > t && (self.last_s == i64::MAX || c < series_end)).then_some(c)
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

    /// Emit, in time order, every frame and time-series sample before `t` (through `t` when
    /// `inclusive`), from `state`.
    pub fn emit_until(
        &mut self,
        t: f64,
        inclusive: bool,
        state: &State,
        out: &mut impl Out,
    ) -> Result<(), ViewError> {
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
                    let f = self.frame(tf, state);
                    out.put(Drawn::Frame(Box::new(f)))?;
                    self.next_k += 1;
                }
                (_, Some(ts)) => {
                    let s = self.sample(ts, state);
                    out.put(Drawn::Sample(s))?;
                    self.next_s += 1;
                }
                (Some(_), None) => unreachable!("the first arm takes a frame without a sample"),
            }
        }
        Ok(())
    }

    /// A frame at a snapshot instant (snapshot-only recordings).
    pub fn snapshot_frame(
        &mut self,
        t: f64,
        state: &State,
        out: &mut impl Out,
    ) -> Result<(), ViewError> {
        let later = self.last_snapshot_frame.is_none_or(|last| t > last);
        if !self.grid && later && t >= self.opts.from && t <= self.opts.to {
            let f = self.frame(t, state);
            out.put(Drawn::Frame(Box::new(f)))?;
            let s = self.sample(t, state);
            out.put(Drawn::Sample(s))?;
            self.last_snapshot_frame = Some(t);
        }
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
        self.open_walls[c.kind as usize].push([p.0 as f32, p.1 as f32]);
    }

    /// One cycle's statistics, as on the recording's `/stats` channel (kept when its end lies
    /// in the frame window; vibrated boxes).
    pub fn cycle(&mut self, row: CycleRecord, out: &mut impl Out) -> Result<(), ViewError> {
        // Periodic boxes have no walls: their per-interval rows hold no pressure or rate.
        if self.spec.drive.is_none() || row.time < self.opts.from || row.time > self.opts.to {
            return Ok(());
        }
        out.put(Drawn::Row(row))
    }

    fn frame(&mut self, t: f64, state: &State) -> Frame {
        // Exactly `state_at`: bring every disk to t with the canonical update, then read it.
        self.scratch.disks.clone_from(&state.disks);
        for i in 0..self.scratch.len() {
            self.scratch.advance(i, t);
        }
        let m = self.spec.geometry.mass;
        let n = self.scratch.len();
        let mut f = Frame {
            time: t,
            positions: Vec::with_capacity(n),
            colours: Vec::with_capacity(n),
            vx: Vec::with_capacity(n),
            vy: Vec::with_capacity(n),
            energy: Vec::with_capacity(n),
            ..Frame::default()
        };
        for i in 0..n {
            let (p, v) = self.scratch.wrapped_at(i, t);
            f.positions.push([p.x as f32, p.y as f32]);
            let e = 0.5 * m * v.norm_squared();
            f.colours
                .push(rerun::Color::from_u32(self.opts.scale.colour(e)));
            f.vx.push(v.x as f32);
            f.vy.push(v.y as f32);
            f.energy.push(e as f32);
        }
        let g = self.spec.geometry;
        let mut disks = Vec::with_capacity(self.open_pairs.len());
        for (i, j) in self.open_pairs.drain(..) {
            let (pi, _) = self.scratch.wrapped_at(i, t);
            let (pj, _) = self.scratch.wrapped_at(j, t);
            let m = midpoint(&g, pi, pj);
            disks.push([m.0 as f32, m.1 as f32]);
        }
        f.markers = std::mem::take(&mut self.open_walls);
        f.markers[CollisionKind::Disk as usize] = disks;
        f.clock = clock(&self.spec, t, self.opts.fps);
        if let Some(d) = self.spec.drive {
            let y = d.state(t).0 as f32;
            f.piston = Some([[0.0, y], [self.spec.geometry.width as f32, y]]);
        }
        f
    }

    /// One time-series sample at `t`: the total kinetic energy (the state brought to `t`
    /// exactly as for a frame), the drive phase and the piston's height.
    fn sample(&mut self, t: f64, state: &State) -> SeriesSample {
        self.scratch.disks.clone_from(&state.disks);
        for i in 0..self.scratch.len() {
            self.scratch.advance(i, t);
        }
        SeriesSample {
            time: t,
            kinetic: self.scratch.kinetic_energy_at(t),
            phase: self.spec.drive.map(|d| d.phase(t)),
            height: self.spec.drive.map(|d| d.state(t).0),
        }
    }
}

#[derive(Default)]
struct FrameBatch {
    times: Vec<f64>,
    positions: Vec<[f32; 2]>,
    colours: Vec<rerun::Color>,
    piston: Vec<[[f32; 2]; 2]>,
    clock: Vec<String>,
    vx: Vec<f32>,
    vy: Vec<f32>,
    energy: Vec<f32>,
    ids: Vec<u32>,
    markers: [Vec<[f32; 2]>; 3],
    marker_counts: [Vec<usize>; 3],
}

impl FrameBatch {
    fn len(&self) -> usize {
        self.times.len()
    }
}

/// Time-series samples on their own grid (finer than the frames).
#[derive(Default)]
struct SeriesBatch {
    times: Vec<f64>,
    kinetic: Vec<f64>,
    phase: Vec<f64>,
    height: Vec<f64>,
}

/// Gathers what the renderer drew into Rerun chunks and sends them: [`BATCH_FRAMES`] frames
/// (fewer for large N), [`BATCH_SERIES`] samples, [`BATCH_CYCLES`] rows a chunk, each batch
/// counted in the order the drawn things arrive. So the chunks depend on that order alone,
/// which is the stream's whether one renderer drew it or parts did.
pub struct Batcher {
    rec: RecordingStream,
    spec: BoxSpec,
    collisions: bool,
    /// Disks N (for T = E/N per cycle).
    count: usize,
    batch: FrameBatch,
    series: SeriesBatch,
    cycles: Vec<CycleRecord>,
    /// Frames per `send_columns` call for this N.
    batch_frames: usize,
    pub sent: Sent,
}

impl Out for Batcher {
    fn put(&mut self, drawn: Drawn) -> Result<(), ViewError> {
        match drawn {
            Drawn::Frame(f) => self.frame(*f),
            Drawn::Sample(s) => self.sample(s),
            Drawn::Row(r) => {
                self.cycles.push(r);
                if self.cycles.len() >= BATCH_CYCLES {
                    self.flush_cycles()?;
                }
                Ok(())
            }
        }
    }
}

impl Batcher {
    pub fn new(rec: RecordingStream, spec: BoxSpec, collisions: bool, count: usize) -> Batcher {
        Batcher {
            rec,
            spec,
            collisions,
            count,
            batch: FrameBatch::default(),
            series: SeriesBatch::default(),
            cycles: Vec::new(),
            batch_frames: (BATCH_POINTS / count.max(1)).clamp(1, BATCH_FRAMES),
            sent: Sent::default(),
        }
    }

    pub fn recording(&self) -> &RecordingStream {
        &self.rec
    }

    /// Send everything buffered.
    pub fn flush(&mut self) -> Result<(), ViewError> {
        self.flush_frames()?;
        self.flush_series()?;
        self.flush_cycles()
    }

    fn frame(&mut self, f: Frame) -> Result<(), ViewError> {
        let b = &mut self.batch;
        b.ids.extend(0..f.positions.len() as u32);
        b.positions.extend_from_slice(&f.positions);
        b.colours.extend_from_slice(&f.colours);
        b.vx.extend_from_slice(&f.vx);
        b.vy.extend_from_slice(&f.vy);
        b.energy.extend_from_slice(&f.energy);
        for (k, m) in f.markers.into_iter().enumerate() {
            b.marker_counts[k].push(m.len());
            b.markers[k].extend(m);
        }
        b.times.push(f.time);
        b.clock.push(f.clock);
        if let Some(p) = f.piston {
            b.piston.push(p);
        }
        self.sent.frames += 1;
        if self.batch.len() >= self.batch_frames {
            self.flush_frames()?;
        }
        Ok(())
    }

    fn sample(&mut self, s: SeriesSample) -> Result<(), ViewError> {
        let b = &mut self.series;
        b.times.push(s.time);
        b.kinetic.push(s.kinetic);
        if let (Some(phase), Some(height)) = (s.phase, s.height) {
            b.phase.push(phase);
            b.height.push(height);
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
        let frames = self.batch.len();
        if frames == 0 {
            return Ok(());
        }
        let b = std::mem::take(&mut self.batch);
        let n = b.positions.len() / frames;
        let index_cols = self.index(&b.times);
        let index = || index_cols.clone();
        let lengths = || std::iter::repeat_n(n, frames);
        let f32s = |v: Vec<f32>| -> ArrayRef { Arc::new(Float32Array::from(v)) };
        let fields = DynamicArchetype::new(DISK_FIELDS)
            .with_component_from_data("disk", Arc::new(UInt32Array::from(b.ids)))
            .with_component_from_data("vx_m_per_s", f32s(b.vx))
            .with_component_from_data("vy_m_per_s", f32s(b.vy))
            .with_component_from_data("kinetic_energy_J", f32s(b.energy));
        let mut columns: Vec<SerializedComponentColumn> = Points2D::new(b.positions)
            .with_colors(b.colours)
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
                LineStrips2D::new(b.piston).columns_of_unit_batches()?,
            )?;
        }
        let at = layout::clock_position(&self.spec);
        self.rec.send_columns(
            paths::CLOCK,
            index(),
            Points2D::new(std::iter::repeat_n(at, frames))
                .with_labels(b.clock)
                .columns_of_unit_batches()?,
        )?;
        if self.collisions {
            for (kind, (markers, counts)) in CollisionKind::ALL
                .into_iter()
                .zip(b.markers.into_iter().zip(b.marker_counts))
            {
                self.sent.markers += markers.len() as u64;
                self.rec.send_columns(
                    layout::marker_path(kind),
                    index(),
                    Points2D::new(markers).columns(counts)?,
                )?;
            }
        }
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

/// Frames and per-cycle rows, out to one Rerun recording stream: a [`Renderer`] and the
/// [`Batcher`] it draws into (a live run, a replay on one core).
pub struct Streamer {
    pub renderer: Renderer,
    pub batcher: Batcher,
}

impl Streamer {
    pub fn new(rec: RecordingStream, spec: BoxSpec, opts: FrameOptions, count: usize) -> Streamer {
        Streamer {
            renderer: Renderer::new(spec, opts, count),
            batcher: Batcher::new(rec, spec, opts.collisions, count),
        }
    }

    pub fn recording(&self) -> &RecordingStream {
        self.batcher.recording()
    }

    pub fn spec(&self) -> &BoxSpec {
        self.renderer.spec()
    }

    pub fn sent(&self) -> Sent {
        self.batcher.sent
    }

    /// Snapshot-only recordings cannot be rebuilt between snapshots: show the snapshots alone.
    pub fn snapshot_frames_only(&mut self) {
        self.renderer.snapshot_frames_only();
        self.batcher.collisions = false;
    }

    /// True when no frame is left to emit at or after `t`: a replay may stop reading.
    pub fn done_before(&self, t: f64) -> bool {
        self.renderer.done_before(t)
    }

    /// An event at time `t` is about to change `state`: emit every frame earlier than `t`.
    pub fn before(&mut self, t: f64, state: &State) -> Result<(), ViewError> {
        self.renderer.emit_until(t, false, state, &mut self.batcher)
    }

    /// A frame at a snapshot instant (snapshot-only recordings).
    pub fn snapshot_frame(&mut self, t: f64, state: &State) -> Result<(), ViewError> {
        self.renderer.snapshot_frame(t, state, &mut self.batcher)
    }

    /// The stream ends at `t` with `state`: emit the frames up to and including `t`, then send
    /// everything buffered.
    pub fn finish(&mut self, t: f64, state: &State) -> Result<(), ViewError> {
        self.renderer
            .emit_until(t, true, state, &mut self.batcher)?;
        self.batcher.flush()
    }

    /// Send everything buffered (a stream that ends without a state to finish from: the
    /// rebuild stops at damage).
    pub fn flush(&mut self) -> Result<(), ViewError> {
        self.batcher.flush()
    }

    /// A collision that was just applied ([`Renderer::collision`]).
    pub fn collision(&mut self, c: &Collision) {
        self.renderer.collision(c);
    }

    /// One cycle's statistics ([`Renderer::cycle`]).
    pub fn cycle(&mut self, row: CycleRecord) -> Result<(), ViewError> {
        self.renderer.cycle(row, &mut self.batcher)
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
