//! Soft-sphere DEM of the same scene in LAMMPS, the engine a DEM user would pick: the input
//! (`vibrobox export lammps`), running `lmp`, and reading its output back as measurements.
//!
//! The model is LAMMPS's Hookean spring–dashpot (`pair gran/hooke`, `fix wall/gran/region
//! hooke`) with no tangential force, so disks stay frictionless and do not spin, as in the
//! event-driven model. Its restitution does not depend on the impact speed: for a contact of
//! effective mass m_eff, ω₀² = k_n/m_eff, ω = √(ω₀² − γ_n²/4), the contact lasts
//! t_c = π/ω and r = exp(−γ_n t_c/2). Given r, γ_n = −2ω ln r/π with
//! ω = ω₀/√(1 + (ln r/π)²). Disk pairs have m_eff = m/2 and walls m_eff = m, so each has its
//! own γ_n and contact time. So only a constant-r scene has a DEM counterpart.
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

/// The DEM parameters: the normal stiffness and the time step as a fraction of a contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DemSettings {
    /// k_n (N/m), the same for disk pairs and walls.
    pub stiffness: Real,
    /// Time steps per disk–disk contact (t_c / dt); LAMMPS's guidance is at least 20–50.
    pub steps_per_contact: Real,
}

/// The contact of one Hookean pair: damping γ_n (1/s) and duration t_c (s) for restitution r.
pub fn hooke(stiffness: Real, m_eff: Real, r: Real) -> (Real, Real) {
    let w0 = (stiffness / m_eff).sqrt();
    let lr = r.ln() / std::f64::consts::PI;
    let w = w0 / (1.0 + lr * lr).sqrt();
    let gamma = -2.0 * w * r.ln() / std::f64::consts::PI;
    (gamma, std::f64::consts::PI / w)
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
    /// Disk–disk and disk–wall contact durations (s) and damping rates (1/s).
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
    let r = match scene.restitution {
        Restitution::Constant(r) => r,
        Restitution::Elastic => 1.0,
        Restitution::Velocity { .. } => {
            return Err(DemError::Unsupported(
                "the Hookean contact's restitution does not depend on the impact speed, so \
                 r(v) has no LAMMPS counterpart: use restitution.law = \"constant\""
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
    let (gamma_disk, contact_disk) = hooke(s.stiffness, 0.5 * m, r);
    let (gamma_wall, contact_wall) = hooke(s.stiffness, m, r);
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
    let k = s.stiffness;
    let mut input = String::new();
    let _ = write!(
        input,
        "# Written by `vibrobox export lammps` (vibrobox {}, {}): the scene's disks as soft frictionless
# disks, Hookean spring-dashpot, constant restitution r = {r}.
# k_n = {k:e} N/m; disk pairs: t_c = {contact_disk:e} s, gamma_n = {gamma_disk:e} 1/s;
# walls: t_c = {contact_wall:e} s, gamma_n = {gamma_wall:e} 1/s.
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
pair_style gran/hooke {k:e} 0 {gamma_disk:e} 0 0 0
pair_coeff * *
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
fix piston all wall/gran/region hooke {k:e} 0 {gamma_wall:e} 0 0 0 region piston contacts
fix lid all wall/gran/region hooke {k:e} 0 {gamma_wall:e} 0 0 0 region lid contacts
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
#[derive(Debug, Clone, Default, serde::Serialize)]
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
    let ex = export(scene, s)?;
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
            stiffness: 1e5,
            steps_per_contact: 25.0,
        };
        let e = export(&Scene::default(), s).unwrap_err();
        assert!(
            e.to_string().contains("r(v) has no LAMMPS counterpart"),
            "{e}"
        );
        let c = Scene::from_toml("[restitution]\nlaw = \"constant\"\nr = 0.95\n").unwrap();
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
}
