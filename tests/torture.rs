//! Torture tests (issue 19): damaged recordings and extreme scenes, generated from fixed seeds.
//!
//! **Damaged recordings.** One recording of several chunks is damaged in every way a file gets
//! damaged: cut at every record boundary and at random offsets, single bits flipped, blocks
//! zeroed, data appended. Each damaged file goes through the three readers users run:
//! `replay` (what `inspect` and `analyze` rebuild from), `state_at` (`vibrobox state`) and
//! `analyze`. No case may panic, and every output must be an error or equal, bit for bit, to
//! the output of an *intact prefix*: the file cut at the start of the record the first damaged
//! byte falls in (the reader must lose nothing before the damage and invent nothing after it),
//! or the whole file (damage to a record the readers do not use: the attachment, an index, the
//! summary).
//!
//! **Extreme scenes.** Every numeric key of the scene, set to NaN, ±inf, 0, −0, ±1e308,
//! ±1e-300, the ends of the accepted range (1e-40, 1e40) and huge counts, runs through the real
//! `vibrobox simulate`: each must exit 2 with the field named, or run and end within its
//! budget with status 0. Never a panic (101) or an abort (134).
//!
//! The counts each test ran are printed (`cargo test --test torture -- --nocapture`) and stated
//! in docs/faults.md.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use vibrobox::engine::Engine;
use vibrobox::hash::Fnv1a;
use vibrobox::model::scene::{Scene, DEFAULT_SCENE_TOML};
use vibrobox::record::{self, state_at, RecordMode, Recorder};
use vibrobox::{Collision, Flow, Sample, Sink};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("vibrobox-torture-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A digest of everything a replay hands its sink: every collision and every sample's state.
#[derive(Default)]
struct Digest(Fnv1a);

impl Sink for Digest {
    fn collision(&mut self, c: &Collision) -> Flow {
        let h = &mut self.0;
        h.write(&(c.index).to_le_bytes());
        h.write(&(c.time.to_bits()).to_le_bytes());
        h.write(&(c.i as u64).to_le_bytes());
        h.write(&(c.j as u64).to_le_bytes());
        h.write(&(c.kind as u64 | (c.guarded as u64) << 8).to_le_bytes());
        for v in [c.vel_i, c.vel_j, c.impulse] {
            h.write(&(v.x.to_bits()).to_le_bytes());
            h.write(&(v.y.to_bits()).to_le_bytes());
        }
        Flow::Continue
    }
    fn sample(&mut self, s: &Sample) -> Flow {
        let h = &mut self.0;
        h.write(&(s.index).to_le_bytes());
        h.write(&(s.time.to_bits()).to_le_bytes());
        for i in 0..s.state.len() {
            let (p, v) = s.state.wrapped_at(i, s.time);
            for x in [p.x, p.y, v.x, v.y] {
                h.write(&(x.to_bits()).to_le_bytes());
            }
        }
        Flow::Continue
    }
}

/// What one reader made of a file: its result as text, or `None` for an error.
type Output = Option<String>;

/// The replay's digest and counts.
fn replay_output(path: &Path) -> Output {
    let mut d = Digest::default();
    let r = record::replay(path, &mut d).ok()?;
    assert!(
        r.mismatches.is_empty(),
        "{}: a replay rebuilt a snapshot that differs: {:?}",
        path.display(),
        r.mismatches
    );
    Some(format!(
        "{:016x} {} {} {} {}",
        d.0.finish(),
        r.collisions,
        r.snapshots,
        r.verified,
        r.complete
    ))
}

/// `inspect`'s check (`record::source::check`, split at the keyframes over every core): its
/// counts.
fn check_output(path: &Path) -> Output {
    let (r, tally) = record::source::check(path).ok()?;
    assert!(
        r.mismatches.is_empty(),
        "{}: {:?}",
        path.display(),
        r.mismatches
    );
    Some(format!(
        "{tally:?} {} {} {} {}",
        r.collisions, r.snapshots, r.verified, r.complete
    ))
}

/// Every disk at `t`, as bits.
fn state_output(path: &Path, t: f64) -> Output {
    let (state, from) = state_at(path, t).ok()?;
    let mut h = Fnv1a::default();
    h.write(&(from.to_bits()).to_le_bytes());
    for d in &state.disks {
        for x in [d.pos.x, d.pos.y, d.vel.x, d.vel.y, d.t] {
            h.write(&(x.to_bits()).to_le_bytes());
        }
    }
    Some(format!("{:016x}", h.finish()))
}

/// `analyze`'s whole report, as JSON without its wall times.
fn analyze_output(path: &Path) -> Output {
    let opts = vibrobox::observe::profiles::AnalyzeOptions::default();
    let r = vibrobox::observe::profiles::analyze(path, &opts).ok()?;
    let mut v = serde_json::to_value(&r).unwrap();
    v.as_object_mut().unwrap().remove("replay");
    Some(v.to_string())
}

/// Start offsets of the file's top-level records (after the 8-byte magic).
fn record_starts(bytes: &[u8]) -> Vec<usize> {
    let mut starts = vec![];
    let mut at = 8;
    while at + 9 <= bytes.len() {
        starts.push(at);
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        at += 9 + len;
    }
    starts
}

/// The intact prefix for damage starting at byte `first`: the file cut where the record
/// holding that byte begins (the magic, when the damage is in it).
fn prefix_end(starts: &[usize], first: usize) -> usize {
    starts
        .iter()
        .copied()
        .take_while(|&s| s <= first)
        .last()
        .unwrap_or(0)
        .min(first)
}

struct Damaged {
    what: String,
    bytes: Vec<u8>,
    /// First byte that differs from the intact file (its length, for appended data).
    first: usize,
}

/// The damage generator: cuts at every record boundary (and just after it) and at random
/// offsets, single bit flips, zeroed blocks, appended bytes.
fn damages(bytes: &[u8], starts: &[usize], rng: &mut ChaCha8Rng, random: usize) -> Vec<Damaged> {
    let n = bytes.len();
    let mut out = vec![];
    for &s in starts.iter().chain(std::iter::once(&n)) {
        for cut in [s, s + 1, s + 9] {
            if cut < n {
                out.push(Damaged {
                    what: format!("cut at {cut}"),
                    bytes: bytes[..cut].to_vec(),
                    first: cut,
                });
            }
        }
    }
    for k in 0..random {
        let mut b = bytes.to_vec();
        let (what, first) = match k % 4 {
            0 => {
                let cut = rng.random_range(0..n);
                b.truncate(cut);
                (format!("cut at {cut}"), cut)
            }
            1 => {
                let at = rng.random_range(0..n);
                let bit = rng.random_range(0..8);
                b[at] ^= 1 << bit;
                (format!("bit {bit} of byte {at} flipped"), at)
            }
            2 => {
                let at = rng.random_range(0..n);
                let len = rng.random_range(1..4096).min(n - at);
                let first = (at..at + len).find(|&i| b[i] != 0).unwrap_or(n);
                b[at..at + len].fill(0);
                (format!("{len} bytes zeroed at {at}"), first)
            }
            _ => {
                let len = rng.random_range(1..100_000);
                if rng.random_bool(0.5) {
                    b.extend((0..len).map(|_| rng.random::<u8>()));
                    (format!("{len} random bytes appended"), n)
                } else {
                    let from = rng.random_range(0..n);
                    b.extend_from_slice(&bytes[from..]);
                    (format!("the file from {from} appended again"), n)
                }
            }
        };
        if first < n || b.len() > n {
            out.push(Damaged {
                what,
                bytes: b,
                first,
            });
        }
    }
    out
}

/// A small recording of several chunks: 150 disks, 45 cycles, close keyframes, named `name`.
fn recording(name: &str) -> (PathBuf, Vec<u8>) {
    let scene = Scene::from_toml_with(
        DEFAULT_SCENE_TOML,
        &[
            "particles.count=150".into(),
            "run.cycles=45".into(),
            "run.skip_cycles=2".into(),
        ],
    )
    .unwrap();
    let path = tmp(&format!("{name}.mcap"));
    let mut engine = Engine::new(&scene).unwrap();
    // Keyframes every 2^15 units of work (one about every 6 cycles) instead of 2^18: a
    // format-2 chunk ends at each, so the short run makes several chunks.
    let mut rec = Recorder::create_keyframed(&path, &scene, RecordMode::All, 0, 1 << 15).unwrap();
    engine.run(scene.duration, &mut rec).unwrap();
    engine.finish(&mut rec).unwrap();
    rec.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    (path, bytes)
}

/// Damaged recordings: no panic, no hang, and every output an error or an intact prefix's.
/// 1 700 files (the cuts at every record boundary and 1 600 random damages, seed 19): every
/// one replayed, every fourth through `state_at` at three instants, every tenth analysed.
#[test]
fn damaged_recordings_give_an_error_or_an_intact_prefix() {
    let (intact, bytes) = recording("prefixes");
    let starts = record_starts(&bytes);
    let chunks = starts.iter().filter(|&&s| bytes[s] == 0x06).count();
    assert!(chunks >= 4, "the test needs several chunks, got {chunks}");
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    let cases = damages(&bytes, &starts, &mut rng, 1600);
    let instants = [0.3, 1.2, 2.2];
    // Outputs of the intact prefixes, computed once each.
    let mut prefixes: HashMap<usize, [Output; 6]> = HashMap::new();
    let mut outputs_of = |end: usize| -> [Output; 6] {
        prefixes
            .entry(end)
            .or_insert_with(|| {
                let p = if end == bytes.len() {
                    intact.clone()
                } else {
                    let p = tmp(&format!("prefix-{end}.mcap"));
                    std::fs::write(&p, &bytes[..end]).unwrap();
                    p
                };
                [
                    replay_output(&p),
                    state_output(&p, instants[0]),
                    state_output(&p, instants[1]),
                    state_output(&p, instants[2]),
                    analyze_output(&p),
                    check_output(&p),
                ]
            })
            .clone()
    };
    let whole = outputs_of(bytes.len());
    assert!(whole.iter().all(Option::is_some), "the intact file reads");
    let start = Instant::now();
    let (mut replays, mut states, mut analyses, mut checks, mut errors) = (0, 0, 0, 0, 0);
    let mut failures = vec![];
    let path = tmp("damaged.mcap");
    for (k, case) in cases.iter().enumerate() {
        std::fs::write(&path, &case.bytes).unwrap();
        let prefix = outputs_of(prefix_end(&starts, case.first).min(bytes.len()));
        let mut check = |slot: usize, out: std::thread::Result<Output>| {
            match &out {
            Err(_) => failures.push(format!("{}: reader {slot} panicked", case.what)),
            Ok(None) => errors += 1,
            Ok(o) if *o == prefix[slot] || *o == whole[slot] => {}
            Ok(Some(o)) => failures.push(format!(
                "{}: reader {slot} gave {o:.80}, neither the intact prefix's {:.80?} nor the whole file's",
                case.what, prefix[slot]
            )),
        }
        };
        let t0 = Instant::now();
        check(0, std::panic::catch_unwind(|| replay_output(&path)));
        replays += 1;
        if k % 4 == 0 {
            for (i, &t) in instants.iter().enumerate() {
                check(1 + i, std::panic::catch_unwind(|| state_output(&path, t)));
                states += 1;
            }
        }
        if k % 10 == 0 {
            check(4, std::panic::catch_unwind(|| analyze_output(&path)));
            analyses += 1;
        }
        if k % 4 == 1 {
            check(5, std::panic::catch_unwind(|| check_output(&path)));
            checks += 1;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "{}: the readers took {:?} (a hang?)",
            case.what,
            t0.elapsed()
        );
    }
    println!(
        "{} damaged files ({replays} replays, {states} states, {analyses} analyses, {checks} checks) in {:.1} s: {} errors, {} panics or silent differences",
        cases.len(),
        start.elapsed().as_secs_f64(),
        errors,
        failures.len()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// A damaged chunk in the middle costs only its own span: the reader reports it with the time
/// span it lost, goes on, and `state_at` after the next intact snapshot is exact.
#[test]
fn a_damaged_chunk_is_skipped_and_reading_goes_on() {
    let (intact, bytes) = recording("one-bad-chunk-intact");
    let starts = record_starts(&bytes);
    let chunks: Vec<usize> = starts
        .iter()
        .copied()
        .filter(|&s| bytes[s] == 0x06)
        .collect();
    // Flip one bit in the middle of the third chunk's compressed data.
    let at = chunks[2] + 200;
    let mut bad = bytes.clone();
    bad[at] ^= 0x08;
    let path = tmp("one-bad-chunk.mcap");
    std::fs::write(&path, &bad).unwrap();
    let sv = record::reader::survey(&path).unwrap();
    assert_eq!(sv.damaged.len(), 1, "{:?}", sv.damaged);
    assert!(
        sv.damaged[0].contains("CRC") && sv.damaged[0].contains("lost t = "),
        "{}",
        sv.damaged[0]
    );
    assert!(sv.collisions_after > 0 && sv.snapshots_after > 0);
    // The last instant of the run is after the damage: rebuilt exactly from the snapshots
    // after it, as from the intact file.
    let end = 44.5 / 20.0;
    assert_eq!(state_output(&path, end), state_output(&intact, end));
}

/// The scene is kept three times (the `/run` message, the CRC'd attachment, the metadata): a
/// flipped bit in the attachment costs nothing, and a lost first chunk (the one with `/run`)
/// still leaves a readable file whose scene comes from the attachment and the metadata.
#[test]
fn one_flipped_bit_cannot_take_the_scene_with_it() {
    let (intact, bytes) = recording("scene-copies");
    let whole = replay_output(&intact);
    let att = bytes
        .windows(10)
        .position(|w| w == b"scene.toml")
        .expect("the attachment");
    let mut bad = bytes.clone();
    bad[att + 100] ^= 0x20;
    let p = tmp("bad-attachment.mcap");
    std::fs::write(&p, &bad).unwrap();
    assert_eq!(replay_output(&p), whole, "the attachment is not needed");
    assert_eq!(check_output(&p), check_output(&intact));
    // The first chunk holds /run: damage it, and the reader opens the file from the copies.
    let starts = record_starts(&bytes);
    let first = *starts.iter().find(|&&s| bytes[s] == 0x06).unwrap();
    let mut bad = bytes.clone();
    bad[first + 60] ^= 0x01;
    let p = tmp("bad-first-chunk.mcap");
    std::fs::write(&p, &bad).unwrap();
    let reader = record::Reader::open(&p).expect("opened from the attachment and metadata");
    let good = record::Reader::open(&intact).unwrap();
    assert_eq!(reader.info.scene_toml, good.info.scene_toml);
    assert_eq!(reader.info.record, good.info.record);
    assert_eq!(reader.info.scene().unwrap(), good.info.scene().unwrap());
    // And the chunk lost held no event: the whole run replays, and is checked whole (each
    // segment's reader meets that damage on opening, before the chunk it starts at).
    assert_eq!(replay_output(&p), whole);
    assert_eq!(check_output(&p), check_output(&intact));
}

/// Every numeric scene key, at every extreme value, through the real `vibrobox simulate`.
#[test]
fn extreme_scene_values_exit_2_or_run_within_budget() {
    let keys = [
        "seed",
        "particles.layers",
        "particles.count",
        "particles.diameter",
        "particles.mass",
        "particles.init_speed",
        "box.width",
        "box.gap",
        "box.lid_height",
        "drive.amplitude",
        "drive.velocity",
        "drive.frequency",
        "restitution.r0",
        "restitution.v0",
        "collapse_guard.contact_time",
        "collapse_guard.contact_fraction",
        "collapse_guard.threshold",
        "collapse_guard.speed_fraction",
        "gravity.g",
        "run.cycles",
        "run.time",
        "run.skip_cycles",
        "run.skip_time",
        "run.samples_per_cycle",
        "run.sample_interval",
    ];
    let periodic_keys = [
        "box.height",
        "box.area_fraction",
        "box.width",
        "particles.count",
        "run.time",
        "run.sample_interval",
        "run.skip_time",
    ];
    let values = [
        "nan",
        "inf",
        "-inf",
        "0",
        "-0.0",
        "1e308",
        "-1e308",
        "1e-300",
        "-1e-300",
        "1e-40",
        "1e40",
        "9223372036854775807",
        "-9223372036854775808",
        "18446744073709551615",
        "4294967297",
    ];
    let periodic = [
        "box.kind=periodic",
        "box.gap=",
        "box.width=",
        "box.area_fraction=0.3",
        "particles.layers=",
        "particles.count=100",
        "run.cycles=",
        "run.skip_cycles=",
        "run.samples_per_cycle=",
        "run.time=0.05",
    ];
    let mut cases: Vec<Vec<String>> = vec![];
    for k in keys {
        for v in values {
            // A short run, unless the key is the run's own.
            let mut sets: Vec<String> = if k.starts_with("run.") {
                vec![]
            } else {
                vec!["run.cycles=2".into(), "run.skip_cycles=1".into()]
            };
            // The guard acts only where the law can collapse.
            if k.starts_with("collapse_guard.") {
                sets.extend([
                    "restitution.law=constant".into(),
                    "restitution.r=0.95".into(),
                ]);
            }
            sets.push(format!("{k}={v}"));
            cases.push(sets);
        }
    }
    for k in periodic_keys {
        for v in values {
            let mut sets: Vec<String> = periodic.iter().map(|s| s.to_string()).collect();
            sets.push(format!("{k}={v}"));
            cases.push(sets);
        }
    }
    let budget = Duration::from_secs(60);
    let (mut refused, mut ran, mut stalled, mut long) = (0, 0, 0, 0);
    let mut failures = vec![];
    let start = Instant::now();
    for sets in &cases {
        // A scene the library accepts with an estimate beyond a minute of computing (10⁸
        // collisions at 1.7·10⁶ a second) is a long run, within the budget its estimate states
        // (at most 10¹³): not run here.
        if let Ok(scene) = Scene::from_toml_with(DEFAULT_SCENE_TOML, sets) {
            if scene.collision_estimate() > 1e8 {
                assert!(scene.collision_estimate() <= 1e13);
                long += 1;
                continue;
            }
        }
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_vibrobox"));
        cmd.args(["simulate", "--record", "none", "--quiet"]);
        for s in sets {
            cmd.arg("--set").arg(s);
        }
        let mut child = cmd
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let t0 = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break Some(s);
            }
            if t0.elapsed() > budget {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        let mut err = String::new();
        use std::io::Read;
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        let last = sets.last().unwrap();
        let key = last.split('=').next().unwrap();
        match status.and_then(|s| s.code()) {
            Some(2) if err.contains(key) => refused += 1,
            // An inelastic collapse the guard did not prevent: a physical outcome, named.
            Some(2) if err.contains("the simulation stalled") => stalled += 1,
            Some(2) => failures.push(format!("{sets:?}: exit 2 without naming a field: {err}")),
            Some(0) => ran += 1,
            None if status.is_none() => {
                failures.push(format!("{sets:?}: still running after {budget:?}"))
            }
            other => failures.push(format!("{sets:?}: exit {other:?}: {err}")),
        }
    }
    println!(
        "{} extreme scenes in {:.1} s: {refused} refused with the field named (exit 2), {stalled} stalled (exit 2, the collapse named), {ran} ran to the end (exit 0), {long} accepted as long runs (estimate 1e8 to 1e13 collisions, not run), {} panics, aborts, hangs or unnamed fields",
        cases.len(),
        start.elapsed().as_secs_f64(),
        failures.len()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
