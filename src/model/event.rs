//! The public event stream: physical events only (no cell crossings, no bookkeeping).
//!
//! The engine and, later, a recording reader both produce these; every observer consumes them,
//! so a live run and a replay compute the same numbers from the same stream.

use crate::math::{Real, Vec2};
use crate::model::state::State;

/// What a particle hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
#[repr(u8)]
pub enum CollisionKind {
    /// Disk–disk.
    #[default]
    Disk = 0,
    /// Disk–lid (the fixed upper wall).
    Lid = 1,
    /// Disk–piston (the vibrating lower wall).
    Piston = 2,
}

impl CollisionKind {
    pub const ALL: [CollisionKind; 3] = [
        CollisionKind::Disk,
        CollisionKind::Lid,
        CollisionKind::Piston,
    ];

    /// Stable lower-case name, used as a JSON key.
    pub fn name(self) -> &'static str {
        match self {
            CollisionKind::Disk => "disk_disk",
            CollisionKind::Lid => "disk_lid",
            CollisionKind::Piston => "disk_piston",
        }
    }
}

/// Partner id of a wall collision.
pub const WALL: u32 = u32::MAX;

/// One collision, as resolved by the engine. Positions and velocities are those right after the
/// collision, at the contact instant; with them (and the ballistic flight law of
/// [`State::advance`]) the state of every disk can be rebuilt without the engine. The default
/// is a placeholder (collision 0 between disks 0 and 0 at t = 0, all zero).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Collision {
    /// 0-based index of this collision in the run (64-bit: long runs pass 2³²).
    pub index: u64,
    /// Contact time (s).
    pub time: Real,
    pub kind: CollisionKind,
    /// The disk (for disk–disk, the lower id... the one whose event fired; see `j`).
    pub i: u32,
    /// The partner disk, or [`WALL`].
    pub j: u32,
    /// Normal impact speed (m/s), ≥ 0.
    pub impact_speed: Real,
    /// Restitution coefficient applied.
    pub restitution: Real,
    /// True when the collapse guard made this collision elastic.
    pub guarded: bool,
    /// Disk `i` after the collision: position (wrapped into the box) and velocity.
    pub pos_i: Vec2,
    pub vel_i: Vec2,
    /// Disk `j` after the collision; for a wall, the contact point on the wall and its velocity.
    pub pos_j: Vec2,
    pub vel_j: Vec2,
    /// Change of the disks' kinetic energy (J): −loss for disk–disk and lid, the energy
    /// injected (either sign) for the piston.
    pub delta_ke: Real,
    /// Momentum given to disk `i` (kg·m/s); disk `j` receives the opposite.
    pub impulse: Vec2,
}

/// A state sample: the engine synchronises every disk to this instant first, so a sample is
/// also a valid restart point (see [`State`]).
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// Sample number k; the sample time is k·Δt.
    pub index: u64,
    pub time: Real,
    pub state: &'a State,
    /// Piston position and velocity, for vibrated boxes.
    pub piston: Option<(Real, Real)>,
    /// Drive phase φ ∈ [0, 1), for vibrated boxes.
    pub phase: Option<Real>,
}

impl Sample<'_> {
    /// Total kinetic energy (J).
    pub fn kinetic_energy(&self) -> Real {
        self.state.kinetic_energy_at(self.time)
    }
}
