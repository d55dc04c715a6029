//! Stage 1: the scene file as serde reads it. Every key is optional; a missing key takes the
//! built-in scene's value ([`super::default`]), except where a section's kind makes it
//! meaningless. Every choice is an enum whose serde names are the names a scene file uses.

use super::{invalid, Placement, SceneError};
use crate::math::Real;
use serde::de::{DeserializeOwned, IntoDeserializer};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The scene file, as read from TOML.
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
    pub placement: Option<Choice<Placement>>,
}

#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BoxFile {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kind: Option<Choice<BoxKind>>,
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
    pub law: Option<Choice<Law>>,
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
    pub enabled: Option<Switch>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rule: Option<Choice<GuardRule>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub threshold: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speed_fraction: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_time: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_fraction: Option<Real>,
    /// The cluster rule's gap, as a fraction of the diameter.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cluster_gap: Option<Real>,
}

/// `collapse_guard.rule`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GuardRule {
    /// Elastic when the impact speed is below a threshold.
    Speed,
    /// Elastic when a participant collided less than t_c before (Luding & McNamara 1998).
    Tc,
    /// Elastic when a third body is within a small gap of a participant: the paper's "very
    /// tight clusters of three particles".
    Cluster,
}

/// `collapse_guard.enabled`: `true`, `false` or `"auto"` (on only where the restitution law
/// can collapse). Anything else is kept, and reported when the section is validated.
#[derive(Debug, Clone, PartialEq)]
pub enum Switch {
    On,
    Off,
    Auto,
    Unknown(String),
}

impl From<bool> for Switch {
    fn from(on: bool) -> Self {
        if on {
            Switch::On
        } else {
            Switch::Off
        }
    }
}

impl Serialize for Switch {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Switch::On => s.serialize_bool(true),
            Switch::Off => s.serialize_bool(false),
            Switch::Auto => s.serialize_str("auto"),
            Switch::Unknown(name) => s.serialize_str(name),
        }
    }
}

impl<'de> Deserialize<'de> for Switch {
    /// A boolean, or a string (`"auto"`, or an unknown name kept for the error).
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = Switch;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("true, false or \"auto\"")
            }
            fn visit_bool<E: serde::de::Error>(self, b: bool) -> Result<Switch, E> {
                Ok(b.into())
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<Switch, E> {
                Ok(if s == "auto" {
                    Switch::Auto
                } else {
                    Switch::Unknown(s.to_string())
                })
            }
        }
        d.deserialize_any(V)
    }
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

/// `box.kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BoxKind {
    /// Piston below, fixed lid above.
    Vibrated,
    /// Periodic in y; no walls.
    Periodic,
}

/// `restitution.law`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Law {
    /// The paper's r(v), from `r0` and `v0`.
    Velocity,
    /// r = `r` for every impact.
    Constant,
    /// r = 1.
    Elastic,
}

impl Law {
    /// The keys of `[restitution]` this law reads.
    pub fn parameters(self) -> &'static [&'static str] {
        match self {
            Law::Velocity => &["r0", "v0"],
            Law::Constant => &["r"],
            Law::Elastic => &[],
        }
    }
}

/// The value of an enum-valued key: one of the names `T`'s serde derive accepts, or the
/// unknown name found. An unknown name is reported by [`Choice::get`] when its section is
/// validated, so a scene with several faults reports the same one first as it always has.
#[derive(Debug, Clone, PartialEq)]
pub enum Choice<T> {
    Known(T),
    Unknown(String),
}

impl<T> From<T> for Choice<T> {
    fn from(t: T) -> Self {
        Choice::Known(t)
    }
}

impl<T: Copy + DeserializeOwned> Choice<T> {
    /// The choice, or an error naming `field`, the valid names and the name found.
    pub fn get(&self, field: &str) -> Result<T, SceneError> {
        match self {
            Choice::Known(t) => Ok(*t),
            Choice::Unknown(name) => Err(invalid(field, &names::<T>(), format!("{name:?}"))),
        }
    }
}

/// `T`'s serde names, quoted, as a list: `"auto", "random" or "lattice"`.
fn names<T: DeserializeOwned>() -> String {
    let quoted: Vec<String> = super::keys::variants::<T>()
        .iter()
        .map(|v| format!("{v:?}"))
        .collect();
    match quoted.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    }
}

impl<T: Serialize> Serialize for Choice<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Choice::Known(t) => t.serialize(s),
            Choice::Unknown(name) => name.serialize(s),
        }
    }
}

impl<'de, T: DeserializeOwned> Deserialize<'de> for Choice<T> {
    /// A string (anything else is a type error, as for any string key), then `T` by name.
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        let known: Result<T, serde::de::value::Error> =
            T::deserialize(name.as_str().into_deserializer());
        Ok(known.map_or(Choice::Unknown(name), Choice::Known))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn choice_names_are_listed_as_before() {
        assert_eq!(names::<Placement>(), r#""auto", "random" or "lattice""#);
        assert_eq!(names::<BoxKind>(), r#""vibrated" or "periodic""#);
        assert_eq!(names::<Law>(), r#""velocity", "constant" or "elastic""#);
    }

    #[test]
    fn choices_read_and_write_their_names() {
        let t: toml::Table = toml::from_str("[box]\nkind = \"periodic\"\n").unwrap();
        let f: SceneFile = toml::Value::Table(t).try_into().unwrap();
        assert_eq!(f.box_.kind, Some(Choice::Known(BoxKind::Periodic)));
        assert_eq!(toml::to_string(&f.box_).unwrap(), "kind = \"periodic\"\n");
        let t: toml::Table = toml::from_str("[restitution]\nlaw = \"Elastic\"\n").unwrap();
        let f: SceneFile = toml::Value::Table(t).try_into().unwrap();
        let e = f
            .restitution
            .law
            .unwrap()
            .get("restitution.law")
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            r#"scene field `restitution.law`: expected "velocity", "constant" or "elastic", found "Elastic""#
        );
    }
}
