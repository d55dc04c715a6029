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
use vibrobox::record::{state_at, RecordMode, Recorder};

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
        // The hover fields: disk number, velocity (m/s) and ½mv² (J), as f32.
        let vx = f64s(&disks["vibrobox.Disk:vx_m_per_s"][f]);
        let vy = f64s(&disks["vibrobox.Disk:vy_m_per_s"][f]);
        let ke = f64s(&disks["vibrobox.Disk:kinetic_energy_J"][f]);
        let ids = &disks["vibrobox.Disk:disk"][f];
        let m = state.geometry.mass;
        for i in 0..n_disks {
            let (p, v) = state.wrapped_at(i, t);
            assert_eq!(
                (xs[i] as f32, ys[i] as f32),
                (p.x as f32, p.y as f32),
                "disk {i} at t = {t} s (frame {f})"
            );
            assert_eq!((vx[i] as f32, vy[i] as f32), (v.x as f32, v.y as f32));
            assert_eq!(ke[i] as f32, (0.5 * m * v.norm_squared()) as f32);
            assert_eq!(ids[i].as_u64(), Some(i as u64));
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
            "/world/box/axes/lines",
            "/world/box/axes/labels",
            "/world/box/legend/colour_bar",
            "/world/box/legend/ticks",
            "/world/box/legend/labels",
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
            "/plots/piston_height",
            "/plots/energy_balance/net",
            "/plots/temperature",
            "/world/box/clock",
            "/scene",
        ] {
            assert!(entities.contains(&e), "{e} missing from {entities:?}");
        }
        // 200 frames per simulated second over [0, 0.15 s]: k = 0..=30.
        let n = frames_equal_state_at(&mcap, &r, 200.0, 0, sc.count);
        assert_eq!(n, 31, "{name}: frames");
        let t = &r["temporal"];
        for e in [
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
        // T = E/N per cycle in µJ, E the cycle's mean kinetic energy: its mean over the three
        // cycles is `simulate`'s T (from /stats, no transient here), to rounding.
        let temp = f64s(&t["/plots/temperature"]["scalars"]);
        assert_eq!(temp.len(), 3);
        let m = vibrobox::observe::stats::measure_from_stats(&mcap, None).unwrap();
        let mean_t = temp.iter().sum::<f64>() / 3.0 * 1e-6;
        assert!(
            (mean_t / m.temperature - 1.0).abs() < 1e-12,
            "{mean_t} J against {} J",
            m.temperature
        );
        // The clock above the box: every frame names its time, cycle, phase and piston height.
        let drive = sc.drive().unwrap();
        let clock = &t["/world/box/clock"]["Points2D:labels"];
        for k in 0..31 {
            let tt = k as f64 / 200.0;
            let want = format!(
                "t = {tt:.4} s   cycle {}   φ = {:.3}   piston y = {:.2} mm",
                (tt / drive.period()).floor(),
                drive.phase(tt),
                1e3 * drive.state(tt).0
            );
            assert_eq!(clock[k], serde_json::json!([want]), "{name}: frame {k}");
        }
        // Kinetic energy, phase and piston height at 1000 samples per simulated second (50 per
        // cycle; the frames are 10 per cycle): the core's total kinetic energy at that instant
        // (f64, exact), φ = f·t mod 1 and the piston's y(t) (exact).
        let ke = f64s(&t["/plots/kinetic_energy"]["scalars"]);
        assert_eq!(ke.len(), 151, "{name}: samples k / 1000 s, k = 0..=150");
        let phase = f64s(&t["/plots/phase"]["scalars"]);
        let height = f64s(&t["/plots/piston_height"]["scalars"]);
        for (k, e) in ke.iter().enumerate() {
            let tt = k as f64 / 1000.0;
            assert_eq!(
                t["/plots/kinetic_energy"]["times_ns"][k].as_i64().unwrap(),
                (tt * 1e9).round() as i64
            );
            assert_eq!(
                t["/plots/kinetic_energy"]["time_ms"][k].as_i64().unwrap(),
                k as i64,
                "time_ms is whole milliseconds"
            );
            let (state, _) = state_at(&mcap, tt).unwrap();
            assert_eq!(*e, state.kinetic_energy_at(tt), "kinetic energy at {tt} s");
            assert_eq!(phase[k], drive.phase(tt));
            assert_eq!(height[k], drive.state(tt).0, "piston height at {tt} s");
        }
        // The energy balance per cycle is injected − dissipated (f64, exact).
        let inj = f64s(&t["/plots/energy/injected"]["scalars"]);
        let dis = f64s(&t["/plots/energy/dissipated"]["scalars"]);
        let net = f64s(&t["/plots/energy_balance/net"]["scalars"]);
        assert_eq!(net.len(), 3);
        for c in 0..3 {
            assert_eq!(net[c], inj[c] - dis[c], "cycle {c}");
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
    // The same identity (recording id and name), so `rerun rrd compare` compares the data
    // itself, every chunk, static and temporal; and it can fail: a replay at another frame
    // rate differs.
    assert_eq!(a["recording_ids"], b["recording_ids"]);
    assert_eq!(
        a["static_data"]["/__properties"],
        b["static_data"]["/__properties"]
    );
    // The scene panel ends with what the run measured, in both (logged at the end of each).
    for r in [&a, &b] {
        let panel = r["static_data"]["/scene"]["TextDocument:text"].to_string();
        assert!(
            panel.contains("## Measured") && panel.contains("| lid hits C_up |"),
            "{panel}"
        );
    }
    let cmp = run(Command::new(rerun_cli(&py))
        .args(["rrd", "compare"])
        .arg(&live)
        .arg(&replay));
    assert!(
        cmp.status.success(),
        "rerun rrd compare: the live run and its replay differ"
    );
    let other = d.join("replay-100fps.rrd");
    let out = view(&[
        mcap.to_str().unwrap(),
        "--save",
        other.to_str().unwrap(),
        "--fps",
        "100",
    ]);
    assert!(out.status.success());
    let cmp = run(Command::new(rerun_cli(&py))
        .args(["rrd", "compare"])
        .arg(&live)
        .arg(&other));
    assert!(
        !cmp.status.success(),
        "rerun rrd compare must tell 200 from 100 frames/s"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// A view's visible range on one timeline, (start, end), `None` for an infinite end.
fn range(view: &Value, timeline: &str) -> (Option<i64>, Option<i64>) {
    let r = &view["ranges"][timeline];
    assert!(r.is_object(), "no range on {timeline}: {view}");
    (r["start"].as_i64(), r["end"].as_i64())
}

/// Rows of `entity` whose `column` value lies in `start..=end` (relative to `cursor` when
/// given).
fn rows_in(
    e: &Value,
    column: &str,
    (start, end): (Option<i64>, Option<i64>),
    cursor: Option<i64>,
) -> usize {
    let c = cursor.unwrap_or(0);
    let lo = start.map_or(i64::MIN, |s| s + c);
    let hi = end.map_or(i64::MAX, |s| s + c);
    e[column]
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| v.as_i64().is_some_and(|v| v >= lo && v <= hi))
        .count()
}

#[test]
fn windows_hold_four_cycles_on_every_timeline_and_the_transient_is_left_out() {
    let Some(py) = python() else {
        eprintln!("skipped: no Python venv with rerun-sdk==0.36.3");
        return;
    };
    let d = dir("windows");
    // 6 cycles of the paper's scene, the first 2 a transient (skipped), seed 1.
    let sc = Scene::from_toml_with(
        DEFAULT_SCENE_TOML,
        &[
            "run.cycles=6".to_string(),
            "run.skip_cycles=2".to_string(),
            "seed=1".to_string(),
        ],
    )
    .unwrap();
    let mcap = d.join("w.mcap");
    record(&mcap, &sc, RecordMode::All, 1);
    let rrd = d.join("w.rrd");
    assert!(
        view(&[mcap.to_str().unwrap(), "--save", rrd.to_str().unwrap()])
            .status
            .success()
    );
    let r = read_rrd(&py, &rrd);
    let views = r["views"].as_object().unwrap();
    let find = |prefix: &str| -> &Value {
        views
            .iter()
            .find(|(k, _)| k.starts_with(prefix))
            .map(|(_, v)| v)
            .unwrap_or_else(|| panic!("no view {prefix:?} in {:?}", views.keys()))
    };
    let t = &r["temporal"];
    // Item 1: the 4-cycle window is set per timeline in that timeline's unit: 0.2 s in ns on
    // sim_time, 200 ms on time_ms (the old single `TimeAxis` range of −2·10⁸ was read in the
    // unit of whichever timeline was active). There is no `cycle` timeline (issue 31, item
    // 10: on it every within-cycle view was empty, with an error icon; check_rrd.py refuses a
    // chunk on it). Legends sit at the top left, away from the newest data at the right edge.
    for name in ["kinetic energy", "piston height"] {
        let v = find(name);
        assert_eq!(
            range(v, "sim_time"),
            (Some(-200_000_000), Some(0)),
            "{name}"
        );
        assert_eq!(range(v, "time_ms"), (Some(-200), Some(0)), "{name}");
        assert_eq!(v["ranges"].as_object().unwrap().len(), 2, "{name}");
    }
    for (k, v) in views {
        if v["class"] == serde_json::json!(["TimeSeries"]) {
            // Corner2D::LeftTop, stored as its enum value (1; RightTop is 2).
            assert_eq!(v["legend"], serde_json::json!([1]), "{k}");
        }
    }
    // The drive phase is the box's clock; its stream is kept, with no view of its own.
    assert!(views.keys().all(|k| !k.starts_with("drive phase")));
    assert_eq!(t["/plots/phase"]["times_ns"].as_array().unwrap().len(), 301);
    let ke = &t["/plots/kinetic_energy"];
    let n = ke["times_ns"].as_array().unwrap().len();
    assert_eq!(n, 301, "k / 1000 s for 0 ≤ t ≤ 0.3 s");
    let v = find("kinetic energy");
    // Cursor at t = 0.25 s (250 ms): [0.05, 0.25] s holds 201 samples on sim_time and time_ms.
    assert_eq!(
        rows_in(ke, "times_ns", range(v, "sim_time"), Some(250_000_000)),
        201
    );
    assert_eq!(rows_in(ke, "time_ms", range(v, "time_ms"), Some(250)), 201);
    // Item 2: per-cycle plots start at the first measured cycle (2) on every timeline, so the
    // transient (cycles 0, 1) neither shows nor sets the y scale. C_up and C_low have a view
    // each (their ratio reaches 16 in a dense box).
    for (name, entity) in [
        ("pressure", "/plots/pressure/lid"),
        ("lid hits C_up", "/plots/rate/lid"),
        ("piston hits C_low", "/plots/rate/piston"),
        ("temperature T", "/plots/temperature"),
        ("energy per cycle", "/plots/energy/injected"),
        ("energy balance", "/plots/energy_balance/net"),
    ] {
        let v = find(name);
        let e = &t[entity];
        assert_eq!(e["times_ns"].as_array().unwrap().len(), 6, "{name}");
        for (col, tl) in [("times_ns", "sim_time"), ("time_ms", "time_ms")] {
            assert_eq!(rows_in(e, col, range(v, tl), None), 4, "{name} on {tl}");
            assert_eq!(range(v, tl).1, None, "{name}: to the end of the run");
        }
    }
    // What the transient did to the scale: the first cycle's lid pressure is several times
    // the largest of the measured cycles (fixed seed; the issue saw 1.8 against 0.33 N/m).
    let p = f64s(&t["/plots/pressure/lid"]["scalars"]);
    let steady = p[2..].iter().cloned().fold(0.0, f64::max);
    assert!(
        p[0] > 2.0 * steady,
        "cycle 0: {} N/m, cycles 2–5 ≤ {steady} N/m",
        p[0]
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_box_has_axes_a_colour_bar_and_piston_hits_on_the_piston() {
    let Some(py) = python() else {
        eprintln!("skipped: no Python venv with rerun-sdk==0.36.3");
        return;
    };
    let d = dir("legend");
    let sc = scene(2, &[]);
    let mcap = d.join("l.mcap");
    record(&mcap, &sc, RecordMode::All, 1);
    let rrd = d.join("l.rrd");
    assert!(
        view(&[mcap.to_str().unwrap(), "--save", rrd.to_str().unwrap()])
            .status
            .success()
    );
    let r = read_rrd(&py, &rrd);
    let s = &r["static_data"];
    // Item 3: a continuous colour bar, an image of 128 × 1 RGB pixels, pixel k the ramp at
    // (k + ½)/128, labelled at its ends (½m(V/60)², ½m(V/2)²) and the decades between, in J.
    let bar = &s["/world/box/legend/colour_bar"];
    assert_eq!(bar["Image:format"][0]["width"], 128);
    assert_eq!(bar["Image:format"][0]["height"], 1);
    let px: Vec<u64> = bar["Image:buffer"][0]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(px.len(), 3 * 128);
    for k in [0usize, 37, 64, 127] {
        let c = vibrobox_view::colour::ramp((k as f64 + 0.5) / 128.0);
        assert_eq!(
            px[3 * k..3 * k + 3],
            [
                (c >> 24) as u64,
                (c >> 16 & 0xff) as u64,
                (c >> 8 & 0xff) as u64
            ],
            "pixel {k}"
        );
    }
    assert_eq!(
        s["/world/box/legend/labels"]["Points2D:labels"],
        serde_json::json!(["1.7e-8 J", "1.0e-7 J", "1.0e-6 J", "1.5e-5 J"])
    );
    // The labels are drawn in one neutral grey, not in the ramp's colours (the yellow label
    // was unreadable on the light theme).
    let grey = u64::from(vibrobox_view::layout::colours::LABELS);
    for e in ["/world/box/legend/labels", "/world/box/axes/labels"] {
        assert_eq!(s[e]["Points2D:colors"], serde_json::json!([grey]), "{e}");
    }
    // Item 4: axes in metres: x from 0 to L = 0.2 m every 0.05 m, y from −A to h every 0.01 m.
    assert_eq!(
        s["/world/box/axes/labels"]["Points2D:labels"],
        serde_json::json!([
            "0.00", "0.05", "0.10", "0.15", "0.20 m", "-0.02", "-0.01", "0.00", "0.01", "0.02 m"
        ])
    );
    // Item 5: every piston hit is drawn on the piston line of the frame that shows it.
    let t = &r["temporal"];
    let hits = &t["/world/box/collisions/disk_piston"];
    let piston = &t["/world/box/piston"];
    assert_eq!(hits["times_ns"], piston["times_ns"]);
    let mut n = 0;
    for (f, ys) in hits["y"].as_array().unwrap().iter().enumerate() {
        let line_y = piston["strips"][f][0][0][1].as_f64().unwrap();
        for y in ys.as_array().unwrap() {
            assert_eq!(y.as_f64().unwrap(), line_y, "frame {f}");
            n += 1;
        }
    }
    assert!(n > 20, "{n} piston hits in 2 cycles");
    // Disk–disk markers are drawn between the pair where the frame shows it: inside the box,
    // at least a radius above the frame's piston and below the lid (f32 rounding aside).
    let pairs = &t["/world/box/collisions/disk_disk"];
    assert_eq!(pairs["times_ns"], piston["times_ns"]);
    let r = 0.5 * sc.diameter;
    let lid = match sc.walls {
        vibrobox::model::scene::Walls::Vibrated { lid, .. } => lid,
        vibrobox::model::scene::Walls::Periodic { .. } => unreachable!("a vibrated box"),
    };
    let mut m = 0;
    for (f, ys) in pairs["y"].as_array().unwrap().iter().enumerate() {
        let line_y = piston["strips"][f][0][0][1].as_f64().unwrap();
        let xs = pairs["x"][f].as_array().unwrap();
        for (k, y) in ys.as_array().unwrap().iter().enumerate() {
            let (x, y) = (xs[k].as_f64().unwrap(), y.as_f64().unwrap());
            assert!(
                y >= line_y + r - 1e-6 && y <= lid - r + 1e-6,
                "frame {f}: y = {y}"
            );
            assert!((0.0..=sc.width).contains(&x), "frame {f}: x = {x}");
            m += 1;
        }
    }
    assert!(m > 1000, "{m} disk–disk markers in 2 cycles");
    // The series are 2 px wide (they were 1 px, and injected and dissipated hid each other).
    for e in [
        "/plots/kinetic_energy",
        "/plots/energy/injected",
        "/plots/phase",
    ] {
        assert_eq!(s[e]["SeriesLines:widths"], serde_json::json!([2.0]), "{e}");
    }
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

/// A recording and its continuation (`simulate --continue`) streamed as one run give the
/// `.rrd` of one recording of the whole run: `rerun rrd compare` says they match (frames,
/// collision markers, the per-cycle plots, whose seam cycle comes from the checkpoint's open
/// `/stats` block, and the scene panel; the single run is given the continuation's file name,
/// which the stream carries).
#[test]
fn a_run_and_its_continuation_stream_as_one_run() {
    let Some(py) = python() else {
        eprintln!("skipped: no Python venv with rerun-sdk==0.36.3");
        return;
    };
    use vibrobox::study::simulate::{
        continue_run, prepare_continuation, Extend, NoMonitor, SimulateOptions,
    };
    let d = dir("chain");
    let (a, b) = (d.join("run.mcap"), d.join("run-part2.mcap"));
    record(&a, &scene(2, &[]), RecordMode::All, 0);
    let c = prepare_continuation(&a, Extend::Cycles(2.0)).unwrap();
    let opts = SimulateOptions {
        record: Some(RecordMode::All),
        out: Some(b.clone()),
        ..Default::default()
    };
    continue_run(&a, &c, &opts, &mut NoMonitor).unwrap();
    std::fs::create_dir_all(d.join("whole")).unwrap();
    // The continuation's scene (the first run's, 4 cycles long), run in one go.
    let w = d.join("whole").join("run-part2.mcap");
    record(&w, &c.scene, RecordMode::All, 0);
    let (chain, whole) = (d.join("chain.rrd"), d.join("whole.rrd"));
    let out = view(&[
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--save",
        chain.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    assert!(
        view(&[w.to_str().unwrap(), "--save", whole.to_str().unwrap()])
            .status
            .success()
    );
    let cmp = run(Command::new(rerun_cli(&py))
        .args(["rrd", "compare"])
        .arg(&chain)
        .arg(&whole));
    assert!(
        cmp.status.success(),
        "rerun rrd compare: the chain's .rrd differs from the whole run's"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 30: a replay streamed in parts side by side gives the `.rrd` of one source. Keyframes
/// every 2¹² units of work (cuts inside cycles); 2, 3 and 5 jobs; the whole run and a frame
/// window that opens and closes inside it; and a file with 64 bytes flipped inside a late
/// chunk (its index intact, so it is still cut), where the stream ends at the damage. Each
/// time `rerun rrd compare` (in order: the same chunks in the same order) says the two match,
/// the summaries (counts, damage message) are the same, and the run was cut into parts.
#[test]
fn a_replay_in_parts_gives_the_rrd_of_one_source() {
    let Some(py) = python() else {
        eprintln!("skipped: no Python venv with rerun-sdk==0.36.3");
        return;
    };
    let d = dir("parts");
    let mcap = d.join("run.mcap");
    let sc = scene(8, &["particles.count=300"]);
    let mut engine = Engine::new(&sc).unwrap();
    let mut rec = Recorder::create_keyframed(&mcap, &sc, RecordMode::All, 0, 1 << 12).unwrap();
    engine.run(sc.duration, &mut rec).unwrap();
    engine.finish(&mut rec).unwrap();
    rec.finish().unwrap();
    let bytes = std::fs::read(&mcap).unwrap();
    let mut bad = bytes.clone();
    let at = bytes.len() * 7 / 10;
    for b in &mut bad[at..at + 64] {
        *b ^= 0x5a;
    }
    let flipped = d.join("flipped.mcap");
    std::fs::write(&flipped, &bad).unwrap();
    // The summary without its timing, and whether the run was cut.
    let stream = |file: &Path, rrd: &Path, jobs: &str, extra: &[&str]| -> (String, bool) {
        let mut args = vec![
            file.to_str().unwrap(),
            "--save",
            rrd.to_str().unwrap(),
            "--jobs",
            jobs,
        ];
        args.extend_from_slice(extra);
        let out = view(&args);
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        let cut = err.contains("parts side by side");
        let text: Vec<String> = err
            .lines()
            .map(|l| match l.find(" collision markers, ") {
                // The counts line, up to the target's name and the timing.
                Some(_) => l.split(" to /").next().unwrap_or(l).to_string(),
                None => l.to_string(),
            })
            .collect();
        (text.join("\n"), cut)
    };
    let window: &[&str] = &["--from", "0.061", "--to", "0.2835"];
    for (name, file, extra) in [
        ("whole", &mcap, &[][..]),
        ("window", &mcap, window),
        ("damaged", &flipped, &[][..]),
    ] {
        let one = d.join(format!("{name}-1.rrd"));
        let (summary, cut) = stream(file, &one, "1", extra);
        assert!(!cut, "{name}: one job reads with one source");
        assert_eq!(summary.contains("DAMAGED"), name == "damaged", "{summary}");
        for jobs in ["2", "3", "5"] {
            let many = d.join(format!("{name}-{jobs}.rrd"));
            let (s, cut) = stream(file, &many, jobs, extra);
            assert!(cut, "{name}, {jobs} jobs: the run was not cut");
            assert_eq!(s, summary, "{name}, {jobs} jobs");
            let cmp = run(Command::new(rerun_cli(&py))
                .args(["rrd", "compare"])
                .arg(&one)
                .arg(&many));
            assert!(
                cmp.status.success(),
                "{name}, {jobs} jobs: rerun rrd compare says the .rrd differs from one source's"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}
