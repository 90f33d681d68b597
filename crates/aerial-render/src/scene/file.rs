//! Reading scene files: TOML with every value checked, and errors that point at
//! `file:line:col` and name the key.
//!
//! The document is parsed once into a spanned tree ([`DeTable`]); the fixed sections are
//! read with serde from it, while the tagged lists (`[[object]]` by `kind`, and
//! `[atmosphere]`) are dispatched by hand so that every error inside them keeps the span
//! of its own value.

use super::values::{Albedo, Color, Count, Direction, Finite, Finite3, NonNegative, Positive};
use super::{ImageSettings, Scene, View};
use crate::Rgb;
use crate::atmosphere::{Atmosphere, Transmittance};
use crate::camera::{Camera, CameraError};
use crate::light::DistantLight;
use crate::shapes::terrain::{Terrain, TerrainSpec};
use crate::shapes::{Aggregate, Continents, Plane, Planet, PlanetSpec, Shape, Sphere, Wall};
use aerial::DVec3;
use aerial::density::DensityModel;
use aerial::depth::{DepthError, Method};
use aerial::scatter::{Haze, PhysicalSky, SingleScattering};
use serde::Deserialize;
use serde::de::IgnoredAny;
use std::ops::Range;
use std::path::PathBuf;
use toml::Spanned;
use toml::de::{DeTable, DeValue, ValueDeserializer};

/// A scene file that cannot be rendered: where, which key, and what is wrong.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{file}:{line}:{column}: {}{message}", key_prefix(.key))]
pub struct SceneError {
    /// The file (or `builtin:NAME`).
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column, in characters.
    pub column: usize,
    /// Dotted path of the offending key, e.g. `object[2].radius`; empty at top level.
    pub key: String,
    /// What is wrong.
    pub message: String,
}

fn key_prefix(key: &str) -> String {
    if key.is_empty() {
        String::new()
    } else {
        format!("`{key}`: ")
    }
}

/// 1-based line and column (in characters) of byte `offset` in `src`.
fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(src.len());
    let before = src.get(..offset).unwrap_or(src);
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[line_start..].chars().count() + 1)
}

fn join(prefix: &str, key: &str) -> String {
    match (prefix.is_empty(), key.is_empty()) {
        (true, _) => key.to_owned(),
        (_, true) => prefix.to_owned(),
        _ if key.starts_with('[') => format!("{prefix}{key}"),
        _ => format!("{prefix}.{key}"),
    }
}

struct Ctx<'a> {
    src: &'a str,
    file: &'a str,
}

impl Ctx<'_> {
    fn error(&self, span: Range<usize>, key: &str, message: impl Into<String>) -> SceneError {
        let (line, column) = line_col(self.src, span.start);
        SceneError {
            file: self.file.to_owned(),
            line,
            column,
            key: key.to_owned(),
            message: with_short_numbers(&message.into()),
        }
    }

    /// A serde error from reading `value` (whose key is `prefix`). When the error carries
    /// only the span of the whole value (errors raised after buffering, as in the
    /// library's tagged models), the key named in backquotes in the message is looked up
    /// inside the value to point at it exactly.
    fn serde(
        &self,
        e: toml::de::Error,
        prefix: &str,
        value: Option<&Spanned<DeValue<'_>>>,
    ) -> SceneError {
        let mut message = e.message().to_owned();
        // A duplicate key's whole path, where the parser gives none.
        let mut duplicate_key = None;
        if message == "duplicate key"
            && let Some(span) = e.span()
            && let Some(text) = self.src.get(span.clone())
        {
            // The parser names no key: its span is the key's text (in a header, a table's).
            let name = text.trim().trim_matches(['"', '\'']);
            // A header when its line starts with `[` (`[[atmosphere]]`, `[a.model]`).
            let line_start = self.src[..span.start].rfind('\n').map_or(0, |n| n + 1);
            let header = self.src[line_start..span.start]
                .trim_start()
                .starts_with('[');
            message = if header {
                // The header's whole dotted path, as written up to the key.
                let path = self.src[line_start..span.end]
                    .trim_start()
                    .trim_start_matches('[');
                let path = path.trim().trim_matches(['"', '\'']);
                // An array of tables only if one is written so (`[[path]]` somewhere).
                let array_too = self
                    .src
                    .lines()
                    .filter_map(table_header)
                    .any(|(array, written)| array && written == path);
                if array_too {
                    format!("duplicate table `{path}`: `[{path}]` and `[[{path}]]` do not mix")
                } else {
                    format!("duplicate table `{path}`: a table is written once")
                }
            } else {
                // A key at the start of its line belongs to the table of the header above.
                if self.src[line_start..span.start].trim().is_empty() {
                    duplicate_key = Some(join(&self.table_above(line_start), name));
                }
                format!("duplicate key `{name}`: a key is written once in its table")
            };
        }
        let keys = e.to_string();
        let keys = keys
            .strip_prefix(e.message())
            .and_then(|rest| rest.trim().strip_prefix("in `"))
            .and_then(|rest| rest.strip_suffix('`'))
            .unwrap_or("");
        let mut key = duplicate_key.unwrap_or_else(|| join(prefix, keys));
        let mut span = e
            .span()
            .or_else(|| value.map(Spanned::span))
            .unwrap_or(0..0);
        // The value the error points at as a whole (the one read, or the key it names).
        let whole = value
            .and_then(|v| find_node(v, keys))
            .filter(|node| node.span() == span);
        if let Some(v) = whole
            && let Some((path, inner)) =
                backquoted(&message).find_map(|p| find_path(v, p).map(|s| (p, s)))
        {
            key = join(&key, path);
            span = inner;
        } else if let Some(v) = whole
            && let Some((path, inner)) = self.the_unexpected_value(v, &message)
        {
            // A wrong type, value or length inside a tagged table names no key: find the
            // value it names.
            key = join(&key, &path);
            span = inner;
        }
        self.error(span, &key, in_scene_terms(&message))
    }

    /// The key path of the table whose header is the last one before byte `offset`, as
    /// errors name it (`image`, `light[1]`, `atmosphere[0].model`; empty above every
    /// header). Reads the headers' text only: for the parser's own errors, which come
    /// before any value exists.
    fn table_above(&self, offset: usize) -> String {
        let headers: Vec<(bool, String)> = self.src[..offset]
            .lines()
            .filter_map(table_header)
            .collect();
        let Some((array, path)) = headers.last() else {
            return String::new();
        };
        // Each written path's count of `[[…]]` headers so far gives its index.
        let index = |p: &str| {
            headers
                .iter()
                .filter(|(array, q)| *array && q == p)
                .count()
                .checked_sub(1)
        };
        let mut key = String::new();
        let parts: Vec<&str> = path.split('.').collect();
        for (i, part) in parts.iter().enumerate() {
            let so_far = parts[..=i].join(".");
            key = join(&key, part);
            let is_array =
                (i + 1 == parts.len() && *array) || headers.iter().any(|(a, q)| *a && *q == so_far);
            if is_array && let Some(n) = index(&so_far) {
                key = format!("{key}[{n}]");
            }
        }
        key
    }

    /// For an "invalid type: string \"thick\", expected f64" (or "invalid value: ...")
    /// message about `root`, the path and span of the one leaf inside `root` written as
    /// that value; for an "invalid length 2, ..." message, of the one array inside `root`
    /// with 2 elements (`None` if none or several are).
    fn the_unexpected_value(
        &self,
        root: &Spanned<DeValue<'_>>,
        message: &str,
    ) -> Option<(String, Range<usize>)> {
        // serde's `invalid_type` and `invalid_value` ("integer `4294967296`, expected a
        // whole number in ...": a seed out of range) name the value alike; an
        // `invalid_length` names the array's length instead.
        if let Some(length) = message
            .strip_prefix("invalid length ")
            .and_then(|rest| rest.split(',').next())
            .and_then(|n| n.parse::<usize>().ok())
        {
            let mut found = Vec::new();
            arrays_of_length(root, "", length, &mut found);
            return (found.len() == 1).then(|| found.remove(0));
        }
        let unexpected = message
            .strip_prefix("invalid type: ")
            .or_else(|| message.strip_prefix("invalid value: "))?
            .split(", expected")
            .next()?;
        // serde writes the value as `string "…"` (Debug), `integer `5``,
        // `floating point `1.5``, `boolean `true``.
        let wanted = match unexpected.split_once(' ')? {
            ("string", quoted) => Unexpected::String(quoted),
            ("integer", _) => Unexpected::Integer(backquoted(unexpected).next()?.parse().ok()?),
            ("floating", _) => Unexpected::Float(backquoted(unexpected).next()?.parse().ok()?),
            ("boolean", _) => Unexpected::Boolean(backquoted(unexpected).next()?.parse().ok()?),
            _ => return None,
        };
        let mut found = Vec::new();
        leaves_equal_to(root, "", &wanted, &mut found);
        (found.len() == 1).then(|| found.remove(0))
    }

    fn read<'de, T: Deserialize<'de>>(
        &self,
        value: Spanned<DeValue<'de>>,
        key: &str,
    ) -> Result<T, SceneError> {
        let copy = value.clone();
        T::deserialize(ValueDeserializer::from(value)).map_err(|e| self.serde(e, key, Some(&copy)))
    }
}

/// A table header line as written, `[a.b]` or `[[a.b]]`: whether it is an array of
/// tables, and its dotted path with each part's spaces and quotes dropped (`None` for any
/// other line). From the text alone: for the parser's own errors, before any value exists.
fn table_header(line: &str) -> Option<(bool, String)> {
    let line = line.trim();
    let (array, inner) = match line.strip_prefix("[[") {
        Some(rest) => (true, rest.split("]]").next()?),
        None => (false, line.strip_prefix('[')?.split(']').next()?),
    };
    let path: Vec<&str> = inner
        .split('.')
        .map(|part| part.trim().trim_matches(['"', '\'']))
        .collect();
    Some((array, path.join(".")))
}

/// `message` with every number written in more than 24 characters (Rust writes 1e300 as
/// 301 digits), and every fraction below 10⁻⁴ (`0.0000001`), in scientific notation
/// instead (`1e300`, `1e-7`: the same value, the shortest digits that read back as it): a
/// run of digits with at most one inner point, standing alone (not inside a word, a
/// `quoted` key or a "string"), a sentence's full stop left out.
fn with_short_numbers(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let (mut in_backquotes, mut in_quotes) = (false, false);
    let mut chars = message.char_indices().peekable();
    while let Some((start, c)) = chars.next() {
        match c {
            '`' if !in_quotes => in_backquotes = !in_backquotes,
            '"' if !in_backquotes => in_quotes = !in_quotes,
            _ => {}
        }
        let after_word = message[..start]
            .chars()
            .next_back()
            .is_some_and(|p| p.is_alphanumeric() || p == '_');
        if !c.is_ascii_digit() || in_backquotes || in_quotes || after_word {
            out.push(c);
            continue;
        }
        let mut end = start + 1;
        while let Some(&(i, d)) = chars.peek() {
            let point_then_digit =
                d == '.' && message[i + 1..].starts_with(|n: char| n.is_ascii_digit());
            if d.is_ascii_digit() || point_then_digit {
                end = i + 1;
                chars.next();
            } else {
                break;
            }
        }
        let number = &message[start..end];
        let in_word = message[end..].starts_with(|n: char| n.is_alphanumeric() || n == '_');
        match number.parse::<f64>() {
            Ok(x) if (number.len() > 24 || (x != 0.0 && x < 1e-4)) && !in_word => {
                out.push_str(&format!("{x:e}"));
            }
            _ => out.push_str(number),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::with_short_numbers;

    #[test]
    fn only_numbers_standing_alone_are_shortened() {
        let huge = "1".to_owned() + &"0".repeat(300);
        assert_eq!(with_short_numbers(&format!("got {huge}")), "got 1e300");
        assert_eq!(with_short_numbers(&format!("got {huge}.")), "got 1e300.");
        assert_eq!(
            with_short_numbers("got -0.000000000000000000000000000001"),
            "got -1e-30"
        );
        assert_eq!(with_short_numbers("got 0.0000001."), "got 1e-7.");
        assert_eq!(with_short_numbers("got 0.0001 and 0"), "got 0.0001 and 0");
        for kept in [
            "unknown field `widthx1234567890123456789012345`",
            "invalid type: string \"12345678901234567890123456789\"",
            "key x1234567890123456789012345 here",
            "got 1.5, expected 2",
            "version 1.2.3",
        ] {
            assert_eq!(with_short_numbers(kept), kept);
        }
    }
}

/// `message` with serde's Rust type names in the words of a scene file: "expected f64" →
/// "expected a number", "expected struct CameraSpec" → "expected a table", and so on.
fn in_scene_terms(message: &str) -> String {
    in_plain_terms(message, "a table")
}

/// `message` with serde's Rust type names said plainly, `object` naming what a struct
/// or a tagged enum is written as ("a table" in TOML, "a JSON object" in JSON).
pub fn in_plain_terms(message: &str, object: &str) -> String {
    let mut out = message
        .replace("expected f64", "expected a number")
        .replace("expected u32", "expected a whole number in [0, 4294967295]")
        .replace("expected u64", "expected a whole number ≥ 0")
        .replace("expected i64", "expected a whole number")
        .replace(
            "expected i32",
            "expected a whole number in [−2147483648, 2147483647]",
        )
        .replace("expected usize", "expected a whole number ≥ 0");
    for (rust, plain) in [
        (
            "expected internally tagged enum ",
            format!("expected {object} with a `kind`"),
        ),
        ("expected struct ", format!("expected {object}")),
    ] {
        while let Some(at) = out.find(rust) {
            // The type's name runs to the next space, comma or the end.
            let name_end = out[at + rust.len()..]
                .find([' ', ','])
                .map_or(out.len(), |n| at + rust.len() + n);
            out.replace_range(at..name_end, &plain);
        }
    }
    out
}

/// A value as serde's "invalid type" message names it.
enum Unexpected<'m> {
    /// A string as `{:?}` writes it, quotes included.
    String(&'m str),
    Integer(i128),
    Float(f64),
    Boolean(bool),
}

/// Every leaf under `node` that holds the value `wanted` (by kind and value, not by how
/// the source spells it), with its path below `path`.
fn leaves_equal_to(
    node: &Spanned<DeValue<'_>>,
    path: &str,
    wanted: &Unexpected<'_>,
    found: &mut Vec<(String, Range<usize>)>,
) {
    let equal = match (node.get_ref(), wanted) {
        (DeValue::Table(table), _) => {
            for (k, v) in table {
                leaves_equal_to(v, &join(path, k.get_ref()), wanted, found);
            }
            return;
        }
        (DeValue::Array(items), _) => {
            for (i, v) in items.iter().enumerate() {
                leaves_equal_to(v, &format!("{path}[{i}]"), wanted, found);
            }
            return;
        }
        (DeValue::String(s), Unexpected::String(debug)) => format!("{s:?}") == *debug,
        (DeValue::Integer(n), Unexpected::Integer(want)) => {
            let digits = n.as_str().replace('_', "");
            i128::from_str_radix(digits.trim_start_matches(['+']), n.radix()).ok() == Some(*want)
        }
        (DeValue::Float(x), Unexpected::Float(want)) => {
            let text = x.as_str().replace('_', "");
            text.trim_start_matches('+').parse::<f64>().ok() == Some(*want)
        }
        (DeValue::Boolean(b), Unexpected::Boolean(want)) => b == want,
        _ => false,
    };
    if equal {
        found.push((path.to_owned(), node.span()));
    }
}

/// Every array under `node` (itself included) with `length` elements, with its path
/// below `path`.
fn arrays_of_length(
    node: &Spanned<DeValue<'_>>,
    path: &str,
    length: usize,
    found: &mut Vec<(String, Range<usize>)>,
) {
    match node.get_ref() {
        DeValue::Table(table) => {
            for (k, v) in table {
                arrays_of_length(v, &join(path, k.get_ref()), length, found);
            }
        }
        DeValue::Array(items) => {
            if items.len() == length {
                found.push((path.to_owned(), node.span()));
            }
            for (i, v) in items.iter().enumerate() {
                arrays_of_length(v, &format!("{path}[{i}]"), length, found);
            }
        }
        _ => {}
    }
}

/// The `backquoted` pieces of a message.
fn backquoted(message: &str) -> impl Iterator<Item = &str> {
    message.split('`').skip(1).step_by(2)
}

/// The span of the value at `path` (`layers[1].falloff`) inside `root`.
fn find_path(root: &Spanned<DeValue<'_>>, path: &str) -> Option<Range<usize>> {
    find_node(root, path).map(Spanned::span)
}

/// The value at `path` (`layers[1].falloff`; empty: `root` itself) inside `root`.
fn find_node<'a, 'i>(
    root: &'a Spanned<DeValue<'i>>,
    path: &str,
) -> Option<&'a Spanned<DeValue<'i>>> {
    let mut node = root;
    if path.is_empty() {
        return Some(node);
    }
    for part in path.split('.') {
        let (name, indices) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !name.is_empty() {
            node = node.get_ref().as_table()?.get(name)?;
        }
        for index in indices.split(['[', ']']).filter(|s| !s.is_empty()) {
            node = node
                .get_ref()
                .as_array()?
                .get(index.parse::<usize>().ok()?)?;
        }
    }
    Some(node)
}

// ---- The fixed sections, read by serde. ----------------------------------------------

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Document {
    #[serde(default)]
    image: ImageSpec,
    camera: CameraSpec,
    #[serde(default)]
    background: ColorSection<BlackDefault>,
    #[serde(default)]
    ambient: ColorSection<AmbientDefault>,
    // Read by hand (below), entry by entry so that errors name `light[1].direction`;
    // named here so that error messages list them.
    #[serde(default)]
    #[allow(dead_code)]
    light: Option<IgnoredAny>,
    #[serde(default)]
    #[allow(dead_code)]
    object: Option<IgnoredAny>,
    #[serde(default)]
    #[allow(dead_code)]
    atmosphere: Option<IgnoredAny>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ImageSpec {
    #[serde(default = "default_width")]
    width: Count<1, 65536>,
    #[serde(default = "default_height")]
    height: Count<1, 65536>,
    #[serde(default = "default_samples")]
    samples: Count<1, 4096>,
    #[serde(default = "default_exposure")]
    exposure: Positive,
    #[serde(default)]
    output: Option<Spanned<String>>,
    #[serde(default)]
    seed: u64,
}

fn default_width() -> Count<1, 65536> {
    Count(ImageSettings::default().width)
}
fn default_height() -> Count<1, 65536> {
    Count(ImageSettings::default().height)
}
fn default_samples() -> Count<1, 4096> {
    Count(ImageSettings::default().samples)
}
fn default_exposure() -> Positive {
    Positive(1.0)
}

impl Default for ImageSpec {
    fn default() -> Self {
        Self {
            width: default_width(),
            height: default_height(),
            samples: default_samples(),
            exposure: default_exposure(),
            output: None,
            seed: 0,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraSpec {
    position: Spanned<Finite3>,
    look_at: Spanned<Finite3>,
    #[serde(default = "z_up")]
    up: Spanned<Direction>,
    #[serde(default = "default_fov")]
    fov: Spanned<f64>,
}

fn z_up() -> Spanned<Direction> {
    Spanned::new(0..0, Direction(DVec3::Z))
}
fn default_fov() -> Spanned<f64> {
    Spanned::new(0..0, 45.0)
}

trait ColorDefault {
    const COLOR: [f64; 3];
}
struct BlackDefault;
impl ColorDefault for BlackDefault {
    const COLOR: [f64; 3] = [0.0; 3];
}
struct AmbientDefault;
impl ColorDefault for AmbientDefault {
    const COLOR: [f64; 3] = [0.05; 3];
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
#[serde(bound = "")]
struct ColorSection<D: ColorDefault> {
    #[serde(default = "ColorSection::<D>::default_color")]
    color: Color,
    #[serde(skip)]
    _default: std::marker::PhantomData<D>,
}

impl<D: ColorDefault> ColorSection<D> {
    fn default_color() -> Color {
        Color(DVec3::from(D::COLOR))
    }
}

impl<D: ColorDefault> Default for ColorSection<D> {
    fn default() -> Self {
        Self {
            color: Self::default_color(),
            _default: std::marker::PhantomData,
        }
    }
}

#[derive(Deserialize)]
#[serde(rename_all = "snake_case")]
enum LightKind {
    Distant,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LightSpec {
    #[allow(dead_code)]
    kind: LightKind,
    direction: Direction,
    #[serde(default = "white")]
    color: Color,
    #[serde(default = "one")]
    intensity: NonNegative,
}

fn white() -> Color {
    Color(DVec3::ONE)
}
fn one() -> NonNegative {
    NonNegative(1.0)
}
fn grey() -> Albedo {
    Albedo(DVec3::splat(0.5))
}
fn origin() -> Finite3 {
    Finite3(DVec3::ZERO)
}
fn z_dir() -> Direction {
    Direction(DVec3::Z)
}

// ---- Objects, by kind. ---------------------------------------------------------------

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PlaneSpec {
    #[serde(default = "origin")]
    point: Finite3,
    #[serde(default = "z_dir")]
    normal: Direction,
    #[serde(default = "grey")]
    color: Albedo,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WallSpec {
    corner: Finite3,
    edge_u: Direction,
    edge_v: Spanned<Direction>,
    #[serde(default = "grey")]
    color: Albedo,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SphereSpec {
    #[serde(default = "origin")]
    center: Finite3,
    radius: Positive,
    #[serde(default = "grey")]
    color: Albedo,
    #[serde(default)]
    continents: Option<ContinentsSpec>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ContinentsSpec {
    #[serde(default = "land")]
    land: Albedo,
    #[serde(default = "sea")]
    sea: Albedo,
    #[serde(default = "ice")]
    ice: Albedo,
    #[serde(default = "two")]
    scale: Positive,
    #[serde(default)]
    sea_level: Finite,
    #[serde(default = "ice_line")]
    ice_line: Finite,
    #[serde(default = "six")]
    octaves: Count<1, 16>,
    #[serde(default)]
    seed: u32,
}

fn land() -> Albedo {
    Albedo(DVec3::new(0.25, 0.3, 0.12))
}
fn sea() -> Albedo {
    Albedo(DVec3::new(0.02, 0.05, 0.12))
}
fn ice() -> Albedo {
    Albedo(DVec3::splat(0.85))
}
fn two() -> Positive {
    Positive(2.0)
}
fn ice_line() -> Finite {
    Finite(0.9)
}
fn six() -> Count<1, 16> {
    Count(6)
}

const OBJECT_KINDS: &str = "`plane`, `wall`, `sphere`, `terrain` or `planet`";

// ---- Atmospheres. ---------------------------------------------------------------------

/// Splits a tagged table into its `kind` (and the kind's span) and the other entries.
fn untag<'a>(
    ctx: &Ctx<'_>,
    value: Spanned<DeValue<'a>>,
    key: &str,
    default_kind: Option<&str>,
) -> Result<(String, Range<usize>, Spanned<DeValue<'a>>), SceneError> {
    let span = value.span();
    let DeValue::Table(mut table) = value.into_inner() else {
        return Err(ctx.error(span, key, "must be a table"));
    };
    let (kind, kind_span) = match table.remove("kind") {
        Some(kind) => {
            let kind_span = kind.span();
            match kind.get_ref().as_str() {
                Some(s) => (s.to_owned(), kind_span),
                None => return Err(ctx.error(kind_span, &join(key, "kind"), "must be a string")),
            }
        }
        None => match default_kind {
            Some(k) => (k.to_owned(), span.clone()),
            None => return Err(ctx.error(span, key, "missing field `kind`")),
        },
    };
    Ok((kind, kind_span, Spanned::new(span, DeValue::Table(table))))
}

/// The entries of a section that may be one table (`[atmosphere]`) or an array of
/// tables (`[[atmosphere]]`), each with its key for messages.
fn one_or_many<'a>(
    ctx: &Ctx<'_>,
    value: Spanned<DeValue<'a>>,
    name: &str,
) -> Result<Vec<(String, Spanned<DeValue<'a>>)>, SceneError> {
    let span = value.span();
    match value.into_inner() {
        DeValue::Array(items) => Ok(items
            .into_iter()
            .enumerate()
            .map(|(i, v)| (format!("{name}[{i}]"), v))
            .collect()),
        t @ DeValue::Table(_) => Ok(vec![(name.to_owned(), Spanned::new(span, t))]),
        _ => Err(ctx.error(span, name, "must be a table or an array of tables")),
    }
}

/// The key (below `key`) and span of the first of `paths` written inside `value`.
fn first_written<'p>(
    value: &Spanned<DeValue<'_>>,
    key: &str,
    paths: impl IntoIterator<Item = &'p str>,
) -> Option<(String, Range<usize>)> {
    paths
        .into_iter()
        .find_map(|p| find_path(value, p).map(|s| (join(key, p), s)))
}

/// The key and span of the first of `paths` written inside `spec` (whose key is `key`),
/// else `key` and the whole of `spec`.
fn written_at<'p>(
    spec: &Spanned<DeValue<'_>>,
    key: &str,
    paths: impl IntoIterator<Item = &'p str>,
) -> (String, Range<usize>) {
    first_written(spec, key, paths).unwrap_or_else(|| (key.to_owned(), spec.span()))
}

/// A shape's validation error placed at the first backquoted key of `message` found in
/// `value` (the object's table), else at the object.
fn located(
    ctx: &Ctx<'_>,
    value: &Spanned<DeValue<'_>>,
    key: &str,
    span: Range<usize>,
    message: String,
) -> SceneError {
    let (k, s) = first_written(value, key, backquoted(&message)).unwrap_or((key.to_owned(), span));
    ctx.error(s, &k, message)
}

fn read_object(
    ctx: &Ctx<'_>,
    value: Spanned<DeValue<'_>>,
    key: &str,
) -> Result<Box<dyn Shape>, SceneError> {
    let span = value.span();
    let (kind, kind_span, rest) = untag(ctx, value, key, None)?;
    Ok(match kind.as_str() {
        "plane" => {
            let s: PlaneSpec = ctx.read(rest, key)?;
            Box::new(Plane::new(s.point.0, s.normal.0, s.color.0).expect("normal checked non-zero"))
        }
        "wall" => {
            let s: WallSpec = ctx.read(rest, key)?;
            match Wall::new(s.corner.0, s.edge_u.0, s.edge_v.get_ref().0, s.color.0) {
                Some(w) => Box::new(w),
                None => {
                    return Err(ctx.error(
                        s.edge_v.span(),
                        &join(key, "edge_v"),
                        "must not be parallel to `edge_u`",
                    ));
                }
            }
        }
        "sphere" => {
            let s: SphereSpec = ctx.read(rest, key)?;
            let sphere =
                Sphere::new(s.center.0, s.radius.0, s.color.0).expect("radius checked > 0");
            Box::new(match s.continents {
                None => sphere,
                Some(c) => {
                    let mut p =
                        Continents::new(c.seed, c.octaves.0 as usize, c.land.0, c.sea.0, c.ice.0);
                    p.scale = c.scale.0;
                    p.sea_level = c.sea_level.0;
                    p.ice_line = c.ice_line.0;
                    sphere.with_pattern(p)
                }
            })
        }
        "terrain" => {
            let copy = rest.clone();
            let spec: TerrainSpec = ctx.read(rest, key)?;
            match Terrain::new(&spec) {
                Ok(t) => Box::new(t),
                Err(e) => return Err(located(ctx, &copy, key, span, e.to_string())),
            }
        }
        "planet" => {
            let copy = rest.clone();
            let spec: PlanetSpec = ctx.read(rest, key)?;
            match Planet::new(&spec) {
                Ok(p) => Box::new(p),
                Err(e) => return Err(located(ctx, &copy, key, span, e.to_string())),
            }
        }
        other => {
            return Err(ctx.error(
                kind_span,
                &join(key, "kind"),
                format!("unknown object kind `{other}`, expected {OBJECT_KINDS}"),
            ));
        }
    })
}

fn read_atmosphere(
    ctx: &Ctx<'_>,
    value: Spanned<DeValue<'_>>,
    key: &str,
) -> Result<Atmosphere, SceneError> {
    let span = value.span();
    let DeValue::Table(table) = value.into_inner() else {
        return Err(ctx.error(span, key, "must be a table"));
    };
    let mut model: Option<(DensityModel, Range<usize>)> = None;
    let mut method: Option<(Method, Spanned<DeValue<'_>>)> = None;
    let mut haze = Haze::default();
    // The haze's table as written, to place an error about its ratios.
    let mut haze_value = None;
    let mut single: Option<(SingleScattering, Spanned<DeValue<'_>>)> = None;
    let mut physical: Option<(PhysicalSky, Spanned<DeValue<'_>>)> = None;
    // With its span where written: an error of the table `auto` builds is the ε's.
    let mut transmittance: (Transmittance, Option<Range<usize>>) = (Transmittance::default(), None);
    for (k, v) in table {
        let name = k.get_ref().as_ref();
        let field = join(key, name);
        match name {
            "model" => {
                let s = v.span();
                model = Some((ctx.read(v, &field)?, s));
            }
            "method" => {
                let copy = v.clone();
                let m: Method = ctx.read(v, &field)?;
                method = Some((m, copy));
            }
            "transmittance" => {
                let s = v.span();
                transmittance = (ctx.read(v, &field)?, Some(s));
            }
            "scattering" => {
                let (kind, kind_span, rest) = untag(ctx, v, &field, Some("haze"))?;
                match kind.as_str() {
                    "haze" => {
                        haze_value = Some(rest.clone());
                        haze = ctx.read::<Haze>(rest, &field)?;
                    }
                    "single_scattering" => {
                        let copy = rest.clone();
                        single = Some((ctx.read(rest, &field)?, copy));
                    }
                    "physical" => {
                        let copy = rest.clone();
                        physical = Some((ctx.read(rest, &field)?, copy));
                    }
                    _ => {
                        return Err(ctx.error(
                            kind_span,
                            &join(&field, "kind"),
                            format!(
                                "unknown scattering kind `{kind}`, expected `haze`, `single_scattering` or `physical`"
                            ),
                        ));
                    }
                }
            }
            _ => {
                return Err(ctx.error(
                    k.span(),
                    key,
                    format!(
                        "unknown field `{name}`, expected `model`, `method`, `scattering` or `transmittance`"
                    ),
                ));
            }
        }
    }
    if let Some((sky, spec)) = physical {
        if let Some((_, s)) = model {
            return Err(ctx.error(
                s,
                &join(key, "model"),
                "not used by the `physical` scattering, whose species carry their own models",
            ));
        }
        if let Some((_, v)) = method {
            return Err(ctx.error(
                v.span(),
                &join(key, "method"),
                "not used by the `physical` scattering (its optical depths are `bounded` at its `epsilon`)",
            ));
        }
        let scattering = join(key, "scattering");
        return match sky.build() {
            Ok(sky) => Atmosphere::physical(sky)
                .with_transmittance(transmittance.0)
                .map_err(|e| {
                    let (k, s) = match transmittance.1 {
                        Some(s) => (join(key, "transmittance"), s),
                        None => written_at(&spec, &scattering, ["epsilon"]),
                    };
                    ctx.error(s, &k, e.to_string())
                }),
            Err(e) => {
                let field = match &e {
                    DepthError::BadParameter { field, .. } => Some(*field),
                    _ => None,
                };
                let (k, s) = written_at(&spec, &scattering, field);
                Err(ctx.error(s, &k, e.to_string()))
            }
        };
    }
    let Some((model, model_span)) = model else {
        return Err(ctx.error(span, key, "missing field `model`"));
    };
    if let (Transmittance::Table, Some(s), None) = (transmittance.0, &transmittance.1, &single) {
        return Err(ctx.error(
            s.clone(),
            &join(key, "transmittance"),
            "`table` is for the light's way through the air, used only by the `single_scattering` and `physical` scatterings; a `haze` has none",
        ));
    }
    let scattering_span = single
        .as_ref()
        .map_or(span.clone(), |(_, spec)| spec.span());
    let (method, method_value) = match method {
        Some((m, v)) => (m, Some(v)),
        None => (Method::default(), None),
    };
    Atmosphere::new(model, method, haze)
        .map_err(|e| {
            let method_key = join(key, "method");
            match (&e, &method_value) {
                // The haze's ratios, refused for a per-channel certificate (`bounded`).
                (
                    DepthError::BadParameter {
                        field: "extinction",
                        ..
                    },
                    _,
                ) if haze_value.is_some() => {
                    let v = haze_value.as_ref().expect("just checked");
                    let s = find_path(v, "extinction").unwrap_or(v.span());
                    ctx.error(s, &join(key, "scattering.extinction"), e.to_string())
                }
                (DepthError::BadParameter { field, .. }, Some(v)) => {
                    let s = find_path(v, field).unwrap_or(v.span());
                    ctx.error(s, &join(&method_key, field), e.to_string())
                }
                (DepthError::NoClosedForm { .. }, None) => {
                    ctx.error(model_span, &join(key, "model"), e.to_string())
                }
                (_, Some(v)) => ctx.error(v.span(), &method_key, e.to_string()),
                (_, None) => ctx.error(model_span, &join(key, "model"), e.to_string()),
            }
        })
        .and_then(|atmosphere| match single {
            None => Ok(atmosphere),
            Some((shader, spec)) => atmosphere.with_single_scattering(shader).map_err(|e| {
                // A parameter's own key where it was written (the step rule's flat or
                // under `step`), else the whole table.
                let paths = match &e {
                    DepthError::BadParameter { field, .. } => {
                        vec![field.to_string(), format!("step.{field}")]
                    }
                    _ => Vec::new(),
                };
                let (k, s) = written_at(
                    &spec,
                    &join(key, "scattering"),
                    paths.iter().map(String::as_str),
                );
                ctx.error(s, &k, e.to_string())
            }),
        })
        .and_then(|atmosphere| {
            atmosphere.with_transmittance(transmittance.0).map_err(|e| {
                // Unwritten (`auto`), the table's ε is the method's.
                let (k, s) = match (transmittance.1, &method_value) {
                    (Some(s), _) => (join(key, "transmittance"), s),
                    (None, Some(v)) => written_at(v, &join(key, "method"), ["epsilon"]),
                    (None, None) => (join(key, "scattering"), scattering_span.clone()),
                };
                ctx.error(s, &k, e.to_string())
            })
        })
}

// ---- The whole document. ----------------------------------------------------------------

pub(super) fn parse(src: &str, file: &str) -> Result<Scene, SceneError> {
    Ok(parse_with(src, file, &mut |_| true)?.expect("a hook that goes on"))
}

/// [`parse`], calling `before_building` with the image settings once they are read and
/// checked, before the objects and atmospheres are built (a terrain, a transmittance
/// table: the slow part); `Ok(None)` if it returns `false`.
pub(super) fn parse_with(
    src: &str,
    file: &str,
    before_building: &mut dyn FnMut(&ImageSettings) -> bool,
) -> Result<Option<Scene>, SceneError> {
    let ctx = Ctx { src, file };
    let root = DeTable::parse(src).map_err(|e| ctx.serde(e, "", None))?;
    let root_span = root.span();
    let mut table = root.into_inner();
    let lights = table.remove("light");
    let objects = table.remove("object");
    let atmospheres = table.remove("atmosphere");
    let doc = Document::deserialize(toml::de::Deserializer::from(Spanned::new(
        root_span.clone(),
        table,
    )))
    .map_err(|e| ctx.serde(e, "", None))?;

    let image = ImageSettings {
        width: doc.image.width.0,
        height: doc.image.height.0,
        samples: doc.image.samples.0,
        exposure: doc.image.exposure.0,
        output: match doc.image.output {
            None => None,
            Some(o) => {
                let path = PathBuf::from(o.get_ref());
                if let Err(e) = crate::output::Format::of(&path) {
                    return Err(ctx.error(o.span(), "image.output", e.to_string()));
                }
                Some(path)
            }
        },
        seed: doc.image.seed,
    };

    let cam = &doc.camera;
    let view = View {
        position: cam.position.get_ref().0,
        look_at: cam.look_at.get_ref().0,
        up: cam.up.get_ref().0,
        fov: *cam.fov.get_ref(),
    };
    if let Err(e) = Camera::new(
        view.position,
        view.look_at,
        view.up,
        view.fov,
        image.width,
        image.height,
    ) {
        let (span, key) = match e {
            CameraError::NoViewDirection => (cam.look_at.span(), "camera.look_at"),
            CameraError::BadUp => (cam.up.span(), "camera.up"),
            CameraError::BadFov(_) => (cam.fov.span(), "camera.fov"),
            CameraError::EmptyImage => (0..0, "image"),
        };
        // A defaulted `up` has no span of its own: point at the camera section instead.
        let span = if span == (0..0) {
            cam.position.span()
        } else {
            span
        };
        return Err(ctx.error(span, key, e.to_string()));
    }

    if !before_building(&image) {
        return Ok(None);
    }

    let mut lights_read: Vec<DistantLight> = Vec::new();
    if let Some(value) = lights {
        for (key, v) in one_or_many(&ctx, value, "light")? {
            let l: LightSpec = ctx.read(v, &key)?;
            lights_read.push(
                DistantLight::new(l.direction.0, l.color.0, l.intensity.0)
                    .expect("direction checked non-zero"),
            );
        }
    }

    let mut scene_objects = Vec::new();
    if let Some(value) = objects {
        for (key, v) in one_or_many(&ctx, value, "object")? {
            scene_objects.push(read_object(&ctx, v, &key)?);
        }
    }
    let mut scene_atmospheres = Vec::new();
    if let Some(value) = atmospheres {
        for (key, v) in one_or_many(&ctx, value, "atmosphere")? {
            scene_atmospheres.push(read_atmosphere(&ctx, v, &key)?);
        }
    }

    let toward: Vec<_> = lights_read.iter().map(|l| l.direction()).collect();
    // Air that marches casts many shadow rays from each camera ray.
    if scene_atmospheres
        .iter()
        .any(|a| a.single.is_some() || a.physical.is_some())
    {
        for object in &mut scene_objects {
            object.prepare_for_lights(&toward);
        }
    }
    let shadows = crate::atmosphere::ShadowRegion::of(&scene_objects, &toward);
    let light_bound = lights_read.iter().map(|l| l.radiance()).sum();
    for a in &mut scene_atmospheres {
        a.shadows = shadows.clone();
        a.light_bound = light_bound;
    }
    Ok(Some(Scene {
        name: file.to_owned(),
        image,
        view,
        background: Rgb::from(doc.background.color.0),
        ambient: Rgb::from(doc.ambient.color.0),
        lights: lights_read,
        objects: Aggregate::new(scene_objects),
        atmospheres: scene_atmospheres,
    }))
}
