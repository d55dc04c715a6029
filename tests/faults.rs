//! Faults a user meets, one test per row of issue 19 that is not a torture test
//! (`tests/torture.rs`): two runs on one file, a file-size limit, SIGKILL, a run shorter than
//! the transient, and options out of range. Each failed on the code before the fix.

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
