//! `vibrobox fit`: power laws across recordings.

use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;
use std::path::PathBuf;
use vibrobox::observe::Observer;
use vibrobox::record::{self, Reader};

#[derive(Clone, Copy, PartialEq, Eq, Serialize, Debug)]
pub(crate) enum FitBy {
    /// Piston top speed V (m/s).
    #[serde(rename = "V")]
    V,
    /// Layers n.
    #[serde(rename = "n")]
    N,
    /// Gap h − h0 (m).
    #[serde(rename = "gap")]
    Gap,
}

impl FitBy {
    /// The scene key the parameter is, as `--set` names it.
    fn key(self) -> &'static str {
        match self {
            FitBy::V => "drive.velocity",
            FitBy::N => "particles.layers",
            FitBy::Gap => "box.gap",
        }
    }
}

/// `--by`: the symbol (V, n, gap, h-h0) or the scene key (drive.velocity, particles.layers,
/// box.gap), in any case.
fn parse_by(s: &str) -> Result<FitBy, String> {
    let t: String = s
        .to_lowercase()
        .chars()
        .filter(|c| !c.is_whitespace())
        .collect();
    match t.replace('−', "-").as_str() {
        "v" | "velocity" | "drive.velocity" => Ok(FitBy::V),
        "n" | "layers" | "particles.layers" => Ok(FitBy::N),
        "gap" | "h-h0" | "box.gap" => Ok(FitBy::Gap),
        _ => Err(format!(
            "{s:?} is not a parameter fit knows: V (drive.velocity), n (particles.layers) or gap (box.gap, h − h0), in any case"
        )),
    }
}

#[derive(Args)]
pub(crate) struct FitArgs {
    /// Recordings (.mcap), one per point (a recording followed by its continuations, from
    /// `simulate --continue`, is one point), or sweep folders (or their results.csv or
    /// results.json), whose points' measurements are used as the sweep wrote them.
    #[arg(required = true, num_args = 1..)]
    pub(crate) files: Vec<PathBuf>,
    /// The parameter to fit against: V, n or gap, or its scene key (drive.velocity,
    /// particles.layers, box.gap), in any case.
    #[arg(long, value_parser = parse_by)]
    pub(crate) by: FitBy,
    /// Print JSON.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Serialize)]
pub(crate) struct FitPoint {
    pub(crate) file: PathBuf,
    pub(crate) parameter: f64,
    /// The runs (seeds) this point is the mean of: 1, or several at one parameter value, whose
    /// errors are then the standard error from the spread between them.
    pub(crate) seeds: usize,
    #[serde(skip)]
    seed: u64,
    pub(crate) temperature: f64,
    pub(crate) temperature_err: f64,
    pub(crate) rate_lid: f64,
    pub(crate) rate_lid_err: f64,
    pub(crate) rate_piston: f64,
    pub(crate) rate_piston_err: f64,
    pub(crate) pressure_lid: f64,
    pub(crate) pressure_lid_err: f64,
    /// What, besides the fitted parameter, makes this run's physics (compared across files).
    #[serde(skip)]
    physics: Vec<(&'static str, String)>,
}

/// The guard, as the scene gives it in m/s or s and in the scene's units (a fraction of V,
/// of the period), separated by " | ": two guards are the same rule when either form agrees
/// (a sweep over V with the default fraction of V, or with one threshold in m/s).
fn guard_in_units(scene: &vibrobox::model::scene::Scene) -> String {
    use vibrobox::model::scene::Guard;
    match scene.guard {
        Guard::Off => "off".into(),
        Guard::Speed { threshold } => format!(
            "speed rule below {threshold:.9e} m/s | speed rule below {:.9e} V",
            threshold / scene.speed_unit()
        ),
        Guard::Tc { contact_time } => format!(
            "TC rule at {contact_time:.9e} s | TC rule at {:.9e} periods",
            contact_time / scene.time_unit()
        ),
        Guard::Cluster { gap, threshold } => format!(
            "cluster rule at {gap:.9e} m, below {threshold:.9e} m/s | cluster rule at {:.9e} d, below {:.9e} V",
            gap / scene.diameter,
            threshold / scene.speed_unit()
        ),
    }
}

/// Two values of [`physics`] agree: equal, or for the guard equal in one of its two forms.
fn same(a: &str, b: &str) -> bool {
    a == b || {
        let (a, b): (Vec<&str>, Vec<&str>) = (a.split(" | ").collect(), b.split(" | ").collect());
        a.len() == 2 && b.len() == 2 && (a[0] == b[0] || a[1] == b[1])
    }
}

/// The scene's physics besides `by`: the fields two recordings must share to lie on one
/// curve. Not compared: the seed, the run's length, transient and samples, the initial
/// placement (they change the estimate's noise, not the law), and what the fitted parameter
/// moves (V: the frequency, at a fixed amplitude; n: the count and the lid, at a fixed gap;
/// gap: the lid).
fn physics(scene: &vibrobox::model::scene::Scene, by: FitBy) -> Vec<(&'static str, String)> {
    let drive = scene.drive().expect("checked: a vibrated box");
    let gap = scene.gap().expect("checked: a vibrated box");
    let num = vibrobox::model::scene::num;
    // Values worked out from others (the gap from the lid and the count, V from A and f) to
    // nine digits: the same gap at another n comes back a few ulps off.
    let derived = |x: f64| format!("{x:.9e}");
    let mut out = vec![
        ("particles.diameter", num(scene.diameter)),
        ("particles.mass", num(scene.mass)),
        ("box.width", num(scene.width)),
        ("drive.amplitude", num(drive.amplitude)),
        ("restitution", format!("{:?}", scene.restitution)),
        // The guard in the scene's units (a fraction of V, of the period), as a scene file
        // gives it: the same rule at another V is another threshold in m/s.
        ("collapse_guard", guard_in_units(scene)),
        ("gravity.g", num(scene.gravity)),
    ];
    if by != FitBy::V {
        out.push(("drive.velocity", derived(drive.top_speed())));
    }
    if by != FitBy::N {
        out.push(("particles.count", scene.count.to_string()));
    }
    if by != FitBy::Gap {
        out.push(("box.gap", derived(gap)));
    }
    out
}

/// The inputs as points to measure: each recording, and each point of each sweep folder
/// (`points/<name>/` with its `scene.toml` and sealed `result.json`), in order.
enum Input {
    /// A recording, or a recording and its continuations (`simulate --continue`).
    Recording(Vec<PathBuf>),
    SweepPoint(PathBuf),
}

/// The name of the file `path` continues, if it is a continuation.
fn continues(path: &std::path::Path) -> Option<String> {
    Reader::open(path).ok()?.info.continues.map(|c| c.file)
}

fn inputs(files: &[PathBuf]) -> Result<Vec<Input>> {
    let mut out = Vec::new();
    for f in files {
        let name = f.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let folder = if f.is_dir() {
            Some(f.clone())
        } else if name == "results.csv" || name == "results.json" {
            Some(
                f.parent()
                    .map_or_else(|| PathBuf::from("."), |p| p.to_path_buf()),
            )
        } else {
            None
        };
        let Some(folder) = folder else {
            // A continuation of the file before it joins it: the two are one run.
            if let (Some(Input::Recording(run)), Some(of)) = (out.last_mut(), continues(f)) {
                let last = run.last().expect("a run has a file");
                if last.file_name().and_then(|n| n.to_str()) == Some(of.as_str()) {
                    run.push(f.clone());
                    continue;
                }
            }
            out.push(Input::Recording(vec![f.clone()]));
            continue;
        };
        let points = folder.join("points");
        let mut dirs: Vec<PathBuf> = std::fs::read_dir(&points)
            .with_context(|| {
                format!(
                    "{}: not a sweep folder (no points/ in it)",
                    folder.display()
                )
            })?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_dir())
            .collect();
        dirs.sort();
        if dirs.is_empty() {
            anyhow::bail!("{}: the sweep has no points yet", folder.display());
        }
        out.extend(dirs.into_iter().map(Input::SweepPoint));
    }
    if out.len() < 2 {
        anyhow::bail!("fit needs two points or more (recordings, or a sweep folder's points)");
    }
    Ok(out)
}

/// A sweep point's scene and measurements, as the sweep wrote them; a result that is not
/// sealed (changed by hand, or the point never finished) is refused.
fn sweep_point(
    dir: &std::path::Path,
) -> Result<(
    vibrobox::model::scene::Scene,
    vibrobox::observe::Measurements,
)> {
    let result = dir.join("result.json");
    let text = vibrobox::model::scene::read_input(&result)
        .with_context(|| format!("{}: the point has no result (run the sweep)", dir.display()))?;
    if !vibrobox::study::sweep::sealed(&text) {
        anyhow::bail!(
            "{}: its checksum does not match (changed by hand, or cut short): run the sweep again",
            result.display()
        );
    }
    let r: vibrobox::study::sweep::PointResult = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a sweep point's result", result.display()))?;
    let scene_path = dir.join("scene.toml");
    let scene_text = vibrobox::model::scene::read_input(&scene_path)
        .with_context(|| format!("{}: cannot be read", scene_path.display()))?;
    let scene = vibrobox::model::scene::Scene::from_toml(&scene_text)
        .with_context(|| format!("{}", scene_path.display()))?;
    if scene.drive().is_none() {
        anyhow::bail!("{}: fit needs vibrated-box points", dir.display());
    }
    if !(r.measured.measured_cycles > 0.0) {
        anyhow::bail!(
            "{}: no complete cycle after the transient was measured; fit the others without it",
            dir.display()
        );
    }
    Ok((scene, r.measured))
}

/// A recording's scene and its measurements, replayed on `jobs` cores (the bits do not depend
/// on it; [`record::parts`]) (the intact part of a damaged or cut file, with a warning).
fn recording_point(
    paths: &[PathBuf],
    jobs: usize,
) -> Result<(
    vibrobox::model::scene::Scene,
    vibrobox::observe::Measurements,
)> {
    // A run and its continuations: the last file's scene is the whole run's.
    let path = paths.last().expect("a run has a file").as_path();
    let reader = Reader::open(path)?;
    let scene = reader
        .info
        .scene()
        .with_context(|| format!("{}: recorded scene", path.display()))?;
    drop(reader);
    if scene.drive().is_none() {
        anyhow::bail!("{}: fit needs vibrated-box recordings", path.display());
    }
    let (r, obs, _) = record::parts::replay_merged(paths, &[], jobs, || Observer::new(&scene))?;
    if let Some(d) = &r.damage {
        eprintln!("warning: {}: {d}; using the intact part", path.display());
    } else if !r.complete {
        eprintln!(
            "warning: {}: the recording ends without its final snapshot (cut short); using the part it holds",
            path.display()
        );
    }
    let m = obs.measurements();
    // A file with nothing measured (cut before the transient ended, or holding only `/run`)
    // would enter the fit as zeros.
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
    Ok((scene, m))
}

/// Points at one parameter value (a sweep with a `seed` axis, or recordings of one scene with
/// several seeds) merged into their mean, with the standard error from the spread between the
/// seeds ([`vibrobox::study::sweep::mean_and_error`]) as its error: the fit's exponents then
/// carry the seed-to-seed scatter, which one run's block errors cannot show. The same seed
/// twice at one value is the same run twice, refused.
fn over_seeds(points: Vec<FitPoint>) -> Result<Vec<FitPoint>> {
    use vibrobox::study::sweep::mean_and_error;
    let mut groups: Vec<Vec<FitPoint>> = Vec::new();
    for q in points {
        match groups
            .iter_mut()
            .find(|g| g[0].parameter.to_bits() == q.parameter.to_bits())
        {
            Some(g) => {
                if let Some(o) = g.iter().find(|o| o.seed == q.seed) {
                    anyhow::bail!(
                        "{} and {} are the same run (the same parameter and seed {}): give each once",
                        q.file.display(),
                        o.file.display(),
                        q.seed
                    );
                }
                g.push(q)
            }
            None => groups.push(vec![q]),
        }
    }
    Ok(groups
        .into_iter()
        .map(|mut g| {
            if g.len() == 1 {
                return g.pop().expect("one point");
            }
            let merged = |f: fn(&FitPoint) -> f64| {
                let x: Vec<f64> = g.iter().map(f).collect();
                let (m, e) = mean_and_error(&x);
                (m, e.unwrap_or(f64::NAN))
            };
            let (temperature, temperature_err) = merged(|q| q.temperature);
            let (rate_lid, rate_lid_err) = merged(|q| q.rate_lid);
            let (rate_piston, rate_piston_err) = merged(|q| q.rate_piston);
            let (pressure_lid, pressure_lid_err) = merged(|q| q.pressure_lid);
            let first = &g[0];
            FitPoint {
                file: first.file.clone(),
                parameter: first.parameter,
                seeds: g.len(),
                seed: first.seed,
                temperature,
                temperature_err,
                rate_lid,
                rate_lid_err,
                rate_piston,
                rate_piston_err,
                pressure_lid,
                pressure_lid_err,
                physics: first.physics.clone(),
            }
        })
        .collect())
}

pub(crate) fn fit_cmd(args: FitArgs) -> Result<()> {
    let inputs = inputs(&args.files)?;
    // Points run side by side; each recording's replay takes its share of the cores.
    let cores = vibrobox::study::par::jobs(None);
    let share = (cores / inputs.len().max(1)).max(1);
    let point = |input: &Input| -> Result<FitPoint> {
        let (path, scene, m) = match input {
            Input::Recording(paths) => {
                let (scene, m) = recording_point(paths, share)?;
                (paths.last().expect("a run has a file"), scene, m)
            }
            Input::SweepPoint(dir) => {
                let (scene, m) = sweep_point(dir)?;
                (dir, scene, m)
            }
        };
        let parameter = match args.by {
            FitBy::V => scene.drive().expect("checked: a vibrated box").top_speed(),
            FitBy::N => scene.layers(),
            FitBy::Gap => scene.gap().expect("checked: a vibrated box"),
        };
        Ok(FitPoint {
            file: path.clone(),
            parameter,
            seeds: 1,
            seed: scene.seed,
            temperature: m.temperature,
            temperature_err: m.temperature_err,
            rate_lid: m.rate_lid,
            rate_lid_err: m.rate_lid_err,
            rate_piston: m.rate_piston,
            rate_piston_err: m.rate_piston_err,
            pressure_lid: m.pressure_lid,
            pressure_lid_err: m.pressure_lid_err,
            physics: physics(&scene, args.by),
        })
    };
    // Points in parallel across the cores, results in the files' order.
    let results: Vec<Result<FitPoint>> = vibrobox::study::par::map(&inputs, cores, point);
    let points: Vec<FitPoint> = results.into_iter().collect::<Result<_>>()?;
    // Recordings that differ in anything but the fitted parameter do not lie on one curve
    // (issue 31: n = 4 and n = 8 fitted together gave θ_T = 1.80 ± 1.34 without a word).
    let first = &points[0];
    for q in &points[1..] {
        if let Some(((key, a), (_, b))) = q
            .physics
            .iter()
            .zip(&first.physics)
            .find(|((_, a), (_, b))| !same(a, b))
        {
            anyhow::bail!(
                "{} and {} differ in {key} ({a} against {b}): fit takes recordings that differ only in {} ({}); fit each set on its own",
                q.file.display(),
                first.file.display(),
                match args.by {
                    FitBy::V => "V",
                    FitBy::N => "n",
                    FitBy::Gap => "h − h0",
                },
                args.by.key()
            );
        }
    }
    let points = over_seeds(points)?;
    let p: Vec<f64> = points.iter().map(|q| q.parameter).collect();
    // Each point weighed by its standard error (block averages over cycles); unweighted
    // only where an error is missing (a run too short for blocks).
    let fit = |x: fn(&FitPoint) -> (f64, f64)| {
        let (v, e): (Vec<f64>, Vec<f64>) = points.iter().map(x).unzip();
        vibrobox::observe::fit::weighted_power_law(&p, &v, &e)
            .or_else(|| vibrobox::observe::fit::power_law(&p, &v))
    };
    let fits: Vec<(&str, Option<vibrobox::observe::fit::PowerLaw>)> = vec![
        ("temperature", fit(|q| (q.temperature, q.temperature_err))),
        ("rate_lid", fit(|q| (q.rate_lid, q.rate_lid_err))),
        ("rate_piston", fit(|q| (q.rate_piston, q.rate_piston_err))),
        (
            "pressure_lid",
            fit(|q| (q.pressure_lid, q.pressure_lid_err)),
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
            "{:>12.5e} {:>14.6e} {:>14.6e} {:>14.6e} {:>14.6e}  {}{}",
            q.parameter,
            q.temperature,
            q.rate_lid,
            q.rate_piston,
            q.pressure_lid,
            q.file.display(),
            if q.seeds > 1 {
                format!(
                    " and {} more seeds: their mean, errors from their spread",
                    q.seeds - 1
                )
            } else {
                String::new()
            }
        );
    }
    for (name, f) in fits {
        match f {
            Some(f) => println!(
                "{name:<14} θ = {:.4} ± {:.4}   ({}; prefactor {:.4e}; max |log10 X − fit| = {:.4})",
                f.exponent,
                f.exponent_err,
                match f.chi2 {
                    Some(c) if f.dof > 0 => format!(
                        "weighted by the errors, χ² = {c:.2} for ν = {}, χ²/ν = {:.2}",
                        f.dof,
                        c / f.dof as f64
                    ),
                    Some(_) => "weighted by the errors, two points: no χ²".into(),
                    None => "unweighted: a point has no error".into(),
                },
                f.prefactor,
                f.max_log10_residual
            ),
            None => println!(
                "{name:<14} no fit (needs two distinct positive parameters and positive values)"
            ),
        }
    }
    Ok(())
}
