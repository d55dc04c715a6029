//! The one place where numeric types are named, plus the small numeric kernels that every
//! prediction shares (the cancellation-free quadratic root of Bannerman et al. 2014).

/// The floating-point type of the whole crate (SI units, seconds, metres, kilograms).
pub type Real = f64;

/// A 2-D vector (nalgebra, so geometry reads like geometry).
pub type Vec2 = nalgebra::Vector2<Real>;

/// Build a [`Vec2`].
#[inline(always)]
pub fn vec2(x: Real, y: Real) -> Vec2 {
    Vec2::new(x, y)
}

/// The first time `s ≥ 0` at which a separation function
/// `f(s) = c0 + c1·s + c2·s²` (with `f ≥ 0` meaning *apart*) reaches zero while decreasing,
/// i.e. the first contact of an approaching pair.
///
/// This is the event-detection rule of Bannerman, Lue & Woodcock ("Stable algorithm for
/// event detection in event-driven particle dynamics", 2014), written once for every shape:
/// - an overlapped (`c0 ≤ 0`) pair that is approaching (`c1 < 0`) collides **now** (`Some(0)`);
/// - an overlapped pair that is receding never collides while it separates; if the relative
///   acceleration brings it back (`c2 < 0`) it collides at the later root, or at the turning
///   point if it never separates at all;
/// - every root is computed in the cancellation-free form `q = -(c1 + sgn(c1)·√D)/2`,
///   roots `q/c2` and `c0/q`, so a grazing pair or a pair at contact keeps full precision.
///
/// Non-finite coefficients give `None` (they never enter from a validated scene).
#[inline]
pub fn first_contact(c0: Real, c1: Real, c2: Real) -> Option<Real> {
    if c0 <= 0.0 {
        if c1 < 0.0 {
            return Some(0.0);
        }
        if c2 >= 0.0 {
            return None;
        }
        // Concave, overlapped and receding: rises to a maximum, then falls.
        let disc = c1 * c1 - 4.0 * c2 * c0;
        if disc <= 0.0 {
            return Some(-c1 / (2.0 * c2));
        }
        let q = -0.5 * (c1 + disc.sqrt());
        return Some(q / c2);
    }
    if c2 > 0.0 {
        if c1 >= 0.0 {
            return None;
        }
        let disc = c1 * c1 - 4.0 * c2 * c0;
        if disc < 0.0 {
            return None;
        }
        let q = 0.5 * (disc.sqrt() - c1);
        Some(c0 / q)
    } else if c2 < 0.0 {
        let disc = c1 * c1 - 4.0 * c2 * c0;
        let sq = disc.sqrt();
        if c1 > 0.0 {
            Some(-0.5 * (c1 + sq) / c2)
        } else {
            Some(c0 / (0.5 * (sq - c1)))
        }
    } else if c1 < 0.0 {
        Some(-c0 / c1)
    } else {
        None
    }
}

/// The multiple of `l` to subtract from `d` to bring it nearest to zero on a periodic axis
/// of length `l`: 0 or ±l in one comparison for the differences that occur between neighbours,
/// a rounding for the rest (flights that crossed the box several times).
#[inline(always)]
pub fn image_shift(d: Real, l: Real) -> Real {
    let half = 0.5 * l;
    if d > half {
        if d - l > half {
            l * (d / l).round()
        } else {
            l
        }
    } else if d < -half {
        if d + l < -half {
            l * (d / l).round()
        } else {
            -l
        }
    } else {
        0.0
    }
}

/// Minimum-image convention on a periodic axis of length `l` (`half = l/2`): `d` less its
/// [`image_shift`], the one definition of the wrap (the engine's predictions subtract the same
/// shift).
#[inline(always)]
pub fn min_image(d: Real, l: Real, half: Real) -> Real {
    debug_assert_eq!(half, 0.5 * l);
    d - image_shift(d, l)
}

/// Wrap a coordinate into `[0, l)`. Exact (fmod), so a replay that applies the same wrap at the
/// same events reproduces positions bit for bit.
#[inline(always)]
pub fn wrap(x: Real, l: Real) -> Real {
    if (0.0..l).contains(&x) {
        return x;
    }
    let r = x.rem_euclid(l);
    if r >= l {
        0.0
    } else {
        r
    }
}

/// A sum of doubles kept exactly, as a list of non-overlapping partial sums (Shewchuk 1997,
/// "Adaptive precision floating-point arithmetic and fast robust geometric predicates", the
/// algorithm of Python's `math.fsum`): [`ExactSum::value`] is the exact sum correctly rounded
/// (ties to even), so it does not depend on the order of the terms or on how they were split
/// between sums later [`merged`](ExactSum::merge). That is what lets an analysis split at a
/// recording's keyframes and run on every core give the sequential analysis' bits. Each term
/// costs one two-sum a partial (one to three for the physical sums here). Non-finite terms
/// are summed apart, as IEEE adds them; a finite sum that overflows reads as ±∞.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ExactSum {
    /// Non-overlapping, in increasing magnitude; their exact sum is the sum of the terms.
    partials: Vec<Real>,
    /// The sum of the non-finite terms (and of overflowed partials), in IEEE arithmetic.
    special: Real,
}

impl ExactSum {
    /// The empty sum (0).
    pub const fn new() -> ExactSum {
        ExactSum {
            partials: Vec::new(),
            special: 0.0,
        }
    }

    /// Add one term.
    #[inline]
    pub fn add(&mut self, x: Real) {
        if !x.is_finite() {
            self.special += x;
            return;
        }
        let mut x = x;
        let mut kept = 0;
        for j in 0..self.partials.len() {
            let y = self.partials[j];
            let (a, b) = if x.abs() < y.abs() { (y, x) } else { (x, y) };
            let hi = a + b;
            if !hi.is_finite() {
                // Overflow of finite terms: the exact sum is beyond the doubles.
                self.special += hi;
                self.partials.clear();
                return;
            }
            let lo = b - (hi - a);
            if lo != 0.0 {
                self.partials[kept] = lo;
                kept += 1;
            }
            x = hi;
        }
        self.partials.truncate(kept);
        self.partials.push(x);
    }

    /// Add every term of `other` (the sum of a later part of the same series).
    pub fn merge(&mut self, other: &ExactSum) {
        for &p in &other.partials {
            self.add(p);
        }
        self.special += other.special;
    }

    /// The sum, correctly rounded to the nearest double (ties to even).
    pub fn value(&self) -> Real {
        if self.special != 0.0 || self.special.is_nan() {
            return self.special;
        }
        let p = &self.partials;
        let mut n = p.len();
        if n == 0 {
            return 0.0;
        }
        n -= 1;
        let mut hi = p[n];
        let mut lo = 0.0;
        while n > 0 {
            let x = hi;
            n -= 1;
            let y = p[n];
            hi = x + y;
            lo = y - (hi - x);
            if lo != 0.0 {
                break;
            }
        }
        // Half-way cases: the partials below decide the rounding (as `math.fsum` does).
        if n > 0 && ((lo < 0.0 && p[n - 1] < 0.0) || (lo > 0.0 && p[n - 1] > 0.0)) {
            let y = lo * 2.0;
            let x = hi + y;
            if y == x - hi {
                hi = x;
            }
        }
        hi
    }
}

/// Seeded standard normal deviates for unit tests: Box–Muller on a SplitMix64 stream (Steele,
/// Lea & Flood 2014), integer arithmetic and IEEE operations only, so a test's draws are the
/// same on every platform.
#[cfg(test)]
pub(crate) fn test_gauss(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        let mut u = || {
            seed = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = seed;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        };
        let (a, b) = (u().max(1e-300), u());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_contact_of_linear_and_quadratic_gaps() {
        // f = 1 - s: contact at 1.
        assert_eq!(first_contact(1.0, -1.0, 0.0), Some(1.0));
        // Receding linear: never.
        assert_eq!(first_contact(1.0, 1.0, 0.0), None);
        // f = (s-1)(s-2) = 2 - 3s + s²: first root 1.
        let s = first_contact(2.0, -3.0, 1.0).unwrap();
        assert!((s - 1.0).abs() < 1e-15);
        // Concave f = 1 + s - s²: positive root (1+√5)/2.
        let s = first_contact(1.0, 1.0, -1.0).unwrap();
        assert!((s - (1.0 + 5f64.sqrt()) / 2.0).abs() < 1e-15);
        // Overlapped and approaching: now.
        assert_eq!(first_contact(-1e-12, -1.0, 1.0), Some(0.0));
        // Overlapped and receding, convex: never.
        assert_eq!(first_contact(-1e-12, 1.0, 1.0), None);
        // Touching and receding under a concave relative acceleration (a disk that just left the
        // accelerating piston): comes back at s = -c1/c2 exactly.
        let s = first_contact(0.0, 2.0, -4.0).unwrap();
        assert_eq!(s, 0.5);
    }

    #[test]
    fn grazing_contact_keeps_precision() {
        // A tiny gap closed at speed 1: the cancellation-free root returns c0 itself.
        let c0 = 1e-300;
        let s = first_contact(c0, -2.0, 1.0).unwrap();
        assert!((s / (c0 / 2.0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn wrap_and_min_image() {
        assert_eq!(wrap(-0.5, 2.0), 1.5);
        assert_eq!(wrap(4.5, 2.0), 0.5);
        assert_eq!(wrap(1.0, 2.0), 1.0);
        assert_eq!(min_image(1.5, 2.0, 1.0), -0.5);
        assert_eq!(min_image(-1.5, 2.0, 1.0), 0.5);
        assert!((min_image(7.5, 2.0, 1.0) - (-0.5)).abs() < 1e-15);
    }

    /// The exact sum against integer arithmetic: terms k·2⁻⁴⁰ with |k| < 2⁶⁰ (ChaCha8 seed
    /// 30) sum exactly in i128, whose conversion rounds to nearest, ties to even, as `value`
    /// must. Any order and any split into merged parts give the same bits; cancellation
    /// (1e100 + 1 − 1e100 = 1) and half-way cases (2⁵³ + 1 + 2⁻⁵⁰ rounds up) are exact.
    #[test]
    fn exact_sum_is_correctly_rounded_and_order_free() {
        use rand::seq::SliceRandom;
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(30);
        for round in 0..200 {
            let n = rng.random_range(1..400);
            let bits = rng.random_range(1..61);
            let ks: Vec<i64> = (0..n)
                .map(|_| rng.random_range(-(1i64 << bits)..(1i64 << bits)))
                .collect();
            let scale = (2.0f64).powi(-40);
            let terms: Vec<f64> = ks.iter().map(|&k| k as f64 * scale).collect();
            // (k as f64 is exact for |k| < 2⁵³; the sum is taken of the doubles.)
            let exact: i128 = terms.iter().map(|&t| (t / scale) as i128).sum();
            let want = exact as f64 * scale;
            let mut order = terms.clone();
            for _ in 0..3 {
                order.shuffle(&mut rng);
                let cut = rng.random_range(0..=order.len());
                let (mut a, mut b) = (ExactSum::new(), ExactSum::new());
                order[..cut].iter().for_each(|&x| a.add(x));
                order[cut..].iter().for_each(|&x| b.add(x));
                a.merge(&b);
                assert_eq!(a.value().to_bits(), want.to_bits(), "round {round}");
            }
        }
        let mut s = ExactSum::new();
        [1e100, 1.0, -1e100].iter().for_each(|&x| s.add(x));
        assert_eq!(s.value(), 1.0);
        let mut h = ExactSum::new();
        [9007199254740992.0, 1.0, (2.0f64).powi(-50)]
            .iter()
            .for_each(|&x| h.add(x));
        assert_eq!(h.value(), 9007199254740994.0);
        let mut inf = ExactSum::new();
        [1.0, f64::INFINITY].iter().for_each(|&x| inf.add(x));
        assert_eq!(inf.value(), f64::INFINITY);
        assert_eq!(ExactSum::new().value(), 0.0);
    }
}
