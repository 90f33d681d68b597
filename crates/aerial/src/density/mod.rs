//! Density models (the chapter's "GADDs": geometric atmospheric density distributions).
//!
//! Every model gives σ(x) ≥ 0, the extinction per unit length at a point, through
//! [`Density::density`]. Models are validated when built: each constructor returns a
//! [`ModelError`] naming the field and the rule it breaks, so a built model is always
//! meaningful (finite parameters, σ ≥ 0 everywhere).
//!
//! The closed set of models is the enum [`DensityModel`]; with the `serde` feature it reads
//! and writes tagged objects whose `"kind"` names the model, rejecting unknown fields:
//! `{"kind":"gaussian_radial","density":3.0,"falloff":200.0,"center":[0,0,0]}`.

mod error;
mod exponential_mist;
mod exponential_radial;
mod gaussian_radial;
mod homogeneous;
mod radial_profile;
#[cfg(feature = "serde")]
mod spec;
mod sum;

pub use error::{ModelError, Rule};
pub use exponential_mist::ExponentialMist;
pub use exponential_radial::ExponentialRadial;
pub use gaussian_radial::GaussianRadial;
pub use homogeneous::Homogeneous;
pub use radial_profile::RadialProfile;
pub use sum::Sum;

use glam::DVec3;

/// A density field σ(x) ≥ 0: extinction per unit length at a point.
pub trait Density {
    /// σ at `point`: ≥ 0 for every finite point, and +∞ only where σ itself is beyond
    /// f64::MAX (a mist far below its base, a radial exponential near its centre), 0 only
    /// where it underflows: A·e^(−X) is taken by [`mul_exp`](crate::special::mul_exp), so
    /// an e^(−X) out of range with the product in it (a tiny A far below the base) gives
    /// the product. NaN or 0 for a NaN point, never a panic.
    fn density(&self, point: DVec3) -> f64;
}

/// Any of the crate's density models. Matching on this enum is the one place where the
/// set of models is enumerated.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(try_from = "spec::ModelSpec", into = "spec::ModelSpec")
)]
pub enum DensityModel {
    /// σ = A everywhere.
    Homogeneous(Homogeneous),
    /// σ = A·e^(−B·(up·x − base)).
    ExponentialMist(ExponentialMist),
    /// σ = A·e^(−B·|x − c|²).
    GaussianRadial(GaussianRadial),
    /// σ = A·e^(−B·(|x − c| − R)) inside `max_radius`, 0 beyond.
    ExponentialRadial(ExponentialRadial),
    /// Piecewise-linear, non-increasing σ(|x − c|) from samples.
    RadialProfile(RadialProfile),
    /// The sum of several models.
    Sum(Sum),
}

impl DensityModel {
    /// The model's name as written in the `"kind"` field.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Homogeneous(_) => "homogeneous",
            Self::ExponentialMist(_) => "exponential_mist",
            Self::GaussianRadial(_) => "gaussian_radial",
            Self::ExponentialRadial(_) => "exponential_radial",
            Self::RadialProfile(_) => "radial_profile",
            Self::Sum(_) => "sum",
        }
    }
}

impl DensityModel {
    /// The same model with σ multiplied by `k` > 0 (every layer's density, every profile
    /// sample): k·σ(x) at every point.
    ///
    /// # Errors
    /// A scaled density that is not finite (or `k` not finite and > 0), named by field.
    pub fn scaled(&self, k: f64) -> Result<Self, ModelError> {
        check::positive("DensityModel::scaled", "k", k)?;
        Ok(match self {
            Self::Homogeneous(m) => Homogeneous::new(m.density_value() * k)?.into(),
            Self::ExponentialMist(m) => {
                ExponentialMist::with_plane(m.density_value() * k, m.falloff(), m.up(), m.base())?
                    .into()
            }
            Self::GaussianRadial(m) => {
                GaussianRadial::new(m.density_value() * k, m.falloff(), m.center())?.into()
            }
            Self::ExponentialRadial(m) => ExponentialRadial::new(
                m.density_value() * k,
                m.falloff(),
                m.radius(),
                m.max_radius(),
                m.center(),
            )?
            .into(),
            Self::RadialProfile(m) => RadialProfile::new(
                m.center(),
                m.radii().to_vec(),
                m.densities().iter().map(|d| d * k).collect(),
            )?
            .into(),
            Self::Sum(m) => Sum::new(
                m.layers()
                    .iter()
                    .map(|l| l.scaled(k))
                    .collect::<Result<_, _>>()?,
            )?
            .into(),
        })
    }
}

impl Density for DensityModel {
    #[inline]
    fn density(&self, point: DVec3) -> f64 {
        match self {
            Self::Homogeneous(m) => m.density(point),
            Self::ExponentialMist(m) => m.density(point),
            Self::GaussianRadial(m) => m.density(point),
            Self::ExponentialRadial(m) => m.density(point),
            Self::RadialProfile(m) => m.density(point),
            Self::Sum(m) => m.density(point),
        }
    }
}

macro_rules! impl_from_model {
    ($($variant:ident),*) => {$(
        impl From<$variant> for DensityModel {
            fn from(model: $variant) -> Self {
                Self::$variant(model)
            }
        }
    )*};
}
impl_from_model!(
    Homogeneous,
    ExponentialMist,
    GaussianRadial,
    ExponentialRadial,
    RadialProfile,
    Sum
);

/// Checks shared by the constructors.
pub(crate) mod check {
    use super::{ModelError, Rule};
    use glam::DVec3;

    pub fn finite(model: &'static str, field: &str, value: f64) -> Result<f64, ModelError> {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(ModelError::new(model, field, Rule::NotFinite { value }))
        }
    }

    pub fn non_negative(model: &'static str, field: &str, value: f64) -> Result<f64, ModelError> {
        finite(model, field, value)?;
        if value >= 0.0 {
            // −0 becomes +0 so that no sign leaks into results.
            Ok(value + 0.0)
        } else {
            Err(ModelError::new(model, field, Rule::Negative { value }))
        }
    }

    pub fn positive(model: &'static str, field: &str, value: f64) -> Result<f64, ModelError> {
        finite(model, field, value)?;
        if value > 0.0 {
            Ok(value)
        } else {
            Err(ModelError::new(model, field, Rule::NotPositive { value }))
        }
    }

    /// The smallest positive radius whose square is a normal number: 2⁻⁵¹¹.
    pub const MIN_RADIUS: f64 = 1.491_668_146_240_041_3e-154;

    /// `value` (already ≥ 0) is 0 or has a normal square (≥ [`MIN_RADIUS`]).
    pub fn square_normal(model: &'static str, field: &str, value: f64) -> Result<f64, ModelError> {
        if value == 0.0 || value >= MIN_RADIUS {
            Ok(value)
        } else {
            Err(ModelError::new(
                model,
                field,
                Rule::SquareUnderflows {
                    value,
                    min: MIN_RADIUS,
                },
            ))
        }
    }

    pub fn finite_point(model: &'static str, field: &str, p: DVec3) -> Result<DVec3, ModelError> {
        for (axis, value) in ["x", "y", "z"].iter().zip(p.to_array()) {
            finite(model, &format!("{field}.{axis}"), value)?;
        }
        Ok(p)
    }
}
