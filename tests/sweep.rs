//! Sweeps: shards gather into the same table as a whole run, an interrupted sweep resumes to
//! the same table, damaged points are redone, bad sweep files are refused before anything
//! runs, and the constant-r exponents come out as dimensional analysis says.

mod common;
use common::physics;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use vibrobox::study::sweep::{self, RunOptions, Sweep};

fn vibrobox() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vibrobox"))
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vibrobox-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small sweep: 2 × 3 points of a few cycles.
const SMALL: &str = r#"
cycles = 12
skip_cycles = 2
[[grid]]
key = "particles.layers"
values = [1, 2]
[[grid]]
key = "drive.velocity"
values = [1.0, 2.0, 3.0]
"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run_all(path: &Path, shard: Option<(usize, usize)>, jobs: usize) -> sweep::RunReport {
    let sw = Sweep::load(path).unwrap();
    let stop = std::sync::atomic::AtomicBool::new(false);
    sweep::run(
        &sw,
        &RunOptions {
            jobs,
            shard,
            stop: &stop,
        },
        |_| {},
    )
}

/// A reused point's scene columns come from its scene as the code computes them now, not from
/// its `result.json`: a point written when `layers` was N·d/L (1.4999999999999998 for 150
/// disks) is reused, not rerun, and the table shows 1.5.
#[test]
fn reused_points_take_layers_from_the_scene() {
    let d = dir("layers");
    let text = r#"
cycles = 4
skip_cycles = 1
[[grid]]
key = "particles.layers"
values = [1.5]
"#;
    let path = write(&d, "layers.toml", text);
    assert_eq!(run_all(&path, None, 1).ran.len(), 1);
    let sw = Sweep::load(&path).unwrap();
    let result = sw.point_dir(&sw.points[0]).join("result.json");
    let old = std::fs::read_to_string(&result).unwrap();
    assert!(old.contains("\"layers\": 1.5,"), "{old}");
    // As the older version wrote it: its own value, under its own (valid) checksum.
    std::fs::write(
        &result,
        sweep::seal(&old.replace("\"layers\": 1.5,", "\"layers\": 1.4999999999999998,")),
    )
    .unwrap();
    let r = run_all(&path, None, 1);
    assert_eq!((r.ran.len(), r.skipped.len()), (0, 1), "reused, not rerun");
    let csv = std::fs::read_to_string(d.join("layers/results.csv")).unwrap();
    let rows = physics(&csv);
    let col = rows[0].iter().position(|h| h == "layers").unwrap();
    assert_eq!(rows[1][col], "1.5", "{csv}");
}

/// A result whose text was changed after it was written (one digit of one number) fails its
/// checksum: `--collect` refuses the sweep as incomplete, and a resumed run runs that point
/// again and only that one, writing the same value back (issue 19, row 8).
#[test]
fn a_changed_result_fails_its_checksum_and_is_run_again() {
    let d = dir("seal");
    let text = r#"
cycles = 4
skip_cycles = 1
[[grid]]
key = "particles.layers"
values = [1, 2]
"#;
    let path = write(&d, "seal.toml", text);
    assert_eq!(run_all(&path, None, 1).ran.len(), 2);
    let sw = Sweep::load(&path).unwrap();
    let result = sw.point_dir(&sw.points[1]).join("result.json");
    let good = std::fs::read_to_string(&result).unwrap();
    assert!(
        sweep::sealed(&good),
        "a fresh result carries a valid checksum"
    );
    // Change the first digit after `"pressure_lid": ` to another digit.
    let at = good.find("\"pressure_lid\": ").unwrap() + "\"pressure_lid\": ".len();
    let at = at + good[at..].find(|c: char| c.is_ascii_digit()).unwrap();
    let old = good.as_bytes()[at];
    let new = if old == b'9' { b'1' } else { old + 1 };
    let mut bad = good.clone().into_bytes();
    bad[at] = new;
    std::fs::write(&result, &bad).unwrap();
    assert!(!sweep::sealed(std::str::from_utf8(&bad).unwrap()));
    let collect = vibrobox()
        .arg("sweep")
        .arg(&path)
        .arg("--collect")
        .output()
        .unwrap();
    assert_eq!(
        collect.status.code(),
        Some(2),
        "--collect refuses a changed result"
    );
    let r = run_all(&path, None, 1);
    assert_eq!(
        (r.ran.len(), r.skipped.len()),
        (1, 1),
        "only the changed point runs again"
    );
    let lid = |t: &str| {
        serde_json::from_str::<serde_json::Value>(t).unwrap()["measured"]["pressure_lid"]
            .as_f64()
            .unwrap()
    };
    let again = std::fs::read_to_string(&result).unwrap();
    assert!(sweep::sealed(&again));
    assert_eq!(
        lid(&again),
        lid(&good),
        "the rerun measures the same value, bit for bit"
    );
}

/// A sweep run whole and the same sweep run as two shards then `--collect` give identical
/// tables (all columns but the two timing ones, compared as text: bit-identical numbers).
#[test]
fn shards_then_collect_equal_the_whole_run() {
    let d = dir("shards");
    let whole = write(&d.join("."), "whole.toml", SMALL);
    let r = run_all(&whole, None, 2);
    assert_eq!(r.ran.len(), 6);
    assert!(r.table.is_some(), "a whole run writes its table");
    let a = std::fs::read_to_string(d.join("whole/results.csv")).unwrap();

    let split = write(&d, "split.toml", SMALL);
    for k in ["1/2", "2/2"] {
        let out = vibrobox()
            .args(["sweep", "-q", "--shard", k])
            .arg(&split)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let out = vibrobox()
        .args(["sweep", "--collect"])
        .arg(&split)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let b = std::fs::read_to_string(d.join("split/results.csv")).unwrap();
    assert_eq!(physics(&a), physics(&b));
    assert_eq!(physics(&a).len(), 7, "header and six rows");

    // One shard alone cannot be collected: the error names a missing point.
    let lone = write(&d, "lone.toml", SMALL);
    let r = run_all(&lone, Some((1, 3)), 1);
    assert_eq!(r.ran.len(), 2, "points 0 and 3 of six");
    assert!(r.table.is_none());
    let out = vibrobox()
        .args(["sweep", "--collect"])
        .arg(&lone)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("4 of 6 points have no result yet") && err.contains("p001"),
        "{err}"
    );
    std::fs::remove_dir_all(&d).ok();
}

/// SIGINT stops a sweep: finished points stay complete, the point in flight leaves a readable
/// partial recording and no result, and running the same command again completes the sweep
/// with the same table as an uninterrupted run. A point whose recording is damaged afterwards
/// is detected (size and checksum) and redone, again to the same table.
#[cfg(unix)]
#[test]
fn interrupted_sweep_resumes_to_the_same_table() {
    let d = dir("resume");
    // Four points of about a second each on these machines.
    let text = r#"
cycles = 300
skip_cycles = 20
[[grid]]
key = "drive.velocity"
values = [1.0, 1.5, 2.0, 2.5]
"#;
    let reference = write(&d, "reference.toml", text);
    let r = run_all(&reference, None, 2);
    assert_eq!(r.ran.len(), 4);
    let a = std::fs::read_to_string(d.join("reference/results.csv")).unwrap();

    let sweep_file = write(&d, "resumed.toml", text);
    let mut child = vibrobox()
        .args(["sweep", "-q", "--jobs", "1"])
        .arg(&sweep_file)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the first complete point, then interrupt.
    let points = d.join("resumed/points");
    let t0 = std::time::Instant::now();
    loop {
        let done = std::fs::read_dir(&points)
            .map(|it| {
                it.flatten()
                    .filter(|e| e.path().join("result.json").exists())
                    .count()
            })
            .unwrap_or(0);
        if done >= 1 {
            break;
        }
        assert!(t0.elapsed().as_secs() < 120, "no point finished in 120 s");
        if let Some(s) = child.try_wait().unwrap() {
            panic!("sweep ended before it could be interrupted: {s}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let sw = Sweep::load(&sweep_file).unwrap();
    let complete = sw
        .points
        .iter()
        .filter(|p| sweep::completed(&sw, p).is_some())
        .count();
    if complete < 4 {
        assert!(
            !out.status.success(),
            "an interrupted sweep exits with an error"
        );
        assert!(stderr.contains("interrupted"), "{stderr}");
        assert!(!d.join("resumed/results.csv").exists());
    }
    assert!(complete >= 1);
    // A point stopped in flight leaves a partial recording that reads cleanly.
    for p in &sw.points {
        let part = sw.point_dir(p).join("recording.mcap.part");
        if part.exists() {
            let mut sink = ();
            let r = vibrobox::record::replay(&part, &mut sink).unwrap();
            assert!(r.damage.is_none(), "partial recording: {:?}", r.damage);
            assert!(!sw.point_dir(p).join("result.json").exists());
        }
    }
    let out = vibrobox()
        .args(["sweep", "-q"])
        .arg(&sweep_file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text_out = String::from_utf8_lossy(&out.stdout);
    assert!(
        text_out.contains(&format!("{} already complete", complete)),
        "{text_out}"
    );
    let b = std::fs::read_to_string(d.join("resumed/results.csv")).unwrap();
    assert_eq!(physics(&a), physics(&b));

    // Damage one recording: the next run finds it and redoes that point only.
    let victim = sw.point_dir(&sw.points[2]).join("recording.mcap");
    let len = std::fs::metadata(&victim).unwrap().len();
    let f = std::fs::OpenOptions::new()
        .write(true)
        .open(&victim)
        .unwrap();
    f.set_len(len / 2).unwrap();
    drop(f);
    assert!(sweep::completed(&sw, &sw.points[2]).is_none());
    rerun_says(&sweep_file, "1 points run, 3 already complete");
    let c = std::fs::read_to_string(d.join("resumed/results.csv")).unwrap();
    assert_eq!(physics(&a), physics(&c));

    // The live run's impact-speed histograms (result format 3) count exactly the measured
    // collisions of each kind after the transient, and the piston's arrivals as many as its
    // impacts.
    for p in &sw.points {
        let r = sweep::completed(&sw, p).unwrap();
        let h = r
            .impacts
            .as_ref()
            .expect("format 3 results hold the histograms");
        let sum = |v: &[u64]| v.iter().sum::<u64>();
        let m = &r.measured.collisions;
        assert_eq!(
            (sum(&h.lid), sum(&h.piston), sum(&h.disk), sum(&h.arrival)),
            (m.disk_lid, m.disk_piston, m.disk_disk, m.disk_piston),
            "{}",
            p.name
        );
        assert!(m.disk_lid > 0 && m.disk_piston > 0);
    }

    // A deleted recording leaves its sealed result standing (results are kept, recordings
    // need not be), unless a consumer reads it (`recordings_needed`).
    let gone = sw.point_dir(&sw.points[1]).join("recording.mcap");
    std::fs::remove_file(&gone).unwrap();
    assert!(sweep::completed(&sw, &sw.points[1]).is_some());
    rerun_says(&sweep_file, "0 points run, 4 already complete");
    assert!(!gone.exists());
    let mut needs = sw.clone();
    needs.recordings_needed = vec![sw.points[1].index];
    assert!(sweep::completed(&needs, &sw.points[1]).is_none());
    assert!(sweep::completed(&needs, &sw.points[0]).is_some());
    std::fs::remove_dir_all(&d).ok();
}

/// Run the sweep again (`sweep -q`); it succeeds and its summary starts with `summary`.
fn rerun_says(sweep_file: &Path, summary: &str) {
    let out = vibrobox()
        .args(["sweep", "-q"])
        .arg(sweep_file)
        .output()
        .unwrap();
    assert!(out.status.success());
    let text_out = String::from_utf8_lossy(&out.stdout);
    assert!(text_out.starts_with(summary), "{text_out}");
}

/// Bad sweep files are refused with an error naming the field (and for a bad value, the point
/// and the valid range) before anything runs: no output folder is created.
#[test]
fn bad_sweep_files_are_refused_before_anything_runs() {
    let d = dir("bad");
    let cases = [
        ("unknown.toml", "cycles = 5\ncyclez = 3\n", "unknown field `cyclez`"),
        ("empty.toml", "cycles = 5\n", "`grid`: expected at least one axis"),
        (
            "emptyaxis.toml",
            "cycles = 5\n[[grid]]\nkey = \"drive.velocity\"\nvalues = []\n",
            "`grid[0].values` (key `drive.velocity`): expected at least one value",
        ),
        (
            "range.toml",
            "cycles = 5\nskip_cycles = 1\n[[grid]]\nkey = \"drive.velocity\"\nvalues = [1.0, -2.0]\n",
            "point 1 (drive.velocity=-2.0): scene field `drive.velocity`: expected a number in [1e-40, 1e40], found -2",
        ),
        (
            "badkey.toml",
            "cycles = 5\nskip_cycles = 1\n[[grid]]\nkey = \"drive.speed\"\nvalues = [1.0]\n",
            "scene field `drive.speed`",
        ),
        (
            "record.toml",
            "record = \"some\"\n[[grid]]\nkey = \"seed\"\nvalues = [1]\n",
            "`record`: expected \"all\" or \"snapshots\", found \"some\"",
        ),
        // Issue 32, row 12: the frequency replaced the velocity, so the row labelled
        // drive.velocity=2.0 ran at V = 1.0 and points repeated.
        (
            "pair.toml",
            "cycles = 5\n[[grid]]\nkey = \"drive.velocity\"\nvalues = [1.0, 2.0]\n[[grid]]\nkey = \"drive.frequency\"\nvalues = [10.0]\n",
            "`grid[1].key`: `drive.frequency` and `grid[0].key` `drive.velocity` are two forms of one parameter",
        ),
        (
            "pair2.toml",
            "cycles = 5\n[[grid]]\nkey = \"particles.count\"\nvalues = [100]\n[[grid]]\nkey = \"particles.layers\"\nvalues = [1, 2]\n",
            "two forms of one parameter",
        ),
        (
            "phases.toml",
            "profile_phases = [0.3, 1.5]\n[[grid]]\nkey = \"seed\"\nvalues = [1]\n",
            "`profile_phases`: expected phases in [0, 1), found 1.5",
        ),
        (
            "nophases.toml",
            "profile_phases = []\n[[grid]]\nkey = \"seed\"\nvalues = [1]\n",
            "`profile_phases`: expected 1 to 200 phases, found 0",
        ),
    ];
    // Issue 32, row 10: at most 20 000 points (10⁶ took 60 s and 0.5 GB to validate).
    let many = format!(
        "cycles = 5\n[[grid]]\nkey = \"seed\"\nvalues = [{}]\n",
        (1..=20_001)
            .map(|k| k.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let cases: Vec<(&str, &str, &str)> = cases
        .into_iter()
        .chain([(
            "many.toml",
            many.as_str(),
            "`grid`: 20001 points; expected at most 20000",
        )])
        .collect();
    for (name, text, expect) in cases {
        let p = write(&d, name, text);
        let out = vibrobox().arg("sweep").arg(&p).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains(expect),
            "{name}: expected “{expect}” in: {err}"
        );
        assert!(!err.contains("panicked"), "{name}: {err}");
        let stem = name.trim_end_matches(".toml");
        assert!(!d.join(stem).exists(), "{name}: nothing may be created");
    }
    std::fs::remove_dir_all(&d).ok();
}

/// Constant r and no gravity: the drive fixes the only time scale, so dimensional analysis
/// gives T ∝ V², C_up ∝ V, P ∝ V² exactly (McNamara & Falcon, Sec. 3.3, Fig. 6a: "this is
/// precisely what is to be expected from dimensional analysis"). Only noise (and the collapse
/// guard's fixed t_c, rarely active in these dilute boxes) can move the fitted exponents.
/// Measured with seeds 1 and 2 at 200 cycles: all within 0.017 of 2, 1, 2. Tolerance: 0.05
/// for T and P, 0.025 for C_up.
#[test]
fn constant_r_exponents_at_small_n_are_two_one_two() {
    let d = dir("exponents");
    let p = write(
        &d,
        "exponents.toml",
        r#"
cycles = 200
skip_cycles = 20
set = ["restitution.law=constant", "restitution.r=0.95"]
[[grid]]
key = "particles.layers"
values = [0.5, 1, 2]
[[grid]]
key = "drive.velocity"
values = [1.0, 1.5, 2.0, 2.5, 3.0]
"#,
    );
    let r = run_all(&p, None, 2);
    assert!(r.failed.is_empty(), "{:?}", r.failed);
    let table = r.table.unwrap();
    for n in [0.5, 1.0, 2.0] {
        let pts: Vec<&sweep::PointResult> =
            table.results.iter().filter(|q| q.layers == n).collect();
        assert_eq!(pts.len(), 5);
        let v: Vec<f64> = pts.iter().map(|q| q.velocity).collect();
        let fit = |x: Vec<f64>| vibrobox::observe::fit::power_law(&v, &x).unwrap().exponent;
        let t = fit(pts.iter().map(|q| q.measured.temperature).collect());
        let c = fit(pts.iter().map(|q| q.measured.rate_lid).collect());
        let pr = fit(pts.iter().map(|q| q.measured.pressure_lid).collect());
        assert!((t - 2.0).abs() < 0.05, "n = {n}: θ_T = {t}");
        assert!((c - 1.0).abs() < 0.025, "n = {n}: θ_Cup = {c}");
        assert!((pr - 2.0).abs() < 0.05, "n = {n}: θ_P = {pr}");
    }
    std::fs::remove_dir_all(&d).ok();
}

/// A snapshots-only sweep takes its wall quantities from the `/stats` channel; they agree with
/// the full analysis of the same scene recorded with every collision (same physics, same
/// seed) to round-off: the per-cycle values are the same sums divided by the same lengths.
#[test]
fn snapshot_sweeps_measure_from_stats_like_full_ones() {
    let d = dir("stats");
    let body =
        "cycles = 40\nskip_cycles = 4\n[[grid]]\nkey = \"particles.layers\"\nvalues = [1, 3]\n";
    let full = write(&d, "full.toml", body);
    let light = write(&d, "light.toml", &format!("record = \"snapshots\"\n{body}"));
    let a = run_all(&full, None, 2).table.unwrap();
    let b = run_all(&light, None, 2).table.unwrap();
    for (x, y) in a.results.iter().zip(&b.results) {
        let (m, s) = (&x.measured, &y.measured);
        let close = |p: f64, q: f64| ((p - q) / p).abs() < 1e-9;
        assert!(
            close(m.pressure_lid, s.pressure_lid),
            "{} {}",
            m.pressure_lid,
            s.pressure_lid
        );
        assert!(close(m.pressure_piston, s.pressure_piston));
        assert!(close(m.rate_lid, s.rate_lid) && close(m.rate_piston, s.rate_piston));
        assert!(
            close(m.temperature, s.temperature),
            "{} {}",
            m.temperature,
            s.temperature
        );
        assert!(close(m.pressure_lid_err, s.pressure_lid_err));
        assert_eq!(m.collisions, s.collisions);
        // The live run's impact-speed histograms do not depend on what was recorded.
        assert_eq!(x.impacts, y.impacts);
        assert!(x.impacts.is_some());
        assert!(y.phase_data.is_none() && x.phase_data.is_some());
        // Format 2 made the full recording small (8 bytes a collision and keyframes), so a
        // snapshots-only one (a snapshot a cycle) is only somewhat smaller.
        assert!(
            y.recording.bytes < x.recording.bytes,
            "snapshots-only is smaller: {} against {}",
            y.recording.bytes,
            x.recording.bytes
        );
    }
    std::fs::remove_dir_all(&d).ok();
}

/// The collapse guard's count after the transient is the same in a snapshots-only sweep (from
/// the run: `/stats` has no guard column) as in the full analysis of every recorded collision.
/// Constant r = 0.9 with a threshold of 0.01 V makes a few hundred impacts elastic.
#[test]
fn snapshot_sweeps_count_guarded_impacts_like_full_ones() {
    let d = dir("guarded");
    let body = "cycles = 20\nskip_cycles = 4\nset = [\"restitution.law=constant\", \"restitution.r=0.9\", \"collapse_guard.speed_fraction=0.01\"]\n[[grid]]\nkey = \"particles.layers\"\nvalues = [3]\n";
    let full = write(&d, "full.toml", body);
    let light = write(&d, "light.toml", &format!("record = \"snapshots\"\n{body}"));
    let a = run_all(&full, None, 1).table.unwrap();
    let b = run_all(&light, None, 1).table.unwrap();
    let (m, s) = (&a.results[0].measured, &b.results[0].measured);
    assert!(m.guarded_collisions > 10, "{}", m.guarded_collisions);
    assert_eq!(m.guarded_collisions, s.guarded_collisions);
    std::fs::remove_dir_all(&d).ok();
}

/// `--slurm`'s arguments are checked before anything is written or submitted: each bad one
/// is named, with exit 2; a dry run needs no Slurm, prints both job scripts and the packing,
/// and writes nothing (issue 16).
#[test]
fn slurm_arguments_are_checked_and_a_dry_run_writes_nothing() {
    let d = dir("slurm-args");
    let path = write(&d, "small.toml", SMALL);
    let run = |args: &[&str]| {
        let out = vibrobox()
            .arg("sweep")
            .arg(&path)
            .args(args)
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    for (args, names) in [
        (
            &["--slurm", "--sbatch=--array=1-4"][..],
            "--sbatch --array=1-4",
        ),
        (
            &["--slurm", "--sbatch=partition=debug"][..],
            "--sbatch partition=debug",
        ),
        (
            &["--slurm", "--sbatch=--partition debug"][..],
            "--sbatch --partition debug",
        ),
        (&["--slurm", "--tasks", "0"][..], "--tasks"),
        (&["--slurm", "--tasks", "x"][..], "--tasks"),
        (&["--wait"][..], "--slurm"),
        (&["--slurm", "--shard", "1/2"][..], "--shard"),
        (&["--slurm", "--wait", "--dry-run"][..], "--dry-run"),
        (&["--plan", "p.json"][..], "--task"),
    ] {
        let (code, _, err) = run(args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(
            err.contains(names),
            "{args:?}: the error does not name {names}: {err}"
        );
    }
    let (code, out, err) = run(&["--slurm", "--dry-run", "--tasks", "4", "--sbatch=--time=5"]);
    assert_eq!(code, Some(0), "{err}");
    for want in [
        "6 points to run",
        "packed into 4 tasks",
        "#SBATCH --array=1-4",
        "#SBATCH --time=5",
        "--plan \"$plan\" --task \"$SLURM_ARRAY_TASK_ID\"",
        "--dependency=afterok:ARRAY --kill-on-invalid-dep=yes",
        "--collect",
    ] {
        assert!(out.contains(want), "dry run lacks {want:?}:\n{out}");
    }
    assert!(
        !d.join("small").exists(),
        "a dry run wrote into the sweep's folder"
    );
    // A plan naming another sweep file is refused by a task, naming the plan.
    let plan = vibrobox::study::slurm::Plan::new(
        &[Sweep::load(&write(&d, "other.toml", SMALL)).unwrap()],
        2,
        1,
    )
    .unwrap();
    let plan_path = d.join("plan.json");
    std::fs::write(&plan_path, serde_json::to_string(&plan).unwrap()).unwrap();
    let (code, _, err) = run(&["--plan", plan_path.to_str().unwrap(), "--task", "1"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("does not name the sweep file"), "{err}");
    let (code, _, err) = run(&["--plan", plan_path.to_str().unwrap(), "--task", "3"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("`--task 3`"), "{err}");
}

/// The paper's full protocol (571 points) packs evenly: into 16 tasks the longest holds at
/// most 1% more than an even share of the estimated collisions; into 256 the longest is the
/// single most expensive point (no packing can do better); every point is in exactly one task,
/// and the packing is the same every time.
#[test]
fn the_full_protocol_packs_into_balanced_tasks() {
    use vibrobox::study::reproduce::{sweeps, Protocol};
    use vibrobox::study::slurm::{cost, Plan};
    let d = dir("pack");
    let sw = sweeps(&Protocol::full(), &d, false).unwrap();
    assert!(!d.join("sweeps").exists(), "sweeps(…, false) wrote files");
    let all: usize = sw.iter().map(|s| s.points.len()).sum();
    assert_eq!(all, 571);
    let heaviest = sw
        .iter()
        .flat_map(|s| &s.points)
        .map(|p| cost(&p.scene))
        .fold(0.0, f64::max);
    let p16 = Plan::new(&sw, 16, 1).unwrap();
    let total = p16.total_cost();
    let longest = p16.longest().unwrap().cost;
    assert!(
        longest <= 1.01 * total / 16.0,
        "16 tasks: longest {longest:.4e} > 1.01 × {:.4e}",
        total / 16.0
    );
    let p256 = Plan::new(&sw, 256, 1).unwrap();
    assert_eq!(p256.tasks.len(), 256);
    assert_eq!(p256.longest().unwrap().cost, heaviest);
    let mut seen: Vec<(usize, usize)> = p256
        .tasks
        .iter()
        .flat_map(|t| t.points.iter().map(|p| (p.sweep, p.index)))
        .collect();
    seen.sort();
    seen.dedup();
    assert_eq!(seen.len(), 571);
    assert_eq!(
        Plan::new(&sw, 16, 1).unwrap(),
        p16,
        "packing is not deterministic"
    );
}

/// Issue 32, row 9: a sweep whose `results.csv` (or `results.json`) path is a folder fails,
/// naming it, and leaves no `.part` file (before: no table, no message, exit 0).
#[test]
fn a_table_that_cannot_be_written_is_an_error() {
    for table in ["results.csv", "results.json"] {
        let d = dir(&format!("table-{table}"));
        let p = write(
            &d,
            "s.toml",
            "cycles = 12\nset = [\"particles.layers=1\"]\n[[grid]]\nkey = \"drive.velocity\"\nvalues = [1.0, 2.0]\n",
        );
        std::fs::create_dir_all(d.join("s").join(table)).unwrap();
        let out = vibrobox().arg("sweep").arg(&p).arg("-q").output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{table}: {err}");
        assert!(err.contains(table), "{table}: {err}");
        let stray: Vec<_> = std::fs::read_dir(d.join("s"))
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".part"))
            .collect();
        assert!(stray.is_empty(), "{table}: stray files {stray:?}");
        std::fs::remove_dir_all(&d).ok();
    }
}

/// Issue 31, item 7: a grid over `seed` like any key. The table has one `seed` column and the
/// restitution law's parameters as numbers; `results_over_seeds` gives, per value of the other
/// axes, the mean over the seeds and the standard error from their spread, recomputed here from
/// `results.csv`; `fit` on the folder fits those means with those errors (its points say
/// `seeds = 3`), and refuses the same run given twice.
#[test]
fn a_sweep_over_seeds_gives_means_and_their_errors() {
    let d = dir("seeds");
    let path = write(
        &d,
        "seeds.toml",
        "set = [\"particles.layers=1\"]\ncycles = 6\nskip_cycles = 1\nrecord = \"snapshots\"\n\
         [[grid]]\nkey = \"drive.velocity\"\nvalues = [1.5, 3.0]\n\
         [[grid]]\nkey = \"seed\"\nvalues = [1, 2, 3]\n",
    );
    let report = run_all(&path, None, 2);
    assert!(report.failed.is_empty(), "{:?}", report.failed);
    let out = d.join("seeds");
    let table = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let header: Vec<&str> = table.lines().next().unwrap().split(',').collect();
    assert_eq!(
        header.iter().filter(|c| **c == "seed").count(),
        1,
        "{header:?}"
    );
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let rows: Vec<Vec<String>> = table
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), 6);
    for r in &rows {
        assert_eq!(r[col("restitution_law")], "velocity");
        assert_eq!(r[col("restitution_r0")], "0.95");
        assert_eq!(r[col("restitution_v0")], "0.3");
        assert_eq!(r[col("restitution_r")], "");
    }
    let over = std::fs::read_to_string(out.join("results_over_seeds.csv")).unwrap();
    let oh: Vec<&str> = over.lines().next().unwrap().split(',').collect();
    let ocol = |name: &str| oh.iter().position(|c| *c == name).unwrap();
    let orows: Vec<Vec<f64>> = over
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(orows.len(), 2);
    for (g, o) in orows.iter().enumerate() {
        assert_eq!(o[ocol("seeds")], 3.0);
        for q in ["temperature", "rate_lid", "pressure_lid"] {
            let x: Vec<f64> = rows[3 * g..3 * g + 3]
                .iter()
                .map(|r| r[col(q)].parse().unwrap())
                .collect();
            let mean = x.iter().sum::<f64>() / 3.0;
            let sem = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 2.0 / 3.0).sqrt();
            assert!((o[ocol(q)] - mean).abs() <= 1e-14 * mean.abs(), "{q}");
            let e = o[ocol(&format!("{q}_err_over_seeds"))];
            assert!((e - sem).abs() <= 1e-12 * sem, "{q}: {e} against {sem}");
        }
    }
    let fit = vibrobox()
        .args(["fit", "--by", "V", "--json"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        fit.status.success(),
        "{}",
        String::from_utf8_lossy(&fit.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&fit.stdout).unwrap();
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 2);
    for (p, o) in points.iter().zip(&orows) {
        assert_eq!(p["seeds"], 3);
        assert_eq!(p["temperature"].as_f64().unwrap(), o[ocol("temperature")]);
        assert_eq!(
            p["temperature_err"].as_f64().unwrap(),
            o[ocol("temperature_err_over_seeds")]
        );
    }
    let rec = out.join("points/p000-velocity1.5-seed1/recording.mcap");
    let twice = vibrobox()
        .args(["fit", "--by", "V"])
        .arg(&rec)
        .arg(&rec)
        .arg(out.join("points/p003-velocity3.0-seed1/recording.mcap"))
        .output()
        .unwrap();
    assert!(!twice.status.success());
    assert!(String::from_utf8_lossy(&twice.stderr).contains("are the same run"));
    std::fs::remove_dir_all(&d).ok();
}
