//! `vibrobox simulate`: run a scene, record it, print what it measured.

use super::common::*;
use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;
use vibrobox::engine::{Engine, EngineStats, RunEnd};
use vibrobox::model::scene::SceneFile;
use vibrobox::observe::{CycleStats, Measurements, Observer};
use vibrobox::record::{self, RecordMode, RecordSummary, Recorder};
use vibrobox::sink::Fanout;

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
    /// Also store a snapshot at every K-th sample (0, the default: keyframes only, about one
    /// per 2¹⁸ units of work; readers rebuild every other sample exactly). A recording of
    /// snapshots alone stores every K-th sample (0 counts as 1).
    #[arg(long, value_name = "K", default_value_t = 0)]
    pub(crate) snapshot_every: u64,
    /// Watch the run in Rerun as it goes: hands over to `vibrobox-view live`. TARGET is
    /// `spawn` (a new viewer, the default), OUT.rrd (save), or a viewer URL
    /// (rerun+http://127.0.0.1:9876/proxy). Records to --out as usual unless --record none.
    #[arg(long, value_name = "TARGET", num_args = 0..=1, default_missing_value = "spawn")]
    pub(crate) rerun: Option<String>,
}

#[derive(Serialize)]
pub(crate) struct EngineJson {
    pub(crate) events_popped: u64,
    pub(crate) cell_crossings: u64,
    pub(crate) stale_predictions: u64,
    pub(crate) rejected_predictions: u64,
    pub(crate) collisions_total: u64,
    pub(crate) bytes_per_particle: f64,
}

#[derive(Serialize)]
pub(crate) struct SimulateJson {
    #[serde(flatten)]
    pub(crate) measured: Measurements,
    pub(crate) wall_seconds: f64,
    pub(crate) collisions_per_second: f64,
    pub(crate) simulated_time: f64,
    pub(crate) stopped: bool,
    pub(crate) seed: u64,
    pub(crate) particles: usize,
    pub(crate) layers: f64,
    pub(crate) engine: EngineJson,
    pub(crate) scene: SceneFile,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) cycles: Option<Vec<CycleStats>>,
    pub(crate) recording: Option<RecordSummary>,
}

pub(crate) fn simulate(args: SimulateArgs) -> Result<()> {
    if let Some(target) = &args.rerun {
        return simulate_in_rerun(&args, target);
    }
    let (scene, note) = args.input.load_run(&args.run)?;
    if let Some(note) = note {
        eprintln!("{note}");
    }
    // Ctrl-C and SIGTERM stop the run cleanly; what was measured is still printed.
    let stop = stop_flag();
    let mut engine = Engine::new(&scene).context("initial state")?;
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
            Some(Recorder::create_with(
                &path,
                &scene,
                mode,
                args.snapshot_every,
            )?)
        }
    };
    let mut control = Control {
        inner: Fanout(Observer::new(&scene), recorder),
        stop,
        progress,
        collisions: 0,
    };
    let start = Instant::now();
    let end = engine.run(scene.duration, &mut control);
    let wall = start.elapsed().as_secs_f64();
    let ended = engine.finish(&mut control);
    if let Some(p) = &mut control.progress {
        p.draw(engine.now(), control.collisions, true);
        eprintln!();
    }
    let Fanout(observer, mut recorder) = control.inner;
    let recorded = recorder.as_mut().map(|r| r.finish());
    let end = end?;
    let recorded = match recorded {
        Some(Ok(s)) => Some(s),
        Some(Err(e)) => return Err(anyhow::Error::new(e).context("recording failed, run stopped")),
        None => None,
    };
    ended?;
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

pub(crate) fn engine_json(s: &EngineStats, bytes: f64) -> EngineJson {
    EngineJson {
        events_popped: s.popped,
        cell_crossings: s.crossings,
        stale_predictions: s.stale,
        rejected_predictions: s.rejected,
        collisions_total: s.total_collisions(),
        bytes_per_particle: bytes,
    }
}
