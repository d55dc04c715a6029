//! Invalid scenes are rejected with an error whose Display text names the offending field
//! (dotted TOML path), as `src/model/scene/` promises ("Every error names the field, the valid
//! range and the value found"). Each case is checked to be valid once the bad key is removed
//! or corrected, so the error really comes from that key.

use vibrobox::Scene;

const VIBRATED: &str = "[particles]\nlayers = 5\ndiameter = 0.002\nmass = 3e-5\n[box]\nkind = \"vibrated\"\nwidth = 0.2\n";
const PERIODIC: &str = "[particles]\ncount = 100\n[box]\nkind = \"periodic\"\narea_fraction = 0.3\n[restitution]\nlaw = \"elastic\"\n";

/// Insert `line` into `[section]` of `base` (appending the section if it is absent).
fn with(base: &str, section: &str, line: &str) -> String {
    let header = format!("[{section}]\n");
    if let Some(pos) = base.find(&header) {
        let at = pos + header.len();
        format!("{}{line}\n{}", &base[..at], &base[at..])
    } else if section.is_empty() {
        format!("{line}\n{base}")
    } else {
        format!("{base}{header}{line}\n")
    }
}

#[track_caller]
fn rejects(toml: &str, field: &str) {
    match Scene::from_toml(toml) {
        Ok(_) => panic!("accepted a scene that should fail on `{field}`:\n{toml}"),
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains(field),
                "error for `{field}` does not name it: {msg}\nscene:\n{toml}"
            );
        }
    }
}

#[test]
fn bases_are_valid() {
    Scene::from_toml(VIBRATED).unwrap();
    Scene::from_toml(PERIODIC).unwrap();
}

#[test]
fn non_positive_sizes() {
    for v in ["0.0", "-0.002", "nan", "inf"] {
        rejects(
            &VIBRATED.replace("diameter = 0.002", &format!("diameter = {v}")),
            "particles.diameter",
        );
        rejects(
            &VIBRATED.replace("mass = 3e-5", &format!("mass = {v}")),
            "particles.mass",
        );
        rejects(
            &VIBRATED.replace("width = 0.2", &format!("width = {v}")),
            "box.width",
        );
    }
    rejects(
        &with(VIBRATED, "particles", "init_speed = 0.0"),
        "particles.init_speed",
    );
    rejects(
        &VIBRATED.replace("layers = 5", "layers = -1"),
        "particles.layers",
    );
    rejects(
        &PERIODIC.replace("count = 100", "count = 0"),
        "particles.count",
    );
    rejects(&with(VIBRATED, "box", "gap = -0.01"), "box.gap");
    rejects(&with(VIBRATED, "box", "gap = 0.0"), "box.gap");
    rejects(
        &with(VIBRATED, "drive", "amplitude = -0.01"),
        "drive.amplitude",
    );
    rejects(
        &with(VIBRATED, "drive", "frequency = 0.0"),
        "drive.frequency",
    );
    rejects(
        &with(VIBRATED, "drive", "velocity = -2.0"),
        "drive.velocity",
    );
    rejects(&with(VIBRATED, "gravity", "g = -9.81"), "gravity.g");
    rejects(
        &with(VIBRATED, "collapse_guard", "contact_time = 0.0"),
        "collapse_guard.contact_time",
    );
    rejects(
        &with(VIBRATED, "collapse_guard", "speed_fraction = -1e-4"),
        "collapse_guard.speed_fraction",
    );
    rejects(
        &with(VIBRATED, "collapse_guard", "enabled = \"sometimes\""),
        "collapse_guard.enabled",
    );
    rejects(
        &with(VIBRATED, "collapse_guard", "rule = \"luding\""),
        "collapse_guard.rule",
    );
    rejects(
        &with(
            VIBRATED,
            "collapse_guard",
            "rule = \"speed\"\ncontact_time = 1e-6",
        ),
        "collapse_guard.contact_time",
    );
    rejects(
        &with(
            VIBRATED,
            "collapse_guard",
            "threshold = 1e-4\nspeed_fraction = 1e-4",
        ),
        "collapse_guard.threshold",
    );
    rejects(&with(VIBRATED, "run", "cycles = 0"), "run.cycles");
    rejects(
        &with(VIBRATED, "run", "samples_per_cycle = 0"),
        "run.samples_per_cycle",
    );
    rejects(&with(PERIODIC, "run", "time = -1.0"), "run.time");
    rejects(
        &with(PERIODIC, "run", "sample_interval = 0.0"),
        "run.sample_interval",
    );
    // A box narrower than 3 diameters.
    rejects(
        &VIBRATED
            .replace("width = 0.2", "width = 0.005")
            .replace("layers = 5", "layers = 1"),
        "box.width",
    );
}

#[test]
fn more_disks_than_fit() {
    // Periodic: φ above the placement limit 0.85, or too many disks for a given box.
    rejects(
        &PERIODIC.replace("area_fraction = 0.3", "area_fraction = 0.9"),
        "box.area_fraction",
    );
    rejects(
        &PERIODIC
            .replace("area_fraction = 0.3", "width = 0.02\nheight = 0.02")
            .replace("count = 100", "count = 200"),
        "particles.count",
    );
    // Vibrated: lid height below the bed height h0 = n·d means more disks than fit.
    rejects(
        &with(VIBRATED, "box", "lid_height = 0.009"),
        "box.lid_height",
    );
    rejects(
        &with(VIBRATED, "box", "lid_height = 0.01"),
        "box.lid_height",
    ); // h = h0 exactly
    Scene::from_toml(&with(VIBRATED, "box", "lid_height = 0.0101")).unwrap();
}

#[test]
fn restitution_outside_zero_one() {
    for r in ["0.0", "-0.5", "1.0000001", "2.0", "nan"] {
        rejects(
            &with(
                VIBRATED,
                "restitution",
                &format!("law = \"constant\"\nr = {r}"),
            ),
            "restitution.r",
        );
        rejects(
            &with(
                VIBRATED,
                "restitution",
                &format!("law = \"velocity\"\nr0 = {r}"),
            ),
            "restitution.r0",
        );
    }
    Scene::from_toml(&with(
        VIBRATED,
        "restitution",
        "law = \"constant\"\nr = 1.0",
    ))
    .unwrap();
    rejects(
        &with(VIBRATED, "restitution", "law = \"velocity\"\nv0 = 0.0"),
        "restitution.v0",
    );
    // Constant law without r.
    rejects(
        &with(VIBRATED, "restitution", "law = \"constant\""),
        "restitution.r",
    );
    // Parameters of another law.
    rejects(
        &with(VIBRATED, "restitution", "law = \"elastic\"\nr0 = 0.9"),
        "restitution.r0",
    );
}

#[test]
fn unknown_law_and_kinds() {
    rejects(
        &with(VIBRATED, "restitution", "law = \"plastic\""),
        "restitution.law",
    );
    rejects(
        &VIBRATED.replace("kind = \"vibrated\"", "kind = \"cylinder\""),
        "box.kind",
    );
    rejects(
        &with(VIBRATED, "particles", "placement = \"hexagonal\""),
        "particles.placement",
    );
}

#[test]
fn unknown_keys() {
    // serde's deny_unknown_fields: the message names the unknown key.
    rejects(&with(VIBRATED, "particles", "colour = \"red\""), "colour");
    rejects(&with(VIBRATED, "box", "depth = 0.1"), "depth");
    rejects(&with(VIBRATED, "", "sede = 3"), "sede");
    rejects(&format!("{VIBRATED}[thermostat]\nt = 1.0\n"), "thermostat");
}

#[test]
fn unknown_keys_name_their_table() {
    // The dotted path of an unknown key (e.g. `particles.colour`): the key alone is ambiguous
    // when several tables could hold it.
    rejects(
        &with(VIBRATED, "particles", "colour = \"red\""),
        "particles",
    );
    rejects(&with(VIBRATED, "box", "depth = 0.1"), "box");
}

#[test]
fn wrong_kind_specific_keys() {
    rejects(&with(PERIODIC, "box", "gap = 0.01"), "box.gap");
    rejects(&with(PERIODIC, "gravity", "g = 9.81"), "gravity.g");
    rejects(&with(PERIODIC, "run", "cycles = 10"), "run.cycles");
    rejects(
        &with(VIBRATED, "box", "area_fraction = 0.3"),
        "box.area_fraction",
    );
}

#[test]
fn conflicting_alternatives_name_both() {
    let s = with(VIBRATED, "particles", "count = 100");
    rejects(&s, "particles.layers");
    rejects(&s, "particles.count");
    let s = with(
        &with(VIBRATED, "drive", "velocity = 2.0"),
        "drive",
        "frequency = 20.0",
    );
    rejects(&s, "drive.velocity");
    rejects(&s, "drive.frequency");
}

#[test]
fn skip_not_shorter_than_run() {
    // The message must name the key the user gave.
    rejects(
        &with(VIBRATED, "run", "cycles = 10\nskip_cycles = 10"),
        "run.skip_cycles",
    );
    rejects(
        &with(PERIODIC, "run", "time = 1.0\nskip_time = 2.0"),
        "run.skip_time",
    );
}
