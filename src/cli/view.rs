//! `vibrobox view …` and `vibrobox simulate --rerun`: hand over to `vibrobox-view`, the Rerun
//! viewer tool (`tools/view`). The core binary never links the Rerun SDK, so it stays fast to
//! build; the tool is built on its own with
//! `cargo build --release --manifest-path tools/view/Cargo.toml`.

use anyhow::{bail, Result};
use std::ffi::OsString;
use std::path::PathBuf;

const TOOL: &str = "vibrobox-view";

/// Where `vibrobox-view` is: `$VIBROBOX_VIEW`, beside this executable (a shared
/// `CARGO_TARGET_DIR`, or both installed), on `PATH`, or in `tools/view/target/{release,debug}`
/// under the current folder (a checkout built with the default target folders).
pub fn find_tool() -> Option<PathBuf> {
    let exe = format!("{TOOL}{}", std::env::consts::EXE_SUFFIX);
    if let Some(p) = std::env::var_os("VIBROBOX_VIEW").map(PathBuf::from) {
        return p.is_file().then_some(p);
    }
    let mut candidates: Vec<PathBuf> = Vec::new();
    let here = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(PathBuf::from));
    if let Some(dir) = &here {
        candidates.push(dir.join(&exe));
    }
    if let Some(path) = std::env::var_os("PATH") {
        candidates.extend(std::env::split_paths(&path).map(|d| d.join(&exe)));
    }
    // A checkout built with the default target folders: target/release/vibrobox beside
    // tools/view/target/release/vibrobox-view.
    for profile in ["release", "debug"] {
        if let Some(dir) = &here {
            candidates.push(dir.join("../../tools/view/target").join(profile).join(&exe));
        }
        candidates.push(PathBuf::from("tools/view/target").join(profile).join(&exe));
    }
    candidates.into_iter().find(|p| p.is_file())
}

/// What `vibrobox view --help` prints when `vibrobox-view` is not built (when it is, the
/// tool prints its own help).
pub const HELP: &str = "\
Stream a recording (or, with `live`, a run as it goes) to the Rerun viewer.

`vibrobox view` hands over to `vibrobox-view` (tools/view), which is not built:
  cargo build --release --manifest-path tools/view/Cargo.toml
(it compiles the Rerun SDK: 15–20 minutes on two cores), then put it on PATH, beside
vibrobox, or name it in VIBROBOX_VIEW. Its help is then `vibrobox view --help`.

Usage:
  vibrobox view REC.mcap [REC-part2.mcap ...] [--spawn | --connect [URL] | --save OUT.rrd]
                [--from T] [--to T] [--fps F] [--no-collisions] [--ke-range LOW:HIGH]
  vibrobox view live [SCENE.toml] [--set KEY=VALUE]... [--cycles N | --time T] [--seed S]
                [--mcap FILE.mcap] [--spawn | --connect [URL] | --save OUT.rrd]
  vibrobox simulate --rerun [spawn | OUT.rrd | URL]   (a live run, the same scene arguments)

See docs/viewing.md and tools/view/README.md.
";

/// The viewer's manifest in the checkout this binary was built from, as an absolute path (the
/// build command then works from any folder); the relative path when that checkout is gone.
fn view_manifest() -> String {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/view/Cargo.toml");
    if p.is_file() {
        p.display().to_string()
    } else {
        "tools/view/Cargo.toml".into()
    }
}

/// True when the arguments ask for help (`-h`, `--help`, `help`).
pub fn wants_help(args: &[OsString]) -> bool {
    args.iter()
        .any(|a| a == "--help" || a == "-h" || (a == "help" && args.len() == 1))
}

/// Run `vibrobox-view` with these arguments, in place of this process where the platform allows
/// (so Ctrl-C and exit codes are the tool's own).
pub fn hand_over(args: Vec<OsString>) -> Result<()> {
    hand_over_to(find_tool(), args)
}

/// [`hand_over`] to `tool`; without it, help is still printed (status 0), anything else fails
/// with how to build the tool.
pub fn hand_over_to(tool: Option<PathBuf>, args: Vec<OsString>) -> Result<()> {
    let Some(tool) = tool else {
        if wants_help(&args) {
            print!(
                "{}",
                HELP.replace("tools/view/Cargo.toml", &view_manifest())
            );
            return Ok(());
        }
        bail!(
            "{TOOL} is not built. Build it once with\n  cargo build --release --manifest-path {}\n\
             (it compiles the Rerun SDK: 15–20 minutes on two cores), then put it on PATH, beside \
             vibrobox, or name it in VIBROBOX_VIEW",
            view_manifest()
        );
    };
    let mut cmd = std::process::Command::new(&tool);
    cmd.args(&args);
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        let e = cmd.exec();
        bail!("cannot run {}: {e}", tool.display());
    }
    #[cfg(not(unix))]
    {
        let status = cmd
            .status()
            .map_err(|e| anyhow::anyhow!(e).context(format!("cannot run {}", tool.display())))?;
        std::process::exit(status.code().unwrap_or(1));
    }
}

/// `simulate --rerun TARGET`: `spawn` (a new viewer), a path ending in `.rrd` (save), or a
/// `rerun+http://…` URL (a running viewer). Returns `vibrobox-view live`'s target arguments.
pub fn target_args(target: &str) -> Result<Vec<OsString>> {
    let t = target.trim();
    if t.is_empty() || t == "spawn" {
        Ok(vec!["--spawn".into()])
    } else if t.starts_with("rerun+http://")
        || t.starts_with("rerun+https://")
        || t.starts_with("rerun://")
    {
        Ok(vec!["--connect".into(), t.into()])
    } else if t.ends_with(".rrd") {
        Ok(vec!["--save".into(), t.into()])
    } else {
        bail!(
            "--rerun: expected `spawn`, a file name ending in .rrd, or a viewer URL such as rerun+http://127.0.0.1:9876/proxy, found {t:?}"
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn help_works_without_the_tool_and_anything_else_says_how_to_build_it() {
        for args in [
            vec!["--help"],
            vec!["-h"],
            vec!["help"],
            vec!["REC.mcap", "--help"],
        ] {
            let args: Vec<OsString> = args.into_iter().map(OsString::from).collect();
            assert!(wants_help(&args), "{args:?}");
            assert!(hand_over_to(None, args).is_ok());
        }
        for args in [vec![], vec!["REC.mcap"], vec!["live", "--cycles", "2"]] {
            let args: Vec<OsString> = args.into_iter().map(OsString::from).collect();
            assert!(!wants_help(&args), "{args:?}");
            let e = hand_over_to(None, args).unwrap_err().to_string();
            assert!(e.contains("vibrobox-view is not built"), "{e}");
            assert!(
                e.contains("--manifest-path ") && e.contains("tools/view/Cargo.toml"),
                "{e}"
            );
        }
        assert!(HELP.contains("--manifest-path tools/view/Cargo.toml"));
        assert!(HELP.contains("vibrobox view REC.mcap"));
    }
}
