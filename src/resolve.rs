//! Collision rules as pure functions, shared by the engine and by the replay of a recording so
//! that both produce the same bits by construction.

use crate::math::{Real, Vec2};

/// Smooth equal disks: with `n` the unit normal from j to i, `gn = (v_i − v_j)·n < 0` and
/// restitution `r`, the outgoing velocities v_i − δn and v_j + δn with δ = (1 + r)·gn/2, and
/// the kinetic energy change −(m/4)(1 − r²)·gn².
#[inline]
pub fn resolve_disk_disk(
    vi: Vec2,
    vj: Vec2,
    n: Vec2,
    gn: Real,
    r: Real,
    mass: Real,
) -> (Vec2, Vec2, Real) {
    let delta = 0.5 * (1.0 + r) * gn;
    (
        vi - n * delta,
        vj + n * delta,
        -0.25 * mass * (1.0 - r * r) * gn * gn,
    )
}

/// A disk on a wall of infinite mass, normal along y, approach speed `w > 0`: the lid
/// (`lid = true`, wall at rest) sends it back at v_y' = −r·w; the piston at v_y' = v_wall + r·w.
/// v_x is unchanged.
#[inline]
pub fn resolve_disk_wall(v: Vec2, w: Real, wall_v: Real, r: Real, lid: bool) -> Vec2 {
    let vy = if lid { -r * w } else { wall_v + r * w };
    Vec2::new(v.x, vy)
}
