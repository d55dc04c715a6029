//! Particle state with local times, and the one ballistic flight law everything shares.
//!
//! Each disk stores its position and velocity at its own last event (its local time).
//! [`State::advance`] is the canonical update: the engine applies it at every physical event
//! and at every sample, and a replay applies it at the same instants, so a replay rebuilds
//! positions **bit for bit**.

use crate::math::{min_image, wrap, Real, Vec2};

/// Box geometry needed to move and compare disks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    /// Box width L (periodic in x).
    pub width: Real,
    /// Height of a periodic-in-y box; `None` for a box with walls.
    pub periodic_height: Option<Real>,
    /// Disk diameter d.
    pub diameter: Real,
    /// Disk mass m.
    pub mass: Real,
    /// Gravity g along −y (m/s²).
    pub gravity: Real,
}

impl Geometry {
    /// Separation of disk `a` from disk `b` under the minimum-image convention.
    #[inline(always)]
    pub fn separation(&self, a: Vec2, b: Vec2) -> Vec2 {
        let mut d = a - b;
        d.x = min_image(d.x, self.width, 0.5 * self.width);
        if let Some(h) = self.periodic_height {
            d.y = min_image(d.y, h, 0.5 * h);
        }
        d
    }
}

/// One disk: position and velocity at its local time `t`. 40 bytes, read together.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disk {
    pub pos: Vec2,
    pub vel: Vec2,
    pub t: Real,
}

impl Disk {
    /// Position (not wrapped) and velocity at time `t` under gravity `g` along −y.
    #[inline(always)]
    pub fn at(&self, t: Real, g: Real) -> (Vec2, Vec2) {
        let dt = t - self.t;
        let p = self.pos;
        let v = self.vel;
        if g == 0.0 {
            (p + v * dt, v)
        } else {
            (
                Vec2::new(p.x + v.x * dt, p.y + v.y * dt - 0.5 * g * dt * dt),
                Vec2::new(v.x, v.y - g * dt),
            )
        }
    }
}

/// Positions, velocities and local times of every disk.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    pub geometry: Geometry,
    pub disks: Vec<Disk>,
}

impl State {
    /// A state with every disk at local time `t`.
    pub fn new(geometry: Geometry, pos: &[Vec2], vel: &[Vec2], t: Real) -> State {
        State {
            geometry,
            disks: pos
                .iter()
                .zip(vel)
                .map(|(&pos, &vel)| Disk { pos, vel, t })
                .collect(),
        }
    }

    pub fn len(&self) -> usize {
        self.disks.len()
    }

    pub fn is_empty(&self) -> bool {
        self.disks.is_empty()
    }

    /// Position (not wrapped) and velocity of disk `i` at time `t`, without changing anything.
    #[inline(always)]
    pub fn at(&self, i: usize, t: Real) -> (Vec2, Vec2) {
        self.disks[i].at(t, self.geometry.gravity)
    }

    /// Position wrapped into the box, and velocity, of disk `i` at time `t`.
    #[inline]
    pub fn wrapped_at(&self, i: usize, t: Real) -> (Vec2, Vec2) {
        let (mut p, v) = self.at(i, t);
        p.x = wrap(p.x, self.geometry.width);
        if let Some(h) = self.geometry.periodic_height {
            p.y = wrap(p.y, h);
        }
        (p, v)
    }

    /// The canonical update: move disk `i` to time `t` (ballistic flight, then wrap into the
    /// box) and make `t` its local time. Returns the number of box widths and heights the
    /// wrap removed.
    #[inline]
    pub fn advance(&mut self, i: usize, t: Real) -> (i32, i32) {
        let (p, v) = self.at(i, t);
        self.place(i, t, p, v)
    }

    /// The second half of [`State::advance`]: store `(p, v) = self.at(i, t)` (computed by the
    /// caller, who needed it anyway) wrapped into the box, with local time `t`. Returns the
    /// number of box widths and heights the wrap removed.
    #[inline(always)]
    pub fn place(&mut self, i: usize, t: Real, p: Vec2, v: Vec2) -> (i32, i32) {
        let (d, k) = self.placed(t, p, v);
        self.disks[i] = d;
        k
    }

    /// What [`State::place`] stores, and the wraps it removed, without storing it.
    #[inline(always)]
    pub fn placed(&self, t: Real, p: Vec2, v: Vec2) -> (Disk, (i32, i32)) {
        let w = self.geometry.width;
        let x = wrap(p.x, w);
        let kx = if x == p.x {
            0
        } else {
            ((p.x - x) / w).round() as i32
        };
        let (y, ky) = match self.geometry.periodic_height {
            Some(h) => {
                let y = wrap(p.y, h);
                (
                    y,
                    if y == p.y {
                        0
                    } else {
                        ((p.y - y) / h).round() as i32
                    },
                )
            }
            None => (p.y, 0),
        };
        let d = Disk {
            pos: Vec2::new(x, y),
            vel: v,
            t,
        };
        (d, (kx, ky))
    }

    /// Total kinetic energy at time `t` (J).
    pub fn kinetic_energy_at(&self, t: Real) -> Real {
        let m = self.geometry.mass;
        if self.geometry.gravity == 0.0 {
            0.5 * m
                * self
                    .disks
                    .iter()
                    .map(|d| d.vel.norm_squared())
                    .sum::<Real>()
        } else {
            0.5 * m
                * (0..self.len())
                    .map(|i| self.at(i, t).1.norm_squared())
                    .sum::<Real>()
        }
    }

    /// Total momentum at time `t` (kg·m/s).
    pub fn momentum_at(&self, t: Real) -> Vec2 {
        let m = self.geometry.mass;
        (0..self.len())
            .map(|i| self.at(i, t).1)
            .fold(Vec2::zeros(), |a, b| a + b)
            * m
    }

    /// Potential energy m·g·y summed over disks at time `t` (J).
    pub fn potential_energy_at(&self, t: Real) -> Real {
        let g = self.geometry.gravity;
        if g == 0.0 {
            return 0.0;
        }
        let m = self.geometry.mass;
        (0..self.len()).map(|i| m * g * self.at(i, t).0.y).sum()
    }
}

impl crate::model::scene::Scene {
    /// The geometry disks move in.
    pub fn geometry(&self) -> Geometry {
        Geometry {
            width: self.width,
            periodic_height: match self.walls {
                crate::model::scene::Walls::Periodic { height } => Some(height),
                crate::model::scene::Walls::Vibrated { .. } => None,
            },
            diameter: self.diameter,
            mass: self.mass,
            gravity: self.gravity,
        }
    }
}

/// Everything an engine needs to go on from an instant exactly as if it had never stopped:
/// [`crate::engine::Engine::checkpoint`] takes it, `Engine::from_checkpoint` goes on from it,
/// and the recorder stores it at the end of every run (the `/checkpoint` channel), so that a
/// recorded run can be continued (`vibrobox simulate --continue`). Every vector is by
/// external disk id.
///
/// Two states per disk, because the engine keeps two: the *public* state (what a sample and a
/// replay see; a sample advances it, which re-rounds positions) and the *flight origin* (the
/// state just after the disk's last collision, which predictions read, so that they do not
/// depend on when they were made). A continuation that predicted from the public state would
/// find contact times that differ in their last bits.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// The engine's time (s): every event before it has run, none after.
    pub time: Real,
    /// The next sample's index (samples fall at k·Δt).
    pub next_sample: u64,
    /// The next collision's index (the number of collisions so far).
    pub next_index: u64,
    /// The collapse detector's anchor time and the events since it.
    pub stall_anchor: Real,
    pub stall_events: u64,
    /// The public state.
    pub public: Vec<Disk>,
    /// The flight origins.
    pub origin: Vec<Disk>,
    /// Whether a sample advanced the public state since the origin (then the public state is
    /// the disk's state, and the two differ in the last bits; else they are equal).
    pub synced: Vec<bool>,
    /// Each disk's last collision time under the TC collapse guard (−∞ before its first);
    /// empty for the other guards, which keep no such times.
    pub last_collision: Vec<Real>,
}

impl Checkpoint {
    /// Number of disks.
    pub fn len(&self) -> usize {
        self.public.len()
    }

    /// True for a checkpoint of no disks.
    pub fn is_empty(&self) -> bool {
        self.public.is_empty()
    }

    /// The public state as a [`State`] of `geometry`.
    pub fn state(&self, geometry: Geometry) -> State {
        State {
            geometry,
            disks: self.public.clone(),
        }
    }
}
