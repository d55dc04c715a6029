//! Regression tests for engine bugs, each named after what it caught.

use vibrobox::engine::{Engine, NeighbourSearch};
use vibrobox::event::{Collision, CollisionKind};
use vibrobox::math::Vec2;
use vibrobox::scene::Scene;
use vibrobox::sink::{Flow, Sink};

#[derive(Default)]
struct Hits(Vec<Collision>);
impl Sink for Hits {
    fn collision(&mut self, c: &Collision) -> Flow {
        self.0.push(*c);
        Flow::Continue
    }
}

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
        let mut hits = Hits::default();
        e.run(0.015, &mut hits).unwrap();
        let first = hits
            .0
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
