//! Faults a user meets, one test per row of issues 19 and 32 that is not a torture test
//! (`tests/torture.rs`, `python/tests/test_torture.py`): two runs on one file, a file-size
//! limit, SIGKILL and SIGINT, a run shorter than the transient, options out of range, chunks
//! out of order, lost spans, and `fit` given files that do not belong together (issue 31).
//! Each failed on the code before its fix (the layers fit on the check's first version).

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::Duration;

fn vibrobox() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vibrobox"))
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vibrobox-faults-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn inspect(path: &std::path::Path) -> (Option<i32>, String) {
    let out = vibrobox().arg("inspect").arg(path).output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

/// Row 1: a second run given the same `--out` while the first is writing exits 2 naming the
/// file, and the first run's recording is whole (before: both exited 0 and the file was
/// readable to 0.2 s of 10 s).
#[test]
fn a_second_writer_is_refused_and_the_first_file_stays_whole() {
    let d = dir("writers");
    let rec = d.join("x.mcap");
    let first = vibrobox()
        .args([
            "simulate", "--cycles", "200", "--seed", "1", "--quiet", "--out",
        ])
        .arg(&rec)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the first run has created its file.
    for _ in 0..200 {
        if rec.exists() {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let second = vibrobox()
        .args([
            "simulate", "--cycles", "100", "--seed", "2", "--quiet", "--out",
        ])
        .arg(&rec)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(2), "{err}");
    assert!(
        err.contains("another run is writing") && err.contains("x.mcap"),
        "{err}"
    );
    let out = first.wait_with_output().unwrap();
    assert!(out.status.success());
    let (code, text) = inspect(&rec);
    assert_eq!(code, Some(0), "{text}");
    assert!(
        text.contains("OK") && text.contains("10.000000 s"),
        "{text}"
    );
}

/// Row 9: under `ulimit -f` the write fails with an error naming the file (exit 2), not a
/// silent SIGXFSZ death, and the chunks before the limit are readable.
#[cfg(target_os = "linux")]
#[test]
fn a_file_size_limit_is_an_error_and_the_chunks_before_it_read() {
    let d = dir("ulimit");
    let rec = d.join("z.mcap");
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -f 4000; exec {} simulate --cycles 400 --quiet --out {}",
            env!("CARGO_BIN_EXE_vibrobox"),
            rec.display()
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("z.mcap") && err.contains("File too large"),
        "{err}"
    );
    let (code, text) = inspect(&rec);
    assert_eq!(code, Some(1), "a cut file is reported: {text}");
    let intact = text
        .lines()
        .find(|l| l.contains("intact before the first"))
        .unwrap_or_else(|| panic!("{text}"));
    let collisions: u64 = intact
        .split_whitespace()
        .find_map(|w| w.parse().ok())
        .unwrap();
    assert!(
        collisions > 100_000,
        "the 2–4 MB before the limit (format 2: about 8 bytes a collision) hold most of their collisions: {intact}"
    );
}

/// Row 11: a run killed with SIGKILL after a few seconds loses at most the chunk being filled,
/// which ends at least every 2·10⁶ collisions (about a second). Measured on a recording that
/// fills slowly: snapshots only, one in a million samples, so only the per-cycle `/stats`
/// messages (about 40 kB a second) flow. Its first 2 MiB chunk took about a minute to fill, so
/// a kill after 4 s left nothing but the header chunk.
#[cfg(unix)]
#[test]
fn sigkill_loses_at_most_about_a_second() {
    let d = dir("kill");
    let rec = d.join("k.mcap");
    let mut child = vibrobox()
        .args([
            "simulate",
            "--cycles",
            "100000",
            "--record",
            "snapshots",
            "--snapshot-every",
            "1000000",
            "--quiet",
            "--out",
        ])
        .arg(&rec)
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(4000));
    child.kill().unwrap();
    child.wait().unwrap();
    let out = vibrobox()
        .args(["inspect", "--json"])
        .arg(&rec)
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let stats = v["replay"]["stats"].as_u64().unwrap();
    // At 10⁶ collisions a second or more (16 000 a cycle), four seconds are at least 250
    // cycles; with a chunk every 2·10⁶ collisions at least the first ~125 are on disk.
    assert!(stats >= 50, "{stats} cycles of statistics survived: {v}");
}

/// Row 12: `simulate --cycles 10` runs (the default transient is 10 cycles): it skips half the
/// run and says so.
#[test]
fn a_run_shorter_than_the_transient_skips_half_of_it() {
    let out = vibrobox()
        .args(["simulate", "--cycles", "10", "--record", "none", "--json"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("skipping 5 cycles"), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        (v["measured_cycles"].as_f64().unwrap() - 5.0).abs() < 1e-9,
        "{v}"
    );
    // An explicit --skip-cycles is kept, and refused when too long.
    let out = vibrobox()
        .args([
            "simulate",
            "--cycles",
            "10",
            "--skip-cycles",
            "10",
            "--record",
            "none",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("run.skip_cycles"));
}

/// Rows 2, 3 and 6: options out of range are refused with the option named, before anything
/// is allocated (before: `--strip 1e-300` panicked, `--phase-bins 1000000000` aborted, the
/// others were accepted).
#[test]
fn options_out_of_range_are_refused_naming_the_option() {
    let d = dir("options");
    let rec = d.join("a.mcap");
    let ok = vibrobox()
        .args([
            "simulate",
            "--cycles",
            "4",
            "--skip-cycles",
            "1",
            "--quiet",
            "--out",
        ])
        .arg(&rec)
        .output()
        .unwrap();
    assert!(ok.status.success());
    let rec = rec.to_str().unwrap();
    for (args, named) in [
        (vec!["analyze", rec, "--strip", "1e-300"], "--strip"),
        (vec!["analyze", rec, "--strip", "nan"], "--strip"),
        (
            vec!["analyze", rec, "--phase-bins", "1000000000"],
            "--phase-bins",
        ),
        (vec!["analyze", rec, "--phase-bins", "0"], "--phase-bins"),
        (
            vec!["analyze", rec, "--skip-cycles", "nan"],
            "--skip-cycles",
        ),
        (vec!["analyze", rec, "--phases", "1.5"], "--phases"),
        (vec!["simulate", "--snapshot-every=-1"], "--snapshot-every"),
        (vec!["scene", "--default", "--set", "seed=2"], "--set"),
    ] {
        let out = vibrobox().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(named), "{args:?} should name {named}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// Row 6: a mass at the edge of f64 is refused, not run into inf and NaN (JSON nulls).
#[test]
fn a_mass_beyond_the_range_is_refused() {
    let out = vibrobox()
        .args([
            "simulate",
            "--record",
            "none",
            "--set",
            "particles.mass=1e308",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        err.contains("particles.mass") && err.contains("1e308"),
        "{err}"
    );
}

/// Issue 32, row 14: an interrupted run leaves a complete file, at every instant. Runs of the
/// default scene are stopped at 16 instants from the first milliseconds after the recording
/// exists (the engine's set-up, the first samples) to 1.5 s in, four of them by two signals in
/// a row, back to back (a double Ctrl-C, or SIGTERM then SIGINT as a supervisor sends them). Every run exits
/// 128 + the signal that stopped it, and `inspect` finds every file complete, undamaged, every snapshot
/// rebuilt bit for bit (before: a collision that saw the stop was applied but not recorded,
/// and a second signal killed the process while it finished the file).
#[cfg(unix)]
#[test]
fn sigint_at_many_instants_leaves_complete_files() {
    let d = dir("sigint");
    let instants_ms = [
        0u64, 5, 10, 20, 35, 50, 80, 120, 180, 250, 350, 500, 700, 900, 1200, 1500,
    ];
    for (k, &ms) in instants_ms.iter().enumerate() {
        let rec = d.join(format!("s{k}.mcap"));
        let mut child = vibrobox()
            .args(["simulate", "--cycles", "2000", "--quiet", "--out"])
            .arg(&rec)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        // The recording is created after the handler is installed: wait for it, so that the
        // instants are measured from a process that can stop cleanly.
        let t0 = std::time::Instant::now();
        while !rec.exists() && t0.elapsed() < Duration::from_secs(30) {
            std::thread::sleep(Duration::from_millis(1));
        }
        std::thread::sleep(Duration::from_millis(ms));
        let pid = child.id() as libc::pid_t;
        let (first, second) = match k % 4 {
            1 => (libc::SIGINT, Some(libc::SIGINT)),
            3 => (libc::SIGTERM, Some(libc::SIGINT)),
            _ => (libc::SIGINT, None),
        };
        // SAFETY: signalling our own child, which has not been waited for.
        unsafe {
            libc::kill(pid, first);
        }
        if let Some(s) = second {
            unsafe {
                libc::kill(pid, s);
            }
        }
        let status = child.wait().unwrap();
        // Two signals pending at once are delivered lowest number first (SIGINT before
        // SIGTERM), so either may be the one that stopped the run.
        let codes = [Some(128 + first), second.map(|s| 128 + s)];
        assert!(
            codes.contains(&status.code()),
            "run {k} stopped at {ms} ms: {status:?}"
        );
        let out = vibrobox()
            .args(["inspect", "--json"])
            .arg(&rec)
            .output()
            .unwrap();
        let v: serde_json::Value = serde_json::from_slice(&out.stdout)
            .unwrap_or_else(|e| panic!("run {k} at {ms} ms: inspect gave no JSON ({e}): {out:?}"));
        assert!(
            out.status.success(),
            "run {k} stopped at {ms} ms: inspect exit {:?}: {v}",
            out.status.code()
        );
        let r = &v["replay"];
        assert_eq!(r["complete"], true, "run {k} at {ms} ms: {v}");
        assert!(r["damage"].is_null(), "run {k} at {ms} ms: {v}");
        assert_eq!(
            r["mismatches"],
            serde_json::json!([]),
            "run {k} at {ms} ms: {v}"
        );
    }
}

/// Issue 32, row 2: an endless input (`/dev/zero`) or one larger than 1 MiB is refused with a
/// clear error, as a scene and as a sweep file (before: `scene /dev/zero` grew to 6–8 GB).
#[cfg(unix)]
#[test]
fn endless_and_huge_inputs_are_refused() {
    let d = dir("huge");
    let big = d.join("big.toml");
    std::fs::write(&big, format!("# {}\n", "x".repeat(1 << 20))).unwrap();
    for args in [
        vec!["scene", "/dev/zero"],
        vec!["simulate", "/dev/zero", "--record", "none"],
        vec!["sweep", "/dev/zero", "--dry-run"],
        vec!["scene", big.to_str().unwrap()],
    ] {
        let t0 = std::time::Instant::now();
        let out = vibrobox().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("larger than 1 MiB"), "{args:?}: {err}");
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "{args:?} took {:?}",
            t0.elapsed()
        );
    }
}

/// Issue 32, row 8: `simulate S.toml --out S.toml` is refused and the scene stays as written
/// (before: the recording overwrote it, exit 0); through another name for the same file too.
#[cfg(unix)]
#[test]
fn a_recording_may_not_overwrite_its_scene() {
    let d = dir("clobber");
    let s = d.join("s.toml");
    let text = "[particles]\nlayers = 1\n";
    std::fs::write(&s, text).unwrap();
    let alias = d.join("sub").join("..").join("s.toml");
    std::fs::create_dir_all(d.join("sub")).unwrap();
    for out in [&s, &alias] {
        let r = vibrobox()
            .arg("simulate")
            .arg(&s)
            .args(["--cycles", "12", "-q", "--out"])
            .arg(out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{err}");
        assert!(err.contains("is the scene file the run reads"), "{err}");
        assert_eq!(std::fs::read_to_string(&s).unwrap(), text);
    }
}

/// Issue 32, row 4: `fit` over recordings one of which holds nothing measurable (cut 800
/// bytes into its second chunk: `/run`, the first keyframe and little else) exits non-zero
/// naming that file (before: a row of zeros and "no fit" for every quantity, exit 0).
#[test]
fn fit_refuses_a_file_with_nothing_measured() {
    let d = dir("fit");
    let mut files = Vec::new();
    for v in ["1.5", "2", "3"] {
        let p = d.join(format!("v{v}.mcap"));
        let out = vibrobox()
            .args(["simulate", "--set", "particles.layers=1", "--set"])
            .arg(format!("drive.velocity={v}"))
            .args(["--cycles", "12", "-q", "--out"])
            .arg(&p)
            .output()
            .unwrap();
        assert!(out.status.success(), "{out:?}");
        files.push(p);
    }
    let cut = d.join("cut.mcap");
    let bytes = std::fs::read(&files[1]).unwrap();
    let second = chunk_spans(&bytes)[1].0;
    std::fs::write(&cut, &bytes[..second + 800]).unwrap();
    let out = vibrobox()
        .args(["fit", "--by", "V"])
        .arg(&files[0])
        .arg(&cut)
        .arg(&files[2])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("cut.mcap") && err.contains("no complete cycle"),
        "{err}"
    );
    // The intact files alone fit.
    let out = vibrobox()
        .args(["fit", "--by", "V"])
        .arg(&files[0])
        .arg(&files[2])
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
}

/// Issue 32, row 13 (messages): run lengths too large for an integer and not-a-number name
/// the scene key and its range (before: "invalid type: string … expected f64"); a seed beyond
/// a scene file's integers is refused by the argument parser (before: it passed, then failed
/// in TOML); numbers print as written (before: `--at 1e308` printed 309 digits).
#[test]
fn messages_name_the_real_range_and_print_numbers_as_written() {
    let run = |args: &[&str]| {
        let out = vibrobox().args(args).output().unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    for (flag, value, key) in [
        ("--cycles", "1e19", "run.cycles"),
        ("--cycles", "nan", "run.cycles"),
        ("--time", "1e19", "run.time"),
        ("--skip-cycles", "1e19", "run.skip_cycles"),
    ] {
        let (code, err) = run(&["simulate", flag, value, "--record", "none", "-q"]);
        assert_eq!(code, Some(2), "{flag} {value}: {err}");
        assert!(err.contains(key), "{flag} {value}: {err}");
        assert!(!err.contains("invalid type"), "{flag} {value}: {err}");
    }
    let (code, err) = run(&[
        "simulate",
        "--seed",
        "18446744073709551615",
        "--record",
        "none",
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--seed") && err.contains("9223372036854775807"),
        "{err}"
    );
    let d = dir("messages");
    let rec = d.join("m.mcap");
    let out = vibrobox()
        .args([
            "simulate",
            "--set",
            "particles.layers=1",
            "--cycles",
            "12",
            "-q",
            "--out",
        ])
        .arg(&rec)
        .output()
        .unwrap();
    assert!(out.status.success());
    let out = vibrobox()
        .arg("state")
        .arg(&rec)
        .args(["--at", "1e308"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("t = 1e308 s is past the end"), "{err}");
}

/// The issue's reproducer recording: one layer, 200 samples a cycle, 40 cycles (several
/// keyframes and chunks), in `d`.
fn record_issue_run(d: &std::path::Path) -> PathBuf {
    let rec = d.join("a.mcap");
    let out = vibrobox()
        .args(["simulate", "--set", "particles.layers=1"])
        .args([
            "--set",
            "run.samples_per_cycle=200",
            "--cycles",
            "40",
            "-q",
            "--out",
        ])
        .arg(&rec)
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    rec
}

/// Issue 32, row 6: a recording without its final snapshot (as a SIGKILLed run leaves it) has
/// no final energy: `analyze --json` gives `energy_end` and `energy_balance_error` as null
/// (before: `energy_end` equal to `energy_start`, so the balance said −(injected − dissipated),
/// −4.7e-4 J), and the complete file still closes its balance to round-off.
#[test]
fn a_file_without_its_end_reports_no_energy_balance() {
    let d = dir("energy");
    let rec = record_issue_run(&d);
    let analyze = |p: &std::path::Path| -> serde_json::Value {
        let out = vibrobox()
            .arg("analyze")
            .arg(p)
            .arg("--json")
            .output()
            .unwrap();
        assert!(out.status.success(), "{out:?}");
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let whole = analyze(&rec);
    let bal = whole["energy_balance_error"].as_f64().unwrap();
    assert!(
        bal.abs() < 1e-9 * whole["energy_injected"].as_f64().unwrap(),
        "{bal}"
    );
    let cut = d.join("k.mcap");
    let bytes = std::fs::read(&rec).unwrap();
    std::fs::write(&cut, &bytes[..100_000]).unwrap();
    let v = analyze(&cut);
    assert!(v["energy_end"].is_null(), "{}", v["energy_end"]);
    assert!(
        v["energy_balance_error"].is_null(),
        "{}",
        v["energy_balance_error"]
    );
    assert!(v["energy_start"].as_f64().unwrap() > 0.0);
}

/// Issue 32, row 5: a file cut exactly at a chunk boundary (no summary, no final snapshot; no
/// record reads as damaged) is analysed with a warning naming the cut and the cycles measured
/// (before: exit 0 and silence, measuring about half of the run).
#[test]
fn a_file_cut_at_a_chunk_boundary_is_analysed_with_a_warning() {
    let d = dir("chunkcut");
    let rec = record_issue_run(&d);
    let chunks = vibrobox::record::reader::chunk_index(&rec).unwrap();
    assert!(chunks.len() >= 4, "{} chunks", chunks.len());
    let bytes = std::fs::read(&rec).unwrap();
    let cut = d.join("c.mcap");
    std::fs::write(&cut, &bytes[..chunks[3].offset as usize]).unwrap();
    let out = vibrobox().arg("analyze").arg(&cut).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("without its final snapshot") && err.contains("cycles it holds"),
        "{err}"
    );
    // The complete file says nothing of the kind.
    let out = vibrobox().arg("analyze").arg(&rec).output().unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).is_empty(), "{out:?}");
}

/// The chunk records of a recording, (start, end) in file order, walked by their lengths.
fn chunk_spans(bytes: &[u8]) -> Vec<(usize, usize)> {
    let (mut out, mut o) = (Vec::new(), 8usize);
    while o + 9 <= bytes.len() - 8 {
        let n = u64::from_le_bytes(bytes[o + 1..o + 9].try_into().unwrap()) as usize;
        match bytes[o] {
            0x06 => out.push((o, o + 9 + n)),
            0x02 => break,
            _ => {}
        }
        o += 9 + n;
    }
    out
}

fn state_csv(p: &std::path::Path, t: &str) -> std::process::Output {
    vibrobox()
        .arg("state")
        .arg(p)
        .args(["--at", t, "--csv"])
        .output()
        .unwrap()
}

/// Issue 32, row 7: chunks swapped in place (each CRC holds, and so do the summary's offsets)
/// are damage that `inspect` reports, exit 1, naming the chunks out of order (before: OK,
/// counting 11 467 of 17 090 collisions, the first 0.64 s skipped unreported); the state
/// after the swapped pair is still the original's, bit for bit.
#[test]
fn chunks_out_of_order_are_damage() {
    let d = dir("swap");
    let rec = record_issue_run(&d);
    let bytes = std::fs::read(&rec).unwrap();
    let c = chunk_spans(&bytes);
    assert!(c.len() >= 5, "{c:?}");
    for (k, name) in [(0usize, "s0.mcap"), (1, "s1.mcap")] {
        let ((a, b), (c2, e2)) = (c[k], c[k + 1]);
        let swapped = [
            &bytes[..a],
            &bytes[c2..e2],
            &bytes[b..c2],
            &bytes[a..b],
            &bytes[e2..],
        ]
        .concat();
        assert_eq!(swapped.len(), bytes.len());
        let p = d.join(name);
        std::fs::write(&p, &swapped).unwrap();
        let (code, text) = inspect(&p);
        assert_eq!(code, Some(1), "swap {k}: {text}");
        assert!(text.contains("missing or out of order"), "swap {k}: {text}");
        // After the swapped pair the file reads as the original.
        let (want, got) = (state_csv(&rec, "1.5"), state_csv(&p, "1.5"));
        assert!(want.status.success() && got.status.success(), "{got:?}");
        assert_eq!(want.stdout, got.stdout, "swap {k}");
    }
}

/// Issue 32, row 13 (the lost span): a chunk whose header is damaged, in a file without its
/// summary (a cut run: no index to say where the chunk lay), loses the span up to the next
/// intact chunk, and the report says so (before: "lost everything after t = 0.6416 s" while
/// `state --at` later instants succeeded bit for bit).
#[test]
fn a_damaged_chunk_reports_the_span_it_lost() {
    let d = dir("span");
    let rec = record_issue_run(&d);
    let bytes = std::fs::read(&rec).unwrap();
    let c = chunk_spans(&bytes);
    // Cut at the last chunk's start (no summary), and make chunk 2's compression string
    // claim 4 GiB: its header no longer parses, so it gives no time span of its own.
    let mut cut = bytes[..c[c.len() - 1].0].to_vec();
    let at = c[2].0 + 1 + 8 + 8 + 8 + 8 + 4;
    cut[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    let p = d.join("h.mcap");
    std::fs::write(&p, &cut).unwrap();
    let (code, text) = inspect(&p);
    assert_eq!(code, Some(1), "{text}");
    let line = text
        .lines()
        .find(|l| l.contains("damaged at byte"))
        .unwrap();
    assert!(!line.contains("everything after"), "{line}");
    let lost: Vec<f64> = line
        .split("lost t = ")
        .nth(1)
        .unwrap()
        .split(" … ")
        .map(|s| s.trim_end_matches(" s").parse().unwrap())
        .collect();
    // Chunk 2 held t ≈ 0.64 … 1.25 s; the span ends where chunk 3 begins (≈ 1.28 s).
    assert!(
        lost[0] > 0.6 && lost[0] < 0.65 && lost[1] > 1.25 && lost[1] < 1.3,
        "{line}"
    );
    let (want, got) = (state_csv(&rec, "1.5"), state_csv(&p, "1.5"));
    assert!(got.status.success(), "{got:?}");
    assert_eq!(want.stdout, got.stdout);
    // An instant inside the lost span is an error, not a number.
    assert!(!state_csv(&p, "1.0").status.success());
}

/// Issue 31, item 3: `fit` refuses recordings that differ in anything but the fitted key
/// (before: n = 1 and n = 2 were fitted together without a word), weighs each point by its
/// standard error and reports χ² (before: "θ = 0.9978 ± 0.0000" from three points, the
/// errors ignored), and `--by` takes the symbol or the scene key in any case.
#[test]
fn fit_refuses_mixed_runs_and_weighs_by_the_errors() {
    let d = dir("fitmix");
    let run = |name: &str, sets: &[&str]| {
        let p = d.join(name);
        let mut c = vibrobox();
        c.arg("simulate");
        for s in sets {
            c.args(["--set", s]);
        }
        let out = c
            .args(["--cycles", "30", "-q", "--out"])
            .arg(&p)
            .output()
            .unwrap();
        assert!(out.status.success(), "{out:?}");
        p
    };
    let v: Vec<PathBuf> = ["1.5", "2", "3"]
        .iter()
        .map(|v| {
            let vel = format!("drive.velocity={v}");
            run(&format!("v{v}.mcap"), &["particles.layers=1", &vel])
        })
        .collect();
    let other = run("n2.mcap", &["particles.layers=2", "drive.velocity=2.5"]);
    let fit = |by: &str, files: &[&PathBuf]| {
        vibrobox()
            .args(["fit", "--json", "--by", by])
            .args(files)
            .output()
            .unwrap()
    };
    let out = fit("V", &[&v[0], &v[1], &other, &v[2]]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("n2.mcap") && err.contains("particles.count (200 against 100)"),
        "{err}"
    );
    let same = fit("V", &[&v[0], &v[1], &v[2]]);
    assert!(same.status.success(), "{same:?}");
    for by in ["v", "drive.velocity", "Drive.Velocity"] {
        assert_eq!(
            fit(by, &[&v[0], &v[1], &v[2]]).stdout,
            same.stdout,
            "--by {by}"
        );
    }
    let j: serde_json::Value = serde_json::from_slice(&same.stdout).unwrap();
    for q in ["temperature", "rate_lid", "rate_piston", "pressure_lid"] {
        let f = &j["fits"][q];
        assert_eq!(f["dof"], 1, "{q}: {f}");
        assert!(f["chi2"].as_f64().unwrap() >= 0.0, "{q}: {f}");
        assert!(f["exponent_err"].as_f64().unwrap() > 0.0, "{q}: {f}");
    }
    assert!(j["points"][0]["pressure_lid_err"].as_f64().unwrap() > 0.0);
    let bad = fit("X", &[&v[0], &v[1]]);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("drive.velocity"));
}

/// Issue 31, item 3: `fit` reads a sweep's folder (or its `results.csv`) as well as
/// recordings: the fits from the folder equal those from the points' recordings, bit for bit
/// (the sweep's measurement is the replay's), and a result changed by hand is refused.
#[test]
fn fit_reads_a_sweep_folder_as_its_recordings() {
    let d = dir("fitsweep");
    let toml = d.join("s.toml");
    std::fs::write(
        &toml,
        "cycles = 30\nset = [\"particles.layers=1\"]\n[[grid]]\nkey = \"drive.velocity\"\nvalues = [1.5, 2.0, 3.0]\n",
    )
    .unwrap();
    let out = vibrobox()
        .arg("sweep")
        .arg(&toml)
        .arg("-q")
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    let folder = d.join("s");
    let fits = |args: &[PathBuf]| -> serde_json::Value {
        let out = vibrobox()
            .args(["fit", "--by", "V", "--json"])
            .args(args)
            .output()
            .unwrap();
        assert!(out.status.success(), "{out:?}");
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()["fits"].clone()
    };
    let mut recordings: Vec<PathBuf> = std::fs::read_dir(folder.join("points"))
        .unwrap()
        .map(|e| e.unwrap().path().join("recording.mcap"))
        .collect();
    recordings.sort();
    assert_eq!(recordings.len(), 3);
    let from_recordings = fits(&recordings);
    assert_eq!(fits(std::slice::from_ref(&folder)), from_recordings);
    assert_eq!(fits(&[folder.join("results.csv")]), from_recordings);
    // A result changed by hand no longer matches its checksum.
    let result = recordings[0].with_file_name("result.json");
    let text = std::fs::read_to_string(&result).unwrap();
    std::fs::write(
        &result,
        text.replacen("\"pressure_lid\": 0.", "\"pressure_lid\": 1.", 1),
    )
    .unwrap();
    let out = vibrobox()
        .args(["fit", "--by", "V"])
        .arg(&folder)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("checksum does not match"), "{err}");
}

/// `fit --by n` over a layers sweep at one gap: the gap worked out from each file (lid − n·d)
/// comes back a few ulps off from one n to the next, and is compared to nine digits, so the
/// sweep fits (found in review: "differ in box.gap (0.014999999999999998 against 0.015)").
#[test]
fn fit_by_layers_accepts_one_gap() {
    let d = dir("fitn");
    let files: Vec<PathBuf> = ["2", "3", "4"]
        .iter()
        .map(|n| {
            let p = d.join(format!("n{n}.mcap"));
            let out = vibrobox()
                .args([
                    "simulate",
                    "-q",
                    "--cycles",
                    "6",
                    "--skip-cycles",
                    "2",
                    "--set",
                ])
                .arg(format!("particles.layers={n}"))
                .arg("--out")
                .arg(&p)
                .output()
                .unwrap();
            assert!(out.status.success(), "{out:?}");
            p
        })
        .collect();
    let out = vibrobox()
        .args(["fit", "--by", "n"])
        .args(&files)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
