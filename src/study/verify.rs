//! `vibrobox verify`: prove that a recording is this program's output.
//!
//! The recorded scene and seed are run again with this build, recorded with the file's own
//! settings (`/run`: record mode, snapshot spacing, keyframe spacing) into a temporary file,
//! and the two files' messages are compared in order, decoded: every collision (time bit for
//! bit, kind, i, j), every snapshot (every field, f64 bit for bit), every `/stats` record. A
//! run stopped early (Ctrl-C) is run again up to the same event (its final snapshot names the
//! collisions before it and its time), so it verifies in full too. A file with no end-of-run
//! snapshot (a killed run, or one cut short) is compared as far as it goes, and says so. The
//! first difference is
//! named: the message, the collision's number and time and both versions of it, and what the
//! two `/run` messages say about the programs that wrote them (another version, another
//! format, other keyframe spacing). A damaged file verifies up to the damage and fails there.
//!
//! The check costs one simulation of the recorded run and one read of each file; the
//! temporary file is removed at the end, whatever happened.

use crate::engine::{Engine, EngineError, InitError};
use crate::model::event::{Collision, Sample};
use crate::model::restitution::Numerics;
use crate::model::scene::num;
use crate::model::scene::{Scene, SceneError};
use crate::record::reader::{Item, Reader};
use crate::record::schema::{self, CheckpointRecord, CollisionBatch, Snapshot};
use crate::record::{RecordError, Recorder, RunInfo};
use crate::sink::{Flow, Sink, SinkError};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// Why a verification could not be carried out (a difference is a result, not an error).
#[derive(Debug, thiserror::Error)]
pub enum VerifyError {
    #[error(transparent)]
    Record(#[from] RecordError),
    #[error("{}: recorded scene: {source}", path.display())]
    Scene {
        path: PathBuf,
        #[source]
        source: SceneError,
    },
    #[error("initial state: {0}")]
    Init(#[from] InitError),
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error(transparent)]
    Sink(#[from] SinkError),
    #[error("{}: holds no snapshot, so there is no run to compare with", .0.display())]
    NoSnapshot(PathBuf),
    #[error("{}: a continuation whose first message is not its start checkpoint, so there is no state to run it again from", .0.display())]
    NoStart(PathBuf),
    #[error(transparent)]
    Checkpoint(#[from] crate::engine::CheckpointError),
    /// The file names restitution numerics this build does not have.
    #[error("{}: {why}", path.display())]
    Numerics { path: PathBuf, why: String },
    #[error("interrupted")]
    Interrupted,
}

/// The first place where the file and this build's run differ.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Difference {
    /// The message's number in the file, from 0, counting collision batches, snapshots and
    /// `/stats` records (not `/run`).
    pub message: u64,
    /// The collision's number in the run, from 0, when a collision differs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub collision: Option<u64>,
    /// Simulated time of the first differing event (s), where there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time: Option<f64>,
    /// What differs: the file's value and this build's.
    pub what: String,
}

/// What `verify` found.
#[derive(Debug, Clone, Serialize)]
pub struct Verification {
    pub file: PathBuf,
    /// The program that wrote the file (its `/run`) and this one.
    pub file_program: String,
    pub this_program: String,
    /// Messages compared equal, by kind, and the collisions they hold.
    pub collision_messages: u64,
    pub collisions: u64,
    pub snapshots: u64,
    pub stats: u64,
    /// `/checkpoint` messages compared equal (0 for files before 2026-12-24, which have none:
    /// this build's are then not compared).
    pub checkpoints: u64,
    /// Simulated time compared up to (s): the last event compared equal.
    pub end: f64,
    /// The file ends before the scene's end (a run stopped early); it was run again to the
    /// same event.
    pub stopped_early: bool,
    /// The file has no end-of-run snapshot (a killed run, or a file cut short): what it holds
    /// was compared, the rest of the run is not in it.
    pub cut: bool,
    /// What the comparison could not check, and why.
    pub notes: Vec<String>,
    /// The first difference; `None` when every message is equal.
    pub difference: Option<Difference>,
    /// Differences between the two `/run` messages besides the program (format, schemas,
    /// keyframe spacing): the likely reason for a difference.
    pub run_notes: Vec<String>,
    /// True when every message of the file equals this build's.
    pub verified: bool,
}

/// A temporary recording, removed when dropped.
struct TempFile(PathBuf);

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// Stops this build's run at the event where the recorded run stopped: after its `k`-th
/// collision when that collision is at `t`, or at the sample at `t` with `k` collisions
/// before it (a run stops at a collision or at a sample; its final snapshot holds both).
struct StopAt<'a, S> {
    inner: S,
    at: Option<(f64, u64)>,
    /// Stop after this many collisions (a cut file holds no more).
    limit: Option<u64>,
    collisions: u64,
    stop: &'a AtomicBool,
    interrupted: bool,
}

impl<S: Sink> Sink for StopAt<'_, S> {
    fn collision(&mut self, c: &Collision) -> Flow {
        self.collisions += 1;
        let flow = self.inner.collision(c);
        if self.at == Some((c.time, self.collisions))
            || self.limit.is_some_and(|n| self.collisions >= n)
        {
            return Flow::Stop;
        }
        if self.collisions & 0xffff == 0 && self.stop.load(Ordering::Relaxed) {
            self.interrupted = true;
            return Flow::Stop;
        }
        flow
    }
    fn sample(&mut self, s: &Sample) -> Flow {
        let flow = self.inner.sample(s);
        if self.at == Some((s.time, self.collisions)) {
            return Flow::Stop;
        }
        if self.stop.load(Ordering::Relaxed) {
            self.interrupted = true;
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

/// A snapshot's time, the collisions before it, and whether it is the end-of-run one.
type LastSnapshot = Option<(f64, u64, bool)>;

/// What a first pass over the file finds: its last snapshot, the collisions it holds (the
/// end of its last batch), and whether it holds a `/checkpoint` (files before 2026-12-24 do
/// not).
fn survey(mut reader: Reader) -> Result<(LastSnapshot, u64, bool), RecordError> {
    let mut last = None;
    let mut collisions = 0;
    let mut checkpoints = false;
    while let Some(item) = reader.next_item() {
        match item {
            Ok(Item::Snapshot(s)) => last = Some((s.time, s.collisions_before, s.is_final != 0)),
            Ok(Item::Collisions(b)) => collisions = collisions.max(b.first_index + b.len() as u64),
            Ok(Item::Stats(..)) => {}
            Ok(Item::Checkpoint(_)) => checkpoints = true,
            // The comparison reports damage where it meets it.
            Err(RecordError::Damaged { .. }) => continue,
            Err(e) => return Err(e),
        }
    }
    Ok((last, collisions, checkpoints))
}

/// The next item of `r`, passing over `/checkpoint` messages when `skip` (comparing a file
/// written before checkpoints with this build's run, which has them).
fn next_kept(r: &mut Reader, skip: bool) -> Option<Result<Item, RecordError>> {
    loop {
        match r.next_item() {
            Some(Ok(Item::Checkpoint(_))) if skip => continue,
            other => return other,
        }
    }
}

/// What differs between two checkpoints, if anything: their bytes (so −0 and +0, and every
/// last bit, count).
fn checkpoint_difference(p: &CheckpointRecord, q: &CheckpointRecord) -> Option<String> {
    let (a, b) = (schema::encode(p).ok()?, schema::encode(q).ok()?);
    (a != b).then(|| {
        let n = p.len().min(q.len());
        let disk = (0..n).find(|&k| {
            let bits = |c: &CheckpointRecord| {
                [c.x[k], c.y[k], c.vx[k], c.vy[k], c.t[k], c.ox[k], c.oy[k], c.ovx[k], c.ovy[k], c.ot[k]]
                    .map(f64::to_bits)
            };
            bits(p) != bits(q) || p.synced[k] != q.synced[k]
        });
        match disk {
            Some(k) => format!(
                "the checkpoint at t = {} s: disk {k}'s state differs (public ({}, {}) m, ({}, {}) m/s at {} s in the file; ({}, {}) m, ({}, {}) m/s at {} s in this build's run)",
                num(p.time), num(p.x[k]), num(p.y[k]), num(p.vx[k]), num(p.vy[k]), num(p.t[k]),
                num(q.x[k]), num(q.y[k]), num(q.vx[k]), num(q.vy[k]), num(q.t[k])
            ),
            None => format!(
                "the checkpoint at t = {} s in the file, t = {} s in this build's run: its counters or guard times differ",
                num(p.time),
                num(q.time)
            ),
        }
    })
}

/// What differs between two `/run` messages, besides the program.
fn run_notes(file: &RunInfo, this: &RunInfo) -> Vec<String> {
    let mut notes = Vec::new();
    if file.format_version != this.format_version {
        notes.push(format!(
            "format {} in the file, {} in this build",
            file.format_version, this.format_version
        ));
    }
    if file.schemas != this.schemas {
        notes.push(format!(
            "schemas {:?} in the file, {:?} in this build",
            file.schemas, this.schemas
        ));
    }
    if (file.keyframe_work, file.keyframe_collisions)
        != (this.keyframe_work, this.keyframe_collisions)
    {
        notes.push(format!(
            "keyframes every {} units of work and {} collisions in the file ({} and {} by \
             default in this build; the run was recorded again with the file's)",
            file.keyframe_work,
            file.keyframe_collisions,
            this.keyframe_work,
            this.keyframe_collisions
        ));
    }
    if file.restitution_numerics != this.restitution_numerics {
        notes.push(format!(
            "restitution numerics {} in the file ({} in this build; the run was made again \
             with the file's{})",
            file.restitution_numerics,
            this.restitution_numerics,
            if file.restitution_numerics == Numerics::PlatformPow.name() {
                ", this platform's pow: a platform whose pow differs in the last bit differs \
                 from the first inelastic collision"
            } else {
                ""
            }
        ));
    }
    notes
}

fn program(info: &RunInfo) -> String {
    format!("vibrobox {} ({})", info.program_version, info.git_revision)
}

fn bits_eq(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// The first field in which two snapshots differ.
fn snapshot_difference(a: &Snapshot, b: &Snapshot) -> Option<String> {
    let scalars = [
        ("time", a.time, b.time),
        ("piston_y", a.piston_y, b.piston_y),
        ("piston_v", a.piston_v, b.piston_v),
        ("phase", a.phase, b.phase),
    ];
    if a.version != b.version {
        return Some(format!(
            "snapshot version {} against {}",
            a.version, b.version
        ));
    }
    if (a.sample, a.is_final, a.collisions_before) != (b.sample, b.is_final, b.collisions_before) {
        return Some(format!(
            "snapshot (sample, final, collisions before) ({}, {}, {}) against ({}, {}, {})",
            a.sample, a.is_final, a.collisions_before, b.sample, b.is_final, b.collisions_before
        ));
    }
    for (name, x, y) in scalars {
        if x.to_bits() != y.to_bits() {
            return Some(format!("snapshot {name} {x:e} against {y:e}"));
        }
    }
    for (name, x, y) in [
        ("x", &a.x, &b.x),
        ("y", &a.y, &b.y),
        ("vx", &a.vx, &b.vx),
        ("vy", &a.vy, &b.vy),
    ] {
        if !bits_eq(x, y) {
            let k = x
                .iter()
                .zip(y.iter())
                .position(|(p, q)| p.to_bits() != q.to_bits())
                .unwrap_or(x.len().min(y.len()));
            return Some(match (x.get(k), y.get(k)) {
                (Some(p), Some(q)) => format!("snapshot {name} of disk {k}: {p:e} against {q:e}"),
                _ => format!("snapshot {name}: {} disks against {}", x.len(), y.len()),
            });
        }
    }
    None
}

/// The first collision in which two batches differ: (index in the batch, what).
fn batch_difference(a: &CollisionBatch, b: &CollisionBatch) -> Option<(usize, String)> {
    let n = a.len().min(b.len());
    let same = |k: usize| {
        a.time[k].to_bits() == b.time[k].to_bits()
            && a.kind[k] == b.kind[k]
            && a.i[k] == b.i[k]
            && a.j[k] == b.j[k]
    };
    let show = |c: &CollisionBatch, k: usize| {
        format!(
            "kind {} i {} j {} at t = {:e} s",
            c.kind[k], c.i[k], c.j[k], c.time[k]
        )
    };
    if let Some(k) = (0..n).find(|&k| !same(k)) {
        return Some((
            k,
            format!("file: {}; this build: {}", show(a, k), show(b, k)),
        ));
    }
    if a.len() != b.len() || a.first_index != b.first_index || a.version != b.version {
        return Some((
            n,
            format!(
                "a batch of {} collisions from number {} (version {}) against {} from {} \
                 (version {})",
                a.len(),
                a.first_index,
                a.version,
                b.len(),
                b.first_index,
                b.version
            ),
        ));
    }
    if !bits_eq(&a.impact_speed, &b.impact_speed) || !bits_eq(&a.restitution, &b.restitution) {
        return Some((0, "the stored impact speeds or restitutions differ".into()));
    }
    None
}

/// [`batch_difference`] as the [`Difference`] at message `message`: the collision's number
/// in the run and its time.
fn collision_difference(
    message: u64,
    p: &CollisionBatch,
    q: &CollisionBatch,
) -> Option<Difference> {
    batch_difference(p, q).map(|(k, what)| Difference {
        message,
        collision: Some(p.first_index + k as u64),
        time: p.time.get(k).or(q.time.get(k)).copied(),
        what,
    })
}

/// The first differing collision in the next collision batches of `a` and `b` (up to 64
/// messages on, while the two files hold the same kinds of message): the cause of a difference
/// found first in a snapshot or `/stats` record written before them.
fn first_collision_difference(
    a: &mut Reader,
    b: &mut Reader,
    mut message: u64,
    skip: bool,
) -> Result<Option<Difference>, RecordError> {
    for _ in 0..64 {
        let (Some(x), Some(y)) = (next_kept(a, skip), next_kept(b, skip)) else {
            return Ok(None);
        };
        match (x?, y?) {
            (Item::Collisions(p), Item::Collisions(q)) => {
                if let Some(d) = collision_difference(message, &p, &q) {
                    return Ok(Some(d));
                }
            }
            (Item::Snapshot(_), Item::Snapshot(_))
            | (Item::Stats(..), Item::Stats(..))
            | (Item::Checkpoint(_), Item::Checkpoint(_)) => {}
            _ => return Ok(None),
        }
        message += 1;
    }
    Ok(None)
}

fn describe(item: &Item) -> &'static str {
    match item {
        Item::Collisions(_) => "a collision batch",
        Item::Snapshot(_) => "a snapshot",
        Item::Stats(..) => "a /stats record",
        Item::Checkpoint(_) => "a checkpoint",
    }
}

/// The engine of a run that started from its file's first snapshot (a run from a given
/// configuration, `simulate --start`).
fn first_snapshot(path: &Path, scene: &Scene) -> Result<Engine, VerifyError> {
    let mut r = Reader::open(path)?;
    while let Some(item) = r.next_item() {
        if let Item::Snapshot(s) = item? {
            if s.sample != 0 {
                break;
            }
            let pos = (0..s.x.len())
                .map(|k| crate::math::Vec2::new(s.x[k], s.y[k]))
                .collect();
            let vel = (0..s.x.len())
                .map(|k| crate::math::Vec2::new(s.vx[k], s.vy[k]))
                .collect();
            return Ok(Engine::from_state(
                scene,
                pos,
                vel,
                crate::engine::NeighbourSearch::Cells,
            ));
        }
    }
    Err(VerifyError::NoSnapshot(path.into()))
}

/// Verify the recording at `path` (see the module's documentation). `stop` ends the run
/// early ([`VerifyError::Interrupted`]).
pub fn verify(path: &Path, stop: &AtomicBool) -> Result<Verification, VerifyError> {
    let reader = Reader::open(path)?;
    let info = reader.info.clone();
    let scene = info.scene().map_err(|source| VerifyError::Scene {
        path: path.into(),
        source,
    })?;
    let this = RunInfo::new(&scene, info.record);
    // The file's restitution numerics: a file from before 2026-12-24 is run again with the
    // platform's pow, as it was written.
    let numerics = info.numerics().map_err(|why| VerifyError::Numerics {
        path: path.into(),
        why,
    })?;
    let (last, held, checkpoints) = survey(reader)?;
    let skip = !checkpoints;
    let (end, before, is_final) = last.ok_or_else(|| VerifyError::NoSnapshot(path.into()))?;
    // A continuation is run again from its start checkpoint (the run before it is another
    // file's, verified on its own).
    let start = match &info.continues {
        None => None,
        Some(_) => {
            let mut r = Reader::open(path)?;
            match r.next_item() {
                Some(Ok(Item::Checkpoint(c))) if c.role == schema::CHECKPOINT_START => {
                    Some((c.checkpoint(), c))
                }
                _ => return Err(VerifyError::NoStart(path.into())),
            }
        }
    };
    // A run that reached its end stops there by itself; one stopped early is stopped again at
    // the same event; a cut file is compared as far as it goes (the run again stops after the
    // collisions it holds).
    let cut = !is_final;
    let stopped_early = is_final && end < scene.duration * (1.0 - 1e-12);
    let temp = TempFile(std::env::temp_dir().join(format!(
        "vibrobox-verify-{}-{}.mcap",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos())
    )));
    {
        let (mut engine, recorder) = match (&start, &info.continues) {
            (Some((cp, record)), Some(continues)) => (
                Engine::from_checkpoint(&scene, cp, crate::engine::NeighbourSearch::Cells)?
                    .with_numerics(numerics),
                Recorder::create_continuing(
                    &temp.0,
                    &scene,
                    info.record,
                    info.snapshot_every,
                    info.keyframes(),
                    record,
                    continues.clone(),
                    numerics,
                )?,
            ),
            _ => (
                // A run from a given configuration: its first snapshot (sample 0) holds it.
                match info.start {
                    Some(_) => first_snapshot(path, &scene)?,
                    None => Engine::new(&scene)?,
                }
                .with_numerics(numerics),
                Recorder::create_as(
                    &temp.0,
                    &scene,
                    info.record,
                    info.snapshot_every,
                    info.keyframes(),
                    info.start.clone(),
                    numerics,
                )?,
            ),
        };
        let mut sink = StopAt {
            inner: recorder,
            at: stopped_early.then_some((end, before)),
            limit: cut.then_some(held.max(before) + 1),
            collisions: start.as_ref().map_or(0, |(c, _)| c.next_index),
            stop,
            interrupted: false,
        };
        let ran = engine.run(scene.duration, &mut sink);
        let ended = engine.finish(&mut sink);
        let finished = sink.inner.finish();
        ran?;
        ended?;
        finished?;
        if sink.interrupted {
            return Err(VerifyError::Interrupted);
        }
    }
    let mut out = Verification {
        file: path.into(),
        file_program: program(&info),
        this_program: program(&this),
        collision_messages: 0,
        collisions: 0,
        snapshots: 0,
        stats: 0,
        checkpoints: 0,
        end: 0.0,
        stopped_early,
        cut,
        notes: Vec::new(),
        difference: None,
        run_notes: run_notes(&info, &this),
        verified: false,
    };
    if let Some(c) = &info.continues {
        out.notes.push(format!(
            "a continuation of {} from t = {} s: run again from its start checkpoint; `vibrobox verify {}` checks the run before it",
            c.file,
            num(c.time),
            c.file
        ));
    }
    let mut a = Reader::open(path)?;
    let mut b = Reader::open(&temp.0)?;
    let mut message = 0u64;
    let difference = loop {
        let (x, y) = (next_kept(&mut a, skip), next_kept(&mut b, skip));
        let x = match x {
            None if cut => {
                out.notes.push(format!(
                    "the file has no end-of-run snapshot (a killed run, or a file cut short): \
                     its {} collisions were compared; the rest of the run is not in it",
                    out.collisions
                ));
                break None;
            }
            None => match y {
                None => break None,
                Some(Ok(y)) => {
                    break Some(Difference {
                        message,
                        collision: None,
                        time: None,
                        what: format!(
                            "the file ends; this build's run goes on with {}",
                            describe(&y)
                        ),
                    })
                }
                Some(Err(e)) => return Err(e.into()),
            },
            // A cut file's last chunk, cut short: lost, and nothing after it.
            Some(Err(e @ RecordError::Damaged { .. }))
                if cut && next_kept(&mut a, skip).is_none() =>
            {
                out.notes.push(format!(
                    "the file has no end-of-run snapshot and its last chunk is cut short \
                     ({e}): its first {} collisions were compared; the rest of the run is not \
                     in it",
                    out.collisions
                ));
                break None;
            }
            Some(Err(e @ RecordError::Damaged { .. })) => {
                break Some(Difference {
                    message,
                    collision: None,
                    time: None,
                    what: format!("the file is damaged: {e}"),
                })
            }
            Some(Err(e)) => return Err(e.into()),
            Some(Ok(x)) => x,
        };
        let y = match y {
            Some(Ok(y)) => y,
            Some(Err(e)) => return Err(e.into()),
            None => {
                break Some(Difference {
                    message,
                    collision: None,
                    time: None,
                    what: format!(
                        "this build's run ends; the file goes on with {}",
                        describe(&x)
                    ),
                })
            }
        };
        let diff = match (&x, &y) {
            (Item::Collisions(p), Item::Collisions(q)) => collision_difference(message, p, q),
            (Item::Snapshot(p), Item::Snapshot(q)) => {
                snapshot_difference(p, q).map(|what| Difference {
                    message,
                    collision: None,
                    time: Some(p.time),
                    what,
                })
            }
            (Item::Stats(p, tp), Item::Stats(q, tq)) => {
                (format!("{p:?} {tp}") != format!("{q:?} {tq}")).then(|| Difference {
                    message,
                    collision: None,
                    time: Some(p.time),
                    what: format!("/stats of cycle {}: {p:?} against {q:?}", p.cycle),
                })
            }
            (Item::Checkpoint(p), Item::Checkpoint(q)) => {
                checkpoint_difference(p, q).map(|what| Difference {
                    message,
                    collision: None,
                    time: Some(p.time),
                    what,
                })
            }
            _ => Some(Difference {
                message,
                collision: None,
                time: None,
                what: format!(
                    "{} in the file, {} in this build's run",
                    describe(&x),
                    describe(&y)
                ),
            }),
        };
        if let Some(d) = diff {
            // A snapshot or /stats record is a consequence of the collisions before it, which
            // the file may hold in a batch written after it: the first collision that differs,
            // in the next batches, is named instead when it comes earlier.
            if d.collision.is_none() {
                if let Some(c) = first_collision_difference(&mut a, &mut b, message + 1, skip)? {
                    if c.time < d.time {
                        out.notes
                            .push(format!("then message {}: {}", d.message, d.what));
                        break Some(c);
                    }
                }
            }
            break Some(d);
        }
        match x {
            Item::Collisions(p) => {
                out.collision_messages += 1;
                out.collisions += p.len() as u64;
                out.end = out.end.max(p.time.last().copied().unwrap_or(0.0));
            }
            Item::Snapshot(p) => {
                out.snapshots += 1;
                out.end = out.end.max(p.time);
            }
            Item::Stats(p, _) => {
                out.stats += 1;
                out.end = out.end.max(p.time);
            }
            Item::Checkpoint(_) => out.checkpoints += 1,
        }
        message += 1;
    };
    out.verified = difference.is_none();
    out.difference = difference;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn batch(times: &[f64]) -> CollisionBatch {
        CollisionBatch {
            version: 2,
            first_index: 10,
            time: times.to_vec(),
            kind: vec![0; times.len()],
            i: (0..times.len() as u32).collect(),
            j: vec![1; times.len()],
            impact_speed: vec![],
            restitution: vec![],
        }
    }

    /// The first differing collision is found to the bit (1 ulp of its time), and a batch cut
    /// short is named by its length.
    #[test]
    fn batches_differ_at_the_first_collision_that_differs() {
        let a = batch(&[0.1, 0.2, 0.3]);
        assert_eq!(batch_difference(&a, &a.clone()), None);
        let mut b = a.clone();
        b.time[1] = f64::from_bits(b.time[1].to_bits() + 1);
        let (k, what) = batch_difference(&a, &b).unwrap();
        assert_eq!(k, 1);
        assert!(what.contains("i 1 j 1"), "{what}");
        let c = batch(&[0.1, 0.2]);
        assert_eq!(batch_difference(&a, &c).unwrap().0, 2);
    }
}
