//! The scene: a TOML file (unknown keys rejected) validated into typed settings.
//!
//! Two stages, as in ripgrep: [`SceneFile`] is what serde reads (every key optional, defaults
//! filled in from the paper), [`Scene`] is the validated, resolved form the engine takes.
//! Every error names the field, the valid range and the value found.
//!
//! SI units throughout. The built-in default is the paper's scene, written out with comments in
//! [`DEFAULT_SCENE_TOML`] (`vibrobox scene --default` prints it).

use crate::math::Real;
use crate::model::drive::Drive;
use crate::model::restitution::Restitution;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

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
# TC model (Luding & McNamara 1998): a collision is elastic when one of its particles
# collided (with anything) less than `contact_time` seconds before.
enabled = true
contact_time = 1e-5     # t_c (s)

[gravity]
g = 0.0                 # m/s², along −y (vibrated boxes only)

[run]
cycles = 100            # vibrated: drive cycles to run (or `time` in s)
skip_cycles = 10        # transient cycles left out of the averages (or `skip_time` in s)
samples_per_cycle = 20  # state samples per cycle (temperature, kinetic energy)
# Periodic boxes run for `time` (s), skip `skip_time` and sample every `sample_interval` (s).
"#;

/// Errors in a scene, each naming the field.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SceneError {
    #[error("scene: {0}")]
    Syntax(String),
    #[error("scene field `{field}`: expected {expected}, found {found}")]
    Invalid {
        field: String,
        expected: String,
        found: String,
    },
    #[error("scene fields `{a}` and `{b}` cannot both be given ({why})")]
    Conflict { a: String, b: String, why: String },
    #[error("scene field `{field}` is required: {why}")]
    Missing { field: String, why: String },
    #[error("`--set {0}`: expected key=value, e.g. --set drive.velocity=2.5")]
    BadSet(String),
}

fn invalid(field: &str, expected: &str, found: impl std::fmt::Display) -> SceneError {
    SceneError::Invalid {
        field: field.into(),
        expected: expected.into(),
        found: found.to_string(),
    }
}

// ---------------------------------------------------------------------------------------------
// Stage 1: the file as serde reads it.

/// The scene file, as read from TOML. Every key is optional; missing keys take the paper's
/// values, except where a section's kind makes them meaningless.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    #[serde(default)]
    pub particles: ParticlesFile,
    #[serde(default, rename = "box")]
    pub box_: BoxFile,
    #[serde(default)]
    pub drive: DriveFile,
    #[serde(default)]
    pub restitution: RestitutionFile,
    #[serde(default)]
    pub collapse_guard: GuardFile,
    #[serde(default)]
    pub gravity: GravityFile,
    #[serde(default)]
    pub run: RunFile,
}

#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ParticlesFile {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub layers: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub count: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diameter: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub init_speed: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub placement: Option<String>,
}

#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BoxFile {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub width: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gap: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lid_height: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub height: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub area_fraction: Option<Real>,
}

#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DriveFile {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub amplitude: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frequency: Option<Real>,
}

#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RestitutionFile {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub law: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub r0: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub v0: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub r: Option<Real>,
}

#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GuardFile {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub enabled: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_time: Option<Real>,
}

#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GravityFile {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub g: Option<Real>,
}

#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunFile {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cycles: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skip_cycles: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skip_time: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub samples_per_cycle: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sample_interval: Option<Real>,
}

// ---------------------------------------------------------------------------------------------
// Stage 2: the validated scene.

/// How initial positions are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Placement {
    Auto,
    Random,
    Lattice,
}

/// The walls in y.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Walls {
    /// Piston below (top position y = 0, lowest −A) and a fixed lid at y = `lid`.
    Vibrated { lid: Real, drive: Drive },
    /// Periodic in y with this height; no walls.
    Periodic { height: Real },
}

/// The collapse guard.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Guard {
    Off,
    /// TC model: elastic when a participant collided less than `contact_time` ago.
    Tc {
        contact_time: Real,
    },
}

/// A validated scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub seed: u64,
    pub count: usize,
    pub diameter: Real,
    pub mass: Real,
    pub init_speed: Real,
    pub placement: Placement,
    pub width: Real,
    pub walls: Walls,
    pub restitution: Restitution,
    pub guard: Guard,
    pub gravity: Real,
    /// Simulated time to run (s).
    pub duration: Real,
    /// Transient left out of averages (s).
    pub skip: Real,
    /// Time between state samples (s).
    pub sample_interval: Real,
}

impl Default for Scene {
    fn default() -> Self {
        Scene::from_toml(DEFAULT_SCENE_TOML).expect("the built-in scene is valid")
    }
}

fn positive(field: &str, v: Real) -> Result<Real, SceneError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(invalid(field, "a finite number > 0", v))
    }
}

fn non_negative(field: &str, v: Real) -> Result<Real, SceneError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(invalid(field, "a finite number ≥ 0", v))
    }
}

fn one_of<T>(a: (&str, Option<T>), b: (&str, Option<T>), why: &str) -> Result<(), SceneError> {
    if a.1.is_some() && b.1.is_some() {
        return Err(SceneError::Conflict {
            a: a.0.into(),
            b: b.0.into(),
            why: why.into(),
        });
    }
    Ok(())
}

/// Largest area fraction the placement accepts (the triangular close packing is 0.9069).
pub const MAX_AREA_FRACTION: Real = 0.85;

impl Scene {
    /// Parse and validate a TOML scene.
    pub fn from_toml(text: &str) -> Result<Scene, SceneError> {
        Self::from_toml_with(text, &[])
    }

    /// Parse a TOML scene, apply `key=value` overrides (dotted keys, TOML values), validate.
    pub fn from_toml_with(text: &str, sets: &[String]) -> Result<Scene, SceneError> {
        let mut value: toml::Table =
            toml::from_str(text).map_err(|e| SceneError::Syntax(e.to_string()))?;
        for s in sets {
            apply_set(&mut value, s)?;
        }
        check_keys(&value)?;
        let file: SceneFile = toml::Value::Table(value)
            .try_into()
            .map_err(|e: toml::de::Error| SceneError::Syntax(e.to_string()))?;
        file.validate()
    }

    /// Area fraction of the disks in the whole box (vibrated: with the piston at its top).
    pub fn area_fraction(&self) -> Real {
        let area = match self.walls {
            Walls::Vibrated { lid, .. } => self.width * lid,
            Walls::Periodic { height } => self.width * height,
        };
        self.count as Real * PI * self.diameter * self.diameter / 4.0 / area
    }

    /// Number of layers n = N·d/L.
    pub fn layers(&self) -> Real {
        // N / (L/d), not N·d/L: at the default L/d = 100 (exact in floating point) this gives
        // 1.5 for N = 150, where N·d/L gives 1.4999999999999998 (as it does for 30% of N).
        self.count as Real / (self.width / self.diameter)
    }

    /// The drive, for vibrated boxes.
    pub fn drive(&self) -> Option<Drive> {
        match self.walls {
            Walls::Vibrated { drive, .. } => Some(drive),
            Walls::Periodic { .. } => None,
        }
    }

    /// The natural time unit: the drive period, or d / init_speed for periodic boxes.
    pub fn time_unit(&self) -> Real {
        match self.drive() {
            Some(d) => d.period(),
            None => self.diameter / self.init_speed,
        }
    }

    /// The resolved scene as a complete [`SceneFile`] (every key explicit), which reads back
    /// to the same scene.
    pub fn to_file(&self) -> SceneFile {
        let (law, r0, v0, r) = match self.restitution {
            Restitution::Elastic => ("elastic", None, None, None),
            Restitution::Constant(r) => ("constant", None, None, Some(r)),
            Restitution::Velocity { r0, v0 } => ("velocity", Some(r0), Some(v0), None),
        };
        let (enabled, tc) = match self.guard {
            Guard::Off => (false, None),
            Guard::Tc { contact_time } => (true, Some(contact_time)),
        };
        let placement = match self.placement {
            Placement::Auto => "auto",
            Placement::Random => "random",
            Placement::Lattice => "lattice",
        };
        let (box_, drive, run) = match self.walls {
            Walls::Vibrated { lid, drive } => (
                BoxFile {
                    kind: Some("vibrated".into()),
                    width: Some(self.width),
                    lid_height: Some(lid),
                    ..Default::default()
                },
                DriveFile {
                    amplitude: Some(drive.amplitude),
                    frequency: Some(drive.frequency),
                    velocity: None,
                },
                RunFile {
                    time: Some(self.duration),
                    skip_time: Some(self.skip),
                    sample_interval: Some(self.sample_interval),
                    ..Default::default()
                },
            ),
            Walls::Periodic { height } => (
                BoxFile {
                    kind: Some("periodic".into()),
                    width: Some(self.width),
                    height: Some(height),
                    ..Default::default()
                },
                DriveFile::default(),
                RunFile {
                    time: Some(self.duration),
                    skip_time: Some(self.skip),
                    sample_interval: Some(self.sample_interval),
                    ..Default::default()
                },
            ),
        };
        SceneFile {
            seed: Some(self.seed),
            particles: ParticlesFile {
                layers: None,
                count: Some(self.count as u64),
                diameter: Some(self.diameter),
                mass: Some(self.mass),
                init_speed: Some(self.init_speed),
                placement: Some(placement.into()),
            },
            box_,
            drive,
            restitution: RestitutionFile {
                law: Some(law.into()),
                r0,
                v0,
                r,
            },
            collapse_guard: GuardFile {
                enabled: Some(enabled),
                contact_time: tc,
            },
            gravity: GravityFile {
                g: Some(self.gravity),
            },
            run,
        }
    }

    /// The resolved scene as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.to_file()).unwrap_or_default()
    }
}

/// Known keys, by table (the top level is "").
const KNOWN_KEYS: [(&str, &[&str]); 9] = [
    (
        "",
        &[
            "seed",
            "particles",
            "box",
            "drive",
            "restitution",
            "collapse_guard",
            "gravity",
            "run",
        ],
    ),
    (
        "particles",
        &[
            "layers",
            "count",
            "diameter",
            "mass",
            "init_speed",
            "placement",
        ],
    ),
    (
        "box",
        &[
            "kind",
            "width",
            "gap",
            "lid_height",
            "height",
            "area_fraction",
        ],
    ),
    ("drive", &["amplitude", "velocity", "frequency"]),
    ("restitution", &["law", "r0", "v0", "r"]),
    ("collapse_guard", &["enabled", "contact_time"]),
    ("gravity", &["g"]),
    (
        "run",
        &[
            "cycles",
            "time",
            "skip_cycles",
            "skip_time",
            "samples_per_cycle",
            "sample_interval",
        ],
    ),
    ("seed", &[]),
];

/// Refuse unknown keys with their dotted path and the keys that table knows.
fn check_keys(table: &toml::Table) -> Result<(), SceneError> {
    let known = |t: &str| KNOWN_KEYS.iter().find(|(n, _)| *n == t).map(|(_, k)| *k);
    for (key, value) in table {
        let top = known("").unwrap_or(&[]);
        if !top.contains(&key.as_str()) {
            return Err(invalid(
                key,
                &format!("a known key (one of: {})", top.join(", ")),
                "an unknown key",
            ));
        }
        if let toml::Value::Table(inner) = value {
            let keys = known(key).unwrap_or(&[]);
            for k in inner.keys() {
                if !keys.contains(&k.as_str()) {
                    return Err(invalid(
                        &format!("{key}.{k}"),
                        &format!("a known key of [{key}] (one of: {})", keys.join(", ")),
                        "an unknown key",
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Apply one `key=value` override to a TOML table; the value is parsed as TOML (number, bool,
/// string; a bare word is taken as a string).
pub fn apply_set(table: &mut toml::Table, set: &str) -> Result<(), SceneError> {
    let (key, raw) = set
        .split_once('=')
        .ok_or_else(|| SceneError::BadSet(set.into()))?;
    let key = key.trim();
    if key.is_empty() {
        return Err(SceneError::BadSet(set.into()));
    }
    let raw = raw.trim();
    let parts: Vec<&str> = key.split('.').collect();
    if raw.is_empty() {
        // `key=` removes the key, so its default (or an alternative) applies.
        let mut cur = &mut *table;
        for p in &parts[..parts.len() - 1] {
            match cur.get_mut(*p) {
                Some(toml::Value::Table(t)) => cur = t,
                _ => return Ok(()),
            }
        }
        cur.remove(parts[parts.len() - 1]);
        return Ok(());
    }
    let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
        Err(_) => toml::Value::String(raw.into()),
    };
    let mut cur = table;
    for p in &parts[..parts.len() - 1] {
        let entry = cur
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(Default::default()));
        cur = match entry {
            toml::Value::Table(t) => t,
            _ => {
                return Err(invalid(
                    key,
                    "a key inside a table",
                    format!("`{p}` is not a table"),
                ))
            }
        };
    }
    let last = parts[parts.len() - 1].to_string();
    // Setting one of a pair of alternatives replaces the other, so `--set particles.count=400`
    // works on a scene that gives `layers`.
    const ALTERNATIVES: [(&str, &str); 6] = [
        ("layers", "count"),
        ("velocity", "frequency"),
        ("gap", "lid_height"),
        ("cycles", "time"),
        ("skip_cycles", "skip_time"),
        ("samples_per_cycle", "sample_interval"),
    ];
    for (a, b) in ALTERNATIVES {
        if last == a {
            cur.remove(b);
        } else if last == b {
            cur.remove(a);
        }
    }
    // Choosing a restitution law drops the parameters of the other laws.
    if key == "restitution.law" {
        let drop: &[&str] = match value.as_str() {
            Some("constant") => &["r0", "v0"],
            Some("elastic") => &["r0", "v0", "r"],
            Some("velocity") => &["r"],
            _ => &[],
        };
        for d in drop {
            cur.remove(*d);
        }
    }
    cur.insert(last, value);
    Ok(())
}

impl SceneFile {
    /// Validate into a [`Scene`].
    pub fn validate(&self) -> Result<Scene, SceneError> {
        let p = &self.particles;
        let diameter = positive("particles.diameter", p.diameter.unwrap_or(0.002))?;
        let mass = positive("particles.mass", p.mass.unwrap_or(3e-5))?;
        let init_speed = positive("particles.init_speed", p.init_speed.unwrap_or(1.0))?;
        let placement = match p.placement.as_deref().unwrap_or("auto") {
            "auto" => Placement::Auto,
            "random" => Placement::Random,
            "lattice" => Placement::Lattice,
            other => {
                return Err(invalid(
                    "particles.placement",
                    "\"auto\", \"random\" or \"lattice\"",
                    format!("{other:?}"),
                ))
            }
        };
        one_of(
            ("particles.layers", p.layers),
            ("particles.count", p.count.map(|c| c as Real)),
            "give one",
        )?;

        let b = &self.box_;
        let kind = b.kind.as_deref().unwrap_or("vibrated");
        let gravity = non_negative("gravity.g", self.gravity.g.unwrap_or(0.0))?;

        // Particle count needs the width (n = N d / L).
        let count_from = |width: Real| -> Result<usize, SceneError> {
            if let Some(c) = p.count {
                if c == 0 || c > 50_000_000 {
                    return Err(invalid("particles.count", "an integer in 1..=50000000", c));
                }
                Ok(c as usize)
            } else {
                let n = p.layers.unwrap_or(5.0);
                let n = positive("particles.layers", n)?;
                let c = (n * width / diameter).round();
                if !(1.0..=5e7).contains(&c) {
                    return Err(invalid(
                        "particles.layers",
                        "a value giving 1..=50000000 disks (N = n·L/d)",
                        n,
                    ));
                }
                Ok(c as usize)
            }
        };

        let (width, count, walls) = match kind {
            "vibrated" => {
                for (f, v) in [
                    ("box.height", b.height),
                    ("box.area_fraction", b.area_fraction),
                ] {
                    if let Some(v) = v {
                        return Err(invalid(
                            f,
                            "no value in a vibrated box (use box.gap or box.lid_height)",
                            v,
                        ));
                    }
                }
                let width = positive("box.width", b.width.unwrap_or(0.2))?;
                let count = count_from(width)?;
                let h0 = count as Real * diameter * diameter / width;
                one_of(
                    ("box.gap", b.gap),
                    ("box.lid_height", b.lid_height),
                    "the lid height is h = h0 + gap",
                )?;
                let lid = match (b.gap, b.lid_height) {
                    (_, Some(h)) => {
                        if !(h.is_finite() && h > h0 && h >= diameter) {
                            return Err(invalid(
                                "box.lid_height",
                                &format!("h > h0 = n·d = {h0:.6} m and h ≥ d"),
                                h,
                            ));
                        }
                        h
                    }
                    (g, None) => {
                        let g = positive("box.gap", g.unwrap_or(0.015))?;
                        (h0 + g).max(diameter)
                    }
                };
                let d = &self.drive;
                let amplitude = non_negative("drive.amplitude", d.amplitude.unwrap_or(0.025))?;
                one_of(
                    ("drive.velocity", d.velocity),
                    ("drive.frequency", d.frequency),
                    "V = 4·A·f",
                )?;
                let frequency = match (d.velocity, d.frequency) {
                    (_, Some(f)) => positive("drive.frequency", f)?,
                    (v, None) => {
                        let v = positive("drive.velocity", v.unwrap_or(2.0))?;
                        if amplitude == 0.0 {
                            return Err(SceneError::Missing {
                                field: "drive.frequency".into(),
                                why:
                                    "with drive.amplitude = 0 the velocity cannot set the frequency"
                                        .into(),
                            });
                        }
                        v / (4.0 * amplitude)
                    }
                };
                (
                    width,
                    count,
                    Walls::Vibrated {
                        lid,
                        drive: Drive {
                            amplitude,
                            frequency,
                        },
                    },
                )
            }
            "periodic" => {
                for (f, v) in [("box.gap", b.gap), ("box.lid_height", b.lid_height)] {
                    if let Some(v) = v {
                        return Err(invalid(
                            f,
                            "no value in a periodic box (use box.height or box.area_fraction)",
                            v,
                        ));
                    }
                }
                if gravity != 0.0 {
                    return Err(invalid(
                        "gravity.g",
                        "0 in a periodic box (gravity needs walls)",
                        gravity,
                    ));
                }
                let disk_area = PI * diameter * diameter / 4.0;
                let (width, height, count) = match (b.width, b.height, b.area_fraction) {
                    (Some(w), Some(h), None) => {
                        let w = positive("box.width", w)?;
                        let h = positive("box.height", h)?;
                        (w, h, count_from(w)?)
                    }
                    (w, None, Some(phi)) => {
                        if !(phi.is_finite() && phi > 0.0 && phi <= MAX_AREA_FRACTION) {
                            return Err(invalid("box.area_fraction", &format!("a number in (0, {MAX_AREA_FRACTION}]"), phi));
                        }
                        match w {
                            Some(w) => {
                                let w = positive("box.width", w)?;
                                let c = count_from(w)?;
                                (w, c as Real * disk_area / (phi * w), c)
                            }
                            None => {
                                if p.count.is_none() {
                                    return Err(SceneError::Missing {
                                        field: "particles.count".into(),
                                        why: "a square periodic box from box.area_fraction needs the disk count".into(),
                                    });
                                }
                                let c = count_from(1.0)?;
                                let side = (c as Real * disk_area / phi).sqrt();
                                (side, side, c)
                            }
                        }
                    }
                    (None, Some(h), Some(phi)) => {
                        let h = positive("box.height", h)?;
                        let c = match p.count {
                            Some(_) => count_from(1.0)?,
                            None => {
                                return Err(SceneError::Missing {
                                    field: "particles.count".into(),
                                    why: "box.height with box.area_fraction needs the disk count".into(),
                                })
                            }
                        };
                        (c as Real * disk_area / (phi * h), h, c)
                    }
                    (Some(_), Some(_), Some(_)) => {
                        return Err(SceneError::Conflict {
                            a: "box.height".into(),
                            b: "box.area_fraction".into(),
                            why: "give two of width, height, area_fraction".into(),
                        })
                    }
                    _ => {
                        return Err(SceneError::Missing {
                            field: "box.area_fraction".into(),
                            why: "a periodic box needs two of box.width, box.height, box.area_fraction (or area_fraction alone for a square)".into(),
                        })
                    }
                };
                let margin = 3.0 * diameter * (1.0 + 1e-6);
                if width < margin || height < margin {
                    return Err(invalid(
                        "box.width",
                        "a periodic box at least 3 diameters wide and high",
                        format!("{width} × {height} m"),
                    ));
                }
                (width, count, Walls::Periodic { height })
            }
            other => {
                return Err(invalid(
                    "box.kind",
                    "\"vibrated\" or \"periodic\"",
                    format!("{other:?}"),
                ))
            }
        };
        if width < 3.0 * diameter * (1.0 + 1e-6) {
            return Err(invalid(
                "box.width",
                &format!("at least 3 diameters ({} m)", 3.0 * diameter),
                width,
            ));
        }

        let r = &self.restitution;
        let restitution = match r.law.as_deref().unwrap_or("velocity") {
            "velocity" => {
                if let Some(v) = r.r {
                    return Err(invalid(
                        "restitution.r",
                        "no value with law = \"velocity\" (use r0, v0)",
                        v,
                    ));
                }
                let r0 = r.r0.unwrap_or(0.95);
                if !(r0 > 0.0 && r0 <= 1.0) {
                    return Err(invalid("restitution.r0", "a number in (0, 1]", r0));
                }
                let v0 = positive("restitution.v0", r.v0.unwrap_or(0.3))?;
                Restitution::Velocity { r0, v0 }
            }
            "constant" => {
                for (f, v) in [("restitution.r0", r.r0), ("restitution.v0", r.v0)] {
                    if let Some(v) = v {
                        return Err(invalid(f, "no value with law = \"constant\" (use r)", v));
                    }
                }
                let c = r.r.ok_or_else(|| SceneError::Missing {
                    field: "restitution.r".into(),
                    why: "law = \"constant\" needs r in (0, 1]".into(),
                })?;
                if !(c > 0.0 && c <= 1.0) {
                    return Err(invalid("restitution.r", "a number in (0, 1]", c));
                }
                Restitution::Constant(c)
            }
            "elastic" => {
                for (f, v) in [
                    ("restitution.r", r.r),
                    ("restitution.r0", r.r0),
                    ("restitution.v0", r.v0),
                ] {
                    if let Some(v) = v {
                        return Err(invalid(f, "no value with law = \"elastic\"", v));
                    }
                }
                Restitution::Elastic
            }
            other => {
                return Err(invalid(
                    "restitution.law",
                    "\"velocity\", \"constant\" or \"elastic\"",
                    format!("{other:?}"),
                ))
            }
        };

        let g = &self.collapse_guard;
        let guard = if g.enabled.unwrap_or(true) {
            Guard::Tc {
                contact_time: positive(
                    "collapse_guard.contact_time",
                    g.contact_time.unwrap_or(1e-5),
                )?,
            }
        } else {
            Guard::Off
        };

        let run = &self.run;
        let drive = match walls {
            Walls::Vibrated { drive, .. } => Some(drive),
            Walls::Periodic { .. } => None,
        };
        one_of(
            ("run.cycles", run.cycles),
            ("run.time", run.time),
            "give one duration",
        )?;
        one_of(
            ("run.skip_cycles", run.skip_cycles),
            ("run.skip_time", run.skip_time),
            "give one",
        )?;
        one_of(
            (
                "run.samples_per_cycle",
                run.samples_per_cycle.map(|s| s as Real),
            ),
            ("run.sample_interval", run.sample_interval),
            "give one",
        )?;
        let (duration, skip, sample_interval) = match drive {
            Some(d) => {
                let period = d.period();
                let duration = match (run.cycles, run.time) {
                    (_, Some(t)) => positive("run.time", t)?,
                    (c, None) => positive("run.cycles", c.unwrap_or(100.0))? * period,
                };
                let skip = match (run.skip_cycles, run.skip_time) {
                    (_, Some(t)) => non_negative("run.skip_time", t)?,
                    (c, None) => non_negative("run.skip_cycles", c.unwrap_or(10.0))? * period,
                };
                let dt = match (run.samples_per_cycle, run.sample_interval) {
                    (_, Some(dt)) => positive("run.sample_interval", dt)?,
                    (s, None) => {
                        let s = s.unwrap_or(20);
                        if s == 0 {
                            return Err(invalid("run.samples_per_cycle", "an integer ≥ 1", s));
                        }
                        period / s as Real
                    }
                };
                (duration, skip, dt)
            }
            None => {
                if let Some(c) = run.cycles {
                    return Err(invalid(
                        "run.cycles",
                        "no value in a periodic box (use run.time)",
                        c,
                    ));
                }
                if let Some(c) = run.skip_cycles {
                    return Err(invalid(
                        "run.skip_cycles",
                        "no value in a periodic box (use run.skip_time)",
                        c,
                    ));
                }
                if let Some(s) = run.samples_per_cycle {
                    return Err(invalid(
                        "run.samples_per_cycle",
                        "no value in a periodic box (use run.sample_interval)",
                        s,
                    ));
                }
                let unit = diameter / init_speed;
                let duration = positive("run.time", run.time.unwrap_or(1000.0 * unit))?;
                let skip = non_negative("run.skip_time", run.skip_time.unwrap_or(0.0))?;
                let dt = positive(
                    "run.sample_interval",
                    run.sample_interval.unwrap_or(duration / 100.0),
                )?;
                (duration, skip, dt)
            }
        };
        if skip >= duration {
            return Err(match drive {
                Some(d) => invalid(
                    "run.skip_cycles",
                    &format!(
                        "fewer skipped cycles than run cycles ({:.6})",
                        duration * d.frequency
                    ),
                    format!("{:.6}", skip * d.frequency),
                ),
                None => invalid(
                    "run.skip_time",
                    &format!("less than run.time ({duration} s)"),
                    format!("{skip} s"),
                ),
            });
        }

        let scene = Scene {
            seed: self.seed.unwrap_or(1),
            count,
            diameter,
            mass,
            init_speed,
            placement,
            width,
            walls,
            restitution,
            guard,
            gravity,
            duration,
            skip,
            sample_interval,
        };
        // More disks than fit: the tightest the box gets (piston at its top).
        let phi = scene.area_fraction();
        if phi > MAX_AREA_FRACTION {
            let field = if p.count.is_some() {
                "particles.count"
            } else {
                "particles.layers"
            };
            return Err(invalid(
                field,
                &format!("disks covering at most {MAX_AREA_FRACTION} of the box"),
                format!("{count} disks covering {phi:.3}"),
            ));
        }
        Ok(scene)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reported layer count is the decimal the user would write: at the default width and
    /// diameter (L/d = 100), N disks are exactly N/100 layers as printed (`1.5`, not
    /// `1.4999999999999998`), for every N up to 5000.
    #[test]
    fn layers_print_as_written() {
        for n in 1..=5000usize {
            let scene =
                Scene::from_toml_with(DEFAULT_SCENE_TOML, &[format!("particles.count={n}")]);
            let Ok(scene) = scene else { continue };
            let want = format!("{}", n as f64 / 100.0);
            assert_eq!(format!("{}", scene.layers()), want, "N = {n}");
        }
        let scene =
            Scene::from_toml_with(DEFAULT_SCENE_TOML, &["particles.layers=1.5".to_string()])
                .unwrap();
        assert_eq!((scene.count, scene.layers()), (150, 1.5));
    }

    /// Every key the early check knows is a field serde accepts (so the two lists agree).
    #[test]
    fn known_keys_are_fields() {
        for (table, keys) in KNOWN_KEYS {
            if table.is_empty() || keys.is_empty() {
                continue;
            }
            for key in keys.iter() {
                let text = format!("[{table}]\n{key} = 1\n");
                let value: toml::Table = toml::from_str(&text).unwrap();
                check_keys(&value).unwrap();
                if let Err(e) = toml::Value::Table(value).try_into::<SceneFile>() {
                    assert!(
                        !e.to_string().contains("unknown field"),
                        "{table}.{key}: {e}"
                    );
                }
            }
        }
    }

    #[test]
    fn default_scene_is_the_papers() {
        let s = Scene::default();
        assert_eq!(s.count, 500);
        assert_eq!(s.diameter, 0.002);
        let Walls::Vibrated { lid, drive } = s.walls else {
            panic!()
        };
        assert!(
            (lid - 0.025).abs() < 1e-15,
            "n = 5 gives h = 2.5 cm (paper, Fig. 2)"
        );
        assert!((drive.frequency - 20.0).abs() < 1e-12 && (drive.top_speed() - 2.0).abs() < 1e-12);
        assert_eq!(s.restitution, Restitution::Velocity { r0: 0.95, v0: 0.3 });
    }

    #[test]
    fn resolved_scene_round_trips_through_toml() {
        let s = Scene::default();
        let back = Scene::from_toml(&s.to_toml()).unwrap();
        assert_eq!(s, back);
    }

    #[test]
    fn sets_override_and_replace_alternatives() {
        let s = Scene::from_toml_with(
            DEFAULT_SCENE_TOML,
            &[
                "particles.count=250".into(),
                "drive.frequency=10".into(),
                "restitution.law=elastic".into(),
                "restitution.r0=0.95".into(),
            ],
        );
        // r0 with an elastic law is an error naming the field.
        assert!(
            matches!(s, Err(SceneError::Invalid { ref field, .. }) if field == "restitution.r0")
        );
        let s = Scene::from_toml_with(
            DEFAULT_SCENE_TOML,
            &["particles.count=250".into(), "drive.frequency=10".into()],
        )
        .unwrap();
        assert_eq!(s.count, 250);
        assert_eq!(s.drive().unwrap().frequency, 10.0);
    }
}
