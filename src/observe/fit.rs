//! Power-law fits X ∝ p^θ across recordings (the paper's Fig. 6 exponents): least squares of
//! log X against log p, with the slope's standard error and the largest residual
//! |log10 X − log10 X_fit| (the paper states < 0.1 for its fits).
//!
//! [`power_law`] weighs every point alike, and its error is the scatter's. [`weighted_power_law`]
//! weighs each point by its own standard error (σ of log X = σ_X / X, to first order: a bias
//! of order (σ_X/X)², 10⁻⁴ at the 1% errors of a measured point) and reports χ² with ν = n − 2
//! degrees of freedom. Its exponent error is the formal one, √(1/S_xx), widened by √(χ²/ν)
//! when the points scatter more than their errors say (a power law that does not hold, or
//! errors that are too small), never narrowed. What it cannot show: with few points (the
//! paper's sweeps have 5–11) χ²/ν itself scatters by √(2/ν) (0.47 at ν = 9), so a χ²/ν of
//! 1.5 is no evidence against the law; and errors from block averages of one run say nothing
//! of seed-to-seed spread.

use serde::Serialize;

/// One fitted power law.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct PowerLaw {
    /// Exponent θ and its standard error.
    pub exponent: f64,
    pub exponent_err: f64,
    /// Prefactor: X = prefactor · p^θ.
    pub prefactor: f64,
    /// Largest |log10 X − log10 X_fit| over the points.
    pub max_log10_residual: f64,
    pub points: usize,
    /// The weighted fit's χ² (`None` for an unweighted fit) and its degrees of freedom n − 2.
    pub chi2: Option<f64>,
    pub dof: usize,
}

/// ln p and ln X, when every value (and every error) is finite and positive and there are at
/// least two points.
fn logs(p: &[f64], x: &[f64], err: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
    let n = p.len();
    if n < 2
        || x.len() != n
        || p.iter()
            .chain(x)
            .chain(err)
            .any(|v| !(v.is_finite() && *v > 0.0))
    {
        return None;
    }
    Some((
        p.iter().map(|v| v.ln()).collect(),
        x.iter().map(|v| v.ln()).collect(),
    ))
}

/// Weighted least squares of `ly` on `lx`: slope, intercept, S_xx = Σ w (x − x̄)² and the
/// residuals; `None` when the abscissae do not spread. Weights of 1 give the plain fit bit
/// for bit (every product by 1 is exact).
fn least_squares(lx: &[f64], ly: &[f64], w: &[f64]) -> Option<(f64, f64, f64, Vec<f64>)> {
    let n = lx.len();
    let sw: f64 = w.iter().sum();
    let mx = w.iter().zip(lx).map(|(w, a)| w * a).sum::<f64>() / sw;
    let my = w.iter().zip(ly).map(|(w, b)| w * b).sum::<f64>() / sw;
    let sxx: f64 = w.iter().zip(lx).map(|(w, a)| w * (a - mx).powi(2)).sum();
    if !(sxx > 0.0) {
        return None;
    }
    let sxy: f64 = (0..n).map(|k| w[k] * (lx[k] - mx) * (ly[k] - my)).sum();
    let slope = sxy / sxx;
    let icept = my - slope * mx;
    let res = (0..n).map(|k| ly[k] - (icept + slope * lx[k])).collect();
    Some((slope, icept, sxx, res))
}

/// The fitted law from a least-squares solution.
fn law((slope, icept, res): (f64, f64, &[f64]), exponent_err: f64, chi2: Option<f64>) -> PowerLaw {
    PowerLaw {
        exponent: slope,
        exponent_err,
        prefactor: icept.exp(),
        max_log10_residual: res
            .iter()
            .map(|r| (r / std::f64::consts::LN_10).abs())
            .fold(0.0, f64::max),
        points: res.len(),
        chi2,
        dof: res.len() - 2,
    }
}

/// Fit X = a·p^θ to positive (p, X) pairs, every point weighed alike, the exponent's error
/// from the scatter (0 for two points); `None` with fewer than 2 distinct p or any
/// non-positive value.
pub fn power_law(p: &[f64], x: &[f64]) -> Option<PowerLaw> {
    let (lx, ly) = logs(p, x, &[])?;
    let n = lx.len();
    let (slope, icept, sxx, res) = least_squares(&lx, &ly, &vec![1.0; n])?;
    let err = if n > 2 {
        (res.iter().map(|r| r * r).sum::<f64>() / (n - 2) as f64 / sxx).sqrt()
    } else {
        0.0
    };
    Some(law((slope, icept, &res), err, None))
}

/// Fit X = a·p^θ weighing each point by its standard error `err` (see the module's text);
/// `None` as [`power_law`], or when an error is not finite and positive.
pub fn weighted_power_law(p: &[f64], x: &[f64], err: &[f64]) -> Option<PowerLaw> {
    if err.len() != p.len() {
        return None;
    }
    let (lx, ly) = logs(p, x, err)?;
    let w: Vec<f64> = x.iter().zip(err).map(|(x, e)| (x / e).powi(2)).collect();
    let (slope, icept, sxx, res) = least_squares(&lx, &ly, &w)?;
    let chi2: f64 = (0..res.len()).map(|k| w[k] * res[k] * res[k]).sum();
    let dof = res.len() - 2;
    let birge = if dof > 0 {
        (chi2 / dof as f64).max(1.0).sqrt()
    } else {
        1.0
    };
    Some(law(
        (slope, icept, &res),
        (1.0 / sxx).sqrt() * birge,
        Some(chi2),
    ))
}

/// A straight line X = intercept + slope · p, weighted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    pub intercept: f64,
    pub intercept_err: f64,
    pub slope: f64,
    pub slope_err: f64,
    /// χ² and its degrees of freedom n − 2: compared with [`weighted_power_law`]'s on the
    /// same points (both have two parameters), it says which shape the points prefer.
    pub chi2: f64,
    pub dof: usize,
}

/// Fit X = a + b·p weighing each point by its standard error `err` (χ² in X, not in ln X as
/// [`weighted_power_law`]; for errors small against X the two χ² are comparable). The
/// parameters' errors are from the weights, scaled by √(χ²/ν) when that exceeds 1 (as the
/// power law's). `None` with fewer than 3 points (no χ² to compare), abscissae that do not
/// spread, or a value or error that is not finite (errors also positive).
pub fn weighted_line(p: &[f64], x: &[f64], err: &[f64]) -> Option<Line> {
    let n = p.len();
    if n < 3
        || x.len() != n
        || err.len() != n
        || p.iter().chain(x).any(|v| !v.is_finite())
        || err.iter().any(|e| !(e.is_finite() && *e > 0.0))
    {
        return None;
    }
    let w: Vec<f64> = err.iter().map(|e| e.powi(-2)).collect();
    let (slope, icept, sxx, res) = least_squares(p, x, &w)?;
    let chi2: f64 = (0..n).map(|k| w[k] * res[k] * res[k]).sum();
    let dof = n - 2;
    let birge = (chi2 / dof as f64).max(1.0).sqrt();
    let sw: f64 = w.iter().sum();
    let mx = w.iter().zip(p).map(|(w, a)| w * a).sum::<f64>() / sw;
    Some(Line {
        intercept: icept,
        intercept_err: (1.0 / sw + mx * mx / sxx).sqrt() * birge,
        slope,
        slope_err: (1.0 / sxx).sqrt() * birge,
        chi2,
        dof,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Synthetic inputs: X = 3·V^1.7 with 2% multiplicative noise (seed 11) over the paper's
    /// eleven speeds 1..3 m/s: θ recovered within 3 standard errors and within 0.05; exact data
    /// give θ to round-off and zero residual.
    #[test]
    fn recovers_a_known_exponent() {
        let v: Vec<f64> = (0..11).map(|k| 1.0 + 0.2 * k as f64).collect();
        let exact: Vec<f64> = v.iter().map(|v| 3.0 * v.powf(1.7)).collect();
        let f = power_law(&v, &exact).unwrap();
        assert!(
            (f.exponent - 1.7).abs() < 1e-12
                && (f.prefactor - 3.0).abs() < 1e-12
                && f.max_log10_residual < 1e-12
        );
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let noisy: Vec<f64> = exact
            .iter()
            .map(|x| x * (1.0 + 0.02 * (2.0 * rng.random::<f64>() - 1.0)))
            .collect();
        let f = power_law(&v, &noisy).unwrap();
        assert!(
            (f.exponent - 1.7).abs() < (3.0 * f.exponent_err).max(1e-3)
                && (f.exponent - 1.7).abs() < 0.05,
            "{f:?}"
        );
        assert!(f.max_log10_residual < 0.01);
        assert!(power_law(&[1.0, 1.0], &[2.0, 3.0]).is_none());
        assert!(power_law(&[1.0, 2.0], &[2.0, -3.0]).is_none());
    }

    /// A standard normal deviate (Box–Muller) from a named portable generator.
    fn normal(rng: &mut ChaCha8Rng) -> f64 {
        let (u, v): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    /// Synthetic inputs with a known answer: X = 3·V^1.7 over the paper's eleven speeds, each
    /// point with its own relative error σ_k (1% to 6%) and Gaussian noise of that size, 400
    /// trials (seed 13). The weighted fit is unbiased (mean θ within 3 standard errors of
    /// the mean of 1.7), its χ²/ν averages 1 (ν = 9: within ±0.1, about 4 standard errors of
    /// that mean), and its error covers 1.7 in 68% ± 7% of trials (about 3 binomial standard
    /// errors); a point with a 100 times larger error, far off the law, barely moves it.
    #[test]
    fn weighted_fit_has_the_stated_coverage() {
        let v: Vec<f64> = (0..11).map(|k| 1.0 + 0.2 * k as f64).collect();
        let rel: Vec<f64> = (0..11).map(|k| 0.01 + 0.005 * k as f64).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        let trials = 400;
        let (mut sum_theta, mut sum_theta2, mut sum_chi, mut covered) = (0.0, 0.0, 0.0, 0);
        for _ in 0..trials {
            let x: Vec<f64> = (0..11)
                .map(|k| 3.0 * v[k].powf(1.7) * (1.0 + rel[k] * normal(&mut rng)))
                .collect();
            let err: Vec<f64> = (0..11).map(|k| rel[k] * 3.0 * v[k].powf(1.7)).collect();
            let f = weighted_power_law(&v, &x, &err).unwrap();
            assert_eq!(f.dof, 9);
            sum_theta += f.exponent;
            sum_theta2 += f.exponent * f.exponent;
            sum_chi += f.chi2.unwrap() / 9.0;
            // The formal error (the Birge widening only when χ²/ν > 1 would over-cover).
            let formal = f.exponent_err / (f.chi2.unwrap() / 9.0).max(1.0).sqrt();
            covered += ((f.exponent - 1.7).abs() < formal) as usize;
        }
        let n = trials as f64;
        let mean = sum_theta / n;
        let sd = (sum_theta2 / n - mean * mean).sqrt();
        assert!((mean - 1.7).abs() < 3.0 * sd / n.sqrt(), "{mean} ± {sd}");
        assert!((sum_chi / n - 1.0).abs() < 0.1, "{}", sum_chi / n);
        let coverage = covered as f64 / n;
        assert!((coverage - 0.683).abs() < 0.07, "{coverage}");
        // One outlier with a huge error: the exact law elsewhere still gives θ to 1e-3.
        let mut x: Vec<f64> = v.iter().map(|v| 3.0 * v.powf(1.7)).collect();
        let mut err: Vec<f64> = x.iter().map(|x| 0.01 * x).collect();
        x[5] *= 2.0;
        err[5] = x[5];
        let f = weighted_power_law(&v, &x, &err).unwrap();
        assert!((f.exponent - 1.7).abs() < 1e-3, "{f:?}");
        assert!(power_law(&v, &x).is_some_and(|u| (u.exponent - 1.7).abs() > 1e-2));
        assert!(weighted_power_law(&v, &x, &[0.0; 11]).is_none());
    }

    /// A line with an offset, X = 1870 + 4840·V with 1 % errors and Gaussian noise (fixed
    /// seed): the line fit recovers both within 3 standard errors with χ²/ν near 1, and the
    /// power law over the same points has a larger χ² (its exponent, below 1, only measures
    /// the offset). Over 400 such draws the mean χ²/ν of the line is 1 within 0.1: the χ² is
    /// unbiased for the true shape.
    #[test]
    fn a_line_with_an_offset_is_told_from_a_power_law() {
        let v: Vec<f64> = (0..10).map(|k| 1.2 + 0.2 * k as f64).collect();
        let mut gauss = crate::math::test_gauss(0x9e37_79b9_7f4a_7c15);
        let mut mean_chi2 = 0.0;
        let draws = 400;
        for d in 0..draws {
            let truth: Vec<f64> = v.iter().map(|v| 1870.0 + 4840.0 * v).collect();
            let err: Vec<f64> = truth.iter().map(|x| 0.01 * x).collect();
            let x: Vec<f64> = truth
                .iter()
                .zip(&err)
                .map(|(x, e)| x + e * gauss())
                .collect();
            let l = weighted_line(&v, &x, &err).unwrap();
            mean_chi2 += l.chi2 / l.dof as f64 / draws as f64;
            if d == 0 {
                assert!(
                    (l.intercept - 1870.0).abs() < 3.0 * l.intercept_err,
                    "{l:?}"
                );
                assert!((l.slope - 4840.0).abs() < 3.0 * l.slope_err, "{l:?}");
                let p = weighted_power_law(&v, &x, &err).unwrap();
                assert!(p.chi2.unwrap() > l.chi2, "{p:?} against {l:?}");
                assert!(p.exponent < 0.9, "{p:?}");
            }
        }
        assert!((mean_chi2 - 1.0).abs() < 0.1, "mean χ²/ν {mean_chi2}");
        assert!(weighted_line(&v[..2], &v[..2], &[1.0, 1.0]).is_none());
    }
}
