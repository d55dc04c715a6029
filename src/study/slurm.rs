//! Sweeps (and the whole reproduction) on a Slurm cluster, as one job array and one dependent
//! collect job.
//!
//! `vibrobox sweep SWEEP.toml --slurm` (or `vibrobox reproduce --slurm`):
//! 1. finds the points that are not complete ([`sweep::completed`]: a sealed result naming
//!    the same scene, and a recording with the size and checksum it records) — on a
//!    resubmission these are the points a killed or failed task left behind;
//! 2. packs them into M tasks by their estimated cost ([`Scene::collision_estimate`],
//!    N·v·t/d), longest-processing-time first: points in decreasing cost, each to the task
//!    with the least so far (ties to the lower index, so the packing is deterministic);
//! 3. writes, in the submission folder (`OUT/slurm/` of a sweep, `DIR/slurm/` of a
//!    reproduction), the plan `plan-S.json` (which task runs which point), the array's job
//!    script `job-S.sh` and the collect job's `collect-S.sh`, S counting submissions from 1;
//! 4. submits the array with `sbatch`, then the collect job with
//!    `--dependency=afterok:ARRAY --kill-on-invalid-dep=yes` (so a failed or cancelled task
//!    cancels it instead of leaving it pending for ever).
//!
//! Each array task runs `vibrobox sweep SWEEP.toml --plan plan-S.json --task K` for each
//! sweep of the plan: the points of the plan's task K, through [`sweep::run_points`], the same
//! path as `--shard`, and writes `tasks/S-K-NAME.json` with its wall time. A point's files are
//! written by the one task that owns it, under temporary names renamed when whole, so a task
//! killed by the scheduler leaves nothing a later run takes for complete. A submission is
//! refused while a job of the previous one is still queued or running (`squeue`), so two
//! submissions never write the same point.
//!
//! The Slurm commands are run as child processes (`sbatch`, `scontrol`, `squeue`); their
//! configuration comes from the environment as usual (`SLURM_CONF`).

use super::sweep::{self, Point, Sweep};
use crate::model::scene::Scene;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Version of `plan-S.json`.
pub const PLAN_FORMAT: u32 = 1;

/// Options of `sbatch` that vibrobox sets itself and a `--sbatch` value may not.
const RESERVED: [&str; 8] = [
    "--array",
    "-a",
    "--dependency",
    "-d",
    "--parsable",
    "--wait",
    "-W",
    "--kill-on-invalid-dep",
];

/// Errors of a Slurm submission or task, each naming what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    #[error("`--tasks {0}`: expected an integer ≥ 1")]
    Tasks(usize),
    #[error("`--sbatch {arg}`: {why}")]
    SbatchArg { arg: String, why: String },
    #[error("`--task {task}`: the plan {} has tasks 1 to {tasks}", plan.display())]
    Task {
        task: usize,
        tasks: usize,
        plan: PathBuf,
    },
    #[error("cannot run `{program}`: {source} (is Slurm installed, and on the PATH?)")]
    Spawn {
        program: String,
        #[source]
        source: std::io::Error,
    },
    #[error("`{command}` failed ({status}): {stderr}")]
    Command {
        command: String,
        status: String,
        stderr: String,
    },
    #[error("`sbatch` printed no job id: {0:?}")]
    JobId(String),
    #[error("{}: job {job} of submission {submission} is still queued or running; wait for it to end (or `scancel {job}`), then submit again", dir.display())]
    Busy {
        dir: PathBuf,
        submission: u32,
        job: String,
    },
    #[error("plan {}: {why}", path.display())]
    Plan { path: PathBuf, why: String },
    #[error(transparent)]
    File(#[from] sweep::FileError),
}

/// One point in a plan.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PlanPoint {
    /// Index into [`Plan::sweeps`].
    pub sweep: usize,
    pub index: usize,
    pub name: String,
    pub scene_hash: String,
    /// Estimated collisions ([`Scene::collision_estimate`]).
    pub cost: f64,
}

/// One array task: its points, longest first.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct TaskPlan {
    /// 1-based, as `SLURM_ARRAY_TASK_ID`.
    pub task: usize,
    /// Sum of its points' costs.
    pub cost: f64,
    pub points: Vec<PlanPoint>,
}

/// Which task runs which point (`plan-S.json`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Plan {
    pub format: u32,
    pub submission: u32,
    /// The sweep files, absolute.
    pub sweeps: Vec<PathBuf>,
    /// Points of these sweeps in all, and how many were already complete (not in any task).
    pub total_points: usize,
    pub complete_points: usize,
    pub tasks: Vec<TaskPlan>,
}

/// A point's estimated cost for packing: collisions N·v·t/d.
pub fn cost(scene: &Scene) -> f64 {
    scene.collision_estimate()
}

/// Longest-processing-time packing of `costs` into at most `tasks` bins: items in decreasing
/// cost (ties by index), each to the bin with the least cost so far (ties to the lower bin).
/// Returns the bins' item indices, each bin in the order its items were placed; no bin is
/// empty (there are `min(tasks, costs.len())` bins). Deterministic. Non-finite costs count as 0.
pub fn pack(costs: &[f64], tasks: usize) -> Vec<Vec<usize>> {
    let m = tasks.min(costs.len());
    let c = |i: usize| {
        if costs[i].is_finite() {
            costs[i].max(0.0)
        } else {
            0.0
        }
    };
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| c(b).total_cmp(&c(a)).then(a.cmp(&b)));
    let mut bins: Vec<Vec<usize>> = vec![Vec::new(); m];
    let mut load = vec![0.0f64; m];
    for i in order {
        // The least-loaded bin; an empty bin first, so every bin gets an item.
        let k = (0..m)
            .min_by(|&a, &b| {
                (!bins[a].is_empty())
                    .cmp(&!bins[b].is_empty())
                    .then(load[a].total_cmp(&load[b]))
                    .then(a.cmp(&b))
            })
            .expect("m ≥ 1 when there are items");
        bins[k].push(i);
        load[k] += c(i);
    }
    bins
}

impl Plan {
    /// Plan submission `submission` of `sweeps` (their files must be absolute paths): the
    /// points that are not complete, packed into at most `tasks` tasks.
    pub fn new(sweeps: &[Sweep], tasks: usize, submission: u32) -> Result<Plan, SlurmError> {
        if tasks == 0 {
            return Err(SlurmError::Tasks(tasks));
        }
        let mut todo: Vec<PlanPoint> = Vec::new();
        let mut total = 0;
        for (s, sw) in sweeps.iter().enumerate() {
            total += sw.points.len();
            for p in &sw.points {
                if sweep::completed(sw, p).is_none() {
                    todo.push(PlanPoint {
                        sweep: s,
                        index: p.index,
                        name: p.name.clone(),
                        scene_hash: p.scene_hash.clone(),
                        cost: cost(&p.scene),
                    });
                }
            }
        }
        let costs: Vec<f64> = todo.iter().map(|p| p.cost).collect();
        let tasks = pack(&costs, tasks)
            .into_iter()
            .enumerate()
            .map(|(k, bin)| {
                let points: Vec<PlanPoint> = bin.iter().map(|&i| todo[i].clone()).collect();
                TaskPlan {
                    task: k + 1,
                    cost: points.iter().map(|p| p.cost).sum(),
                    points,
                }
            })
            .collect();
        Ok(Plan {
            format: PLAN_FORMAT,
            submission,
            sweeps: sweeps.iter().map(|s| s.file.clone()).collect(),
            total_points: total,
            complete_points: total - todo.len(),
            tasks,
        })
    }

    /// Points to run (in all tasks).
    pub fn to_run(&self) -> usize {
        self.tasks.iter().map(|t| t.points.len()).sum()
    }

    /// Estimated cost of all tasks together.
    pub fn total_cost(&self) -> f64 {
        self.tasks.iter().map(|t| t.cost).sum()
    }

    /// The task with the largest estimated cost (the lowest-numbered of equals).
    pub fn longest(&self) -> Option<&TaskPlan> {
        self.tasks
            .iter()
            .rev()
            .max_by(|a, b| a.cost.total_cmp(&b.cost))
    }

    /// Read a plan.
    pub fn load(path: &Path) -> Result<Plan, SlurmError> {
        let bad = |why: String| SlurmError::Plan {
            path: path.into(),
            why,
        };
        let text = std::fs::read_to_string(path).map_err(|e| bad(format!("cannot read: {e}")))?;
        let plan: Plan = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
        if plan.format != PLAN_FORMAT {
            return Err(bad(format!(
                "format {}, expected {PLAN_FORMAT}",
                plan.format
            )));
        }
        Ok(plan)
    }

    /// The points of task `task` that belong to `sw`, checked against the sweep as it is now:
    /// a plan made for other scenes (the sweep file was edited after submitting) is refused.
    pub fn points_of<'a>(
        &self,
        path: &Path,
        sw: &'a Sweep,
        task: usize,
    ) -> Result<Vec<&'a Point>, SlurmError> {
        let bad = |why: String| SlurmError::Plan {
            path: path.into(),
            why,
        };
        let t = self
            .tasks
            .iter()
            .find(|t| t.task == task)
            .ok_or_else(|| SlurmError::Task {
                task,
                tasks: self.tasks.len(),
                plan: path.into(),
            })?;
        let me = canonical(&sw.file);
        let s = self
            .sweeps
            .iter()
            .position(|f| canonical(f) == me)
            .ok_or_else(|| {
                bad(format!(
                    "it does not name the sweep file {}",
                    sw.file.display()
                ))
            })?;
        t.points
            .iter()
            .filter(|p| p.sweep == s)
            .map(|pp| match sw.points.get(pp.index) {
                Some(p) if p.name == pp.name && p.scene_hash == pp.scene_hash => Ok(p),
                _ => Err(bad(format!(
                    "point {} ({}) is not in {} as planned (was the sweep file changed after submitting?); submit again",
                    pp.index,
                    pp.name,
                    sw.file.display()
                ))),
            })
            .collect()
    }
}

fn canonical(p: &Path) -> PathBuf {
    std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf())
}

/// What one array task did for one sweep (`tasks/S-K-NAME.json`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct TaskReport {
    pub submission: u32,
    pub task: usize,
    pub sweep: PathBuf,
    /// Wall time of this task's part of the sweep (s).
    pub wall_seconds: f64,
    /// The points' own wall times summed (simulation and analysis, s).
    pub worker_seconds: f64,
    pub ran: Vec<String>,
    pub skipped: Vec<String>,
    pub failed: Vec<String>,
}

impl TaskReport {
    /// Where a task writes its report: next to the plan.
    pub fn path(plan: &Path, submission: u32, task: usize, sweep: &Path) -> PathBuf {
        let stem = sweep
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        plan.parent()
            .unwrap_or(Path::new("."))
            .join("tasks")
            .join(format!("{submission}-{task}-{stem}.json"))
    }

    /// Write the report (atomically).
    pub fn write(&self, plan: &Path) -> Result<PathBuf, SlurmError> {
        let path = Self::path(plan, self.submission, self.task, &self.sweep);
        let json = serde_json::to_string_pretty(self).map_err(|e| SlurmError::Plan {
            path: path.clone(),
            why: e.to_string(),
        })?;
        write_file(&path, json.as_bytes())?;
        Ok(path)
    }
}

/// A task's measured time: its reports summed over the sweeps of the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredTask {
    pub task: usize,
    pub wall_seconds: f64,
    pub worker_seconds: f64,
    pub ran: usize,
}

/// The tasks of a plan that reported, from their `tasks/S-K-*.json` (tasks that did not
/// report, e.g. cancelled ones, are absent).
pub fn measured(plan_path: &Path, plan: &Plan) -> Vec<MeasuredTask> {
    let mut out = Vec::new();
    for t in &plan.tasks {
        let mut m = MeasuredTask {
            task: t.task,
            wall_seconds: 0.0,
            worker_seconds: 0.0,
            ran: 0,
        };
        let mut any = false;
        for s in &plan.sweeps {
            let p = TaskReport::path(plan_path, plan.submission, t.task, s);
            let Some(r) = std::fs::read_to_string(&p)
                .ok()
                .and_then(|x| serde_json::from_str::<TaskReport>(&x).ok())
            else {
                continue;
            };
            any = true;
            m.wall_seconds += r.wall_seconds;
            m.worker_seconds += r.worker_seconds;
            m.ran += r.ran.len();
        }
        if any {
            out.push(m);
        }
    }
    out
}

/// Write a file through a temporary name and a rename.
fn write_file(path: &Path, bytes: &[u8]) -> Result<(), SlurmError> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|source| sweep::FileError {
            what: "create",
            path: d.into(),
            source,
        })?;
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let part = path.with_file_name(format!("{name}.{}.part", std::process::id()));
    std::fs::write(&part, bytes).map_err(|source| sweep::FileError {
        what: "write",
        path: part.clone(),
        source,
    })?;
    std::fs::rename(&part, path).map_err(|source| sweep::FileError {
        what: "rename to",
        path: path.into(),
        source,
    })?;
    Ok(())
}

/// Check the `--sbatch` values: each one option, `-x` or `--name[=value]`, without spaces
/// (write `--partition=debug`), and not one vibrobox sets itself.
pub fn check_sbatch_args(args: &[String]) -> Result<(), SlurmError> {
    for a in args {
        let bad = |why: &str| SlurmError::SbatchArg {
            arg: a.clone(),
            why: why.into(),
        };
        if !a.starts_with('-') {
            return Err(bad(
                "expected one sbatch option such as --partition=debug or --time=2:00:00",
            ));
        }
        if a.chars().any(|c| c.is_whitespace() || c.is_control()) {
            return Err(bad(
                "expected one option without spaces; write the value after `=` (--partition=debug)",
            ));
        }
        let name = a.split('=').next().unwrap_or(a);
        if RESERVED.contains(&name)
            || (name.starts_with("-a") && name.len() > 2 && !name.starts_with("--"))
        {
            return Err(bad("vibrobox sets this option itself (the array, the collect job's dependency, --wait)"));
        }
    }
    Ok(())
}

/// A word for `sh`: single-quoted.
pub fn sh_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-=:,+@%".contains(c))
    {
        return s.to_string();
    }
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// What to submit: the scripts, and where they go.
#[derive(Debug, Clone)]
pub struct Submission {
    /// The submission folder (`OUT/slurm`).
    pub dir: PathBuf,
    pub plan: Plan,
    /// Job name (the sweep's or the reproduction's).
    pub name: String,
    /// Options for `sbatch`, written as `#SBATCH` lines into both scripts.
    pub sbatch: Vec<String>,
    /// The `vibrobox` executable the tasks run (absolute).
    pub exe: PathBuf,
    /// The collect job's command after the executable (e.g. `sweep FILE --collect`).
    pub collect: Vec<String>,
}

impl Submission {
    pub fn plan_path(&self) -> PathBuf {
        self.dir.join(format!("plan-{}.json", self.plan.submission))
    }
    pub fn job_path(&self) -> PathBuf {
        self.dir.join(format!("job-{}.sh", self.plan.submission))
    }
    pub fn collect_path(&self) -> PathBuf {
        self.dir
            .join(format!("collect-{}.sh", self.plan.submission))
    }
    fn logs(&self) -> PathBuf {
        self.dir.join("logs")
    }

    fn header(&self, what: &str, job_name: &str, output: &str) -> String {
        let mut s = format!(
            "#!/bin/bash\n# {what}\n# Written by vibrobox (submission {} of this folder).\n#SBATCH --job-name={}\n#SBATCH --output={}\n",
            self.plan.submission,
            sh_quote(job_name),
            sh_quote(&self.logs().join(output).display().to_string()),
        );
        for a in &self.sbatch {
            s.push_str(&format!("#SBATCH {a}\n"));
        }
        s
    }

    /// The array's job script (`job-S.sh`).
    pub fn job_script(&self) -> String {
        let n = self.plan.tasks.len();
        let mut s = self.header(
            &format!(
                "{} points in {n} tasks, packed by estimated collisions; plan-{}.json says which task runs which.",
                self.plan.to_run(),
                self.plan.submission
            ),
            &self.name,
            &format!("{}-%a.out", self.plan.submission),
        );
        s.push_str(&format!("#SBATCH --array=1-{n}\n"));
        s.push_str("set -eu\n");
        s.push_str(&format!(
            "vibrobox={}\nplan={}\njobs=\"${{SLURM_CPUS_PER_TASK:-1}}\"\n",
            sh_quote(&self.exe.display().to_string()),
            sh_quote(&self.plan_path().display().to_string())
        ));
        for f in &self.plan.sweeps {
            s.push_str(&format!(
                "\"$vibrobox\" sweep {} --plan \"$plan\" --task \"$SLURM_ARRAY_TASK_ID\" --jobs \"$jobs\" --quiet\n",
                sh_quote(&f.display().to_string())
            ));
        }
        s
    }

    /// The collect job's script (`collect-S.sh`).
    pub fn collect_script(&self) -> String {
        let mut s = self.header(
            "Runs once every task of the array has succeeded: gathers the table.",
            &format!("{}-collect", self.name),
            &format!("{}-collect.out", self.plan.submission),
        );
        s.push_str("set -eu\nexec ");
        s.push_str(&sh_quote(&self.exe.display().to_string()));
        for a in &self.collect {
            s.push(' ');
            s.push_str(&sh_quote(a));
        }
        s.push('\n');
        s
    }

    /// Write the plan and both scripts.
    pub fn write(&self) -> Result<(), SlurmError> {
        let json = serde_json::to_string_pretty(&self.plan).map_err(|e| SlurmError::Plan {
            path: self.plan_path(),
            why: e.to_string(),
        })?;
        write_file(&self.plan_path(), json.as_bytes())?;
        write_file(&self.job_path(), self.job_script().as_bytes())?;
        write_file(&self.collect_path(), self.collect_script().as_bytes())?;
        std::fs::create_dir_all(self.logs()).map_err(|source| sweep::FileError {
            what: "create",
            path: self.logs(),
            source,
        })?;
        Ok(())
    }

    /// Submit: the array (when there is anything to run), then the collect job depending on
    /// it. Records both job ids in `submitted-S.json`.
    pub fn submit(&self) -> Result<Submitted, SlurmError> {
        let array = if self.plan.tasks.is_empty() {
            None
        } else {
            Some(sbatch(&[self.job_path().display().to_string()])?)
        };
        let mut args = Vec::new();
        if let Some(a) = &array {
            args.push(format!("--dependency=afterok:{a}"));
            args.push("--kill-on-invalid-dep=yes".into());
        }
        args.push(self.collect_path().display().to_string());
        let collect = sbatch(&args)?;
        let s = Submitted {
            submission: self.plan.submission,
            array,
            collect,
        };
        let json = serde_json::to_string_pretty(&s).map_err(|e| SlurmError::Plan {
            path: self.dir.clone(),
            why: e.to_string(),
        })?;
        write_file(&submitted_path(&self.dir, s.submission), json.as_bytes())?;
        Ok(s)
    }
}

/// The job ids of one submission (`submitted-S.json`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Submitted {
    pub submission: u32,
    pub array: Option<String>,
    pub collect: String,
}

fn submitted_path(dir: &Path, s: u32) -> PathBuf {
    dir.join(format!("submitted-{s}.json"))
}

/// The number of the next submission in `dir` (1 + the highest `plan-S.json`).
pub fn next_submission(dir: &Path) -> u32 {
    let mut last = 0;
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            if let Some(s) = n
                .strip_prefix("plan-")
                .and_then(|r| r.strip_suffix(".json"))
                .and_then(|r| r.parse::<u32>().ok())
            {
                last = last.max(s);
            }
        }
    }
    last + 1
}

/// Refuse to submit while a job of the previous submission in `dir` is queued or running.
pub fn check_idle(dir: &Path, next: u32) -> Result<(), SlurmError> {
    if next <= 1 {
        return Ok(());
    }
    let prev = next - 1;
    let Some(s) = std::fs::read_to_string(submitted_path(dir, prev))
        .ok()
        .and_then(|t| serde_json::from_str::<Submitted>(&t).ok())
    else {
        return Ok(());
    };
    let ids: Vec<String> = s.array.iter().cloned().chain([s.collect]).collect();
    let out = run(
        "squeue",
        &[
            "-h".into(),
            "-o".into(),
            "%i".into(),
            "-j".into(),
            ids.join(","),
        ],
    );
    // squeue fails for ids it no longer knows: nothing is queued.
    let Ok(out) = out else { return Ok(()) };
    match out.lines().map(str::trim).find(|l| !l.is_empty()) {
        Some(job) => Err(SlurmError::Busy {
            dir: dir.into(),
            submission: prev,
            job: job.to_string(),
        }),
        None => Ok(()),
    }
}

/// Run a command, returning its stdout, or an error with its stderr.
fn run(program: &str, args: &[String]) -> Result<String, SlurmError> {
    let out = Command::new(program)
        .args(args)
        .output()
        .map_err(|source| SlurmError::Spawn {
            program: program.into(),
            source,
        })?;
    if !out.status.success() {
        return Err(SlurmError::Command {
            command: std::iter::once(program.to_string())
                .chain(args.iter().cloned())
                .collect::<Vec<_>>()
                .join(" "),
            status: out.status.to_string(),
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// `sbatch --parsable ARGS`: the job id.
fn sbatch(args: &[String]) -> Result<String, SlurmError> {
    let mut all = vec!["--parsable".to_string()];
    all.extend(args.iter().cloned());
    let out = run("sbatch", &all)?;
    let id = out.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(SlurmError::JobId(out));
    }
    Ok(id)
}

/// One job's (or array task's) state, from `scontrol show job -o`.
#[derive(Debug, Clone, PartialEq)]
pub struct JobState {
    /// `ArrayTaskId` for array tasks (may be a range for pending ones), else empty.
    pub task: String,
    pub state: String,
    pub reason: String,
    /// The exit status of the job's script (the part of `ExitCode` before the colon).
    pub exit_code: i32,
}

impl JobState {
    /// True once the job has ended, successfully or not.
    pub fn ended(&self) -> bool {
        !matches!(
            self.state.as_str(),
            "PENDING"
                | "RUNNING"
                | "CONFIGURING"
                | "COMPLETING"
                | "SUSPENDED"
                | "REQUEUED"
                | "RESIZING"
                | "SIGNALING"
                | "STAGE_OUT"
                | "STOPPED"
                | "RESV_DEL_HOLD"
                | "REQUEUE_FED"
                | "REQUEUE_HOLD"
        )
    }
}

fn parse_states(text: &str) -> Vec<JobState> {
    text.lines()
        .filter(|l| l.contains("JobState="))
        .map(|l| {
            let field = |k: &str| {
                l.split_whitespace()
                    .find_map(|w| w.strip_prefix(k))
                    .unwrap_or("")
                    .to_string()
            };
            let exit = field("ExitCode=");
            JobState {
                task: field("ArrayTaskId="),
                state: field("JobState="),
                reason: field("Reason="),
                exit_code: exit
                    .split(':')
                    .next()
                    .and_then(|x| x.parse().ok())
                    .unwrap_or(-1),
            }
        })
        .collect()
}

/// The states of a job, or of each task of an array (`None` when Slurm no longer knows it).
pub fn job_states(job: &str) -> Result<Option<Vec<JobState>>, SlurmError> {
    match run(
        "scontrol",
        &["show".into(), "job".into(), "-o".into(), job.into()],
    ) {
        Ok(out) => Ok(Some(parse_states(&out))),
        Err(SlurmError::Command { stderr, .. }) if stderr.contains("Invalid job id") => Ok(None),
        Err(e) => Err(e),
    }
}

/// Poll a job every `every` until it ends; `stop` returns early (`Ok(None)`). A job Slurm no
/// longer knows (purged after it ended) also returns `Ok(None)`.
pub fn wait(
    job: &str,
    every: std::time::Duration,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<Option<JobState>, SlurmError> {
    loop {
        match job_states(job)? {
            None => return Ok(None),
            Some(s) => {
                if let Some(st) = s.first() {
                    if st.ended() {
                        return Ok(Some(st.clone()));
                    }
                }
            }
        }
        if stop.load(std::sync::atomic::Ordering::Relaxed) {
            return Ok(None);
        }
        std::thread::sleep(every);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// LPT on a classic instance: costs 7 6 5 4 3 2 into 3 bins gives loads 9 9 9 (7+2, 6+3,
    /// 5+4), the optimum; fewer items than bins gives one item per bin.
    #[test]
    fn lpt_packs_a_known_instance_evenly() {
        let costs = [3.0, 7.0, 2.0, 5.0, 6.0, 4.0];
        let bins = pack(&costs, 3);
        let loads: Vec<f64> = bins
            .iter()
            .map(|b| b.iter().map(|&i| costs[i]).sum())
            .collect();
        assert_eq!(loads, vec![9.0, 9.0, 9.0]);
        assert_eq!(bins[0], vec![1, 2], "7 first, then 2");
        assert_eq!(pack(&costs, 10).len(), 6);
        assert!(pack(&[], 4).is_empty());
        // Deterministic: equal costs go to bins in index order.
        assert_eq!(pack(&[1.0, 1.0, 1.0, 1.0], 2), vec![vec![0, 2], vec![1, 3]]);
    }

    #[test]
    fn sbatch_values_are_checked() {
        assert!(check_sbatch_args(&["--partition=debug".into(), "-c4".into()]).is_ok());
        for bad in [
            "partition=debug",
            "--partition debug",
            "--array=1-3",
            "-d",
            "--wait",
        ] {
            assert!(check_sbatch_args(&[bad.into()]).is_err(), "{bad}");
        }
    }

    #[test]
    fn states_parse_from_scontrol_lines() {
        let t = "JobId=4 ArrayJobId=1 ArrayTaskId=2 JobName=wrap JobState=COMPLETED Reason=None Dependency=(null) ExitCode=0:0 RunTime=1\n\
                 JobId=2 JobName=wrap JobState=CANCELLED Reason=DependencyNeverSatisfied ExitCode=3:0\n";
        let s = parse_states(t);
        assert_eq!(s.len(), 2);
        assert_eq!(
            (s[0].task.as_str(), s[0].state.as_str(), s[0].exit_code),
            ("2", "COMPLETED", 0)
        );
        assert_eq!(
            (s[1].reason.as_str(), s[1].exit_code),
            ("DependencyNeverSatisfied", 3)
        );
        assert!(s[1].ended() && s[0].ended());
        assert_eq!(sh_quote("a b'c"), "'a b'\\''c'");
        assert_eq!(sh_quote("/x/y-1.toml"), "/x/y-1.toml");
    }
}
