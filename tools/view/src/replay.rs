//! A recording to Rerun: read the MCAP file with the core's reader, rebuild the disks with the
//! core's [`Rebuild`] (its collision rules, its flight law), and hand every event to the
//! [`Streamer`] before applying it.
//!
//! The order of operations is that of [`vibrobox::record::reader::state_at`], so a frame at
//! time t holds exactly what `vibrobox state FILE --at t` prints: the last snapshot at or
//! before t, the collisions after it up to and including t (with the engine's sample
//! synchronisations before each of them), then ballistic flight to t.

use crate::error::ViewError;
use crate::stream::Streamer;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use vibrobox::record::reader::{geometry_of, Rebuild};
use vibrobox::record::{Item, Reader, RecordError, RecordMode};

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
}

/// Stream an open recording into `streamer`.
pub fn stream(
    path: &Path,
    reader: &mut Reader,
    streamer: &mut Streamer,
    stop: &AtomicBool,
) -> Result<ReplayEnd, ViewError> {
    let info = reader.info.clone();
    let (geometry, drive) = geometry_of(&info);
    let lid = info.lid;
    let dt = info.sample_interval;
    let with_collisions = info.record == RecordMode::All;
    if !with_collisions {
        streamer.snapshot_frames_only();
    }
    let inconsistent = |why: String| {
        ViewError::Record(RecordError::Inconsistent {
            path: path.to_path_buf(),
            why,
        })
    };
    let mut out = ReplayEnd::default();
    let mut rebuild: Option<Rebuild> = None;
    let mut next_k: u64 = 0;
    'items: while let Some(item) = reader.next_item() {
        if stop.load(Ordering::Relaxed) {
            out.interrupted = true;
            break;
        }
        let item = match item {
            Ok(i) => i,
            Err(e) => {
                out.damage = Some(e.to_string());
                break;
            }
        };
        match item {
            Item::Snapshot(s) => {
                if s.x.len() != info.count
                    || s.y.len() != info.count
                    || s.vx.len() != info.count
                    || s.vy.len() != info.count
                {
                    return Err(inconsistent(format!(
                        "snapshot {} has {} disks, not {}",
                        s.sample,
                        s.x.len(),
                        info.count
                    )));
                }
                if let Some(rb) = &rebuild {
                    if with_collisions && rb.next_index != s.collisions_before {
                        return Err(inconsistent(format!(
                            "snapshot {} follows collision {} but expects {}",
                            s.sample, rb.next_index, s.collisions_before
                        )));
                    }
                    if with_collisions {
                        streamer.before(s.time, &rb.state)?;
                    }
                }
                if streamer.done_before(s.time) {
                    out.stopped_early = true;
                    break 'items;
                }
                // Without collisions, only the snapshot instants can be shown exactly.
                let rb = Rebuild::from_snapshot(geometry, drive, lid, &s);
                if !with_collisions {
                    streamer.snapshot_frame(s.time, &rb.state)?;
                }
                rebuild = Some(rb);
                next_k = s.sample + 1;
                out.snapshots += 1;
                out.end = s.time;
                if s.is_final == 1 {
                    out.complete = true;
                }
            }
            Item::Collisions(b) => {
                let Some(rb) = rebuild.as_mut() else {
                    return Err(inconsistent("collisions before the first snapshot".into()));
                };
                if b.first_index != rb.next_index {
                    return Err(inconsistent(format!(
                        "batch starts at collision {}, expected {}",
                        b.first_index, rb.next_index
                    )));
                }
                for k in 0..b.len() {
                    let te = b.time[k];
                    streamer.before(te, &rb.state)?;
                    if streamer.done_before(te) {
                        out.stopped_early = true;
                        break 'items;
                    }
                    // The engine synchronised every disk at each sample instant.
                    while (next_k as f64) * dt <= te {
                        rb.synchronise(next_k as f64 * dt);
                        next_k += 1;
                    }
                    let c = rb.apply(&b, k).map_err(&inconsistent)?;
                    streamer.collision(&c);
                    out.collisions += 1;
                    out.end = te;
                }
            }
            Item::Stats(r, _) => streamer.cycle(r)?,
        }
    }
    match &rebuild {
        Some(rb) => streamer.finish(out.end, &rb.state)?,
        None if out.damage.is_some() => {}
        None => return Err(inconsistent("no snapshot in the recording".into())),
    }
    Ok(out)
}
