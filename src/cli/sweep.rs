//! `vibrobox sweep`: the command-line edge of [`vibrobox::study::sweep`].

use super::common::*;
use anyhow::Result;
use clap::Args;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Instant;
use vibrobox::study::sweep::{self, RunOptions, Sweep};

#[derive(Args)]
pub struct SweepArgs {
    /// Sweep file (TOML): base scene, grid over scene keys, cycles, output folder.
    pub file: PathBuf,
    /// Run only every M-th point, starting at the K-th (1 ≤ K ≤ M), e.g. --shard 2/4.
    #[arg(long, value_name = "K/M")]
    pub shard: Option<String>,
    /// Only gather the points' results into results.csv and results.json (run nothing).
    #[arg(long, conflicts_with = "shard")]
    pub collect: bool,
    /// List the points and whether each is complete; run nothing.
    #[arg(long, conflicts_with_all = ["collect"])]
    pub dry_run: bool,
    /// Points run at once (default: the machine's cores).
    #[arg(long, short)]
    pub jobs: Option<usize>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn sweep_cmd(args: SweepArgs) -> Result<()> {
    let sweep = Sweep::load(&args.file)?;
    let shard = args.shard.as_deref().map(sweep::parse_shard).transpose()?;
    if args.collect {
        let t = sweep::collect(&sweep)?;
        println!(
            "{} points → {} and {}",
            t.rows.len(),
            sweep.out.join("results.csv").display(),
            sweep.out.join("results.json").display()
        );
        return Ok(());
    }
    let mine = sweep::shard_points(&sweep, shard);
    if args.dry_run {
        for p in &mine {
            let state = if sweep::completed(&sweep, p).is_some() {
                "complete"
            } else {
                "to run"
            };
            println!(
                "{:<40} N = {:<6} {:>8.1} cycles  {state}",
                p.name,
                p.scene.count,
                p.scene.duration * p.scene.drive().map_or(0.0, |d| d.frequency)
            );
        }
        println!(
            "{} of {} points in this shard",
            mine.len(),
            sweep.points.len()
        );
        return Ok(());
    }
    let stop = stop_flag();
    let opts = RunOptions {
        jobs: jobs(args.jobs),
        shard,
        stop,
    };
    let start = Instant::now();
    let report = sweep::run(&sweep, &opts, progress_bar("sweep".into(), args.quiet));
    if !args.quiet && std::io::stderr().is_terminal() {
        eprintln!();
    }
    println!(
        "{} points run, {} already complete, {} failed, {} interrupted, in {:.1} s",
        report.ran.len(),
        report.skipped.len(),
        report.failed.len(),
        report.interrupted.len(),
        start.elapsed().as_secs_f64()
    );
    for (name, why) in &report.failed {
        eprintln!("error: point {name}: {why}");
    }
    match &report.table {
        Some(t) => println!(
            "table of {} points → {}",
            t.rows.len(),
            sweep.out.join("results.csv").display()
        ),
        None if shard.is_some() && report.failed.is_empty() && report.interrupted.is_empty() => {
            println!(
            "shard done; when every shard is, gather the table with: vibrobox sweep {} --collect",
            args.file.display()
        )
        }
        None => {}
    }
    if !report.failed.is_empty() {
        anyhow::bail!("{} points failed", report.failed.len());
    }
    if !report.interrupted.is_empty() || stop.load(Ordering::Relaxed) {
        anyhow::bail!(
            "interrupted: {} points stopped in flight; run the same command again to resume",
            report.interrupted.len()
        );
    }
    Ok(())
}
