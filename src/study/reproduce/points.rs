//! The measured points of the six sweeps, and how the claims and figures select and fit them.

use super::Protocol;
use crate::observe::fit::{power_law, PowerLaw};
use crate::study::sweep::PointResult;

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
            Q::Impulse => 0.0,
        }
    }
    pub(super) fn name(self) -> &'static str {
        match self {
            Q::T => "T",
            Q::Cup => "C_up",
            Q::Clow => "C_low",
            Q::P => "P",
            Q::Impulse => "ΔI_up",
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

/// The results of the six sweeps of a [`Protocol`].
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
