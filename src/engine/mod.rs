//! The event-driven core. **No I/O**: it yields physical events and samples to a [`Sink`].
//!
//! Method (the habits of Smallenburg's EDMD and DynamO):
//! - local particle times ([`State`]); nothing sweeps all particles per event;
//! - one pending event per particle (its earliest prediction) in a calendar queue
//!   ([`queue::EventQueue`]) with a total order (time, id);
//! - stale predictions detected by collision counters: a prediction remembers its partner's
//!   counter, and a mismatch when it pops means "recompute", never "delete";
//! - every popped collision is re-checked (the pair must be approaching) before it runs;
//! - cell lists periodic in x; cell crossings move a disk between lists and never touch its
//!   state, so the physical event sequence does not depend on the grid;
//! - predictions are pure functions of each disk's *flight origin* (its state just after its
//!   last collision; made from the later of the two origin times, clamped to `now`), so they do
//!   not depend on when they were made. The public [`State`] is also advanced at every sample
//!   (the canonical update a replay repeats), which re-rounds positions; predicting from that
//!   state made a prediction's last bits depend on whether it was made before or after a
//!   sample, and so on the neighbour search (found by the all-pairs differential test). Flight
//!   origins are never touched by samples;
//! - a disk–disk collision is reported with the lower id first, whichever disk held the event;
//! - disk–piston contacts are roots of quadratics, solved piece by parabola piece
//!   ([`crate::model::drive`]); all roots use [`first_contact`];
//! - memory, which decides the speed once N outgrows the caches: disks are renumbered in cell
//!   order from time to time, so a block's disks are adjacent in memory
//!   (`Engine::renumber`); the big arrays sit on transparent huge pages ([`huge`]); and
//!   from `PREFETCH_MIN_DISKS` disks on, the next events' records, cells and partners are
//!   requested an event ahead (`Engine::prefetch_upcoming`), and a collision writes only
//!   the flight origin, the public state catching up at samples and at the end of a run
//!   (`Engine::publish`). None of these changes an event: page advice and prefetches are
//!   hints that change no value, and tests compare the event streams with renumbering,
//!   prefetching and the lazy public state on and off.
//!
//! What bounds it at large N: events come in time order, which is random in space, so nearly
//! every line an event reads is a miss (39 lines a collision from beyond L2 at N = 262144,
//! callgrind), and they come as chains of dependent misses (calendar record → disk → cell →
//! members → their flights → the best one's counter → the new calendar bucket) that hinting
//! a few events ahead only partly overlaps. `vibrobox bench --memory` measures the machine's
//! side of that floor.

pub mod cells;
pub mod huge;
pub mod init;
mod layout;
mod lean;
mod pipeline;
mod predict;
pub mod queue;

use layout::*;
use pipeline::*;
pub use predict::{pair_contact, predict_disk_disk, predict_disk_lid, predict_disk_piston, Images};

use crate::math::{first_contact, Real, Vec2};
use crate::model::drive::Drive;
use crate::model::event::{Collision, CollisionKind, Sample, WALL};
use crate::model::resolve::{collide_disk_disk, collide_disk_wall, Contact};
use crate::model::restitution::{Law, Numerics};
use crate::model::scene::{Guard, Scene, Walls};
use crate::model::state::{Checkpoint, Disk, Geometry, State};
use crate::sink::{Flow, Sink};
use cells::{wrap_cell, Cells};
use queue::{Calendar, EventQueue};

pub use init::InitError;

/// What stopped a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunEnd {
    /// Reached the requested time.
    Completed,
    /// A sink asked to stop.
    Stopped,
}

/// Engine failures. None of these can come from a valid scene except [`EngineError::Stalled`],
/// which is the inelastic collapse the collapse guard exists to prevent.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EngineError {
    #[error(
        "the simulation stalled at t = {time:.9e} s: {events} events advanced simulated time by less than {progress:.3e} s \
         (inelastic collapse: collisions accumulate in finite time). {}", stall_advice(*.guard)
    )]
    Stalled {
        time: Real,
        events: u64,
        progress: Real,
        /// The collapse guard the run had.
        guard: Guard,
    },
    #[error("internal error: cell {cell} overflowed at t = {time:e} s (disks overlap)")]
    CellOverflow { cell: u32, time: Real },
    #[error("non-finite state for disk {particle} at t = {time:e} s")]
    NonFinite { particle: u32, time: Real },
}

/// What to change after a stall: enable the guard, or (when it was on) strengthen it.
fn stall_advice(guard: Guard) -> String {
    match guard {
        Guard::Off => "Enable the collapse guard (collapse_guard.enabled = \"auto\" or true) or raise the restitution coefficient".into(),
        Guard::Tc { contact_time } => format!(
            "The collapse guard (TC rule, contact_time = {} s) did not prevent it: use rule = \"speed\" (docs/accuracy.md), raise collapse_guard.contact_time or the restitution coefficient",
            crate::model::scene::num(contact_time)
        ),
        Guard::Cluster { gap, threshold } => format!(
            "The collapse guard (cluster rule, gap = {gap:e} m, speed floor {} m/s) did not prevent it: raise collapse_guard.cluster_gap or speed_fraction, or the restitution coefficient",
            crate::model::scene::num(threshold)
        ),
        Guard::Speed { threshold } => format!(
            "The collapse guard (speed rule, threshold = {} m/s) did not prevent it: raise collapse_guard.speed_fraction or the restitution coefficient",
            crate::model::scene::num(threshold)
        ),
    }
}

/// A checkpoint that does not fit the scene it is to continue (`Engine::from_checkpoint`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the checkpoint does not fit the scene: {0}")]
pub struct CheckpointError(pub String);

/// How collision partners are searched for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NeighbourSearch {
    /// The cell grid (the default).
    Cells,
    /// Every other disk: the slow reference for differential tests.
    AllPairs,
}

/// Counters of the engine's own work (not physics).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EngineStats {
    /// Events popped from the calendar.
    pub popped: u64,
    /// Physical collisions of each kind (disk, lid, piston).
    pub collisions: [u64; 3],
    /// Collisions made elastic by the collapse guard.
    pub guarded: u64,
    /// Cell crossings.
    pub crossings: u64,
    /// Predictions found stale by their counter.
    pub stale: u64,
    /// Popped collisions rejected by the re-check (not approaching).
    pub rejected: u64,
    /// Piston searches that gave up and asked to look again later.
    pub rechecks: u64,
}

impl EngineStats {
    pub fn total_collisions(&self) -> u64 {
        self.collisions.iter().sum()
    }
}

// Pending event kinds.
/// What a disk's pending event is (one byte in [`Hot`]; [`Pending`] for a kept candidate).
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// Nothing scheduled (an empty candidate, or no crossing: a disk at rest in y and x).
    None,
    /// A collision with the candidate partner.
    Disk,
    /// A cell crossing: to +x, −x, +y, −y.
    Xp,
    Xm,
    Yp,
    Ym,
    /// A collision with the lid, or with the piston.
    Lid,
    Piston,
    /// A piston prediction that stopped after `PISTON_PIECES` pieces: predict again then.
    Recheck,
}

impl Kind {
    /// The cell step of a crossing, (Δcx, Δcy); none for the other kinds.
    #[inline(always)]
    fn step(self) -> (i32, i32) {
        match self {
            Kind::Xp => (1, 0),
            Kind::Xm => (-1, 0),
            Kind::Yp => (0, 1),
            Kind::Ym => (0, -1),
            Kind::None | Kind::Disk | Kind::Lid | Kind::Piston | Kind::Recheck => (0, 0),
        }
    }
}

/// A kept collision candidate (24 bytes).
#[derive(Debug, Clone, Copy)]
struct Pending {
    t: Real,
    kind: Kind,
    partner: u32,
    pcount: u32,
}

impl Pending {
    /// A lean scan's result `(bt, bj)` in place of `self` if it is strictly earlier (the scans
    /// return `self.t` unchanged when nothing beats it).
    #[inline(always)]
    fn or_disk(self, bt: Real, bj: u32) -> Pending {
        if bt < self.t {
            Pending {
                t: bt,
                kind: Kind::Disk,
                partner: bj,
                pcount: 0,
            }
        } else {
            self
        }
    }
}

const NO_EVENT: Pending = Pending {
    t: Real::INFINITY,
    kind: Kind::None,
    partner: 0,
    pcount: 0,
};

/// Per-disk bookkeeping read together: the kept candidate ([`Pending`], unpacked so its
/// padding holds the rest), the collision counter, the cell coordinates in the origin's image
/// (not wrapped between collisions), and the kind of the pending event (the candidate's, or a
/// cell crossing; its time is the queue's). 32 bytes instead of 37 in five arrays.
#[derive(Debug, Clone, Copy)]
struct Hot {
    cand_t: Real,
    cand_partner: u32,
    cand_pcount: u32,
    counter: u32,
    cx: i32,
    cy: i32,
    cand_kind: Kind,
    pending: Kind,
    /// A sample advanced the public state (`state.disks[ext]`) since this disk's flight
    /// origin, so the two differ in the last bits and the public one is the disk's state.
    /// Otherwise the origin, in internal order beside the other records, is the disk's state
    /// (see [`Engine::flight_at`]); the public state catches up at the next sample or the end
    /// of the run ([`Engine::publish`]).
    synced: bool,
}

impl Default for Hot {
    fn default() -> Hot {
        Hot {
            cand_t: NO_EVENT.t,
            cand_partner: NO_EVENT.partner,
            cand_pcount: NO_EVENT.pcount,
            counter: 0,
            cx: 0,
            cy: 0,
            cand_kind: NO_EVENT.kind,
            pending: Kind::None,
            synced: false,
        }
    }
}

impl Hot {
    #[inline(always)]
    fn candidate(&self) -> Pending {
        Pending {
            t: self.cand_t,
            kind: self.cand_kind,
            partner: self.cand_partner,
            pcount: self.cand_pcount,
        }
    }

    #[inline(always)]
    fn set_candidate(&mut self, p: Pending) {
        self.cand_t = p.t;
        self.cand_kind = p.kind;
        self.cand_partner = p.partner;
        self.cand_pcount = p.pcount;
    }
}

/// `if c { a } else { b }` without a branch: on SSE2 the compiler makes a select of floats a
/// branch (even a select of their bits), which loses on coin flips; SSE2 bit masks do not.
#[inline(always)]
fn pick(c: bool, a: Real, b: Real) -> Real {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of x86-64.
        unsafe {
            let m = _mm_castsi128_pd(_mm_set1_epi64x(-(c as i64)));
            _mm_cvtsd_f64(_mm_or_pd(
                _mm_and_pd(m, _mm_set_sd(a)),
                _mm_andnot_pd(m, _mm_set_sd(b)),
            ))
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        if c {
            a
        } else {
            b
        }
    }
}

/// `t.max(now)` for a `t` that is not NaN, in one `maxsd` (`f64::max` adds a NaN fix-up):
/// `now` if it is greater, else `t`, which is `f64::max` for every pair of non-NaN numbers
/// (times are never −0: they come from the queue's keys, which are +0 at zero).
/// An SSE2 `maxsd`, not `if`: the compiler makes a select of floats a branch (see [`pick`]).
#[inline(always)]
fn later(t: Real, now: Real) -> Real {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of x86-64. `maxsd a, b` is `a > b ? a : b`.
        unsafe { _mm_cvtsd_f64(_mm_max_sd(_mm_set_sd(now), _mm_set_sd(t))) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        if now > t {
            now
        } else {
            t
        }
    }
}

/// [`pick`] for event kinds (a conditional move).
#[inline(always)]
fn pick_kind(c: bool, a: Kind, b: Kind) -> Kind {
    std::hint::select_unpredictable(c, a, b)
}

/// The engine.
pub struct Engine {
    scene: Scene,
    state: State,
    /// Each disk's state just after its last collision (what predictions read; see the module
    /// docs). The public `state` equals it after [`Engine::publish`], except for disks that a
    /// sample has advanced since (re-rounded positions; `Hot::synced`).
    origin: Vec<Disk>,
    /// Periodic images a pair prediction tries (see [`Images`]).
    images: Images,
    /// Cells search, gravity 0 and `Images::Nearest`: predictions use the lean pair check
    /// ([`lean::Lean`]), bit for bit `pair_contact`.
    lean: bool,
    /// Cells search and gravity 0: crossings are [`Engine::predict_crossing_straight`]
    /// (inlined into [`Engine::schedule`]; the general case stays a call).
    straight: bool,
    /// Per disk: counter, cell coordinates, pending kind and candidate, in one 32-byte record
    /// (one cache line touched per disk instead of five arrays; see [`Hot`]).
    hot: Vec<Hot>,
    /// Each disk's external id (its index in `state`, in every event and in the tie order).
    /// Internally disks are renumbered from time to time in cell order
    /// ([`Engine::renumber`]), so that the disks a prediction reads lie next to each other in
    /// memory; `origin`, `hot`, the cells and the queue use internal numbers.
    ext: Vec<u32>,
    /// Prefetch the next events' data ([`Engine::prefetch_upcoming`]).
    prefetch: bool,
    /// Write the public state only at samples and at the end of a run, not at every
    /// collision ([`LAZY_PUBLIC_MIN_DISKS`]).
    lazy_public: bool,
    /// Processed events between renumberings (`u64::MAX`: never), and the next one.
    renumber_period: u64,
    next_renumber: u64,
    /// Time of each disk's last collision, by external id (only with the collapse guard;
    /// empty otherwise).
    last_collision: Vec<Real>,
    cells: Cells,
    queue: EventQueue,
    now: Real,
    next_index: u64,
    next_sample: u64,
    search: NeighbourSearch,
    // Parameters, copied out of the scene for the hot loop.
    sigma: Real,
    sigma2: Real,
    mass: Real,
    gravity: Real,
    law: Law,
    contact_time: Option<Real>,
    /// The speed guard's threshold (m/s): impacts slower than this are elastic (0: off).
    elastic_below: Real,
    /// The cluster guard's gap (m): an impact is elastic when a third body (a disk, or a
    /// wall for a disk pair) is within this gap of a participant (0: off).
    cluster_gap: Real,
    lid: Option<Real>,
    drive: Option<Drive>,
    // Stall (collapse) detection.
    stall_anchor: Real,
    stall_events: u64,
    stall_window: u64,
    stall_progress: Real,
    stats: EngineStats,
}

impl Engine {
    /// Build an engine from a scene: draw the initial state and predict every event.
    pub fn new(scene: &Scene) -> Result<Engine, InitError> {
        Self::with_search(scene, NeighbourSearch::Cells)
    }

    /// Build an engine with a chosen neighbour search (the all-pairs search is for tests).
    pub fn with_search(scene: &Scene, search: NeighbourSearch) -> Result<Engine, InitError> {
        let (pos, vel) = init::initial_state(scene)?;
        Ok(Self::from_state(scene, pos, vel, search))
    }

    /// Build an engine from explicit positions and velocities at t = 0 (for tests and
    /// restarts). Positions must not overlap and must lie inside the box.
    pub fn from_state(
        scene: &Scene,
        pos: Vec<Vec2>,
        vel: Vec<Vec2>,
        search: NeighbourSearch,
    ) -> Engine {
        let n = pos.len();
        let mut state = State::new(scene.geometry(), &pos, &vel, 0.0);
        for i in 0..n {
            state.advance(i, 0.0);
        }
        let start = Checkpoint {
            time: 0.0,
            next_sample: 0,
            next_index: 0,
            stall_anchor: 0.0,
            stall_events: 0,
            origin: state.disks.clone(),
            public: state.disks,
            synced: vec![false; n],
            last_collision: Vec::new(),
        };
        Self::assemble(scene, &start, search)
            .unwrap_or_else(|cell| panic!("the initial placement overlaps in cell {cell}"))
    }

    /// Evaluate the restitution law with `numerics` instead of this build's
    /// ([`Numerics::Portable`]): to run again a recording written with other numerics
    /// (`verify`, `simulate --continue` of a file from before 2026-12-24). Set it before the
    /// first event; it changes the last bits of every inelastic collision after it.
    pub fn with_numerics(mut self, numerics: Numerics) -> Engine {
        self.law.numerics = numerics;
        self
    }

    /// Go on from a checkpoint ([`Engine::checkpoint`]) of a run of `scene`: the events from
    /// here are those the run would have had if it had never stopped, bit for bit (the
    /// engine's own state is rebuilt from it: cells, predictions and calendar; none of those
    /// changes an event, see the module docs). The checkpoint must be of this scene; one that
    /// does not fit it is refused.
    pub fn from_checkpoint(
        scene: &Scene,
        checkpoint: &Checkpoint,
        search: NeighbourSearch,
    ) -> Result<Engine, CheckpointError> {
        let c = checkpoint;
        let n = scene.count;
        let tc = matches!(scene.guard, Guard::Tc { .. });
        let fault = if [c.public.len(), c.origin.len(), c.synced.len()] != [n; 3] {
            Some(format!(
                "it holds {} disks (and {} flight origins), the scene {n}",
                c.public.len(),
                c.origin.len()
            ))
        } else if c.last_collision.len() != if tc { n } else { 0 } {
            Some(format!(
                "it holds {} last-collision times, the scene's collapse guard needs {}",
                c.last_collision.len(),
                if tc { n } else { 0 }
            ))
        } else if !(c.time.is_finite() && c.time >= 0.0) {
            Some(format!("its time {} s is not a time of a run", c.time))
        } else {
            let bad = (0..n).find(|&i| {
                let ok = |d: &Disk| {
                    [d.pos.x, d.pos.y, d.vel.x, d.vel.y, d.t]
                        .iter()
                        .all(|v| v.is_finite())
                        && d.t <= c.time
                };
                !(ok(&c.public[i]) && ok(&c.origin[i]) && c.origin[i].t <= c.public[i].t)
            });
            bad.map(|i| {
                format!(
                    "disk {i}'s state is not finite or not at a time up to the checkpoint's ({} s)",
                    c.time
                )
            })
        };
        // Where each disk is now must be in the box (the checkpoint of a hostile file could
        // put it anywhere): a diameter of slack, as the reader allows a snapshot.
        let (y0, y1) = match scene.walls {
            Walls::Vibrated { lid, drive } => (-drive.amplitude, lid),
            Walls::Periodic { height } => (0.0, height),
        };
        let d = scene.diameter;
        let outside = fault.is_none().then(|| {
            (0..n).find(|&i| {
                let (p, _) = c.origin[i].at(c.time, scene.gravity);
                let (q, _) = c.public[i].at(c.time, scene.gravity);
                let periodic = matches!(scene.walls, Walls::Periodic { .. });
                let fine = |y: Real| periodic || (y >= y0 - d && y <= y1 + d);
                !(fine(p.y) && fine(q.y) && p.x.is_finite() && q.x.is_finite())
            })
        });
        let fault = fault.or_else(|| {
            outside.flatten().map(|i| {
                format!(
                    "disk {i} is outside the box at the checkpoint's time ({} s)",
                    c.time
                )
            })
        });
        if let Some(why) = fault {
            return Err(CheckpointError(why));
        }
        Self::assemble(scene, c, search).map_err(|cell| {
            CheckpointError(format!(
                "its disks overlap: more than a cell holds in cell {cell} at t = {} s",
                c.time
            ))
        })
    }

    /// The engine of `scene` at checkpoint `c` (whose sizes were checked): every disk listed in
    /// the cell of where it is now, and every event predicted; the cell that overflowed when
    /// the disks overlap.
    fn assemble(scene: &Scene, c: &Checkpoint, search: NeighbourSearch) -> Result<Engine, u32> {
        let n = c.public.len();
        let periodic_height = match scene.walls {
            Walls::Periodic { height } => Some(height),
            Walls::Vibrated { .. } => None,
        };
        let (lid, drive, y0, gh) = match scene.walls {
            Walls::Vibrated { lid, drive } => (
                Some(lid),
                Some(drive),
                -drive.amplitude,
                lid + drive.amplitude,
            ),
            Walls::Periodic { height } => (None, None, 0.0, height),
        };
        let cells = Cells::new(
            scene.width,
            y0,
            gh,
            scene.diameter,
            periodic_height.is_some(),
            n,
        );
        let state = State {
            geometry: scene.geometry(),
            disks: huge::collected(n, c.public.iter().copied()),
        };
        let time_unit = scene.time_unit();
        let (guard, elastic_below, cluster_gap) = match scene.guard {
            Guard::Off => (None, 0.0, 0.0),
            Guard::Tc { contact_time } => (Some(contact_time), 0.0, 0.0),
            Guard::Speed { threshold } => (None, threshold, 0.0),
            Guard::Cluster { gap, threshold } => (None, threshold, gap),
        };
        // One more record after the disks: the gathered scans' padding partner.
        let origin = huge::collected(
            n + 1,
            c.origin.iter().copied().chain(std::iter::once(lean::PAD)),
        );
        let images = if cells.nx >= 5 && (!cells.periodic_y || cells.ny >= 5) {
            Images::Nearest
        } else {
            Images::Three
        };
        let mut e = Engine {
            scene: scene.clone(),
            state,
            origin,
            images,
            lean: search == NeighbourSearch::Cells
                && images == Images::Nearest
                && scene.gravity == 0.0,
            straight: search == NeighbourSearch::Cells && scene.gravity == 0.0,
            hot: huge::filled(n, Hot::default()),
            ext: huge::collected(n, 0..n as u32),
            prefetch: search == NeighbourSearch::Cells && n >= PREFETCH_MIN_DISKS,
            lazy_public: n >= LAZY_PUBLIC_MIN_DISKS,
            renumber_period: if search == NeighbourSearch::Cells && n >= RENUMBER_MIN {
                RENUMBER_EVENTS_PER_DISK * n as u64
            } else {
                u64::MAX
            },
            next_renumber: 0,
            last_collision: match guard {
                Some(_) if c.last_collision.len() == n => c.last_collision.clone(),
                Some(_) => vec![Real::NEG_INFINITY; n],
                None => Vec::new(),
            },
            cells,
            queue: EventQueue::with_len(n),
            now: c.time,
            next_index: c.next_index,
            next_sample: c.next_sample,
            search,
            sigma: scene.diameter,
            sigma2: scene.diameter * scene.diameter,
            mass: scene.mass,
            gravity: scene.gravity,
            law: Law::from(scene.restitution),
            contact_time: guard,
            elastic_below,
            cluster_gap,
            lid,
            drive,
            stall_anchor: c.stall_anchor,
            stall_events: c.stall_events,
            stall_window: (50 * n as u64).max(200_000),
            stall_progress: 1e-9 * time_unit,
            stats: EngineStats::default(),
        };
        for i in 0..n {
            e.hot[i].synced = c.synced[i];
            // The cell of where the disk is now, in the image of its flight origin (the cell
            // coordinates are not wrapped between collisions: crossings are solved in that
            // image). At t = 0 the origin is the wrapped placement.
            let (p, _) = e.origin[i].at(c.time, e.gravity);
            let images = |v: Real, period: Real| (v / period).floor();
            let mx = images(p.x, scene.width);
            let my = periodic_height.map_or(0.0, |h| images(p.y, h));
            let (cx, cy) = e.cells.coords(
                p.x - mx * scene.width,
                p.y - my * periodic_height.unwrap_or(0.0),
            );
            e.hot[i].cx = cx + mx as i32 * e.cells.nx;
            e.hot[i].cy = cy + my as i32 * e.cells.ny;
            let cell = e.cells.index(e.hot[i].cx, e.hot[i].cy);
            e.cells.insert(i as u32, cell).map_err(|o| o.cell)?;
        }
        for i in 0..n {
            e.predict(i);
        }
        e.queue.tune(c.time);
        // The initial numbering is random in space (shuffled lattice sites): renumber at once.
        e.next_renumber = if e.renumber_period == u64::MAX {
            u64::MAX
        } else {
            0
        };
        Ok(e)
    }

    /// The engine's state now, all a continuation needs ([`Engine::from_checkpoint`]): the
    /// public state (published first), the flight origins, the collapse guard's times and the
    /// counters of samples and collisions. Taken at the end of a run, before the final
    /// synchronisation ([`Engine::finish`]), it continues the run as if it had never stopped.
    pub fn checkpoint(&mut self) -> Checkpoint {
        self.publish();
        let n = self.hot.len();
        let mut origin = vec![lean::PAD; n];
        let mut synced = vec![false; n];
        for i in 0..n {
            origin[self.ext[i] as usize] = self.origin[i];
            synced[self.ext[i] as usize] = self.hot[i].synced;
        }
        Checkpoint {
            time: self.now,
            next_sample: self.next_sample,
            next_index: self.next_index,
            stall_anchor: self.stall_anchor,
            stall_events: self.stall_events,
            public: self.state.disks.to_vec(),
            origin,
            synced,
            last_collision: self.last_collision.clone(),
        }
    }

    /// The scene this engine runs.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The particle state (positions at local times).
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Current simulated time (s).
    pub fn now(&self) -> Real {
        self.now
    }

    /// Work counters.
    pub fn stats(&self) -> &EngineStats {
        &self.stats
    }

    /// Bytes of heap memory the engine holds, per particle (cells included).
    pub fn bytes_per_particle(&self) -> f64 {
        let n = self.state.len().max(1);
        fn b<T>(v: &Vec<T>) -> usize {
            v.capacity() * std::mem::size_of::<T>()
        }
        let total = b(&self.state.disks)
            + b(&self.origin)
            + b(&self.hot)
            + b(&self.ext)
            + b(&self.last_collision)
            + self.queue.bytes()
            + self.cells.bytes();
        total as f64 / n as f64
    }

    /// Time between samples (s).
    pub fn sample_interval(&self) -> Real {
        self.scene.sample_interval
    }

    fn sample_time(&self, k: u64) -> Real {
        k as Real * self.scene.sample_interval
    }

    fn sample_view(&self, k: u64, t: Real) -> Sample<'_> {
        Sample {
            index: k,
            time: t,
            state: &self.state,
            piston: self.drive.map(|d| d.state(t)),
            phase: self.drive.map(|d| d.phase(t)),
        }
    }

    /// Synchronise at the current time and hand the final state to `sink.end`; returns what
    /// the sink reports (a recorder that failed to write, say).
    /// Sinks get the engine's [`Checkpoint`] first ([`Sink::checkpoint`]), so that the run can
    /// be continued from its end as if it had never stopped.
    pub fn finish<S: Sink>(&mut self, sink: &mut S) -> Result<(), crate::sink::SinkError> {
        let checkpoint = self.checkpoint();
        let kept = sink.checkpoint(&checkpoint);
        let t = self.now;
        self.synchronise(t);
        let k = self.next_sample;
        sink.end(&self.sample_view(k, t)).and(kept)
    }

    // -----------------------------------------------------------------------------------------
    // Processing.

    fn process<S: Sink>(&mut self, i: usize, t: Real, sink: &mut S) -> Result<Flow, EngineError> {
        self.stats.popped += 1;
        let kind = self.hot[i].pending;
        match kind {
            Kind::Disk => {
                let ev = self.hot[i].candidate();
                let j = ev.partner as usize;
                if self.hot[j].counter != ev.pcount {
                    self.stats.stale += 1;
                    self.predict(i);
                    return Ok(Flow::Continue);
                }
                // Report the pair in a canonical order (lower id first): which of the two
                // disks held the event depends on when each was last predicted, which depends
                // on the neighbour search (a far candidate going stale in the all-pairs search
                // re-predicts a disk that the cell search leaves alone). The resolution is
                // symmetric bit for bit (swapping the disks negates d and n exactly), so only
                // the report changes.
                let (a, b) = if self.ext[i] < self.ext[j] {
                    (i, j)
                } else {
                    (j, i)
                };
                // Re-check before running it: the pair must be approaching at t. A prediction
                // is exact, so this only fails through round-off at grazing contacts; the
                // prediction is then simply remade (and a receding pair never collides). The
                // check is symmetric bit for bit too (d and v both negate exactly), so it is
                // made in the reported order, and its states at t are the collision's.
                let fa = self.flight_at(a, t);
                let fb = self.flight_at(b, t);
                let d = self.state.geometry.separation(fa.0, fb.0);
                if d.dot(&(fa.1 - fb.1)) >= 0.0 {
                    self.stats.rejected += 1;
                    self.predict(i);
                    return Ok(Flow::Continue);
                }
                let c = self.collide_disks(a, b, t, fa, fb)?;
                self.predict(i);
                self.predict(j);
                Ok(sink.collision(&c))
            }
            Kind::Xp | Kind::Xm | Kind::Yp | Kind::Ym => {
                self.stats.crossings += 1;
                let from = self.listed_cell(i);
                let (dx, dy) = kind.step();
                self.hot[i].cx += dx;
                self.hot[i].cy += dy;
                let c = self.cells.index(self.hot[i].cx, self.hot[i].cy);
                self.cells
                    .relocate(i as u32, from, c)
                    .map_err(|e| EngineError::CellOverflow {
                        cell: e.cell,
                        time: t,
                    })?;
                if self.search == NeighbourSearch::Cells {
                    self.predict_after_crossing(i, kind);
                } else {
                    self.predict(i);
                }
                Ok(Flow::Continue)
            }
            Kind::Lid | Kind::Piston => {
                let (_, v) = self.flight_at(i, t);
                let (wall_y, wall_v, kind) = if kind == Kind::Lid {
                    (self.lid.unwrap_or(0.0), 0.0, CollisionKind::Lid)
                } else {
                    let (y, v) = self.drive.map(|d| d.state(t)).unwrap_or((0.0, 0.0));
                    (y, v, CollisionKind::Piston)
                };
                // Normal approach speed: lid, w = v_y; piston, w = v_wall − v_y.
                let w = if kind == CollisionKind::Lid {
                    v.y
                } else {
                    wall_v - v.y
                };
                if w <= 0.0 {
                    self.stats.rejected += 1;
                    self.predict(i);
                    return Ok(Flow::Continue);
                }
                let c = self.collide_wall(i, t, kind, wall_y, wall_v, w)?;
                self.predict(i);
                Ok(sink.collision(&c))
            }
            Kind::Recheck => {
                self.stats.rechecks += 1;
                self.predict(i);
                Ok(Flow::Continue)
            }
            Kind::None => {
                // Nothing scheduled pops only at infinite time, which a run never reaches;
                // re-predict defensively.
                self.predict(i);
                Ok(Flow::Continue)
            }
        }
    }

    /// Position (not wrapped) and velocity of disk `i` at `t`: `state.at(ext[i], t)`, bit for
    /// bit. Unless a sample advanced the public state since the disk's flight origin (then
    /// the two differ in the last bits), the public state equals the origin, which is read
    /// instead: it is in internal order, beside the disk's other records, while the public
    /// state is in external order, a cache miss at the start of every event.
    #[inline(always)]
    fn flight_at(&self, i: usize, t: Real) -> (Vec2, Vec2) {
        if self.hot[i].synced {
            self.state.at(self.ext[i] as usize, t)
        } else {
            self.origin[i].at(t, self.state.geometry.gravity)
        }
    }

    /// Disk `i`'s state at `t` as the canonical update stores it (wrapped into the box),
    /// given `(p, v) = flight_at(i, t)`; an error if it is not finite. Stores nothing.
    #[inline(always)]
    fn placed(&self, i: usize, t: Real, p: Vec2, v: Vec2) -> Result<Disk, EngineError> {
        let (d, _) = self.state.placed(t, p, v);
        let Disk { pos: p, vel: v, .. } = d;
        if !(p.x.is_finite() && p.y.is_finite() && v.x.is_finite() && v.y.is_finite()) {
            return Err(EngineError::NonFinite {
                particle: self.ext[i],
                time: t,
            });
        }
        Ok(d)
    }

    /// The cell disk `i` is listed in: that of its cell coordinates (the grid keeps no cell
    /// per disk; every move keeps the two in step).
    #[inline(always)]
    fn listed_cell(&self, i: usize) -> u32 {
        self.cells.index(self.hot[i].cx, self.hot[i].cy)
    }

    /// After a collision gave disk `i` the state `d` at `t` (wrapped, with its new velocity):
    /// store it as the new flight origin and (unless `lazy_public`: then at the next sample
    /// or the end of the run, [`Engine::publish`]) as the public state, and move the disk to
    /// the cell of its position.
    #[inline(always)]
    fn new_flight(&mut self, i: usize, t: Real, d: Disk) -> Result<(), EngineError> {
        if !self.lazy_public {
            self.state.disks[self.ext[i] as usize] = d;
        }
        self.origin[i] = d;
        self.hot[i].synced = false;
        let from = self.listed_cell(i);
        let (cx, cy, c) = self.cells.cell_at(d.pos.x, d.pos.y);
        self.hot[i].cx = cx;
        self.hot[i].cy = cy;
        self.cells
            .relocate(i as u32, from, c)
            .map_err(|e| EngineError::CellOverflow {
                cell: e.cell,
                time: t,
            })
    }

    /// Restitution for an impact of speed `v`, with the collapse guard: the speed rule
    /// (elastic below a threshold), the TC rule (disks by external id), or the cluster rule
    /// (`tight`: [`Engine::tight`] found a third body).
    #[inline]
    fn restitution(
        &self,
        v: Real,
        t: Real,
        i: usize,
        j: Option<usize>,
        tight: bool,
    ) -> (Real, bool) {
        if v < self.elastic_below || tight {
            return (1.0, !self.law.is_elastic());
        }
        if let Some(tc) = self.contact_time {
            let recent = t - self.last_collision[i] < tc
                || j.is_some_and(|j| t - self.last_collision[j] < tc);
            if recent {
                return (1.0, !self.law.is_elastic());
            }
        }
        (self.law.coefficient(v), false)
    }

    /// The cluster rule's test (the paper's "very tight clusters of three particles"): at `t`,
    /// a disk other than `a` and `b` lies within `cluster_gap` of one of them (gap: centre
    /// distance − σ), or, for a pair, one of them lies within it of the lid or the piston.
    /// `pa`, `pb`: their positions at `t` (internal numbers). The 3×3 block of cells around
    /// each holds every disk within σ + gap while that fits a cell (cells are at least
    /// d(1 + 10⁻⁶) wide); a wider gap (up to d/2, the scene's limit) searches 5×5.
    fn tight(&self, a: usize, pa: Vec2, b: Option<(usize, Vec2)>, t: Real) -> bool {
        let g = self.cluster_gap;
        let reach = self.sigma + g;
        let reach2 = reach * reach;
        let near = |p: Vec2, k: usize| -> bool {
            if k == a || b.is_some_and(|(b, _)| b == k) {
                return false;
            }
            let (pk, _) = self.flight_at(k, t);
            self.state.geometry.separation(p, pk).norm_squared() < reach2
        };
        let pair = [(a, pa), b.unwrap_or((a, pa))];
        let members = &pair[..1 + usize::from(b.is_some())];
        if b.is_some() {
            let half = 0.5 * self.sigma;
            let piston = self.drive.map(|d| d.state(t).0);
            let at_wall = |&(_, p): &(usize, Vec2)| {
                self.lid.is_some_and(|lid| lid - half - p.y < g)
                    || piston.is_some_and(|y| p.y - half - y < g)
            };
            if members.iter().any(at_wall) {
                return true;
            }
        }
        if self.search == NeighbourSearch::AllPairs {
            return members
                .iter()
                .any(|&(_, p)| (0..self.hot.len()).any(|k| near(p, k)));
        }
        let r: i32 = if reach < self.cells.cw.min(self.cells.ch) * (1.0 - 1e-9) {
            1
        } else {
            2
        };
        for &(m, p) in members {
            let (cx, cy) = (self.hot[m].cx, self.hot[m].cy);
            for dy in -r..=r {
                let y = cy + dy;
                if !self.cells.periodic_y && (y < 0 || y >= self.cells.ny) {
                    continue;
                }
                for dx in -r..=r {
                    let c = self.cells.index(cx + dx, y);
                    if self.cells.members(c).iter().any(|&k| near(p, k as usize)) {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// Collide disks `i` and `j` (internal numbers; `i` has the lower external id), whose
    /// positions and velocities at `t` ([`Engine::flight_at`]) the caller computed for the
    /// re-check.
    #[inline(always)]
    fn collide_disks(
        &mut self,
        i: usize,
        j: usize,
        t: Real,
        (pi, vi): (Vec2, Vec2),
        (pj, vj): (Vec2, Vec2),
    ) -> Result<Collision, EngineError> {
        let mut di = self.placed(i, t, pi, vi)?;
        let mut dj = self.placed(j, t, pj, vj)?;
        let (ei, ej) = (self.ext[i] as usize, self.ext[j] as usize);
        let Disk {
            pos: pi, vel: vi, ..
        } = di;
        let Disk {
            pos: pj, vel: vj, ..
        } = dj;
        let d = self.state.geometry.separation(pi, pj);
        let n = d / d.norm();
        let gn = (vi - vj).dot(&n);
        let tight = self.cluster_gap > 0.0 && self.tight(i, pi, Some((j, pj)), t);
        let (r, guarded) = self.restitution(-gn, t, ei, Some(ej), tight);
        let index = self.next_index;
        self.next_index += 1;
        let contact = Contact {
            index,
            time: t,
            i: ei as u32,
            j: ej as u32,
            restitution: r,
            guarded,
            mass: self.mass,
        };
        let c = collide_disk_disk(contact, pi, vi, pj, vj, n, gn);
        di.vel = c.vel_i;
        dj.vel = c.vel_j;
        self.new_flight(i, t, di)?;
        self.new_flight(j, t, dj)?;
        self.hot[i].counter = self.hot[i].counter.wrapping_add(1);
        self.hot[j].counter = self.hot[j].counter.wrapping_add(1);
        if self.contact_time.is_some() {
            self.last_collision[ei] = t;
            self.last_collision[ej] = t;
        }
        self.stats.collisions[0] += 1;
        self.stats.guarded += guarded as u64;
        Ok(c)
    }

    fn collide_wall(
        &mut self,
        i: usize,
        t: Real,
        kind: CollisionKind,
        wall_y: Real,
        wall_v: Real,
        w: Real,
    ) -> Result<Collision, EngineError> {
        let (p, v) = self.flight_at(i, t);
        let mut d = self.placed(i, t, p, v)?;
        let e = self.ext[i] as usize;
        let Disk { pos: p, vel: v, .. } = d;
        let tight = self.cluster_gap > 0.0 && self.tight(i, p, None, t);
        let (r, guarded) = self.restitution(w, t, e, None, tight);
        let index = self.next_index;
        self.next_index += 1;
        let contact = Contact {
            index,
            time: t,
            i: e as u32,
            j: WALL,
            restitution: r,
            guarded,
            mass: self.mass,
        };
        // Infinite wall mass: v_y' = v_wall + r·w (piston), −r·w (lid).
        let c = collide_disk_wall(contact, kind, p, v, w, wall_y, wall_v);
        d.vel = c.vel_i;
        self.new_flight(i, t, d)?;
        self.hot[i].counter = self.hot[i].counter.wrapping_add(1);
        if self.contact_time.is_some() {
            self.last_collision[e] = t;
        }
        self.stats.collisions[kind as usize] += 1;
        self.stats.guarded += guarded as u64;
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sink::{Digest, Fanout};

    /// The default scene with `sets` (`key=value`) applied.
    fn default_with(sets: &[&str]) -> Scene {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        Scene::from_toml_with(crate::model::scene::DEFAULT_SCENE_TOML, &sets).unwrap()
    }

    /// Elastic disks in a periodic box: `count` disks at area fraction `phi`, run for `time`
    /// seconds with a sample every `dt`.
    fn periodic_elastic(seed: u64, count: usize, phi: Real, time: Real, dt: Real) -> Scene {
        Scene::from_toml(&format!(
            "seed = {seed}\n[particles]\ncount = {count}\n[box]\nkind = \"periodic\"\n\
             area_fraction = {phi}\n[restitution]\nlaw = \"elastic\"\n[run]\ntime = {time}\n\
             sample_interval = {dt}\n"
        ))
        .unwrap()
    }

    fn digest_of(scene: &Scene, search: NeighbourSearch) -> (Digest, EngineStats) {
        let mut e = Engine::with_search(scene, search).unwrap();
        let mut d = Digest::default();
        e.run(scene.duration, &mut d).unwrap();
        e.finish(&mut d).expect("the sink reports no failure");
        (d, *e.stats())
    }

    /// Predictions are pure functions of the stored states: the cell grid (with its crossing
    /// events and partial rescans) and the calendar must not change a single physical event.
    /// The all-pairs search has no cells and no crossings, so equal digests (every collision's
    /// time, ids, positions, velocities, and every sample) prove the physical sequence does not
    /// depend on the grid, on the queue's internal layout, or on when predictions were made.
    fn assert_cells_match_all_pairs(scene: &Scene, min_collisions: u64) {
        let (a, sa) = digest_of(scene, NeighbourSearch::AllPairs);
        let (c, sc) = digest_of(scene, NeighbourSearch::Cells);
        assert!(
            a.collisions >= min_collisions,
            "only {} collisions",
            a.collisions
        );
        assert_eq!(a.collisions, c.collisions);
        assert_eq!(a.samples, c.samples);
        assert_eq!(a.hash, c.hash, "all pairs {sa:?} vs cells {sc:?}");
        assert_eq!(sa.collisions, sc.collisions);
        assert!(sc.crossings > 0);
    }

    #[test]
    fn cells_match_all_pairs_periodic_elastic() {
        let scene = periodic_elastic(7, 60, 0.5, 0.1, 0.01);
        assert_cells_match_all_pairs(&scene, 3000);
    }

    #[test]
    fn cells_match_all_pairs_periodic_dilute_random() {
        let scene = Scene::from_toml(
            "seed = 11\n[particles]\ncount = 60\nplacement = \"random\"\n[box]\nkind = \"periodic\"\narea_fraction = 0.1\n\
             [restitution]\nlaw = \"elastic\"\n[run]\ntime = 0.5\nsample_interval = 0.05\n",
        )
        .unwrap();
        assert_cells_match_all_pairs(&scene, 1000);
    }

    #[test]
    fn cells_match_all_pairs_vibrated_default_scene() {
        let scene = default_with(&["particles.count=60", "run.cycles=20"]);
        assert_cells_match_all_pairs(&scene, 3000);
    }

    #[test]
    fn cells_match_all_pairs_vibrated_with_gravity() {
        let scene = default_with(&["particles.count=60", "run.cycles=20", "gravity.g=9.81"]);
        assert_cells_match_all_pairs(&scene, 3000);
    }

    /// The digest of a whole run of `scene`, with `setup` applied to the engine first.
    fn digest_with(scene: &Scene, setup: impl Fn(&mut Engine)) -> Digest {
        let mut e = Engine::new(scene).unwrap();
        setup(&mut e);
        let mut d = Digest::default();
        e.run(scene.duration, &mut d).unwrap();
        e.finish(&mut d).expect("the sink reports no failure");
        d
    }

    /// Prefetching changes only the work: on and off, the event stream is the same bit for
    /// bit (periodic elastic disks, and the paper's scene with its walls, piston and
    /// restitution law).
    #[test]
    fn prefetch_changes_no_event() {
        let scenes = [
            periodic_elastic(9, 400, 0.6, 0.05, 0.005),
            default_with(&["particles.count=300", "run.cycles=4", "run.skip_cycles=1"]),
        ];
        for scene in &scenes {
            let run = |prefetch: bool| digest_with(scene, |e| e.set_prefetch(prefetch));
            let plain = run(false);
            assert!(plain.collisions > 5000, "only {}", plain.collisions);
            let d = run(true);
            assert_eq!((d.hash, d.collisions), (plain.hash, plain.collisions));
        }
    }

    /// Writing the public state only at samples and at the end of a run (the large-N mode,
    /// here forced at small N) changes no event and no sample: the digests equal the default
    /// ones (periodic elastic disks, and the paper's scene, sampled 20 times a cycle), and
    /// the public state after the run is the same bit for bit.
    #[test]
    fn lazy_public_state_changes_no_event() {
        let scenes = [
            periodic_elastic(3, 400, 0.5, 0.05, 0.005),
            default_with(&["particles.count=300", "run.cycles=4", "run.skip_cycles=1"]),
        ];
        for scene in &scenes {
            let run = |lazy: bool| {
                let mut e = Engine::new(scene).unwrap();
                e.lazy_public = lazy;
                let mut d = Digest::default();
                // Stopped between samples, so the end state has flights not yet published.
                e.run(0.73 * scene.duration, &mut d).unwrap();
                let bits: Vec<u64> = (e.state.disks.iter())
                    .flat_map(|k| [k.pos.x, k.pos.y, k.vel.x, k.vel.y, k.t])
                    .map(Real::to_bits)
                    .collect();
                e.run(scene.duration, &mut d).unwrap();
                e.finish(&mut d).expect("the sink reports no failure");
                (d.hash, d.collisions, d.samples, bits)
            };
            let (eager, lazy) = (run(false), run(true));
            assert!(eager.1 > 5000, "only {} collisions", eager.1);
            assert_eq!(lazy, eager);
        }
    }

    /// `flight_at` reads the flight origin in place of the public state unless a sample
    /// advanced the public state since: at every stop of a sampled run (the default scene,
    /// stopped between and at samples), every disk's `flight_at(i, now)` is bit for bit
    /// `state.at(ext[i], now)`, and both branches were taken. (Reading the origin always
    /// fails this test and the golden digests.) The public state is written at every
    /// collision at this N; the large-N mode is [`lazy_public_state_changes_no_event`].
    #[test]
    fn flight_at_is_the_public_state() {
        let scene = default_with(&["particles.count=200", "run.cycles=2", "run.skip_cycles=1"]);
        let mut e = Engine::new(&scene).unwrap();
        assert!(!e.lazy_public);
        let (mut synced, mut plain) = (0u64, 0u64);
        let dt = 0.2 * e.sample_interval();
        for step in 1..=400 {
            e.run(step as Real * dt, &mut ()).unwrap();
            let now = e.now;
            for i in 0..e.hot.len() {
                let want = e.state.at(e.ext[i] as usize, now);
                let got = e.flight_at(i, now);
                let bits = |(p, v): (Vec2, Vec2)| [p.x, p.y, v.x, v.y].map(Real::to_bits);
                assert_eq!(bits(got), bits(want), "disk {i} at step {step}");
                if e.hot[i].synced {
                    synced += 1;
                } else {
                    plain += 1;
                }
            }
        }
        assert!(
            synced > 1000 && plain > 1000,
            "synced {synced}, plain {plain}"
        );
    }

    /// Renumbering the disks in cell order (here every few events, far more often than the
    /// default) changes no event and no sample: every digest equals the never-renumbered one.
    #[test]
    fn renumbering_changes_no_event() {
        let scenes = [
            periodic_elastic(5, 300, 0.5, 0.05, 0.005),
            default_with(&["particles.count=200", "run.cycles=4", "run.skip_cycles=1"]),
            default_with(&[
                "particles.count=200",
                "run.cycles=4",
                "run.skip_cycles=1",
                "gravity.g=9.81",
            ]),
        ];
        for scene in &scenes {
            let run = |period: Option<u64>| digest_with(scene, |e| e.set_renumber_period(period));
            let never = run(None);
            assert!(
                never.collisions > 3000,
                "only {} collisions",
                never.collisions
            );
            for period in [1, 7, 1000] {
                let d = run(Some(period));
                assert_eq!((d.hash, d.collisions), (never.hash, never.collisions));
            }
        }
    }

    /// The grid keeps no cell per disk: the engine derives the cell a disk leaves from the
    /// cell coordinates in its record. So after every kind of move (collisions, wall hits,
    /// crossings in x and y, renumberings) each disk must sit in the slot the grid says, in
    /// the cell its coordinates name, and that cell must contain its position (cells are
    /// half-open; a point on a boundary may sit on either side, hence the 1e-12 m slack), and
    /// the cells must hold N members in all.
    #[test]
    fn cell_store_matches_cell_coordinates() {
        let scenes = [
            periodic_elastic(3, 500, 0.4, 0.05, 0.01),
            default_with(&["particles.count=300", "run.cycles=3", "run.skip_cycles=0"]),
        ];
        for scene in &scenes {
            let mut e = Engine::new(scene).unwrap();
            e.set_renumber_period(Some(997));
            let t_end = scene.duration;
            for k in 1..=4 {
                e.run(t_end * k as Real / 4.0, &mut ()).unwrap();
                assert!(e.stats.crossings > 1000 * k && e.stats.total_collisions() > 1000 * k);
                let n = e.hot.len();
                let (members, counts, cap) = e.cells.raw();
                let total: usize = counts.iter().map(|&c| c as usize).sum();
                assert_eq!(total, n, "cells hold every disk once");
                for i in 0..n {
                    let h = e.hot[i];
                    let c = e.listed_cell(i) as usize;
                    let s = e.cells.slot_of(i as u32);
                    assert!(s < counts[c] as usize, "disk {i}: slot {s} of cell {c}");
                    assert_eq!(members[c * cap + s], i as u32, "disk {i} in cell {c}");
                    // Where the disk is now, wrapped into the box.
                    let (p, _) = e.flight_at(i, e.now);
                    let (x, y) = (p.x.rem_euclid(scene.width), p.y);
                    let cw = e.cells.cw;
                    let ch = e.cells.ch;
                    let ix = wrap_cell(h.cx, e.cells.nx) as Real;
                    assert!(
                        x >= ix * cw - 1e-12 && x <= (ix + 1.0) * cw + 1e-12
                            || (ix == 0.0 && x >= scene.width - 1e-12),
                        "disk {i} at x = {x} outside cell column {ix}"
                    );
                    let iy = if e.cells.periodic_y {
                        wrap_cell(h.cy, e.cells.ny)
                    } else {
                        h.cy
                    } as Real;
                    let y0 = e.cells.y0;
                    if !e.cells.periodic_y {
                        assert!(
                            y >= y0 + iy * ch - 1e-12 && y <= y0 + (iy + 1.0) * ch + 1e-12,
                            "disk {i} at y = {y} outside cell row {iy}"
                        );
                    }
                }
            }
        }
    }

    /// The cluster guard (the paper's "very tight clusters of three particles"), on an exact
    /// three-disk line in a periodic box (r = 0.5): disk 0 moves at 1 m/s onto disk 1, at
    /// rest, with disk 2 resting beside disk 1 at a gap of 0.5·10⁻³ d. With a gap of 10⁻³ d
    /// the impact is elastic and flagged (disk 0 stops, disk 1 leaves at 1 m/s, exactly, the
    /// equal-mass exchange); with 2·10⁻⁴ d disk 2 is outside it and r = 0.5 acts (0.25 and
    /// 0.75 m/s). Then disk 1 strikes disk 2 with disk 0 trailing it by 5·10⁻⁴ d (elastic
    /// first impact: guarded again) or 3.3·10⁻⁴ d (inelastic: outside 2·10⁻⁴ d, not guarded).
    /// The same in the all-pairs search, and with the gap wide enough (0.3 d) for the 5×5
    /// cell block.
    #[test]
    fn the_cluster_guard_makes_an_impact_elastic_beside_a_third_disk_within_its_gap() {
        for (gap, elastic) in [(1e-3, true), (2e-4, false), (0.3, true)] {
            for search in [NeighbourSearch::Cells, NeighbourSearch::AllPairs] {
                let scene = Scene::from_toml(&format!(
                    "[particles]\ncount = 3\n[box]\nkind = \"periodic\"\nwidth = 0.05\nheight = 0.05\n\
                     [restitution]\nlaw = \"constant\"\nr = 0.5\n[collapse_guard]\nenabled = true\n\
                     rule = \"cluster\"\ncluster_gap = {gap}\n[run]\ntime = 0.0025\nsample_interval = 0.001\n"
                ))
                .unwrap();
                assert!(
                    matches!(scene.guard, Guard::Cluster { gap: g, threshold } if g == gap * 0.002 && threshold < 1e-3),
                    "{:?}",
                    scene.guard
                );
                let d = scene.diameter;
                let (x, y) = (0.01, 0.025);
                let pos = vec![
                    Vec2::new(x, y),
                    Vec2::new(x + 1.1 * d, y),
                    Vec2::new(x + 2.1 * d + 0.5e-3 * d, y),
                ];
                let vel = vec![Vec2::new(1.0, 0.0), Vec2::zeros(), Vec2::zeros()];
                let mut e = Engine::from_state(&scene, pos, vel, search);
                let mut hits: Vec<Collision> = Vec::new();
                e.run(scene.duration, &mut hits).unwrap();
                let first = hits[0];
                assert_eq!((first.i, first.j), (0, 1));
                assert!((first.time - 0.1 * d).abs() < 1e-15, "{}", first.time);
                assert_eq!(first.guarded, elastic, "gap {gap}: {first:?}");
                let want = if elastic { (0.0, 1.0) } else { (0.25, 0.75) };
                assert!((first.vel_i.x - want.0).abs() < 1e-12, "{first:?}");
                assert!((first.vel_j.x - want.1).abs() < 1e-12, "{first:?}");
                let second = hits[1];
                assert_eq!((second.i, second.j), (1, 2));
                assert_eq!(second.guarded, elastic, "gap {gap}: {second:?}");
                if !elastic {
                    assert!((second.restitution - 0.5).abs() < 1e-15, "{second:?}");
                }
            }
        }
    }

    /// A sink that keeps the checkpoint the engine hands over at the end of a run.
    #[derive(Default)]
    struct Keep(Option<Checkpoint>);

    impl Sink for Keep {
        fn checkpoint(&mut self, c: &Checkpoint) -> Result<(), crate::sink::SinkError> {
            self.0 = Some(c.clone());
            Ok(())
        }
    }

    /// A run continued from its checkpoint has the events the run would have had without the
    /// stop, bit for bit: the digest (every collision's time, ids, positions, velocities,
    /// impulse and restitution, and every sample) of a run stopped at each of several instants
    /// and continued to the end equals the one-run digest. Stops at a sample instant (the end
    /// of a cycle) and between samples; scenes: the paper's box with its r(v) law, with
    /// gravity, with the TC collapse guard, periodic elastic disks, and the large-N modes
    /// (lazy public state, renumbering, prefetching) forced at small N.
    #[test]
    fn a_run_continued_from_its_checkpoint_is_the_run() {
        let scenes = [
            default_with(&["particles.count=300", "run.cycles=4", "run.skip_cycles=1"]),
            default_with(&[
                "particles.count=200",
                "run.cycles=4",
                "run.skip_cycles=1",
                "gravity.g=9.81",
            ]),
            default_with(&[
                "particles.count=300",
                "run.cycles=4",
                "run.skip_cycles=1",
                "collapse_guard.enabled=true",
                "collapse_guard.rule=\"tc\"",
                "collapse_guard.contact_time=1e-4",
            ]),
            periodic_elastic(5, 300, 0.5, 0.05, 0.005),
        ];
        for (k, scene) in scenes.iter().enumerate() {
            for large in [false, true] {
                let setup = |e: &mut Engine| {
                    if large {
                        e.lazy_public = true;
                        e.set_prefetch(true);
                        e.set_renumber_period(Some(997));
                    }
                };
                let whole = digest_with(scene, setup);
                assert!(whole.collisions > 5000, "only {}", whole.collisions);
                let dt = scene.sample_interval;
                // A sample instant (the end of cycle 2 or sample 20), and between samples.
                let stops = [
                    (scene.duration / 2.0 / dt).round() * dt,
                    0.37 * scene.duration,
                ];
                for stop in stops {
                    let mut d = Digest::default();
                    let mut first = Engine::new(scene).unwrap();
                    setup(&mut first);
                    first.run(stop, &mut d).unwrap();
                    let mut keep = Fanout(&mut d, Keep::default());
                    first.finish(&mut keep).unwrap();
                    let cp = keep.1 .0.expect("finish hands over the checkpoint");
                    assert_eq!(cp.time.to_bits(), first.now().to_bits());
                    let mut next =
                        Engine::from_checkpoint(scene, &cp, NeighbourSearch::Cells).unwrap();
                    setup(&mut next);
                    next.run(scene.duration, &mut d).unwrap();
                    next.finish(&mut d).unwrap();
                    assert_eq!(
                        (d.hash, d.collisions, d.samples),
                        (whole.hash, whole.collisions, whole.samples),
                        "scene {k}, large-N modes {large}, stopped at {stop} s"
                    );
                    // The continued engine counts on: its next collision index is the total.
                    assert_eq!(next.next_index, whole.collisions);
                }
            }
        }
    }

    /// A checkpoint that does not fit the scene is refused with a reason, not run.
    #[test]
    fn a_checkpoint_of_another_scene_is_refused() {
        let scene = default_with(&["particles.count=100", "run.cycles=2", "run.skip_cycles=1"]);
        let mut e = Engine::new(&scene).unwrap();
        e.run(0.5 * scene.duration, &mut ()).unwrap();
        let mut cp = e.checkpoint();
        let other = default_with(&["particles.count=101", "run.cycles=2", "run.skip_cycles=1"]);
        let err = Engine::from_checkpoint(&other, &cp, NeighbourSearch::Cells)
            .err()
            .expect("refused");
        assert!(
            err.0.contains("100 disks") && err.0.contains("101"),
            "{err}"
        );
        let good = cp.clone();
        cp.public[7].vel.x = Real::NAN;
        let err = Engine::from_checkpoint(&scene, &cp, NeighbourSearch::Cells)
            .err()
            .expect("refused");
        assert!(err.0.contains("disk 7"), "{err}");
        // A hostile file's checkpoint: a disk far above the lid, every disk in one place.
        let mut cp = good.clone();
        cp.origin[3].pos.y = 1.0;
        let err = Engine::from_checkpoint(&scene, &cp, NeighbourSearch::Cells)
            .err()
            .expect("refused");
        assert!(err.0.contains("disk 3 is outside the box"), "{err}");
        let mut cp = good;
        let at = cp.origin[0];
        for (o, p) in cp.origin.iter_mut().zip(cp.public.iter_mut()) {
            *o = at;
            *p = at;
        }
        let err = Engine::from_checkpoint(&scene, &cp, NeighbourSearch::Cells)
            .err()
            .expect("refused");
        assert!(err.0.contains("overlap"), "{err}");
    }

    /// The same scene gives the same bytes, run after run.
    #[test]
    fn same_scene_same_digest() {
        let scene = default_with(&["particles.count=200", "run.cycles=5", "run.skip_cycles=1"]);
        let (a, _) = digest_of(&scene, NeighbourSearch::Cells);
        let (b, _) = digest_of(&scene, NeighbourSearch::Cells);
        assert_eq!(a.hash, b.hash);
        assert!(a.collisions > 1000);
    }
}
