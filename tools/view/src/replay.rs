//! A recording to Rerun: the core's replay [`Source`] rebuilds the disks (its collision rules,
//! its flight law) and announces each change of the state, and the [`Streamer`] draws the
//! frames before it.
//!
//! The order of operations is that of [`vibrobox::record::state_at`], so a frame at time t
//! holds what `vibrobox state FILE --at t` prints: the keyframe before t, the samples and
//! collisions after it up to t, then ballistic flight to t.

use crate::error::ViewError;
use crate::stream::Streamer;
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
    stream_one(paths, with_collisions, streamer, stop)
}

/// [`stream`] with one source.
fn stream_one(
    paths: &[PathBuf],
    with_collisions: bool,
    streamer: &mut Streamer,
    stop: &AtomicBool,
) -> Result<ReplayEnd, ViewError> {
    let path = paths.last().map_or_else(PathBuf::new, |p| p.clone());
    let mut src = Source::open_chain(paths)?.announce();
    let mut out = ReplayEnd {
        parts: 1,
        ..ReplayEnd::default()
    };
    while let Some(ev) = src.next_event() {
        if stop.load(Ordering::Relaxed) {
            out.interrupted = true;
            break;
        }
        match ev {
            Err(e @ RecordError::Damaged { .. }) => {
                if !src.started() {
                    out.damage.get_or_insert(e.to_string());
                    continue;
                }
                out.damage = Some(e.to_string());
                break;
            }
            Err(e) => return Err(e.into()),
            Ok(Event::Before { time }) => {
                if let Some(state) = src.state() {
                    streamer.before(time, state)?;
                }
                if streamer.done_before(time) {
                    out.stopped_early = true;
                    break;
                }
            }
            Ok(Event::Collision(c)) => {
                streamer.collision(c);
                out.collisions += 1;
                out.end = c.time;
            }
            Ok(Event::Sample {
                time,
                snapshot: true,
                last,
                ..
            }) => {
                if streamer.done_before(time) {
                    out.stopped_early = true;
                    break;
                }
                // Without collisions, only the snapshot instants can be shown exactly.
                if !with_collisions {
                    if let Some(state) = src.state() {
                        streamer.snapshot_frame(time, state)?;
                    }
                }
                out.snapshots += 1;
                out.end = out.end.max(time);
                out.complete |= last;
            }
            Ok(Event::Sample { .. } | Event::Probe { .. }) => {}
            Ok(Event::Stats(r)) => streamer.cycle(*r)?,
        }
    }
    match src.state() {
        Some(state) => streamer.finish(out.end, state)?,
        // Damage ends the rebuild (it cannot cross lost messages): what was drawn is sent.
        None if out.damage.is_some() => streamer.flush()?,
        None => {
            return Err(ViewError::Record(RecordError::Inconsistent {
                path,
                why: "no snapshot in the recording".into(),
            }))
        }
    }
    Ok(out)
}
