//! Collision rules as pure functions, shared by the engine and by the replay of a recording so
//! that both produce the same bits by construction: the outgoing velocities and the reported
//! [`Collision`] (energy change, impulse, contact point) come from one place.

use crate::math::{Real, Vec2};
use crate::model::event::{Collision, CollisionKind, WALL};

/// What identifies a collision, besides its geometry.
#[derive(Debug, Clone, Copy)]
pub struct Contact {
    pub index: u64,
    pub time: Real,
    pub i: u32,
    /// The partner disk (ignored for walls).
    pub j: u32,
    pub restitution: Real,
    pub guarded: bool,
    pub mass: Real,
}

/// Smooth equal disks: with `n` the unit normal from j to i, `gn = (v_i − v_j)·n < 0` and
/// restitution r, the outgoing velocities v_i − δn and v_j + δn with δ = (1 + r)·gn/2, and
/// the kinetic energy change −(m/4)(1 − r²)·gn². Positions are those at contact.
#[inline]
pub fn collide_disk_disk(
    c: Contact,
    pi: Vec2,
    vi: Vec2,
    pj: Vec2,
    vj: Vec2,
    n: Vec2,
    gn: Real,
) -> Collision {
    let (r, m) = (c.restitution, c.mass);
    let delta = 0.5 * (1.0 + r) * gn;
    let (vi2, vj2) = (vi - n * delta, vj + n * delta);
    Collision {
        index: c.index,
        time: c.time,
        kind: CollisionKind::Disk,
        i: c.i,
        j: c.j,
        impact_speed: -gn,
        restitution: r,
        guarded: c.guarded,
        pos_i: pi,
        vel_i: vi2,
        pos_j: pj,
        vel_j: vj2,
        delta_ke: -0.25 * m * (1.0 - r * r) * gn * gn,
        impulse: (vi2 - vi) * m,
    }
}

/// A disk on a wall of infinite mass, normal along y, approach speed `w > 0`: the lid (at
/// rest) sends it back at v_y' = −r·w, the piston at v_y' = v_wall + r·w; v_x is unchanged.
/// The wall's contact point is (x of the disk, `wall_y`).
#[inline]
pub fn collide_disk_wall(
    c: Contact,
    kind: CollisionKind,
    p: Vec2,
    v: Vec2,
    w: Real,
    wall_y: Real,
    wall_v: Real,
) -> Collision {
    let (r, m) = (c.restitution, c.mass);
    let vy2 = if kind == CollisionKind::Lid {
        -r * w
    } else {
        wall_v + r * w
    };
    let v2 = Vec2::new(v.x, vy2);
    Collision {
        index: c.index,
        time: c.time,
        kind,
        i: c.i,
        j: WALL,
        impact_speed: w,
        restitution: r,
        guarded: c.guarded,
        pos_i: p,
        vel_i: v2,
        pos_j: Vec2::new(p.x, wall_y),
        vel_j: Vec2::new(0.0, wall_v),
        delta_ke: 0.5 * m * (vy2 * vy2 - v.y * v.y),
        impulse: Vec2::new(0.0, m * (vy2 - v.y)),
    }
}
