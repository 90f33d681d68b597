//! The choice of integrator, as a value: what a scene file or a query names.

use super::DepthError;
use crate::Ray;
use crate::density::DensityModel;

/// How to compute an optical depth.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)
)]
pub enum Method {
    /// Exact closed form (homogeneous, exponential mist, radial Gaussian and their sums).
    #[default]
    ClosedForm,
    /// Error-bounded quadrature: transmittance within `epsilon` of the true one.
    Bounded {
        /// Absolute tolerance on the transmittance e^(−τ); default 1/512.
        #[cfg_attr(feature = "serde", serde(default = "default_epsilon"))]
        epsilon: f64,
    },
}

#[cfg(feature = "serde")]
fn default_epsilon() -> f64 {
    Method::DEFAULT_EPSILON
}

impl Method {
    /// The default transmittance tolerance of [`Method::Bounded`]: 1/512, below half a
    /// step of 8-bit output.
    pub const DEFAULT_EPSILON: f64 = 1.0 / 512.0;

    /// The method's name as written in its `"kind"` field.
    pub fn name(&self) -> &'static str {
        match self {
            Self::ClosedForm => "closed_form",
            Self::Bounded { .. } => "bounded",
        }
    }

    /// Checks the method's parameters.
    ///
    /// # Errors
    /// [`DepthError::BadParameter`] naming the parameter out of range.
    pub fn validate(&self) -> Result<(), DepthError> {
        match *self {
            Self::ClosedForm => Ok(()),
            Self::Bounded { epsilon } if !(epsilon > 0.0 && epsilon < 1.0) => {
                Err(DepthError::BadParameter {
                    field: "epsilon",
                    rule: "must be in (0, 1)",
                    value: epsilon,
                })
            }
            Self::Bounded { .. } => Ok(()),
        }
    }
}

/// An optical depth and what it cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// τ ≥ 0 (+∞ for an infinitely deep path).
    pub tau: f64,
    /// Density evaluations spent (0 for closed forms).
    pub evaluations: u64,
}

impl DensityModel {
    /// τ from t = 0 to `t_end` (`f64::INFINITY`: unbounded) by `method`.
    ///
    /// # Errors
    /// The method's parameters are out of range, or the method cannot serve this model.
    pub fn optical_depth(
        &self,
        ray: &Ray,
        t_end: f64,
        method: &Method,
    ) -> Result<Estimate, DepthError> {
        method.validate()?;
        match method {
            Method::ClosedForm => Ok(Estimate {
                tau: self.closed_form_optical_depth(ray, t_end)?,
                evaluations: 0,
            }),
            Method::Bounded { .. } => Err(DepthError::Unavailable("bounded")),
        }
    }
}
