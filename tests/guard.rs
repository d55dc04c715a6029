//! The collapse guard's defaults (issue 15; `docs/accuracy.md`): on for every inelastic law,
//! as the speed rule (an impact slower than λ·V is elastic, λ = 1e-4), so that
//!
//! - r(v) runs alter almost no collision (r → 1 as v → 0 keeps clusters from collapsing:
//!   McNamara & Falcon, Sec. II, citing Goldman et al. 1998; only a disk carried by the piston
//!   meets the threshold, where unguarded r(v) runs stall);
//! - constant-r runs keep the exact scaling of dimensional analysis, T, P ∝ V² and C_up ∝ V
//!   (McNamara & Falcon, Sec. IV and Fig. 6a: with constant r the drive period is the only
//!   time scale), which a guard with a time or speed fixed in SI units breaks;
//! - the guard's bias is below the statistics of these runs, while the old TC guard at a
//!   fixed t_c = 1e-5 s is not;
//! - without a guard, constant r stalls, and says so naming the key that fixes it.

use std::process::Command;
use vibrobox::model::scene::{Guard, DEFAULT_SCENE_TOML};
use vibrobox::observe::{Measurements, Observer};
use vibrobox::{Engine, RunEnd, Scene};

fn scene(sets: &[&str]) -> Scene {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scene::from_toml_with(DEFAULT_SCENE_TOML, &sets).unwrap()
}

fn measure(scene: &Scene) -> Measurements {
    let mut e = Engine::new(scene).unwrap();
    let mut obs = Observer::new(scene);
    assert_eq!(e.run(scene.duration, &mut obs).unwrap(), RunEnd::Completed);
    e.finish(&mut obs).unwrap();
    obs.measurements()
}

const CONSTANT: [&str; 2] = ["restitution.law=constant", "restitution.r=0.95"];

#[test]
fn auto_guard_is_off_for_elastic_and_the_speed_rule_otherwise() {
    let Guard::Speed { threshold } = scene(&[]).guard else {
        panic!("the paper's scene, r(v): the speed rule")
    };
    assert!(
        (threshold - 2e-4).abs() < 1e-18,
        "1e-4 × V = 2 m/s: {threshold}"
    );
    assert_eq!(scene(&["restitution.law=elastic"]).guard, Guard::Off);
    let c = scene(&CONSTANT);
    let Guard::Speed { threshold } = c.guard else {
        panic!("constant r < 1 needs the guard: {:?}", c.guard)
    };
    assert!((threshold - 1e-4 * 2.0).abs() < 1e-18, "{threshold}");
    // The threshold follows the piston's speed: at V = 1 m/s it is half that at 2 m/s.
    let Guard::Speed { threshold: slow } =
        scene(&[CONSTANT[0], CONSTANT[1], "drive.velocity=1"]).guard
    else {
        panic!()
    };
    assert!((slow / threshold - 0.5).abs() < 1e-12);
    // The TC rule is chosen by its keys, its t_c by the drive period.
    let Guard::Tc { contact_time } = scene(&[
        CONSTANT[0],
        CONSTANT[1],
        "collapse_guard.contact_fraction=1e-6",
    ])
    .guard
    else {
        panic!()
    };
    assert!((contact_time - 1e-6 * 0.05).abs() < 1e-20);
    // The default r(v) run alters hardly any collision (none in these 40 cycles).
    let m = measure(&scene(&["run.cycles=40", "run.skip_cycles=2"]));
    assert!(
        m.guarded_collisions as f64 <= 1e-5 * m.collisions.total as f64,
        "{m:?}"
    );
    assert!(m.collisions.total > 140_000, "{:?}", m.collisions);
}

/// θ = ln(q(3)/q(1)) / ln 3 from two runs at V = 1 and 3 m/s, with its standard error.
fn exponent(a: f64, ea: f64, b: f64, eb: f64) -> (f64, f64) {
    let theta = (b / a).ln() / 3f64.ln();
    let err = ((ea / a).powi(2) + (eb / b).powi(2)).sqrt() / 3f64.ln();
    (theta, err)
}

/// Fig. 6a's exact exponents, at a dense n where the old fixed t_c = 1e-5 s gave θ_P = 2.105
/// and θ_T = 2.125 at n = 12 (issue 15). Tolerance: 4 standard errors of θ, which must
/// itself be below 0.01 so that a deviation like the old guard's (≥ 0.07 here) cannot pass.
#[test]
fn constant_r_scales_exactly_with_v_under_the_default_guard() {
    let run = |v: &str, guard: &[&str]| {
        let mut sets = vec![
            CONSTANT[0],
            CONSTANT[1],
            "particles.layers=10",
            "run.cycles=160",
            "run.skip_cycles=10",
            v,
        ];
        sets.extend_from_slice(guard);
        measure(&scene(&sets))
    };
    let check = |guard: &[&str]| {
        let slow = run("drive.velocity=1", guard);
        let fast = run("drive.velocity=3", guard);
        let p = exponent(
            slow.pressure_lid,
            slow.pressure_lid_err,
            fast.pressure_lid,
            fast.pressure_lid_err,
        );
        let t = exponent(
            slow.temperature,
            slow.temperature_err,
            fast.temperature,
            fast.temperature_err,
        );
        let c = exponent(
            slow.rate_lid,
            slow.rate_lid_err,
            fast.rate_lid,
            fast.rate_lid_err,
        );
        eprintln!("{guard:?}: θ_P = {p:.4?}, θ_T = {t:.4?}, θ_Cup = {c:.4?}");
        (p, t, c)
    };
    let (p, t, c) = check(&[]);
    for ((theta, err), want, name) in [(p, 2.0, "θ_P"), (t, 2.0, "θ_T"), (c, 1.0, "θ_Cup")] {
        assert!(err < 0.01, "{name}: the test lost its power (σ = {err})");
        assert!(
            (theta - want).abs() < 4.0 * err,
            "{name} = {theta} ± {err}, expected {want}"
        );
    }
    // The same check fails for the old default, a t_c fixed in seconds.
    let (p_old, t_old, _) = check(&["collapse_guard.contact_time=1e-5"]);
    assert!((p_old.0 - 2.0).abs() > 4.0 * p_old.1, "{p_old:?}");
    assert!((t_old.0 - 2.0).abs() > 4.0 * t_old.1, "{t_old:?}");
}

/// The default's bias on P_lid, C_up and T at n = 5, V = 3 m/s against a threshold ten times
/// lower: within 3 combined standard errors of two 400-cycle runs (about 0.5% for P); the
/// old TC guard at a fixed t_c = 1e-5 s is 4.4% off here (docs/accuracy.md) and fails the
/// same bound.
/// C_low is left out: with constant r a disk carried by the piston chatters, and the number
/// of its (guarded) bounces grows without bound as t_c → 0 (docs/accuracy.md).
#[test]
fn default_guard_bias_is_below_the_statistics_and_the_old_one_is_not() {
    let run = |guard: &str| {
        measure(&scene(&[
            CONSTANT[0],
            CONSTANT[1],
            "drive.velocity=3",
            "run.cycles=410",
            "run.skip_cycles=10",
            guard,
        ]))
    };
    let reference = run("collapse_guard.speed_fraction=1e-5");
    let within = |m: &Measurements| {
        let q = [
            (
                m.pressure_lid,
                m.pressure_lid_err,
                reference.pressure_lid,
                reference.pressure_lid_err,
            ),
            (
                m.rate_lid,
                m.rate_lid_err,
                reference.rate_lid,
                reference.rate_lid_err,
            ),
            (
                m.temperature,
                m.temperature_err,
                reference.temperature,
                reference.temperature_err,
            ),
        ];
        q.iter()
            .map(|&(a, ea, b, eb)| (a - b).abs() / (ea * ea + eb * eb).sqrt())
            .collect::<Vec<f64>>()
    };
    let default = within(&run("collapse_guard.enabled=auto"));
    let old = within(&run("collapse_guard.contact_time=1e-5"));
    eprintln!("|bias| / σ: default {default:.2?}, old t_c = 1e-5 s {old:.2?}");
    assert!(default.iter().all(|z| *z < 3.0), "{default:?}");
    assert!(old[0] > 3.0 && old[2] > 3.0, "{old:?}");
}

/// r(v) with the guard off stalls at the reproduction's dilute corner (n = 0.5, V = 1 m/s:
/// a disk carried by the piston, its bounce speed falling to 1e-8 m/s; with seed 17 at
/// t = 2.821 s), and the default guard runs the same scene to the end. The event is rare and
/// its time a matter of the trajectory: with the platform's `pow` (before 2026-12-24) seed 1
/// stalled at t = 12.506 s and seed 17 at 158 s; over 120 seeds of 300 s the two numerics
/// stall at the same rate within its error (docs/accuracy.md).
#[test]
fn r_of_v_stalls_on_the_piston_without_a_guard_and_not_with_the_default() {
    let sets = [
        "particles.layers=0.5",
        "drive.velocity=1",
        "run.cycles=130",
        "run.skip_cycles=10",
        "seed=17",
    ];
    let unguarded = [&sets[..], &["collapse_guard.enabled=false"]].concat();
    let s = scene(&unguarded);
    let mut e = Engine::new(&s).unwrap();
    let mut obs = Observer::new(&s);
    match e.run(s.duration, &mut obs) {
        Err(vibrobox::EngineError::Stalled { time, .. }) => {
            assert!((time - 2.821).abs() < 0.01, "stalled at {time}")
        }
        other => panic!("expected the stall at t = 2.821 s, got {other:?}"),
    }
    let m = measure(&scene(&sets));
    assert!(m.guarded_collisions > 0, "the guard held the carried disk");
}

/// Constant r = 0.95 with the guard off collapses in the paper's scene (t ≈ 21.8 s at n = 5,
/// seed 1): `simulate` exits 2 with the stall named and the key that prevents it.
#[test]
fn constant_r_without_guard_stalls_with_a_clear_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_vibrobox"))
        .args([
            "simulate",
            "-q",
            "--record",
            "none",
            "--cycles",
            "1000",
            "--set",
            "restitution.law=constant",
            "--set",
            "restitution.r=0.95",
            "--set",
            "collapse_guard.enabled=false",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("the simulation stalled at t = 2.17"), "{err}");
    assert!(err.contains("inelastic collapse"), "{err}");
    assert!(err.contains("collapse_guard.enabled"), "{err}");
}
