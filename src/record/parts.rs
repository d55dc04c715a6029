//! A recording analysed in parts, side by side on every core, with the sequential analysis'
//! bits (issue 30, item 1).
//!
//! A format-2 recording opens a chunk at each keyframe, and a [`Source`] can start there and
//! rebuild every later event bit for bit. So the run is cut at a few keyframes; each part runs
//! its own source and its own sink ([`Merge`]), and the sinks merge in order.
//!
//! **Why the bits stay.** Floating-point sums depend on their order, so each accumulator
//! keeps one of two rules:
//!
//! - The observer's sums are per block (one drive cycle; a sample interval in a periodic box),
//!   made collision by collision. A cut then falls between two blocks, never inside one: the
//!   part before a keyframe goes on past it to the end of its block ([`Merge::cut`]), so every
//!   block sees its events in the sequential order. The price is at most one block read twice a
//!   cut. Handing a partial block on instead would make a part wait for the one before, and
//!   exact sums of every collision cost more than the block they save (the accumulators of one
//!   collision are the cheapest work of its rebuild).
//! - The profiles' sums (once a cycle a strip, not once a collision) are exact
//!   ([`crate::math::ExactSum`]): their order does not matter, so they may be cut anywhere.
//!
//! Block errors are taken over series kept in time order, which merging concatenates.
//!
//! **A run of several files** (a recording and its continuations, `simulate --continue`) is
//! cut the same way: a part may start at a keyframe of any file and read on into the next
//! files, whose links it checks as one source of the whole run would.
//!
//! **What falls back to one source.** A file that cannot be split (format 1, extra snapshots,
//! snapshots only, no chunk index), one job, and any part that meets damage, an
//! inconsistency or a cut it cannot place: the sequential replay then runs, so its report
//! (the damage and where, the error) is the one a reader from the start gives.

use super::reader::ChunkEntry;
use super::source::{replay_source, Replay, Source};
use super::{Reader, RecordError, RecordMode};
use crate::model::event::{Collision, Sample};
use crate::sink::{Flow, Merge, Sink, SinkError};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// Parts per job: enough that a slow part does not leave a core idle at the end.
const PARTS_PER_JOB: usize = 4;

/// The number of jobs `jobs` asks for: 0 means every core.
pub fn resolve_jobs(jobs: usize) -> usize {
    if jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        jobs
    }
}

/// Replay a run (a recording, or a recording and its continuations in order) into sinks made
/// by `make`, on `jobs` cores (0: all), probes at `probes` (sorted, s): the merged sink and the
/// replay's summary are those of one [`Source`] fed to one sink, bit for bit (see the module's
/// documentation). The whole run is required ([`Source::whole_run`]). Also returns the number
/// of parts it was read in (1: one source).
pub fn replay_merged<S, F>(
    paths: &[PathBuf],
    probes: &[f64],
    jobs: usize,
    make: F,
) -> Result<(Replay, S, usize), RecordError>
where
    S: Merge + Send,
    F: Fn() -> S + Sync,
{
    let jobs = resolve_jobs(jobs);
    if jobs > 1 {
        if let Some((replay, sink, parts)) = in_parts(paths, probes, jobs, &make) {
            return Ok((replay, sink, parts));
        }
    }
    let mut sink = make();
    let src = one_source(paths, jobs)?.probes(probes).whole_run();
    let replay = replay_source(src, &mut sink)?;
    Ok((replay, sink, 1))
}

/// The run read by one source on `jobs` cores (resolved): the files decoded on a second
/// thread, or, for one job (one core), on this one too.
pub(super) fn one_source(paths: &[PathBuf], jobs: usize) -> Result<Source, RecordError> {
    if jobs == 1 {
        Source::open_chain_inline(paths)
    } else {
        Source::open_chain(paths)
    }
}

/// How many parts [`replay_merged`] cuts the run in `paths` (a recording, or a recording and
/// its continuations in order) into on `jobs` cores (0: all) for sinks like `sink`: 1 when
/// it reads it with one source.
pub fn parts<S: Merge>(paths: &[PathBuf], sink: &S, jobs: usize) -> usize {
    let jobs = resolve_jobs(jobs);
    if jobs < 2 {
        return 1;
    }
    plan(paths, sink, jobs * PARTS_PER_JOB).map_or(1, |(p, _)| p.len())
}

/// Where one part begins: the file of the run and the chunk of its keyframe there (`None`:
/// the run's start), and the instant from which its sink takes the events.
#[derive(Debug, Clone, Copy)]
struct PartStart {
    file: usize,
    chunk: Option<u64>,
    cut: f64,
}

/// A keyframe of a run at which a part may begin: a snapshot that opens a chunk, from which
/// a [`Source`] rebuilds every later event bit for bit ([`Keyframe::open`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keyframe {
    /// The file of the run that holds it (an index into the run's paths).
    pub file: usize,
    /// The offset of its chunk in that file.
    chunk: u64,
    /// Its instant (s), to the nanosecond of the chunk index.
    pub time: f64,
    /// Where its chunk begins in the run's bytes (the files one after the other).
    pub at: u64,
}

impl Keyframe {
    /// A source of the run in `paths` (all its files, as given to [`keyframes`]) from this
    /// keyframe on, decoding on the caller's thread (the parts already fill the cores).
    pub fn open(&self, paths: &[PathBuf]) -> Result<Source, RecordError> {
        Source::open_chain_at(&paths[self.file..], Some(self.chunk))
    }
}

/// The keyframes a run (a recording, or a recording and its continuations in order) may be
/// cut at, in order, and the run's bytes in all: `None` when it cannot be cut (format 1,
/// extra snapshots, snapshots only, no chunk index, no snapshot).
///
/// They are the snapshots the run's stream holds: in each file every chunk that holds a
/// snapshot opens with it, and between two files the first one's final snapshot is not part
/// of the stream ([`super::source::Feed`]); the last file's final snapshot is left out too,
/// as nothing follows it to make a part of. The first is the run's start.
pub fn keyframes(paths: &[PathBuf]) -> Option<(Vec<Keyframe>, u64)> {
    let mut list = Vec::new();
    let mut before = 0u64;
    for (file, path) in paths.iter().enumerate() {
        let reader = Reader::open(path).ok()?;
        let mut mine: Vec<Keyframe> = keyframe_chunks(&reader)?
            .iter()
            .map(|c| Keyframe {
                file,
                chunk: c.offset,
                time: c.start_ns as f64 * 1e-9,
                at: before + c.offset,
            })
            .collect();
        mine.pop();
        list.extend(mine);
        let index = reader.chunk_index()?;
        before += index.last().map_or(0, |c| c.offset + c.length);
    }
    Some((list, before))
}

/// One part of a run cut by [`cuts`].
#[derive(Debug, Clone, Copy)]
pub struct Cut {
    /// The keyframe its source starts at (`None`: the run's start).
    pub start: Option<Keyframe>,
    /// The instant from which the part takes the events (−∞ for the first): later than its
    /// keyframe, and than the cut before it.
    pub cut: f64,
    /// For each part but the last: the snapshots its source reads up to the next part's
    /// keyframe, that keyframe included.
    pub reads: Option<u64>,
}

/// The cuts of a run into about `parts` parts of equal bytes: at each chosen keyframe (time
/// t), the part after it begins at `cut(t + 1 µs)`, the first instant at or after that at
/// which the caller's accumulators allow a cut (`None`: none does; the keyframe is passed
/// over). `None` when the run cannot be cut, or would give one part.
///
/// Counting the keyframes wrong cannot change a result: each part checks that it starts at
/// the snapshot where the part before it took its summary, and the run is read by one source
/// otherwise.
pub fn cuts(paths: &[PathBuf], parts: usize, cut: impl Fn(f64) -> Option<f64>) -> Option<Vec<Cut>> {
    let (keyframes, bytes) = keyframes(paths)?;
    let mut out = vec![Cut {
        start: None,
        cut: f64::NEG_INFINITY,
        reads: None,
    }];
    let mut from = 0usize; // the current part's keyframe (0: the run's start)
    for (j, k) in keyframes.iter().enumerate().skip(1) {
        if k.at < bytes / parts as u64 * out.len() as u64 {
            continue;
        }
        // The keyframe is at its time to the nanosecond; the cut is after it.
        let Some(c) = cut(k.time + 1e-6) else {
            continue;
        };
        if c <= out.last().expect("one part").cut {
            continue;
        }
        out.last_mut().expect("one part").reads = Some((j - from + 1) as u64);
        from = j;
        out.push(Cut {
            start: Some(*k),
            cut: c,
            reads: None,
        });
        if out.len() == parts {
            break;
        }
    }
    (out.len() > 1).then_some(out)
}

/// The chunks of a recording that hold a snapshot, in file order: each opens with its keyframe
/// (`schemas/snapshots.md`). `None` when the file cannot be cut there: format 1, extra
/// snapshots, snapshots only, no chunk index, or no snapshot.
fn keyframe_chunks(reader: &Reader) -> Option<Vec<&ChunkEntry>> {
    let info = &reader.info;
    if info.format_version < 2 || info.snapshot_every != 0 || info.record != RecordMode::All {
        return None;
    }
    let snapshots = reader.channel_id("/snapshots")?;
    let with: Vec<&ChunkEntry> = reader
        .chunk_index()?
        .iter()
        .filter(|c| c.channels.contains(&snapshots))
        .collect();
    (!with.is_empty()).then_some(with)
}

/// The cuts of a run into parts for sinks like `sink` ([`cuts`] at [`Merge::cut`]), and for
/// each part but the last the snapshots its source reads up to the next part's keyframe.
fn plan<S: Merge>(paths: &[PathBuf], sink: &S, parts: usize) -> Option<(Vec<PartStart>, Vec<u64>)> {
    let cuts = cuts(paths, parts, |t| sink.cut(t))?;
    let reads = cuts.iter().filter_map(|c| c.reads).collect();
    let starts = cuts
        .iter()
        .map(|c| PartStart {
            file: c.start.map_or(0, |k| k.file),
            chunk: c.start.map(|k| k.chunk),
            cut: c.cut,
        })
        .collect();
    Some((starts, reads))
}

/// The parts run side by side, merged in order, and their number; `None` to fall back to one
/// source.
pub(super) fn in_parts<S, F>(
    paths: &[PathBuf],
    probes: &[f64],
    jobs: usize,
    make: &F,
) -> Option<(Replay, S, usize)>
where
    S: Merge + Send,
    F: Fn() -> S + Sync,
{
    let (starts, reads) = plan(paths, &make(), jobs * PARTS_PER_JOB)?;
    let n = starts.len();
    let results: Mutex<Vec<Option<Done<S>>>> = Mutex::new((0..n).map(|_| None).collect());
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    std::thread::scope(|scope| {
        for _ in 0..jobs.min(n) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= n || failed.load(Ordering::Relaxed) {
                    break;
                }
                let until = starts.get(i + 1).map_or(f64::INFINITY, |s| s.cut);
                let done = run_part(
                    &paths[starts[i].file..],
                    probes,
                    starts[i],
                    until,
                    reads.get(i).copied(),
                    make(),
                );
                match done {
                    Some(d) => results.lock().expect("no worker panics")[i] = Some(d),
                    None => failed.store(true, Ordering::Relaxed),
                }
            });
        }
    });
    if failed.load(Ordering::Relaxed) {
        return None;
    }
    let mut done = results.into_inner().ok()?.into_iter();
    let first = done.next()??;
    let (mut replay, mut sink) = (first.summary, first.sink);
    let mut end_of_last = replay.end;
    for d in done {
        let d = d?;
        let r = d.summary;
        // The part began at the keyframe the part before it reached last, and its cut is
        // after that keyframe; after the final snapshot nothing may follow.
        if r.start != end_of_last || d.cut <= r.start || replay.complete {
            return None;
        }
        replay.collisions += r.collisions;
        replay.collision_messages += r.collision_messages;
        // Its opening keyframe was counted by the part before, too.
        replay.snapshots += r.snapshots.saturating_sub(1);
        replay.stats += r.stats;
        replay.verified += r.verified;
        replay.mismatches.extend(r.mismatches);
        replay.end = r.end;
        replay.complete |= r.complete;
        end_of_last = r.end;
        sink.merge(d.sink);
    }
    Some((replay, sink, n))
}

/// What one part found: its replay summary up to the next part's keyframe (or to the end),
/// its sink, and its cut.
struct Done<S> {
    summary: Replay,
    sink: S,
    cut: f64,
}

/// The sink of one part: events at or after `from` and before `until`, the part's span.
struct Part<S> {
    sink: S,
    from: f64,
    until: f64,
}

impl<S: Sink> Part<S> {
    /// Take the event at `t` (`Some(true)`), leave it to the part before (`Some(false)`), or
    /// stop: it is the next part's (`None`).
    #[inline(always)]
    fn mine(&self, t: f64) -> Option<bool> {
        if t >= self.until {
            None
        } else {
            Some(t >= self.from)
        }
    }
}

impl<S: Sink> Sink for Part<S> {
    #[inline(always)]
    fn collision(&mut self, c: &Collision) -> Flow {
        match self.mine(c.time) {
            Some(true) => self.sink.collision(c),
            Some(false) => Flow::Continue,
            None => Flow::Stop,
        }
    }

    fn sample(&mut self, s: &Sample) -> Flow {
        match self.mine(s.time) {
            Some(true) => self.sink.sample(s),
            Some(false) => Flow::Continue,
            None => Flow::Stop,
        }
    }

    fn end(&mut self, s: &Sample) -> Result<(), SinkError> {
        match self.mine(s.time) {
            Some(true) => self.sink.end(s),
            _ => Ok(()),
        }
    }

    fn probe(&mut self, s: &Sample) {
        if self.mine(s.time) == Some(true) {
            self.sink.probe(s);
        }
    }
}

/// Run one part: its source from its keyframe (inline: the parts already fill the cores),
/// until the first event at or after `until`; `reads` snapshots in, the summary is taken
/// (where the next part starts). `None` on damage, an error, or a part that does not reach
/// the next one's keyframe before its cut.
fn run_part<S: Sink>(
    paths: &[PathBuf],
    probes: &[f64],
    start: PartStart,
    until: f64,
    reads: Option<u64>,
    sink: S,
) -> Option<Done<S>> {
    let mut src = Source::open_chain_at(paths, start.chunk)
        .ok()?
        .probes(probes)
        .whole_run();
    let mut part = Part {
        sink,
        from: start.cut,
        until,
    };
    let mut taken: Option<Replay> = None;
    while let Some(step) = src.feed(&mut part) {
        let flow = match step {
            Err(RecordError::Damaged { .. }) => {
                // Before the first snapshot (the first chunk, holding `/run` only) damage
                // loses nothing, as in [`replay_source`].
                if !src.started() && start.chunk.is_none() {
                    continue;
                }
                return None;
            }
            Err(_) => return None,
            Ok(flow) => flow,
        };
        if taken.is_none() && reads.is_some_and(|k| src.summary().snapshots >= k) {
            taken = Some(src.summary().clone());
        }
        if flow == Flow::Stop {
            break;
        }
    }
    let summary = match reads {
        Some(_) => taken?,
        None => src.summary().clone(),
    };
    if summary.damage.is_some() {
        return None;
    }
    Some(Done {
        summary,
        sink: part.sink,
        cut: start.cut,
    })
}
