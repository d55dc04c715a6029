//! `vibrobox state`: every disk at one instant, rebuilt from a recording.

use anyhow::Result;
use clap::Args;
use serde::Serialize;
use std::path::PathBuf;
use vibrobox::record::{self};

#[derive(Args)]
pub(crate) struct StateArgs {
    /// The recording (.mcap); or a recording and its continuations in order (`simulate
    /// --continue`), read as one run.
    #[arg(required = true, num_args = 1..)]
    pub(crate) files: Vec<PathBuf>,
    /// Simulated time (s).
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) at: f64,
    /// JSON output.
    #[arg(long, conflicts_with = "csv")]
    pub(crate) json: bool,
    /// CSV output (id,x,y,vx,vy; SI units, y from the piston's highest position as everywhere;
    /// the text and JSON outputs also give the piston and the phase).
    #[arg(long)]
    pub(crate) csv: bool,
}

pub(crate) fn state_cmd(args: StateArgs) -> Result<()> {
    if !args.at.is_finite() || args.at < 0.0 {
        anyhow::bail!(
            "--at: expected a time ≥ 0 s, found {}",
            vibrobox::model::scene::num(args.at)
        );
    }
    let (state, from) = record::state_at_run(&args.files, args.at)?;
    let t = args.at;
    let info = record::Reader::open(args.files.last().expect("clap requires one"))?.info;
    let (_, drive) = record::source::geometry_of(&info);
    let piston = drive.map(|d| (d.state(t), d.phase(t)));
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
            /// Where y is measured from.
            y_origin: &'static str,
            /// The piston's position and velocity, and the drive's phase (vibrated boxes).
            piston_y: Option<f64>,
            piston_vy: Option<f64>,
            phase: Option<f64>,
            lid: Option<f64>,
            x: Vec<f64>,
            y: Vec<f64>,
            vx: Vec<f64>,
            vy: Vec<f64>,
        }
        let mut o = Out {
            time: t,
            from_snapshot: from,
            y_origin: origin(drive.is_some()),
            piston_y: piston.map(|p| p.0 .0),
            piston_vy: piston.map(|p| p.0 .1),
            phase: piston.map(|p| p.1),
            lid: info.lid,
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
            "# {} disks at t = {} s (rebuilt from the snapshot at {} s)",
            state.len(),
            vibrobox::model::scene::num(t),
            vibrobox::model::scene::num(from)
        );
        println!("# y from {}", origin(drive.is_some()));
        if let (Some(((y, v), phase)), Some(d), Some(lid)) = (piston, drive, info.lid) {
            println!(
                "# piston at y = {y:.6} m, v_y = {v:.6} m/s, phase φ = {phase:.4} (0: lowest, 1/2: highest); it moves in [{}, 0] m, the lid is at y = {} m",
                vibrobox::model::scene::num(-d.amplitude),
                vibrobox::model::scene::num(lid)
            );
        }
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

/// The origin of y, as every output names it.
fn origin(vibrated: bool) -> &'static str {
    if vibrated {
        "the piston's highest position"
    } else {
        "the periodic box's lower edge"
    }
}
