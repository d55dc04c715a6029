//! `vibrobox reproduce`: the paper's protocol, claims and figures, from recordings
//! ([`vibrobox::study::reproduce`]).

use super::common::*;
use anyhow::Result;
use clap::Args;
use std::io::IsTerminal;
use std::path::PathBuf;
use vibrobox::study::sweep::Progress;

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
    use vibrobox::study::reproduce::{self, Options, Protocol};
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
