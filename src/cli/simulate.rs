//! `vibrobox simulate`: run a scene, record it, print what it measured.

use super::common::*;
use anyhow::Result;
use clap::Args;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use vibrobox::record::{self, RecordMode};
use vibrobox::study::simulate::{
    continue_run, prepare_continuation, simulate as study_simulate, simulate_from, Extend, Monitor,
    SimulateOptions,
};
use vibrobox::Flow;

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum RecordArg {
    /// Every collision and every snapshot.
    All,
    /// Snapshots and statistics only.
    Snapshots,
    /// No recording.
    None,
}

#[derive(Args)]
pub(crate) struct SimulateArgs {
    #[command(flatten)]
    pub(crate) input: SceneInput,
    #[command(flatten)]
    pub(crate) run: RunInput,
    /// Print the results as JSON on stdout.
    #[arg(long)]
    pub(crate) json: bool,
    /// Include per-cycle accumulators in the JSON.
    #[arg(long, requires = "json")]
    pub(crate) per_cycle: bool,
    /// No progress bar.
    #[arg(long, short)]
    pub(crate) quiet: bool,
    /// What to record.
    #[arg(long, value_enum, default_value = "all")]
    pub(crate) record: RecordArg,
    /// Recording path (default: recordings/<kind>-N<count>-<scene hash>-seed<seed>.mcap).
    #[arg(long, short)]
    pub(crate) out: Option<PathBuf>,
    /// Also store a snapshot at every K-th sample (0, the default: keyframes only; readers
    /// rebuild every other sample exactly). A recording of snapshots alone stores every K-th
    /// sample (0 counts as 1).
    #[arg(long, value_name = "K", default_value_t = 0)]
    pub(crate) snapshot_every: u64,
    /// A keyframe (a snapshot readers restart from, 32 bytes a disk) at the first sample after
    /// WORK units of work: collisions, plus N per sample. Default: 2¹⁸ units and, for N > 2048,
    /// 128·N collisions (about 3 % of the file at any N). Smaller makes `state --at` faster and
    /// the file larger.
    #[arg(long, value_name = "WORK", value_parser = clap::value_parser!(u64).range(1..))]
    pub(crate) keyframe_every: Option<u64>,
    /// Watch the run in Rerun as it goes: hands over to `vibrobox-view live`. TARGET is
    /// `spawn` (a new viewer, the default), OUT.rrd (save), or a viewer URL
    /// (rerun+http://127.0.0.1:9876/proxy). Records to --out as usual unless --record none.
    #[arg(long, value_name = "TARGET", num_args = 0..=1, default_missing_value = "spawn")]
    pub(crate) rerun: Option<String>,
    /// Continue the run recorded in FILE from its end checkpoint: --cycles K (or --time S)
    /// then means K cycles (S seconds) more than FILE's scene ran; a run stopped early with
    /// Ctrl-C first finishes, and --cycles 0 only finishes it. Recorded with FILE's settings
    /// to --out (default FILE-part2.mcap). The events are those one longer run would have
    /// had, bit for bit; read the files as one run with `vibrobox analyze FILE
    /// FILE-part2.mcap` (also `state`, `fit`, `inspect`).
    #[arg(
        long = "continue",
        value_name = "FILE",
        conflicts_with_all = ["scene", "sets", "seed", "skip_cycles", "snapshot_every", "keyframe_every", "rerun"]
    )]
    pub(crate) continue_from: Option<PathBuf>,
    /// Start from a given configuration instead of the scene's placement: a CSV file with
    /// the columns `vibrobox state --csv` prints (id,x,y,vx,vy), or RUN.mcap@T (every disk
    /// of that recording at T s). Checked first: as many disks as particles.count, inside
    /// the box (the piston is at its lowest point at t = 0, so take T at a whole number of
    /// cycles), no two overlapping. The run starts at t = 0.
    #[arg(long, value_name = "STATE.csv|RUN.mcap@T", conflicts_with_all = ["continue_from", "rerun"])]
    pub(crate) start: Option<String>,
}

pub(crate) fn simulate(args: SimulateArgs) -> Result<()> {
    if let Some(target) = &args.rerun {
        return simulate_in_rerun(&args, target);
    }
    let continued = match &args.continue_from {
        Some(from) => {
            let extend = match (args.run.cycles, args.run.time) {
                (_, Some(t)) => Extend::Time(t),
                (Some(k), None) => Extend::Cycles(k),
                (None, None) => anyhow::bail!(
                    "--continue needs how much longer to run: --cycles K (drive cycles) or --time S (seconds)"
                ),
            };
            Some((from.clone(), prepare_continuation(from, extend)?))
        }
        None => None,
    };
    let scene = match &continued {
        Some((_, c)) => c.scene.clone(),
        None => {
            let (scene, note) = args.input.load_run(&args.run)?;
            if let Some(note) = note {
                eprintln!("{note}");
            }
            scene
        }
    };
    // Ctrl-C and SIGTERM stop the run cleanly; what was measured is still printed.
    let show = !args.quiet && std::io::stderr().is_terminal();
    let mut monitor = StopOrDraw {
        stop: stop_flag(),
        progress: show.then(|| Progress {
            start: Instant::now(),
            last: Instant::now(),
            duration: scene.duration,
            period: scene.drive().map(|d| d.period()),
        }),
        last: (0.0, 0),
    };
    let opts = SimulateOptions {
        record: match (args.record, &continued) {
            (RecordArg::None, _) => None,
            // A continuation is recorded as the file it continues.
            (_, Some((_, c))) => Some(c.info.record),
            (RecordArg::All, None) => Some(RecordMode::All),
            (RecordArg::Snapshots, None) => Some(RecordMode::Snapshots),
        },
        out: args.out.clone(),
        snapshot_every: args.snapshot_every,
        keyframe_work: args.keyframe_every,
        per_cycle: args.per_cycle,
        inputs: args.input.scene.iter().cloned().collect(),
    };
    let report = match &continued {
        Some((from, c)) => {
            eprintln!(
                "continuing {} from t = {} s ({} collisions) to t = {} s",
                from.display(),
                vibrobox::model::scene::num(c.checkpoint.time),
                c.checkpoint.next_index,
                vibrobox::model::scene::num(scene.duration)
            );
            continue_run(from, c, &opts, &mut monitor)
        }
        None => match &args.start {
            Some(spec) => {
                let start = vibrobox::study::start::read_start(spec)?;
                simulate_from(&scene, &start, &opts, &mut monitor)
            }
            None => study_simulate(&scene, &opts, &mut monitor),
        },
    };
    if let Some(p) = &mut monitor.progress {
        p.draw(monitor.last.0, monitor.last.1, true);
        eprintln!();
    }
    let report = report?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_table(
            &scene,
            &report.measured,
            &report.stats,
            report.wall_seconds,
            report.simulated_time,
            report.stopped,
        );
        match (&report.recording, args.record) {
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

/// Stops on Ctrl-C / SIGTERM and draws the progress bar on a terminal.
struct StopOrDraw {
    stop: &'static AtomicBool,
    progress: Option<Progress>,
    last: (f64, u64),
}

impl Monitor for StopOrDraw {
    fn poll(&mut self, t: f64, collisions: u64) -> Flow {
        self.last = (t, collisions);
        if self.stop.load(Ordering::Relaxed) {
            return Flow::Stop;
        }
        if let Some(p) = &mut self.progress {
            p.draw(t, collisions, false);
        }
        Flow::Continue
    }
}

/// `simulate --rerun`: the same scene, overrides and run length, streamed by `vibrobox-view live`.
pub(crate) fn simulate_in_rerun(args: &SimulateArgs, target: &str) -> Result<()> {
    // Validate here first, so a bad scene gets the same error as without --rerun, and pass
    // on the transient chosen for a short run.
    let (scene, note) = args.input.load_run(&args.run)?;
    let skip_cycles = match (&note, args.run.cycles) {
        (Some(note), Some(c)) => {
            eprintln!("{note}");
            Some(c / 2.0)
        }
        _ => args.run.skip_cycles,
    };
    if args.json || args.per_cycle {
        anyhow::bail!("--rerun streams to the viewer and prints its own summary; drop --json");
    }
    if args.record == RecordArg::Snapshots {
        anyhow::bail!("--rerun records every collision and snapshot (or nothing, with --record none); drop --record snapshots");
    }
    if args.keyframe_every.is_some() {
        anyhow::bail!("--rerun records with the default keyframe spacing; drop --keyframe-every");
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
    opt("--cycles", args.run.cycles.map(|c| c.to_string()));
    opt("--time", args.run.time.map(|c| c.to_string()));
    opt("--skip-cycles", skip_cycles.map(|c| c.to_string()));
    opt("--seed", args.run.seed.map(|c| c.to_string()));
    if args.record != RecordArg::None {
        let path = args
            .out
            .clone()
            .unwrap_or_else(|| record::default_path(&scene));
        opt("--mcap", Some(path.display().to_string()));
        if args.snapshot_every != 0 {
            opt("--snapshot-every", Some(args.snapshot_every.to_string()));
        }
    }
    v.extend(super::view::target_args(target)?);
    super::view::hand_over(v)
}
