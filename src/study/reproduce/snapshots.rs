//! Fig. 4 (snapshots at the piston's lowest point, n ≈ 1, 5, 10 at V = 2 m/s) and its claim
//! (a gas at n = 1, a dense cluster against the lid at n = 5 and 10), measured as the area
//! fraction of disks whose centres lie within 4 mm of the lid, averaged over the recorded
//! snapshots after the transient (all at phase 0).

use super::claims::{snapshot_claim, Claim};
use super::figures::snapshot_figure;
use super::points::{close, Points};
use crate::record::schema::Snapshot;
use crate::record::{Item, Reader};
use crate::study::figures::{BoxShape, FigureDir};
use crate::study::sweep::{PointResult, Sweep};

/// What the snapshots of one point show.
struct NearLid {
    /// The point's layer count.
    n: f64,
    /// Mean area fraction within 4 mm of the lid after the transient (NaN without snapshots
    /// there).
    fraction: f64,
    shape: BoxShape,
    /// The last snapshot recorded.
    last: Box<Snapshot>,
}

/// Draw Fig. 4 for n ≈ 1, 5, 10 at V = 2 m/s of the `velocity-law` sweep `sw` (results
/// `rows`), and put its claim first.
pub(super) fn snapshot_figures(
    sw: &Sweep,
    rows: &[PointResult],
    figs: &mut FigureDir,
    claims: &mut Vec<Claim>,
) -> Result<(), String> {
    let mut fractions = Vec::new();
    for target in [1.0, 5.0, 10.0] {
        let Some(m) = near_lid(sw, rows, target)? else {
            continue;
        };
        snapshot_figure(figs, m.n, &m.shape, &m.last)?;
        fractions.push((m.n, m.fraction));
    }
    if !fractions.is_empty() {
        claims.insert(0, snapshot_claim(&fractions));
    }
    Ok(())
}

/// Read the recording of the point at V = 2 m/s with the layer count nearest `target`; `None`
/// when there is no such point, it is not a vibrated box, or it holds no snapshot.
fn near_lid(sw: &Sweep, rows: &[PointResult], target: f64) -> Result<Option<NearLid>, String> {
    let Some(n) = Points::nearest(rows, target) else {
        return Ok(None);
    };
    let Some(r) = rows
        .iter()
        .find(|r| close(r.layers, n) && close(r.velocity, 2.0))
    else {
        return Ok(None);
    };
    let Some(p) = sw.points.iter().find(|p| p.index == r.index) else {
        return Ok(None);
    };
    let path = sw.point_dir(p).join(&r.recording.file);
    let mut reader = Reader::open(&path).map_err(|e| e.to_string())?;
    let (lid, skip) = match p.scene.walls {
        crate::model::scene::Walls::Vibrated { lid, .. } => (lid, p.scene.skip),
        _ => return Ok(None),
    };
    let d = p.scene.diameter;
    let mut last = None;
    let (mut sum, mut count) = (0.0, 0u64);
    while let Some(item) = reader.next_item() {
        if let Ok(Item::Snapshot(s)) = item {
            if s.time >= skip {
                let near = s.y.iter().filter(|&&y| y > lid - 4e-3).count();
                sum += near as f64 * std::f64::consts::PI * d * d / 4.0 / (p.scene.width * 4e-3);
                count += 1;
            }
            last = Some(s);
        }
    }
    let Some(last) = last else { return Ok(None) };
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
        last,
    }))
}
