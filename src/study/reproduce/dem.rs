//! The independent model of issue 29, item 2: LAMMPS with a Hertzian contact and viscoelastic
//! damping (`vibrobox export lammps --contact hertz`: 1 − e ∝ v^(1/5), calibrated to
//! e(v0) = r0, the paper's r(v) below v0), run at the dense layer count and a few V. Its law
//! is not r(v) above v0, so it is compared with the event-driven run of its own law (the
//! `dem-twin` sweep, [`Protocol::viscoelastic_branch`]): if the two agree, the event-driven
//! method (instantaneous binary collisions, the collapse guard) does not set the exponents,
//! and what separates them from r(v)'s is the law (the diagnosis's `dem_sentence`).
//!
//! Each run is the `velocity-law` point's scene (same disks, same initial state) for
//! [`Protocol::dem_cycles`] cycles, the first [`Protocol::dem_skip_cycles`] left out: the
//! length of `--quick`, whose θ_Cup at n = 10 (0.835) the 6400-cycle runs confirm (0.832), at
//! a tenth of a core-hour a run. Its result is kept in `DIR/dem/NAME/result.json` with the
//! FNV-1a of the LAMMPS input it ran, and reused while the input is the same; LAMMPS's
//! log (a line every two steps, hundreds of MB) and the data file (rewritten from the
//! scene) are deleted. Without `lmp` the stage is skipped and the report says so.
//!
//! What the model does not share with r(v): above v0 the viscoelastic e stays near
//! 1 − (1 − r0)(v/v0)^(1/5) (0.92 at 3 m/s) where r(v) falls plastically (0.53), so the
//! piston's impacts, faster than v0, are gentler than the event-driven run's; contacts last
//! about 3·10⁻⁵ s (k_n = 10⁹ Pa, softer than steel's 10¹¹) and a disk can touch several others
//! at once.

use super::points::close;
use super::Protocol;
use crate::model::scene::Scene;
use crate::study::accuracy::lammps::{self, Contact, DemResult, DemSettings};
use crate::study::sweep::Sweep;
use std::path::Path;

/// One DEM run of the stage, as kept in its `result.json`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct DemPoint {
    pub layers: f64,
    pub velocity: f64,
    /// FNV-1a (hex) of the `in.lammps` it ran: a kept result is reused only for the same one.
    pub input_fnv: String,
    pub stiffness: f64,
    pub steps_per_contact: f64,
    pub dt: f64,
    pub steps_per_cycle: u64,
    pub skip_cycles: u64,
    pub cycles: u64,
    /// η0 (1/(s·m)) of disk pairs and of the walls.
    pub eta_disk: f64,
    pub eta_wall: f64,
    pub result: DemResult,
}

/// What the stage has: its runs, and why any are missing.
#[derive(Debug, Clone, Default)]
pub struct DemRuns {
    pub points: Vec<DemPoint>,
    /// Why runs of the protocol are missing (no `lmp`, a failed run), for the report.
    pub missing: Vec<String>,
}

/// The settings every run of the stage uses: LAMMPS's Hertzian contact at its default
/// stiffness, 25 steps a disk–disk contact (the accuracy study's resolution).
pub fn settings() -> DemSettings {
    DemSettings {
        contact: Contact::Hertz,
        stiffness: lammps::default_stiffness(Contact::Hertz),
        steps_per_contact: 25.0,
    }
}

/// Run (or reuse) the stage's runs: the `velocity-law` points at [`Protocol::dem_layers`] and
/// each of [`Protocol::dem_velocities`], `jobs` LAMMPS processes at a time (one core each).
/// `stop` is checked before each run (a run in flight finishes, or dies with the terminal's
/// Ctrl-C, and leaves no result).
pub fn run(
    protocol: &Protocol,
    velocity_law: &Sweep,
    out: &Path,
    jobs: usize,
    stop: &std::sync::atomic::AtomicBool,
) -> DemRuns {
    let done = crate::study::par::map(&protocol.dem_velocities, jobs, |&v| {
        one(protocol.dem_layers, v, protocol, velocity_law, out, stop)
            .map_err(|why| format!("n = {}, V = {v} m/s: {why}", protocol.dem_layers))
    });
    let mut runs = DemRuns::default();
    for r in done {
        match r {
            Ok(p) => runs.points.push(p),
            Err(why) => runs.missing.push(why),
        }
    }
    runs
}

/// The `velocity-law` point's scene at `n` layers and `v`, run for the stage's cycles.
fn scene(protocol: &Protocol, velocity_law: &Sweep, n: f64, v: f64) -> Result<Scene, String> {
    let point = velocity_law
        .points
        .iter()
        .find(|p| {
            close(p.scene.layers(), n) && p.scene.drive().is_some_and(|d| close(d.top_speed(), v))
        })
        .ok_or("no velocity-law point there")?;
    let mut scene = point.scene.clone();
    let f = scene.drive().ok_or("not a vibrated box")?.frequency;
    scene.duration = protocol.dem_cycles / f;
    scene.skip = protocol.dem_skip_cycles / f;
    Ok(scene)
}

/// The run at `n` layers and `v`: kept, or run now.
fn one(
    n: f64,
    v: f64,
    protocol: &Protocol,
    velocity_law: &Sweep,
    out: &Path,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<DemPoint, String> {
    let s = settings();
    let scene = scene(protocol, velocity_law, n, v)?;
    let dir = out.join("dem").join(format!("hertz-n{n}-V{v}"));
    let ex = lammps::export(&scene, s).map_err(|e| e.to_string())?;
    let fnv = format!("{:016x}", crate::hash::fnv1a(ex.input.as_bytes()));
    let file = dir.join("result.json");
    if let Some(kept) = std::fs::read_to_string(&file)
        .ok()
        .and_then(|t| serde_json::from_str::<DemPoint>(&t).ok())
        .filter(|p| p.input_fnv == fnv)
    {
        return Ok(kept);
    }
    if stop.load(std::sync::atomic::Ordering::SeqCst) {
        return Err("interrupted".into());
    }
    if !lammps::lammps_available() {
        return Err(format!(
            "not run, `{}` not found (install Debian's `lammps`, or set VIBROBOX_LMP)",
            lammps::lmp_program()
        ));
    }
    eprintln!(
        "dem: LAMMPS, Hertzian contact, n = {n}, V = {v} m/s, {} cycles of {} steps (one core)",
        ex.skip_cycles + ex.cycles,
        ex.steps_per_cycle
    );
    let result = lammps::run_export(&scene, &ex, &dir).map_err(|e| e.to_string())?;
    for big in ["log.lammps", "scene.data"] {
        let _ = std::fs::remove_file(dir.join(big));
    }
    let p = DemPoint {
        layers: n,
        velocity: v,
        input_fnv: fnv,
        stiffness: s.stiffness,
        steps_per_contact: s.steps_per_contact,
        dt: ex.dt,
        steps_per_cycle: ex.steps_per_cycle,
        skip_cycles: ex.skip_cycles,
        cycles: ex.cycles,
        eta_disk: ex.gamma_disk,
        eta_wall: ex.gamma_wall,
        result,
    };
    let text = serde_json::to_string_pretty(&p).map_err(|e| e.to_string())?;
    std::fs::write(&file, text + "\n")
        .map_err(|e| format!("ran, but {} could not be written: {e}", file.display()))?;
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::super::points::Points;
    use super::*;

    /// A run with exact power laws, C_up = 1000·V^0.8 and P = 0.01·V, at V = 1, 2, 3 m/s.
    fn synthetic(v: f64) -> DemPoint {
        DemPoint {
            layers: 10.0,
            velocity: v,
            input_fnv: String::new(),
            stiffness: 1e9,
            steps_per_contact: 25.0,
            dt: 1e-6,
            steps_per_cycle: 1000,
            skip_cycles: 20,
            cycles: 80,
            eta_disk: 5e7,
            eta_wall: 3e7,
            result: DemResult {
                rate_lid: 1000.0 * v.powf(0.8),
                rate_lid_err: 1.0,
                pressure_lid: 0.01 * v,
                pressure_lid_err: 1e-4,
                max_disk_overlap: 2e-7,
                max_wall_overlap: 1e-7,
                ..Default::default()
            },
        }
    }

    fn points<'a>(protocol: &'a Protocol, dem: &'a DemRuns) -> Points<'a> {
        Points {
            velocity_law: &[],
            constant_r: &[],
            gap: &[],
            profiles: &[],
            box_width: &[],
            guard_check: &[],
            seeds: &[],
            v0_scan: &[],
            tc_guard: &[],
            cluster_guard: &[],
            other_r: &[],
            dem_twin: &[],
            dem,
            protocol,
        }
    }

    /// The diagnosis reads the runs' exponents (known answers: 0.800 and 1.000, to the
    /// printed three decimals), names what is missing, and says nothing without the stage.
    #[test]
    fn the_dem_line_fits_the_runs_and_names_what_is_missing() {
        let protocol = Protocol::full();
        let dem = DemRuns {
            points: vec![synthetic(3.0), synthetic(1.0), synthetic(2.0)],
            missing: vec![],
        };
        let (line, sentence) = points(&protocol, &dem).dem_line().unwrap();
        let sentence = sentence.unwrap();
        assert!(
            sentence.contains("θ_Cup = 0.800, θ_P = 1.000; without the event-driven run"),
            "{sentence}"
        );
        assert!(
            line.contains("θ_Cup = 0.800 ± 0.000, θ_P = 1.000 ± 0.000"),
            "{line}"
        );
        assert!(line.contains("V = 1 m/s: C_up = 1000 ± 1 1/s"), "{line}");
        assert!(line.contains("largest overlap 0.2 µm"), "{line}");
        let none = DemRuns {
            points: vec![],
            missing: vec!["n = 10, V = 2 m/s: not run, `lmp` not found".into()],
        };
        let (line, sentence) = points(&protocol, &none).dem_line().unwrap();
        assert!(sentence.is_none());
        assert!(
            line.contains("no run; missing: n = 10, V = 2 m/s: not run"),
            "{line}"
        );
        assert!(points(&protocol, &DemRuns::default()).dem_line().is_none());
    }

    /// The conclusion's sentence: the methods agree on one law within 0.05 or not, and when
    /// they agree and r(v)'s exponents differ, the law is named as the difference (the full
    /// protocol's numbers: the DEM 0.978 and 1.680).
    #[test]
    fn the_dem_sentence_separates_the_method_from_the_law() {
        use super::super::diagnosis::dem_sentence;
        let dem = (0.978, 1.680);
        let agree = dem_sentence(dem, Some((0.96, 1.70)), Some((0.838, 0.915)));
        assert!(
            agree.contains("agrees with LAMMPS's soft contacts within 0.05"),
            "{agree}"
        );
        assert!(agree.contains("against r(v)'s 0.838 and 0.915"), "{agree}");
        let same_law = dem_sentence(dem, Some((0.96, 1.70)), Some((0.97, 1.69)));
        assert!(!same_law.contains("r(v)'s"), "{same_law}");
        let apart = dem_sentence(dem, Some((0.90, 1.70)), Some((0.838, 0.915)));
        assert!(apart.contains("differ by more than 0.05"), "{apart}");
        assert!(dem_sentence(dem, None, None).contains("cannot tell the method from the law"));
    }

    /// A kept result is reused while the LAMMPS input it names is the one the scene exports
    /// (no `lmp` is started: the test needs none), and a stale one is not; a velocity the
    /// `velocity-law` sweep lacks is reported missing, naming the point.
    #[test]
    fn a_kept_dem_result_is_reused_only_for_the_same_input() {
        let out = std::env::temp_dir().join(format!("vibrobox-dem-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let mut protocol = Protocol::quick();
        protocol.dem_velocities = vec![2.0];
        let (name, file) = protocol
            .sweeps()
            .into_iter()
            .find(|s| s.0 == "velocity-law")
            .unwrap();
        let sw = super::super::sweep_file(&protocol, &out, name, &file, true).unwrap();
        let scene = scene(&protocol, &sw, 10.0, 2.0).unwrap();
        assert!((scene.duration * scene.drive().unwrap().frequency - 100.0).abs() < 1e-9);
        let ex = lammps::export(&scene, settings()).unwrap();
        let dir = out.join("dem").join("hertz-n10-V2");
        std::fs::create_dir_all(&dir).unwrap();
        let mut kept = synthetic(2.0);
        kept.input_fnv = format!("{:016x}", crate::hash::fnv1a(ex.input.as_bytes()));
        let text = serde_json::to_string_pretty(&kept).unwrap();
        std::fs::write(dir.join("result.json"), &text).unwrap();
        let stop = std::sync::atomic::AtomicBool::new(false);
        let runs = run(&protocol, &sw, &out, 1, &stop);
        assert_eq!(runs.points.len(), 1, "{:?}", runs.missing);
        assert_eq!(runs.points[0].result.rate_lid, kept.result.rate_lid);
        // A stale input: not reused (stopped before running it).
        kept.input_fnv = "0000000000000000".into();
        std::fs::write(
            dir.join("result.json"),
            serde_json::to_string(&kept).unwrap(),
        )
        .unwrap();
        stop.store(true, std::sync::atomic::Ordering::SeqCst);
        let runs = run(&protocol, &sw, &out, 1, &stop);
        assert!(runs.points.is_empty());
        assert_eq!(
            runs.missing,
            vec!["n = 10, V = 2 m/s: interrupted".to_string()]
        );
        protocol.dem_velocities = vec![0.7];
        let runs = run(&protocol, &sw, &out, 1, &stop);
        assert_eq!(
            runs.missing,
            vec!["n = 10, V = 0.7 m/s: no velocity-law point there".to_string()]
        );
        let _ = std::fs::remove_dir_all(&out);
    }
}
