//! `vibrobox bench`: the standard workloads, the recording costs and the memory floor.

use super::common::*;
use anyhow::Result;
use clap::Args;
use serde::Serialize;
use std::sync::atomic::AtomicBool;

#[derive(Args)]
pub(crate) struct BenchArgs {
    /// Instead of the engine workloads: time `reproduce --quick` from scratch (in a temporary
    /// folder) and print its wall time, runs and collisions.
    #[arg(long)]
    pub(crate) reproduce: bool,
    /// Shorter runs and no N = 262144 workload.
    #[arg(long)]
    pub(crate) quick: bool,
    /// Also run N = 1048576.
    #[arg(long)]
    pub(crate) large: bool,
    /// Instead of the engine workloads: measure random memory access on this machine over
    /// regions the size of each workload's arrays (one miss at a time, and 32 chains of misses
    /// in flight), and say how many random cache lines per collision the log-N goal leaves at
    /// each N.
    #[arg(long)]
    pub(crate) memory: bool,
    /// Instead of the engine workloads: build the peer (the 2-D port of Smallenburg's EDMD)
    /// from its sources and run it and `vibrobox simulate` side by side, as whole processes on
    /// one core, for the same workload and about the same collisions; print both rates and
    /// their ratio.
    #[arg(long)]
    pub(crate) vs_peer: bool,
    /// Instead of the engine workloads: the recording's costs at n = 5 and 10 (200 cycles; 20
    /// with --quick): bytes per collision (whole file and by channel), the recording's wall
    /// time against a run without one, decode and rebuild rates, and `analyze` against the run
    /// — all measured in this call.
    #[arg(long)]
    pub(crate) recording: bool,
    /// The peer's source folder (with `mdCell.c` and its Makefile); default: the folder in
    /// VIBROBOX_PEER.
    #[arg(long, value_name = "DIR")]
    pub(crate) peer: Option<std::path::PathBuf>,
    /// Disk counts of the side-by-side runs.
    #[arg(long, value_delimiter = ',', default_values_t = [4096usize, 16384, 262144])]
    pub(crate) sizes: Vec<usize>,
    /// Collisions of each side-by-side run (each program).
    #[arg(long, default_value_t = 40_000_000, value_parser = clap::value_parser!(u64).range(1000..))]
    pub(crate) collisions: u64,
    /// Print the results as JSON.
    #[arg(long)]
    pub(crate) json: bool,
}

use vibrobox::study::bench::cpu_name;

/// `bench --vs-peer`: the side-by-side table.
fn bench_vs_peer(args: &BenchArgs) -> Result<()> {
    use vibrobox::study::peer::Peer;
    let dir = args
        .peer
        .clone()
        .or_else(|| std::env::var_os("VIBROBOX_PEER").map(std::path::PathBuf::from))
        .ok_or_else(|| {
            anyhow::anyhow!(
                "--vs-peer builds the peer from its sources: give --peer DIR (the folder with mdCell.c and its Makefile, the 2-D port of Smallenburg's EDMD) or set VIBROBOX_PEER"
            )
        })?;
    let peer = Peer::build(&dir)?;
    let exe = std::env::current_exe()?;
    let mut rows = Vec::new();
    if !args.json {
        println!(
            "side by side on {} ({}), one core each, elastic disks at area fraction 0.5, about {} collisions each:",
            cpu_name(),
            vibrobox::study::bench::build_isa(),
            args.collisions
        );
        println!("| N | edmd-2d (M collisions/s) | vibrobox simulate (M collisions/s) | ratio |");
        println!("|---|---|---|---|");
    }
    for &n in &args.sizes {
        let r = peer.measure(&exe, n, args.collisions)?;
        if !args.json {
            println!(
                "| {} | {:.3} | {:.3} | {:.2} |",
                n,
                r.peer_rate() / 1e6,
                r.vibrobox_rate() / 1e6,
                r.ratio()
            );
        }
        rows.push(r);
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "cpu": cpu_name(),
                "isa": vibrobox::study::bench::build_isa(),
                "runs": rows,
            }))?
        );
    }
    Ok(())
}

pub(crate) fn bench(args: BenchArgs) -> Result<()> {
    use vibrobox::study::bench::*;
    if args.reproduce {
        return bench_reproduce(args.json);
    }
    if args.memory {
        return bench_memory(args.json);
    }
    if args.vs_peer {
        return bench_vs_peer(&args);
    }
    if args.recording {
        return bench_recording_only(args.quick, args.json);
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
    let recs = recording_rows(args.quick, args.json)?;
    if args.json {
        #[derive(Serialize)]
        struct Out<'a> {
            build: &'a str,
            engine: &'a [vibrobox::study::bench::BenchResult],
            recording: &'a [vibrobox::study::bench::RecordBench],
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

/// The recording rows of `vibrobox bench` (and all of `bench --recording`): n = 5 and 10.
fn recording_rows(quick: bool, json: bool) -> Result<Vec<vibrobox::study::bench::RecordBench>> {
    let dir = std::env::temp_dir().join(format!("vibrobox-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let mut recs = Vec::new();
    for layers in [5.0, 10.0] {
        let r =
            vibrobox::study::bench::bench_recording(layers, if quick { 20.0 } else { 200.0 }, &dir);
        let r = match r {
            Ok(r) => r,
            Err(e) => {
                let _ = std::fs::remove_dir_all(&dir);
                return Err(e.into());
            }
        };
        if !json {
            let by: Vec<String> = r
                .channels
                .iter()
                .map(|(t, raw, z)| format!("{t} {z:.2} ({raw:.2} raw)"))
                .collect();
            println!(
                "{}: {} collisions, {} keyframes\n  file {:.2} B/collision; by channel, compressed alone (raw): {}\n  record all ×{:.3} wall ({:.3} s against {:.3} s with --record none)\n  decode {:.1} M collisions/s; rebuild and check (inspect, every core) {:.1} M/s, one source {:.1} M/s\n  analyze {:.3} s on {} cores, {:.1}× faster than the run; on one core {:.3} s ({:.2}× slower)",
                r.name,
                r.collisions,
                r.snapshots,
                r.file_bytes_per_collision,
                by.join(", "),
                r.overhead_ratio,
                r.wall_all,
                r.wall_none,
                r.decode_per_second / 1e6,
                r.rebuild_per_second / 1e6,
                r.replay_per_second / 1e6,
                r.wall_analyze,
                r.analyze_jobs,
                r.analyze_speedup,
                r.wall_analyze_one,
                r.analyze_jobs_speedup
            );
        }
        recs.push(r);
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(recs)
}

/// `vibrobox bench --recording`: what a full recording costs, and what reading it costs.
pub(crate) fn bench_recording_only(quick: bool, json: bool) -> Result<()> {
    if quick && !json {
        println!(
            "--quick: 20 cycles a row and no paper-length run, a check that the bench runs, not a measurement (a short file's fixed costs weigh more, and timings of a few tenths of a second are noise): the README's figures come from the full bench"
        );
    }
    let recs = recording_rows(quick, json)?;
    // The paper-length run the README quotes (its size, bytes per collision, `state --at`).
    let long = if quick {
        None
    } else {
        let dir = std::env::temp_dir().join(format!("vibrobox-bench-long-{}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        let r = vibrobox::study::bench::bench_long_recording(6400.0, &dir);
        let _ = std::fs::remove_dir_all(&dir);
        let r = r?;
        if !json {
            println!(
                "paper-length run (n = 5, {} cycles, seed 1): {} collisions, {:.1} MB, {:.2} B/collision, {:.1} s with the recording; state --at at 20 instants across it: median {:.1} ms, slowest {:.1} ms",
                r.cycles,
                r.collisions,
                r.file_bytes as f64 / 1e6,
                r.file_bytes_per_collision,
                r.wall,
                1e3 * r.state_at_median,
                1e3 * r.state_at_slowest
            );
        }
        Some(r)
    };
    if json {
        #[derive(Serialize)]
        struct Out<'a> {
            quick: bool,
            rows: &'a [vibrobox::study::bench::RecordBench],
            paper_length: Option<vibrobox::study::bench::LongRecording>,
        }
        println!(
            "{}",
            serde_json::to_string_pretty(&Out {
                quick,
                rows: &recs,
                paper_length: long
            })?
        );
    }
    Ok(())
}

/// `vibrobox bench --memory`: the memory floor under the engine at large N.
pub(crate) fn bench_memory(json: bool) -> Result<()> {
    use vibrobox::study::bench::*;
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

pub(crate) fn print_bench(r: &vibrobox::study::bench::BenchResult) {
    let vs = |x: Option<f64>, who: &str| x.map(|v| format!("  {v:.2}× {who}")).unwrap_or_default();
    println!(
        "{:<34} {:>11} collisions {:>7.3} s  {:>6.3} M/s  {:>6.0} ns/collision  {:>5.0} B/particle{}{}",
        r.name,
        r.collisions,
        r.wall_seconds,
        r.collisions_per_second / 1e6,
        r.ns_per_collision,
        r.bytes_per_particle,
        vs(r.vs_smallenburg, "Smallenburg-2D (quoted rate from another machine; --vs-peer measures)"),
        vs(r.vs_dynamo, "DynamO (quoted rate)"),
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

/// `vibrobox bench --reproduce`: the quick reproduction from scratch, timed.
pub(crate) fn bench_reproduce(json: bool) -> Result<()> {
    use vibrobox::study::reproduce::{self, Options, Protocol};
    let out = std::env::temp_dir().join(format!("vibrobox-bench-reproduce-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let stop = AtomicBool::new(false);
    let opts = Options {
        protocol: Protocol::quick(),
        out: out.clone(),
        jobs: jobs(None),
        stop: &stop,
        command: "vibrobox bench --reproduce".into(),
    };
    let o = reproduce::run(&opts, &|_, _| {})?;
    let _ = std::fs::remove_dir_all(&out);
    if json {
        println!(
            "{}",
            serde_json::json!({
                "workload": "reproduce --quick",
                "runs": o.points,
                "collisions": o.collisions,
                "wall_seconds": o.wall_seconds,
                "simulation_seconds": o.simulation_seconds,
                "workers": opts.jobs,
                "collisions_per_second": o.collisions as f64 / o.wall_seconds,
            })
        );
    } else {
        println!(
            "reproduce --quick: {} runs, {:.3e} collisions in {:.1} s wall on {} workers ({:.2} M collisions/s; {:.1} s of simulation summed over runs)",
            o.points,
            o.collisions as f64,
            o.wall_seconds,
            opts.jobs,
            o.collisions as f64 / o.wall_seconds / 1e6,
            o.simulation_seconds
        );
    }
    Ok(())
}
