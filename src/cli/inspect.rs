//! `vibrobox inspect`: describe and check a recording.

use super::common::*;
use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;
use vibrobox::record::{self, Reader, RecordMode, Replay};

#[derive(Args)]
pub(crate) struct InspectArgs {
    /// The recording (.mcap).
    pub(crate) file: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    pub(crate) json: bool,
    /// Cores to check on (default: all): the file is split at its keyframes.
    #[arg(long, short = 'j', value_name = "J")]
    pub(crate) jobs: Option<usize>,
}

#[derive(Serialize)]
pub(crate) struct InspectJson {
    pub(crate) file: PathBuf,
    pub(crate) bytes: u64,
    pub(crate) program_version: String,
    pub(crate) git_revision: String,
    pub(crate) record: RecordMode,
    pub(crate) seed: u64,
    pub(crate) scene_toml: String,
    pub(crate) replay: Replay,
    pub(crate) kinds: vibrobox::record::source::Tally,
    pub(crate) bytes_per_collision: f64,
    pub(crate) read_seconds: f64,
    /// Past the first damage: every damaged part and what is intact after it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) survey: Option<record::reader::Survey>,
    pub(crate) ok: bool,
}

pub(crate) fn inspect(args: InspectArgs) -> Result<()> {
    let reader = Reader::open(&args.file)?;
    let scene = reader
        .info
        .scene()
        .with_context(|| format!("{}: recorded scene", args.file.display()))?;
    let bytes = reader.size();
    let info = reader.info.clone();
    let start = Instant::now();
    drop(reader);
    let (r, kinds) = record::source::check_on(&args.file, super::common::jobs(args.jobs))?;
    let read_seconds = start.elapsed().as_secs_f64();
    let ok = r.damage.is_none() && r.mismatches.is_empty() && r.complete;
    // A replay stops at the first damage; the survey reads on, past every damaged part.
    let survey = match r.damage {
        Some(_) => Some(record::reader::survey(&args.file)?),
        None => None,
    };
    let info = &info;
    if args.json {
        let out = InspectJson {
            file: args.file.clone(),
            bytes,
            program_version: info.program_version.clone(),
            git_revision: info.git_revision.clone(),
            record: info.record,
            seed: info.seed,
            scene_toml: info.scene_toml.clone(),
            bytes_per_collision: bytes as f64 / r.collisions.max(1) as f64,
            replay: r.clone(),
            kinds,
            read_seconds,
            survey,
            ok,
        };
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{}: vibrobox recording, format {} (vibrobox {}, git {})",
            args.file.display(),
            info.format_version,
            info.program_version,
            info.git_revision
        );
        println!("{}", describe(&scene));
        println!(
            "record: {}; {} bytes; simulated time {:.6} – {:.6} s",
            match info.record {
                vibrobox::record::RecordMode::All => "all",
                vibrobox::record::RecordMode::Snapshots => "snapshots",
            },
            bytes,
            r.start,
            r.end
        );
        println!(
            "channels: /run 1, /collisions {} messages, /snapshots {}, /stats {}",
            r.collision_messages, r.snapshots, r.stats
        );
        if info.record == RecordMode::All {
            println!(
                "collisions: {} (disk–disk {}, disk–lid {}, disk–piston {}; guarded {}); {:.2} bytes per collision on disk (whole file)",
                r.collisions,
                kinds.disk_disk,
                kinds.disk_lid,
                kinds.disk_piston,
                kinds.guarded,
                bytes as f64 / r.collisions.max(1) as f64
            );
            println!(
                "read and rebuilt in {:.3} s ({:.1} M collisions/s)",
                read_seconds,
                r.collisions as f64 / read_seconds.max(1e-9) / 1e6
            );
        } else {
            println!("collisions: not recorded (snapshots only); read in {read_seconds:.3} s");
        }
        if info.record == RecordMode::All {
            println!(
                "check: {} snapshots rebuilt from their predecessor, {} differ",
                r.verified,
                r.mismatches.len()
            );
        }
        match (&r.damage, &survey) {
            (Some(_), Some(sv)) => {
                println!(
                    "DAMAGED in {} place{}:",
                    sv.damaged.len(),
                    if sv.damaged.len() == 1 { "" } else { "s" }
                );
                for d in &sv.damaged {
                    println!("  {d}");
                }
                println!(
                    "  intact before the first: {} collisions and {} snapshots, the last at t = {:.6} s (replayed and checked above)",
                    r.collisions, r.snapshots, r.end
                );
                if sv.collisions_after + sv.snapshots_after > 0 {
                    println!(
                        "  intact after it: {} collisions and {} snapshots in t = {:.6} … {:.6} s (read, not replayed: a replay needs every collision)",
                        sv.collisions_after, sv.snapshots_after, sv.after_start, sv.after_end
                    );
                }
            }
            (Some(d), None) => println!("DAMAGED: {d}"),
            (None, _) if !r.complete => {
                println!("INCOMPLETE: the end-of-run snapshot is missing")
            }
            (None, _) if r.mismatches.is_empty() => println!("OK"),
            (None, _) => println!("MISMATCH: snapshots {:?}", r.mismatches),
        }
    }
    if !ok {
        std::process::exit(1);
    }
    Ok(())
}
