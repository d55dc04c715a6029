//! Standard benchmark workloads (`vibrobox bench`): timings live here, never in tests.

use crate::engine::Engine;
use crate::model::scene::{Scene, DEFAULT_SCENE_TOML};
use crate::observe::Observer;
use serde::Serialize;
use std::time::Instant;

/// Published single-core rates on these 2-core machines (collisions per second), for ratios:
/// a 2-D port of Smallenburg's cell-list EDMD and DynamO, elastic disks at area fraction 0.5
/// (figures quoted in the project's engine issue).
pub const SMALLENBURG_2D: [(usize, f64); 2] = [(4096, 1.9e6), (16384, 1.4e6)];
pub const DYNAMO: f64 = 0.16e6;

/// The vector instruction set this binary was compiled for, as the bench prints it: the
/// engine's rates depend on it (`.cargo/config.toml` builds for the building machine's
/// processor; AVX-512's 32 registers made the engine ~6% faster than x86-64's baseline SSE2
/// on these machines, for the same events bit for bit).
pub fn build_isa() -> &'static str {
    if cfg!(all(target_feature = "avx512f", target_feature = "avx512vl")) {
        "AVX-512"
    } else if cfg!(target_feature = "avx2") {
        "AVX2"
    } else if cfg!(target_feature = "sse2") {
        "SSE2"
    } else {
        "scalar"
    }
}

/// One workload's result.
#[derive(Debug, Clone, Serialize)]
pub struct BenchResult {
    pub name: String,
    pub particles: usize,
    pub collisions: u64,
    pub wall_seconds: f64,
    pub collisions_per_second: f64,
    pub ns_per_collision: f64,
    pub bytes_per_particle: f64,
    /// Rate divided by the published Smallenburg-2D rate at this N, where there is one.
    pub vs_smallenburg: Option<f64>,
    pub vs_dynamo: Option<f64>,
    /// Timed stretches the rate is the fastest of (1 for the paper scenes), and their median
    /// rate.
    pub segments: usize,
    pub median_collisions_per_second: f64,
}

/// An elastic periodic square box at area fraction `phi` with `n` disks.
pub fn periodic_scene(n: usize, phi: f64, seed: u64) -> Scene {
    let text = format!(
        "seed = {seed}\n[particles]\ncount = {n}\ninit_speed = 1.0\n[box]\nkind = \"periodic\"\narea_fraction = {phi}\n\
         [restitution]\nlaw = \"elastic\"\n[collapse_guard]\nenabled = false\n[run]\ntime = 1.0\nsample_interval = 1.0\n"
    );
    Scene::from_toml(&text).expect("benchmark scene is valid")
}

/// Enskog collision rate per disk, ω = 2√π·n·d·g2·√(T/m), with Henderson's g2.
pub fn enskog_rate(scene: &Scene, temperature: f64) -> f64 {
    let phi = scene.area_fraction();
    let g2 = (1.0 - 7.0 * phi / 16.0) / (1.0 - phi).powi(2);
    let density = phi * 4.0 / (std::f64::consts::PI * scene.diameter * scene.diameter);
    2.0 * std::f64::consts::PI.sqrt()
        * density
        * scene.diameter
        * g2
        * (temperature / scene.mass).sqrt()
}

/// Elastic periodic disks: melt the lattice for `warm` collisions per disk, then time
/// `segments` consecutive stretches of `timed` collisions per disk each, with a no-op sink,
/// and report the fastest (its collisions and wall time) with the median rate beside it.
/// These machines are shared: a neighbour's load only ever slows a stretch down, so the
/// fastest one is the engine's own rate and the median says how much the load cost.
pub fn bench_periodic(n: usize, warm: f64, timed: f64, segments: usize) -> BenchResult {
    let scene = periodic_scene(n, 0.5, 7);
    let mut engine = Engine::new(&scene).expect("placement");
    let temperature = 0.5 * scene.mass * scene.init_speed * scene.init_speed;
    let omega = enskog_rate(&scene, temperature);
    let mut t = 2.0 * warm / omega;
    engine.run(t, &mut ()).expect("elastic run cannot stall");
    let mut stretches = Vec::new();
    for _ in 0..segments.max(1) {
        let c0 = engine.stats().total_collisions();
        t += 2.0 * timed / omega;
        let start = Instant::now();
        engine.run(t, &mut ()).expect("elastic run cannot stall");
        let wall = start.elapsed().as_secs_f64();
        stretches.push((engine.stats().total_collisions() - c0, wall));
    }
    let mut rates: Vec<f64> = stretches.iter().map(|&(c, w)| c as f64 / w).collect();
    rates.sort_by(f64::total_cmp);
    let (collisions, wall) = stretches
        .iter()
        .copied()
        .max_by(|a, b| (a.0 as f64 / a.1).total_cmp(&(b.0 as f64 / b.1)))
        .expect("at least one stretch");
    let mut r = finish(
        format!("periodic elastic φ=0.5 N={n}"),
        n,
        collisions,
        wall,
        engine.bytes_per_particle(),
    );
    r.segments = rates.len();
    let m = rates.len() / 2;
    r.median_collisions_per_second = if rates.len() % 2 == 1 {
        rates[m]
    } else {
        0.5 * (rates[m - 1] + rates[m])
    };
    r
}

/// The goal's scaling test: cost per collision should grow no faster than log N. For each
/// periodic workload after the first (the smallest N), `(N, growth, allowed)`: its nanoseconds
/// per collision over the first one's, and ln N over the first one's ln N.
pub fn cost_growth(periodic: &[BenchResult]) -> Vec<(usize, f64, f64)> {
    let Some(first) = periodic.first() else {
        return Vec::new();
    };
    periodic[1..]
        .iter()
        .map(|r| {
            (
                r.particles,
                r.ns_per_collision / first.ns_per_collision,
                (r.particles as f64).ln() / (first.particles as f64).ln(),
            )
        })
        .collect()
}

/// The paper's scene at `layers` layers and V = 2 m/s, with the live observer attached, as
/// `vibrobox simulate` runs it.
pub fn bench_paper(layers: f64, cycles: f64) -> BenchResult {
    let sets = [
        format!("particles.layers={layers}"),
        format!("run.cycles={}", cycles + 10.0),
    ];
    let scene = Scene::from_toml_with(DEFAULT_SCENE_TOML, &sets).expect("valid");
    let mut engine = Engine::new(&scene).expect("placement");
    let mut obs = Observer::new(&scene);
    let period = scene.drive().map(|d| d.period()).unwrap_or(1.0);
    engine.run(10.0 * period, &mut obs).expect("guarded run");
    let c0 = engine.stats().total_collisions();
    let start = Instant::now();
    engine.run(scene.duration, &mut obs).expect("guarded run");
    let wall = start.elapsed().as_secs_f64();
    let collisions = engine.stats().total_collisions() - c0;
    let mut r = finish(
        format!("paper scene n={layers} V=2 m/s"),
        scene.count,
        collisions,
        wall,
        engine.bytes_per_particle(),
    );
    r.vs_smallenburg = None;
    r.vs_dynamo = None;
    r
}

fn finish(name: String, n: usize, collisions: u64, wall: f64, bytes: f64) -> BenchResult {
    let rate = collisions as f64 / wall;
    BenchResult {
        name,
        particles: n,
        collisions,
        wall_seconds: wall,
        collisions_per_second: rate,
        ns_per_collision: 1e9 / rate,
        bytes_per_particle: bytes,
        vs_smallenburg: SMALLENBURG_2D
            .iter()
            .find(|(m, _)| *m == n)
            .map(|(_, r)| rate / r),
        vs_dynamo: Some(rate / DYNAMO),
        segments: 1,
        median_collisions_per_second: rate,
    }
}

/// What random memory access costs on this machine (`vibrobox bench --memory`): the floor
/// under an event-driven engine at large N, where the events come in time order, which is
/// random in space, so nearly every cache line an event reads is a miss.
#[derive(Debug, Clone, Serialize)]
pub struct MemoryProbe {
    /// Size of the region the lines are drawn from (bytes).
    pub bytes: usize,
    /// Nanoseconds per line when each load's address comes from the previous load (one miss
    /// at a time: the latency).
    pub ns_alone: f64,
    /// Nanoseconds per line with [`MEMORY_CHAINS`] independent chains interleaved (as many
    /// misses in flight as the core keeps: the best any prefetching can do).
    pub ns_overlapped: f64,
}

/// Independent chains in [`MemoryProbe::ns_overlapped`]. Over 178 MiB on these machines:
/// 8 chains 23.8 ns a line, 16 chains 13.1, 24 chains 11.6, 32 chains 11.1, 48 chains 11.8
/// (a core has 16 fill buffers for L1 misses, and L2 keeps more requests in flight): 32 is
/// the fastest, so the probe gives the engine the most favourable floor.
pub const MEMORY_CHAINS: usize = 32;

/// A 64-byte line of the probe, holding the index of the next line in its chain.
#[derive(Clone, Copy)]
#[repr(align(64))]
struct Line {
    next: u64,
    _pad: [u64; 7],
}

/// Chase `loads` pointers through one random cycle over the lines of a `bytes`-long region (on
/// huge pages, as the engine's arrays are), in `chains` independent chains started at evenly
/// spaced points of the cycle; returns nanoseconds per load. The cycle comes from a fixed
/// ChaCha8 seed (`random_cycle`), so every run chases the same one.
pub fn chase(bytes: usize, chains: usize, loads: usize) -> f64 {
    let n = (bytes / 64).max(2);
    let chains = chains.clamp(1, n);
    let (order, next) = random_cycle(n, 0x6d656d);
    let mut lines = crate::engine::huge::filled(
        n,
        Line {
            next: 0,
            _pad: [0; 7],
        },
    );
    for (line, &to) in lines.iter_mut().zip(&next) {
        line.next = to;
    }
    let mut at: Vec<u64> = (0..chains).map(|c| order[c * n / chains]).collect();
    let steps = (loads / chains).max(1);
    // One pass untimed, so the pages are mapped and the first-touch cost is not counted.
    for _ in 0..steps.min(n / chains) {
        for p in at.iter_mut() {
            *p = lines[*p as usize].next;
        }
    }
    let start = Instant::now();
    for _ in 0..steps {
        for p in at.iter_mut() {
            *p = lines[*p as usize].next;
        }
    }
    let wall = start.elapsed().as_secs_f64();
    std::hint::black_box(&at);
    wall * 1e9 / (steps * chains) as f64
}

/// A random visiting order of `0..n` (a Fisher–Yates shuffle from a ChaCha8 seed) and the
/// links it gives: `next[order[k]] = order[k + 1]`, and the last entry back to the first, so
/// following `next` from any line visits all `n` in one cycle.
fn random_cycle(n: usize, seed: u64) -> (Vec<u64>, Vec<u64>) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut order: Vec<u64> = (0..n as u64).collect();
    for i in (1..n).rev() {
        order.swap(i, rng.random_range(0..=i));
    }
    let mut next = vec![0u64; n];
    for k in 0..n {
        next[order[k] as usize] = order[(k + 1) % n];
    }
    (order, next)
}

/// [`chase`] one chain at a time and [`MEMORY_CHAINS`] at once, over a region of `bytes`.
pub fn memory_probe(bytes: usize) -> MemoryProbe {
    MemoryProbe {
        bytes,
        ns_alone: chase(bytes, 1, 4_000_000),
        ns_overlapped: chase(bytes, MEMORY_CHAINS, 20_000_000),
    }
}

/// Recording costs at one scene, measured in one go (see `vibrobox bench --recording`).
#[derive(Debug, Clone, Serialize)]
pub struct RecordBench {
    pub name: String,
    pub cycles: f64,
    pub collisions: u64,
    /// Wall time of the run with the live observer only (`simulate --record none`), and with
    /// the recorder too (`--record all`); best of the interleaved repeats.
    pub wall_none: f64,
    pub wall_all: f64,
    /// wall_all / wall_none.
    pub overhead_ratio: f64,
    pub file_bytes: u64,
    /// Whole file / collisions.
    pub file_bytes_per_collision: f64,
    /// Per channel: (topic, payload bytes as stored before compression, the same payloads
    /// compressed alone with the writer's zstd level in 2 MiB pieces), each per collision.
    pub channels: Vec<(String, f64, f64)>,
    pub snapshots: u64,
    /// Collisions decoded per second (decompress, check CRC, decode; no rebuild).
    pub decode_per_second: f64,
    /// Collisions rebuilt per second by `inspect`'s check (decode + rebuild every disk and
    /// every sample + check every keyframe, split at the keyframes over every core).
    pub rebuild_per_second: f64,
    /// The same through one [`crate::record::Source`] (what `analyze` reads with), no sink.
    pub replay_per_second: f64,
    /// Wall time of `analyze` (default options: every core) on the file, and
    /// `wall_none / wall_analyze`.
    pub wall_analyze: f64,
    pub analyze_speedup: f64,
    /// Cores `analyze` used, its wall time on one (`--jobs 1`), and
    /// `wall_analyze_one / wall_analyze`; best of interleaved repeats.
    pub analyze_jobs: usize,
    pub wall_analyze_one: f64,
    pub analyze_jobs_speedup: f64,
}

/// A paper-length recording (the README's figures): the paper's scene, n = 5, 6400 cycles,
/// seed 1, everything recorded.
#[derive(Debug, Clone, Serialize)]
pub struct LongRecording {
    pub cycles: f64,
    pub collisions: u64,
    pub file_bytes: u64,
    pub file_bytes_per_collision: f64,
    /// Wall time of the run, recording included (s).
    pub wall: f64,
    /// `state --at t` (the keyframe before t, the collisions after it, flight to t) at 20
    /// instants spread over the run, best of two each: the slowest and the median (s).
    pub state_at_slowest: f64,
    pub state_at_median: f64,
}

/// Record the paper's scene for `cycles` cycles into `dir` and time `state --at` across it.
pub fn bench_long_recording(
    cycles: f64,
    dir: &std::path::Path,
) -> Result<LongRecording, crate::record::RecordError> {
    use crate::record::{RecordMode, Recorder};
    use crate::sink::Fanout;
    let sets = [format!("run.cycles={cycles}")];
    let scene = Scene::from_toml_with(DEFAULT_SCENE_TOML, &sets).expect("valid");
    let path = dir.join("bench-paper-length.mcap");
    let mut engine = Engine::new(&scene).expect("placement");
    let start = Instant::now();
    let rec = Recorder::create(&path, &scene, RecordMode::All)?;
    let mut sink = Fanout(Observer::new(&scene), rec);
    engine.run(scene.duration, &mut sink).expect("guarded run");
    engine.finish(&mut sink)?;
    let bytes = sink.1.finish()?.bytes;
    let wall = start.elapsed().as_secs_f64();
    let collisions = engine.stats().total_collisions();
    let mut times: Vec<f64> = (0..20)
        .map(|k| -> Result<f64, crate::record::RecordError> {
            let t = scene.duration * (k as f64 + 0.5) / 20.0;
            let mut best = f64::INFINITY;
            for _ in 0..2 {
                let s = Instant::now();
                crate::record::state_at(&path, t)?;
                best = best.min(s.elapsed().as_secs_f64());
            }
            Ok(best)
        })
        .collect::<Result<_, _>>()?;
    let _ = std::fs::remove_file(&path);
    times.sort_by(f64::total_cmp);
    Ok(LongRecording {
        cycles,
        collisions,
        file_bytes: bytes,
        file_bytes_per_collision: bytes as f64 / collisions.max(1) as f64,
        wall,
        state_at_slowest: times[19],
        state_at_median: 0.5 * (times[9] + times[10]),
    })
}

/// Time `simulate` of the paper's scene at `layers` layers for `cycles` cycles without a
/// recording and with everything recorded, then read the recording back: bytes by channel,
/// decoding, rebuilding and `analyze`.
pub fn bench_recording(
    layers: f64,
    cycles: f64,
    dir: &std::path::Path,
) -> Result<RecordBench, crate::record::RecordError> {
    use crate::record::{reader::Reader, Item, RecordMode, Recorder};
    use crate::sink::Fanout;
    let sets = [
        format!("particles.layers={layers}"),
        format!("run.cycles={cycles}"),
        format!("run.skip_cycles={}", (0.1 * cycles).round()),
    ];
    let scene = Scene::from_toml_with(DEFAULT_SCENE_TOML, &sets).expect("valid");
    let path = dir.join(format!("bench-n{layers}.mcap"));
    let run = |record: bool| -> Result<(f64, u64, u64), crate::record::RecordError> {
        let mut engine = Engine::new(&scene).expect("placement");
        let start = Instant::now();
        let rec = match record {
            true => Some(Recorder::create(&path, &scene, RecordMode::All)?),
            false => None,
        };
        let mut sink = Fanout(Observer::new(&scene), rec);
        engine.run(scene.duration, &mut sink).expect("guarded run");
        engine.finish(&mut sink)?;
        let bytes = match sink.1.as_mut() {
            Some(r) => r.finish()?.bytes,
            None => 0,
        };
        Ok((
            start.elapsed().as_secs_f64(),
            engine.stats().total_collisions(),
            bytes,
        ))
    };
    // Interleave and keep the best of five, so a noisy neighbour hurts both alike.
    let (mut none, mut all) = (f64::INFINITY, f64::INFINITY);
    let (mut collisions, mut file_bytes) = (0, 0);
    for _ in 0..5 {
        let (t, c, _) = run(false)?;
        none = none.min(t);
        collisions = c;
        let (t, _, b) = run(true)?;
        all = all.min(t);
        file_bytes = b;
    }
    // Decode only, keeping each channel's payloads.
    let mut decode = f64::INFINITY;
    let mut payloads: Vec<(String, Vec<u8>)> = Vec::new();
    let mut snapshots = 0;
    for round in 0..2 {
        let start = Instant::now();
        let mut reader = Reader::open(&path)?;
        let mut n = 0u64;
        while let Some(item) = reader.next_item() {
            match item? {
                Item::Collisions(b) => n += b.len() as u64,
                Item::Snapshot(_) if round == 0 => snapshots += 1,
                _ => {}
            }
        }
        decode = decode.min(start.elapsed().as_secs_f64());
        debug_assert_eq!(n, collisions);
    }
    {
        // The raw payloads by channel, through the mcap crate (an independent reader).
        let bytes = std::fs::read(&path).map_err(|e| crate::record::RecordError::io(&path, e))?;
        if let Ok(stream) = mcap::MessageStream::new(&bytes) {
            for m in stream.flatten() {
                let topic = m.channel.topic.clone();
                match payloads.iter_mut().find(|(t, _)| *t == topic) {
                    Some((_, v)) => v.extend_from_slice(&m.data),
                    None => payloads.push((topic, m.data.to_vec())),
                }
            }
        }
    }
    let per = |b: usize| b as f64 / collisions.max(1) as f64;
    let channels = payloads
        .iter()
        .map(|(t, v)| {
            let packed: usize = v
                .chunks(crate::record::CHUNK_SIZE as usize)
                .map(|c| zstd::bulk::compress(c, 1).map_or(c.len(), |z| z.len()))
                .sum();
            (t.clone(), per(v.len()), per(packed))
        })
        .collect();
    let (mut rebuild, mut replay) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..3 {
        let start = Instant::now();
        let (r, _) = crate::record::source::check(&path)?;
        rebuild = rebuild.min(start.elapsed().as_secs_f64());
        debug_assert!(r.mismatches.is_empty());
        let start = Instant::now();
        crate::record::replay(&path, &mut ())?;
        replay = replay.min(start.elapsed().as_secs_f64());
    }
    let (mut wall_analyze, mut wall_analyze_one) = (f64::INFINITY, f64::INFINITY);
    let analyze_jobs = crate::record::parts::resolve_jobs(0);
    for _ in 0..3 {
        for (jobs, best) in [(0, &mut wall_analyze), (1, &mut wall_analyze_one)] {
            let start = Instant::now();
            crate::observe::profiles::analyze(
                &path,
                &crate::observe::profiles::AnalyzeOptions {
                    jobs,
                    ..Default::default()
                },
            )?;
            *best = best.min(start.elapsed().as_secs_f64());
        }
    }
    let _ = std::fs::remove_file(&path);
    Ok(RecordBench {
        name: format!("paper scene n={layers} V=2 m/s, {cycles} cycles"),
        cycles,
        collisions,
        wall_none: none,
        wall_all: all,
        overhead_ratio: all / none,
        file_bytes,
        file_bytes_per_collision: per(file_bytes as usize),
        channels,
        snapshots,
        decode_per_second: collisions as f64 / decode,
        rebuild_per_second: collisions as f64 / rebuild,
        replay_per_second: collisions as f64 / replay,
        wall_analyze,
        analyze_speedup: none / wall_analyze,
        analyze_jobs,
        wall_analyze_one,
        analyze_jobs_speedup: wall_analyze_one / wall_analyze,
    })
}

/// The machine's processor, as `/proc/cpuinfo` names it, if it does.
pub fn cpu_model() -> Option<String> {
    std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|t| {
        t.lines()
            .find(|l| l.starts_with("model name"))
            .and_then(|l| l.split(':').nth(1))
            .map(|s| s.trim().to_string())
    })
}

/// The machine's processor, or "an unnamed processor".
pub fn cpu_name() -> String {
    cpu_model().unwrap_or_else(|| "an unnamed processor".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The probe's chains must visit every line once per lap, or a chain could loop in a few
    /// lines that sit in L1 and report cache speed for a memory-sized region: the links
    /// `chase` stores make one cycle of length n, whatever n, and the order is shuffled (a
    /// chain walking the lines in address order would be prefetched by the hardware).
    #[test]
    fn probe_order_is_one_cycle_through_every_line() {
        for (n, seed) in [(2usize, 1u64), (3, 2), (1000, 3), (65_536, 0x6d656d)] {
            let (order, next) = random_cycle(n, seed);
            if n >= 1000 {
                // A uniform shuffle leaves about one entry in place (Poisson, mean 1).
                let in_place = order.iter().enumerate().filter(|(k, &o)| *k as u64 == o);
                assert!(
                    in_place.count() < 10,
                    "n = {n}: the order is barely shuffled"
                );
            }
            let (mut at, mut steps) = (0u64, 0usize);
            loop {
                at = next[at as usize];
                steps += 1;
                if at == 0 {
                    break;
                }
                assert!(
                    steps <= n,
                    "n = {n}: a cycle longer than n, so a line is missing"
                );
            }
            assert_eq!(
                steps, n,
                "n = {n}: line 0 is on a cycle of {steps}, not all n lines"
            );
        }
    }

    /// Growth is the ratio of nanoseconds per collision and the allowance the ratio of ln N
    /// (4096 = 2¹², 16384 = 2¹⁴, 262144 = 2¹⁸: allowances 14/12 and 18/12 exactly, up to
    /// rounding).
    #[test]
    fn cost_growth_is_ns_ratio_against_log_ratio() {
        let r = |n: usize, wall: f64| finish(format!("N={n}"), n, 1_000_000, wall, 180.0);
        let g = cost_growth(&[r(4096, 0.1), r(16384, 0.15), r(262_144, 0.4)]);
        assert_eq!(g.len(), 2);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert_eq!((g[0].0, g[1].0), (16384, 262_144));
        assert!(close(g[0].1, 1.5) && close(g[1].1, 4.0), "{g:?}");
        assert!(
            close(g[0].2, 14.0 / 12.0) && close(g[1].2, 18.0 / 12.0),
            "{g:?}"
        );
        assert!(cost_growth(&[]).is_empty() && cost_growth(&[r(4096, 0.1)]).is_empty());
    }
}
