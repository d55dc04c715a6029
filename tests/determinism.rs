//! Determinism: the same scene and seed give a bit-identical event stream (Digest over every
//! bit of every collision and sample, `src/sink.rs`); another seed gives another stream; and
//! the event sequence does not depend on the neighbour search (the engine's module docs:
//! "cell crossings ... never touch its state, so the physical event sequence does not depend
//! on the grid"), checked against the all-pairs reference search.

use vibrobox::engine::NeighbourSearch;
use vibrobox::model::restitution::Numerics;
use vibrobox::model::scene::DEFAULT_SCENE_TOML;
use vibrobox::sink::Digest;
use vibrobox::{Engine, RunEnd, Scene};

/// The paper's default scene (500 disks, r(v)), shortened to `cycles` cycles, with the TC
/// guard at t_c = 1e-5 s that was the default when the golden digests were pinned (the
/// default is now no guard for r(v)); pinned here so the digests keep checking the same
/// events, guarded collisions included.
fn default_scene(seed: u64, cycles: f64) -> Scene {
    Scene::from_toml_with(
        DEFAULT_SCENE_TOML,
        &[
            format!("seed={seed}"),
            format!("run.cycles={cycles}"),
            "run.skip_cycles=0".into(),
            "collapse_guard.enabled=true".into(),
            "collapse_guard.contact_time=1e-5".into(),
        ],
    )
    .unwrap()
}

fn digest(scene: &Scene, search: NeighbourSearch) -> Digest {
    digest_with(scene, search, Numerics::Portable)
}

fn digest_with(scene: &Scene, search: NeighbourSearch, numerics: Numerics) -> Digest {
    let mut e = Engine::with_search(scene, search)
        .unwrap()
        .with_numerics(numerics);
    let mut d = Digest::default();
    assert_eq!(e.run(scene.duration, &mut d).unwrap(), RunEnd::Completed);
    e.finish(&mut d).expect("the sink reports no failure");
    d
}

#[test]
fn same_seed_same_digest_other_seed_other_digest() {
    let a = digest(&default_scene(1, 5.0), NeighbourSearch::Cells);
    let b = digest(&default_scene(1, 5.0), NeighbourSearch::Cells);
    let c = digest(&default_scene(2, 5.0), NeighbourSearch::Cells);
    eprintln!(
        "seed 1: {:016x} ({} collisions, {} samples); seed 2: {:016x}",
        a.hash, a.collisions, a.samples, c.hash
    );
    assert!(
        a.collisions > 10_000,
        "a real run: {} collisions",
        a.collisions
    );
    assert_eq!(
        a.samples, 101,
        "20 samples per cycle over 5 cycles, both ends included"
    );
    assert_eq!(
        (a.hash, a.collisions, a.samples),
        (b.hash, b.collisions, b.samples),
        "same seed, different runs"
    );
    assert_ne!(a.hash, c.hash, "a different seed gives a different run");
}

#[test]
fn periodic_elastic_is_deterministic() {
    let toml =
        "seed = 9\n[particles]\ncount = 300\n[box]\nkind = \"periodic\"\narea_fraction = 0.45\n\
                [restitution]\nlaw = \"elastic\"\n[run]\ntime = 0.2\n";
    let s = Scene::from_toml(toml).unwrap();
    let a = digest(&s, NeighbourSearch::Cells);
    let b = digest(&s, NeighbourSearch::Cells);
    assert!(a.collisions > 50_000);
    assert_eq!(a.hash, b.hash);
}

/// Cells against all pairs: the same physical events, bit for bit. Small scenes so the
/// O(N) all-pairs prediction stays cheap.
#[test]
fn event_stream_does_not_depend_on_neighbour_search() {
    let vib = Scene::from_toml_with(
        DEFAULT_SCENE_TOML,
        &[
            "particles.count=120".into(),
            "box.width=0.06".into(),
            "run.cycles=5".into(),
            "run.skip_cycles=0".into(),
        ],
    )
    .unwrap();
    let per = Scene::from_toml(
        "seed = 4\n[particles]\ncount = 150\n[box]\nkind = \"periodic\"\narea_fraction = 0.3\n\
         [restitution]\nlaw = \"constant\"\nr = 0.97\n[run]\ntime = 0.2\n",
    )
    .unwrap();
    for s in [vib, per] {
        let a = digest(&s, NeighbourSearch::Cells);
        let b = digest(&s, NeighbourSearch::AllPairs);
        eprintln!(
            "cells {:016x} / all-pairs {:016x}, {} / {} collisions",
            a.hash, b.hash, a.collisions, b.collisions
        );
        // Enough events to compare (the vibrated scene has 4 939 with r(v) and no guard).
        assert!(a.collisions > 4_000);
        assert_eq!(
            (a.collisions, a.hash),
            (b.collisions, b.hash),
            "cells and all-pairs runs differ"
        );
    }
}

/// Golden digests: the event streams of four scenes, pinned. Engine work (the speed rounds:
/// renumbering, the lean and two-lane pair checks, the calendar's lists, prefetching) must
/// change only the work, never an event; these values were computed on the engine before
/// those rounds (main at bb83352) and again after them, and are the same. A change that moves
/// them changes physics output bit for bit: it must be deliberate, explained, and the values
/// updated with it.
///
/// The restitution law is the one place where numerics chose the bits. With the portable
/// numerics (this build's: IEEE arithmetic and square roots only) the digests are the same
/// on every platform. With the platform's `pow` (files before 2026-12-24) they are pinned for
/// x86-64 Linux with glibc, and must stay what they were before the portable numerics
/// existed (the first and third values, computed at 6cb60dc): `verify` and `--continue` of
/// an old file depend on it. The elastic scenes call no law, so their digests are the same
/// under both.
#[test]
fn golden_digests() {
    let periodic = |n: usize, phi: f64, time: f64| {
        Scene::from_toml(&format!(
            "seed = 9\n[particles]\ncount = {n}\n[box]\nkind = \"periodic\"\narea_fraction = {phi}\n\
             [restitution]\nlaw = \"elastic\"\n[run]\ntime = {time}\nsample_interval = 0.01\n"
        ))
        .unwrap()
    };
    let gravity = Scene::from_toml_with(
        DEFAULT_SCENE_TOML,
        &[
            "run.cycles=3".into(),
            "run.skip_cycles=0".into(),
            "gravity.g=9.81".into(),
            "collapse_guard.enabled=true".into(),
            "collapse_guard.contact_time=1e-5".into(),
        ],
    )
    .unwrap();
    // (hash, collisions, samples) under the portable numerics, then the platform's pow.
    type Pinned = (u64, u64, u64);
    let cases: [(&str, Scene, Pinned, Pinned); 4] = [
        (
            "default scene, 5 cycles",
            default_scene(1, 5.0),
            (0x413df47feb5cfd0d, 26158, 101),
            (0xf4b3e0a06fe2c605, 25611, 101),
        ),
        (
            "periodic N = 300",
            periodic(300, 0.45, 0.2),
            (0xc4ce9d8972685563, 57485, 21),
            (0xc4ce9d8972685563, 57485, 21),
        ),
        (
            "default scene with gravity",
            gravity,
            (0xec75502f6f306d98, 21299, 61),
            (0x7579882e46c92891, 21226, 61),
        ),
        (
            "periodic N = 30000 (prefetching)",
            periodic(30_000, 0.5, 0.004),
            (0x5fc81532c41e4235, 235251, 1),
            (0x5fc81532c41e4235, 235251, 1),
        ),
    ];
    let mut got = Vec::new();
    for (name, scene, portable, platform) in cases {
        for (numerics, want) in [
            (Numerics::Portable, portable),
            (Numerics::PlatformPow, platform),
        ] {
            let d = digest_with(&scene, NeighbourSearch::Cells, numerics);
            eprintln!(
                "{name}, {numerics:?}: (0x{:016x}, {}, {})",
                d.hash, d.collisions, d.samples
            );
            got.push((
                format!("{name}, {numerics:?}"),
                (d.hash, d.collisions, d.samples),
                want,
            ));
        }
    }
    for (name, got, want) in got {
        assert_eq!(got, want, "{name}");
    }
}
