//! Steady-state engine rate, as `vibrobox bench` measures it: elastic periodic disks at area
//! fraction φ start from a lattice, run `warm` collisions per disk untimed, then `timed`
//! collisions per disk are timed (best of `repeats`; samples only at the end, so the rate is the
//! engine's own).
//!
//! `rate [count] [warm] [timed] [repeats] [phi]`. For A/B runs of the memory tricks with one
//! binary: `PREFETCH=0` or `PREFETCH=1` forces prefetching off or on, `NO_HUGE=1` keeps the
//! arrays on normal pages, `RENUMBER=k` renumbers every k events a disk (none changes an event).
//!
//! For instruction counts, the timed part is the function `rate::timed`. valgrind 3.19 cannot
//! run AVX-512 code, which the default build (`.cargo/config.toml`: the building machine's
//! processor) may contain, so build for AVX2 first:
//! `RUSTFLAGS="-C target-cpu=x86-64-v3" cargo build --release --example rate`, then
//! `valgrind --tool=callgrind --collect-atstart=no --toggle-collect=rate::timed
//! target/release/examples/rate 4096 20 20`.
use vibrobox::engine::Engine;
use vibrobox::study::bench::{enskog_rate, periodic_scene};

#[inline(never)]
fn timed(engine: &mut Engine, until: f64) {
    engine
        .run(until, &mut ())
        .expect("elastic run cannot stall");
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let n: usize = a.first().map_or(4096, |s| s.parse().unwrap());
    let warm: f64 = a.get(1).map_or(20.0, |s| s.parse().unwrap());
    let per: f64 = a.get(2).map_or(60.0, |s| s.parse().unwrap());
    let reps: usize = a.get(3).map_or(1, |s| s.parse().unwrap());
    let phi: f64 = a.get(4).map_or(0.5, |s| s.parse().unwrap());
    if std::env::var_os("NO_HUGE").is_some() {
        vibrobox::engine::huge::set_enabled(false);
    }
    let scene = periodic_scene(n, phi, 7);
    let temperature = 0.5 * scene.mass * scene.init_speed * scene.init_speed;
    let omega = enskog_rate(&scene, temperature);
    let t_warm = 2.0 * warm / omega;
    let mut best = 0.0f64;
    for _ in 0..reps {
        let mut engine = Engine::new(&scene).expect("placement");
        if let Some(v) = std::env::var_os("PREFETCH") {
            engine.set_prefetch(v == "1");
        }
        if let Some(k) = std::env::var("RENUMBER")
            .ok()
            .and_then(|v| v.parse::<u64>().ok())
        {
            engine.set_renumber_period(Some(k * n as u64));
        }
        engine
            .run(t_warm, &mut ())
            .expect("elastic run cannot stall");
        let s0 = *engine.stats();
        let start = std::time::Instant::now();
        timed(&mut engine, t_warm + 2.0 * per / omega);
        let wall = start.elapsed().as_secs_f64();
        let s = engine.stats();
        let c = (s.total_collisions() - s0.total_collisions()) as f64;
        let rate = c / wall;
        best = best.max(rate);
        println!(
            "N={n} timed coll={c} per collision: popped={:.3} crossings={:.3} stale={:.3} wall={wall:.3}s rate={rate:.4e}/s B/particle={:.1}",
            (s.popped - s0.popped) as f64 / c,
            (s.crossings - s0.crossings) as f64 / c,
            (s.stale - s0.stale) as f64 / c,
            engine.bytes_per_particle()
        );
    }
    println!("best rate N={n}: {best:.4e}/s");
}
