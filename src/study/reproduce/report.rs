//! `REPRODUCTION.md`: the protocol, the claims with their verdicts, how they are measured, the
//! figures and the sweep tables.

use super::diagnosis::Diagnosis;
use super::points::num;
use super::{Claim, Options, Table};
use std::fmt::Write as _;

/// The counts and times of a reproduction, for the report.
pub(super) struct Totals {
    /// Points of all sweeps, and those simulated by this invocation.
    pub(super) points: usize,
    pub(super) ran_now: usize,
    pub(super) collisions: u64,
    /// The points' simulation wall times summed, and this invocation's wall time (s).
    pub(super) simulation_seconds: f64,
    pub(super) wall_seconds: f64,
    /// The independent model's runs present, and LAMMPS's loop time over them (s).
    pub(super) dem_runs: usize,
    pub(super) dem_seconds: f64,
}

/// The report, in Markdown; `figures` are (stem, caption) of each figure in `figures/`.
pub(super) fn markdown(
    opts: &Options,
    tables: &[Table],
    claims: &[Claim],
    diagnoses: &[Diagnosis],
    figures: &[(String, String)],
    totals: &Totals,
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# McNamara & Falcon, reproduced with vibrobox ({} protocol)\n",
        opts.protocol.name
    );
    let _ = writeln!(
        s,
        "Made by `{}` (vibrobox {}, git {}). Every number below is measured from the recordings in `sweeps/`; the sweep files there rerun any part with `vibrobox sweep`.\n",
        opts.command,
        env!("CARGO_PKG_VERSION"),
        option_env!("VIBROBOX_GIT_REV").unwrap_or("unknown"),
    );
    protocol(&mut s, opts, totals);
    let _ = writeln!(s, "{}\n", super::points::RULE);
    claims_table(&mut s, claims);
    diagnosis_section(&mut s, diagnoses);
    let _ = writeln!(s, "{}", DEFINITIONS);
    let _ = writeln!(s, "## Figures\n");
    for (stem, caption) in figures {
        let _ = writeln!(s, "{caption}\n\n![{stem}](figures/{stem}.png)\n");
    }
    let _ = writeln!(s, "## Tables\n");
    for (name, sw, rows) in tables {
        let _ = writeln!(
            s,
            "- `{name}`: {} points, `{}` (sweep file `sweeps/{name}.toml`)",
            rows.len(),
            sw.out
                .join("results.csv")
                .strip_prefix(&opts.out)
                .unwrap_or(&sw.out)
                .display()
        );
    }
    s
}

/// The protocol against the paper's, and what this invocation ran.
fn protocol(s: &mut String, opts: &Options, totals: &Totals) {
    let Totals {
        points,
        ran_now,
        collisions,
        simulation_seconds,
        wall_seconds,
        dem_runs,
        dem_seconds,
    } = *totals;
    let p = &opts.protocol;
    let _ = writeln!(s, "## Protocol\n");
    let _ = writeln!(s, "| | this run | the paper |\n|---|---|---|");
    let _ = writeln!(
        s,
        "| cycles per point | {} (first {} skipped) | 6400 |",
        num(p.cycles),
        num(p.skip_cycles.min(0.25 * p.cycles).round())
    );
    let _ = writeln!(
        s,
        "| layers n | {} | about 0.25 to 12 |",
        nums(&p.layers, 1.0)
    );
    let _ = writeln!(
        s,
        "| V (m/s), Figs. 5, 7, 8 | {} | 0.8 to 3, steps of 0.2 |",
        nums(&p.velocities, 1.0)
    );
    let _ = writeln!(
        s,
        "| V (m/s), exponent fits | {} | eleven, 1 to 3 |",
        nums(&p.fit_velocities, 1.0)
    );
    let _ = writeln!(
        s,
        "| h − h0 (cm) | {} at n = {} | 0.5 to 5, steps of 0.5 |",
        nums(&p.gaps, 100.0),
        nums(&p.gap_layers, 1.0)
    );
    let _ = writeln!(s, "| phase-resolved runs | n = 5, V = 1, 2, 3 m/s, {} cycles, every collision recorded | 100 cycles |", num(p.profile_cycles));
    let _ = writeln!(
        s,
        "| seeds | 1 (every sweep){} | one run a point |",
        if p.seeds.is_empty() {
            String::new()
        } else {
            format!(
                "; also {} at n = {}, the exponent fits' V",
                p.seeds
                    .iter()
                    .map(|s| s.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                nums(&p.seed_layers, 1.0)
            )
        }
    );
    if !p.dem_velocities.is_empty() {
        let _ = writeln!(
            s,
            "| independent model | LAMMPS, Hertzian contact with viscoelastic damping (`export lammps --contact hertz`), n = {}, V = {} m/s, {} cycles (first {} skipped): {dem_runs} of {} runs, {:.0} s of LAMMPS's loop time (one core each) | — |",
            num(p.dem_layers),
            nums(&p.dem_velocities, 1.0),
            num(p.dem_cycles),
            num(p.dem_skip_cycles),
            p.dem_velocities.len(),
            dem_seconds
        );
    }
    let _ = writeln!(
        s,
        "\n{points} runs, {:.3e} collisions simulated; the points' simulations took {:.0} s of worker time (each point's wall time, summed), and this invocation {:.0} s of wall time on {} worker(s) ({}), running {ran_now} of the {points} points (the others were complete from an earlier invocation and were reused, not rerun).\n",
        collisions as f64,
        simulation_seconds,
        wall_seconds,
        opts.jobs,
        machine()
    );
}

/// Each claim with its measurement, criterion and verdict, and how many hold.
fn claims_table(s: &mut String, claims: &[Claim]) {
    let _ = writeln!(s, "## Claims\n");
    let _ = writeln!(s, "Each claim of the paper's text, what was measured (± one standard error: block averages over cycles for the quantities, least squares for the exponents), the criterion used, and whether it holds. A claim that does not hold is a finding, reported as measured.\n");
    let _ = writeln!(
        s,
        "| Fig. | the paper says | measured | criterion | holds |\n|---|---|---|---|---|"
    );
    for c in claims {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |",
            cell(c.figure),
            cell(c.paper),
            cell(&c.measured),
            cell(c.criterion),
            match c.holds {
                Some(true) => "**yes**",
                Some(false) => "**no**",
                None => "not judged (no data)",
            }
        );
    }
    let held = claims.iter().filter(|c| c.holds == Some(true)).count();
    let _ = writeln!(
        s,
        "\n{held} of {} claims hold by their criterion.\n",
        claims.len()
    );
}

/// For each claim that does not hold: the evidence on its cause, and the conclusion.
fn diagnosis_section(s: &mut String, diagnoses: &[Diagnosis]) {
    if diagnoses.is_empty() {
        return;
    }
    let _ = writeln!(s, "## Why the claims that fail do not hold\n");
    let _ = writeln!(s, "For each claim that fails, the evidence that separates its possible causes: the criterion (how the paper's words were made a test), the statistics (run length, and distance from the criterion in standard errors), our model (the same points with the collapse guard's threshold ten times lower, the share of impacts the guard altered where the recording holds every collision, and the box width), or a real disagreement with the paper. The evidence is measured from the same sweeps; the conclusion follows from it by the rule stated in `src/study/reproduce/diagnosis.rs`.\n");
    for d in diagnoses {
        let _ = writeln!(s, "### Fig. {}: {}\n", d.figure, d.paper);
        for e in &d.evidence {
            let _ = writeln!(s, "- {e}");
        }
        let _ = writeln!(s, "\n**Conclusion.** {}\n", d.conclusion);
    }
}

fn machine() -> String {
    let cpu = crate::study::bench::cpu_model().unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{cores} cores, {cpu}")
}

/// How the report measures what the paper describes in words.
const DEFINITIONS: &str = "## How the claims are measured

- **Quantities** (per point): P is the momentum the lid receives per unit time and length; C_up and C_low the lid and piston collision rates; T the mean kinetic energy per disk, sampled 20 times per cycle; ΔI_up = P·L/C_up. The first three sweeps record snapshots and per-cycle statistics only and take these from the `/stats` channel (equal to the full replay to 1e-9); the phase-resolved sweep records every collision and replays it exactly.
- **Exponents** θ are least-squares slopes of log X against log p over the points named, with the slope's standard error from the residuals; \"n ≥ 3\" fits use every layer count from 3 up.
- **Fig. 4**: the mean area fraction of disks whose centres lie within 4 mm (two diameters) of the lid, over the snapshots after the transient (all at phase 0, the piston's lowest point). A hard-disk fluid at area fraction 0.2 is dilute (Henderson's Z = 1.6) and at 0.4 dense (Z = 2.8).
- **Figs. 9–11**: kinetic energy at 50 phases per cycle from the exact state at those instants; strips of 2 mm, each disk's energy split between strips by the area of the disk in each. The hydrodynamic energy of a strip is ½·|⟨Σ w·m·v⟩|²/⟨Σ w·m⟩, the strip's mean velocity (as the paper's caption says: \"averaging the velocities of all particles found in each strip\") taken over every instant at that phase; thermal = kinetic − hydrodynamic. Taken at each instant and then averaged, as reports before 2026-12-24 did, it reads E_thermal/N of a strip of N disks as hydrodynamic, so a strip holding one disk was all \"hydrodynamic\"; over M instants the bias is E_thermal/(N·M), and a flow that changes from cycle to cycle counts as thermal. \"Near the piston\" is the strips from the piston upward that together hold 5% of the disks (at least two strips).
- **Criteria** are fixed in the code (`src/study/reproduce/`), not tuned to the data; each is stated beside its claim.
";

/// A Markdown table cell: `|` escaped.
fn cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// Numbers as a comma-separated list, each multiplied by `scale`.
fn nums(v: &[f64], scale: f64) -> String {
    v.iter()
        .map(|x| num(scale * x))
        .collect::<Vec<_>>()
        .join(", ")
}
