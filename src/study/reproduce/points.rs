//! The measured points of the eight sweeps, and how the claims and figures select and fit them.

use super::Protocol;
use crate::observe::fit::{power_law, PowerLaw};
use crate::study::sweep::{mean_and_error, PointResult};

/// Equal up to rounding (grid values read back from TOML).
pub(super) fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9 * (1.0 + b.abs())
}

/// A number as the report prints it: three decimals without trailing zeros, scientific
/// outside 0.01–10000.
pub(super) fn num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if (0.01..10000.0).contains(&a) {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.3e}")
    }
}

/// A measured quantity of a point.
#[derive(Clone, Copy)]
pub(super) enum Q {
    T,
    Cup,
    Clow,
    P,
    Impulse,
    /// The mean impulse per piston hit, P_piston / C_low (⟨v_low⟩ up to m).
    ImpulseLow,
}

impl Q {
    pub(super) fn of(self, r: &PointResult) -> f64 {
        let m = &r.measured;
        match self {
            Q::T => m.temperature,
            Q::Cup => m.rate_lid,
            Q::Clow => m.rate_piston,
            Q::P => m.pressure_lid,
            Q::Impulse => m.mean_impulse_lid,
            Q::ImpulseLow => m.pressure_piston / m.rate_piston,
        }
    }
    /// Its standard error (ΔI_up has none: 0).
    pub(super) fn err(self, r: &PointResult) -> f64 {
        let m = &r.measured;
        match self {
            Q::T => m.temperature_err,
            Q::Cup => m.rate_lid_err,
            Q::Clow => m.rate_piston_err,
            Q::P => m.pressure_lid_err,
            Q::Impulse | Q::ImpulseLow => 0.0,
        }
    }
    pub(super) fn name(self) -> &'static str {
        match self {
            Q::T => "T",
            Q::Cup => "C_up",
            Q::Clow => "C_low",
            Q::P => "P",
            Q::Impulse => "ΔI_up",
            Q::ImpulseLow => "ΔI_low",
        }
    }
}

/// A power-law fit of `q` against a parameter over the selected points.
pub(super) fn fit(
    rows: &[&PointResult],
    x: impl Fn(&PointResult) -> f64,
    q: Q,
) -> Option<PowerLaw> {
    let p: Vec<f64> = rows.iter().map(|r| x(r)).collect();
    let y: Vec<f64> = rows.iter().map(|r| q.of(r)).collect();
    power_law(&p, &y)
}

/// The one rule every exponent claim is judged by, as the report states it.
pub(super) const RULE: &str = "**How an exponent claim is judged.** A claim \"X ∝ p^θ with θ = θ₀\" holds when the measured θ lies within the band the row states around θ₀. Where the protocol ran several seeds at that n (the `seeds` sweep, with the scene's own seed 1 of the other sweeps), θ is the mean of the seeds' exponents and its error their standard error, s/√k; elsewhere θ and its error are one seed's fit (its error from the scatter of the points about the fit, which can understate the spread between runs: the seed rows say by how much). A claim that fails is a resolved difference, not statistics, when θ lies outside the band by more than three errors for a fit, and by more than Student's t at the same confidence (99.73%, two-sided) for k seeds: 235.8, 19.2, 9.22, 6.62 errors for k = 2, 3, 4, 5 (the error of k seeds is itself uncertain, by about 1/√(2(k − 1)): 41% at k = 4). Only a resolved difference can be called a disagreement with the paper, and only after the checks its diagnosis lists.";

/// Student's t quantile at the one-sided level Φ(3) = 0.99865 (three Gaussian standard errors)
/// for ν degrees of freedom: how many standard errors of a mean over ν + 1 seeds a difference
/// must exceed to be resolved at the confidence of three errors of a fit ([`RULE`]). Values
/// from `scipy.stats.t.ppf(norm.cdf(3), ν)` for ν ≤ 20; beyond, 3 + 8.3/ν (within 0.3% of
/// the quantile at ν = 30, 60, 120); ν = 0 (one fit) gives 3.
pub(super) fn resolution(nu: usize) -> f64 {
    const T: [f64; 20] = [
        235.801, 19.207, 9.219, 6.620, 5.507, 4.904, 4.530, 4.277, 4.094, 3.957, 3.850, 3.764,
        3.694, 3.636, 3.586, 3.544, 3.507, 3.475, 3.447, 3.422,
    ];
    match nu {
        0 => 3.0,
        1..=20 => T[nu - 1],
        _ => 3.0 + 8.3 / nu as f64,
    }
}

/// An exponent as a claim is judged by ([`RULE`]): the mean over seeds, or one seed's fit.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Exponent {
    pub(super) value: f64,
    pub(super) err: f64,
    /// Each seed's exponent and its fit's error (one entry: a single fit).
    pub(super) per_seed: Vec<(u64, f64, f64)>,
}

impl Exponent {
    /// The independent runs behind it.
    pub(super) fn seeds(&self) -> usize {
        self.per_seed.len()
    }

    /// Within `target ± tol`.
    pub(super) fn within(&self, target: f64, tol: f64) -> bool {
        (self.value - target).abs() <= tol
    }

    /// How far outside `target ± tol`, in its errors (≤ 0 inside).
    pub(super) fn outside(&self, target: f64, tol: f64) -> f64 {
        ((self.value - target).abs() - tol) / self.err.max(1e-12)
    }

    /// The errors a difference must exceed to be resolved ([`resolution`]).
    pub(super) fn threshold(&self) -> f64 {
        resolution(self.seeds().saturating_sub(1))
    }

    /// The mean seed-to-seed error over the mean of the fits' own errors (`None` for one fit):
    /// how much one seed's fit error understates (< 1: overstates) the spread of the mean.
    pub(super) fn understated(&self) -> Option<f64> {
        let k = self.seeds();
        (k > 1).then(|| {
            let fit = self.per_seed.iter().map(|s| s.2).sum::<f64>() / k as f64;
            self.err * (k as f64).sqrt() / fit.max(1e-300)
        })
    }

    /// "0.832 ± 0.004 over 4 seeds (0.830, …)" or "0.832 ± 0.005 (one seed's fit)".
    pub(super) fn text(&self) -> String {
        if self.seeds() < 2 {
            return format!("{:.3} ± {:.3} (one seed's fit)", self.value, self.err);
        }
        format!(
            "{:.3} ± {:.3} over {} seeds ({}; the seeds scatter by {:.1} times one fit's error)",
            self.value,
            self.err,
            self.seeds(),
            self.per_seed
                .iter()
                .map(|s| format!("seed {}: {:.3}", s.0, s.1))
                .collect::<Vec<_>>()
                .join(", "),
            self.understated().unwrap_or(f64::NAN)
        )
    }
}

/// The exponent θ of X ∝ p^θ over independent runs, from (seed, p, X) triples: each seed's
/// power-law fit (seeds with fewer than three distinct p are left out, as is a second value
/// at the same seed and p), then the mean of the exponents and its standard error over the
/// seeds ([`mean_and_error`]: unbiased for the variance; for k seeds the error's own relative
/// scatter is about 1/√(2(k − 1)), so it is judged with Student's t, [`resolution`]). With
/// one seed, that seed's fit and its error. `None` without a seed of three points.
pub(super) fn over_seeds(points: &[(u64, f64, f64)]) -> Option<Exponent> {
    let mut seeds: Vec<u64> = points.iter().map(|p| p.0).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let mut per_seed = Vec::new();
    for s in seeds {
        let mut mine: Vec<(f64, f64)> = Vec::new();
        for &(_, p, x) in points.iter().filter(|q| q.0 == s) {
            if !mine.iter().any(|m| close(m.0, p)) {
                mine.push((p, x));
            }
        }
        if mine.len() < 3 {
            continue;
        }
        let (p, x): (Vec<f64>, Vec<f64>) = mine.into_iter().unzip();
        if let Some(f) = power_law(&p, &x) {
            per_seed.push((s, f.exponent, f.exponent_err));
        }
    }
    match per_seed.len() {
        0 => None,
        1 => Some(Exponent {
            value: per_seed[0].1,
            err: per_seed[0].2,
            per_seed,
        }),
        _ => {
            let thetas: Vec<f64> = per_seed.iter().map(|s| s.1).collect();
            let (value, err) = mean_and_error(&thetas);
            Some(Exponent {
                value,
                err: err.unwrap_or(f64::NAN),
                per_seed,
            })
        }
    }
}

/// The results of the eleven sweeps of a [`Protocol`].
pub(super) struct Points<'a> {
    /// `velocity-law`: r(v), layers × V.
    pub(super) velocity_law: &'a [PointResult],
    /// `constant-r`: r = 0.95, layers × V.
    pub(super) constant_r: &'a [PointResult],
    /// `gap`: r(v), V = 2 m/s, layers × h − h0.
    pub(super) gap: &'a [PointResult],
    /// `profiles`: n = 5, V = 1, 2, 3 m/s, phase-resolved.
    pub(super) profiles: &'a [PointResult],
    /// `box-width`: r(v), V = 2 m/s, layers × L (the 20 cm points are `velocity_law`'s).
    pub(super) box_width: &'a [PointResult],
    /// `guard-check`: r(v), layers × V = 1, 3 m/s, the guard's threshold ten times lower.
    pub(super) guard_check: &'a [PointResult],
    /// `seeds`: r(v), a few layers × the fit velocities × seeds other than the scene's.
    pub(super) seeds: &'a [PointResult],
    /// `v0-scan`: r(v) with other v0, n = 10 × the fit velocities.
    pub(super) v0_scan: &'a [PointResult],
    /// `tc-guard`: r(v) with the TC guard, n = 10 × t_c × V.
    pub(super) tc_guard: &'a [PointResult],
    /// `cluster-guard`: r(v) with the cluster guard, n = 10 × gap × V.
    pub(super) cluster_guard: &'a [PointResult],
    /// `other-r`: constant r other than 0.95 × layers × V.
    pub(super) other_r: &'a [PointResult],
    /// `dem-twin`: the DEM runs' scenes event-driven with the DEM's law (full protocol only).
    pub(super) dem_twin: &'a [PointResult],
    /// The independent model's runs (LAMMPS, Hertzian contact), and why any are missing.
    pub(super) dem: &'a super::dem::DemRuns,
    pub(super) protocol: &'a Protocol,
}

impl<'a> Points<'a> {
    pub(super) fn at(
        rows: &'a [PointResult],
        f: impl Fn(&PointResult) -> bool,
    ) -> Vec<&'a PointResult> {
        rows.iter().filter(|r| f(r)).collect()
    }
    pub(super) fn layers(rows: &[PointResult]) -> Vec<f64> {
        let mut v: Vec<f64> = rows.iter().map(|r| r.layers).collect();
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| close(*a, *b));
        v
    }
    /// The distinct values of `f` over a sweep, in increasing order.
    pub(super) fn values(rows: &[PointResult], f: impl Fn(&PointResult) -> f64) -> Vec<f64> {
        let mut v: Vec<f64> = rows.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| close(*a, *b));
        v
    }
    /// The layer count closest to `n` in a sweep.
    pub(super) fn nearest(rows: &[PointResult], n: f64) -> Option<f64> {
        Self::layers(rows)
            .into_iter()
            .min_by(|a, b| (a - n).abs().total_cmp(&(b - n).abs()))
    }
    pub(super) fn in_fit_range(&self, v: f64) -> bool {
        self.protocol.fit_velocities.iter().any(|&x| close(x, v))
    }
    /// Exponents θ(n) of T, C_up, P against V (over 1–3 m/s) at each n of a sweep.
    pub(super) fn exponents(&self, rows: &'a [PointResult]) -> Vec<(f64, [Option<PowerLaw>; 3])> {
        Self::layers(rows)
            .into_iter()
            .map(|n| {
                let pts = Self::at(rows, |r| {
                    close(r.layers, n) && self.in_fit_range(r.velocity)
                });
                (
                    n,
                    [Q::T, Q::Cup, Q::P].map(|q| fit(&pts, |r| r.velocity, q)),
                )
            })
            .collect()
    }
    /// The exponent of `q` against V at n (the fit velocities), by the one rule ([`RULE`]):
    /// over the seeds of `velocity-law` and `seeds` where there are several, else the
    /// velocity-law fit. `None` without three points at n.
    pub(super) fn exponent(&self, n: f64, q: Q) -> Option<Exponent> {
        let triples: Vec<(u64, f64, f64)> = self
            .velocity_law
            .iter()
            .chain(self.seeds)
            .filter(|r| close(r.layers, n) && self.in_fit_range(r.velocity))
            .map(|r| (r.seed, r.velocity, q.of(r)))
            .collect();
        over_seeds(&triples)
    }

    /// The phase-resolved points, by increasing V.
    pub(super) fn phase_resolved(&self) -> Vec<&'a PointResult> {
        let mut prof: Vec<&PointResult> = self
            .profiles
            .iter()
            .filter(|r| r.phase_data.is_some())
            .collect();
        prof.sort_by(|a, b| a.velocity.total_cmp(&b.velocity));
        prof
    }
}

#[cfg(test)]
mod tests {
    use super::{over_seeds, resolution};
    use rand::{Rng, SeedableRng};

    /// The rule's quantiles: three errors for a fit, Student's t at Φ(3) for k seeds (scipy's
    /// values, to their three decimals), falling towards 3 as the seeds grow.
    #[test]
    fn the_rule_asks_students_t_of_few_seeds() {
        assert_eq!(resolution(0), 3.0);
        assert_eq!(resolution(3), 9.219);
        assert!((resolution(30) / 3.270 - 1.0).abs() < 0.003);
        assert!((resolution(120) / 3.064 - 1.0).abs() < 0.003);
        for nu in 1..200 {
            assert!(
                resolution(nu + 1) < resolution(nu) && resolution(nu) > 3.0,
                "{nu}"
            );
        }
    }

    /// A known answer: four seeds of exact power laws X = 2·V^θ_s, θ_s = 0.80, 0.82, 0.84,
    /// 0.86, over five speeds: the mean 0.83 and s/√4 = 0.012910 to round-off. A repeated
    /// (seed, V) is read once, and a seed with two speeds is left out.
    #[test]
    fn the_exponent_over_seeds_is_the_mean_of_the_seeds_fits() {
        let v = [1.0, 1.5, 2.0, 2.5, 3.0];
        let mut pts = Vec::new();
        for (s, th) in [(1u64, 0.80), (2, 0.82), (3, 0.84), (4, 0.86)] {
            for &x in &v {
                pts.push((s, x, 2.0 * f64::powf(x, th)));
            }
        }
        pts.push((2, 2.0, 99.0)); // a second value at seed 2, V = 2: ignored
        pts.push((9, 1.0, 1.0));
        pts.push((9, 3.0, 5.0)); // two speeds only: left out
        let e = over_seeds(&pts).unwrap();
        assert_eq!(e.seeds(), 4);
        assert!((e.value - 0.83).abs() < 1e-12, "{e:?}");
        let sd = (0.002f64 / 3.0).sqrt();
        assert!((e.err - sd / 2.0).abs() < 1e-12, "{e:?}");
        // One seed: its fit.
        let one: Vec<_> = pts.iter().copied().filter(|p| p.0 == 1).collect();
        let e = over_seeds(&one).unwrap();
        assert_eq!(e.seeds(), 1);
        assert!((e.value - 0.80).abs() < 1e-12 && e.err < 1e-12);
        assert!(over_seeds(&pts[..2]).is_none());
    }

    /// The rule's false alarms on data with a known answer. 20 000 synthetic protocols (ChaCha8
    /// seed 29) of four seeds whose exponents scatter by σ_s = 0.02 about θ = 0.9, each seed's
    /// five points with 0.5% noise (its fit error about 0.005, four times too small for the
    /// spread): judged by the rule (mean over seeds, Student's 9.22 errors) a true θ is called
    /// resolved from itself as often as three Gaussian errors allow (0.27%; counted 30–80 of
    /// 20 000, the binomial ±3.3σ), while one seed's fit with three of its own errors calls
    /// it in nearly half the trials (47% here; asserted above a third).
    #[test]
    fn the_rule_calls_a_true_exponent_resolved_as_rarely_as_three_errors() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(29);
        let mut gauss = move || {
            let (u, w): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * w).cos()
        };
        let v = [1.0, 1.5, 2.0, 2.5, 3.0];
        let (theta, trials) = (0.9, 20_000);
        let (mut rule, mut one_fit) = (0usize, 0usize);
        for _ in 0..trials {
            let mut pts = Vec::new();
            for s in 1..=4u64 {
                let th = theta + 0.02 * gauss();
                for &x in &v {
                    pts.push((s, x, 3.0 * f64::powf(x, th) * (1.0 + 0.005 * gauss())));
                }
            }
            let e = over_seeds(&pts).unwrap();
            rule += usize::from(e.outside(theta, 0.0) > e.threshold());
            let first: Vec<_> = pts.iter().copied().filter(|p| p.0 == 1).collect();
            let f = over_seeds(&first).unwrap();
            one_fit += usize::from(f.outside(theta, 0.0) > f.threshold());
        }
        assert!((30..=80).contains(&rule), "{rule} of {trials}");
        assert!(one_fit > trials / 3, "{one_fit} of {trials}");
    }
}
