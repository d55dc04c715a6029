//! Reading recordings back: a linear reader that recovers every complete chunk of a damaged
//! file and says where it broke, and [`replay`], which turns a recording into the event stream
//! the engine emitted (collisions and samples), rebuilding every disk without the engine.

use super::schema::{self, CollisionBatch, Snapshot, KIND_GUARDED};
use super::{RecordError, RecordMode, RunInfo, MESSAGE_ENCODING};
use crate::math::Vec2;
use crate::model::drive::Drive;
use crate::model::event::{Collision, CollisionKind, Sample, WALL};
use crate::model::resolve::{collide_disk_disk, collide_disk_wall, Contact};
use crate::model::scene::Scene;
use crate::model::state::{Disk, Geometry, State};
use crate::sink::{Flow, Sink};
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Largest MCAP record the reader accepts, so that a corrupted length never makes it allocate
/// more than this.
const RECORD_LIMIT: u64 = 256 << 20;

/// The record-length limit for a file of `size` bytes. Not the file's size: a message inside a
/// compressed chunk can be longer than the whole file (a collision batch of 7 000 collisions,
/// 223 kB, in an interrupted sweep point's 219 kB file), and such a file is not damaged.
fn record_limit(size: u64) -> usize {
    RECORD_LIMIT.min(size.max(64 << 20)) as usize
}

/// One decoded message.
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    Collisions(CollisionBatch),
    Snapshot(Box<Snapshot>),
    /// A `/stats` message (JSON) and its log time (ns).
    Stats(serde_json::Value, u64),
}

struct Counting<R> {
    inner: R,
    count: Arc<AtomicU64>,
}

impl<R: Read> Read for Counting<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.count.fetch_add(n as u64, Ordering::Relaxed);
        Ok(n)
    }
}

/// A linear reader over a recording.
pub struct Reader {
    path: PathBuf,
    size: u64,
    inner: mcap::io::MessageReader<Counting<BufReader<std::fs::File>>>,
    consumed: Arc<AtomicU64>,
    /// The `/run` message.
    pub info: RunInfo,
    messages: u64,
    done: bool,
}

impl Reader {
    /// Open a recording and read its `/run` message.
    pub fn open(path: &Path) -> Result<Reader, RecordError> {
        let file = std::fs::File::open(path).map_err(|e| RecordError::io(path, e))?;
        let size = file.metadata().map(|m| m.len()).unwrap_or(0);
        let consumed = Arc::new(AtomicU64::new(0));
        let options = mcap::sans_io::LinearReaderOptions::default()
            .with_record_length_limit(record_limit(size))
            .with_validate_chunk_crcs(true);
        let inner = mcap::io::MessageReader::new_with_options(
            Counting {
                inner: BufReader::with_capacity(1 << 20, file),
                count: consumed.clone(),
            },
            options,
        );
        let mut r = Reader {
            path: path.into(),
            size,
            inner,
            consumed,
            info: RunInfo::new(&Scene::default(), RecordMode::All),
            messages: 0,
            done: false,
        };
        let not = |why: String| RecordError::NotARecording {
            path: path.into(),
            why,
        };
        match r.inner.next() {
            Some(Ok(m)) if m.channel.topic == "/run" => {
                r.messages = 1;
                r.info = serde_json::from_slice(&m.data)
                    .map_err(|e| not(format!("bad /run message: {e}")))?;
                if r.info.format != "vibrobox-recording" {
                    return Err(not(format!("format {:?}", r.info.format)));
                }
            }
            Some(Ok(m)) => {
                return Err(not(format!(
                    "first message is on {}, not /run",
                    m.channel.topic
                )))
            }
            Some(Err(e)) => return Err(not(e.to_string())),
            None => return Err(not("no messages".into())),
        }
        Ok(r)
    }

    /// File size in bytes.
    pub fn size(&self) -> u64 {
        self.size
    }

    /// Messages read so far (including `/run`).
    pub fn messages(&self) -> u64 {
        self.messages
    }

    fn damaged(&self, why: String) -> RecordError {
        RecordError::Damaged {
            path: self.path.clone(),
            offset: self.consumed.load(Ordering::Relaxed).min(self.size),
            size: self.size,
            messages: self.messages,
            why,
        }
    }

    /// The next message, decoded; `None` at the end; an error (once) where the file is damaged.
    pub fn next_item(&mut self) -> Option<Result<Item, RecordError>> {
        if self.done {
            return None;
        }
        loop {
            let m = match self.inner.next() {
                None => {
                    self.done = true;
                    return None;
                }
                Some(Err(e)) => {
                    self.done = true;
                    return Some(Err(self.damaged(e.to_string())));
                }
                Some(Ok(m)) => m,
            };
            self.messages += 1;
            let topic = m.channel.topic.as_str();
            let binary = m.channel.message_encoding == MESSAGE_ENCODING;
            let item = match topic {
                "/collisions" if binary => schema::decode_collisions(&m.data).map(Item::Collisions),
                "/snapshots" if binary => {
                    schema::decode_snapshot(&m.data).map(|s| Item::Snapshot(Box::new(s)))
                }
                "/stats" => match serde_json::from_slice(&m.data) {
                    Ok(v) => Ok(Item::Stats(v, m.log_time)),
                    Err(e) => Err(schema::CodecError::Decode {
                        what: "stats",
                        why: e.to_string(),
                    }),
                },
                _ => continue, // unknown channels are skipped: files may gain channels
            };
            return Some(match item {
                Ok(i) => Ok(i),
                Err(e) => {
                    self.done = true;
                    Err(self.damaged(e.to_string()))
                }
            });
        }
    }
}

/// What a replay found.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Replay {
    pub collisions: u64,
    pub collision_messages: u64,
    pub snapshots: u64,
    pub stats: u64,
    /// Snapshots rebuilt from their predecessor and the collisions between, compared bit for bit.
    pub verified: u64,
    /// Snapshots whose rebuild differed (sample number, disks that differed).
    pub mismatches: Vec<(u64, usize)>,
    /// First and last snapshot time (s).
    pub start: f64,
    pub end: f64,
    /// True when the final (end-of-run) snapshot was read.
    pub complete: bool,
    /// Where the file broke, if it did (everything before was replayed).
    pub damage: Option<String>,
    /// True when a sink stopped the replay.
    pub stopped: bool,
}

/// The replay state: disks rebuilt from snapshots and collisions.
pub struct Rebuild {
    pub state: State,
    pub mass: f64,
    pub drive: Option<Drive>,
    pub lid: f64,
    pub next_index: u64,
}

impl Rebuild {
    /// Start from a snapshot.
    pub fn from_snapshot(
        geometry: Geometry,
        drive: Option<Drive>,
        lid: Option<f64>,
        s: &Snapshot,
    ) -> Rebuild {
        let disks = (0..s.x.len())
            .map(|k| Disk {
                pos: Vec2::new(s.x[k], s.y[k]),
                vel: Vec2::new(s.vx[k], s.vy[k]),
                t: s.time,
            })
            .collect();
        Rebuild {
            state: State { geometry, disks },
            mass: geometry.mass,
            drive,
            lid: lid.unwrap_or(f64::NAN),
            next_index: s.collisions_before,
        }
    }

    /// Apply collision `k` of a batch with the engine's own rules ([`crate::model::resolve`]; the
    /// layout and rule for other readers are in `schemas/collisions.md`), and return the event
    /// as the engine reported it.
    pub fn apply(&mut self, b: &CollisionBatch, k: usize) -> Result<Collision, String> {
        let t = b.time[k];
        let kind_byte = b.kind[k];
        let guarded = kind_byte & KIND_GUARDED != 0;
        let (i, j) = (b.i[k] as usize, b.j[k]);
        let n_disks = self.state.len();
        if i >= n_disks || (j != WALL && j as usize >= n_disks) {
            return Err(format!(
                "collision {} names disk {} or {} of {n_disks}",
                b.first_index + k as u64,
                i,
                j
            ));
        }
        let w = b.impact_speed[k];
        let r = b.restitution[k];
        let m = self.mass;
        let index = b.first_index + k as u64;
        let contact = |j: u32| Contact {
            index,
            time: t,
            i: i as u32,
            j,
            restitution: r,
            guarded,
            mass: m,
        };
        let c = match kind_byte & !KIND_GUARDED {
            0 => {
                let j = j as usize;
                self.state.advance(i, t);
                self.state.advance(j, t);
                let Disk {
                    pos: pi, vel: vi, ..
                } = self.state.disks[i];
                let Disk {
                    pos: pj, vel: vj, ..
                } = self.state.disks[j];
                let d = self.state.geometry.separation(pi, pj);
                let n = d / d.norm();
                let gn = -w;
                let c = collide_disk_disk(contact(j as u32), pi, vi, pj, vj, n, gn);
                self.state.disks[i].vel = c.vel_i;
                self.state.disks[j].vel = c.vel_j;
                c
            }
            kind @ (1 | 2) => {
                self.state.advance(i, t);
                let Disk { pos: p, vel: v, .. } = self.state.disks[i];
                let (kind, wall_y, wall_v) = if kind == 1 {
                    (CollisionKind::Lid, self.lid, 0.0)
                } else {
                    let (y, vw) = self.drive.map(|d| d.state(t)).unwrap_or((0.0, 0.0));
                    (CollisionKind::Piston, y, vw)
                };
                let c = collide_disk_wall(contact(WALL), kind, p, v, w, wall_y, wall_v);
                self.state.disks[i].vel = c.vel_i;
                c
            }
            other => return Err(format!("collision {index} has unknown kind {other}")),
        };
        self.next_index = index + 1;
        Ok(c)
    }

    /// Bring every disk to `t` (the engine's synchronisation at a sample).
    pub fn synchronise(&mut self, t: f64) {
        for i in 0..self.state.len() {
            self.state.advance(i, t);
        }
    }

    /// Number of disks whose position or velocity differs, bit for bit, from the snapshot.
    pub fn compare(&self, s: &Snapshot) -> usize {
        (0..self.state.len())
            .filter(|&k| {
                let d = &self.state.disks[k];
                d.pos.x.to_bits() != s.x[k].to_bits()
                    || d.pos.y.to_bits() != s.y[k].to_bits()
                    || d.vel.x.to_bits() != s.vx[k].to_bits()
                    || d.vel.y.to_bits() != s.vy[k].to_bits()
                    || d.t.to_bits() != s.time.to_bits()
            })
            .count()
    }
}

/// The geometry and drive a recording was made with.
pub fn geometry_of(info: &RunInfo) -> (Geometry, Option<Drive>) {
    let geometry = Geometry {
        width: info.width,
        periodic_height: info.periodic_height,
        diameter: info.diameter,
        mass: info.mass,
        gravity: info.gravity,
    };
    let drive = match (info.amplitude, info.frequency) {
        (Some(amplitude), Some(frequency)) => Some(Drive {
            amplitude,
            frequency,
        }),
        _ => None,
    };
    (geometry, drive)
}

/// Replay a recording into `sink`: every collision as the engine reported it and every
/// snapshot as a sample (the final one as `end`). Each snapshot after the first is first rebuilt
/// from its predecessor and the collisions in between and compared bit for bit. A damaged file
/// is replayed up to the damage, which the returned [`Replay`] describes.
pub fn replay<S: Sink>(path: &Path, sink: &mut S) -> Result<Replay, RecordError> {
    let mut reader = Reader::open(path)?;
    replay_reader(&mut reader, sink)
}

/// [`replay`] on an open reader.
pub fn replay_reader<S: Sink>(reader: &mut Reader, sink: &mut S) -> Result<Replay, RecordError> {
    replay_with_probes(reader, &[], sink)
}

/// [`replay_reader`], also handing `sink.probe` the exact state at each of `probes` (sorted
/// times, s): the state after every collision before that instant, disks not synchronised.
pub fn replay_with_probes<S: Sink>(
    reader: &mut Reader,
    probes: &[f64],
    sink: &mut S,
) -> Result<Replay, RecordError> {
    let (geometry, drive) = geometry_of(&reader.info);
    let mut next_probe = 0usize;
    let probe = |rb: &Rebuild, t: f64, sink: &mut S| {
        let s = Sample {
            index: u64::MAX,
            time: t,
            state: &rb.state,
            piston: drive.map(|d| d.state(t)),
            phase: drive.map(|d| d.phase(t)),
        };
        sink.probe(&s);
    };
    let lid = reader.info.lid;
    let dt = reader.info.sample_interval;
    let with_collisions = reader.info.record == RecordMode::All;
    let mut out = Replay::default();
    let mut rebuild: Option<Rebuild> = None;
    // The next sample the engine emitted (samples fall at k·Δt; the engine synchronised every
    // disk at each, so the replay does the same at the same instants, snapshot or not).
    let mut next_k: u64 = 0;
    let path = reader.path.clone();
    let inconsistent = |why: String| RecordError::Inconsistent {
        path: path.clone(),
        why,
    };
    let emit = |rb: &Rebuild, k: u64, t: f64, sink: &mut S| -> Flow {
        let sample = Sample {
            index: k,
            time: t,
            state: &rb.state,
            piston: drive.map(|d| d.state(t)),
            phase: drive.map(|d| d.phase(t)),
        };
        sink.sample(&sample)
    };
    // Emit the samples without a snapshot up to (and including) time `upto`, or those with
    // index < `below`.
    macro_rules! catch_up {
        ($rb:expr, $cond:expr) => {{
            let mut stop = false;
            while with_collisions {
                let k = next_k;
                let t = k as f64 * dt;
                if !$cond(k, t) {
                    break;
                }
                $rb.synchronise(t);
                next_k += 1;
                if emit($rb, k, t, sink) == Flow::Stop {
                    stop = true;
                    break;
                }
            }
            stop
        }};
    }
    // Decompression and decoding run on a second thread, one bounded channel ahead of the
    // rebuild (the two take about the same time, so the replay runs nearly twice as fast).
    let info_count = reader.info.count;
    std::thread::scope(|scope| -> Result<Replay, RecordError> {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Result<Item, RecordError>>(32);
        let producer = &mut *reader;
        scope.spawn(move || {
            while let Some(item) = producer.next_item() {
                if tx.send(item).is_err() {
                    break;
                }
            }
        });
        for item in rx.iter() {
            let item = match item {
                Ok(i) => i,
                Err(e) => {
                    out.damage = Some(e.to_string());
                    break;
                }
            };
            match item {
                Item::Snapshot(s) => {
                    if s.x.len() != info_count {
                        return Err(inconsistent(format!(
                            "snapshot {} has {} disks, not {}",
                            s.sample,
                            s.x.len(),
                            info_count
                        )));
                    }
                    let last_k = (s.time / dt * (1.0 + 1e-12)).floor() as u64;
                    match &mut rebuild {
                        Some(rb) if with_collisions => {
                            if rb.next_index != s.collisions_before {
                                return Err(inconsistent(format!(
                                    "snapshot {} follows collision {} but expects {}",
                                    s.sample, rb.next_index, s.collisions_before
                                )));
                            }
                            let below = if s.is_final == 1 {
                                last_k + 1
                            } else {
                                s.sample
                            };
                            if catch_up!(rb, |k: u64, _t: f64| k < below) {
                                out.stopped = true;
                                break;
                            }
                            rb.synchronise(s.time);
                            let bad = rb.compare(&s);
                            out.verified += 1;
                            if bad > 0 {
                                out.mismatches.push((s.sample, bad));
                                *rb = Rebuild::from_snapshot(geometry, drive, lid, &s);
                            }
                        }
                        _ => {
                            rebuild = Some(Rebuild::from_snapshot(geometry, drive, lid, &s));
                            if out.snapshots == 0 {
                                out.start = s.time;
                            }
                        }
                    }
                    out.snapshots += 1;
                    out.end = s.time;
                    let rb = rebuild.as_ref().expect("set above");
                    while next_probe < probes.len() && probes[next_probe] <= s.time {
                        if probes[next_probe] >= out.start {
                            probe(rb, probes[next_probe], sink);
                        }
                        next_probe += 1;
                    }
                    if s.is_final == 1 {
                        out.complete = true;
                        let sample = Sample {
                            index: s.sample,
                            time: s.time,
                            state: &rb.state,
                            piston: drive.map(|d| d.state(s.time)),
                            phase: drive.map(|d| d.phase(s.time)),
                        };
                        sink.end(&sample)?;
                    } else {
                        next_k = s.sample + 1;
                        if emit(rb, s.sample, s.time, sink) == Flow::Stop {
                            out.stopped = true;
                            break;
                        }
                    }
                }
                Item::Collisions(b) => {
                    out.collision_messages += 1;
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
                        while next_probe < probes.len() && probes[next_probe] < te {
                            probe(rb, probes[next_probe], sink);
                            next_probe += 1;
                        }
                        if catch_up!(rb, |_k: u64, t: f64| t <= te) {
                            out.stopped = true;
                            return Ok(out);
                        }
                        let c = rb.apply(&b, k).map_err(inconsistent)?;
                        out.collisions += 1;
                        if sink.collision(&c) == Flow::Stop {
                            out.stopped = true;
                            return Ok(out);
                        }
                    }
                }
                Item::Stats(..) => out.stats += 1,
            }
        }
        Ok(out)
    })
}

/// Every disk at time `t`: the last snapshot at or before `t`, the collisions after it up to
/// `t`, then ballistic flight to `t`. Also returns the time of the snapshot it started from.
pub fn state_at(path: &Path, t: f64) -> Result<(State, f64), RecordError> {
    let mut reader = Reader::open(path)?;
    let (geometry, drive) = geometry_of(&reader.info);
    let lid = reader.info.lid;
    let mut rebuild: Option<Rebuild> = None;
    let mut from = f64::NAN;
    let dt = reader.info.sample_interval;
    let mut next_k: u64 = 0;
    let inconsistent = |why: String| RecordError::Inconsistent {
        path: path.into(),
        why,
    };
    // The latest instant the recording covers, and whether an event past `t` was seen: if
    // not, `t` may lie beyond the recording, where the flights would run through the walls.
    let mut last = f64::NEG_INFINITY;
    let mut passed = false;
    'outer: while let Some(item) = reader.next_item() {
        match item? {
            Item::Snapshot(s) => {
                if s.time > t {
                    passed = true;
                    break;
                }
                last = last.max(s.time);
                rebuild = Some(Rebuild::from_snapshot(geometry, drive, lid, &s));
                from = s.time;
                next_k = s.sample + 1;
            }
            Item::Collisions(b) => {
                if let Some(rb) = rebuild.as_mut() {
                    for k in 0..b.len() {
                        let te = b.time[k];
                        if te > t {
                            passed = true;
                            break 'outer;
                        }
                        last = last.max(te);
                        // The engine synchronised every disk at each sample instant.
                        while (next_k as f64) * dt <= te {
                            rb.synchronise(next_k as f64 * dt);
                            next_k += 1;
                        }
                        rb.apply(&b, k).map_err(inconsistent)?;
                    }
                }
            }
            Item::Stats(..) => {}
        }
    }
    let mut rb =
        rebuild.ok_or_else(|| inconsistent(format!("no snapshot at or before t = {t} s")))?;
    if !passed && t > last {
        return Err(RecordError::PastTheEnd {
            path: path.into(),
            at: t,
            end: last,
        });
    }
    rb.synchronise(t);
    Ok((rb.state, from))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The case that made a complete file read as damaged: an interrupted sweep point of
    /// 219 445 bytes whose first chunk holds a 222 973-byte collision batch (the Python `mcap`
    /// reader read it whole). A limit at the file's size refused that record.
    #[test]
    fn a_message_may_be_longer_than_its_compressed_file() {
        assert!(record_limit(219_445) >= 222_973);
        assert_eq!(record_limit(u64::MAX), RECORD_LIMIT as usize);
    }
}
