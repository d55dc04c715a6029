use vibrobox::{engine::Engine, model::scene::Scene, sink::Digest};
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (file, rest) = if args.first().is_some_and(|a| a.ends_with(".toml")) {
        (
            std::fs::read_to_string(&args[0]).unwrap(),
            args[1..].to_vec(),
        )
    } else {
        (
            vibrobox::model::scene::DEFAULT_SCENE_TOML.to_string(),
            args.clone(),
        )
    };
    let scene = Scene::from_toml_with(&file, &rest).unwrap();
    let mut e = Engine::new(&scene).unwrap();
    let mut d = Digest::default();
    let t0 = std::time::Instant::now();
    let r = if std::env::var("NOSINK").is_ok() {
        e.run(scene.duration, &mut ())
    } else {
        e.run(scene.duration, &mut d)
    };
    let el = t0.elapsed().as_secs_f64();
    println!(
        "{:?} t={} {:?} digest={:x} wall={:.3}s rate={:.3e}/s ke={}",
        r,
        e.now(),
        e.stats(),
        d.hash,
        el,
        e.stats().total_collisions() as f64 / el,
        e.state().kinetic_energy_at(e.now())
    );
}
