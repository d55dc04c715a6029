//! `vibrobox view …` and `vibrobox simulate --rerun` hand over to `vibrobox-view` with the
//! right arguments (checked with a stand-in tool that writes its arguments to a file), and say
//! how to build the tool when it is missing.

#![cfg(unix)]

use std::os::unix::fs::PermissionsExt;
use std::process::Command;

fn vibrobox() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vibrobox"))
}

fn stand_in(dir: &std::path::Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let log = dir.join("args.txt");
    let tool = dir.join("vibrobox-view");
    std::fs::write(
        &tool,
        format!(
            "#!/bin/sh\nfor a in \"$@\"; do echo \"$a\"; done > '{}'\nexit 7\n",
            log.display()
        ),
    )
    .unwrap();
    std::fs::set_permissions(&tool, std::fs::Permissions::from_mode(0o755)).unwrap();
    (tool, log)
}

#[test]
fn view_and_simulate_rerun_hand_over_their_arguments() {
    let dir = std::env::temp_dir().join(format!("vibrobox-handover-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (tool, log) = stand_in(&dir);

    // `view` passes everything through, and the tool's exit code is the command's.
    let out = vibrobox()
        .env("VIBROBOX_VIEW", &tool)
        .args([
            "view",
            "rec.mcap",
            "--from",
            "0.5",
            "--save",
            "out.rrd",
            "--no-collisions",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(7));
    let args = std::fs::read_to_string(&log).unwrap();
    assert_eq!(
        args,
        "rec.mcap\n--from\n0.5\n--save\nout.rrd\n--no-collisions\n"
    );

    // `simulate --rerun OUT.rrd`: the same scene, overrides, length and recording, live.
    let out = vibrobox()
        .env("VIBROBOX_VIEW", &tool)
        .args([
            "simulate",
            "--set",
            "drive.velocity=2.5",
            "--cycles",
            "3",
            "--seed",
            "4",
            "--out",
            "run.mcap",
            "--rerun",
            "live.rrd",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(7));
    let args = std::fs::read_to_string(&log).unwrap();
    // Three cycles are shorter than the default transient: the run skips half of them, as
    // `simulate --cycles 3` does, and says so to the viewer.
    assert_eq!(
        args,
        "live\n--set\ndrive.velocity=2.5\n--cycles\n3\n--skip-cycles\n1.5\n--seed\n4\n--mcap\nrun.mcap\n--save\nlive.rrd\n"
    );
    // `--rerun` alone spawns a viewer; `--record none` records nothing.
    let out = vibrobox()
        .env("VIBROBOX_VIEW", &tool)
        .args(["simulate", "--record", "none", "--rerun"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(7));
    assert_eq!(std::fs::read_to_string(&log).unwrap(), "live\n--spawn\n");

    // A bad target and a bad scene are refused before the hand-over.
    let out = vibrobox()
        .env("VIBROBOX_VIEW", &tool)
        .args(["simulate", "--rerun", "nowhere"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--rerun: expected `spawn`"));
    let out = vibrobox()
        .env("VIBROBOX_VIEW", &tool)
        .args(["simulate", "--set", "particles.diameter=-1", "--rerun"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("particles.diameter"));

    // Missing tool: the error says how to build it.
    let out = vibrobox()
        .env("VIBROBOX_VIEW", dir.join("absent"))
        .args(["view", "rec.mcap"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    // The checkout's manifest as an absolute path: the command works from any folder (here
    // a temporary one).
    let manifest = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/view/Cargo.toml");
    assert!(
        err.contains(&format!(
            "cargo build --release --manifest-path {}",
            manifest.display()
        )),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
