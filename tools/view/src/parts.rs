//! A recording streamed in parts, side by side on every core, with the frames of one source
//! (issue 30, item 1).
//!
//! The run is cut at a few keyframes ([`vibrobox::record::parts::cuts`]). Each part runs its
//! own [`Source`] from its keyframe and its own [`Renderer`] (the expensive half: every disk
//! brought to every frame's and sample's time) through `replay::run_span`, the loop one source
//! runs too; what it draws goes, in order, through its channel to the one [`Batcher`] on
//! this thread, which makes and sends the Rerun
//! chunks. The batcher counts its batches in the order things arrive, and the parts hand
//! them over in the sequential order, so the `.rrd` holds the same chunks in the same order
//! as one source gives (`rerun rrd compare`, tested).
//!
//! **Where a cut falls.** At a frame time C after the keyframe: the part before takes the
//! events up to the first change of the state later than C, and the frames and samples at
//! or before C; the part after takes everything from that change on, and the frames and
//! samples after C, whose collision markers (those since the frame at C) it has all read.
//! The per-cycle rows go with the events around them.
//!
//! **Memory.** The parts draw ahead of the batcher, up to [`BUDGET`] bytes held ready in all:
//! a part that would pass it waits, unless it is the part the batcher reads, which never
//! waits, so the parts cannot lock. On two cores a default-scene part's frames fit.
//!
//! **What falls back to one source**: a run that cannot be cut (format 1, extra snapshots,
//! snapshots only, no chunk index) or one job. A part that meets damage ends the stream
//! there, after the frames up to it, as one source does; the message is the one a reader
//! from the start gives (the file is read again, without a rebuild, to count its messages).

use crate::error::ViewError;
use crate::replay::{run_span, Found, ReplayEnd, Span};
use crate::stream::{Batcher, Drawn, Out, Renderer, Streamer};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::{Condvar, Mutex};
use vibrobox::record::parts::{cuts, resolve_jobs, Cut};
use vibrobox::record::{RecordError, Source};

/// Parts per job: enough that a slow part does not leave a core idle at the end.
const PARTS_PER_JOB: usize = 4;

/// Bytes of drawn frames and samples the parts may hold ready, all together, for the
/// batcher: a part that would pass it waits, unless the batcher is reading it.
pub const BUDGET: usize = 64 << 20;

/// Drawn items a part hands over at once: one message per handful of about this many bytes
/// keeps the threads' wake-ups rare.
const HANDFUL: usize = 1 << 20;

/// What a part sends: a handful of drawn items (and its bytes), or its end.
enum Msg {
    Drawn(Vec<Drawn>, usize),
    End(Result<Found, ViewError>),
}

/// The parts' shared budget: the bytes held ready, and the part the batcher reads.
struct Budget {
    state: Mutex<(usize, usize)>,
    freed: Condvar,
}

impl Budget {
    /// Part `part` is about to hand over `bytes`: wait while that would pass [`BUDGET`] and
    /// the batcher reads another part (the one it reads never waits: no lock).
    fn take(&self, part: usize, bytes: usize) {
        let Ok(mut s) = self.state.lock() else {
            return;
        };
        while s.0 + bytes > BUDGET && s.1 != part {
            s = match self.freed.wait(s) {
                Ok(s) => s,
                Err(_) => return,
            };
        }
        s.0 += bytes;
    }

    /// The batcher took `bytes`, or (`next`) moved on to the next part.
    fn give(&self, bytes: usize, next: bool) {
        if let Ok(mut s) = self.state.lock() {
            s.0 = s.0.saturating_sub(bytes);
            s.1 += next as usize;
        }
        self.freed.notify_all();
    }
}

/// The bytes a drawn item holds.
fn bytes_of(d: &Drawn) -> usize {
    match d {
        Drawn::Frame(f) => {
            24 * f.positions.len()
                + 8 * f.markers.iter().map(Vec::len).sum::<usize>()
                + f.clock.len()
                + 128
        }
        Drawn::Sample(_) => 32,
        Drawn::Row(_) => 96,
    }
}

/// A part's output: its channel to the batcher, a handful at a time.
struct Channel<'a> {
    tx: &'a Sender<Msg>,
    part: usize,
    budget: &'a Budget,
    handful: Vec<Drawn>,
    bytes: usize,
}

impl Channel<'_> {
    fn send(&mut self) -> Result<(), ViewError> {
        if self.handful.is_empty() {
            return Ok(());
        }
        let h = std::mem::take(&mut self.handful);
        let bytes = std::mem::take(&mut self.bytes);
        self.budget.take(self.part, bytes);
        self.tx
            .send(Msg::Drawn(h, bytes))
            .map_err(|_| ViewError::Rerun("the stream was closed".into()))
    }
}

impl Out for Channel<'_> {
    fn put(&mut self, drawn: Drawn) -> Result<(), ViewError> {
        self.bytes += bytes_of(&drawn);
        self.handful.push(drawn);
        if self.bytes >= HANDFUL {
            self.send()?;
        }
        Ok(())
    }
}

fn plan(paths: &[PathBuf], renderer: &Renderer, jobs: usize) -> Option<Vec<Cut>> {
    let jobs = resolve_jobs(jobs);
    if jobs < 2 {
        return None;
    }
    cuts(paths, jobs * PARTS_PER_JOB, |t| renderer.cut_after(t))
}

/// Stream the run in `paths` into `streamer` in parts on `jobs` cores (0: all): `None` when it
/// cannot be cut (the caller streams it with one source), else what one source would have
/// found, and the number of parts.
pub fn stream(
    paths: &[PathBuf],
    streamer: &mut Streamer,
    stop: &AtomicBool,
    jobs: usize,
) -> Option<Result<(ReplayEnd, usize), ViewError>> {
    let cuts = plan(paths, &streamer.renderer, jobs)?;
    let jobs = resolve_jobs(jobs);
    let n = cuts.len();
    let (senders, receivers): (Vec<_>, Vec<_>) = (0..n).map(|_| channel()).unzip();
    let senders: Vec<Mutex<Option<Sender<Msg>>>> =
        senders.into_iter().map(|s| Mutex::new(Some(s))).collect();
    let next = AtomicUsize::new(0);
    let abort = AtomicBool::new(false);
    let budget = Budget {
        state: Mutex::new((0, 0)),
        freed: Condvar::new(),
    };
    let budget = &budget;
    let renderer = &streamer.renderer;
    let batcher = &mut streamer.batcher;
    let result = std::thread::scope(|scope| {
        for _ in 0..jobs.min(n) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= n || abort.load(Ordering::Relaxed) {
                    break;
                }
                let Some(tx) = senders[i].lock().ok().and_then(|mut s| s.take()) else {
                    break;
                };
                let through = cuts.get(i + 1).map_or(f64::INFINITY, |c| c.cut);
                let mut out = Channel {
                    tx: &tx,
                    part: i,
                    budget,
                    handful: Vec::new(),
                    bytes: 0,
                };
                let span = Span {
                    after: cuts[i].cut,
                    through,
                    first: cuts[i].start.is_none(),
                    last: i + 1 == n,
                };
                // Decoding inline: the parts already fill the cores.
                let src = match cuts[i].start {
                    None => Source::open_chain_inline(paths),
                    Some(k) => k.open(paths),
                };
                let end = src
                    .map_err(ViewError::from)
                    .and_then(|src| run_span(paths, src, renderer, span, stop, &mut out))
                    .and_then(|f| out.send().map(|()| f));
                // The batcher may be gone (it failed): nothing to tell it then.
                let _ = tx.send(Msg::End(end));
            });
        }
        let r = gather(paths, receivers, batcher, budget);
        abort.store(true, Ordering::Relaxed);
        // A part waiting for the budget sees the batcher gone at its next send.
        budget.give(BUDGET, false);
        r
    });
    Some(result.map(|end| (end, n)))
}

/// Hand every part's drawing to the batcher in order, and merge what the parts found.
fn gather(
    paths: &[PathBuf],
    receivers: Vec<Receiver<Msg>>,
    batcher: &mut Batcher,
    budget: &Budget,
) -> Result<ReplayEnd, ViewError> {
    let mut out = ReplayEnd::default();
    for rx in receivers {
        let part = loop {
            match rx.recv() {
                Ok(Msg::Drawn(h, bytes)) => {
                    for d in h {
                        batcher.put(d)?;
                    }
                    budget.give(bytes, false);
                }
                Ok(Msg::End(end)) => {
                    budget.give(0, true);
                    break end?;
                }
                Err(_) => return Err(ViewError::Rerun("a part of the replay stopped".into())),
            }
        };
        let Found { end: part, met } = part;
        out.collisions += part.collisions;
        out.snapshots += part.snapshots;
        out.end = part.end;
        out.complete |= part.complete;
        out.stopped_early = part.stopped_early;
        out.interrupted = part.interrupted;
        if let Some(d) = met {
            out.damage = Some(sequential_damage(paths, d));
        }
        if out.damage.is_some() || out.interrupted || out.stopped_early {
            break;
        }
    }
    batcher.flush()?;
    Ok(out)
}

/// A damage a part met, as a reader from the run's start reports it (its message counts the
/// messages read from there): the file read again, without a rebuild.
fn sequential_damage(paths: &[PathBuf], met: RecordError) -> String {
    let RecordError::Damaged {
        path: ref p,
        offset: o,
        ..
    } = met
    else {
        return met.to_string();
    };
    if let Ok(mut feed) = Source::chain_feed(paths) {
        while let Some(item) = feed.next_item() {
            if let Err(e @ RecordError::Damaged { .. }) = item {
                if matches!(&e, RecordError::Damaged { path, offset, .. } if path == p && *offset == o)
                {
                    return e.to_string();
                }
            }
        }
    }
    met.to_string()
}
