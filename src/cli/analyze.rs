//! `vibrobox analyze`: the paper's quantities recomputed from a recording.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args)]
pub(crate) struct AnalyzeArgs {
    /// The recording (.mcap); or a recording and its continuations in order (`simulate
    /// --continue`), read as one run.
    #[arg(required = true, num_args = 1..)]
    pub(crate) files: Vec<PathBuf>,
    /// Transient cycles left out (default: the recorded scene's).
    #[arg(long)]
    pub(crate) skip_cycles: Option<f64>,
    /// Phases of the height profiles, comma-separated (decimals or fractions such as 2/3).
    #[arg(long, value_delimiter = ',', default_value = "0,0.3,2/3", value_parser = parse_phase)]
    pub(crate) phases: Vec<f64>,
    /// Strip height for the profiles (m).
    #[arg(long, default_value_t = 2e-3)]
    pub(crate) strip: f64,
    /// Phase bins of the kinetic energy against phase.
    #[arg(long, default_value_t = 50)]
    pub(crate) phase_bins: usize,
    /// Print the report as JSON (same keys as `simulate --json`, plus the profiles).
    #[arg(long)]
    pub(crate) json: bool,
    /// Write CSV tables into this folder.
    #[arg(long)]
    pub(crate) csv: Option<PathBuf>,
    /// Write the figures (SVG and PNG) into this folder.
    #[arg(long)]
    pub(crate) plots: Option<PathBuf>,
    /// Cores to analyse on (default: all). The recording is cut at keyframes and the parts
    /// analysed side by side; the report is the sequential pass', bit for bit, at any J.
    #[arg(long, short = 'j', value_name = "J")]
    pub(crate) jobs: Option<usize>,
    /// How the figures are drawn.
    #[arg(long, value_enum, default_value = "screen")]
    pub(crate) style: super::common::FigureStyle,
}

/// A phase as a decimal (`0.3`) or a fraction (`2/3`, exactly 2.0 / 3.0).
fn parse_phase(s: &str) -> Result<f64, String> {
    let bad = || format!("expected a phase such as 0.3 or 2/3, found `{s}`");
    match s.split_once('/') {
        Some((a, b)) => {
            let (a, b): (f64, f64) = (
                a.trim().parse().map_err(|_| bad())?,
                b.trim().parse().map_err(|_| bad())?,
            );
            Ok(a / b)
        }
        None => s.trim().parse().map_err(|_| bad()),
    }
}

pub(crate) fn analyze_cmd(args: AnalyzeArgs) -> Result<()> {
    args.style.apply();
    // The last file's scene is the whole run's; messages name it.
    let file = args.files.last().expect("clap requires one").clone();
    let opts = vibrobox::observe::profiles::AnalyzeOptions {
        skip_cycles: args.skip_cycles,
        profile_phases: args.phases.clone(),
        strip: args.strip,
        phase_bins: args.phase_bins,
        jobs: super::common::jobs(args.jobs),
    };
    // The options are checked against the recorded scene first, so that a bad one gets its
    // own message (the library checks them again).
    let scene = vibrobox::record::Reader::open(&file)?
        .info
        .scene()
        .map_err(|e| anyhow::anyhow!("{}: recorded scene: {e}", file.display()))?;
    opts.check(&scene)?;
    let start = Instant::now();
    let r = vibrobox::observe::profiles::analyze_run(&args.files, &opts)?;
    let wall = start.elapsed().as_secs_f64();
    for n in &r.notes {
        eprintln!("note: {n}");
    }
    if let Some(d) = &r.replay.damage {
        eprintln!("warning: {d}; analysed the intact part");
    } else if !r.replay.complete {
        // Cut at a record boundary (a chunk's end, say): nothing reads as damaged, but the
        // final snapshot is missing (issue 32, row 5).
        eprintln!(
            "warning: {}: the recording ends at t = {} s without its final snapshot (cut short); analysed the {:.2} cycles it holds",
            file.display(),
            vibrobox::model::scene::num(r.replay.end.max(r.measured.measured_time)),
            r.measured.measured_cycles
        );
    }
    if r.measured.measured_cycles <= 0.0 {
        anyhow::bail!(
            "{}: no complete cycle after the transient to analyse",
            file.display()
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
        if let Some(h) = &r.impacts {
            let mut t =
                String::from("speed_from_mps,speed_to_mps,lid,piston,disk_disk,piston_arrival\n");
            for k in 0..h.lid.len() {
                let from = if k == 0 { 0.0 } else { h.edges[k - 1] };
                let to = h.edges.get(k).copied().unwrap_or(f64::INFINITY);
                t += &format!(
                    "{from:e},{to:e},{},{},{},{}\n",
                    h.lid[k],
                    h.piston[k],
                    h.disk[k],
                    h.arrival.get(k).copied().unwrap_or(0)
                );
            }
            std::fs::write(dir.join("impact_speeds.csv"), t)?;
        }
        for p in &r.profiles {
            let mut t = String::from(
                "y_above_piston_top_m,disks,disks_err,kinetic_J,kinetic_err_J,hydrodynamic_J,hydrodynamic_err_J,thermal_J,thermal_err_J,hydrodynamic_corrected_J,hydrodynamic_ensemble_J\n",
            );
            for k in 0..p.y.len() {
                t += &format!(
                    "{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}\n",
                    p.y[k],
                    p.density[k],
                    p.density_err[k],
                    p.kinetic[k],
                    p.kinetic_err[k],
                    p.hydrodynamic[k],
                    p.hydrodynamic_err[k],
                    p.thermal[k],
                    p.thermal_err[k],
                    p.hydrodynamic_corrected[k],
                    p.hydrodynamic_ensemble[k]
                );
            }
            std::fs::write(dir.join(format!("profile_phase_{:.3}.csv", p.phase)), t)?;
        }
    }
    if let Some(dir) = &args.plots {
        let files = vibrobox::study::figures::analyze(&args.files, &r, dir)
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
        file.display(),
        m.measured_cycles,
        wall
    );
    use vibrobox::observe::table;
    for r in table::wall_rows(m)
        .into_iter()
        .chain([table::temperature_row(m)])
    {
        println!("{r}");
    }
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
    if let Some(h) = &r.impacts {
        // The share of lid impacts faster than the law's v0 (r(v)), or than V/10.
        use vibrobox::model::restitution::Restitution;
        let v = match scene.restitution {
            Restitution::Velocity { v0, .. } => v0,
            _ => 0.1 * r.velocity,
        };
        let all: u64 = h.lid.iter().sum();
        let (above, edge) =
            vibrobox::observe::impacts::ImpactSpeeds::at_or_above(&h.lid, &h.edges, v);
        let median = match vibrobox::observe::impacts::ImpactSpeeds::median_bin(&h.lid) {
            Some((k, _)) if k > 0 => h.edges[k - 1],
            _ => 0.0,
        };
        println!(
            "  lid impacts: {all}, median speed in the bin from {:.3} m/s; {:.1}% at or above {:.3} m/s (impact_speeds.csv with --csv)",
            median,
            100.0 * above as f64 / all.max(1) as f64,
            edge
        );
    }
    for p in &r.profiles {
        let (k, kv) = p
            .kinetic
            .iter()
            .enumerate()
            .fold((0, f64::MIN), |a, (i, &v)| if v > a.1 { (i, v) } else { a });
        let hyd: f64 = p.hydrodynamic.iter().sum();
        let cor: f64 = p.hydrodynamic_corrected.iter().sum();
        let ens: f64 = p.hydrodynamic_ensemble.iter().sum();
        let tot: f64 = p.kinetic.iter().sum();
        println!(
            "  profile at φ = {:.3}: peak {:.3e} J per strip at y = {:.1} mm (from the piston's highest position); hydrodynamic share {:.2} per instant, {:.2} corrected for the strips' disk counts, {:.2} from the mean flow over cycles",
            p.phase,
            kv,
            1e3 * p.y[k],
            hyd / tot,
            cor / tot,
            ens / tot
        );
    }
    Ok(())
}
