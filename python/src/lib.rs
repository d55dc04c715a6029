//! `vibrobox._vibrobox`: the native half of the Python package, a thin layer over the Rust
//! library. Everything that reads, rebuilds, simulates or analyses is the library's own code
//! (no second decoder); this file only moves its results into numpy arrays and Python
//! exceptions. The list semantics (slices, negative indices, frames as objects) live in Python
//! (`py_src/vibrobox/_recording.py`).
//!
//! The GIL is released ([`Python::detach`]) while Rust works. A run polls Python's signal
//! handlers at most every 50 ms of wall time (attaching to the interpreter at every sample
//! would wait for the GIL behind any other Python thread), so Ctrl-C stops it within that, the
//! file finished as the command line finishes it, and `KeyboardInterrupt` is raised after.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use vibrobox::model::drive::Drive;
use vibrobox::model::state::State;
use vibrobox::observe::profiles::{self, AnalyzeOptions};
use vibrobox::record::schema::KIND_GUARDED;
use vibrobox::record::source::{geometry_of, keyframe_before};
use vibrobox::record::{self, Event, Item, Reader, RecordError, RecordMode, RunInfo, Source};
use vibrobox::study::args::{LoadError, RunInput, SceneInput};
use vibrobox::study::simulate::{self as study, Monitor, SimulateError, SimulateOptions};
use vibrobox::Flow;

// The exception classes are defined in Python (multiple inheritance: a `VibroboxError` that
// is also a `ValueError` or an `OSError`) and raised from here.
pyo3::import_exception!(vibrobox._errors, SceneError);
pyo3::import_exception!(vibrobox._errors, RecordingError);
pyo3::import_exception!(vibrobox._errors, RecordingNotFoundError);
pyo3::import_exception!(vibrobox._errors, SimulationError);
pyo3::import_exception!(vibrobox._errors, AnalysisError);

/// A recording error as a `RecordingError` (an `OSError`) carrying the CLI's message, the
/// path, and for damage the byte offset and the simulated span lost (`lost`, a pair of
/// seconds whose end is `inf` when nothing after the damage could be read; both default to
/// None in the Python class).
fn recording_error(py: Python<'_>, e: &RecordError) -> PyErr {
    let err = match e {
        RecordError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            RecordingNotFoundError::new_err(vibrobox::error_chain(e))
        }
        _ => RecordingError::new_err(vibrobox::error_chain(e)),
    };
    let v = err.value(py);
    match e {
        RecordError::Damaged {
            path, offset, lost, ..
        } => {
            let _ = v.setattr("filename", path.display().to_string());
            let _ = v.setattr("offset", *offset);
            if let Some((a, b)) = lost {
                let _ = v.setattr("lost", (*a, *b));
            }
        }
        RecordError::Io { path, source } => {
            let _ = v.setattr("filename", path.display().to_string());
            if let Some(code) = source.raw_os_error() {
                let _ = v.setattr("errno", code);
            }
        }
        RecordError::Mcap { path, .. }
        | RecordError::Codec { path, .. }
        | RecordError::NotARecording { path, .. }
        | RecordError::Inconsistent { path, .. }
        | RecordError::PastTheEnd { path, .. }
        | RecordError::WriterPanicked { path }
        | RecordError::Busy { path } => {
            let _ = v.setattr("filename", path.display().to_string());
        }
        RecordError::Sink(_) => {}
    }
    err
}

fn load_error(e: &LoadError) -> PyErr {
    match e {
        LoadError::Scene { .. } => SceneError::new_err(vibrobox::error_chain(e)),
        LoadError::Read { path, source } => {
            let err = RecordingError::new_err(vibrobox::error_chain(e));
            Python::attach(|py| {
                let v = err.value(py);
                let _ = v.setattr("filename", path.display().to_string());
                if let Some(code) = source.raw_os_error() {
                    let _ = v.setattr("errno", code);
                }
            });
            err
        }
    }
}

fn json_err(e: serde_json::Error) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Positions and velocities of every disk at `t`, as the command line's `state` prints them
/// (wrapped into the box), as two (N, 2) arrays.
fn state_arrays(state: &State, t: f64) -> (Vec<f64>, Vec<f64>) {
    let n = state.len();
    let (mut p, mut v) = (Vec::with_capacity(2 * n), Vec::with_capacity(2 * n));
    for i in 0..n {
        let (pi, vi) = state.wrapped_at(i, t);
        p.extend([pi.x, pi.y]);
        v.extend([vi.x, vi.y]);
    }
    (p, v)
}

/// One frame handed to Python: sample index (or `None` for an arbitrary instant), time,
/// positions, velocities, and the drive's state.
struct RawFrame {
    index: Option<u64>,
    t: f64,
    position: Vec<f64>,
    velocity: Vec<f64>,
    from_snapshot: f64,
}

fn frame_tuple<'py>(
    py: Python<'py>,
    f: RawFrame,
    drive: Option<Drive>,
) -> PyResult<Bound<'py, PyTuple>> {
    let n = f.position.len() / 2;
    let shape = |e: numpy::ndarray::ShapeError| PyValueError::new_err(e.to_string());
    let pos = Array2::from_shape_vec((n, 2), f.position)
        .map_err(shape)?
        .into_pyarray(py);
    let vel = Array2::from_shape_vec((n, 2), f.velocity)
        .map_err(shape)?
        .into_pyarray(py);
    let (piston, phase) = match drive {
        Some(dr) => (Some(dr.state(f.t)), Some(dr.phase(f.t))),
        None => (None, None),
    };
    (
        f.index,
        f.t,
        pos,
        vel,
        piston.map(|p| p.0),
        piston.map(|p| p.1),
        phase,
        f.from_snapshot,
    )
        .into_pyobject(py)
}

/// What the end of a recording says: the samples it holds and the instant it ends.
struct Extent {
    /// Samples the engine emitted before the end (the final snapshot's `sample`).
    samples: u64,
    end: f64,
    complete: bool,
    damage: Option<String>,
}

/// The final snapshot, read from the last chunk that holds a snapshot (at byte `last`, from
/// the chunk index) by `reader`, seeked there; `None` when it holds no final snapshot.
fn extent_from_chunk(mut reader: Reader, last: u64) -> Option<Extent> {
    reader.seek_chunk(last).ok()?;
    let mut found = None;
    while let Some(item) = reader.next_item() {
        match item {
            Ok(Item::Snapshot(s)) if s.is_final == 1 => found = Some((s.sample, s.time)),
            Ok(_) => {}
            Err(_) => return None,
        }
    }
    let (samples, end) = found?;
    Some(Extent {
        samples,
        end,
        complete: true,
        damage: None,
    })
}

/// A file without a final snapshot in its index (cut short, interrupted by SIGKILL, or
/// damaged): replayed once to find the last sample and instant it holds.
fn extent_by_replay(path: &Path) -> Result<Extent, RecordError> {
    let mut src = Source::open(path)?.whole_run();
    let (mut samples, mut end, mut complete) = (0u64, 0.0f64, false);
    let mut damage = None;
    while let Some(ev) = src.next_event() {
        match ev {
            Ok(Event::Sample {
                index, time, last, ..
            }) => {
                end = end.max(time);
                if last {
                    samples = index;
                    complete = true;
                } else {
                    samples = index + 1;
                }
            }
            Ok(Event::Collision(c)) => end = end.max(c.time),
            Ok(_) => {}
            Err(e @ RecordError::Damaged { .. }) => {
                if src.started() {
                    damage = Some(e.to_string());
                    break;
                }
                damage.get_or_insert(e.to_string());
            }
            Err(e) => return Err(e),
        }
    }
    Ok(Extent {
        samples,
        end,
        complete,
        damage,
    })
}

/// A recording, opened (its `/run` read and its extent found).
#[pyclass(module = "vibrobox._vibrobox", frozen)]
struct Recording {
    path: PathBuf,
    info: RunInfo,
    drive: Option<Drive>,
    extent: Extent,
    scene_json: String,
    /// Start times (ns) of the chunks a keyframe opens, from the chunk index (empty without
    /// one): where a sparse iteration may restart instead of replaying on.
    keyframes_ns: Vec<u64>,
}

#[pymethods]
impl Recording {
    #[new]
    fn new(py: Python<'_>, path: PathBuf) -> PyResult<Recording> {
        let opened = py.detach(|| -> Result<_, RecordError> {
            let reader = Reader::open(&path)?;
            let info = reader.info.clone();
            // The chunks that hold a snapshot (offset, start), from the index read once; none
            // without an index (a file cut short).
            let snapshot_chunks: Vec<(u64, u64)> =
                match (reader.channel_id("/snapshots"), reader.chunk_index()) {
                    (Some(ch), Some(index)) => index
                        .iter()
                        .filter(|c| c.channels.contains(&ch))
                        .map(|c| (c.offset, c.start_ns))
                        .collect(),
                    _ => Vec::new(),
                };
            // Format 1 stored every sample, and its chunks may begin before their first
            // snapshot: frames of those files replay on.
            let keyframes_ns = if info.format_version >= 2 {
                snapshot_chunks.iter().map(|c| c.1).collect()
            } else {
                Vec::new()
            };
            let extent = match snapshot_chunks.last() {
                Some(&(last, _)) => extent_from_chunk(reader, last),
                None => None,
            };
            let extent = match extent {
                Some(x) => x,
                None => extent_by_replay(&path)?,
            };
            Ok((info, extent, keyframes_ns))
        });
        let (info, extent, keyframes_ns) = opened.map_err(|e| recording_error(py, &e))?;
        let scene = info.scene().map_err(|e| {
            recording_error(
                py,
                &RecordError::Inconsistent {
                    path: path.clone(),
                    why: format!("the recorded scene does not read back: {e}"),
                },
            )
        })?;
        let scene_json = serde_json::to_string(&scene.to_file()).map_err(json_err)?;
        let (_, drive) = geometry_of(&info);
        Ok(Recording {
            path,
            info,
            drive,
            extent,
            scene_json,
            keyframes_ns,
        })
    }

    /// The `/run` message (provenance) as JSON text.
    #[getter]
    fn run_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.info).map_err(json_err)
    }

    /// The resolved scene (the recorded `scene.toml`, every default filled in) as JSON text.
    #[getter]
    fn scene_json(&self) -> &str {
        &self.scene_json
    }

    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// Samples the engine emitted before the end (regular samples at k·Δt, k < this).
    #[getter]
    fn samples(&self) -> u64 {
        self.extent.samples
    }

    /// The last instant the recording covers (s): its final snapshot, or the last event read.
    #[getter]
    fn end(&self) -> f64 {
        self.extent.end
    }

    /// True when the final snapshot is there (the run ended, or was stopped, and its file
    /// was finished).
    #[getter]
    fn complete(&self) -> bool {
        self.extent.complete
    }

    /// The damage found while finding the end, if any (the CLI's message).
    #[getter]
    fn damage(&self) -> Option<String> {
        self.extent.damage.clone()
    }

    #[getter]
    fn snapshots_only(&self) -> bool {
        self.info.record == RecordMode::Snapshots
    }

    /// The state at `t` (s), as `vibrobox state --at t` rebuilds it.
    fn at<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyTuple>> {
        if !t.is_finite() || t < 0.0 {
            return Err(PyValueError::new_err(format!(
                "t: expected a time ≥ 0 s, found {t}"
            )));
        }
        if self.info.record == RecordMode::Snapshots {
            return Err(PyValueError::new_err(
                "at: this recording holds snapshots only (recorded with --record snapshots), so \
                 the state between them is not known; use rec[k] for the stored samples",
            ));
        }
        let path = self.path.clone();
        let r = py.detach(move || record::state_at(&path, t));
        let (state, from) = r.map_err(|e| recording_error(py, &e))?;
        let (position, velocity) = state_arrays(&state, t);
        frame_tuple(
            py,
            RawFrame {
                index: None,
                t,
                position,
                velocity,
                from_snapshot: from,
            },
            self.drive,
        )
    }

    /// The frames at these sample indices (ascending), replayed forward a keyframe span at a
    /// time by `jobs` workers (every core by default), a few spans ahead of the caller, and
    /// handed out in order.
    #[pyo3(signature = (indices, jobs=None))]
    fn frames(
        &self,
        py: Python<'_>,
        indices: Vec<u64>,
        jobs: Option<usize>,
    ) -> PyResult<FrameIter> {
        if indices.windows(2).any(|w| w[0] >= w[1]) {
            return Err(PyValueError::new_err(
                "frames: sample indices must be strictly ascending",
            ));
        }
        if jobs == Some(0) {
            return Err(PyValueError::new_err("frames: jobs must be at least 1"));
        }
        let segments = frame_segments(&indices, self.info.sample_interval, &self.keyframes_ns);
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let workers = jobs.unwrap_or(cores).min(segments.len()).max(1);
        // One worker replays on through the keyframes, decoding on a second thread; several
        // decode on their own threads (every core already replays). Measured on the 2-core
        // EPYC (`python/bench.py`): two workers, each with a decoding thread, ×1.11 the
        // reference; decoding on their own threads, ×0.89–0.91.
        let (segments, inline) = if workers == 1 {
            (join_adjacent(segments), false)
        } else {
            (segments, true)
        };
        let segments: Vec<Vec<u64>> = segments.into_iter().map(|(_, s)| s).collect();
        let mut senders = Vec::with_capacity(segments.len());
        let mut rxs = std::collections::VecDeque::with_capacity(segments.len());
        for _ in &segments {
            let (tx, rx) = std::sync::mpsc::channel();
            senders.push(Some(tx));
            rxs.push_back(rx);
        }
        let shared = std::sync::Arc::new(FrameShared {
            path: self.path.clone(),
            dt: self.info.sample_interval,
            segments,
            senders: Mutex::new(senders),
            next: Default::default(),
            reading: Mutex::new(0),
            moved: Default::default(),
            ahead: segments_ahead(workers),
            stop: Default::default(),
            inline,
        });
        for w in 0..workers {
            let sh = shared.clone();
            let spawned = std::thread::Builder::new()
                .name(format!("vbx-frames-{w}"))
                .spawn(move || sh.work());
            if let Err(e) = spawned {
                shared.halt();
                return Err(recording_error(py, &RecordError::io(&self.path, e)));
            }
        }
        Ok(FrameIter {
            drive: self.drive,
            shared,
            queue: Mutex::new(FrameQueue {
                rxs,
                segment: 0,
                ready: Default::default(),
                end: None,
            }),
        })
    }

    /// The benchmark's reference for a parallel frame iteration (`python/bench.py`): the
    /// segments [`Recording::frames`] would replay, on `jobs` threads decoding on their own,
    /// every sample synchronised, no frame copied or handed over. Returns the collisions and
    /// samples replayed.
    fn replay_segments(
        &self,
        py: Python<'_>,
        indices: Vec<u64>,
        jobs: usize,
    ) -> PyResult<(u64, u64)> {
        let segments = frame_segments(&indices, self.info.sample_interval, &self.keyframes_ns);
        let next = std::sync::atomic::AtomicUsize::new(0);
        let dt = self.info.sample_interval;
        let path = &self.path;
        let r = py.detach(|| {
            std::thread::scope(|sc| {
                let workers: Vec<_> = (0..jobs.max(1))
                    .map(|_| {
                        sc.spawn(|| -> Result<(u64, u64), RecordError> {
                            let (mut c, mut n) = (0u64, 0u64);
                            loop {
                                let k = next.fetch_add(1, std::sync::atomic::Ordering::AcqRel);
                                let Some((_, seg)) = segments.get(k) else {
                                    return Ok((c, n));
                                };
                                let (first, last) = (seg[0], seg[seg.len() - 1]);
                                let mut src = Source::open_before_inline(path, first as f64 * dt)?;
                                while let Some(ev) = src.next_event() {
                                    match ev? {
                                        Event::Collision(_) => c += 1,
                                        Event::Sample { index, .. } => {
                                            if index >= first {
                                                n += 1;
                                            }
                                            if index >= last {
                                                break;
                                            }
                                        }
                                        _ => {}
                                    }
                                }
                            }
                        })
                    })
                    .collect();
                let mut total = (0, 0);
                for w in workers {
                    let (c, n) = w.join().expect("a replay worker panicked")?;
                    total = (total.0 + c, total.1 + n);
                }
                Ok(total)
            })
        });
        r.map_err(|e: RecordError| recording_error(py, &e))
    }

    /// Every `/stats` record, as columns (name → numpy array), and the damage that ended the
    /// reading, if any (the records before it are the intact part).
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyDict>, Option<String>)> {
        let path = self.path.clone();
        let r = py.detach(move || stats_columns(&path));
        let (names, cols, damage) = r.map_err(|e| recording_error(py, &e))?;
        let d = PyDict::new(py);
        for (name, col) in names.into_iter().zip(cols) {
            d.set_item(name, col.into_pyarray(py))?;
        }
        Ok((d, damage))
    }

    /// Collisions with `t0 ≤ time < t1`, in batches of about `batch` (see
    /// [`CollisionIter`]); `rebuild` recomputes the impact speed and restitution (the
    /// replay), without it only what the file stores is decoded.
    #[pyo3(signature = (t0, t1, batch, rebuild))]
    fn collisions(&self, t0: f64, t1: f64, batch: usize, rebuild: bool) -> PyResult<CollisionIter> {
        if self.info.record != RecordMode::All {
            return Err(PyValueError::new_err(
                "collisions: this recording holds snapshots only (recorded with --record snapshots)",
            ));
        }
        if t0.is_nan() || t1.is_nan() || t1 < t0 {
            return Err(PyValueError::new_err(format!(
                "collisions: expected t0 ≤ t1, found t0 = {t0}, t1 = {t1}"
            )));
        }
        Ok(CollisionIter {
            path: self.path.clone(),
            t0,
            t1,
            batch: batch.max(1),
            rebuild,
            state: Mutex::new(CollisionState::Unopened),
            damage: Mutex::new(None),
        })
    }

    /// What `vibrobox verify` does: the recorded scene and seed run again with this build and
    /// every message compared. JSON text of `study::verify::Verification`. The run goes on a
    /// thread of its own while this one waits with the GIL released and looks for Ctrl-C
    /// every 50 ms, which stops the run (KeyboardInterrupt).
    fn verify(&self, py: Python<'_>) -> PyResult<String> {
        use std::sync::atomic::{AtomicBool, Ordering};
        use std::sync::Arc;
        use vibrobox::study::verify::{verify, VerifyError};
        let path = self.path.clone();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let run = std::thread::spawn(move || verify(&path, &flag));
        while !run.is_finished() {
            py.detach(|| std::thread::sleep(Duration::from_millis(50)));
            if let Err(e) = py.check_signals() {
                stop.store(true, Ordering::Relaxed);
                let _ = py.detach(|| run.join());
                return Err(e);
            }
        }
        let v = py
            .detach(|| run.join())
            .map_err(|_| RecordingError::new_err("verify: the run panicked"))?;
        let v = v.map_err(|e| match &e {
            VerifyError::Record(r) => recording_error(py, r),
            VerifyError::Scene { .. } => SceneError::new_err(vibrobox::error_chain(&e)),
            _ => RecordingError::new_err(vibrobox::error_chain(&e)),
        })?;
        serde_json::to_string(&v).map_err(json_err)
    }

    /// What `vibrobox inspect` checks: every collision rebuilt and every snapshot compared,
    /// on every core. JSON text: the replay's counts and the collisions by kind.
    fn check(&self, py: Python<'_>) -> PyResult<String> {
        let path = self.path.clone();
        let r = py.detach(move || record::source::check(&path));
        let (replay, tally) = r.map_err(|e| recording_error(py, &e))?;
        serde_json::to_string(&serde_json::json!({ "replay": replay, "tally": tally }))
            .map_err(json_err)
    }
}

/// The `/stats` records of a file as columns: names (in the records' order), values, and the
/// damage that ended the reading.
type StatsColumns = (Vec<String>, Vec<Vec<f64>>, Option<String>);

fn stats_columns(path: &Path) -> Result<StatsColumns, RecordError> {
    let mut reader = Reader::open(path)?;
    let mut names: Vec<String> = Vec::new();
    let mut cols: Vec<Vec<f64>> = Vec::new();
    let mut damage = None;
    while let Some(item) = reader.next_item() {
        match item {
            Ok(Item::Stats(rec, _)) => {
                let v = serde_json::to_value(rec).map_err(|e| RecordError::Inconsistent {
                    path: path.to_path_buf(),
                    why: e.to_string(),
                })?;
                let serde_json::Value::Object(m) = v else {
                    continue;
                };
                if names.is_empty() {
                    names = m.keys().cloned().collect();
                    cols = vec![Vec::new(); names.len()];
                }
                for (k, name) in names.iter().enumerate() {
                    cols[k].push(m.get(name).and_then(|x| x.as_f64()).unwrap_or(f64::NAN));
                }
            }
            Ok(_) => {}
            // Damage: the records before it are what the file holds intact.
            Err(e) if e.loses_messages() => {
                damage = Some(vibrobox::error_chain(&e));
                break;
            }
            Err(_) => {}
        }
    }
    Ok((names, cols, damage))
}

/// Frames a message of a segment's worker carries (fewer wake-ups of the caller's thread).
const FRAMES_A_MESSAGE: usize = 16;

/// Segments beyond the one the caller reads that workers may replay ahead of it: the frames
/// held at once are at most this many keyframe spans (about 370 frames each in the paper's
/// scene, 16 kB a frame at N = 500).
fn segments_ahead(workers: usize) -> usize {
    workers + 1
}

enum FrameMsg {
    Frames(Vec<RawFrame>),
    /// The frames before the error, then the error.
    Error(Vec<RawFrame>, RecordError),
    /// The segment's last frames.
    Done(Vec<RawFrame>),
}

/// The frames requested, cut wherever a keyframe lies between two of them (the keyframe
/// [`keyframe_before`] would open for the later one). Each segment is replayed by its own
/// [`Source`] from its keyframe, so segments can replay side by side: the frames are the
/// same bit for bit as one replay from the start, since every keyframe is the rebuild's
/// state there (the reader checks each against the rebuild, so a file where one is not
/// is refused rather than read differently). Without keyframes (format 1, or no chunk
/// index) there is one segment.
fn frame_segments(indices: &[u64], dt: f64, keyframes_ns: &[u64]) -> Vec<(usize, Vec<u64>)> {
    let mut out: Vec<(usize, Vec<u64>)> = Vec::new();
    for &i in indices {
        let ns = record::writer::to_ns(i as f64 * dt);
        // `keyframe_before` opens the last keyframe strictly earlier than the frame.
        let key = keyframes_ns.partition_point(|&k| k < ns);
        match out.last_mut() {
            Some((k, seg)) if *k == key => seg.push(i),
            _ => out.push((key, vec![i])),
        }
    }
    out
}

/// For one worker: segments in adjacent keyframe spans joined, so that a dense iteration is
/// one replay through every keyframe (reopening at each would throw away what the decoding
/// thread read ahead), and a sparse one still skips the spans between its frames.
fn join_adjacent(segments: Vec<(usize, Vec<u64>)>) -> Vec<(usize, Vec<u64>)> {
    let mut out: Vec<(usize, Vec<u64>)> = Vec::new();
    for (key, seg) in segments {
        match out.last_mut() {
            Some((k, last)) if key == *k + 1 => {
                last.extend(seg);
                *k = key;
            }
            _ => out.push((key, seg)),
        }
    }
    out
}

/// What the workers of one frame iteration share: the segments, which one each claims next,
/// the segment the caller reads (workers wait rather than run more than
/// [`segments_ahead`] beyond it), and whether to stop.
struct FrameShared {
    path: PathBuf,
    dt: f64,
    segments: Vec<Vec<u64>>,
    senders: Mutex<Vec<Option<std::sync::mpsc::Sender<FrameMsg>>>>,
    next: std::sync::atomic::AtomicUsize,
    reading: Mutex<usize>,
    moved: std::sync::Condvar,
    ahead: usize,
    stop: std::sync::atomic::AtomicBool,
    /// Decode on each worker's own thread (every core already replays) or on a second one.
    inline: bool,
}

impl FrameShared {
    fn stopped(&self) -> bool {
        self.stop.load(std::sync::atomic::Ordering::Acquire)
    }

    fn halt(&self) {
        self.stop.store(true, std::sync::atomic::Ordering::Release);
        let _g = self.reading.lock().unwrap_or_else(|p| p.into_inner());
        self.moved.notify_all();
    }

    /// The caller has read every frame of segment `s`.
    fn finished(&self, s: usize) {
        let mut g = self.reading.lock().unwrap_or_else(|p| p.into_inner());
        *g = s + 1;
        self.moved.notify_all();
    }

    /// One worker: claim the next segment, wait until it is within reach of the caller,
    /// replay it into its channel; until none is left, the caller is gone or a segment failed.
    fn work(&self) {
        use std::sync::atomic::Ordering;
        loop {
            let s = self.next.fetch_add(1, Ordering::AcqRel);
            if s >= self.segments.len() {
                return;
            }
            {
                let mut g = self.reading.lock().unwrap_or_else(|p| p.into_inner());
                while !self.stopped() && s >= *g + self.ahead {
                    g = self.moved.wait(g).unwrap_or_else(|p| p.into_inner());
                }
            }
            if self.stopped() {
                return;
            }
            let Some(tx) = self.senders.lock().unwrap_or_else(|p| p.into_inner())[s].take() else {
                return;
            };
            let job = FrameJob {
                path: &self.path,
                dt: self.dt,
                indices: &self.segments[s],
                inline: self.inline,
                src: None,
                next: 0,
            };
            if !job.run(&tx) {
                return;
            }
        }
    }
}

/// The replay of one segment: one [`Source`] from the keyframe before its first frame.
struct FrameJob<'a> {
    path: &'a Path,
    dt: f64,
    indices: &'a [u64],
    inline: bool,
    src: Option<Source>,
    next: usize,
}

impl FrameJob<'_> {
    /// Replay the segment into `tx`; false when it ended in an error or the caller is gone.
    fn run(mut self, tx: &std::sync::mpsc::Sender<FrameMsg>) -> bool {
        loop {
            let mut group = Vec::with_capacity(FRAMES_A_MESSAGE);
            let msg = loop {
                match self.advance() {
                    Ok(Some(f)) => {
                        group.push(f);
                        if group.len() == FRAMES_A_MESSAGE {
                            break FrameMsg::Frames(group);
                        }
                    }
                    Ok(None) => break FrameMsg::Done(group),
                    Err(e) => break FrameMsg::Error(group, e),
                }
            };
            let (last, ok) = match &msg {
                FrameMsg::Frames(_) => (false, true),
                FrameMsg::Done(_) => (true, true),
                FrameMsg::Error(..) => (true, false),
            };
            if tx.send(msg).is_err() {
                return false;
            }
            if last {
                return ok;
            }
        }
    }

    fn advance(&mut self) -> Result<Option<RawFrame>, RecordError> {
        let Some(&want) = self.indices.get(self.next) else {
            self.src = None;
            return Ok(None);
        };
        let want_t = want as f64 * self.dt;
        if self.src.is_none() {
            self.src = Some(if self.inline {
                Source::open_before_inline(self.path, want_t)?
            } else {
                Source::open_before(self.path, want_t)?
            });
        }
        let src = self.src.as_mut().expect("opened above");
        while let Some(ev) = src.next_event() {
            match ev {
                Ok(Event::Sample {
                    index, time, last, ..
                }) => {
                    if last || index > want {
                        break;
                    }
                    if index == want {
                        let from = src.origin();
                        let state = src.state().expect("a sample has a state");
                        let (position, velocity) = state_arrays(state, time);
                        self.next += 1;
                        return Ok(Some(RawFrame {
                            index: Some(index),
                            t: time,
                            position,
                            velocity,
                            from_snapshot: from,
                        }));
                    }
                }
                Ok(_) => {}
                Err(e @ RecordError::Damaged { .. }) => {
                    if src.started() {
                        self.src = None;
                        return Err(e);
                    }
                }
                Err(e) => {
                    self.src = None;
                    return Err(e);
                }
            }
        }
        self.src = None;
        Err(RecordError::Inconsistent {
            path: self.path.to_path_buf(),
            why: format!("sample {want} is not in the recording"),
        })
    }
}

/// What a [`FrameIter`] holds between calls: the frames received and not yet handed out,
/// the channels of the segments still to read (in order), and what ends the stream.
struct FrameQueue {
    rxs: std::collections::VecDeque<std::sync::mpsc::Receiver<FrameMsg>>,
    /// The segment the front channel carries.
    segment: usize,
    ready: std::collections::VecDeque<RawFrame>,
    end: Option<Result<(), RecordError>>,
}

/// The frames at ascending sample indices, replayed segment by segment by a few workers
/// and handed out in order.
#[pyclass(module = "vibrobox._vibrobox", frozen)]
struct FrameIter {
    drive: Option<Drive>,
    shared: std::sync::Arc<FrameShared>,
    queue: Mutex<FrameQueue>,
}

impl Drop for FrameIter {
    fn drop(&mut self) {
        // The workers stop at their next frame (its channel is gone) or claim.
        self.shared.halt();
    }
}

impl FrameIter {
    /// The next frame, `Ok(None)` at the end, or the error that ended the stream.
    fn pop(&self) -> Result<Option<RawFrame>, Option<RecordError>> {
        let mut g = self.queue.lock().unwrap_or_else(|p| p.into_inner());
        let q = &mut *g;
        loop {
            if let Some(f) = q.ready.pop_front() {
                return Ok(Some(f));
            }
            if let Some(end) = q.end.take() {
                q.end = Some(Ok(()));
                return end.map(|()| None).map_err(Some);
            }
            let msg = match q.rxs.front() {
                Some(rx) => rx.recv(),
                None => return Ok(None),
            };
            match msg {
                Ok(FrameMsg::Frames(v)) => q.ready.extend(v),
                Ok(FrameMsg::Done(v)) => {
                    q.ready.extend(v);
                    q.rxs.pop_front();
                    self.shared.finished(q.segment);
                    q.segment += 1;
                    if q.rxs.is_empty() {
                        q.end = Some(Ok(()));
                    }
                }
                Ok(FrameMsg::Error(v, e)) => {
                    q.ready.extend(v);
                    q.rxs.clear();
                    self.shared.halt();
                    q.end = Some(Err(e));
                }
                // A worker ended without saying so (it panicked).
                Err(_) => {
                    q.rxs.clear();
                    self.shared.halt();
                    q.end = Some(Ok(()));
                    return Err(None);
                }
            }
        }
    }
}

#[pymethods]
impl FrameIter {
    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyTuple>>> {
        // Most frames are already here: release the GIL only to wait for the workers.
        // (`try_lock`: never wait for the lock while holding the GIL.)
        let ready = self
            .queue
            .try_lock()
            .ok()
            .and_then(|mut g| g.ready.pop_front());
        let r = match ready {
            Some(f) => Ok(Some(f)),
            None => py.detach(|| self.pop()),
        };
        match r {
            Ok(Some(f)) => Ok(Some(frame_tuple(py, f, self.drive)?)),
            Ok(None) => Ok(None),
            Err(Some(e)) => Err(recording_error(py, &e)),
            Err(None) => Err(pyo3::exceptions::PyRuntimeError::new_err(
                "a frame reader's thread ended before the frames did",
            )),
        }
    }
}

enum CollisionState {
    Unopened,
    Rebuild(Box<Source>),
    /// Decoded batches from a reader on its own thread (decoding overlaps the copying).
    Raw(std::sync::mpsc::Receiver<Result<Item, RecordError>>),
    Done,
}

/// Columns of one batch of collisions.
#[derive(Default)]
struct Columns {
    index: Vec<u64>,
    time: Vec<f64>,
    kind: Vec<u8>,
    i: Vec<u32>,
    j: Vec<u32>,
    guarded: Vec<bool>,
    impact_speed: Vec<f64>,
    restitution: Vec<f64>,
}

/// The collisions of a time window, a batch at a time (dicts of numpy columns).
#[pyclass(module = "vibrobox._vibrobox", frozen)]
struct CollisionIter {
    path: PathBuf,
    t0: f64,
    t1: f64,
    batch: usize,
    rebuild: bool,
    state: Mutex<CollisionState>,
    /// The damage that ended the stream (the collisions before it were delivered).
    damage: Mutex<Option<String>>,
}

impl CollisionIter {
    fn damaged(&self, e: &RecordError) {
        if let Ok(mut d) = self.damage.lock() {
            d.get_or_insert_with(|| vibrobox::error_chain(e));
        }
    }

    fn advance(&self) -> Result<Option<Columns>, RecordError> {
        let mut g = self.state.lock().unwrap_or_else(|p| p.into_inner());
        if matches!(*g, CollisionState::Unopened) {
            *g = if self.rebuild {
                let src = if self.t0 > 0.0 {
                    Source::open_before(&self.path, self.t0)?
                } else {
                    Source::open(&self.path)?
                };
                CollisionState::Rebuild(Box::new(src.whole_run()))
            } else {
                let mut reader = Reader::open(&self.path)?;
                if self.t0 > 0.0 {
                    if let Some(at) = keyframe_before(&reader, self.t0) {
                        reader.seek_chunk(at)?;
                    }
                }
                let (tx, rx) = std::sync::mpsc::sync_channel(16);
                std::thread::Builder::new()
                    .name("vibrobox-collisions".into())
                    .spawn(move || {
                        while let Some(item) = reader.next_item() {
                            // Only collision batches and damage are of use here.
                            if matches!(item, Ok(Item::Snapshot(_)) | Ok(Item::Stats(..))) {
                                continue;
                            }
                            if tx.send(item).is_err() {
                                return; // the iterator was dropped or is done
                            }
                        }
                    })
                    .map_err(|e| RecordError::io(&self.path, e))?;
                CollisionState::Raw(rx)
            };
        }
        let mut out = Columns::default();
        let (t0, t1) = (self.t0, self.t1);
        let done = match &mut *g {
            CollisionState::Rebuild(src) => {
                let mut done = true;
                while let Some(ev) = src.next_event() {
                    match ev {
                        Ok(Event::Collision(c)) => {
                            if c.time >= t1 {
                                break;
                            }
                            if c.time < t0 {
                                continue;
                            }
                            out.index.push(c.index);
                            out.time.push(c.time);
                            out.kind.push(c.kind as u8);
                            out.i.push(c.i);
                            out.j.push(c.j);
                            out.guarded.push(c.guarded);
                            out.impact_speed.push(c.impact_speed);
                            out.restitution.push(c.restitution);
                            if out.time.len() >= self.batch {
                                done = false;
                                break;
                            }
                        }
                        Ok(_) => {}
                        Err(e @ RecordError::Damaged { .. }) => {
                            if src.started() {
                                // The intact part is delivered; the damage is reported.
                                self.damaged(&e);
                                break;
                            }
                        }
                        Err(e) => {
                            *g = CollisionState::Done;
                            return Err(e);
                        }
                    }
                }
                done
            }
            CollisionState::Raw(reader) => {
                let mut done = true;
                'read: while let Ok(item) = reader.recv() {
                    match item {
                        Ok(Item::Collisions(b)) => {
                            let n = b.len();
                            if n == 0 || b.time[n - 1] < t0 {
                                continue;
                            }
                            let mut k0 = 0;
                            while k0 < n && b.time[k0] < t0 {
                                k0 += 1;
                            }
                            let mut k1 = k0;
                            while k1 < n && b.time[k1] < t1 {
                                k1 += 1;
                            }
                            out.index
                                .extend((k0 as u64..k1 as u64).map(|k| b.first_index + k));
                            out.time.extend_from_slice(&b.time[k0..k1]);
                            out.kind
                                .extend(b.kind[k0..k1].iter().map(|k| k & !KIND_GUARDED));
                            out.guarded
                                .extend(b.kind[k0..k1].iter().map(|k| k & KIND_GUARDED != 0));
                            out.i.extend_from_slice(&b.i[k0..k1]);
                            out.j.extend_from_slice(&b.j[k0..k1]);
                            if k1 < n {
                                break 'read;
                            }
                            if out.time.len() >= self.batch {
                                done = false;
                                break 'read;
                            }
                        }
                        Ok(_) => {}
                        Err(e) if e.loses_messages() => {
                            self.damaged(&e);
                            break 'read;
                        }
                        Err(_) => {}
                    }
                }
                done
            }
            CollisionState::Done | CollisionState::Unopened => return Ok(None),
        };
        if done {
            *g = CollisionState::Done;
        }
        if out.time.is_empty() && done {
            return Ok(None);
        }
        Ok(Some(out))
    }
}

#[pymethods]
impl CollisionIter {
    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    /// The damage that ended the stream, if any (the CLI's message).
    #[getter]
    fn damage(&self) -> Option<String> {
        self.damage.lock().ok().and_then(|d| d.clone())
    }

    fn __next__<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let r = py.detach(|| self.advance());
        let cols = match r {
            Ok(Some(c)) => c,
            Ok(None) => return Ok(None),
            Err(e) => return Err(recording_error(py, &e)),
        };
        let d = PyDict::new(py);
        d.set_item("index", cols.index.into_pyarray(py))?;
        d.set_item("time", cols.time.into_pyarray(py))?;
        d.set_item("kind", cols.kind.into_pyarray(py))?;
        d.set_item("i", cols.i.into_pyarray(py))?;
        d.set_item("j", cols.j.into_pyarray(py))?;
        d.set_item("guarded", PyArray1::from_vec(py, cols.guarded))?;
        if self.rebuild {
            d.set_item("impact_speed", cols.impact_speed.into_pyarray(py))?;
            d.set_item("restitution", cols.restitution.into_pyarray(py))?;
        }
        Ok(Some(d))
    }
}

/// Polls Python's signal handlers at most every 50 ms of wall time; a pending
/// `KeyboardInterrupt` stops the run (kept to raise once the file is finished).
struct SignalMonitor {
    last: Instant,
    error: Option<PyErr>,
}

impl Monitor for SignalMonitor {
    fn poll(&mut self, _t: f64, _collisions: u64) -> Flow {
        if self.error.is_some() {
            return Flow::Stop;
        }
        if self.last.elapsed() < Duration::from_millis(50) {
            return Flow::Continue;
        }
        self.last = Instant::now();
        match Python::attach(|py| py.check_signals()) {
            Ok(()) => Flow::Continue,
            Err(e) => {
                self.error = Some(e);
                Flow::Stop
            }
        }
    }
}

/// Load a scene as `vibrobox simulate` does: a file (or inline TOML text, or the built-in
/// paper scene), the `--set` overrides, then the run's length, transient and seed.
fn load_scene(
    path: Option<PathBuf>,
    text: Option<String>,
    sets: Vec<String>,
    run: &RunInput,
) -> Result<(vibrobox::Scene, Option<String>), LoadError> {
    let input = SceneInput {
        scene: path,
        sets,
        text,
    };
    input.load_run(run)
}

/// A scene dict (JSON text) as TOML text.
#[pyfunction]
fn scene_toml_from_json(json: &str) -> PyResult<String> {
    let table: toml::Table = serde_json::from_str(json).map_err(json_err)?;
    toml::to_string(&table).map_err(|e| SceneError::new_err(e.to_string()))
}

/// The resolved scene (JSON text of the scene file with every default filled in) and the note
/// about a shortened transient, if any.
#[pyfunction]
#[pyo3(signature = (path, text, sets, cycles, time, skip_cycles, seed))]
#[allow(clippy::too_many_arguments)]
fn resolve_scene(
    path: Option<PathBuf>,
    text: Option<String>,
    sets: Vec<String>,
    cycles: Option<f64>,
    time: Option<f64>,
    skip_cycles: Option<f64>,
    seed: Option<u64>,
) -> PyResult<(String, Option<String>, String)> {
    let run = RunInput {
        cycles,
        time,
        skip_cycles,
        seed,
    };
    let (scene, note) = load_scene(path, text, sets, &run).map_err(|e| load_error(&e))?;
    let json = serde_json::to_string(&scene.to_file()).map_err(json_err)?;
    Ok((json, note, scene.to_toml()))
}

/// Run a scene (see `vibrobox.simulate`); returns `simulate --json`'s text and the note on a
/// shortened transient, if any.
#[pyfunction]
#[pyo3(signature = (path, text, sets, cycles, time, skip_cycles, seed, out, record, snapshot_every, per_cycle, keyframe_every=None, start=None))]
#[allow(clippy::too_many_arguments)]
fn simulate(
    py: Python<'_>,
    path: Option<PathBuf>,
    text: Option<String>,
    sets: Vec<String>,
    cycles: Option<f64>,
    time: Option<f64>,
    skip_cycles: Option<f64>,
    seed: Option<u64>,
    out: Option<PathBuf>,
    record: &str,
    snapshot_every: u64,
    per_cycle: bool,
    keyframe_every: Option<u64>,
    start: Option<String>,
) -> PyResult<(String, Option<String>)> {
    if keyframe_every == Some(0) {
        return Err(PyValueError::new_err(
            "keyframe_every: expected a number of units of work ≥ 1, found 0",
        ));
    }
    let run = RunInput {
        cycles,
        time,
        skip_cycles,
        seed,
    };
    let inputs: Vec<PathBuf> = path.iter().cloned().collect();
    let (scene, note) = load_scene(path, text, sets, &run).map_err(|e| load_error(&e))?;
    let record = match record {
        "all" => Some(RecordMode::All),
        "snapshots" => Some(RecordMode::Snapshots),
        "none" => None,
        other => {
            return Err(PyValueError::new_err(format!(
                "record: expected \"all\", \"snapshots\" or \"none\", found {other:?}"
            )))
        }
    };
    let opts = SimulateOptions {
        record,
        out,
        snapshot_every,
        keyframe_work: keyframe_every,
        per_cycle,
        inputs,
    };
    let (report, interrupt) = py.detach(move || {
        let mut monitor = SignalMonitor {
            last: Instant::now(),
            error: None,
        };
        let r = match &start {
            None => study::simulate(&scene, &opts, &mut monitor),
            Some(spec) => match vibrobox::study::start::read_start(spec) {
                Ok(start) => study::simulate_from(&scene, &start, &opts, &mut monitor),
                Err(e) => return (Err(Err(e)), monitor.error),
            },
        };
        (r.map_err(Ok), monitor.error)
    });
    // The file is finished either way; a Ctrl-C is raised now, after it.
    if let Some(e) = interrupt {
        return Err(e);
    }
    let report = match report {
        Ok(r) => r,
        Err(Ok(e)) => return Err(simulate_error(py, e)),
        Err(Err(e)) => return Err(start_error(py, &e)),
    };
    Ok((serde_json::to_string(&report).map_err(json_err)?, note))
}

/// A starting configuration that could not be read: `OSError` for the file, `ValueError`
/// (`SceneError`) for its contents.
fn start_error(py: Python<'_>, e: &vibrobox::study::start::StartError) -> PyErr {
    use vibrobox::study::start::StartError;
    match e {
        StartError::Record(r) => recording_error(py, r),
        StartError::Read { path, source } => {
            let err = RecordingError::new_err(vibrobox::error_chain(e));
            let v = err.value(py);
            let _ = v.setattr("filename", path.display().to_string());
            let _ = v.setattr("errno", source.raw_os_error());
            err
        }
        StartError::Csv { .. } | StartError::Time { .. } => {
            SceneError::new_err(vibrobox::error_chain(e))
        }
    }
}

/// A run that failed, as its Python exception.
fn simulate_error(py: Python<'_>, e: SimulateError) -> PyErr {
    match &e {
        SimulateError::Record(r) => {
            let err = recording_error(py, r);
            let _ = err.value(py).setattr("args", (vibrobox::error_chain(&e),));
            err
        }
        SimulateError::OutputIsInput(p) => {
            let err = RecordingError::new_err(vibrobox::error_chain(&e));
            let v = err.value(py);
            let _ = v.setattr("filename", p.display().to_string());
            err
        }
        SimulateError::State(_) => SceneError::new_err(vibrobox::error_chain(&e)),
        SimulateError::CannotContinue { path, .. } => {
            let err = RecordingError::new_err(vibrobox::error_chain(&e));
            let _ = err
                .value(py)
                .setattr("filename", path.display().to_string());
            err
        }
        _ => SimulationError::new_err(vibrobox::error_chain(&e)),
    }
}

/// Continue a recorded run (see `vibrobox.continue_run`); returns `simulate --json`'s text.
#[pyfunction]
#[pyo3(signature = (path, cycles, time, out, record))]
fn continue_run(
    py: Python<'_>,
    path: PathBuf,
    cycles: Option<f64>,
    time: Option<f64>,
    out: Option<PathBuf>,
    record: bool,
) -> PyResult<String> {
    let extend = match (cycles, time) {
        (Some(_), Some(_)) => {
            return Err(PyValueError::new_err(
                "give cycles or time, not both: how much longer to run",
            ))
        }
        (Some(k), None) => study::Extend::Cycles(k),
        (None, Some(t)) => study::Extend::Time(t),
        (None, None) => {
            return Err(PyValueError::new_err(
                "give cycles (drive cycles) or time (seconds): how much longer to run",
            ))
        }
    };
    let (report, interrupt) = py.detach(move || {
        let mut monitor = SignalMonitor {
            last: Instant::now(),
            error: None,
        };
        let r = study::prepare_continuation(&path, extend).and_then(|c| {
            let opts = SimulateOptions {
                record: record.then_some(c.info.record),
                out,
                ..Default::default()
            };
            study::continue_run(&path, &c, &opts, &mut monitor)
        });
        (r, monitor.error)
    });
    if let Some(e) = interrupt {
        return Err(e);
    }
    let report = report.map_err(|e| simulate_error(py, e))?;
    serde_json::to_string(&report).map_err(json_err)
}

/// `vibrobox analyze --json`'s text for a recording.
#[pyfunction]
#[pyo3(signature = (paths, skip_cycles, phases, strip, phase_bins, jobs))]
fn analyze(
    py: Python<'_>,
    paths: Vec<PathBuf>,
    skip_cycles: Option<f64>,
    phases: Vec<f64>,
    strip: f64,
    phase_bins: usize,
    jobs: usize,
) -> PyResult<String> {
    let opts = AnalyzeOptions {
        skip_cycles,
        profile_phases: phases,
        strip,
        phase_bins,
        jobs,
    };
    let Some(path) = paths.last().cloned() else {
        return Err(PyValueError::new_err("analyze: no recording given"));
    };
    let scene = py
        .detach(|| Reader::open(&path))
        .map_err(|e| recording_error(py, &e))?
        .info
        .scene()
        .map_err(|e| AnalysisError::new_err(format!("{}: recorded scene: {e}", path.display())))?;
    opts.check(&scene)
        .map_err(|e| AnalysisError::new_err(e.to_string()))?;
    let r = py
        .detach(|| profiles::analyze_run(&paths, &opts))
        .map_err(|e| recording_error(py, &e))?;
    if r.measured.measured_cycles <= 0.0 {
        return Err(AnalysisError::new_err(format!(
            "{}: no complete cycle after the transient to analyse",
            path.display()
        )));
    }
    serde_json::to_string(&r).map_err(json_err)
}

/// The reference of the frame benchmark (`python/bench.py`): one [`Source`] replayed from the
/// start to the end, every sample synchronised, no frame built. Returns (collisions, samples).
#[pyfunction]
fn replay_only(py: Python<'_>, path: PathBuf) -> PyResult<(u64, u64)> {
    let r = py.detach(|| -> Result<(u64, u64), RecordError> {
        let mut src = Source::open(&path)?.whole_run();
        let (mut c, mut s) = (0u64, 0u64);
        while let Some(ev) = src.next_event() {
            match ev? {
                Event::Collision(_) => c += 1,
                Event::Sample { .. } => s += 1,
                _ => {}
            }
        }
        Ok((c, s))
    });
    r.map_err(|e| recording_error(py, &e))
}

/// The version of the Rust library this module was built from.
#[pyfunction]
fn library_version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

#[pymodule]
fn _vibrobox(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Recording>()?;
    m.add_class::<FrameIter>()?;
    m.add_class::<CollisionIter>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(continue_run, m)?)?;
    m.add_function(wrap_pyfunction!(resolve_scene, m)?)?;
    m.add_function(wrap_pyfunction!(scene_toml_from_json, m)?)?;
    m.add_function(wrap_pyfunction!(library_version, m)?)?;
    m.add_function(wrap_pyfunction!(replay_only, m)?)?;
    Ok(())
}
