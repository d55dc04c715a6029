//! The keys a scene file may hold, read from the serde derives of [`SceneFile`] and its
//! sections (so the list cannot fall behind the structs), and the early check that refuses an
//! unknown key with its dotted path and the keys its table knows.

use super::file::SceneFile;
use super::{invalid, SceneError};
use serde::de::value::{BorrowedStrDeserializer, Error};
use serde::de::{self, DeserializeOwned, DeserializeSeed, MapAccess, Visitor};
use serde::{forward_to_deserialize_any, Deserialize};
use std::sync::LazyLock;

/// The fields of every table, by dotted path (the top level is ""), in declaration order.
fn tables() -> &'static [(String, &'static [&'static str])] {
    static TABLES: LazyLock<Vec<(String, &'static [&'static str])>> = LazyLock::new(|| {
        let mut out = Vec::new();
        SceneFile::deserialize(Walk {
            path: String::new(),
            out: &mut out,
        })
        .expect("walking the scene file's fields");
        out
    });
    &TABLES
}

/// The keys of the table at `path` ("" for the top level), if it is a table.
pub(super) fn known(path: &str) -> Option<&'static [&'static str]> {
    tables().iter().find(|(p, _)| p == path).map(|(_, k)| *k)
}

/// Refuse unknown keys with their dotted path and the keys that table knows.
pub(super) fn check_keys(table: &toml::Table) -> Result<(), SceneError> {
    let top = known("").unwrap_or(&[]);
    for (key, value) in table {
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

/// The serde names of an enum's variants, in declaration order.
pub(super) fn variants<T: DeserializeOwned>() -> &'static [&'static str] {
    let mut found: &'static [&'static str] = &[];
    // Variants records the names and then fails: there is no value to read.
    let _ = T::deserialize(Variants(&mut found));
    found
}

/// A deserializer with no data that records the fields of each struct it is asked for and
/// descends into them (every field is offered; options read as absent).
struct Walk<'a> {
    path: String,
    out: &'a mut Vec<(String, &'static [&'static str])>,
}

impl<'de> de::Deserializer<'de> for Walk<'_> {
    type Error = Error;

    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Error> {
        Err(de::Error::custom(format!("`{}` is not a table", self.path)))
    }

    fn deserialize_option<V: Visitor<'de>>(self, v: V) -> Result<V::Value, Error> {
        v.visit_none()
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _: &'static str,
        fields: &'static [&'static str],
        v: V,
    ) -> Result<V::Value, Error> {
        self.out.push((self.path.clone(), fields));
        v.visit_map(Fields {
            path: self.path,
            fields: fields.iter(),
            out: self.out,
            next: None,
        })
    }

    forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier ignored_any
    }
}

/// The fields of one struct, as map entries whose values are walked in turn.
struct Fields<'a> {
    path: String,
    fields: std::slice::Iter<'static, &'static str>,
    out: &'a mut Vec<(String, &'static [&'static str])>,
    next: Option<&'static str>,
}

impl<'de> MapAccess<'de> for Fields<'_> {
    type Error = Error;

    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, Error> {
        self.next = self.fields.next().copied();
        match self.next {
            Some(f) => seed.deserialize(BorrowedStrDeserializer::new(f)).map(Some),
            None => Ok(None),
        }
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, Error> {
        let field = self.next.unwrap_or_default();
        let path = if self.path.is_empty() {
            field.to_string()
        } else {
            format!("{}.{field}", self.path)
        };
        seed.deserialize(Walk {
            path,
            out: self.out,
        })
    }
}

/// A deserializer with no data that records the variants of the enum it is asked for.
struct Variants<'a>(&'a mut &'static [&'static str]);

impl<'de> de::Deserializer<'de> for Variants<'_> {
    type Error = Error;

    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Error> {
        Err(de::Error::custom("not an enum"))
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _: &'static str,
        variants: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, Error> {
        *self.0 = variants;
        Err(de::Error::custom("variants recorded"))
    }

    forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map struct identifier
        ignored_any
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every key the early check knows is a field serde accepts (so the two lists agree).
    #[test]
    fn known_keys_are_fields() {
        for (table, keys) in tables() {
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

    /// The tables and their keys, in the order the error messages list them.
    #[test]
    fn known_keys_in_declaration_order() {
        let tables: Vec<(&str, String)> = tables()
            .iter()
            .map(|(t, k)| (t.as_str(), k.join(", ")))
            .collect();
        assert_eq!(
            tables,
            [
                (
                    "",
                    "seed, particles, box, drive, restitution, collapse_guard, gravity, run"
                ),
                (
                    "particles",
                    "layers, count, diameter, mass, init_speed, placement"
                ),
                ("box", "kind, width, gap, lid_height, height, area_fraction"),
                ("drive", "amplitude, velocity, frequency"),
                ("restitution", "law, r0, v0, r"),
                (
                    "collapse_guard",
                    "enabled, rule, threshold, speed_fraction, contact_time, contact_fraction, cluster_gap"
                ),
                ("gravity", "g"),
                (
                    "run",
                    "cycles, time, skip_cycles, skip_time, samples_per_cycle, sample_interval"
                ),
            ]
            .map(|(t, k)| (t, k.to_string()))
        );
    }

    #[test]
    fn unknown_keys_give_their_dotted_path() {
        let t: toml::Table = toml::from_str("[particles]\ncolour = 1\n").unwrap();
        assert_eq!(
            check_keys(&t).unwrap_err().to_string(),
            "scene field `particles.colour`: expected a known key of [particles] (one of: \
             layers, count, diameter, mass, init_speed, placement), found an unknown key"
        );
        let t: toml::Table = toml::from_str("sede = 1\n").unwrap();
        assert_eq!(
            check_keys(&t).unwrap_err().to_string(),
            "scene field `sede`: expected a known key (one of: seed, particles, box, drive, \
             restitution, collapse_guard, gravity, run), found an unknown key"
        );
    }
}
