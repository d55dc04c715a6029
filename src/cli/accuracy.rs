//! `vibrobox accuracy`: speed against accuracy, where methods fail, and the evidence for the
//! collapse guard's defaults ([`vibrobox::study::accuracy`]); `vibrobox export lammps`: the
//! scene as a LAMMPS input.

use super::common::*;
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use std::path::PathBuf;
use vibrobox::study::accuracy::{self, lammps, Options};

#[derive(Args)]
pub struct AccuracyArgs {
    /// The reduced protocol (short runs, two DEM runs; a few minutes on two cores).
    #[arg(long)]
    pub quick: bool,
    /// Output folder: ACCURACY.md, figures/, lammps/ (default: accuracy, or accuracy-quick).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Runs at once (default: the machine's cores).
    #[arg(long, short)]
    pub jobs: Option<usize>,
    /// No progress lines.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn accuracy_cmd(args: AccuracyArgs) -> Result<()> {
    let out = args.out.clone().unwrap_or_else(|| {
        PathBuf::from(if args.quick {
            "accuracy-quick"
        } else {
            "accuracy"
        })
    });
    let mut command = String::from("vibrobox accuracy");
    if args.quick {
        command.push_str(" --quick");
    }
    if let Some(o) = &args.out {
        command.push_str(&format!(" --out {}", o.display()));
    }
    let have_lammps = lammps::lammps_available();
    if !have_lammps {
        eprintln!(
            "note: `{}` was not found: the DEM (LAMMPS) series is skipped, and the report says so \
             (install Debian's `lammps`, or set VIBROBOX_LMP)",
            lammps::lmp_program()
        );
    }
    let opts = Options {
        quick: args.quick,
        out: out.clone(),
        jobs: jobs(args.jobs),
        command,
        lammps: have_lammps,
    };
    let quiet = args.quiet;
    let report = accuracy::run(&opts, |k, n, label| {
        if !quiet {
            eprintln!("[{k}/{n}] {label}");
        }
    })?;
    println!(
        "{} figures → {}",
        report.figures.len(),
        out.join("ACCURACY.md").display()
    );
    Ok(())
}

#[derive(Args)]
pub struct ExportArgs {
    #[command(subcommand)]
    pub what: ExportWhat,
}

/// `--contact`.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ContactArg {
    /// Hookean spring-dashpot: a constant restitution.
    Hooke,
    /// Hertzian contact with viscoelastic damping: 1 − e ∝ v^(1/5), e(v0) = r0.
    Hertz,
}

#[derive(Subcommand)]
pub enum ExportWhat {
    /// The scene as a LAMMPS input (in.lammps, scene.data): soft frictionless disks with the
    /// Hookean spring-dashpot of the same constant restitution (`--contact hooke`), or for
    /// r(v) a Hertzian contact with viscoelastic damping calibrated to e(v0) = r0
    /// (`--contact hertz`), the two-parabola piston, the run's initial state; run it with
    /// `lmp -in in.lammps -log log.lammps`
    Lammps(ExportLammpsArgs),
    /// A recording's samples as extended XYZ or a LAMMPS text dump (both read by OVITO), for
    /// users without Python: `export frames RUN.mcap --every 20 --format xyz`
    Frames(super::export::ExportFramesArgs),
}

#[derive(Args)]
pub struct ExportLammpsArgs {
    #[command(flatten)]
    pub input: SceneInput,
    #[command(flatten)]
    pub run: RunInput,
    /// The contact law: `hooke` (constant r) or `hertz` (r(v): viscoelastic, 1 − e ∝ v^(1/5)).
    #[arg(long, value_enum, default_value = "hooke")]
    pub contact: ContactArg,
    /// Normal stiffness k_n: N/m for hooke (default 1e5), Pa for hertz (default 1e9).
    #[arg(long)]
    pub stiffness: Option<f64>,
    /// Time steps per disk-disk contact (t_c/dt).
    #[arg(long, default_value_t = 25.0)]
    pub steps_per_contact: f64,
    /// Output folder.
    #[arg(long, default_value = "lammps")]
    pub out: PathBuf,
    /// Also run `lmp` there and print what it measured.
    #[arg(long)]
    pub run_lammps: bool,
}

pub fn export_cmd(args: ExportArgs) -> Result<()> {
    let a = match args.what {
        ExportWhat::Lammps(a) => a,
        ExportWhat::Frames(a) => return super::export::export_frames(a),
    };
    let (scene, note) = a.input.load_run(&a.run)?;
    if let Some(n) = note {
        eprintln!("{n}");
    }
    let contact = match a.contact {
        ContactArg::Hooke => lammps::Contact::Hooke,
        ContactArg::Hertz => lammps::Contact::Hertz,
    };
    let settings = lammps::DemSettings {
        contact,
        stiffness: a
            .stiffness
            .unwrap_or_else(|| lammps::default_stiffness(contact)),
        steps_per_contact: a.steps_per_contact,
    };
    let ex = lammps::export(&scene, settings)?;
    ex.write(&a.out)?;
    println!(
        "{}: in.lammps, scene.data ({} disks; {}, k_n = {:e} {}, t_c = {:.3e} s disk-disk and {:.3e} s wall{}, dt = {:.3e} s, {} steps a cycle, {} + {} cycles)",
        a.out.display(),
        scene.count,
        match contact {
            lammps::Contact::Hooke => "Hookean",
            lammps::Contact::Hertz => "Hertzian viscoelastic",
        },
        settings.stiffness,
        match contact {
            lammps::Contact::Hooke => "N/m",
            lammps::Contact::Hertz => "Pa",
        },
        ex.contact_disk,
        ex.contact_wall,
        match contact {
            lammps::Contact::Hooke => "",
            lammps::Contact::Hertz => " at 2V",
        },
        ex.dt,
        ex.steps_per_cycle,
        ex.skip_cycles,
        ex.cycles
    );
    if a.run_lammps {
        let r = lammps::run(&scene, settings, &a.out).context("running LAMMPS")?;
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "run: cd {} && lmp -in in.lammps -log log.lammps",
            a.out.display()
        );
    }
    Ok(())
}
