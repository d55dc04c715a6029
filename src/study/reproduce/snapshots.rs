//! Fig. 4 (snapshots at the piston's lowest point, n ≈ 1, 5, 10 at V = 2 m/s) and its claim
//! (a gas at n = 1, a dense cluster against the lid at n = 5 and 10), measured as the area
//! fraction of disks whose centres lie within 4 mm of the lid, averaged over the recorded
//! snapshots after the transient (all at phase 0).

use super::claims::{snapshot_claim, thickness_claim, Claim};
use super::figures::snapshot_figure;
use super::points::close;
use crate::record::schema::Snapshot;
use crate::record::{Item, Reader};
use crate::study::figures::{BoxShape, FigureDir};
use crate::study::sweep::{Point, PointResult, Sweep};

/// The layer counts Fig. 4 shows (the nearest of the sweep's), at V = 2 m/s.
const LAYERS: [f64; 3] = [1.0, 5.0, 10.0];
const VELOCITY: f64 = 2.0;

/// The points of the `velocity-law` sweep `sw` that Fig. 4 shows for `target` layers: those
/// at V = 2 m/s with the sweep's layer count nearest `target`.
fn shown(sw: &Sweep, target: f64) -> impl Iterator<Item = &Point> {
    let n = sw
        .points
        .iter()
        .map(|p| p.scene.layers())
        .min_by(|a, b| (a - target).abs().total_cmp(&(b - target).abs()));
    sw.points.iter().filter(move |p| {
        n.is_some_and(|n| close(p.scene.layers(), n))
            && p.scene
                .drive()
                .is_some_and(|d| close(d.top_speed(), VELOCITY))
    })
}

/// The points of the `velocity-law` sweep `sw` whose recordings Fig. 4 reads (every other
/// point's result stands without its recording, [`Sweep::recordings_needed`]).
pub(super) fn needed(sw: &Sweep) -> Vec<usize> {
    LAYERS
        .iter()
        .flat_map(|&t| shown(sw, t))
        .map(|p| p.index)
        .collect()
}

/// What the snapshots of one point show.
struct NearLid {
    /// The point's layer count.
    n: f64,
    /// Mean area fraction within 4 mm of the lid after the transient (NaN without snapshots
    /// there).
    fraction: f64,
    shape: BoxShape,
    /// Thickness of the dense layer against the lid (m): the distance from the lid to the
    /// first strip, one diameter high, whose mean area fraction falls below 0.4 (NaN without
    /// snapshots after the transient).
    thickness: f64,
    /// The last snapshot recorded.
    last: Box<Snapshot>,
}

/// The area fraction a dense layer keeps (a hard-disk fluid at 0.4 is dense: Henderson's
/// Z = 2.8, collisions dominate transport), and how much of the gap the strips cover.
const DENSE: f64 = 0.4;
const STRIPS: usize = 60;

/// Draw Fig. 4 for n ≈ 1, 5, 10 at V = 2 m/s of the `velocity-law` sweep `sw` (results
/// `rows`), and put its claim first.
pub(super) fn snapshot_figures(
    sw: &Sweep,
    rows: &[PointResult],
    figs: &mut FigureDir,
    claims: &mut Vec<Claim>,
) -> Result<(), String> {
    let mut fractions = Vec::new();
    for target in LAYERS {
        let Some(m) = near_lid(sw, rows, target)? else {
            continue;
        };
        snapshot_figure(figs, m.n, &m.shape, &m.last)?;
        fractions.push((m.n, m.fraction, m.thickness));
    }
    if !fractions.is_empty() {
        let near: Vec<(f64, f64)> = fractions.iter().map(|f| (f.0, f.1)).collect();
        let thick: Vec<(f64, f64)> = fractions.iter().map(|f| (f.0, f.2)).collect();
        claims.insert(0, thickness_claim(&thick));
        claims.insert(0, snapshot_claim(&near));
    }
    Ok(())
}

/// Read the recording of the point at V = 2 m/s with the layer count nearest `target`; `None`
/// when there is no such point, it is not a vibrated box, or it holds no snapshot.
fn near_lid(sw: &Sweep, rows: &[PointResult], target: f64) -> Result<Option<NearLid>, String> {
    let Some(p) = shown(sw, target).next() else {
        return Ok(None);
    };
    let Some(r) = rows.iter().find(|r| r.index == p.index) else {
        return Ok(None);
    };
    let n = r.layers;
    let path = sw.point_dir(p).join(&r.recording.file);
    let mut reader = Reader::open(&path).map_err(|e| e.to_string())?;
    let (lid, skip) = match p.scene.walls {
        crate::model::scene::Walls::Vibrated { lid, .. } => (lid, p.scene.skip),
        _ => return Ok(None),
    };
    let d = p.scene.diameter;
    let mut last = None;
    let (mut sum, mut count) = (0.0, 0u64);
    let disk = std::f64::consts::PI * d * d / 4.0;
    let mut strips = [0u64; STRIPS];
    while let Some(item) = reader.next_item() {
        if let Ok(Item::Snapshot(s)) = item {
            if s.time >= skip {
                let near = s.y.iter().filter(|&&y| y > lid - 4e-3).count();
                sum += near as f64 * disk / (p.scene.width * 4e-3);
                count += 1;
                // Centres in strips one diameter high from the lid down (a disk counted
                // whole in its centre's strip).
                for &y in &s.y {
                    let k = ((lid - y) / d).floor();
                    if k >= 0.0 && (k as usize) < STRIPS {
                        strips[k as usize] += 1;
                    }
                }
            }
            last = Some(s);
        }
    }
    let Some(last) = last else { return Ok(None) };
    let strip_area = p.scene.width * d * count as f64;
    let thickness = if count == 0 {
        f64::NAN
    } else {
        strips
            .iter()
            .position(|&c| (c as f64 * disk / strip_area) < DENSE)
            .map_or(STRIPS as f64 * d, |k| k as f64 * d)
    };
    Ok(Some(NearLid {
        n,
        fraction: if count > 0 {
            sum / count as f64
        } else {
            f64::NAN
        },
        shape: BoxShape {
            width: p.scene.width,
            lid,
            amplitude: 0.025,
            diameter: d,
        },
        thickness,
        last,
    }))
}
