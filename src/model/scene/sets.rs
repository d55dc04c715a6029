//! `--set key=value`: overrides applied to the scene's TOML table before it is read.

use super::file::Law;
use super::{invalid, keys, SceneError};

/// Pairs of alternative keys: setting one removes the other, so `--set particles.count=400`
/// works on a scene that gives `layers`.
pub const ALTERNATIVES: [(&str, &str); 8] = [
    ("layers", "count"),
    ("velocity", "frequency"),
    ("gap", "lid_height"),
    ("cycles", "time"),
    ("skip_cycles", "skip_time"),
    ("samples_per_cycle", "sample_interval"),
    ("contact_time", "contact_fraction"),
    ("threshold", "speed_fraction"),
];

/// The key that `key` replaces when set (its alternative in the same table: `drive.velocity`
/// for `drive.frequency`), if it has one.
pub fn alternative_of(key: &str) -> Option<String> {
    let (table, last) = match key.rsplit_once('.') {
        Some((t, l)) => (Some(t), l),
        None => (None, key),
    };
    ALTERNATIVES.iter().find_map(|&(a, b)| {
        let other = if last == a {
            b
        } else if last == b {
            a
        } else {
            return None;
        };
        Some(match table {
            Some(t) => format!("{t}.{other}"),
            None => other.to_string(),
        })
    })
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
    let (last, path) = parts.split_last().expect("split gives at least one part");
    if raw.is_empty() {
        // `key=` removes the key, so its default (or an alternative) applies.
        if let Some(t) = table_at(table, path) {
            t.remove(*last);
        }
        return Ok(());
    }
    apply_value(table, key, parse_value(raw))
}

/// Set the dotted `key` to `value` in a TOML table, as `--set key=value` does: creating the
/// tables on the way, and dropping what the key replaces (its alternative, the parameters of
/// other restitution laws, the other guard rule's keys).
pub fn apply_value(
    table: &mut toml::Table,
    key: &str,
    value: toml::Value,
) -> Result<(), SceneError> {
    let parts: Vec<&str> = key.split('.').collect();
    let (last, path) = parts.split_last().expect("split gives at least one part");
    let mut cur = table;
    for p in path {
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
    for (a, b) in ALTERNATIVES {
        if *last == a {
            cur.remove(b);
        } else if *last == b {
            cur.remove(a);
        }
    }
    // Choosing a restitution law drops the parameters of the other laws.
    if key == "restitution.law" && value.is_str() {
        if let Ok(law) = value.clone().try_into::<Law>() {
            let parameters = keys::known("restitution").unwrap_or(&[]).iter();
            for k in parameters.filter(|k| **k != "law" && !law.parameters().contains(k)) {
                cur.remove(*k);
            }
        }
    }
    // The guard's rule and its keys go together: choosing a rule drops the other rule's
    // keys, and giving a rule's key drops the other rule (which is then inferred).
    if let Some(section) = key.strip_prefix("collapse_guard.") {
        const SPEED: [&str; 2] = ["threshold", "speed_fraction"];
        const TC: [&str; 2] = ["contact_time", "contact_fraction"];
        let drop: &[&str] = match (section, value.as_str()) {
            ("rule", Some("speed")) => &TC,
            ("rule", Some("tc")) => &SPEED,
            (k, _) if SPEED.contains(&k) => &["rule", "contact_time", "contact_fraction"],
            (k, _) if TC.contains(&k) => &["rule", "threshold", "speed_fraction"],
            _ => &[],
        };
        for k in drop {
            cur.remove(*k);
        }
    }
    cur.insert(last.to_string(), value);
    Ok(())
}

/// The table at `path`, if every step of it is a table.
fn table_at<'a>(table: &'a mut toml::Table, path: &[&str]) -> Option<&'a mut toml::Table> {
    let mut cur = table;
    for p in path {
        match cur.get_mut(*p) {
            Some(toml::Value::Table(t)) => cur = t,
            _ => return None,
        }
    }
    Some(cur)
}

/// A `--set` value as TOML, or a bare word as a string.
fn parse_value(raw: &str) -> toml::Value {
    match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
        Err(_) => toml::Value::String(raw.into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> toml::Table {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn a_law_drops_the_parameters_of_the_others() {
        let all = "[restitution]\nr0 = 0.9\nv0 = 0.3\nr = 0.5\n";
        for (law, kept) in [
            ("constant", &["law", "r"][..]),
            ("elastic", &["law"]),
            ("velocity", &["law", "r0", "v0"]),
            ("plastic", &["law", "r", "r0", "v0"]),
        ] {
            let mut t = table(all);
            apply_set(&mut t, &format!("restitution.law={law}")).unwrap();
            let keys: Vec<&str> = t["restitution"]
                .as_table()
                .unwrap()
                .keys()
                .map(|k| k.as_str())
                .collect();
            assert_eq!(keys, kept, "{law}");
        }
    }

    #[test]
    fn sets_replace_alternatives_and_remove_keys() {
        let mut t = table("[particles]\nlayers = 5\n[run]\ncycles = 3\n");
        apply_set(&mut t, "particles.count=400").unwrap();
        apply_set(&mut t, "run.cycles=").unwrap();
        apply_set(&mut t, "nothing.here=").unwrap();
        assert_eq!(t, table("[particles]\ncount = 400\n[run]\n"));
        assert_eq!(
            apply_set(&mut t, "=3"),
            Err(SceneError::BadSet("=3".into()))
        );
        assert!(matches!(
            apply_set(&mut t, "particles.count.x=1"),
            Err(SceneError::Invalid { ref field, .. }) if field == "particles.count.x"
        ));
    }
}
