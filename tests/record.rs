//! Recordings: exact replay, live == replay observables, determinism of the bytes, damaged
//! files read up to the damage, write failures reported.

use std::path::{Path, PathBuf};
use vibrobox::engine::Engine;
use vibrobox::model::scene::{Scene, DEFAULT_SCENE_TOML};
use vibrobox::observe::Observer;
use vibrobox::record::{self, RecordMode, Recorder};
use vibrobox::sink::Fanout;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("vibrobox-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn vibrated(count: usize, cycles: u32) -> Scene {
    Scene::from_toml_with(
        DEFAULT_SCENE_TOML,
        &[
            format!("particles.count={count}"),
            format!("run.cycles={cycles}"),
            "run.skip_cycles=2".into(),
        ],
    )
    .unwrap()
}

fn periodic() -> Scene {
    Scene::from_toml(
        "seed = 4\n[particles]\ncount = 200\n[box]\nkind = \"periodic\"\narea_fraction = 0.3\n\
         [restitution]\nlaw = \"constant\"\nr = 0.95\n[run]\ntime = 0.2\nskip_time = 0.01\nsample_interval = 0.002\n",
    )
    .unwrap()
}

/// Record a run with a live observer attached; return the live measurements.
fn record(scene: &Scene, path: &Path, mode: RecordMode) -> vibrobox::observe::Measurements {
    let mut engine = Engine::new(scene).unwrap();
    let rec = Recorder::create(path, scene, mode).unwrap();
    let mut sink = Fanout(Observer::new(scene), rec);
    engine.run(scene.duration, &mut sink).unwrap();
    engine
        .finish(&mut sink)
        .expect("the sink reports no failure");
    let summary = sink.1.finish().unwrap();
    assert!(summary.bytes > 0);
    sink.0.measurements()
}

/// The central property: every snapshot is rebuilt bit for bit from the previous one and the
/// collisions in between, and the observer fed by the replay reports exactly the numbers the
/// live observer did (same code, same stream).
#[test]
fn replay_rebuilds_every_snapshot_bit_for_bit_and_matches_live_observables() {
    for (name, scene) in [("vibrated", vibrated(120, 12)), ("periodic", periodic())] {
        let path = tmp(&format!("{name}.mcap"));
        let live = record(&scene, &path, RecordMode::All);
        let mut obs = Observer::new(&scene);
        let r = record::replay(&path, &mut obs).unwrap();
        assert!(r.damage.is_none(), "{name}: {:?}", r.damage);
        assert!(r.complete, "{name}: final snapshot missing");
        assert!(
            r.collisions > 5_000,
            "{name}: only {} collisions",
            r.collisions
        );
        assert_eq!(
            r.verified + 1,
            r.snapshots,
            "{name}: every snapshot after the first is checked"
        );
        assert!(
            r.mismatches.is_empty(),
            "{name}: snapshots differ: {:?}",
            r.mismatches
        );
        assert_eq!(
            obs.measurements(),
            live,
            "{name}: replay and live observables differ"
        );
    }
}

/// The state at an arbitrary instant between snapshots equals the engine's state there.
#[test]
fn state_at_any_instant_equals_the_engine() {
    let scene = vibrated(100, 6);
    let path = tmp("instant.mcap");
    record(&scene, &path, RecordMode::All);
    let period = scene.drive().unwrap().period();
    for t in [0.0, 0.37 * period, 2.513 * period, 5.999 * period] {
        let (state, from) = record::state_at(&path, t).unwrap();
        assert!(from <= t);
        let mut engine = Engine::new(&scene).unwrap();
        engine.run(t, &mut ()).unwrap();
        for i in 0..scene.count {
            let (p, v) = state.wrapped_at(i, t);
            let (q, w) = engine.state().wrapped_at(i, t);
            assert!(
                (p - q).norm() < 1e-12 && (v - w).norm() < 1e-12,
                "disk {i} at t = {t}: {p:?} {v:?} vs {q:?} {w:?}"
            );
        }
    }
}

/// Past the recording's end there is nothing to rebuild: the flights would run on through
/// the lid and the piston. `state --at` past the end used to extrapolate and exit 0 (issue 19,
/// row 7); it must be an error that names the span, while the end itself is still readable.
#[test]
fn state_past_the_end_is_an_error_naming_the_span() {
    let scene = vibrated(40, 3);
    let path = tmp("past-end.mcap");
    record(&scene, &path, RecordMode::All);
    let end = scene.duration;
    let (_, from) = record::state_at(&path, end).expect("the final instant is recorded");
    assert!(
        (from - end).abs() < 1e-12,
        "the final snapshot is at the end: {from} vs {end}"
    );
    for t in [end + 1e-9, end + 1.0, 1e300] {
        let err = record::state_at(&path, t).expect_err("past the end");
        let text = err.to_string();
        assert!(
            matches!(err, record::RecordError::PastTheEnd { .. }) && text.contains("past the end"),
            "t = {t}: {text}"
        );
    }
}

/// Same scene and seed: the same bytes (no wall-clock time, no thread-count dependence).
#[test]
fn same_scene_and_seed_give_byte_identical_files() {
    let scene = vibrated(80, 5);
    let (a, b) = (tmp("det-a.mcap"), tmp("det-b.mcap"));
    record(&scene, &a, RecordMode::All);
    record(&scene, &b, RecordMode::All);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

/// A file cut anywhere is read up to its last complete chunk: never a panic, the damage
/// reported with its byte offset, and at least every collision of every chunk that ends before
/// the cut replayed (counted independently from the full file's chunk index). A chunk is used
/// only once its CRC holds, so the cut chunk itself is lost; at most every collision of the
/// chunks begun before the cut is replayed.
#[test]
fn truncated_recordings_recover_every_complete_chunk() {
    let scene = vibrated(150, 40);
    let path = tmp("full.mcap");
    // Keyframes (each opening a chunk) every 2^15 units of work: several chunks in a short run.
    let mut engine = Engine::new(&scene).unwrap();
    let mut rec = Recorder::create_keyframed(&path, &scene, RecordMode::All, 0, 1 << 15).unwrap();
    engine.run(scene.duration, &mut rec).unwrap();
    engine.finish(&mut rec).unwrap();
    rec.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let full = record::replay(&path, &mut ()).unwrap();
    // Collisions per chunk, from the summary of the intact file.
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
    let mut chunks: Vec<(u64, u64, u64)> = Vec::new(); // (start, end offset, collisions)
    for ci in &summary.chunk_indexes {
        let mut n = 0;
        for m in summary.stream_chunk(&bytes, ci).unwrap() {
            let m = m.unwrap();
            if m.channel.topic == "/collisions" {
                n += record::schema::decode_collisions(&m.data).unwrap().len() as u64;
            }
        }
        chunks.push((
            ci.chunk_start_offset,
            ci.chunk_start_offset + ci.chunk_length,
            n,
        ));
    }
    assert!(
        chunks.len() >= 4,
        "the test needs several chunks, got {}",
        chunks.len()
    );
    assert_eq!(chunks.iter().map(|c| c.2).sum::<u64>(), full.collisions);
    let cuts = 60;
    for k in 1..cuts {
        let cut = bytes.len() * k / cuts;
        let complete: u64 = chunks
            .iter()
            .filter(|c| c.1 <= cut as u64)
            .map(|c| c.2)
            .sum();
        let begun: u64 = chunks
            .iter()
            .filter(|c| c.0 < cut as u64)
            .map(|c| c.2)
            .sum();
        let p = tmp("cut.mcap");
        std::fs::write(&p, &bytes[..cut]).unwrap();
        match record::replay(&p, &mut ()) {
            Ok(r) => {
                let damage = r
                    .damage
                    .as_deref()
                    .unwrap_or_else(|| panic!("cut at {cut} of {} not reported", bytes.len()));
                assert!(damage.contains("damaged at byte"), "{damage}");
                assert!(r.mismatches.is_empty());
                assert!(
                    (complete..=begun).contains(&r.collisions),
                    "cut at {cut}: recovered {} collisions, complete chunks hold {complete}, begun ones {begun}",
                    r.collisions
                );
            }
            // Cut inside the first chunk (the one holding /run): refused, with a reason.
            Err(e) => assert!((cut as u64) < chunks[0].1, "cut at {cut}: {e}"),
        }
    }
    // Flipped bytes in the middle: a CRC or decode error, reported, no panic.
    let mut bad = bytes.clone();
    let mid = bad.len() / 2;
    for b in &mut bad[mid..mid + 64] {
        *b ^= 0x5a;
    }
    let p = tmp("flipped.mcap");
    std::fs::write(&p, &bad).unwrap();
    if let Ok(r) = record::replay(&p, &mut ()) {
        assert!(r.damage.is_some() || !r.mismatches.is_empty());
    }
}

#[test]
fn unwritable_path_fails_clearly() {
    let scene = vibrated(20, 3);
    let err = Recorder::create(
        std::path::Path::new("/proc/vibrobox/nope.mcap"),
        &scene,
        RecordMode::All,
    )
    .err()
    .expect("cannot create under /proc");
    assert!(err.to_string().contains("/proc/vibrobox"), "{err}");
}

/// Disk full: the writer fails, the run is asked to stop, and `finish` reports the error
/// instead of writing a summary.
#[cfg(target_os = "linux")]
#[test]
fn disk_full_stops_the_run_and_reports_the_error() {
    let scene = vibrated(300, 400);
    let mut engine = Engine::new(&scene).unwrap();
    let mut rec = match Recorder::create(std::path::Path::new("/dev/full"), &scene, RecordMode::All)
    {
        Ok(r) => r,
        // The header may already fail: also a clear error.
        Err(e) => return assert!(e.to_string().contains("space"), "{e}"),
    };
    let end = engine.run(scene.duration, &mut rec).unwrap();
    assert_eq!(
        end,
        vibrobox::engine::RunEnd::Stopped,
        "the recorder must stop the engine"
    );
    assert!(engine.now() < scene.duration);
    let err = rec.finish().expect_err("a full disk is an error");
    assert!(err.to_string().contains("space"), "{err}");
}

/// Sparse snapshots (one per cycle instead of twenty): the replay rebuilds the nineteen samples
/// in between exactly (the engine synchronises at every sample instant, and so does the
/// reader), so the observables still match the live run bit for bit.
#[test]
fn sparse_snapshots_still_replay_every_sample_exactly() {
    let scene = vibrated(120, 10);
    let path = tmp("sparse.mcap");
    let mut engine = Engine::new(&scene).unwrap();
    let rec = Recorder::create_with(&path, &scene, RecordMode::All, 20).unwrap();
    let mut sink = Fanout(Observer::new(&scene), rec);
    engine.run(scene.duration, &mut sink).unwrap();
    engine
        .finish(&mut sink)
        .expect("the sink reports no failure");
    let summary = sink.1.finish().unwrap();
    assert_eq!(
        summary.snapshots,
        10 + 1 + 1,
        "one per cycle, plus t = end and the final"
    );
    let live = sink.0.measurements();
    let mut obs = Observer::new(&scene);
    let r = record::replay(&path, &mut obs).unwrap();
    assert!(r.mismatches.is_empty(), "{:?}", r.mismatches);
    assert_eq!(r.verified + 1, r.snapshots);
    assert_eq!(obs.measurements(), live);
    assert_eq!(live.samples, 8 * 20, "8 measured cycles of 20 samples");
    // And the state between snapshots is the engine's.
    let t = 0.3377;
    let (state, from) = record::state_at(&path, t).unwrap();
    assert!(t - from <= 0.05 + 1e-12);
    let mut e2 = Engine::new(&scene).unwrap();
    e2.run(t, &mut ()).unwrap();
    for i in 0..scene.count {
        let (p, v) = state.wrapped_at(i, t);
        let (q, w) = e2.state().wrapped_at(i, t);
        assert!((p - q).norm() < 1e-12 && (v - w).norm() < 1e-12, "disk {i}");
    }
}

/// The bits of a state, for exact comparisons.
fn bits(state: &vibrobox::model::state::State) -> Vec<u64> {
    state
        .disks
        .iter()
        .flat_map(|d| [d.pos.x, d.pos.y, d.vel.x, d.vel.y, d.t])
        .map(f64::to_bits)
        .collect()
}

/// Format 2 stores keyframes only, and `state --at` starts from the last one before the
/// instant, found in the chunk index: the state is then bit for bit the one rebuilt from a
/// file that stores every sample (where the last sample before t is itself a snapshot).
#[test]
fn state_at_seeks_to_the_last_keyframe_and_rebuilds_the_same_bits() {
    let scene = Scene::from_toml_with(
        DEFAULT_SCENE_TOML,
        &["run.cycles=40".into(), "run.skip_cycles=2".into()],
    )
    .unwrap();
    let sparse = tmp("keyframes.mcap");
    let dense = tmp("every-sample.mcap");
    record(&scene, &sparse, RecordMode::All);
    let mut engine = Engine::new(&scene).unwrap();
    let mut rec = Recorder::create_with(&dense, &scene, RecordMode::All, 1).unwrap();
    engine.run(scene.duration, &mut rec).unwrap();
    engine.finish(&mut rec).unwrap();
    rec.finish().unwrap();
    let index = record::reader::chunk_index(&sparse).unwrap();
    let snapshots = record::Reader::open(&sparse)
        .unwrap()
        .channel_id("/snapshots")
        .unwrap();
    let keyframes = index
        .iter()
        .filter(|c| c.channels.contains(&snapshots))
        .count();
    // 500 disks, 20 samples and about 4 000 collisions a cycle: 2^18 units of work every
    // ~18 cycles, so sample 0, two more, and the final snapshot.
    assert!((3..=5).contains(&keyframes), "{keyframes} keyframe chunks");
    let period = scene.drive().unwrap().period();
    for t in [0.3 * period, 17.77 * period, 30.0 * period, 39.9 * period] {
        let (a, from) = record::state_at(&sparse, t).unwrap();
        let (b, _) = record::state_at(&dense, t).unwrap();
        assert_eq!(bits(&a), bits(&b), "t = {t}");
        if t > 20.0 * period {
            assert!(from > 10.0 * period, "t = {t} rebuilt from {from}: no seek");
        }
    }
}

/// Format 1 (stored impact speed and restitution, a snapshot at every sample) is still read:
/// a file written by the format-1 writer (`tests/data/format1-n150.mcap`, made by vibrobox at
/// cb576a4 with `simulate --set particles.count=150 --cycles 3 --skip-cycles 1
/// --snapshot-every 4`) replays with every snapshot rebuilt bit for bit, and gives the events
/// and the states of the same scene run today with the numerics of its day (the platform's
/// `pow`; format 1 stored every restitution, so its replay does not depend on them).
#[test]
fn format_1_recordings_are_still_read_bit_for_bit() {
    use vibrobox::sink::Digest;
    let old = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/format1-n150.mcap");
    let info = record::Reader::open(&old).unwrap().info;
    assert_eq!(info.format_version, 1);
    let mut d_old = Digest::default();
    let r = record::replay(&old, &mut d_old).unwrap();
    assert!(r.complete && r.damage.is_none(), "{r:?}");
    assert!(r.mismatches.is_empty(), "{:?}", r.mismatches);
    assert_eq!(r.verified + 1, r.snapshots);
    assert!(r.snapshots >= 15 && r.collisions > 2_000, "{r:?}");
    // The same scene today, with the numerics the old file was made with (the platform's
    // pow, x86-64 glibc): the same events, in a format-2 file.
    let scene = info.scene().unwrap();
    let numerics = vibrobox::model::restitution::Numerics::PlatformPow;
    let new = tmp("format2-of-format1.mcap");
    {
        let mut engine = Engine::new(&scene).unwrap().with_numerics(numerics);
        let mut rec = Recorder::create_as(
            &new,
            &scene,
            RecordMode::All,
            0,
            record::writer::default_keyframes(scene.count),
            None,
            numerics,
        )
        .unwrap();
        engine.run(scene.duration, &mut rec).unwrap();
        engine.finish(&mut rec).unwrap();
        rec.finish().unwrap();
    }
    let mut d_new = Digest::default();
    let r2 = record::replay(&new, &mut d_new).unwrap();
    assert_eq!(r2.collisions, r.collisions);
    let mut d_live = Digest::default();
    let mut engine = Engine::new(&scene).unwrap().with_numerics(numerics);
    engine.run(scene.duration, &mut d_live).unwrap();
    engine.finish(&mut d_live).unwrap();
    assert_eq!(
        (d_old.hash, d_old.collisions),
        (d_live.hash, d_live.collisions),
        "the old file's events are today's"
    );
    assert_eq!(d_new.hash, d_live.hash);
    for t in [0.0137, 0.0833, 0.149] {
        let (a, _) = record::state_at(&old, t).unwrap();
        let (b, _) = record::state_at(&new, t).unwrap();
        assert_eq!(bits(&a), bits(&b), "t = {t}");
    }
}

/// The restitution numerics travel with the file. A run of the paper's law made with each
/// numerics (`Engine::with_numerics`, `Recorder::create_as`) replays with every
/// keyframe rebuilt bit for bit and the live run's events, the reader taking the numerics
/// from `/run`; the two runs differ (the law's last bit changes the chaotic trajectory), so a
/// reader that ignored the field would fail one of the two. And a file written before the
/// field existed (`tests/data/rv-platform-pow-n150.mcap`, made by vibrobox at 6cb60dc with
/// `simulate --set particles.count=150 --cycles 6 --skip-cycles 0 --record all
/// --keyframe-every 4096`, x86-64 glibc) is read as the platform's `pow` and verifies.
#[test]
fn restitution_numerics_are_read_from_the_file() {
    use vibrobox::model::restitution::Numerics;
    use vibrobox::sink::Digest;
    let scene = vibrated(150, 4);
    let mut hashes = Vec::new();
    for numerics in [Numerics::Portable, Numerics::PlatformPow] {
        let path = tmp(&format!("numerics-{}.mcap", numerics.name()));
        let mut engine = Engine::new(&scene).unwrap().with_numerics(numerics);
        let rec = Recorder::create_as(
            &path,
            &scene,
            RecordMode::All,
            0,
            record::writer::Keyframes::by_work(2048),
            None,
            numerics,
        )
        .unwrap();
        let mut sink = Fanout(Digest::default(), rec);
        engine.run(scene.duration, &mut sink).unwrap();
        engine.finish(&mut sink).unwrap();
        sink.1.finish().unwrap();
        let info = record::Reader::open(&path).unwrap().info;
        assert_eq!(info.restitution_numerics, numerics.name());
        let mut replayed = Digest::default();
        let r = record::replay(&path, &mut replayed).unwrap();
        assert!(r.mismatches.is_empty(), "{numerics:?}: {:?}", r.mismatches);
        assert!(r.verified >= 3, "{numerics:?}: {r:?}");
        assert_eq!(
            (replayed.hash, replayed.collisions),
            (sink.0.hash, sink.0.collisions),
            "{numerics:?}"
        );
        hashes.push(sink.0.hash);
    }
    assert_ne!(
        hashes[0], hashes[1],
        "the numerics should change the run's bits"
    );

    let old =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/rv-platform-pow-n150.mcap");
    let info = record::Reader::open(&old).unwrap().info;
    assert_eq!(
        info.numerics(),
        Ok(Numerics::PlatformPow),
        "a file that names none"
    );
    let (r, _) = record::source::check(&old).unwrap();
    assert!(r.mismatches.is_empty(), "{:?}", r.mismatches);
    assert!(r.verified >= 5 && r.collisions == 4817, "{r:?}");
    let v =
        vibrobox::study::verify::verify(&old, &std::sync::atomic::AtomicBool::new(false)).unwrap();
    assert!(v.difference.is_none(), "{:?}", v.difference);
    assert!(
        v.run_notes
            .iter()
            .any(|n| n.contains("restitution numerics platform-pow")),
        "{:?}",
        v.run_notes
    );
}

/// Bytes after the footer (a second recording written onto the end, say) are damage that
/// `inspect` reports; the recording before them still replays whole.
#[test]
fn bytes_after_the_footer_are_reported() {
    let scene = vibrated(60, 3);
    let path = tmp("appended.mcap");
    record(&scene, &path, RecordMode::All);
    let whole = std::fs::read(&path).unwrap();
    let mut d = vibrobox::sink::Digest::default();
    let intact = record::replay(&path, &mut d).unwrap();
    assert!(intact.damage.is_none());
    for extra in [whole.clone(), b"x".to_vec()] {
        let twice = tmp("appended-twice.mcap");
        let mut bytes = whole.clone();
        bytes.extend_from_slice(&extra);
        std::fs::write(&twice, &bytes).unwrap();
        let mut d2 = vibrobox::sink::Digest::default();
        let r = record::replay(&twice, &mut d2).unwrap();
        let why = r.damage.clone().expect("appended bytes are damage");
        assert!(why.contains("after the recording's end"), "{why}");
        assert!(r.complete && r.collisions == intact.collisions);
        assert_eq!((d2.hash, d2.collisions), (d.hash, d.collisions));
        let (_, tally) = record::source::check(&twice).unwrap();
        assert_eq!(
            tally.disk_disk + tally.disk_lid + tally.disk_piston,
            intact.collisions
        );
        // Damage outside the messages costs no state, up to the end.
        let (a, _) = record::state_at(&twice, scene.duration).unwrap();
        let (b, _) = record::state_at(&path, scene.duration).unwrap();
        assert_eq!(bits(&a), bits(&b));
    }
}

/// A flipped bit in the scene attachment is damage that is reported, and costs nothing else:
/// the scene is also in `/run`, and the replay reads past it.
#[test]
fn a_damaged_attachment_is_reported_and_read_past() {
    let scene = vibrated(60, 3);
    let path = tmp("attachment.mcap");
    record(&scene, &path, RecordMode::All);
    let mut bytes = std::fs::read(&path).unwrap();
    let mut d = vibrobox::sink::Digest::default();
    let intact = record::replay(&path, &mut d).unwrap();
    let name = bytes.windows(10).position(|w| w == b"scene.toml").unwrap();
    let text = name
        + bytes[name..]
            .windows(11)
            .position(|w| w == b"[particles]")
            .unwrap();
    bytes[text + 3] ^= 0x01;
    let bad = tmp("attachment-bad.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    let mut d2 = vibrobox::sink::Digest::default();
    let r = record::replay(&bad, &mut d2).unwrap();
    let why = r.damage.clone().expect("reported");
    assert!(why.contains("attachment") && why.contains("CRC"), "{why}");
    assert!(r.complete);
    assert_eq!((d2.hash, r.collisions), (d.hash, intact.collisions));
    let (c, _) = record::source::check(&bad).unwrap();
    assert!(c.complete && c.damage.is_some_and(|w| w.contains("attachment")));
}

/// A recording of snapshots alone (no collisions) replays every stored snapshot to the end,
/// and `state --at t` is the last snapshot at or before t, flown to t.
#[test]
fn snapshot_only_recordings_replay_whole_and_state_at_stops_at_t() {
    let scene = vibrated(60, 4);
    let path = tmp("snapshots-only.mcap");
    let mut engine = Engine::new(&scene).unwrap();
    let mut rec = Recorder::create_with(&path, &scene, RecordMode::Snapshots, 5).unwrap();
    engine.run(scene.duration, &mut rec).unwrap();
    engine.finish(&mut rec).unwrap();
    let summary = rec.finish().unwrap();
    let r = record::replay(&path, &mut ()).unwrap();
    assert!(r.complete && r.damage.is_none(), "{r:?}");
    assert_eq!(r.snapshots, summary.snapshots);
    assert_eq!(r.stats, 4, "one /stats a cycle");
    let (c, _) = record::source::check(&path).unwrap();
    assert!(c.complete && c.snapshots == summary.snapshots, "{c:?}");
    let dt = 5.0 * scene.sample_interval;
    for t in [0.013, 0.1, 0.17] {
        let (_, from) = record::state_at(&path, t).unwrap();
        assert!(from <= t && t - from < dt + 1e-12, "t = {t} from {from}");
    }
}

/// Issue 30, item 5: keyframes stay a small share of a big box's file. An elastic periodic box
/// of N = 4096 disks at φ = 0.5 over 0.6 s, sampled every 0.2 ms (3000 samples, about 3·10⁶
/// collisions: a sample's N units of work outweigh its collisions, as in the runs):
/// the work rule alone made a keyframe every ~50 samples, 60 of them, about 30 % of the file.
/// The rule of [`vibrobox::record::writer::default_keyframes`] (128·N collisions besides 2¹⁸
/// units) leaves at least two keyframes besides sample 0 and the end, all snapshots ≤ 5 % of
/// the file, and `state --at` still rebuilds the bits of a file keyframed at every sample.
/// Boxes of N ≤ 2048 (the paper's) keep the work rule.
#[test]
fn keyframes_stay_a_small_share_of_a_big_box() {
    use vibrobox::record::writer::{default_keyframes, Keyframes, KEYFRAME_WORK};
    assert_eq!(default_keyframes(500), Keyframes::by_work(KEYFRAME_WORK));
    assert_eq!(default_keyframes(2048), Keyframes::by_work(KEYFRAME_WORK));
    assert_eq!(default_keyframes(4096).collisions, 128 * 4096);
    let n = 4096;
    let scene = Scene::from_toml(&format!(
        "seed = 2\n[particles]\ncount = {n}\ndiameter = 0.002\nmass = 3e-5\ninit_speed = 1.0\n\
         [box]\nkind = \"periodic\"\narea_fraction = 0.5\n[restitution]\nlaw = \"elastic\"\n\
         [run]\ntime = 0.6\nskip_time = 0\nsample_interval = 0.0002\n"
    ))
    .unwrap();
    let path = tmp("big-box.mcap");
    record(&scene, &path, RecordMode::All);
    let reader = record::Reader::open(&path).unwrap();
    assert_eq!(reader.info.keyframe_collisions, 128 * n as u64);
    let bytes = std::fs::metadata(&path).unwrap().len();
    let r = record::replay(&path, &mut ()).unwrap();
    assert!(r.mismatches.is_empty() && r.complete);
    let share = (r.snapshots * 32 * n as u64) as f64 / bytes as f64;
    eprintln!(
        "{} snapshots, {:.2} % of {bytes} bytes, {} collisions: {:.2} bytes a collision",
        r.snapshots,
        100.0 * share,
        r.collisions,
        bytes as f64 / r.collisions as f64
    );
    assert!(
        r.snapshots >= 4,
        "{} snapshots: sample 0, two keyframes, the end",
        r.snapshots
    );
    assert!(
        share <= 0.05,
        "snapshots are {:.1} % of the file",
        100.0 * share
    );
    let dense = tmp("big-box-dense.mcap");
    let mut engine = Engine::new(&scene).unwrap();
    let mut rec = Recorder::create_with(&dense, &scene, RecordMode::All, 1).unwrap();
    engine.run(scene.duration, &mut rec).unwrap();
    engine.finish(&mut rec).unwrap();
    rec.finish().unwrap();
    for t in [0.05, 0.33, 0.59] {
        let (a, _) = record::state_at(&path, t).unwrap();
        let (b, _) = record::state_at(&dense, t).unwrap();
        assert_eq!(bits(&a), bits(&b), "t = {t}");
    }
}
