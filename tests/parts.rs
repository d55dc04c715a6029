//! Issue 30, item 1: a recording analysed in parts on several cores gives the sequential
//! analysis' report, and the live run's measurements, bit for bit.

use std::path::{Path, PathBuf};
use vibrobox::engine::Engine;
use vibrobox::model::scene::{Scene, DEFAULT_SCENE_TOML};
use vibrobox::observe::profiles::{analyze, AnalyzeOptions};
use vibrobox::observe::{Measurements, Observer};
use vibrobox::record::{parts, RecordMode, Recorder};
use vibrobox::sink::Fanout;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("vibrobox-parts-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Record `scene` with keyframes every `keyframe_work` units of work (0: the default rule),
/// a live observer attached; the live measurements.
fn record(scene: &Scene, path: &Path, keyframe_work: u64) -> Measurements {
    let mut engine = Engine::new(scene).unwrap();
    let rec = if keyframe_work == 0 {
        Recorder::create(path, scene, RecordMode::All).unwrap()
    } else {
        Recorder::create_keyframed(path, scene, RecordMode::All, 0, keyframe_work).unwrap()
    };
    let mut sink = Fanout(Observer::new(scene), rec);
    engine.run(scene.duration, &mut sink).unwrap();
    engine.finish(&mut sink).unwrap();
    sink.1.finish().unwrap();
    sink.0.measurements()
}

/// The paper's scene (r(v), the two-parabola piston), 300 disks, 14 cycles, 2.5 of them the
/// transient (a skip that is not a whole cycle).
fn vibrated() -> Scene {
    Scene::from_toml_with(
        DEFAULT_SCENE_TOML,
        &[
            "particles.count=300".into(),
            "run.cycles=14".into(),
            "run.skip_cycles=2.5".into(),
        ],
    )
    .unwrap()
}

/// The whole report (measurements, kinetic energy against phase, profiles with every
/// estimator and error, the replay's counts) as JSON text: NaN and all, one string to compare.
fn report(path: &Path, jobs: usize) -> String {
    let opts = AnalyzeOptions {
        jobs,
        profile_phases: vec![0.0, 0.25, 0.3, 2.0 / 3.0],
        ..AnalyzeOptions::default()
    };
    serde_json::to_string(&analyze(path, &opts).unwrap()).unwrap()
}

/// Keyframes at every few samples (cuts inside cycles, at cycle starts, an ulp either side of
/// them), and at the default rule's spacing: the report at 2, 3, 4 and 7 jobs is the one-job
/// report byte for byte, and its measurements are the live run's. The parallel path is taken
/// (several parts), so the test fails if a merge loses a bit.
#[test]
fn analysis_in_parts_is_the_sequential_analysis_bit_for_bit() {
    let scene = vibrated();
    for (name, work) in [("dense.mcap", 1u64 << 12), ("default.mcap", 0)] {
        let path = tmp(name);
        let live = record(&scene, &path, work);
        let one = report(&path, 1);
        let r = analyze(&path, &AnalyzeOptions::default()).unwrap();
        assert_eq!(r.measured, live, "{name}: the live run's measurements");
        assert!(r.replay.complete && r.replay.damage.is_none());
        for jobs in [2, 3, 4, 7] {
            let sink = Fanout(Observer::new(&scene), ());
            let n = parts::parts(std::slice::from_ref(&path), &sink, jobs);
            if work != 0 {
                assert!(n >= jobs.min(4), "{name}: {n} parts at {jobs} jobs");
            }
            assert_eq!(report(&path, jobs), one, "{name}: {jobs} jobs, {n} parts");
            let (_, _, used) = parts::replay_merged(std::slice::from_ref(&path), &[], jobs, || {
                Fanout(Observer::new(&scene), ())
            })
            .unwrap();
            assert_eq!(used, n, "{name}: read in the parts planned");
        }
    }
}

/// A periodic box (elastic disks, the observer's blocks one sample interval long, the virial
/// pressure): measured in parts on 3 cores, the live run's measurements bit for bit.
#[test]
fn a_periodic_box_measured_in_parts_is_the_live_run() {
    let scene = Scene::from_toml(
        "seed = 4\n[particles]\ncount = 200\n[box]\nkind = \"periodic\"\narea_fraction = 0.3\n\
         [restitution]\nlaw = \"constant\"\nr = 1.0\n[run]\ntime = 0.3\nskip_time = 0.0105\nsample_interval = 0.002\n",
    )
    .unwrap();
    let path = tmp("periodic.mcap");
    let live = record(&scene, &path, 1 << 12);
    let n = parts::parts(std::slice::from_ref(&path), &Observer::new(&scene), 3);
    assert!(n >= 3, "{n} parts");
    for jobs in [1, 3] {
        let (replay, obs, n) = parts::replay_merged(std::slice::from_ref(&path), &[], jobs, || {
            Observer::new(&scene)
        })
        .unwrap();
        assert!(replay.complete);
        assert!(n >= jobs, "{n} parts at {jobs} jobs");
        assert_eq!(obs.measurements(), live, "{jobs} jobs");
    }
}

/// A file cut in the middle: every number is read up to the damage and reported as one
/// sequential reader reports it, at any number of jobs.
#[test]
fn a_damaged_file_gives_the_same_report_at_any_jobs() {
    let scene = vibrated();
    let path = tmp("whole.mcap");
    record(&scene, &path, 1 << 12);
    let bytes = std::fs::read(&path).unwrap();
    // The report at `jobs`, as JSON text.
    let at = |path: &Path, jobs| {
        let opts = AnalyzeOptions {
            jobs,
            ..Default::default()
        };
        let r = analyze(path, &opts).unwrap();
        (serde_json::to_string(&r).unwrap(), r)
    };
    let cut = tmp("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 3 / 5]).unwrap();
    let (j1, one) = at(&cut, 1);
    assert!(!one.replay.complete);
    assert!(one.measured.measured_cycles > 3.0);
    for jobs in [2, 3] {
        assert_eq!(at(&cut, jobs).0, j1, "{jobs} jobs");
    }
    // And damage inside a chunk, with the file's end (its index) intact.
    let mut bad = bytes.clone();
    let middle = bytes.len() / 2;
    for b in &mut bad[middle..middle + 64] {
        *b ^= 0x5a;
    }
    let flipped = tmp("flipped.mcap");
    std::fs::write(&flipped, &bad).unwrap();
    let (j1, one) = at(&flipped, 1);
    assert!(one.replay.damage.is_some());
    assert_eq!(at(&flipped, 2).0, j1);
}

/// A run recorded in three files (a recording and two continuations, keyframes close
/// together): cut into parts that start in every file and read on across the links, its
/// analysis at 2, 3 and 5 jobs is the one-job analysis byte for byte.
#[test]
fn a_chain_of_files_analysed_in_parts_is_the_sequential_analysis() {
    use vibrobox::study::simulate::{
        continue_run, prepare_continuation, simulate, Extend, NoMonitor, SimulateOptions,
    };
    let scene = Scene::from_toml_with(
        DEFAULT_SCENE_TOML,
        &[
            "particles.count=300".into(),
            "run.cycles=4".into(),
            "run.skip_cycles=1.5".into(),
        ],
    )
    .unwrap();
    let opts = |out: &Path| SimulateOptions {
        record: Some(RecordMode::All),
        out: Some(out.to_path_buf()),
        keyframe_work: Some(1 << 12),
        ..Default::default()
    };
    let chain: Vec<PathBuf> = ["c0.mcap", "c1.mcap", "c2.mcap"]
        .iter()
        .map(|n| tmp(n))
        .collect();
    simulate(&scene, &opts(&chain[0]), &mut NoMonitor).unwrap();
    for k in 1..3 {
        let c = prepare_continuation(&chain[k - 1], Extend::Cycles(4.0)).unwrap();
        continue_run(&chain[k - 1], &c, &opts(&chain[k]), &mut NoMonitor).unwrap();
    }
    let report = |jobs| {
        let o = AnalyzeOptions {
            jobs,
            ..AnalyzeOptions::default()
        };
        serde_json::to_string(&vibrobox::observe::profiles::analyze_run(&chain, &o).unwrap())
            .unwrap()
    };
    let one = report(1);
    assert!(one.contains("\"complete\":true"));
    let n = parts::parts(&chain, &Observer::new(&scene), 3);
    assert!(n >= 6, "{n} parts over three files");
    for jobs in [2, 3, 5] {
        assert_eq!(report(jobs), one, "{jobs} jobs");
    }
    // The parts were read as parts (not one source after a failed check): the measurements
    // again, from the parts alone.
    let (_, whole, _) = parts::replay_merged(&chain, &[], 1, || Observer::new(&scene)).unwrap();
    let (_, merged, used) = parts::replay_merged(&chain, &[], 3, || Observer::new(&scene)).unwrap();
    assert_eq!(used, n);
    assert_eq!(merged.measurements(), whole.measurements());
}

/// `inspect`'s check (every collision rebuilt, every keyframe compared) in parts: the counts
/// by kind and the replay's summary at 2 and 3 jobs are those of one source on one core.
#[test]
fn the_check_in_parts_counts_what_one_source_counts() {
    let scene = vibrated();
    let path = tmp("check.mcap");
    record(&scene, &path, 1 << 12);
    let one = vibrobox::record::source::check_on(&path, 1).unwrap();
    assert!(one.0.complete && one.0.mismatches.is_empty() && one.0.verified > 20);
    assert!(parts::parts(std::slice::from_ref(&path), &one.1, 2) >= 4);
    for jobs in [2, 3] {
        assert_eq!(
            vibrobox::record::source::check_on(&path, jobs).unwrap(),
            one,
            "{jobs} jobs"
        );
    }
}
