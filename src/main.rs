//! The `vibrobox` command line.

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use serde::Serialize;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;
use vibrobox::engine::{Engine, EngineStats, RunEnd};
use vibrobox::observe::{CycleStats, Measurements, Observer};
use vibrobox::record::{self, Reader, RecordMode, RecordSummary, Recorder, Replay};
use vibrobox::restitution::Restitution;
use vibrobox::scene::{Guard, Scene, SceneFile, Walls, DEFAULT_SCENE_TOML};
use vibrobox::sink::Fanout;
use vibrobox::{Collision, Flow, Sample, Sink};

mod cmd_sweep;
mod cmd_view;

#[derive(Parser)]
#[command(
    name = "vibrobox",
    version,
    about = "Event-driven simulation of vibrated granular gases (McNamara & Falcon)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene (the paper's scene when none is given) and print what it measured.
    Simulate(SimulateArgs),
    /// Print the default scene as commented TOML, or a scene file resolved and validated.
    Scene(SceneArgs),
    /// Run the standard workloads and print collisions per second.
    Bench(BenchArgs),
    /// Describe and check a recording: scene, channels, counts, time span, bytes per event;
    /// every snapshot rebuilt from its predecessor; where a damaged file breaks.
    Inspect(InspectArgs),
    /// Print every disk at time T, rebuilt from a recording.
    State(StateArgs),
    /// Recompute the paper's quantities from a recording: pressures, rates, temperature, and
    /// kinetic energy against phase and height (from the exact state at those instants).
    Analyze(AnalyzeArgs),
    /// Fit power laws X ∝ p^θ for T, C_up, C_low and P across recordings (p = V, n or h − h0).
    Fit(FitArgs),
    /// Run a grid of scenes (a sweep file): one recording and result per point, in parallel,
    /// resumable, splittable with --shard; gathers results.csv / results.json.
    Sweep(cmd_sweep::SweepArgs),
    /// Run the sweeps behind every figure of McNamara & Falcon and write REPRODUCTION.md: each
    /// claim of the paper measured from the recordings, with its error and a verdict.
    Reproduce(cmd_sweep::ReproduceArgs),
    /// Stream a recording (or, with `live`, a run as it goes) to the Rerun viewer: hands over
    /// to `vibrobox-view` (tools/view), e.g. `vibrobox view REC.mcap --save out.rrd`.
    #[command(disable_help_flag = true)]
    View {
        /// Arguments for vibrobox-view (`vibrobox view --help` shows its help).
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<std::ffi::OsString>,
    },
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
enum FitBy {
    /// Piston top speed V (m/s).
    #[value(name = "V")]
    V,
    /// Layers n.
    #[value(name = "n")]
    N,
    /// Gap h − h0 (m).
    #[value(name = "gap")]
    Gap,
}

#[derive(Args)]
struct FitArgs {
    /// Recordings (.mcap), one per point.
    #[arg(required = true, num_args = 2..)]
    files: Vec<PathBuf>,
    /// The parameter to fit against.
    #[arg(long, value_enum)]
    by: FitBy,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct AnalyzeArgs {
    /// The recording (.mcap).
    file: PathBuf,
    /// Transient cycles left out (default: the recorded scene's).
    #[arg(long)]
    skip_cycles: Option<f64>,
    /// Phases of the height profiles, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [0.0, 0.3, 2.0 / 3.0])]
    phases: Vec<f64>,
    /// Strip height for the profiles (m).
    #[arg(long, default_value_t = 2e-3)]
    strip: f64,
    /// Phase bins of the kinetic energy against phase.
    #[arg(long, default_value_t = 50)]
    phase_bins: usize,
    /// Print the report as JSON (same keys as `simulate --json`, plus the profiles).
    #[arg(long)]
    json: bool,
    /// Write CSV tables into this folder.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Write the figures (SVG and PNG) into this folder.
    #[arg(long)]
    plots: Option<PathBuf>,
}

#[derive(Args)]
struct InspectArgs {
    /// The recording (.mcap).
    file: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct StateArgs {
    /// The recording (.mcap).
    file: PathBuf,
    /// Simulated time (s).
    #[arg(long)]
    at: f64,
    /// JSON output.
    #[arg(long, conflicts_with = "csv")]
    json: bool,
    /// CSV output (id,x,y,vx,vy).
    #[arg(long)]
    csv: bool,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum RecordArg {
    /// Every collision and every snapshot.
    All,
    /// Snapshots and statistics only.
    Snapshots,
    /// No recording.
    None,
}

#[derive(Args)]
struct SceneInput {
    /// Scene file (TOML). Without it, the built-in paper scene.
    scene: Option<PathBuf>,
    /// Override a scene key, e.g. --set drive.velocity=2.5 (repeatable; `key=` removes a key).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

#[derive(Args)]
struct SimulateArgs {
    #[command(flatten)]
    input: SceneInput,
    /// Drive cycles to run (vibrated boxes).
    #[arg(long, conflicts_with = "time")]
    cycles: Option<f64>,
    /// Simulated time to run (s).
    #[arg(long)]
    time: Option<f64>,
    /// Transient cycles left out of the averages.
    #[arg(long)]
    skip_cycles: Option<f64>,
    /// Seed of the initial state.
    #[arg(long)]
    seed: Option<u64>,
    /// Print the results as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Include per-cycle accumulators in the JSON.
    #[arg(long, requires = "json")]
    per_cycle: bool,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
    /// What to record.
    #[arg(long, value_enum, default_value = "all")]
    record: RecordArg,
    /// Recording path (default: recordings/<kind>-N<count>-<scene hash>-seed<seed>.mcap).
    #[arg(long, short)]
    out: Option<PathBuf>,
    /// Store a snapshot at every K-th sample only (readers rebuild the others exactly).
    #[arg(long, value_name = "K", default_value_t = 1)]
    snapshot_every: u64,
    /// Watch the run in Rerun as it goes: hands over to `vibrobox-view live`. TARGET is
    /// `spawn` (a new viewer, the default), OUT.rrd (save), or a viewer URL
    /// (rerun+http://127.0.0.1:9876/proxy). Records to --out as usual unless --record none.
    #[arg(long, value_name = "TARGET", num_args = 0..=1, default_missing_value = "spawn")]
    rerun: Option<String>,
}

#[derive(Args)]
struct SceneArgs {
    /// Print the built-in default scene, with comments.
    #[arg(long, conflicts_with = "scene")]
    default: bool,
    #[command(flatten)]
    input: SceneInput,
}

#[derive(Args)]
struct BenchArgs {
    /// Instead of the engine workloads: time `reproduce --quick` from scratch (in a temporary
    /// folder) and print its wall time, runs and collisions.
    #[arg(long)]
    reproduce: bool,
    /// Shorter runs and no N = 262144 workload.
    #[arg(long)]
    quick: bool,
    /// Also run N = 1048576.
    #[arg(long)]
    large: bool,
    /// Instead of the engine workloads: measure random memory access on this machine over
    /// regions the size of each workload's arrays (one miss at a time, and 32 chains of misses
    /// in flight), and say how many random cache lines per collision the log-N goal leaves at
    /// each N.
    #[arg(long)]
    memory: bool,
    /// Print the results as JSON.
    #[arg(long)]
    json: bool,
}

fn load_scene(input: &SceneInput, extra: &[String]) -> Result<Scene> {
    let text = match &input.scene {
        Some(p) => std::fs::read_to_string(p)
            .with_context(|| format!("cannot read scene file {}", p.display()))?,
        None => DEFAULT_SCENE_TOML.to_string(),
    };
    let mut sets = input.sets.clone();
    sets.extend_from_slice(extra);
    let scene = Scene::from_toml_with(&text, &sets).map_err(|e| match &input.scene {
        Some(p) => anyhow::anyhow!("{}: {e}", p.display()),
        None => anyhow::anyhow!("{e}"),
    })?;
    Ok(scene)
}

/// Stops on Ctrl-C / SIGTERM and draws a progress bar on a terminal.
struct Control<'a, S> {
    inner: S,
    stop: &'a AtomicBool,
    progress: Option<Progress>,
    collisions: u64,
}

struct Progress {
    start: Instant,
    last: Instant,
    duration: f64,
    period: Option<f64>,
}

impl Progress {
    fn draw(&mut self, t: f64, collisions: u64, force: bool) {
        let now = Instant::now();
        if !force && now.duration_since(self.last).as_secs_f64() < 0.1 {
            return;
        }
        self.last = now;
        let frac = (t / self.duration).clamp(0.0, 1.0);
        let width = 30;
        let filled = (frac * width as f64).round() as usize;
        let wall = now.duration_since(self.start).as_secs_f64().max(1e-9);
        let when = match self.period {
            Some(p) => format!("cycle {:.0}/{:.0}", t / p, self.duration / p),
            None => format!("t = {t:.3e}/{:.3e} s", self.duration),
        };
        eprint!(
            "\r[{}{}] {:5.1}%  {}  {:.2} M collisions/s   ",
            "#".repeat(filled),
            " ".repeat(width - filled),
            100.0 * frac,
            when,
            collisions as f64 / wall / 1e6
        );
        let _ = std::io::stderr().flush();
    }
}

impl<S: Sink> Sink for Control<'_, S> {
    #[inline]
    fn collision(&mut self, c: &Collision) -> Flow {
        self.collisions += 1;
        if self.collisions & 0xffff == 0 {
            if self.stop.load(Ordering::Relaxed) {
                return Flow::Stop;
            }
            if let Some(p) = &mut self.progress {
                p.draw(c.time, self.collisions, false);
            }
        }
        self.inner.collision(c)
    }
    fn sample(&mut self, s: &Sample) -> Flow {
        if self.stop.load(Ordering::Relaxed) {
            return Flow::Stop;
        }
        if let Some(p) = &mut self.progress {
            p.draw(s.time, self.collisions, false);
        }
        self.inner.sample(s)
    }
    fn end(&mut self, s: &Sample) {
        self.inner.end(s)
    }
}

#[derive(Serialize)]
struct EngineJson {
    events_popped: u64,
    cell_crossings: u64,
    stale_predictions: u64,
    rejected_predictions: u64,
    collisions_total: u64,
    bytes_per_particle: f64,
}

#[derive(Serialize)]
struct SimulateJson {
    #[serde(flatten)]
    measured: Measurements,
    wall_seconds: f64,
    collisions_per_second: f64,
    simulated_time: f64,
    stopped: bool,
    seed: u64,
    particles: usize,
    layers: f64,
    engine: EngineJson,
    scene: SceneFile,
    #[serde(skip_serializing_if = "Option::is_none")]
    cycles: Option<Vec<CycleStats>>,
    recording: Option<RecordSummary>,
}

fn simulate(args: SimulateArgs) -> Result<()> {
    if let Some(target) = &args.rerun {
        return simulate_in_rerun(&args, target);
    }
    let mut extra = Vec::new();
    if let Some(c) = args.cycles {
        extra.push(format!("run.cycles={c}"));
    }
    if let Some(t) = args.time {
        extra.push(format!("run.time={t}"));
    }
    if let Some(k) = args.skip_cycles {
        extra.push(format!("run.skip_cycles={k}"));
    }
    if let Some(s) = args.seed {
        extra.push(format!("seed={s}"));
    }
    let scene = load_scene(&args.input, &extra)?;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // Ctrl-C and SIGTERM stop the run cleanly; what was measured is still printed.
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed));
    }
    let mut engine = Engine::new(&scene).map_err(|e| anyhow::anyhow!("initial state: {e}"))?;
    let show = !args.quiet && std::io::stderr().is_terminal();
    let progress = show.then(|| Progress {
        start: Instant::now(),
        last: Instant::now(),
        duration: scene.duration,
        period: scene.drive().map(|d| d.period()),
    });
    let recorder = match args.record {
        RecordArg::None => None,
        mode => {
            let path = args
                .out
                .clone()
                .unwrap_or_else(|| record::default_path(&scene));
            let mode = if mode == RecordArg::All {
                RecordMode::All
            } else {
                RecordMode::Snapshots
            };
            Some(
                Recorder::create_with(&path, &scene, mode, args.snapshot_every)
                    .map_err(|e| anyhow::anyhow!("{e}"))?,
            )
        }
    };
    let mut control = Control {
        inner: Fanout(Observer::new(&scene), recorder),
        stop: &stop,
        progress,
        collisions: 0,
    };
    let start = Instant::now();
    let end = engine.run(scene.duration, &mut control);
    let wall = start.elapsed().as_secs_f64();
    engine.finish(&mut control);
    if let Some(p) = &mut control.progress {
        p.draw(engine.now(), control.collisions, true);
        eprintln!();
    }
    let Fanout(observer, mut recorder) = control.inner;
    let recorded = recorder.as_mut().map(|r| r.finish());
    let end = end.map_err(|e| anyhow::anyhow!("{e}"))?;
    let recorded = match recorded {
        Some(Ok(s)) => Some(s),
        Some(Err(e)) => anyhow::bail!("recording failed, run stopped: {e}"),
        None => None,
    };
    let stopped = end == RunEnd::Stopped;
    let measured = observer.measurements();
    let stats = *engine.stats();
    if args.json {
        let out = SimulateJson {
            measured,
            wall_seconds: wall,
            collisions_per_second: stats.total_collisions() as f64 / wall.max(1e-12),
            simulated_time: engine.now(),
            stopped,
            seed: scene.seed,
            particles: scene.count,
            layers: scene.layers(),
            engine: engine_json(&stats, engine.bytes_per_particle()),
            scene: scene.to_file(),
            cycles: args.per_cycle.then(|| observer.cycles().to_vec()),
            recording: recorded.clone(),
        };
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        print_table(&scene, &measured, &stats, wall, engine.now(), stopped);
        match (&recorded, args.record) {
            (Some(r), RecordArg::All) => println!(
                "  recording               {} ({} bytes, {} collisions, {} snapshots: {:.1} bytes per collision)",
                r.path.display(),
                r.bytes,
                r.collisions,
                r.snapshots,
                r.bytes as f64 / r.collisions.max(1) as f64
            ),
            (Some(r), _) => println!(
                "  recording               {} ({} bytes, {} snapshots; collisions not recorded)",
                r.path.display(),
                r.bytes,
                r.snapshots
            ),
            (None, _) => {}
        }
    }
    Ok(())
}

/// `simulate --rerun`: the same scene, overrides and run length, streamed by `vibrobox-view live`.
fn simulate_in_rerun(args: &SimulateArgs, target: &str) -> Result<()> {
    // Validate here first, so a bad scene gets the same error as without --rerun.
    let scene = load_scene(&args.input, &[])?;
    if args.json || args.per_cycle {
        anyhow::bail!("--rerun streams to the viewer and prints its own summary; drop --json");
    }
    if args.record == RecordArg::Snapshots {
        anyhow::bail!("--rerun records every collision and snapshot (or nothing, with --record none); drop --record snapshots");
    }
    let mut v: Vec<std::ffi::OsString> = vec!["live".into()];
    if let Some(p) = &args.input.scene {
        v.push(p.into());
    }
    for s in &args.input.sets {
        v.push("--set".into());
        v.push(s.into());
    }
    let mut opt = |k: &str, val: Option<String>| {
        if let Some(val) = val {
            v.push(k.into());
            v.push(val.into());
        }
    };
    opt("--cycles", args.cycles.map(|c| c.to_string()));
    opt("--time", args.time.map(|c| c.to_string()));
    opt("--skip-cycles", args.skip_cycles.map(|c| c.to_string()));
    opt("--seed", args.seed.map(|c| c.to_string()));
    if args.record != RecordArg::None {
        let path = args
            .out
            .clone()
            .unwrap_or_else(|| record::default_path(&scene));
        opt("--mcap", Some(path.display().to_string()));
        if args.snapshot_every != 1 {
            opt("--snapshot-every", Some(args.snapshot_every.to_string()));
        }
    }
    v.extend(cmd_view::target_args(target)?);
    cmd_view::hand_over(v)
}

#[derive(Default, Serialize)]
struct KindCounts {
    disk_disk: u64,
    disk_lid: u64,
    disk_piston: u64,
    guarded: u64,
}

impl Sink for KindCounts {
    fn collision(&mut self, c: &Collision) -> Flow {
        match c.kind {
            vibrobox::CollisionKind::Disk => self.disk_disk += 1,
            vibrobox::CollisionKind::Lid => self.disk_lid += 1,
            vibrobox::CollisionKind::Piston => self.disk_piston += 1,
        }
        self.guarded += c.guarded as u64;
        Flow::Continue
    }
}

#[derive(Serialize)]
struct InspectJson {
    file: PathBuf,
    bytes: u64,
    program_version: String,
    git_revision: String,
    record: RecordMode,
    seed: u64,
    scene_toml: String,
    replay: Replay,
    kinds: KindCounts,
    bytes_per_collision: f64,
    read_seconds: f64,
    ok: bool,
}

fn inspect(args: InspectArgs) -> Result<()> {
    let mut reader = Reader::open(&args.file).map_err(|e| anyhow::anyhow!("{e}"))?;
    let scene = reader
        .info
        .scene()
        .map_err(|e| anyhow::anyhow!("{}: recorded scene: {e}", args.file.display()))?;
    let bytes = reader.size();
    let mut kinds = KindCounts::default();
    let start = Instant::now();
    let r = record::reader::replay_reader(&mut reader, &mut kinds)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let read_seconds = start.elapsed().as_secs_f64();
    let ok = r.damage.is_none() && r.mismatches.is_empty() && r.complete;
    let info = &reader.info;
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
            "record: {:?}; {} bytes; simulated time {:.6} – {:.6} s",
            info.record, bytes, r.start, r.end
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
        match &r.damage {
            Some(d) => println!(
                "DAMAGED: {d}
  intact: {} collisions and {} snapshots up to t = {:.6} s",
                r.collisions, r.snapshots, r.end
            ),
            None if !r.complete => println!("INCOMPLETE: the end-of-run snapshot is missing"),
            None if r.mismatches.is_empty() => println!("OK"),
            None => println!("MISMATCH: snapshots {:?}", r.mismatches),
        }
    }
    if !ok {
        std::process::exit(1);
    }
    Ok(())
}

fn analyze_cmd(args: AnalyzeArgs) -> Result<()> {
    for &p in &args.phases {
        if !(0.0..1.0).contains(&p) {
            anyhow::bail!("--phases: each phase must be in [0, 1), found {p}");
        }
    }
    if !(args.strip.is_finite() && args.strip > 0.0) {
        anyhow::bail!(
            "--strip: expected a strip height > 0 m, found {}",
            args.strip
        );
    }
    if args.phase_bins == 0 {
        anyhow::bail!("--phase-bins: expected at least 1");
    }
    let opts = vibrobox::analyze::AnalyzeOptions {
        skip_cycles: args.skip_cycles,
        profile_phases: args.phases.clone(),
        strip: args.strip,
        phase_bins: args.phase_bins,
    };
    let start = Instant::now();
    let r = vibrobox::analyze::analyze(&args.file, &opts).map_err(|e| anyhow::anyhow!("{e}"))?;
    let wall = start.elapsed().as_secs_f64();
    if let Some(d) = &r.replay.damage {
        eprintln!("warning: {d}; analysed the intact part");
    }
    if r.measured.measured_cycles <= 0.0 {
        anyhow::bail!(
            "{}: no complete cycle after the transient to analyse",
            args.file.display()
        );
    }
    if let Some(dir) = &args.csv {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let mut t = String::from(
            "phase,kinetic_energy_J,kinetic_energy_err_J,kinetic_energy_over_V_Jspm\n",
        );
        for k in 0..r.phase.len() {
            t += &format!(
                "{},{:e},{:e},{:e}\n",
                r.phase[k],
                r.kinetic_vs_phase[k],
                r.kinetic_vs_phase_err[k],
                r.kinetic_vs_phase_over_v[k]
            );
        }
        std::fs::write(dir.join("kinetic_vs_phase.csv"), t)?;
        for p in &r.profiles {
            let mut t = String::from(
                "y_m,disks,disks_err,kinetic_J,kinetic_err_J,hydrodynamic_J,hydrodynamic_err_J,thermal_J,thermal_err_J\n",
            );
            for k in 0..p.y.len() {
                t += &format!(
                    "{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}\n",
                    p.y[k],
                    p.density[k],
                    p.density_err[k],
                    p.kinetic[k],
                    p.kinetic_err[k],
                    p.hydrodynamic[k],
                    p.hydrodynamic_err[k],
                    p.thermal[k],
                    p.thermal_err[k]
                );
            }
            std::fs::write(dir.join(format!("profile_phase_{:.3}.csv", p.phase)), t)?;
        }
    }
    if let Some(dir) = &args.plots {
        let files = vibrobox::analyze::plot(&args.file, &r, dir)
            .map_err(|e| anyhow::anyhow!("--plots: {e}"))?;
        if !args.json {
            println!("figures in {}: {}", dir.display(), files.join(", "));
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    let m = &r.measured;
    println!(
        "vibrobox analyze {} ({:.2} cycles measured, {:.3} s wall)",
        args.file.display(),
        m.measured_cycles,
        wall
    );
    print_wall_rows(m);
    row(
        "granular temperature T",
        "temperature",
        pm(m.temperature, m.temperature_err),
        "J",
    );
    let ke = &r.kinetic_vs_phase;
    let (imax, kmax) = ke
        .iter()
        .enumerate()
        .fold((0, f64::MIN), |a, (i, &k)| if k > a.1 { (i, k) } else { a });
    let kmin = ke.iter().cloned().fold(f64::INFINITY, f64::min);
    println!(
        "\n  kinetic energy against phase: max {:.4e} J at φ = {:.2}, min {:.4e} J (swing ×{:.2})",
        kmax,
        r.phase[imax],
        kmin,
        kmax / kmin
    );
    let amplitude = r.scene.drive.amplitude.unwrap_or(0.0);
    for p in &r.profiles {
        let (k, kv) = p
            .kinetic
            .iter()
            .enumerate()
            .fold((0, f64::MIN), |a, (i, &v)| if v > a.1 { (i, v) } else { a });
        let hyd: f64 = p.hydrodynamic.iter().sum();
        let tot: f64 = p.kinetic.iter().sum();
        println!(
            "  profile at φ = {:.3}: peak {:.3e} J per strip at {:.1} mm above the piston's lowest position; hydrodynamic share {:.2}",
            p.phase,
            kv,
            1e3 * (p.y[k] + amplitude),
            hyd / tot
        );
    }
    Ok(())
}

#[derive(Serialize)]
struct FitPoint {
    file: PathBuf,
    parameter: f64,
    temperature: f64,
    rate_lid: f64,
    rate_piston: f64,
    pressure_lid: f64,
}

fn fit_cmd(args: FitArgs) -> Result<()> {
    let point = |path: &PathBuf| -> Result<FitPoint> {
        let reader = Reader::open(path).map_err(|e| anyhow::anyhow!("{e}"))?;
        let scene = reader
            .info
            .scene()
            .map_err(|e| anyhow::anyhow!("{}: recorded scene: {e}", path.display()))?;
        drop(reader);
        let Some(drive) = scene.drive() else {
            anyhow::bail!("{}: fit needs vibrated-box recordings", path.display());
        };
        let mut obs = Observer::new(&scene);
        let r = record::replay(path, &mut obs).map_err(|e| anyhow::anyhow!("{e}"))?;
        if let Some(d) = r.damage {
            eprintln!("warning: {}: {d}; using the intact part", path.display());
        }
        let m = obs.measurements();
        let parameter = match args.by {
            FitBy::V => drive.top_speed(),
            FitBy::N => scene.layers(),
            FitBy::Gap => match scene.walls {
                Walls::Vibrated { lid, .. } => lid - scene.layers() * scene.diameter,
                Walls::Periodic { .. } => unreachable!("checked above"),
            },
        };
        Ok(FitPoint {
            file: path.clone(),
            parameter,
            temperature: m.temperature,
            rate_lid: m.rate_lid,
            rate_piston: m.rate_piston,
            pressure_lid: m.pressure_lid,
        })
    };
    // Points in parallel across the cores.
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(args.files.len());
    let results: Vec<Result<FitPoint>> = std::thread::scope(|s| {
        let chunks: Vec<Vec<(usize, &PathBuf)>> = (0..workers)
            .map(|w| {
                args.files
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| i % workers == w)
                    .collect()
            })
            .collect();
        let handles: Vec<_> = chunks
            .into_iter()
            .map(|c| {
                s.spawn(move || {
                    c.into_iter()
                        .map(|(i, p)| (i, point(p)))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        let mut all: Vec<(usize, Result<FitPoint>)> = handles
            .into_iter()
            .flat_map(|h| h.join().expect("worker"))
            .collect();
        all.sort_by_key(|(i, _)| *i);
        all.into_iter().map(|(_, r)| r).collect()
    });
    let points: Vec<FitPoint> = results.into_iter().collect::<Result<_>>()?;
    let p: Vec<f64> = points.iter().map(|q| q.parameter).collect();
    let fits: Vec<(&str, Option<vibrobox::fit::PowerLaw>)> = vec![
        (
            "temperature",
            vibrobox::fit::power_law(
                &p,
                &points.iter().map(|q| q.temperature).collect::<Vec<_>>(),
            ),
        ),
        (
            "rate_lid",
            vibrobox::fit::power_law(&p, &points.iter().map(|q| q.rate_lid).collect::<Vec<_>>()),
        ),
        (
            "rate_piston",
            vibrobox::fit::power_law(
                &p,
                &points.iter().map(|q| q.rate_piston).collect::<Vec<_>>(),
            ),
        ),
        (
            "pressure_lid",
            vibrobox::fit::power_law(
                &p,
                &points.iter().map(|q| q.pressure_lid).collect::<Vec<_>>(),
            ),
        ),
    ];
    if args.json {
        #[derive(Serialize)]
        struct Out<'a> {
            by: FitBy,
            points: &'a [FitPoint],
            fits: std::collections::BTreeMap<&'a str, Option<vibrobox::fit::PowerLaw>>,
        }
        let out = Out {
            by: args.by,
            points: &points,
            fits: fits.iter().cloned().collect(),
        };
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!(
        "{:>12} {:>14} {:>14} {:>14} {:>14}  file",
        "parameter", "T [J]", "C_up [1/s]", "C_low [1/s]", "P [N/m]"
    );
    for q in &points {
        println!(
            "{:>12.5e} {:>14.6e} {:>14.6e} {:>14.6e} {:>14.6e}  {}",
            q.parameter,
            q.temperature,
            q.rate_lid,
            q.rate_piston,
            q.pressure_lid,
            q.file.display()
        );
    }
    for (name, f) in fits {
        match f {
            Some(f) => println!(
                "{name:<14} θ = {:.4} ± {:.4}   (prefactor {:.4e}; max |log10 X − fit| = {:.4})",
                f.exponent, f.exponent_err, f.prefactor, f.max_log10_residual
            ),
            None => println!(
                "{name:<14} no fit (needs two distinct positive parameters and positive values)"
            ),
        }
    }
    Ok(())
}

fn state_cmd(args: StateArgs) -> Result<()> {
    if !args.at.is_finite() || args.at < 0.0 {
        anyhow::bail!("--at: expected a time ≥ 0 s, found {}", args.at);
    }
    let (state, from) =
        record::reader::state_at(&args.file, args.at).map_err(|e| anyhow::anyhow!("{e}"))?;
    let t = args.at;
    if args.csv {
        println!("id,x,y,vx,vy");
        for i in 0..state.len() {
            let (p, v) = state.wrapped_at(i, t);
            println!("{i},{:e},{:e},{:e},{:e}", p.x, p.y, v.x, v.y);
        }
    } else if args.json {
        #[derive(Serialize)]
        struct Out {
            time: f64,
            from_snapshot: f64,
            x: Vec<f64>,
            y: Vec<f64>,
            vx: Vec<f64>,
            vy: Vec<f64>,
        }
        let mut o = Out {
            time: t,
            from_snapshot: from,
            x: vec![],
            y: vec![],
            vx: vec![],
            vy: vec![],
        };
        for i in 0..state.len() {
            let (p, v) = state.wrapped_at(i, t);
            o.x.push(p.x);
            o.y.push(p.y);
            o.vx.push(v.x);
            o.vy.push(v.y);
        }
        println!("{}", serde_json::to_string(&o)?);
    } else {
        println!(
            "# {} disks at t = {t} s (rebuilt from the snapshot at {from} s)",
            state.len()
        );
        println!(
            "{:>6} {:>24} {:>24} {:>24} {:>24}",
            "id", "x [m]", "y [m]", "vx [m/s]", "vy [m/s]"
        );
        for i in 0..state.len() {
            let (p, v) = state.wrapped_at(i, t);
            println!(
                "{i:>6} {:>24.17e} {:>24.17e} {:>24.17e} {:>24.17e}",
                p.x, p.y, v.x, v.y
            );
        }
    }
    Ok(())
}

fn engine_json(s: &EngineStats, bytes: f64) -> EngineJson {
    EngineJson {
        events_popped: s.popped,
        cell_crossings: s.crossings,
        stale_predictions: s.stale,
        rejected_predictions: s.rejected,
        collisions_total: s.total_collisions(),
        bytes_per_particle: bytes,
    }
}

fn describe(scene: &Scene) -> String {
    let law = match scene.restitution {
        Restitution::Elastic => "elastic".to_string(),
        Restitution::Constant(r) => format!("constant r = {r}"),
        Restitution::Velocity { r0, v0 } => format!("r(v), r0 = {r0}, v0 = {v0} m/s"),
    };
    let guard = match scene.guard {
        Guard::Off => "off".to_string(),
        Guard::Tc { contact_time } => format!("TC, t_c = {contact_time:e} s"),
    };
    let walls = match scene.walls {
        Walls::Vibrated { lid, drive } => format!(
            "vibrated box L = {} m, h = {:.4} m (h − h0 = {:.4} m); piston A = {} m, f = {:.4} Hz, V = {:.4} m/s",
            scene.width,
            lid,
            lid - scene.layers() * scene.diameter,
            drive.amplitude,
            drive.frequency,
            drive.top_speed()
        ),
        Walls::Periodic { height } => {
            format!("periodic box {} × {} m, area fraction {:.4}", scene.width, height, scene.area_fraction())
        }
    };
    format!(
        "{walls}\nN = {} disks (n = {:.3} layers), d = {} m, m = {} kg; restitution {law}; collapse guard {guard}; g = {} m/s²; seed {}",
        scene.count,
        scene.layers(),
        scene.diameter,
        scene.mass,
        scene.gravity,
        scene.seed
    )
}

fn pm(v: f64, e: f64) -> String {
    if e.is_finite() {
        format!("{v:>12.5e} ± {e:.2e}")
    } else {
        format!("{v:>12.5e}")
    }
}

/// One row of a results table.
fn row(name: &str, key: &str, val: String, unit: &str) {
    println!("  {name:<34} {key:<18} {val} {unit}")
}

/// The wall rows shared by `simulate` and `analyze`.
fn print_wall_rows(m: &Measurements) {
    row(
        "pressure on lid",
        "pressure_lid",
        pm(m.pressure_lid, m.pressure_lid_err),
        "N/m",
    );
    row(
        "pressure on piston",
        "pressure_piston",
        pm(m.pressure_piston, m.pressure_piston_err),
        "N/m",
    );
    row(
        "lid collision rate C_up",
        "rate_lid",
        pm(m.rate_lid, m.rate_lid_err),
        "1/s",
    );
    row(
        "piston collision rate C_low",
        "rate_piston",
        pm(m.rate_piston, m.rate_piston_err),
        "1/s",
    );
    row(
        "mean impulse per lid hit",
        "mean_impulse_lid",
        pm(m.mean_impulse_lid, f64::NAN),
        "kg·m/s",
    );
}

fn print_table(
    scene: &Scene,
    m: &Measurements,
    s: &EngineStats,
    wall: f64,
    now: f64,
    stopped: bool,
) {
    println!("vibrobox simulate\n{}", describe(scene));
    let span = match scene.drive() {
        Some(_) => format!(
            "{:.2} cycles ({:.4} s) measured after skipping {:.4} s",
            m.measured_cycles,
            m.measured_time,
            scene.skip.min(now)
        ),
        None => format!(
            "{:.4e} s measured after skipping {:.4e} s",
            m.measured_time,
            scene.skip.min(now)
        ),
    };
    println!("{span}{}\n", if stopped { " — STOPPED EARLY" } else { "" });
    if scene.drive().is_some() {
        print_wall_rows(m);
    } else {
        row(
            "pressure (collision virial)",
            "pressure_virial",
            pm(m.pressure_virial, f64::NAN),
            "N/m",
        );
    }
    row(
        "granular temperature T",
        "temperature",
        pm(m.temperature, m.temperature_err),
        "J",
    );
    row(
        "energy injected by piston",
        "energy_injected",
        pm(m.energy_injected, f64::NAN),
        "J",
    );
    row(
        "energy dissipated",
        "energy_dissipated",
        pm(m.energy_dissipated, f64::NAN),
        "J",
    );
    row(
        "energy balance residual",
        "energy_balance_error",
        pm(m.energy_balance_error, f64::NAN),
        "J",
    );
    row(
        "largest overlap",
        "max_overlap",
        pm(m.max_overlap, f64::NAN),
        "m",
    );
    let c = &m.collisions;
    println!(
        "\n  collisions (measured)   disk–disk {}   disk–lid {}   disk–piston {}   total {}   (guarded elastic {})",
        c.disk_disk, c.disk_lid, c.disk_piston, c.total, m.guarded_collisions
    );
    println!(
        "  whole run               {} collisions in {:.3} s wall: {:.3} M collisions/s",
        s.total_collisions(),
        wall,
        s.total_collisions() as f64 / wall.max(1e-12) / 1e6
    );
}

fn scene_cmd(args: SceneArgs) -> Result<()> {
    if args.default || (args.input.scene.is_none() && args.input.sets.is_empty()) {
        print!("{DEFAULT_SCENE_TOML}");
        return Ok(());
    }
    let scene = load_scene(&args.input, &[])?;
    println!(
        "# resolved scene: {}",
        describe(&scene).replace('\n', "\n# ")
    );
    print!("{}", scene.to_toml());
    Ok(())
}

fn bench(args: BenchArgs) -> Result<()> {
    use vibrobox::bench::*;
    if args.reproduce {
        return cmd_sweep::bench_reproduce(args.json);
    }
    if args.memory {
        return bench_memory(args.json);
    }
    let (warm, timed): (f64, f64) = if args.quick {
        (5.0, 10.0)
    } else {
        (20.0, 60.0)
    };
    if !args.json {
        println!("engine built for {}", build_isa());
    }
    let mut results = Vec::new();
    let mut sizes = vec![4096usize, 16384];
    if !args.quick {
        sizes.push(262_144);
    }
    if args.large {
        sizes.push(1_048_576);
    }
    for n in sizes {
        // Timed stretches: five at the small sizes, two (of 20 collisions a disk) from
        // N = 262144, one at 10⁶ (and in --quick runs).
        let (w, t, k) = if n > 500_000 {
            (warm.min(10.0), timed.min(20.0), 1)
        } else if n > 100_000 {
            (warm.min(10.0), timed.min(20.0), 2)
        } else {
            (warm, timed, 5)
        };
        let k = if args.quick { 1 } else { k };
        let r = bench_periodic(n, w, t, k);
        if !args.json {
            print_bench(&r);
        }
        results.push(r);
    }
    if !args.json {
        let growth = cost_growth(&results);
        if !growth.is_empty() {
            let parts: Vec<String> = growth
                .iter()
                .map(|(n, g, allowed)| format!("N = {n}: ×{g:.2} (log N allows ×{allowed:.2})"))
                .collect();
            println!(
                "cost per collision against N = {}: {}",
                results[0].particles,
                parts.join(", ")
            );
        }
    }
    for layers in [5.0, 10.0] {
        let r = bench_paper(layers, if args.quick { 10.0 } else { 50.0 });
        if !args.json {
            print_bench(&r);
        }
        results.push(r);
    }
    let dir = std::env::temp_dir().join(format!("vibrobox-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let mut recs = Vec::new();
    for layers in [5.0, 10.0] {
        let r = bench_recording(layers, if args.quick { 10.0 } else { 100.0 }, &dir)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        if !args.json {
            println!(
                "{:<34} record all {:+.0}% wall ({:.3} s vs {:.3} s; snapshots only {:.3} s); {:.1} B/collision for collisions ({:.1} B/collision whole file); decode {:.1} M collisions/s, replay {:.1} M/s; one snapshot per cycle: record {:.3} s, analyze {:.3} s ({:.1}× faster)",
                r.name,
                100.0 * r.overhead_all,
                r.wall_all,
                r.wall_none,
                r.wall_snapshots,
                r.bytes_per_collision,
                r.file_bytes_per_collision,
                r.decode_per_second / 1e6,
                r.replay_per_second / 1e6,
                r.wall_record_sparse,
                r.wall_analyze_sparse,
                r.wall_record_sparse / r.wall_analyze_sparse
            );
        }
        recs.push(r);
    }
    let _ = std::fs::remove_dir_all(&dir);
    if args.json {
        #[derive(Serialize)]
        struct Out<'a> {
            build: &'a str,
            engine: &'a [vibrobox::bench::BenchResult],
            recording: &'a [vibrobox::bench::RecordBench],
        }
        println!(
            "{}",
            serde_json::to_string_pretty(&Out {
                build: build_isa(),
                engine: &results,
                recording: &recs
            })?
        );
    }
    Ok(())
}

/// `vibrobox bench --memory`: the memory floor under the engine at large N.
fn bench_memory(json: bool) -> Result<()> {
    use vibrobox::bench::*;
    // N = 4096's cost is the log-N goal's base, measured as the standard workload is.
    let base = bench_periodic(4096, 20.0, 60.0, 5);
    let bytes_per_disk = base.bytes_per_particle;
    #[derive(Serialize)]
    struct Row {
        particles: usize,
        probe: MemoryProbe,
        /// ns per collision the log-N goal allows: N = 4096's, times ln N / ln 4096.
        allowed_ns_per_collision: f64,
        /// That time divided by the probe's overlapped and lone ns per line.
        lines_overlapped: f64,
        lines_alone: f64,
    }
    let mut rows = Vec::new();
    for n in [4096usize, 16384, 262_144, 1_048_576] {
        let probe = memory_probe((n as f64 * bytes_per_disk) as usize);
        let allowed = base.ns_per_collision * (n as f64).ln() / 4096f64.ln();
        rows.push(Row {
            particles: n,
            allowed_ns_per_collision: allowed,
            lines_overlapped: allowed / probe.ns_overlapped,
            lines_alone: allowed / probe.ns_alone,
            probe,
        });
    }
    if json {
        #[derive(Serialize)]
        struct Out<'a> {
            build: &'a str,
            base: &'a BenchResult,
            chains: usize,
            memory: &'a [Row],
        }
        println!(
            "{}",
            serde_json::to_string_pretty(&Out {
                build: build_isa(),
                base: &base,
                chains: MEMORY_CHAINS,
                memory: &rows
            })?
        );
        return Ok(());
    }
    println!(
        "N = 4096: {:.0} ns per collision, {:.0} B per disk (the base of the log-N goal)",
        base.ns_per_collision, bytes_per_disk
    );
    println!(
        "random 64-byte lines over a region the size of each N's arrays: ns per line one miss at a \
         time, and with {MEMORY_CHAINS} chains of misses in flight; then the random lines a collision may read within \
         the log-N goal's time, if nothing else took time"
    );
    for r in &rows {
        println!(
            "N = {:>7} ({:>6.1} MiB): {:>6.1} ns alone {:>6.1} ns overlapped; log N allows {:>4.0} ns = {:>5.1} lines alone, {:>5.1} overlapped",
            r.particles,
            r.probe.bytes as f64 / (1 << 20) as f64,
            r.probe.ns_alone,
            r.probe.ns_overlapped,
            r.allowed_ns_per_collision,
            r.lines_alone,
            r.lines_overlapped
        );
    }
    Ok(())
}

fn print_bench(r: &vibrobox::bench::BenchResult) {
    let vs = |x: Option<f64>, who: &str| x.map(|v| format!("  {v:.2}× {who}")).unwrap_or_default();
    println!(
        "{:<34} {:>11} collisions {:>7.3} s  {:>6.3} M/s  {:>6.0} ns/collision  {:>5.0} B/particle{}{}",
        r.name,
        r.collisions,
        r.wall_seconds,
        r.collisions_per_second / 1e6,
        r.ns_per_collision,
        r.bytes_per_particle,
        vs(r.vs_smallenburg, "Smallenburg-2D"),
        vs(r.vs_dynamo, "DynamO"),
    );
    if r.segments > 1 {
        println!(
            "{:<34} {:>11} fastest of {} timed stretches; median {:.3} M/s",
            "",
            "",
            r.segments,
            r.median_collisions_per_second / 1e6
        );
    }
}

fn main() {
    // SAFETY: called first thing in main, before any thread exists; restoring the default
    // disposition of SIGPIPE is what C programs get, so a closed pipe ends the process quietly
    // (Rust's runtime sets it to ignore, which turns `| head` into a panic on the next print).
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate(a) => simulate(a),
        Command::Scene(a) => scene_cmd(a),
        Command::Bench(a) => bench(a),
        Command::Inspect(a) => inspect(a),
        Command::State(a) => state_cmd(a),
        Command::Analyze(a) => analyze_cmd(a),
        Command::Fit(a) => fit_cmd(a),
        Command::Sweep(a) => cmd_sweep::sweep_cmd(a),
        Command::Reproduce(a) => cmd_sweep::reproduce_cmd(a),
        Command::View { args } => cmd_view::hand_over(args),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}
