//! The scene: a TOML file (unknown keys rejected) validated into typed settings.
//!
//! Two stages, as in ripgrep: [`SceneFile`] is what serde reads (every key optional, every
//! choice an enum), [`Scene`] is the validated, resolved form the engine takes.
//! Every error names the field, the valid range and the value found.
//!
//! SI units throughout. The built-in default is the paper's scene, written out with comments in
//! [`DEFAULT_SCENE_TOML`] (`vibrobox scene --default` prints it); a key a scene leaves out takes
//! the value that text gives it.
//!
//! The module's files: `file.rs` (the serde structs and the choice enums), `default.rs` (the
//! built-in scene, the one statement of every default), `validate.rs` (one validation per
//! section), `keys.rs` (the keys the structs accept, for the unknown-key check) and `sets.rs`
//! (`--set key=value`).

mod default;
mod file;
mod keys;
pub mod sets;
mod validate;

pub use default::DEFAULT_SCENE_TOML;
pub use file::{
    BoxFile, BoxKind, Choice, DriveFile, GravityFile, GuardFile, GuardRule, Law, ParticlesFile,
    RestitutionFile, RunFile, SceneFile, Switch,
};
pub use sets::apply_set;

use crate::math::Real;
use crate::model::drive::Drive;
use crate::model::restitution::Restitution;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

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
    /// The transient to skip is not shorter than the run (its own variant, so that a command
    /// line that shortened the run can shorten the skip with it: [`crate::study::args`]).
    #[error(
        "scene field `{field}`: expected a transient shorter than the run ({run}), found {skip}"
    )]
    SkipTooLong {
        field: String,
        skip: String,
        run: String,
    },
}

/// The most a scene or sweep file may hold (1 MiB; a scene is a few hundred bytes). A larger
/// input, or an endless one such as `/dev/zero`, is refused before it fills the memory.
pub const MAX_INPUT_BYTES: u64 = 1 << 20;

/// Read a scene or sweep file as text, refusing one larger than [`MAX_INPUT_BYTES`].
pub fn read_input(path: &std::path::Path) -> std::io::Result<String> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::fs::File::open(path)?
        .take(MAX_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(std::io::Error::other(format!(
            "larger than {} MiB, the most a scene or sweep file may hold",
            MAX_INPUT_BYTES >> 20
        )));
    }
    String::from_utf8(bytes)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e.utf8_error()))
}

/// A number as a user would write it: `0.015`, `1e-300`, `1e308` (not 300 zeros), and a
/// value that is a product's rounding (3 × 1e-4 = 0.00030000000000000003) as the decimal it
/// rounds from (`0.0003`): the shortest form when it has at most 15 significant digits, else
/// 12 (a relative change below 5e-13, far below anything a scene sets).
pub fn num(v: Real) -> String {
    let write = |v: Real| {
        let a = v.abs();
        if v == 0.0 || !v.is_finite() || (1e-4..1e15).contains(&a) {
            format!("{v}")
        } else {
            format!("{v:e}")
        }
    };
    let s = write(v);
    let digits = s
        .split(['e', 'E'])
        .next()
        .unwrap_or("")
        .chars()
        .filter(char::is_ascii_digit)
        .collect::<String>();
    if digits.trim_start_matches('0').len() <= 15 {
        return s;
    }
    match format!("{v:.11e}").parse::<Real>() {
        Ok(r) => write(r),
        Err(_) => s,
    }
}

fn invalid(field: &str, expected: &str, found: impl std::fmt::Display) -> SceneError {
    SceneError::Invalid {
        field: field.into(),
        expected: expected.into(),
        found: found.to_string(),
    }
}

// ---------------------------------------------------------------------------------------------
// The validated scene.

/// How initial positions are drawn (`particles.placement`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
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

/// The collapse guard, as the scene resolved it (`collapse_guard.enabled = "auto"` is on
/// only for a law that can collapse, [`Restitution::can_collapse`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Guard {
    Off,
    /// TC model: elastic when a participant collided less than `contact_time` ago.
    Tc {
        contact_time: Real,
    },
    /// Speed rule: elastic when the impact speed is below `threshold` (m/s).
    Speed {
        threshold: Real,
    },
    /// Cluster rule: elastic when a third body (another disk; for a disk pair, also a wall)
    /// lies within `gap` (m) of a participant, as the paper's guard on "very tight clusters
    /// of three particles" (McNamara & Falcon, Sec. 2.2; the paper gives no gap), on top of
    /// the speed rule's `threshold` (m/s), which keeps a lone disk on the piston (two bodies,
    /// no cluster) from stalling.
    Cluster {
        gap: Real,
        threshold: Real,
    },
}

/// The form a scene was written in: the TOML table it was read from, `--set`s applied, kept
/// so that the resolved scene is written out in the user's own keys (`layers`, `velocity`,
/// `gap`, `cycles`), which behave under a later `--set` as the original did. Scenes compare
/// equal whatever their form: a scene's equality is its physics.
#[derive(Debug, Clone, Default)]
pub struct SceneForm(Option<std::sync::Arc<toml::Table>>);

impl PartialEq for SceneForm {
    fn eq(&self, _: &SceneForm) -> bool {
        true
    }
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
    /// The keys it was written with (none for a scene built from a [`SceneFile`]).
    pub form: SceneForm,
}

impl Default for Scene {
    fn default() -> Self {
        Scene::from_toml(DEFAULT_SCENE_TOML).expect("the built-in scene is valid")
    }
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
        keys::check_keys(&value)?;
        let file: SceneFile = toml::Value::Table(value.clone())
            .try_into()
            .map_err(|e: toml::de::Error| SceneError::Syntax(e.to_string()))?;
        let mut scene = file.validate()?;
        scene.form = SceneForm(Some(std::sync::Arc::new(value)));
        Ok(scene)
    }

    /// Area fraction of the disks in the whole box (vibrated: with the piston at its top).
    pub fn area_fraction(&self) -> Real {
        let area = match self.walls {
            Walls::Vibrated { lid, .. } => self.width * lid,
            Walls::Periodic { height } => self.width * height,
        };
        self.count as Real * PI * self.diameter * self.diameter / 4.0 / area
    }

    /// Height the disks can move over: lid height plus amplitude, or the periodic height.
    pub fn height_span(&self) -> Real {
        match self.walls {
            Walls::Vibrated { lid, drive } => lid + drive.amplitude,
            Walls::Periodic { height } => height,
        }
    }

    /// The free-fall speed over the box, √(2·g·H).
    pub fn free_fall_speed(&self) -> Real {
        (2.0 * self.gravity * self.height_span()).sqrt()
    }

    /// The speed scale of the run: the largest of the initial rms speed, the piston's top
    /// speed and the free-fall speed over the box.
    pub fn speed_scale(&self) -> Real {
        let v = self.drive().map_or(0.0, |d| d.top_speed());
        self.init_speed.max(v).max(self.free_fall_speed())
    }

    /// A rough count of the run's collisions, N·v·t/d (each disk crossing its diameter once
    /// per collision at the speed scale): within a factor of a few of the measured count for
    /// the paper's scene (2.5·10⁶ against 1.6·10⁶ for 100 cycles). Runs estimated above
    /// 10¹³ are refused when the scene is validated.
    pub fn collision_estimate(&self) -> Real {
        self.count as Real * self.speed_scale() * self.duration / self.diameter
    }

    /// Number of layers n = N·d/L.
    pub fn layers(&self) -> Real {
        // N / (L/d), not N·d/L: at the default L/d = 100 (exact in floating point) this gives
        // 1.5 for N = 150, where N·d/L gives 1.4999999999999998 (as it does for 30% of N).
        self.count as Real / (self.width / self.diameter)
    }

    /// The gap h − h0 between the lid and a packed layer stack's top (m), for vibrated boxes:
    /// the lid less n·d (a few ulps from the `box.gap` the scene was given).
    pub fn gap(&self) -> Option<Real> {
        match self.walls {
            Walls::Vibrated { lid, .. } => Some(lid - self.layers() * self.diameter),
            Walls::Periodic { .. } => None,
        }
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

    /// Which collapse guard this scene runs with, and why, in one line (what `simulate`
    /// prints). Read from the resolved scene alone, so a recorded scene says the same.
    pub fn guard_note(&self) -> String {
        let (time, speed) = match self.drive() {
            Some(_) => ("drive periods", "V"),
            None => ("d/init_speed", "init_speed"),
        };
        let why = match self.restitution {
            Restitution::Constant(_) => ": a constant r < 1 collapses without one",
            Restitution::Velocity { .. } => {
                ": r(v) → 1 as v → 0 keeps clusters from collapsing, but a disk carried by the \
                 piston still bounces infinitely often in finite time"
            }
            Restitution::Elastic => ", as the scene asks (elastic disks cannot collapse)",
        };
        match self.guard {
            Guard::Off if self.restitution.is_elastic() => {
                "off: elastic disks cannot collapse".into()
            }
            Guard::Off => "off, as the scene asks: inelastic disks can collapse, and a collapse \
                           stops the run with an error"
                .into(),
            Guard::Tc { contact_time } => format!(
                "TC rule, t_c = {} s ({} {time}){why}",
                num(contact_time),
                num(contact_time / self.time_unit()),
            ),
            Guard::Speed { threshold } => format!(
                "speed rule, impacts below {} m/s ({} {speed}) are elastic{why}",
                num(threshold),
                num(threshold / self.speed_unit()),
            ),
            Guard::Cluster { gap, threshold } => format!(
                "cluster rule, impacts with a third body within {} m ({} d) are elastic, and \
                 impacts below {} m/s ({} {speed}){why}",
                num(gap),
                num(gap / self.diameter),
                num(threshold),
                num(threshold / self.speed_unit()),
            ),
        }
    }

    /// The natural speed unit: the piston's top speed V, or init_speed for periodic boxes.
    pub fn speed_unit(&self) -> Real {
        match self.drive() {
            Some(d) => d.top_speed(),
            None => self.init_speed,
        }
    }

    /// The resolved scene as a complete [`SceneFile`] (every key explicit), which reads back
    /// to the same scene.
    pub fn to_file(&self) -> SceneFile {
        let (law, r0, v0, r) = match self.restitution {
            Restitution::Elastic => (Law::Elastic, None, None, None),
            Restitution::Constant(r) => (Law::Constant, None, None, Some(r)),
            Restitution::Velocity { r0, v0 } => (Law::Velocity, Some(r0), Some(v0), None),
        };
        let (enabled, rule, tc, threshold, cluster_gap) = match self.guard {
            Guard::Off => (false, None, None, None, None),
            Guard::Tc { contact_time } => {
                (true, Some(GuardRule::Tc), Some(contact_time), None, None)
            }
            Guard::Speed { threshold } => {
                (true, Some(GuardRule::Speed), None, Some(threshold), None)
            }
            Guard::Cluster { gap, threshold } => (
                true,
                Some(GuardRule::Cluster),
                None,
                Some(threshold),
                Some(gap / self.diameter),
            ),
        };
        let (box_, drive, run) = match self.walls {
            Walls::Vibrated { lid, drive } => (
                BoxFile {
                    kind: Some(BoxKind::Vibrated.into()),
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
                    kind: Some(BoxKind::Periodic.into()),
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
                placement: Some(self.placement.into()),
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
                enabled: Some(enabled.into()),
                rule: rule.map(Into::into),
                contact_time: tc,
                contact_fraction: None,
                threshold,
                speed_fraction: None,
                cluster_gap,
            },
            gravity: GravityFile {
                g: Some(self.gravity),
            },
            run,
        }
    }

    /// The resolved scene as TOML, in the form it was written in: every key the user gave as
    /// given, every other key as the built-in scene gives it (so `layers`, `gap`, `velocity`,
    /// `cycles` stay what they were, and a later `--set particles.diameter=0.003` or
    /// `--set drive.velocity=3.5` acts on it exactly as on the original), then a comment with
    /// what the alternatives not written resolve to (`count`, `lid_height`, `frequency`,
    /// `time`...). A scene with no form, or one whose form would not read back to this very
    /// scene, is written as [`Scene::canonical_toml`].
    pub fn to_toml(&self) -> String {
        let Some(form) = self.user_form() else {
            return self.canonical_toml();
        };
        let text = toml::to_string(&form).unwrap_or_default();
        let written: toml::Table = toml::from_str(&text).unwrap_or_default();
        let canonical: toml::Table = toml::from_str(&self.canonical_toml()).unwrap_or_default();
        let mut resolved = Vec::new();
        for (section, v) in &canonical {
            let (Some(t), w) = (
                v.as_table(),
                written.get(section).and_then(|w| w.as_table()),
            ) else {
                continue;
            };
            for (k, value) in t {
                if w.is_none_or(|w| !w.contains_key(k)) {
                    let value = match value {
                        toml::Value::Float(f) => num(*f),
                        other => other.to_string(),
                    };
                    resolved.push(format!("{section}.{k} = {value}"));
                }
            }
        }
        if resolved.is_empty() {
            return text;
        }
        // A comment of lines under 100 columns.
        let mut lines = vec![String::from("# These keys resolve to:")];
        for r in resolved {
            let last = lines.last_mut().expect("one line at least");
            if last.len() + r.len() > 96 {
                lines.push(format!("#   {r};"));
            } else {
                last.push_str(&format!(" {r};"));
            }
        }
        let mut out = lines.join("\n");
        out.pop();
        out + "\n" + &text
    }

    /// The resolved scene as TOML with every value explicit in one canonical form (`count`,
    /// `lid_height`, `frequency`, `time`, `skip_time`, `sample_interval`, the guard resolved):
    /// the same scene, however it was written. What identifies a scene (a sweep point's hash).
    pub fn canonical_toml(&self) -> String {
        toml::to_string(&self.to_file()).unwrap_or_default()
    }

    /// The scene in the form it was written in (see [`Scene::to_toml`]), complete; `None`
    /// without a form, or if that form does not read back to this scene bit for bit.
    pub fn user_form(&self) -> Option<SceneFile> {
        let given = self.form.0.as_ref()?;
        let mut t: toml::Table = toml::from_str(DEFAULT_SCENE_TOML).ok()?;
        let periodic = matches!(self.walls, Walls::Periodic { .. });
        if periodic {
            // The built-in scene's vibrated keys do not apply (and its width is no default of
            // a periodic box, which takes two of width, height, area fraction).
            t.remove("drive");
            for (section, keys) in [
                ("box", &["gap", "width"][..]),
                ("run", &["cycles", "skip_cycles", "samples_per_cycle"]),
            ] {
                if let Some(toml::Value::Table(s)) = t.get_mut(section) {
                    for k in keys {
                        s.remove(*k);
                    }
                }
            }
        }
        let mut leaves = Vec::new();
        flatten("", given, &mut leaves);
        // A rule's key drops the rule (which it implies), the rule drops the other rule's
        // keys: the rule last keeps both, as written.
        leaves.sort_by_key(|(k, _)| k == "collapse_guard.rule");
        for (key, value) in leaves {
            sets::apply_value(&mut t, &key, value).ok()?;
        }
        // Defaults that depend on the scene, written as resolved: a periodic run's length and
        // sampling (in units of d / init_speed, which no key states).
        if periodic {
            let run = t
                .entry("run")
                .or_insert_with(|| toml::Value::Table(Default::default()))
                .as_table_mut()?;
            for (k, v) in [
                ("time", self.duration),
                ("skip_time", self.skip),
                ("sample_interval", self.sample_interval),
            ] {
                run.entry(k).or_insert(toml::Value::Float(v));
            }
        }
        // The TC rule's default is a fraction of the time unit: written so, it scales as the
        // original does.
        if let Guard::Tc { .. } = self.guard {
            let g = t.get_mut("collapse_guard")?.as_table_mut()?;
            if !g.contains_key("contact_time") && !g.contains_key("contact_fraction") {
                g.insert(
                    "contact_fraction".into(),
                    toml::Value::Float(default::TC_CONTACT_FRACTION),
                );
            }
        }
        let file: SceneFile = toml::Value::Table(t).try_into().ok()?;
        let back = file.validate().ok()?;
        // Bit for bit (the derived `PartialEq` compares the floats exactly).
        (back == *self).then_some(file)
    }
}

/// Every value of a TOML table under its dotted key.
fn flatten(prefix: &str, t: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(sub) => flatten(&key, sub, out),
            other => out.push((key, other.clone())),
        }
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

    /// Numbers print as written (issue 31, item 8): the guard's threshold at V = 3 m/s is
    /// 3 × 1e-4 = 0.00030000000000000003 in floating point, printed `0.0003`; values with up
    /// to 15 significant digits print exactly, and tiny and huge ones in exponent form.
    #[test]
    fn numbers_print_as_written() {
        assert_eq!(num(3.0 * 1e-4), "0.0003");
        assert_eq!(num(0.1 + 0.2), "0.3");
        assert_eq!(num(0.015), "0.015");
        assert_eq!(num(2.0 / 3.0), "0.666666666667");
        assert_eq!(num(0.123456789012345), "0.123456789012345");
        assert_eq!(num(1e-300), "1e-300");
        assert_eq!(num(-1.0), "-1");
        assert_eq!(num(f64::INFINITY), "inf");
        let s = Scene::from_toml("[drive]\nvelocity = 3.0\n").unwrap();
        assert!(
            s.guard_note().contains("below 0.0003 m/s"),
            "{}",
            s.guard_note()
        );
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

    /// Issue 31, item 2: a resolved scene keeps the keys the user wrote and behaves under a
    /// later `--set` exactly as the original: the same scene bit for bit, or the same error.
    /// (Before, `layers = 8` was written as `count = 800`, `velocity = 2.5` as
    /// `frequency = 25`, and `--set drive.velocity=3.5` on it ran 126 cycles instead of 90.)
    #[test]
    fn a_resolved_scene_behaves_under_set_as_the_original() {
        let scenes = [
            "",
            "[particles]\nlayers = 8\n[drive]\nvelocity = 2.5\n[restitution]\nlaw = \"constant\"\nr = 0.9\n",
            "seed = 42\n[particles]\ncount = 300\n[box]\nlid_height = 0.03\n[drive]\nfrequency = 30\n\
             [run]\ntime = 2\nskip_time = 0.2\nsample_interval = 0.001\n",
            "[collapse_guard]\nrule = \"tc\"\ncontact_fraction = 2e-6\n",
            "[collapse_guard]\nrule = \"tc\"\n",
            "[collapse_guard]\nrule = \"cluster\"\ncluster_gap = 1e-3\n",
            "[collapse_guard]\nthreshold = 1e-4\n[gravity]\ng = 9.81\n",
            "[restitution]\nlaw = \"elastic\"\n[collapse_guard]\nenabled = false\n",
            "[run]\ncycles = 7\nskip_cycles = 2\nsamples_per_cycle = 40\n",
            "[particles]\ncount = 200\n[box]\nkind = \"periodic\"\nwidth = 0.05\nheight = 0.04\n\
             [restitution]\nlaw = \"elastic\"\n[run]\ntime = 0.05\nskip_time = 0.01\nsample_interval = 0.001\n",
            "[particles]\ncount = 200\n[box]\nkind = \"periodic\"\narea_fraction = 0.3\n\
             [run]\ntime = 0.05\nskip_time = 0.0\nsample_interval = 0.001\n",
        ];
        let sets = [
            "drive.velocity=3.5",
            "drive.frequency=10",
            "drive.amplitude=0.01",
            "particles.diameter=0.003",
            "particles.count=400",
            "particles.layers=3",
            "particles.init_speed=2",
            "run.cycles=50",
            "run.time=1",
            "run.samples_per_cycle=10",
            "restitution.law=elastic",
            "restitution.law=velocity",
            "collapse_guard.rule=tc",
            "collapse_guard.rule=speed",
            "collapse_guard.enabled=false",
            "box.lid_height=0.05",
            "box.gap=0.01",
            "box.area_fraction=0.2",
            "gravity.g=1",
            "seed=9",
        ];
        for text in scenes {
            let scene = Scene::from_toml(text).unwrap();
            assert!(scene.user_form().is_some(), "no form for {text:?}");
            let resolved = scene.to_toml();
            assert_eq!(Scene::from_toml(&resolved).unwrap(), scene, "{text:?}");
            // Writing it again changes nothing.
            assert_eq!(
                Scene::from_toml(&resolved).unwrap().to_toml(),
                resolved,
                "{text:?}"
            );
            for set in sets {
                let set = [set.to_string()];
                let a = Scene::from_toml_with(text, &set);
                let b = Scene::from_toml_with(&resolved, &set);
                assert_eq!(a, b, "{text:?} with --set {}", set[0]);
            }
        }
        // The keys as the user wrote them, their alternatives as a comment.
        let resolved = Scene::from_toml(scenes[1]).unwrap().to_toml();
        let t: toml::Table = toml::from_str(&resolved).unwrap();
        assert_eq!(t["particles"]["layers"].as_float(), Some(8.0));
        assert_eq!(t["drive"]["velocity"].as_float(), Some(2.5));
        assert_eq!(t["run"]["cycles"].as_float(), Some(100.0));
        assert!(t["box"].get("lid_height").is_none() && t["box"].get("gap").is_some());
        assert!(
            resolved.contains("particles.count = 800") && resolved.contains("drive.frequency = 25")
        );
    }

    /// The cluster rule: inferred from its key, its gap a fraction of d in (0, 0.5] (an error
    /// names the field and the range), its default 1e-4 d, the speed rule's floor beneath it
    /// (its default, or as given), and neither the TC keys beside it nor it beside another.
    #[test]
    fn the_cluster_rule_reads_its_gap_in_diameters() {
        let s = Scene::from_toml("[collapse_guard]\ncluster_gap = 0.01\n").unwrap();
        let floor = 1e-4 * s.speed_unit();
        assert_eq!(
            s.guard,
            Guard::Cluster {
                gap: 0.01 * s.diameter,
                threshold: floor
            }
        );
        let s =
            Scene::from_toml("[collapse_guard]\nrule = \"cluster\"\nthreshold = 1e-3\n").unwrap();
        assert_eq!(
            s.guard,
            Guard::Cluster {
                gap: 1e-4 * s.diameter,
                threshold: 1e-3
            }
        );
        for bad in ["0", "0.6", "-1e-3"] {
            let e = Scene::from_toml(&format!("[collapse_guard]\ncluster_gap = {bad}\n"))
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("collapse_guard.cluster_gap") && e.contains("(0, 0.5]"),
                "{e}"
            );
        }
        let e = Scene::from_toml("[collapse_guard]\nrule = \"cluster\"\ncontact_time = 1e-5\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("collapse_guard.contact_time"), "{e}");
        let e = Scene::from_toml("[collapse_guard]\nrule = \"speed\"\ncluster_gap = 1e-3\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("collapse_guard.cluster_gap"), "{e}");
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
