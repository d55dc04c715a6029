//! The figures of the report: the wall quantities against n, V and h − h0 (Figs. 5–8), drawn
//! here, and the phase-resolved ones (Figs. 4, 9–11), drawn by the
//! [figures shared with `analyze`](crate::study::figures).

use super::points::{close, num, Points, Q};
use crate::record::schema::Snapshot;
use crate::study::figures::{
    height_profiles, hydro_thermal, kinetic_vs_phase, snapshot, BoxShape, FigureDir, HeightCurve,
    PhaseCurve, PhaseEnergy, ProfileOf,
};
use crate::study::plot::{Plot, Series, PALETTE};
use crate::study::sweep::PointResult;

/// A parameter or quantity of a point.
type Of<'f> = &'f dyn Fn(&PointResult) -> f64;

fn layers(r: &PointResult) -> f64 {
    r.layers
}
fn vel(r: &PointResult) -> f64 {
    r.velocity
}
fn gap(r: &PointResult) -> f64 {
    r.gap
}
fn inv_gap(r: &PointResult) -> f64 {
    1.0 / r.gap
}
fn by_v(v: f64) -> String {
    format!("V = {} m/s", num(v))
}
fn by_gap(g: f64) -> String {
    format!("h − h0 = {} cm", num(100.0 * g))
}

/// A line plot fitted to its data.
fn plot(title: String, xl: &str, yl: &str, series: Vec<Series>) -> String {
    Plot {
        title,
        xlabel: xl.into(),
        ylabel: yl.into(),
        series,
        xrange: None,
        ..Default::default()
    }
    .svg()
}

/// `q` against `x`, one curve (blue to orange) for each value of `group`.
fn family(
    rows: &[PointResult],
    group: Of,
    glabel: &dyn Fn(f64) -> String,
    x: Of,
    q: Q,
) -> Vec<Series> {
    let groups = Points::values(rows, group);
    let ng = groups.len();
    groups
        .iter()
        .enumerate()
        .map(|(k, &g)| {
            let mut pts: Vec<&PointResult> = rows.iter().filter(|r| close(group(r), g)).collect();
            pts.sort_by(|a, b| x(a).total_cmp(&x(b)));
            Series {
                label: glabel(g),
                x: pts.iter().map(|r| x(r)).collect(),
                y: pts.iter().map(|r| q.of(r)).collect(),
                color: ramp(k, ng),
                dashed: false,
                markers: true,
                err: None,
            }
        })
        .collect()
}

/// `q` against `x` over the given points, as one curve.
fn one(rows: &[&PointResult], x: Of, q: Q, label: &str) -> Vec<Series> {
    let mut pts = rows.to_vec();
    pts.sort_by(|a, b| x(a).total_cmp(&x(b)));
    vec![Series {
        label: label.into(),
        x: pts.iter().map(|r| x(r)).collect(),
        y: pts.iter().map(|r| q.of(r)).collect(),
        color: PALETTE[0].into(),
        dashed: false,
        markers: true,
        err: None,
    }]
}

/// Colours from blue to orange for a family of curves.
fn ramp(k: usize, n: usize) -> String {
    let t = if n > 1 {
        k as f64 / (n - 1) as f64
    } else {
        0.0
    };
    let (a, b) = ((0.0, 0.447, 0.698), (0.835, 0.369, 0.0));
    let c = |x: f64, y: f64| ((x + (y - x) * t) * 255.0).round() as u8;
    format!("#{:02x}{:02x}{:02x}", c(a.0, b.0), c(a.1, b.1), c(a.2, b.2))
}

/// The layer count of a sweep nearest 10, and its points.
fn at_n10(rows: &[PointResult]) -> (Option<f64>, Vec<&PointResult>) {
    let n10 = Points::nearest(rows, 10.0);
    let at10 = rows
        .iter()
        .filter(|r| n10.is_some_and(|n| close(r.layers, n)))
        .collect();
    (n10, at10)
}

impl<'a> Points<'a> {
    /// Every figure but Fig. 4's (which the snapshots draw), in the report's order.
    pub(super) fn figures(&self, figs: &mut FigureDir) -> Result<(), String> {
        self.pressure_figures(figs)?;
        self.exponent_figures(figs)?;
        self.piston_rate_figures(figs)?;
        self.lid_rate_figures(figs)?;
        self.phase_figures(figs)
    }

    /// Fig. 5: P against n for each V and each h − h0; insets, P against V and 1/(h − h0).
    fn pressure_figures(&self, figs: &mut FigureDir) -> Result<(), String> {
        let (n10, at10) = at_n10(self.velocity_law);
        let (gn10, gat10) = at_n10(self.gap);
        let n10s = num(n10.unwrap_or(f64::NAN));
        figs.put(
            plot(
                "Pressure on the lid against n, r(v)".into(),
                "layers n",
                "P (N/m)",
                family(self.velocity_law, &vel, &by_v, &layers, Q::P),
            ),
            "fig05a_pressure_vs_n",
            "Fig. 5a: pressure on the lid against n for each V (r(v), h − h0 = 1.5 cm).".into(),
        )?;
        figs.put(
            plot(
                format!("Pressure against V at n = {n10s}"),
                "V (m/s)",
                "P (N/m)",
                one(&at10, &vel, Q::P, "P"),
            ),
            "fig05a_inset_pressure_vs_v",
            format!("Fig. 5a inset: P against V at n = {n10s}."),
        )?;
        figs.put(
            plot(
                "Pressure against n for each h − h0, V = 2 m/s".into(),
                "layers n",
                "P (N/m)",
                family(self.gap, &gap, &by_gap, &layers, Q::P),
            ),
            "fig05b_pressure_vs_n_gaps",
            "Fig. 5b: pressure against n for each h − h0 (V = 2 m/s).".into(),
        )?;
        figs.put(
            plot(
                format!(
                    "Pressure against 1/(h − h0) at n = {}",
                    num(gn10.unwrap_or(f64::NAN))
                ),
                "1/(h − h0) (1/m)",
                "P (N/m)",
                one(&gat10, &inv_gap, Q::P, "P"),
            ),
            "fig05b_inset_pressure_vs_inverse_gap",
            "Fig. 5b inset: P against 1/(h − h0).".into(),
        )?;
        Ok(())
    }

    /// Fig. 6: the exponents θ(n) of T, C_up and P against V, constant r and r(v).
    fn exponent_figures(&self, figs: &mut FigureDir) -> Result<(), String> {
        for (rows, stem, title) in [
            (
                self.constant_r,
                "fig06a_exponents_constant_r",
                "Exponents θ(n), constant r = 0.95",
            ),
            (
                self.velocity_law,
                "fig06b_exponents_velocity_r",
                "Exponents θ(n), r = r(v)",
            ),
        ] {
            let e = self.exponents(rows);
            let series = [Q::T, Q::Cup, Q::P]
                .iter()
                .enumerate()
                .map(|(k, q)| Series {
                    label: format!("θ of {}", q.name()),
                    x: e.iter().map(|x| x.0).collect(),
                    y: e.iter()
                        .map(|x| x.1[k].map_or(f64::NAN, |f| f.exponent))
                        .collect(),
                    color: PALETTE[k].into(),
                    dashed: false,
                    markers: true,
                    err: None,
                })
                .collect();
            figs.put(
                plot(
                    format!("{title} (fits over V = 1–3 m/s)"),
                    "layers n",
                    "exponent θ",
                    series,
                ),
                stem,
                format!(
                    "Fig. {}: {title}; T, C_up and P ∝ V^θ.",
                    &stem[3..6].trim_start_matches('0')
                ),
            )?;
        }
        Ok(())
    }

    /// Fig. 7: the piston collision rate C_low against n for each V and each h − h0; insets,
    /// against V and 1/(h − h0).
    fn piston_rate_figures(&self, figs: &mut FigureDir) -> Result<(), String> {
        let (n10, at10) = at_n10(self.velocity_law);
        let (_, gat10) = at_n10(self.gap);
        let n10s = num(n10.unwrap_or(f64::NAN));
        figs.put(
            plot(
                "Piston collision rate C_low against n, r(v)".into(),
                "layers n",
                "C_low (1/s)",
                family(self.velocity_law, &vel, &by_v, &layers, Q::Clow),
            ),
            "fig07a_clow_vs_n",
            "Fig. 7a: C_low against n for each V.".into(),
        )?;
        figs.put(
            plot(
                format!("C_low against V at n = {n10s}"),
                "V (m/s)",
                "C_low (1/s)",
                one(&at10, &vel, Q::Clow, "C_low"),
            ),
            "fig07a_inset_clow_vs_v",
            format!("Fig. 7a inset: C_low against V at n = {n10s}."),
        )?;
        figs.put(
            plot(
                "C_low against n for each h − h0, V = 2 m/s".into(),
                "layers n",
                "C_low (1/s)",
                family(self.gap, &gap, &by_gap, &layers, Q::Clow),
            ),
            "fig07b_clow_vs_n_gaps",
            "Fig. 7b: C_low against n for each h − h0.".into(),
        )?;
        figs.put(
            plot(
                "C_low against 1/(h − h0)".into(),
                "1/(h − h0) (1/m)",
                "C_low (1/s)",
                one(&gat10, &inv_gap, Q::Clow, "C_low"),
            ),
            "fig07b_inset_clow_vs_inverse_gap",
            "Fig. 7b inset: C_low against 1/(h − h0).".into(),
        )?;
        Ok(())
    }

    /// Fig. 8: the lid collision rate C_up against n for each V; inset, against V.
    fn lid_rate_figures(&self, figs: &mut FigureDir) -> Result<(), String> {
        let (n10, at10) = at_n10(self.velocity_law);
        let n10s = num(n10.unwrap_or(f64::NAN));
        figs.put(
            plot(
                "Lid collision rate C_up against n, r(v)".into(),
                "layers n",
                "C_up (1/s)",
                family(self.velocity_law, &vel, &by_v, &layers, Q::Cup),
            ),
            "fig08_cup_vs_n",
            "Fig. 8: C_up against n for each V.".into(),
        )?;
        figs.put(
            plot(
                format!("C_up against V at n = {n10s}"),
                "V (m/s)",
                "C_up (1/s)",
                one(&at10, &vel, Q::Cup, "C_up"),
            ),
            "fig08_inset_cup_vs_v",
            format!("Fig. 8 inset: C_up against V at n = {n10s}."),
        )?;
        Ok(())
    }

    /// Figs. 9–11 from the phase-resolved runs: kinetic energy against phase (and divided by V),
    /// against height at each profile phase, and the hydrodynamic / thermal split at the
    /// largest V.
    fn phase_figures(&self, figs: &mut FigureDir) -> Result<(), String> {
        let prof = self.phase_resolved();
        if prof.is_empty() {
            return Ok(());
        }
        let curves = |what: PhaseEnergy| {
            prof.iter()
                .enumerate()
                .map(|(k, r)| {
                    let pd = r.phase_data.as_ref().unwrap();
                    let ke = &pd.kinetic_vs_phase;
                    PhaseCurve {
                        label: by_v(r.velocity),
                        phase: &pd.phase,
                        values: match what {
                            PhaseEnergy::Total => ke.clone(),
                            PhaseEnergy::OverV => ke.iter().map(|e| e / r.velocity).collect(),
                        },
                        err: Some(match what {
                            PhaseEnergy::Total => pd.kinetic_vs_phase_err.clone(),
                            PhaseEnergy::OverV => pd
                                .kinetic_vs_phase_err
                                .iter()
                                .map(|e| e / r.velocity)
                                .collect(),
                        }),
                        color: k,
                    }
                })
                .collect()
        };
        figs.put(
            kinetic_vs_phase(PhaseEnergy::Total, "n = 5", curves(PhaseEnergy::Total)),
            "fig09_kinetic_vs_phase",
            "Fig. 9: total kinetic energy against drive phase, n = 5, V = 1, 2, 3 m/s.".into(),
        )?;
        figs.put(
            kinetic_vs_phase(PhaseEnergy::OverV, "n = 5", curves(PhaseEnergy::OverV)),
            "fig09_inset_kinetic_over_v",
            "Fig. 9 inset: the same curves divided by V.".into(),
        )?;
        // The paper's three panels (the claims read the other phases too).
        for (j, &panel) in super::protocol::PANEL_PHASES.iter().enumerate() {
            let curves: Vec<HeightCurve> = prof
                .iter()
                .enumerate()
                .filter_map(|(k, r)| {
                    Some(HeightCurve {
                        label: by_v(r.velocity),
                        profile: super::phase_claims::profile_at(r, panel)?,
                        color: k,
                    })
                })
                .collect();
            if curves.is_empty() {
                continue;
            }
            let phase = curves.last().map_or(0.0, |c| c.profile.phase);
            figs.put(
                height_profiles(
                    ProfileOf::Kinetic,
                    format!("Kinetic energy per 2 mm strip at φ = {}, n = 5", num(phase)),
                    curves,
                    None,
                    // n = 5 at the paper's gap: A = 2.5 cm, the lid at h = 2.5 cm.
                    Some((0.025, 0.025)),
                ),
                &format!("fig10_energy_vs_height_phase{}", j + 1),
                format!(
                    "Fig. 10: kinetic energy against height at φ = {}, V = 1, 2, 3 m/s.",
                    num(phase)
                ),
            )?;
        }
        let top = prof.last().unwrap();
        let panels: Vec<_> = top
            .phase_data
            .as_ref()
            .unwrap()
            .profiles
            .iter()
            .filter(|p| super::phase_claims::on_panel(p))
            .cloned()
            .collect();
        figs.put(
            hydro_thermal(
                format!(
                    "Hydrodynamic (solid) and thermal (dashed) energy, V = {} m/s, n = 5",
                    num(top.velocity)
                ),
                &panels,
                &|p| format!("φ = {}", num(p)),
                None,
                Some((0.025, 0.025)),
            ),
            "fig11_hydrodynamic_thermal",
            format!(
                "Fig. 11: hydrodynamic and thermal kinetic energy against height, V = {} m/s.",
                num(top.velocity)
            ),
        )
    }
}

/// Fig. 4: the box at the piston's lowest point (snapshot `s`), n = `n`, V = 2 m/s.
pub(super) fn snapshot_figure(
    figs: &mut FigureDir,
    n: f64,
    shape: &BoxShape,
    s: &Snapshot,
) -> Result<(), String> {
    figs.put(
        snapshot(
            &format!(
                "n = {}, V = 2 m/s, piston at its lowest point (t = {:.3} s)",
                num(n),
                s.time
            ),
            shape,
            s.piston_y,
            &s.x,
            &s.y,
        ),
        &format!("fig04_snapshot_n{}", num(n)),
        format!(
            "Fig. 4: snapshot at the piston's lowest point, n = {}.",
            num(n)
        ),
    )
}
