//! The figures that `vibrobox analyze --plots` and `vibrobox reproduce` both draw, defined once:
//! kinetic energy against phase (and divided by V), profiles against height, the hydrodynamic /
//! thermal split, and snapshots of the box (the paper's Figs. 4, 9, 10 and 11). Each takes the
//! curves to draw and the words that differ between the two (title, labels, axis range);
//! [`analyze`] is the set `analyze --plots` writes for one recording.
//!
//! The computation lives in [`observe::profiles`](crate::observe::profiles); this module only
//! draws, with the toolkit of [`plot`](crate::study::plot).

use crate::observe::profiles::{AnalysisReport, Profile};
use crate::study::plot::{save, snapshot_svg, Plot, Series, PALETTE};
use std::path::Path;

/// The figures written into a folder, each as `stem.svg` and `stem.png`, with a caption.
pub struct FigureDir<'a> {
    dir: &'a Path,
    /// (stem, caption) of each figure written, in order.
    pub written: Vec<(String, String)>,
}

impl<'a> FigureDir<'a> {
    pub fn new(dir: &'a Path) -> Self {
        FigureDir {
            dir,
            written: Vec::new(),
        }
    }

    /// Write `svg` as `stem.svg` and `stem.png`, and record it with its caption.
    pub fn put(&mut self, svg: String, stem: &str, caption: String) -> Result<(), String> {
        save(&svg, self.dir, stem).map_err(|e| e.to_string())?;
        self.written.push((stem.to_string(), caption));
        Ok(())
    }
}

/// A solid curve without markers in colour `color` of the palette (taken modulo its length).
pub fn line(label: String, x: Vec<f64>, y: Vec<f64>, color: usize, dashed: bool) -> Series {
    Series {
        label,
        x,
        y,
        color: PALETTE[color % PALETTE.len()].into(),
        dashed,
        markers: false,
        err: None,
    }
}

/// [`line()`] with a band of ±1 standard error (`err`, one per point).
pub fn line_err(
    label: String,
    x: Vec<f64>,
    y: Vec<f64>,
    err: Vec<f64>,
    color: usize,
    dashed: bool,
) -> Series {
    Series {
        err: Some(err),
        ..line(label, x, y, color, dashed)
    }
}

/// The walls on a height axis in mm: the piston's travel [−A, 0] shaded, the lid a line.
fn wall_marks(walls: Option<(f64, f64)>) -> Vec<crate::study::plot::Mark> {
    use crate::study::plot::Mark;
    match walls {
        Some((amplitude, lid)) => vec![
            Mark {
                x: -1e3 * amplitude,
                to: Some(0.0),
                label: "piston's travel".into(),
            },
            Mark {
                x: 1e3 * lid,
                to: None,
                label: "lid".into(),
            },
        ],
        None => Vec::new(),
    }
}

/// One curve of a quantity against drive phase: `values[k]` at `phase[k]` over one cycle.
pub struct PhaseCurve<'a> {
    pub label: String,
    pub phase: &'a [f64],
    pub values: Vec<f64>,
    /// The standard error of each value (drawn as a band), if known.
    pub err: Option<Vec<f64>>,
    /// Palette index.
    pub color: usize,
}

/// What a kinetic-energy-against-phase figure shows.
#[derive(Clone, Copy)]
pub enum PhaseEnergy {
    /// The total kinetic energy (Fig. 9).
    Total,
    /// The total kinetic energy divided by the drive's top speed V (Fig. 9 inset).
    OverV,
}

/// Kinetic energy against drive phase, each curve closed over the cycle (its first value
/// repeated at φ = 1); `subject` ends the title ("n = 5", "n = 5, V = 2 m/s").
pub fn kinetic_vs_phase(what: PhaseEnergy, subject: &str, curves: Vec<PhaseCurve>) -> String {
    let (title, xlabel, ylabel) = match what {
        PhaseEnergy::Total => (
            "Total kinetic energy against phase",
            "drive phase φ (0: piston lowest, 1/2: highest)",
            "kinetic energy (J)",
        ),
        PhaseEnergy::OverV => (
            "Kinetic energy divided by V",
            "drive phase φ",
            "kinetic energy / V (J·s/m)",
        ),
    };
    let series = curves
        .into_iter()
        .map(|c| {
            let mut x = c.phase.to_vec();
            x.push(1.0);
            let mut y = c.values;
            y.push(y[0]);
            match c.err {
                Some(mut e) => {
                    e.push(e[0]);
                    line_err(c.label, x, y, e, c.color, false)
                }
                None => line(c.label, x, y, c.color, false),
            }
        })
        .collect();
    Plot {
        title: format!("{title}, {subject}"),
        xlabel: xlabel.into(),
        ylabel: ylabel.into(),
        series,
        xrange: Some((0.0, 1.0)),
        ..Default::default()
    }
    .svg()
}

/// The one height origin of every output (`state`, `analyze --csv`, the summary, the figures,
/// the Python frames): y = 0 at the piston's highest position, where the scene measures the
/// lid height h from (the paper's convention for h); the piston moves in [−A, 0]. The paper's
/// figures measure height from the piston's lowest position: their y is this y + A.
const HEIGHT: &str = "y (mm) above the piston's highest position (the piston moves below 0)";

/// Strip heights of a profile in mm, from the piston's highest position.
fn heights_mm(p: &Profile) -> Vec<f64> {
    p.y.iter().map(|y| 1e3 * y).collect()
}

/// Which profile a height figure shows.
#[derive(Clone, Copy)]
pub enum ProfileOf {
    /// Kinetic energy per strip (Fig. 10).
    Kinetic,
    /// Disks per strip.
    Density,
}

/// One profile against height.
pub struct HeightCurve<'a> {
    pub label: String,
    pub profile: &'a Profile,
    /// Palette index.
    pub color: usize,
}

/// Profiles against height y above the piston's highest position (mm), each with a band of
/// ±1 standard error; `xrange` in mm, or the data's range; `walls` (A, lid) in m marks the
/// piston's travel and the lid.
pub fn height_profiles(
    of: ProfileOf,
    title: String,
    curves: Vec<HeightCurve>,
    xrange: Option<(f64, f64)>,
    walls: Option<(f64, f64)>,
) -> String {
    let ylabel = match of {
        ProfileOf::Kinetic => "kinetic energy per strip (J)",
        ProfileOf::Density => "disks per strip (area-weighted)",
    };
    let series = curves
        .into_iter()
        .map(|c| {
            let (y, e) = match of {
                ProfileOf::Kinetic => (c.profile.kinetic.clone(), c.profile.kinetic_err.clone()),
                ProfileOf::Density => (c.profile.density.clone(), c.profile.density_err.clone()),
            };
            line_err(c.label, heights_mm(c.profile), y, e, c.color, false)
        })
        .collect();
    Plot {
        title,
        xlabel: HEIGHT.into(),
        ylabel: ylabel.into(),
        series,
        xrange,
        marks: wall_marks(walls),
        ..Default::default()
    }
    .svg()
}

/// Hydrodynamic (solid) and thermal (dashed) energy against height at each profile's phase,
/// one colour per phase; `phase` labels a phase ("φ = 0.30"). The split is
/// [`Profile::split`]'s: the unbiased ensemble estimator, drawn without bands (the block
/// errors are the per-instant estimator's), or, for older results, the per-instant one with
/// its bands.
pub fn hydro_thermal(
    title: String,
    profiles: &[Profile],
    phase: &dyn Fn(f64) -> String,
    xrange: Option<(f64, f64)>,
    walls: Option<(f64, f64)>,
) -> String {
    let mut series = Vec::new();
    for (k, p) in profiles.iter().enumerate() {
        let x = heights_mm(p);
        let at = phase(p.phase);
        let (h, t, unbiased) = p.split();
        if unbiased {
            series.push(line(format!("hydrodynamic, {at}"), x.clone(), h, k, false));
            series.push(line(format!("thermal, {at}"), x, t, k, true));
        } else {
            series.push(line_err(
                format!("hydrodynamic, {at}"),
                x.clone(),
                h,
                p.hydrodynamic_err.clone(),
                k,
                false,
            ));
            series.push(line_err(
                format!("thermal, {at}"),
                x,
                t,
                p.thermal_err.clone(),
                k,
                true,
            ));
        }
    }
    Plot {
        title,
        xlabel: HEIGHT.into(),
        ylabel: "energy per strip (J)".into(),
        series,
        xrange,
        marks: wall_marks(walls),
        ..Default::default()
    }
    .svg()
}

/// The box a snapshot is drawn in (lengths in metres, piston frame).
pub struct BoxShape {
    pub width: f64,
    pub lid: f64,
    pub amplitude: f64,
    pub diameter: f64,
}

/// A snapshot of the box (Fig. 4): disks at (`x`, `y`), the piston at `piston_y`.
pub fn snapshot(title: &str, shape: &BoxShape, piston_y: f64, x: &[f64], y: &[f64]) -> String {
    snapshot_svg(
        title,
        shape.width,
        shape.lid,
        piston_y,
        shape.amplitude,
        shape.diameter,
        x,
        y,
    )
}

/// Write the analysis figures (SVG and PNG) of the recording at `paths` (one file, or a run and its continuations), analysed as `r`, into
/// `dir`: kinetic energy against phase (and divided by V), energy and density against height at
/// the profile phases, hydrodynamic against thermal energy, and a snapshot of the box at the
/// piston's lowest point (the paper's Figs. 4, 9, 10 and 11). Returns the files written.
pub fn analyze(
    paths: &[std::path::PathBuf],
    r: &AnalysisReport,
    dir: &Path,
) -> Result<Vec<String>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let scene = crate::model::scene::SceneFile::validate(&r.scene).map_err(|e| e.to_string())?;
    let drive = scene.drive().ok_or("not a vibrated box")?;
    let lid = match scene.walls {
        crate::model::scene::Walls::Vibrated { lid, .. } => lid,
        crate::model::scene::Walls::Periodic { .. } => return Err("not a vibrated box".into()),
    };
    let a = drive.amplitude;
    let tag = format!(
        "n = {}, V = {} m/s",
        trim(scene.layers()),
        trim(drive.top_speed())
    );
    let mut figs = FigureDir::new(dir);
    let one = |label: &str, values: &[f64], err: Vec<f64>, color: usize| {
        vec![PhaseCurve {
            label: label.into(),
            phase: &r.phase,
            values: values.to_vec(),
            err: Some(err),
            color,
        }]
    };
    figs.put(
        kinetic_vs_phase(
            PhaseEnergy::Total,
            &tag,
            one(
                "⟨E_kin⟩ over cycles",
                &r.kinetic_vs_phase,
                r.kinetic_vs_phase_err.clone(),
                0,
            ),
        ),
        "kinetic_vs_phase",
        String::new(),
    )?;
    figs.put(
        kinetic_vs_phase(
            PhaseEnergy::OverV,
            &tag,
            one(
                "⟨E_kin⟩ / V",
                &r.kinetic_vs_phase_over_v,
                r.kinetic_vs_phase_err
                    .iter()
                    .map(|e| e / r.velocity)
                    .collect(),
                1,
            ),
        ),
        "kinetic_vs_phase_over_v",
        String::new(),
    )?;
    let at_phases = || {
        r.profiles
            .iter()
            .enumerate()
            .map(|(k, p)| HeightCurve {
                label: format!("φ = {:.2}", p.phase),
                profile: p,
                color: k,
            })
            .collect()
    };
    // The box's extent in y: the piston's lowest position to the lid.
    let box_mm = Some((-1e3 * a, 1e3 * lid));
    let strip = trim(1e3 * scene_strip(r));
    for (of, title, stem) in [
        (
            ProfileOf::Kinetic,
            format!("Kinetic energy in {strip} mm strips, {tag}"),
            "energy_profiles",
        ),
        (
            ProfileOf::Density,
            format!("Disks per strip against height, {tag}"),
            "density_profiles",
        ),
    ] {
        figs.put(
            height_profiles(of, title, at_phases(), box_mm, Some((a, lid))),
            stem,
            String::new(),
        )?;
    }
    figs.put(
        hydro_thermal(
            format!("Hydrodynamic (solid), thermal (dashed), {tag}"),
            &r.profiles,
            &|p| format!("φ = {p:.2}"),
            box_mm,
            Some((a, lid)),
        ),
        "hydro_thermal",
        String::new(),
    )?;
    let shape = BoxShape {
        width: scene.width,
        lid,
        amplitude: a,
        diameter: scene.diameter,
    };
    last_lowest_snapshot(&mut figs, paths, r, &drive, &shape, &tag)?;
    Ok(figs
        .written
        .iter()
        .flat_map(|(stem, _)| [format!("{stem}.svg"), format!("{stem}.png")])
        .collect())
}

/// The snapshot of the recording at `paths` at the piston's lowest point in the last complete
/// cycle, rebuilt from the recording.
fn last_lowest_snapshot(
    figs: &mut FigureDir,
    paths: &[std::path::PathBuf],
    r: &AnalysisReport,
    drive: &crate::model::drive::Drive,
    shape: &BoxShape,
    tag: &str,
) -> Result<(), String> {
    let t = ((r.replay.end * drive.frequency - 1e-9).floor().max(0.0)) / drive.frequency;
    let (state, _) = crate::record::state_at_run(paths, t).map_err(|e| e.to_string())?;
    let (x, y): (Vec<f64>, Vec<f64>) = (0..state.len())
        .map(|i| state.wrapped_at(i, t).0)
        .map(|p| (p.x, p.y))
        .unzip();
    let (py, _) = drive.state(t);
    figs.put(
        snapshot(
            &format!("Piston at its lowest point, t = {t:.3} s, {tag}"),
            shape,
            py,
            &x,
            &y,
        ),
        "snapshot",
        String::new(),
    )
}

/// A number without trailing zeros ("5", "2.5").
fn trim(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The strip height of the report's profiles (m).
fn scene_strip(r: &AnalysisReport) -> f64 {
    r.profiles
        .first()
        .map_or(2e-3, |p| if p.y.len() > 1 { p.y[1] - p.y[0] } else { 2e-3 })
}
