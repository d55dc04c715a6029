//! A reader nobody here wrote: the Python `mcap` package (1.6.0) with a decoder written from
//! `schemas/` alone (tests/python/check_recording.py) reads a short recording, counts each kind
//! of collision and rebuilds every disk at one instant; `rerun mcap info` (rerun-sdk 0.36.3)
//! opens the file. Needs the venv that `.ci/run` builds (`python3 -m venv .venv &&
//! .venv/bin/pip install -r tests/python/requirements.txt`); without it the test says so and
//! passes locally, but fails under CI (CI=true).

use std::path::{Path, PathBuf};
use std::process::Command;
use vibrobox::engine::Engine;
use vibrobox::model::scene::{Scene, DEFAULT_SCENE_TOML};
use vibrobox::record::{self, RecordMode, Recorder};

fn python() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("VIBROBOX_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let venv = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    if venv.exists() {
        return Some(venv);
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI must provide the Python venv (.venv or VIBROBOX_PYTHON)");
    }
    None
}

/// The independent reader's JSON report on `path` at `at` (s).
fn python_report(py: &Path, path: &Path, at: f64) -> serde_json::Value {
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/python/check_recording.py");
    let out = Command::new(py)
        .arg(&script)
        .arg(path)
        .arg(at.to_string())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "python reader failed on {}: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn python_mcap_reader_rebuilds_the_state_and_rerun_opens_the_file() {
    let Some(py) = python() else {
        eprintln!("skipped: no Python venv with mcap==1.6.0 (see tests/python/requirements.txt)");
        return;
    };
    let dir = std::env::temp_dir().join(format!("vibrobox-py-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (name, g, every) in [("flat", 0.0, 1), ("gravity", 9.81, 1), ("sparse", 0.0, 20)] {
        let scene = Scene::from_toml_with(
            DEFAULT_SCENE_TOML,
            &[
                "particles.count=150".into(),
                "run.cycles=6".into(),
                "run.skip_cycles=1".into(),
                format!("gravity.g={g}"),
            ],
        )
        .unwrap();
        let path = dir.join(format!("{name}.mcap"));
        let mut engine = Engine::new(&scene).unwrap();
        let mut rec = Recorder::create_with(&path, &scene, RecordMode::All, every).unwrap();
        engine.run(scene.duration, &mut rec).unwrap();
        engine
            .finish(&mut rec)
            .expect("the sink reports no failure");
        rec.finish().unwrap();

        let at = 0.1733; // between snapshots (Δt = 2.5 ms), in cycle 3
        let report = python_report(&py, &path, at);

        // Counts against the Rust replay.
        let mut kinds = vibrobox::record::source::Tally::default();
        let r = record::replay(&path, &mut kinds).unwrap();
        assert!(r.damage.is_none());
        let k = &report["kinds"];
        assert_eq!(k["disk_disk"].as_u64(), Some(kinds.disk_disk), "{name}");
        assert_eq!(k["disk_lid"].as_u64(), Some(kinds.disk_lid), "{name}");
        assert_eq!(k["disk_piston"].as_u64(), Some(kinds.disk_piston), "{name}");
        assert_eq!(k["guarded"].as_u64(), Some(kinds.guarded), "{name}");
        assert_eq!(report["snapshots"].as_u64(), Some(r.snapshots));

        // State at `at`: bit for bit the Rust reader's, and the engine's to 1e-12.
        let (state, _) = record::state_at(&path, at).unwrap();
        let mut live = Engine::new(&scene).unwrap();
        live.run(at, &mut ()).unwrap();
        let col = |c: &str| -> Vec<f64> {
            report["state"][c]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect()
        };
        let (x, y, vx, vy) = (col("x"), col("y"), col("vx"), col("vy"));
        assert_eq!(x.len(), scene.count);
        for i in 0..scene.count {
            let (p, v) = state.wrapped_at(i, at);
            assert_eq!(
                [x[i], y[i], vx[i], vy[i]].map(f64::to_bits),
                [p.x, p.y, v.x, v.y].map(f64::to_bits),
                "{name}: disk {i}"
            );
            let (q, w) = live.state().wrapped_at(i, at);
            assert!(
                (p - q).norm() < 1e-12 && (v - w).norm() < 1e-12,
                "{name}: disk {i} differs from the engine"
            );
        }

        // rerun (from rerun-sdk==0.36.3) opens the file without errors.
        let rerun = py.parent().unwrap().join("rerun");
        let info = Command::new(&rerun)
            .args(["mcap", "info"])
            .arg(&path)
            .env("RERUN_ANALYTICS", "false")
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&info.stdout);
        assert!(
            info.status.success(),
            "rerun mcap info failed: {}",
            String::from_utf8_lossy(&info.stderr)
        );
        assert!(
            text.contains("Channels") && text.contains("Summary"),
            "{text}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();

    // A file from before the portable numerics (no `restitution_numerics` on /run): the
    // Python reader takes it as the platform's pow, and rebuilds the Rust reader's bits.
    let old =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/rv-platform-pow-n150.mcap");
    let at = 0.2917;
    let report = python_report(&py, &old, at);
    let (state, _) = record::state_at(&old, at).unwrap();
    for (k, c) in ["x", "y", "vx", "vy"].into_iter().enumerate() {
        let got: Vec<u64> = report["state"][c]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap().to_bits())
            .collect();
        let want: Vec<u64> = (0..state.len())
            .map(|i| {
                let (p, v) = state.wrapped_at(i, at);
                [p.x, p.y, v.x, v.y][k].to_bits()
            })
            .collect();
        assert_eq!(got, want, "the old file's {c}");
    }
}
