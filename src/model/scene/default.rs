//! The built-in scene, the one statement of every default: a key a scene leaves out takes the
//! value [`DEFAULT_SCENE_TOML`] gives it (read once, by [`defaults`]).
//!
//! Periodic boxes, which the paper's scene is not, have defaults of their own that depend on
//! the scene (the run's length in time units d / init_speed); they are the constants below.

use super::file::SceneFile;
use crate::math::Real;
use std::sync::LazyLock;

/// The paper's scene, as commented TOML. `Scene::default()` is this text, parsed.
pub const DEFAULT_SCENE_TOML: &str = r#"# vibrobox scene — McNamara & Falcon, "Simulations of dense granular gases without
# gravity with impact-velocity-dependent restitution coefficient". SI units throughout.

# Seed of the ChaCha8 generator that draws the initial state. Same scene + seed = same run.
seed = 1

[particles]
# Give either `layers` (n = N·d/L; n = 1 is 100 disks at L = 20 cm) or `count` (N).
layers = 5
diameter = 0.002        # d (m)
mass = 3e-5             # m (kg)
# Initial velocities: each component Gaussian, then the mean removed and rescaled so that
# the rms speed sqrt(<|v|²>) is exactly `init_speed` (m/s).
init_speed = 1.0
# "auto": random non-overlapping positions (random sequential addition), falling back to a
# triangular lattice when random placement jams; "random" or "lattice" force one of them.
placement = "auto"

[box]
kind = "vibrated"       # "vibrated" (piston below, fixed lid above) or "periodic" (no walls)
width = 0.2             # L (m), periodic in x
# Vibrated: lid height h is measured from the piston's highest position. Give `gap` = h − h0
# with h0 = n·d (the height of the bed at rest), or `lid_height` = h directly.
gap = 0.015
# Periodic boxes take two of `width`, `height`, `area_fraction` (only `area_fraction`: square).

[drive]
amplitude = 0.025       # peak-to-peak amplitude A (m)
# Give `velocity` V (m/s) or `frequency` f (Hz); V = 4·A·f. The piston follows two joined
# parabolas (acceleration ±16·A·f²): lowest at phase 0, highest at phase 1/2.
velocity = 2.0

[restitution]
# "velocity": the paper's r(v) = 1 − (1 − r0)(v/v0)^(1/5) for v ≤ v0, r0 (v/v0)^(−1/4) above.
# "constant": r = `r` for every impact. "elastic": r = 1. Disk–disk and disk–wall alike.
law = "velocity"
r0 = 0.95
v0 = 0.3                # m/s

[collapse_guard]
# Inelastic collapse: infinitely many collisions in finite time. "auto": on for every
# inelastic law, off for elastic disks. r(v) → 1 as v → 0 keeps clusters from collapsing (as
# the paper says), but a disk carried by the accelerating piston still bounces infinitely often
# in finite time (its speeds fall as k^-5). true / false force it. docs/accuracy.md measures it.
enabled = "auto"
# "speed": an impact slower than the threshold is elastic (it alters only the slowest impacts,
# whose energy is ~λ² of the drive's); threshold = speed_fraction × V (init_speed in periodic
# boxes), or give `threshold` (m/s).
# "tc" (Luding & McNamara 1998): elastic when a disk collided less than t_c before;
# t_c = `contact_fraction` (default 1e-6) × the drive period (d / init_speed in periodic
# boxes), or give `contact_time` (s). Both scale with the scene, so constant-r runs keep
# their exact scaling with V.
# "cluster" (the paper's "very tight clusters of three particles"): elastic when a third body
# (another disk; for a disk pair, also a wall) is within `cluster_gap` × d (default 1e-4, at
# most 0.5) of a participant, and below the speed rule's threshold (a lone disk on the piston is
# no cluster).
rule = "speed"
speed_fraction = 1e-4

[gravity]
g = 0.0                 # m/s², along −y (vibrated boxes only)

[run]
cycles = 100            # vibrated: drive cycles to run (or `time` in s)
skip_cycles = 10        # transient cycles left out of the averages (or `skip_time` in s)
samples_per_cycle = 20  # state samples per cycle (temperature, kinetic energy)
# Periodic boxes run for `time` (s), skip `skip_time` and sample every `sample_interval` (s).
"#;

/// The TC rule's t_c in units of the scene's time unit when neither `contact_time` nor
/// `contact_fraction` is given (the speed rule is the default; its value is in the text).
pub(super) const TC_CONTACT_FRACTION: Real = 1e-6;
/// The cluster rule's gap in diameters when `cluster_gap` is not given (the paper gives none).
pub(super) const CLUSTER_GAP_FRACTION: Real = 1e-4;
/// Periodic boxes run for this many time units d / init_speed unless `run.time` is given.
pub(super) const PERIODIC_TIME_UNITS: Real = 1000.0;
/// Periodic boxes take this many samples over the run unless `run.sample_interval` is given.
pub(super) const PERIODIC_SAMPLES: Real = 100.0;
/// Periodic boxes skip no transient unless `run.skip_time` is given.
pub(super) const PERIODIC_SKIP_TIME: Real = 0.0;

/// [`DEFAULT_SCENE_TOML`] as serde reads it: the value of every key a scene may leave out.
pub(super) fn defaults() -> &'static SceneFile {
    static DEFAULTS: LazyLock<SceneFile> = LazyLock::new(|| {
        toml::from_str(DEFAULT_SCENE_TOML).expect("DEFAULT_SCENE_TOML is a valid scene file")
    });
    &DEFAULTS
}

/// A key's value: the one given, else the built-in scene's.
pub(super) fn given_or<T: Clone>(given: &Option<T>, default: &Option<T>, key: &str) -> T {
    match given.as_ref().or(default.as_ref()) {
        Some(v) => v.clone(),
        None => panic!("DEFAULT_SCENE_TOML gives no `{key}`, which has no other default"),
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Scene, SceneFile, Walls};
    use super::*;

    /// An empty scene is the built-in scene: the defaults validation applies are the values
    /// `vibrobox scene --default` prints (every default is read from that text, and this fails
    /// if one is missing from it or validation takes another).
    #[test]
    fn empty_scene_is_the_default_scene() {
        assert_eq!(Scene::from_toml("").unwrap(), Scene::default());
        assert_eq!(SceneFile::default().validate().unwrap(), Scene::default());
    }

    /// The alternatives the built-in scene does not use take their defaults from it too: each
    /// pair's other key (count, frequency, lid_height, time, …) resolves to the same scene.
    #[test]
    fn alternatives_resolve_to_the_default_scene() {
        let s = Scene::default();
        let drive = s.drive().unwrap();
        let Walls::Vibrated { lid, .. } = s.walls else {
            panic!("the built-in scene is vibrated")
        };
        let sets = [
            format!("particles.count={}", s.count),
            format!("drive.frequency={}", drive.frequency),
            format!("box.lid_height={lid}"),
            format!("run.time={}", s.duration),
            format!("run.skip_time={}", s.skip),
            format!("run.sample_interval={}", s.sample_interval),
        ];
        for set in sets {
            let t = Scene::from_toml_with("", std::slice::from_ref(&set)).unwrap();
            assert_eq!(t, s, "{set}");
        }
    }

    /// Every key of the built-in scene is one the defaults are read from (no stray keys in the
    /// text that validation would ignore).
    #[test]
    fn default_scene_file_reads_back() {
        let f = defaults();
        let text = toml::to_string(f).unwrap();
        let back: SceneFile = toml::from_str(&text).unwrap();
        assert_eq!(&back, f);
        let raw: toml::Table = toml::from_str(DEFAULT_SCENE_TOML).unwrap();
        let reread: toml::Table = toml::from_str(&text).unwrap();
        assert_eq!(raw.len(), reread.len());
        for (k, v) in &raw {
            match (v, &reread[k]) {
                (toml::Value::Table(a), toml::Value::Table(b)) => {
                    let mut a: Vec<_> = a.keys().collect();
                    let mut b: Vec<_> = b.keys().collect();
                    a.sort();
                    b.sort();
                    assert_eq!(a, b, "[{k}]");
                }
                _ => assert!(!v.is_table(), "{k}"),
            }
        }
    }
}
