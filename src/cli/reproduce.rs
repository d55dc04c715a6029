//! `vibrobox reproduce`: the paper's protocol, claims and figures, from recordings
//! ([`vibrobox::study::reproduce`]).

use super::common::*;
use anyhow::Result;
use clap::Args;
use std::io::IsTerminal;
use std::path::PathBuf;
use vibrobox::study::reproduce::Protocol;
use vibrobox::study::slurm::{self, Plan, Submission};
use vibrobox::study::sweep::{self, Progress};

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
    /// Run on a Slurm cluster: every sweep's missing points packed into --tasks balanced tasks
    /// of one job array, then a dependent job that runs this command to write the report.
    #[arg(long)]
    pub slurm: bool,
    /// An option for sbatch, passed through into the job scripts (repeatable), e.g.
    /// --sbatch=--partition=long --sbatch=--time=12:00:00.
    #[arg(
        long,
        value_name = "ARG",
        requires = "slurm",
        allow_hyphen_values = true
    )]
    pub sbatch: Vec<String>,
    /// Array tasks to pack the points into (default 16, at most one per point).
    #[arg(long, value_name = "M", requires = "slurm")]
    pub tasks: Option<usize>,
    /// Block until the report job ends, report the measured task times, and exit with its
    /// status.
    #[arg(long, requires = "slurm", conflicts_with = "dry_run")]
    pub wait: bool,
    /// With --slurm: print the job scripts and the packing; write and submit nothing.
    #[arg(long, requires = "slurm")]
    pub dry_run: bool,
}

pub fn reproduce_cmd(args: ReproduceArgs) -> Result<()> {
    use vibrobox::study::reproduce::{self, Options};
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
    if args.slurm {
        return reproduce_slurm(&args, &protocol, &out);
    }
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
        stop,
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

/// `reproduce --slurm`: the protocol's six sweeps packed into one job array; the dependent job
/// runs `vibrobox reproduce` with the same protocol and folder, which finds every point
/// complete and writes the report.
fn reproduce_slurm(args: &ReproduceArgs, protocol: &Protocol, out: &std::path::Path) -> Result<()> {
    slurm::check_sbatch_args(&args.sbatch)?;
    let tasks = args.tasks.unwrap_or(16);
    if tasks == 0 {
        anyhow::bail!("--tasks: expected an integer ≥ 1, found 0");
    }
    let out =
        std::path::absolute(out).map_err(|e| anyhow::anyhow!("--out {}: {e}", out.display()))?;
    let sweeps = vibrobox::study::reproduce::sweeps(protocol, &out, !args.dry_run)?;
    let dir = out.join("slurm");
    let n = slurm::next_submission(&dir);
    if !args.dry_run {
        slurm::check_idle(&dir, n)?;
    }
    let plan = Plan::new(&sweeps, tasks, n)?;
    let mut collect = vec!["reproduce".to_string()];
    if args.quick {
        collect.push("--quick".into());
    }
    if let Some(c) = args.cycles {
        collect.extend(["--cycles".into(), c.to_string()]);
    }
    collect.extend(["--out".into(), out.display().to_string(), "--quiet".into()]);
    let sub = Submission {
        dir,
        plan,
        name: format!("vibrobox-reproduce-{}", protocol.name),
        sbatch: args.sbatch.clone(),
        exe: super::sweep::this_exe()?,
        collect,
    };
    let report = out.join("REPRODUCTION.md");
    super::sweep::submit(
        &sub,
        args.dry_run,
        args.wait,
        &format!("the report is {}", report.display()),
        &|| {
            report.exists()
                && sweeps
                    .iter()
                    .all(|s| s.points.iter().all(|p| sweep::completed(s, p).is_some()))
        },
    )
}
