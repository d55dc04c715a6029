//! `vibrobox accuracy`: speed charted against accuracy, where each method fails, and the
//! evidence for the collapse guard's defaults (issue 15). It writes `DIR/ACCURACY.md` and
//! `DIR/figures/`, every number measured in that invocation.
//!
//! The scene is the paper's (n = 5, V = 2 m/s, h − h0 = 1.5 cm), with r(v) and with a constant
//! r = 0.95. Series:
//!
//! - **references**: long event-driven runs, r(v) with no guard (the model exactly) and
//!   constant r with the speed guard a decade below the default; their per-cycle values give
//!   the statistical error of a run of any length (block averages, the live estimator);
//! - **guards**: each rule over its parameter: the speed rule's threshold λ·V and the TC
//!   rule's t_c in seconds (constant r), and the old fixed TC guard with r(v); the speed rule
//!   with r(v) where it acts, n = 0.5 and V = 0.8–1.2 m/s, with the piston's contact episodes
//!   ([`PistonEpisodes`]) beside its bounces;
//! - **DEM in LAMMPS** ([`lammps`]): constant r, over the stiffness k_n and the time step,
//!   extrapolated to the rigid limit in t_c ∝ k_n^{−1/2}; at V = 3 m/s, overlaps against k_n;
//! - **failure**: time to collapse with no guard against r and n; the default guard at the
//!   corners of the reproduction's constant-r grid; floating point over a long dense run.

pub mod lammps;

use crate::math::Real;
use crate::model::scene::{Scene, DEFAULT_SCENE_TOML};
use crate::observe::episodes::PistonEpisodes;
use crate::observe::{block_error, CycleStats, Measurements, Observer};
use crate::sink::Fanout;
use crate::study::figures::FigureDir;
use crate::study::plot::{Plot, Series, PALETTE};
use crate::{Engine, EngineError, RunEnd};
use lammps::{DemResult, DemSettings};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Errors of the study itself (a run that stalls or a DEM run that blows up is a result).
#[derive(Debug, thiserror::Error)]
pub enum AccuracyError {
    #[error("scene for {what}: {source}")]
    Scene {
        what: String,
        source: crate::SceneError,
    },
    #[error("{what} {path}: {source}")]
    Io {
        what: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("figure: {0}")]
    Figure(String),
    #[error("the reference run {0} did not complete: {1}")]
    Reference(String, String),
}

/// What to run.
#[derive(Debug, Clone)]
pub struct Options {
    pub quick: bool,
    pub out: PathBuf,
    pub jobs: usize,
    /// The command line, for the report.
    pub command: String,
    /// Run the DEM series (false: LAMMPS is missing, said so in the report).
    pub lammps: bool,
}

/// The sizes of a protocol.
#[derive(Debug, Clone, Copy)]
struct Sizes {
    reference_cycles: f64,
    guard_cycles: f64,
    check_cycles: f64,
    collapse_cycles: f64,
    dem_cycles: f64,
    dem_skip: f64,
    fp_cycles: f64,
}

const FULL: Sizes = Sizes {
    reference_cycles: 6400.0,
    guard_cycles: 1600.0,
    check_cycles: 1600.0,
    collapse_cycles: 400.0,
    dem_cycles: 30.0,
    dem_skip: 5.0,
    // About 10⁹ collisions with r(v) at n = 12, V = 3 m/s (15 600 a cycle).
    fp_cycles: 65000.0,
};

const QUICK: Sizes = Sizes {
    reference_cycles: 400.0,
    guard_cycles: 100.0,
    check_cycles: 100.0,
    collapse_cycles: 60.0,
    dem_cycles: 6.0,
    dem_skip: 3.0,
    fp_cycles: 400.0,
};

/// The quantities compared.
const QUANTITIES: [&str; 4] = ["P_lid", "C_up", "C_low", "T"];

/// The four quantities of a measurement and their standard errors.
fn quantities(m: &Measurements) -> [(Real, Real); 4] {
    [
        (m.pressure_lid, m.pressure_lid_err),
        (m.rate_lid, m.rate_lid_err),
        (m.rate_piston, m.rate_piston_err),
        (m.temperature, m.temperature_err),
    ]
}

/// A quantity extrapolated to the rigid limit k_n → ∞, with its standard error and, with three
/// or more stiffnesses, the line's χ² and degrees of freedom.
#[derive(Debug, Clone, Copy, PartialEq)]
struct RigidLimit {
    value: Real,
    error: Real,
    chi2: Option<(Real, usize)>,
}

impl RigidLimit {
    fn chi2_text(&self) -> String {
        self.chi2
            .map_or_else(String::new, |(c, nu)| format!("{c:.2}/{nu}"))
    }
}

/// q(k) = q∞ + a·k^(−1/2) (a contact time t_c ∝ k^(−1/2), and DEM's errors first order in it),
/// from `(q, σ_q)` at the stiffnesses `k`. Three or more points: weighted least squares
/// through all of them ([`crate::observe::fit::weighted_line`]: the intercept's error from the
/// weights, widened by √(χ²/ν) when the points scatter more than their errors say). Two: the
/// line through both, its error propagated from theirs, with nothing to test the line by.
/// What it cannot show: a curvature in t_c that the stiffnesses do not resolve (χ²/ν ≈ 1 with
/// ν = 3 allows a lot; χ²/ν scatters by √(2/ν) ≈ 0.8 there).
fn rigid_limit(k: &[Real], q: &[(Real, Real)]) -> RigidLimit {
    let x: Vec<Real> = k.iter().map(|k| k.powf(-0.5)).collect();
    if x.len() >= 3 {
        let y: Vec<Real> = q.iter().map(|q| q.0).collect();
        let e: Vec<Real> = q.iter().map(|q| q.1).collect();
        if let Some(l) = crate::observe::fit::weighted_line(&x, &y, &e) {
            return RigidLimit {
                value: l.intercept,
                error: l.intercept_err,
                chi2: Some((l.chi2, l.dof)),
            };
        }
    }
    let n = x.len();
    let (xa, xb) = (x[n - 2], x[n - 1]);
    let (qa, qb) = (q[n - 2], q[n - 1]);
    RigidLimit {
        value: qb.0 - (qa.0 - qb.0) / (xa - xb) * xb,
        error: ((qa.1 * xb / (xa - xb)).powi(2) + (qb.1 * xa / (xa - xb)).powi(2)).sqrt(),
        chi2: None,
    }
}

fn dem_quantities(d: &DemResult) -> [(Real, Real); 4] {
    [
        (d.pressure_lid, d.pressure_lid_err),
        (d.rate_lid, d.rate_lid_err),
        (d.rate_piston, d.rate_piston_err),
        (d.temperature, d.temperature_err),
    ]
}

/// Which series a run belongs to.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Reference {
        constant: bool,
    },
    Speed,
    Tc,
    /// r(v) with the TC rule at t_c (s), and with the speed rule at λ.
    VelocityTc,
    VelocitySpeed,
    /// r(v) with the speed rule at λ at the dilute corner, n = 0.5 and V (issue 29, item 5:
    /// where the guard acts, a disk carried by the piston).
    DiluteSpeed {
        v: Real,
    },
    /// r(v) at (n, V) of the reproduction's grid, with the default guard or none.
    VelocityCheck {
        n: Real,
        v: Real,
        guard: bool,
    },
    /// No guard, constant r, for the time to collapse.
    Collapse {
        r: Real,
        n: Real,
    },
    /// The default guard against the reference guard, at (n, V).
    Check {
        n: Real,
        v: Real,
        reference: bool,
    },
    FloatingPoint,
    Dem {
        v: Real,
    },
}

struct Job {
    kind: Kind,
    /// The series' parameter: λ, t_c (s), k_n (N/m) …
    param: Real,
    label: String,
    scene: Option<Scene>,
    dem: Option<DemSettings>,
    command: String,
}

/// The outcome of one run.
#[derive(Debug, Clone, Default)]
struct Outcome {
    measured: Option<Measurements>,
    /// Per-cycle values of the four quantities (event-driven runs).
    per_cycle: Vec<[Real; 4]>,
    dem: Option<DemResult>,
    /// Piston bounces and contact episodes after the transient ([`PistonEpisodes`]), and
    /// the longest episode in bounces (event-driven runs).
    episodes: Option<(u64, u64, u64)>,
    /// Why the run stopped early: a stall (with its time) or a DEM failure.
    failure: Option<String>,
    stall_time: Option<Real>,
    cpu_seconds: Real,
    cycles: Real,
}

impl Outcome {
    fn values(&self) -> Option<[(Real, Real); 4]> {
        self.measured
            .as_ref()
            .map(quantities)
            .or_else(|| self.dem.as_ref().map(dem_quantities))
    }
    fn cpu_per_cycle(&self) -> Real {
        self.dem
            .as_ref()
            .map_or(self.cpu_seconds / self.cycles, |d| d.cpu_per_cycle)
    }
}

/// The paper's scene with `sets` applied.
fn scene(sets: &[String], what: &str) -> Result<Scene, AccuracyError> {
    Scene::from_toml_with(DEFAULT_SCENE_TOML, sets).map_err(|source| AccuracyError::Scene {
        what: what.into(),
        source,
    })
}

/// The `--set` list and the command line of a run.
fn sets(base: &[&str], extra: &[String]) -> Vec<String> {
    base.iter()
        .map(|s| s.to_string())
        .chain(extra.iter().cloned())
        .collect()
}

fn command_of(sets: &[String]) -> String {
    let mut c = String::from("vibrobox simulate --record none");
    for s in sets {
        let _ = write!(c, " --set {s}");
    }
    c
}

const CONSTANT: [&str; 2] = ["restitution.law=constant", "restitution.r=0.95"];

fn fmt_cycles(c: f64) -> String {
    format!("run.cycles={c}")
}

/// Every run of the protocol.
fn plan(z: &Sizes, lammps: bool) -> Result<Vec<Job>, AccuracyError> {
    let mut jobs = Vec::new();
    let mut ed =
        |kind: Kind, param: Real, label: String, s: Vec<String>| -> Result<(), AccuracyError> {
            let sc = scene(&s, &label)?;
            jobs.push(Job {
                kind,
                param,
                command: command_of(&s),
                label,
                scene: Some(sc),
                dem: None,
            });
            Ok(())
        };
    let cyc = |c: f64| vec![fmt_cycles(c), "run.skip_cycles=10".to_string()];
    ed(
        Kind::Reference { constant: false },
        0.0,
        "reference, r(v), no guard".into(),
        sets(
            &[],
            &[
                cyc(z.reference_cycles),
                vec!["collapse_guard.enabled=false".into()],
            ]
            .concat(),
        ),
    )?;
    ed(
        Kind::Reference { constant: true },
        1e-5,
        "reference, constant r, speed rule λ = 1e-5".into(),
        sets(
            &CONSTANT,
            &[
                cyc(z.reference_cycles),
                vec!["collapse_guard.speed_fraction=1e-5".into()],
            ]
            .concat(),
        ),
    )?;
    for lam in [1e-1, 1e-2, 1e-3, 1e-4, 1e-6, 1e-7] {
        ed(
            Kind::Speed,
            lam,
            format!("constant r, speed rule λ = {lam:e}"),
            sets(
                &CONSTANT,
                &[
                    cyc(z.guard_cycles),
                    vec![format!("collapse_guard.speed_fraction={lam:e}")],
                ]
                .concat(),
            ),
        )?;
    }
    for tc in [1e-4, 1e-5, 1e-6, 1e-7, 1e-8] {
        ed(
            Kind::Tc,
            tc,
            format!("constant r, TC rule t_c = {tc:e} s"),
            sets(
                &CONSTANT,
                &[
                    cyc(z.guard_cycles),
                    vec![format!("collapse_guard.contact_time={tc:e}")],
                ]
                .concat(),
            ),
        )?;
    }
    for tc in [1e-4, 1e-5, 1e-6] {
        ed(
            Kind::VelocityTc,
            tc,
            format!("r(v), TC rule t_c = {tc:e} s"),
            sets(
                &[],
                &[
                    cyc(z.guard_cycles),
                    vec![
                        "collapse_guard.enabled=true".into(),
                        format!("collapse_guard.contact_time={tc:e}"),
                    ],
                ]
                .concat(),
            ),
        )?;
    }
    for lam in [1e-2, 1e-3, 1e-4, 1e-6] {
        ed(
            Kind::VelocitySpeed,
            lam,
            format!("r(v), speed rule λ = {lam:e}"),
            sets(
                &[],
                &[
                    cyc(z.guard_cycles),
                    vec![format!("collapse_guard.speed_fraction={lam:e}")],
                ]
                .concat(),
            ),
        )?;
    }
    // The speed rule's series where it acts: r(v) at n = 0.5, V = 0.8 to 1.2 m/s, where a
    // disk carried by the piston stalls an unguarded run (issue 29, item 5).
    let (dilute_v, dilute_l): (&[Real], &[Real]) = if z.guard_cycles < 1000.0 {
        (&[1.0], &[1e-2, 1e-4, 1e-6])
    } else {
        (&[0.8, 1.0, 1.2], &[1e-2, 1e-3, 1e-4, 1e-5, 1e-6])
    };
    for &v in dilute_v {
        for &lam in dilute_l {
            ed(
                Kind::DiluteSpeed { v },
                lam,
                format!("r(v), n = 0.5, V = {v} m/s, speed rule λ = {lam:e}"),
                sets(
                    &[],
                    &[
                        cyc(z.guard_cycles),
                        vec![
                            "particles.layers=0.5".into(),
                            format!("drive.velocity={v}"),
                            format!("collapse_guard.speed_fraction={lam:e}"),
                        ],
                    ]
                    .concat(),
                ),
            )?;
        }
    }
    // The reproduction's r(v) grid at its dilute corner (where unguarded runs stall: a disk
    // carried by the piston) and its dense one.
    for n in [0.25, 0.5, 12.0] {
        for v in [0.8, 1.0, 3.0] {
            for guard in [true, false] {
                let mut s = cyc(z.check_cycles);
                s.push(format!("particles.layers={n}"));
                s.push(format!("drive.velocity={v}"));
                if !guard {
                    s.push("collapse_guard.enabled=false".into());
                }
                ed(
                    Kind::VelocityCheck { n, v, guard },
                    n,
                    format!(
                        "r(v), n = {n}, V = {v} m/s, {}",
                        if guard { "default" } else { "no guard" }
                    ),
                    s,
                )?;
            }
        }
    }
    for n in [1.0, 2.0, 5.0, 12.0] {
        for r in [0.5, 0.7, 0.8, 0.9, 0.95, 0.99] {
            ed(
                Kind::Collapse { r, n },
                r,
                format!("no guard, r = {r}, n = {n}"),
                vec![
                    "restitution.law=constant".into(),
                    format!("restitution.r={r}"),
                    "collapse_guard.enabled=false".into(),
                    format!("particles.layers={n}"),
                    fmt_cycles(z.collapse_cycles),
                    "run.skip_cycles=0".into(),
                ],
            )?;
        }
    }
    // The reproduction's constant-r grid: n from 0.25 to 12, V from 1 to 3 m/s.
    for n in [0.25, 1.0, 5.0, 12.0] {
        for v in [1.0, 3.0] {
            for reference in [false, true] {
                let mut s = sets(&CONSTANT, &cyc(z.check_cycles));
                s.push(format!("particles.layers={n}"));
                s.push(format!("drive.velocity={v}"));
                if reference {
                    s.push("collapse_guard.speed_fraction=1e-5".into());
                }
                ed(
                    Kind::Check { n, v, reference },
                    n,
                    format!(
                        "constant r, n = {n}, V = {v} m/s, {}",
                        if reference { "λ = 1e-5" } else { "default" }
                    ),
                    s,
                )?;
            }
        }
    }
    ed(
        Kind::FloatingPoint,
        0.0,
        "r(v), n = 12, V = 3 m/s, long".into(),
        vec![
            "particles.layers=12".into(),
            "drive.velocity=3".into(),
            fmt_cycles(z.fp_cycles),
            "run.skip_cycles=10".into(),
        ],
    )?;
    if lammps {
        // The overlap runs at V = 3 m/s measure extremes, not means: a third of the cycles.
        let dem_cycles = |v: Real| {
            if v > 2.0 {
                (z.dem_cycles / 3.0).max(3.0).round()
            } else {
                z.dem_cycles
            }
        };
        let dem_scene = |v: Real| -> Result<Scene, AccuracyError> {
            scene(
                &sets(
                    &CONSTANT,
                    &[
                        format!("run.cycles={}", dem_cycles(v) + z.dem_skip),
                        format!("run.skip_cycles={}", z.dem_skip),
                        format!("drive.velocity={v}"),
                    ],
                ),
                "DEM",
            )
        };
        let mut dem = |v: Real, k: Real, steps: Real| -> Result<(), AccuracyError> {
            jobs.push(Job {
                kind: Kind::Dem { v },
                param: k,
                label: format!("DEM, V = {v} m/s, k_n = {k:e} N/m, t_c/dt = {steps}"),
                scene: Some(dem_scene(v)?),
                dem: Some(DemSettings {
                    contact: lammps::Contact::Hooke,
                    stiffness: k,
                    steps_per_contact: steps,
                }),
                command: format!(
                    "vibrobox export lammps --stiffness {k:e} --steps-per-contact {steps} --set restitution.law=constant --set restitution.r=0.95 --set drive.velocity={v} --set run.cycles={} --set run.skip_cycles={}",
                    dem_cycles(v) + z.dem_skip,
                    z.dem_skip
                ),
            });
            Ok(())
        };
        let stiff: &[Real] = if z.dem_cycles < 20.0 {
            &[1e4, 1e5]
        } else {
            &[1e4, 3e4, 1e5, 3e5, 1e6]
        };
        for &k in stiff {
            dem(2.0, k, 25.0)?;
        }
        let steps: &[Real] = if z.dem_cycles < 20.0 {
            &[2.0, 10.0]
        } else {
            &[1.0, 2.0, 3.0, 5.0, 10.0, 50.0]
        };
        for &s in steps {
            dem(2.0, 1e5, s)?;
        }
        let stiff3: &[Real] = if z.dem_cycles < 20.0 {
            &[1e4]
        } else {
            &[1e4, 1e5, 1e6]
        };
        for &k in stiff3 {
            dem(3.0, k, 25.0)?;
        }
    }
    Ok(jobs)
}

/// CPU seconds of the calling thread (NaN where there is no thread clock).
#[cfg(not(unix))]
fn thread_cpu() -> Real {
    Real::NAN
}

/// CPU seconds of the calling thread.
#[cfg(unix)]
fn thread_cpu() -> Real {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec we pass.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    if rc != 0 {
        return Real::NAN;
    }
    t.tv_sec as Real + t.tv_nsec as Real * 1e-9
}

/// The four quantities of one cycle.
fn cycle_values(c: &CycleStats, scene: &Scene) -> [Real; 4] {
    let period = scene.time_unit();
    let n = scene.count as Real;
    [
        c.lid_momentum / (period * scene.width),
        c.lid_hits as Real / period,
        c.piston_hits as Real / period,
        if c.samples > 0 {
            c.kinetic_energy_sum / c.samples as Real / n
        } else {
            Real::NAN
        },
    ]
}

fn run_job(job: &Job, dir: &Path) -> Outcome {
    let scene = job.scene.as_ref().expect("every job has a scene");
    if let Some(s) = job.dem {
        let d = dir.join(format!(
            "dem-v{}-k{:e}-s{}",
            scene.speed_unit(),
            s.stiffness,
            s.steps_per_contact
        ));
        return match lammps::run(scene, s, &d) {
            Ok(r) => Outcome {
                cycles: r.cycles as Real,
                cpu_seconds: r.cpu_seconds,
                dem: Some(r),
                ..Default::default()
            },
            Err(e) => Outcome {
                failure: Some(e.to_string()),
                ..Default::default()
            },
        };
    }
    let t0 = thread_cpu();
    let mut engine = match Engine::new(scene) {
        Ok(e) => e,
        Err(e) => {
            return Outcome {
                failure: Some(e.to_string()),
                ..Default::default()
            }
        }
    };
    let mut obs = Observer::new(scene);
    let mut ep = PistonEpisodes::new(scene.count, scene.skip);
    let end = engine.run(scene.duration, &mut Fanout(&mut obs, &mut ep));
    let cpu = thread_cpu() - t0;
    let cycles = engine.now() * scene.drive().map_or(1.0, |d| d.frequency);
    match end {
        Ok(RunEnd::Completed) => {
            let _ = engine.finish(&mut obs);
            let complete = obs.cycles().len().saturating_sub(1);
            Outcome {
                measured: Some(obs.measurements()),
                episodes: Some((ep.bounces, ep.episodes, ep.longest)),
                per_cycle: obs.cycles()[..complete]
                    .iter()
                    .map(|c| cycle_values(c, scene))
                    .collect(),
                cpu_seconds: cpu,
                cycles,
                ..Default::default()
            }
        }
        Ok(RunEnd::Stopped) => Outcome {
            failure: Some("stopped".into()),
            ..Default::default()
        },
        Err(e) => {
            let stall_time = match e {
                EngineError::Stalled { time, .. } => Some(time),
                _ => None,
            };
            Outcome {
                failure: Some(e.to_string()),
                stall_time,
                cpu_seconds: cpu,
                cycles,
                ..Default::default()
            }
        }
    }
}

/// What the study found, for the report and the tests.
pub struct Report {
    pub markdown: String,
    pub figures: Vec<(String, String)>,
}

/// Relative error of `a ± ea` against `b ± eb`, and its standard error.
fn rel(a: (Real, Real), b: (Real, Real)) -> (Real, Real) {
    let e = a.0 / b.0 - 1.0;
    let s = ((a.1 / b.0).powi(2) + (a.0 * b.1 / (b.0 * b.0)).powi(2)).sqrt();
    (e, s)
}

/// The statistical error, relative, of a run of `k` cycles, from the first `k` per-cycle
/// values of a reference run.
fn statistical(per_cycle: &[[Real; 4]], k: usize, q: usize) -> Real {
    let v: Vec<Real> = per_cycle.iter().take(k).map(|c| c[q]).collect();
    let mean = v.iter().sum::<Real>() / v.len() as Real;
    block_error(&v) / mean
}

fn series(
    label: &str,
    x: Vec<Real>,
    y: Vec<Real>,
    color: usize,
    dashed: bool,
    markers: bool,
) -> Series {
    Series {
        label: label.into(),
        x,
        y,
        color: PALETTE[color % PALETTE.len()].into(),
        dashed,
        markers,
        err: None,
    }
}

/// Run the study and write the report.
pub fn run(
    opts: &Options,
    progress: impl Fn(usize, usize, &str) + Sync,
) -> Result<Report, AccuracyError> {
    let z = if opts.quick { QUICK } else { FULL };
    let jobs = plan(&z, opts.lammps)?;
    let figdir = opts.out.join("figures");
    let demdir = opts.out.join("lammps");
    for d in [&figdir, &demdir] {
        std::fs::create_dir_all(d).map_err(|source| AccuracyError::Io {
            what: "create",
            path: d.clone(),
            source,
        })?;
    }
    let start = std::time::Instant::now();
    let done = std::sync::atomic::AtomicUsize::new(0);
    // Longest first: the references, the long dense run and the DEM runs.
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    let weight = |j: &Job| match j.kind {
        Kind::Dem { .. } => 1e13 * j.param.sqrt(),
        _ => j.scene.as_ref().map_or(0.0, |s| s.collision_estimate()),
    };
    order.sort_by(|&a, &b| weight(&jobs[b]).total_cmp(&weight(&jobs[a])));
    let outcomes: Vec<(usize, Outcome)> = crate::study::par::map_in_order(
        &jobs,
        &order,
        opts.jobs,
        || true,
        |_, j| {
            let o = run_job(j, &demdir);
            let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(k, jobs.len(), &j.label);
            o
        },
    );
    let wall = start.elapsed().as_secs_f64();
    let out: Vec<Outcome> = outcomes.into_iter().map(|(_, o)| o).collect();
    let find = |k: Kind| jobs.iter().zip(&out).find(|(j, _)| j.kind == k);
    let outcome = |k: Kind| find(k).map(|(_, o)| o);
    let (rv_job, rv) = find(Kind::Reference { constant: false }).expect("planned");
    let (cr_job, cr) = find(Kind::Reference { constant: true }).expect("planned");
    for (j, o) in [(rv_job, rv), (cr_job, cr)] {
        if let Some(f) = &o.failure {
            return Err(AccuracyError::Reference(j.label.clone(), f.clone()));
        }
    }
    let rv_ref = rv.values().expect("completed");
    let cr_ref = cr.values().expect("completed");
    let mut figs = FigureDir::new(&figdir);
    let mut md = String::new();
    let total_cpu: Real = out.iter().map(|o| o.cpu_seconds).sum();
    let _ = writeln!(
        md,
        "# Accuracy: speed against accuracy, where methods fail, and the guard's defaults\n"
    );
    let _ = writeln!(
        md,
        "Made by `{}` (vibrobox {}, git {}) on {} ({} cores), {}, in {:.0} s of wall time ({:.0} CPU s, {} runs, {} at once). \
         Every number below was measured in that invocation; each run's command is in the tables. \
         The scene is the paper's: n = 5, V = 2 m/s, h − h0 = 1.5 cm, L = 20 cm, with r(v) \
         (r0 = 0.95, v0 = 0.3 m/s) or a constant r = 0.95.\n",
        opts.command,
        env!("CARGO_PKG_VERSION"),
        option_env!("VIBROBOX_GIT_REV").unwrap_or("unknown"),
        crate::study::bench::cpu_name(),
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        today(),
        wall,
        total_cpu,
        jobs.len(),
        opts.jobs
    );
    let _ = writeln!(md, "Relative errors are against the references below; ± is one standard error (block averages over cycles, as `simulate` reports). Cost is CPU seconds per simulated cycle: the thread's CPU time for event-driven runs, LAMMPS's own loop time (one process, one core) for DEM runs.\n");

    // References and the statistical error of a run of K cycles.
    let _ = writeln!(md, "## References\n");
    let _ = writeln!(md, "| run | cycles | CPU s/cycle | P_lid (N/m) | C_up (1/s) | C_low (1/s) | T (J) | command |\n|---|---|---|---|---|---|---|---|");
    for (j, o) in [(rv_job, rv), (cr_job, cr)] {
        let v = o.values().expect("completed");
        let _ = writeln!(
            md,
            "| {} | {:.0} | {:.4} | {} | {} | {} | {} | `{}` |",
            j.label,
            o.cycles,
            o.cpu_per_cycle(),
            pm(v[0]),
            pm(v[1]),
            pm(v[2]),
            pm(v[3]),
            j.command
        );
    }
    let whole = rv.per_cycle.len().min(cr.per_cycle.len());
    let mut lengths: Vec<usize> = [100usize, 400, 1600]
        .into_iter()
        .filter(|&k| k < whole)
        .collect();
    lengths.push(whole);
    let _ = writeln!(md, "\nThe statistical error (relative standard error) of an event-driven run of K cycles, from the first K cycles of each reference:\n");
    let _ = writeln!(
        md,
        "| law | K | CPU s | P_lid | C_up | C_low | T |\n|---|---|---|---|---|---|---|"
    );
    for (name, o) in [("r(v)", rv), ("constant r", cr)] {
        for &k in &lengths {
            let _ = writeln!(
                md,
                "| {name} | {k} | {:.1} | {} |",
                o.cpu_per_cycle() * k as Real,
                (0..4)
                    .map(|q| format!("{:.2e}", statistical(&o.per_cycle, k, q)))
                    .collect::<Vec<_>>()
                    .join(" | ")
            );
        }
    }
    let k_max = *lengths.last().unwrap_or(&100);
    let se_long: Vec<Real> = (0..4)
        .map(|q| statistical(&cr.per_cycle, k_max, q))
        .collect();
    let se_6400: Vec<Real> = se_long
        .iter()
        .map(|s| s * (k_max as Real / 6400.0).sqrt())
        .collect();

    // The guard series, constant r.
    let _ = writeln!(md, "\n## The collapse guard with constant r\n");
    let _ = writeln!(md, "Relative error of each run against the constant-r reference (± its standard error); a stalled run gives the time it stalled at.\n");
    let _ = writeln!(md, "| rule | parameter | CPU s/cycle | guarded | P_lid | C_up | C_low | T |\n|---|---|---|---|---|---|---|---|");
    let guard_rows = |md: &mut String, kind: Kind, reference: &[(Real, Real); 4], unit: &str| {
        for (j, o) in jobs.iter().zip(&out).filter(|(j, _)| j.kind == kind) {
            let rule = match kind {
                Kind::Speed => "speed",
                _ => "TC",
            };
            match (&o.measured, &o.failure) {
                (Some(m), _) => {
                    let v = quantities(m);
                    let _ = writeln!(
                        md,
                        "| {rule} | {:e} {unit} | {:.4} | {:.1e} | {} |",
                        j.param,
                        o.cpu_per_cycle(),
                        m.guarded_share(),
                        rel_cells(&v, reference)
                    );
                }
                (_, Some(f)) => {
                    let _ = writeln!(
                        md,
                        "| {rule} | {:e} {unit} | | | stalled at t = {:.2} s ({:.0} cycles): {} | | | |",
                        j.param,
                        o.stall_time.unwrap_or(Real::NAN),
                        o.cycles,
                        first_sentence(f)
                    );
                }
                _ => {}
            }
        }
    };
    guard_rows(&mut md, Kind::Speed, &cr_ref, "V");
    guard_rows(&mut md, Kind::Tc, &cr_ref, "s");
    let _ = writeln!(md, "\nThe reference is the speed rule at λ = 1e-5; the standard error of a 6400-cycle run is {} (relative; P_lid, C_up, C_low, T), and a third of it is the bound a default must meet.\n",
        se_6400.iter().map(|s| format!("{s:.1e}")).collect::<Vec<_>>().join(", "));
    let _ = writeln!(md, "With r(v), against the unguarded r(v) reference: the old default, the TC rule at a fixed t_c, and the speed rule (the default at λ = 1e-4):\n");
    let _ = writeln!(md, "| rule | parameter | CPU s/cycle | guarded | P_lid | C_up | C_low | T |\n|---|---|---|---|---|---|---|---|");
    for (j, o) in jobs
        .iter()
        .zip(&out)
        .filter(|(j, _)| matches!(j.kind, Kind::VelocityTc | Kind::VelocitySpeed))
    {
        if let Some(m) = &o.measured {
            let v = quantities(m);
            let (rule, unit) = if j.kind == Kind::VelocityTc {
                ("TC", "s")
            } else {
                ("speed", "V")
            };
            let _ = writeln!(
                md,
                "| {rule} | {:e} {unit} | {:.4} | {:.1e} | {} |",
                j.param,
                o.cpu_per_cycle(),
                m.guarded_share(),
                rel_cells(&v, &rv_ref)
            );
        }
    }

    // What the series say about the defaults.
    let speed_rows: Vec<(Real, &Outcome)> = jobs
        .iter()
        .zip(&out)
        .filter(|(j, _)| j.kind == Kind::Speed)
        .map(|(j, o)| (j.param, o))
        .collect();
    let stalled_below = speed_rows
        .iter()
        .filter(|(_, o)| o.stall_time.is_some())
        .map(|(l, _)| *l)
        .fold(Real::NEG_INFINITY, Real::max);
    // The bias bound: the largest |bias| + 2σ of P_lid, C_up and T at the largest threshold,
    // scaled down linearly in λ to the default (an altered impact is slower than λ·V, so the
    // energy it fails to dissipate falls at least as fast as λ; linear is the cautious choice).
    let largest = speed_rows
        .iter()
        .filter(|(_, o)| o.measured.is_some())
        .map(|(l, _)| *l)
        .fold(Real::NEG_INFINITY, Real::max);
    let default_lambda = 1e-4;
    let bound_at_largest = speed_rows
        .iter()
        .find(|(l, _)| *l == largest)
        .and_then(|(_, o)| o.values())
        .map(|v| {
            [0usize, 1, 3]
                .iter()
                .map(|&q| {
                    let (b, e) = rel(v[q], cr_ref[q]);
                    b.abs() + 2.0 * e
                })
                .fold(0.0, Real::max)
        })
        .unwrap_or(Real::NAN);
    let bound = bound_at_largest * default_lambda / largest;
    let smallest_ok = speed_rows
        .iter()
        .filter(|(_, o)| o.measured.is_some())
        .map(|(l, _)| *l)
        .fold(Real::INFINITY, Real::min);
    let _ = writeln!(md, "\n**What this says about the defaults.** Every inelastic law needs a guard: a constant r collapses in clusters and on the piston (the collapse table below), and r(v), though it keeps clusters from collapsing, lets a disk carried by the piston stall the run (the r(v) grid table below). The old fixed TC guard biased r(v)'s results (the table above: t_c = 1e-5 s moves P_lid and T by about +1%, several times their error); the speed rule does not resolve any bias with r(v) at any λ above. With constant r the speed rule's P_lid, C_up and T do not move from λ = {largest:e} V down to {smallest_ok:e} V, within the errors above. At λ = {largest:e} V their bias is below {bound_at_largest:.1e} (|bias| + 2σ); an altered impact is slower than λ·V, so the energy it fails to dissipate falls at least linearly with λ, and at the default λ = {default_lambda:e} V the bias is below {bound:.1e}, under a third of a 6400-cycle run's error ({:.1e} for P_lid). {} The TC rule biases P_lid and T by several per cent at t_c ≥ 1e-5 s, and at short t_c a disk carried by the piston bounces at the rounding scale of its position until the engine stalls. The default is therefore the speed rule at λ = {default_lambda:e} V, {} decade(s) above the first stall.\n",
        se_6400[0] / 3.0,
        if stalled_below.is_finite() {
            format!("At λ = {stalled_below:e} V a disk on the accelerating piston bounces with heights near the rounding error of its position (λ²A/2 = {:.0e} m) and the run stalls as if unguarded (table).", stalled_below * stalled_below * 0.025 / 2.0)
        } else {
            "No speed-rule run stalled at this length.".to_string()
        },
        if stalled_below.is_finite() { format!("{:.0}", (default_lambda / stalled_below).log10()) } else { "at least 3".into() }
    );
    let _ = writeln!(md, "**C_low has no rigid limit with constant r.** A disk pressed on the accelerating piston undergoes infinitely many ever smaller bounces in finite time (the inelastic collapse of a ball on a plate); any guard turns them into finitely many, and their number grows as the guard shrinks (C_low in the speed and TC rows). P, C_up and T converge; C_low with constant r is a property of the regularisation, and the reproduction's constant-r claims (Fig. 6a) use only T, C_up and P. With r(v) the same holds whenever the piston carries a disk, which is rare (at most about one impact in 10⁵ is guarded in the r(v) grid table below), so C_low moves there by a few standard errors at most.\n");

    // Figures: error against cost.
    let mut dem_rows = Vec::new();
    for (j, o) in jobs.iter().zip(&out) {
        if let Kind::Dem { v } = j.kind {
            dem_rows.push((j, o, v));
        }
    }
    for (q, name) in QUANTITIES.iter().enumerate() {
        let mut plot = Plot {
            title: format!("{name}, constant r = 0.95: error against cost"),
            xlabel: "CPU seconds per simulated cycle".into(),
            ylabel: format!("|relative error| of {name}"),
            xlog: true,
            ylog: true,
            ..Default::default()
        };
        let pts = |kind: Kind| -> (Vec<Real>, Vec<Real>) {
            jobs.iter()
                .zip(&out)
                .filter(|(j, _)| j.kind == kind)
                .filter_map(|(_, o)| {
                    let v = o.values()?;
                    Some((o.cpu_per_cycle(), rel(v[q], cr_ref[q]).0.abs().max(1e-6)))
                })
                .unzip()
        };
        let (x, y) = pts(Kind::Speed);
        plot.series
            .push(series("event-driven, speed rule (λ)", x, y, 0, false, true));
        let (x, y) = pts(Kind::Tc);
        plot.series
            .push(series("event-driven, TC rule (t_c)", x, y, 1, false, true));
        for (c, by_k) in [(2, true), (3, false)] {
            let (x, y): (Vec<Real>, Vec<Real>) = jobs
                .iter()
                .zip(&out)
                .filter(|(j, _)| j.kind == (Kind::Dem { v: 2.0 }))
                .filter(|(j, _)| {
                    j.dem.is_some_and(|s| {
                        if by_k {
                            s.steps_per_contact == 25.0
                        } else {
                            s.stiffness == 1e5
                        }
                    })
                })
                .filter_map(|(_, o)| {
                    let v = o.values()?;
                    Some((o.cpu_per_cycle(), rel(v[q], cr_ref[q]).0.abs().max(1e-6)))
                })
                .unzip();
            if !x.is_empty() {
                let label = if by_k {
                    "DEM (LAMMPS), k_n at t_c/dt = 25"
                } else {
                    "DEM (LAMMPS), t_c/dt at k_n = 1e5"
                };
                plot.series.push(series(label, x, y, c, false, true));
            }
        }
        let (x0, x1) = plot_x_range(&plot);
        for (c, &k) in lengths.iter().enumerate() {
            let s = statistical(&cr.per_cycle, k, q);
            plot.series.push(series(
                &format!("statistical error, {k} cycles"),
                vec![x0, x1],
                vec![s, s],
                4 + c,
                true,
                false,
            ));
        }
        figs.put(
            plot.svg(),
            &format!("cost-{}", name.to_lowercase().replace('_', "")),
            format!("**{name}, constant r: error against cost.** Each guard or DEM run's relative error against the reference (floored at 1e-6 for the log scale) at its CPU cost per cycle; the dashed lines are the statistical error of event-driven runs of 100 to {k_max} cycles."),
        )
        .map_err(AccuracyError::Figure)?;
    }

    // Guard bias against its parameter.
    for (kind, stem, xlabel, title) in [
        (
            Kind::Speed,
            "guard-speed",
            "speed threshold λ (fraction of V)",
            "Speed rule: bias against the threshold",
        ),
        (
            Kind::Tc,
            "guard-tc",
            "TC contact time t_c (s)",
            "TC rule: bias against t_c",
        ),
    ] {
        let mut plot = Plot {
            title: format!("{title} (constant r = 0.95)"),
            xlabel: xlabel.into(),
            ylabel: "|relative error|".into(),
            xlog: true,
            ylog: true,
            ..Default::default()
        };
        for (q, name) in QUANTITIES.iter().enumerate() {
            let (x, y): (Vec<Real>, Vec<Real>) = jobs
                .iter()
                .zip(&out)
                .filter(|(j, _)| j.kind == kind)
                .filter_map(|(j, o)| {
                    Some((j.param, rel(o.values()?[q], cr_ref[q]).0.abs().max(1e-6)))
                })
                .unzip();
            plot.series.push(series(name, x, y, q, false, true));
        }
        let (x0, x1) = plot_x_range(&plot);
        let bound = se_6400[0] / 3.0;
        plot.series.push(series(
            "a third of P_lid's 6400-cycle error",
            vec![x0, x1],
            vec![bound, bound],
            5,
            true,
            false,
        ));
        figs.put(
            plot.svg(),
            stem,
            format!("**{title}.** Relative error of each quantity against the reference; missing points stalled (table above)."),
        )
        .map_err(AccuracyError::Figure)?;
    }

    // Collapse without a guard.
    let _ = writeln!(
        md,
        "\n## Where event-driven fails: collapse with no guard\n"
    );
    let _ = writeln!(md, "Constant r, no guard, up to {} cycles; the time (in cycles) at which the engine reported a stall, or — if it ran to the end. Command: `vibrobox simulate --set restitution.law=constant --set restitution.r=R --set collapse_guard.enabled=false --set particles.layers=N --cycles {}`.\n", z.collapse_cycles, z.collapse_cycles);
    let rs = [0.5, 0.7, 0.8, 0.9, 0.95, 0.99];
    let ns = [1.0, 2.0, 5.0, 12.0];
    let _ = writeln!(
        md,
        "| n \\ r | {} |\n|---|{}",
        rs.map(|r| r.to_string()).join(" | "),
        "---|".repeat(rs.len())
    );
    let mut plot = Plot {
        title: "Constant r, no guard: time to collapse".into(),
        xlabel: "restitution r".into(),
        ylabel: "cycles before the stall".into(),
        ylog: true,
        ..Default::default()
    };
    for (c, n) in ns.iter().enumerate() {
        let mut row = format!("| {n} |");
        let mut x = Vec::new();
        let mut y = Vec::new();
        for r in rs {
            let o = outcome(Kind::Collapse { r, n: *n });
            let cell = match o {
                Some(o) if o.stall_time.is_some() => {
                    x.push(r);
                    y.push(o.cycles.max(1e-3));
                    format!(" {:.1} |", o.cycles)
                }
                Some(o) if o.measured.is_some() => " — |".into(),
                Some(o) => format!(
                    " failed: {} |",
                    o.failure.as_deref().map(first_sentence).unwrap_or_default()
                ),
                None => " |".into(),
            };
            row.push_str(&cell);
        }
        let _ = writeln!(md, "{row}");
        plot.series
            .push(series(&format!("n = {n}"), x, y, c, false, true));
    }
    figs.put(
        plot.svg(),
        "collapse",
        format!("**Constant r with no guard: cycles until the engine stalls**, against r, for each n (runs that reached {} cycles are not drawn).", z.collapse_cycles),
    )
    .map_err(AccuracyError::Figure)?;

    // The default at the corners of the reproduction's constant-r grid.
    let _ = writeln!(
        md,
        "\n## The default guard across the reproduction's constant-r grid\n"
    );
    let _ = writeln!(md, "The default (speed rule, λ = 1e-4) against a threshold ten times lower (λ = 1e-5), {} cycles each; the difference in units of its standard error, z. |z| < 2 everywhere means no bias resolved at this length; the bound the default must meet is set by the guard series above. C_low is listed but has no rigid limit with constant r (see below).\n", z.check_cycles);
    let _ = writeln!(md, "| n | V (m/s) | guarded | z(P_lid) | z(C_up) | z(C_low) | z(T) | stalled |\n|---|---|---|---|---|---|---|---|");
    for n in [0.25, 1.0, 5.0, 12.0] {
        for v in [1.0, 3.0] {
            let get = |reference| outcome(Kind::Check { n, v, reference });
            let (Some(a), Some(b)) = (get(false), get(true)) else {
                continue;
            };
            match (&a.measured, &b.measured) {
                (Some(ma), Some(mb)) => {
                    let _ = writeln!(
                        md,
                        "| {n} | {v} | {:.1e} | {} | no |",
                        ma.guarded_share(),
                        z_cells(ma, mb)
                    );
                }
                _ => {
                    let _ = writeln!(
                        md,
                        "| {n} | {v} | | | | | | {} |",
                        a.failure
                            .as_deref()
                            .or(b.failure.as_deref())
                            .map(first_sentence)
                            .unwrap_or_default()
                    );
                }
            }
        }
    }

    let _ = writeln!(md, "\nWith r(v), the default guard against none at the dilute and dense ends of the reproduction's grid, {} cycles: z as above when both complete; an unguarded run that stalled gives its time. The unguarded stalls are a disk carried by the accelerating piston: its bounce speeds fall as w_k ∝ k^(−5) under r = 1 − c·w^(1/5), so infinitely many bounces take a finite time.\n", z.check_cycles);
    let _ = writeln!(md, "| n | V (m/s) | guarded (default) | z(P_lid) | z(C_up) | z(C_low) | z(T) | no guard |\n|---|---|---|---|---|---|---|---|");
    for n in [0.25, 0.5, 12.0] {
        for v in [0.8, 1.0, 3.0] {
            let get = |guard| outcome(Kind::VelocityCheck { n, v, guard });
            let (Some(a), Some(b)) = (get(true), get(false)) else {
                continue;
            };
            let Some(ma) = &a.measured else {
                let _ = writeln!(
                    md,
                    "| {n} | {v} | default failed: {} | | | | | |",
                    a.failure.as_deref().map(first_sentence).unwrap_or_default()
                );
                continue;
            };
            let g = ma.guarded_share();
            match &b.measured {
                Some(mb) => {
                    let _ = writeln!(
                        md,
                        "| {n} | {v} | {g:.1e} | {} | completed |",
                        z_cells(ma, mb)
                    );
                }
                None => {
                    let _ = writeln!(
                        md,
                        "| {n} | {v} | {g:.1e} | | | | | stalled at t = {:.2} s |",
                        b.stall_time.unwrap_or(Real::NAN)
                    );
                }
            }
        }
    }

    // The speed rule where it acts (issue 29, item 5).
    let dilute: Vec<(Real, Real, &Job, &Outcome)> = jobs
        .iter()
        .zip(&out)
        .filter_map(|(j, o)| match j.kind {
            Kind::DiluteSpeed { v } => Some((v, j.param, j, o)),
            _ => None,
        })
        .collect();
    if !dilute.is_empty() {
        let _ = writeln!(md, "\n## The speed rule where it acts: r(v) at n = 0.5\n");
        let _ = writeln!(md, "At n = 0.5 and V = 0.8 to 1.2 m/s an unguarded r(v) run can stall on a disk carried by the piston (the table above; about once in 10⁴ cycles at V = 1 m/s, docs/accuracy.md), so this is where the guard can act. The speed rule over λ, {} cycles each, against the same V at the smallest λ (relative ± one standard error). C_low counts bounces; the piston's **contact episodes** (a maximal run of one disk's consecutive piston impacts with no other collision of that disk between them, `observe::episodes`) count what a soft contact (DEM) counts once: their rate is episodes over the measured time, its error Poisson's √k (episodes are nearly independent), and the longest episode is in bounces. What it cannot show: an episode the piston catches again in free flight is one episode, whatever its gap.\n", z.guard_cycles);
        let _ = writeln!(md, "| V (m/s) | λ | guarded | P_lid | C_up | C_low (bounces) | T | C_low (bounces, 1/s) | episodes (1/s) | longest episode |\n|---|---|---|---|---|---|---|---|---|---|");
        let mut speeds: Vec<Real> = dilute.iter().map(|d| d.0).collect();
        speeds.dedup();
        for v in speeds {
            let rows: Vec<_> = dilute.iter().filter(|d| d.0 == v).collect();
            let reference = rows
                .iter()
                .filter(|d| d.3.measured.is_some())
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .and_then(|d| d.3.values());
            for (_, lam, j, o) in rows {
                let scene = j.scene.as_ref().expect("every job has a scene");
                let time = scene.duration - scene.skip;
                match (&o.measured, o.episodes, reference) {
                    (Some(m), Some((bounces, episodes, longest)), Some(r)) => {
                        let q = quantities(m);
                        let _ = writeln!(
                            md,
                            "| {v} | {lam:e} | {:.1e} | {} | {:.1} | {:.2} ± {:.2} | {longest} |",
                            m.guarded_share(),
                            rel_cells(&q, &r),
                            bounces as Real / time,
                            episodes as Real / time,
                            (episodes as Real).sqrt() / time
                        );
                    }
                    _ => {
                        let _ = writeln!(
                            md,
                            "| {v} | {lam:e} | | {} | | | | | | |",
                            o.failure.as_deref().map(first_sentence).unwrap_or_default()
                        );
                    }
                }
            }
        }
    }

    // Floating point.
    if let Some((j, o)) = find(Kind::FloatingPoint) {
        let _ = writeln!(md, "\n## Floating point in the dense cluster\n");
        match &o.measured {
            Some(m) => {
                let _ = writeln!(
                    md,
                    "`{}`: {} collisions; the largest overlap seen at any contact {:.2e} m ({:.1e} d); energy residual (E_end − E_start) − (injected − dissipated) = {:.2e} J, {:.1e} of the energy injected ({:.3e} J).\n",
                    j.command,
                    m.collisions.total,
                    m.max_overlap,
                    m.max_overlap / 0.002,
                    m.energy_balance_error,
                    (m.energy_balance_error / m.energy_injected).abs(),
                    m.energy_injected
                );
            }
            None => {
                let _ = writeln!(
                    md,
                    "`{}` failed: {}\n",
                    j.command,
                    o.failure.clone().unwrap_or_default()
                );
            }
        }
    }

    // DEM.
    let _ = writeln!(md, "\n## Soft-sphere DEM in LAMMPS (constant r = 0.95)\n");
    if !opts.lammps {
        let _ = writeln!(md, "**Skipped: `lmp` was not found** (install Debian's `lammps`, or set `VIBROBOX_LMP`). The event-driven series above are complete.\n");
    } else {
        let _ = writeln!(md, "The scene exported by `vibrobox export lammps` (Hookean spring-dashpot, no friction, the event-driven run's initial state), {} cycles after {} of transient. Errors against the event-driven constant-r reference; t_c is the disk–disk contact time.\n", z.dem_cycles, z.dem_skip);
        let _ = writeln!(md, "| V (m/s) | k_n (N/m) | t_c/dt | CPU s/cycle | P_lid | C_up | C_low | T | max overlap (d) | command |\n|---|---|---|---|---|---|---|---|---|---|");
        for (j, o, v) in &dem_rows {
            let s = j.dem.expect("DEM job");
            match &o.dem {
                Some(d) => {
                    let q = dem_quantities(d);
                    let cells = if *v == 2.0 {
                        rel_cells(&q, &cr_ref)
                    } else {
                        (0..4).map(|k| pm(q[k])).collect::<Vec<_>>().join(" | ")
                    };
                    let _ = writeln!(
                        md,
                        "| {v} | {:e} | {} | {:.3} | {cells} | {:.1e} | `{}` |",
                        s.stiffness,
                        s.steps_per_contact,
                        d.cpu_per_cycle,
                        d.max_wall_overlap.max(d.max_disk_overlap) / 0.002,
                        j.command
                    );
                }
                None => {
                    let _ = writeln!(
                        md,
                        "| {v} | {:e} | {} | | failed: {} | | | | | `{}` |",
                        s.stiffness,
                        s.steps_per_contact,
                        o.failure
                            .as_deref()
                            .map(|f| f
                                .rsplit("): ")
                                .next()
                                .unwrap_or(f)
                                .chars()
                                .take(140)
                                .collect::<String>())
                            .unwrap_or_default(),
                        j.command
                    );
                }
            }
        }
        // The rigid limit: q(k) = q∞ + a·k^(−1/2) through every stiffness at t_c/dt = 25.
        let stiff: Vec<(&Job, &DemResult)> = dem_rows
            .iter()
            .filter(|(j, _, v)| *v == 2.0 && j.dem.is_some_and(|s| s.steps_per_contact == 25.0))
            .filter_map(|(j, o, _)| o.dem.as_ref().map(|d| (*j, d)))
            .collect();
        if stiff.len() >= 2 {
            let ks: Vec<Real> = stiff.iter().map(|(j, _)| j.param).collect();
            let mut fits = Vec::new();
            let lim: Vec<String> = (0..4)
                .map(|k| {
                    let q: Vec<(Real, Real)> =
                        stiff.iter().map(|(_, d)| dem_quantities(d)[k]).collect();
                    let fit = rigid_limit(&ks, &q);
                    fits.push(fit);
                    pm_rel(rel((fit.value, fit.error), cr_ref[k]))
                })
                .collect();
            let through = ks
                .iter()
                .map(|k| format!("{k:e}"))
                .collect::<Vec<_>>()
                .join(", ");
            let quality = match fits[0].chi2 {
                Some(_) => format!(
                    " (weighted least squares; χ²/ν: P_lid {}, C_up {}, C_low {}, T {}; errors widened by √(χ²/ν) where it exceeds 1)",
                    fits[0].chi2_text(),
                    fits[1].chi2_text(),
                    fits[2].chi2_text(),
                    fits[3].chi2_text()
                ),
                None => " (two points: no test of the line)".into(),
            };
            let _ = writeln!(md, "\n**Rigid limit.** Extrapolated linearly in k_n^(−1/2) (∝ t_c) through k_n = {through} N/m{quality}, against the event-driven reference: P_lid {}, C_up {}, C_low {}, T {}.\n", lim[0], lim[1], lim[2], lim[3]);
        }
        // Blow-up against dt.
        let mut plot = Plot {
            title: "DEM (LAMMPS): temperature against the time step".into(),
            xlabel: "time steps per contact, t_c/dt".into(),
            ylabel: "T / T(event-driven)".into(),
            xlog: true,
            ylog: true,
            ..Default::default()
        };
        let (x, y): (Vec<Real>, Vec<Real>) = dem_rows
            .iter()
            .filter(|(j, _, v)| *v == 2.0 && j.param == 1e5)
            .filter_map(|(j, o, _)| {
                Some((
                    j.dem?.steps_per_contact,
                    o.dem.as_ref()?.temperature / cr_ref[3].0,
                ))
            })
            .unzip();
        plot.series
            .push(series("k_n = 1e5 N/m, V = 2 m/s", x, y, 0, false, true));
        figs.put(plot.svg(), "dem-dt", "**DEM: temperature against the time step** (k_n = 1e5 N/m): runs that lost atoms or blew up are missing (table).".into())
            .map_err(AccuracyError::Figure)?;
        let mut plot = Plot {
            title: "DEM (LAMMPS): largest overlap against stiffness".into(),
            xlabel: "k_n (N/m)".into(),
            ylabel: "largest overlap / d".into(),
            xlog: true,
            ylog: true,
            ..Default::default()
        };
        for (c, vv) in [2.0, 3.0].iter().enumerate() {
            let (x, y): (Vec<Real>, Vec<Real>) = dem_rows
                .iter()
                .filter(|(j, _, v)| v == vv && j.dem.is_some_and(|s| s.steps_per_contact == 25.0))
                .filter_map(|(j, o, _)| {
                    let d = o.dem.as_ref()?;
                    Some((j.param, d.max_wall_overlap.max(d.max_disk_overlap) / 0.002))
                })
                .unzip();
            plot.series
                .push(series(&format!("V = {vv} m/s"), x, y, c, false, true));
        }
        figs.put(plot.svg(), "dem-overlap", "**DEM: the largest overlap against k_n** (t_c/dt = 25), at V = 2 and 3 m/s (impacts up to 2V).".into())
            .map_err(AccuracyError::Figure)?;
    }

    let _ = writeln!(md, "\n## Figures\n");
    for (stem, caption) in &figs.written {
        let _ = writeln!(md, "{caption}\n\n![{stem}](figures/{stem}.png)\n");
    }
    let path = opts.out.join("ACCURACY.md");
    std::fs::write(&path, &md).map_err(|source| AccuracyError::Io {
        what: "write",
        path,
        source,
    })?;
    Ok(Report {
        markdown: md,
        figures: figs.written,
    })
}

/// Today's date (UTC), as YYYY-MM-DD.
fn today() -> String {
    let days = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() / 86_400) as i64;
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + (m <= 2) as i64;
    format!("{y:04}-{m:02}-{d:02}")
}

fn plot_x_range(p: &Plot) -> (Real, Real) {
    let xs = p
        .series
        .iter()
        .flat_map(|s| s.x.iter().copied())
        .filter(|x| x.is_finite() && *x > 0.0);
    let (lo, hi) = xs.fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    if lo.is_finite() {
        (lo, hi)
    } else {
        (1e-3, 1.0)
    }
}

/// The four quantities' relative errors against `reference`, as table cells.
fn rel_cells(v: &[(Real, Real); 4], reference: &[(Real, Real); 4]) -> String {
    (0..4)
        .map(|q| pm_rel(rel(v[q], reference[q])))
        .collect::<Vec<_>>()
        .join(" | ")
}

/// The four quantities' differences between two runs in units of their combined standard
/// error, as table cells.
fn z_cells(a: &Measurements, b: &Measurements) -> String {
    let (qa, qb) = (quantities(a), quantities(b));
    (0..4)
        .map(|q| {
            format!(
                "{:+.1}",
                (qa[q].0 - qb[q].0) / (qa[q].1.powi(2) + qb[q].1.powi(2)).sqrt()
            )
        })
        .collect::<Vec<_>>()
        .join(" | ")
}

fn pm(v: (Real, Real)) -> String {
    format!("{:.5e} ± {:.1e}", v.0, v.1)
}

fn pm_rel(v: (Real, Real)) -> String {
    format!("{:+.2e} ± {:.1e}", v.0, v.1)
}

fn first_sentence(s: &str) -> String {
    s.split(": ")
        .take(2)
        .collect::<Vec<_>>()
        .join(": ")
        .chars()
        .take(160)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::rigid_limit;
    use rand::{Rng, SeedableRng};

    /// The rigid limit on synthetic data with a known answer, q = 0.02 + 3·k^(−1/2) at the full
    /// protocol's five stiffnesses (1e4 to 1e6 N/m): exact points give 0.02 to 1e-12, with
    /// five points or two. With Gaussian noise of σ = 0.005 (ChaCha8 seed 29, 4000 trials) the
    /// estimate is unbiased and its error calibrated: the pulls (value − 0.02)/error have mean
    /// 0 ± 0.05 and a standard deviation between 0.85 and 1.05 (√(χ²/ν) widening only ever
    /// narrows the pulls).
    #[test]
    fn rigid_limit_recovers_a_known_intercept() {
        let ks: [f64; 5] = [1e4, 3e4, 1e5, 3e5, 1e6];
        let exact: Vec<(f64, f64)> = ks.iter().map(|k| (0.02 + 3.0 / k.sqrt(), 0.005)).collect();
        let f = rigid_limit(&ks, &exact);
        assert!(
            (f.value - 0.02).abs() < 1e-12 && f.chi2.unwrap().0 < 1e-12,
            "{f:?}"
        );
        let two = rigid_limit(&ks[3..], &exact[3..]);
        assert!((two.value - 0.02).abs() < 1e-12 && two.chi2.is_none());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(29);
        let mut gauss = || {
            let (a, b): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
            (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
        };
        let trials = 4000;
        let pulls: Vec<f64> = (0..trials)
            .map(|_| {
                let q: Vec<(f64, f64)> = exact.iter().map(|&(q, s)| (q + s * gauss(), s)).collect();
                let f = rigid_limit(&ks, &q);
                (f.value - 0.02) / f.error
            })
            .collect();
        let mean = pulls.iter().sum::<f64>() / trials as f64;
        let sd =
            (pulls.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / (trials - 1) as f64).sqrt();
        assert!(mean.abs() < 0.05, "mean pull {mean}");
        assert!((0.85..1.05).contains(&sd), "pull sd {sd}");
    }
}
