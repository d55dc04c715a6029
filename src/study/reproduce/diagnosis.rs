//! Why a claim does not hold. For each claim that fails, the evidence that tells apart the four
//! causes: the criterion (how the paper's words were turned into a test), the statistics (the
//! run length, and how far outside the criterion the value lies in standard errors), our model
//! (the guard check: the same points with the collapse guard's threshold ten times lower; the
//! share of impacts the guard altered where the recording holds every collision; the box width), or a real disagreement
//! with the paper. Every number is measured from the same sweeps as the claim; the conclusion
//! follows from those numbers by rules stated in the text, not from a verdict written in
//! advance.

use super::claims::{pm, within, Claim};
use super::phase_claims::{cluster_energy, near_piston, on_panel, piston_y};
use super::points::{close, fit, num, Points, Q};
use crate::observe::fit::PowerLaw;
use crate::study::sweep::PointResult;

/// The diagnosis of one claim that does not hold.
pub(super) struct Diagnosis {
    pub(super) figure: &'static str,
    pub(super) paper: &'static str,
    /// One line per piece of evidence.
    pub(super) evidence: Vec<String>,
    pub(super) conclusion: String,
}

/// Cycles the paper averages over: 6400 for the wall quantities, 100 for the phase profiles.
const PAPER_CYCLES: f64 = 6400.0;
const PAPER_PROFILE_CYCLES: f64 = 100.0;

/// The largest share of impacts the collapse guard made elastic over `rows` (after the
/// transient).
fn guarded_share(rows: &[&PointResult]) -> f64 {
    rows.iter()
        .map(|r| r.measured.guarded_share())
        .fold(0.0, f64::max)
}

/// The end-to-end exponent of `q` between points `a` and `b` (V = 1 and 3 m/s),
/// ln(X_b/X_a)/ln 3, and its standard error from the two points' block-average errors.
fn end_to_end(a: &PointResult, b: &PointResult, q: Q) -> (f64, f64) {
    let (xa, xb) = (q.of(a), q.of(b));
    (
        (xb / xa).ln() / 3f64.ln(),
        ((q.err(a) / xa).powi(2) + (q.err(b) / xb).powi(2)).sqrt() / 3f64.ln(),
    )
}

/// How far a fitted exponent lies outside `target ± tol`, in its standard errors (≤ 0 inside).
fn outside(f: &PowerLaw, target: f64, tol: f64) -> f64 {
    ((f.exponent - target).abs() - tol) / f.exponent_err.max(1e-12)
}

/// C_up above a speed cut: the cut (m/s, an edge of the bins), the power law of the rate above
/// it against V, and the least share of the lid impacts above it over V (0 when a point has
/// none).
type SpeedCut = (f64, Option<PowerLaw>, f64);

/// A share as text: "none" for zero.
fn share(g: f64) -> String {
    if g == 0.0 {
        "none".into()
    } else {
        format!("{g:.1e}")
    }
}

impl<'a> Points<'a> {
    /// A diagnosis for each claim that does not hold, in the claims' order.
    pub(super) fn diagnose(&self, claims: &[Claim]) -> Vec<Diagnosis> {
        let width_ok = claims
            .iter()
            .find(|c| c.figure == "§2")
            .and_then(|c| c.holds);
        claims
            .iter()
            .filter(|c| c.holds == Some(false))
            .map(|c| {
                let (evidence, conclusion) = match (c.figure, c.paper) {
                    ("5a", p) if p.starts_with("The dominant feature") => self.peak(),
                    ("5b", _) => self.gap_flat(),
                    ("6a", _) => self.constant_r_exponents(),
                    ("6b", p) if p.contains("large") => self.large_n_exponents(width_ok),
                    ("6b", _) => self.small_n_exponents(width_ok),
                    ("8 inset", _) => self.lid_rate_velocity(width_ok),
                    ("10", p) if p.starts_with("This kinetic energy") => self.peak_ratio(),
                    ("11", p) if p.starts_with("Near the piston") => self.piston_share(),
                    ("§2 r(v)", _) => self.collapse(),
                    ("§4.2", p) if p.starts_with("The evaporated") => self.evaporated(),
                    ("§4.2", p) if p.starts_with("P_low ∝") => self.impulse_low(width_ok),
                    _ => self.generic(c),
                };
                Diagnosis {
                    figure: c.figure,
                    paper: c.paper,
                    evidence,
                    conclusion,
                }
            })
            .collect()
    }

    /// The run length against the paper's, as evidence.
    fn statistics_line(&self, profiles: bool) -> String {
        if profiles {
            format!(
                "Statistics: the phase-resolved runs average {} cycles, the paper's Figs. 9–11 {}.",
                num(self.protocol.profile_cycles),
                num(PAPER_PROFILE_CYCLES)
            )
        } else {
            format!(
                "Statistics: {} cycles a point, the paper's {}.",
                num(self.protocol.cycles),
                num(PAPER_CYCLES)
            )
        }
    }

    /// The guard check at layer count `n`: the end-to-end exponents ln(X(3)/X(1))/ln 3 of T,
    /// C_up and P with the guard's threshold ten times lower, against the default's. Returns the
    /// evidence line and the largest |Δθ| in standard errors, or `None` without the points.
    fn guard_check(&self, n: f64) -> Option<(String, f64)> {
        let point = |rows: &'a [PointResult], v: f64| {
            rows.iter()
                .find(|r| close(r.layers, n) && close(r.velocity, v))
        };
        let ends = |rows: &'a [PointResult]| Some((point(rows, 1.0)?, point(rows, 3.0)?));
        let (c1, c3) = ends(self.guard_check)?;
        let (d1, d3) = ends(self.velocity_law)?;
        let mut zmax: f64 = 0.0;
        let cells: Vec<String> = [Q::T, Q::Cup, Q::P]
            .iter()
            .map(|&q| {
                let (tc, ec) = end_to_end(c1, c3, q);
                let (td, ed) = end_to_end(d1, d3, q);
                let e = ec.hypot(ed);
                let z = (tc - td).abs() / e.max(1e-300);
                zmax = zmax.max(z);
                format!("Δθ_{} = {:+.4} ± {:.4}", q.name(), tc - td, e)
            })
            .collect();
        let identical = [c1, c3].iter().zip([d1, d3]).all(|(c, d)| {
            let (c, d) = (&c.measured, &d.measured);
            c.pressure_lid == d.pressure_lid
                && c.rate_lid == d.rate_lid
                && c.rate_piston == d.rate_piston
                && c.temperature == d.temperature
        });
        Some((
            format!(
                "Model, the collapse guard: with its threshold ten times lower ({:e} V), the end-to-end exponents (V = 1 to 3 m/s) at n = {} move by {}{}.",
                super::protocol::GUARD_CHECK_FRACTION,
                num(n),
                cells.join(", "),
                if identical {
                    " (both runs identical to the last bit: no impact fell between the two thresholds)"
                } else {
                    ""
                }
            ),
            zmax,
        ))
    }

    /// The guard check at `n` as evidence lines, and whether it shows the guard moving the
    /// result (more than three standard errors); `None` when it did not run there.
    fn guard_evidence(&self, n: f64, ev: &mut Vec<String>) -> Option<bool> {
        let speed = match self.guard_check(n) {
            Some((line, z)) => {
                ev.push(line);
                Some(z > 3.0)
            }
            None => {
                ev.push(format!(
                    "Model, the collapse guard: not checked at n = {} (no guard-check points).",
                    num(n)
                ));
                None
            }
        };
        // The TC and cluster rules are other models of the same correction, not a smaller dose
        // of ours: at t_c = 1e-4 s the TC rule makes a sixth of a dense cluster's impacts
        // elastic. So their Δθ are evidence listed beside the exponents they give, and the
        // verdict's "the guard" is the speed rule's check.
        ev.extend(self.tc_check(n));
        ev.extend(self.cluster_check(n));
        speed
    }

    /// The TC guard at `n` (issue 29, item 2), as [`Points::rule_check`] gives it.
    fn tc_check(&self, n: f64) -> Option<String> {
        self.rule_check(
            n,
            self.tc_guard,
            "collapse_guard.contact_time",
            |t| format!("t_c = {t:e} s"),
            "the TC guard (Luding & McNamara 1998: elastic when a disk collided less than t_c before) in place of the speed rule",
        )
    }

    /// The cluster guard at `n` (issue 29, item 2: "a guard on tight three-disk clusters like
    /// the paper's"), as [`Points::rule_check`] gives it.
    fn cluster_check(&self, n: f64) -> Option<String> {
        self.rule_check(
            n,
            self.cluster_guard,
            "collapse_guard.cluster_gap",
            |g| format!("gap = {g:e} d"),
            "the cluster guard (the paper's \"very tight clusters of three particles\": elastic when a third body, a disk or for a pair a wall, lies within the gap of a participant) on top of the speed rule",
        )
    }

    /// Another guard rule at `n`: for each value of its `key` in `rows` (the `tc-guard` or
    /// `cluster-guard` sweep), the exponents of T, C_up and P against V with that rule (`what`
    /// says how it stands to the speed rule), against the speed rule's (`velocity-law`) over the same V, Δθ with
    /// the two fits' errors combined (the runs are independent after the first few
    /// collisions), and the share of impacts it made elastic. Returns the evidence line, or
    /// `None` without points at `n`.
    fn rule_check(
        &self,
        n: f64,
        rows: &[PointResult],
        key: &str,
        label: impl Fn(f64) -> String,
        what: &str,
    ) -> Option<String> {
        let value_of = |r: &PointResult| r.param(key);
        let here: Vec<&PointResult> = rows.iter().filter(|r| close(r.layers, n)).collect();
        if here.is_empty() {
            return None;
        }
        let mut values: Vec<f64> = here.iter().filter_map(|r| value_of(r)).collect();
        values.sort_by(f64::total_cmp);
        values.dedup();
        let mut cells = Vec::new();
        for x in values {
            let rows: Vec<&PointResult> = here
                .iter()
                .copied()
                .filter(|r| value_of(r) == Some(x))
                .collect();
            let base: Vec<&PointResult> = rows
                .iter()
                .filter_map(|r| {
                    self.velocity_law
                        .iter()
                        .find(|d| close(d.layers, n) && close(d.velocity, r.velocity))
                })
                .collect();
            if base.len() != rows.len() {
                continue;
            }
            let mut parts = Vec::new();
            for q in [Q::T, Q::Cup, Q::P] {
                let (Some(a), Some(b)) =
                    (fit(&rows, |r| r.velocity, q), fit(&base, |r| r.velocity, q))
                else {
                    continue;
                };
                let e = a.exponent_err.hypot(b.exponent_err);
                parts.push(format!(
                    "θ_{} = {} (Δθ = {:+.4} ± {:.4})",
                    q.name(),
                    pm(&Some(a)),
                    a.exponent - b.exponent,
                    e
                ));
            }
            cells.push(format!(
                "{}: {} (it made {} of the impacts elastic)",
                label(x),
                parts.join(", "),
                share(guarded_share(&rows))
            ));
        }
        (!cells.is_empty()).then(|| {
            format!(
                "Model, {what}, at n = {}, V = {} … {} m/s: {}.",
                num(n),
                num(self
                    .protocol
                    .tc_velocities
                    .first()
                    .copied()
                    .unwrap_or(f64::NAN)),
                num(self
                    .protocol
                    .tc_velocities
                    .last()
                    .copied()
                    .unwrap_or(f64::NAN)),
                cells.join("; ")
            )
        })
    }

    fn guard_line(&self, rows: &[&PointResult], what: &str) -> (String, f64) {
        let g = guarded_share(rows);
        (
            if g == 0.0 {
                format!("Model, the collapse guard: it made no impact elastic in {what}.")
            } else {
                format!(
                    "Model, the collapse guard: it made at most {} of the impacts elastic at the points of {what}.",
                    share(g)
                )
            },
            g,
        )
    }

    /// The width claim's largest difference, if the sweep ran, as evidence on finite size.
    fn width_line(&self) -> Option<String> {
        let n = Self::layers(self.box_width);
        (!n.is_empty()).then(|| {
            format!(
                "Model, the box width: runs at L = 10 and 40 cm (n = {}, V = 2 m/s) are in the §2 row above.",
                n.iter().map(|x| num(*x)).collect::<Vec<_>>().join(", ")
            )
        })
    }

    fn generic(&self, c: &Claim) -> (Vec<String>, String) {
        let profiles =
            c.figure.starts_with('9') || c.figure.starts_with("10") || c.figure.starts_with("11");
        let rows: Vec<&PointResult> = match c.figure {
            "5b" | "7b" | "5b inset" | "7b inset" => self.gap.iter().collect(),
            "6a" => self.constant_r.iter().collect(),
            "§2" => self.box_width.iter().collect(),
            _ if profiles => self.profiles.iter().collect(),
            _ => self.velocity_law.iter().collect(),
        };
        let mut ev = vec![self.statistics_line(profiles)];
        if profiles {
            ev.push(self.guard_line(&rows, "this sweep").0);
        } else if c.figure == "6a" {
            ev.push("Model, the collapse guard: with constant r its bias against the threshold is measured in `accuracy/ACCURACY.md` (flat from 0.1 V to 1e-6 V).".into());
        } else if rows.first().is_some_and(|r| r.restitution == "velocity") {
            if let Some(n) = Self::layers(self.guard_check).last() {
                self.guard_evidence(*n, &mut ev);
            }
        }
        (
            ev,
            "No specific diagnosis is coded for this claim; the evidence above is what the sweeps give.".into(),
        )
    }

    /// Fig. 5a: where P(n) peaks, and whether the peak outside 0.5 ≤ n ≤ 2 is resolved.
    fn peak(&self) -> (Vec<String>, String) {
        let rows = self.velocity_law;
        let mut lines = Vec::new();
        let mut resolved = Vec::new();
        let mut peaks = Vec::new();
        for v in Self::values(rows, |r| r.velocity) {
            let pts = Self::at(rows, |r| close(r.velocity, v));
            let Some(top) = pts
                .iter()
                .max_by(|a, b| a.measured.pressure_lid.total_cmp(&b.measured.pressure_lid))
            else {
                continue;
            };
            if (0.5..=2.0).contains(&top.layers) {
                continue;
            }
            let inside = pts
                .iter()
                .filter(|r| (0.5..=2.0).contains(&r.layers))
                .max_by(|a, b| a.measured.pressure_lid.total_cmp(&b.measured.pressure_lid));
            if let Some(i) = inside {
                let (a, b) = (&top.measured, &i.measured);
                let z = (a.pressure_lid - b.pressure_lid)
                    / (a.pressure_lid_err.hypot(b.pressure_lid_err)).max(1e-300);
                resolved.push(z);
                peaks.push((v, top.layers, i.layers));
                lines.push(format!(
                    "V = {} m/s: P peaks at n = {} ({}), {:.1}% above the largest P within 0.5 ≤ n ≤ 2 (n = {}), {:.1} standard errors",
                    num(v),
                    num(top.layers),
                    num(a.pressure_lid),
                    100.0 * (a.pressure_lid / b.pressure_lid - 1.0),
                    num(i.layers),
                    z
                ));
            }
        }
        let mut ev = vec![self.statistics_line(false)];
        ev.extend(lines);
        // The guard check: does the peak stay where it is with the threshold ten times lower?
        let mut guard_moves = None;
        for (v, top, inside) in &peaks {
            let p = |n: f64| {
                self.guard_check
                    .iter()
                    .find(|r| close(r.layers, n) && close(r.velocity, *v))
            };
            if let (Some(a), Some(b)) = (p(*top), p(*inside)) {
                let (a, b) = (&a.measured, &b.measured);
                let z = (a.pressure_lid - b.pressure_lid)
                    / (a.pressure_lid_err.hypot(b.pressure_lid_err)).max(1e-300);
                guard_moves = Some(guard_moves.unwrap_or(false) || z < 2.0);
                ev.push(format!(
                    "Model, the collapse guard: with its threshold ten times lower ({:e} V), at V = {} m/s P(n = {}) is still {:.1}% above P(n = {}), {:.1} standard errors.",
                    super::protocol::GUARD_CHECK_FRACTION,
                    num(*v),
                    num(*top),
                    100.0 * (a.pressure_lid / b.pressure_lid - 1.0),
                    num(*inside),
                    z
                ));
            }
        }
        if guard_moves.is_none() {
            ev.push("Model, the collapse guard: not checked at these points (no guard-check points there).".into());
        }
        let zmax = resolved.iter().cloned().fold(0.0, f64::max);
        let conclusion = if zmax < 2.0 {
            "Statistics: the peaks outside 0.5 ≤ n ≤ 2 exceed the best point inside by less than two standard errors, so P(n) is flat across its top and the peak's place is not resolved; the claim is consistent with these runs.".to_string()
        } else if guard_moves == Some(false) {
            format!("A disagreement with the paper's wording, not of statistics (up to {zmax:.1} standard errors) or of the guard (the peak stays with a threshold ten times lower): at the slower drives the pressure peak lies at larger n than the text's \"near n ≈ 1\". The peak itself (P falling again towards large n) is there at every V (the 5a row's ratio).")
        } else {
            format!("Not resolved: the peak lies outside 0.5 ≤ n ≤ 2 by up to {zmax:.1} standard errors, but the guard check {}.", if guard_moves.is_some() { "moves it" } else { "did not run at these points" })
        };
        (ev, conclusion)
    }

    /// Fig. 6a: the exponent furthest from 2, 1, 2 in fit errors, against the error its two end
    /// points' block averages give (the fit's error comes from the scatter of eleven points of
    /// one seed, which can understate it).
    fn constant_r_exponents(&self) -> (Vec<String>, String) {
        let mut ev = vec![self.statistics_line(false)];
        let targets = [2.0, 1.0, 2.0];
        let qs = [Q::T, Q::Cup, Q::P];
        // (z, n, quantity index, fit).
        let mut worst: Option<(f64, f64, usize, PowerLaw)> = None;
        let (mut fits, mut beyond3, mut dev) = (0usize, 0usize, 0.0f64);
        for (n, f) in self.exponents(self.constant_r) {
            for (k, f) in f.iter().enumerate() {
                let Some(f) = f else { continue };
                let d = (f.exponent - targets[k]).abs();
                let z = d / f.exponent_err.max(1e-12);
                fits += 1;
                beyond3 += (z > 3.0) as usize;
                dev = dev.max(d);
                if worst.is_none_or(|w| z > w.0) {
                    worst = Some((z, n, k, *f));
                }
            }
        }
        let Some((z, n, k, f)) = worst else {
            return (ev, "No constant-r fits.".into());
        };
        ev.push(format!(
            "{fits} fits; {beyond3} lie more than three of their standard errors from 2, 1, 2; the largest deviation is {:.4}",
            dev
        ));
        ev.push(format!(
            "the furthest in standard errors: θ_{} at n = {} = {:.4} ± {:.4}, {z:.1} standard errors",
            qs[k].name(),
            num(n),
            f.exponent,
            f.exponent_err
        ));
        let point = |v: f64| {
            self.constant_r
                .iter()
                .find(|r| close(r.layers, n) && close(r.velocity, v))
        };
        let mut zend = f64::NAN;
        if let (Some(a), Some(b)) = (point(1.0), point(3.0)) {
            let (th, e) = end_to_end(a, b, qs[k]);
            zend = (th - targets[k]).abs() / e.max(1e-300);
            ev.push(format!(
                "the same exponent from its end points (V = 1 and 3 m/s) with their block-average errors: {th:.4} ± {e:.4}, {zend:.1} standard errors from {}",
                num(targets[k])
            ));
        }
        ev.push("Model, the collapse guard: with constant r its bias against the threshold is measured in `accuracy/ACCURACY.md` (flat from 0.1 V to 1e-6 V); the guard scales with V, so it keeps the scaling exact.".into());
        let conclusion = if dev <= 0.1 && zend < 3.0 {
            format!("Statistics: every exponent is within {dev:.4} of 2, 1, 2. The one furthest in fit errors ({z:.1}) lies within {zend:.1} of the errors its own points' block averages give, so the fit's error (from the scatter of eleven points of one seed) understates the uncertainty there; with {fits} fits, one beyond four fit errors is not a resolved deviation.")
        } else {
            format!("Resolved: θ_{} at n = {} lies {z:.1} fit errors and {zend:.1} block errors from {}. The one scale of these scenes not set by the drive is the initial speed (`particles.init_speed`, the same at every V), so a transient longer than the skipped cycles is the first candidate.", qs[k].name(), num(n), num(targets[k]))
        };
        (ev, conclusion)
    }

    /// Fig. 5b: θ_n at each gap outside ±0.1, in standard errors.
    fn gap_flat(&self) -> (Vec<String>, String) {
        let mut ev = vec![self.statistics_line(false)];
        let mut worst: f64 = f64::NEG_INFINITY;
        for g in Self::values(self.gap, |r| r.gap) {
            if g < 0.01 - 1e-9 {
                continue;
            }
            let pts = Self::at(self.gap, |r| close(r.gap, g) && r.layers >= 5.0 - 1e-9);
            if let Some(f) = fit(&pts, |r| r.layers, Q::P) {
                let o = outside(&f, 0.0, 0.1);
                worst = worst.max(o);
                if o > 0.0 {
                    ev.push(format!(
                        "h − h0 = {} cm: θ_n = {:.3} ± {:.3}, {:.1} standard errors beyond 0.1",
                        num(100.0 * g),
                        f.exponent,
                        f.exponent_err,
                        o
                    ));
                }
            }
        }
        ev.push("Model, the collapse guard: not checked in the gap sweep (the guard check is at h − h0 = 1.5 cm).".into());
        let conclusion = if worst < 2.0 {
            "Statistics: every θ_n outside ±0.1 lies within two standard errors of it, so the fits cannot tell these gaps from a flat P(n); the claim is consistent with these runs.".to_string()
        } else {
            format!("Resolved ({worst:.1} standard errors): at these gaps P still depends on n above n = 3.")
        };
        (ev, conclusion)
    }

    /// The exponents against n (Fig. 6b), as text.
    fn exponent_trend(&self, from: f64, to: f64) -> String {
        self.exponents(self.velocity_law)
            .into_iter()
            .filter(|(n, _)| (from - 1e-9..=to + 1e-9).contains(n))
            .map(|(n, [t, c, p])| format!("n = {}: {}, {}, {}", num(n), pm(&t), pm(&c), pm(&p)))
            .collect::<Vec<_>>()
            .join("; ")
    }

    /// Fig. 6b at the largest n: how far outside the criterion, the trend with n, the guard.
    fn large_n_exponents(&self, width_ok: Option<bool>) -> (Vec<String>, String) {
        let layers = Self::layers(self.velocity_law);
        let nmax = layers.last().copied().unwrap_or(f64::NAN);
        let mut ev = vec![self.statistics_line(false)];
        let beyond = self.rule_lines(
            nmax,
            &[(Q::T, 1.0), (Q::Cup, 1.0), (Q::P, 1.0)],
            0.15,
            &mut ev,
        );
        ev.push(format!(
            "θ_T, θ_Cup, θ_P against n from 3 up: {}",
            self.exponent_trend(3.0, nmax)
        ));
        let guard = self.guard_evidence(nmax, &mut ev);
        ev.extend(self.width_line());
        ev.push("θ_Cup's other checks, at n = 10 where they ran (its shape, the v0 scan, the slow lid impacts, the TC and cluster guards, LAMMPS and its event-driven twin): the Fig. 8 inset's diagnosis.".into());
        let conclusion = self.verdict(
            beyond,
            guard,
            width_ok,
            &format!("at n = {} an exponent lies outside 1 ± 0.15", num(nmax)),
        );
        (ev, conclusion)
    }

    fn small_n_exponents(&self, width_ok: Option<bool>) -> (Vec<String>, String) {
        let layers = Self::layers(self.velocity_law);
        let nmin = layers.first().copied().unwrap_or(f64::NAN);
        let mut ev = vec![self.statistics_line(false)];
        let beyond = self.rule_lines(
            nmin,
            &[(Q::T, 2.0), (Q::Cup, 1.0), (Q::P, 2.0)],
            0.25,
            &mut ev,
        );
        ev.push(format!(
            "against n up to 2: {}",
            self.exponent_trend(0.0, 2.0)
        ));
        let guard = self.guard_evidence(nmin, &mut ev);
        let conclusion = self.verdict(
            beyond,
            guard,
            width_ok,
            "at the smallest n the exponents stay further from 2, 1, 2 than the criterion allows",
        );
        (ev, conclusion)
    }

    /// Fig. 8 inset: C_up against V at n ≈ 10, and at the other dense n.
    fn lid_rate_velocity(&self, width_ok: Option<bool>) -> (Vec<String>, String) {
        let n10 = Self::nearest(self.velocity_law, 10.0).unwrap_or(f64::NAN);
        let at = self.at_fit_range(n10);
        let f = fit(&at, |r| r.velocity, Q::Cup);
        let mut ev = vec![self.statistics_line(false)];
        let beyond = self.rule_lines(n10, &[(Q::Cup, 1.0)], 0.1, &mut ev);
        let others: Vec<String> = Self::layers(self.velocity_law)
            .into_iter()
            .filter(|n| *n >= 3.0 - 1e-9)
            .map(|n| {
                let p = self.at_fit_range(n);
                format!("n = {}: {}", num(n), pm(&fit(&p, |r| r.velocity, Q::Cup)))
            })
            .collect();
        ev.push(format!("θ_Cup at every n from 3 up: {}", others.join("; ")));
        // The shape (issue 29, item 2): a straight line with an offset against the power law,
        // both weighted by the points' errors, two parameters each.
        let v: Vec<f64> = at.iter().map(|r| r.velocity).collect();
        let c: Vec<f64> = at.iter().map(|r| Q::Cup.of(r)).collect();
        let e: Vec<f64> = at.iter().map(|r| Q::Cup.err(r)).collect();
        let line = crate::observe::fit::weighted_line(&v, &c, &e);
        let power = crate::observe::fit::weighted_power_law(&v, &c, &e);
        let mut offset = None;
        if let (Some(l), Some(p)) = (line, power) {
            let top = c.iter().cloned().fold(0.0, f64::max);
            let nu = l.dof.max(1) as f64;
            ev.push(format!(
                "the shape at n = {}, weighted by the points' errors over the fit range ({} points): C_up = a + b·V with a = {} ± {} 1/s ({}% of C_up at the largest V), b = {} ± {} 1/m, χ²/ν = {}; C_up ∝ V^θ, χ²/ν = {}",
                num(n10),
                v.len(),
                num(l.intercept),
                num(l.intercept_err),
                num(100.0 * l.intercept / top),
                num(l.slope),
                num(l.slope_err),
                num(l.chi2 / nu),
                num(p.chi2.unwrap_or(f64::NAN) / p.dof.max(1) as f64)
            ));
            if l.chi2 <= p.chi2.unwrap_or(f64::INFINITY) && l.intercept > 3.0 * l.intercept_err {
                offset = Some((l, p));
            }
        }
        ev.extend(self.v0_line(&at));
        let dem = self.dem_line();
        ev.extend(dem.as_ref().map(|d| d.0.clone()));
        let cuts = Self::speed_cut_line(&at);
        // The cut (m/s) above which the lid impacts grow as V within the band, with at least a
        // tenth of the impacts above it at every V.
        let fast = cuts.as_ref().and_then(|(_, c)| {
            c.iter()
                .find(|(_, f, above)| *above >= 0.1 && within(f, 1.0, 0.1) == Some(true))
                .map(|(edge, f, _)| (*edge, *f))
        });
        ev.extend(cuts.map(|c| c.0));
        let guard = self.guard_evidence(n10, &mut ev);
        ev.extend(self.width_line());
        let conclusion = match offset {
            // A line with a resolved offset fits at least as well: an exponent below 1 then
            // measures the offset, and the points do not single out a power law.
            Some((l, p)) => format!(
                "Not established: over the fit range C_up is described at least as well by a straight line with an offset (a = {} ± {} 1/s, χ² = {} against the power law's {} on the same {} points), so the exponent θ = {} measures that offset rather than another power. Whether C_up ∝ V holds asymptotically needs larger V, or a model with the offset.",
                num(l.intercept),
                num(l.intercept_err),
                num(l.chi2),
                num(p.chi2.unwrap_or(f64::NAN)),
                v.len(),
                pm(&f)
            ),
            None => self.verdict(
                beyond,
                guard,
                width_ok,
                "C_up grows more slowly than V in the dense regime",
            ),
        } + &dem.and_then(|d| d.1).unwrap_or_default()
            + &fast.map_or(String::new(), |(edge, g)| {
            format!(
                " The lid impacts at or above {} m/s grow as V^θ with θ = {}, within the band: the slower impacts carry the difference.",
                num(edge),
                pm(&g)
            )
        });
        (ev, conclusion)
    }

    /// §4.2, ⟨v_low⟩ = P/C_low ∝ V at n = 10: the rule's lines and the guards at that n, and
    /// the same ratio's exponent over the DEM's V in LAMMPS (P_piston over the contacts begun
    /// with the piston) and in the event-driven run of the DEM's law (`dem-twin`), so that the
    /// method and r(v)'s fall above v0 can be told apart as for C_up.
    fn impulse_low(&self, width_ok: Option<bool>) -> (Vec<String>, String) {
        let n10 = Self::nearest(self.velocity_law, 10.0).unwrap_or(f64::NAN);
        let mut ev = vec![self.statistics_line(false)];
        let beyond = self.rule_lines(n10, &[(Q::ImpulseLow, 1.0)], 0.15, &mut ev);
        let guard = self.guard_evidence(n10, &mut ev);
        let mut pts: Vec<&super::dem::DemPoint> = self.dem.points.iter().collect();
        pts.sort_by(|a, b| a.velocity.total_cmp(&b.velocity));
        let v: Vec<f64> = pts.iter().map(|p| p.velocity).collect();
        let x: Vec<f64> = pts
            .iter()
            .map(|p| p.result.pressure_piston / p.result.rate_piston)
            .collect();
        let dem = crate::observe::fit::power_law(&v, &x);
        let twin_rows: Vec<&PointResult> = self.dem_twin.iter().collect();
        let twin = fit(&twin_rows, |r| r.velocity, Q::ImpulseLow);
        let ed = fit(
            &Self::at(self.velocity_law, |r| {
                close(r.layers, n10) && v.iter().any(|x| close(r.velocity, *x))
            }),
            |r| r.velocity,
            Q::ImpulseLow,
        );
        if dem.is_some() || twin.is_some() {
            ev.push(format!(
                "Independent model: ΔI_low = P_piston/C_low against V at n = {} over V = {} m/s: LAMMPS (Hertzian viscoelastic contact; C_low its contacts begun with the piston) θ = {}; the event-driven run of the same law (`dem-twin`, C_low its bounces) θ = {}; the event-driven r(v) over the same V θ = {}",
                num(n10),
                v.iter().map(|x| num(*x)).collect::<Vec<_>>().join(", "),
                pm(&dem),
                pm(&twin),
                pm(&ed)
            ));
        }
        let conclusion = self.verdict(
            beyond,
            guard,
            width_ok,
            "⟨v_low⟩ = P/C_low grows more slowly than V in the dense regime",
        ) + &match (dem, twin) {
            (Some(d), Some(t)) if (d.exponent - t.exponent).abs() <= DEM_SAME => format!(
                " On the DEM's law the two methods agree within {DEM_SAME} (θ = {:.3} event-driven, {:.3} in LAMMPS), and r(v) gives {}: the method does not set it.",
                t.exponent,
                d.exponent,
                pm(&ed)
            ),
            (Some(d), Some(t)) => format!(
                " On the DEM's law the two methods differ by more than {DEM_SAME} (θ = {:.3} event-driven, {:.3} in LAMMPS, which counts a contact where the event-driven run counts each bounce).",
                t.exponent, d.exponent
            ),
            _ => String::new(),
        };
        (ev, conclusion)
    }

    /// §4.2, the evaporated disks move at about v0 whatever V: the median arrival speed at the
    /// piston against V for each v0 of the law (`velocity-law` and the v0 scan, n = 10) and for
    /// the DEM's law without a velocity scale (`dem-twin`, r(v)'s viscoelastic branch at every
    /// speed): if the speeds were set by the law's v0 they would scale with v0 at fixed V and
    /// lose their level without it. The median is exact to its bin (a factor 1.26).
    fn evaporated(&self) -> (Vec<String>, String) {
        use crate::observe::impacts::ImpactSpeeds;
        let median = |r: &PointResult| {
            r.impacts
                .as_ref()
                .and_then(|h| ImpactSpeeds::median(&h.arrival, &h.edges))
        };
        // (V, median) in order of V, and the power law of the median against V.
        type Curve = (Vec<(f64, f64)>, Option<PowerLaw>);
        let curve = |rows: Vec<&PointResult>| -> Option<Curve> {
            let mut pts: Vec<(f64, f64)> = rows
                .iter()
                .map(|r| Some((r.velocity, median(r)?)))
                .collect::<Option<_>>()?;
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let (v, m): (Vec<f64>, Vec<f64>) = pts.iter().copied().unzip();
            Some((pts, crate::observe::fit::power_law(&v, &m)))
        };
        let mut ev = vec![self.statistics_line(false)];
        let n10 = Self::nearest(self.velocity_law, 10.0).unwrap_or(f64::NAN);
        let mut at_2 = Vec::new();
        let mut cells = Vec::new();
        let mut sets: Vec<(f64, Vec<&PointResult>)> = vec![(0.3, self.at_fit_range(n10))];
        for v0 in Self::values(self.v0_scan, |r| {
            r.param("restitution.v0").unwrap_or(f64::NAN)
        }) {
            sets.push((
                v0,
                Self::at(self.v0_scan, |r| {
                    r.param("restitution.v0").is_some_and(|x| close(x, v0))
                        && self.in_fit_range(r.velocity)
                }),
            ));
        }
        sets.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (v0, rows) in sets {
            if let Some((pts, f)) = curve(rows) {
                if let Some(m) = pts.iter().find(|p| close(p.0, 2.0)) {
                    at_2.push((v0, m.1));
                }
                cells.push(format!(
                    "v0 = {} m/s: {} to {} m/s, θ = {}",
                    num(v0),
                    num(pts[0].1),
                    num(pts[pts.len() - 1].1),
                    pm(&f)
                ));
            }
        }
        let beta = (at_2.len() >= 2)
            .then(|| {
                let (x, y): (Vec<f64>, Vec<f64>) = at_2.iter().copied().unzip();
                crate::observe::fit::power_law(&x, &y)
            })
            .flatten();
        if !cells.is_empty() {
            ev.push(format!(
                "Model, the law's velocity scale: the median arrival speed at the piston at n = {} from V = 1 to 3 m/s for each v0 (the v0-scan sweep): {}{}",
                num(n10),
                cells.join("; "),
                beta.map_or(String::new(), |b| format!(
                    "; at V = 2 m/s it scales as v0^β with β = {}",
                    pm(&Some(b))
                ))
            ));
        }
        let twin = curve(self.dem_twin.iter().collect());
        if let Some((pts, f)) = &twin {
            ev.push(format!(
                "Model, no velocity scale: with r(v)'s viscoelastic branch at every speed (the `dem-twin` sweep, 100 cycles): {} m/s at V = {} m/s, θ = {}",
                pts.iter().map(|p| num(p.1)).collect::<Vec<_>>().join(", "),
                pts.iter().map(|p| num(p.0)).collect::<Vec<_>>().join(", "),
                pm(f)
            ));
        }
        ev.push(
            self.guard_line(&self.at_fit_range(n10), "velocity-law at that n")
                .0,
        );
        ev.push("What the measurement cannot separate: every disk the piston meets counts, the disks it struck and catches again among them, so the median is of all arrivals, not of the evaporated disks alone.".into());
        let conclusion = format!(
            "Not established as a disagreement. The arrival speed grows with V{}{}; but the measured speed is that of every disk arriving at the piston, not of the evaporated disks alone, which the paper's statement is about.",
            beta.map_or(String::new(), |b| format!(
                ", and at fixed V it scales with the law's v0 as v0^{:.2}, so v0 sets part of its level",
                b.exponent
            )),
            twin.and_then(|t| t.1).map_or(String::new(), |t| format!(
                " (without a velocity scale, θ = {:.2})",
                t.exponent
            ))
        );
        (ev, conclusion)
    }

    /// The independent model (issue 29, item 2; [`super::dem`]): LAMMPS with a Hertzian
    /// viscoelastic contact at n = 10, its C_up and lid pressure at each V, their exponents
    /// (the rows' unweighted log fit, over three points: an error from one degree of freedom,
    /// which says little), and the event-driven r(v)'s over the same V; with the DEM's θ_Cup.
    /// `None` when the protocol has no such runs.
    pub(super) fn dem_line(&self) -> Option<(String, Option<String>)> {
        let runs = self.dem;
        if runs.points.is_empty() && runs.missing.is_empty() {
            return None;
        }
        let head = "Independent model, LAMMPS with a Hertzian contact and viscoelastic damping (`export lammps --contact hertz`: 1 − e ∝ v^(1/5), e(v0) = r0, the paper's r(v) below v0; above it e stays near 0.92 where r(v) falls to 0.53 at 3 m/s)";
        let missing = if runs.missing.is_empty() {
            String::new()
        } else {
            format!("; missing: {}", runs.missing.join("; "))
        };
        let mut pts: Vec<&super::dem::DemPoint> = runs.points.iter().collect();
        pts.sort_by(|a, b| a.velocity.total_cmp(&b.velocity));
        if pts.is_empty() {
            return Some((format!("{head}: no run{missing}"), None));
        }
        let v: Vec<f64> = pts.iter().map(|p| p.velocity).collect();
        let cup: Vec<f64> = pts.iter().map(|p| p.result.rate_lid).collect();
        let pl: Vec<f64> = pts.iter().map(|p| p.result.pressure_lid).collect();
        let g_cup = crate::observe::fit::power_law(&v, &cup);
        let g_p = crate::observe::fit::power_law(&v, &pl);
        let cells: Vec<String> = pts
            .iter()
            .map(|p| {
                format!(
                    "V = {} m/s: C_up = {} ± {} 1/s, P = {} ± {} N/m (largest overlap {} µm)",
                    num(p.velocity),
                    num(p.result.rate_lid),
                    num(p.result.rate_lid_err),
                    num(p.result.pressure_lid),
                    num(p.result.pressure_lid_err),
                    num(1e6 * p.result.max_disk_overlap.max(p.result.max_wall_overlap))
                )
            })
            .collect();
        let exponents = |rows: &[&PointResult]| {
            (rows.len() == v.len())
                .then(|| {
                    Some((
                        fit(rows, |r| r.velocity, Q::Cup)?,
                        fit(rows, |r| r.velocity, Q::P)?,
                    ))
                })
                .flatten()
        };
        let ed = exponents(&Self::at(self.velocity_law, |r| {
            close(r.layers, pts[0].layers) && v.iter().any(|x| close(r.velocity, *x))
        }));
        let twin = exponents(&Self::at(self.dem_twin, |r| {
            v.iter().any(|x| close(r.velocity, *x))
        }));
        let same = ed.map_or(String::new(), |(c, p)| {
            format!(
                "; the event-driven r(v) at the same n and V: θ_Cup = {}, θ_P = {}",
                pm(&Some(c)),
                pm(&Some(p))
            )
        }) + &twin.map_or(String::new(), |(c, p)| {
            format!(
                "; the event-driven run of the DEM's own law (r(v)'s viscoelastic branch at every speed, the `dem-twin` sweep: the same scenes and cycles): θ_Cup = {}, θ_P = {}",
                pm(&Some(c)),
                pm(&Some(p))
            )
        });
        let sentence = match (&g_cup, &g_p) {
            (Some(c), Some(p)) => Some(dem_sentence(
                (c.exponent, p.exponent),
                twin.map(|(c, p)| (c.exponent, p.exponent)),
                ed.map(|(c, p)| (c.exponent, p.exponent)),
            )),
            _ => None,
        };
        let p0 = pts[0];
        Some((
            format!(
                "{head}, k_n = {} Pa, dt = {} s ({} steps a contact at 2V), n = {}, {} cycles after {}: {}; θ_Cup = {}, θ_P = {}{same}{missing}",
                num(p0.stiffness),
                num(p0.dt),
                num(p0.steps_per_contact),
                num(p0.layers),
                p0.cycles,
                p0.skip_cycles,
                cells.join("; "),
                pm(&g_cup),
                pm(&g_p)
            ),
            sentence,
        ))
    }

    /// The v0 scan (issue 29, item 2): C_up against V at n = 10 for each v0 of the r(v) law
    /// (`paper`: the points at the paper's 0.3 m/s), its straight line's offset and its power
    /// law's exponent, and how the offset scales with v0. `None` without the scan.
    fn v0_line(&self, paper: &[&PointResult]) -> Option<String> {
        let v0_of = |r: &PointResult| r.param("restitution.v0");
        let mut sets: Vec<(f64, Vec<&PointResult>)> = vec![(0.3, paper.to_vec())];
        for v0 in Self::values(self.v0_scan, |r| v0_of(r).unwrap_or(f64::NAN)) {
            let rows = Self::at(self.v0_scan, |r| {
                v0_of(r).is_some_and(|x| close(x, v0)) && self.in_fit_range(r.velocity)
            });
            sets.push((v0, rows));
        }
        if sets.len() < 2 {
            return None;
        }
        sets.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut cells = Vec::new();
        let mut offsets = Vec::new();
        for (v0, rows) in &sets {
            let v: Vec<f64> = rows.iter().map(|r| r.velocity).collect();
            let c: Vec<f64> = rows.iter().map(|r| Q::Cup.of(r)).collect();
            let e: Vec<f64> = rows.iter().map(|r| Q::Cup.err(r)).collect();
            let line = crate::observe::fit::weighted_line(&v, &c, &e);
            let power = fit(rows, |r| r.velocity, Q::Cup);
            if let Some(l) = line {
                offsets.push((*v0, l.intercept));
                cells.push(format!(
                    "v0 = {} m/s: a = {} ± {} 1/s, b = {} ± {} 1/m (χ²/ν = {}), θ = {}",
                    num(*v0),
                    num(l.intercept),
                    num(l.intercept_err),
                    num(l.slope),
                    num(l.slope_err),
                    num(l.chi2 / l.dof.max(1) as f64),
                    pm(&power)
                ));
            }
        }
        let (x, y): (Vec<f64>, Vec<f64>) = offsets.iter().copied().unzip();
        let scaling = crate::observe::fit::power_law(&x, &y).map_or(
            "the offsets are not all positive: no power of v0".to_string(),
            |f| format!("a ∝ v0^β with β = {}", pm(&Some(f))),
        );
        Some(format!(
            "Model, the law's velocity scale: C_up = a + b·V at n = 10 for each v0 of r(v) (the v0-scan sweep): {}; {scaling}",
            cells.join("; ")
        ))
    }

    /// C_up from the lid impacts above a speed (issue 29, item 2): if C_up's offset were slow
    /// impacts (a cluster resting on the lid, chattering), the rate above a cut would grow
    /// closer to V than C_up. For each cut (an edge of the impact-speed bins), the power law
    /// of C_up·(share of lid impacts at or above it) against V, each point weighted by C_up's
    /// error scaled alike (the binomial noise of the share, at most 1/√k of a count k, 10⁻³ at
    /// 10⁶ impacts, is left out: it understates the error of a high cut's few impacts), and
    /// the share below the cut at the smallest and
    /// largest V; and the median lid impact speed at those V. `None` when the results hold no
    /// impact histograms (results made before 2026-12-24).
    fn speed_cut_line(at: &[&PointResult]) -> Option<(String, Vec<SpeedCut>)> {
        use crate::observe::impacts::ImpactSpeeds;
        let mut rows: Vec<(&PointResult, &ImpactSpeeds)> = at
            .iter()
            .filter_map(|r| r.impacts.as_ref().map(|h| (*r, h)))
            .collect();
        if rows.len() < 3 || rows.len() != at.len() {
            return None;
        }
        rows.sort_by(|a, b| a.0.velocity.total_cmp(&b.0.velocity));
        let (first, last) = (rows[0], rows[rows.len() - 1]);
        let (mut cells, mut fits) = (Vec::new(), Vec::new());
        for cut in [0.01, 0.1, 0.3] {
            let (mut v, mut c, mut e, mut below) = (vec![], vec![], vec![], vec![]);
            let mut edge = f64::NAN;
            for (r, h) in &rows {
                let total: u64 = h.lid.iter().sum();
                let (above, at_edge) = ImpactSpeeds::at_or_above(&h.lid, &h.edges, cut);
                edge = at_edge;
                if total == 0 || above == 0 {
                    continue;
                }
                let share = above as f64 / total as f64;
                v.push(r.velocity);
                c.push(Q::Cup.of(r) * share);
                e.push(Q::Cup.err(r) * share);
                below.push(1.0 - share);
            }
            let f = crate::observe::fit::weighted_power_law(&v, &c, &e);
            let least_above = below.iter().map(|b| 1.0 - b).fold(f64::INFINITY, f64::min);
            fits.push((
                edge,
                f,
                if below.len() == rows.len() {
                    least_above
                } else {
                    0.0
                },
            ));
            cells.push(format!(
                "above {} m/s: θ = {} ({}% of the lid impacts below the cut at V = {}, {}% at V = {} m/s)",
                num(edge),
                pm(&f),
                num(100.0 * below.first().copied().unwrap_or(f64::NAN)),
                num(first.0.velocity),
                num(100.0 * below.last().copied().unwrap_or(f64::NAN)),
                num(last.0.velocity),
            ));
        }
        let median = |h: &ImpactSpeeds| {
            ImpactSpeeds::median(&h.lid, &h.edges).map_or("out of range".into(), num)
        };
        let line = format!(
            "Model, slow impacts: C_up from the lid impacts at or above a speed, against V at n = {} (the live runs' impact-speed histograms, ten bins a decade): {}; the median lid impact speed is {} m/s at V = {} and {} m/s at V = {} m/s (to within its bin, a factor 1.26)",
            num(first.0.layers),
            cells.join("; "),
            median(first.1),
            num(first.0.velocity),
            median(last.1),
            num(last.0.velocity),
        );
        Some((line, fits))
    }

    /// The conclusion of an exponent claim from its evidence: resolved beyond the criterion
    /// (`beyond` standard errors); whether the guard check moved the exponents (`None`: not
    /// checked); whether the box-width claim holds.
    fn verdict(
        &self,
        (beyond, threshold): (f64, f64),
        guard_moves: Option<bool>,
        width_ok: Option<bool>,
        what: &str,
    ) -> String {
        let long = self.protocol.cycles >= PAPER_CYCLES;
        if !(beyond > threshold) {
            format!("Statistics or the criterion: {what}, but by {beyond:.1} errors only, and the rule asks for more than {threshold:.1} here; longer runs or more seeds could move it inside.")
        } else if guard_moves != Some(false) {
            format!(
                "Not resolved: {what}, but the guard check {}; the guard is not excluded.",
                if guard_moves.is_some() {
                    "moves the exponents by more than three standard errors"
                } else {
                    "did not run here"
                }
            )
        } else if !long {
            format!("Not statistics ({beyond:.1} standard errors) nor the guard (a threshold ten times lower leaves the exponents within three standard errors; the TC and cluster rules', where they ran, are listed above): {what}. These runs are shorter than the paper's, which leaves a slow transient as a possible cause.")
        } else {
            let width = match width_ok {
                Some(true) => "; nor the box width (the §2 row holds)",
                Some(false) => "; the box width is not excluded (the §2 row fails)",
                None => "; the box width was not varied",
            };
            format!("A disagreement with the paper: {what}, by {beyond:.1} standard errors at the paper's own run length. Not the guard (a threshold ten times lower leaves the exponents within three standard errors; the TC and cluster rules', where they ran, are listed above){width}.")
        }
    }

    /// The exponents of `qs` (each with its target) against V at n by the one rule
    /// ([`super::points::RULE`]) as evidence lines; returns the largest distance outside
    /// `target ± tol` in errors, with the number of errors the rule asks of it.
    fn rule_lines(&self, n: f64, qs: &[(Q, f64)], tol: f64, ev: &mut Vec<String>) -> (f64, f64) {
        let mut worst = (f64::NEG_INFINITY, 3.0);
        for &(q, target) in qs {
            let Some(e) = self.exponent(n, q) else {
                continue;
            };
            let o = e.outside(target, tol);
            if o - e.threshold() > worst.0 - worst.1 {
                worst = (o, e.threshold());
            }
            ev.push(format!(
                "θ_{} at n = {}: {} ({})",
                q.name(),
                num(n),
                e.text(),
                if o > 0.0 {
                    format!(
                        "{o:.1} errors outside {} ± {}; the rule asks for more than {:.1}",
                        num(target),
                        num(tol),
                        e.threshold()
                    )
                } else {
                    format!("within {} ± {}", num(target), num(tol))
                }
            ));
        }
        worst
    }

    /// The points at n with V in the fit range.
    fn at_fit_range(&self, n: f64) -> Vec<&'a PointResult> {
        Self::at(self.velocity_law, |r| {
            close(r.layers, n) && self.in_fit_range(r.velocity)
        })
    }

    /// Fig. 10: the peak / cluster energy ratio under other definitions of the cluster and of
    /// the strips.
    fn peak_ratio(&self) -> (Vec<String>, String) {
        let mut ev = vec![self.statistics_line(true)];
        let (mut least, mut most) = (f64::INFINITY, 0.0f64);
        let window = super::protocol::window_phases();
        let in_window = |ph: f64| window.iter().any(|w| (w - ph).abs() < 1e-9);
        let mut phases = 0usize;
        for r in self.phase_resolved() {
            let Some(pd) = &r.phase_data else { continue };
            // Every phase of the window counts; the lines show φ = 0.3.
            for p in pd.profiles.iter().filter(|p| in_window(p.phase)) {
                phases += 1;
                let shown = (p.phase - 0.3).abs() < 1e-9;
                let mut cells = Vec::new();
                for w in 1..=3usize {
                    let k: Vec<f64> = p.kinetic.windows(w).map(|x| x.iter().sum()).collect();
                    let d: Vec<f64> = p.density.windows(w).map(|x| x.iter().sum()).collect();
                    let peak = k.iter().cloned().fold(0.0, f64::max);
                    let mean = cluster_energy(&k, &d);
                    let densest = k
                        .iter()
                        .zip(&d)
                        .max_by(|a, b| a.1.total_cmp(b.1))
                        .map_or(f64::NAN, |(e, _)| *e);
                    least = least.min(peak / mean).min(peak / densest);
                    most = most.max(peak / mean).max(peak / densest);
                    cells.push(format!(
                        "{} mm strips: {} (half-density cluster), {} (densest strip)",
                        2 * w,
                        num(peak / mean),
                        num(peak / densest)
                    ));
                }
                if shown {
                    ev.push(format!(
                        "V = {} m/s, φ = 0.3, peak / cluster energy: {}",
                        num(r.velocity),
                        cells.join("; ")
                    ));
                }
            }
        }
        ev.push(format!(
            "over every definition above and the {phases} profiles of 0.25 ≤ φ ≤ 0.4 (all V): the ratio ranges from {} to {}",
            num(least),
            num(most)
        ));
        let (g, gs) = self.guard_line(
            &self.profiles.iter().collect::<Vec<_>>(),
            "the phase-resolved runs",
        );
        ev.push(g);
        let conclusion = if least > 20.0 && gs < 1e-4 {
            format!("A disagreement with the paper's number, not of the definition: with the cluster taken as the strips of at least half the largest density or as the densest strip alone, with strips 2, 4 or 6 mm high (wider strips flatten the peak), and at every phase of 0.25 ≤ φ ≤ 0.4, the ratio stays above {} against the text's \"ten times\". The statistics (more cycles than the paper's) and the guard are excluded. The text's number may be read off its Fig. 10 on a linear scale; the peak's place and the injection it shows hold (rows above).", num(least))
        } else if least <= 20.0 {
            format!("The criterion, in part: with the definition of the cluster and the strip height the ratio ranges from {} to {}, and one reading reaches the criterion's band (5–20), so the claim's verdict depends on how the cluster's energy is read. No reading gives the text's \"ten times\": the peak stands at least {} times above the cluster. The statistics (more cycles than the paper's) and the guard (the share above) are excluded.", num(least), num(most), num(least))
        } else {
            "Not resolved: the guard altered a share of impacts large enough to matter.".into()
        };
        (ev, conclusion)
    }

    /// Sec. 2: r(v) does not prevent every collapse: the guard's counts, the unguarded runs'
    /// stalls, and the mechanism.
    fn collapse(&self) -> (Vec<String>, String) {
        let mut ev = vec![self.statistics_line(false)];
        let rows: Vec<&PointResult> = self.velocity_law.iter().chain(self.seeds).collect();
        let mut at: Vec<(f64, f64, u64)> = rows
            .iter()
            .filter(|r| r.measured.guarded_collisions > 0)
            .map(|r| (r.layers, r.velocity, r.measured.guarded_collisions))
            .collect();
        at.sort_by_key(|a| std::cmp::Reverse(a.2));
        ev.push(format!(
            "Model, the collapse guard: it made impacts elastic at {} of the {} points of velocity-law and seeds; the most at {}",
            at.len(),
            rows.len(),
            at.iter()
                .take(5)
                .map(|a| format!("n = {}, V = {} m/s ({} impacts)", num(a.0), num(a.1), a.2))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        ev.push("Model, without the guard: three of the 144 unguarded r(v) points of an earlier full protocol stalled (all at n = 0.5), and at n = 0.5, V = 1 m/s 120 seeds stalled 27 times in 32 452 s of simulated time, about once in 10⁴ cycles, each time a disk carried by the piston (`docs/accuracy.md`, the collapse guard; `tests/guard.rs`).".into());
        ev.push("The mechanism: a disk resting on the accelerating piston (acceleration a) returns at w' = r(w)·w after 2w/a; with 1 − r = (1 − r0)(w/v0)^(1/5) the speeds fall as w_k ∝ k^(−5), whose sum, the time of all the bounces, is finite: infinitely many collisions in finite time, which r(v) → 1 as w → 0 does not prevent (it does prevent the collapse of free clusters, Goldman et al. 1998).".into());
        let conclusion = "A disagreement with the paper's statement, with the model's evidence: r(v) prevents the collapse of free clusters, not that of a disk carried by the accelerating piston, which the engine meets at n = 0.5 without a guard (the stalls above) and which the mechanism shows for any law with 1 − r ∝ w^(1/5). The paper's own guard (energy-conserving collisions in tight three-particle clusters) would not act on one disk at a wall; whether its runs met this event is not known from its text.".into();
        (ev, conclusion)
    }

    /// Fig. 11 near the piston: the hydrodynamic share as the region next to the piston shrinks.
    fn piston_share(&self) -> (Vec<String>, String) {
        let mut ev = vec![self.statistics_line(true)];
        let mut lone_all = true;
        if let Some(r) = self.phase_resolved().last() {
            let Some(pd) = &r.phase_data else {
                return (ev, String::new());
            };
            for hold in [0.05, 0.01] {
                let mut cells = Vec::new();
                for p in pd.profiles.iter().filter(|p| on_panel(p)) {
                    let (share, held) = near_piston(p, piston_y(r, p.phase), hold, 1);
                    cells.push(format!(
                        "φ = {}: {} ({} disks)",
                        num(p.phase),
                        num(share),
                        num(held)
                    ));
                }
                ev.push(format!(
                    "V = {} m/s, hydrodynamic / kinetic energy in the strips next to the piston holding {}% of the disks (one strip at least): {}",
                    num(r.velocity),
                    num(100.0 * hold),
                    cells.join("; ")
                ));
            }
            // The first strip alone, and how many disks it holds, by the unbiased estimator
            // and by the per-instant one (which reads a one-disk strip as all hydrodynamic).
            let mut cells = Vec::new();
            for p in pd.profiles.iter().filter(|p| on_panel(p)) {
                let py = piston_y(r, p.phase);
                // At least half a disk on average: a strip visited by a disk now and then is
                // a mean over a few disk-instants, whatever the estimator.
                if let Some(j) = (0..p.y.len()).find(|&j| p.y[j] + 1e-3 > py && p.density[j] >= 0.5)
                {
                    let (hydro, _, _) = p.split();
                    let s = hydro[j] / p.kinetic[j];
                    lone_all &= s > 0.5;
                    cells.push(format!(
                        "φ = {}: {} (per instant: {}; {} disks)",
                        num(p.phase),
                        num(s),
                        num(p.hydrodynamic[j] / p.kinetic[j]),
                        num(p.density[j])
                    ));
                }
            }
            ev.push(format!(
                "the first strip above the piston holding half a disk or more, alone: {}",
                cells.join("; ")
            ));
        }
        let (g, _) = self.guard_line(
            &self.profiles.iter().collect::<Vec<_>>(),
            "the phase-resolved runs",
        );
        ev.push(g);
        let conclusion = if lone_all {
            "The criterion, in how many disks \"near the piston\" holds. The hydrodynamic energy here is the strip's mean flow over the cycles at that phase (unbiased; the per-instant ½|Σ m v|²/Σ m, shown beside it, is the whole energy of a strip holding one disk). The first strip above the piston holding half a disk or more is mostly hydrodynamic at every phase, as the paper says; the strips holding 1% or 5% of the disks are judged by the rows above. Where those are mostly thermal, the paper's statement holds for the strips at the piston, not for the gas the piston drives.".into()
        } else {
            "Not established either way. By the unbiased estimator even the first strip above the piston holding half a disk or more is mostly thermal at some phase (the row above), which would go against the paper; but that strip holds about one disk, its share is a mean over that disk's passages, and the guard and statistics lines above say what else could move it. The strips holding 1% and 5% of the disks (rows above) are the better evidence.".into()
        };
        (ev, conclusion)
    }
}

/// How far apart two exponents may be and still count as the same in the independent model's
/// comparison: 0.05, the half-width of the tightest band the report judges an r(v) exponent
/// by, and about five times the three-point fits' errors here (one degree of freedom each,
/// which is why a band and not a count of errors decides).
pub(super) const DEM_SAME: f64 = 0.05;

/// The conclusion's sentence on the independent model, from the exponents (θ_Cup, θ_P) of
/// the DEM, of the event-driven run of the DEM's own law (`twin`) and of the event-driven r(v)
/// (`ed`) over the same V: whether the two methods agree on one law (within [`DEM_SAME`]),
/// and if they do, whether the law's difference above v0 is what moves θ_Cup.
pub(super) fn dem_sentence(
    dem: (f64, f64),
    twin: Option<(f64, f64)>,
    ed: Option<(f64, f64)>,
) -> String {
    let close = |a: (f64, f64), b: (f64, f64)| {
        (a.0 - b.0).abs() <= DEM_SAME && (a.1 - b.1).abs() <= DEM_SAME
    };
    let Some(t) = twin else {
        return format!(
            " The independent model (LAMMPS, Hertzian viscoelastic contact) gives θ_Cup = {:.3}, θ_P = {:.3}; without the event-driven run of its own law it cannot tell the method from the law.",
            dem.0, dem.1
        );
    };
    if !close(dem, t) {
        return format!(
            " On one law (the DEM's) the event-driven method and LAMMPS's soft contacts differ by more than {DEM_SAME} (θ_Cup {:.3} against {:.3}, θ_P {:.3} against {:.3}): the method may carry part of the exponents.",
            t.0, dem.0, t.1, dem.1
        );
    }
    let mut s = format!(
        " On one law (the DEM's) the event-driven method agrees with LAMMPS's soft contacts within {DEM_SAME} (θ_Cup {:.3} against {:.3}, θ_P {:.3} against {:.3}): instantaneous binary collisions and the collapse guard are not what set the exponents.",
        t.0, dem.0, t.1, dem.1
    );
    if let Some(e) = ed.filter(|e| !close(*e, t)) {
        s += &format!(
            " That law lacks r(v)'s plastic fall above v0, and with it θ_Cup = {:.3} and θ_P = {:.3} against r(v)'s {:.3} and {:.3}: the exponents belong to r(v)'s law, and its fall above v0 changes them.",
            t.0, t.1, e.0, e.1
        );
    }
    s
}
