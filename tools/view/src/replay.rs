//! A recording to Rerun: the core's replay [`Source`] rebuilds the disks (its collision rules,
//! its flight law) and announces each change of the state, and the [`Streamer`] draws the
//! frames before it.
//!
//! The order of operations is that of [`vibrobox::record::state_at`], so a frame at time t
//! holds what `vibrobox state FILE --at t` prints: the keyframe before t, the samples and
//! collisions after it up to t, then ballistic flight to t.

use crate::error::ViewError;
use crate::stream::{Out, Renderer, Streamer};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use vibrobox::record::{Event, RecordError, RecordMode, Source};

/// What a replay found.
#[derive(Debug, Clone, Default)]
pub struct ReplayEnd {
    pub collisions: u64,
    pub snapshots: u64,
    /// Time of the last event read (s).
    pub end: f64,
    /// The end-of-run snapshot was read.
    pub complete: bool,
    /// Where a damaged file broke (everything before it was streamed).
    pub damage: Option<String>,
    /// The frame window ended before the recording.
    pub stopped_early: bool,
    /// The user stopped the replay (Ctrl-C).
    pub interrupted: bool,
    /// The parts it was streamed in (1: one source).
    pub parts: usize,
}

/// Stream an open recording into `streamer`, through the core's [`Source`] in its announcing
/// mode: before each change of the state (a collision, a sample's synchronisation) the streamer
/// draws every frame before that instant from the state as it stands.
/// `paths` is one recording, or a recording and its continuations in order (`simulate
/// --continue`), streamed as one run ([`Source::open_chain`]). On `jobs` cores (0: all) the
/// run is streamed in parts side by side ([`crate::parts`]), with the same frames and chunks.
pub fn stream(
    paths: &[PathBuf],
    record: RecordMode,
    streamer: &mut Streamer,
    stop: &AtomicBool,
    jobs: usize,
) -> Result<ReplayEnd, ViewError> {
    let with_collisions = record == RecordMode::All;
    if !with_collisions {
        streamer.snapshot_frames_only();
    }
    if let Some(r) = crate::parts::stream(paths, streamer, stop, jobs) {
        return r.map(|(end, parts)| ReplayEnd { parts, ..end });
    }
    stream_one(paths, streamer, stop)
}

/// [`stream`] with one source (decoding on a second thread): the whole run as one span.
fn stream_one(
    paths: &[PathBuf],
    streamer: &mut Streamer,
    stop: &AtomicBool,
) -> Result<ReplayEnd, ViewError> {
    let whole = Span {
        after: f64::NEG_INFINITY,
        through: f64::INFINITY,
        first: true,
        last: true,
    };
    let src = Source::open_chain(paths)?;
    let found = run_span(
        paths,
        src,
        &streamer.renderer,
        whole,
        stop,
        &mut streamer.batcher,
    )?;
    streamer.flush()?;
    Ok(ReplayEnd {
        parts: 1,
        damage: found.met.map(|e| e.to_string()),
        ..found.end
    })
}

/// Which part of a run a span is: its frames and samples lie after `after` and through
/// `through`, and it counts the events from the first change of the state after `after`
/// (`first`: the run's start, where damage before the first snapshot loses nothing); all but
/// the `last` span stop at the first change after `through`, which is the next span's.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Span {
    pub after: f64,
    pub through: f64,
    pub first: bool,
    pub last: bool,
}

/// What a span found: its counts, and the damage it met (its message counted from where its
/// source began reading).
pub(crate) struct Found {
    pub end: ReplayEnd,
    pub met: Option<RecordError>,
}

/// Stream one span of the run from `src` into `out` with a copy of `renderer`: before each
/// change of the state the renderer draws every frame before that instant from the state as
/// it stands. The last span (or one that meets damage) draws through its final instant; the
/// caller sends what `out` holds.
pub(crate) fn run_span(
    paths: &[PathBuf],
    src: Source,
    renderer: &Renderer,
    span: Span,
    stop: &AtomicBool,
    out: &mut impl Out,
) -> Result<Found, ViewError> {
    let mut src = src.announce();
    let mut r = renderer.clone();
    r.limit(span.after, span.through);
    let mut active = span.first;
    let mut f = ReplayEnd::default();
    let mut met: Option<RecordError> = None;
    let mut reached = false;
    while let Some(ev) = src.next_event() {
        if stop.load(Ordering::Relaxed) {
            f.interrupted = true;
            break;
        }
        match ev {
            Err(e @ RecordError::Damaged { .. }) => {
                if span.first && !src.started() {
                    met.get_or_insert(e);
                    continue;
                }
                met = Some(e);
                break;
            }
            Err(e) => return Err(e.into()),
            Ok(Event::Before { time }) => {
                active |= time > span.after;
                if let Some(state) = src.state() {
                    r.emit_until(time, false, state, out)?;
                }
                if !span.last && time > span.through {
                    reached = true;
                    break; // the next span's
                }
                if r.done_before(time) {
                    f.stopped_early = true;
                    break;
                }
            }
            Ok(Event::Collision(c)) => {
                f.end = c.time;
                if active {
                    r.collision(c);
                    f.collisions += 1;
                }
            }
            Ok(Event::Sample {
                time,
                snapshot: true,
                last,
                ..
            }) => {
                if r.done_before(time) {
                    f.stopped_early = true;
                    break;
                }
                // Without collisions, only the snapshot instants can be shown exactly.
                if let Some(state) = src.state() {
                    r.snapshot_frame(time, state, out)?;
                }
                f.end = f.end.max(time);
                if active {
                    f.snapshots += 1;
                    f.complete |= last;
                }
            }
            Ok(Event::Sample { .. } | Event::Probe { .. }) => {}
            Ok(Event::Stats(row)) => {
                if active {
                    r.cycle(*row, out)?;
                }
            }
        }
    }
    let path = || paths.last().cloned().unwrap_or_default();
    if !span.last && !reached && !f.interrupted && met.is_none() {
        return Err(ViewError::Record(RecordError::Inconsistent {
            path: path(),
            why: "a part of the run ended before the next part's cut".into(),
        }));
    }
    if span.last || met.is_some() {
        match src.state() {
            Some(state) => r.emit_until(f.end, true, state, out)?,
            // Damage ends the rebuild (it cannot cross lost messages): what was drawn is sent.
            None if met.is_some() => {}
            None => {
                return Err(ViewError::Record(RecordError::Inconsistent {
                    path: path(),
                    why: "no snapshot in the recording".into(),
                }))
            }
        }
    }
    Ok(Found { end: f, met })
}
