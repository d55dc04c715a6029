//! `vibrobox reproduce`: the protocols match the paper's grids, and a short run writes a
//! report with every claim and figure, whose sweeps resume to the same report.

use std::process::Command;
use vibrobox::study::reproduce::Protocol;

fn vibrobox() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vibrobox"))
}

/// The full protocol is the paper's: 6400 cycles (Sec. 3.2), V = 0.8 to 3 m/s in steps of
/// 0.2 (Fig. 5 caption: 12 values), eleven fits V from 1 to 3 (Sec. 3.3), h − h0 from 0.5 to
/// 5 cm in steps of 0.5 cm (Fig. 5b caption: 10 values), phase-resolved runs at n = 5 for
/// V = 1, 2, 3 m/s (Figs. 9–11), and the box widths of Sec. 2 (L = 10 and 40 cm, beside the
/// paper's 20 cm), and the guard check (r(v) with the guard's threshold ten times lower).
#[test]
fn the_full_protocol_is_the_papers() {
    let p = Protocol::full();
    assert_eq!(p.cycles, 6400.0);
    assert_eq!(p.velocities.len(), 12);
    assert!((p.velocities[0] - 0.8).abs() < 1e-12 && (p.velocities[11] - 3.0).abs() < 1e-12);
    assert_eq!(p.fit_velocities.len(), 11);
    assert!(
        (p.fit_velocities[0] - 1.0).abs() < 1e-12 && (p.fit_velocities[10] - 3.0).abs() < 1e-12
    );
    assert_eq!(p.gaps.len(), 10);
    assert!((p.gaps[0] - 0.005).abs() < 1e-12 && (p.gaps[9] - 0.05).abs() < 1e-12);
    assert!(p.layers.contains(&1.0) && p.layers.contains(&5.0) && p.layers.contains(&10.0));
    let sweeps = p.sweeps();
    let names: Vec<&str> = sweeps.iter().map(|s| s.0).collect();
    assert_eq!(
        names,
        [
            "velocity-law",
            "constant-r",
            "gap",
            "profiles",
            "box-width",
            "guard-check",
            "seeds",
            "v0-scan",
            "tc-guard",
            "cluster-guard",
            "other-r",
            "dem-twin"
        ]
    );
    let profiles = &sweeps[3].1;
    assert_eq!(profiles.record.as_deref(), Some("all"));
    assert_eq!(profiles.set, vec!["particles.layers=5".to_string()]);
    // Issue 29, item 4: Fig. 10 read over the phases the text allows, 0.25 to 0.4 by 0.01,
    // beside the paper's panels (0, 0.3, 2/3) and the cycle by 0.02.
    let phases = profiles.profile_phases.as_ref().unwrap();
    for want in [0.0, 0.25, 0.26, 0.3, 0.33, 0.4, 0.5, 2.0 / 3.0, 0.98] {
        assert!(phases.iter().any(|p| (p - want).abs() < 1e-12), "{want}");
    }
    assert!(
        phases.windows(2).all(|w| w[0] < w[1]) && phases.len() == 59,
        "{phases:?}"
    );
    assert_eq!(p.widths, [0.1, 0.4]);
    // The 20 cm points of the width check are velocity-law's own: each width layer and
    // V = 2 m/s are on its grid.
    for n in &p.width_layers {
        assert!(p.layers.contains(n), "{n}");
    }
    assert!(p.velocities.iter().any(|v| (v - 2.0).abs() < 1e-12));
    // The guard check compares with velocity-law's points: the same layers and V are there.
    for n in &p.guard_layers {
        assert!(p.layers.contains(n), "{n}");
    }
    for v in &p.guard_velocities {
        assert!(p.velocities.iter().any(|x| (x - v).abs() < 1e-12), "{v}");
    }
    assert_eq!(sweeps[5].1.set, ["collapse_guard.speed_fraction=1e-5"]);
    // Issue 29, item 3: exponent errors from at least four seeds at n = 0.25, 10 and 12 (the
    // seed sweep's seeds and the scene's own seed 1, which velocity-law's points share), r(v)
    // at the fit velocities.
    assert_eq!(p.seed_layers, [0.25, 10.0, 12.0]);
    assert!(
        p.seeds.len() + 1 >= 4 && !p.seeds.contains(&1),
        "{:?}",
        p.seeds
    );
    let seeds = &sweeps[6].1;
    assert!(seeds.set.is_empty(), "r(v), the default law");
    let keys: Vec<&str> = seeds.grid.iter().map(|a| a.key.as_str()).collect();
    assert_eq!(keys, ["particles.layers", "drive.velocity", "seed"]);
    assert_eq!(seeds.grid[1].values.len(), p.fit_velocities.len());
    for n in &p.seed_layers {
        assert!(p.layers.contains(n), "{n}");
    }
    // Issue 29, items 2 and 4: the v0 scan at n = 10 (0.15 and 0.6 m/s beside the paper's
    // 0.3), and n = 1.5 and 2.5 on the grid to place the pressure peak.
    assert_eq!(p.v0_scan, [0.15, 0.6]);
    let v0 = &sweeps[7].1;
    assert_eq!(v0.set, ["particles.layers=10"]);
    assert_eq!(v0.grid[0].key, "restitution.v0");
    assert!(p.layers.contains(&1.5) && p.layers.contains(&2.5));
    // Issue 29, item 2: the TC guard at t_c = 1e-5 and 1e-4 s in place of the speed rule, at
    // n = 10 over V on velocity-law's grid (its exponents are compared with velocity-law's at
    // the same V); finding 4: constant r other than 0.95, at n on constant-r's grid and the
    // same V, for "P ∝ T ∝ V² no matter the constant value of r".
    assert_eq!(p.tc_times, [1e-5, 1e-4]);
    let tc = &sweeps[8].1;
    assert_eq!(
        tc.set,
        [
            "particles.layers=10",
            "collapse_guard.enabled=true",
            "collapse_guard.rule=tc"
        ]
    );
    assert_eq!(tc.grid[0].key, "collapse_guard.contact_time");
    assert!(p.tc_velocities.len() >= 5);
    for v in &p.tc_velocities {
        assert!(
            p.fit_velocities.iter().any(|x| (x - v).abs() < 1e-12),
            "{v}"
        );
    }
    // The cluster guard (the paper's own kind), at gaps of 1e-5, 1e-3 and 1e-2 d, on the
    // same grid.
    assert_eq!(p.cluster_gaps, [1e-5, 1e-3, 1e-2]);
    let cluster = &sweeps[9].1;
    assert_eq!(cluster.set[2], "collapse_guard.rule=cluster");
    assert_eq!(cluster.grid[0].key, "collapse_guard.cluster_gap");
    assert_eq!(cluster.grid[1], tc.grid[1]);
    // The independent model: LAMMPS at n = 10, V = 1, 2, 3 m/s, 100 cycles (not in --quick).
    // Its event-driven twin runs the DEM's law, r(v)'s viscoelastic branch at every speed:
    // v0 = 100 m/s and r0 = 1 − 0.05·(100/0.3)^(1/5) = 0.840211 (to 10⁻⁶).
    assert_eq!(p.dem_velocities, [1.0, 2.0, 3.0]);
    assert!(Protocol::quick().dem_velocities.is_empty());
    assert!(Protocol::quick().sweeps().iter().all(|s| s.0 != "dem-twin"));
    let twin = &sweeps[11].1;
    assert_eq!(twin.cycles, Some(p.dem_cycles));
    assert_eq!(twin.skip_cycles, Some(p.dem_skip_cycles));
    assert_eq!(twin.set[1], "restitution.v0=100");
    let r0: f64 = twin.set[2]
        .strip_prefix("restitution.r0=")
        .unwrap()
        .parse()
        .unwrap();
    assert!((r0 - 0.840211).abs() < 1e-6, "{r0}");
    assert_eq!(p.other_r, [0.8, 0.9]);
    for n in &p.other_r_layers {
        assert!(p.layers.contains(n), "{n}");
    }
    assert_eq!(sweeps[10].1.set, ["restitution.law=constant"]);
}

/// A very short quick reproduction: every claim row and every figure of the report exists,
/// the sweep files it wrote are valid sweeps whose points are all complete, and running it
/// again reuses every point and reports the same measurements.
#[test]
fn a_short_reproduction_writes_every_claim_and_figure_and_resumes() {
    let dir = std::env::temp_dir().join(format!("vibrobox-reproduce-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let run = || {
        let out = vibrobox()
            .args(["reproduce", "--quick", "--cycles", "8", "-q", "--out"])
            .arg(&dir)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).to_string()
    };
    let first = run();
    let report = std::fs::read_to_string(dir.join("REPRODUCTION.md")).unwrap();
    // 33 claims and 21 figures (3 snapshots, 4 of Fig. 5, 2 of Fig. 6, 4 of Fig. 7, 2 of Fig. 8,
    // 2 of Fig. 9, 3 of Fig. 10, 1 of Fig. 11). Claims: Figs. 4, 5a ×3, 5b ×2, 6a, 6b ×2, 6, 7a ×2, 7b ×2, 8 ×3, §4.2,
    // §2 (box width), 9 ×3, 10 ×3, 9–10, 11 ×2; and since issue 29 (finding 4): §4.2 ×2
    // (P_piston = P_lid, ⟨v_low⟩ ∝ V), §2 r(v) (collapse), 9–10 (the cluster reached at
    // φ ≈ 0.5), 10 (energy ∝ V at fixed φ and y), 4 (the cluster thickens), §5 (V² at any
    // constant r), §4.2 (the evaporated disks' speed).
    let rows = report
        .lines()
        .filter(|l| l.ends_with("| **yes** |") || l.ends_with("| **no** |"))
        .count();
    assert_eq!(rows, 36, "{report}");
    for row in [
        "| 4 | A dense cluster forms against the stationary wall, and becomes thicker",
        "| §5 | With a constant restitution coefficient one obtains P ∝ T ∝ V²",
        "| §4.2 | The evaporated particles from the cluster",
        "| §4.2 | Since momentum is conserved",
        "| §2 r(v) | Using the restitution coefficient r(v) prevents inelastic collapse",
        "| 9–10 | The particles injected by the piston collide with the cluster",
        "| 10 | In all panels, the kinetic energy at any point is roughly proportional to V",
    ] {
        assert!(report.contains(row), "no row {row}: {report}");
    }
    assert!(
        report.lines().any(|l| l.starts_with("| §2 | ")
            && l.contains("L = 10 cm")
            && l.contains("L = 40 cm")),
        "{report}"
    );
    // Every claim that fails (at 8 cycles, several) has its diagnosis, with a conclusion.
    let failing: Vec<String> = report
        .lines()
        .filter(|l| l.ends_with("| **no** |"))
        .map(|l| {
            let cells: Vec<&str> = l.split(" | ").collect();
            format!(
                "### Fig. {}: {}",
                cells[0].trim_start_matches("| "),
                cells[1]
            )
        })
        .collect();
    assert!(!failing.is_empty());
    let headings: Vec<&str> = report
        .lines()
        .filter(|l| l.starts_with("### Fig. "))
        .collect();
    assert_eq!(headings.len(), failing.len(), "{report}");
    for (h, f) in headings.iter().zip(&failing) {
        assert_eq!(*h, f.replace("\\|", "|"));
    }
    assert_eq!(
        report.matches("**Conclusion.**").count(),
        failing.len(),
        "{report}"
    );
    // ⟨v_low⟩'s row, when it fails, is judged at n = 10 by the rule, with the guards there.
    if failing.iter().any(|f| f.contains("P_low ∝ C_low")) {
        assert!(report.contains("- θ_ΔI_low at n = 10: "), "{report}");
    }
    // The evaporated disks' row, when it fails, has its own diagnosis: the arrival speed for
    // each v0 of the scan, and a conclusion that names what the measurement cannot separate.
    if failing
        .iter()
        .any(|f| f.contains("The evaporated particles"))
    {
        assert!(
            report.contains(
                "the median arrival speed at the piston at n = 10 from V = 1 to 3 m/s for each v0"
            ) && report
                .contains("Not established as a disagreement. The arrival speed grows with V"),
            "{report}"
        );
    }
    let figures: Vec<&str> = report
        .lines()
        .filter_map(|l| l.strip_prefix("![").and_then(|l| l.split("](").nth(1)))
        .map(|l| l.trim_end_matches(')'))
        .collect();
    assert_eq!(figures.len(), 21, "{report}");
    for f in &figures {
        let png = std::fs::read(dir.join(f)).unwrap();
        assert_eq!(&png[1..4], b"PNG", "{f}");
    }
    for name in [
        "velocity-law",
        "constant-r",
        "gap",
        "profiles",
        "box-width",
        "guard-check",
        "seeds",
        "v0-scan",
        "tc-guard",
        "cluster-guard",
        "other-r",
    ] {
        let file = dir.join("sweeps").join(format!("{name}.toml"));
        let out = vibrobox()
            .args(["sweep", "--dry-run"])
            .arg(&file)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success() && !text.contains("to run"),
            "{name}: {text}"
        );
    }
    // The results stand without their recordings (a repository keeps results, not
    // recordings): with every recording deleted, the second run reruns only the three points
    // whose snapshots Fig. 4 reads, and reports the same.
    let mut recordings = Vec::new();
    let mut stack = vec![dir.join("sweeps")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().is_some_and(|n| n == "recording.mcap") {
                recordings.push(p);
            }
        }
    }
    assert!(recordings.len() > 100, "{}", recordings.len());
    for r in &recordings {
        std::fs::remove_file(r).unwrap();
    }
    let second = run();
    let mut back: Vec<String> = recordings
        .iter()
        .filter(|r| r.exists())
        .map(|r| {
            r.parent()
                .unwrap()
                .file_name()
                .unwrap()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    back.sort();
    assert_eq!(
        back,
        [
            "p007-layers1.0-velocity2.0",
            "p022-layers5.0-velocity2.0",
            "p027-layers10.0-velocity2.0"
        ]
    );
    // Same claims, same measured values (the wall time in the first line differs).
    let claims = |s: &str| s.lines().skip(1).map(String::from).collect::<Vec<_>>();
    assert_eq!(claims(&first), claims(&second));
    std::fs::remove_dir_all(&dir).ok();
}
