use crate::number::Short;
use std::fmt;

/// A model parameter that breaks a rule; names the model, the field and the rule.
///
/// `field` is a path into the model's parameters, such as `falloff`, `radii[3]` or
/// `layers[1].falloff` for a layer of a sum.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("`{field}` {rule} (in {model})")]
pub struct ModelError {
    /// The model kind whose parameter is wrong, e.g. `"exponential_mist"`, or, for an
    /// argument of a function on models, that function (`"DensityModel::scaled"`).
    pub model: &'static str,
    /// Path of the offending field.
    pub field: String,
    /// The rule the field breaks.
    pub rule: Rule,
}

impl ModelError {
    pub(crate) fn new(model: &'static str, field: &str, rule: Rule) -> Self {
        Self {
            model,
            field: field.to_owned(),
            rule,
        }
    }

    /// The same error seen from an enclosing list, e.g. `falloff` → `layers[2].falloff`.
    #[cfg(feature = "serde")]
    pub(crate) fn within(mut self, list: &str, index: usize) -> Self {
        self.field = format!("{list}[{index}].{}", self.field);
        self
    }
}

/// The validation rules of the density models.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Rule {
    /// Must be a finite number.
    NotFinite {
        /// The value given.
        value: f64,
    },
    /// Must be ≥ 0.
    Negative {
        /// The value given.
        value: f64,
    },
    /// Must be > 0.
    NotPositive {
        /// The value given.
        value: f64,
    },
    /// Must be a non-zero vector.
    ZeroVector,
    /// Must exceed another field.
    NotAbove {
        /// The value given.
        value: f64,
        /// The field it must exceed.
        other: &'static str,
        /// That field's value.
        bound: f64,
    },
    /// Must be strictly greater than the previous element of its list.
    NotIncreasing {
        /// The value given.
        value: f64,
        /// The previous element.
        previous: f64,
    },
    /// Must not exceed the previous element of its list.
    Increasing {
        /// The value given.
        value: f64,
        /// The previous element.
        previous: f64,
    },
    /// A list must have this many elements.
    WrongLength {
        /// The length given.
        len: usize,
        /// The length required.
        expected: usize,
        /// The list whose length sets it.
        other: &'static str,
    },
    /// A radius must be 0 or at least `min` = 2⁻⁵¹¹ ≈ 1.49·10⁻¹⁵⁴, so that its square is
    /// a normal number (the integrators find where a ray crosses a sphere from squared
    /// radii; a square that underflows made a profile's support vanish).
    SquareUnderflows {
        /// The value given.
        value: f64,
        /// The smallest positive radius accepted.
        min: f64,
    },
    /// A list needs at least this many elements.
    TooFew {
        /// The length given.
        len: usize,
        /// The minimum.
        min: usize,
    },
}

impl fmt::Display for Rule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Rule::NotFinite { value } => {
                write!(f, "must be a finite number, got {}", Short(*value))
            }
            Rule::Negative { value } => write!(f, "must be ≥ 0, got {}", Short(*value)),
            Rule::NotPositive { value } => write!(f, "must be > 0, got {}", Short(*value)),
            Rule::ZeroVector => write!(f, "must be a non-zero vector"),
            Rule::NotAbove {
                value,
                other,
                bound,
            } => write!(
                f,
                "must be > `{other}` ({}), got {}",
                Short(*bound),
                Short(*value)
            ),
            Rule::NotIncreasing { value, previous } => write!(
                f,
                "must be strictly greater than the previous element ({}), got {}",
                Short(*previous),
                Short(*value)
            ),
            Rule::Increasing { value, previous } => write!(
                f,
                "must not exceed the previous element ({}): densities are non-increasing in r, got {}",
                Short(*previous),
                Short(*value)
            ),
            Rule::WrongLength {
                len,
                expected,
                other,
            } => write!(
                f,
                "must have as many elements as `{other}` ({expected}), got {len}"
            ),
            Rule::SquareUnderflows { value, min } => write!(
                f,
                "must be 0 or ≥ {} (its square would underflow; measure lengths in a larger \
                 unit), got {}",
                Short(*min),
                Short(*value)
            ),
            Rule::TooFew { len, min } => {
                write!(f, "must have at least {min} element(s), got {len}")
            }
        }
    }
}
