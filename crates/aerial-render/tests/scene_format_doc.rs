//! Keeps `docs/scene-format.md` true by checking every key it documents against the
//! scene reader itself.
//!
//! The document is prose written by hand; the defaults live in serde code (`scene/file.rs`
//! and the library's specs). Nothing here is copied from that code: the rows are parsed out
//! of the document, and each is checked by what the reader *does* with it, so a default
//! that drifts on either side shows up as a failure.
//!
//! - A row whose default is a TOML value: a small scene with the row's table renders the
//!   same film, bit for bit, without the key and with the key set to the documented
//!   default; and the film differs with the key set to another valid value (so the check
//!   can fail). Keys that cannot show in a tiny picture are in [`ALLOWLIST`], and the test
//!   fails if an allowlisted key does show.
//! - A row whose default is `required`: the scene is an error without the key.
//! - Every other row (`—`, `none`, prose): the key, set to a valid value, is accepted
//!   (unknown keys are errors in this reader, so a documented key that does not exist fails).
//!
//! Every documented key must fall into one of these; the per-key tables below
//! ([`DIFFERENT`], [`SAMPLES`], [`PROSE_DEFAULTS`], [`ALLOWLIST`]) fail when an entry no
//! longer matches a documented row.

use aerial_render::render::{Film, RenderOptions};
use aerial_render::scene::Scene;
use std::collections::BTreeSet;
use std::fmt;
use std::time::Instant;
use toml::Value;

const DOC: &str = include_str!("../../../docs/scene-format.md");

// ---- What the document says. -------------------------------------------------------------

/// The table of the document a key belongs to: it selects the base scene and where in it
/// the key is written.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Table {
    Image,
    Camera,
    Background,
    Ambient,
    Light,
    /// `[[object]]` of a kind.
    Object(&'static str),
    /// A sphere's `continents`.
    Continents,
    /// A terrain's `fractal` of a kind.
    Fractal(String),
    Atmosphere,
    /// `method` of a kind.
    Method(String),
    /// `model` of a kind.
    Model(String),
    Haze,
    SingleScattering,
    /// The single-scattering `step` of a kind.
    StepRule(String),
    Physical,
    /// `rayleigh`, `mie` or `ozone` of the physical sky.
    Species(String),
}

impl fmt::Display for Table {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Image => write!(f, "image"),
            Self::Camera => write!(f, "camera"),
            Self::Background => write!(f, "background"),
            Self::Ambient => write!(f, "ambient"),
            Self::Light => write!(f, "light"),
            Self::Object(kind) => write!(f, "object({kind})"),
            Self::Continents => write!(f, "object(sphere).continents"),
            Self::Fractal(kind) => write!(f, "object(terrain).fractal({kind})"),
            Self::Atmosphere => write!(f, "atmosphere"),
            Self::Method(kind) => write!(f, "atmosphere.method({kind})"),
            Self::Model(kind) => write!(f, "atmosphere.model({kind})"),
            Self::Haze => write!(f, "atmosphere.scattering(haze)"),
            Self::SingleScattering => write!(f, "atmosphere.scattering(single_scattering)"),
            Self::StepRule(kind) => {
                write!(f, "atmosphere.scattering(single_scattering).step({kind})")
            }
            Self::Physical => write!(f, "atmosphere.scattering(physical)"),
            Self::Species(name) => write!(f, "atmosphere.scattering(physical).{name}"),
        }
    }
}

/// What the document gives as a key's default.
#[derive(Clone, Debug, PartialEq)]
enum Documented {
    /// A TOML value.
    Value(Value),
    /// `required`.
    Required,
    /// No value to check: `—`, `none`, `below`, an empty cell or prose (the text).
    NoValue(String),
}

/// One documented key.
#[derive(Clone, Debug)]
struct Row {
    table: Table,
    key: String,
    documented: Documented,
}

impl Row {
    fn id(&self) -> String {
        format!("{}.{}", self.table, self.key)
    }
}

/// The cells of a markdown table line, `\|` taken as a literal bar.
fn cells(line: &str) -> Vec<String> {
    let mut cells = Vec::new();
    let mut cell = String::new();
    let mut chars = line.trim().chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek() == Some(&'|') => {
                cell.push('|');
                chars.next();
            }
            '|' => {
                cells.push(cell.trim().to_owned());
                cell.clear();
            }
            _ => cell.push(c),
        }
    }
    // The text before the first bar is empty.
    cells.remove(0);
    cells
}

/// The names written in backquotes in `text`.
fn backquoted(text: &str) -> Vec<String> {
    text.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_owned)
        .collect()
}

/// `text` as a TOML value, if it is one: one pair of enclosing backquotes is dropped, the
/// typographic minus `−` the prose uses is read as `-`, and a fraction of two integers
/// (`1/512`, which TOML does not have) is read as its quotient.
fn toml_value(text: &str) -> Option<Value> {
    let mut t = text.trim();
    if t.len() >= 2 && t.starts_with('`') && t.ends_with('`') && t.matches('`').count() == 2 {
        t = &t[1..t.len() - 1];
    }
    let t = t.replace('−', "-");
    if let Some((a, b)) = t.split_once('/')
        && let (Ok(a), Ok(b)) = (a.trim().parse::<u32>(), b.trim().parse::<u32>())
    {
        return Some(Value::Float(f64::from(a) / f64::from(b)));
    }
    let table: toml::Table = toml::from_str(&format!("v = {t}")).ok()?;
    table.get("v").cloned()
}

/// A table cell's default.
fn classify_cell(text: &str) -> Documented {
    let t = text.trim();
    if t.starts_with("required") {
        Documented::Required
    } else if let Some(v) = toml_value(t) {
        Documented::Value(v)
    } else {
        Documented::NoValue(t.to_owned())
    }
}

/// `text` split at the top level (outside backquotes, brackets and parentheses) on any
/// of `separators`.
fn split_top_level<'a>(text: &'a str, separators: &[char]) -> Vec<&'a str> {
    let (mut depth, mut quoted, mut start) = (0i32, false, 0);
    let mut pieces = Vec::new();
    for (i, c) in text.char_indices() {
        match c {
            '`' => quoted = !quoted,
            '(' | '[' | '{' if !quoted => depth += 1,
            ')' | ']' | '}' if !quoted => depth -= 1,
            _ if depth == 0 && !quoted && separators.contains(&c) => {
                pieces.push(&text[start..i]);
                start = i + c.len_utf8();
            }
            _ => {}
        }
    }
    pieces.push(&text[start..]);
    pieces
}

/// The default in a field's parenthesis, e.g. `(albedo, \`[0.25, 0.3, 0.12]\`)`,
/// `(> 0, 2: noise frequency …)`, `(m⁻¹, \`3.996e-6\` each)`: the first piece that is
/// `none`, `required` or a TOML value (`X each` is X in every channel).
fn classify_parenthesis(parenthesis: Option<&str>) -> Documented {
    let Some(text) = parenthesis else {
        return Documented::NoValue(String::new());
    };
    for piece in split_top_level(text, &[',', ':', ';']) {
        let piece = piece.trim();
        if piece == "none" {
            return Documented::NoValue(text.to_owned());
        }
        if piece == "required" {
            return Documented::Required;
        }
        if let Some(v) = toml_value(piece) {
            return Documented::Value(v);
        }
        if let Some(x) = piece.strip_suffix(" each").and_then(toml_value) {
            return Documented::Value(Value::Array(vec![x.clone(), x.clone(), x]));
        }
    }
    Documented::NoValue(text.to_owned())
}

/// The fields of a list like `` `land` (albedo, …), `sea` (…), `center` ``: each name
/// written in backquotes at the top level, with the parenthesis that follows it, if any.
fn fields(text: &str) -> Vec<(String, Option<String>)> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(open) = rest.find(['`', '(']) {
        if rest[open..].starts_with('(') {
            // A parenthesis not after a field (prose): skip it whole.
            rest = &rest[open + parenthesis_len(&rest[open..])..];
            continue;
        }
        let after = &rest[open + 1..];
        let close = after.find('`').expect("closing backquote");
        let name = &after[..close];
        rest = &after[close + 1..];
        if !name.chars().all(|c| c.is_ascii_lowercase() || c == '_') {
            continue;
        }
        let parenthesis = rest.strip_prefix(" (").map(|_| {
            let len = parenthesis_len(&rest[1..]);
            let inner = rest[2..len].to_owned();
            rest = &rest[1 + len..];
            inner
        });
        out.push((name.to_owned(), parenthesis));
    }
    out
}

/// The length in bytes of the balanced parenthesis `text` starts with.
fn parenthesis_len(text: &str) -> usize {
    let mut depth = 0;
    for (i, c) in text.char_indices() {
        match c {
            '(' => depth += 1,
            ')' => {
                depth -= 1;
                if depth == 0 {
                    return i + 1;
                }
            }
            _ => {}
        }
    }
    panic!("unbalanced parenthesis in {text:?}")
}

/// The fields of the inline method tables in the `method` row's type cell, e.g.
/// `` `{ kind = "march", k = 35, min_step = 0.001, max_step = 1.0 }` (steps in scene units) ``
/// or `` `{ kind = "bounded", epsilon = ε }` (ε in [1e−9, 0.5], default 1/512: …) ``: a
/// value written in the table is its default; a placeholder takes `default X` or
/// `required` from the parenthesis that follows.
fn method_rows(type_cell: &str) -> Vec<Row> {
    let mut rows = Vec::new();
    let mut rest = type_cell;
    while let Some(open) = rest.find("`{") {
        let after = &rest[open + 1..];
        let close = after.find('`').expect("closing backquote");
        let table = after[..close]
            .trim()
            .trim_start_matches('{')
            .trim_end_matches('}');
        rest = &after[close + 1..];
        let parenthesis = rest
            .strip_prefix(" (")
            .map(|_| rest[2..parenthesis_len(&rest[1..])].to_owned());
        let mut kind = None;
        for entry in split_top_level(table, &[',']) {
            let (name, value) = entry.split_once('=').expect("name = value");
            let (name, value) = (name.trim(), value.trim());
            if name == "kind" {
                kind = Some(toml_value(value).expect("a quoted kind"));
                continue;
            }
            let kind = kind.as_ref().and_then(Value::as_str).expect("kind first");
            let documented = match toml_value(value) {
                Some(v) => Documented::Value(v),
                None => {
                    let pieces = parenthesis
                        .as_deref()
                        .map(|p| split_top_level(p, &[',', ':']))
                        .unwrap_or_default();
                    let default = pieces
                        .iter()
                        .find_map(|p| p.trim().strip_prefix("default ").and_then(toml_value));
                    match default {
                        Some(v) => Documented::Value(v),
                        None if pieces.iter().any(|p| p.trim() == "required") => {
                            Documented::Required
                        }
                        None => Documented::NoValue(value.to_owned()),
                    }
                }
            };
            rows.push(Row {
                table: Table::Method(kind.to_owned()),
                key: name.to_owned(),
                documented,
            });
        }
    }
    rows
}

/// The tables of the document, by the heading or the bold paragraph that introduces them.
const TABLE_LABELS: &[(&str, &str)] = &[
    ("## `[image]`", "image"),
    ("## `[camera]`", "camera"),
    ("## `[background]`", "background"),
    ("## `[ambient]`", "ambient"),
    ("## `[[light]]`", "light"),
    ("### `kind = \"plane\"`", "plane"),
    ("### `kind = \"wall\"`", "wall"),
    ("### `kind = \"sphere\"`", "sphere"),
    ("### `kind = \"terrain\"`", "terrain"),
    ("`fractal` keys", "fractal"),
    ("### `kind = \"planet\"`", "planet"),
    ("## `[atmosphere]`", "atmosphere"),
    ("**Models**", "models"),
    ("**Haze**", "haze"),
    ("**Single scattering**", "single_scattering"),
    ("**Step rules**", "step_rules"),
    ("**Physical sky**", "physical"),
];

const FRACTAL_KINDS: [&str; 3] = ["fbm", "ridged", "hybrid"];

/// Every key the document lists, from its tables and from the `continents` paragraph.
fn documented_rows() -> Vec<Row> {
    let mut rows = Vec::new();
    let mut label = None;
    let mut seen = BTreeSet::new();
    let lines: Vec<&str> = DOC.lines().collect();
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        if !line.starts_with('|') {
            if let Some((_, name)) = TABLE_LABELS.iter().find(|(p, _)| line.starts_with(p)) {
                label = Some(*name);
            } else if line.starts_with('#') || line.starts_with("**") {
                label = None;
            }
            i += 1;
            continue;
        }
        let start = i;
        while i < lines.len() && lines[i].starts_with('|') {
            i += 1;
        }
        let name = label.unwrap_or_else(|| panic!("a table with no known label: {line}"));
        assert!(seen.insert(name), "two tables under the label {name}");
        let header = cells(lines[start]);
        let body: Vec<Vec<String>> = lines[start + 2..i].iter().map(|l| cells(l)).collect();
        rows.extend(table_rows(name, &header, &body));
    }
    let all: BTreeSet<&str> = TABLE_LABELS.iter().map(|(_, n)| *n).collect();
    assert_eq!(seen, all, "the document's tables");

    let continents = DOC
        .split("\n\n")
        .find_map(|p| p.strip_prefix("`continents` keys:"))
        .expect("the `continents` paragraph");
    for (key, parenthesis) in fields(continents) {
        rows.push(Row {
            table: Table::Continents,
            key,
            documented: classify_parenthesis(parenthesis.as_deref()),
        });
    }
    rows
}

fn column(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name:?} in {header:?}"))
}

/// The rows of the table `name` (see [`TABLE_LABELS`]).
fn table_rows(name: &str, header: &[String], body: &[Vec<String>]) -> Vec<Row> {
    let mut rows = Vec::new();
    match name {
        "models" | "step_rules" => {
            let fields_column = if name == "models" {
                column(header, "fields (default)")
            } else {
                column(header, "keys (default)")
            };
            for cells in body {
                let kind = backquoted(&cells[0]).remove(0);
                for (key, parenthesis) in fields(&cells[fields_column]) {
                    rows.push(Row {
                        table: if name == "models" {
                            Table::Model(kind.clone())
                        } else {
                            Table::StepRule(kind.clone())
                        },
                        key,
                        documented: classify_parenthesis(parenthesis.as_deref()),
                    });
                }
            }
        }
        "fractal" => {
            let (kinds, default) = (column(header, "kinds"), column(header, "default"));
            for cells in body {
                let key = backquoted(&cells[0]).remove(0);
                let applies: Vec<String> = match cells[kinds].as_str() {
                    "all" => FRACTAL_KINDS.map(str::to_owned).to_vec(),
                    // The `kind` row itself.
                    "—" => vec!["ridged".to_owned()],
                    listed => backquoted(listed),
                };
                for kind in applies {
                    rows.push(Row {
                        table: Table::Fractal(kind.clone()),
                        key: key.clone(),
                        documented: classify_cell(per_kind(&cells[default], &kind)),
                    });
                }
            }
        }
        _ => {
            let table = match name {
                "image" => Table::Image,
                "camera" => Table::Camera,
                "background" => Table::Background,
                "ambient" => Table::Ambient,
                "light" => Table::Light,
                "plane" => Table::Object("plane"),
                "wall" => Table::Object("wall"),
                "sphere" => Table::Object("sphere"),
                "terrain" => Table::Object("terrain"),
                "planet" => Table::Object("planet"),
                "atmosphere" => Table::Atmosphere,
                "haze" => Table::Haze,
                "single_scattering" => Table::SingleScattering,
                "physical" => Table::Physical,
                other => panic!("no table {other}"),
            };
            let default = column(header, "default");
            for cells in body {
                for key in backquoted(&cells[0]) {
                    rows.push(Row {
                        table: table.clone(),
                        key: key.clone(),
                        documented: classify_cell(&cells[default]),
                    });
                    if table == Table::Atmosphere && key == "method" {
                        rows.extend(method_rows(&cells[1]));
                    }
                    if table == Table::Physical && ["rayleigh", "mie", "ozone"].contains(&&*key) {
                        let meaning = cells.last().expect("a meaning column");
                        let list = meaning.split_once(':').expect("`species: fields`").1;
                        for (sub, parenthesis) in fields(list) {
                            rows.push(Row {
                                table: Table::Species(key.clone()),
                                key: sub,
                                documented: classify_parenthesis(parenthesis.as_deref()),
                            });
                        }
                    }
                }
            }
        }
    }
    rows
}

/// The default of one fractal kind from a cell like ``1 (`hybrid`: 0.25)``.
fn per_kind<'a>(cell: &'a str, kind: &str) -> &'a str {
    let Some((common, exceptions)) = cell.split_once(" (`") else {
        return cell;
    };
    let exceptions = exceptions.strip_suffix(')').expect("closing parenthesis");
    for exception in exceptions.split(", `") {
        let (k, v) = exception.split_once("`: ").expect("`kind`: value");
        if k == kind {
            return v;
        }
    }
    common
}

// ---- The test's own knowledge, key by key. ----------------------------------------------

/// Where a key's sensitivity cannot show in a tiny picture, with why. The test fails if
/// the key does show (or if it is not a documented key with a default).
const ALLOWLIST: &[(&str, &str)] = &[
    (
        "atmosphere.scattering(physical).preset",
        "`earth` is the only preset: no other valid value exists",
    ),
    (
        "atmosphere.method(reference).rel_tol",
        "the reference integrator's first partition, cut at each layer's own scale, already \
         gives the tiny scene's mist to far below a film rounding: even rel_tol = 0.1 \
         leaves the film unchanged",
    ),
];

/// The "clearly different" value of keys whose default halved (0 → 0.5 or 1, 1 → 2 for
/// integers, component by component) would be invalid or invisible, and of keys whose
/// default is not a number.
const DIFFERENT: &[(&str, &str)] = &[
    ("atmosphere.method", "{ kind = \"march\" }"),
    (
        "atmosphere.scattering",
        "{ kind = \"haze\", color = [0.2, 0.4, 0.9] }",
    ),
    ("atmosphere.transmittance", "\"exact\""),
    // Halved, the smallest step would still be far below the steps the mist asks for,
    // and the largest far above them where the rays meet the objects.
    ("atmosphere.method(march).min_step", "0.5"),
    ("atmosphere.method(march).max_step", "0.05"),
    ("atmosphere.method(bounded).epsilon", "0.5"),
    ("atmosphere.scattering(haze).kind", "\"single_scattering\""),
    (
        "atmosphere.scattering(single_scattering).step",
        "{ kind = \"chapter\" }",
    ),
    // Halved, these floors would stay below every step taken.
    (
        "atmosphere.scattering(single_scattering).step(chapter).min_step",
        "0.05",
    ),
    (
        "atmosphere.scattering(single_scattering).step(adaptive).min_step",
        "0.01",
    ),
    ("atmosphere.scattering(physical).preset", "\"mars\""),
    // 500 m per unit puts the camera inside the ground sphere, as the default does.
    ("atmosphere.scattering(physical).meters_per_unit", "1010.0"),
    // The camera is inside the ground sphere at the default centre and near it.
    (
        "atmosphere.scattering(physical).center",
        "[0.0, 0.0, -6360.0]",
    ),
    // Must stay above ground_radius.
    ("atmosphere.scattering(physical).top_radius", "6400000.0"),
    // Must stay above `peak`.
    ("atmosphere.scattering(physical).ozone.top", "35000.0"),
    // Must stay > 1.
    ("object(terrain).fractal(fbm).lacunarity", "3.0"),
    ("object(terrain).fractal(ridged).lacunarity", "3.0"),
    ("object(terrain).fractal(hybrid).lacunarity", "3.0"),
    ("object(terrain).fractal", "{ kind = \"fbm\" }"),
    // The base planet's smooth relief has few faces steeper than 25°.
    ("object(planet).snow_slope", "10.0"),
    ("object(planet).fractal", "{ kind = \"fbm\" }"),
];

/// A valid value for keys that have no default to set and are not in their base scene.
const SAMPLES: &[(&str, &str)] = &[
    ("image.output", "\"out.png\""),
    ("object(sphere).continents", "{}"),
    ("atmosphere.method(bounded_chapter).epsilon", "0.01"),
    ("atmosphere.scattering(single_scattering).k", "35.0"),
    ("atmosphere.scattering(single_scattering).min_step", "0.001"),
    ("atmosphere.scattering(single_scattering).max_step", "1.0"),
    (
        "atmosphere.scattering(single_scattering).step(adaptive).clear_step",
        "4.0",
    ),
    ("atmosphere.scattering(physical).rayleigh", "{}"),
    ("atmosphere.scattering(physical).mie", "{}"),
    ("atmosphere.scattering(physical).ozone", "{}"),
    (
        "atmosphere.scattering(physical).rayleigh.model",
        "{ kind = \"exponential_radial\", density = 1.0, falloff = 0.125, radius = 6360.0, center = [0.0, 0.0, -6360.0] }",
    ),
    (
        "atmosphere.scattering(physical).mie.model",
        "{ kind = \"exponential_radial\", density = 1.0, falloff = 0.8, radius = 6360.0, center = [0.0, 0.0, -6360.0] }",
    ),
];

/// Defaults the document states in words, with the words and the value they mean in the
/// key's base scene: these are checked like written values.
const PROSE_DEFAULTS: &[(&str, &str, &str)] = &[
    (
        "object(terrain).fractal",
        "ridged multifractal, its defaults",
        "{ kind = \"ridged\" }",
    ),
    (
        "object(planet).fractal",
        "ridged multifractal, its defaults",
        "{ kind = \"ridged\" }",
    ),
    // R + 40/B in the base model (radius 1, falloff 2).
    (
        "atmosphere.model(exponential_radial).max_radius",
        "R + 40/B",
        "21.0",
    ),
];

fn lookup<'a, T>(list: &'a [(&str, T)], id: &str) -> Option<&'a T> {
    list.iter().find(|(k, _)| *k == id).map(|(_, v)| v)
}

/// `default` halved, component by component (0 → 0.5, or 1 for an integer; 1 → 2 for an
/// integer, so that it stays > 0).
fn halved(default: &Value) -> Option<Value> {
    Some(match default {
        Value::Integer(0) => Value::Integer(1),
        Value::Integer(1) => Value::Integer(2),
        Value::Integer(n) => Value::Integer(n / 2),
        Value::Float(x) if *x == 0.0 => Value::Float(0.5),
        Value::Float(x) => Value::Float(x / 2.0),
        Value::Array(items) => Value::Array(items.iter().map(halved).collect::<Option<_>>()?),
        _ => return None,
    })
}

// ---- Base scenes. ------------------------------------------------------------------------

const TINY_IMAGE: &str = "[image]\nwidth = 25\nheight = 15\nsamples = 1\n";

/// A lit grey sphere, the background around it.
const SPHERE_VIEW: &str = r#"
[camera]
position = [0.0, -4.0, 2.0]
look_at = [0.0, 0.0, 0.0]
fov = 40.0

[[light]]
kind = "distant"
direction = [0.6, -0.3, 0.7]

[[object]]
kind = "sphere"
radius = 1.0
"#;

/// The sphere over a plane, in exponential mist (a haze with a closed form).
const MIST_VIEW: &str = r#"
[camera]
position = [0.0, -4.0, 2.0]
look_at = [0.0, 0.0, 0.0]
fov = 40.0

[[light]]
kind = "distant"
direction = [0.6, -0.3, 0.7]

[[object]]
kind = "sphere"
radius = 1.0

[[object]]
kind = "plane"
point = [0.0, 0.0, -1.0]

[atmosphere]
model = { kind = "exponential_mist", density = 0.3, falloff = 0.5 }
"#;

/// A planet-sized sphere in the chapter's e^(−r) atmosphere lit from the side, single
/// scattering; the light's extinction by the exact path (building the table takes about
/// a second, the render a hundredth).
const SINGLE_VIEW: &str = r#"
[camera]
position = [0.0, -4.0, 1.0]
look_at = [0.0, 0.0, 0.0]
fov = 50.0

[[light]]
kind = "distant"
direction = [1.0, 0.3, 0.2]

[[object]]
kind = "sphere"
radius = 1.0

[atmosphere]
model = { kind = "exponential_radial", density = 3.0, falloff = 200.0, radius = 1.0 }
method = { kind = "bounded" }
scattering = { kind = "single_scattering" }
transmittance = "exact"
"#;

/// The physical sky from 50 m, looking straight at the sun 2° up (the middle pixel of the
/// odd-sized image is the sun's disc); the scene in km, few steps, the exact light path.
const PHYSICAL_VIEW: &str = r#"
[camera]
position = [0.0, 0.0, 0.05]
look_at = [0.0, 1.0, 0.085]
fov = 85.0

[[light]]
kind = "distant"
direction = [0.0, 1.0, 0.035]

[[object]]
kind = "sphere"
center = [0.0, 0.0, -6360.0]
radius = 6360.0

[atmosphere]
transmittance = "exact"
scattering = { kind = "physical", meters_per_unit = 1000.0, center = [0.0, 0.0, -6360.0], steps = 8 }
"#;

/// The base scene of a row, and the path of the table the key goes in (array entries: the
/// first).
fn base(row: &Row) -> (String, Vec<&'static str>) {
    let object = |body: &str| format!("{TINY_IMAGE}{body}");
    let terrain = r#"
[camera]
position = [0.0, -90.0, 70.0]
look_at = [0.0, 0.0, 0.0]
fov = 60.0

[[light]]
kind = "distant"
direction = [0.5, -0.4, 0.7]

[[object]]
kind = "terrain"
resolution = 48
"#;
    match &row.table {
        Table::Image => (
            // Four samples, so that the jitter's seed shows.
            format!("[image]\nwidth = 25\nheight = 15\nsamples = 4\n{SPHERE_VIEW}"),
            vec!["image"],
        ),
        Table::Camera => (object(SPHERE_VIEW), vec!["camera"]),
        Table::Background => (object(SPHERE_VIEW), vec!["background"]),
        Table::Ambient => (object(SPHERE_VIEW), vec!["ambient"]),
        Table::Light => (object(SPHERE_VIEW), vec!["light"]),
        Table::Object("sphere") => (object(SPHERE_VIEW), vec!["object"]),
        Table::Continents => (
            object(&format!("{SPHERE_VIEW}continents = {{}}\n")),
            vec!["object", "continents"],
        ),
        Table::Object("plane") => (
            // A homogeneous haze, so that the plane's distance shows.
            object(
                r#"
[camera]
position = [0.0, -6.0, 3.0]
look_at = [0.0, 0.0, 0.0]
fov = 50.0

[[light]]
kind = "distant"
direction = [0.6, -0.3, 0.7]

[[object]]
kind = "plane"

[atmosphere]
model = { kind = "homogeneous", density = 0.05 }
"#,
            ),
            vec!["object"],
        ),
        Table::Object("wall") => (
            object(
                r#"
[camera]
position = [0.0, -4.0, 2.0]
look_at = [0.0, 0.0, 0.0]
fov = 40.0

[[light]]
kind = "distant"
direction = [0.6, -0.3, 0.7]

[[object]]
kind = "wall"
corner = [-1.5, 0.0, -1.0]
edge_u = [3.0, 0.0, 0.0]
edge_v = [0.0, 0.0, 2.5]
"#,
            ),
            vec!["object"],
        ),
        Table::Object("terrain") => (object(terrain), vec!["object"]),
        Table::Fractal(kind) => (
            object(&format!("{terrain}fractal = {{ kind = \"{kind}\" }}\n")),
            vec!["object", "fractal"],
        ),
        Table::Object("planet") => (
            object(
                r#"
[camera]
position = [0.0, -3.0, 1.5]
look_at = [0.0, 0.0, 0.0]
fov = 45.0

[[light]]
kind = "distant"
direction = [1.0, -0.5, 0.5]

[[object]]
kind = "planet"
resolution = 24
sea_level = 0.01
"#,
            ),
            vec!["object"],
        ),
        Table::Object(other) => panic!("no base scene for objects of kind {other}"),
        // `auto` differs from `exact` only where a table serves.
        Table::Atmosphere if row.key == "transmittance" => {
            (object(SINGLE_VIEW), vec!["atmosphere"])
        }
        Table::Atmosphere => (object(MIST_VIEW), vec!["atmosphere"]),
        Table::Method(kind) => {
            // A model without a closed form, so that the method integrates, and 40
            // e-folds deep, so that a tolerance shows.
            let steps = if kind == "fixed" { ", steps = 16" } else { "" };
            let src = MIST_VIEW.replace(
                "{ kind = \"exponential_mist\", density = 0.3, falloff = 0.5 }",
                "{ kind = \"exponential_radial\", density = 0.5, falloff = 20.0, radius = 1.0 }",
            );
            (
                object(&format!("{src}method = {{ kind = \"{kind}\"{steps} }}\n")),
                vec!["atmosphere", "method"],
            )
        }
        Table::Model(kind) => {
            let (model, method) = match kind.as_str() {
                "homogeneous" => ("density = 0.1", "closed_form"),
                "exponential_mist" => ("density = 0.3, falloff = 0.5", "closed_form"),
                "gaussian_radial" => ("density = 0.5, falloff = 0.3", "closed_form"),
                "exponential_radial" => ("density = 0.5, falloff = 2.0, radius = 1.0", "bounded"),
                "radial_profile" => ("radii = [1.0, 2.0], densities = [0.5, 0.0]", "bounded"),
                "sum" => (
                    "layers = [{ kind = \"homogeneous\", density = 0.1 }]",
                    "closed_form",
                ),
                other => panic!("no base scene for the model {other}"),
            };
            let mut src = object(SPHERE_VIEW);
            src.push_str(&format!(
                "\n[atmosphere]\nmodel = {{ kind = \"{kind}\", {model} }}\nmethod = {{ kind = \"{method}\" }}\n"
            ));
            (src, vec!["atmosphere", "model"])
        }
        Table::Haze => (
            object(&format!("{MIST_VIEW}scattering = {{ kind = \"haze\" }}\n")),
            vec!["atmosphere", "scattering"],
        ),
        Table::SingleScattering => (object(SINGLE_VIEW), vec!["atmosphere", "scattering"]),
        Table::StepRule(kind) => {
            // The chapter's rule at its default `max_step` crosses the thin shell in a
            // step or two, whatever `k` and `min_step`.
            let limit = if kind == "chapter" {
                ", max_step = 0.05"
            } else {
                ""
            };
            let step = format!("step = {{ kind = \"{kind}\"{limit} }}");
            (
                object(&SINGLE_VIEW.replace(
                    "{ kind = \"single_scattering\" }",
                    &format!("{{ kind = \"single_scattering\", {step} }}"),
                )),
                vec!["atmosphere", "scattering", "step"],
            )
        }
        Table::Physical => (object(PHYSICAL_VIEW), vec!["atmosphere", "scattering"]),
        Table::Species(name) => (
            object(&PHYSICAL_VIEW.replace("steps = 8", &format!("steps = 8, {name} = {{}}"))),
            vec![
                "atmosphere",
                "scattering",
                match name.as_str() {
                    "rayleigh" => "rayleigh",
                    "mie" => "mie",
                    "ozone" => "ozone",
                    other => panic!("no species {other}"),
                },
            ],
        ),
    }
}

/// The table at `path` in `doc` (the first entry of an array of tables), made empty
/// where the base scene leaves it out.
fn table_at<'a>(doc: &'a mut Value, path: &[&str]) -> &'a mut toml::Table {
    let mut node = doc;
    for part in path {
        node = node
            .as_table_mut()
            .expect("a table")
            .entry(*part)
            .or_insert_with(|| Value::Table(toml::Table::new()));
        if let Value::Array(items) = node {
            node = &mut items[0];
        }
    }
    node.as_table_mut().expect("a table")
}

/// `base` with `key` in the table at `path` removed (`None`) or set.
fn edited(base: &str, path: &[&str], key: &str, value: Option<&Value>) -> String {
    let mut doc: Value = toml::from_str(base).expect("the base scene is TOML");
    let table = table_at(&mut doc, path);
    match value {
        None => {
            table.remove(key);
        }
        Some(v) => {
            table.insert(key.to_owned(), v.clone());
        }
    }
    toml::to_string(&doc).expect("TOML out")
}

fn film(src: &str) -> Result<Film, String> {
    let scene = Scene::from_toml(src, "scene_format_doc.toml").map_err(|e| e.to_string())?;
    let options = RenderOptions {
        threads: Some(1),
        progress: None,
        cancel: None,
    };
    scene
        .render(&options)
        .map(|(film, _)| film)
        .map_err(|e| e.to_string())
}

fn same_bits(a: &Film, b: &Film) -> bool {
    a.width == b.width
        && a.height == b.height
        && a.pixels.len() == b.pixels.len()
        && a.pixels
            .iter()
            .zip(&b.pixels)
            .all(|(p, q)| p.map(f32::to_bits) == q.map(f32::to_bits))
}

// ---- The test. ---------------------------------------------------------------------------

#[derive(Default)]
struct Tally {
    default_and_sensitivity: usize,
    default_only_allowlisted: usize,
    required: usize,
    accepted_only: usize,
}

/// What the test checks a row's key against: its documented default, or the value
/// [`PROSE_DEFAULTS`] reads in its words.
fn checked_default(row: &Row) -> Result<Documented, String> {
    let id = row.id();
    match PROSE_DEFAULTS.iter().find(|(k, _, _)| *k == id) {
        None => Ok(row.documented.clone()),
        Some(&(_, text, value)) => match &row.documented {
            Documented::NoValue(t) if t == text => {
                Ok(Documented::Value(toml_value(value).expect("a TOML value")))
            }
            other => Err(format!(
                "{id}: PROSE_DEFAULTS reads {text:?}, the document says {other:?}"
            )),
        },
    }
}

/// Checks one row; a failure is described in the returned message.
fn check(row: &Row, tally: &mut Tally) -> Result<(), String> {
    let id = row.id();
    let (base_src, path) = base(row);
    film(&base_src).map_err(|e| format!("the base scene of {id} fails: {e}"))?;
    let documented = checked_default(row)?;
    let set = |value: Option<&Value>| edited(&base_src, &path, &row.key, value);
    match documented {
        Documented::Value(default) => {
            let without = film(&set(None)).map_err(|e| format!("{id} left out: {e}"))?;
            let with = film(&set(Some(&default)))
                .map_err(|e| format!("{id} = {default} (documented default): {e}"))?;
            if !same_bits(&without, &with) {
                return Err(format!(
                    "{id}: the film with the documented default {default} differs from the film without the key"
                ));
            }
            let different = match lookup(DIFFERENT, &id) {
                Some(text) => toml_value(text).expect("a TOML value"),
                None => halved(&default)
                    .ok_or_else(|| format!("{id}: no different value (add one to DIFFERENT)"))?,
            };
            let changed = film(&set(Some(&different)));
            if let Some(reason) = lookup(ALLOWLIST, &id) {
                if let Ok(f) = &changed
                    && !same_bits(f, &without)
                {
                    return Err(format!(
                        "{id} is allowlisted ({reason}), but {different} changes the film: take it off the allowlist"
                    ));
                }
                tally.default_only_allowlisted += 1;
            } else {
                let changed = changed.map_err(|e| format!("{id} = {different}: {e}"))?;
                if same_bits(&changed, &without) {
                    return Err(format!(
                        "{id}: the film with {different} is the default's: the check cannot fail (pick another value or allowlist it)"
                    ));
                }
                tally.default_and_sensitivity += 1;
            }
        }
        Documented::Required => {
            let table = {
                let mut doc: Value = toml::from_str(&base_src).expect("TOML");
                table_at(&mut doc, &path).clone()
            };
            if !table.contains_key(&row.key) {
                return Err(format!("{id} is required but not in its base scene"));
            }
            if film(&set(None)).is_ok() {
                return Err(format!(
                    "{id} is documented as required, but a scene without it is read"
                ));
            }
            tally.required += 1;
        }
        Documented::NoValue(_) => {
            let in_base = {
                let mut doc: Value = toml::from_str(&base_src).expect("TOML");
                table_at(&mut doc, &path).get(&row.key).cloned()
            };
            let value = match (in_base, lookup(SAMPLES, &id)) {
                (Some(v), None) => v,
                (None, Some(text)) => toml_value(text).expect("a TOML value"),
                (Some(_), Some(_)) => {
                    return Err(format!("{id}: in its base scene, and in SAMPLES too"));
                }
                (None, None) => return Err(format!("{id}: no valid value (add one to SAMPLES)")),
            };
            film(&set(Some(&value))).map_err(|e| format!("{id} = {value} is refused: {e}"))?;
            tally.accepted_only += 1;
        }
    }
    Ok(())
}

#[test]
fn every_documented_key_is_read_with_its_documented_default() {
    let started = Instant::now();
    let rows = documented_rows();
    let ids: BTreeSet<String> = rows.iter().map(Row::id).collect();
    assert_eq!(ids.len(), rows.len(), "a key documented twice in one table");
    let mut failures = Vec::new();
    // Every per-key entry names a documented key of the kind it serves: a different value
    // or an allowlisting for a key with a default, a sample for a key without.
    let has_default = |id: &str| {
        let row = rows.iter().find(|r| r.id() == id)?;
        Some(matches!(checked_default(row), Ok(Documented::Value(_))))
    };
    let listed = ALLOWLIST
        .iter()
        .chain(DIFFERENT)
        .map(|(k, _)| (*k, true))
        .chain(SAMPLES.iter().map(|(k, _)| (*k, false)))
        .chain(PROSE_DEFAULTS.iter().map(|(k, _, _)| (*k, true)));
    for (id, needs_default) in listed {
        match has_default(id) {
            None => failures.push(format!("{id} is listed in the test but not documented")),
            Some(d) if d != needs_default => failures.push(format!(
                "{id} is listed in the test as a key {} a default, but the document gives {}",
                if needs_default { "with" } else { "without" },
                if d { "one" } else { "none" }
            )),
            Some(_) => {}
        }
    }
    let mut tally = Tally::default();
    for row in &rows {
        let t = Instant::now();
        if let Err(e) = check(row, &mut tally) {
            failures.push(e);
        }
        let spent = t.elapsed().as_secs_f64();
        if spent > 0.5 {
            eprintln!("{}: {spent:.2} s", row.id());
        }
    }
    eprintln!(
        "{} documented keys: {} default + sensitivity, {} default only (allowlisted), {} required, {} accepted; {:.1} s",
        rows.len(),
        tally.default_and_sensitivity,
        tally.default_only_allowlisted,
        tally.required,
        tally.accepted_only,
        started.elapsed().as_secs_f64()
    );
    assert!(
        failures.is_empty(),
        "{} of {} documented keys fail:\n{}",
        failures.len(),
        rows.len(),
        failures.join("\n")
    );
}
