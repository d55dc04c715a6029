//! The `vibrobox-view` command line.

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;
use vibrobox::model::scene::{Scene, DEFAULT_SCENE_TOML};
use vibrobox::study::args::{RunInput, SceneInput};
use vibrobox_view::{view_live, view_recording, view_run, Report, Target, ViewSettings};

#[derive(Parser)]
#[command(
    name = "vibrobox-view",
    version,
    about = "Stream a vibrobox recording (MCAP), or a live run, to the Rerun viewer",
    long_about = "Stream a vibrobox recording (MCAP), or a live run, to the Rerun viewer.\n\n\
        vibrobox-view REC.mcap [--spawn | --connect URL | --save OUT.rrd] [--from T] [--to T] [--fps F]\n\
        vibrobox-view live [SCENE.toml] [--set KEY=VALUE]... [--cycles N] [--seed S] [--spawn | --connect URL | --save OUT.rrd]\n\
        vibrobox-view bench [--cycles N]\n\n\
        Frames are the exact state at each frame time, rebuilt from the recorded events.",
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    replay: ReplayArgs,
}

#[derive(Subcommand)]
#[allow(clippy::large_enum_variant)] // parsed once
enum Command {
    /// Run a scene (the paper's scene when none is given) and stream it as it goes.
    Live(LiveArgs),
    /// Time streaming a recording of the default scene to an .rrd, and report its size.
    Bench(BenchArgs),
}

#[derive(Args)]
struct TargetArgs {
    /// Start a Rerun viewer (`rerun` on PATH) and stream to it (the default).
    #[arg(long, conflicts_with_all = ["connect", "save"])]
    spawn: bool,
    /// Stream to a running viewer's gRPC proxy.
    #[arg(
        long,
        value_name = "URL",
        num_args = 0..=1,
        default_missing_value = "rerun+http://127.0.0.1:9876/proxy",
        conflicts_with = "save"
    )]
    connect: Option<String>,
    /// Write an .rrd file instead (open it later with `rerun FILE.rrd`).
    #[arg(long, value_name = "OUT.rrd")]
    save: Option<PathBuf>,
}

impl TargetArgs {
    fn target(&self) -> Target {
        match (&self.save, &self.connect) {
            (Some(p), _) => Target::Save(p.clone()),
            (None, Some(u)) => Target::Connect(u.clone()),
            (None, None) => Target::Spawn,
        }
    }
}

#[derive(Args)]
struct FrameArgs {
    /// Frames per simulated second.
    #[arg(long, default_value_t = 200.0, allow_negative_numbers = true)]
    fps: f64,
    /// No collision markers.
    #[arg(long)]
    no_collisions: bool,
    /// Kinetic-energy colour range LOW:HIGH in J (log scale; default ½m(V/60)² : ½m(V/2)²).
    #[arg(long, value_name = "LOW:HIGH", value_parser = parse_range)]
    ke_range: Option<(f64, f64)>,
}

fn parse_range(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(':')
        .ok_or_else(|| format!("expected LOW:HIGH in J, found {s:?}"))?;
    let p = |x: &str| {
        x.trim()
            .parse::<f64>()
            .map_err(|_| format!("expected a number, found {x:?}"))
    };
    Ok((p(a)?, p(b)?))
}

#[derive(Args)]
struct ReplayArgs {
    /// The recording (.mcap) made by `vibrobox simulate`; or a recording and its
    /// continuations in order (`simulate --continue`), streamed as one run.
    #[arg(required = true, num_args = 1..)]
    files: Vec<PathBuf>,
    /// First frame time (s).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    from: f64,
    /// Last frame time (s); default: the end of the recording.
    #[arg(long, allow_negative_numbers = true)]
    to: Option<f64>,
    /// Cores to stream on, the run in parts side by side (0: all; the same frames and
    /// chunks on any number).
    #[arg(long, short = 'j', default_value_t = 0)]
    jobs: usize,
    #[command(flatten)]
    frames: FrameArgs,
    #[command(flatten)]
    target: TargetArgs,
}

#[derive(Args)]
struct LiveArgs {
    #[command(flatten)]
    input: SceneInput,
    /// The run (with --mcap, the transient is recorded as skipped; the view shows all). A
    /// --cycles or --time no longer than the scene's transient skips half the run.
    #[command(flatten)]
    run: RunInput,
    /// Also record the run to this MCAP file (every collision and snapshot).
    #[arg(long, value_name = "FILE.mcap")]
    mcap: Option<PathBuf>,
    /// With --mcap: also store a snapshot at every K-th sample (0: keyframes only, as
    /// `vibrobox simulate`).
    #[arg(long, value_name = "K", default_value_t = 0, requires = "mcap")]
    snapshot_every: u64,
    #[command(flatten)]
    frames: FrameArgs,
    #[command(flatten)]
    target: TargetArgs,
}

#[derive(Args)]
struct BenchArgs {
    /// Drive cycles of the default scene to record and stream.
    #[arg(long, default_value_t = 100)]
    cycles: u32,
    /// Timed repetitions (the best is reported).
    #[arg(long, default_value_t = 3)]
    repeat: u32,
    /// Folder for the recording and the .rrd (default: a temporary folder, removed after).
    #[arg(long)]
    dir: Option<PathBuf>,
}

fn settings(f: &FrameArgs, from: f64, to: Option<f64>) -> ViewSettings {
    ViewSettings {
        fps: f.fps,
        from,
        to: to.unwrap_or(f64::INFINITY),
        collisions: !f.no_collisions,
        energy_range: f.ke_range,
        jobs: 0,
    }
}

fn describe(target: &Target) -> String {
    match target {
        Target::Spawn => "the spawned viewer".into(),
        Target::Connect(u) => u.clone(),
        Target::Save(p) => p.display().to_string(),
    }
}

fn summary(r: &Report, target: &Target, seconds: f64) {
    let parts = match r.parts {
        0 | 1 => String::new(),
        n => format!(" ({n} parts side by side)"),
    };
    eprintln!(
        "{} frames, {} collision markers, {} cycles of statistics (t ≤ {:.6} s, {} collisions read) \
         to {} in {:.2} s{parts}",
        r.sent.frames,
        r.sent.markers,
        r.sent.cycles,
        r.end,
        r.collisions,
        describe(target),
        seconds
    );
}

fn replay_cmd(a: ReplayArgs) -> Result<i32> {
    let file = a.files.last().cloned().expect("clap requires FILE");
    let target = a.target.target();
    let s = ViewSettings {
        jobs: a.jobs,
        ..settings(&a.frames, a.from, a.to)
    };
    let stop = stop_on_signal();
    let t0 = Instant::now();
    let r = view_run(&a.files, &target, &s, &stop)?;
    summary(&r, &target, t0.elapsed().as_secs_f64());
    if r.snapshots_only {
        eprintln!(
            "note: {} holds snapshots only (no collisions): frames are the snapshots, no markers",
            file.display()
        );
    }
    if r.sent.frames == 0 {
        anyhow::bail!(
            "no frames: the recording covers t ≤ {:.6} s, the window is --from {} --to {}",
            r.end,
            a.from,
            a.to.map_or("(end)".to_string(), |t| t.to_string())
        );
    }
    if r.interrupted {
        eprintln!("stopped: streamed up to t = {:.6} s", r.end);
        return Ok(1);
    }
    if let Some(d) = &r.damage {
        eprintln!(
            "DAMAGED: {d}\n  streamed what was intact: up to t = {:.6} s",
            r.end
        );
        return Ok(1);
    }
    if !r.complete && a.to.is_none() {
        eprintln!(
            "INCOMPLETE: the recording has no end-of-run snapshot; streamed up to t = {:.6} s",
            r.end
        );
        return Ok(1);
    }
    Ok(0)
}

/// A flag set by Ctrl-C or SIGTERM: the stream then ends cleanly, keeping what was sent.
fn stop_on_signal() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed));
    stop
}

fn load_scene(a: &LiveArgs) -> Result<Scene> {
    // A --cycles or --time no longer than the scene's transient skips half the run, as
    // `vibrobox simulate` does (the measured quantities printed at the end are averages).
    let (scene, note) = a.input.load_run(&a.run)?;
    if let Some(note) = note {
        eprintln!("{note}");
    }
    Ok(scene)
}

fn live_cmd(a: LiveArgs) -> Result<i32> {
    let scene = load_scene(&a)?;
    let target = a.target.target();
    let s = settings(&a.frames, 0.0, None);
    let stop = stop_on_signal();
    let t0 = Instant::now();
    let r = view_live(
        &scene,
        &target,
        &s,
        a.mcap.as_deref(),
        a.snapshot_every,
        &stop,
    )?;
    summary(&r, &target, t0.elapsed().as_secs_f64());
    if let Some(m) = &r.measured {
        print_measured(&scene, m, r.end);
    }
    if let Some(p) = &a.mcap {
        eprintln!("recording: {}", p.display());
    }
    if !r.complete {
        eprintln!("stopped at t = {:.6} s", r.end);
    }
    Ok(0)
}

/// `v ± e` as `vibrobox simulate` prints it (5 significant digits, the error to 3).
/// What a live run measured, on stdout, in the rows and keys of `vibrobox simulate`'s table.
fn print_measured(scene: &Scene, m: &vibrobox::observe::Measurements, now: f64) {
    match scene.drive() {
        Some(_) => println!(
            "measured: {:.2} cycles ({:.4} s) after skipping {:.4} s",
            m.measured_cycles,
            m.measured_time,
            scene.skip.min(now)
        ),
        None => println!(
            "measured: {:.4e} s after skipping {:.4e} s",
            m.measured_time,
            scene.skip.min(now)
        ),
    }
    for r in vibrobox::observe::table::measured_rows(m, scene.drive().is_some()) {
        println!("{r}");
    }
}

fn bench_cmd(a: BenchArgs) -> Result<i32> {
    use vibrobox::engine::Engine;
    use vibrobox::record::{RecordMode, Recorder};
    let (dir, temporary) = match &a.dir {
        Some(d) => (d.clone(), false),
        None => (
            std::env::temp_dir().join(format!("vibrobox-view-bench-{}", std::process::id())),
            true,
        ),
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let scene = Scene::from_toml_with(DEFAULT_SCENE_TOML, &[format!("run.cycles={}", a.cycles)])?;
    let mcap = dir.join("bench.mcap");
    let t0 = Instant::now();
    let mut engine = Engine::new(&scene)?;
    let mut rec = Recorder::create(&mcap, &scene, RecordMode::All)?;
    engine.run(scene.duration, &mut rec)?;
    engine.finish(&mut rec)?;
    let summary = rec.finish()?;
    let simulate = t0.elapsed().as_secs_f64();
    println!(
        "vibrobox-view bench: default scene (n = 5, N = {}), {} cycles: {} collisions, recording {} bytes, simulated and recorded in {:.3} s",
        scene.count, a.cycles, summary.collisions, summary.bytes, simulate
    );
    let rrd = dir.join("bench.rrd");
    for (label, collisions) in [("with collision markers", true), ("--no-collisions", false)] {
        let s = ViewSettings {
            collisions,
            ..ViewSettings::default()
        };
        let mut times = Vec::new();
        let mut last = None;
        for _ in 0..a.repeat.max(1) {
            let t = Instant::now();
            let r = view_recording(
                &mcap,
                &Target::Save(rrd.clone()),
                &s,
                &AtomicBool::new(false),
            )?;
            times.push(t.elapsed().as_secs_f64());
            last = Some(r);
        }
        let r = last.expect("at least one repetition");
        let bytes = std::fs::metadata(&rrd).map(|m| m.len()).unwrap_or(0);
        let best = times.iter().cloned().fold(f64::INFINITY, f64::min);
        println!(
            "  replay to .rrd, {label:<24} best {best:.3} s of {} ({}), {} frames, {} markers, {} cycles: .rrd {} bytes ({:.1} MB, {:.0} bytes per frame)",
            times.len(),
            times.iter().map(|t| format!("{t:.3}")).collect::<Vec<_>>().join(", "),
            r.sent.frames,
            r.sent.markers,
            r.sent.cycles,
            bytes,
            bytes as f64 / 1e6,
            bytes as f64 / r.sent.frames.max(1) as f64
        );
    }
    let stop = AtomicBool::new(false);
    let t = Instant::now();
    let r = view_live(
        &scene,
        &Target::Save(rrd.clone()),
        &ViewSettings::default(),
        None,
        1,
        &stop,
    )?;
    let live = t.elapsed().as_secs_f64();
    let bytes = std::fs::metadata(&rrd).map(|m| m.len()).unwrap_or(0);
    println!(
        "  live run to .rrd (simulate and stream), {} frames: {live:.3} s, .rrd {bytes} bytes",
        r.sent.frames
    );
    if temporary {
        let _ = std::fs::remove_dir_all(&dir);
    } else {
        println!("  files kept in {}", dir.display());
    }
    Ok(0)
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Live(a)) => live_cmd(a),
        Some(Command::Bench(a)) => bench_cmd(a),
        None => replay_cmd(cli.replay),
    };
    match result {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {}", vibrobox::error_chain(e.as_ref()));
            std::process::exit(2);
        }
    }
}
