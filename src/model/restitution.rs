//! Restitution laws r(v) of the normal impact speed v, used alike for disk–disk and disk–wall
//! impacts, and the numerics that evaluate them.
//!
//! The paper's law needs v^{1/5} and v^{−1/4}. Every other operation of the engine is IEEE
//! arithmetic and square roots, correctly rounded and so the same on every platform; the C
//! library's `pow` is not (its last bit is the platform's). Recordings store no restitution
//! (format 2 recomputes it), so the law's last bit is part of the file format: [`Numerics`]
//! names how it was computed, `/run` records it, and a reader replays each file with the
//! numerics it was written with. This build writes [`Numerics::Portable`]: [`fifth_root`]
//! (a table and a short series, IEEE arithmetic only) and `1/√√x`, the same bits on every
//! platform, within 2 ulp of the true root, and faster than `pow`.

use crate::math::Real;
use serde::{Deserialize, Serialize};

/// How the paper's law r(v) is evaluated, which decides its last bit (`/run`'s
/// `restitution_numerics`, `schemas/run.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Numerics {
    /// `x.powf(0.2)` and `x.powf(-0.25)`: the platform's C library `pow` (x86-64 glibc for
    /// every vibrobox file before 2026-12-24, which record no numerics).
    PlatformPow,
    /// [`fifth_root`] and `1/√√x`: IEEE arithmetic only, the same bits everywhere.
    #[default]
    Portable,
}

impl Numerics {
    /// Every numerics a recording may name.
    pub const ALL: [Numerics; 2] = [Numerics::PlatformPow, Numerics::Portable];

    /// The name `/run` records.
    pub fn name(self) -> &'static str {
        match self {
            Numerics::PlatformPow => "platform-pow",
            Numerics::Portable => "portable-1",
        }
    }

    /// The numerics a `/run` name means (`None`: unknown to this build).
    pub fn from_name(name: &str) -> Option<Numerics> {
        Numerics::ALL.into_iter().find(|n| n.name() == name)
    }
}

/// A restitution law with the numerics that evaluate it: what the engine and the readers
/// call at every impact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Law {
    pub restitution: Restitution,
    pub numerics: Numerics,
}

impl Law {
    /// The coefficient for a normal impact speed `v ≥ 0` (m/s).
    #[inline]
    pub fn coefficient(&self, v: Real) -> Real {
        self.restitution.coefficient_with(v, self.numerics)
    }

    /// True when every impact is elastic.
    pub fn is_elastic(&self) -> bool {
        self.restitution.is_elastic()
    }
}

impl From<Restitution> for Law {
    /// The law with this build's numerics.
    fn from(restitution: Restitution) -> Law {
        Law {
            restitution,
            numerics: Numerics::default(),
        }
    }
}

/// A restitution law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Restitution {
    /// r = 1 for every impact.
    Elastic,
    /// r constant, 0 < r ≤ 1.
    Constant(Real),
    /// McNamara & Falcon (2008), Eq. (1): viscoelastic below `v0`, plastic above,
    /// r(v) = 1 − (1 − r0)(v/v0)^{1/5} for v ≤ v0 and r0 (v/v0)^{−1/4} for v ≥ v0.
    Velocity { r0: Real, v0: Real },
}

impl Restitution {
    /// The coefficient for a normal impact speed `v ≥ 0` (m/s), with this build's numerics
    /// ([`Numerics::Portable`]).
    #[inline]
    pub fn coefficient(&self, v: Real) -> Real {
        self.coefficient_with(v, Numerics::Portable)
    }

    /// The coefficient for a normal impact speed `v ≥ 0` (m/s), evaluated with `numerics`
    /// (the paper's law only; the others are exact).
    #[inline]
    pub fn coefficient_with(&self, v: Real, numerics: Numerics) -> Real {
        match *self {
            Restitution::Elastic => 1.0,
            Restitution::Constant(r) => r,
            Restitution::Velocity { r0, v0 } => {
                let x = v / v0;
                match (numerics, x <= 1.0) {
                    (Numerics::Portable, true) => 1.0 - (1.0 - r0) * fifth_root(x),
                    (Numerics::Portable, false) => r0 / x.sqrt().sqrt(),
                    (Numerics::PlatformPow, true) => 1.0 - (1.0 - r0) * x.powf(0.2),
                    (Numerics::PlatformPow, false) => r0 * x.powf(-0.25),
                }
            }
        }
    }

    /// True when every impact is elastic.
    pub fn is_elastic(&self) -> bool {
        matches!(self, Restitution::Elastic)
            || matches!(self, Restitution::Constant(r) if *r == 1.0)
    }

    /// Whether the law allows inelastic collapse, infinitely many collisions in finite time.
    /// A constant r < 1 does, in clusters and against the piston. So does the paper's r(v):
    /// it tends to 1 as v → 0, which prevents the collapse of clusters (McNamara & Falcon,
    /// Sec. II, citing Goldman et al. 1998), but not that of a disk carried by the
    /// accelerating piston. There each bounce returns at w' = r(w)·w after 2w/a, and with
    /// r = 1 − c·w^(1/5) the speeds fall as w_k ∝ k^(−5), whose sum, the time of all bounces,
    /// is finite (the reproduction's r(v) runs stalled so at n = 0.5, docs/accuracy.md).
    /// Only elastic disks cannot collapse.
    pub fn can_collapse(&self) -> bool {
        !self.is_elastic()
    }
}

/// Bins per octave of the fifth root's table: the mantissa's top 7 bits.
const ROOT_BITS: u32 = 7;
const ROOT_BINS: usize = 1 << ROOT_BITS;

/// The bins' centres c_b = 1 + (b + ½)/128 (exact), and 1/c_b rounded.
const fn centre(b: usize) -> f64 {
    1.0 + (b as f64 + 0.5) / ROOT_BINS as f64
}

/// Veltkamp's split of x into two halves of 26 bits: x = hi + lo exactly.
const fn split(x: f64) -> (f64, f64) {
    let c = 134_217_729.0 * x; // (2^27 + 1) x
    let hi = c - (c - x);
    (hi, x - hi)
}

/// Dekker's exact product: a·b = p + e, both doubles (IEEE arithmetic, no fused multiply-add).
const fn two_product(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    let (ah, al) = split(a);
    let (bh, bl) = split(b);
    (p, ((ah * bh - p) + ah * bl + al * bh) + al * bl)
}

/// (2^r · c_b)^{1/5} for r = 0…4 as an unevaluated sum hi + lo, interleaved: hi by 64 Newton
/// steps y ← (4y + a/y⁴)/5 from y = 2, above every root (a < 32), which fall to the root and
/// stay within an ulp of it; lo = (a − hi⁵)/(5 hi⁴), with hi⁵ in double-double arithmetic
/// (error about 2⁻¹⁰⁰). Each step is IEEE arithmetic, so the table's bits are the same
/// wherever it is computed (here at compile time, and by `tests/python/check_recording.py`).
const ROOT_TABLE: [f64; 2 * 5 * ROOT_BINS] = {
    let mut t = [0.0; 2 * 5 * ROOT_BINS];
    let mut r = 0;
    while r < 5 {
        let mut b = 0;
        while b < ROOT_BINS {
            let a = centre(b) * (1u32 << r) as f64;
            let mut y = 2.0;
            let mut k = 0;
            while k < 64 {
                let y2 = y * y;
                y = (4.0 * y + a / (y2 * y2)) / 5.0;
                k += 1;
            }
            // hi⁵ = (p, e) by four exact products, each low part carried along.
            let (mut p, mut e) = (y, 0.0);
            let mut k = 0;
            while k < 4 {
                let (ph, pl) = two_product(p, y);
                p = ph;
                e = pl + e * y;
                k += 1;
            }
            let y2 = y * y;
            t[2 * (r * ROOT_BINS + b)] = y;
            t[2 * (r * ROOT_BINS + b) + 1] = ((a - p) - e) / (5.0 * (y2 * y2));
            b += 1;
        }
        r += 1;
    }
    t
};

const INV_CENTRE: [f64; ROOT_BINS] = {
    let mut t = [0.0; ROOT_BINS];
    let mut b = 0;
    while b < ROOT_BINS {
        t[b] = 1.0 / centre(b);
        b += 1;
    }
    t
};

/// The binomial series of (1 + ε)^{1/5} to ε⁶: C_k = (1/5 choose k).
const SERIES: [f64; 6] = [0.2, -0.08, 0.048, -0.0336, 0.025536, -0.0204288];

/// x^{1/5} for x ≥ 0, with IEEE arithmetic only: the same bits on every platform.
///
/// x = m·2^e with m ∈ [1, 2) and e = 5q + r (0 ≤ r < 5); m falls in one of 128 bins of
/// centre c (its top 7 bits), so x^{1/5} = (2^r c)^{1/5} · (1 + ε)^{1/5} · 2^q with
/// ε = (m − c)/c, |ε| ≤ 2⁻⁸. The first factor is tabulated as a sum of two doubles h + l,
/// the second is 1 + s with s the binomial series to ε⁶ (its remainder below 3·10⁻¹⁹), and
/// the result is (h + (l + h·s))·2^q, rounded once where it matters. Exact on perfect fifth
/// powers and within 2 ulp of the true root elsewhere (tested against `pow` over 610
/// decades); 0 gives 0, ∞ gives ∞, NaN and negative x give NaN. `schemas/collisions.md`
/// states the steps for other readers.
#[inline]
pub fn fifth_root(x: f64) -> f64 {
    if !(x > 0.0 && x < f64::INFINITY) {
        return if x == 0.0 || x == f64::INFINITY {
            x
        } else {
            f64::NAN
        };
    }
    // A subnormal x is scaled up by 2^100 (exact), its root down by 2^20.
    let (bits, shift) = if x < f64::MIN_POSITIVE {
        ((x * TWO_POW_100).to_bits(), -20)
    } else {
        (x.to_bits(), 0)
    };
    let e = ((bits >> 52) as i64) - 1023;
    let (q, r) = (e.div_euclid(5), e.rem_euclid(5) as usize);
    let b = ((bits >> (52 - ROOT_BITS)) as usize) & (ROOT_BINS - 1);
    let m = f64::from_bits((bits & ((1u64 << 52) - 1)) | 1.0f64.to_bits());
    // m − c is exact (both in [1, 2)).
    let eps = (m - centre(b)) * INV_CENTRE[b];
    let s = &SERIES;
    // (1 + ε)^{1/5} − 1, small: its rounding errors are ε/5 of an ulp of the result.
    // Estrin's scheme: three independent pairs, for a short dependency chain.
    let e2 = eps * eps;
    let series =
        eps * ((s[0] + eps * s[1]) + e2 * ((s[2] + eps * s[3]) + e2 * (s[4] + eps * s[5])));
    let (hi, lo) = (
        ROOT_TABLE[2 * (r * ROOT_BINS + b)],
        ROOT_TABLE[2 * (r * ROOT_BINS + b) + 1],
    );
    let scale = f64::from_bits(((q + shift + 1023) as u64) << 52);
    (hi + (lo + hi * series)) * scale
}

const TWO_POW_100: f64 = 1_267_650_600_228_229_401_496_703_205_376.0;

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference values: `physics-reference.md` §5.1, recomputed from the paper's Eq. (1).
    #[test]
    fn paper_law_matches_tabulated_values() {
        let law = Restitution::Velocity { r0: 0.95, v0: 0.3 };
        let table = [
            (0.0, 1.0),
            (1e-3, 0.984021),
            (0.01, 0.974675),
            (0.1, 0.959863),
            (0.2, 0.953895),
            (0.3, 0.950000),
            (0.5, 0.836106),
            (0.8, 0.743415),
            (1.0, 0.703079),
            (2.0, 0.591216),
            (3.0, 0.534224),
            (5.0, 0.470177),
            (10.0, 0.395370),
        ];
        for numerics in [Numerics::Portable, Numerics::PlatformPow] {
            for (v, r) in table {
                let got = law.coefficient_with(v, numerics);
                assert!(
                    (got - r).abs() < 5e-7,
                    "{numerics:?}: r({v}) = {got}, expected {r}"
                );
            }
        }
    }

    /// Distance in units in the last place between two positive doubles.
    fn ulps(a: f64, b: f64) -> u64 {
        a.to_bits().abs_diff(b.to_bits())
    }

    /// The portable fifth root against the exact roots of perfect fifth powers (k⁵·2⁵ʲ is an
    /// exact double for k ≤ 1000, its root k·2ʲ), which it must give exactly, and against the
    /// C library's `pow` over every decade from 10⁻³¹⁰ (subnormal) to 10³⁰⁰: within 2 ulp.
    /// `pow(x, 0.2)` is not the fifth root: the double 0.2 is 1/5 + 2⁻⁵⁴/5, so it is
    /// x^{1/5}·(1 + 2⁻⁵⁴ ln x / 5), 35 ulp off at 10⁻³⁰⁰; the reference undoes that factor
    /// (and keeps pow's own error, about half an ulp on glibc).
    #[test]
    fn fifth_root_is_within_two_ulp() {
        for k in 1..=1000u64 {
            for j in [-40i32, 0, 40] {
                let scale = 2f64.powi(j);
                let x = (k * k * k * k * k) as f64 * scale.powi(5);
                let want = k as f64 * scale;
                assert_eq!(fifth_root(x), want, "({x})^(1/5)");
            }
        }
        let mut worst = 0;
        let mut x = 1e-310f64;
        while x < 1e300 {
            let reference = x.powf(0.2) * (1.0 - 2f64.powi(-54) / 5.0 * x.ln());
            let u = ulps(fifth_root(x), reference);
            assert!(u <= 2, "({x})^(1/5): {} against {reference}", fifth_root(x));
            worst = worst.max(u);
            x *= 1.000_37;
        }
        assert!(
            worst >= 1,
            "the sweep should meet the reference's rounding somewhere"
        );
        assert_eq!(fifth_root(0.0), 0.0);
        assert_eq!(fifth_root(f64::INFINITY), f64::INFINITY);
        assert!(fifth_root(-1.0).is_nan() && fifth_root(f64::NAN).is_nan());
    }

    /// The portable law is within 2 ulp of the platform's on the paper's law from 10⁻⁹ v0
    /// to 10³ v0, and its table is the one `schemas/collisions.md` describes (pinned by a
    /// digest of its bits: a change to it changes every recording's last bits).
    #[test]
    fn portable_law_is_the_documented_one() {
        let law = Restitution::Velocity { r0: 0.95, v0: 0.3 };
        let mut v = 3e-10;
        while v < 300.0 {
            let (a, b) = (
                law.coefficient_with(v, Numerics::Portable),
                law.coefficient_with(v, Numerics::PlatformPow),
            );
            assert!(ulps(a, b) <= 2, "r({v}): {a} against {b}");
            v *= 1.001;
        }
        let bytes: Vec<u8> = ROOT_TABLE
            .iter()
            .chain(INV_CENTRE.iter())
            .flat_map(|t| t.to_le_bytes())
            .collect();
        assert_eq!(
            format!("{:016x}", crate::hash::fnv1a(&bytes)),
            "1df0c5c7ab48e348"
        );
        assert_eq!(Numerics::from_name("portable-1"), Some(Numerics::Portable));
        assert_eq!(
            Numerics::from_name("platform-pow"),
            Some(Numerics::PlatformPow)
        );
        assert_eq!(Numerics::from_name("pow"), None);
    }

    #[test]
    fn paper_law_is_continuous_at_v0_and_outgoing_speed_grows() {
        let law = Restitution::Velocity { r0: 0.95, v0: 0.3 };
        let below = law.coefficient(0.3 * (1.0 - 1e-12));
        let above = law.coefficient(0.3 * (1.0 + 1e-12));
        assert!((below - above).abs() < 1e-12);
        let mut last = 0.0;
        for k in 1..2000 {
            let v = k as f64 * 0.005;
            let out = v * law.coefficient(v);
            assert!(out > last, "r(v)·v must increase with v (at v = {v})");
            assert!(law.coefficient(v) <= 1.0);
            last = out;
        }
    }
}
