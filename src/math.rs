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
}
