//! The kinetic-energy colour scale: a fixed, stated map from a disk's kinetic energy ½mv² (J)
//! to a colour, on a logarithmic axis between two energies fixed for the whole recording.
//!
//! By default the ends are the kinetic energies of a disk moving at V/60 (blue) and at V/2
//! (red), V the piston's top speed: for the paper's scene (m = 3·10⁻⁵ kg, V = 2 m/s) that is
//! 1.7·10⁻⁸ J to 1.5·10⁻⁵ J. In that scene's steady state (measured over 8 instants, 4 000
//! disks) the 5th, 50th and 95th percentiles of a disk's speed are 0.022 V, 0.087 V and 0.35 V,
//! which this scale puts at 0.09, 0.48 and 0.89 of the bar, the middle half between 0.34 and
//! 0.62: the disks spread over the whole ramp (the earlier V/100 to 2V put the middle half
//! between 0.32 and 0.49, cyan to green, and 95 % below 0.67).
//! Periodic boxes, which have no piston, use the initial rms speed in place of V. Energies
//! outside the range take the end colours.

/// The colour stops, evenly spaced on the log axis: blue, cyan, green, yellow, red. They are
/// bright enough to read on the viewer's dark background, and ordered like a thermometer.
pub const STOPS: [[u8; 3]; 5] = [
    [50, 90, 230],
    [40, 190, 230],
    [90, 215, 90],
    [245, 210, 40],
    [230, 40, 35],
];

/// The default scale's ends are the energies at speeds V / `LOW_DIVISOR` and V / `HIGH_DIVISOR`.
pub const LOW_DIVISOR: f64 = 60.0;
pub const HIGH_DIVISOR: f64 = 2.0;

/// A logarithmic kinetic-energy scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyScale {
    /// Energy of the first colour (J), > 0.
    pub low: f64,
    /// Energy of the last colour (J), > `low`.
    pub high: f64,
}

impl EnergyScale {
    /// The default scale for disks of mass `mass` (kg) and a reference speed `speed` (m/s):
    /// from ½·m·(speed/60)² to ½·m·(speed/2)².
    pub fn for_speed(mass: f64, speed: f64) -> EnergyScale {
        EnergyScale {
            low: 0.5 * mass * (speed / LOW_DIVISOR).powi(2),
            high: 0.5 * mass * (speed / HIGH_DIVISOR).powi(2),
        }
    }

    /// Position of energy `e` on the scale, clamped to [0, 1] (0 for e ≤ low, NaN → 0).
    pub fn position(&self, e: f64) -> f64 {
        if e.is_nan() || e <= self.low {
            return 0.0;
        }
        let s = (e / self.low).ln() / (self.high / self.low).ln();
        s.clamp(0.0, 1.0)
    }

    /// RGBA colour (0xRRGGBBAA) of energy `e`.
    pub fn colour(&self, e: f64) -> u32 {
        ramp(self.position(e))
    }

    /// The energy at position `s` ∈ [0, 1] of the scale.
    pub fn energy_at(&self, s: f64) -> f64 {
        self.low * (self.high / self.low).powf(s)
    }
}

/// The colour at position `s` ∈ [0, 1] of the ramp (piecewise linear between [`STOPS`]), opaque.
pub fn ramp(s: f64) -> u32 {
    let s = if s.is_finite() {
        s.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let n = STOPS.len() - 1;
    let x = s * n as f64;
    let k = (x.floor() as usize).min(n - 1);
    let f = x - k as f64;
    let mut c = [0u32; 3];
    for (ch, out) in c.iter_mut().enumerate() {
        let a = STOPS[k][ch] as f64;
        let b = STOPS[k + 1][ch] as f64;
        *out = (a + (b - a) * f).round().clamp(0.0, 255.0) as u32;
    }
    (c[0] << 24) | (c[1] << 16) | (c[2] << 8) | 0xff
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_and_middle_of_the_scale() {
        let s = EnergyScale::for_speed(3e-5, 2.0);
        assert!((s.low - 0.5 * 3e-5 / 900.0).abs() < 1e-22);
        assert!((s.high - 1.5e-5).abs() < 1e-18);
        // The measured percentiles of the default scene's speeds (see the module comment).
        let at = |v_over_big_v: f64| s.position(0.5 * 3e-5 * (2.0 * v_over_big_v).powi(2));
        assert!((at(0.0224) - 0.087).abs() < 0.005, "{}", at(0.0224));
        assert!((at(0.0865) - 0.484).abs() < 0.005, "{}", at(0.0865));
        assert!((at(0.349) - 0.894).abs() < 0.005, "{}", at(0.349));
        assert_eq!(s.colour(0.0), 0x325ae6ff);
        assert_eq!(s.colour(f64::NAN), 0x325ae6ff);
        assert_eq!(s.colour(1.0), 0xe62823ff);
        assert_eq!(s.colour(s.energy_at(0.5)), 0x5ad75aff);
        assert!((s.position(s.energy_at(0.25)) - 0.25).abs() < 1e-12);
    }
}
