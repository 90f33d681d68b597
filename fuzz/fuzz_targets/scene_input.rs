//! The capping of terrain and planet build costs shared by the `scene_parser` target and
//! the test that replays its seeds (`crates/aerial-render/tests/fuzz_seeds.rs`).

use toml::{Table, Value};

/// Caps one object's build cost; true if it changed anything.
fn cap_object(object: &mut Value) -> bool {
    let Some(t) = object.as_table_mut() else {
        return false;
    };
    let cap = match t.get("kind").and_then(Value::as_str) {
        Some("terrain") => 33,
        Some("planet") => 4,
        _ => return false,
    };
    let resolution = t.get("resolution").and_then(Value::as_integer);
    let mut changed = false;
    if resolution.is_none_or(|r| r > cap) {
        t.insert("resolution".into(), Value::Integer(cap));
        changed = true;
    }
    if let Some(f) = t.get_mut("fractal").and_then(Value::as_table_mut)
        && f.get("octaves")
            .and_then(Value::as_integer)
            .is_some_and(|o| o > 8)
    {
        f.insert("octaves".into(), Value::Integer(8));
        changed = true;
    }
    changed
}

/// Has a scattering atmosphere integrate its light rays (`transmittance = "exact"`) rather
/// than build a transmittance table when read (seconds); true if it changed anything.
fn cap_atmosphere(atmosphere: &mut Value) -> bool {
    let Some(t) = atmosphere.as_table_mut() else {
        return false;
    };
    let scattering = t
        .get("scattering")
        .and_then(|s| s.get("kind"))
        .and_then(Value::as_str);
    let table = t
        .get("transmittance")
        .is_none_or(|v| v.as_str().is_some_and(|s| s != "exact"));
    if matches!(scattering, Some("single_scattering" | "physical")) && table {
        t.insert("transmittance".into(), Value::String("exact".into()));
        return true;
    }
    false
}

/// The text to read: as given where it is not TOML (the reader stops before building
/// anything) or holds nothing to cap; else the capped document (`None` if it cannot be
/// written back, left to the terrain and planet tests).
pub fn capped(text: &str) -> Option<String> {
    let Ok(mut doc) = text.parse::<Table>() else {
        return Some(text.to_owned());
    };
    let mut changed = false;
    for (section, cap) in [
        ("object", cap_object as fn(&mut Value) -> bool),
        ("atmosphere", cap_atmosphere),
    ] {
        changed |= match doc.get_mut(section) {
            Some(Value::Array(items)) => items.iter_mut().fold(false, |c, o| cap(o) | c),
            Some(o @ Value::Table(_)) => cap(o),
            _ => false,
        };
    }
    if changed {
        toml::to_string(&doc).ok()
    } else {
        Some(text.to_owned())
    }
}
