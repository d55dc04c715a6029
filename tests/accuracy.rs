//! `vibrobox accuracy --quick` and `vibrobox export lammps` as a user runs them: the report is
//! written with its figures, and what it measured agrees with known facts:
//!
//! - the soft-sphere DEM (LAMMPS, Hookean contacts of the same constant r) extrapolated to
//!   the rigid limit agrees with the event-driven reference on P_lid, C_up and T within 3 of
//!   its standard errors plus 2% (both model the same hard-disk scene; the quick run's
//!   errors are 1–2% per quantity);
//! - a stiffer DEM contact overlaps less: the largest overlap scales as k_n^(−1/2) at fixed
//!   impact speed (δ_max = v·√(m_eff/k)), so 1e4 → 1e5 N/m must shrink it by more than 2;
//! - constant r with no guard collapses at r = 0.5 for every n (McNamara & Young 1992: a
//!   dense inelastic gas collapses readily at small r);
//! - the old TC guard (t_c = 1e-5 s) biases r(v)'s P_lid upward, consistently with the full
//!   protocol's +1.1 % (four standard errors of 6400-cycle runs, `docs/accuracy.md`); the
//!   quick run's error (about 1 %) resolves that only at one to two standard errors.
//!
//! Without `lmp` the DEM series is skipped with a note (and under CI, `CI=true`, this fails).

use std::path::Path;
use std::process::Command;

fn vibrobox() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vibrobox"))
}

fn have_lmp() -> bool {
    let ok = Command::new("lmp")
        .arg("-h")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true but LAMMPS (lmp) is not installed: .ci/run installs Debian's lammps"
        );
        eprintln!("lmp not found: the DEM checks are skipped");
    }
    ok
}

/// The value of a "± " cell: (value, error).
fn cell(s: &str) -> (f64, f64) {
    let mut it = s.split('±').map(|x| x.trim().parse::<f64>().unwrap());
    (it.next().unwrap(), it.next().unwrap())
}

/// The cells of a Markdown table row.
fn cells(line: &str) -> Vec<&str> {
    line.trim_matches('|').split('|').map(str::trim).collect()
}

/// The first row of a Markdown table whose first cells start with `prefix`.
fn row<'a>(md: &'a str, prefix: &str) -> Vec<&'a str> {
    cells(
        md.lines()
            .find(|l| l.starts_with(prefix))
            .unwrap_or_else(|| panic!("no row {prefix:?}")),
    )
}

/// Run `cmd`; it must succeed (its stderr is the failure message).
fn run_ok(cmd: &mut Command) -> std::process::Output {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

#[test]
fn quick_accuracy_report_agrees_with_known_facts() {
    let dem = have_lmp();
    let dir = tempdir("accuracy-quick");
    run_ok(
        vibrobox()
            .args(["accuracy", "--quick", "--quiet", "--out"])
            .arg(&dir),
    );
    let md = std::fs::read_to_string(dir.join("ACCURACY.md")).unwrap();
    for stem in ["cost-plid", "cost-t", "guard-speed", "guard-tc", "collapse"] {
        let png = dir.join("figures").join(format!("{stem}.png"));
        assert!(
            std::fs::metadata(&png).is_ok_and(|m| m.len() > 5000),
            "{png:?}"
        );
    }
    // Collapse at r = 0.5 for every n: a stall time in each cell of the r = 0.5 column.
    for n in ["1", "2", "5", "12"] {
        let r = row(&md, &format!("| {n} |"));
        assert!(
            r[1].parse::<f64>().is_ok(),
            "n = {n}: r = 0.5 did not stall: {r:?}"
        );
    }
    // The old TC guard's bias on r(v): P_lid above the unguarded run, within two errors of the
    // full protocol's +1.1 % (docs/accuracy.md; the quick run's ±1 % cannot show the bias at
    // more than one or two errors, so the test asks for consistency and the sign). The r(v)
    // table comes after the constant-r one, whose rows start alike.
    let tc = cells(
        md.lines()
            .rfind(|l| l.starts_with("| TC | 1e-5 s |"))
            .expect("the r(v) TC row"),
    );
    let (e, s) = cell(tc[4]);
    assert!(
        e > 0.0 && (e - 0.011).abs() < 2.0 * s && s < 0.02,
        "P_lid bias of t_c = 1e-5 s with r(v): {e} ± {s}, the full protocol's +0.011"
    );
    // Issue 29, item 5: the speed rule's series where it acts (n = 0.5, V = 1 m/s in --quick).
    // Episodes are runs of bounces, so fewer than the bounces, and at least one longer than
    // one bounce (a disk carried by the piston); a guard that altered no impact (λ = 1e-4,
    // seed 1, 100 cycles: none) leaves the run the reference's bit for bit.
    let dilute = md
        .split("## The speed rule where it acts")
        .nth(1)
        .expect("the dilute series' section");
    let r = row(dilute, "| 1 | 1e-4 |");
    let (bounces, episodes): (f64, f64) = (r[7].parse().unwrap(), cell(r[8]).0);
    let longest: u64 = r[9].parse().unwrap();
    assert!(
        episodes > 0.0 && episodes < bounces && longest >= 2,
        "{r:?}"
    );
    if r[2] == "0.0e0" {
        assert!(r[3..7].iter().all(|c| c.starts_with("+0.00e0")), "{r:?}");
    }
    if !dem {
        assert!(md.contains("Skipped: `lmp` was not found"));
        return;
    }
    // Without the line, one of the two stiffest DEM runs failed: show their rows (the table
    // says why, from LAMMPS's log).
    let rigid = md
        .lines()
        .find(|l| l.starts_with("**Rigid limit.**"))
        .unwrap_or_else(|| {
            let rows: Vec<&str> = md.lines().filter(|l| l.starts_with("| 2 | 1e")).collect();
            panic!(
                "no rigid-limit line; the DEM rows at V = 2 m/s:\n{}",
                rows.join("\n")
            )
        });
    for q in ["P_lid", "C_up", "T"] {
        let after = rigid.split(&format!(" {q} ")).nth(1).unwrap();
        let (v, s) = cell(after.split(',').next().unwrap().trim_end_matches('.'));
        assert!(
            v.abs() < 0.02 + 3.0 * s,
            "DEM rigid limit of {q}: {v:+} ± {s} relative ({rigid})"
        );
    }
    let soft = row(&md, "| 2 | 1e4 | 25 |");
    let stiff = row(&md, "| 2 | 1e5 | 25 |");
    let ov = |r: &[&str]| r[8].parse::<f64>().unwrap();
    assert!(ov(&soft) > 2.0 * ov(&stiff), "{soft:?} {stiff:?}");
}

#[test]
fn export_lammps_writes_a_runnable_input_or_refuses_with_the_field() {
    let dir = tempdir("export-lammps");
    // r(v) has no Hookean counterpart: refused, saying which law to use.
    let out = vibrobox()
        .args(["export", "lammps", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("restitution.law = \"constant\""), "{err}");
    if !have_lmp() {
        return;
    }
    let out = run_ok(
        vibrobox()
            .arg("export")
            .args([
                "lammps",
                "--run-lammps",
                "--set",
                "restitution.law=constant",
                "--set",
                "restitution.r=0.9",
                "--set",
                "particles.layers=1",
                "--cycles",
                "2",
                "--skip-cycles",
                "1",
                "--stiffness",
                "1e4",
                "--out",
            ])
            .arg(&dir),
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let json: serde_json::Value = serde_json::from_str(&text[text.find('{').unwrap()..]).unwrap();
    assert_eq!(json["cycles"].as_u64(), Some(1));
    assert!(json["pressure_lid"].as_f64().unwrap() > 0.0);
    assert!(Path::new(&dir).join("cycles.txt").exists());
}

/// The Hertzian export (issue 29, item 2: an independent model of r(v)'s slow impacts): the
/// damping it writes gives, in LAMMPS itself, a head-on disk pair and a disk on the lid the
/// restitution r0 = 0.95 at v0 = 0.3 m/s, and at 0.03 and 1 m/s the restitution of the
/// contact's equation of motion as vibrobox integrates it ([`lammps::hertz_impact`]), to
/// 5·10⁻⁴ (LAMMPS's velocity Verlet at 100 or more steps a contact). A Hertzian export of a
/// constant-r scene is refused with the law to use.
#[test]
fn the_hertzian_export_gives_r0_at_v0_in_lammps() {
    use vibrobox::study::accuracy::lammps;
    let dir = tempdir("export-hertz");
    let out = vibrobox()
        .args([
            "export",
            "lammps",
            "--contact",
            "hertz",
            "--set",
            "restitution.law=constant",
            "--set",
            "restitution.r=0.9",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("restitution.law = \"velocity\""), "{err}");
    let scene = vibrobox::Scene::default();
    let s = lammps::DemSettings {
        contact: lammps::Contact::Hertz,
        stiffness: 1e9,
        steps_per_contact: 25.0,
    };
    let ex = lammps::export(&scene, s).unwrap();
    if !have_lmp() {
        return;
    }
    let (d, m) = (scene.diameter, scene.mass);
    for (wall, eta, r_eff, m_eff) in [
        (false, ex.gamma_disk, 0.25 * d, 0.5 * m),
        (true, ex.gamma_wall, 0.5 * d, m),
    ] {
        for v in [0.03, 0.3, 1.0] {
            let want = lammps::hertz_impact(1e9, r_eff, m_eff, eta, v).0;
            if v == 0.3 {
                assert!((want - 0.95).abs() < 1e-9, "{want}");
            }
            let (t_c, dt) = (lammps::hertz_impact(1e9, r_eff, m_eff, eta, v).1, 2e-7);
            assert!(t_c / dt > 100.0);
            let steps = ((2e-4 / v + 3.0 * t_c) / dt).ceil() as u64;
            let model =
                format!("hertz 1e9 {eta:e} tangential linear_nohistory 0 0 damping viscoelastic");
            // Disks 0.1 mm apart (or 0.1 mm from the lid), closing at v.
            let setup = if wall {
                format!(
                    "create_atoms 1 single 0.01 0.0089 0\nset type 1 diameter {d:e}\nset type 1 mass {m:e}\nvelocity all set 0 {v:e} 0\npair_style granular\npair_coeff * * {model}\nregion lid plane 0 0.01 0 0 -1 0 side in\nfix lid all wall/gran/region granular {model} region lid\nvariable out equal -vy[1]/{v:e}\n"
                )
            } else {
                format!(
                    "create_atoms 1 single 0.008 0.01 0\ncreate_atoms 1 single {:e} 0.01 0\nset type 1 diameter {d:e}\nset type 1 mass {m:e}\nvelocity all set 0 0 0\ngroup a id 1\ngroup b id 2\nvelocity a set {:e} 0 0\nvelocity b set {:e} 0 0\npair_style granular\npair_coeff * * {model}\nvariable out equal (vx[2]-vx[1])/{v:e}\n",
                    0.008 + d + 1e-4,
                    0.5 * v,
                    -0.5 * v
                )
            };
            let input = format!(
                "units si\ndimension 2\natom_style sphere\natom_modify map array\nboundary p f p\ncomm_modify vel yes\nregion box block 0 0.02 0 0.02 -0.002 0.002\ncreate_box 1 box\n{setup}neighbor 5e-4 bin\ntimestep {dt:e}\nfix integrate all nve/sphere disc\nfix flat all enforce2d\nthermo_style custom step v_out\nthermo_modify format float %.12f\nthermo {steps}\nrun {steps}\n"
            );
            let file = dir.join(format!("in.{wall}.{v}"));
            std::fs::write(&file, input).unwrap();
            let log = dir.join(format!("log.{wall}.{v}"));
            let status = Command::new("lmp")
                .arg("-in")
                .arg(&file)
                .arg("-log")
                .arg(&log)
                .args(["-screen", "none"])
                .env("OMP_NUM_THREADS", "1")
                .status()
                .unwrap();
            assert!(status.success());
            let text = std::fs::read_to_string(&log).unwrap();
            let got: f64 = text
                .lines()
                .skip_while(|l| !l.trim_start().starts_with("Step"))
                .nth(2)
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|x| x.parse().ok())
                .unwrap_or_else(|| panic!("no rebound in {text}"));
            assert!(
                (got - want).abs() < 5e-4,
                "wall {wall}, v = {v}: LAMMPS e = {got}, the contact's equation {want}"
            );
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

fn tempdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("vibrobox-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
