//! The piston waveform: two joined parabolas (McNamara & Falcon 2005, as reconstructed in
//! `physics-reference.md` §2).
//!
//! The piston has constant acceleration ±16·A·f² on alternating half periods, so its velocity
//! is a triangle wave of amplitude V = 4·A·f. Its highest point is y = 0 (phase 1/2) and its
//! lowest y = −A (phase 0). Time is cut into **pieces** m ∈ ℤ of half a period, centred on
//! t_m = m/(2f): even pieces are centred on a lowest point (acceleration +16Af²), odd pieces on
//! a highest point (acceleration −16Af²). Inside a piece the position is exactly
//! y = y_m + ½·a_m·(t − t_m)², so every disk–piston contact is the root of a quadratic.

use crate::math::Real;

/// The piston drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// Peak-to-peak amplitude A (m).
    pub amplitude: Real,
    /// Frequency f (Hz).
    pub frequency: Real,
}

/// One parabola piece of the waveform.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Piece {
    pub index: i64,
    /// Start and end time of the piece (s).
    pub start: Real,
    pub end: Real,
    /// Centre time t_m (s), position there y_m (m) and constant acceleration a_m (m/s²).
    pub centre: Real,
    pub y_centre: Real,
    pub accel: Real,
}

impl Piece {
    /// Position and velocity of the piston at time `t` inside this piece.
    #[inline]
    pub fn state(&self, t: Real) -> (Real, Real) {
        let tau = t - self.centre;
        (
            self.y_centre + 0.5 * self.accel * tau * tau,
            self.accel * tau,
        )
    }
}

impl Drive {
    /// Top speed V = 4·A·f (m/s).
    pub fn top_speed(&self) -> Real {
        4.0 * self.amplitude * self.frequency
    }

    /// Magnitude of the acceleration, 16·A·f² (m/s²).
    pub fn accel(&self) -> Real {
        16.0 * self.amplitude * self.frequency * self.frequency
    }

    /// Period 1/f (s).
    pub fn period(&self) -> Real {
        1.0 / self.frequency
    }

    /// Drive phase φ = (f·t) mod 1.
    pub fn phase(&self, t: Real) -> Real {
        (self.frequency * t).rem_euclid(1.0)
    }

    /// Index of the piece containing `t` (pieces are half-open, [start, end)).
    #[inline]
    pub fn piece_index(&self, t: Real) -> i64 {
        (2.0 * self.frequency * t + 0.5).floor() as i64
    }

    /// Piece number `m`.
    #[inline]
    pub fn piece(&self, m: i64) -> Piece {
        let half = 0.5 / self.frequency;
        let centre = m as Real * half;
        let even = m.rem_euclid(2) == 0;
        let a = self.accel();
        Piece {
            index: m,
            start: centre - 0.5 * half,
            end: centre + 0.5 * half,
            centre,
            y_centre: if even { -self.amplitude } else { 0.0 },
            accel: if even { a } else { -a },
        }
    }

    /// The piece containing `t`.
    #[inline]
    pub fn piece_at(&self, t: Real) -> Piece {
        self.piece(self.piece_index(t))
    }

    /// Piston position (m) and velocity (m/s) at time `t`.
    pub fn state(&self, t: Real) -> (Real, Real) {
        self.piece_at(t).state(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Drive {
        Drive {
            amplitude: 0.025,
            frequency: 20.0,
        }
    }

    /// Reference: `physics-reference.md` §2 (y range [−A, 0], V = 4Af at φ = 1/4, ±16Af²).
    #[test]
    fn waveform_extremes_speed_and_continuity() {
        let d = paper();
        let p = d.period();
        let (y0, v0) = d.state(0.0);
        assert!((y0 + 0.025).abs() < 1e-15 && v0.abs() < 1e-12);
        let (yh, vh) = d.state(0.5 * p);
        assert!(yh.abs() < 1e-15 && vh.abs() < 1e-12);
        let (yq, vq) = d.state(0.25 * p * (1.0 - 1e-12));
        assert!((yq + 0.0125).abs() < 1e-12);
        assert!((vq - 2.0).abs() < 1e-9, "top speed V = 4Af = 2 m/s");
        let (y3, v3) = d.state(0.75 * p);
        assert!((y3 + 0.0125).abs() < 1e-12 && (v3 + 2.0).abs() < 1e-9);
        // Continuity across every piece boundary over a few periods.
        for m in -3..12 {
            let a = d.piece(m);
            let b = d.piece(m + 1);
            let (ya, va) = a.state(a.end);
            let (yb, vb) = b.state(b.start);
            assert!(
                (ya - yb).abs() < 1e-14 && (va - vb).abs() < 1e-12,
                "piece {m}"
            );
        }
        // The waveform stays within [−A, 0] and its acceleration is ±16Af².
        for k in 0..1000 {
            let t = k as f64 * p / 997.0;
            let (y, _) = d.state(t);
            assert!((-0.025 - 1e-15..=1e-15).contains(&y));
            assert_eq!(d.piece_at(t).accel.abs(), 16.0 * 0.025 * 400.0);
        }
    }
}
