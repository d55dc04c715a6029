//! The one replay source: a recording turned back into the event stream the engine emitted.
//!
//! [`Source`] owns the rebuild. It reads the file through a [`Reader`] (decompression and
//! decoding on a second thread, one bounded channel ahead), starts from a snapshot, applies
//! every collision with the engine's own rules ([`crate::model::resolve`]), recomputing what
//! format 2 does not store (the impact speed and the restitution), synchronises every disk at
//! each sample instant as the engine did, and checks each later snapshot against the rebuild
//! bit for bit. `inspect`, `analyze`, `state`, the sweep's readers and `vibrobox-view` all read
//! through it: [`replay`] feeds a [`Sink`], [`state_at`] seeks to the keyframe before an
//! instant and stops there, and the view pulls [`Event`]s itself.

use super::reader::Reader;
use super::schema::{
    CheckpointRecord, CollisionBatch, Snapshot, CHECKPOINT_END, CHECKPOINT_START, COLLISIONS_V1,
    KIND_GUARDED,
};
use super::{Item, RecordError, RecordMode, RunInfo};
use crate::math::Vec2;
use crate::model::drive::Drive;
use crate::model::event::{Collision, CollisionKind, Sample, WALL};
use crate::model::resolve::{collide_disk_disk, collide_disk_wall, Contact};
use crate::model::restitution::{Law, Numerics, Restitution};
use crate::model::state::{Disk, Geometry, State};
use crate::sink::{Flow, Sink};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver};
use std::thread::JoinHandle;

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
    /// The restitution law, for the collisions whose restitution format 2 recomputes.
    pub law: Law,
    pub next_index: u64,
    /// The latest instant the rebuild has reached (a collision applied, or every disk
    /// synchronised): the next collision cannot be earlier.
    pub time: f64,
}

/// How far from contact a recorded collision may find its disks, in diameters: the engine's
/// contact times are roots of a quadratic in doubles, so a contact is exact to round-off (at
/// most 8.1·10⁻¹³ d over nine scenes: dilute, dense, collapsing with the guard acting 14 M
/// times, a 1 m box, gravity, periodic; `schemas/collisions.md`); a time that is not the
/// contact's (another tool's file) puts the disks apart by its error times their speed.
pub const CONTACT_SLACK: f64 = 1e-6;

impl Rebuild {
    /// Start from a snapshot.
    pub fn from_snapshot(
        geometry: Geometry,
        drive: Option<Drive>,
        lid: Option<f64>,
        law: Law,
        s: &Snapshot,
    ) -> Rebuild {
        let disks = (0..s.x.len())
            .map(|k| Disk {
                pos: Vec2::new(s.x[k], s.y[k]),
                vel: Vec2::new(s.vx[k], s.vy[k]),
                t: s.time,
            })
            .collect();
        Rebuild::with_disks(
            geometry,
            drive,
            lid,
            law,
            disks,
            s.collisions_before,
            s.time,
        )
    }

    /// Start from a checkpoint's public state (`schemas/checkpoint.md`): every disk at its own
    /// local time, as the engine held it.
    pub fn from_checkpoint(
        geometry: Geometry,
        drive: Option<Drive>,
        lid: Option<f64>,
        law: Law,
        c: &CheckpointRecord,
    ) -> Rebuild {
        let disks = (0..c.len())
            .map(|k| Disk {
                pos: Vec2::new(c.x[k], c.y[k]),
                vel: Vec2::new(c.vx[k], c.vy[k]),
                t: c.t[k],
            })
            .collect();
        Rebuild::with_disks(geometry, drive, lid, law, disks, c.next_index, c.time)
    }

    /// The rebuild of `disks` at `time`, the next collision being number `next_index`.
    fn with_disks(
        geometry: Geometry,
        drive: Option<Drive>,
        lid: Option<f64>,
        law: Law,
        disks: Vec<Disk>,
        next_index: u64,
        time: f64,
    ) -> Rebuild {
        Rebuild {
            state: State { geometry, disks },
            mass: geometry.mass,
            drive,
            lid: lid.unwrap_or(f64::NAN),
            law,
            next_index,
            time,
        }
    }

    /// Apply collision `k` of a batch with the engine's own rules and return the event as the
    /// engine reported it. The rule for other readers is in `schemas/collisions.md`: the impact
    /// speed is the engine's own expression of the rebuilt states at the contact (`−(v_i −
    /// v_j)·n` between disks, `v_y` on the lid, `v_w − v_y` on the piston), and the restitution
    /// the law's value there (1 when the collapse guard acted). Format 1 stored both; they are
    /// then taken from the file. The batch's times must have been checked first, once for the
    /// batch ([`Source`] does, before it applies any): finite, in order from [`Rebuild::time`],
    /// no later than the run's end. The contact itself is checked here.
    #[inline]
    pub fn apply(&mut self, b: &CollisionBatch, k: usize) -> Result<Collision, String> {
        let mut c = Collision::default();
        self.apply_into(b, k, &mut c)?;
        Ok(c)
    }

    /// [`Rebuild::apply`] writing the event into `out` (a reader's hot loop: the event is
    /// built in place, not moved; on an error `out` is unchanged).
    #[inline]
    pub fn apply_into(
        &mut self,
        b: &CollisionBatch,
        k: usize,
        out: &mut Collision,
    ) -> Result<(), String> {
        let t = b.time[k];
        let kind_byte = b.kind[k];
        let guarded = kind_byte & KIND_GUARDED != 0;
        let (i, j) = (b.i[k] as usize, b.j[k]);
        let n_disks = self.state.len();
        let pair = kind_byte & !KIND_GUARDED == 0;
        if i >= n_disks || (pair && j as usize >= n_disks) || (pair && j as usize == i) {
            return Err(format!(
                "collision {} names disk {} or {} of {n_disks}",
                b.first_index + k as u64,
                i,
                j
            ));
        }
        let stored = b.version == COLLISIONS_V1;
        let law = self.law;
        let restitution = |w: f64| {
            if stored {
                b.restitution[k]
            } else if guarded {
                1.0
            } else {
                law.coefficient(w)
            }
        };
        let m = self.mass;
        let index = b.first_index + k as u64;
        let contact = |j: u32, r: f64| Contact {
            index,
            time: t,
            i: i as u32,
            j,
            restitution: r,
            guarded,
            mass: m,
        };
        match kind_byte & !KIND_GUARDED {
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
                let dist = d.norm();
                let sigma = self.state.geometry.diameter;
                let slack = contact_slack(t, (vi - vj).norm(), sigma);
                off_contact(index, (dist - sigma) / sigma, slack, || {
                    format!("disks {i} and {j}")
                })?;
                let n = d / dist;
                // The engine's expression (`Engine::collide_disks`), on the same bits.
                let gn = if stored {
                    -b.impact_speed[k]
                } else {
                    (vi - vj).dot(&n)
                };
                let r = restitution(-gn);
                *out = collide_disk_disk(contact(j as u32, r), pi, vi, pj, vj, n, gn);
                self.state.disks[i].vel = out.vel_i;
                self.state.disks[j].vel = out.vel_j;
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
                let sigma = self.state.geometry.diameter;
                let gap = if kind == CollisionKind::Lid {
                    wall_y - (p.y + 0.5 * sigma)
                } else {
                    p.y - 0.5 * sigma - wall_y
                };
                let slack = contact_slack(t, v.y.abs() + wall_v.abs(), sigma);
                off_contact(index, gap / sigma, slack, || {
                    format!("disk {i} and the {kind:?}").to_lowercase()
                })?;
                // The engine's normal approach speed: lid, w = v_y; piston, w = v_wall − v_y.
                let w = if stored {
                    b.impact_speed[k]
                } else if kind == CollisionKind::Lid {
                    v.y
                } else {
                    wall_v - v.y
                };
                let r = restitution(w);
                *out = collide_disk_wall(contact(WALL, r), kind, p, v, w, wall_y, wall_v);
                self.state.disks[i].vel = out.vel_i;
            }
            other => return Err(format!("collision {index} has unknown kind {other}")),
        }
        self.next_index = index + 1;
        self.time = t;
        Ok(())
    }

    /// Bring every disk to `t` (the engine's synchronisation at a sample).
    pub fn synchronise(&mut self, t: f64) {
        for i in 0..self.state.len() {
            self.state.advance(i, t);
        }
        self.time = self.time.max(t);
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

/// Why a batch's times cannot be this run's, if they cannot: they are finite, in order from
/// `from` (the instant the rebuild has reached) and no later than the run's `end`.
fn batch_fault(b: &CollisionBatch, from: f64, end: f64) -> Option<String> {
    let (mut last, limit) = (from, end * (1.0 + 1e-12));
    let bad = b.time.iter().position(|&t| {
        let ok = t >= last && t <= limit;
        last = t;
        !ok
    })?;
    let t = b.time[bad];
    let why = if !t.is_finite() {
        "not a time".to_string()
    } else if t > limit {
        format!(
            "after the run's end at t = {} s",
            crate::model::scene::num(end)
        )
    } else {
        let before = if bad == 0 { from } else { b.time[bad - 1] };
        format!(
            "out of order, before the event at t = {} s",
            crate::model::scene::num(before)
        )
    };
    Some(format!(
        "collision {} at t = {} s: {why}",
        b.first_index + bad as u64,
        crate::model::scene::num(t)
    ))
}

/// The bound on a contact's gap, in diameters: [`CONTACT_SLACK`], plus what rounding the
/// contact time to a double can add late in a long run (an ulp of t, 1.1·10⁻¹⁶·t, times the
/// approach speed; 10⁻¹⁵ is nine ulps): at the paper's speeds that term reaches 10⁻⁶ d only
/// after about 10⁷ s, but the scene limits allow such runs.
#[inline]
fn contact_slack(t: f64, speed: f64, sigma: f64) -> f64 {
    CONTACT_SLACK + 1e-15 * t.abs() * speed / sigma
}

/// A collision whose disks are not in contact at its time (`gap`: the distance from contact,
/// in diameters; NaN for a wall the box lacks) is not this engine's.
#[inline]
fn off_contact(
    index: u64,
    gap: f64,
    slack: f64,
    what: impl FnOnce() -> String,
) -> Result<(), String> {
    if gap.abs() <= slack {
        return Ok(());
    }
    Err(format!(
        "collision {index}: {} are {} diameters from contact at its time",
        what(),
        crate::model::scene::num(gap)
    ))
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

/// One event of a replay. After each, [`Source::state`] is the rebuilt state.
#[derive(Debug, Clone, PartialEq)]
pub enum Event<'a> {
    /// A collision, as the engine reported it (held by the source until the next event); the
    /// state holds its outcome.
    Collision(&'a Collision),
    /// A sample instant `index·Δt` (or, with `last`, the end of the run): every disk has been
    /// brought to `time`, as the engine did. `snapshot` when the file stored this sample (and
    /// the rebuild was checked against it, or, for the first, started from it).
    Sample {
        index: u64,
        time: f64,
        snapshot: bool,
        last: bool,
    },
    /// One of the instants asked for with [`Source::probes`]: the state after every collision
    /// before `time`, its disks not brought to `time`.
    Probe { time: f64 },
    /// With [`Source::announce`]: the state is about to change at `time` (a collision, a
    /// sample's synchronisation, or a check against a snapshot); until then it holds every
    /// event before `time`, so any instant before `time` is the state's ballistic flight, as
    /// [`state_at`] rebuilds it.
    Before { time: f64 },
    /// A `/stats` message (one per drive cycle).
    Stats(Box<super::cycle::CycleRecord>),
}

/// The snapshot being reached: the samples before it are emitted first.
struct Pending {
    snapshot: Box<Snapshot>,
    /// True once the rebuild has reached it (checked or started from it).
    reached: bool,
    /// True when the rebuild was checked against it (not started from it).
    checked: bool,
}

/// A recording read back as the engine's event stream (see the module's documentation).
pub struct Source {
    path: PathBuf,
    /// The `/run` message.
    pub info: RunInfo,
    geometry: Geometry,
    drive: Option<Drive>,
    lid: Option<f64>,
    law: Law,
    dt: f64,
    /// The run's end (its scene's duration): no event is later (beyond round-off).
    end: f64,
    with_collisions: bool,
    rx: Option<Receiver<Result<Item, RecordError>>>,
    thread: Option<JoinHandle<()>>,
    /// The reader, when decoding on this thread.
    inline: Option<Box<Feed>>,
    /// The rebuild started from the file's start checkpoint (a continuation's start), not
    /// from a snapshot.
    from_checkpoint: bool,
    rebuild: Option<Rebuild>,
    /// The collision last applied (an [`Event::Collision`] lends it; built in place).
    last: Collision,
    batch: Option<CollisionBatch>,
    at: usize,
    pending: Option<Pending>,
    /// The next sample the engine emitted (samples fall at k·Δt).
    next_k: u64,
    probes: Vec<f64>,
    next_probe: usize,
    /// No event after this instant is applied (see [`Source::stop_after`]).
    horizon: f64,
    passed: bool,
    /// Time of the snapshot the current rebuild started from.
    origin: f64,
    seen_damage: bool,
    /// Opened at a chunk in the middle of the file.
    seeked: bool,
    /// Emit [`Event::Before`] before each change of the state, and whether it was emitted for
    /// the next one.
    announce: bool,
    announced: bool,
    /// A replay of the whole run: unless seeked, the first snapshot must be the run's first
    /// sample; if damage took that one, the stream ends there, with no events.
    whole_run: bool,
    /// A snapshot that differs from the rebuild ends the stream with an error, unless the
    /// caller only reports them ([`Source::report_mismatches`]).
    tolerate_mismatches: bool,
    ended: bool,
    summary: Replay,
}

impl Source {
    /// Open a recording at its start.
    pub fn open(path: &Path) -> Result<Source, RecordError> {
        Source::from_reader(Reader::open(path)?)
    }

    /// Open a recording at the last keyframe before `t` (s), found in the MCAP chunk index:
    /// every instant from `t` on is then rebuilt as from the file's start, bit for bit. A file
    /// without a usable index (cut short, or its summary damaged) is read from the start.
    pub fn open_before(path: &Path, t: f64) -> Result<Source, RecordError> {
        Source::open_before_with(path, t, true)
    }

    /// [`Source::open_before`] decoding on the caller's thread (for work already spread over
    /// every core, such as segments of a recording replayed side by side).
    pub fn open_before_inline(path: &Path, t: f64) -> Result<Source, RecordError> {
        Source::open_before_with(path, t, false)
    }

    /// Open a run (a recording and its continuations, [`Source::open_chain`]) at the keyframe
    /// opening the chunk at byte `at` of its first file (from the chunk index; `None`: the
    /// file's start), decoding on the caller's thread (one part of a run replayed side by
    /// side, [`super::parts`]).
    pub(super) fn open_chain_at(paths: &[PathBuf], at: Option<u64>) -> Result<Source, RecordError> {
        let mut feed = Feed::chain(paths)?;
        if let Some(at) = at {
            feed.reader.seek_chunk(at)?;
        }
        let mut src = Source::with_feed(feed, false)?;
        src.seeked = at.is_some();
        Ok(src)
    }

    fn open_before_with(path: &Path, t: f64, threaded: bool) -> Result<Source, RecordError> {
        let mut reader = Reader::open(path)?;
        let at = keyframe_before(&reader, t);
        if let Some(at) = at {
            reader.seek_chunk(at)?;
        }
        let mut src = Source::with_feed(reader, threaded)?;
        // Collisions before the first snapshot of the chunk belong to an earlier keyframe.
        src.seeked = at.is_some();
        Ok(src)
    }

    /// Read from an open reader (whose `/run` has been read), decoding on a second thread.
    pub fn from_reader(reader: Reader) -> Result<Source, RecordError> {
        Source::with_feed(reader, true)
    }

    /// [`Source::from_reader`] decoding on the caller's thread (for work already spread over
    /// every core).
    pub fn from_reader_inline(reader: Reader) -> Result<Source, RecordError> {
        Source::with_feed(reader, false)
    }

    /// Open a run recorded in several files, a recording and its continuations in order
    /// (`simulate --continue`), as one run: the event stream is the one a single run to the
    /// last file's end would give, bit for bit. Each file after the first must continue the
    /// one before: its `/run` says so, its scene is the same but for the run's length, and its
    /// start checkpoint is the previous file's end checkpoint, byte for byte (checked as the
    /// files are read). A file on its own is `open`.
    pub fn open_chain(paths: &[PathBuf]) -> Result<Source, RecordError> {
        Source::with_feed(Feed::chain(paths)?, true)
    }

    /// [`Source::open_chain`] decoding on the caller's thread (one core).
    pub fn open_chain_inline(paths: &[PathBuf]) -> Result<Source, RecordError> {
        Source::with_feed(Feed::chain(paths)?, false)
    }

    /// The items of a run recorded in several files, as [`Source::open_chain`] reads them
    /// (each file after the first checked to continue the one before), without a rebuild.
    pub fn chain_feed(paths: &[PathBuf]) -> Result<Feed, RecordError> {
        Feed::chain(paths)
    }

    fn with_feed(reader: impl Into<Feed>, threaded: bool) -> Result<Source, RecordError> {
        let mut reader: Feed = reader.into();
        let info = reader.info.clone();
        let path = reader.path.clone();
        let (geometry, drive) = geometry_of(&info);
        // Format 2 recomputes every restitution from the scene's law: without the scene there
        // is no rebuild (format 1 stored the restitutions, so its scene is only a description).
        let (restitution, end) = match info.scene() {
            Ok(s) => (s.restitution, s.duration),
            Err(_) if info.format_version < 2 => (Restitution::Elastic, f64::INFINITY),
            Err(e) => {
                return Err(RecordError::Inconsistent {
                    path,
                    why: format!("the recorded scene does not read back: {e}"),
                })
            }
        };
        // And with the numerics it was written with (format 1 stored every restitution).
        let numerics = match info.numerics() {
            Ok(n) => n,
            Err(_) if info.format_version < 2 => Numerics::default(),
            Err(why) => return Err(RecordError::Inconsistent { path, why }),
        };
        let law = Law {
            restitution,
            numerics,
        };
        let (mut rx, mut thread, mut inline) = (None, None, None);
        if threaded {
            let (tx, r) = sync_channel::<Result<Item, RecordError>>(32);
            rx = Some(r);
            thread = std::thread::Builder::new()
                .name("vibrobox-reader".into())
                .spawn(move || {
                    while let Some(item) = reader.next_item() {
                        if tx.send(item).is_err() {
                            break;
                        }
                    }
                })
                .ok();
        } else {
            inline = Some(Box::new(reader));
        }
        Ok(Source {
            path,
            geometry,
            drive,
            lid: info.lid,
            law,
            dt: info.sample_interval,
            end,
            with_collisions: info.record == RecordMode::All,
            info,
            rx,
            thread,
            inline,
            from_checkpoint: false,
            rebuild: None,
            last: Collision::default(),
            batch: None,
            at: 0,
            pending: None,
            next_k: 0,
            probes: Vec::new(),
            next_probe: 0,
            horizon: f64::INFINITY,
            passed: false,
            origin: f64::NAN,
            seen_damage: false,
            seeked: false,
            announce: false,
            announced: false,
            whole_run: false,
            tolerate_mismatches: false,
            ended: false,
            summary: Replay::default(),
        })
    }

    /// Also stop at each of these instants (sorted, s) with an [`Event::Probe`].
    pub fn probes(mut self, probes: &[f64]) -> Source {
        self.probes = probes.to_vec();
        self
    }

    /// Emit an [`Event::Before`] before each change of the state (for a viewer that draws
    /// frames between events).
    pub fn announce(mut self) -> Source {
        self.announce = true;
        self
    }

    /// True when `t` is past the horizon ([`Source::stop_after`]): the stream then ends.
    fn beyond(&mut self, t: f64) -> bool {
        if t > self.horizon {
            self.passed = true;
            self.ended = true;
        }
        self.ended
    }

    /// True (once) when an [`Event::Before`] is due before the next change of the state.
    fn due(&mut self) -> bool {
        if self.announce && !self.announced {
            self.announced = true;
            return true;
        }
        self.announced = false;
        false
    }

    /// Require the whole run: a stream whose first snapshot is not sample 0 (damage took the
    /// start) ends before it, with no events.
    pub fn whole_run(mut self) -> Source {
        self.whole_run = true;
        self
    }

    /// Report a snapshot that differs from the rebuild in [`Replay::mismatches`] and go on
    /// from it (what `inspect` does), instead of ending with an error.
    pub fn report_mismatches(mut self) -> Source {
        self.tolerate_mismatches = true;
        self
    }

    /// Apply nothing after `t`: the stream ends before the first event later than `t`.
    pub fn stop_after(mut self, t: f64) -> Source {
        self.horizon = t;
        self
    }

    /// The rebuilt state (empty before the first snapshot).
    pub fn state(&self) -> Option<&State> {
        self.rebuild.as_ref().map(|r| &r.state)
    }

    /// The rebuild, once started.
    pub fn rebuild(&self) -> Option<&Rebuild> {
        self.rebuild.as_ref()
    }

    /// The rebuild, taken out of the source.
    pub fn into_rebuild(mut self) -> Option<Rebuild> {
        self.rebuild.take()
    }

    /// Piston position and velocity, and drive phase, at `t` (vibrated boxes).
    pub fn drive_at(&self, t: f64) -> (Option<(f64, f64)>, Option<f64>) {
        (
            self.drive.map(|d| d.state(t)),
            self.drive.map(|d| d.phase(t)),
        )
    }

    /// The sample record of the current state at `t`, for a sink.
    pub fn sample(&self, index: u64, t: f64) -> Option<Sample<'_>> {
        let (piston, phase) = self.drive_at(t);
        Some(Sample {
            index,
            time: t,
            state: self.state()?,
            piston,
            phase,
        })
    }

    /// Counts so far: collisions, snapshots checked, damage.
    pub fn summary(&self) -> &Replay {
        &self.summary
    }

    /// True once a snapshot (or a continuation's start checkpoint) started the rebuild.
    pub fn started(&self) -> bool {
        self.summary.snapshots > 0 || self.pending.is_some() || self.from_checkpoint
    }

    /// True when the stream ended at the horizon (an event after it exists).
    pub fn passed(&self) -> bool {
        self.passed
    }

    /// Time of the snapshot the current rebuild started from (s).
    pub fn origin(&self) -> f64 {
        self.origin
    }

    fn inconsistent(&mut self, mut why: String) -> Option<Result<Event<'static>, RecordError>> {
        self.ended = true;
        // After a snapshot that differed (reported, not fatal: `inspect`), what breaks next
        // is most likely its consequence: say so.
        if let Some((sample, n)) = self.summary.mismatches.first() {
            why += &format!(
                " (after snapshot {sample} disagreed with the rebuild of the collisions before it, {n} disks)"
            );
        }
        Some(Err(RecordError::Inconsistent {
            path: self.path.clone(),
            why,
        }))
    }

    /// The next event; `None` at the end. Damage is an `Err`, after which the stream goes on
    /// from the next intact snapshot (callers that need every event stop at the first `Err`
    /// after [`Source::started`]); an inconsistent file is an `Err` that ends the stream.
    pub fn next_event(&mut self) -> Option<Result<Event<'_>, RecordError>> {
        loop {
            if self.ended {
                return None;
            }
            if self.pending.is_some() {
                return self.reach_snapshot();
            }
            if let Some(b) = &self.batch {
                if self.at < b.len() {
                    let te = b.time[self.at];
                    if self.next_probe < self.probes.len() && self.probes[self.next_probe] < te {
                        let time = self.probes[self.next_probe];
                        self.next_probe += 1;
                        return Some(Ok(Event::Probe { time }));
                    }
                    let ts = self.next_k as f64 * self.dt;
                    if ts <= te {
                        return self.sample_step(ts);
                    }
                    if self.beyond(te) {
                        return None;
                    }
                    if self.due() {
                        return Some(Ok(Event::Before { time: te }));
                    }
                    let b = self.batch.as_ref().expect("checked above");
                    let rb = self
                        .rebuild
                        .as_mut()
                        .expect("a batch is applied to a rebuild");
                    if let Err(why) = rb.apply_into(b, self.at, &mut self.last) {
                        return self.inconsistent(why);
                    }
                    self.at += 1;
                    self.summary.collisions += 1;
                    return Some(Ok(Event::Collision(&self.last)));
                }
                self.batch = None;
            }
            let next = match self.inline.as_mut() {
                Some(reader) => reader.next_item(),
                None => self.rx.as_ref().and_then(|rx| rx.recv().ok()),
            };
            let item = match next {
                Some(item) => item,
                None => {
                    self.ended = true;
                    return None;
                }
            };
            let item = match item {
                Ok(item) => item,
                Err(e) => {
                    self.summary.damage.get_or_insert_with(|| e.to_string());
                    // The rebuild cannot cross lost messages: it starts again at the next
                    // snapshot. Damage outside the messages (an attachment, the footer) costs
                    // nothing.
                    if e.loses_messages() {
                        self.seen_damage = true;
                        self.rebuild = None;
                        self.batch = None;
                    }
                    return Some(Err(e));
                }
            };
            if self.summary.complete && !matches!(item, Item::Stats(..)) {
                // A snapshot marked final that is not the run's last (issue 32's generator).
                return self.inconsistent("a message after the run's final snapshot".into());
            }
            match item {
                Item::Snapshot(s) => {
                    if s.x.len() != self.info.count {
                        return self.inconsistent(format!(
                            "snapshot {} has {} disks, not {}",
                            s.sample,
                            s.x.len(),
                            self.info.count
                        ));
                    }
                    // Every number of a snapshot is checked against the run before it is
                    // used (a file another tool wrote has valid CRCs and any contents): its
                    // sample falls at its time (a regular sample at k·Δt, the final one at
                    // the run's end, after sample k − 1), and every disk lies in the box with
                    // a finite velocity (issue 32, rows 1 and 3: a `sample` of 2⁶³ made the
                    // replay loop over that many samples; NaN positions reached `state`).
                    if let Some(why) = self.snapshot_fault(&s) {
                        return self.inconsistent(why);
                    }
                    if self.rebuild.is_none() && self.beyond(s.time) {
                        return None;
                    }
                    if let Some(rb) = &self.rebuild {
                        // Snapshots come in the order of their samples, after the rebuild's
                        // last event (a chunk repeated or swapped in a file without an index).
                        if s.sample < self.next_k || s.time < rb.time {
                            return self.inconsistent(format!(
                                "snapshot {} at t = {} s comes after sample {} at t = {} s: out of order",
                                s.sample,
                                crate::model::scene::num(s.time),
                                self.next_k.saturating_sub(1),
                                crate::model::scene::num(rb.time)
                            ));
                        }
                        if self.with_collisions && rb.next_index != s.collisions_before {
                            return self.inconsistent(format!(
                                "snapshot {} follows collision {} but expects {}",
                                s.sample, rb.next_index, s.collisions_before
                            ));
                        }
                    }
                    self.pending = Some(Pending {
                        snapshot: s,
                        reached: false,
                        checked: false,
                    });
                }
                Item::Collisions(b) => {
                    self.summary.collision_messages += 1;
                    let Some(rb) = &self.rebuild else {
                        if self.seen_damage || self.seeked || !self.with_collisions {
                            continue; // after damage: wait for the next snapshot
                        }
                        return self.inconsistent("collisions before the first snapshot".into());
                    };
                    if b.first_index != rb.next_index {
                        let why = format!(
                            "batch starts at collision {}, expected {}",
                            b.first_index, rb.next_index
                        );
                        return self.inconsistent(why);
                    }
                    // Every time is checked before any is used: the samples up to a collision
                    // are emitted before it, so one at +inf (or 1e300) would emit samples
                    // forever (issue 32: a foreign file hung `analyze`).
                    if let Some(why) = batch_fault(&b, rb.time, self.end) {
                        return self.inconsistent(why);
                    }
                    self.batch = Some(b);
                    self.at = 0;
                }
                Item::Stats(v, _) => {
                    self.summary.stats += 1;
                    return Some(Ok(Event::Stats(Box::new(v))));
                }
                // The end checkpoint is for a continuation (`Feed` links files with it).
                Item::Checkpoint(c) if c.role == CHECKPOINT_END => continue,
                Item::Checkpoint(c) => {
                    if self.rebuild.is_some() || self.summary.snapshots > 0 || self.seeked {
                        return self.inconsistent(format!(
                            "a start checkpoint (t = {} s) after the file's start",
                            crate::model::scene::num(c.time)
                        ));
                    }
                    if let Some(why) = self.checkpoint_fault(&c) {
                        return self.inconsistent(why);
                    }
                    if self.beyond(c.time) {
                        return None;
                    }
                    self.rebuild = Some(Rebuild::from_checkpoint(
                        self.geometry,
                        self.drive,
                        self.lid,
                        self.law,
                        &c,
                    ));
                    self.from_checkpoint = true;
                    self.origin = c.time;
                    // A run that ended at its end (a whole number of cycles) had its last
                    // sample there, or an ulp before it (k·Δt and the run's length are
                    // rounded apart), with no collision after it: every disk is at that
                    // sample. On its own, the continuation's stream starts with that sample
                    // again (the analysis of this file then measures from its start); read
                    // after the run it continues, the checkpoint is dropped and the sample
                    // comes once.
                    let ts = c.next_sample.saturating_sub(1) as f64 * self.dt;
                    let at_sample = c.next_sample > 0
                        && ts <= c.time
                        && c.t.iter().all(|t| t.to_bits() == ts.to_bits());
                    self.next_k = c.next_sample - u64::from(at_sample);
                    // Instants before the file's start are not in it.
                    while self.next_probe < self.probes.len()
                        && self.probes[self.next_probe] < c.time
                    {
                        self.next_probe += 1;
                    }
                    self.summary.start = c.time;
                    self.summary.end = c.time;
                }
            }
        }
    }

    /// Why a start checkpoint cannot be this run's, if it cannot: the run's disk count, a
    /// time in the run, and every disk in the box with finite values at a local time no later
    /// than the checkpoint's.
    fn checkpoint_fault(&self, c: &CheckpointRecord) -> Option<String> {
        if c.len() != self.info.count {
            return Some(format!(
                "the start checkpoint has {} disks, not {}",
                c.len(),
                self.info.count
            ));
        }
        let t = c.time;
        if !(t.is_finite() && t >= 0.0 && t <= self.end * (1.0 + 1e-12)) {
            return Some(format!(
                "the start checkpoint's time {} s is not in the run",
                crate::model::scene::num(t)
            ));
        }
        (0..c.len())
            .find(|&i| {
                !(self.in_box(c.x[i], c.y[i], c.vx[i], c.vy[i])
                    && c.t[i].is_finite()
                    && c.t[i] <= t)
            })
            .map(|i| {
                format!(
                    "the start checkpoint's disk {i} at ({}, {}) m with velocity ({}, {}) m/s at t = {} s is not a disk in the box",
                    crate::model::scene::num(c.x[i]),
                    crate::model::scene::num(c.y[i]),
                    crate::model::scene::num(c.vx[i]),
                    crate::model::scene::num(c.vy[i]),
                    crate::model::scene::num(c.t[i])
                )
            })
    }

    /// Emit the samples before the pending snapshot, then check the rebuild against it (or
    /// start from it), then the probes up to it, then the snapshot's own sample.
    fn reach_snapshot(&mut self) -> Option<Result<Event<'static>, RecordError>> {
        let mut p = self.pending.take().expect("called with a pending snapshot");
        let last = p.snapshot.is_final == 1;
        if !p.reached {
            let (time, sample) = (p.snapshot.time, p.snapshot.sample);
            if self.with_collisions && self.rebuild.is_some() {
                let last_k = (time / self.dt * (1.0 + 1e-12)).floor() as u64;
                let below = if last { last_k + 1 } else { sample };
                if self.next_k < below {
                    let ev = self.sample_step(self.next_k as f64 * self.dt);
                    if ev.is_some() {
                        self.pending = Some(p);
                    }
                    return ev;
                }
                if self.beyond(time) {
                    return None;
                }
                if self.due() {
                    self.pending = Some(p);
                    return Some(Ok(Event::Before { time }));
                }
                let rb = self.rebuild.as_mut().expect("continuing");
                rb.synchronise(time);
                let bad = rb.compare(&p.snapshot);
                self.summary.verified += 1;
                p.checked = true;
                if bad > 0 {
                    self.summary.mismatches.push((sample, bad));
                    // A keyframe is the rebuild's check: one that disagrees (by one ulp of
                    // one disk) means the collisions before it are not this run's, or the
                    // file was not written by this program's numerics. The measurement
                    // must not go on as if nothing happened (issue 32, row 3).
                    if !self.tolerate_mismatches {
                        let why = format!(
                            "snapshot {sample} at t = {} s disagrees with the rebuild of the collisions before it ({bad} of {} disks differ); `vibrobox inspect` lists every snapshot that differs",
                            crate::model::scene::num(time),
                            p.snapshot.x.len()
                        );
                        return self.inconsistent(why);
                    }
                    self.start_from(&p.snapshot);
                }
                // Checked or reset, the state is now this snapshot's, bit for bit.
                self.origin = time;
            } else {
                if self.beyond(time) {
                    return None;
                }
                if self.whole_run
                    && !self.seeked
                    && !self.from_checkpoint
                    && self.summary.snapshots == 0
                    && sample != 0
                {
                    if !self.seen_damage {
                        // No damage took the start: chunks dropped or out of order in a file
                        // without an index to say so (issue 32, row 7).
                        let why = format!(
                            "the first snapshot is sample {sample} at t = {} s, not the run's start: the file's first chunks are missing or out of order",
                            crate::model::scene::num(time)
                        );
                        return self.inconsistent(why);
                    }
                    self.ended = true;
                    return None;
                }
                self.start_from(&p.snapshot);
                if self.summary.snapshots == 0 {
                    self.summary.start = time;
                }
            }
            p.reached = true;
            self.summary.snapshots += 1;
            self.summary.end = time;
        }
        let (time, index) = (p.snapshot.time, p.snapshot.sample);
        while self.next_probe < self.probes.len() && self.probes[self.next_probe] <= time {
            let probe = self.probes[self.next_probe];
            self.next_probe += 1;
            if probe >= self.summary.start {
                self.pending = Some(p);
                return Some(Ok(Event::Probe { time: probe }));
            }
        }
        if last {
            self.summary.complete = true;
        } else {
            self.next_k = index + 1;
        }
        Some(Ok(Event::Sample {
            index,
            time,
            snapshot: true,
            last,
        }))
    }

    /// The next sample instant `ts = next_k·Δt`, due before the next collision or snapshot:
    /// the stream ends there if it is past the horizon; else it is announced (with
    /// [`Source::announce`]), then every disk is brought to it and its sample emitted.
    fn sample_step(&mut self, ts: f64) -> Option<Result<Event<'static>, RecordError>> {
        if self.beyond(ts) {
            return None;
        }
        if self.due() {
            return Some(Ok(Event::Before { time: ts }));
        }
        self.rebuild
            .as_mut()
            .expect("samples are synchronised on a rebuild")
            .synchronise(ts);
        self.next_k += 1;
        Some(Ok(Event::Sample {
            index: self.next_k - 1,
            time: ts,
            snapshot: false,
            last: false,
        }))
    }

    /// A disk at (x, y) with velocity (vx, vy) can be one of this box: finite, and no more
    /// than a diameter outside it (positions sit a little outside by round-off at a wall;
    /// the piston's lowest point bounds a vibrated box below). Snapshots and start
    /// checkpoints are held to it.
    fn in_box(&self, x: f64, y: f64, vx: f64, vy: f64) -> bool {
        let (w, g) = (self.geometry.width, &self.geometry);
        let (y0, y1) = match (g.periodic_height, self.lid, self.info.amplitude) {
            (Some(h), _, _) => (0.0, h),
            (None, Some(lid), Some(a)) => (-a, lid),
            _ => (f64::NEG_INFINITY, f64::INFINITY),
        };
        let d = g.diameter;
        let inside = x >= -d && x <= w + d && y >= y0 - d && y <= y1 + d;
        inside && vx.is_finite() && vy.is_finite()
    }

    /// Why a snapshot cannot be this run's, if it cannot (see `next_event`).
    fn snapshot_fault(&self, s: &Snapshot) -> Option<String> {
        let (k, t, dt) = (s.sample as f64, s.time, self.dt);
        let slack = 1e-9 * dt.max(t.abs() * 1e-3);
        let in_time = if !(t.is_finite() && t >= 0.0 && t <= self.end * (1.0 + 1e-12)) {
            false
        } else if s.is_final == 1 {
            // The end comes after the last regular sample (index sample − 1) and no later
            // than the next one.
            (k - 1.0) * dt <= t + slack && t <= k * dt + slack
        } else {
            (k * dt - t).abs() <= slack
        };
        if !in_time {
            return Some(format!(
                "snapshot {} at t = {} s: a sample {} falls at t = {} s (Δt = {} s)",
                s.sample,
                crate::model::scene::num(t),
                if s.is_final == 1 {
                    "before the end"
                } else {
                    "numbered so"
                },
                crate::model::scene::num(k * dt),
                crate::model::scene::num(dt)
            ));
        }
        // The piston's fields are the drive's at the snapshot's time, bit for bit (NaN in a
        // periodic box): the reader computes them itself, and refuses a file that says else.
        let (piston, phase) = self.drive_at(t);
        let bits = |a: f64, b: Option<f64>| a.to_bits() == b.unwrap_or(f64::NAN).to_bits();
        if !(bits(s.piston_y, piston.map(|p| p.0))
            && bits(s.piston_v, piston.map(|p| p.1))
            && bits(s.phase, phase))
        {
            return Some(format!(
                "snapshot {} at t = {} s: the piston at y = {} m, v = {} m/s, phase {} is not the drive's",
                s.sample,
                crate::model::scene::num(t),
                crate::model::scene::num(s.piston_y),
                crate::model::scene::num(s.piston_v),
                crate::model::scene::num(s.phase)
            ));
        }
        for i in 0..s.x.len() {
            let (x, y, vx, vy) = (s.x[i], s.y[i], s.vx[i], s.vy[i]);
            if !self.in_box(x, y, vx, vy) {
                return Some(format!(
                    "snapshot {}: disk {i} at ({}, {}) m with velocity ({}, {}) m/s is not a disk in the box",
                    s.sample,
                    crate::model::scene::num(x),
                    crate::model::scene::num(y),
                    crate::model::scene::num(vx),
                    crate::model::scene::num(vy)
                ));
            }
        }
        None
    }

    /// Start the rebuild from a snapshot.
    fn start_from(&mut self, s: &Snapshot) {
        self.rebuild = Some(Rebuild::from_snapshot(
            self.geometry,
            self.drive,
            self.lid,
            self.law,
            s,
        ));
        self.origin = s.time;
    }
}

impl Drop for Source {
    fn drop(&mut self) {
        self.rx = None; // the reader thread stops at its next send
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The files a [`Source`] reads, as one stream of items: one recording, or a run and its
/// continuations ([`Source::open_chain`]). Between two files it drops the first one's end
/// (its final snapshot and end checkpoint: a run that had gone on has neither), and checks
/// that the next file starts with that checkpoint, byte for byte but its role.
pub struct Feed {
    reader: Reader,
    rest: std::collections::VecDeque<Reader>,
    /// `/run` of the last file: the whole run's scene and end.
    info: RunInfo,
    /// The first file's path.
    path: PathBuf,
    /// The current file's end checkpoint, held for the next file's start.
    held: Option<Box<CheckpointRecord>>,
    /// The previous file's end checkpoint, which the current file must start with.
    expect: Option<Box<CheckpointRecord>>,
    failed: bool,
}

impl From<Reader> for Feed {
    fn from(reader: Reader) -> Feed {
        Feed {
            info: reader.info.clone(),
            path: reader.path().to_path_buf(),
            reader,
            rest: Default::default(),
            held: None,
            expect: None,
            failed: false,
        }
    }
}

/// Why the recording `b` cannot continue `a`, if it cannot, from their `/run` messages.
fn link_fault(a: &Reader, b: &Reader) -> Option<String> {
    let name = |r: &Reader| r.path().display().to_string();
    let Some(c) = &b.info.continues else {
        return Some(format!(
            "{} is not a continuation (its /run has no `continues`): only files written by `vibrobox simulate --continue` follow another",
            name(b)
        ));
    };
    let (Ok(sa), Ok(mut sb)) = (a.info.scene(), b.info.scene()) else {
        return Some("a recorded scene does not read back".into());
    };
    sb.duration = sa.duration;
    if sa != sb || a.info.record != b.info.record {
        return Some(format!(
            "{} is not a continuation of {}: their scenes differ in more than the run's length",
            name(b),
            name(a)
        ));
    }
    if a.info.restitution_numerics != b.info.restitution_numerics {
        return Some(format!(
            "{} is not a continuation of {}: its restitution numerics are {}, those of {} {}",
            name(b),
            name(a),
            b.info.restitution_numerics,
            name(a),
            a.info.restitution_numerics
        ));
    }
    let end = a.info.scene().map_or(f64::INFINITY, |s| s.duration);
    if !(c.time <= end * (1.0 + 1e-12)) {
        return Some(format!(
            "{} continues a run at t = {} s, after the end of {} (t = {} s)",
            name(b),
            crate::model::scene::num(c.time),
            name(a),
            crate::model::scene::num(end)
        ));
    }
    None
}

impl Feed {
    /// The files in order, each after the first checked to continue the one before (their
    /// `/run`; the checkpoints are compared as they are read).
    pub fn chain(paths: &[PathBuf]) -> Result<Feed, RecordError> {
        let mut readers = paths
            .iter()
            .map(|p| Reader::open(p))
            .collect::<Result<std::collections::VecDeque<Reader>, _>>()?;
        let Some(first) = readers.pop_front() else {
            return Err(RecordError::NotARecording {
                path: PathBuf::new(),
                why: "no file given".into(),
            });
        };
        let mut before = &first;
        for r in &readers {
            if let Some(why) = link_fault(before, r) {
                return Err(RecordError::Inconsistent {
                    path: r.path().to_path_buf(),
                    why,
                });
            }
            before = r;
        }
        let mut feed = Feed::from(first);
        if let Some(last) = readers.back() {
            feed.info = last.info.clone();
        }
        feed.rest = readers;
        Ok(feed)
    }

    fn broken(&mut self, path: PathBuf, why: String) -> Option<Result<Item, RecordError>> {
        self.failed = true;
        Some(Err(RecordError::Inconsistent { path, why }))
    }

    /// The next item of the run.
    pub fn next_item(&mut self) -> Option<Result<Item, RecordError>> {
        loop {
            if self.failed {
                return None;
            }
            let item = match self.reader.next_item() {
                Some(item) => item,
                None => {
                    let next = self.rest.pop_front()?;
                    let Some(end) = self.held.take() else {
                        let why = format!(
                            "it has no end checkpoint (a killed run, or a file cut short), so {} cannot continue it",
                            next.path().display()
                        );
                        let path = self.reader.path().to_path_buf();
                        return self.broken(path, why);
                    };
                    self.reader = next;
                    self.expect = Some(end);
                    continue;
                }
            };
            let more = !self.rest.is_empty();
            match item {
                Ok(Item::Checkpoint(c)) if c.role == CHECKPOINT_END && more => {
                    self.held = Some(c);
                }
                Ok(Item::Snapshot(s)) if s.is_final == 1 && more => {}
                Ok(Item::Checkpoint(c)) if c.role == CHECKPOINT_START && self.expect.is_some() => {
                    let mut end = self.expect.take().expect("checked");
                    end.role = CHECKPOINT_START;
                    if !same_bits(&end, &c) {
                        let why = "its start checkpoint is not the end checkpoint of the file before it: it does not continue that file".to_string();
                        let path = self.reader.path().to_path_buf();
                        return self.broken(path, why);
                    }
                }
                Ok(other) if self.expect.is_some() => {
                    let _ = other;
                    let why = "it does not start with a checkpoint, so it cannot continue the file before it".to_string();
                    let path = self.reader.path().to_path_buf();
                    return self.broken(path, why);
                }
                Err(e) => {
                    // The link cannot be checked across damage; the damage is reported and
                    // the replay starts again at the next snapshot.
                    self.expect = None;
                    return Some(Err(e));
                }
                other => return Some(other),
            }
        }
    }
}

/// Two checkpoint records with the same bits (`==` on floats would take −0 for +0).
fn same_bits(a: &CheckpointRecord, b: &CheckpointRecord) -> bool {
    match (super::schema::encode(a), super::schema::encode(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// The chunk offset of the last keyframe before `t`, from the file's chunk index: the last
/// chunk that holds a snapshot and whose first message is earlier than `t` (strictly, so that
/// a snapshot rounded to the same nanosecond as `t` but later than it is never the start).
/// `None` when the file has no usable index.
pub fn keyframe_before(reader: &Reader, t: f64) -> Option<u64> {
    let snapshots = reader.channel_id("/snapshots")?;
    let index = reader.chunk_index()?;
    let ns = super::writer::to_ns(t);
    index
        .iter()
        .filter(|c| c.channels.contains(&snapshots) && c.start_ns < ns)
        .map(|c| c.offset)
        .next_back()
}

/// Replay a recording into `sink`: every collision as the engine reported it and every sample
/// (the final one as `end`). Each snapshot after the first is first rebuilt from its predecessor
/// and the collisions in between and compared bit for bit. A damaged file is replayed up to the
/// damage, which the returned [`Replay`] describes.
pub fn replay<S: Sink>(path: &Path, sink: &mut S) -> Result<Replay, RecordError> {
    replay_path(path, &[], sink)
}

/// [`replay`], also handing `sink.probe` the exact state at each of `probes` (sorted times,
/// s): the state after every collision before that instant, disks not synchronised.
pub fn replay_path<S: Sink>(
    path: &Path,
    probes: &[f64],
    sink: &mut S,
) -> Result<Replay, RecordError> {
    replay_source(Source::open(path)?.probes(probes).whole_run(), sink)
}

/// Collisions by kind, and those the collapse guard made elastic: what `inspect` counts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Tally {
    pub disk_disk: u64,
    pub disk_lid: u64,
    pub disk_piston: u64,
    pub guarded: u64,
}

impl Tally {
    fn add(&mut self, o: &Tally) {
        self.disk_disk += o.disk_disk;
        self.disk_lid += o.disk_lid;
        self.disk_piston += o.disk_piston;
        self.guarded += o.guarded;
    }
}

/// Counts merge by addition, at any instant.
impl crate::sink::Merge for Tally {
    fn cut(&self, t: f64) -> Option<f64> {
        Some(t)
    }

    fn merge(&mut self, later: Tally) {
        self.add(&later);
    }
}

impl Sink for Tally {
    #[inline]
    fn collision(&mut self, c: &Collision) -> Flow {
        match c.kind {
            CollisionKind::Disk => self.disk_disk += 1,
            CollisionKind::Lid => self.disk_lid += 1,
            CollisionKind::Piston => self.disk_piston += 1,
        }
        self.guarded += c.guarded as u64;
        Flow::Continue
    }
}

/// Rebuild every collision and sample of a recording and check every snapshot against the
/// rebuild, bit for bit (what `inspect` does), counting the collisions by kind. A complete
/// format-2 file is cut at its keyframes and the parts rebuilt on every core
/// ([`super::parts`]): each starts from a keyframe, which the part before checks, so the
/// counts are those of one [`Source`]. Any other file, or one with damage or a snapshot that
/// differs, is read by one [`Source`] that reports the differences and goes on.
pub fn check(path: &Path) -> Result<(Replay, Tally), RecordError> {
    check_on(path, 0)
}

/// [`check`] on `jobs` cores (0: all; 1: one, decoding on this thread too).
pub fn check_on(path: &Path, jobs: usize) -> Result<(Replay, Tally), RecordError> {
    let jobs = super::parts::resolve_jobs(jobs);
    let paths = [path.to_path_buf()];
    if jobs > 1 {
        if let Some((r, tally, _)) = super::parts::in_parts(&paths, &[], jobs, &Tally::default) {
            return Ok((r, tally));
        }
    }
    let mut tally = Tally::default();
    let src = super::parts::one_source(&paths, jobs)?;
    let r = replay_source(src.whole_run().report_mismatches(), &mut tally)?;
    Ok((r, tally))
}

impl Source {
    /// The next event handed to `sink` (a collision, a sample, the run's end, a probe; the
    /// other events are the source's own), and whether the sink asks to go on; `None` at the
    /// end. The errors are [`Source::next_event`]'s, and the sink's failure at the end.
    pub fn feed<S: Sink>(&mut self, sink: &mut S) -> Option<Result<Flow, RecordError>> {
        let ev = match self.next_event()? {
            Ok(ev) => ev,
            Err(e) => return Some(Err(e)),
        };
        Some(Ok(match ev {
            Event::Collision(c) => sink.collision(c),
            Event::Before { .. } | Event::Stats(_) => Flow::Continue,
            Event::Probe { time } => {
                if let Some(s) = self.sample(u64::MAX, time) {
                    sink.probe(&s);
                }
                Flow::Continue
            }
            Event::Sample {
                index, time, last, ..
            } => {
                let s = self.sample(index, time).expect("a sample has a state");
                if last {
                    if let Err(e) = sink.end(&s) {
                        return Some(Err(e.into()));
                    }
                    Flow::Continue
                } else {
                    sink.sample(&s)
                }
            }
        }))
    }
}

/// Drive `sink` from a source, stopping at the first damage after the rebuild started.
pub fn replay_source<S: Sink>(mut src: Source, sink: &mut S) -> Result<Replay, RecordError> {
    while let Some(step) = src.feed(sink) {
        let flow = match step {
            // Before the first snapshot the rebuild has not started, so damage there (the
            // first chunk, holding `/run` only) loses nothing: reported, read past.
            Err(RecordError::Damaged { .. }) => {
                if !src.started() {
                    continue;
                }
                break;
            }
            Err(e) => return Err(e),
            Ok(flow) => flow,
        };
        if flow == Flow::Stop {
            let mut out = src.summary().clone();
            out.stopped = true;
            return Ok(out);
        }
    }
    Ok(src.summary().clone())
}

/// Every disk at time `t`: the last keyframe before `t` (found in the chunk index), the
/// samples and collisions after it up to `t`, then ballistic flight to `t`. Also returns the
/// time of the snapshot it started from. Damage before `t` costs nothing when an intact
/// snapshot lies between it and `t`; otherwise the damage is the error.
pub fn state_at(path: &Path, t: f64) -> Result<(State, f64), RecordError> {
    match state_from(Source::open_before(path, t)?, path, t) {
        // A format-1 chunk may begin before its first snapshot, which may then be later
        // than `t`: read from the start instead.
        Err(RecordError::Inconsistent { .. }) => state_from(Source::open(path)?, path, t),
        r => r,
    }
}

/// [`state_at`] in a run recorded in several files, a recording and its continuations in
/// order (`simulate --continue`): rebuilt from the last file that starts at or before `t`
/// (each file is checked to continue the one before).
pub fn state_at_run(paths: &[PathBuf], t: f64) -> Result<(State, f64), RecordError> {
    let feed = Feed::chain(paths)?;
    let mut pick = 0;
    let readers = std::iter::once(&feed.reader).chain(feed.rest.iter());
    for (k, r) in readers.enumerate().skip(1) {
        match &r.info.continues {
            Some(c) if c.time <= t => pick = k,
            _ => break,
        }
    }
    drop(feed);
    state_at(&paths[pick], t)
}

fn state_from(src: Source, path: &Path, t: f64) -> Result<(State, f64), RecordError> {
    let mut src = src.stop_after(t);
    let mut damage: Option<RecordError> = None;
    // The latest instant the recording covers: if no event past `t` was seen, `t` may lie
    // beyond the recording, where the flights would run through the walls.
    let mut last = f64::NEG_INFINITY;
    while let Some(ev) = src.next_event() {
        match ev {
            Ok(Event::Collision(c)) => last = last.max(c.time),
            Ok(Event::Sample { time, .. }) => last = last.max(time),
            Ok(Event::Probe { .. } | Event::Before { .. } | Event::Stats(_)) => {}
            Err(e @ RecordError::Damaged { .. }) => damage = Some(e),
            Err(e) => return Err(e),
        }
    }
    let passed = src.passed();
    let from = src.origin();
    let mut rb = match (src.into_rebuild(), damage) {
        (Some(rb), _) => rb,
        // `t` falls in (or after) a damaged part, with no intact snapshot between it and `t`.
        (None, Some(e)) => return Err(e),
        (None, None) => {
            return Err(RecordError::Inconsistent {
                path: path.into(),
                why: format!("no snapshot at or before t = {t} s"),
            })
        }
    };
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
