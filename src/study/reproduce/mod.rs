//! `vibrobox reproduce`: the sweeps behind every figure of McNamara & Falcon, run as ordinary
//! [sweeps](crate::study::sweep) (so they resume, and their sweep files can be rerun by hand), then
//! every claim of the paper's text measured from the recordings, with its uncertainty and a
//! plain verdict, in `REPRODUCTION.md` with its figures.
//!
//! Eleven sweeps, written to `DIR/sweeps/*.toml` (the first six below; since issue 29 also
//! `seeds`, `v0-scan`, `tc-guard`, `cluster-guard` and `other-r`, [`Protocol`]), and in the full
//! protocol an independent model run in LAMMPS ([`dem`]):
//! - `velocity-law`: r(v), layers × V (Figs. 5a, 6b, 7a, 8; Fig. 4 snapshots);
//! - `constant-r`: r = 0.95, layers × V from 1 to 3 m/s (Fig. 6a);
//! - `gap`: r(v), V = 2 m/s, layers × h − h0 (Figs. 5b, 7b);
//! - `profiles`: r(v), n = 5, V = 1, 2, 3 m/s, every collision recorded (Figs. 9–11);
//! - `box-width`: r(v), V = 2 m/s, layers × L = 10 and 40 cm (the paper's Sec. 2 check that no
//!   result depends on L; the 20 cm points are `velocity-law`'s);
//! - `guard-check`: r(v), a few layers and V with the collapse guard's threshold ten times
//!   lower (does our guard move the results? the failing claims' diagnosis).
//!
//! The first three record snapshots and per-cycle statistics only (`record = "snapshots"`): the
//! wall quantities come from the `/stats` channel, which carries the same per-cycle sums as the
//! full analysis (equal to 1e-9, tested in `tests/sweep.rs`) at a tenth of the disk space.
//! Only the phase-resolved figures need every collision.
//!
//! The code: `protocol` (the grids, as sweep files); `points` (the sweeps' results, and how
//! they are selected and fitted); `claims` (Figs. 4–8, Sec. 4.2 and the box width) and
//! `phase_claims` (Figs. 9–11), each claim with its criterion; `diagnosis` (for each claim that
//! fails, the evidence on its cause); `figures` and `snapshots` (the report's
//! figures, the phase-resolved ones drawn by [`study::figures`](crate::study::figures) as
//! `analyze --plots` draws them); `report` (the Markdown). This file runs them in order.

mod claims;
pub mod dem;
mod diagnosis;
mod figures;
mod phase_claims;
mod points;
mod protocol;
mod report;
mod snapshots;

pub use claims::Claim;
pub use protocol::Protocol;

use crate::study::figures::FigureDir;
use crate::study::sweep::{self, PointResult, RunOptions, Sweep, SweepFile};
use points::Points;
use report::{markdown, Totals};
use std::path::{Path, PathBuf};

/// Errors of `reproduce`.
#[derive(Debug, thiserror::Error)]
pub enum ReproduceError {
    #[error(transparent)]
    Sweep(#[from] sweep::SweepError),
    #[error("{path}: {why}")]
    Write { path: PathBuf, why: String },
    #[error("sweep {name}: {failed} points failed (first: {first})")]
    Failed {
        name: String,
        failed: usize,
        first: String,
    },
    #[error("interrupted; run the same command again to resume")]
    Interrupted,
    #[error("{0}")]
    Data(String),
}

/// Options of a reproduction.
pub struct Options<'a> {
    pub protocol: Protocol,
    pub out: PathBuf,
    pub jobs: usize,
    pub stop: &'a std::sync::atomic::AtomicBool,
    /// The command line, for the report.
    pub command: String,
}

/// What a reproduction did.
pub struct Outcome {
    pub report: PathBuf,
    pub claims: Vec<Claim>,
    pub points: usize,
    pub collisions: u64,
    /// Wall time of this invocation, and the simulation time summed over points (s).
    pub wall_seconds: f64,
    pub simulation_seconds: f64,
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), ReproduceError> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|e| ReproduceError::Write {
            path: d.into(),
            why: e.to_string(),
        })?;
    }
    std::fs::write(path, bytes).map_err(|e| ReproduceError::Write {
        path: path.into(),
        why: e.to_string(),
    })
}

/// Run (or resume) the sweeps, then analyse and write the report. `watch` gets each sweep's
/// name and progress counters.
pub fn run(
    opts: &Options,
    watch: &(dyn Fn(&str, &sweep::Progress) + Sync),
) -> Result<Outcome, ReproduceError> {
    let start = std::time::Instant::now();
    let mut tables: Vec<Table> = Vec::new();
    let mut ran_now = 0usize;
    for (name, file) in opts.protocol.sweeps() {
        let (table, ran) = run_sweep(opts, name, &file, watch)?;
        ran_now += ran;
        tables.push(table);
    }
    let get = |n: &str| -> &[PointResult] {
        tables
            .iter()
            .find(|t| t.0 == n)
            .map(|t| t.2.as_slice())
            .unwrap_or(&[])
    };
    let sweep_of = |n: &str| tables.iter().find(|t| t.0 == n).map(|t| &t.1);
    let dem = match sweep_of("velocity-law") {
        Some(sw) => dem::run(&opts.protocol, sw, &opts.out, opts.jobs, opts.stop),
        None => dem::DemRuns::default(),
    };
    if opts.stop.load(std::sync::atomic::Ordering::SeqCst) {
        return Err(ReproduceError::Interrupted);
    }
    let figs = opts.out.join("figures");
    std::fs::create_dir_all(&figs).map_err(|e| ReproduceError::Write {
        path: figs.clone(),
        why: e.to_string(),
    })?;
    let mut figures = FigureDir::new(&figs);
    let mut claims = Vec::new();
    let measured = Points {
        velocity_law: get("velocity-law"),
        constant_r: get("constant-r"),
        gap: get("gap"),
        profiles: get("profiles"),
        box_width: get("box-width"),
        guard_check: get("guard-check"),
        seeds: get("seeds"),
        v0_scan: get("v0-scan"),
        tc_guard: get("tc-guard"),
        cluster_guard: get("cluster-guard"),
        other_r: get("other-r"),
        dem_twin: get("dem-twin"),
        dem: &dem,
        protocol: &opts.protocol,
    };
    measured.claims(&mut claims);
    measured
        .figures(&mut figures)
        .map_err(ReproduceError::Data)?;
    if let Some(sw) = sweep_of("velocity-law") {
        snapshots::snapshot_figures(sw, measured.velocity_law, &mut figures, &mut claims)
            .map_err(ReproduceError::Data)?;
    }
    let diagnoses = measured.diagnose(&claims);
    let points: usize = tables.iter().map(|t| t.2.len()).sum();
    let collisions: u64 = tables
        .iter()
        .flat_map(|t| &t.2)
        .map(|r| r.recording.collisions)
        .sum();
    let simulation_seconds: f64 = tables
        .iter()
        .flat_map(|t| &t.2)
        .map(|r| r.wall_seconds)
        .sum();
    let wall_seconds = start.elapsed().as_secs_f64();
    let report = opts.out.join("REPRODUCTION.md");
    let md = markdown(
        opts,
        &tables,
        &claims,
        &diagnoses,
        &figures.written,
        &Totals {
            points,
            ran_now,
            collisions,
            simulation_seconds,
            wall_seconds,
            dem_runs: dem.points.len(),
            dem_seconds: dem.points.iter().map(|p| p.result.cpu_seconds).sum(),
        },
    );
    write_file(&report, md.as_bytes())?;
    Ok(Outcome {
        report,
        claims,
        points,
        collisions,
        wall_seconds,
        simulation_seconds,
    })
}

/// A sweep's name, the sweep, and its points' results.
type Table = (&'static str, Sweep, Vec<PointResult>);

/// Write sweep `name`'s file, then run (or resume) it; returns its table and how many points
/// ran now.
fn run_sweep(
    opts: &Options,
    name: &'static str,
    file: &SweepFile,
    watch: &(dyn Fn(&str, &sweep::Progress) + Sync),
) -> Result<(Table, usize), ReproduceError> {
    let sw = sweep_file(&opts.protocol, &opts.out, name, file, true)?;
    let report = sweep::run(
        &sw,
        &RunOptions {
            jobs: opts.jobs,
            shard: None,
            stop: opts.stop,
        },
        |p| watch(name, p),
    );
    if opts.stop.load(std::sync::atomic::Ordering::Relaxed) {
        return Err(ReproduceError::Interrupted);
    }
    if let Some((first, why)) = report.failed.first() {
        return Err(ReproduceError::Failed {
            name: name.into(),
            failed: report.failed.len(),
            first: format!("{first}: {why}"),
        });
    }
    let ran = report.ran.len();
    let table = match report.table {
        Some(t) => t,
        None => sweep::collect(&sw)?,
    };
    Ok(((name, sw, table.results), ran))
}

/// Sweep `name` of the protocol as `DIR/sweeps/NAME.toml` holds it; with `write`, that file is
/// written (as `run` writes it) and read back.
fn sweep_file(
    protocol: &Protocol,
    out: &Path,
    name: &str,
    file: &SweepFile,
    write: bool,
) -> Result<Sweep, ReproduceError> {
    let path = out.join("sweeps").join(format!("{name}.toml"));
    let needs = |mut sw: Sweep| {
        if name == "velocity-law" {
            sw.recordings_needed = snapshots::needed(&sw);
        }
        sw
    };
    if !write {
        return Ok(needs(Sweep::from_file(&path, file)?));
    }
    let text = format!(
        "# Written by `vibrobox reproduce` ({} protocol); rerun with `vibrobox sweep {}`.\n{}",
        protocol.name,
        path.display(),
        toml::to_string(file).map_err(|e| ReproduceError::Data(e.to_string()))?
    );
    write_file(&path, text.as_bytes())?;
    Ok(needs(Sweep::load(&path)?))
}

/// The protocol's sweeps, in the order `run` runs them, for running elsewhere (`reproduce
/// --slurm` packs their points into one job array). With `write`, their files are written to
/// `DIR/sweeps/` as `run` writes them; without, nothing is written.
pub fn sweeps(protocol: &Protocol, out: &Path, write: bool) -> Result<Vec<Sweep>, ReproduceError> {
    protocol
        .sweeps()
        .iter()
        .map(|(name, file)| sweep_file(protocol, out, name, file, write))
        .collect()
}
