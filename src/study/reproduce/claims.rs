//! The claims of the paper's text about the wall quantities (Figs. 4–8 and Sec. 4.2), each
//! measured from the sweeps with the criterion it is judged by; the phase-resolved claims
//! (Figs. 9–11) are in [`phase_claims`](super::phase_claims).

use super::points::{close, fit, num, Exponent, Points, Q};
use crate::observe::fit::PowerLaw;
use crate::study::sweep::PointResult;

/// One claim of the paper, measured.
#[derive(Debug, Clone)]
pub struct Claim {
    pub figure: &'static str,
    pub paper: &'static str,
    pub measured: String,
    pub criterion: &'static str,
    /// `None`: not enough data in this protocol to judge.
    pub holds: Option<bool>,
}

pub(super) fn pm(f: &Option<PowerLaw>) -> String {
    match f {
        Some(f) => format!("{:.3} ± {:.3}", f.exponent, f.exponent_err),
        None => "—".into(),
    }
}

/// An exponent by the one rule ([`super::points::RULE`]), as text.
pub(super) fn ex(e: &Option<Exponent>) -> String {
    e.as_ref().map_or("—".into(), Exponent::text)
}

pub(super) fn within(f: &Option<PowerLaw>, target: f64, tol: f64) -> Option<bool> {
    f.map(|f| (f.exponent - target).abs() <= tol)
}

fn all_of(v: impl IntoIterator<Item = Option<bool>>) -> Option<bool> {
    let mut any = false;
    for x in v {
        match x {
            Some(false) => return Some(false),
            Some(true) => any = true,
            None => {}
        }
    }
    any.then_some(true)
}

/// Per-gap fits as text: "h − h0 = 1.5 cm: θ_n = …; …".
fn gap_text(v: &[(f64, Option<PowerLaw>)]) -> String {
    v.iter()
        .map(|(g, f)| format!("h − h0 = {} cm: θ_n = {}", num(100.0 * g), pm(f)))
        .collect::<Vec<_>>()
        .join("; ")
}

/// Fig. 4, from the area fraction near the lid at each n of the snapshots.
pub(super) fn snapshot_claim(fractions: &[(f64, f64)]) -> Claim {
    Claim {
        figure: "4",
        paper: "At n = 1 the particles are well separated (a granular gas); at n = 5 and 10 a dense cluster forms against the stationary wall, and thickens as particles are added.",
        measured: format!(
            "area fraction within 4 mm of the lid, phase 0, V = 2 m/s: {}",
            fractions
                .iter()
                .map(|(n, f)| format!("n = {}: {}", num(*n), num(*f)))
                .collect::<Vec<_>>()
                .join("; ")
        ),
        // A hard-disk fluid at area fraction 0.2 is dilute (Henderson Z = 1.6), at 0.4
        // dense (Z = 2.8, collisions dominate transport).
        criterion: "< 0.2 (a gas) at n ≈ 1 and > 0.4 (dense) at n ≈ 5 and 10",
        holds: Some(fractions.iter().all(|(n, f)| if *n < 3.0 { *f < 0.2 } else { *f > 0.4 })),
    }
}

/// Fig. 4's second claim: the cluster thickens as particles are added, measured as the
/// thickness of the layer against the lid whose area fraction stays at 0.4 or above (strips
/// one diameter high, mean over the snapshots at phase 0 after the transient): `(n, m)`.
/// What it cannot show: a strip is one diameter, so a thickness is known to 2 mm.
pub(super) fn thickness_claim(thick: &[(f64, f64)]) -> Claim {
    let dense: Vec<&(f64, f64)> = thick.iter().filter(|(n, _)| *n >= 3.0).collect();
    Claim {
        figure: "4",
        paper: "A dense cluster forms against the stationary wall, and becomes thicker as particles are added.",
        measured: format!(
            "thickness of the layer at area fraction ≥ 0.4 against the lid, phase 0, V = 2 m/s: {}",
            thick
                .iter()
                .map(|(n, t)| format!("n = {}: {} mm", num(*n), num(1e3 * t)))
                .collect::<Vec<_>>()
                .join("; ")
        ),
        criterion: "thicker at each larger n ≥ 3, by at least one strip (2 mm)",
        holds: (dense.len() >= 2).then(|| dense.windows(2).all(|w| w[1].1 >= w[0].1 + 2e-3 - 1e-12)),
    }
}

impl<'a> Points<'a> {
    /// Every claim but Fig. 4's (which the snapshots add first), in the report's order.
    pub(super) fn claims(&self, out: &mut Vec<Claim>) {
        self.pressure_claims(out);
        self.gap_pressure_claims(out);
        self.exponent_claims(out);
        out.extend(self.other_r_claim());
        self.piston_rate_claims(out);
        self.lid_rate_claims(out);
        if let Some(c) = self.width_claim() {
            out.push(c);
        }
        self.momentum_claims(out);
        // Phase-resolved claims.
        self.phase_claims(out);
    }

    /// A power law of `q` against n over n ≥ 3 at V = `v`.
    fn dense(rows: &'a [PointResult], v: f64, q: Q) -> Option<PowerLaw> {
        let pts = Self::at(rows, |r| close(r.velocity, v) && r.layers >= 3.0 - 1e-9);
        fit(&pts, |r| r.layers, q)
    }

    /// A claim "X ∝ V^θ at n = 10" judged by the one rule ([`super::points::RULE`]): the
    /// quantity and its name in the row, and the target, band and criterion text.
    fn against_v_at_10(
        &self,
        figure: &'static str,
        paper: &'static str,
        (q, name): (Q, &str),
        (target, tol, criterion): (f64, f64, &'static str),
    ) -> Claim {
        let n10 = Self::nearest(self.velocity_law, 10.0);
        let e = n10.and_then(|n| self.exponent(n, q));
        Claim {
            figure,
            paper,
            measured: format!(
                "{name} ∝ V^θ at n = {}: θ = {}",
                num(n10.unwrap_or(f64::NAN)),
                ex(&e)
            ),
            criterion,
            holds: e.map(|e| e.within(target, tol)),
        }
    }

    /// θ_n of a quantity over n ≥ 3 at each gap.
    fn by_gap(&self, q: Q) -> Vec<(f64, Option<PowerLaw>)> {
        self.by_gap_from(q, 3.0)
    }

    /// θ_n of a quantity over n ≥ `from` at each gap.
    pub(super) fn by_gap_from(&self, q: Q, from: f64) -> Vec<(f64, Option<PowerLaw>)> {
        let gaps = Self::values(self.gap, |r| r.gap);
        gaps.iter()
            .map(|&g| {
                let pts = Self::at(self.gap, |r| close(r.gap, g) && r.layers >= from - 1e-9);
                (g, fit(&pts, |r| r.layers, q))
            })
            .collect()
    }

    /// The layer count of the gap sweep nearest 10, and its points.
    fn gap_at_n10(&self) -> (Option<f64>, Vec<&'a PointResult>) {
        let gn10 = Self::nearest(self.gap, 10.0);
        let at_gn = Self::at(self.gap, |r| gn10.is_some_and(|n| close(r.layers, n)));
        (gn10, at_gn)
    }

    /// Fig. 5a: the pressure peak near n ≈ 1, P independent of n above n ≈ 3, P ∝ V.
    fn pressure_claims(&self, out: &mut Vec<Claim>) {
        // Pressure peak near n ≈ 1.
        let vs = Self::values(self.velocity_law, |r| r.velocity);
        let mut peaks = Vec::new();
        for &v in &vs {
            let pts = Self::at(self.velocity_law, |r| close(r.velocity, v));
            if let Some(best) = pts.iter().max_by(|a, b| Q::P.of(a).total_cmp(&Q::P.of(b))) {
                let last = pts
                    .iter()
                    .max_by(|a, b| a.layers.total_cmp(&b.layers))
                    .unwrap();
                peaks.push((v, best.layers, Q::P.of(best) / Q::P.of(last)));
            }
        }
        out.push(Claim {
            figure: "5a",
            paper: "The dominant feature is the pressure peak observed near n ≈ 1.",
            measured: format!(
                "P(n) is largest at n = {} (V from {} to {} m/s); peak / P(largest n) = {}–{}; by V (n of the peak, peak / P(largest n)): {}",
                {
                    let mut n: Vec<String> = peaks.iter().map(|p| num(p.1)).collect();
                    n.dedup();
                    n.join(", ")
                },
                num(vs.first().copied().unwrap_or(f64::NAN)),
                num(vs.last().copied().unwrap_or(f64::NAN)),
                num(peaks.iter().map(|p| p.2).fold(f64::INFINITY, f64::min)),
                num(peaks.iter().map(|p| p.2).fold(0.0, f64::max)),
                peaks
                    .iter()
                    .map(|p| format!("V = {}: n = {}, {}", num(p.0), num(p.1), num(p.2)))
                    .collect::<Vec<_>>()
                    .join("; "),
            ),
            criterion: "the maximum over n lies at 0.5 ≤ n ≤ 2 for every V, and exceeds P at the largest n",
            holds: (!peaks.is_empty())
                .then(|| peaks.iter().all(|p| (0.5..=2.0).contains(&p.1) && p.2 > 1.0)),
        });
        // P independent of n above n ≈ 3.
        let pn: Vec<(f64, Option<PowerLaw>)> = vs
            .iter()
            .map(|&v| (v, Self::dense(self.velocity_law, v, Q::P)))
            .collect();
        let worst = pn
            .iter()
            .filter_map(|(_, f)| f.map(|f| f.exponent.abs()))
            .fold(0.0, f64::max);
        out.push(Claim {
            figure: "5a",
            paper:
                "For n > 3, the pressure is approximately independent of the number of particles.",
            measured: format!(
                "P ∝ n^θ over n ≥ 3: θ = {} at V = 2 m/s; largest |θ| over all V: {}",
                pm(&Self::dense(self.velocity_law, 2.0, Q::P)),
                num(worst)
            ),
            criterion: "|θ| ≤ 0.1 for every V",
            holds: all_of(pn.iter().map(|(_, f)| within(f, 0.0, 0.1))),
        });
        out.push(self.against_v_at_10(
            "5a inset",
            "For n > 3 the pressure is proportional to the piston velocity (inset: P against V at n = 10).",
            (Q::P, "P"),
            (1.0, 0.1, "|θ − 1| ≤ 0.1"),
        ));
    }

    /// Fig. 5b: P independent of n at every gap but the smallest, P ∝ (h − h0)^−1.
    fn gap_pressure_claims(&self, out: &mut Vec<Claim>) {
        // The plateau from n = 5, off the shoulder of the pressure peak (n ≈ 1–3), where a fit
        // from n = 3 measures the shoulder's slope as a misfit (issue 29, item 4); and the
        // text's exception tested: at the smallest gap P does depend on n.
        let per_gap = self.by_gap_from(Q::P, 5.0);
        let smallest = per_gap
            .iter()
            .find(|(g, _)| close(*g, 0.005))
            .and_then(|(_, f)| *f);
        let plateau = all_of(
            per_gap
                .iter()
                .filter(|(g, _)| *g >= 0.01 - 1e-9)
                .map(|(_, f)| within(f, 0.0, 0.1)),
        );
        out.push(Claim {
            figure: "5b",
            paper: "The independence of the pressure on n holds for all values of h − h0 except the smallest (0.5 cm).",
            measured: format!("over n ≥ 5: {}", gap_text(&per_gap)),
            criterion: "|θ_n| ≤ 0.1 over n ≥ 5 (the plateau, past the peak's shoulder) for every h − h0 ≥ 1 cm, and |θ_n| > 0.1 at 0.5 cm (the exception)",
            holds: plateau.map(|ok| ok && smallest.is_some_and(|f| f.exponent.abs() > 0.1)),
        });
        let (gn10, at_gn) = self.gap_at_n10();
        let p_gap = fit(&at_gn, |r| r.gap, Q::P);
        out.push(Claim {
            figure: "5b inset",
            paper: "P ∝ (h − h0)^−1 (inset: P against 1/(h − h0) at n = 10).",
            measured: format!(
                "P ∝ (h − h0)^θ at n = {}: θ = {}",
                num(gn10.unwrap_or(f64::NAN)),
                pm(&p_gap)
            ),
            criterion: "|θ + 1| ≤ 0.15",
            holds: within(&p_gap, -1.0, 0.15),
        });
    }

    /// Fig. 6: the exponents of T, C_up and P against V, at constant r and with r(v).
    fn exponent_claims(&self, out: &mut Vec<Claim>) {
        let ec = self.exponents(self.constant_r);
        let targets = [2.0, 1.0, 2.0];
        let dev = ec
            .iter()
            .flat_map(|(_, f)| {
                f.iter()
                    .zip(targets)
                    .filter_map(|(f, t)| f.map(|f| (f.exponent - t).abs()))
            })
            .fold(0.0, f64::max);
        // The same deviations in units of each fit's standard error.
        let z = ec
            .iter()
            .flat_map(|(_, f)| {
                f.iter().zip(targets).filter_map(|(f, t)| {
                    f.map(|f| (f.exponent - t).abs() / f.exponent_err.max(1e-12))
                })
            })
            .fold(0.0, f64::max);
        out.push(Claim {
            figure: "6a",
            paper: "For a constant r = 0.95 the exponents are independent of n: C_up ∼ V^1, P and T ∼ V^2 (dimensional analysis).",
            measured: format!(
                "θ_T, θ_Cup, θ_P at n = {}: {}; largest deviation from 2, 1, 2 over all n: {}, and {:.1} standard errors of its fit at most",
                ec.first().map_or("—".into(), |e| num(e.0)),
                ec.first().map_or("—".into(), |e| e.1.iter().map(pm).collect::<Vec<_>>().join(", ")),
                num(dev),
                z
            ),
            criterion: "every exponent within 0.1 of 2, 1, 2, and within four standard errors of its fit (three exponents at each n: four, not two, so that one of some forty fits does not fail by chance)",
            holds: all_of(ec.iter().flat_map(|(_, f)| f.iter().zip(targets).map(|(f, t)| within(f, t, 0.1))))
                .map(|ok| ok && z <= 4.0),
        });
        let ev = self.exponents(self.velocity_law);
        if let (Some(small), Some(large)) = (ev.first(), ev.last()) {
            let by_rule = |n: f64| [Q::T, Q::Cup, Q::P].map(|q| self.exponent(n, q));
            let (s, l) = (by_rule(small.0), by_rule(large.0));
            let text = |e: &[Option<Exponent>; 3]| {
                ["T", "Cup", "P"]
                    .iter()
                    .zip(e)
                    .map(|(q, e)| format!("θ_{q} = {}", ex(e)))
                    .collect::<Vec<_>>()
                    .join("; ")
            };
            out.push(Claim {
                figure: "6b",
                paper: "With r(v), when n is small the exponents approach those of constant r (2, 1, 2).",
                measured: format!("at n = {}: {}", num(small.0), text(&s)),
                criterion: "each within 0.25 of 2, 1, 2",
                holds: all_of(
                    s.iter()
                        .zip(targets)
                        .map(|(e, t)| e.as_ref().map(|e| e.within(t, 0.25))),
                ),
            });
            // "Approach": a trend in n. For each exponent, its distance from 1 at each n ≥ 3 (one
            // seed's fit below the largest n, by the one rule there).
            let dense: Vec<f64> = ev
                .iter()
                .map(|e| e.0)
                .filter(|n| *n >= 3.0 - 1e-9)
                .collect();
            let mut trend = Vec::new();
            let mut closer = Vec::new();
            for (k, q) in [Q::T, Q::Cup, Q::P].into_iter().enumerate() {
                let d: Vec<(f64, f64, f64)> = dense
                    .iter()
                    .filter_map(|&n| {
                        let e = self.exponent(n, q)?;
                        Some((n, (e.value - 1.0).abs(), e.err))
                    })
                    .collect();
                let Some(&(_, last, err)) = d.last() else {
                    continue;
                };
                let before = d[..d.len() - 1]
                    .iter()
                    .map(|x| x.1)
                    .fold(f64::INFINITY, f64::min);
                closer.push(Some(last <= before + 2.0 * err));
                trend.push(format!(
                    "|θ_{} − 1|: {}",
                    ["T", "Cup", "P"][k],
                    d.iter()
                        .map(|x| format!("n = {}: {:.3}", num(x.0), x.1))
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
            let band = all_of(l.iter().map(|e| e.as_ref().map(|e| e.within(1.0, 0.15))));
            let trend_ok = all_of(closer);
            out.push(Claim {
                figure: "6b",
                paper: "With r(v), when the number of particles becomes large, all exponents approach unity.",
                measured: format!(
                    "at n = {}: {}; against n: {}",
                    num(large.0),
                    text(&l),
                    trend.join("; ")
                ),
                criterion: "a trend: for each exponent |θ − 1| at the largest n is the smallest over n ≥ 3, within two errors; and each within 0.15 of 1 there",
                holds: match (band, trend_ok) {
                    (Some(a), Some(b)) => Some(a && b),
                    _ => None,
                },
            });
        }
        let resid = ev
            .iter()
            .chain(&ec)
            .flat_map(|(_, f)| f.iter().filter_map(|f| f.map(|f| f.max_log10_residual)))
            .fold(0.0, f64::max);
        out.push(Claim {
            figure: "6",
            paper: "log X against log V is nearly a straight line: |log X_observed − log X_fitted| < 0.1 for all points.",
            measured: format!("largest |log10 X − fit| over every fit of Fig. 6: {}", num(resid)),
            criterion: "< 0.1",
            holds: (!ev.is_empty()).then_some(resid < 0.1),
        });
    }

    /// Fig. 7: the piston collision rate C_low, independent of n and V, ∝ (h − h0)^−1.
    fn piston_rate_claims(&self, out: &mut Vec<Claim>) {
        let vs = Self::values(self.velocity_law, |r| r.velocity);
        let (gn10, at_gn) = self.gap_at_n10();
        let cn: Vec<(f64, Option<PowerLaw>)> = vs
            .iter()
            .map(|&v| (v, Self::dense(self.velocity_law, v, Q::Clow)))
            .collect();
        out.push(Claim {
            figure: "7a",
            paper: "C_low is roughly independent of n when n > 3.",
            measured: format!(
                "C_low ∝ n^θ over n ≥ 3: θ = {} at V = 2 m/s; largest |θ| over V: {}",
                pm(&Self::dense(self.velocity_law, 2.0, Q::Clow)),
                num(cn
                    .iter()
                    .filter_map(|(_, f)| f.map(|f| f.exponent.abs()))
                    .fold(0.0, f64::max))
            ),
            criterion: "|θ| ≤ 0.15 for every V",
            holds: all_of(cn.iter().map(|(_, f)| within(f, 0.0, 0.15))),
        });
        out.push(self.against_v_at_10(
            "7a inset",
            "C_low does not significantly depend on V (n = 10).",
            (Q::Clow, "C_low"),
            (0.0, 0.15, "|θ| ≤ 0.15"),
        ));
        let clow_gap = fit(&at_gn, |r| r.gap, Q::Clow);
        out.push(Claim {
            figure: "7b inset",
            paper: "C_low ∝ (h − h0)^−1 (n = 10).",
            measured: format!(
                "C_low ∝ (h − h0)^θ at n = {}: θ = {}",
                num(gn10.unwrap_or(f64::NAN)),
                pm(&clow_gap)
            ),
            criterion: "|θ + 1| ≤ 0.15",
            holds: within(&clow_gap, -1.0, 0.15),
        });
        let gdense = self.by_gap(Q::Clow);
        out.push(Claim {
            figure: "7b",
            paper: "C_low independent of n (n > 3) holds for other values of h − h0.",
            measured: gap_text(&gdense),
            criterion: "|θ_n| ≤ 0.15 over n ≥ 3 for every h − h0 ≥ 1 cm (the paper's Fig. 7b spans 1 to 5 cm)",
            holds: all_of(gdense.iter().filter(|(g, _)| *g >= 0.01 - 1e-9).map(|(_, f)| within(f, 0.0, 0.15))),
        });
    }

    /// Fig. 8 and Sec. 4.2: the lid collision rate C_up ∝ n V when dense, and the mean impulse
    /// per lid hit ∝ 1/n.
    fn lid_rate_claims(&self, out: &mut Vec<Claim>) {
        let v2 = |r: &PointResult| close(r.velocity, 2.0);
        let cup_n = Self::dense(self.velocity_law, 2.0, Q::Cup);
        out.push(Claim {
            figure: "8",
            paper: "In the dense regime, n > 3, C_up is proportional to the number of layers n.",
            measured: format!("C_up ∝ n^θ over n ≥ 3 at V = 2 m/s: θ = {}", pm(&cup_n)),
            criterion: "|θ − 1| ≤ 0.1",
            holds: within(&cup_n, 1.0, 0.1),
        });
        out.push(self.against_v_at_10(
            "8 inset",
            "C_up is proportional to V (n = 10).",
            (Q::Cup, "C_up"),
            (1.0, 0.1, "|θ − 1| ≤ 0.1"),
        ));
        let dilute = Self::at(self.velocity_law, |r| v2(r) && r.layers <= 2.0 + 1e-9);
        let cup_dilute = fit(&dilute, |r| r.layers, Q::Cup);
        out.push(Claim {
            figure: "8",
            paper: "In the dilute limit (n < 2), C_up increases more slowly than n.",
            measured: format!(
                "C_up ∝ n^θ over n ≤ 2 at V = 2 m/s: θ = {}",
                pm(&cup_dilute)
            ),
            criterion: "θ < 1 by more than twice its error",
            holds: cup_dilute.map(|f| f.exponent + 2.0 * f.exponent_err < 1.0),
        });
        let imp = Self::dense(self.velocity_law, 2.0, Q::Impulse);
        out.push(Claim {
            figure: "§4.2",
            paper: "Near the lid ⟨v_up⟩ ∝ v0/N, so the mean impulse per lid hit ΔI_up = P/C_up ∝ N^−1 (with C_up ∝ N V, P ∝ N^0 V).",
            measured: format!("ΔI_up ∝ n^θ over n ≥ 3 at V = 2 m/s: θ = {}", pm(&imp)),
            criterion: "|θ + 1| ≤ 0.15",
            holds: within(&imp, -1.0, 0.15),
        });
    }

    /// Claims of the text that earlier reports had no row for (issue 29, finding 4): the two
    /// pressures equal (momentum conservation), ⟨v_low⟩ ∝ V, and r(v) preventing collapse.
    fn momentum_claims(&self, out: &mut Vec<Claim>) {
        // P_piston = P_lid at every r(v) point, in combined standard errors.
        let (mut zmax, mut rel, mut count) = (0.0f64, 0.0f64, 0usize);
        for r in self.velocity_law {
            let m = &r.measured;
            let e = m.pressure_lid_err.hypot(m.pressure_piston_err);
            if !(e > 0.0) {
                continue;
            }
            count += 1;
            zmax = zmax.max((m.pressure_piston - m.pressure_lid).abs() / e);
            rel = rel.max((m.pressure_piston / m.pressure_lid - 1.0).abs());
        }
        // Both pressures come from the same run's impulses: their block errors are correlated,
        // and momentum conservation makes them equal up to the gas's momentum change over the
        // run, far below those errors. So the test is the relative difference.
        out.push(Claim {
            figure: "§4.2",
            paper: "Since momentum is conserved, the flux of momentum entering the system at the piston must have the same value as the one leaving it through the stationary wall: the pressure on both sides is equal.",
            measured: format!(
                "P_piston against P_lid at the {count} r(v) points of velocity-law: largest |difference| {:.2}%, {:.1} combined standard errors",
                100.0 * rel,
                zmax
            ),
            criterion: "|P_piston/P_lid − 1| ≤ 1% at every point (the errors, from the same impulses, are correlated: the combined error is given, not tested)",
            holds: (count > 0).then_some(rel <= 0.01),
        });
        // ⟨v_low⟩ = P/C_low ∝ V at n ≈ 10, by the one rule.
        out.push(self.against_v_at_10(
            "§4.2",
            "P_low ∝ C_low ⟨v_low⟩ with C_low ∝ N⁰V⁰ and P ∝ N⁰V: the mean velocity of the particles at the piston, ⟨v_low⟩, grows as V.",
            (Q::ImpulseLow, "ΔI_low = P/C_low"),
            (1.0, 0.15, "|θ − 1| ≤ 0.15"),
        ));
        out.extend(self.arrival_claim());
        // r(v) prevents inelastic collapse: then the guard never acts.
        let rows: Vec<&PointResult> = self
            .velocity_law
            .iter()
            .chain(self.gap)
            .chain(self.profiles)
            .chain(self.box_width)
            .chain(self.seeds)
            .collect();
        let acted = rows
            .iter()
            .filter(|r| r.measured.guarded_collisions > 0)
            .count();
        let top = rows
            .iter()
            .map(|r| r.measured.guarded_share())
            .fold(0.0, f64::max);
        out.push(Claim {
            figure: "§2 r(v)",
            paper: "Using the restitution coefficient r(v) prevents inelastic collapse (Goldman et al. 1998).",
            measured: format!(
                "the collapse guard (impacts slower than 1e-4 V made elastic) acted at {acted} of {} r(v) points, on up to {:.1e} of their impacts; the engine's collapse without it is a disk carried by the accelerating piston, whose bounces w' = r(w)·w with 1 − r ∝ w^(1/5) fall as w_k ∝ k^(−5), a finite total time",
                rows.len(),
                top
            ),
            criterion: "the guard makes no impact elastic at any r(v) point (a law that prevents collapse leaves it nothing to do)",
            holds: (!rows.is_empty()).then_some(acted == 0),
        });
    }

    /// The conclusion: with a constant r, P ∝ T ∝ V² without gravity "no matter the constant
    /// value of the restitution coefficient". Judged at every r of `other-r` and at the
    /// paper's 0.95 (`constant-r`), at each n they share, over the V of `other-r`, as Fig. 6a
    /// is: within 0.1 of 2, and within four standard errors of one seed's fit. (Dimensional
    /// analysis makes it exact once the transient is forgotten: with a constant r, no gravity
    /// and a guard that scales with V, the run at V is the run at V' with time stretched by
    /// V/V'.) `None` without the sweep.
    fn other_r_claim(&self) -> Option<Claim> {
        if self.other_r.is_empty() {
            return None;
        }
        let r_of = |r: &PointResult| {
            r.param("restitution.r")
                .or_else(|| r.restitution.strip_prefix("constant ")?.parse().ok())
        };
        let vs = &self.protocol.tc_velocities;
        let on_v = |r: &PointResult| vs.iter().any(|&v| close(v, r.velocity));
        let all: Vec<&PointResult> = self
            .other_r
            .iter()
            .chain(self.constant_r.iter())
            .filter(|r| on_v(r))
            .collect();
        let mut rs: Vec<f64> = all.iter().filter_map(|r| r_of(r)).collect();
        rs.sort_by(f64::total_cmp);
        rs.dedup();
        let ns = Self::layers(self.other_r);
        let (mut cells, mut ok, mut zmax) = (Vec::new(), Some(true), 0.0f64);
        for &rr in &rs {
            for &n in &ns {
                let pts: Vec<&PointResult> = all
                    .iter()
                    .copied()
                    .filter(|r| r_of(r) == Some(rr) && close(r.layers, n))
                    .collect();
                let (t, p) = (
                    fit(&pts, |r| r.velocity, Q::T),
                    fit(&pts, |r| r.velocity, Q::P),
                );
                for f in [t, p] {
                    match f {
                        Some(f) => {
                            zmax = zmax.max((f.exponent - 2.0).abs() / f.exponent_err.max(1e-12));
                            ok = ok.map(|o| o && (f.exponent - 2.0).abs() <= 0.1);
                        }
                        None => ok = None,
                    }
                }
                cells.push(format!(
                    "r = {}, n = {}: θ_T = {}, θ_P = {}",
                    num(rr),
                    num(n),
                    pm(&t),
                    pm(&p)
                ));
            }
        }
        Some(Claim {
            figure: "§5",
            paper: "With a constant restitution coefficient one obtains P ∝ T ∝ V² without gravity, no matter the constant value of the restitution coefficient.",
            measured: format!(
                "over V = {} … {} m/s: {}; {:.1} standard errors of its fit at most",
                num(vs.first().copied().unwrap_or(f64::NAN)),
                num(vs.last().copied().unwrap_or(f64::NAN)),
                cells.join("; "),
                zmax
            ),
            criterion: "θ_T and θ_P within 0.1 of 2 at every r and n, and within four standard errors of their fits (as Fig. 6a)",
            holds: ok.map(|o| o && zmax <= 4.0),
        })
    }

    /// Sec. 4.2: the disks that evaporate from the cluster and reach the piston move at about
    /// v0, whatever V. Measured as the median speed of the disks arriving at the piston (the
    /// live runs' histograms, [`crate::observe::impacts::ImpactSpeeds::arrival`]) at n ≈ 10
    /// over the fits' V. The criterion reads "about v0" as within a factor 2 of the paper's
    /// v0 = 0.3 m/s at every V, and "whatever V" as |θ| ≤ 0.2 for the median against V (one
    /// seed's fit, its error from the scatter). What it cannot separate: every disk the piston
    /// meets counts, the ones it has just struck and catches again included. `None` without
    /// histograms (results made before 2026-12-24).
    fn arrival_claim(&self) -> Option<Claim> {
        use crate::observe::impacts::ImpactSpeeds;
        const V0: f64 = 0.3;
        let n10 = Self::nearest(self.velocity_law, 10.0)?;
        let mut pts: Vec<(f64, f64)> = Vec::new();
        for r in Self::at(self.velocity_law, |r| {
            close(r.layers, n10) && self.in_fit_range(r.velocity)
        }) {
            let h = r.impacts.as_ref()?;
            pts.push((r.velocity, ImpactSpeeds::median(&h.arrival, &h.edges)?));
        }
        if pts.len() < 3 {
            return None;
        }
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (v, m): (Vec<f64>, Vec<f64>) = pts.iter().copied().unzip();
        let f = crate::observe::fit::power_law(&v, &m);
        let (lo, hi) = m
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
        Some(Claim {
            figure: "§4.2",
            paper: "The evaporated particles from the cluster have the typical velocity of the particles within the cluster, that is v0, and thus do not depend on the piston velocity.",
            measured: format!(
                "median speed of the disks arriving at the piston at n = {}: {} m/s at V = {} … {} m/s (range {}–{} m/s); against V, θ = {}",
                num(n10),
                m.iter().map(|x| num(*x)).collect::<Vec<_>>().join(", "),
                num(v[0]),
                num(v[v.len() - 1]),
                num(lo),
                num(hi),
                pm(&f)
            ),
            criterion: "the median within a factor 2 of v0 = 0.3 m/s (0.15–0.6 m/s) at every V, and |θ| ≤ 0.2 against V",
            holds: Some(lo >= V0 / 2.0 && hi <= 2.0 * V0 && within(&f, 0.0, 0.2) == Some(true)),
        })
    }

    /// Sec. 2: no result depends significantly on the box width L. At V = 2 m/s and each n of
    /// the width sweep, P, C_up/N, C_low/N and T at L = 10 and 40 cm against the 20 cm point of
    /// `velocity-law` (the rates per disk: at fixed n, N ∝ L, so this is the rate per unit
    /// length). `None` without a width sweep.
    fn width_claim(&self) -> Option<Claim> {
        let width = |r: &PointResult| r.param("box.width");
        // (X, its standard error) per quantity: P, C_up/N, C_low/N, T.
        let quantities = |r: &PointResult| {
            let m = &r.measured;
            let n = r.count as f64;
            [
                ("P", m.pressure_lid, m.pressure_lid_err),
                ("C_up/N", m.rate_lid / n, m.rate_lid_err / n),
                ("C_low/N", m.rate_piston / n, m.rate_piston_err / n),
                ("T", m.temperature, m.temperature_err),
            ]
        };
        let mut parts = Vec::new();
        // The largest |difference|, the largest |difference| less two standard errors, and the
        // largest |difference| in standard errors.
        let (mut worst, mut resolved, mut worst_z) = (0.0f64, f64::NEG_INFINITY, 0.0f64);
        let mut any = false;
        for n in Self::layers(self.box_width) {
            let reference = self
                .velocity_law
                .iter()
                .find(|r| close(r.layers, n) && close(r.velocity, 2.0))?;
            let mut rows: Vec<&PointResult> = Self::at(self.box_width, |r| {
                close(r.layers, n) && close(r.velocity, 2.0)
            });
            rows.sort_by(|a, b| width(a).unwrap_or(0.0).total_cmp(&width(b).unwrap_or(0.0)));
            for r in rows {
                let l = width(r)?;
                let cells: Vec<String> = quantities(r)
                    .iter()
                    .zip(quantities(reference))
                    .map(|(&(name, x, e), (_, x0, e0))| {
                        let rel = x / x0 - 1.0;
                        let err = (x / x0) * ((e / x).powi(2) + (e0 / x0).powi(2)).sqrt();
                        worst = worst.max(rel.abs());
                        resolved = resolved.max(rel.abs() - 2.0 * err);
                        if err > 0.0 {
                            worst_z = worst_z.max(rel.abs() / err);
                        }
                        format!("{name} {:+.2} ± {:.2}%", 100.0 * rel, 100.0 * err)
                    })
                    .collect();
                any = true;
                parts.push(format!(
                    "n = {}, L = {} cm: {}",
                    num(n),
                    num(100.0 * l),
                    cells.join(", ")
                ));
            }
        }
        any.then(|| Claim {
            figure: "§2",
            paper: "n is an appropriate way to measure the number of particles (runs at L = 10 cm and L = 40 cm): none of this paper's results depend significantly on L.",
            measured: format!(
                "against L = 20 cm, V = 2 m/s: {}; largest |difference| {:.2}%, {:.1} standard errors at most; largest |difference| less two standard errors {:.2}%",
                parts.join("; "),
                100.0 * worst,
                worst_z,
                100.0 * resolved
            ),
            criterion: "every |difference| ≤ 3% + two standard errors (\"significantly\" read as a difference visible in the paper's log–log figures; a long run resolves smaller finite-size effects, so their standard errors are given)",
            holds: Some(resolved <= 0.03),
        })
    }
}
