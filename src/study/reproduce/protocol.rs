//! The protocol: the paper's grids (or a reduced version of them) as ten sweep files.

use crate::study::sweep::{self, SweepFile};

/// The guard check's threshold as a fraction of V: ten times below the default speed rule's
/// 1e-4 (`collapse_guard.speed_fraction`), and a hundred times above the first stall (1e-7,
/// `accuracy/ACCURACY.md`).
pub const GUARD_CHECK_FRACTION: f64 = 1e-5;

/// The phases of the paper's panels of Figs. 10 and 11: 0, 0.3 (the text's "just past its
/// maximum velocity", the reading of earlier reports) and 2/3 (Fig. 11: "even when the
/// piston is descending (φ = 2/3)").
pub const PANEL_PHASES: [f64; 3] = [0.0, 0.3, 2.0 / 3.0];

/// The phases the text's "just past the piston's top speed (φ ≈ 0.3)" allows, finely: 0.25
/// (the two-parabola piston's top speed) to 0.4 by 0.01.
pub fn window_phases() -> Vec<f64> {
    steps(0.25, 0.4, 0.01)
}

/// Every profile phase of the phase-resolved runs, in increasing order: the panels, the
/// window, and the whole cycle by 0.02 (where the cluster's energy is largest).
pub fn profile_phases() -> Vec<f64> {
    let mut v: Vec<f64> = steps(0.0, 0.98, 0.02);
    v.extend(window_phases());
    v.extend(PANEL_PHASES);
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    v
}

/// What to run.
#[derive(Debug, Clone)]
pub struct Protocol {
    pub name: &'static str,
    pub cycles: f64,
    pub skip_cycles: f64,
    /// Layers n of the V and constant-r sweeps.
    pub layers: Vec<f64>,
    /// V of the r(v) sweep (Figs. 5, 7, 8).
    pub velocities: Vec<f64>,
    /// V of the exponent fits, 1 to 3 m/s (Fig. 6); also the constant-r sweep's V.
    pub fit_velocities: Vec<f64>,
    /// h − h0 (m) and layers of the gap sweep.
    pub gaps: Vec<f64>,
    pub gap_layers: Vec<f64>,
    /// Cycles of the phase-resolved runs (the paper averages its profiles over 100 cycles).
    pub profile_cycles: f64,
    /// Box widths L (m) besides the paper's 20 cm, and the layers they run at (V = 2 m/s): the
    /// paper's check that its results do not depend on L (Sec. 2: "L = 10 cm and L = 40 cm").
    pub widths: Vec<f64>,
    pub width_layers: Vec<f64>,
    /// Layers and V of the guard check: r(v) with the collapse guard's threshold ten times
    /// lower than the default, to show whether the guard moves the exponents (the ends of the
    /// fits, V = 1 and 3 m/s) or the pressure peak (V = 0.8 m/s, n = 2 and 3).
    pub guard_layers: Vec<f64>,
    pub guard_velocities: Vec<f64>,
    /// Layers of the seed check, and its seeds besides the scene's own (seed 1, every other
    /// sweep's): r(v) at the fit velocities, so that the exponents of Figs. 5a, 6b, 7a and 8
    /// at these n have errors from independent runs, not only from one run's fit (issue 29,
    /// item 3).
    pub seed_layers: Vec<f64>,
    pub seeds: Vec<u64>,
    /// The r(v) law's velocity scale v0 (m/s) besides the paper's 0.3, at n = 10 and the fit
    /// velocities: whether C_up(V)'s offset scales with v0 (issue 29, item 2).
    pub v0_scan: Vec<f64>,
    /// The TC guard (elastic when a participant collided less than t_c ago, Luding &
    /// McNamara 1998) in place of the speed rule: its contact times t_c (s), and the V it runs
    /// at, n = 10 (issue 29, item 2: the guard where it acts, Δθ for T, C_up and P).
    pub tc_times: Vec<f64>,
    pub tc_velocities: Vec<f64>,
    /// The cluster guard (elastic when a third body is within a gap of a participant: the
    /// paper's "very tight clusters of three particles") in place of the speed rule: its gaps
    /// in diameters, at n = 10 and the V of `tc_velocities` (issue 29, item 2).
    pub cluster_gaps: Vec<f64>,
    /// Constant r besides the paper's 0.95, and their layers, at the V of `tc_velocities`:
    /// the conclusion's "P ∝ T ∝ V² no matter the constant value of r" (issue 29, finding 4).
    pub other_r: Vec<f64>,
    pub other_r_layers: Vec<f64>,
    /// The independent model ([`super::dem`]): LAMMPS with a Hertzian viscoelastic contact at
    /// `dem_layers` and each of `dem_velocities` (none: the stage is not run), for
    /// `dem_cycles` cycles of which the first `dem_skip_cycles` are left out.
    pub dem_layers: f64,
    pub dem_velocities: Vec<f64>,
    pub dem_cycles: f64,
    pub dem_skip_cycles: f64,
}

fn steps(a: f64, b: f64, d: f64) -> Vec<f64> {
    let n = ((b - a) / d).round() as usize;
    (0..=n)
        .map(|k| ((a + k as f64 * d) * 1e6).round() / 1e6)
        .collect()
}

impl Protocol {
    /// The paper's protocol: 6400 cycles a point, V from 0.8 to 3 m/s in steps of 0.2,
    /// h − h0 from 0.5 to 5 cm in steps of 0.5 cm.
    pub fn full() -> Protocol {
        Protocol {
            name: "full",
            cycles: 6400.0,
            skip_cycles: 100.0,
            // 1.5 and 2.5 resolve the pressure peak's place (Fig. 5a; 2.5 since issue 29).
            layers: vec![
                0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0,
            ],
            velocities: steps(0.8, 3.0, 0.2),
            fit_velocities: steps(1.0, 3.0, 0.2),
            gaps: steps(0.005, 0.05, 0.005),
            gap_layers: vec![0.5, 1.0, 2.0, 3.0, 5.0, 8.0, 10.0],
            profile_cycles: 400.0,
            widths: vec![0.1, 0.4],
            width_layers: vec![1.0, 5.0, 10.0],
            guard_layers: vec![0.25, 2.0, 3.0, 10.0, 12.0],
            guard_velocities: vec![0.8, 1.0, 3.0],
            seed_layers: vec![0.25, 10.0, 12.0],
            seeds: vec![2, 3, 4],
            v0_scan: vec![0.15, 0.6],
            tc_times: vec![1e-5, 1e-4],
            tc_velocities: steps(1.0, 3.0, 0.4),
            // At n = 10, V = 2 m/s (100 cycles) 1e-5 d makes 0.04% of the impacts elastic and
            // 1e-3 d 3.7%; 1e-2 d reaches the TC rule's sixth.
            cluster_gaps: vec![1e-5, 1e-3, 1e-2],
            other_r: vec![0.8, 0.9],
            other_r_layers: vec![1.0, 5.0],
            dem_layers: 10.0,
            dem_velocities: vec![1.0, 2.0, 3.0],
            dem_cycles: 100.0,
            dem_skip_cycles: 20.0,
        }
    }

    /// A reduced version that runs in a few minutes on two cores (CI).
    pub fn quick() -> Protocol {
        Protocol {
            name: "quick",
            cycles: 100.0,
            skip_cycles: 20.0,
            layers: vec![0.5, 1.0, 2.0, 3.0, 5.0, 10.0],
            velocities: vec![1.0, 1.5, 2.0, 2.5, 3.0],
            fit_velocities: vec![1.0, 1.5, 2.0, 2.5, 3.0],
            gaps: vec![0.005, 0.015, 0.03, 0.05],
            gap_layers: vec![1.0, 3.0, 5.0, 10.0],
            profile_cycles: 100.0,
            widths: vec![0.1, 0.4],
            width_layers: vec![5.0],
            guard_layers: vec![0.5, 10.0],
            guard_velocities: vec![1.0, 3.0],
            seed_layers: vec![0.5, 10.0],
            seeds: vec![2, 3],
            v0_scan: vec![0.15, 0.6],
            tc_times: vec![1e-5, 1e-4],
            tc_velocities: vec![1.0, 2.0, 3.0],
            cluster_gaps: vec![1e-5, 1e-3],
            other_r: vec![0.9],
            other_r_layers: vec![1.0],
            // LAMMPS's three runs take about half a core-hour: not in CI; the stage's reading of
            // its results is tested by itself.
            dem_layers: 10.0,
            dem_velocities: vec![],
            dem_cycles: 100.0,
            dem_skip_cycles: 20.0,
        }
    }

    /// The r(v) law's viscoelastic branch alone, 1 − (1 − r0)(v/v0)^(1/5) at every speed, as
    /// the same law with its velocity scale moved to 100 m/s (above every impact here):
    /// r0' = 1 − (1 − r0)(100/v0)^(1/5), for the scene's r0 = 0.95 and v0 = 0.3 m/s. The law
    /// the DEM's Hertzian viscoelastic contact follows (its 1 − e ∝ v^(1/5), to 0.2% of e up
    /// to 6 m/s by Schwager & Pöschel's next term), for the event-driven twin of the DEM runs.
    pub fn viscoelastic_branch() -> [String; 2] {
        let (r0, v0, far) = (0.95f64, 0.3f64, 100.0f64);
        [
            format!("restitution.v0={far}"),
            format!(
                "restitution.r0={:.17}",
                1.0 - (1.0 - r0) * (far / v0).powf(0.2)
            ),
        ]
    }

    /// The eleven sweep files, and in the full protocol a twelfth, `dem-twin`: the DEM runs'
    /// scenes ([`super::dem`]) run event-driven with the DEM's own law
    /// ([`Protocol::viscoelastic_branch`]), the same cycles, so that the two methods are
    /// compared on one law. The 20 cm points of `box-width` are those of `velocity-law`
    /// (same scene, same bytes), so the width sweep runs only the other widths.
    pub fn sweeps(&self) -> Vec<(&'static str, SweepFile)> {
        let axis = |key: &str, v: &[f64]| sweep::Axis {
            key: key.into(),
            values: v.iter().map(|&x| toml::Value::Float(x)).collect(),
        };
        // Snapshots-only sweeps keep one snapshot in five cycles (for Fig. 4); the
        // phase-resolved sweep its keyframes only (every sample is rebuilt from the collisions).
        let base = |out: &str, record: &str, cycles: f64| SweepFile {
            cycles: Some(cycles),
            skip_cycles: Some(self.skip_cycles.min(0.25 * cycles).round()),
            out: Some(out.into()),
            record: Some(record.into()),
            snapshot_every: Some(if record == "all" { 0 } else { 100 }),
            ..Default::default()
        };
        vec![
            (
                "velocity-law",
                SweepFile {
                    grid: vec![
                        axis("particles.layers", &self.layers),
                        axis("drive.velocity", &self.velocities),
                    ],
                    ..base("velocity-law", "snapshots", self.cycles)
                },
            ),
            (
                "constant-r",
                SweepFile {
                    set: vec![
                        "restitution.law=constant".into(),
                        "restitution.r=0.95".into(),
                    ],
                    grid: vec![
                        axis("particles.layers", &self.layers),
                        axis("drive.velocity", &self.fit_velocities),
                    ],
                    ..base("constant-r", "snapshots", self.cycles)
                },
            ),
            (
                "gap",
                SweepFile {
                    set: vec!["drive.velocity=2.0".into()],
                    grid: vec![
                        axis("particles.layers", &self.gap_layers),
                        axis("box.gap", &self.gaps),
                    ],
                    ..base("gap", "snapshots", self.cycles)
                },
            ),
            (
                "profiles",
                SweepFile {
                    set: vec!["particles.layers=5".into()],
                    grid: vec![axis("drive.velocity", &[1.0, 2.0, 3.0])],
                    profile_phases: Some(profile_phases()),
                    ..base("profiles", "all", self.profile_cycles)
                },
            ),
            (
                "box-width",
                SweepFile {
                    set: vec!["drive.velocity=2.0".into()],
                    grid: vec![
                        axis("particles.layers", &self.width_layers),
                        axis("box.width", &self.widths),
                    ],
                    ..base("box-width", "snapshots", self.cycles)
                },
            ),
            (
                "guard-check",
                SweepFile {
                    set: vec![format!(
                        "collapse_guard.speed_fraction={GUARD_CHECK_FRACTION:e}"
                    )],
                    grid: vec![
                        axis("particles.layers", &self.guard_layers),
                        axis("drive.velocity", &self.guard_velocities),
                    ],
                    ..base("guard-check", "snapshots", self.cycles)
                },
            ),
            (
                "seeds",
                SweepFile {
                    grid: vec![
                        axis("particles.layers", &self.seed_layers),
                        axis("drive.velocity", &self.fit_velocities),
                        sweep::Axis {
                            key: "seed".into(),
                            values: self
                                .seeds
                                .iter()
                                .map(|&s| toml::Value::Integer(s as i64))
                                .collect(),
                        },
                    ],
                    ..base("seeds", "snapshots", self.cycles)
                },
            ),
            (
                "v0-scan",
                SweepFile {
                    set: vec!["particles.layers=10".into()],
                    grid: vec![
                        axis("restitution.v0", &self.v0_scan),
                        axis("drive.velocity", &self.fit_velocities),
                    ],
                    ..base("v0-scan", "snapshots", self.cycles)
                },
            ),
            (
                "tc-guard",
                SweepFile {
                    set: vec![
                        "particles.layers=10".into(),
                        "collapse_guard.enabled=true".into(),
                        "collapse_guard.rule=tc".into(),
                    ],
                    grid: vec![
                        axis("collapse_guard.contact_time", &self.tc_times),
                        axis("drive.velocity", &self.tc_velocities),
                    ],
                    ..base("tc-guard", "snapshots", self.cycles)
                },
            ),
            (
                "cluster-guard",
                SweepFile {
                    set: vec![
                        "particles.layers=10".into(),
                        "collapse_guard.enabled=true".into(),
                        "collapse_guard.rule=cluster".into(),
                    ],
                    grid: vec![
                        axis("collapse_guard.cluster_gap", &self.cluster_gaps),
                        axis("drive.velocity", &self.tc_velocities),
                    ],
                    ..base("cluster-guard", "snapshots", self.cycles)
                },
            ),
            (
                "other-r",
                SweepFile {
                    set: vec!["restitution.law=constant".into()],
                    grid: vec![
                        axis("restitution.r", &self.other_r),
                        axis("particles.layers", &self.other_r_layers),
                        axis("drive.velocity", &self.tc_velocities),
                    ],
                    ..base("other-r", "snapshots", self.cycles)
                },
            ),
        ]
        .into_iter()
        .chain((!self.dem_velocities.is_empty()).then(|| {
            let mut set = vec![format!("particles.layers={}", self.dem_layers)];
            set.extend(Self::viscoelastic_branch());
            (
                "dem-twin",
                SweepFile {
                    set,
                    grid: vec![axis("drive.velocity", &self.dem_velocities)],
                    skip_cycles: Some(self.dem_skip_cycles),
                    ..base("dem-twin", "snapshots", self.dem_cycles)
                },
            )
        }))
        .collect()
    }
}
