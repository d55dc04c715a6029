//! Soft-sphere DEM of the same scene in LAMMPS, the engine a DEM user would pick: the input
//! (`vibrobox export lammps`), running `lmp`, and reading its output back as measurements.
//!
//! Two contact laws ([`Contact`]), both with no tangential force, so disks stay frictionless
//! and do not spin, as in the event-driven model:
//! - LAMMPS's Hookean spring–dashpot (`pair gran/hooke`, `fix wall/gran/region hooke`), for
//!   constant-r scenes. Its restitution does not depend on the impact speed: for a contact of
//!   effective mass m_eff, ω₀² = k_n/m_eff, ω = √(ω₀² − γ_n²/4), the contact lasts
//!   t_c = π/ω and r = exp(−γ_n t_c/2). Given r, γ_n = −2ω ln r/π with
//!   ω = ω₀/√(1 + (ln r/π)²). Disk pairs have m_eff = m/2 and walls m_eff = m, so each has
//!   its own γ_n and contact time.
//! - A Hertzian contact with viscoelastic damping (`pair_style granular`, `hertz`, `damping
//!   viscoelastic`), for r(v) scenes: 1 − e ∝ v^(1/5) at low speed (Brilliantov et al. 1996;
//!   Schwager & Pöschel 2008), with η0 calibrated on the contact's own equation of motion
//!   ([`hertz_impact`]) so that e(v0) = r0 for disk pairs and for walls.
//!
//! The piston is a plane region moved by an equal-style variable, the two parabolas of
//! [`crate::model::drive::Drive`] written out (lowest, −A, at phase 0; highest, 0, at 1/2).
//! The initial state is the event-driven run's own ([`initial_state`]), so both start alike.
//!
//! Measured per drive cycle (LAMMPS `fix ave/time`, one line a cycle): the mean wall forces
//! (pressures P = F/L), the contacts begun with each wall (a contact flag that was 0 the step
//! before: the collision rates C_up, C_low) and the mean kinetic energy (T = KE/N). Every
//! `thermo_every` steps the log carries the largest overlap with a wall and between disks.

use crate::engine::init::initial_state;
use crate::math::Real;
use crate::model::restitution::Restitution;
use crate::model::scene::{Scene, Walls};
use crate::observe::block_error;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Errors of the DEM comparison.
#[derive(Debug, thiserror::Error)]
pub enum DemError {
    #[error("LAMMPS export: {0}")]
    Unsupported(String),
    #[error("LAMMPS export: initial state: {0}")]
    Init(#[from] crate::engine::init::InitError),
    #[error("{what} {path}: {source}")]
    Io {
        what: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("`{program}` could not be started: {source} (install Debian's `lammps`, or set VIBROBOX_LMP to its binary)")]
    NoLammps {
        program: String,
        source: std::io::Error,
    },
    #[error("LAMMPS failed in {dir} ({status}): {message}")]
    Failed {
        dir: PathBuf,
        status: String,
        message: String,
    },
    #[error("LAMMPS output {path}: {why}")]
    Output { path: PathBuf, why: String },
}

/// The contact law of the DEM input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Contact {
    /// Hookean spring–dashpot (`pair gran/hooke`): a restitution that does not depend on the
    /// impact speed, so constant-r scenes.
    #[default]
    Hooke,
    /// Hertzian contact with viscoelastic damping (`pair_style granular`, `hertz`, `damping
    /// viscoelastic`; Brilliantov et al. 1996): 1 − e ∝ v^(1/5) at low speed, the law of the
    /// paper's r(v) below v0, calibrated so that e(v0) = r0 for disk pairs and walls alike.
    /// Above v0 it does not follow r(v)'s plastic branch (e stays near 1 − (1 − r0)(v/v0)^(1/5)
    /// instead of falling as v^(−1/4)). For r(v) scenes (issue 29, item 2: an independent
    /// model of the slow impacts, with no collapse guard).
    Hertz,
}

/// The DEM parameters: the contact law, its normal stiffness, and the time step as a fraction
/// of a contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DemSettings {
    pub contact: Contact,
    /// k_n, the same for disk pairs and walls: N/m for Hooke (F = k_n δ), Pa for Hertz
    /// (F = k_n √R_eff δ^(3/2), LAMMPS's `hertz`; 4/3 of the effective Young modulus).
    pub stiffness: Real,
    /// Time steps per disk–disk contact (t_c / dt); LAMMPS's guidance is at least 20–50. For
    /// Hertz, the contact of the fastest impact expected, at 2V (its duration falls as
    /// v^(−1/5)).
    pub steps_per_contact: Real,
}

/// The default stiffness of a contact law: 1e5 N/m (Hooke; t_c = 3.8e-5 s for a disk pair),
/// 1e9 Pa (Hertz; t_c = 4.0e-5 s for a disk pair at 1 m/s, 5.5e-5 s at v0 = 0.3 m/s). Both
/// far softer than steel (E ≈ 200 GPa), so that a cycle takes a few thousand steps.
pub fn default_stiffness(contact: Contact) -> Real {
    match contact {
        Contact::Hooke => 1e5,
        Contact::Hertz => 1e9,
    }
}

/// 2 ∫₀¹ du/√(1 − u^(5/2)) = 2√π Γ(7/5)/Γ(9/10): a Hertzian contact's duration over x_max/v
/// (Landau & Lifshitz, Theory of Elasticity, §9).
pub const HERTZ_DURATION: Real = 2.943_30;

/// One head-on Hertzian contact with viscoelastic damping, as LAMMPS's `pair_style granular`
/// `hertz … damping viscoelastic` computes it: m_eff ẍ = −k √R x^(3/2) − η0 m_eff √(R x) ẋ
/// (η_n = η0·a·m_eff with the contact radius a = √(R x)), from overlap 0 at approach speed `v`
/// until the overlap is 0 again, by RK4 in 20 000 steps of the elastic contact's duration.
/// Returns the restitution (exit over entry speed; 0 if the disks have not separated after
/// ten such durations) and the contact's duration (s). Tested against the elastic contact's
/// duration (to 10⁻⁵) and against Schwager & Pöschel's weak-damping series (to 0.3% of
/// 1 − e).
pub fn hertz_impact(k: Real, r_eff: Real, m_eff: Real, eta0: Real, v: Real) -> (Real, Real) {
    let kappa = k * r_eff.sqrt() / m_eff;
    let c = eta0 * r_eff.sqrt();
    let x_max = (1.25 * v * v / kappa).powf(0.4);
    let t_elastic = HERTZ_DURATION * x_max / v;
    let steps = 20_000usize;
    let h = t_elastic / steps as Real;
    let acc = |x: Real, u: Real| {
        let s = x.max(0.0).sqrt();
        -kappa * s * s * s - c * s * u
    };
    let (mut x, mut u, mut t) = (0.0, v, 0.0);
    for _ in 0..10 * steps {
        let (k1x, k1u) = (u, acc(x, u));
        let (k2x, k2u) = (u + 0.5 * h * k1u, acc(x + 0.5 * h * k1x, u + 0.5 * h * k1u));
        let (k3x, k3u) = (u + 0.5 * h * k2u, acc(x + 0.5 * h * k2x, u + 0.5 * h * k2u));
        let (k4x, k4u) = (u + h * k3u, acc(x + h * k3x, u + h * k3u));
        let x2 = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let u2 = u + h / 6.0 * (k1u + 2.0 * k2u + 2.0 * k3u + k4u);
        if x2 <= 0.0 && t > 0.0 {
            // The overlap crosses 0 within this step: linear interpolation.
            let f = x / (x - x2);
            return (-(u + f * (u2 - u)) / v, t + f * h);
        }
        (x, u, t) = (x2, u2, t + h);
    }
    (0.0, t)
}

/// The η0 (1/(s·m)) of LAMMPS's viscoelastic damping that gives restitution `r` to a head-on
/// Hertzian impact at speed `v`: bisection in log η0 over [`hertz_impact`], to 10⁻¹² of η0.
/// r ≥ 1 is an elastic contact, η0 = 0 (a bracket would never close: e < 1 for every η0 > 0).
pub fn hertz_damping(k: Real, r_eff: Real, m_eff: Real, r: Real, v: Real) -> Real {
    if r >= 1.0 {
        return 0.0;
    }
    let e = |eta: Real| hertz_impact(k, r_eff, m_eff, eta, v).0;
    let (mut lo, mut hi) = (1.0, 1.0);
    while e(hi) > r && hi < 1e300 {
        hi *= 10.0;
    }
    while e(lo) < r && lo > 1e-300 {
        lo /= 10.0;
    }
    for _ in 0..200 {
        let mid = (lo * hi).sqrt();
        if e(mid) > r {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi / lo - 1.0 < 1e-12 {
            break;
        }
    }
    (lo * hi).sqrt()
}

/// The contact of one Hookean pair: damping γ_n (1/s) and duration t_c (s) for restitution r.
pub fn hooke(stiffness: Real, m_eff: Real, r: Real) -> (Real, Real) {
    let w0 = (stiffness / m_eff).sqrt();
    let lr = r.ln() / std::f64::consts::PI;
    let w = w0 / (1.0 + lr * lr).sqrt();
    let gamma = -2.0 * w * r.ln() / std::f64::consts::PI;
    (gamma, std::f64::consts::PI / w)
}

/// The restitution a DEM contact is made to give.
#[derive(Debug, Clone, Copy)]
enum Law {
    Constant(Real),
    Viscoelastic { r0: Real, v0: Real },
}

/// A LAMMPS input for a scene: the files and the numbers they were made from.
#[derive(Debug, Clone)]
pub struct Export {
    /// `in.lammps` and `scene.data`.
    pub input: String,
    pub data: String,
    pub settings: DemSettings,
    pub dt: Real,
    pub steps_per_cycle: u64,
    pub skip_cycles: u64,
    pub cycles: u64,
    pub thermo_every: u64,
    /// Disk–disk and disk–wall contact durations (s; for Hertz, at 2V, the shortest), and
    /// the damping: γ_n (1/s) for Hooke, η0 (1/(s·m)) for Hertz.
    pub contact_disk: Real,
    pub contact_wall: Real,
    pub gamma_disk: Real,
    pub gamma_wall: Real,
}

/// The input for `scene` (vibrated, constant r, no gravity): the transient, then the measured
/// cycles. The time step divides the drive period exactly (so cycles are whole steps) and is
/// at most t_c / `steps_per_contact`.
pub fn export(scene: &Scene, s: DemSettings) -> Result<Export, DemError> {
    let Walls::Vibrated { lid, drive } = scene.walls else {
        return Err(DemError::Unsupported(
            "only vibrated boxes have a DEM counterpart here (box.kind = \"vibrated\")".into(),
        ));
    };
    let law = match (s.contact, scene.restitution) {
        (Contact::Hooke, Restitution::Constant(r)) => Law::Constant(r),
        (Contact::Hooke, Restitution::Elastic) => Law::Constant(1.0),
        (Contact::Hooke, Restitution::Velocity { .. }) => {
            return Err(DemError::Unsupported(
                "the Hookean contact's restitution does not depend on the impact speed, so \
                 r(v) has no Hookean counterpart: use restitution.law = \"constant\", or the \
                 Hertzian contact (--contact hertz)"
                    .into(),
            ))
        }
        (Contact::Hertz, Restitution::Velocity { r0, v0 }) => Law::Viscoelastic { r0, v0 },
        (Contact::Hertz, _) => {
            return Err(DemError::Unsupported(
                "the Hertzian viscoelastic contact's restitution falls with the impact speed \
                 (1 − e ∝ v^(1/5)), so only r(v) has a Hertzian counterpart: use \
                 restitution.law = \"velocity\", or the Hookean contact (--contact hooke)"
                    .into(),
            ))
        }
    };
    if scene.gravity != 0.0 {
        return Err(DemError::Unsupported(
            "gravity is not exported (gravity.g must be 0)".into(),
        ));
    }
    if !(s.stiffness > 0.0 && s.stiffness.is_finite()) {
        return Err(DemError::Unsupported(format!(
            "stiffness must be a positive number of N/m, found {}",
            s.stiffness
        )));
    }
    if !(s.steps_per_contact >= 1.0 && s.steps_per_contact <= 1e6) {
        return Err(DemError::Unsupported(format!(
            "steps per contact must be in [1, 1e6], found {}",
            s.steps_per_contact
        )));
    }
    let m = scene.mass;
    let d = scene.diameter;
    let k = s.stiffness;
    // Disk pairs: m_eff = m/2, R_eff = d/4; a disk on a wall: m, d/2.
    let (gamma_disk, contact_disk, gamma_wall, contact_wall, model, pair, wall) = match law {
        Law::Constant(r) => {
            let (gd, cd) = hooke(k, 0.5 * m, r);
            let (gw, cw) = hooke(k, m, r);
            (
                gd,
                cd,
                gw,
                cw,
                format!(
                    "Hookean spring-dashpot, constant restitution r = {r}.
# k_n = {k:e} N/m; disk pairs: t_c = {cd:e} s, gamma_n = {gd:e} 1/s;
# walls: t_c = {cw:e} s, gamma_n = {gw:e} 1/s."
                ),
                format!("pair_style gran/hooke {k:e} 0 {gd:e} 0 0 0\npair_coeff * *"),
                format!("hooke {k:e} 0 {gw:e} 0 0 0"),
            )
        }
        Law::Viscoelastic { r0, v0 } => {
            let fast = (2.0 * drive.top_speed()).max(v0);
            let gd = hertz_damping(k, 0.25 * d, 0.5 * m, r0, v0);
            let gw = hertz_damping(k, 0.5 * d, m, r0, v0);
            let cd = hertz_impact(k, 0.25 * d, 0.5 * m, gd, fast).1;
            let cw = hertz_impact(k, 0.5 * d, m, gw, fast).1;
            let tail = "tangential linear_nohistory 0 0 damping viscoelastic";
            (
                gd,
                cd,
                gw,
                cw,
                format!(
                    "Hertzian contact with viscoelastic damping (Brilliantov et al. 1996),
# 1 - e ~ v^(1/5), calibrated to e(v0) = r0 = {r0} at v0 = {v0} m/s (the paper's r(v) below v0;
# above it e does not fall as r(v)'s v^(-1/4)).
# k_n = {k:e} Pa (F = k_n sqrt(R_eff) delta^(3/2)); eta_n0 = {gd:e} 1/(s m) for disk pairs,
# {gw:e} 1/(s m) for walls; contacts at 2V = {fast} m/s last {cd:e} s (pairs), {cw:e} s (walls)."
                ),
                format!("pair_style granular\npair_coeff * * hertz {k:e} {gd:e} {tail}"),
                format!("granular hertz {k:e} {gw:e} {tail}"),
            )
        }
    };
    let period = drive.period();
    let steps_per_cycle = (period / (contact_disk / s.steps_per_contact)).ceil() as u64;
    let dt = period / steps_per_cycle as Real;
    let cycles_total = (scene.duration * drive.frequency).round().max(1.0) as u64;
    let skip_cycles = ((scene.skip * drive.frequency).round() as u64).min(cycles_total - 1);
    let cycles = cycles_total - skip_cycles;
    let thermo_every = ((s.steps_per_contact / 10.0).floor() as u64).max(1);
    let (pos, vel) = initial_state(scene)?;
    let a = drive.amplitude;
    let f = drive.frequency;
    let w = scene.width;
    let mut data = String::new();
    let _ = writeln!(
        data,
        "LAMMPS data file written by vibrobox {} (scene seed {})\n",
        env!("CARGO_PKG_VERSION"),
        scene.seed
    );
    let _ = writeln!(data, "{} atoms\n1 atom types\n", scene.count);
    let _ = writeln!(data, "0 {w:e} xlo xhi");
    let _ = writeln!(data, "{:e} {:e} ylo yhi", -a - 2.0 * d, lid + 2.0 * d);
    let _ = writeln!(data, "{:e} {:e} zlo zhi\n", -d, d);
    let _ = writeln!(data, "Atoms # sphere\n");
    for (k, p) in pos.iter().enumerate() {
        let _ = writeln!(data, "{} 1 {d:e} 1.0 {:.17e} {:.17e} 0", k + 1, p.x, p.y);
    }
    let _ = writeln!(data, "\nVelocities\n");
    for (k, v) in vel.iter().enumerate() {
        let _ = writeln!(data, "{} {:.17e} {:.17e} 0 0 0 0", k + 1, v.x, v.y);
    }
    let mut input = String::new();
    let _ = write!(
        input,
        "# Written by `vibrobox export lammps` (vibrobox {}, {}): the scene's disks as soft frictionless
# disks, {model}
# dt = {dt:e} s = t_c/{spc:.2}, {steps_per_cycle} steps a drive cycle (f = {f} Hz, A = {a} m).
# Run: lmp -in in.lammps -log log.lammps   (writes cycles.txt, one line a cycle)
units si
dimension 2
atom_style sphere
atom_modify map array
boundary p f p
comm_modify vel yes
read_data scene.data
set group all mass {m:e}
{pair}
neighbor {skin:e} bin
neigh_modify delay 0 every 1 check yes
timestep {dt:.17e}
fix integrate all nve/sphere disc
fix flat all enforce2d
# The piston: two parabolas, lowest (-A) at phase 0, highest (0) at phase 1/2.
variable phase equal time*{f:e}-floor(time*{f:e})
variable yp equal \"(v_phase<0.25||v_phase>=0.75)*(-{a:e}+8*{a:e}*(v_phase-round(v_phase))^2)-(v_phase>=0.25&&v_phase<0.75)*8*{a:e}*(v_phase-0.5)^2\"
region piston plane 0 0 0 0 1 0 side in move NULL v_yp NULL
region lid plane 0 {lid:.17e} 0 0 -1 0 side in
fix piston all wall/gran/region {wall} region piston contacts
fix lid all wall/gran/region {wall} region lid contacts
# Overlaps: with the walls (per disk), and between disks (closest pair).
variable rad equal {rad:e}
variable opist atom v_rad-(y-v_yp)
variable olid atom y+v_rad-{lid:.17e}
compute pairs all pair/local dist
compute closest all reduce min c_pairs
compute wallov all reduce max v_opist v_olid
variable odisk equal {d:e}-c_closest
compute ke all ke
thermo_style custom step time c_ke c_wallov[1] c_wallov[2] v_odisk
thermo_modify norm no lost error
thermo {thermo_every}
run {skip_steps}
# Contacts begun: a wall's contact flag now, that was 0 the step before (fix was, stored
# after the averages read it).
variable pon atom f_piston[1]*(1-f_was[1])
variable lon atom f_lid[1]*(1-f_was[2])
compute walls all reduce sum f_piston[3] f_lid[3] v_pon v_lon
fix cycles all ave/time 1 {steps_per_cycle} {steps_per_cycle} c_walls[1] c_walls[2] c_walls[3] c_walls[4] c_ke file cycles.txt
fix was all store/state 1 f_piston[1] f_lid[1]
run {run_steps}
",
        env!("CARGO_PKG_VERSION"),
        format_args!("{} disks, seed {}", scene.count, scene.seed),
        spc = contact_disk / dt,
        skin = 0.3 * d,
        rad = 0.5 * d,
        skip_steps = skip_cycles * steps_per_cycle,
        run_steps = cycles * steps_per_cycle,
    );
    Ok(Export {
        input,
        data,
        settings: s,
        dt,
        steps_per_cycle,
        skip_cycles,
        cycles,
        thermo_every,
        contact_disk,
        contact_wall,
        gamma_disk,
        gamma_wall,
    })
}

impl Export {
    /// Write `in.lammps` and `scene.data` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<(), DemError> {
        std::fs::create_dir_all(dir).map_err(|source| DemError::Io {
            what: "create",
            path: dir.into(),
            source,
        })?;
        for (name, text) in [("in.lammps", &self.input), ("scene.data", &self.data)] {
            let path = dir.join(name);
            std::fs::write(&path, text).map_err(|source| DemError::Io {
                what: "write",
                path,
                source,
            })?;
        }
        Ok(())
    }
}

/// What a DEM run measured: the event-driven run's quantities, per cycle and averaged.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct DemResult {
    pub pressure_lid: Real,
    pub pressure_lid_err: Real,
    pub pressure_piston: Real,
    pub pressure_piston_err: Real,
    pub rate_lid: Real,
    pub rate_lid_err: Real,
    pub rate_piston: Real,
    pub rate_piston_err: Real,
    pub temperature: Real,
    pub temperature_err: Real,
    /// Largest overlap seen with a wall and between two disks, over every logged step (m).
    pub max_wall_overlap: Real,
    pub max_disk_overlap: Real,
    /// Mean kinetic energy per disk of each measured cycle (J), to see a blow-up.
    pub temperature_per_cycle: Vec<Real>,
    pub cycles: usize,
    /// Seconds of LAMMPS's run loops (one process, one core), and per simulated cycle,
    /// transient included.
    pub cpu_seconds: Real,
    pub cpu_per_cycle: Real,
}

/// The `lmp` binary: `VIBROBOX_LMP`, else `lmp` on the path.
pub fn lmp_program() -> String {
    std::env::var("VIBROBOX_LMP").unwrap_or_else(|_| "lmp".into())
}

/// Whether `lmp` can be started (its `-h` exits 0).
pub fn lammps_available() -> bool {
    Command::new(lmp_program())
        .arg("-h")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// The seconds LAMMPS spent in its runs, from its log's "Loop time of T on 1 procs" lines:
/// one process on one core, so its CPU time (set-up and input parsing left out).
fn loop_seconds(log: &str) -> Real {
    log.lines()
        .filter_map(|l| l.strip_prefix("Loop time of "))
        .filter_map(|l| l.split_whitespace().next()?.parse::<Real>().ok())
        .sum()
}

/// Export `scene` into `dir`, run LAMMPS there (one process, one core) and read its output.
/// A run that loses atoms or ends in an error is [`DemError::Failed`] with LAMMPS's message.
pub fn run(scene: &Scene, s: DemSettings, dir: &Path) -> Result<DemResult, DemError> {
    run_export(scene, &export(scene, s)?, dir)
}

/// [`run`] with the input `ex` already exported from `scene` (a caller that read the input,
/// e.g. to fingerprint it, need not export it again).
pub fn run_export(scene: &Scene, ex: &Export, dir: &Path) -> Result<DemResult, DemError> {
    ex.write(dir)?;
    let program = lmp_program();
    let out = Command::new(&program)
        .args(["-in", "in.lammps", "-log", "log.lammps", "-screen", "none"])
        .current_dir(dir)
        .env("OMP_NUM_THREADS", "1")
        .output()
        .map_err(|source| DemError::NoLammps {
            program: program.clone(),
            source,
        })?;
    let log_path = dir.join("log.lammps");
    let log = std::fs::read_to_string(&log_path).unwrap_or_default();
    if !out.status.success() || log.contains("ERROR") {
        let message = log
            .lines()
            .chain(String::from_utf8_lossy(&out.stderr).lines())
            .find(|l| l.contains("ERROR"))
            .unwrap_or("no ERROR line in the log")
            .trim()
            .to_string();
        return Err(DemError::Failed {
            dir: dir.into(),
            status: out.status.to_string(),
            message,
        });
    }
    let path = dir.join("cycles.txt");
    let text = std::fs::read_to_string(&path).map_err(|source| DemError::Io {
        what: "read",
        path: path.clone(),
        source,
    })?;
    let mut rows: Vec<[Real; 5]> = Vec::new();
    for line in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let v: Vec<Real> = line
            .split_whitespace()
            .skip(1)
            .map(|x| x.parse::<Real>())
            .collect::<Result<_, _>>()
            .map_err(|e| DemError::Output {
                path: path.clone(),
                why: format!("line {line:?}: {e}"),
            })?;
        if v.len() != 5 {
            return Err(DemError::Output {
                path: path.clone(),
                why: format!("line {line:?}: expected 5 values after the step"),
            });
        }
        rows.push([v[0], v[1], v[2], v[3], v[4]]);
    }
    if rows.is_empty() {
        return Err(DemError::Output {
            path,
            why: "no measured cycle".into(),
        });
    }
    let (max_wall, max_disk) = overlaps(&log);
    let cpu = loop_seconds(&log);
    let l = scene.width;
    let spc = ex.steps_per_cycle as Real;
    let f = 1.0 / (ex.dt * spc);
    let n = scene.count as Real;
    let col = |k: usize, scale: Real| -> Vec<Real> { rows.iter().map(|r| r[k] * scale).collect() };
    let mean = |v: &[Real]| v.iter().sum::<Real>() / v.len() as Real;
    let pis = col(0, 1.0 / l);
    let lid = col(1, -1.0 / l);
    let cl = col(2, spc * f);
    let cu = col(3, spc * f);
    let t = col(4, 1.0 / n);
    let total_cycles = (ex.skip_cycles + ex.cycles) as Real;
    Ok(DemResult {
        pressure_lid: mean(&lid),
        pressure_lid_err: block_error(&lid),
        pressure_piston: mean(&pis),
        pressure_piston_err: block_error(&pis),
        rate_lid: mean(&cu),
        rate_lid_err: block_error(&cu),
        rate_piston: mean(&cl),
        rate_piston_err: block_error(&cl),
        temperature: mean(&t),
        temperature_err: block_error(&t),
        max_wall_overlap: max_wall,
        max_disk_overlap: max_disk,
        cycles: rows.len(),
        temperature_per_cycle: t,
        cpu_seconds: cpu,
        cpu_per_cycle: cpu / total_cycles,
    })
}

/// The largest wall and disk overlaps in the thermo lines of a LAMMPS log (columns: step,
/// time, ke, piston overlap, lid overlap, disk overlap).
fn overlaps(log: &str) -> (Real, Real) {
    let mut wall = Real::NEG_INFINITY;
    let mut disk = Real::NEG_INFINITY;
    let mut inside = false;
    for line in log.lines() {
        if line.trim_start().starts_with("Step") {
            inside = true;
            continue;
        }
        if line.starts_with("Loop time") {
            inside = false;
            continue;
        }
        if !inside {
            continue;
        }
        let v: Vec<Real> = line
            .split_whitespace()
            .filter_map(|x| x.parse().ok())
            .collect();
        if v.len() == 6 {
            wall = wall.max(v[3]).max(v[4]);
            disk = disk.max(v[5]);
        }
    }
    (wall, disk)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Hookean contact's restitution and duration: r = exp(−γ t_c/2) and t_c = π/ω with
    /// ω² = k/m_eff − γ²/4 (the damped oscillator), for the γ this gives.
    #[test]
    fn hooke_gives_the_restitution_asked_for() {
        for (k, m, r) in [(1e5, 3e-5, 0.95), (1e4, 1.5e-5, 0.5), (1e6, 3e-5, 0.999)] {
            let (g, tc) = hooke(k, m, r);
            let w = (k / m - g * g / 4.0).sqrt();
            assert!((tc - std::f64::consts::PI / w).abs() < 1e-12 * tc);
            assert!(((-g * tc / 2.0).exp() - r).abs() < 1e-12);
        }
        // Measured in LAMMPS 29 Sep 2021 (one disk against a wall/gran/region lid,
        // k = 1e5 N/m, gamma_n = 1000 1/s, dt = 1e-7 s): rebound 0.97317 of 1 m/s.
        let (g, _) = hooke(1e5, 3e-5, 0.97317);
        assert!((g - 1000.0).abs() < 0.5, "{g}");
    }

    #[test]
    fn export_refuses_what_has_no_counterpart() {
        let s = DemSettings {
            contact: Contact::Hooke,
            stiffness: 1e5,
            steps_per_contact: 25.0,
        };
        let e = export(&Scene::default(), s).unwrap_err();
        assert!(
            e.to_string().contains("r(v) has no Hookean counterpart"),
            "{e}"
        );
        let c = Scene::from_toml("[restitution]\nlaw = \"constant\"\nr = 0.95\n").unwrap();
        let hertz = DemSettings {
            contact: Contact::Hertz,
            stiffness: 1e9,
            ..s
        };
        let e = export(&c, hertz).unwrap_err();
        assert!(
            e.to_string()
                .contains("only r(v) has a Hertzian counterpart"),
            "{e}"
        );
        let x = export(&c, s).unwrap();
        assert_eq!(
            x.data.lines().filter(|l| l.ends_with(" 0 0 0 0")).count(),
            500
        );
        assert!((x.dt * x.steps_per_cycle as Real - 0.05).abs() < 1e-15);
        assert!(x.contact_disk / x.dt >= 25.0 && x.contact_disk / x.dt < 25.1);
        assert!((x.contact_wall / x.contact_disk - 2f64.sqrt()).abs() < 1e-3);
        let bad = DemSettings {
            stiffness: -1.0,
            ..s
        };
        assert!(export(&c, bad)
            .unwrap_err()
            .to_string()
            .contains("stiffness"));
    }

    /// An elastic Hertzian contact (η0 = 0) returns at the speed it came in (to 10⁻⁹) and lasts
    /// 2.9433·x_max/v with x_max = (5 m_eff v²/(4 k √R))^(2/5) (Landau & Lifshitz, Theory of
    /// Elasticity §9; the integral 2√π Γ(7/5)/Γ(9/10)), to 10⁻⁵.
    #[test]
    fn an_elastic_hertz_contact_lasts_as_landau_and_lifshitz_say() {
        for (k, r, m, v) in [(1e9, 5e-4, 1.5e-5, 0.3), (1e8, 1e-3, 3e-5, 2.0)] {
            let (e, t) = hertz_impact(k, r, m, 0.0, v);
            assert!((e - 1.0).abs() < 1e-9, "{e}");
            let x_max = (1.25 * m * v * v / (k * Real::sqrt(r))).powf(0.4);
            let want = 2.943_30 * x_max / v;
            assert!((t / want - 1.0).abs() < 1e-5, "{t} against {want}");
        }
    }

    /// Weak viscoelastic damping: with the force written as ρ ξ^(3/2) + (3/2) A ρ ξ^(1/2) ξ̇,
    /// e = 1 + Σ h_k (β^(1/2) v^(1/10))^k with β = (3/2) A (ρ/m_eff)^(2/5), h1 = h3 = 0,
    /// h2 = −C1 = −1.15344, h4 = C2 = 0.79826 (Schwager & Pöschel 2008, Phys. Rev. E 78,
    /// 051304; Ramírez et al. 1999): 1 − e = C1 q − C2 q² with q = β v^(1/5). LAMMPS's η0 is
    /// (3/2) A ρ/(m_eff √R) with ρ = k √R, so β = η0 m_eff √R/ρ · (ρ/m_eff)^(2/5). The
    /// integrated contact agrees to 0.3% of 1 − e at 1 − e ≈ 2·10⁻⁴ and 6·10⁻³.
    #[test]
    fn weak_viscoelastic_damping_gives_the_schwager_poschel_series() {
        let (k, r, m) = (1e9, 5e-4, 1.5e-5);
        let rho = k * Real::sqrt(r);
        for (eta, v) in [(2e5, 0.3), (2e6, 0.1)] {
            let beta = eta * m * Real::sqrt(r) / rho * (rho / m).powf(0.4);
            let q = beta * Real::powf(v, 0.2);
            let want = 1.153_44 * q - 0.798_26 * q * q;
            let (e, _) = hertz_impact(k, r, m, eta, v);
            assert!(
                ((1.0 - e) / want - 1.0).abs() < 3e-3,
                "1 - e = {} against {want}",
                1.0 - e
            );
        }
    }

    /// The calibration: e(v0) = r0 for disk pairs and for walls, and below v0 the contact
    /// follows 1 − e ∝ v^(1/5), the paper's r(v) below v0, within 4% of 1 − e at v0/100
    /// (the series' next term). r0 = 1 (a valid scene) is an elastic contact, η0 = 0.
    #[test]
    fn hertz_damping_is_calibrated_to_r0_at_v0() {
        let (k, d, m, r0, v0) = (1e9, 2e-3, 3e-5, 0.95, 0.3);
        for (r_eff, m_eff) in [(0.25 * d, 0.5 * m), (0.5 * d, m)] {
            let eta = hertz_damping(k, r_eff, m_eff, r0, v0);
            let (e, _) = hertz_impact(k, r_eff, m_eff, eta, v0);
            assert!((e - r0).abs() < 1e-9, "{e}");
            let v = v0 / 100.0;
            let (e, _) = hertz_impact(k, r_eff, m_eff, eta, v);
            let paper = (1.0 - r0) * Real::powf(v / v0, 0.2);
            assert!(
                ((1.0 - e) / paper - 1.0).abs() < 0.04,
                "{} against {paper}",
                1.0 - e
            );
            assert_eq!(hertz_damping(k, r_eff, m_eff, 1.0, v0), 0.0);
        }
        let s = DemSettings {
            contact: Contact::Hertz,
            stiffness: 1e9,
            steps_per_contact: 25.0,
        };
        let x = export(&Scene::default(), s).unwrap();
        assert!(x.input.contains("pair_style granular"), "{}", x.input);
        assert!(x.input.contains("damping viscoelastic"));
        assert!(x.input.contains("wall/gran/region granular hertz"));
        assert!(x.contact_disk / x.dt >= 25.0 && x.contact_disk / x.dt < 25.1);
    }
}
