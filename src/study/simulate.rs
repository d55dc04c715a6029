//! One run of a scene, as `vibrobox simulate` and the Python package's `vibrobox.simulate` make
//! it: the engine, the live observer and (optionally) the recorder, a [`Monitor`] that may stop
//! the run, and the report `simulate --json` prints.
//!
//! **How a stop ends a run.** The monitor is asked at every sample and every 2¹⁶ collisions.
//! When it says stop, the event that asked has already been handed to every sink (a collision
//! the engine applied is recorded, so the final snapshot agrees with the rebuild), the engine
//! synchronises every disk, the recorder writes the final snapshot, ends the open chunk and
//! writes the summary: the file is complete and `inspect` accepts it.

use crate::engine::{Engine, EngineError, EngineStats, InitError, RunEnd};
use crate::model::event::{Collision, Sample};
use crate::model::scene::{Scene, SceneFile};
use crate::observe::{CycleStats, Measurements, Observer};
use crate::record::{self, RecordError, RecordMode, RecordSummary, Recorder};
use crate::sink::{Fanout, Flow, Sink, SinkError};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What to record and report.
#[derive(Debug, Clone, Default)]
pub struct SimulateOptions {
    /// `None`: no recording.
    pub record: Option<RecordMode>,
    /// The recording's path (default: [`record::default_path`]).
    pub out: Option<PathBuf>,
    /// Also store every K-th sample (see [`Recorder::create_with`]).
    pub snapshot_every: u64,
    /// Keyframes every this many units of work alone (`None`: [`record::writer::default_keyframes`]).
    pub keyframe_work: Option<u64>,
    /// Include the per-cycle accumulators in the report.
    pub per_cycle: bool,
    /// Files the run was made from (the scene file): the recording may not overwrite them.
    pub inputs: Vec<PathBuf>,
}

/// Asked during a run whether to go on (Ctrl-C, a progress bar).
pub trait Monitor {
    /// At every sample and every 2¹⁶ collisions: `t` is the simulated time, `collisions` the
    /// count so far. [`Flow::Stop`] ends the run cleanly.
    fn poll(&mut self, t: f64, collisions: u64) -> Flow;
}

/// A monitor that never stops a run.
pub struct NoMonitor;

impl Monitor for NoMonitor {
    fn poll(&mut self, _: f64, _: u64) -> Flow {
        Flow::Continue
    }
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    #[error("initial state: {0}")]
    Init(#[from] InitError),
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error("recording failed, run stopped: {0}")]
    Record(#[from] RecordError),
    #[error(transparent)]
    Sink(#[from] SinkError),
    #[error("the recording's path {} is the scene file the run reads; choose another --out", .0.display())]
    OutputIsInput(PathBuf),
    /// A starting configuration the scene cannot run.
    #[error("--start: {0}")]
    State(#[from] crate::engine::init::StateError),
    /// A recording that cannot be continued, and why.
    #[error("{}: cannot continue this run: {why}", path.display())]
    CannotContinue { path: PathBuf, why: String },
}

/// True when `a` and `b` name one existing file (the same device and inode on Unix; the same
/// canonical path elsewhere).
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(ma), Ok(mb)) => {
            #[cfg(unix)]
            {
                use std::os::unix::fs::MetadataExt;
                ma.dev() == mb.dev() && ma.ino() == mb.ino()
            }
            #[cfg(not(unix))]
            {
                let _ = (ma, mb);
                matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
            }
        }
        _ => false,
    }
}

/// The engine's counters, as `simulate --json` prints them.
#[derive(Debug, Clone, Serialize)]
pub struct EngineJson {
    pub events_popped: u64,
    pub cell_crossings: u64,
    pub stale_predictions: u64,
    pub rejected_predictions: u64,
    pub collisions_total: u64,
    pub bytes_per_particle: f64,
}

impl EngineJson {
    pub fn new(s: &EngineStats, bytes_per_particle: f64) -> EngineJson {
        EngineJson {
            events_popped: s.popped,
            cell_crossings: s.crossings,
            stale_predictions: s.stale,
            rejected_predictions: s.rejected,
            collisions_total: s.total_collisions(),
            bytes_per_particle,
        }
    }
}

/// What `simulate --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct SimulateReport {
    #[serde(flatten)]
    pub measured: Measurements,
    pub wall_seconds: f64,
    pub collisions_per_second: f64,
    pub simulated_time: f64,
    pub stopped: bool,
    pub seed: u64,
    pub particles: usize,
    pub layers: f64,
    pub engine: EngineJson,
    pub scene: SceneFile,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cycles: Option<Vec<CycleStats>>,
    /// What the recording holds (`None` without one).
    pub recording: Option<RecordSummary>,
    /// The engine's counters, for the table the CLI prints.
    #[serde(skip)]
    pub stats: EngineStats,
}

/// Hands every event to the inner sink, then asks the monitor (see the module's documentation).
struct Control<'a, S, M> {
    inner: S,
    monitor: &'a mut M,
    collisions: u64,
}

impl<S: Sink, M: Monitor> Sink for Control<'_, S, M> {
    #[inline(always)]
    fn collision(&mut self, c: &Collision) -> Flow {
        self.collisions += 1;
        // The collision is the engine's already: it reaches every sink before any stop.
        let flow = self.inner.collision(c);
        if self.collisions & 0xffff == 0 && self.monitor.poll(c.time, self.collisions) == Flow::Stop
        {
            return Flow::Stop;
        }
        flow
    }
    fn sample(&mut self, s: &Sample) -> Flow {
        let flow = self.inner.sample(s);
        if self.monitor.poll(s.time, self.collisions) == Flow::Stop {
            return Flow::Stop;
        }
        flow
    }
    fn end(&mut self, s: &Sample) -> Result<(), SinkError> {
        self.inner.end(s)
    }
    fn checkpoint(&mut self, c: &crate::model::state::Checkpoint) -> Result<(), SinkError> {
        self.inner.checkpoint(c)
    }
}

/// Run `scene` to its end (or until the monitor stops it), recording as `opts` say.
pub fn simulate<M: Monitor>(
    scene: &Scene,
    opts: &SimulateOptions,
    monitor: &mut M,
) -> Result<SimulateReport, SimulateError> {
    let engine = Engine::new(scene)?;
    let recorder = recorder(scene, opts, None)?;
    drive(scene, engine, recorder, opts, monitor)
}

/// The recorder `opts` ask for (`None` without one), at `opts.out` or the default path, never
/// over an input file; `start` says where a run from a given configuration came from.
fn recorder(
    scene: &Scene,
    opts: &SimulateOptions,
    start: Option<record::StartInfo>,
) -> Result<Option<Recorder>, SimulateError> {
    let Some(mode) = opts.record else {
        return Ok(None);
    };
    let path = opts
        .out
        .clone()
        .unwrap_or_else(|| record::default_path(scene));
    if let Some(input) = opts.inputs.iter().find(|i| same_file(i, &path)) {
        return Err(SimulateError::OutputIsInput(input.clone()));
    }
    let keyframes = opts.keyframe_work.map_or_else(
        || record::writer::default_keyframes(scene.count),
        record::writer::Keyframes::by_work,
    );
    Ok(Some(Recorder::create_as(
        &path,
        scene,
        mode,
        opts.snapshot_every,
        keyframes,
        start,
        crate::model::restitution::Numerics::default(),
    )?))
}

/// Run `scene` from a given starting configuration (`simulate --start`) instead of its own
/// placement, checked first ([`crate::engine::init::check_state`]); `/run` records where it
/// came from, and the first snapshot holds it.
pub fn simulate_from<M: Monitor>(
    scene: &Scene,
    start: &crate::study::start::Start,
    opts: &SimulateOptions,
    monitor: &mut M,
) -> Result<SimulateReport, SimulateError> {
    crate::engine::init::check_state(scene, &start.pos, &start.vel)?;
    let engine = Engine::from_state(
        scene,
        start.pos.clone(),
        start.vel.clone(),
        crate::engine::NeighbourSearch::Cells,
    );
    let start = record::StartInfo {
        source: start.source.clone(),
        fnv1a: start.fnv1a(),
    };
    let recorder = recorder(scene, opts, Some(start))?;
    drive(scene, engine, recorder, opts, monitor)
}

/// How much longer a continuation runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Extend {
    /// The scene's run made this many drive cycles longer (vibrated boxes).
    Cycles(f64),
    /// The scene's run made this much longer (s).
    Time(f64),
}

/// What a continuation starts from: the continued file's `/run`, its end checkpoint, and the
/// scene with the longer run.
#[derive(Debug, Clone)]
pub struct Continuation {
    pub info: record::RunInfo,
    pub checkpoint: crate::model::state::Checkpoint,
    /// The end checkpoint as the file holds it (with the recorder's open `/stats` block).
    pub record: record::schema::CheckpointRecord,
    pub scene: Scene,
    /// What the continuation's `/run` says it continues.
    pub continues: record::Continuation,
}

/// The default path of a continuation of `path`: `NAME-part2.mcap` beside it, or
/// `NAME-partK+1.mcap` for `NAME-partK.mcap`.
pub fn continuation_path(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let (base, part) = match stem.rsplit_once("-part") {
        Some((b, k)) if k.parse::<u64>().is_ok() => (b.to_string(), k.parse::<u64>().unwrap_or(1)),
        _ => (stem.clone(), 1),
    };
    path.with_file_name(format!("{base}-part{}.mcap", part + 1))
}

/// Read what continuing the recording at `path` needs: its end checkpoint (found from the
/// chunk index, near the file's end) checked against its final snapshot, and its scene with
/// the run made longer by `extend`. A run that was stopped early (Ctrl-C) first runs to its
/// scene's end, then `extend` more; `Extend::Cycles(0.0)` only finishes it.
pub fn prepare_continuation(path: &Path, extend: Extend) -> Result<Continuation, SimulateError> {
    use record::reader::Item;
    use record::schema::{self, CHECKPOINT_END};
    let cannot = |why: String| SimulateError::CannotContinue {
        path: path.into(),
        why,
    };
    let mut reader = record::Reader::open(path)?;
    let info = reader.info.clone();
    let scene = info
        .scene()
        .map_err(|e| cannot(format!("its scene does not read back: {e}")))?;
    // The end checkpoint is in the last chunk holding /checkpoint messages (the final
    // snapshot follows in a chunk of its own): seek there when the index says where.
    let at = reader.channel_id("/checkpoint").and_then(|id| {
        let index = reader.chunk_index()?;
        index
            .iter()
            .filter(|c| c.channels.contains(&id))
            .map(|c| c.offset)
            .next_back()
    });
    if let Some(at) = at {
        reader.seek_chunk(at)?;
    }
    let (mut end, mut last, mut damage) = (None, None, None);
    while let Some(item) = reader.next_item() {
        match item {
            Ok(Item::Checkpoint(c)) if c.role == CHECKPOINT_END => end = Some(c),
            Ok(Item::Snapshot(s)) if s.is_final == 1 => last = Some(s),
            Ok(_) => {}
            Err(e) => {
                damage = Some(e);
                break;
            }
        }
    }
    let (Some(end), None) = (end, &damage) else {
        return Err(cannot(match damage {
            Some(e) => format!("its end is damaged, so it has no end checkpoint to go on from ({e})"),
            None => "it has no end checkpoint: the run was killed (or the file cut short) before its end, or the file was written before vibrobox recorded checkpoints (2026-12-24)".into(),
        }));
    };
    let Some(last) = last else {
        return Err(cannot(
            "it has no final snapshot after its end checkpoint".into(),
        ));
    };
    if end.time.to_bits() != last.time.to_bits()
        || end.next_index != last.collisions_before
        || end.len() != scene.count
    {
        return Err(cannot(format!(
            "its end checkpoint (t = {} s, {} collisions, {} disks) does not match its final snapshot (t = {} s, {} collisions) and scene ({} disks)",
            crate::model::scene::num(end.time),
            end.next_index,
            end.len(),
            crate::model::scene::num(last.time),
            last.collisions_before,
            scene.count
        )));
    }
    let set = match extend {
        Extend::Cycles(k) => {
            let Some(d) = scene.drive() else {
                return Err(cannot(
                    "--cycles counts drive cycles, and this box has no piston: give --time".into(),
                ));
            };
            if !(k.is_finite() && k >= 0.0) {
                return Err(cannot(format!("--cycles {k}: give a number of cycles ≥ 0")));
            }
            let cycles = scene.duration * d.frequency;
            let cycles = if (cycles - cycles.round()).abs() < 1e-9 {
                cycles.round()
            } else {
                cycles
            };
            format!("run.cycles={:?}", cycles + k)
        }
        Extend::Time(t) => {
            if !(t.is_finite() && t >= 0.0) {
                return Err(cannot(format!("--time {t}: give a time ≥ 0 s")));
            }
            format!("run.time={:?}", scene.duration + t)
        }
    };
    let longer = Scene::from_toml_with(&info.scene_toml, &[set])
        .map_err(|e| cannot(format!("the longer run is not a valid scene: {e}")))?;
    if longer.duration <= end.time {
        return Err(cannot(format!(
            "it ran to its end at t = {} s; give --cycles K or --time S to run longer",
            crate::model::scene::num(end.time)
        )));
    }
    let bytes = schema::encode(&*end).map_err(|e| cannot(e.to_string()))?;
    let continues = record::Continuation {
        file: path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        time: end.time,
        collisions: end.next_index,
        next_sample: end.next_sample,
        checkpoint_fnv1a: format!("{:016x}", crate::hash::fnv1a(&bytes)),
    };
    Ok(Continuation {
        checkpoint: end.checkpoint(),
        record: *end,
        info,
        scene: longer,
        continues,
    })
}

/// Continue a recorded run (`simulate --continue`): from `c`'s checkpoint to the end of its
/// longer scene, recorded (unless `opts.record` is `None`) with the continued file's mode,
/// snapshot and keyframe settings into `opts.out` (default [`continuation_path`]). The events
/// are those one run to the same end would have had, bit for bit; the report measures the
/// continuation's part alone.
pub fn continue_run<M: Monitor>(
    from: &Path,
    c: &Continuation,
    opts: &SimulateOptions,
    monitor: &mut M,
) -> Result<SimulateReport, SimulateError> {
    let scene = &c.scene;
    let cannot = |why: String| SimulateError::CannotContinue {
        path: from.into(),
        why,
    };
    // The continued run's numerics (a file from before 2026-12-24 used the platform's pow).
    let numerics = c.info.numerics().map_err(cannot)?;
    let engine =
        Engine::from_checkpoint(scene, &c.checkpoint, crate::engine::NeighbourSearch::Cells)
            .map_err(|e| cannot(e.to_string()))?
            .with_numerics(numerics);
    let recorder = match opts.record {
        None => None,
        Some(mode) => {
            let path = opts.out.clone().unwrap_or_else(|| continuation_path(from));
            if same_file(from, &path) {
                return Err(SimulateError::OutputIsInput(path));
            }
            Some(Recorder::create_continuing(
                &path,
                scene,
                mode,
                c.info.snapshot_every,
                c.info.keyframes(),
                &c.record,
                c.continues.clone(),
                numerics,
            )?)
        }
    };
    // The engine samples from the next instant on: the observer gets the checkpoint's own
    // sample first, as a reader of the file does (the run to the checkpoint had it as its end),
    // so that the report measures the continuation from its start (before: 9.95 of 10 cycles,
    // and an energy balance open by the collisions before the first sample).
    // Nothing before the checkpoint is in this run: the transient ends there at the latest,
    // as `analyze` reads a continuation on its own.
    let mut measured = scene.clone();
    measured.skip = measured.skip.max(engine.now());
    let mut observer = Observer::new(&measured);
    let dt = engine.sample_interval();
    // The sample's instant as the engine and the reader name it, k·Δt.
    let k = (engine.now() / dt).round() as u64;
    let t0 = k as f64 * dt;
    let drive_state = scene.drive();
    observer.sample(&Sample {
        index: k,
        time: t0,
        state: engine.state(),
        piston: drive_state.map(|d| d.state(t0)),
        phase: drive_state.map(|d| d.phase(t0)),
    });
    drive_with(observer, scene, engine, recorder, opts, monitor)
}

/// Run `engine` to the end of `scene` with the live observer and `recorder`, under `monitor`.
fn drive<M: Monitor>(
    scene: &Scene,
    engine: Engine,
    recorder: Option<Recorder>,
    opts: &SimulateOptions,
    monitor: &mut M,
) -> Result<SimulateReport, SimulateError> {
    drive_with(Observer::new(scene), scene, engine, recorder, opts, monitor)
}

/// [`drive`] with an observer that may have seen the run's start already.
fn drive_with<M: Monitor>(
    observer: Observer,
    scene: &Scene,
    mut engine: Engine,
    recorder: Option<Recorder>,
    opts: &SimulateOptions,
    monitor: &mut M,
) -> Result<SimulateReport, SimulateError> {
    let mut control = Control {
        inner: Fanout(observer, recorder),
        monitor,
        collisions: 0,
    };
    let start = Instant::now();
    let end = engine.run(scene.duration, &mut control);
    let wall = start.elapsed().as_secs_f64();
    let ended = engine.finish(&mut control);
    let Fanout(observer, mut recorder) = control.inner;
    // The file is finished whatever happened to the run: what was written stays readable.
    let recorded = recorder.as_mut().map(|r| r.finish()).transpose();
    let end = end?;
    let recorded = recorded?;
    ended?;
    let stats = *engine.stats();
    Ok(SimulateReport {
        measured: observer.measurements(),
        wall_seconds: wall,
        collisions_per_second: stats.total_collisions() as f64 / wall.max(1e-12),
        simulated_time: engine.now(),
        stopped: end == RunEnd::Stopped,
        seed: scene.seed,
        particles: scene.count,
        layers: scene.layers(),
        engine: EngineJson::new(&stats, engine.bytes_per_particle()),
        scene: scene.to_file(),
        cycles: opts.per_cycle.then(|| observer.cycles().to_vec()),
        recording: recorded,
        stats,
    })
}
