//! `vibrobox sweep` and `vibrobox reproduce`: the command-line edge of [`vibrobox::sweep`] and
//! [`vibrobox::reproduce`].

use anyhow::Result;
use clap::Args;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;
use vibrobox::sweep::{self, Progress, RunOptions, Sweep};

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

pub fn jobs(j: Option<usize>) -> usize {
    j.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1)
}

/// Ctrl-C / SIGTERM: stop the points in flight (their partial recordings stay readable).
pub fn stop_flag() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let _ = ctrlc::set_handler(move || s.store(true, Ordering::Relaxed));
    stop
}

/// A one-line progress display for a sweep, on a terminal only.
pub fn progress_bar(label: String, quiet: bool) -> impl Fn(&Progress) + Sync {
    let show = !quiet && std::io::stderr().is_terminal();
    let start = Instant::now();
    move |p: &Progress| {
        if !show {
            return;
        }
        let f = p.fraction();
        let wall = start.elapsed().as_secs_f64();
        let done = p.finished.load(Ordering::Relaxed)
            + p.skipped.load(Ordering::Relaxed)
            + p.failed.load(Ordering::Relaxed);
        let eta = if f > 0.01 {
            format!("{:.0} s left", wall * (1.0 - f) / f)
        } else {
            "—".into()
        };
        let width = 30;
        let filled = ((f * width as f64).round() as usize).min(width);
        eprint!(
            "\r{label} [{}{}] {:5.1}%  {done}/{} points  {:.1} M collisions  {eta}     ",
            "#".repeat(filled),
            " ".repeat(width - filled),
            100.0 * f,
            p.total,
            p.collisions.load(Ordering::Relaxed) as f64 / 1e6,
        );
        let _ = std::io::stderr().flush();
    }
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
        stop: &stop,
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

#[derive(Args)]
pub struct ReproduceArgs {
    /// The reduced protocol (fewer cycles and points; a few minutes on two cores).
    #[arg(long)]
    pub quick: bool,
    /// Output folder: REPRODUCTION.md, figures/, sweeps/ (default: reproduction, or
    /// reproduction-quick with --quick).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Cycles per point instead of the protocol's (6400 full, 60 quick); the phase-resolved
    /// runs keep theirs unless this is smaller.
    #[arg(long)]
    pub cycles: Option<f64>,
    /// Points run at once (default: the machine's cores).
    #[arg(long, short)]
    pub jobs: Option<usize>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn reproduce_cmd(args: ReproduceArgs) -> Result<()> {
    use vibrobox::reproduce::{self, Options, Protocol};
    let mut protocol = if args.quick {
        Protocol::quick()
    } else {
        Protocol::full()
    };
    if let Some(c) = args.cycles {
        if !(c.is_finite() && c >= 4.0) {
            anyhow::bail!("--cycles: expected a number ≥ 4, found {c}");
        }
        protocol.cycles = c;
        protocol.profile_cycles = protocol.profile_cycles.min(c);
    }
    let out = args.out.clone().unwrap_or_else(|| {
        PathBuf::from(if args.quick {
            "reproduction-quick"
        } else {
            "reproduction"
        })
    });
    let stop = stop_flag();
    let mut command = String::from("vibrobox reproduce");
    if args.quick {
        command.push_str(" --quick");
    }
    if let Some(c) = args.cycles {
        command.push_str(&format!(" --cycles {c}"));
    }
    if let Some(o) = &args.out {
        command.push_str(&format!(" --out {}", o.display()));
    }
    let opts = Options {
        protocol,
        out,
        jobs: jobs(args.jobs),
        stop: &stop,
        command,
    };
    let quiet = args.quiet;
    type Bar = Box<dyn Fn(&Progress) + Sync + Send>;
    let bars: std::sync::Mutex<Vec<(String, Bar)>> = std::sync::Mutex::new(Vec::new());
    let watch = |name: &str, p: &Progress| {
        if let Ok(mut b) = bars.lock() {
            if b.last().is_none_or(|(n, _)| n != name) {
                if !b.is_empty() && !quiet && std::io::stderr().is_terminal() {
                    eprintln!();
                }
                b.push((
                    name.to_string(),
                    Box::new(progress_bar(format!("{name:<12}"), quiet)),
                ));
            }
            if let Some((_, f)) = b.last() {
                f(p);
            }
        }
    };
    let outcome = reproduce::run(&opts, &watch)?;
    if !quiet && std::io::stderr().is_terminal() {
        eprintln!();
    }
    let held = outcome
        .claims
        .iter()
        .filter(|c| c.holds == Some(true))
        .count();
    println!(
        "{} runs, {:.3e} collisions, {:.0} s; {held} of {} claims hold → {}",
        outcome.points,
        outcome.collisions as f64,
        outcome.wall_seconds,
        outcome.claims.len(),
        outcome.report.display()
    );
    for c in &outcome.claims {
        let verdict = match c.holds {
            Some(true) => "holds",
            Some(false) => "DOES NOT HOLD",
            None => "not judged",
        };
        println!("  Fig. {:<10} {verdict:<14} {}", c.figure, c.measured);
    }
    Ok(())
}

/// `vibrobox bench --reproduce`: the quick reproduction from scratch, timed.
pub fn bench_reproduce(json: bool) -> Result<()> {
    use vibrobox::reproduce::{self, Options, Protocol};
    let out = std::env::temp_dir().join(format!("vibrobox-bench-reproduce-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let stop = AtomicBool::new(false);
    let opts = Options {
        protocol: Protocol::quick(),
        out: out.clone(),
        jobs: jobs(None),
        stop: &stop,
        command: "vibrobox bench --reproduce".into(),
    };
    let o = reproduce::run(&opts, &|_, _| {})?;
    let _ = std::fs::remove_dir_all(&out);
    if json {
        println!(
            "{}",
            serde_json::json!({
                "workload": "reproduce --quick",
                "runs": o.points,
                "collisions": o.collisions,
                "wall_seconds": o.wall_seconds,
                "simulation_seconds": o.simulation_seconds,
                "workers": opts.jobs,
                "collisions_per_second": o.collisions as f64 / o.wall_seconds,
            })
        );
    } else {
        println!(
            "reproduce --quick: {} runs, {:.3e} collisions in {:.1} s wall on {} workers ({:.2} M collisions/s; {:.1} s of simulation summed over runs)",
            o.points,
            o.collisions as f64,
            o.wall_seconds,
            opts.jobs,
            o.collisions as f64 / o.wall_seconds / 1e6,
            o.simulation_seconds
        );
    }
    Ok(())
}
