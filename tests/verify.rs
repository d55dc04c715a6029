//! `vibrobox verify` (issue 30, item 4): a recording is proved to be this program's output by
//! running its scene and seed again and comparing every message, or the first difference is
//! named. Fixed seeds; every comparison is exact (f64 bit for bit).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::AtomicBool;
use vibrobox::engine::Engine;
use vibrobox::model::scene::{Scene, DEFAULT_SCENE_TOML};
use vibrobox::record::{replay, RecordMode, Recorder};
use vibrobox::study::verify::verify;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vibrobox-verify-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// One layer of the paper's scene, 6 cycles, 2 of them a transient, seed 3.
fn scene(extra: &[&str]) -> Scene {
    let mut sets: Vec<String> = [
        "particles.layers=1",
        "run.cycles=6",
        "run.skip_cycles=2",
        "seed=3",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    sets.extend(extra.iter().map(|s| s.to_string()));
    Scene::from_toml_with(DEFAULT_SCENE_TOML, &sets).unwrap()
}

/// Run `run` (its events) into a file that says it holds `claimed` (its `/run`).
fn record(path: &Path, run: &Scene, claimed: &Scene, keyframe_work: Option<u64>) {
    let rec = match keyframe_work {
        None => Recorder::create_with(path, claimed, RecordMode::All, 20).unwrap(),
        Some(w) => Recorder::create_keyframed(path, claimed, RecordMode::All, 20, w).unwrap(),
    };
    let mut engine = Engine::new(run).unwrap();
    let mut sink = vibrobox::sink::Fanout((), rec);
    engine.run(run.duration, &mut sink).unwrap();
    engine.finish(&mut sink).unwrap();
    sink.1.finish().unwrap();
}

/// This build's recording of a scene verifies: every collision, snapshot and `/stats` record
/// compared, as many as the replay counts; with the default keyframes and with close ones.
#[test]
fn a_recording_of_this_build_verifies_message_for_message() {
    let d = dir("ok");
    let sc = scene(&[]);
    for (name, work) in [("default", None), ("keyframed", Some(5_000))] {
        let path = d.join(format!("{name}.mcap"));
        record(&path, &sc, &sc, work);
        let v = verify(&path, &AtomicBool::new(false)).unwrap();
        assert!(v.verified, "{name}: {:?}", v.difference);
        assert_eq!(v.difference, None);
        let counted = replay(&path, &mut ()).unwrap();
        assert_eq!(v.collisions, counted.collisions, "{name}");
        assert_eq!(v.snapshots, counted.snapshots, "{name}");
        assert_eq!(v.stats, 6, "{name}: one /stats record a cycle");
        assert!(!v.stopped_early && !v.cut);
        assert_eq!(v.end, sc.duration, "{name}: compared to the end of the run");
        // Close keyframes are another spacing than this build's default: said, and the run
        // is recorded again with the file's.
        assert_eq!(v.run_notes.len(), usize::from(work.is_some()), "{name}");
        if work.is_some() {
            assert!(v.run_notes[0].contains("keyframes every 5000 units of work and 0"));
        }
    }
    std::fs::remove_dir_all(&d).ok();
}

/// A file whose events are not those of the scene it claims (restitution 0.9 run, 0.95 in its
/// `/run`): the first difference is a collision after the first (the first impacts of the two
/// runs are the same; their outcomes change what follows), named with both versions; exit 1.
#[test]
fn a_file_with_other_events_names_the_first_collision_that_differs() {
    let d = dir("other");
    let claimed = scene(&[]);
    let run = scene(&["restitution.r0=0.9"]);
    let path = d.join("other.mcap");
    record(&path, &run, &claimed, None);
    let v = verify(&path, &AtomicBool::new(false)).unwrap();
    assert!(!v.verified);
    let diff = v.difference.clone().expect("a difference");
    let k = diff.collision.expect("a collision differs");
    assert!(k >= 1, "collision {k}");
    // The batches before the differing one were equal: their collisions are counted.
    assert!(
        v.collisions <= k,
        "{} counted, collision {k} differs",
        v.collisions
    );
    assert!(diff.what.contains("this build:"), "{}", diff.what);
    assert!(diff.time.unwrap() > 0.0);
    let out = Command::new(env!("CARGO_BIN_EXE_vibrobox"))
        .arg("verify")
        .arg(&path)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(
        text.contains(&format!(
            "DIFFERS at message {}, collision {k}",
            diff.message
        )),
        "{text}"
    );
    std::fs::remove_dir_all(&d).ok();
}

/// A file cut short (no end-of-run snapshot, its last chunk cut) is compared as far as it
/// goes and says so; a file flipped in the middle of a chunk fails at the damage.
#[test]
fn a_cut_file_verifies_as_far_as_it_goes_and_damage_is_a_difference() {
    let d = dir("cut");
    let sc = scene(&[]);
    let path = d.join("whole.mcap");
    record(&path, &sc, &sc, Some(5_000));
    let bytes = std::fs::read(&path).unwrap();
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let v = verify(&cut, &AtomicBool::new(false)).unwrap();
    assert!(v.verified, "{:?}", v.difference);
    assert!(v.cut);
    assert!(v.collisions > 0 && v.end < sc.duration);
    assert!(
        v.notes[0].contains("no end-of-run snapshot"),
        "{:?}",
        v.notes
    );
    let mut flipped = bytes.clone();
    let at = bytes.len() / 2;
    flipped[at] ^= 0x40;
    let bad = d.join("flipped.mcap");
    std::fs::write(&bad, &flipped).unwrap();
    let v = verify(&bad, &AtomicBool::new(false)).unwrap();
    assert!(!v.verified);
    let what = v.difference.unwrap().what;
    assert!(what.contains("damaged"), "{what}");
    std::fs::remove_dir_all(&d).ok();
}
