//! Power-law fits X ∝ p^θ across recordings (the paper's Fig. 6 exponents): least squares of
//! log X against log p, with the slope's standard error and the largest residual
//! |log10 X − log10 X_fit| (the paper states < 0.1 for its fits).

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
}

/// Fit X = a·p^θ to positive (p, X) pairs; `None` with fewer than 2 distinct p or any
/// non-positive value.
pub fn power_law(p: &[f64], x: &[f64]) -> Option<PowerLaw> {
    let n = p.len();
    if n < 2 || x.len() != n || p.iter().chain(x).any(|v| !(v.is_finite() && *v > 0.0)) {
        return None;
    }
    let lx: Vec<f64> = p.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let mx = lx.iter().sum::<f64>() / n as f64;
    let my = ly.iter().sum::<f64>() / n as f64;
    let sxx: f64 = lx.iter().map(|a| (a - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let slope = sxy / sxx;
    let icept = my - slope * mx;
    let res: Vec<f64> = lx
        .iter()
        .zip(&ly)
        .map(|(a, b)| b - (icept + slope * a))
        .collect();
    let err = if n > 2 {
        (res.iter().map(|r| r * r).sum::<f64>() / (n - 2) as f64 / sxx).sqrt()
    } else {
        0.0
    };
    let max = res
        .iter()
        .map(|r| (r / std::f64::consts::LN_10).abs())
        .fold(0.0, f64::max);
    Some(PowerLaw {
        exponent: slope,
        exponent_err: err,
        prefactor: icept.exp(),
        max_log10_residual: max,
        points: n,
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
}
