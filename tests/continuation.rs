//! Runs that continue (issue 30, item 3): `simulate --continue` goes on from a recording's end
//! checkpoint, and a recording read with its continuations is one run. Every comparison is
//! exact (f64 bit for bit, or the digest of every bit of every event); fixed seeds.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::AtomicBool;
use vibrobox::model::scene::{Scene, DEFAULT_SCENE_TOML};
use vibrobox::observe::profiles::{analyze_run, AnalyzeOptions};
use vibrobox::record::source::replay_source;
use vibrobox::record::{state_at, state_at_run, RecordMode, Source};
use vibrobox::sink::Digest;
use vibrobox::study::simulate::{
    continue_run, prepare_continuation, simulate, Extend, Monitor, NoMonitor, SimulateOptions,
};
use vibrobox::study::verify::verify;
use vibrobox::Flow;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vibrobox-continue-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Four layers of the paper's scene (400 disks), `cycles` cycles, one of them a transient,
/// seed 5.
fn scene(cycles: u32) -> Scene {
    let sets = [
        "particles.layers=4".to_string(),
        format!("run.cycles={cycles}"),
        "run.skip_cycles=1".to_string(),
        "seed=5".to_string(),
    ];
    Scene::from_toml_with(DEFAULT_SCENE_TOML, &sets).unwrap()
}

/// Record `scene` to `out`, keyframes close together (so that the files have many chunks and
/// `state --at` seeks), stopped by `monitor`.
fn record(scene: &Scene, out: &Path, monitor: &mut impl Monitor) {
    let opts = SimulateOptions {
        record: Some(RecordMode::All),
        out: Some(out.to_path_buf()),
        keyframe_work: Some(20_000),
        ..Default::default()
    };
    simulate(scene, &opts, monitor).unwrap();
}

/// Continue `from` by `extend` into `out`; the run's own report of what it measured.
fn extend(from: &Path, out: &Path, extend: Extend) -> vibrobox::observe::Measurements {
    let c = prepare_continuation(from, extend).unwrap();
    let opts = SimulateOptions {
        record: Some(RecordMode::All),
        out: Some(out.to_path_buf()),
        ..Default::default()
    };
    continue_run(from, &c, &opts, &mut NoMonitor)
        .unwrap()
        .measured
}

/// The digest of every collision and sample of the files read as one run, with the number of
/// collisions.
fn digest(paths: &[PathBuf]) -> (u64, u64, u64) {
    let mut d = Digest::default();
    let r = replay_source(Source::open_chain(paths).unwrap().whole_run(), &mut d).unwrap();
    assert!(r.complete && r.damage.is_none(), "{r:?}");
    assert!(r.mismatches.is_empty(), "{:?}", r.mismatches);
    (d.hash, d.collisions, d.samples)
}

/// The `/stats` records of the files read as one run, as JSON (exact: float round trip).
fn stats(paths: &[PathBuf]) -> Vec<String> {
    let mut src = Source::open_chain(paths).unwrap();
    let mut out = Vec::new();
    while let Some(ev) = src.next_event() {
        if let vibrobox::record::Event::Stats(r) = ev.unwrap() {
            out.push(serde_json::to_string(&*r).unwrap());
        }
    }
    out
}

/// `vibrobox ARGS` run in `dir`: success, stdout, stderr.
fn cli(dir: &Path, args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_vibrobox"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn bits(s: &vibrobox::model::state::State, t: f64) -> Vec<u64> {
    (0..s.len())
        .flat_map(|i| {
            let (p, v) = s.wrapped_at(i, t);
            [p.x, p.y, v.x, v.y]
        })
        .map(f64::to_bits)
        .collect()
}

/// 3 cycles and 3 more continued are the 6-cycle run: the same collisions and samples bit for
/// bit, the same analysis byte for byte, the same state at instants in either file and at the
/// seam; the continuation verifies on its own, and read on its own it measures what the long
/// run measures after 3 cycles.
#[test]
fn a_run_continued_is_one_run_bit_for_bit() {
    let d = dir("one-run");
    let (a, b, w) = (d.join("a.mcap"), d.join("a-part2.mcap"), d.join("w.mcap"));
    record(&scene(3), &a, &mut NoMonitor);
    let live = extend(&a, &b, Extend::Cycles(3.0));
    record(&scene(6), &w, &mut NoMonitor);
    let chain = vec![a.clone(), b.clone()];
    let whole = digest(std::slice::from_ref(&w));
    assert!(whole.1 > 15_000, "only {} collisions", whole.1);
    assert_eq!(digest(&chain), whole);
    // The per-cycle records too: the recorder's open cycle goes on in the continuation.
    let (sc, sw) = (stats(&chain), stats(std::slice::from_ref(&w)));
    assert_eq!(sw.len(), 6);
    assert_eq!(sc, sw);

    let opts = AnalyzeOptions::default();
    // Everything but the replay's counts of messages (the files are cut differently).
    let json = |r| {
        let mut v = serde_json::to_value(&r).unwrap();
        v.as_object_mut().unwrap().remove("replay");
        v.to_string()
    };
    let (rc, rw) = (
        analyze_run(&chain, &opts).unwrap(),
        analyze_run(std::slice::from_ref(&w), &opts).unwrap(),
    );
    assert!((rc.measured.measured_cycles - 5.0).abs() < 1e-12);
    assert_eq!(json(rc), json(rw));

    // The continuation alone: the cycles after its start, as the long run measures them.
    let after = AnalyzeOptions {
        skip_cycles: Some(3.0),
        ..AnalyzeOptions::default()
    };
    let (mb, mw) = (
        analyze_run(std::slice::from_ref(&b), &opts)
            .unwrap()
            .measured,
        analyze_run(std::slice::from_ref(&w), &after)
            .unwrap()
            .measured,
    );
    assert!((mb.measured_cycles - 3.0).abs() < 1e-12);
    // The continuation's own report is its file's analysis, bit for bit: it measures from
    // the checkpoint (before, it began at the first sample after it: 2.95 of 3 cycles, and
    // an energy balance open by the collisions in between).
    assert_eq!(
        serde_json::to_string(&live).unwrap(),
        serde_json::to_string(&mb).unwrap()
    );
    assert!(live.energy_balance_error.abs() < 1e-9 * live.energy_injected);
    // The largest overlap is over every collision a file holds, the skipped cycles too: the
    // continuation's is over its own collisions, a subset of the long run's.
    assert!(mb.max_overlap <= mw.max_overlap);
    let (mut mb, mut mw) = (mb, mw);
    (mb.max_overlap, mw.max_overlap) = (0.0, 0.0);
    assert_eq!(
        serde_json::to_string(&mb).unwrap(),
        serde_json::to_string(&mw).unwrap()
    );

    // The state anywhere, from either file: in the first, at the seam (3 cycles = 0.15 s),
    // and in the continuation.
    for t in [0.0731, 0.15, 0.2113, 0.2999] {
        let (sc, _) = state_at_run(&chain, t).unwrap();
        let (sw, _) = state_at(&w, t).unwrap();
        assert_eq!(bits(&sc, t), bits(&sw, t), "t = {t}");
    }

    let v = verify(&b, &AtomicBool::new(false)).unwrap();
    assert!(v.verified, "{:?}", v.difference);
    assert_eq!(
        (v.checkpoints, v.collisions),
        (2, whole.1 - v_collisions(&a))
    );
}

/// The collisions in a recording (its final snapshot's count).
fn v_collisions(path: &Path) -> u64 {
    let mut d = Digest::default();
    replay_source(Source::open(path).unwrap().whole_run(), &mut d).unwrap();
    d.collisions
}

/// Stops a run after its `n`-th collision, as Ctrl-C does (the run stops at the event it is at).
struct StopAfter(u64);

impl vibrobox::Sink for StopAfter {
    fn collision(&mut self, c: &vibrobox::model::event::Collision) -> Flow {
        if c.index + 1 >= self.0 {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

/// A run stopped between samples (as Ctrl-C stops it) and finished with `--cycles 0` is the
/// run that was never stopped, bit for bit: the checkpoint holds each disk's flight origin as
/// well as its public state.
#[test]
fn a_stopped_run_finishes_as_if_never_stopped() {
    use vibrobox::engine::{Engine, RunEnd};
    let d = dir("stopped");
    let (a, b, w) = (d.join("a.mcap"), d.join("a-part2.mcap"), d.join("w.mcap"));
    let s = scene(4);
    let mut engine = Engine::new(&s).unwrap();
    let rec =
        vibrobox::record::Recorder::create_keyframed(&a, &s, RecordMode::All, 0, 20_000).unwrap();
    let mut sink = vibrobox::sink::Fanout(rec, StopAfter(9_001));
    assert_eq!(engine.run(s.duration, &mut sink).unwrap(), RunEnd::Stopped);
    engine.finish(&mut sink).unwrap();
    sink.0.finish().unwrap();
    let c = prepare_continuation(&a, Extend::Cycles(0.0)).unwrap();
    assert_eq!(c.checkpoint.next_index, 9_001);
    assert!(
        c.checkpoint.synced.iter().any(|&s| s) && c.checkpoint.synced.iter().any(|&s| !s),
        "a stop between samples leaves disks of both kinds"
    );
    extend(&a, &b, Extend::Cycles(0.0));
    record(&s, &w, &mut NoMonitor);
    assert_eq!(
        digest(&[a.clone(), b.clone()]),
        digest(std::slice::from_ref(&w))
    );
    assert_eq!(stats(&[a, b.clone()]), stats(&[w]));
    let v = verify(&b, &AtomicBool::new(false)).unwrap();
    assert!(v.verified, "{:?}", v.difference);
}

/// What cannot be continued, or read as one run, is refused with the reason.
#[test]
fn continuations_refuse_what_they_cannot_continue() {
    let d = dir("refuse");
    let (a, b, w) = (d.join("a.mcap"), d.join("a-part2.mcap"), d.join("w.mcap"));
    record(&scene(3), &a, &mut NoMonitor);
    extend(&a, &b, Extend::Cycles(3.0));
    record(&scene(6), &w, &mut NoMonitor);
    fn err<T, E: std::fmt::Display>(r: Result<T, E>) -> String {
        match r {
            Ok(_) => panic!("accepted"),
            Err(e) => format!("{e}"),
        }
    }
    // A run that reached its end needs a length.
    let e = err(prepare_continuation(&a, Extend::Cycles(0.0)));
    assert!(
        e.contains("ran to its end") && e.contains("--cycles"),
        "{e}"
    );
    // A killed run (here: the file cut short) has no end checkpoint.
    let bytes = std::fs::read(&a).unwrap();
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 7 / 10]).unwrap();
    let e = err(prepare_continuation(&cut, Extend::Cycles(1.0)));
    assert!(
        e.contains("no end checkpoint") && e.contains("damaged"),
        "{e}"
    );
    // A periodic box has no cycles.
    let periodic = Scene::from_toml(
        "seed = 2\n[particles]\ncount = 50\n[box]\nkind = \"periodic\"\narea_fraction = 0.3\n\
         [restitution]\nlaw = \"elastic\"\n[run]\ntime = 0.02\nsample_interval = 0.005\n",
    )
    .unwrap();
    let p = d.join("p.mcap");
    record(&periodic, &p, &mut NoMonitor);
    let e = err(prepare_continuation(&p, Extend::Cycles(1.0)));
    assert!(e.contains("no piston") && e.contains("--time"), "{e}");
    extend(&p, &d.join("p-part2.mcap"), Extend::Time(0.01));
    assert_eq!(
        digest(&[p.clone(), d.join("p-part2.mcap")]).1,
        digest(&[p]).1 + v_collisions(&d.join("p-part2.mcap"))
    );
    // Files in the wrong order, and a continuation after a run that is not its own: the
    // 6-cycle run's end is not the 3-cycle run's, whose continuation `b` is.
    let e = err(Source::open_chain(&[b.clone(), a.clone()]));
    assert!(e.contains("is not a continuation"), "{e}");
    let mut d2 = Digest::default();
    let e = err(replay_source(Source::open_chain(&[w, b]).unwrap(), &mut d2));
    assert!(e.contains("does not continue"), "{e}");
}

/// The command line: `simulate --continue` writes FILE-part2.mcap beside FILE, `analyze`
/// takes both as one run (the same JSON as the long run's), `verify` accepts the
/// continuation, and `--continue` without a length is refused with what to give.
#[test]
fn the_command_line_continues_and_reads_runs() {
    let d = dir("cli");
    let run = |args: &[&str]| cli(&d, args);
    let base = ["--set", "particles.layers=1", "--skip-cycles", "1", "-q"];
    let with = |extra: &[&'static str]| -> Vec<&str> { [&base[..], extra].concat() };
    assert!(run(&[&["simulate"][..], &with(&["--cycles", "3", "-o", "a.mcap"])].concat()).0);
    let (ok, _, err) = run(&["simulate", "--continue", "a.mcap"]);
    assert!(!ok && err.contains("--cycles K"), "{err}");
    assert!(run(&["simulate", "--continue", "a.mcap", "--cycles", "2", "-q"]).0);
    assert!(d.join("a-part2.mcap").exists());
    assert!(run(&[&["simulate"][..], &with(&["--cycles", "5", "-o", "w.mcap"])].concat()).0);
    let (ok, chain, err) = run(&["analyze", "a.mcap", "a-part2.mcap", "--json"]);
    assert!(ok, "{err}");
    let (_, whole, _) = run(&["analyze", "w.mcap", "--json"]);
    // Everything but the replay's counts of messages (the files are cut differently).
    let strip = |t: &str| {
        let mut v: serde_json::Value = serde_json::from_str(t).unwrap();
        v.as_object_mut().unwrap().remove("replay");
        v
    };
    assert_eq!(strip(&chain), strip(&whole));
    let (ok, out, _) = run(&["verify", "a-part2.mcap"]);
    assert!(ok && out.contains("VERIFIED"), "{out}");
}

/// A run from a given configuration (`simulate --start`): the state a recording holds at a
/// whole number of cycles, given as the CSV `state --csv` prints or as RUN.mcap@T, starts a
/// run whose first snapshot is that state bit for bit (the CSV's numbers round-trip), the two
/// forms give the same events, `/run` says where the state came from, and `verify` runs it
/// again from its first snapshot. Bad configurations are refused naming the disk and the
/// rule: a count that is not the scene's, an overlap, a disk outside the box, a bad row.
#[test]
fn a_run_starts_from_a_given_state() {
    let d = dir("start");
    let run = |args: &[&str]| cli(&d, args);
    let base = ["--set", "particles.layers=2", "--skip-cycles", "1", "-q"];
    let sim = |extra: &[&str]| run(&[&["simulate"][..], &base[..], extra].concat());
    assert!(sim(&["--cycles", "4", "-o", "a.mcap"]).0);
    // 3 cycles in: the piston is at its lowest point, where a run starts.
    let (ok, csv, err) = run(&["state", "a.mcap", "--at", "0.15", "--csv"]);
    assert!(ok, "{err}");
    std::fs::write(d.join("s.csv"), &csv).unwrap();
    let (ok, _, err) = sim(&["--cycles", "3", "--start", "s.csv", "-o", "b.mcap"]);
    assert!(ok, "{err}");
    let (ok, _, err) = sim(&["--cycles", "3", "--start", "a.mcap@0.15", "-o", "c.mcap"]);
    assert!(ok, "{err}");
    assert_eq!(digest(&[d.join("b.mcap")]), digest(&[d.join("c.mcap")]));
    let (state, _) = state_at(&d.join("a.mcap"), 0.15).unwrap();
    let (first, _) = state_at(&d.join("b.mcap"), 0.0).unwrap();
    assert_eq!(bits(&state, 0.15), bits(&first, 0.0));
    let info = vibrobox::record::Reader::open(&d.join("b.mcap"))
        .unwrap()
        .info;
    let start = info.start.expect("/run records the start");
    assert_eq!(start.source, "s.csv");
    let (ok, out, _) = run(&["verify", "c.mcap"]);
    assert!(ok && out.contains("VERIFIED"), "{out}");

    let rows: Vec<&str> = csv.lines().collect();
    let write =
        |name: &str, lines: &[String]| std::fs::write(d.join(name), lines.join("\n")).unwrap();
    let mut lines: Vec<String> = rows.iter().map(|s| s.to_string()).collect();
    let refused = |name: &str, extra: &[&str]| {
        let (ok, _, err) = sim(&[&["--cycles", "3", "--start", name][..], extra].concat());
        assert!(!ok, "{name} accepted");
        err
    };
    let e = refused("s.csv", &["--set", "particles.count=150"]);
    assert!(
        e.contains("200 disks") && e.contains("particles.count=200"),
        "{e}"
    );
    // Disk 1 moved onto disk 0.
    let f0: Vec<&str> = rows[1].split(',').collect();
    let f1: Vec<&str> = rows[2].split(',').collect();
    lines[2] = format!("1,{},{},{},{}", f0[1], f0[2], f1[3], f1[4]);
    write("overlap.csv", &lines);
    let e = refused("overlap.csv", &[]);
    assert!(e.contains("disks 0 and 1 overlap"), "{e}");
    // Disk 1 above the lid.
    lines[2] = format!("1,{},0.5,{},{}", f1[1], f1[3], f1[4]);
    write("outside.csv", &lines);
    let e = refused("outside.csv", &[]);
    assert!(e.contains("disk 1 at y = 0.5 m is outside the box"), "{e}");
    lines[2] = "1,0.1,0.01,0.2".into();
    write("short.csv", &lines);
    let e = refused("short.csv", &[]);
    assert!(
        e.contains("short.csv, line 3") && e.contains("5 comma-separated values"),
        "{e}"
    );
}
