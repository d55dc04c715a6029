//! The `vibrobox` command line: one module per subcommand; this file declares the commands
//! and dispatches. Each command's module parses its arguments (clap), calls the library, and
//! renders the result; errors go up as `anyhow` and [`main`](crate) prints them.

use clap::{Parser, Subcommand};

mod accuracy;
mod analyze;
mod bench;
mod common;
mod export;
mod fit;
mod inspect;
pub(crate) mod interrupt;
mod reproduce;
mod scene;
mod simulate;
mod state;
mod sweep;
mod verify;
mod view;

#[derive(Parser)]
#[command(
    name = "vibrobox",
    version,
    about = "Event-driven simulation of vibrated granular gases (McNamara & Falcon)"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene (the paper's scene when none is given) and print what it measured.
    Simulate(simulate::SimulateArgs),
    /// Print the default scene as commented TOML, or a scene file resolved and validated.
    Scene(scene::SceneArgs),
    /// Run the standard workloads and print collisions per second.
    Bench(bench::BenchArgs),
    /// Describe and check a recording: scene, channels, counts, time span, bytes per event;
    /// every snapshot rebuilt from its predecessor; where a damaged file breaks.
    Inspect(inspect::InspectArgs),
    /// Prove a recording is this program's output: run its scene and seed again with this
    /// build and compare every collision, snapshot and /stats record (or name the first that
    /// differs, and why).
    Verify(verify::VerifyArgs),
    /// Print every disk at time T, rebuilt from a recording.
    State(state::StateArgs),
    /// Recompute the paper's quantities from a recording: pressures, rates, temperature, and
    /// kinetic energy against phase and height (from the exact state at those instants).
    Analyze(analyze::AnalyzeArgs),
    /// Fit power laws X ∝ p^θ for T, C_up, C_low and P across recordings (p = V, n or h − h0).
    Fit(fit::FitArgs),
    /// Run a grid of scenes (a sweep file): one recording and result per point, in parallel,
    /// resumable, splittable with --shard; gathers results.csv / results.json.
    Sweep(sweep::SweepArgs),
    /// Run the sweeps behind every figure of McNamara & Falcon and write REPRODUCTION.md: each
    /// claim of the paper measured from the recordings, with its error and a verdict.
    Reproduce(reproduce::ReproduceArgs),
    /// Chart speed against accuracy (collapse guards, run length, soft-sphere DEM in LAMMPS),
    /// find where each method fails, and write ACCURACY.md: the evidence for the defaults.
    Accuracy(accuracy::AccuracyArgs),
    /// Write for other tools: `export lammps` (a scene as soft-sphere DEM input), `export
    /// frames` (a recording's samples as extended XYZ or a LAMMPS dump).
    Export(accuracy::ExportArgs),
    /// Stream a recording (or, with `live`, a run as it goes) to the Rerun viewer: hands over
    /// to `vibrobox-view` (tools/view), e.g. `vibrobox view REC.mcap --save out.rrd`.
    #[command(disable_help_flag = true)]
    View {
        /// Arguments for vibrobox-view (`vibrobox view --help` shows its help).
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<std::ffi::OsString>,
    },
}

impl Cli {
    /// Run the chosen command.
    pub fn run(self) -> anyhow::Result<()> {
        match self.command {
            Command::Simulate(a) => simulate::simulate(a),
            Command::Scene(a) => scene::scene_cmd(a),
            Command::Bench(a) => bench::bench(a),
            Command::Inspect(a) => inspect::inspect(a),
            Command::Verify(a) => verify::verify_cmd(a),
            Command::State(a) => state::state_cmd(a),
            Command::Analyze(a) => analyze::analyze_cmd(a),
            Command::Fit(a) => fit::fit_cmd(a),
            Command::Sweep(a) => sweep::sweep_cmd(a),
            Command::Reproduce(a) => reproduce::reproduce_cmd(a),
            Command::Accuracy(a) => accuracy::accuracy_cmd(a),
            Command::Export(a) => accuracy::export_cmd(a),
            Command::View { args } => view::hand_over(args),
        }
    }
}
