//! Restitution laws r(v) of the normal impact speed v, used alike for disk–disk and disk–wall
//! impacts.

use crate::math::Real;
use serde::{Deserialize, Serialize};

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
    /// The coefficient for a normal impact speed `v ≥ 0` (m/s).
    #[inline]
    pub fn coefficient(&self, v: Real) -> Real {
        match *self {
            Restitution::Elastic => 1.0,
            Restitution::Constant(r) => r,
            Restitution::Velocity { r0, v0 } => {
                let x = v / v0;
                if x <= 1.0 {
                    1.0 - (1.0 - r0) * x.powf(0.2)
                } else {
                    r0 * x.powf(-0.25)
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
        for (v, r) in table {
            let got = law.coefficient(v);
            assert!((got - r).abs() < 5e-7, "r({v}) = {got}, expected {r}");
        }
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
