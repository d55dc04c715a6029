//! `vibrobox fit`: power laws across recordings.

use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;
use std::path::PathBuf;
use vibrobox::model::scene::Walls;
use vibrobox::observe::Observer;
use vibrobox::record::{self, Reader};

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
pub(crate) enum FitBy {
    /// Piston top speed V (m/s).
    #[value(name = "V")]
    V,
    /// Layers n.
    #[value(name = "n")]
    N,
    /// Gap h − h0 (m).
    #[value(name = "gap")]
    Gap,
}

#[derive(Args)]
pub(crate) struct FitArgs {
    /// Recordings (.mcap), one per point.
    #[arg(required = true, num_args = 2..)]
    pub(crate) files: Vec<PathBuf>,
    /// The parameter to fit against.
    #[arg(long, value_enum)]
    pub(crate) by: FitBy,
    /// Print JSON.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Serialize)]
pub(crate) struct FitPoint {
    pub(crate) file: PathBuf,
    pub(crate) parameter: f64,
    pub(crate) temperature: f64,
    pub(crate) rate_lid: f64,
    pub(crate) rate_piston: f64,
    pub(crate) pressure_lid: f64,
}

pub(crate) fn fit_cmd(args: FitArgs) -> Result<()> {
    let point = |path: &PathBuf| -> Result<FitPoint> {
        let reader = Reader::open(path)?;
        let scene = reader
            .info
            .scene()
            .with_context(|| format!("{}: recorded scene", path.display()))?;
        drop(reader);
        let Some(drive) = scene.drive() else {
            anyhow::bail!("{}: fit needs vibrated-box recordings", path.display());
        };
        let mut obs = Observer::new(&scene);
        let r = record::replay(path, &mut obs)?;
        if let Some(d) = &r.damage {
            eprintln!("warning: {}: {d}; using the intact part", path.display());
        } else if !r.complete {
            eprintln!(
                "warning: {}: the recording ends without its final snapshot (cut short); using the part it holds",
                path.display()
            );
        }
        let m = obs.measurements();
        // A file with nothing measured (cut before the transient ended, or holding only
        // `/run`) would enter the fit as zeros.
        if !(m.measured_cycles > 0.0) {
            anyhow::bail!(
                "{}: no complete cycle after the transient to measure ({}); fit the other files without it",
                path.display(),
                match &r.damage {
                    Some(_) => "the file is damaged before it",
                    None => "the run is shorter than its transient",
                }
            );
        }
        let parameter = match args.by {
            FitBy::V => drive.top_speed(),
            FitBy::N => scene.layers(),
            FitBy::Gap => match scene.walls {
                Walls::Vibrated { lid, .. } => lid - scene.layers() * scene.diameter,
                Walls::Periodic { .. } => unreachable!("checked above"),
            },
        };
        Ok(FitPoint {
            file: path.clone(),
            parameter,
            temperature: m.temperature,
            rate_lid: m.rate_lid,
            rate_piston: m.rate_piston,
            pressure_lid: m.pressure_lid,
        })
    };
    // Points in parallel across the cores, results in the files' order.
    let results: Vec<Result<FitPoint>> =
        vibrobox::study::par::map(&args.files, vibrobox::study::par::jobs(None), point);
    let points: Vec<FitPoint> = results.into_iter().collect::<Result<_>>()?;
    let p: Vec<f64> = points.iter().map(|q| q.parameter).collect();
    let fits: Vec<(&str, Option<vibrobox::observe::fit::PowerLaw>)> = vec![
        (
            "temperature",
            vibrobox::observe::fit::power_law(
                &p,
                &points.iter().map(|q| q.temperature).collect::<Vec<_>>(),
            ),
        ),
        (
            "rate_lid",
            vibrobox::observe::fit::power_law(
                &p,
                &points.iter().map(|q| q.rate_lid).collect::<Vec<_>>(),
            ),
        ),
        (
            "rate_piston",
            vibrobox::observe::fit::power_law(
                &p,
                &points.iter().map(|q| q.rate_piston).collect::<Vec<_>>(),
            ),
        ),
        (
            "pressure_lid",
            vibrobox::observe::fit::power_law(
                &p,
                &points.iter().map(|q| q.pressure_lid).collect::<Vec<_>>(),
            ),
        ),
    ];
    if args.json {
        #[derive(Serialize)]
        struct Out<'a> {
            by: FitBy,
            points: &'a [FitPoint],
            fits: std::collections::BTreeMap<&'a str, Option<vibrobox::observe::fit::PowerLaw>>,
        }
        let out = Out {
            by: args.by,
            points: &points,
            fits: fits.iter().cloned().collect(),
        };
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!(
        "{:>12} {:>14} {:>14} {:>14} {:>14}  file",
        "parameter", "T [J]", "C_up [1/s]", "C_low [1/s]", "P [N/m]"
    );
    for q in &points {
        println!(
            "{:>12.5e} {:>14.6e} {:>14.6e} {:>14.6e} {:>14.6e}  {}",
            q.parameter,
            q.temperature,
            q.rate_lid,
            q.rate_piston,
            q.pressure_lid,
            q.file.display()
        );
    }
    for (name, f) in fits {
        match f {
            Some(f) => println!(
                "{name:<14} θ = {:.4} ± {:.4}   (prefactor {:.4e}; max |log10 X − fit| = {:.4})",
                f.exponent, f.exponent_err, f.prefactor, f.max_log10_residual
            ),
            None => println!(
                "{name:<14} no fit (needs two distinct positive parameters and positive values)"
            ),
        }
    }
    Ok(())
}
