//! The lean pair check of the hot loop: [`super::pair_contact`] specialised to gravity 0 and
//! [`super::Images::Nearest`], with everything that does not depend on the partner hoisted
//! into [`Lean`] (σ², `now`, box sizes and half sizes), no `Option`, no closure, no nalgebra.
//!
//! It must return bit for bit what `pair_contact` returns (the test below compares them on
//! random and adversarial inputs). It differs in one way that cannot change a result: the
//! later-origin disk is also "advanced" by a zero interval (`p + v·0`) instead of being taken
//! as is, which turns the branch on `t_i ≥ t_j` (unpredictable, half the partners) into a
//! select. `p + v·0 = p` except that a −0 coordinate may become +0; a signed zero only reaches
//! `b = dx·v_x + dy·v_y`, and a pair with `b = ±0` is rejected either way (`!(b < 0)`), while
//! `dx²`, `dy²` and every later quantity ignore the sign.

use super::nearest_shift;
use crate::math::Real;
use crate::state::Disk;

/// Invariants of one prediction (the same for every partner).
#[derive(Debug, Clone, Copy)]
pub(super) struct Lean {
    pub now: Real,
    pub sigma2: Real,
    pub w: Real,
    /// Height of a periodic-in-y box (unused without periodic y).
    pub h: Real,
    /// `0.5·w` and `0.5·h`, as `nearest_shift` computes them.
    pub hw: Real,
    pub hh: Real,
}

impl Lean {
    /// Contact time of `di` and `dj` (absolute, s), or +∞: `pair_contact(.., Nearest, ..)` with
    /// gravity 0 and `None` mapped to +∞. `PY`: the box is periodic in y.
    ///
    /// The hot path covers partners whose nearest image is the stored one (separation at
    /// `now` within half a box on each periodic axis: every pair except those straddling a
    /// periodic edge), where `pair_contact`'s shift is 0 and `r − 0 = r` exactly. The rest
    /// take [`Lean::contact_shifted`], out of line: its `round` is a libm call, which made the
    /// compiler spill the hot path's registers around it (~70 → ~45 instructions a pair).
    #[inline(always)]
    pub fn contact<const PY: bool>(&self, di: &Disk, dj: &Disk) -> Real {
        let (ti, tj) = (di.t, dj.t);
        // `ti >= tj ? ti : tj` of `pair_contact`, written so it compiles to one `maxsd`
        // (equal for every non-NaN pair of times; local times are never NaN).
        let t0 = if tj > ti { tj } else { ti };
        let (dti, dtj) = (t0 - ti, t0 - tj);
        let vx = di.vel.x - dj.vel.x;
        let vy = di.vel.y - dj.vel.y;
        let rx = (di.pos.x + di.vel.x * dti) - (dj.pos.x + dj.vel.x * dtj);
        let ry = (di.pos.y + di.vel.y * dti) - (dj.pos.y + dj.vel.y * dtj);
        let s = self.now - t0;
        let ex = rx + vx * s;
        // `nearest_shift` is 0 exactly when neither `ex > half` nor `ex < −half`.
        let shifted_x = ex > self.hw || ex < -self.hw;
        let shifted_y = PY && {
            let ey = ry + vy * s;
            ey > self.hh || ey < -self.hh
        };
        if shifted_x || shifted_y {
            return self.contact_shifted::<PY>(t0, rx, ry, vx, vy);
        }
        self.solve(t0, rx, ry, vx, vy)
    }

    /// The end of `pair_contact`'s `solve` for the chosen image (dx, dy), without branches:
    /// whether a pair approaches (`b < 0`) and whether it meets (`disc ≥ 0`) are coin flips the
    /// branch predictor loses, while the square root and division of a rejected pair cost
    /// little next to a misprediction. The selects pick exactly what the branches picked
    /// (values computed for a rejected pair, NaN included, are discarded).
    #[inline(always)]
    fn solve(&self, t0: Real, dx: Real, dy: Real, vx: Real, vy: Real) -> Real {
        let b = dx * vx + dy * vy;
        let c0 = (dx * dx + dy * dy) - self.sigma2;
        let v2 = vx * vx + vy * vy;
        let disc = b * b - v2 * c0;
        let t = (t0 + c0 / (disc.sqrt() - b)).max(self.now);
        let overlapped = t0.max(self.now);
        let hit = if c0 <= 0.0 {
            overlapped
        } else if disc < 0.0 {
            Real::INFINITY
        } else {
            t
        };
        if b < 0.0 {
            hit
        } else {
            Real::INFINITY
        }
    }

    /// A pair straddling a periodic edge: `pair_contact`'s shifts, then `solve`.
    #[cold]
    #[inline(never)]
    fn contact_shifted<const PY: bool>(
        &self,
        t0: Real,
        rx: Real,
        ry: Real,
        vx: Real,
        vy: Real,
    ) -> Real {
        let s = self.now - t0;
        let dx = rx - nearest_shift(rx + vx * s, self.w);
        let dy = if PY {
            ry - nearest_shift(ry + vy * s, self.h)
        } else {
            ry - 0.0
        };
        self.solve(t0, dx, dy, vx, vy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::{pair_contact, Images};
    use crate::math::Vec2;
    use crate::state::Geometry;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn geometry(periodic_y: bool) -> Geometry {
        Geometry {
            width: 0.2,
            periodic_height: periodic_y.then_some(0.15),
            diameter: 0.002,
            mass: 3e-5,
            gravity: 0.0,
        }
    }

    /// A coordinate: mostly uniform, sometimes on special values (0, −0, near the box edge,
    /// one image away, a diameter away).
    fn coord(rng: &mut ChaCha8Rng, l: Real) -> Real {
        match rng.random_range(0..10) {
            0 => 0.0,
            1 => -0.0,
            2 => l - 1e-12,
            3 => l * rng.random::<Real>() - l, // one image below
            4 => l + l * rng.random::<Real>(), // one image above
            _ => l * rng.random::<Real>(),
        }
    }

    fn speed(rng: &mut ChaCha8Rng) -> Real {
        match rng.random_range(0..8) {
            0 => 0.0,
            1 => -0.0,
            _ => rng.random::<Real>() * 4.0 - 2.0,
        }
    }

    /// The lean check returns exactly what `pair_contact` returns, bit for bit.
    #[test]
    fn lean_contact_is_pair_contact_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let mut hits = 0u64;
        for case in 0..2_000_000u64 {
            let py = case % 2 == 0;
            let g = geometry(py);
            let h = g.periodic_height.unwrap_or(0.12);
            let sigma = g.diameter;
            let di = Disk {
                pos: Vec2::new(coord(&mut rng, g.width), coord(&mut rng, h)),
                vel: Vec2::new(speed(&mut rng), speed(&mut rng)),
                t: rng.random::<Real>() * 0.01,
            };
            // Partners mostly near di (so contacts happen), sometimes anywhere, sometimes
            // equal times, sometimes the same disk, sometimes touching.
            let near = rng.random_range(0..4) != 0;
            let mut pos = if near {
                di.pos
                    + Vec2::new(
                        (rng.random::<Real>() * 2.0 - 1.0) * 3.0 * sigma,
                        (rng.random::<Real>() * 2.0 - 1.0) * 3.0 * sigma,
                    )
            } else {
                Vec2::new(coord(&mut rng, g.width), coord(&mut rng, h))
            };
            let mut t = match rng.random_range(0..4) {
                0 => di.t,
                _ => rng.random::<Real>() * 0.01,
            };
            let mut vel = Vec2::new(speed(&mut rng), speed(&mut rng));
            match rng.random_range(0..20) {
                0 => {
                    pos = di.pos;
                    vel = di.vel;
                    t = di.t;
                }
                1 => {
                    let a = rng.random::<Real>() * std::f64::consts::TAU;
                    pos = di.pos + Vec2::new(a.cos(), a.sin()) * sigma;
                    t = di.t;
                }
                _ => {}
            }
            let dj = Disk { pos, vel, t };
            let now =
                di.t.max(dj.t) + rng.random::<Real>() * 0.001 * rng.random_range(0..2) as Real;
            let lean = Lean {
                now,
                sigma2: sigma * sigma,
                w: g.width,
                h,
                hw: 0.5 * g.width,
                hh: 0.5 * h,
            };
            let want = pair_contact(&g, Images::Nearest, &di, &dj, sigma * sigma, now)
                .unwrap_or(Real::INFINITY);
            let got = if py {
                lean.contact::<true>(&di, &dj)
            } else {
                lean.contact::<false>(&di, &dj)
            };
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "case {case}: di {di:?} dj {dj:?} now {now} py {py}"
            );
            hits += want.is_finite() as u64;
        }
        assert!(hits > 100_000, "only {hits} contacts");
    }
}
