//! The `vibrobox` command as a user runs it: JSON keys scripts rely on, errors that name the
//! field, the default scene round trip, and a clean stop on SIGINT.

use std::process::{Command, Stdio};

fn vibrobox() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vibrobox"))
}

/// Run with `--record none` added to `simulate` (tests that record say so explicitly).
fn json_of(args: &[&str]) -> serde_json::Value {
    let mut args: Vec<&str> = args.to_vec();
    if args[0] == "simulate" && !args.contains(&"--out") {
        args.extend(["--record", "none"]);
    }
    let out = vibrobox().args(&args).output().expect("runs");
    assert!(
        out.status.success(),
        "vibrobox {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is JSON")
}

/// Run `vibrobox` with `args`: its standard output, or the test fails with its stderr.
fn run_ok(args: &[&str]) -> String {
    let out = vibrobox().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// A fresh temporary folder `name` with a short recording in it (200 disks, 6 cycles, the
/// first 2 the transient, seed 1): the folder and the recording's path.
fn short_recording(name: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("vibrobox-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rec = dir.join("run.mcap");
    run_ok(&[
        "simulate",
        "--cycles",
        "6",
        "--skip-cycles",
        "2",
        "--set",
        "particles.count=200",
        "-q",
        "--out",
        rec.to_str().unwrap(),
    ]);
    (dir, rec)
}

/// The keys documented in docs/cli.md as stable for scripts.
#[test]
fn simulate_json_has_the_documented_keys_and_balances_momentum_and_energy() {
    let v = json_of(&["simulate", "--cycles", "30", "--skip-cycles", "5", "--json"]);
    for key in [
        "pressure_lid",
        "pressure_piston",
        "rate_lid",
        "rate_piston",
        "temperature",
        "collisions",
        "energy_injected",
        "energy_dissipated",
        "max_overlap",
        "wall_seconds",
        "collisions_per_second",
        "scene",
        "seed",
    ] {
        assert!(v.get(key).is_some(), "missing JSON key {key}");
    }
    let c = &v["collisions"];
    let total = c["total"].as_u64().unwrap();
    let sum = c["disk_disk"].as_u64().unwrap()
        + c["disk_lid"].as_u64().unwrap()
        + c["disk_piston"].as_u64().unwrap();
    assert_eq!(total, sum);
    assert!(total > 10_000);
    // Momentum balance (no gravity): lid and piston pressures agree within 4 combined standard
    // errors over 25 cycles.
    let (pl, pp) = (
        v["pressure_lid"].as_f64().unwrap(),
        v["pressure_piston"].as_f64().unwrap(),
    );
    let err = (v["pressure_lid_err"].as_f64().unwrap().powi(2)
        + v["pressure_piston_err"].as_f64().unwrap().powi(2))
    .sqrt();
    assert!(
        (pl - pp).abs() < 4.0 * err,
        "P_lid = {pl}, P_piston = {pp}, err = {err}"
    );
    // Energy bookkeeping closes to round-off (relative to the energy injected).
    let inj = v["energy_injected"].as_f64().unwrap();
    let bal = v["energy_balance_error"].as_f64().unwrap();
    assert!(bal.abs() < 1e-9 * inj, "balance {bal} vs injected {inj}");
    // Overlaps stay at round-off: below 1e-9 of a diameter.
    assert!(v["max_overlap"].as_f64().unwrap() < 2e-12);
    assert_eq!(v["seed"].as_u64(), Some(1));
    assert_eq!(v["scene"]["particles"]["count"].as_u64(), Some(500));
}

#[test]
fn same_seed_same_numbers_different_seed_different_numbers() {
    let a = json_of(&[
        "simulate",
        "--cycles",
        "6",
        "--skip-cycles",
        "1",
        "--json",
        "--seed",
        "5",
    ]);
    let b = json_of(&[
        "simulate",
        "--cycles",
        "6",
        "--skip-cycles",
        "1",
        "--json",
        "--seed",
        "5",
    ]);
    let c = json_of(&[
        "simulate",
        "--cycles",
        "6",
        "--skip-cycles",
        "1",
        "--json",
        "--seed",
        "6",
    ]);
    for key in ["pressure_lid", "temperature", "energy_injected"] {
        assert_eq!(a[key], b[key], "{key} differs between identical runs");
    }
    assert_ne!(a["pressure_lid"], c["pressure_lid"]);
}

#[test]
fn bad_scene_values_are_refused_naming_the_field() {
    for (set, field) in [
        ("particles.diameter=-0.002", "particles.diameter"),
        ("restitution.r0=1.5", "restitution.r0"),
        ("box.gap=0", "box.gap"),
        ("particles.layers=0", "particles.layers"),
        ("box.lid_height=0.005", "box.lid_height"),
        ("box.colour=3", "colour"),
    ] {
        let out = vibrobox()
            .args(["simulate", "--record", "none", "--set", set])
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(2),
            "--set {set} should fail with exit code 2"
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(field),
            "error for {set} should name {field}: {err}"
        );
        assert!(!err.contains("panicked"), "no panic on user input: {err}");
    }
    // More disks than fit: a periodic box asked for area fraction 0.95 (close packing is 0.9069).
    let dir = std::env::temp_dir().join(format!("vibrobox-cli-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("crowded.toml");
    std::fs::write(&path, "[particles]\ncount = 400\n[box]\nkind = \"periodic\"\narea_fraction = 0.95\n[run]\ntime = 0.1\n").unwrap();
    let out = vibrobox()
        .args(["simulate", "--record", "none", path.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("box.area_fraction"));
    std::fs::remove_dir_all(&dir).ok();
    let out = vibrobox()
        .args(["simulate", "/nonexistent/scene.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/scene.toml"));
}

#[test]
fn default_scene_prints_as_toml_that_reads_back() {
    let out = vibrobox().args(["scene", "--default"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("layers = 5"));
    let dir = std::env::temp_dir().join(format!("vibrobox-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("default.toml");
    std::fs::write(&path, &text).unwrap();
    let a = json_of(&[
        "simulate",
        path.to_str().unwrap(),
        "--cycles",
        "4",
        "--skip-cycles",
        "1",
        "--json",
    ]);
    let b = json_of(&["simulate", "--cycles", "4", "--skip-cycles", "1", "--json"]);
    assert_eq!(a["pressure_lid"], b["pressure_lid"]);
    // The resolved scene printed by `scene FILE` reads back to the same run too.
    let out = vibrobox()
        .args(["scene", path.to_str().unwrap()])
        .output()
        .unwrap();
    let resolved = dir.join("resolved.toml");
    std::fs::write(&resolved, &out.stdout).unwrap();
    let c = json_of(&[
        "simulate",
        resolved.to_str().unwrap(),
        "--cycles",
        "4",
        "--skip-cycles",
        "1",
        "--json",
    ]);
    assert_eq!(a["pressure_lid"], c["pressure_lid"]);
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue 31, item 2, as a new user met it: `vibrobox scene my.toml` (8 layers, V = 2.5 m/s,
/// constant r = 0.9) wrote `count = 800`, `lid_height = 0.031`, `frequency = 25`, `time = 4`,
/// so `--set drive.velocity=3.5` on it ran 126 cycles instead of 90 (the original's 100 at
/// f = 35 Hz), and `--set particles.diameter=0.003` failed on `box.lid_height`. Now the
/// resolved scene keeps the user's keys: under every `--set` it resolves as the original does,
/// and a recording's `/run` stores the same text.
#[test]
fn a_resolved_scene_keeps_the_users_keys_under_set() {
    let dir = std::env::temp_dir().join(format!("vibrobox-form-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mine = dir.join("my.toml");
    std::fs::write(
        &mine,
        "[particles]\nlayers = 8\n[drive]\nvelocity = 2.5\n[restitution]\nlaw = \"constant\"\nr = 0.9\n",
    )
    .unwrap();
    let scene = |file: &std::path::Path, set: &[&str]| {
        let mut args = vec!["scene", file.to_str().unwrap()];
        for s in set {
            args.extend(["--set", s]);
        }
        run_ok(&args)
    };
    let resolved_text = scene(&mine, &[]);
    let resolved = dir.join("resolved.toml");
    std::fs::write(&resolved, &resolved_text).unwrap();
    for line in [
        "layers = 8",
        "velocity = 2.5",
        "gap = 0.015",
        "cycles = 100",
    ] {
        assert!(
            resolved_text.contains(line),
            "{line} missing:\n{resolved_text}"
        );
    }
    for set in [
        "drive.velocity=3.5",
        "particles.diameter=0.003",
        "particles.count=400",
        "run.cycles=50",
        "restitution.law=velocity",
    ] {
        assert_eq!(
            scene(&mine, &[set]),
            scene(&resolved, &[set]),
            "--set {set}"
        );
    }
    // V = 3.5 m/s: f = 35 Hz, and the original's 100 cycles are 100/35 s.
    let faster = scene(&resolved, &["drive.velocity=3.5"]);
    assert!(faster.contains("run.time = 2.85714285714"), "{faster}");
    // The recording's `/run` holds the scene in the same form.
    let rec = dir.join("run.mcap");
    run_ok(&[
        "simulate",
        mine.to_str().unwrap(),
        "--cycles",
        "1",
        "-q",
        "--out",
        rec.to_str().unwrap(),
    ]);
    let stored = vibrobox::record::Reader::open(&rec)
        .unwrap()
        .info
        .scene_toml;
    assert!(
        stored.contains("layers = 8") && stored.contains("velocity = 2.5"),
        "{stored}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue 31, item 4: one height origin. `state` and `analyze --csv` measured y from the
/// piston's highest position, the printed summary and the figures from its lowest, 25 mm
/// apart. Now every output measures y from the piston's highest position and says so: the
/// summary's peak is the CSV's strip, the figures' axis spans the box from −A to the lid, and
/// `state` gives the piston's position (every disk between it and the lid) and the phase.
#[test]
fn one_height_origin_in_state_analyze_and_the_figures() {
    let (dir, rec) = short_recording("origin");
    let r = rec.to_str().unwrap();
    let csv = dir.join("csv");
    let plots = dir.join("plots");
    let text = run_ok(&[
        "analyze",
        r,
        "--csv",
        csv.to_str().unwrap(),
        "--plots",
        plots.to_str().unwrap(),
    ]);
    let (a, lid, d) = (0.025, 0.002 * 2.0 + 0.015, 0.002);
    let table = std::fs::read_to_string(csv.join("profile_phase_0.300.csv")).unwrap();
    let mut lines = table.lines();
    assert!(lines.next().unwrap().starts_with("y_above_piston_top_m,"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert!(
        rows.iter().all(|r| r[0] > -a && r[0] < lid),
        "strips inside [−A, lid]"
    );
    // The summary's peak at φ = 0.3 is the CSV's largest strip, in mm, to the printed 0.1 mm.
    let peak = rows.iter().max_by(|x, y| x[3].total_cmp(&y[3])).unwrap()[0];
    let line = text
        .lines()
        .find(|l| l.contains("profile at φ = 0.300"))
        .unwrap();
    let printed: f64 = line
        .split("at y = ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        (printed - 1e3 * peak).abs() <= 0.051,
        "summary {printed} mm, CSV {peak} m"
    );
    assert!(
        line.contains("from the piston's highest position"),
        "{line}"
    );
    // The figures: the same axis, named, from −A to the lid.
    let svg = std::fs::read_to_string(plots.join("energy_profiles.svg")).unwrap();
    assert!(svg.contains("above the piston's highest position"));
    assert!(
        svg.contains(">-20<") || svg.contains(">−20<"),
        "no tick at y = −20 mm"
    );
    // `state`: every disk between the piston it reports and the lid, and the phase f·t mod 1.
    let t = 0.2123;
    let js: serde_json::Value =
        serde_json::from_str(&run_ok(&["state", r, "--at", "0.2123", "--json"])).unwrap();
    let py = js["piston_y"].as_f64().unwrap();
    assert!((-a..=0.0).contains(&py));
    assert!((js["phase"].as_f64().unwrap() - (20.0f64 * t).rem_euclid(1.0)).abs() < 1e-12);
    assert_eq!(js["y_origin"], "the piston's highest position");
    for y in js["y"].as_array().unwrap() {
        let y = y.as_f64().unwrap();
        assert!(
            y >= py + 0.5 * d - 1e-12 && y <= lid - 0.5 * d + 1e-12,
            "y = {y}, piston {py}"
        );
    }
    let human = run_ok(&["state", r, "--at", "0.2123"]);
    assert!(
        human.contains("# y from the piston's highest position")
            && human.contains("# piston at y = ")
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue 31, item 6: figures a physicist would show. Every profile and the energy against
/// phase carry a band of ±1 standard error; the piston's travel and the lid are marked on
/// the height axes; an axis has one tick format (a common power of ten in its label, never
/// `0` beside `2.0e-4`); the snapshot has a scale bar; `--style paper` drops the baked-in
/// title and renders PNGs at 3×, `--style talk` enlarges the fonts and renders at 2×.
#[test]
fn figures_draw_errors_walls_one_tick_format_and_styles() {
    let (dir, rec) = short_recording("figs");
    let r = rec.to_str().unwrap();
    let png_width = |p: &std::path::Path| {
        let b = std::fs::read(p).unwrap();
        u32::from_be_bytes([b[16], b[17], b[18], b[19]])
    };
    let svg_width = |text: &str| -> f64 {
        let w = text.split("width=\"").nth(1).unwrap();
        w[..w.find('"').unwrap()].parse().unwrap()
    };
    for (style, scale) in [("screen", 1.0), ("paper", 3.0), ("talk", 2.0)] {
        let plots = dir.join(style);
        run_ok(&[
            "analyze",
            r,
            "--plots",
            plots.to_str().unwrap(),
            "--style",
            style,
        ]);
        let svg = std::fs::read_to_string(plots.join("energy_profiles.svg")).unwrap();
        // Three phases, a band each.
        assert_eq!(svg.matches("class=\"err\"").count(), 3, "{style}");
        assert!(
            svg.contains("piston's travel") && svg.contains(">lid<"),
            "{style}"
        );
        // The energy axis: one power of ten, plain tick labels.
        assert!(
            svg.contains("kinetic energy per strip (J), ×10⁻"),
            "{style}"
        );
        let ticks: Vec<&str> = svg
            .split("text-anchor=\"end\">")
            .skip(1)
            .map(|t| &t[..t.find('<').unwrap()])
            .collect();
        assert!(
            ticks.len() >= 3 && ticks.iter().all(|t| t.parse::<f64>().is_ok()),
            "{ticks:?}"
        );
        assert_eq!(
            svg.contains("Kinetic energy in 2 mm strips"),
            style != "paper",
            "{style}"
        );
        assert_eq!(svg.contains("font-size=\"21\""), style == "talk", "{style}");
        let w = png_width(&plots.join("energy_profiles.png")) as f64;
        assert!(
            (w - scale * svg_width(&svg)).abs() <= 1.0,
            "{style}: PNG {w} px"
        );
        let phase = std::fs::read_to_string(plots.join("kinetic_vs_phase.svg")).unwrap();
        assert_eq!(phase.matches("class=\"err\"").count(), 1, "{style}");
        let snap = std::fs::read_to_string(plots.join("snapshot.svg")).unwrap();
        assert!(
            snap.contains("class=\"scale\"") && snap.contains(">1 cm<"),
            "{style}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Ctrl-C (SIGINT) or SIGTERM stops a long run cleanly, still prints what it measured, leaves a
/// complete recording that `vibrobox inspect` verifies, and exits with 130 or 143 (issue 19,
/// row 13: it exited 0).
#[cfg(unix)]
#[test]
fn sigint_and_sigterm_stop_cleanly_print_results_and_finish_the_recording() {
    for signal in ["-INT", "-TERM"] {
        let dir = std::env::temp_dir().join(format!("vibrobox-cli-int-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let rec = dir.join("interrupted.mcap");
        let child = vibrobox()
            .args([
                "simulate",
                "--cycles",
                "100000",
                "--skip-cycles",
                "1",
                "--json",
                "--out",
            ])
            .arg(&rec)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(1500));
        let status = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
        let out = child.wait_with_output().unwrap();
        // The conventional status of a run a signal stopped: 128 + 2 or 128 + 15.
        let want = if signal == "-INT" { 130 } else { 143 };
        assert_eq!(
            out.status.code(),
            Some(want),
            "stderr: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["stopped"], serde_json::Value::Bool(true));
        assert!(v["collisions"]["total"].as_u64().unwrap() > 0);
        let check = vibrobox().arg("inspect").arg(&rec).output().unwrap();
        let text = String::from_utf8_lossy(&check.stdout);
        assert!(check.status.success(), "inspect: {text}");
        assert!(text.contains("OK"), "{text}");
        // Issue 30, item 4: the stopped run is run again to the same event and every message
        // compares equal, the final snapshot included.
        let check = vibrobox().arg("verify").arg(&rec).output().unwrap();
        let text = String::from_utf8_lossy(&check.stdout);
        assert!(check.status.success(), "verify: {text}");
        assert!(
            text.contains("VERIFIED") && text.contains("was stopped at"),
            "{text}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}

/// `analyze --json` uses the same keys as `simulate --json` for the same quantities, with the
/// same values for a recording of that run; `--plots` writes PNG and SVG figures; `fit` reads
/// several recordings.
#[test]
fn analyze_json_matches_simulate_and_plots_and_fit_run() {
    let dir = std::env::temp_dir().join(format!("vibrobox-cli-an-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut files = Vec::new();
    for v in ["1.5", "2.5"] {
        let rec = dir.join(format!("v{v}.mcap"));
        let out = vibrobox()
            .args([
                "simulate",
                "--cycles",
                "12",
                "--skip-cycles",
                "2",
                "--set",
                &format!("drive.velocity={v}"),
                "--json",
                "--snapshot-every",
                "20",
                "--out",
            ])
            .arg(&rec)
            .output()
            .unwrap();
        assert!(out.status.success());
        let live: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let plots = dir.join(format!("plots{v}"));
        let out = vibrobox()
            .arg("analyze")
            .arg(&rec)
            .arg("--json")
            .arg("--plots")
            .arg(&plots)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let an: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        for key in [
            "pressure_lid",
            "pressure_piston",
            "rate_lid",
            "rate_piston",
            "temperature",
            "collisions",
            "energy_injected",
            "energy_dissipated",
            "max_overlap",
            "mean_impulse_lid",
        ] {
            assert_eq!(an[key], live[key], "{key}");
        }
        for fig in [
            "kinetic_vs_phase",
            "kinetic_vs_phase_over_v",
            "energy_profiles",
            "density_profiles",
            "hydro_thermal",
            "snapshot",
        ] {
            for ext in ["png", "svg"] {
                let f = plots.join(format!("{fig}.{ext}"));
                assert!(
                    std::fs::metadata(&f)
                        .map(|m| m.len() > 1000)
                        .unwrap_or(false),
                    "{} missing or empty",
                    f.display()
                );
            }
        }
        files.push(rec);
    }
    let out = vibrobox()
        .args(["fit", "--by", "V", "--json"])
        .args(&files)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let fit: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(fit["points"].as_array().unwrap().len(), 2);
    assert!(fit["fits"]["pressure_lid"]["exponent"].as_f64().unwrap() > 0.0);
    std::fs::remove_dir_all(&dir).ok();
}
