//! The `.rrd` that `vibrobox-view` writes, read back by Rerun itself: `rerun rrd verify` passes,
//! the Python SDK (rerun-sdk 0.36.3, `rerun.experimental.RrdReader`, tests/python/check_rrd.py)
//! finds the entity paths, one frame every 1/fps simulated second, every disk in every frame
//! at **exactly** the position `vibrobox state FILE --at T` rebuilds (compared after rounding
//! that f64 to f32, the type Rerun stores: tolerance zero), and `rerun rrd compare` says two
//! runs on the same recording match. A live run shows the same frames as the replay of its own
//! recording. Fixed seeds throughout.
//!
//! Needs the Python venv of tests/python/requirements.txt (`VIBROBOX_PYTHON`, or the core's
//! `.venv` at the repository root); without it the tests say so and pass locally, but fail
//! under CI (CI=true), like the core's `python_reader` test.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use vibrobox::engine::Engine;
use vibrobox::model::scene::{Scene, DEFAULT_SCENE_TOML};
use vibrobox::record::{reader::state_at, RecordMode, Recorder};

const VIEW: &str = env!("CARGO_BIN_EXE_vibrobox-view");

fn python() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("VIBROBOX_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.venv/bin/python");
    if venv.exists() {
        return Some(venv);
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI must provide the Python venv (.venv or VIBROBOX_PYTHON) with rerun-sdk==0.36.3");
    }
    None
}

/// The `rerun` CLI of the same venv.
fn rerun_cli(py: &Path) -> PathBuf {
    py.parent().expect("venv bin folder").join("rerun")
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vibrobox-view-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn scene(cycles: u32, extra: &[&str]) -> Scene {
    let mut sets = vec![
        format!("run.cycles={cycles}"),
        "run.skip_cycles=0".to_string(),
        "seed=1".to_string(),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    Scene::from_toml_with(DEFAULT_SCENE_TOML, &sets).unwrap()
}

/// Record `scene` as `vibrobox simulate` does (engine + recorder).
fn record(path: &Path, scene: &Scene, mode: RecordMode, snapshot_every: u64) {
    let mut engine = Engine::new(scene).unwrap();
    let mut rec = Recorder::create_with(path, scene, mode, snapshot_every).unwrap();
    engine.run(scene.duration, &mut rec).unwrap();
    engine
        .finish(&mut rec)
        .expect("the recorder reports no failure");
    rec.finish().unwrap();
}

fn run(cmd: &mut Command) -> Output {
    let out = cmd.env("RERUN_ANALYTICS", "false").output().unwrap();
    eprintln!(
        "{:?}\n{}{}",
        cmd,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn view(args: &[&str]) -> Output {
    run(Command::new(VIEW).args(args))
}

fn read_rrd(py: &Path, rrd: &Path) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/check_rrd.py");
    let out = Command::new(py).arg(script).arg(rrd).output().unwrap();
    assert!(
        out.status.success(),
        "check_rrd.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// Every frame of /world/box/disks against `state_at` at k / fps, bit for bit after f32
/// rounding. Returns the number of frames.
fn frames_equal_state_at(
    mcap: &Path,
    report: &Value,
    fps: f64,
    first_k: i64,
    n_disks: usize,
) -> usize {
    let disks = &report["temporal"]["/world/box/disks"];
    let times: Vec<i64> = disks["times_ns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_i64().unwrap())
        .collect();
    for (f, &ns) in times.iter().enumerate() {
        let k = first_k + f as i64;
        let t = k as f64 / fps;
        assert_eq!(ns, (t * 1e9).round() as i64, "frame {f} is at k = {k}");
        assert_eq!(
            disks["counts"][f].as_u64().unwrap() as usize,
            n_disks,
            "disks in frame {f}"
        );
        let (state, _) = state_at(mcap, t).unwrap();
        let xs = f64s(&disks["x"][f]);
        let ys = f64s(&disks["y"][f]);
        for i in 0..n_disks {
            let (p, _) = state.wrapped_at(i, t);
            assert_eq!(
                (xs[i] as f32, ys[i] as f32),
                (p.x as f32, p.y as f32),
                "disk {i} at t = {t} s (frame {f})"
            );
        }
    }
    times.len()
}

#[test]
fn rrd_verifies_and_every_frame_is_the_state_at_its_time() {
    let Some(py) = python() else {
        eprintln!(
            "skipped: no Python venv with rerun-sdk==0.36.3 (see tests/python/requirements.txt)"
        );
        return;
    };
    let d = dir("frames");
    // 3 cycles of the paper's scene (0.15 s, about 12 k collisions), seed 1; dense snapshots
    // (every sample), sparse ones (every 20th: the frames between must be rebuilt exactly),
    // and under gravity (parabolic flights).
    for (name, every, extra) in [
        ("dense", 1, None),
        ("sparse", 20, None),
        ("gravity", 1, Some("gravity.g=9.81")),
    ] {
        let sc = scene(3, extra.as_slice());
        let mcap = d.join(format!("{name}.mcap"));
        record(&mcap, &sc, RecordMode::All, every);
        let rrd = d.join(format!("{name}.rrd"));
        let out = view(&[mcap.to_str().unwrap(), "--save", rrd.to_str().unwrap()]);
        assert!(out.status.success(), "vibrobox-view failed");

        let verify = run(Command::new(rerun_cli(&py))
            .args(["rrd", "verify"])
            .arg(&rrd));
        assert!(verify.status.success(), "rerun rrd verify failed");

        let r = read_rrd(&py, &rrd);
        assert_eq!(r["rerun_version"], "0.36.3");
        assert_eq!(r["recordings"], serde_json::json!(["vibrobox"]));
        assert!(
            r["blueprints"].as_u64().unwrap() >= 1,
            "the blueprint is in the file"
        );
        let entities: Vec<&str> = r["entities"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e.as_str().unwrap())
            .collect();
        for e in [
            "/world/box",
            "/world/box/disks",
            "/world/box/lid",
            "/world/box/piston",
            "/world/box/periodic_edges",
            "/world/box/legend",
            "/world/box/collisions/disk_disk",
            "/world/box/collisions/disk_lid",
            "/world/box/collisions/disk_piston",
            "/plots/kinetic_energy",
            "/plots/pressure/lid",
            "/plots/pressure/piston",
            "/plots/rate/lid",
            "/plots/rate/piston",
            "/plots/energy/injected",
            "/plots/energy/dissipated",
            "/plots/phase",
            "/scene",
        ] {
            assert!(entities.contains(&e), "{e} missing from {entities:?}");
        }
        // 200 frames per simulated second over [0, 0.15 s]: k = 0..=30.
        let n = frames_equal_state_at(&mcap, &r, 200.0, 0, sc.count);
        assert_eq!(n, 31, "{name}: frames");
        let t = &r["temporal"];
        for e in [
            "/plots/kinetic_energy",
            "/plots/phase",
            "/world/box/piston",
            "/world/box/collisions/disk_disk",
            "/world/box/collisions/disk_lid",
            "/world/box/collisions/disk_piston",
        ] {
            assert_eq!(
                t[e]["times_ns"].as_array().unwrap().len(),
                31,
                "{e}: one row per frame"
            );
        }
        // Every collision after the first frame is marked once.
        let markers: u64 = [
            "/world/box/collisions/disk_disk",
            "/world/box/collisions/disk_lid",
            "/world/box/collisions/disk_piston",
        ]
        .iter()
        .map(|e| {
            t[*e]["counts"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_u64().unwrap())
                .sum::<u64>()
        })
        .sum();
        let mut kinds = KindCount::default();
        vibrobox::record::replay(&mcap, &mut kinds).unwrap();
        assert_eq!(markers, kinds.0, "{name}: one marker per collision");
        // Three cycles of statistics, at the cycles' ends, as on the recording's /stats.
        assert_eq!(
            t["/plots/pressure/lid"]["times_ns"],
            serde_json::json!([50_000_000, 100_000_000, 150_000_000])
        );
        assert_eq!(
            t["/plots/pressure/lid"]["cycles"],
            serde_json::json!([0, 1, 2])
        );
        // Kinetic energy at each frame: the core's total at that instant (f64, exact).
        let ke = f64s(&t["/plots/kinetic_energy"]["scalars"]);
        for (f, e) in ke.iter().enumerate() {
            let tt = f as f64 / 200.0;
            let (state, _) = state_at(&mcap, tt).unwrap();
            assert_eq!(*e, state.kinetic_energy_at(tt), "kinetic energy at {tt} s");
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_periodic_box_has_no_walls_and_its_frames_are_exact() {
    let Some(py) = python() else {
        eprintln!("skipped: no Python venv with rerun-sdk==0.36.3");
        return;
    };
    let d = dir("periodic");
    let sc = Scene::from_toml_with(
        "seed = 7\n[particles]\ncount = 400\n[box]\nkind = \"periodic\"\narea_fraction = 0.3\n\
         [restitution]\nlaw = \"elastic\"\n[run]\ntime = 0.01\nskip_time = 0\nsample_interval = 0.001\n",
        &[],
    )
    .unwrap();
    let mcap = d.join("periodic.mcap");
    record(&mcap, &sc, RecordMode::All, 1);
    let rrd = d.join("periodic.rrd");
    let out = view(&[
        mcap.to_str().unwrap(),
        "--save",
        rrd.to_str().unwrap(),
        "--fps",
        "2000",
    ]);
    assert!(out.status.success());
    let verify = run(Command::new(rerun_cli(&py))
        .args(["rrd", "verify"])
        .arg(&rrd));
    assert!(verify.status.success());
    let r = read_rrd(&py, &rrd);
    let entities = r["entities"].as_array().unwrap();
    for absent in ["/world/box/lid", "/world/box/piston", "/plots/phase"] {
        assert!(
            !entities.contains(&Value::from(absent)),
            "{absent} in a periodic box"
        );
    }
    // 2000 frames per simulated second over [0, 0.01 s]: k = 0..=20.
    assert_eq!(frames_equal_state_at(&mcap, &r, 2000.0, 0, 400), 21);
    let _ = std::fs::remove_dir_all(&d);
}

/// Counts collisions. Markers cover (−1/fps, last frame]: every collision of a run that ends
/// on a frame time.
#[derive(Default)]
struct KindCount(u64);
impl vibrobox::sink::Sink for KindCount {
    fn collision(&mut self, _c: &vibrobox::model::event::Collision) -> vibrobox::sink::Flow {
        self.0 += 1;
        vibrobox::sink::Flow::Continue
    }
}

#[test]
fn the_same_recording_twice_gives_rrds_that_rerun_says_match() {
    let Some(py) = python() else {
        eprintln!("skipped: no Python venv with rerun-sdk==0.36.3");
        return;
    };
    let d = dir("compare");
    let mcap = d.join("run.mcap");
    record(&mcap, &scene(2, &[]), RecordMode::All, 1);
    let a = d.join("a.rrd");
    let b = d.join("b.rrd");
    for rrd in [&a, &b] {
        let out = view(&[
            mcap.to_str().unwrap(),
            "--save",
            rrd.to_str().unwrap(),
            "--from",
            "0.021",
            "--to",
            "0.079",
            "--fps",
            "500",
        ]);
        assert!(out.status.success());
    }
    let cmp = run(Command::new(rerun_cli(&py))
        .args(["rrd", "compare"])
        .arg(&a)
        .arg(&b));
    assert!(
        cmp.status.success(),
        "rerun rrd compare: the two .rrd differ"
    );
    // The window: frames k / 500 for 0.021 ≤ t ≤ 0.079, k = 11..=39 (neither end on a
    // sample instant), exact states.
    let r = read_rrd(&py, &a);
    let n = frames_equal_state_at(&mcap, &r, 500.0, 11, 500);
    assert_eq!(n, 29);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_live_run_shows_the_frames_of_its_own_replay() {
    let Some(py) = python() else {
        eprintln!("skipped: no Python venv with rerun-sdk==0.36.3");
        return;
    };
    let d = dir("live");
    let mcap = d.join("live.mcap");
    let live = d.join("live.rrd");
    let replay = d.join("replay.rrd");
    let out = view(&[
        "live",
        "--cycles",
        "2",
        "--seed",
        "3",
        "--set",
        "particles.count=200",
        "--mcap",
        mcap.to_str().unwrap(),
        "--save",
        live.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let out = view(&[mcap.to_str().unwrap(), "--save", replay.to_str().unwrap()]);
    assert!(out.status.success());
    let verify = run(Command::new(rerun_cli(&py))
        .args(["rrd", "verify"])
        .arg(&live));
    assert!(verify.status.success());
    let a = read_rrd(&py, &live);
    let b = read_rrd(&py, &replay);
    // Everything temporal is equal: disks (positions and colours), markers, piston, series.
    assert_eq!(
        a["temporal"], b["temporal"],
        "live and replayed frames differ"
    );
    assert_eq!(a["entities"], b["entities"]);
    assert_eq!(
        a["temporal"]["/world/box/disks"]["times_ns"]
            .as_array()
            .unwrap()
            .len(),
        21
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn snapshot_only_recordings_show_the_snapshots() {
    let Some(py) = python() else {
        eprintln!("skipped: no Python venv with rerun-sdk==0.36.3");
        return;
    };
    let d = dir("snapshots");
    let mcap = d.join("snap.mcap");
    let sc = scene(1, &["particles.count=100"]);
    record(&mcap, &sc, RecordMode::Snapshots, 1);
    let rrd = d.join("snap.rrd");
    let out = view(&[mcap.to_str().unwrap(), "--save", rrd.to_str().unwrap()]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("snapshots only"));
    let r = read_rrd(&py, &rrd);
    let disks = &r["temporal"]["/world/box/disks"];
    // 20 samples per cycle, k = 0..=20 (the last is also the end-of-run snapshot, same time).
    let times = disks["times_ns"].as_array().unwrap();
    assert!(times.len() >= 21, "{} frames", times.len());
    assert!(r["temporal"]
        .get("/world/box/collisions/disk_disk")
        .is_none());
    let _ = std::fs::remove_dir_all(&d);
}
