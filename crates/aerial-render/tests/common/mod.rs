//! What the render tests share: a small deterministic generator, so failures reproduce.

use aerial::DVec3;

/// SplitMix64.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn f(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f()
    }

    /// A uniformly distributed unit vector (rejection from the cube).
    #[allow(dead_code)]
    pub fn unit(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let l = v.length();
            if l > 0.1 && l <= 1.0 {
                return v / l;
            }
        }
    }
}

/// Checks the table of docs/scene-format.md under `heading` against `defaults` (a spec's
/// `Default`, serialised): every field, and every key of `unset` (options that are `None`
/// by default, so not serialised, documented as "none"), has a row; the numbers in the
/// row's default column are the default's; a table-valued field's default names `kind`.
/// There are `count` keys in all.
#[allow(dead_code)]
pub fn assert_documented_defaults(
    heading: &str,
    defaults: toml::Value,
    unset: &[&str],
    count: usize,
    kind: &str,
) {
    let doc = include_str!("../../../../docs/scene-format.md");
    let start = doc
        .find(heading)
        .unwrap_or_else(|| panic!("no section {heading}"));
    let section = &doc[start..];
    let section = &section[..section[4..].find("\n#").map_or(section.len(), |e| e + 4)];
    let numbers = |v: &toml::Value| -> Vec<f64> {
        match v {
            toml::Value::Float(x) => vec![*x],
            toml::Value::Integer(i) => vec![*i as f64],
            toml::Value::Array(a) => a
                .iter()
                .filter_map(|x| x.as_float().or(x.as_integer().map(|i| i as f64)))
                .collect(),
            _ => Vec::new(),
        }
    };
    let mut keys: Vec<String> = defaults.as_table().unwrap().keys().cloned().collect();
    keys.extend(unset.iter().map(|k| k.to_string()));
    assert_eq!(keys.len(), count, "{keys:?}");
    for key in keys {
        let row = section
            .lines()
            .find(|l| l.starts_with(&format!("| `{key}` |")))
            .unwrap_or_else(|| panic!("`{key}` has no row under {heading}"));
        let default = row.split(" | ").nth(2).expect("a default column");
        match defaults.get(&key) {
            None => assert!(default.contains("none"), "{key}: {default}"),
            Some(toml::Value::Table(_)) => assert!(default.contains(kind), "{key}: {default}"),
            Some(v) => {
                let documented: Vec<f64> = default
                    .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
                    .filter_map(|w| w.parse().ok())
                    .collect();
                assert_eq!(documented, numbers(v), "{key}: {default}");
            }
        }
    }
}

/// `file:line:col:` of the first `value` in `src` that follows `after` on its line (1-based,
/// columns in characters): where a scene error about that value must point, found from the
/// text alone.
#[allow(dead_code)] // not every test file uses every helper
pub fn location_of(file: &str, src: &str, after: &str, value: &str) -> String {
    for (n, line) in src.lines().enumerate() {
        if let Some(start) = line.find(after) {
            let at = start + line[start..].find(value).expect("the value after its key");
            return format!("{file}:{}:{}:", n + 1, line[..at].chars().count() + 1);
        }
    }
    panic!("`{after}` is not in the source")
}
