//! Impact speeds: how fast disks hit the lid, the piston and each other after the transient, as
//! histograms of the normal impact speed (issue 29, item 2: whether C_up's offset comes from
//! slow impacts, the lid's impact-speed distribution and the rate of impacts above a speed).
//!
//! Bins are logarithmic, ten a decade from 10⁻⁵ to 10² m/s, with one bin below (guarded and
//! grazing impacts, speed 0 included) and one above. The edges are the doubles nearest
//! 10^(k/10), built from decimal literals by IEEE multiplications alone, and a speed finds its
//! bin by comparison, so the counts are the same on every platform. Counts are integers: the
//! histogram merges exactly between the parts of a recording analysed side by side.
//!
//! Beside the normal impact speeds, the disks' own speeds as they arrive at the piston (Sec. 4.2
//! of the paper: the disks that evaporate from the cluster and reach the piston move at about
//! v0, whatever V). The piston moves, so an impact speed there is mostly the piston's.

use crate::model::event::{Collision, CollisionKind};
use crate::sink::{Flow, Merge, Sink};
use serde::{Deserialize, Serialize};

/// Bins a decade.
pub const PER_DECADE: usize = 10;
/// The lowest and highest edges' decades: 10⁻⁵ and 10² m/s.
const FIRST_DECADE: i32 = -5;
const DECADES: usize = 7;

/// 10^(i/10) for i = 0…9: the shortest decimals of the nearest doubles.
const MANTISSAS: [f64; PER_DECADE] = [
    1.0,
    1.258_925_411_794_167_3,
    1.584_893_192_461_113_6,
    1.995_262_314_968_879_5,
    2.511_886_431_509_58,
    3.162_277_660_168_379_5,
    3.981_071_705_534_972_7,
    5.011_872_336_272_723,
    6.309_573_444_801_932_5,
    7.943_282_347_242_815,
];

/// The bin edges (m/s): 10^(k/10) for k = −50…20, increasing.
pub fn edges() -> Vec<f64> {
    let mut out = Vec::with_capacity(DECADES * PER_DECADE + 1);
    for d in 0..=DECADES as i32 {
        let decade: f64 = format!("1e{}", FIRST_DECADE + d)
            .parse()
            .expect("a decimal power of ten");
        for (i, m) in MANTISSAS.iter().enumerate() {
            if d == DECADES as i32 && i > 0 {
                break;
            }
            out.push(m * decade);
        }
    }
    out
}

/// Impact-speed histograms by kind, after the transient.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImpactSpeeds {
    /// Bin edges (m/s): bin 0 is below `edges[0]`, bin k (1 ≤ k < edges.len()) runs from
    /// `edges[k − 1]` (included) to `edges[k]` (excluded), the last bin at or above the last
    /// edge.
    pub edges: Vec<f64>,
    /// Counts per bin of the lid, piston and disk–disk impacts.
    pub lid: Vec<u64>,
    pub piston: Vec<u64>,
    pub disk: Vec<u64>,
    /// Counts per bin of the speed |v| of each disk arriving at the piston, before the impact:
    /// v_x as after it (smooth disks) and v_y = V_piston − u, u the impact speed. Empty in a
    /// histogram written before 2026-12-24.
    #[serde(default)]
    pub arrival: Vec<u64>,
    /// The transient left out (s).
    #[serde(skip)]
    skip: f64,
}

impl ImpactSpeeds {
    /// Empty histograms for impacts at or after `skip` (s).
    pub fn new(skip: f64) -> ImpactSpeeds {
        let edges = edges();
        let n = edges.len() + 1;
        ImpactSpeeds {
            edges,
            lid: vec![0; n],
            piston: vec![0; n],
            disk: vec![0; n],
            arrival: vec![0; n],
            skip,
        }
    }

    /// The bin of an impact speed.
    pub fn bin(&self, u: f64) -> usize {
        self.edges.partition_point(|&e| e <= u)
    }

    /// Impacts of one kind at or above the edge nearest `u` (m/s), and that edge (beyond the
    /// histogram's range, its end edge; NaN without edges).
    pub fn at_or_above(counts: &[u64], edges: &[f64], u: f64) -> (u64, f64) {
        let k = edges.partition_point(|&e| e < u);
        let k = match (k.checked_sub(1), edges.get(k)) {
            (Some(lo), Some(&hi)) if (u - edges[lo]) < (hi - u) => lo,
            (_, Some(_)) => k,
            (Some(lo), None) => lo,
            (None, None) => return (0, f64::NAN),
        };
        (counts[k + 1..].iter().sum(), edges[k])
    }

    /// The median of a histogram (m/s), interpolated in log speed within its bin, or `None`
    /// when it falls in an end bin (below the first edge or at or above the last) or there
    /// are no counts. Its bias: the density is taken as flat in log speed across the bin, so
    /// the median is exact to within the bin, a factor 10^0.1 = 1.26, and for a smooth
    /// density much closer (tested on a log-normal sample, below).
    pub fn median(counts: &[u64], edges: &[f64]) -> Option<f64> {
        if counts.len() != edges.len() + 1 {
            return None;
        }
        let (b, f) = Self::median_bin(counts)?;
        if b == 0 || b == edges.len() {
            return None;
        }
        let (lo, hi) = (edges[b - 1], edges[b]);
        Some(lo * (hi / lo).powf(f))
    }

    /// The bin that holds a histogram's median, the first whose running count reaches half
    /// the total, and how far into its count the half falls (0 to 1); `None` without counts.
    pub fn median_bin(counts: &[u64]) -> Option<(usize, f64)> {
        let total: u64 = counts.iter().sum();
        if total == 0 {
            return None;
        }
        let mut below = 0u64;
        for (b, &c) in counts.iter().enumerate() {
            if 2 * (below + c) >= total {
                return Some((b, (0.5 * total as f64 - below as f64) / c as f64));
            }
            below += c;
        }
        None
    }
}

impl Sink for ImpactSpeeds {
    #[inline]
    fn collision(&mut self, c: &Collision) -> Flow {
        if c.time >= self.skip {
            let b = self.bin(c.impact_speed);
            match c.kind {
                CollisionKind::Lid => self.lid[b] += 1,
                CollisionKind::Piston => {
                    self.piston[b] += 1;
                    let vy = c.vel_j.y - c.impact_speed;
                    let a = self.bin(c.vel_i.x.hypot(vy));
                    if let Some(x) = self.arrival.get_mut(a) {
                        *x += 1;
                    }
                }
                CollisionKind::Disk => self.disk[b] += 1,
            }
        }
        Flow::Continue
    }
}

impl Merge for ImpactSpeeds {
    /// Counts: a cut may fall anywhere.
    fn cut(&self, t: f64) -> Option<f64> {
        Some(t)
    }

    fn merge(&mut self, later: ImpactSpeeds) {
        for (a, b) in [
            (&mut self.lid, later.lid),
            (&mut self.piston, later.piston),
            (&mut self.disk, later.disk),
            (&mut self.arrival, later.arrival),
        ] {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The edges are 10^(k/10) to within a few ulps (against `powf`), increase strictly, and
    /// hold exact decades (1e-5 … 1e2 as parsed). Speeds on an edge fall in the bin it opens;
    /// 0 and huge speeds fall in the end bins.
    #[test]
    fn edges_are_decimal_tenths_of_a_decade() {
        let e = edges();
        assert_eq!(e.len(), DECADES * PER_DECADE + 1);
        for (k, &x) in e.iter().enumerate() {
            // 10^(i/10) by powf (an exponent below 1: its rounding moves the result by at
            // most 2.3e-16) times the decade.
            let (d, i) = ((k / PER_DECADE) as i32 - 5, (k % PER_DECADE) as f64);
            let want = 10f64.powf(i / 10.0) * 10f64.powi(d);
            assert!(
                (x / want - 1.0).abs() < 1e-15,
                "edge {k}: {x} against {want}"
            );
        }
        assert!(e.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(e[0], 1e-5);
        assert_eq!(e[10], 1e-4);
        assert_eq!(e[70], 1e2);
        let h = ImpactSpeeds::new(0.0);
        assert_eq!(h.bin(0.0), 0);
        assert_eq!(h.bin(1e-5), 1);
        assert_eq!(h.bin(1e-5f64.next_down()), 0);
        assert_eq!(h.bin(0.3), 45); // [10^-0.6, 10^-0.5) = [0.251, 0.316): edges 44 and 45
        assert_eq!(h.bin(1e3), e.len());
        assert_eq!(h.lid.len(), e.len() + 1);
    }

    /// Counts above a speed: known histograms give the sums of the bins from the nearest edge
    /// on.
    #[test]
    fn impacts_at_or_above_a_speed() {
        let e = [1.0, 2.0, 4.0];
        let counts = [5, 1, 2, 3]; // below 1, [1, 2), [2, 4), ≥ 4
        assert_eq!(ImpactSpeeds::at_or_above(&counts, &e, 2.0), (5, 2.0));
        assert_eq!(ImpactSpeeds::at_or_above(&counts, &e, 1.1), (6, 1.0));
        assert_eq!(ImpactSpeeds::at_or_above(&counts, &e, 3.5), (3, 4.0));
        assert_eq!(ImpactSpeeds::at_or_above(&counts, &e, 0.1), (6, 1.0));
        assert_eq!(ImpactSpeeds::at_or_above(&counts, &e, 100.0), (3, 4.0));
    }

    /// A disk arriving at the piston: its speed before the impact, from what the collision
    /// records after it. Piston moving up at 1 m/s, the disk at (0.3, −0.5) m/s: u = 1.5 m/s,
    /// and it arrives at |(0.3, −0.5)| = 0.583 m/s, whatever the restitution.
    #[test]
    fn a_disk_arrives_at_the_piston_at_its_own_speed() {
        use crate::math::Vec2;
        let (vp, v) = (1.0, Vec2::new(0.3, -0.5));
        let mut h = ImpactSpeeds::new(0.0);
        for r in [1.0, 0.5] {
            let w = vp - v.y;
            let c = Collision {
                index: 0,
                time: 1.0,
                kind: CollisionKind::Piston,
                i: 0,
                j: crate::model::event::WALL,
                impact_speed: w,
                restitution: r,
                guarded: false,
                pos_i: Vec2::new(0.0, 0.0),
                vel_i: Vec2::new(v.x, vp + r * w),
                pos_j: Vec2::new(0.0, 0.0),
                vel_j: Vec2::new(0.0, vp),
                delta_ke: 0.0,
                impulse: Vec2::new(0.0, 0.0),
            };
            h.collision(&c);
        }
        let want = h.bin(0.3f64.hypot(0.5));
        assert_eq!(h.arrival[want], 2);
        assert_eq!(h.arrival.iter().sum::<u64>(), 2);
        assert_eq!(h.piston[h.bin(1.5)], 2);
    }

    /// The median from a histogram of 200 000 log-normal speeds (median 0.3 m/s, σ = 0.5 in
    /// ln, seeded SplitMix64 and Box–Muller) is within 1% of 0.3: the log-flat interpolation's
    /// bias across one bin (26% wide) is far smaller than the bin for a smooth density. A
    /// median in an end bin is `None`.
    #[test]
    fn a_median_from_the_bins() {
        let mut h = ImpactSpeeds::new(0.0);
        let mut gauss = crate::math::test_gauss(0x5eed);
        for _ in 0..200_000 {
            let b = h.bin(0.3 * (0.5 * gauss()).exp());
            h.lid[b] += 1;
        }
        let m = ImpactSpeeds::median(&h.lid, &h.edges).unwrap();
        assert!((m / 0.3 - 1.0).abs() < 0.01, "median {m}");
        let mut low = vec![0u64; h.edges.len() + 1];
        low[0] = 3;
        assert_eq!(ImpactSpeeds::median(&low, &h.edges), None);
        assert_eq!(
            ImpactSpeeds::median(&vec![0; h.edges.len() + 1], &h.edges),
            None
        );
    }
}
