//! Inelastic collapse and the TC collapse guard (`physics-reference.md` §4; McNamara & Young
//! 1992: three disks in a row collapse for r < 7 − 4√3 ≈ 0.0718; Luding & McNamara 1998 for
//! the TC model).
//!
//! With r = 0.05 (below the three-particle threshold, so collapse needs no special
//! arrangement) and the guard off, a dense gas piles infinitely many collisions into a finite
//! time: `Engine::run` must give up with `EngineError::Stalled` within bounded wall time, never
//! loop. With the guard on (a collision is elastic when a participant collided less than t_c
//! before) the same scene runs to the end.

use std::sync::mpsc;
use std::time::{Duration, Instant};
use vibrobox::model::event::Collision;
use vibrobox::{Engine, EngineError, Flow, RunEnd, Scene, Sink};

const THRESHOLD: f64 = 0.071_796_769_724_490_8; // 7 − 4√3

fn scene(guard: &str, kind: &str, time: f64) -> Scene {
    let toml = match kind {
        "periodic" => format!(
            "seed = 3\n[particles]\ncount = 400\ndiameter = 0.002\nmass = 3e-5\ninit_speed = 1.0\n\
             [box]\nkind = \"periodic\"\narea_fraction = 0.5\n\
             [restitution]\nlaw = \"constant\"\nr = 0.05\n[collapse_guard]\n{guard}\n[run]\ntime = {time}\n"
        ),
        _ => format!(
            "seed = 3\n[particles]\nlayers = 2\n[box]\nkind = \"vibrated\"\nwidth = 0.1\ngap = 0.015\n\
             [drive]\namplitude = 0.025\nvelocity = 2.0\n\
             [restitution]\nlaw = \"constant\"\nr = 0.05\n[collapse_guard]\n{guard}\n[run]\ntime = {time}\n"
        ),
    };
    Scene::from_toml(&toml).unwrap()
}

/// Counts guarded collisions.
#[derive(Default)]
struct Guarded {
    total: u64,
    guarded: u64,
}
impl Sink for Guarded {
    fn collision(&mut self, c: &Collision) -> Flow {
        self.total += 1;
        self.guarded += c.guarded as u64;
        Flow::Continue
    }
}

/// Run in a worker thread; fail the test if it takes longer than `limit` of wall time.
fn run_bounded(
    scene: Scene,
    limit: Duration,
) -> (Result<RunEnd, EngineError>, Guarded, f64, Duration) {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let start = Instant::now();
        let mut e = Engine::new(&scene).unwrap();
        let mut g = Guarded::default();
        let r = e.run(scene.duration, &mut g);
        let _ = tx.send((r, g, e.now(), start.elapsed()));
    });
    match rx.recv_timeout(limit) {
        Ok(x) => x,
        Err(_) => panic!(
            "Engine::run did not return within {limit:?} (it must stop on a collapse, not loop)"
        ),
    }
}

#[test]
fn threshold_value() {
    assert!((THRESHOLD - (7.0 - 4.0 * 3f64.sqrt())).abs() < 1e-15);
    const { assert!(0.05 < THRESHOLD) };
}

#[test]
fn periodic_collapse_stalls_without_guard_and_runs_with_it() {
    let t_end = 0.2; // 100 time units d/v0
    let (r, g, now, wall) = run_bounded(
        scene("enabled = false", "periodic", t_end),
        Duration::from_secs(60),
    );
    eprintln!(
        "guard off: {r:?} after {} collisions, t = {now:.3e} s, wall {wall:?}",
        g.total
    );
    match r {
        Err(EngineError::Stalled { time, events, .. }) => {
            assert!(time < t_end && events > 0);
            assert_eq!(g.guarded, 0, "guard off: no guarded collisions");
        }
        other => panic!("expected Err(Stalled), got {other:?}"),
    }
    let (r, g, now, wall) = run_bounded(
        scene("enabled = true\ncontact_time = 1e-6", "periodic", t_end),
        Duration::from_secs(60),
    );
    eprintln!("guard on (t_c = 1e-6 s): {r:?} after {} collisions ({} guarded), t = {now:.3e} s, wall {wall:?}", g.total, g.guarded);
    assert_eq!(r, Ok(RunEnd::Completed));
    assert!(g.guarded > 0, "the guard did act");
    // The default ("auto": on for a constant r < 1), the speed rule, prevents it too.
    let (r, g, now, wall) = run_bounded(scene("", "periodic", t_end), Duration::from_secs(60));
    eprintln!("default guard (speed rule): {r:?} after {} collisions ({} guarded), t = {now:.3e} s, wall {wall:?}", g.total, g.guarded);
    assert_eq!(r, Ok(RunEnd::Completed));
    assert!(g.guarded > 0, "the guard did act");
}

/// The vibrated box collapses even faster, against the piston: a disk landing softly on the
/// rising (upward-accelerating) piston rebounds with r·w, comes back after 2r·w/a, and so on;
/// the bounce times form a geometric series with a finite sum for any r < 1 (here the disk
/// sticks after ~10 bounces, w falling from 7e-2 to 6e-11 m/s). With r = 0.05 this happens in
/// the first cycle; t_c = 1e-6 s removes it.
#[test]
fn vibrated_collapse_stalls_without_guard_and_runs_with_it() {
    let t_end = 1.0; // 20 cycles of the paper's drive
    let (r, g, now, wall) = run_bounded(
        scene("enabled = false", "vibrated", t_end),
        Duration::from_secs(60),
    );
    eprintln!(
        "vibrated, guard off: {r:?} after {} collisions, t = {now:.3e} s, wall {wall:?}",
        g.total
    );
    assert!(
        matches!(r, Err(EngineError::Stalled { .. })),
        "expected Err(Stalled), got {r:?}"
    );
    let (r, g, now, wall) = run_bounded(
        scene("enabled = true\ncontact_time = 1e-6", "vibrated", t_end),
        Duration::from_secs(60),
    );
    eprintln!("vibrated, guard on: {r:?} after {} collisions ({} guarded), t = {now:.3e} s, wall {wall:?}", g.total, g.guarded);
    assert_eq!(r, Ok(RunEnd::Completed));
    // The default speed rule: the bouncing disk's speed stops falling at the threshold, so
    // its bounces stay 2·w/a ≥ 2r·λV/a apart instead of summing to a finite time.
    let (r, g, now, wall) = run_bounded(scene("", "vibrated", t_end), Duration::from_secs(60));
    eprintln!("vibrated, default guard: {r:?} after {} collisions ({} guarded), t = {now:.3e} s, wall {wall:?}", g.total, g.guarded);
    assert_eq!(r, Ok(RunEnd::Completed));
    assert!(g.guarded > 0, "the guard did act");
}
