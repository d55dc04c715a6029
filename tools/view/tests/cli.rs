//! User input that is wrong never panics: each case exits with a status and a message naming
//! what is wrong. A damaged recording is streamed up to the damage (status 1, like
//! `vibrobox inspect`). No Python needed.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use vibrobox::engine::Engine;
use vibrobox::model::scene::{Scene, DEFAULT_SCENE_TOML};
use vibrobox::record::{RecordMode, Recorder};

const VIEW: &str = env!("CARGO_BIN_EXE_vibrobox-view");

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vibrobox-view-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn view(args: &[&str]) -> (i32, String) {
    let out: Output = Command::new(VIEW)
        .args(args)
        .env("RERUN_ANALYTICS", "false")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    eprintln!("{args:?} -> {:?}\n{err}", out.status.code());
    (
        out.status.code().expect("exited, not killed by a signal"),
        err,
    )
}

fn record(path: &Path, cycles: u32) {
    let scene = Scene::from_toml_with(
        DEFAULT_SCENE_TOML,
        &[
            format!("run.cycles={cycles}"),
            "run.skip_cycles=0".into(),
            "seed=1".into(),
        ],
    )
    .unwrap();
    let mut engine = Engine::new(&scene).unwrap();
    let mut rec = Recorder::create(path, &scene, RecordMode::All).unwrap();
    engine.run(scene.duration, &mut rec).unwrap();
    engine
        .finish(&mut rec)
        .expect("the recorder reports no failure");
    rec.finish().unwrap();
}

#[test]
fn missing_and_foreign_files_are_named() {
    let d = dir("files");
    let rrd = d.join("out.rrd");
    let missing = d.join("nope.mcap");
    let (code, err) = view(&[missing.to_str().unwrap(), "--save", rrd.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("nope.mcap"), "{err}");
    let junk = d.join("junk.mcap");
    std::fs::write(&junk, b"this is not an MCAP file at all, not even close").unwrap();
    let (code, err) = view(&[junk.to_str().unwrap(), "--save", rrd.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("not a vibrobox recording"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_options_are_refused_with_their_name() {
    let d = dir("options");
    let mcap = d.join("run.mcap");
    record(&mcap, 1);
    let rrd = d.join("out.rrd");
    let m = mcap.to_str().unwrap();
    let r = rrd.to_str().unwrap();
    for (args, needle) in [
        (vec![m, "--save", r, "--fps", "0"], "--fps"),
        (vec![m, "--save", r, "--fps", "nan"], "--fps"),
        (vec![m, "--save", r, "--from", "-1"], "--from"),
        (
            vec![m, "--save", r, "--from", "0.04", "--to", "0.01"],
            "--to",
        ),
        (
            vec![m, "--save", r, "--ke-range", "1e-3:1e-6"],
            "--ke-range",
        ),
        (vec![m, "--save", r, "--ke-range", "junk"], "LOW:HIGH"),
        (vec![m, "--save", r, "--from", "10"], "no frames"),
        (
            vec!["live", "--set", "particles.diameter=-1", "--save", r],
            "particles.diameter",
        ),
        (
            vec!["live", "--set", "nonsense.key=1", "--save", r],
            "nonsense",
        ),
        (
            vec!["live", "/no/such/scene.toml", "--save", r],
            "/no/such/scene.toml",
        ),
    ] {
        let (code, err) = view(&args);
        assert_eq!(code, 2, "{args:?}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// A file cut short streams every chunk before the cut (the reader uses a chunk only once its
/// CRC holds, so the cut chunk itself is lost: 120 cycles make several chunks (a keyframe opens
/// one about every 18 cycles, and 2 MiB of format-2 collisions close one about every 40), and
/// each cut below leaves at least one whole).
#[test]
fn a_truncated_recording_is_streamed_up_to_the_damage() {
    let d = dir("damage");
    let mcap = d.join("run.mcap");
    record(&mcap, 120);
    let bytes = std::fs::read(&mcap).unwrap();
    for cut in [bytes.len() / 2, bytes.len() * 3 / 4, bytes.len() - 100] {
        let part = d.join(format!("cut{cut}.mcap"));
        std::fs::write(&part, &bytes[..cut]).unwrap();
        let rrd = d.join(format!("cut{cut}.rrd"));
        let (code, err) = view(&[part.to_str().unwrap(), "--save", rrd.to_str().unwrap()]);
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(code, 1, "cut at {cut}: {err}");
        assert!(
            err.contains("DAMAGED") || err.contains("INCOMPLETE"),
            "{err}"
        );
        assert!(std::fs::metadata(&rrd).unwrap().len() > 0);
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn spawning_without_a_viewer_says_how_to_get_one() {
    let d = dir("spawn");
    let mcap = d.join("run.mcap");
    record(&mcap, 1);
    let out = Command::new(VIEW)
        .arg(&mcap)
        .arg("--spawn")
        .env("PATH", d.join("empty-path"))
        .env("RERUN_ANALYTICS", "false")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("rerun-sdk==0.36.3"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_live_run_prints_what_it_measured() {
    use vibrobox::observe::Observer;
    let d = dir("measured");
    let rrd = d.join("live.rrd");
    let out = Command::new(VIEW)
        .args([
            "live",
            "--cycles",
            "4",
            "--skip-cycles",
            "2",
            "--seed",
            "1",
            "--set",
            "particles.count=200",
            "--save",
            rrd.to_str().unwrap(),
        ])
        .env("RERUN_ANALYTICS", "false")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    // The same scene through the core's observer, as `vibrobox simulate` runs it.
    let scene = Scene::from_toml_with(
        DEFAULT_SCENE_TOML,
        &[
            "run.cycles=4".into(),
            "run.skip_cycles=2".into(),
            "seed=1".into(),
            "particles.count=200".into(),
        ],
    )
    .unwrap();
    let mut engine = Engine::new(&scene).unwrap();
    let mut obs = Observer::new(&scene);
    engine.run(scene.duration, &mut obs).unwrap();
    engine.finish(&mut obs).unwrap();
    let m = obs.measurements();
    assert!(m.pressure_lid > 0.0 && m.rate_lid > 0.0);
    for (key, v, e) in [
        ("pressure_lid", m.pressure_lid, Some(m.pressure_lid_err)),
        (
            "pressure_piston",
            m.pressure_piston,
            Some(m.pressure_piston_err),
        ),
        ("rate_lid", m.rate_lid, Some(m.rate_lid_err)),
        ("rate_piston", m.rate_piston, Some(m.rate_piston_err)),
        ("temperature", m.temperature, Some(m.temperature_err)),
        ("energy_injected", m.energy_injected, None),
        ("energy_dissipated", m.energy_dissipated, None),
    ] {
        let want = match e {
            Some(e) => format!("{key:<18} {v:>12.5e} ± {e:.2e}"),
            None => format!("{key:<18} {v:>12.5e}"),
        };
        assert!(stdout.contains(&want), "{want:?} not in\n{stdout}");
    }
    assert!(
        stdout.contains("measured: 2.00 cycles (0.1000 s) after skipping 0.1000 s"),
        "{stdout}"
    );
    let _ = std::fs::remove_dir_all(&d);
}
