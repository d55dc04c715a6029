//! `vibrobox reproduce`: the sweeps behind every figure of McNamara & Falcon, run as ordinary
//! [sweeps](crate::study::sweep) (so they resume, and their sweep files can be rerun by hand), then
//! every claim of the paper's text measured from the recordings, with its uncertainty and a
//! plain verdict, in `REPRODUCTION.md` with its figures.
//!
//! Four sweeps, written to `DIR/sweeps/*.toml`:
//! - `velocity-law`: r(v), layers × V (Figs. 5a, 6b, 7a, 8; Fig. 4 snapshots);
//! - `constant-r`: r = 0.95, layers × V from 1 to 3 m/s (Fig. 6a);
//! - `gap`: r(v), V = 2 m/s, layers × h − h0 (Figs. 5b, 7b);
//! - `profiles`: r(v), n = 5, V = 1, 2, 3 m/s, every collision recorded (Figs. 9–11).
//!
//! The first three record snapshots and per-cycle statistics only (`record = "snapshots"`): the
//! wall quantities come from the `/stats` channel, which carries the same per-cycle sums as the
//! full analysis (equal to 1e-9, tested in `tests/sweep.rs`) at a tenth of the disk space.
//! Only the phase-resolved figures need every collision.

use crate::observe::fit::{power_law, PowerLaw};
use crate::record::{Item, Reader};
use crate::study::plot::{save, snapshot_svg, Plot, Series, PALETTE};
use crate::study::sweep::{self, PointResult, RunOptions, Sweep, SweepFile};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Errors of `reproduce`.
#[derive(Debug, thiserror::Error)]
pub enum ReproduceError {
    #[error(transparent)]
    Sweep(#[from] sweep::SweepError),
    #[error("{path}: {why}")]
    Write { path: PathBuf, why: String },
    #[error("sweep {name}: {failed} points failed (first: {first})")]
    Failed {
        name: String,
        failed: usize,
        first: String,
    },
    #[error("interrupted; run the same command again to resume")]
    Interrupted,
    #[error("{0}")]
    Data(String),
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
            layers: vec![
                0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0,
            ],
            velocities: steps(0.8, 3.0, 0.2),
            fit_velocities: steps(1.0, 3.0, 0.2),
            gaps: steps(0.005, 0.05, 0.005),
            gap_layers: vec![0.5, 1.0, 2.0, 3.0, 5.0, 8.0, 10.0],
            profile_cycles: 400.0,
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
        }
    }

    /// The four sweep files.
    pub fn sweeps(&self) -> Vec<(&'static str, SweepFile)> {
        let axis = |key: &str, v: &[f64]| sweep::Axis {
            key: key.into(),
            values: v.iter().map(|&x| toml::Value::Float(x)).collect(),
        };
        // Snapshots-only sweeps keep one snapshot in five cycles (for Fig. 4); the
        // phase-resolved sweep one per cycle (every sample is rebuilt from the collisions).
        let base = |out: &str, record: &str, cycles: f64| SweepFile {
            cycles: Some(cycles),
            skip_cycles: Some(self.skip_cycles.min(0.25 * cycles).round()),
            out: Some(out.into()),
            record: Some(record.into()),
            snapshot_every: Some(if record == "all" { 20 } else { 100 }),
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
                    ..base("profiles", "all", self.profile_cycles)
                },
            ),
        ]
    }
}

/// Options of a reproduction.
pub struct Options<'a> {
    pub protocol: Protocol,
    pub out: PathBuf,
    pub jobs: usize,
    pub stop: &'a std::sync::atomic::AtomicBool,
    /// The command line, for the report.
    pub command: String,
}

/// What a reproduction did.
pub struct Outcome {
    pub report: PathBuf,
    pub claims: Vec<Claim>,
    pub points: usize,
    pub collisions: u64,
    /// Wall time of this invocation, and the simulation time summed over points (s).
    pub wall_seconds: f64,
    pub simulation_seconds: f64,
}

/// One claim of the paper, measured.
#[derive(Debug, Clone)]
pub struct Claim {
    pub figure: &'static str,
    pub paper: &'static str,
    pub measured: String,
    pub criterion: &'static str,
    /// `None`: not enough data in this protocol to judge.
    pub holds: Option<bool>,
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), ReproduceError> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|e| ReproduceError::Write {
            path: d.into(),
            why: e.to_string(),
        })?;
    }
    std::fs::write(path, bytes).map_err(|e| ReproduceError::Write {
        path: path.into(),
        why: e.to_string(),
    })
}

/// Run (or resume) the sweeps, then analyse and write the report. `watch` gets each sweep's
/// name and progress counters.
pub fn run(
    opts: &Options,
    watch: &(dyn Fn(&str, &sweep::Progress) + Sync),
) -> Result<Outcome, ReproduceError> {
    let start = std::time::Instant::now();
    let mut tables: Vec<(&'static str, Sweep, Vec<PointResult>)> = Vec::new();
    let mut ran_now = 0usize;
    for (name, file) in opts.protocol.sweeps() {
        let path = opts.out.join("sweeps").join(format!("{name}.toml"));
        let text = format!(
            "# Written by `vibrobox reproduce` ({} protocol); rerun with `vibrobox sweep {}`.\n{}",
            opts.protocol.name,
            path.display(),
            toml::to_string(&file).map_err(|e| ReproduceError::Data(e.to_string()))?
        );
        write_file(&path, text.as_bytes())?;
        let sw = Sweep::load(&path)?;
        let report = sweep::run(
            &sw,
            &RunOptions {
                jobs: opts.jobs,
                shard: None,
                stop: opts.stop,
            },
            |p| watch(name, p),
        );
        if opts.stop.load(std::sync::atomic::Ordering::Relaxed) {
            return Err(ReproduceError::Interrupted);
        }
        if let Some((first, why)) = report.failed.first() {
            return Err(ReproduceError::Failed {
                name: name.into(),
                failed: report.failed.len(),
                first: format!("{first}: {why}"),
            });
        }
        ran_now += report.ran.len();
        let table = match report.table {
            Some(t) => t,
            None => sweep::collect(&sw)?,
        };
        tables.push((name, sw, table.results));
    }
    let get = |n: &str| -> &[PointResult] {
        tables
            .iter()
            .find(|t| t.0 == n)
            .map(|t| t.2.as_slice())
            .unwrap_or(&[])
    };
    let sweep_of = |n: &str| tables.iter().find(|t| t.0 == n).map(|t| &t.1);
    let figs = opts.out.join("figures");
    std::fs::create_dir_all(&figs).map_err(|e| ReproduceError::Write {
        path: figs.clone(),
        why: e.to_string(),
    })?;
    let mut figures: Vec<(String, String)> = Vec::new();
    let mut claims = Vec::new();
    let ctx = Ctx {
        v: get("velocity-law"),
        c: get("constant-r"),
        g: get("gap"),
        prof: get("profiles"),
        protocol: &opts.protocol,
    };
    ctx.claims(&mut claims);
    ctx.figures(&figs, &mut figures)
        .map_err(ReproduceError::Data)?;
    let snaps = sweep_of("velocity-law")
        .map(|sw| snapshot_figures(sw, ctx.v, &figs, &mut figures, &mut claims))
        .transpose()
        .map_err(ReproduceError::Data)?;
    let _ = snaps;
    let points: usize = tables.iter().map(|t| t.2.len()).sum();
    let collisions: u64 = tables
        .iter()
        .flat_map(|t| &t.2)
        .map(|r| r.recording.collisions)
        .sum();
    let simulation_seconds: f64 = tables
        .iter()
        .flat_map(|t| &t.2)
        .map(|r| r.wall_seconds)
        .sum();
    let wall_seconds = start.elapsed().as_secs_f64();
    let report = opts.out.join("REPRODUCTION.md");
    let md = markdown(
        opts,
        &tables,
        &claims,
        &figures,
        points,
        ran_now,
        collisions,
        simulation_seconds,
        wall_seconds,
    );
    write_file(&report, md.as_bytes())?;
    Ok(Outcome {
        report,
        claims,
        points,
        collisions,
        wall_seconds,
        simulation_seconds,
    })
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9 * (1.0 + b.abs())
}

/// A measured quantity of a point.
#[derive(Clone, Copy)]
enum Q {
    T,
    Cup,
    Clow,
    P,
    Impulse,
}

impl Q {
    fn of(self, r: &PointResult) -> f64 {
        let m = &r.measured;
        match self {
            Q::T => m.temperature,
            Q::Cup => m.rate_lid,
            Q::Clow => m.rate_piston,
            Q::P => m.pressure_lid,
            Q::Impulse => m.mean_impulse_lid,
        }
    }
    fn name(self) -> &'static str {
        match self {
            Q::T => "T",
            Q::Cup => "C_up",
            Q::Clow => "C_low",
            Q::P => "P",
            Q::Impulse => "ΔI_up",
        }
    }
}

struct Ctx<'a> {
    v: &'a [PointResult],
    c: &'a [PointResult],
    g: &'a [PointResult],
    prof: &'a [PointResult],
    protocol: &'a Protocol,
}

/// A power-law fit of `q` against a parameter over the selected points.
fn fit(rows: &[&PointResult], x: impl Fn(&PointResult) -> f64, q: Q) -> Option<PowerLaw> {
    let p: Vec<f64> = rows.iter().map(|r| x(r)).collect();
    let y: Vec<f64> = rows.iter().map(|r| q.of(r)).collect();
    power_law(&p, &y)
}

fn pm(f: &Option<PowerLaw>) -> String {
    match f {
        Some(f) => format!("{:.3} ± {:.3}", f.exponent, f.exponent_err),
        None => "—".into(),
    }
}

fn within(f: &Option<PowerLaw>, target: f64, tol: f64) -> Option<bool> {
    f.map(|f| (f.exponent - target).abs() <= tol)
}

fn all_of(v: impl IntoIterator<Item = Option<bool>>) -> Option<bool> {
    let mut any = false;
    for x in v {
        match x {
            Some(false) => return Some(false),
            Some(true) => any = true,
            None => {}
        }
    }
    any.then_some(true)
}

fn num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if (0.01..10000.0).contains(&a) {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.3e}")
    }
}

impl<'a> Ctx<'a> {
    fn at(rows: &'a [PointResult], f: impl Fn(&PointResult) -> bool) -> Vec<&'a PointResult> {
        rows.iter().filter(|r| f(r)).collect()
    }
    fn layers(rows: &[PointResult]) -> Vec<f64> {
        let mut v: Vec<f64> = rows.iter().map(|r| r.layers).collect();
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| close(*a, *b));
        v
    }
    fn values(rows: &[PointResult], f: impl Fn(&PointResult) -> f64) -> Vec<f64> {
        let mut v: Vec<f64> = rows.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| close(*a, *b));
        v
    }
    /// The layer count closest to `n` in a sweep.
    fn nearest(rows: &[PointResult], n: f64) -> Option<f64> {
        Self::layers(rows)
            .into_iter()
            .min_by(|a, b| (a - n).abs().total_cmp(&(b - n).abs()))
    }
    fn in_fit_range(&self, v: f64) -> bool {
        self.protocol.fit_velocities.iter().any(|&x| close(x, v))
    }
    /// Exponents θ(n) of T, C_up, P against V (over 1–3 m/s) at each n of a sweep.
    fn exponents(&self, rows: &'a [PointResult]) -> Vec<(f64, [Option<PowerLaw>; 3])> {
        Self::layers(rows)
            .into_iter()
            .map(|n| {
                let pts = Self::at(rows, |r| {
                    close(r.layers, n) && self.in_fit_range(r.velocity)
                });
                (
                    n,
                    [Q::T, Q::Cup, Q::P].map(|q| fit(&pts, |r| r.velocity, q)),
                )
            })
            .collect()
    }

    fn claims(&self, out: &mut Vec<Claim>) {
        let v2 = |r: &PointResult| close(r.velocity, 2.0);
        // Pressure peak near n ≈ 1.
        let vs = Self::values(self.v, |r| r.velocity);
        let mut peaks = Vec::new();
        for &v in &vs {
            let pts = Self::at(self.v, |r| close(r.velocity, v));
            if let Some(best) = pts.iter().max_by(|a, b| Q::P.of(a).total_cmp(&Q::P.of(b))) {
                let last = pts
                    .iter()
                    .max_by(|a, b| a.layers.total_cmp(&b.layers))
                    .unwrap();
                peaks.push((v, best.layers, Q::P.of(best) / Q::P.of(last)));
            }
        }
        out.push(Claim {
            figure: "5a",
            paper: "The dominant feature is the pressure peak observed near n ≈ 1.",
            measured: format!(
                "P(n) is largest at n = {} (V from {} to {} m/s); peak / P(largest n) = {}–{}",
                {
                    let mut n: Vec<String> = peaks.iter().map(|p| num(p.1)).collect();
                    n.dedup();
                    n.join(", ")
                },
                num(vs.first().copied().unwrap_or(f64::NAN)),
                num(vs.last().copied().unwrap_or(f64::NAN)),
                num(peaks.iter().map(|p| p.2).fold(f64::INFINITY, f64::min)),
                num(peaks.iter().map(|p| p.2).fold(0.0, f64::max)),
            ),
            criterion: "the maximum over n lies at 0.5 ≤ n ≤ 2 for every V, and exceeds P at the largest n",
            holds: (!peaks.is_empty())
                .then(|| peaks.iter().all(|p| (0.5..=2.0).contains(&p.1) && p.2 > 1.0)),
        });
        // P independent of n above n ≈ 3.
        let dense = |rows: &'a [PointResult], v: f64, q: Q| {
            let pts = Self::at(rows, |r| close(r.velocity, v) && r.layers >= 3.0 - 1e-9);
            fit(&pts, |r| r.layers, q)
        };
        let pn: Vec<(f64, Option<PowerLaw>)> =
            vs.iter().map(|&v| (v, dense(self.v, v, Q::P))).collect();
        let worst = pn
            .iter()
            .filter_map(|(_, f)| f.map(|f| f.exponent.abs()))
            .fold(0.0, f64::max);
        out.push(Claim {
            figure: "5a",
            paper:
                "For n > 3, the pressure is approximately independent of the number of particles.",
            measured: format!(
                "P ∝ n^θ over n ≥ 3: θ = {} at V = 2 m/s; largest |θ| over all V: {}",
                pm(&dense(self.v, 2.0, Q::P)),
                num(worst)
            ),
            criterion: "|θ| ≤ 0.1 for every V",
            holds: all_of(pn.iter().map(|(_, f)| within(f, 0.0, 0.1))),
        });
        let n10 = Self::nearest(self.v, 10.0);
        let at_n = |rows: &'a [PointResult], n: Option<f64>| {
            Self::at(rows, |r| {
                n.is_some_and(|n| close(r.layers, n)) && self.in_fit_range(r.velocity)
            })
        };
        let p_v = fit(&at_n(self.v, n10), |r| r.velocity, Q::P);
        out.push(Claim {
            figure: "5a inset",
            paper: "For n > 3 the pressure is proportional to the piston velocity (inset: P against V at n = 10).",
            measured: format!("P ∝ V^θ at n = {}: θ = {}", num(n10.unwrap_or(f64::NAN)), pm(&p_v)),
            criterion: "|θ − 1| ≤ 0.1",
            holds: within(&p_v, 1.0, 0.1),
        });
        // Gaps.
        let gaps = Self::values(self.g, |r| r.gap);
        // θ_n of a quantity over n ≥ 3 at each gap, and those fits as text.
        let by_gap = |q: Q| -> Vec<(f64, Option<PowerLaw>)> {
            gaps.iter()
                .map(|&g| {
                    let pts = Self::at(self.g, |r| close(r.gap, g) && r.layers >= 3.0 - 1e-9);
                    (g, fit(&pts, |r| r.layers, q))
                })
                .collect()
        };
        let gap_text = |v: &[(f64, Option<PowerLaw>)]| {
            v.iter()
                .map(|(g, f)| format!("h − h0 = {} cm: θ_n = {}", num(100.0 * g), pm(f)))
                .collect::<Vec<_>>()
                .join("; ")
        };
        let per_gap = by_gap(Q::P);
        out.push(Claim {
            figure: "5b",
            paper: "The independence of the pressure on n holds for all values of h − h0 except the smallest (0.5 cm).",
            measured: gap_text(&per_gap),
            criterion: "|θ_n| ≤ 0.1 over n ≥ 3 for every h − h0 ≥ 1 cm",
            holds: all_of(per_gap.iter().filter(|(g, _)| *g >= 0.01 - 1e-9).map(|(_, f)| within(f, 0.0, 0.1))),
        });
        let gn10 = Self::nearest(self.g, 10.0);
        let at_gn = Self::at(self.g, |r| gn10.is_some_and(|n| close(r.layers, n)));
        let p_gap = fit(&at_gn, |r| r.gap, Q::P);
        out.push(Claim {
            figure: "5b inset",
            paper: "P ∝ (h − h0)^−1 (inset: P against 1/(h − h0) at n = 10).",
            measured: format!(
                "P ∝ (h − h0)^θ at n = {}: θ = {}",
                num(gn10.unwrap_or(f64::NAN)),
                pm(&p_gap)
            ),
            criterion: "|θ + 1| ≤ 0.15",
            holds: within(&p_gap, -1.0, 0.15),
        });
        // Exponents.
        let ec = self.exponents(self.c);
        let targets = [2.0, 1.0, 2.0];
        let dev = ec
            .iter()
            .flat_map(|(_, f)| {
                f.iter()
                    .zip(targets)
                    .filter_map(|(f, t)| f.map(|f| (f.exponent - t).abs()))
            })
            .fold(0.0, f64::max);
        out.push(Claim {
            figure: "6a",
            paper: "For a constant r = 0.95 the exponents are independent of n: C_up ∼ V^1, P and T ∼ V^2 (dimensional analysis).",
            measured: format!(
                "θ_T, θ_Cup, θ_P at n = {}: {}; largest deviation from 2, 1, 2 over all n: {}",
                ec.first().map_or("—".into(), |e| num(e.0)),
                ec.first().map_or("—".into(), |e| e.1.iter().map(pm).collect::<Vec<_>>().join(", ")),
                num(dev)
            ),
            criterion: "every exponent within 0.1 of 2, 1, 2",
            holds: all_of(ec.iter().flat_map(|(_, f)| f.iter().zip(targets).map(|(f, t)| within(f, t, 0.1)))),
        });
        let ev = self.exponents(self.v);
        if let (Some(small), Some(large)) = (ev.first(), ev.last()) {
            out.push(Claim {
                figure: "6b",
                paper: "With r(v), when n is small the exponents approach those of constant r (2, 1, 2).",
                measured: format!(
                    "θ_T, θ_Cup, θ_P at n = {}: {}",
                    num(small.0),
                    small.1.iter().map(pm).collect::<Vec<_>>().join(", ")
                ),
                criterion: "each within 0.25 of 2, 1, 2",
                holds: all_of(small.1.iter().zip(targets).map(|(f, t)| within(f, t, 0.25))),
            });
            out.push(Claim {
                figure: "6b",
                paper: "With r(v), when the number of particles becomes large, all exponents approach unity.",
                measured: format!(
                    "θ_T, θ_Cup, θ_P at n = {}: {}",
                    num(large.0),
                    large.1.iter().map(pm).collect::<Vec<_>>().join(", ")
                ),
                criterion: "each within 0.15 of 1",
                holds: all_of(large.1.iter().map(|f| within(f, 1.0, 0.15))),
            });
        }
        let resid = ev
            .iter()
            .chain(&ec)
            .flat_map(|(_, f)| f.iter().filter_map(|f| f.map(|f| f.max_log10_residual)))
            .fold(0.0, f64::max);
        out.push(Claim {
            figure: "6",
            paper: "log X against log V is nearly a straight line: |log X_observed − log X_fitted| < 0.1 for all points.",
            measured: format!("largest |log10 X − fit| over every fit of Fig. 6: {}", num(resid)),
            criterion: "< 0.1",
            holds: (!ev.is_empty()).then_some(resid < 0.1),
        });
        // C_low.
        let cn: Vec<(f64, Option<PowerLaw>)> =
            vs.iter().map(|&v| (v, dense(self.v, v, Q::Clow))).collect();
        out.push(Claim {
            figure: "7a",
            paper: "C_low is roughly independent of n when n > 3.",
            measured: format!(
                "C_low ∝ n^θ over n ≥ 3: θ = {} at V = 2 m/s; largest |θ| over V: {}",
                pm(&dense(self.v, 2.0, Q::Clow)),
                num(cn
                    .iter()
                    .filter_map(|(_, f)| f.map(|f| f.exponent.abs()))
                    .fold(0.0, f64::max))
            ),
            criterion: "|θ| ≤ 0.15 for every V",
            holds: all_of(cn.iter().map(|(_, f)| within(f, 0.0, 0.15))),
        });
        let clow_v = fit(&at_n(self.v, n10), |r| r.velocity, Q::Clow);
        out.push(Claim {
            figure: "7a inset",
            paper: "C_low does not significantly depend on V (n = 10).",
            measured: format!(
                "C_low ∝ V^θ at n = {}: θ = {}",
                num(n10.unwrap_or(f64::NAN)),
                pm(&clow_v)
            ),
            criterion: "|θ| ≤ 0.15",
            holds: within(&clow_v, 0.0, 0.15),
        });
        let clow_gap = fit(&at_gn, |r| r.gap, Q::Clow);
        out.push(Claim {
            figure: "7b inset",
            paper: "C_low ∝ (h − h0)^−1 (n = 10).",
            measured: format!(
                "C_low ∝ (h − h0)^θ at n = {}: θ = {}",
                num(gn10.unwrap_or(f64::NAN)),
                pm(&clow_gap)
            ),
            criterion: "|θ + 1| ≤ 0.15",
            holds: within(&clow_gap, -1.0, 0.15),
        });
        let gdense = by_gap(Q::Clow);
        out.push(Claim {
            figure: "7b",
            paper: "C_low independent of n (n > 3) holds for other values of h − h0.",
            measured: gap_text(&gdense),
            criterion: "|θ_n| ≤ 0.15 over n ≥ 3 for every h − h0 ≥ 1 cm (the paper's Fig. 7b spans 1 to 5 cm)",
            holds: all_of(gdense.iter().filter(|(g, _)| *g >= 0.01 - 1e-9).map(|(_, f)| within(f, 0.0, 0.15))),
        });
        // C_up.
        let cup_n = dense(self.v, 2.0, Q::Cup);
        out.push(Claim {
            figure: "8",
            paper: "In the dense regime, n > 3, C_up is proportional to the number of layers n.",
            measured: format!("C_up ∝ n^θ over n ≥ 3 at V = 2 m/s: θ = {}", pm(&cup_n)),
            criterion: "|θ − 1| ≤ 0.1",
            holds: within(&cup_n, 1.0, 0.1),
        });
        let cup_v = fit(&at_n(self.v, n10), |r| r.velocity, Q::Cup);
        out.push(Claim {
            figure: "8 inset",
            paper: "C_up is proportional to V (n = 10).",
            measured: format!(
                "C_up ∝ V^θ at n = {}: θ = {}",
                num(n10.unwrap_or(f64::NAN)),
                pm(&cup_v)
            ),
            criterion: "|θ − 1| ≤ 0.1",
            holds: within(&cup_v, 1.0, 0.1),
        });
        let dilute = Self::at(self.v, |r| v2(r) && r.layers <= 2.0 + 1e-9);
        let cup_dilute = fit(&dilute, |r| r.layers, Q::Cup);
        out.push(Claim {
            figure: "8",
            paper: "In the dilute limit (n < 2), C_up increases more slowly than n.",
            measured: format!(
                "C_up ∝ n^θ over n ≤ 2 at V = 2 m/s: θ = {}",
                pm(&cup_dilute)
            ),
            criterion: "θ < 1 by more than twice its error",
            holds: cup_dilute.map(|f| f.exponent + 2.0 * f.exponent_err < 1.0),
        });
        let imp = dense(self.v, 2.0, Q::Impulse);
        out.push(Claim {
            figure: "§4.2",
            paper: "Near the lid ⟨v_up⟩ ∝ v0/N, so the mean impulse per lid hit ΔI_up = P/C_up ∝ N^−1 (with C_up ∝ N V, P ∝ N^0 V).",
            measured: format!("ΔI_up ∝ n^θ over n ≥ 3 at V = 2 m/s: θ = {}", pm(&imp)),
            criterion: "|θ + 1| ≤ 0.15",
            holds: within(&imp, -1.0, 0.15),
        });
        // Phase-resolved claims.
        self.phase_claims(out);
    }

    fn phase_claims(&self, out: &mut Vec<Claim>) {
        let mut swings = Vec::new();
        let mut maxima = Vec::new();
        let mut curves = Vec::new();
        for r in self.prof {
            let Some(pd) = &r.phase_data else { continue };
            let ke = &pd.kinetic_vs_phase;
            let (mut lo, mut hi, mut at) = (f64::INFINITY, 0.0, 0.0);
            for (k, &e) in ke.iter().enumerate() {
                lo = lo.min(e);
                if e > hi {
                    hi = e;
                    at = pd.phase[k];
                }
            }
            swings.push((r.velocity, hi / lo));
            maxima.push((r.velocity, at));
            curves.push((
                r.velocity,
                ke.iter().map(|e| e / r.velocity).collect::<Vec<f64>>(),
            ));
        }
        if swings.is_empty() {
            return;
        }
        out.push(Claim {
            figure: "9",
            paper: "The kinetic energy varies by a factor of about six over a cycle for each V (n = 5).",
            measured: swings
                .iter()
                .map(|(v, s)| format!("V = {} m/s: max/min = {}", num(*v), num(*s)))
                .collect::<Vec<_>>()
                .join("; "),
            criterion: "between 4 and 8 for every V",
            holds: Some(swings.iter().all(|(_, s)| (4.0..=8.0).contains(s))),
        });
        out.push(Claim {
            figure: "9",
            paper: "The maximum occurs around φ ≈ 0.3, just after the piston has attained its maximum velocity (φ = 1/4).",
            measured: maxima
                .iter()
                .map(|(v, p)| format!("V = {} m/s: φ_max = {}", num(*v), num(*p)))
                .collect::<Vec<_>>()
                .join("; "),
            criterion: "0.25 ≤ φ_max ≤ 0.4 for every V",
            holds: Some(maxima.iter().all(|(_, p)| (0.25..=0.4).contains(p))),
        });
        // Collapse of E(φ)/V: rms over φ of the relative spread between the V curves.
        let m = curves.iter().map(|c| c.1.len()).min().unwrap_or(0);
        let mut s2 = 0.0;
        for k in 0..m {
            let vals: Vec<f64> = curves.iter().map(|c| c.1[k]).collect();
            let mean = vals.iter().sum::<f64>() / vals.len() as f64;
            let spread = vals.iter().fold(0.0f64, |a, v| a.max((v - mean).abs())) / mean;
            s2 += spread * spread;
        }
        let rms = (s2 / m.max(1) as f64).sqrt();
        let mean_ke: Vec<&PointResult> = self.prof.iter().collect();
        let t_v = fit(&mean_ke, |r| r.velocity, Q::T);
        out.push(Claim {
            figure: "9 inset",
            paper: "The curves lie on one another if rescaled with V: T(φ) = g(φ)·V.",
            measured: format!(
                "rms over φ of the largest relative deviation of E(φ)/V from the mean over V: {}; cycle-mean T ∝ V^θ with θ = {}",
                num(rms),
                pm(&t_v)
            ),
            criterion: "rms deviation ≤ 0.15 and |θ − 1| ≤ 0.15",
            holds: Some(rms <= 0.15 && within(&t_v, 1.0, 0.15) == Some(true)),
        });
        self.profile_claims(out);
        // Hydrodynamic share near the piston, V = 3.
        if let Some(r) = self
            .prof
            .iter()
            .max_by(|a, b| a.velocity.total_cmp(&b.velocity))
        {
            if let Some(pd) = &r.phase_data {
                let drive = crate::model::drive::Drive {
                    amplitude: 0.025,
                    frequency: r.frequency,
                };
                let mut shares = Vec::new();
                for p in &pd.profiles {
                    let (py, _) = drive.state(p.phase / r.frequency);
                    // "Near the piston": the strips from the piston upward until they hold 5%
                    // of the disks (at least two strips), i.e. the gas the piston acts on.
                    let total: f64 = p.density.iter().sum();
                    let (mut h, mut k, mut held, mut strips) = (0.0, 0.0, 0.0, 0);
                    for (j, &y) in p.y.iter().enumerate() {
                        if y + 1e-3 <= py {
                            continue;
                        }
                        if strips >= 2 && held >= 0.05 * total {
                            break;
                        }
                        h += p.hydrodynamic[j];
                        k += p.kinetic[j];
                        held += p.density[j];
                        strips += 1;
                    }
                    shares.push((p.phase, if k > 0.0 { h / k } else { f64::NAN }));
                }
                out.push(Claim {
                    figure: "11",
                    paper: "Near the piston, most of the energy is in the mean motion of the particles, even when the piston is descending (φ = 2/3).",
                    measured: format!(
                        "hydrodynamic / kinetic energy in the strips next to the piston that hold 5% of the disks, V = {} m/s: {}",
                        num(r.velocity),
                        shares
                            .iter()
                            .map(|(p, s)| format!("φ = {}: {}", num(*p), num(*s)))
                            .collect::<Vec<_>>()
                            .join("; ")
                    ),
                    criterion: "> 0.5 at every phase",
                    holds: Some(shares.iter().all(|(_, s)| *s > 0.5)),
                });
            }
        }
    }

    /// Claims of Sec. 4.3 about the height profiles (Fig. 10), the injection window, and the
    /// thermal cluster at the lid (Fig. 11).
    fn profile_claims(&self, out: &mut Vec<Claim>) {
        let mut prof: Vec<&PointResult> = self
            .prof
            .iter()
            .filter(|r| r.phase_data.is_some())
            .collect();
        prof.sort_by(|a, b| a.velocity.total_cmp(&b.velocity));
        if prof.is_empty() {
            return;
        }
        let a = 0.025;
        // φ = 0: energy against height resembles density (Pearson correlation of the profiles).
        let mut corr = Vec::new();
        // φ ≈ 0.3: peak height (above the piston's lowest position) and peak / cluster energy.
        let mut peaks = Vec::new();
        let mut lid_shares = Vec::new();
        let mut windows = Vec::new();
        for r in &prof {
            let pd = r.phase_data.as_ref().unwrap();
            for p in &pd.profiles {
                if p.phase.abs() < 1e-9 {
                    corr.push((r.velocity, pearson(&p.density, &p.kinetic)));
                }
                if (p.phase - 0.3).abs() < 0.05 {
                    let (k, &e) = p
                        .kinetic
                        .iter()
                        .enumerate()
                        .max_by(|x, y| x.1.total_cmp(y.1))
                        .unwrap_or((0, &0.0));
                    // The cluster: strips holding at least half the largest density.
                    let dmax = p.density.iter().cloned().fold(0.0, f64::max);
                    let cl: Vec<f64> = p
                        .density
                        .iter()
                        .zip(&p.kinetic)
                        .filter(|(d, _)| **d >= 0.5 * dmax)
                        .map(|(_, e)| *e)
                        .collect();
                    let cluster = cl.iter().sum::<f64>() / cl.len().max(1) as f64;
                    peaks.push((r.velocity, 1e3 * (p.y[k] + a), e / cluster));
                }
            }
            // Where the kinetic energy rises: the share of the cycle's total rise
            // (the sum of positive increments of E(φ)) that falls in 0.2 ≤ φ ≤ 0.4.
            let ke = &pd.kinetic_vs_phase;
            let m = ke.len();
            let (mut all, mut inside) = (0.0, 0.0);
            for k in 0..m {
                let d = ke[(k + 1) % m] - ke[k];
                if d > 0.0 {
                    all += d;
                    let mid = (pd.phase[k] + 0.5 / m as f64) % 1.0;
                    if (0.2..=0.4).contains(&mid) {
                        inside += d;
                    }
                }
            }
            windows.push((r.velocity, inside / all));
        }
        // Near the lid: the strips holding the densest half of the disks, at each phase, V = 3.
        if let Some(r) = prof.last() {
            for p in &r.phase_data.as_ref().unwrap().profiles {
                let total: f64 = p.density.iter().sum();
                let (mut h, mut k, mut held) = (0.0, 0.0, 0.0);
                for j in (0..p.y.len()).rev() {
                    if held >= 0.5 * total {
                        break;
                    }
                    h += p.hydrodynamic[j];
                    k += p.kinetic[j];
                    held += p.density[j];
                }
                lid_shares.push((p.phase, if k > 0.0 { h / k } else { f64::NAN }));
            }
        }
        let list = |v: &[(f64, f64)], unit: &str| {
            v.iter()
                .map(|(a, b)| format!("{unit} = {}: {}", num(*a), num(*b)))
                .collect::<Vec<_>>()
                .join("; ")
        };
        out.push(Claim {
            figure: "10",
            paper: "At φ = 0 the energy is very low and its distribution against height resembles that of the density.",
            measured: format!("correlation of energy and density profiles at φ = 0: {}", list(&corr, "V")),
            criterion: "correlation ≥ 0.8 for every V",
            holds: (!corr.is_empty()).then(|| corr.iter().all(|(_, c)| *c >= 0.8)),
        });
        out.push(Claim {
            figure: "10",
            paper: "Just past the piston's top speed (φ ≈ 0.3) there is a peak near y ≈ 22 mm, due to the energy just injected by the piston.",
            measured: format!(
                "height of the largest strip energy at φ = 0.3, above the piston's lowest position: {} mm",
                peaks.iter().map(|p| format!("V = {}: {}", num(p.0), num(p.1))).collect::<Vec<_>>().join("; ")
            ),
            criterion: "within 4 mm (two strips) of 22 mm for every V",
            holds: (!peaks.is_empty()).then(|| peaks.iter().all(|p| (p.1 - 22.0).abs() <= 4.0)),
        });
        out.push(Claim {
            figure: "10",
            paper: "This kinetic energy is ten times larger than the kinetic energy found in the cluster, in spite of the small density.",
            measured: format!(
                "peak strip energy / mean strip energy in the cluster (strips with at least half the largest density), φ = 0.3: {}",
                peaks.iter().map(|p| format!("V = {}: {}", num(p.0), num(p.2))).collect::<Vec<_>>().join("; ")
            ),
            criterion: "between 5 and 20 for every V",
            holds: (!peaks.is_empty()).then(|| peaks.iter().all(|p| (5.0..=20.0).contains(&p.2))),
        });
        out.push(Claim {
            figure: "9–10",
            paper: "Energy is injected for 0.2 ≤ φ ≤ 0.4, as the piston moves upward; by the time it moves upward again most of the energy has been dissipated.",
            measured: format!("share of the cycle's rise of E(φ) inside 0.2 ≤ φ ≤ 0.4: {}", list(&windows, "V")),
            criterion: "≥ 0.7 for every V",
            holds: (!windows.is_empty()).then(|| windows.iter().all(|(_, w)| *w >= 0.7)),
        });
        out.push(Claim {
            figure: "11",
            paper: "Near the fixed wall, where most of the particles are located, most of the energy is thermal.",
            measured: format!(
                "hydrodynamic / kinetic energy in the strips next to the lid that hold half the disks, V = {} m/s: {}",
                num(prof.last().map_or(f64::NAN, |r| r.velocity)),
                list(&lid_shares, "φ")
            ),
            criterion: "< 0.5 at every phase",
            holds: (!lid_shares.is_empty()).then(|| lid_shares.iter().all(|(_, s)| *s < 0.5)),
        });
    }

    fn figures(&self, dir: &Path, out: &mut Vec<(String, String)>) -> Result<(), String> {
        let mut put = |svg: String, stem: &str, caption: String| -> Result<(), String> {
            save(&svg, dir, stem).map_err(|e| e.to_string())?;
            out.push((stem.to_string(), caption));
            Ok(())
        };
        let family = |rows: &[PointResult],
                      group: &dyn Fn(&PointResult) -> f64,
                      glabel: &dyn Fn(f64) -> String,
                      x: &dyn Fn(&PointResult) -> f64,
                      q: Q|
         -> Vec<Series> {
            let groups = Self::values(rows, group);
            let ng = groups.len();
            groups
                .iter()
                .enumerate()
                .map(|(k, &g)| {
                    let mut pts: Vec<&PointResult> =
                        rows.iter().filter(|r| close(group(r), g)).collect();
                    pts.sort_by(|a, b| x(a).total_cmp(&x(b)));
                    Series {
                        label: glabel(g),
                        x: pts.iter().map(|r| x(r)).collect(),
                        y: pts.iter().map(|r| q.of(r)).collect(),
                        color: ramp(k, ng),
                        dashed: false,
                        markers: true,
                    }
                })
                .collect()
        };
        let by_v = |v: f64| format!("V = {} m/s", num(v));
        let by_gap = |g: f64| format!("h − h0 = {} cm", num(100.0 * g));
        let layers = |r: &PointResult| r.layers;
        let vel = |r: &PointResult| r.velocity;
        let gap = |r: &PointResult| r.gap;
        let inv_gap = |r: &PointResult| 1.0 / r.gap;
        let one = |rows: &[&PointResult], x: &dyn Fn(&PointResult) -> f64, q: Q, label: &str| {
            let mut pts = rows.to_vec();
            pts.sort_by(|a, b| x(a).total_cmp(&x(b)));
            vec![Series {
                label: label.into(),
                x: pts.iter().map(|r| x(r)).collect(),
                y: pts.iter().map(|r| q.of(r)).collect(),
                color: PALETTE[0].into(),
                dashed: false,
                markers: true,
            }]
        };
        let n10 = Self::nearest(self.v, 10.0);
        let at10: Vec<&PointResult> = self
            .v
            .iter()
            .filter(|r| n10.is_some_and(|n| close(r.layers, n)))
            .collect();
        let gn10 = Self::nearest(self.g, 10.0);
        let gat10: Vec<&PointResult> = self
            .g
            .iter()
            .filter(|r| gn10.is_some_and(|n| close(r.layers, n)))
            .collect();
        let n10s = num(n10.unwrap_or(f64::NAN));
        let plot = |title: String, xl: &str, yl: &str, series: Vec<Series>| {
            Plot {
                title,
                xlabel: xl.into(),
                ylabel: yl.into(),
                series,
                xrange: None,
            }
            .svg()
        };
        put(
            plot(
                "Pressure on the lid against n, r(v)".into(),
                "layers n",
                "P (N/m)",
                family(self.v, &vel, &by_v, &layers, Q::P),
            ),
            "fig05a_pressure_vs_n",
            "Fig. 5a: pressure on the lid against n for each V (r(v), h − h0 = 1.5 cm).".into(),
        )?;
        put(
            plot(
                format!("Pressure against V at n = {n10s}"),
                "V (m/s)",
                "P (N/m)",
                one(&at10, &vel, Q::P, "P"),
            ),
            "fig05a_inset_pressure_vs_v",
            format!("Fig. 5a inset: P against V at n = {n10s}."),
        )?;
        put(
            plot(
                "Pressure against n for each h − h0, V = 2 m/s".into(),
                "layers n",
                "P (N/m)",
                family(self.g, &gap, &by_gap, &layers, Q::P),
            ),
            "fig05b_pressure_vs_n_gaps",
            "Fig. 5b: pressure against n for each h − h0 (V = 2 m/s).".into(),
        )?;
        put(
            plot(
                format!(
                    "Pressure against 1/(h − h0) at n = {}",
                    num(gn10.unwrap_or(f64::NAN))
                ),
                "1/(h − h0) (1/m)",
                "P (N/m)",
                one(&gat10, &inv_gap, Q::P, "P"),
            ),
            "fig05b_inset_pressure_vs_inverse_gap",
            "Fig. 5b inset: P against 1/(h − h0).".into(),
        )?;
        for (rows, stem, title) in [
            (
                self.c,
                "fig06a_exponents_constant_r",
                "Exponents θ(n), constant r = 0.95",
            ),
            (
                self.v,
                "fig06b_exponents_velocity_r",
                "Exponents θ(n), r = r(v)",
            ),
        ] {
            let e = self.exponents(rows);
            let series = [Q::T, Q::Cup, Q::P]
                .iter()
                .enumerate()
                .map(|(k, q)| Series {
                    label: format!("θ of {}", q.name()),
                    x: e.iter().map(|x| x.0).collect(),
                    y: e.iter()
                        .map(|x| x.1[k].map_or(f64::NAN, |f| f.exponent))
                        .collect(),
                    color: PALETTE[k].into(),
                    dashed: false,
                    markers: true,
                })
                .collect();
            put(
                plot(
                    format!("{title} (fits over V = 1–3 m/s)"),
                    "layers n",
                    "exponent θ",
                    series,
                ),
                stem,
                format!(
                    "Fig. {}: {title}; T, C_up and P ∝ V^θ.",
                    &stem[3..6].trim_start_matches('0')
                ),
            )?;
        }
        put(
            plot(
                "Piston collision rate C_low against n, r(v)".into(),
                "layers n",
                "C_low (1/s)",
                family(self.v, &vel, &by_v, &layers, Q::Clow),
            ),
            "fig07a_clow_vs_n",
            "Fig. 7a: C_low against n for each V.".into(),
        )?;
        put(
            plot(
                format!("C_low against V at n = {n10s}"),
                "V (m/s)",
                "C_low (1/s)",
                one(&at10, &vel, Q::Clow, "C_low"),
            ),
            "fig07a_inset_clow_vs_v",
            format!("Fig. 7a inset: C_low against V at n = {n10s}."),
        )?;
        put(
            plot(
                "C_low against n for each h − h0, V = 2 m/s".into(),
                "layers n",
                "C_low (1/s)",
                family(self.g, &gap, &by_gap, &layers, Q::Clow),
            ),
            "fig07b_clow_vs_n_gaps",
            "Fig. 7b: C_low against n for each h − h0.".into(),
        )?;
        put(
            plot(
                "C_low against 1/(h − h0)".into(),
                "1/(h − h0) (1/m)",
                "C_low (1/s)",
                one(&gat10, &inv_gap, Q::Clow, "C_low"),
            ),
            "fig07b_inset_clow_vs_inverse_gap",
            "Fig. 7b inset: C_low against 1/(h − h0).".into(),
        )?;
        put(
            plot(
                "Lid collision rate C_up against n, r(v)".into(),
                "layers n",
                "C_up (1/s)",
                family(self.v, &vel, &by_v, &layers, Q::Cup),
            ),
            "fig08_cup_vs_n",
            "Fig. 8: C_up against n for each V.".into(),
        )?;
        put(
            plot(
                format!("C_up against V at n = {n10s}"),
                "V (m/s)",
                "C_up (1/s)",
                one(&at10, &vel, Q::Cup, "C_up"),
            ),
            "fig08_inset_cup_vs_v",
            format!("Fig. 8 inset: C_up against V at n = {n10s}."),
        )?;
        // Phase-resolved figures.
        let mut prof: Vec<&PointResult> = self
            .prof
            .iter()
            .filter(|r| r.phase_data.is_some())
            .collect();
        prof.sort_by(|a, b| a.velocity.total_cmp(&b.velocity));
        if prof.is_empty() {
            return Ok(());
        }
        let closed = |x: &[f64], y: &[f64]| {
            let mut x = x.to_vec();
            let mut y = y.to_vec();
            x.push(1.0);
            y.push(y[0]);
            (x, y)
        };
        let mut ke = Vec::new();
        let mut kv = Vec::new();
        for (k, r) in prof.iter().enumerate() {
            let pd = r.phase_data.as_ref().unwrap();
            let (x, y) = closed(&pd.phase, &pd.kinetic_vs_phase);
            kv.push(Series {
                label: by_v(r.velocity),
                x: x.clone(),
                y: y.iter().map(|e| e / r.velocity).collect(),
                color: PALETTE[k % PALETTE.len()].into(),
                dashed: false,
                markers: false,
            });
            ke.push(Series {
                label: by_v(r.velocity),
                x,
                y,
                color: PALETTE[k % PALETTE.len()].into(),
                dashed: false,
                markers: false,
            });
        }
        put(
            Plot {
                title: "Total kinetic energy against phase, n = 5".into(),
                xlabel: "drive phase φ (0: piston lowest, 1/2: highest)".into(),
                ylabel: "kinetic energy (J)".into(),
                series: ke,
                xrange: Some((0.0, 1.0)),
            }
            .svg(),
            "fig09_kinetic_vs_phase",
            "Fig. 9: total kinetic energy against drive phase, n = 5, V = 1, 2, 3 m/s.".into(),
        )?;
        put(
            Plot {
                title: "Kinetic energy divided by V, n = 5".into(),
                xlabel: "drive phase φ".into(),
                ylabel: "kinetic energy / V (J·s/m)".into(),
                series: kv,
                xrange: Some((0.0, 1.0)),
            }
            .svg(),
            "fig09_inset_kinetic_over_v",
            "Fig. 9 inset: the same curves divided by V.".into(),
        )?;
        let phases = prof[0].phase_data.as_ref().unwrap().profiles.len();
        for j in 0..phases {
            let mut series = Vec::new();
            let mut phase = 0.0;
            for (k, r) in prof.iter().enumerate() {
                let p = &r.phase_data.as_ref().unwrap().profiles[j];
                phase = p.phase;
                series.push(Series {
                    label: by_v(r.velocity),
                    x: p.y.iter().map(|y| 1e3 * (y + 0.025)).collect(),
                    y: p.kinetic.clone(),
                    color: PALETTE[k % PALETTE.len()].into(),
                    dashed: false,
                    markers: false,
                });
            }
            put(
                plot(
                    format!("Kinetic energy per 2 mm strip at φ = {}, n = 5", num(phase)),
                    "height above the piston's lowest position (mm)",
                    "kinetic energy per strip (J)",
                    series,
                ),
                &format!("fig10_energy_vs_height_phase{}", j + 1),
                format!(
                    "Fig. 10: kinetic energy against height at φ = {}, V = 1, 2, 3 m/s.",
                    num(phase)
                ),
            )?;
        }
        let top = prof.last().unwrap();
        let mut split = Vec::new();
        for (k, p) in top.phase_data.as_ref().unwrap().profiles.iter().enumerate() {
            let y: Vec<f64> = p.y.iter().map(|y| 1e3 * (y + 0.025)).collect();
            split.push(Series {
                label: format!("hydrodynamic, φ = {}", num(p.phase)),
                x: y.clone(),
                y: p.hydrodynamic.clone(),
                color: PALETTE[k].into(),
                dashed: false,
                markers: false,
            });
            split.push(Series {
                label: format!("thermal, φ = {}", num(p.phase)),
                x: y,
                y: p.thermal.clone(),
                color: PALETTE[k].into(),
                dashed: true,
                markers: false,
            });
        }
        put(
            plot(
                format!(
                    "Hydrodynamic (solid) and thermal (dashed) energy, V = {} m/s, n = 5",
                    num(top.velocity)
                ),
                "height above the piston's lowest position (mm)",
                "energy per strip (J)",
                split,
            ),
            "fig11_hydrodynamic_thermal",
            format!(
                "Fig. 11: hydrodynamic and thermal kinetic energy against height, V = {} m/s.",
                num(top.velocity)
            ),
        )?;
        Ok(())
    }
}

/// Colours from blue to orange for a family of curves.
fn ramp(k: usize, n: usize) -> String {
    let t = if n > 1 {
        k as f64 / (n - 1) as f64
    } else {
        0.0
    };
    let (a, b) = ((0.0, 0.447, 0.698), (0.835, 0.369, 0.0));
    let c = |x: f64, y: f64| ((x + (y - x) * t) * 255.0).round() as u8;
    format!("#{:02x}{:02x}{:02x}", c(a.0, b.0), c(a.1, b.1), c(a.2, b.2))
}

/// Fig. 4 (snapshots at the piston's lowest point, n ≈ 1, 5, 10 at V = 2 m/s) and its claim
/// (a gas at n = 1, a dense cluster against the lid at n = 5 and 10), measured as the area
/// fraction of disks whose centres lie within 4 mm of the lid, averaged over the recorded
/// snapshots after the transient (all at phase 0).
fn snapshot_figures(
    sw: &Sweep,
    rows: &[PointResult],
    dir: &Path,
    figures: &mut Vec<(String, String)>,
    claims: &mut Vec<Claim>,
) -> Result<(), String> {
    let mut fractions = Vec::new();
    for target in [1.0, 5.0, 10.0] {
        let Some(n) = Ctx::nearest(rows, target) else {
            continue;
        };
        let Some(r) = rows
            .iter()
            .find(|r| close(r.layers, n) && close(r.velocity, 2.0))
        else {
            continue;
        };
        let Some(p) = sw.points.iter().find(|p| p.index == r.index) else {
            continue;
        };
        let path = sw.point_dir(p).join(&r.recording.file);
        let mut reader = Reader::open(&path).map_err(|e| e.to_string())?;
        let (lid, skip) = match p.scene.walls {
            crate::model::scene::Walls::Vibrated { lid, .. } => (lid, p.scene.skip),
            _ => continue,
        };
        let d = p.scene.diameter;
        let mut last = None;
        let (mut sum, mut count) = (0.0, 0u64);
        while let Some(item) = reader.next_item() {
            if let Ok(Item::Snapshot(s)) = item {
                if s.time >= skip {
                    let near = s.y.iter().filter(|&&y| y > lid - 4e-3).count();
                    sum +=
                        near as f64 * std::f64::consts::PI * d * d / 4.0 / (p.scene.width * 4e-3);
                    count += 1;
                }
                last = Some(s);
            }
        }
        let Some(s) = last else { continue };
        let stem = format!("fig04_snapshot_n{}", num(n));
        let svg = snapshot_svg(
            &format!(
                "n = {}, V = 2 m/s, piston at its lowest point (t = {:.3} s)",
                num(n),
                s.time
            ),
            p.scene.width,
            lid,
            s.piston_y,
            0.025,
            d,
            &s.x,
            &s.y,
        );
        save(&svg, dir, &stem).map_err(|e| e.to_string())?;
        figures.push((
            stem,
            format!(
                "Fig. 4: snapshot at the piston's lowest point, n = {}.",
                num(n)
            ),
        ));
        fractions.push((
            n,
            if count > 0 {
                sum / count as f64
            } else {
                f64::NAN
            },
        ));
    }
    if !fractions.is_empty() {
        claims.insert(
            0,
            Claim {
                figure: "4",
                paper: "At n = 1 the particles are well separated (a granular gas); at n = 5 and 10 a dense cluster forms against the stationary wall, and thickens as particles are added.",
                measured: format!(
                    "area fraction within 4 mm of the lid, phase 0, V = 2 m/s: {}",
                    fractions
                        .iter()
                        .map(|(n, f)| format!("n = {}: {}", num(*n), num(*f)))
                        .collect::<Vec<_>>()
                        .join("; ")
                ),
                // A hard-disk fluid at area fraction 0.2 is dilute (Henderson Z = 1.6), at 0.4
                // dense (Z = 2.8, collisions dominate transport).
                criterion: "< 0.2 (a gas) at n ≈ 1 and > 0.4 (dense) at n ≈ 5 and 10",
                holds: Some(fractions.iter().all(|(n, f)| if *n < 3.0 { *f < 0.2 } else { *f > 0.4 })),
            },
        );
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn markdown(
    opts: &Options,
    tables: &[(&'static str, Sweep, Vec<PointResult>)],
    claims: &[Claim],
    figures: &[(String, String)],
    points: usize,
    ran_now: usize,
    collisions: u64,
    simulation_seconds: f64,
    wall_seconds: f64,
) -> String {
    let p = &opts.protocol;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# McNamara & Falcon, reproduced with vibrobox ({} protocol)\n",
        p.name
    );
    let _ = writeln!(
        s,
        "Made by `{}` (vibrobox {}, git {}). Every number below is measured from the recordings in `sweeps/`; the sweep files there rerun any part with `vibrobox sweep`.\n",
        opts.command,
        env!("CARGO_PKG_VERSION"),
        option_env!("VIBROBOX_GIT_REV").unwrap_or("unknown"),
    );
    let _ = writeln!(s, "## Protocol\n");
    let _ = writeln!(s, "| | this run | the paper |\n|---|---|---|");
    let _ = writeln!(
        s,
        "| cycles per point | {} (first {} skipped) | 6400 |",
        num(p.cycles),
        num(p.skip_cycles.min(0.25 * p.cycles).round())
    );
    let _ = writeln!(
        s,
        "| layers n | {} | about 0.25 to 12 |",
        nums(&p.layers, 1.0)
    );
    let _ = writeln!(
        s,
        "| V (m/s), Figs. 5, 7, 8 | {} | 0.8 to 3, steps of 0.2 |",
        nums(&p.velocities, 1.0)
    );
    let _ = writeln!(
        s,
        "| V (m/s), exponent fits | {} | eleven, 1 to 3 |",
        nums(&p.fit_velocities, 1.0)
    );
    let _ = writeln!(
        s,
        "| h − h0 (cm) | {} at n = {} | 0.5 to 5, steps of 0.5 |",
        nums(&p.gaps, 100.0),
        nums(&p.gap_layers, 1.0)
    );
    let _ = writeln!(s, "| phase-resolved runs | n = 5, V = 1, 2, 3 m/s, {} cycles, every collision recorded | 100 cycles |", num(p.profile_cycles));
    let _ = writeln!(
        s,
        "\n{points} runs, {:.3e} collisions simulated; the points' simulations took {:.0} s of worker time (each point's wall time, summed), and this invocation {:.0} s of wall time on {} worker(s) ({}), running {ran_now} of the {points} points (the others were complete from an earlier invocation and were reused, not rerun).\n",
        collisions as f64,
        simulation_seconds,
        wall_seconds,
        opts.jobs,
        machine()
    );
    let _ = writeln!(s, "## Claims\n");
    let _ = writeln!(s, "Each claim of the paper's text, what was measured (± one standard error: block averages over cycles for the quantities, least squares for the exponents), the criterion used, and whether it holds. A claim that does not hold is a finding, reported as measured.\n");
    let _ = writeln!(
        s,
        "| Fig. | the paper says | measured | criterion | holds |\n|---|---|---|---|---|"
    );
    for c in claims {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |",
            cell(c.figure),
            cell(c.paper),
            cell(&c.measured),
            cell(c.criterion),
            match c.holds {
                Some(true) => "**yes**",
                Some(false) => "**no**",
                None => "not judged (no data)",
            }
        );
    }
    let held = claims.iter().filter(|c| c.holds == Some(true)).count();
    let _ = writeln!(
        s,
        "\n{held} of {} claims hold by their criterion.\n",
        claims.len()
    );
    let _ = writeln!(s, "{}", DEFINITIONS);
    let _ = writeln!(s, "## Figures\n");
    for (stem, caption) in figures {
        let _ = writeln!(s, "{caption}\n\n![{stem}](figures/{stem}.png)\n");
    }
    let _ = writeln!(s, "## Tables\n");
    for (name, sw, rows) in tables {
        let _ = writeln!(
            s,
            "- `{name}`: {} points, `{}` (sweep file `sweeps/{name}.toml`)",
            rows.len(),
            sw.out
                .join("results.csv")
                .strip_prefix(&opts.out)
                .unwrap_or(&sw.out)
                .display()
        );
    }
    s
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{cores} cores, {cpu}")
}

/// How the report measures what the paper describes in words.
const DEFINITIONS: &str = "## How the claims are measured

- **Quantities** (per point): P is the momentum the lid receives per unit time and length; C_up and C_low the lid and piston collision rates; T the mean kinetic energy per disk, sampled 20 times per cycle; ΔI_up = P·L/C_up. The first three sweeps record snapshots and per-cycle statistics only and take these from the `/stats` channel (equal to the full replay to 1e-9); the phase-resolved sweep records every collision and replays it exactly.
- **Exponents** θ are least-squares slopes of log X against log p over the points named, with the slope's standard error from the residuals; \"n ≥ 3\" fits use every layer count from 3 up.
- **Fig. 4**: the mean area fraction of disks whose centres lie within 4 mm (two diameters) of the lid, over the snapshots after the transient (all at phase 0, the piston's lowest point). A hard-disk fluid at area fraction 0.2 is dilute (Henderson's Z = 1.6) and at 0.4 dense (Z = 2.8).
- **Figs. 9–11**: kinetic energy at 50 phases per cycle from the exact state at those instants; strips of 2 mm, each disk's energy split between strips by the area of the disk in each. The hydrodynamic energy of a strip is ½·|Σ w·m·v|²/Σ w·m at each instant (the strip's mean velocity, as the paper's caption says: \"averaging the velocities of all particles found in each strip\"), then averaged over cycles; thermal = kinetic − hydrodynamic. \"Near the piston\" is the strips from the piston upward that together hold 5% of the disks (at least two strips).
- **Criteria** are fixed in the code (`src/reproduce.rs`), not tuned to the data; each is stated beside its claim.
";

/// Pearson correlation of two equally long series.
fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n < 2 {
        return f64::NAN;
    }
    let ma = a[..n].iter().sum::<f64>() / n as f64;
    let mb = b[..n].iter().sum::<f64>() / n as f64;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for k in 0..n {
        let (x, y) = (a[k] - ma, b[k] - mb);
        sab += x * y;
        saa += x * x;
        sbb += y * y;
    }
    sab / (saa * sbb).sqrt()
}

/// A Markdown table cell: `|` escaped.
fn cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// Numbers as a comma-separated list, each multiplied by `scale`.
fn nums(v: &[f64], scale: f64) -> String {
    v.iter()
        .map(|x| num(scale * x))
        .collect::<Vec<_>>()
        .join(", ")
}
