//! Throughput benchmark for the engine: elastic disks in a periodic square box.
//!
//! `perf [count] [time] [area_fraction] [repeats]`; prints collisions per second (best of the
//! repeats), bytes per particle and a digest of the run (so an optimisation that changes the
//! event sequence shows up). `DIGEST=1` feeds a `Digest` sink (hashing every collision);
//! otherwise the sink is `()`. The clock covers `run` only (not the initial prediction).
use vibrobox::{engine::Engine, model::scene::Scene, sink::Digest};

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let count: usize = a.first().map_or(4096, |s| s.parse().unwrap());
    let time: f64 = a.get(1).map_or(0.3, |s| s.parse().unwrap());
    let phi: f64 = a.get(2).map_or(0.5, |s| s.parse().unwrap());
    let reps: usize = a.get(3).map_or(1, |s| s.parse().unwrap());
    let toml = format!(
        "seed = 3\n[particles]\ncount = {count}\ninit_speed = 1.0\n[box]\nkind = \"periodic\"\narea_fraction = {phi}\n\
         [restitution]\nlaw = \"elastic\"\n[run]\ntime = {time}\n"
    );
    // `SCENE=vibrated` (optionally `G=9.81`): the default vibrated scene with `count` disks run
    // for `time` s instead, so digests also cover walls, the piston, gravity and restitution.
    let scene = match std::env::var("SCENE").as_deref() {
        Ok("vibrated") => {
            let mut set = vec![
                format!("particles.count={count}"),
                format!("run.time={time}"),
                "run.skip_time=0".to_string(),
            ];
            if let Ok(g) = std::env::var("G") {
                set.push(format!("gravity.g={g}"));
            }
            Scene::from_toml_with(vibrobox::model::scene::DEFAULT_SCENE_TOML, &set).unwrap()
        }
        _ => Scene::from_toml(&toml).unwrap(),
    };
    let digest = std::env::var("DIGEST").is_ok();
    if std::env::var("DEBUG").is_ok() {
        struct P(u32);
        impl vibrobox::sink::Sink for P {
            fn collision(&mut self, c: &vibrobox::model::event::Collision) -> vibrobox::sink::Flow {
                if self.0 < 20 {
                    println!(
                        "{} t={:e} {} {} pi={:?} pj={:?} vi={:?} vj={:?}",
                        c.index, c.time, c.i, c.j, c.pos_i, c.pos_j, c.vel_i, c.vel_j
                    );
                }
                self.0 += 1;
                vibrobox::sink::Flow::Continue
            }
        }
        let mut e = Engine::new(&scene).unwrap();
        let p: Vec<_> = e.state().disks.iter().map(|d| d.pos).collect();
        let mut dmin = f64::INFINITY;
        let l = scene.width;
        for i in 0..p.len().min(2000) {
            for j in 0..p.len() {
                if i != j {
                    let mut dx = p[i].x - p[j].x;
                    dx -= l * (dx / l).round();
                    let mut dy = p[i].y - p[j].y;
                    dy -= l * (dy / l).round();
                    dmin = dmin.min((dx * dx + dy * dy).sqrt());
                }
            }
        }
        println!("d={} dmin={} width={}", scene.diameter, dmin, l);
        let r = e.run(scene.duration, &mut P(0));
        println!("{r:?} {:?}", e.stats());
        return;
    }
    let mut best = 0.0f64;
    for _ in 0..reps {
        let t_init = std::time::Instant::now();
        let mut e = Engine::new(&scene).unwrap();
        // `RENUMBER=k`: renumber the disks every k events (0: never), to check it changes nothing.
        if let Ok(k) = std::env::var("RENUMBER") {
            let k: u64 = k.parse().unwrap();
            e.set_renumber_period((k > 0).then_some(k));
        }
        let init = t_init.elapsed().as_secs_f64();
        let mut d = Digest::default();
        let t0 = std::time::Instant::now();
        let r = if digest {
            e.run(scene.duration, &mut d)
        } else {
            e.run(scene.duration, &mut ())
        };
        let el = t0.elapsed().as_secs_f64();
        let s = e.stats();
        let rate = s.total_collisions() as f64 / el;
        best = best.max(rate);
        println!(
            "N={count} {:?} coll={} popped={} cross={} stale={} wall={:.3}s init={:.3}s rate={:.3e}/s B/particle={:.1} digest={:x}",
            r,
            s.total_collisions(),
            s.popped,
            s.crossings,
            s.stale,
            el,
            init,
            rate,
            e.bytes_per_particle(),
            d.hash
        );
    }
    println!("best rate N={count}: {best:.3e}/s");
}
