//! Replay analysis (in progress): phase- and height-resolved kinetic energy from the exact
//! state at chosen instants, rebuilt from a recording (see [`crate::record::source::replay_path`]).
//!
//! - Kinetic energy against drive phase φ, averaged over cycles (McNamara & Falcon, Fig. 9).
//! - Kinetic energy and density against height at chosen phases, in strips: each disk's share
//!   of a strip is the exact area of the disk inside it, so a disk straddling a boundary is
//!   split by circular-segment areas (Fig. 10).
//! - Per strip, the split into hydrodynamic energy ½·|Σ w·m·v|² / Σ w·m (from the strip's mean
//!   velocity) and thermal energy (the rest) (Fig. 11).

use crate::math::ExactSum;
use crate::model::event::Sample;
use crate::observe::block_error;
use crate::sink::{Merge, Sink};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Area of a disk of radius `r` centred at height `yc` that lies below the line y = `a`.
pub fn area_below(yc: f64, r: f64, a: f64) -> f64 {
    let h = a - (yc - r); // height of the segment from the disk's bottom
    if h <= 0.0 {
        return 0.0;
    }
    if h >= 2.0 * r {
        return PI * r * r;
    }
    // Circular segment of height h: r²·acos((r − h)/r) − (r − h)·√(2rh − h²).
    let c = r - h;
    r * r * (c / r).clamp(-1.0, 1.0).acos() - c * (2.0 * r * h - h * h).max(0.0).sqrt()
}

/// Fraction of a disk's area between y = `a` and y = `b` (a < b).
pub fn fraction_between(yc: f64, r: f64, a: f64, b: f64) -> f64 {
    (area_below(yc, r, b) - area_below(yc, r, a)) / (PI * r * r)
}

/// Strip accumulators summed over instants. The sums are exact ([`ExactSum`]), so they do not
/// depend on the order the instants came in or on how they were split between parts of a
/// recording analysed side by side ([`Merge`]); the per-instant history is kept in time order.
#[derive(Debug, Clone, PartialEq)]
pub struct Strips {
    /// Lower edge of strip 0 (m) and strip height (m).
    pub y0: f64,
    pub dy: f64,
    /// Σ area fractions (disks per strip).
    count: Vec<ExactSum>,
    /// Σ w·½·m·|v|² (J).
    kinetic: Vec<ExactSum>,
    /// Σ of the per-instant hydrodynamic energies ½·|Σ w m v|²/Σ w m (J).
    hydrodynamic: Vec<ExactSum>,
    /// Σ over instants of the strip's mass Σ w m (kg) and momentum Σ w m v (kg·m/s): the
    /// ensemble's mean velocity at this phase is their ratio.
    mass: Vec<ExactSum>,
    momentum_x: Vec<ExactSum>,
    momentum_y: Vec<ExactSum>,
    /// Σ over the instants where the strip holds more than one disk's worth of weight
    /// (N_eff = (Σa)²/Σa² > 1, a = w m) of the corrected hydrodynamic energy
    /// h − t/(N_eff − 1), with h and t the per-instant hydrodynamic and thermal energies (J).
    corrected: Vec<ExactSum>,
    /// Σ of the strip's mass over the other instants (kg), where the split cannot be made from
    /// the instant alone: they take the ensemble's mean velocity.
    mass_unsplit: Vec<ExactSum>,
    /// Instants summed.
    pub instants: u64,
    /// Per instant (one per cycle at a fixed phase): disks, kinetic and hydrodynamic energy per
    /// strip, for block-average errors.
    pub history: Vec<[Vec<f64>; 3]>,
}

/// The rounded values of a row of exact sums.
fn values(sums: &[ExactSum]) -> Vec<f64> {
    sums.iter().map(ExactSum::value).collect()
}

/// Add a later part's exact sums to a row of them.
fn merge_row(row: &mut [ExactSum], later: &[ExactSum]) {
    for (a, b) in row.iter_mut().zip(later) {
        a.merge(b);
    }
}

impl Strips {
    pub fn new(y0: f64, y1: f64, dy: f64) -> Strips {
        let n = ((y1 - y0) / dy).ceil().max(1.0) as usize;
        let row = || vec![ExactSum::new(); n];
        Strips {
            y0,
            dy,
            count: row(),
            kinetic: row(),
            hydrodynamic: row(),
            mass: row(),
            momentum_x: row(),
            momentum_y: row(),
            corrected: row(),
            mass_unsplit: row(),
            instants: 0,
            history: Vec::new(),
        }
    }

    /// Number of strips.
    pub fn len(&self) -> usize {
        self.count.len()
    }

    /// True with no strip (never: a profile has at least one).
    pub fn is_empty(&self) -> bool {
        self.count.is_empty()
    }

    /// Σ over instants of the disks in each strip (area fractions).
    pub fn count(&self) -> Vec<f64> {
        values(&self.count)
    }

    /// Σ over instants of the kinetic energy in each strip (J).
    pub fn kinetic(&self) -> Vec<f64> {
        values(&self.kinetic)
    }

    /// Σ over instants of the per-instant hydrodynamic energy ½·|Σ w m v|²/Σ w m (J).
    pub fn hydrodynamic(&self) -> Vec<f64> {
        values(&self.hydrodynamic)
    }

    /// Add one instant: disk centres `y`, velocities `v` (pairs), radius `r`, mass `m`.
    pub fn add_instant(&mut self, y: &[f64], v: &[(f64, f64)], r: f64, m: f64) {
        let n = self.count.len();
        let mut count = vec![0.0; n];
        let mut kinetic = vec![0.0; n];
        let mut hydro = vec![0.0; n];
        let mut mass = vec![0.0; n];
        let mut px = vec![0.0; n];
        let mut py = vec![0.0; n];
        let mut mass2 = vec![0.0; n];
        for (k, &yc) in y.iter().enumerate() {
            let (vx, vy) = v[k];
            let ke = 0.5 * m * (vx * vx + vy * vy);
            let lo = (((yc - r - self.y0) / self.dy).floor().max(0.0)) as usize;
            let hi = ((((yc + r - self.y0) / self.dy).floor()) as usize).min(n - 1);
            // Shares from the cumulative area below each boundary: one segment area per
            // interior boundary (a disk of diameter ≤ strip height crosses at most one).
            let full = PI * r * r;
            let mut below = area_below(yc, r, self.y0 + lo as f64 * self.dy);
            for s in lo..=hi {
                let top = area_below(yc, r, self.y0 + (s + 1) as f64 * self.dy);
                let w = (top - below) / full;
                below = top;
                if w <= 0.0 {
                    continue;
                }
                count[s] += w;
                kinetic[s] += w * ke;
                mass[s] += w * m;
                mass2[s] += (w * m) * (w * m);
                px[s] += w * m * vx;
                py[s] += w * m * vy;
            }
        }
        for s in 0..n {
            if mass[s] > 0.0 {
                hydro[s] = 0.5 * (px[s] * px[s] + py[s] * py[s]) / mass[s];
            }
            self.count[s].add(count[s]);
            self.kinetic[s].add(kinetic[s]);
            self.hydrodynamic[s].add(hydro[s]);
            self.mass[s].add(mass[s]);
            self.momentum_x[s].add(px[s]);
            self.momentum_y[s].add(py[s]);
            // E[h] = H + t·B/(A² − B) for velocities scattered about a common mean (A = Σa,
            // B = Σa²): subtract it where A² > B, i.e. more than one disk's weight.
            let (a, b) = (mass[s], mass2[s]);
            if a * a > b * (1.0 + 1e-9) {
                let t = kinetic[s] - hydro[s];
                self.corrected[s].add(hydro[s] - t * b / (a * a - b));
            } else {
                self.mass_unsplit[s].add(a);
            }
        }
        self.history.push([count, kinetic, hydro]);
        self.instants += 1;
    }

    /// Append `later`, the strips of the instants that follow (same grid).
    pub fn merge(&mut self, later: Strips) {
        merge_row(&mut self.count, &later.count);
        merge_row(&mut self.kinetic, &later.kinetic);
        merge_row(&mut self.hydrodynamic, &later.hydrodynamic);
        merge_row(&mut self.mass, &later.mass);
        merge_row(&mut self.momentum_x, &later.momentum_x);
        merge_row(&mut self.momentum_y, &later.momentum_y);
        merge_row(&mut self.corrected, &later.corrected);
        merge_row(&mut self.mass_unsplit, &later.mass_unsplit);
        self.instants += later.instants;
        self.history.extend(later.history);
    }

    /// A strip's mass Σ w m and squared momentum |Σ w m v|², summed over every instant.
    fn flow(&self, s: usize) -> (f64, f64) {
        let p2 = self.momentum_x[s].value().powi(2) + self.momentum_y[s].value().powi(2);
        (self.mass[s].value(), p2)
    }

    /// Mean hydrodynamic energy per strip from the ensemble: ½·⟨Σ w m⟩·|u|² with u the strip's
    /// mean velocity over every instant (J). Its bias is ⟨thermal⟩/(N_eff·instants): the raw
    /// estimator's divided by the number of instants. It counts a mean flow that changes from
    /// cycle to cycle at this phase as thermal.
    pub fn hydrodynamic_ensemble(&self) -> Vec<f64> {
        let n = self.instants.max(1) as f64;
        (0..self.len())
            .map(|s| match self.flow(s) {
                (m, p2) if m > 0.0 => 0.5 * p2 / m / n,
                _ => 0.0,
            })
            .collect()
    }

    /// Mean hydrodynamic energy per strip from each instant, corrected for the finite number of
    /// disks in it (J): unbiased for velocities scattered about a common mean within a strip,
    /// as long as the strip holds more than one disk's weight; instants where it does not take
    /// the ensemble's mean velocity for the mass they hold.
    pub fn hydrodynamic_corrected(&self) -> Vec<f64> {
        let n = self.instants.max(1) as f64;
        (0..self.len())
            .map(|s| {
                let u2 = match self.flow(s) {
                    (m, p2) if m > 0.0 => p2 / (m * m),
                    _ => 0.0,
                };
                (self.corrected[s].value() + 0.5 * self.mass_unsplit[s].value() * u2) / n
            })
            .collect()
    }

    /// Thermal energy per strip: kinetic − hydrodynamic.
    pub fn thermal(&self) -> Vec<f64> {
        self.kinetic()
            .iter()
            .zip(&self.hydrodynamic())
            .map(|(k, h)| k - h)
            .collect()
    }
}

/// Kinetic energy against phase, and strip profiles at chosen phases, from probes. Its sums
/// are exact, so parts of a run merge ([`Merge`]) at any instant.
#[derive(Debug, Clone)]
pub struct PhaseProfiles {
    /// Phases at which the total kinetic energy is averaged over cycles.
    pub phases: Vec<f64>,
    /// Σ over cycles of the total kinetic energy at each phase (J), and the cycles summed.
    kinetic_sum: Vec<ExactSum>,
    pub cycles: Vec<u64>,
    /// Kinetic energy at each phase, cycle by cycle (for block-average errors).
    pub kinetic_history: Vec<Vec<f64>>,
    /// Phases with strip profiles, and their accumulators.
    pub profile_phases: Vec<f64>,
    pub profiles: Vec<Strips>,
    frequency: f64,
    radius: f64,
    mass: f64,
    /// `phases` is sorted (as `analyze` makes it): probes find their bin by bisection.
    phases_sorted: bool,
}

impl PhaseProfiles {
    /// `phases`: where to sample KE(φ); `profile_phases`: where to take strip profiles over
    /// [y0, y1] in strips of `dy`.
    #[allow(clippy::too_many_arguments)] // the profile grid's parameters, each a plain number
    pub fn new(
        frequency: f64,
        radius: f64,
        mass: f64,
        phases: Vec<f64>,
        profile_phases: Vec<f64>,
        y0: f64,
        y1: f64,
        dy: f64,
    ) -> Self {
        let n = phases.len();
        let profiles = profile_phases
            .iter()
            .map(|_| Strips::new(y0, y1, dy))
            .collect();
        PhaseProfiles {
            phases_sorted: phases.is_sorted(),
            phases,
            kinetic_sum: vec![ExactSum::new(); n],
            cycles: vec![0; n],
            kinetic_history: vec![Vec::new(); n],
            profile_phases,
            profiles,
            frequency,
            radius,
            mass,
        }
    }

    /// Probe times for cycles `first..last` (sorted).
    pub fn probe_times(&self, first: u64, last: u64) -> Vec<f64> {
        let mut t: Vec<f64> = (first..last)
            .flat_map(|c| {
                self.phases
                    .iter()
                    .chain(&self.profile_phases)
                    .map(move |&p| (c as f64 + p) / self.frequency)
            })
            .collect();
        t.sort_by(f64::total_cmp);
        t.dedup();
        t
    }

    /// Mean total kinetic energy at each phase (J).
    pub fn kinetic_mean(&self) -> Vec<f64> {
        self.kinetic_sum
            .iter()
            .zip(&self.cycles)
            .map(|(s, &c)| {
                if c > 0 {
                    s.value() / c as f64
                } else {
                    f64::NAN
                }
            })
            .collect()
    }
}

impl Merge for PhaseProfiles {
    /// Exact sums and histories in time order: a cut may fall anywhere.
    fn cut(&self, t: f64) -> Option<f64> {
        Some(t)
    }

    fn merge(&mut self, later: PhaseProfiles) {
        merge_row(&mut self.kinetic_sum, &later.kinetic_sum);
        for (k, (c, h)) in later.cycles.iter().zip(later.kinetic_history).enumerate() {
            self.cycles[k] += c;
            self.kinetic_history[k].extend(h);
        }
        for (a, b) in self.profiles.iter_mut().zip(later.profiles) {
            a.merge(b);
        }
    }
}

fn phase_matches(p: f64, q: f64) -> bool {
    let d = (p - q).abs();
    d < 1e-9 || (1.0 - d) < 1e-9
}

/// The indices of the `phases` that `phase` matches ([`phase_matches`]), in ascending order.
/// Sorted phases (`sorted`, as `analyze` makes them) are searched by bisection, so a probe costs
/// O(log bins) rather than O(bins) (issue 32, row 11: 20 000 bins took 10.5 s on 17 000
/// collisions, the cost growing as bins²); unsorted ones are scanned.
fn matching_phases(phases: &[f64], sorted: bool, phase: f64) -> Vec<usize> {
    if !sorted {
        return (0..phases.len())
            .filter(|&k| phase_matches(phase, phases[k]))
            .collect();
    }
    // Within 1e-9 of `phase`, or of `phase` ± 1 (the wrap at 1): three windows of the sorted
    // list, each found by bisection.
    let mut out = Vec::new();
    for centre in [phase - 1.0, phase, phase + 1.0] {
        let lo = phases.partition_point(|&p| p < centre - 2e-9);
        let hi = phases.partition_point(|&p| p <= centre + 2e-9);
        out.extend((lo..hi).filter(|&k| phase_matches(phase, phases[k])));
    }
    out.sort_unstable();
    out.dedup();
    out
}

impl Sink for PhaseProfiles {
    fn probe(&mut self, s: &Sample) {
        let phase = (self.frequency * s.time).rem_euclid(1.0);
        let n = s.state.len();
        for k in matching_phases(&self.phases, self.phases_sorted, phase) {
            let e = s.state.kinetic_energy_at(s.time);
            self.kinetic_sum[k].add(e);
            self.kinetic_history[k].push(e);
            self.cycles[k] += 1;
        }
        for (k, &p) in self.profile_phases.iter().enumerate() {
            if phase_matches(phase, p) {
                let mut ys = Vec::with_capacity(n);
                let mut vs = Vec::with_capacity(n);
                for i in 0..n {
                    let (pos, vel) = s.state.wrapped_at(i, s.time);
                    ys.push(pos.y);
                    vs.push((vel.x, vel.y));
                }
                self.profiles[k].add_instant(&ys, &vs, self.radius, self.mass);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bisection finds exactly the phases the scan finds: the analysis' bins (k/B for
    /// B = 1, 7, 50, 20 000), probes at those phases, ±5e-10 off them, at the wrap (1 − 1e-10)
    /// and in between; an unsorted list falls back to the scan.
    #[test]
    fn matching_phases_equals_the_scan() {
        let scan = |ph: &[f64], p: f64| -> Vec<usize> {
            (0..ph.len()).filter(|&k| phase_matches(p, ph[k])).collect()
        };
        for bins in [1usize, 7, 50, 20_000] {
            let ph: Vec<f64> = (0..bins).map(|k| k as f64 / bins as f64).collect();
            let mut probes = vec![0.0, 1.0 - 1e-10, 0.5 + 5e-10, 0.123456789, 1e-10];
            probes.extend((0..bins).step_by((bins / 13).max(1)).map(|k| ph[k]));
            probes.extend((0..bins).step_by((bins / 11).max(1)).map(|k| ph[k] - 5e-10));
            for p in probes {
                assert_eq!(
                    matching_phases(&ph, true, p),
                    scan(&ph, p),
                    "bins {bins}, phase {p}"
                );
            }
        }
        let unsorted = [0.5, 0.0, 0.3];
        assert_eq!(matching_phases(&unsorted, false, 0.3), vec![2]);
        assert_eq!(matching_phases(&unsorted, false, 1.0 - 1e-12), vec![1]);
    }

    /// Issue 29, item 1: the hydrodynamic split on synthetic strips with a known answer (ChaCha8
    /// seed 29; 4000 instants of N = 10 disks, each wholly inside one strip). Gaussian
    /// velocities about a mean u with σ = 1 m/s a component: the true hydrodynamic share is
    /// ½u²/(½u² + σ²). The raw per-instant estimator reads that plus (1 − share)/N; the corrected
    /// and ensemble estimators read the share itself, to 0.01 (about five standard errors: the
    /// corrected share's scatter is ~(1/N)·√(2/instants) ≈ 0.002). A rigid translation (no
    /// thermal part) gives 1 for all three, to 1e-12.
    #[test]
    fn the_hydrodynamic_split_is_unbiased_on_synthetic_strips() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(29);
        let mut gauss = || {
            let (a, b): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
            (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
        };
        let (n, instants, m, r) = (10usize, 4000, 3e-5, 1e-3);
        let y = vec![0.005; n];
        for (ux, sigma) in [(0.0, 1.0), (0.5, 1.0), (1.3, 0.0)] {
            let mut strips = Strips::new(0.0, 0.01, 0.01);
            for _ in 0..instants {
                let v: Vec<(f64, f64)> = (0..n)
                    .map(|_| (ux + sigma * gauss(), sigma * gauss()))
                    .collect();
                strips.add_instant(&y, &v, r, m);
            }
            let total = strips.kinetic()[0];
            let share = |h: f64| h * instants as f64 / total;
            let raw = strips.hydrodynamic()[0] / total;
            let ens = share(strips.hydrodynamic_ensemble()[0]);
            let cor = share(strips.hydrodynamic_corrected()[0]);
            let truth = 0.5 * ux * ux / (0.5 * ux * ux + sigma * sigma);
            if sigma == 0.0 {
                for (what, x) in [("raw", raw), ("ensemble", ens), ("corrected", cor)] {
                    assert!((x - 1.0).abs() < 1e-12, "rigid translation, {what}: {x}");
                }
                continue;
            }
            let raw_expected = truth + (1.0 - truth) / n as f64;
            assert!(
                (raw - raw_expected).abs() < 0.01,
                "u = {ux}: raw {raw}, expected {raw_expected}"
            );
            assert!(
                (ens - truth).abs() < 0.01,
                "u = {ux}: ensemble {ens}, truth {truth}"
            );
            assert!(
                (cor - truth).abs() < 0.01,
                "u = {ux}: corrected {cor}, truth {truth}"
            );
        }
        // One disk a strip: the instant alone cannot split it; the corrected estimator then uses
        // the ensemble's mean velocity (zero here), where the raw one calls it all flow.
        let mut strips = Strips::new(0.0, 0.01, 0.01);
        for _ in 0..instants {
            strips.add_instant(&[0.005], &[(gauss(), gauss())], r, m);
        }
        let total = strips.kinetic()[0];
        assert!((strips.hydrodynamic()[0] / total - 1.0).abs() < 1e-12);
        assert!(strips.hydrodynamic_corrected()[0] * instants as f64 / total < 0.01);
    }

    /// Segment areas against numerical integration of the chord length 2√(r² − (y − yc)²).
    #[test]
    fn segment_area_matches_numerical_integration() {
        let (r, yc) = (1e-3, 0.01);
        for &a in &[0.0089f64, 0.0093, 0.0099, 0.01, 0.01037, 0.0109, 0.0112] {
            let n = 200_000;
            let lo = yc - r;
            let hi = a.min(yc + r);
            let mut s = 0.0;
            if hi > lo {
                let h = (hi - lo) / n as f64;
                for k in 0..n {
                    let y = lo + (k as f64 + 0.5) * h;
                    s += 2.0 * (r * r - (y - yc).powi(2)).max(0.0).sqrt() * h;
                }
            }
            let got = area_below(yc, r, a);
            assert!((got - s).abs() < 1e-6 * PI * r * r, "a = {a}: {got} vs {s}");
        }
    }

    /// A disk straddling a strip boundary is split by exact segment areas, and the shares of
    /// any disk sum to its whole energy.
    #[test]
    fn shares_sum_to_the_disk_energy_and_follow_segment_areas() {
        let mut st = Strips::new(0.0, 0.02, 2e-3);
        let r = 1e-3;
        // Centre 0.3 mm above the boundary at 4 mm.
        st.add_instant(&[0.0043], &[(0.3, -0.4)], r, 3e-5);
        let ke = 0.5 * 3e-5 * 0.25;
        let total: f64 = st.kinetic().iter().sum();
        assert!((total - ke).abs() < 1e-15 * ke.max(1.0) + 1e-18);
        let below = area_below(0.0043, r, 0.004) / (PI * r * r);
        assert!(
            (st.kinetic()[1] - below * ke).abs() < 1e-18,
            "strip below gets the lower segment"
        );
        assert!((st.kinetic()[2] - (1.0 - below) * ke).abs() < 1e-18);
        assert!((st.count().iter().sum::<f64>() - 1.0).abs() < 1e-14);
    }

    /// Hydrodynamic + thermal = total; hydrodynamic is zero for opposite equal velocities and
    /// total for a block moving together.
    #[test]
    fn hydrodynamic_thermal_split() {
        let r = 1e-3;
        let m = 3e-5;
        let mut opposite = Strips::new(0.0, 0.01, 2e-3);
        opposite.add_instant(&[0.005, 0.005], &[(0.7, -0.2), (-0.7, 0.2)], r, m);
        let mut block = Strips::new(0.0, 0.01, 2e-3);
        block.add_instant(&[0.005, 0.005, 0.005], &[(0.5, 1.0); 3], r, m);
        for s in 0..opposite.count().len() {
            assert!(
                opposite.hydrodynamic()[s].abs() < 1e-20,
                "opposite velocities have no mean flow"
            );
            assert!(
                (block.hydrodynamic()[s] - block.kinetic()[s]).abs() <= 1e-15 * block.kinetic()[s]
            );
            let th = opposite.thermal();
            assert!((th[s] + opposite.hydrodynamic()[s] - opposite.kinetic()[s]).abs() < 1e-20);
        }
    }
}

/// Options of `vibrobox analyze`.
#[derive(Debug, Clone)]
pub struct AnalyzeOptions {
    /// Transient cycles to leave out (default: the recording's scene).
    pub skip_cycles: Option<f64>,
    /// Phases of the height profiles.
    pub profile_phases: Vec<f64>,
    /// Strip height (m).
    pub strip: f64,
    /// Number of phase bins for KE(φ).
    pub phase_bins: usize,
    /// Cores to analyse on (0: all): the recording is cut at keyframes and the parts merged,
    /// with the bits of one sequential pass ([`crate::record::parts`]).
    pub jobs: usize,
}

/// Most strips a height profile may have (each instant keeps three values a strip for the
/// error bars, so 10⁴ strips are 240 kB an instant).
pub const MAX_STRIPS: f64 = 1e4;

/// Most phase bins of the kinetic energy against phase.
pub const MAX_PHASE_BINS: usize = 100_000;

/// An analysis option out of its range, named as on the command line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{option}: expected {expected}, found {found}")]
pub struct OptionError {
    pub option: &'static str,
    pub expected: String,
    pub found: String,
}

impl AnalyzeOptions {
    /// Check the options against the recorded scene before anything is allocated.
    pub fn check(&self, scene: &crate::model::scene::Scene) -> Result<(), OptionError> {
        use crate::model::scene::{num, Walls};
        let err = |option, expected: String, found: String| {
            Err(OptionError {
                option,
                expected,
                found,
            })
        };
        if let Some(k) = self.skip_cycles {
            if !(k.is_finite() && k >= 0.0) {
                return err("--skip-cycles", "a number of cycles ≥ 0".into(), num(k));
            }
        }
        for &p in &self.profile_phases {
            if !(0.0..1.0).contains(&p) {
                return err("--phases", "phases in [0, 1)".into(), num(p));
            }
        }
        if !(1..=MAX_PHASE_BINS).contains(&self.phase_bins) {
            return err(
                "--phase-bins",
                format!("1 to {MAX_PHASE_BINS} bins"),
                self.phase_bins.to_string(),
            );
        }
        let span = match scene.walls {
            Walls::Vibrated { lid, drive } => lid + drive.amplitude,
            Walls::Periodic { height } => height,
        };
        let strips = span / self.strip;
        if !(self.strip.is_finite() && self.strip > 0.0 && strips <= MAX_STRIPS) {
            return err(
                "--strip",
                format!(
                    "a strip height of at least {} m (at most {} strips over the box's {} m)",
                    num(span / MAX_STRIPS),
                    num(MAX_STRIPS),
                    num(span)
                ),
                format!("{} m", num(self.strip)),
            );
        }
        Ok(())
    }
}

impl Default for AnalyzeOptions {
    fn default() -> Self {
        AnalyzeOptions {
            skip_cycles: None,
            profile_phases: vec![0.0, 0.3, 2.0 / 3.0],
            strip: 2e-3,
            phase_bins: 50,
            jobs: 0,
        }
    }
}

/// One height profile.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Profile {
    #[serde(deserialize_with = "crate::observe::nan::scalar")]
    pub phase: f64,
    /// Strip centres (m), in the piston frame (the piston's top position is y = 0).
    #[serde(deserialize_with = "crate::observe::nan::vec")]
    pub y: Vec<f64>,
    /// Mean number of disks in each strip, per cycle.
    #[serde(deserialize_with = "crate::observe::nan::vec")]
    pub density: Vec<f64>,
    /// Mean kinetic, hydrodynamic and thermal energy per strip (J).
    #[serde(deserialize_with = "crate::observe::nan::vec")]
    pub kinetic: Vec<f64>,
    #[serde(deserialize_with = "crate::observe::nan::vec")]
    pub hydrodynamic: Vec<f64>,
    #[serde(deserialize_with = "crate::observe::nan::vec")]
    pub thermal: Vec<f64>,
    /// Standard errors of the above (block averages over cycles).
    #[serde(deserialize_with = "crate::observe::nan::vec")]
    pub density_err: Vec<f64>,
    #[serde(deserialize_with = "crate::observe::nan::vec")]
    pub kinetic_err: Vec<f64>,
    #[serde(deserialize_with = "crate::observe::nan::vec")]
    pub hydrodynamic_err: Vec<f64>,
    #[serde(deserialize_with = "crate::observe::nan::vec")]
    pub thermal_err: Vec<f64>,
    /// The hydrodynamic energy per strip by two unbiased estimators (J), beside `hydrodynamic`
    /// (the per-instant ½|Σ w m v|²/Σ w m, whose expectation carries thermal/N_eff: a strip
    /// of N disks at rest on average reads 1/N of its energy as hydrodynamic). `_ensemble`
    /// from the strip's mean velocity over every instant at this phase; `_corrected` each
    /// instant less its finite-N bias ([`Strips::hydrodynamic_corrected`]). Empty in results
    /// written before they existed.
    #[serde(default, deserialize_with = "crate::observe::nan::vec")]
    pub hydrodynamic_ensemble: Vec<f64>,
    #[serde(default, deserialize_with = "crate::observe::nan::vec")]
    pub hydrodynamic_corrected: Vec<f64>,
    pub instants: u64,
}

impl Profile {
    /// The hydrodynamic and thermal energy per strip by the unbiased ensemble estimator (the
    /// strip's mean velocity over every instant at this phase; thermal = kinetic − that), and
    /// `true`; or, for results written before it existed, the per-instant estimator and
    /// `false`. The per-instant one reads E_thermal/N of a strip of N disks as hydrodynamic:
    /// a strip holding one disk is all "hydrodynamic" by construction. The ensemble one has
    /// the bias of a mean over M instants instead, E_thermal/(N·M), 100 times smaller over
    /// 100 cycles.
    pub fn split(&self) -> (Vec<f64>, Vec<f64>, bool) {
        if self.hydrodynamic_ensemble.len() == self.y.len() && !self.y.is_empty() {
            let h = self.hydrodynamic_ensemble.clone();
            let t = self.kinetic.iter().zip(&h).map(|(k, h)| k - h).collect();
            (h, t, true)
        } else {
            (self.hydrodynamic.clone(), self.thermal.clone(), false)
        }
    }
}

/// What `vibrobox analyze` reports.
#[derive(Debug, Clone, Serialize)]
pub struct AnalysisReport {
    #[serde(flatten)]
    pub measured: crate::observe::Measurements,
    /// Drive top speed V (m/s).
    pub velocity: f64,
    pub phase: Vec<f64>,
    /// Total kinetic energy at each phase, averaged over cycles (J), and divided by V (J·s/m).
    pub kinetic_vs_phase: Vec<f64>,
    /// Standard error of `kinetic_vs_phase` (block averages over cycles).
    pub kinetic_vs_phase_err: Vec<f64>,
    pub kinetic_vs_phase_over_v: Vec<f64>,
    pub profiles: Vec<Profile>,
    /// Impact speeds after the transient, by kind (a full recording; `None` from a
    /// snapshots-only one, which holds no collision).
    #[serde(default)]
    pub impacts: Option<crate::observe::impacts::ImpactSpeeds>,
    pub replay: crate::record::Replay,
    pub scene: crate::model::scene::SceneFile,
    pub seed: u64,
    /// What the recording could not give, and why (a `--record snapshots` file: the phases
    /// its stored samples do not hold).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

/// The stored samples of a `--record snapshots` file inside the measured cycles, handed to
/// [`PhaseProfiles`] as its probes: the exact states the file holds, at their own phases.
struct StoredSamples<'a> {
    prof: &'a mut PhaseProfiles,
    first: u64,
    last: u64,
    /// Every phase a stored sample of the measured cycles has (to 1e-6).
    seen: Vec<f64>,
}

impl StoredSamples<'_> {
    fn take(&mut self, s: &crate::Sample) {
        let c = (s.time * self.prof.frequency + 1e-9).floor() as u64;
        if c < self.first || c >= self.last {
            return;
        }
        let phase = ((s.time * self.prof.frequency).rem_euclid(1.0) * 1e6).round() / 1e6;
        if !self.seen.iter().any(|&p| phase_matches(p, phase)) {
            self.seen.push(phase);
        }
        self.prof.probe(s);
    }
}

impl Sink for StoredSamples<'_> {
    fn sample(&mut self, s: &crate::Sample) -> crate::sink::Flow {
        self.take(s);
        crate::sink::Flow::Continue
    }

    fn end(&mut self, s: &crate::Sample) -> Result<(), crate::sink::SinkError> {
        self.take(s);
        Ok(())
    }
}

/// Analyse a recording of a vibrated box. A `--record snapshots` file is analysed as far as
/// its stored samples allow: the wall quantities from its `/stats` records
/// ([`crate::observe::stats`]), the kinetic energy and the profiles at the phases its stored
/// samples hold (once a cycle at phase 0 with the defaults), and a note naming the phases that
/// need every collision.
pub fn analyze(
    path: &std::path::Path,
    opts: &AnalyzeOptions,
) -> Result<AnalysisReport, crate::record::RecordError> {
    analyze_run(&[path.to_path_buf()], opts)
}

/// [`analyze`] of a run recorded in several files, a recording and its continuations in order
/// (`simulate --continue`), read as one run ([`crate::record::Source::open_chain`]): the
/// report is the one a single recording of the whole run gives, bit for bit.
pub fn analyze_run(
    paths: &[std::path::PathBuf],
    opts: &AnalyzeOptions,
) -> Result<AnalysisReport, crate::record::RecordError> {
    use crate::record::{source::replay_source, Reader, RecordError, Source};
    let Some(path) = paths.last().map(|p| p.as_path()) else {
        return Err(RecordError::NotARecording {
            path: Default::default(),
            why: "no file given".into(),
        });
    };
    // The last file's scene is the whole run's (a continuation's run is longer).
    let reader = Reader::open(path)?;
    let bad = |why: String| RecordError::Inconsistent {
        path: path.into(),
        why,
    };
    let snapshots_only = reader.info.record != crate::record::RecordMode::All;
    let mut scene = reader
        .info
        .scene()
        .map_err(|e| bad(format!("recorded scene: {e}")))?;
    let drive = scene.drive().ok_or_else(|| {
        bad("analyze needs a vibrated box (it resolves quantities by drive phase)".into())
    })?;
    opts.check(&scene).map_err(|e| bad(e.to_string()))?;
    let period = drive.period();
    if let Some(k) = opts.skip_cycles {
        scene.skip = k * period;
    }
    // A continuation read without the run it continues starts at its checkpoint: nothing
    // before that instant is in it.
    let first = if paths.len() > 1 {
        Reader::open(&paths[0])?.info.continues
    } else {
        reader.info.continues.clone()
    };
    let starts_at = first.map_or(0.0, |c| c.time);
    scene.skip = scene.skip.max(starts_at);
    let first = (scene.skip / period).ceil() as u64;
    let last = (scene.duration / period + 1e-9).floor() as u64;
    let lid = match scene.walls {
        crate::model::scene::Walls::Vibrated { lid, .. } => lid,
        crate::model::scene::Walls::Periodic { .. } => unreachable!("checked above"),
    };
    let phases: Vec<f64> = (0..opts.phase_bins)
        .map(|k| k as f64 / opts.phase_bins as f64)
        .collect();
    let mut prof = PhaseProfiles::new(
        drive.frequency,
        0.5 * scene.diameter,
        scene.mass,
        phases.clone(),
        opts.profile_phases.clone(),
        -drive.amplitude,
        lid,
        opts.strip,
    );
    drop(reader);
    let mut notes = Vec::new();
    let mut impacts = None;
    let (replay, measured) = if snapshots_only {
        let measured = crate::observe::stats::measure_run_from_stats(paths, Some(scene.skip))
            .map_err(|e| bad(format!("/stats: {e}")))?;
        let mut sink = StoredSamples {
            prof: &mut prof,
            first,
            last,
            seen: Vec::new(),
        };
        let replay = replay_source(Source::open_chain(paths)?.whole_run(), &mut sink)?;
        let mut seen = std::mem::take(&mut sink.seen);
        seen.sort_by(f64::total_cmp);
        let held = if seen.len() > 12 {
            format!("{} phases", seen.len())
        } else {
            seen.iter()
                .map(|p| format!("{p}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let missing: Vec<String> = prof
            .profile_phases
            .iter()
            .zip(&prof.profiles)
            .filter(|(_, s)| s.instants == 0)
            .map(|(p, _)| format!("{p}"))
            .collect();
        let empty = prof.cycles.iter().filter(|&&c| c == 0).count();
        notes.push(format!(
            "a snapshots-only recording: the wall quantities come from its /stats records (per cycle, as the run measured them), the energies and profiles from its stored samples, at phase {held}{}{}; the other phases need every collision (--record all)",
            if empty > 0 {
                format!("; {empty} of {} phase bins hold no sample and are left out", prof.cycles.len())
            } else {
                String::new()
            },
            if missing.is_empty() {
                String::new()
            } else {
                format!("; no profile at φ = {}", missing.join(", "))
            }
        ));
        (replay, measured)
    } else {
        let probes = prof.probe_times(first, last);
        let empty = prof.clone();
        let (replay, sink, _) =
            crate::record::parts::replay_merged(paths, &probes, opts.jobs, || {
                crate::sink::Fanout(
                    crate::observe::Observer::new(&scene),
                    crate::sink::Fanout(
                        empty.clone(),
                        crate::observe::impacts::ImpactSpeeds::new(scene.skip),
                    ),
                )
            })?;
        prof = sink.1 .0;
        impacts = Some(sink.1 .1);
        (replay, sink.0.measurements())
    };
    let v = drive.top_speed();
    let ke = prof.kinetic_mean();
    let profiles = prof
        .profiles
        .iter()
        .zip(&prof.profile_phases)
        .filter(|(s, _)| !snapshots_only || s.instants > 0)
        .map(|(s, &phase)| {
            let n = s.instants.max(1) as f64;
            let err = |q: usize| -> Vec<f64> {
                (0..s.len())
                    .map(|k| block_error(&s.history.iter().map(|h| h[q][k]).collect::<Vec<f64>>()))
                    .collect()
            };
            let thermal_err = (0..s.len())
                .map(|k| {
                    block_error(
                        &s.history
                            .iter()
                            .map(|h| h[1][k] - h[2][k])
                            .collect::<Vec<f64>>(),
                    )
                })
                .collect();
            Profile {
                density_err: err(0),
                kinetic_err: err(1),
                hydrodynamic_err: err(2),
                thermal_err,
                phase,
                y: (0..s.len())
                    .map(|k| s.y0 + (k as f64 + 0.5) * s.dy)
                    .collect(),
                density: s.count().iter().map(|c| c / n).collect(),
                kinetic: s.kinetic().iter().map(|c| c / n).collect(),
                hydrodynamic: s.hydrodynamic().iter().map(|c| c / n).collect(),
                thermal: s.thermal().iter().map(|c| c / n).collect(),
                hydrodynamic_ensemble: s.hydrodynamic_ensemble(),
                hydrodynamic_corrected: s.hydrodynamic_corrected(),
                instants: s.instants,
            }
        })
        .collect();
    // Only the phase bins that hold a sample (all of them from a full recording).
    let keep: Vec<usize> = (0..phases.len())
        .filter(|&k| !snapshots_only || prof.cycles[k] > 0)
        .collect();
    let pick = |x: &[f64]| keep.iter().map(|&k| x[k]).collect::<Vec<f64>>();
    let ke_err: Vec<f64> = prof
        .kinetic_history
        .iter()
        .map(|h| block_error(h))
        .collect();
    Ok(AnalysisReport {
        measured,
        velocity: v,
        kinetic_vs_phase_over_v: pick(&ke.iter().map(|k| k / v).collect::<Vec<f64>>()),
        kinetic_vs_phase_err: pick(&ke_err),
        kinetic_vs_phase: pick(&ke),
        phase: pick(&phases),
        profiles,
        impacts,
        replay,
        scene: scene.to_file(),
        seed: scene.seed,
        notes,
    })
}
