//! Wall quantities from the `/stats` channel (one record a drive cycle), for recordings that
//! hold snapshots only (`--record snapshots`): `analyze` and the sweeps measure them so.

use super::{block_error, Measurements};
use std::path::Path;

/// Wall quantities from the `/stats` channel of a snapshots-only recording: per-cycle values
/// after the transient (the scene's, or `skip` seconds), their means and block errors (the
/// same estimator as the live run's). Temperature is the per-cycle mean kinetic energy divided by N. Fields a `/stats`
/// message does not carry (virial, overlap, energies at the ends) are NaN. The impacts the
/// collapse guard made elastic after the transient are counted from the collisions, read in
/// the same pass, when the file holds them (0 for a snapshots-only file, which does not).
pub fn measure_from_stats(path: &Path, skip: Option<f64>) -> Result<Measurements, String> {
    measure_run_from_stats(&[path.to_path_buf()], skip)
}

/// [`measure_from_stats`] of a run recorded in several files, a recording and its
/// continuations in order (`simulate --continue`): the `/stats` records of every file, the
/// scene of the last (the whole run's).
pub fn measure_run_from_stats(
    paths: &[std::path::PathBuf],
    skip: Option<f64>,
) -> Result<Measurements, String> {
    use crate::record::{Item, Reader, Source};
    let last = paths.last().ok_or("no file given")?;
    let scene = Reader::open(last)
        .map_err(|e| e.to_string())?
        .info
        .scene()
        .map_err(|e| format!("recorded scene: {e}"))?;
    // The files are checked to continue each other as a replay of them would.
    let mut reader = Source::chain_feed(paths).map_err(|e| e.to_string())?;
    let drive = scene.drive().ok_or("not a vibrated box")?;
    let period = drive.period();
    let skip = skip.unwrap_or(scene.skip);
    let first = (skip / period - 1e-9).ceil() as u64;
    let mut rows: Vec<[f64; 8]> = Vec::new();
    let mut guarded = 0u64;
    while let Some(item) = reader.next_item() {
        match item {
            Ok(Item::Collisions(b)) => {
                guarded += b
                    .time
                    .iter()
                    .zip(&b.kind)
                    .filter(|(t, k)| **t >= skip && **k & crate::record::schema::KIND_GUARDED != 0)
                    .count() as u64;
            }
            Ok(Item::Stats(r, _)) => {
                if r.cycle < first {
                    continue;
                }
                rows.push([
                    r.pressure_lid,
                    r.pressure_piston,
                    r.rate_lid,
                    r.rate_piston,
                    r.disk_collisions as f64,
                    r.kinetic_energy / scene.count as f64,
                    r.energy_injected,
                    r.energy_dissipated,
                ]);
            }
            Ok(_) => {}
            Err(e) => return Err(e.to_string()),
        }
    }
    if rows.is_empty() {
        return Err("no /stats messages after the transient".into());
    }
    let col = |k: usize| rows.iter().map(|r| r[k]).collect::<Vec<f64>>();
    let mean = |k: usize| col(k).iter().sum::<f64>() / rows.len() as f64;
    let tau = rows.len() as f64 * period;
    let l = scene.width;
    let lid_n = (mean(2) * tau).round() as u64;
    let pis_n = (mean(3) * tau).round() as u64;
    let dd_n = col(4).iter().sum::<f64>() as u64;
    Ok(Measurements {
        pressure_lid: mean(0),
        pressure_lid_err: block_error(&col(0)),
        pressure_piston: mean(1),
        pressure_piston_err: block_error(&col(1)),
        rate_lid: mean(2),
        rate_lid_err: block_error(&col(2)),
        rate_piston: mean(3),
        rate_piston_err: block_error(&col(3)),
        mean_impulse_lid: if lid_n > 0 {
            mean(0) * l * tau / lid_n as f64
        } else {
            0.0
        },
        temperature: mean(5),
        temperature_err: block_error(&col(5)),
        pressure_virial: None,
        collisions: super::Counts {
            disk_disk: dd_n,
            disk_lid: lid_n,
            disk_piston: pis_n,
            total: dd_n + lid_n + pis_n,
        },
        guarded_collisions: guarded,
        energy_injected: col(6).iter().sum(),
        energy_dissipated: col(7).iter().sum(),
        energy_start: f64::NAN,
        energy_end: f64::NAN,
        energy_balance_error: f64::NAN,
        max_overlap: f64::NAN,
        measured_time: tau,
        measured_cycles: rows.len() as f64,
        samples: 0,
    })
}
