//! `vibrobox sweep`: the command-line edge of [`vibrobox::study::sweep`].

use super::common::*;
use anyhow::Result;
use clap::Args;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Instant;
use vibrobox::study::slurm::{self, Plan, Submission, TaskReport};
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
    /// List the points and whether each is complete; run nothing. With --slurm: print the
    /// job scripts and the packing; write and submit nothing.
    #[arg(long, conflicts_with_all = ["collect"])]
    pub dry_run: bool,
    /// Run on a Slurm cluster: the points that are not complete, packed into --tasks balanced
    /// tasks of one job array, then a dependent job that gathers the table (OUT/slurm/).
    #[arg(long, conflicts_with_all = ["shard", "collect"])]
    pub slurm: bool,
    /// An option for sbatch, passed through into the job scripts (repeatable), e.g.
    /// --sbatch=--partition=long --sbatch=--time=4:00:00 --sbatch=--cpus-per-task=4.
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
    /// Block until the collect job ends, report the measured task times, and exit with its
    /// status.
    #[arg(long, requires = "slurm", conflicts_with = "dry_run")]
    pub wait: bool,
    /// Run one task of a Slurm plan (what the job script calls): the plan's points of this
    /// sweep for task --task.
    #[arg(long, value_name = "PLAN.json", requires = "task", conflicts_with_all = ["shard", "collect", "slurm", "dry_run"])]
    pub plan: Option<PathBuf>,
    /// The task of --plan to run (1-based, as SLURM_ARRAY_TASK_ID).
    #[arg(long, value_name = "K", requires = "plan")]
    pub task: Option<usize>,
    /// Points run at once (default: the machine's cores).
    #[arg(long, short)]
    pub jobs: Option<usize>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn sweep_cmd(args: SweepArgs) -> Result<()> {
    if args.slurm {
        return sweep_slurm(&args);
    }
    if let (Some(plan), Some(task)) = (&args.plan, args.task) {
        return sweep_task(&args, plan, task);
    }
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
        Some(t) => {
            println!(
                "table of {} points → {}",
                t.rows.len(),
                sweep.out.join("results.csv").display()
            );
            if sweep.keys.iter().any(|k| k == "seed") {
                println!(
                    "means over the seeds, with the standard error from their spread → {}",
                    sweep.out.join("results_over_seeds.csv").display()
                );
            }
        }
        None if shard.is_some() && report.failed.is_empty() && report.interrupted.is_empty() => {
            println!(
            "shard done; when every shard is, gather the table with: vibrobox sweep {} --collect",
            args.file.display()
        )
        }
        None => {}
    }
    if let Some(e) = &report.table_error {
        anyhow::bail!("the table: {}", vibrobox::error_chain(e));
    }
    if !report.failed.is_empty() {
        anyhow::bail!("{} points failed", report.failed.len());
    }
    if !report.interrupted.is_empty() {
        anyhow::bail!(
            "interrupted: {} points stopped in flight; run the same command again to resume",
            report.interrupted.len()
        );
    }
    if stop.load(Ordering::Relaxed) {
        anyhow::bail!(
            "interrupted between points (none was in flight, nothing is lost); run the same command again to resume"
        );
    }
    Ok(())
}

/// A sweep file as an absolute path (the job scripts run elsewhere, from another folder).
pub(super) fn absolute(path: &std::path::Path, what: &str) -> Result<PathBuf> {
    std::fs::canonicalize(path).map_err(|e| anyhow::anyhow!("{what} {}: {e}", path.display()))
}

/// The `vibrobox` that the job scripts run: this one.
pub(super) fn this_exe() -> Result<PathBuf> {
    std::env::current_exe()
        .and_then(std::fs::canonicalize)
        .map_err(|e| anyhow::anyhow!("cannot locate the vibrobox executable: {e}"))
}

/// Print a Slurm plan: what is complete, what will run, the predicted longest task.
pub(super) fn describe_plan(plan: &Plan) {
    let (total, done, todo) = (plan.total_points, plan.complete_points, plan.to_run());
    if done > 0 && todo > 0 {
        println!(
            "resuming: {done} of {total} points are complete and kept (not rerun); the {todo} missing or invalid ones are submitted"
        );
    } else if todo == 0 {
        println!("all {total} points are complete; only the collect job is submitted");
    } else {
        println!("{todo} points to run");
    }
    if let Some(t) = plan.longest() {
        let all = plan.total_cost();
        println!(
            "packed into {} tasks by estimated collisions (N·v·t/d, longest first, each to the least-loaded task): {:.3e} in all; predicted longest: task {} with {:.3e} ({:.1}% of the work; an even split is {:.1}%)",
            plan.tasks.len(),
            all,
            t.task,
            t.cost,
            100.0 * t.cost / all.max(f64::MIN_POSITIVE),
            100.0 / plan.tasks.len() as f64
        );
    }
}

/// Submit (or, with `dry_run`, print) a Slurm submission; with `wait`, block until its
/// collect job ends, print the measured task times, and exit with the collect job's status.
/// `what` names the result the collect job writes, `done` says whether everything is complete.
pub(super) fn submit(
    sub: &Submission,
    dry_run: bool,
    wait: bool,
    what: &str,
    done: &dyn Fn() -> bool,
) -> Result<()> {
    describe_plan(&sub.plan);
    if dry_run {
        if !sub.plan.tasks.is_empty() {
            println!("\n# {} (sbatch --parsable {0})", sub.job_path().display());
            print!("{}", sub.job_script());
        }
        println!(
            "\n# {} (sbatch --parsable{} {0})",
            sub.collect_path().display(),
            if sub.plan.tasks.is_empty() {
                ""
            } else {
                " --dependency=afterok:ARRAY --kill-on-invalid-dep=yes"
            }
        );
        print!("{}", sub.collect_script());
        println!("\n(dry run: nothing written, nothing submitted)");
        return Ok(());
    }
    sub.write()?;
    let s = sub.submit()?;
    match &s.array {
        Some(a) => println!(
            "submitted job array {a} (tasks 1-{}, {}) and collect job {} (afterok:{a}); plan {}, logs {}",
            sub.plan.tasks.len(),
            sub.job_path().display(),
            s.collect,
            sub.plan_path().display(),
            sub.dir.join("logs").display()
        ),
        None => println!("submitted collect job {}", s.collect),
    }
    if !wait {
        println!(
            "follow with: squeue -j {}{}; when it ends, {what}",
            s.array
                .as_deref()
                .map_or(String::new(), |a| format!("{a},")),
            s.collect
        );
        return Ok(());
    }
    let stop = stop_flag();
    let end = slurm::wait(&s.collect, std::time::Duration::from_secs(1), stop)?;
    if stop.load(Ordering::Relaxed) {
        anyhow::bail!(
            "stopped waiting; the jobs keep running (scancel {} to stop them)",
            s.array.as_deref().unwrap_or(&s.collect)
        );
    }
    let measured = slurm::measured(&sub.plan_path(), &sub.plan);
    if let Some(m) = measured
        .iter()
        .max_by(|a, b| a.wall_seconds.total_cmp(&b.wall_seconds))
    {
        let sum: f64 = measured.iter().map(|m| m.wall_seconds).sum();
        let worker: f64 = measured.iter().map(|m| m.worker_seconds).sum();
        let predicted = sub
            .plan
            .tasks
            .iter()
            .find(|t| t.task == m.task)
            .map_or(0.0, |t| {
                t.cost / sub.plan.total_cost().max(f64::MIN_POSITIVE)
            });
        let longest = sub.plan.longest().map_or(0, |t| t.task);
        println!(
            "measured: longest task {}, {:.1} s ({:.1}% of {:.1} s summed over {} tasks that reported; predicted {:.1}% for it, and task {longest} longest); points' worker time {:.1} s",
            m.task,
            m.wall_seconds,
            100.0 * m.wall_seconds / sum.max(f64::MIN_POSITIVE),
            sum,
            measured.len(),
            100.0 * predicted,
            worker
        );
    }
    let (state, code) = match &end {
        Some(e) => (e.state.clone(), e.exit_code),
        None if done() => ("COMPLETED".to_string(), 0),
        None => ("unknown (Slurm no longer lists it)".to_string(), 1),
    };
    if state == "COMPLETED" && code == 0 {
        println!("collect job {}: {state}; {what}", s.collect);
        return Ok(());
    }
    if let Some(a) = &s.array {
        if let Ok(Some(tasks)) = slurm::job_states(a) {
            for t in tasks.iter().filter(|t| t.state != "COMPLETED") {
                eprintln!(
                    "task {} of job {a}: {} (exit {}){}",
                    t.task,
                    t.state,
                    t.exit_code,
                    sub.dir
                        .join("logs")
                        .join(format!("{}-{}.out", sub.plan.submission, t.task))
                        .to_str()
                        .map_or(String::new(), |l| format!("; log {l}"))
                );
            }
        }
    }
    let reason = end
        .as_ref()
        .map_or(String::new(), |e| format!(", {}", e.reason));
    eprintln!(
        "error: collect job {} ended {state}{reason}; submit again with the same command to run what is missing",
        s.collect
    );
    std::process::exit(if code > 0 { code } else { 1 });
}

fn sweep_slurm(args: &SweepArgs) -> Result<()> {
    slurm::check_sbatch_args(&args.sbatch)?;
    let tasks = args.tasks.unwrap_or(16);
    if tasks == 0 {
        anyhow::bail!("--tasks: expected an integer ≥ 1, found 0");
    }
    let file = absolute(&args.file, "sweep file")?;
    let sweep = Sweep::load(&file)?;
    let dir = sweep.out.join("slurm");
    let n = slurm::next_submission(&dir);
    if !args.dry_run {
        slurm::check_idle(&dir, n)?;
    }
    let plan = Plan::new(std::slice::from_ref(&sweep), tasks, n)?;
    let stem = file
        .file_stem()
        .map_or("sweep".into(), |s| s.to_string_lossy().into_owned());
    let sub = Submission {
        dir,
        plan,
        name: format!("vibrobox-{stem}"),
        sbatch: args.sbatch.clone(),
        exe: this_exe()?,
        collect: vec![
            "sweep".into(),
            file.display().to_string(),
            "--collect".into(),
        ],
    };
    let table = sweep.out.join("results.csv");
    submit(
        &sub,
        args.dry_run,
        args.wait,
        &format!("the table is {}", table.display()),
        &|| {
            sweep
                .points
                .iter()
                .all(|p| sweep::completed(&sweep, p).is_some())
                && table.exists()
        },
    )
}

/// One task of a plan: its points of this sweep, then its report next to the plan.
fn sweep_task(args: &SweepArgs, plan_path: &std::path::Path, task: usize) -> Result<()> {
    let file = absolute(&args.file, "sweep file")?;
    let sweep = Sweep::load(&file)?;
    let plan = Plan::load(plan_path)?;
    let mine = plan.points_of(plan_path, &sweep, task)?;
    let stop = stop_flag();
    let opts = RunOptions {
        jobs: jobs(args.jobs),
        shard: None,
        stop,
    };
    let start = Instant::now();
    let names: Vec<String> = mine.iter().map(|p| p.name.clone()).collect();
    let report = sweep::run_points(
        &sweep,
        mine,
        false,
        &opts,
        progress_bar("task".into(), args.quiet),
    );
    let wall = start.elapsed().as_secs_f64();
    let worker: f64 = sweep
        .points
        .iter()
        .filter(|p| report.ran.contains(&p.name))
        .filter_map(|p| sweep::completed(&sweep, p))
        .map(|r| r.wall_seconds + r.analysis_seconds)
        .sum();
    println!(
        "task {task}: {} of {} points run, {} already complete, {} failed, {} interrupted, in {wall:.1} s",
        report.ran.len(),
        names.len(),
        report.skipped.len(),
        report.failed.len(),
        report.interrupted.len()
    );
    for (name, why) in &report.failed {
        eprintln!("error: point {name}: {why}");
    }
    if report.interrupted.is_empty() && !stop.load(Ordering::Relaxed) {
        TaskReport {
            submission: plan.submission,
            task,
            sweep: file,
            wall_seconds: wall,
            worker_seconds: worker,
            ran: report.ran.clone(),
            skipped: report.skipped.clone(),
            failed: report.failed.iter().map(|(n, _)| n.clone()).collect(),
        }
        .write(plan_path)?;
    }
    if !report.failed.is_empty() {
        anyhow::bail!("{} points failed", report.failed.len());
    }
    if !report.interrupted.is_empty() || stop.load(Ordering::Relaxed) {
        anyhow::bail!(
            "interrupted: {} points stopped in flight; they run again on the next submission",
            report.interrupted.len()
        );
    }
    Ok(())
}
