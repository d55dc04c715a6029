//! The recorder: a [`Sink`] that writes an MCAP file. The engine thread only appends to columnar
//! batches; encoding, compression and I/O run on a writer thread (the second core).
//!
//! Lifecycle (after the mcap crate's writer): [`Recorder::finish`] writes the summary and
//! returns what was written; it is the only way to a complete file. If the process dies first,
//! every chunk already written stays readable (see [`super::reader`]). A failed write stops the
//! writer: the sink then asks the engine to stop, and `finish` reports the first error without
//! writing a summary over a damaged file.

use super::cycle::CycleStats;
use super::schema::{self, CollisionBatch, Snapshot, KIND_GUARDED};
use super::{RecordError, RecordMode, RunInfo, CHUNK_SIZE, MESSAGE_ENCODING, SCHEMA_ENCODING};
use crate::model::event::{Collision, Sample};
use crate::model::restitution::Numerics;
use crate::model::scene::{Scene, Walls};
use crate::model::state::Geometry;
use crate::sink::{Flow, Sink};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

/// zstd level of the chunks (see `open_writer`).
const ZSTD_LEVEL: u32 = 1;

/// Collisions per `/collisions` message.
pub const BATCH: usize = 8192;

/// Work between forced chunk ends: collisions plus disks synchronised by samples (a sample of
/// N disks counts N). A chunk reaches the disk only when it ends, so a process killed with
/// SIGKILL loses the chunk being filled. Chunks end at [`CHUNK_SIZE`] bytes, which a full
/// recording reaches every few hundredths of a second; a recording of snapshots alone, or a
/// run with few samples, could fill one for minutes. Ending a chunk after this much work
/// bounds the loss to about a second of the engine's time (it processes 2–3·10⁶ collisions a
/// second on the machines of `docs/performance/`), and, unlike a wall-clock timer, keeps the
/// file's bytes a function of the scene and seed alone.
pub const FLUSH_WORK: u64 = 2_000_000;

/// Work between keyframes (snapshots every reader can restart from), counted as for
/// [`FLUSH_WORK`]. Every instant between two keyframes is rebuilt from the first of them and
/// the collisions after it, so this bounds the cost of `state --at`: at the rebuild's 10⁷
/// collisions a second, 2¹⁸ units take about 25 ms. A keyframe costs 32 bytes a disk, about
/// 0.1–0.3 byte a collision at this spacing in the paper's scenes (`docs/recording.md`), where
/// 20 snapshots a cycle cost two thirds of a format-1 file. Each keyframe opens a chunk, so the
/// MCAP chunk index is the seek index.
pub const KEYFRAME_WORK: u64 = 1 << 18;

/// The keyframe rule of big boxes: besides [`KEYFRAME_WORK`], at least this many collisions a
/// disk between keyframes. A keyframe costs 32 bytes a disk; with the work rule alone a box of
/// N disks passed 2¹⁸ units every 2¹⁸/N samples (a sample counts N), so keyframes became most
/// of its file (49.8 bytes a collision at N = 262 144: one every sample). With 128 collisions a
/// disk between them a keyframe is 32 / (128 · 8.3) ≈ 3 % of the collisions' bytes at any N.
/// It applies where it binds, N > 2048 (128·N > 2¹⁸): smaller boxes, the paper's among them,
/// keep the work rule and their keyframes where they were.
pub const KEYFRAME_COLLISIONS_PER_DISK: u64 = 128;

/// A box with few collisions still gets a keyframe after this many times the larger of the
/// two spacings in work, so that `state --at` stays bounded there too.
pub const KEYFRAME_WORK_CAP: u64 = 8;

/// When a keyframe is due: at the first sample after `work` units of work and (when
/// `collisions` is not 0) `collisions` collisions since the last one, or after
/// [`KEYFRAME_WORK_CAP`] times the larger of the two in work alone. `/run` records both
/// (`keyframe_work`, `keyframe_collisions`; files before 2026-12-24 have no collision rule).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Keyframes {
    pub work: u64,
    pub collisions: u64,
}

impl Keyframes {
    /// Keyframes by work alone, every `work` units (at least one a sample).
    pub fn by_work(work: u64) -> Keyframes {
        Keyframes {
            work: work.max(1),
            collisions: 0,
        }
    }

    /// Is a keyframe due after `work` units of work and `collisions` collisions?
    pub fn due(&self, work: u64, collisions: u64) -> bool {
        work >= self.work
            && (self.collisions == 0
                || collisions >= self.collisions
                || work >= KEYFRAME_WORK_CAP.saturating_mul(self.work.max(self.collisions)))
    }
}

/// The default keyframe rule for `n` disks: 2¹⁸ units of work, and for n > 2048 also 128·n
/// collisions. `state --at` rebuilds what lies between two keyframes: about 25 ms up to
/// n = 2048 at the rebuild's 10⁷ collisions a second, then about 13 ms per 1000 disks
/// (3.4 s at n = 262 144) where collisions set the spacing, and at most 8 times that where
/// samples do; `simulate --keyframe-every` chooses another trade of size for seek time.
pub fn default_keyframes(n: usize) -> Keyframes {
    let c = KEYFRAME_COLLISIONS_PER_DISK.saturating_mul(n as u64);
    Keyframes {
        work: KEYFRAME_WORK,
        collisions: if c > KEYFRAME_WORK { c } else { 0 },
    }
}

/// Store the recorder's open `/stats` block (`cycle`, sums `acc`) in a checkpoint record.
fn open_cycle(r: &mut schema::CheckpointRecord, cycle: u64, acc: &CycleStats) {
    r.open_cycle = cycle;
    r.open_lid_momentum = acc.lid_momentum;
    r.open_piston_momentum = acc.piston_momentum;
    r.open_lid_hits = acc.lid_hits;
    r.open_piston_hits = acc.piston_hits;
    r.open_disk_collisions = acc.disk_collisions;
    r.open_virial = acc.virial;
    r.open_energy_injected = acc.energy_injected;
    r.open_energy_dissipated = acc.energy_dissipated;
    r.open_kinetic_energy_sum = acc.kinetic_energy_sum;
    r.open_samples = acc.samples;
}

/// Simulated seconds to MCAP nanoseconds.
#[inline]
pub fn to_ns(t: f64) -> u64 {
    if t <= 0.0 {
        0
    } else {
        (t * 1e9).round() as u64
    }
}

enum Msg {
    /// End the chunk being filled and hand the file's buffer to the system.
    Flush,
    Collisions(CollisionBatch),
    Snapshot(Box<Snapshot>),
    Checkpoint(Box<schema::CheckpointRecord>),
    Stats {
        log_time: u64,
        json: String,
    },
}

/// What a finished recording holds.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct RecordSummary {
    pub path: PathBuf,
    pub collisions: u64,
    pub collision_messages: u64,
    pub snapshots: u64,
    pub stats: u64,
    pub bytes: u64,
}

/// The MCAP recorder.
pub struct Recorder {
    mode: RecordMode,
    path: PathBuf,
    batch: CollisionBatch,
    next_index: u64,
    tx: Option<SyncSender<Msg>>,
    thread: Option<JoinHandle<Result<RecordSummary, RecordError>>>,
    failed: Arc<Mutex<Option<RecordError>>>,
    // Per-cycle statistics.
    block: f64,
    width: f64,
    cycle: u64,
    acc: CycleStats,
    geometry: Geometry,
    finished: bool,
    counts: RecordSummary,
    snapshot_every: u64,
    /// Work since the last forced chunk end (see [`FLUSH_WORK`]).
    work: u64,
    /// Work and collisions since the last keyframe, and the keyframe rule.
    keyframe_work: u64,
    keyframe_collisions: u64,
    keyframes: Keyframes,
}

/// Where a run comes from, as `/run` records it: a continuation, a given configuration, and
/// the numerics of its restitution law.
#[derive(Default)]
struct Origin {
    continues: Option<super::Continuation>,
    start: Option<super::StartInfo>,
    numerics: Numerics,
}

impl Recorder {
    /// Create `path` (and its folder) and write the header, schemas, channels and provenance.
    pub fn create(path: &Path, scene: &Scene, mode: RecordMode) -> Result<Recorder, RecordError> {
        Self::create_with(path, scene, mode, 0)
    }

    /// [`Recorder::create`], storing a snapshot at every `snapshot_every`-th sample as well as
    /// the keyframes (0: keyframes only, the default of a full recording); readers rebuild the
    /// samples in between exactly. A recording of snapshots alone stores every
    /// `snapshot_every`-th sample (0 counts as 1).
    pub fn create_with(
        path: &Path,
        scene: &Scene,
        mode: RecordMode,
        snapshot_every: u64,
    ) -> Result<Recorder, RecordError> {
        Self::create_with_keyframes(
            path,
            scene,
            mode,
            snapshot_every,
            default_keyframes(scene.count),
        )
    }

    /// [`Recorder::create_with`] with keyframes every `keyframe_work` units of work alone
    /// instead of [`default_keyframes`] (at least one a sample; `/run` records the value).
    /// Closer keyframes make `state --at` cheaper and the file larger; the tests use them to
    /// make many chunks of a short run.
    pub fn create_keyframed(
        path: &Path,
        scene: &Scene,
        mode: RecordMode,
        snapshot_every: u64,
        keyframe_work: u64,
    ) -> Result<Recorder, RecordError> {
        Self::create_with_keyframes(
            path,
            scene,
            mode,
            snapshot_every,
            Keyframes::by_work(keyframe_work),
        )
    }

    /// [`Recorder::create_with`] with the keyframe rule `keyframes` (`/run` records it).
    pub fn create_with_keyframes(
        path: &Path,
        scene: &Scene,
        mode: RecordMode,
        snapshot_every: u64,
        keyframes: Keyframes,
    ) -> Result<Recorder, RecordError> {
        Self::create_as(
            path,
            scene,
            mode,
            snapshot_every,
            keyframes,
            None,
            Numerics::default(),
        )
    }

    /// [`Recorder::create_with_keyframes`] with where the run comes from, as `/run` records
    /// it: `start`, a given configuration (`simulate --start`; `None`: the scene's own
    /// placement), and the restitution law's `numerics`
    /// ([`crate::engine::Engine::with_numerics`]; `verify` runs a file from before 2026-12-24
    /// again with the platform's `pow`).
    pub fn create_as(
        path: &Path,
        scene: &Scene,
        mode: RecordMode,
        snapshot_every: u64,
        keyframes: Keyframes,
        start: Option<super::StartInfo>,
        numerics: Numerics,
    ) -> Result<Recorder, RecordError> {
        Self::open(
            path,
            scene,
            mode,
            snapshot_every,
            keyframes,
            Origin {
                continues: None,
                start,
                numerics,
            },
        )
    }

    /// The recorder of a continuation (`simulate --continue`): `continues` names the run it
    /// continues, whose end checkpoint `start` is; the file's first message is `start` (as a
    /// start checkpoint, `schemas/checkpoint.md`), and its collisions, samples and cycles are
    /// numbered on from it. A run stopped in the middle of a cycle has that cycle's first part
    /// in its own `/stats` record and the rest in the continuation's first. `numerics` are
    /// the continued run's.
    #[allow(clippy::too_many_arguments)]
    pub fn create_continuing(
        path: &Path,
        scene: &Scene,
        mode: RecordMode,
        snapshot_every: u64,
        keyframes: Keyframes,
        start: &schema::CheckpointRecord,
        continues: super::Continuation,
        numerics: Numerics,
    ) -> Result<Recorder, RecordError> {
        let mut r = Self::open(
            path,
            scene,
            mode,
            snapshot_every,
            keyframes,
            Origin {
                continues: Some(continues),
                start: None,
                numerics,
            },
        )?;
        r.next_index = start.next_index;
        r.batch.first_index = start.next_index;
        // The open /stats block goes on: the continuation's first record is the one run's.
        r.cycle = start.open_cycle;
        r.acc = CycleStats {
            cycle: start.open_cycle,
            lid_momentum: start.open_lid_momentum,
            piston_momentum: start.open_piston_momentum,
            lid_hits: start.open_lid_hits,
            piston_hits: start.open_piston_hits,
            disk_collisions: start.open_disk_collisions,
            virial: start.open_virial,
            energy_injected: start.open_energy_injected,
            energy_dissipated: start.open_energy_dissipated,
            kinetic_energy_sum: start.open_kinetic_energy_sum,
            samples: start.open_samples,
        };
        let mut record = start.clone();
        record.role = schema::CHECKPOINT_START;
        if r.send(Msg::Checkpoint(Box::new(record))) == Flow::Stop {
            return Err(r
                .finish()
                .err()
                .unwrap_or_else(|| RecordError::WriterPanicked {
                    path: path.to_path_buf(),
                }));
        }
        Ok(r)
    }

    fn open(
        path: &Path,
        scene: &Scene,
        mode: RecordMode,
        snapshot_every: u64,
        keyframes: Keyframes,
        origin: Origin,
    ) -> Result<Recorder, RecordError> {
        // Without collisions nothing between snapshots can be rebuilt: every stored
        // snapshot stands alone, and there are no keyframes.
        let snapshot_every = if mode == RecordMode::Snapshots {
            snapshot_every.max(1)
        } else {
            snapshot_every
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| RecordError::io(dir, e))?;
        }
        let file = open_exclusive(path)?;
        let mut info = RunInfo::new(scene, mode);
        info.snapshot_every = snapshot_every;
        info.continues = origin.continues;
        info.start = origin.start;
        info.restitution_numerics = origin.numerics.name().into();
        if mode == RecordMode::All {
            info.keyframe_work = keyframes.work.max(1);
            info.keyframe_collisions = keyframes.collisions;
        }
        let id_width = schema::id_width(scene.count);
        let (tx, rx) = sync_channel::<Msg>(8);
        let failed = Arc::new(Mutex::new(None));
        let writer = open_writer(BufWriter::with_capacity(1 << 20, file), &info).map_err(|e| {
            RecordError::Mcap {
                path: path.to_path_buf(),
                source: Arc::new(e),
            }
        })?;
        let thread_failed = failed.clone();
        let thread_path = path.to_path_buf();
        let thread = std::thread::Builder::new()
            .name("vibrobox-recorder".into())
            .spawn(move || writer_thread(writer, rx, thread_failed, thread_path, id_width))
            .map_err(|e| RecordError::io(path, e))?;
        let block = scene.drive().map_or(scene.sample_interval, |d| d.period());
        Ok(Recorder {
            mode,
            path: path.to_path_buf(),
            batch: CollisionBatch {
                version: schema::COLLISIONS_VERSION,
                ..Default::default()
            },
            next_index: 0,
            tx: Some(tx),
            thread: Some(thread),
            failed,
            block,
            width: scene.width,
            cycle: 0,
            acc: CycleStats::default(),
            geometry: scene.geometry(),
            finished: false,
            snapshot_every,
            work: 0,
            keyframe_work: 0,
            keyframe_collisions: 0,
            keyframes: info.keyframes(),
            counts: RecordSummary {
                path: path.to_path_buf(),
                ..Default::default()
            },
        })
    }

    /// The first write error, if any.
    pub fn error(&self) -> Option<RecordError> {
        self.failed.lock().ok().and_then(|g| g.clone())
    }

    fn send(&mut self, msg: Msg) -> Flow {
        if self.error().is_some() {
            return Flow::Stop;
        }
        match &self.tx {
            Some(tx) => {
                if tx.send(msg).is_err() {
                    return Flow::Stop;
                }
                Flow::Continue
            }
            None => Flow::Stop,
        }
    }

    fn flush_batch(&mut self) -> Flow {
        if self.batch.is_empty() {
            return Flow::Continue;
        }
        let first = self.batch.first_index + self.batch.len() as u64;
        let mut next = CollisionBatch {
            version: schema::COLLISIONS_VERSION,
            first_index: first,
            ..Default::default()
        };
        let cap = self.batch.len();
        next.time.reserve(cap);
        std::mem::swap(&mut next, &mut self.batch);
        self.counts.collision_messages += 1;
        self.send(Msg::Collisions(next))
    }

    /// Send the collisions batched so far and end the chunk ([`FLUSH_WORK`]).
    #[cold]
    fn flush_chunk(&mut self) -> Flow {
        self.work = 0;
        if self.flush_batch() == Flow::Stop {
            return Flow::Stop;
        }
        self.send(Msg::Flush)
    }

    fn close_cycle(&mut self, end_time: f64) -> Flow {
        let record = self
            .acc
            .record(self.cycle, end_time, self.width, self.block);
        self.acc = CycleStats::default();
        self.cycle += 1;
        self.counts.stats += 1;
        let json = serde_json::to_string(&record).unwrap_or_default();
        self.send(Msg::Stats {
            log_time: to_ns(end_time),
            json,
        })
    }

    /// Write the summary and close the file. Idempotent; the first error wins.
    pub fn finish(&mut self) -> Result<RecordSummary, RecordError> {
        if !self.finished {
            self.finished = true;
            let _ = self.flush_batch();
            self.tx = None; // closes the channel: the writer thread finishes the file
        }
        match self.thread.take() {
            Some(h) => match h.join() {
                Ok(Ok(mut s)) => {
                    s.collisions = self.counts.collisions;
                    s.collision_messages = self.counts.collision_messages;
                    s.snapshots = self.counts.snapshots;
                    s.stats = self.counts.stats;
                    self.counts = s.clone();
                    Ok(s)
                }
                Ok(Err(e)) => Err(e),
                Err(_) => Err(RecordError::WriterPanicked {
                    path: self.path.clone(),
                }),
            },
            None => match self.error() {
                Some(e) => Err(e),
                None => Ok(self.counts.clone()),
            },
        }
    }

    fn snapshot(&mut self, s: &Sample, is_final: bool) -> Flow {
        if self.flush_batch() == Flow::Stop {
            return Flow::Stop;
        }
        let n = s.state.len();
        let mut snap = Snapshot {
            version: schema::SNAPSHOT_VERSION,
            sample: s.index,
            is_final: is_final as u8,
            time: s.time,
            collisions_before: self.next_index,
            piston_y: s.piston.map_or(f64::NAN, |p| p.0),
            piston_v: s.piston.map_or(f64::NAN, |p| p.1),
            phase: s.phase.unwrap_or(f64::NAN),
            x: Vec::with_capacity(n),
            y: Vec::with_capacity(n),
            vx: Vec::with_capacity(n),
            vy: Vec::with_capacity(n),
        };
        for i in 0..n {
            // Every disk is synchronised at a sample: its stored state is the state at s.time.
            let (p, v) = s.state.wrapped_at(i, s.time);
            snap.x.push(p.x);
            snap.y.push(p.y);
            snap.vx.push(v.x);
            snap.vy.push(v.y);
        }
        self.counts.snapshots += 1;
        self.send(Msg::Snapshot(Box::new(snap)))
    }
}

impl Drop for Recorder {
    /// Best effort: a recorder dropped without `finish` (an error path) still closes its file.
    fn drop(&mut self) {
        if self.thread.is_some() {
            let _ = self.finish();
        }
    }
}

impl Sink for Recorder {
    #[inline]
    fn collision(&mut self, c: &Collision) -> Flow {
        debug_assert_eq!(c.index, self.next_index);
        self.next_index += 1;
        self.work += 1;
        if self.work >= FLUSH_WORK && self.flush_chunk() == Flow::Stop {
            return Flow::Stop;
        }
        self.keyframe_work += 1;
        self.keyframe_collisions += 1;
        self.counts.collisions += 1;
        self.acc.add(c, &self.geometry);
        if self.mode != RecordMode::All {
            return Flow::Continue;
        }
        let b = &mut self.batch;
        b.time.push(c.time);
        b.kind
            .push(c.kind as u8 | if c.guarded { KIND_GUARDED } else { 0 });
        b.i.push(c.i);
        b.j.push(c.j);
        if b.len() >= BATCH {
            return self.flush_batch();
        }
        Flow::Continue
    }

    fn sample(&mut self, s: &Sample) -> Flow {
        // A sample at a cycle boundary closes the cycle before it.
        let b = (s.time / self.block + 1e-9).floor() as u64;
        while self.cycle < b {
            let end = (self.cycle + 1) as f64 * self.block;
            if self.close_cycle(end) == Flow::Stop {
                return Flow::Stop;
            }
        }
        self.acc.add_sample(s);
        self.work += s.state.len() as u64;
        self.keyframe_work += s.state.len() as u64;
        // A keyframe opens a chunk: the first sample, then the first the rule makes due.
        if self.mode == RecordMode::All
            && (s.index == 0
                || self
                    .keyframes
                    .due(self.keyframe_work, self.keyframe_collisions))
        {
            self.keyframe_work = 0;
            self.keyframe_collisions = 0;
            if s.index > 0 && self.flush_chunk() == Flow::Stop {
                return Flow::Stop;
            }
            return self.snapshot(s, false);
        }
        if self.work >= FLUSH_WORK && self.flush_chunk() == Flow::Stop {
            return Flow::Stop;
        }
        if self.snapshot_every == 0 || !s.index.is_multiple_of(self.snapshot_every) {
            return Flow::Continue;
        }
        self.snapshot(s, false)
    }

    /// Writes the end checkpoint after the last collision (`schemas/checkpoint.md`).
    fn checkpoint(
        &mut self,
        c: &crate::model::state::Checkpoint,
    ) -> Result<(), crate::sink::SinkError> {
        let _ = self.flush_batch();
        let mut record = schema::CheckpointRecord::new(c, schema::CHECKPOINT_END);
        open_cycle(&mut record, self.cycle, &self.acc);
        let _ = self.send(Msg::Checkpoint(Box::new(record)));
        match self.error() {
            Some(e) => Err(crate::sink::SinkError::new(e)),
            None => Ok(()),
        }
    }

    /// Writes the final snapshot and the last batch; a write that failed at any time in the
    /// run is reported here (and again by [`Recorder::finish`]).
    fn end(&mut self, s: &Sample) -> Result<(), crate::sink::SinkError> {
        // The final snapshot opens a chunk too (a full recording): every snapshot after the
        // first then starts its chunk, and a reader can split the file at any of them.
        if self.mode == RecordMode::All {
            let _ = self.flush_chunk();
        }
        let _ = self.snapshot(s, true);
        let _ = self.flush_batch();
        match self.error() {
            Some(e) => Err(crate::sink::SinkError::new(e)),
            None => Ok(()),
        }
    }
}

fn open_writer<W: Write + Seek>(w: W, info: &RunInfo) -> mcap::McapResult<Writers<W>> {
    let mut writer = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        // Single-threaded zstd inside the writer thread: output bytes must not depend on the
        // machine's core count (determinism), and the engine already has the other core.
        .compression_threads(0)
        // zstd level 1, not the default 3: the writer thread must keep up with the engine
        // (at n = 5 the recording overhead fell from +121–159% to +42–72% of the run, for
        // 2.4% more bytes: 80.5 against 78.6 a collision, collisions alone 28.3 against 26.5).
        .compression_level(ZSTD_LEVEL)
        .chunk_size(Some(CHUNK_SIZE))
        .profile("vibrobox")
        .library(format!(
            "vibrobox/{} mcap-rust/0.26.0",
            env!("CARGO_PKG_VERSION")
        ))
        .create(w)?;
    let run_schema = writer.add_schema(
        "vibrobox.Run",
        "jsonschema",
        super::RUN_JSON_SCHEMA.as_bytes(),
    )?;
    let run = writer.add_channel(run_schema, "/run", "json", &BTreeMap::new())?;
    let coll_schema = writer.add_schema(
        "vibrobox.CollisionBatch",
        SCHEMA_ENCODING,
        super::COLLISIONS_SCHEMA.as_bytes(),
    )?;
    let collisions = writer.add_channel(
        coll_schema,
        "/collisions",
        MESSAGE_ENCODING,
        &BTreeMap::new(),
    )?;
    let snap_schema = writer.add_schema(
        "vibrobox.Snapshot",
        SCHEMA_ENCODING,
        super::SNAPSHOT_SCHEMA.as_bytes(),
    )?;
    let snapshots = writer.add_channel(
        snap_schema,
        "/snapshots",
        MESSAGE_ENCODING,
        &BTreeMap::new(),
    )?;
    let stats_schema = writer.add_schema(
        "vibrobox.CycleStats",
        "jsonschema",
        super::STATS_JSON_SCHEMA.as_bytes(),
    )?;
    let stats = writer.add_channel(stats_schema, "/stats", "json", &BTreeMap::new())?;
    let checkpoint_schema = writer.add_schema(
        "vibrobox.Checkpoint",
        SCHEMA_ENCODING,
        super::CHECKPOINT_SCHEMA.as_bytes(),
    )?;
    let checkpoints = writer.add_channel(
        checkpoint_schema,
        "/checkpoint",
        MESSAGE_ENCODING,
        &BTreeMap::new(),
    )?;
    let json = serde_json::to_vec(info).unwrap_or_default();
    writer.write_to_known_channel(
        &mcap::records::MessageHeader {
            channel_id: run,
            sequence: 0,
            log_time: 0,
            publish_time: 0,
        },
        &json,
    )?;
    writer.write_metadata(&mcap::records::Metadata {
        name: "vibrobox.run".into(),
        metadata: info.metadata(),
    })?;
    writer.attach(&mcap::Attachment {
        log_time: 0,
        create_time: 0,
        name: "scene.toml".into(),
        media_type: "application/toml".into(),
        data: std::borrow::Cow::Borrowed(info.scene_toml.as_bytes()),
    })?;
    Ok(Writers {
        writer,
        collisions,
        snapshots,
        stats,
        checkpoints,
        seq: [0; 4],
    })
}

struct Writers<W: Write + Seek> {
    writer: mcap::Writer<W>,
    collisions: u16,
    snapshots: u16,
    stats: u16,
    checkpoints: u16,
    seq: [u32; 4],
}

impl<W: Write + Seek> Writers<W> {
    fn put(&mut self, k: usize, channel: u16, log_time: u64, data: &[u8]) -> mcap::McapResult<()> {
        let sequence = self.seq[k];
        self.seq[k] = sequence.wrapping_add(1);
        self.writer.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence,
                log_time,
                publish_time: log_time,
            },
            data,
        )
    }
}

fn writer_thread<W: Write + Seek>(
    mut w: Writers<W>,
    rx: Receiver<Msg>,
    failed: Arc<Mutex<Option<RecordError>>>,
    path: PathBuf,
    id_width: u8,
) -> Result<RecordSummary, RecordError> {
    let fail = |e: RecordError| {
        if let Ok(mut g) = failed.lock() {
            if g.is_none() {
                *g = Some(e.clone());
            }
        }
        e
    };
    let mcap = |e: mcap::McapError| RecordError::Mcap {
        path: path.clone(),
        source: Arc::new(e),
    };
    let codec = |e: schema::CodecError| RecordError::Codec {
        path: path.clone(),
        source: Arc::new(e),
    };
    let mut first_error: Option<RecordError> = None;
    for msg in rx {
        if first_error.is_some() {
            continue; // drain, so the engine never blocks on a dead writer
        }
        let r = match msg {
            Msg::Flush => w.writer.flush().map_err(mcap),
            Msg::Collisions(b) => {
                let t = b.time.first().copied().unwrap_or(0.0);
                schema::encode_collisions(&b, id_width)
                    .map_err(codec)
                    .and_then(|bytes| w.put(0, w.collisions, to_ns(t), &bytes).map_err(mcap))
            }
            Msg::Snapshot(s) => schema::encode(&*s)
                .map_err(codec)
                .and_then(|bytes| w.put(1, w.snapshots, to_ns(s.time), &bytes).map_err(mcap)),
            Msg::Checkpoint(c) => schema::encode(&*c)
                .map_err(codec)
                .and_then(|bytes| w.put(3, w.checkpoints, to_ns(c.time), &bytes).map_err(mcap)),
            Msg::Stats { log_time, json } => {
                w.put(2, w.stats, log_time, json.as_bytes()).map_err(mcap)
            }
        };
        if let Err(e) = r {
            first_error = Some(fail(e));
        }
    }
    if let Some(e) = first_error {
        // No summary over a damaged file: the chunks already written stay readable.
        return Err(e);
    }
    w.writer.finish().map_err(|e| fail(mcap(e)))?;
    let mut inner = w.writer.into_inner();
    inner.flush().map_err(|e| fail(RecordError::io(&path, e)))?;
    drop(inner);
    let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    Ok(RecordSummary {
        path,
        bytes,
        ..Default::default()
    })
}

/// Open `path` for writing, as its only writer: the file is locked (an advisory lock, as
/// `flock(2)` gives) before it is emptied, so a second run given the same `--out` fails with
/// [`RecordError::Busy`] and leaves the first run's file whole. The lock ends with the file's
/// last handle, when the recording is finished or the process ends.
fn open_exclusive(path: &Path) -> Result<std::fs::File, RecordError> {
    let file = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(|e| RecordError::io(path, e))?;
    match file.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            return Err(RecordError::Busy {
                path: path.to_path_buf(),
            })
        }
        Err(std::fs::TryLockError::Error(e)) => return Err(RecordError::io(path, e)),
    }
    // Only a regular file is emptied: `--out /dev/null` (or /dev/full) is a device.
    if file.metadata().is_ok_and(|m| m.is_file()) {
        file.set_len(0).map_err(|e| RecordError::io(path, e))?;
    }
    Ok(file)
}

/// Where `vibrobox simulate` writes by default: `recordings/<kind>-N<count>-<hash>-seed<seed>.mcap`,
/// the hash being of the resolved scene.
pub fn default_path(scene: &Scene) -> PathBuf {
    let toml = scene.to_toml();
    let h = crate::hash::fnv1a(toml.as_bytes());
    let kind = match scene.walls {
        Walls::Vibrated { .. } => "vibrated",
        Walls::Periodic { .. } => "periodic",
    };
    PathBuf::from("recordings").join(format!(
        "{kind}-N{}-{:08x}-seed{}.mcap",
        scene.count, h as u32, scene.seed
    ))
}
