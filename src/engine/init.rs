//! Initial states: random non-overlapping positions (random sequential addition) or a
//! triangular lattice, and Gaussian velocities, all drawn from a ChaCha8 stream seeded by the
//! scene's seed.

use crate::math::{Real, Vec2};
use crate::model::scene::{Placement, Scene, Walls};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Placement failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InitError {
    #[error("{count} disks of diameter {diameter} m do not fit in the {width} × {height} m region (a triangular lattice with spacing ≥ d does not exist); lower particles.count/layers or enlarge the box")]
    DoesNotFit {
        count: usize,
        diameter: Real,
        width: Real,
        height: Real,
    },
    #[error("random placement jammed after {placed} of {count} disks; use particles.placement = \"lattice\" or \"auto\"")]
    Jammed { placed: usize, count: usize },
    /// The scene needs more memory than the machine has (checked before anything is allocated).
    #[error("this box needs {} for its neighbour grid ({} cells, one per diameter²) and its {count} disks, more than {}; lower box.gap, box.lid_height, box.height or drive.amplitude (the grid spans the lid height plus the amplitude), box.width or the disk count, raise box.area_fraction (periodic boxes) or particles.diameter", bytes(*.needs), count_text(*.cells), limit_text(*.limit))]
    TooBig {
        /// Bytes the scene needs.
        needs: f64,
        /// Cells of its neighbour grid.
        cells: f64,
        count: usize,
        /// Bytes this machine has (`None`: the grid's own index range was exceeded).
        limit: Option<f64>,
    },
}

/// Bytes in SI units: `1.2 TB`.
pub fn bytes(b: f64) -> String {
    let units = ["B", "kB", "MB", "GB", "TB", "PB", "EB"];
    let mut v = b;
    for u in units {
        if v < 999.5 {
            return if u == "B" {
                format!("{v:.0} {u}")
            } else {
                format!("{v:.1} {u}")
            };
        }
        v /= 1000.0;
    }
    format!("{b:.2e} B")
}

/// A count, to three significant digits when large: `4.95e14`.
fn count_text(c: f64) -> String {
    if c < 1e6 {
        format!("{c:.0}")
    } else {
        format!("{c:.2e}")
    }
}

fn limit_text(limit: Option<f64>) -> String {
    match limit {
        Some(l) => format!("the {} of memory this machine has", bytes(l)),
        None => format!("the {} cells a grid can index", count_text(MAX_CELLS)),
    }
}

/// Most cells a grid can index (cell numbers are `u32`, coordinates `i32`).
const MAX_CELLS: f64 = u32::MAX as f64;

/// Bytes a cell costs while the run starts: the engine's grid (4 member slots of 4 bytes and
/// a count) and the random placement's grid (an empty `Vec`, 24 bytes).
const BYTES_PER_CELL: f64 = 17.0 + 24.0;

/// Bytes a disk costs, with room to spare (the engine's records, calendar and cell slot are
/// about 150; `simulate --json` reports `engine.bytes_per_particle`).
const BYTES_PER_DISK: f64 = 512.0;

/// The machine's memory (`MemTotal` of `/proc/meminfo`), where the system says.
fn machine_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// The neighbour grid's cell count and the bytes a scene needs, computed in floating point
/// (so that a box of 10¹⁰ m gives a number, not an overflow).
pub fn memory_needed(scene: &Scene) -> (f64, f64) {
    let (nx, ny) = super::cells::grid_size(scene.width, scene.height_span(), scene.diameter);
    let cells = nx * ny;
    (
        cells,
        cells * BYTES_PER_CELL + scene.count as f64 * BYTES_PER_DISK,
    )
}

/// Refuse a scene whose grid the machine cannot hold, before anything is allocated.
pub fn check_memory(scene: &Scene) -> Result<(), InitError> {
    let (cells, needs) = memory_needed(scene);
    let too_big = |limit| InitError::TooBig {
        needs,
        cells,
        count: scene.count,
        limit,
    };
    if !(cells <= MAX_CELLS) {
        return Err(too_big(None));
    }
    match machine_memory() {
        Some(have) if needs > have => Err(too_big(Some(have))),
        _ => Ok(()),
    }
}

/// The region disk centres may occupy at t = 0: x ∈ [0, width), y ∈ [y_lo, y_hi].
struct Region {
    width: Real,
    y_lo: Real,
    y_hi: Real,
    periodic_y: bool,
}

fn region(scene: &Scene) -> Region {
    let r = 0.5 * scene.diameter;
    let pad = scene.diameter * 1e-6;
    match scene.walls {
        // At t = 0 the piston is at its lowest point y = −A.
        Walls::Vibrated { lid, drive } => Region {
            width: scene.width,
            y_lo: -drive.amplitude + r + pad,
            y_hi: lid - r - pad,
            periodic_y: false,
        },
        Walls::Periodic { height } => Region {
            width: scene.width,
            y_lo: 0.0,
            y_hi: height,
            periodic_y: true,
        },
    }
}

/// Random sequential addition with a grid for overlap checks; `None` if it jams.
fn random_positions(scene: &Scene, reg: &Region, rng: &mut ChaCha8Rng) -> Result<Vec<Vec2>, usize> {
    let d = scene.diameter;
    let d2 = d * d * (1.0 + 1e-9);
    let h = reg.y_hi - reg.y_lo;
    let nx = ((reg.width / d).floor() as i64).max(1);
    let ny = ((h / d).floor() as i64).max(1);
    let cw = reg.width / nx as Real;
    let ch = h / ny as Real;
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); (nx * ny) as usize];
    let mut pos: Vec<Vec2> = Vec::with_capacity(scene.count);
    let attempts = 2000;
    for _ in 0..scene.count {
        let mut placed = false;
        for _ in 0..attempts {
            let x = rng.random::<Real>() * reg.width;
            let y = reg.y_lo + rng.random::<Real>() * h;
            let cx = ((x / cw) as i64).min(nx - 1);
            let cy = (((y - reg.y_lo) / ch) as i64).min(ny - 1);
            let mut ok = true;
            'scan: for dy in -1..=1 {
                let yy = cy + dy;
                let yy = if reg.periodic_y {
                    yy.rem_euclid(ny)
                } else if yy < 0 || yy >= ny {
                    continue;
                } else {
                    yy
                };
                for dx in -1..=1 {
                    let xx = (cx + dx).rem_euclid(nx);
                    for &j in &grid[(yy * nx + xx) as usize] {
                        let p = pos[j as usize];
                        let mut ddx = x - p.x;
                        ddx -= reg.width * (ddx / reg.width).round();
                        let mut ddy = y - p.y;
                        if reg.periodic_y {
                            ddy -= h * (ddy / h).round();
                        }
                        if ddx * ddx + ddy * ddy < d2 {
                            ok = false;
                            break 'scan;
                        }
                    }
                }
            }
            if ok {
                grid[(cy * nx + cx) as usize].push(pos.len() as u32);
                pos.push(Vec2::new(x, y));
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(pos.len());
        }
    }
    Ok(pos)
}

/// A triangular lattice of `nx × ny` sites filling the region; the first `count` sites (in a
/// seed-shuffled order) are used.
fn lattice_positions(
    scene: &Scene,
    reg: &Region,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<Vec2>, InitError> {
    let d = scene.diameter;
    let n = scene.count;
    let h = reg.y_hi - reg.y_lo;
    let fail = InitError::DoesNotFit {
        count: n,
        diameter: d,
        width: reg.width,
        height: h + if reg.periodic_y { 0.0 } else { d },
    };
    // Choose the row count maximising the smallest neighbour distance.
    let mut best: Option<(Real, usize, usize)> = None;
    let max_rows = ((h / (0.5 * d)).floor() as usize + 2).min(n.max(1) * 2);
    for ny in 1..=max_rows {
        let nx = n.div_ceil(ny);
        // Periodic y needs an even row count for the shifted rows to tile.
        if reg.periodic_y && ny % 2 == 1 && ny > 1 {
            continue;
        }
        let ax = reg.width / nx as Real;
        let ay = if reg.periodic_y {
            h / ny as Real
        } else if ny > 1 {
            h / (ny - 1) as Real
        } else {
            Real::INFINITY
        };
        let diag = if ny > 1 {
            ((0.5 * ax).powi(2) + ay * ay).sqrt()
        } else {
            Real::INFINITY
        };
        let mut spacing = ax.min(diag);
        // Rows r and r + 2 share their x offsets, so they are 2·a_y apart (in a periodic box
        // row ny − 2 and row 0 too, even for ny = 2). A row count with 2·a_y < d would put
        // disks on top of each other (seen at N = 16384, φ = 0.5: the run stalled at t = 0), so
        // it is skipped. (Skipped rather than folded into `spacing`, so every lattice that was
        // valid before this check is still chosen, bit for bit.)
        if (ny > 2 || (reg.periodic_y && ny == 2)) && 2.0 * ay < d * (1.0 + 1e-9) {
            continue;
        }
        if reg.periodic_y && ny == 1 {
            spacing = spacing.min(h);
        }
        if !reg.periodic_y && ny == 1 && h < 0.0 {
            continue;
        }
        if best.is_none_or(|b| spacing > b.0) {
            best = Some((spacing, nx, ny));
        }
    }
    let (spacing, nx, ny) = best.ok_or(fail.clone())?;
    if spacing < d * (1.0 + 1e-9) {
        return Err(fail);
    }
    let ax = reg.width / nx as Real;
    let ay = if reg.periodic_y {
        h / ny as Real
    } else if ny > 1 {
        h / (ny - 1) as Real
    } else {
        0.0
    };
    let mut sites = Vec::with_capacity(nx * ny);
    for row in 0..ny {
        let shift = if row % 2 == 1 { 0.5 * ax } else { 0.0 };
        let y = if !reg.periodic_y && ny == 1 {
            0.5 * (reg.y_lo + reg.y_hi)
        } else {
            reg.y_lo + row as Real * ay + if reg.periodic_y { 0.5 * ay } else { 0.0 }
        };
        for col in 0..nx {
            sites.push(Vec2::new((col as Real + 0.25) * ax + shift, y));
        }
    }
    // Fisher–Yates with the scene's generator, so partial lattices are not all bottom-heavy.
    for k in (1..sites.len()).rev() {
        let j = rng.random_range(0..=k);
        sites.swap(k, j);
    }
    sites.truncate(n);
    for p in &mut sites {
        p.x = crate::math::wrap(p.x, reg.width);
    }
    Ok(sites)
}

/// Initial positions and velocities for a scene.
pub fn initial_state(scene: &Scene) -> Result<(Vec<Vec2>, Vec<Vec2>), InitError> {
    check_memory(scene)?;
    let mut rng = ChaCha8Rng::seed_from_u64(scene.seed);
    let reg = region(scene);
    let pos = match scene.placement {
        Placement::Lattice => lattice_positions(scene, &reg, &mut rng)?,
        Placement::Random => {
            random_positions(scene, &reg, &mut rng).map_err(|placed| InitError::Jammed {
                placed,
                count: scene.count,
            })?
        }
        Placement::Auto => {
            // Random placement jams near area fraction 0.55 and slows long before: above 0.4
            // go straight to the lattice.
            if scene.area_fraction_at_start() > 0.4 {
                lattice_positions(scene, &reg, &mut rng)?
            } else {
                match random_positions(scene, &reg, &mut rng) {
                    Ok(p) => p,
                    Err(_) => lattice_positions(scene, &reg, &mut rng)?,
                }
            }
        }
    };
    let n = scene.count;
    let mut vel: Vec<Vec2> = (0..n)
        .map(|_| {
            Vec2::new(
                rng.sample::<Real, _>(StandardNormal),
                rng.sample::<Real, _>(StandardNormal),
            )
        })
        .collect();
    if n >= 2 {
        let mean = vel.iter().fold(Vec2::zeros(), |a, b| a + b) / n as Real;
        for v in &mut vel {
            *v -= mean;
        }
    }
    let ms = vel.iter().map(|v| v.norm_squared()).sum::<Real>() / n as Real;
    let scale = if ms > 0.0 {
        scene.init_speed / ms.sqrt()
    } else {
        0.0
    };
    for v in &mut vel {
        *v *= scale;
    }
    Ok((pos, vel))
}

impl Scene {
    /// Area fraction of the region open to disk centres at t = 0 (piston at its lowest).
    pub fn area_fraction_at_start(&self) -> Real {
        let area = match self.walls {
            Walls::Vibrated { lid, drive } => self.width * (lid + drive.amplitude),
            Walls::Periodic { height } => self.width * height,
        };
        self.count as Real * std::f64::consts::PI * self.diameter * self.diameter / 4.0 / area
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Smallest centre distance (minimum image in x, and in y for periodic boxes), all pairs.
    fn min_distance(pos: &[Vec2], width: Real, height: Option<Real>) -> Real {
        let mut best = Real::INFINITY;
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                let mut dx = pos[i].x - pos[j].x;
                dx -= width * (dx / width).round();
                let mut dy = pos[i].y - pos[j].y;
                if let Some(h) = height {
                    dy -= h * (dy / h).round();
                }
                best = best.min((dx * dx + dy * dy).sqrt());
            }
        }
        best
    }

    /// The lattice once ignored that rows r and r + 2 are only 2·a_y apart: N = 16384 disks
    /// at φ = 0.5 started with vertically overlapping pairs and the run stalled at t = 0.
    #[test]
    fn periodic_lattices_never_overlap() {
        for &(count, phi) in &[
            (60usize, 0.5),
            (4096, 0.5),
            (16384, 0.5),
            (1000, 0.7),
            (2000, 0.3),
        ] {
            let toml = format!(
                "[particles]\ncount = {count}\nplacement = \"lattice\"\n[box]\nkind = \"periodic\"\narea_fraction = {phi}\n[restitution]\nlaw = \"elastic\"\n[run]\ntime = 0.1\n"
            );
            let scene = Scene::from_toml(&toml).unwrap();
            let (pos, _) = initial_state(&scene).unwrap();
            let h = match scene.walls {
                Walls::Periodic { height } => height,
                _ => unreachable!(),
            };
            let dmin = min_distance(&pos, scene.width, Some(h));
            assert!(
                dmin >= scene.diameter,
                "N = {count}, φ = {phi}: disks {dmin} apart, diameter {}",
                scene.diameter
            );
        }
    }
}

/// A given starting state (`simulate --start`) that the scene cannot run, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StateError {
    #[error("the state holds {found} disks, the scene {expected} (particles.count): give --set particles.count={found}, or a state of {expected} disks")]
    Count { found: usize, expected: usize },
    #[error(
        "disk {id}: position ({x}, {y}) m or velocity ({vx}, {vy}) m/s is not a finite number"
    )]
    NotFinite {
        id: usize,
        x: Real,
        y: Real,
        vx: Real,
        vy: Real,
    },
    #[error("disk {id} at y = {y} m is outside the box at t = 0: a centre must lie in [{lo}, {hi}] m ({why})")]
    Outside {
        id: usize,
        y: Real,
        lo: Real,
        hi: Real,
        why: &'static str,
    },
    #[error("disks {a} and {b} overlap: their centres are {distance} m apart, less than the diameter {diameter} m")]
    Overlap {
        a: usize,
        b: usize,
        distance: Real,
        diameter: Real,
    },
}

/// Check a starting state for `scene` at t = 0: one disk per particle, finite numbers, every
/// disk inside the box (x is periodic and wrapped; in a vibrated box the piston is at its
/// lowest point, y = −A, at t = 0, and a centre must be a radius from it and from the lid;
/// a periodic box wraps y too) and no two disks closer than a diameter. The tolerance is
/// 10⁻⁹ d: a state rebuilt from a recording holds pairs in contact (exactly a diameter apart
/// but for round-off) and disks touching a wall. O(N) with a grid of diameter-sized cells.
pub fn check_state(scene: &Scene, pos: &[Vec2], vel: &[Vec2]) -> Result<(), StateError> {
    if pos.len() != scene.count || vel.len() != scene.count {
        return Err(StateError::Count {
            found: pos.len(),
            expected: scene.count,
        });
    }
    let d = scene.diameter;
    let tol = 1e-9 * d;
    for (id, (p, v)) in pos.iter().zip(vel).enumerate() {
        if ![p.x, p.y, v.x, v.y].iter().all(|c| c.is_finite()) {
            return Err(StateError::NotFinite {
                id,
                x: p.x,
                y: p.y,
                vx: v.x,
                vy: v.y,
            });
        }
        if let Walls::Vibrated { lid, drive } = scene.walls {
            let (lo, hi) = (-drive.amplitude + 0.5 * d, lid - 0.5 * d);
            if p.y < lo - tol || p.y > hi + tol {
                return Err(StateError::Outside {
                    id,
                    y: p.y,
                    lo,
                    hi,
                    why: "a radius above the piston at its lowest point, y = −A, where it is at t = 0, and a radius below the lid",
                });
            }
        }
    }
    // Wrapped positions in a grid of cells at least a diameter wide.
    let (w, h, y0, periodic_y) = match scene.walls {
        Walls::Vibrated { lid, drive } => {
            (scene.width, lid + drive.amplitude, -drive.amplitude, false)
        }
        Walls::Periodic { height } => (scene.width, height, 0.0, true),
    };
    let wrapped: Vec<Vec2> = pos
        .iter()
        .map(|p| {
            let x = p.x.rem_euclid(w);
            let y = if periodic_y { p.y.rem_euclid(h) } else { p.y };
            Vec2::new(x, y)
        })
        .collect();
    let nx = ((w / d).floor() as i64).max(1);
    let ny = ((h / d).floor() as i64).max(1);
    let (cw, ch) = (w / nx as Real, h / ny as Real);
    let cell = |p: &Vec2| {
        let cx = ((p.x / cw) as i64).clamp(0, nx - 1);
        let cy = (((p.y - y0) / ch).floor() as i64).clamp(0, ny - 1);
        (cx, cy)
    };
    let mut grid: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
    for (i, p) in wrapped.iter().enumerate() {
        grid.entry(cell(p)).or_default().push(i);
    }
    let limit = (d - tol) * (d - tol);
    for (i, p) in wrapped.iter().enumerate() {
        let (cx, cy) = cell(p);
        for dy in -1..=1 {
            for dx in -1..=1 {
                let mut y = cy + dy;
                if periodic_y {
                    y = y.rem_euclid(ny);
                } else if !(0..ny).contains(&y) {
                    continue;
                }
                let x = (cx + dx).rem_euclid(nx);
                for &j in grid.get(&(x, y)).map_or(&[][..], |v| &v[..]) {
                    if j <= i {
                        continue;
                    }
                    let mut s = wrapped[j] - *p;
                    s.x -= w * (s.x / w).round();
                    if periodic_y {
                        s.y -= h * (s.y / h).round();
                    }
                    if s.norm_squared() < limit {
                        return Err(StateError::Overlap {
                            a: i,
                            b: j,
                            distance: s.norm(),
                            diameter: d,
                        });
                    }
                }
            }
        }
    }
    Ok(())
}
