//! `vibrobox export frames`: a recording's samples as text that OVITO (and most particle
//! tools) read, for users without Python: extended XYZ or a LAMMPS text dump.

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use std::io::Write;
use std::path::PathBuf;
use vibrobox::record::{Event, RecordError, Source};

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FrameFormat {
    /// Extended XYZ (`Lattice`, `Origin`, `pbc`, `Properties=species:S:1:pos:R:3:velo:R:3:radius:R:1`).
    Xyz,
    /// LAMMPS text dump (`ITEM: ATOMS id type x y z vx vy vz radius`).
    LammpsDump,
}

#[derive(Args)]
pub struct ExportFramesArgs {
    /// The recording (.mcap).
    pub file: PathBuf,
    /// Every K-th sample (K ≥ 1; a recording of snapshots alone holds only its stored ones).
    #[arg(long, value_name = "K", default_value_t = 1)]
    pub every: u64,
    /// Output format.
    #[arg(long, value_enum, default_value = "xyz")]
    pub format: FrameFormat,
    /// Output file (default: the recording's name with .xyz or .lammpstrj).
    #[arg(long, short)]
    pub out: Option<PathBuf>,
}

pub fn export_frames(a: ExportFramesArgs) -> Result<()> {
    if a.every == 0 {
        bail!("--every: expected a whole number ≥ 1, found 0");
    }
    let out = a.out.clone().unwrap_or_else(|| {
        a.file.with_extension(match a.format {
            FrameFormat::Xyz => "xyz",
            FrameFormat::LammpsDump => "lammpstrj",
        })
    });
    if out == a.file || vibrobox::study::simulate::same_file(&out, &a.file) {
        bail!("--out {}: that is the recording itself", out.display());
    }
    let mut src = Source::open(&a.file)?.whole_run();
    let info = src.info.clone();
    let (y_low, y_high, pbc_y) = match (info.lid, info.amplitude, info.periodic_height) {
        (Some(lid), Some(amp), _) => (-amp, lid, false),
        (_, _, Some(h)) => (0.0, h, true),
        _ => bail!("{}: the recording names no box", a.file.display()),
    };
    let (w, r, d) = (info.width, 0.5 * info.diameter, info.diameter);
    let file =
        std::fs::File::create(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut f = std::io::BufWriter::new(file);
    let mut frames = 0u64;
    while let Some(ev) = src.next_event() {
        let (index, time) = match ev {
            Ok(Event::Sample {
                index,
                time,
                last: false,
                ..
            }) => (index, time),
            Ok(_) => continue,
            Err(e @ RecordError::Damaged { .. }) => {
                if src.started() {
                    eprintln!("warning: {e}; exported the frames before it");
                    break;
                }
                continue;
            }
            Err(e) => return Err(e.into()),
        };
        if !index.is_multiple_of(a.every) {
            continue;
        }
        let state = src.state().expect("a sample has a state");
        let (piston, phase) = src.drive_at(time);
        let n = state.len();
        match a.format {
            FrameFormat::Xyz => {
                writeln!(f, "{n}")?;
                write!(
                    f,
                    "Lattice=\"{w:e} 0 0 0 {:e} 0 0 0 {d:e}\" Origin=\"0 {y_low:e} {:e}\" pbc=\"T {} F\" Properties=species:S:1:pos:R:3:velo:R:3:radius:R:1 Time={time:e} sample={index}",
                    y_high - y_low,
                    -0.5 * d,
                    if pbc_y { "T" } else { "F" }
                )?;
                if let (Some((py, pv)), Some(ph)) = (piston, phase) {
                    write!(f, " phase={ph:e} piston_y={py:e} piston_v={pv:e}")?;
                }
                writeln!(f)?;
                for i in 0..n {
                    let (p, v) = state.wrapped_at(i, time);
                    writeln!(f, "D {:e} {:e} 0 {:e} {:e} 0 {r:e}", p.x, p.y, v.x, v.y)?;
                }
            }
            FrameFormat::LammpsDump => {
                // As LAMMPS writes it with `dump_modify time yes`: the time first.
                writeln!(f, "ITEM: TIME\n{time:e}\nITEM: TIMESTEP\n{index}")?;
                writeln!(f, "ITEM: NUMBER OF ATOMS\n{n}")?;
                writeln!(
                    f,
                    "ITEM: BOX BOUNDS pp {} pp\n0 {w:e}\n{y_low:e} {y_high:e}\n{:e} {:e}",
                    if pbc_y { "pp" } else { "ff" },
                    -0.5 * d,
                    0.5 * d
                )?;
                writeln!(f, "ITEM: ATOMS id type x y z vx vy vz radius")?;
                for i in 0..n {
                    let (p, v) = state.wrapped_at(i, time);
                    writeln!(
                        f,
                        "{} 1 {:e} {:e} 0 {:e} {:e} 0 {r:e}",
                        i + 1,
                        p.x,
                        p.y,
                        v.x,
                        v.y
                    )?;
                }
            }
        }
        frames += 1;
    }
    f.flush()
        .with_context(|| format!("cannot write {}", out.display()))?;
    println!(
        "{}: {frames} frames ({} disks, every {} samples)",
        out.display(),
        info.count,
        a.every
    );
    Ok(())
}
