//! Regression tests for engine bugs, each named after what it caught.

use vibrobox::engine::{Engine, NeighbourSearch};
use vibrobox::math::Vec2;
use vibrobox::model::event::{Collision, CollisionKind};
use vibrobox::model::scene::Scene;

fn periodic(count: usize, side: f64) -> Scene {
    Scene::from_toml(&format!(
        "[particles]\ncount = {count}\n[box]\nkind = \"periodic\"\nwidth = {side}\nheight = {side}\n\
         [restitution]\nlaw = \"elastic\"\n[collapse_guard]\nenabled = false\n[run]\ntime = 1.0\n"
    ))
    .unwrap()
}

/// Two disks on one line, 14 mm apart in a 20 mm periodic box, A flying at B. At t = 0 the
/// nearest periodic image of B is *behind* A (6 mm), so a prediction that picks the image at
/// the flights' start misses the real contact after 12 mm of flight and the disks pass through
/// each other. Exact answer: contact when the gap 14 − 2 = 12 mm closes at 1 m/s, t = 0.012 s;
/// elastic equal masses exchange velocities.
#[test]
fn long_flight_meets_the_partner_not_its_periodic_image() {
    for search in [NeighbourSearch::Cells, NeighbourSearch::AllPairs] {
        let scene = periodic(2, 0.02);
        let pos = vec![Vec2::new(0.001, 0.01), Vec2::new(0.015, 0.01)];
        let vel = vec![Vec2::new(1.0, 0.0), Vec2::new(0.0, 0.0)];
        let mut e = Engine::from_state(&scene, pos, vel, search);
        let mut hits: Vec<Collision> = Vec::new();
        e.run(0.015, &mut hits).unwrap();
        let first = hits
            .first()
            .unwrap_or_else(|| panic!("{search:?}: the disks never met"));
        assert_eq!(first.kind, CollisionKind::Disk);
        assert!(
            (first.time - 0.012).abs() < 1e-12,
            "{search:?}: contact at {}",
            first.time
        );
        assert!((first.vel_i - Vec2::new(1.0, 0.0)).norm() + (first.vel_j).norm() > 0.0);
        // After the exchange the moving disk is B (id 1) at 1 m/s.
        let (a, b) = (e.state().at(0, 0.015).1, e.state().at(1, 0.015).1);
        assert!(
            a.norm() < 1e-12 && (b.x - 1.0).abs() < 1e-12,
            "{search:?}: velocities {a:?} {b:?}"
        );
    }
}

/// Overlaps never grow: over long dense runs (a vibrated n = 10 bed, ~1.5 M collisions; elastic
/// disks at area fraction 0.6, ~2 M collisions) the largest overlap at any contact stays at
/// round-off, below 1e-12 m (5e-10 of a diameter), in the second half as in the first.
#[test]
fn overlaps_stay_at_round_off_over_long_dense_runs() {
    use vibrobox::model::scene::DEFAULT_SCENE_TOML;
    use vibrobox::observe::Observer;
    let vibrated = Scene::from_toml_with(
        DEFAULT_SCENE_TOML,
        &["particles.layers=10".into(), "run.cycles=120".into()],
    )
    .unwrap();
    let dense = Scene::from_toml(
        "[particles]\ncount = 2000\n[box]\nkind = \"periodic\"\narea_fraction = 0.6\n[restitution]\nlaw = \"elastic\"\n\
         [run]\ntime = 0.3\nsample_interval = 0.01\n",
    )
    .unwrap();
    for scene in [vibrated, dense] {
        let mut e = Engine::new(&scene).unwrap();
        let half = 0.5 * scene.duration;
        let mut first = Observer::new(&scene);
        e.run(half, &mut first).unwrap();
        let mut second = Observer::new(&scene);
        e.run(scene.duration, &mut second).unwrap();
        let (a, b) = (
            first.measurements().max_overlap,
            second.measurements().max_overlap,
        );
        let n = e.stats().total_collisions();
        assert!(n > 1_000_000, "only {n} collisions");
        assert!(
            a < 1e-12 && b < 1e-12,
            "largest overlap {a:e} m then {b:e} m over {n} collisions"
        );
    }
}

/// Under gravity the piston carries the weight: P_piston − P_lid = N·m·g/L (time-averaged
/// momentum balance of the whole bed), within three combined standard errors.
#[test]
fn under_gravity_the_piston_carries_the_weight() {
    use vibrobox::model::scene::DEFAULT_SCENE_TOML;
    use vibrobox::observe::Observer;
    let scene = Scene::from_toml_with(
        DEFAULT_SCENE_TOML,
        &[
            "particles.layers=5".into(),
            "gravity.g=9.81".into(),
            "restitution.law=constant".into(),
            "restitution.r=0.9".into(),
            "run.cycles=60".into(),
            "run.skip_cycles=10".into(),
        ],
    )
    .unwrap();
    let mut e = Engine::new(&scene).unwrap();
    let mut obs = Observer::new(&scene);
    e.run(scene.duration, &mut obs).unwrap();
    e.finish(&mut obs).expect("the sink reports no failure");
    let m = obs.measurements();
    let weight = scene.count as f64 * scene.mass * 9.81 / scene.width;
    let err = (m.pressure_lid_err.powi(2) + m.pressure_piston_err.powi(2)).sqrt();
    let diff = m.pressure_piston - m.pressure_lid;
    assert!(
        (diff - weight).abs() < 3.0 * err,
        "P_piston − P_lid = {diff} vs N m g / L = {weight} (± {err})"
    );
    assert!(err < 0.1 * weight, "error bar {err} too large to test");
}
