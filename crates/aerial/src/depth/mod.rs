//! Optical depth τ = ∫ σ(o + t·d) dt along a ray (the chapter's second element).
//!
//! [`ClosedForm`] is exact to within a few ulps for the models whose integral has a closed
//! form (homogeneous, exponential mist, radial Gaussian, and sums of them). The
//! [`DensityModel`] dispatchers report [`DepthError::NoClosedForm`] for the others.

mod closed_form;
mod gauss_legendre;
mod method;

pub use closed_form::ClosedForm;
pub use method::{Estimate, Method};

use crate::Ray;
use crate::density::DensityModel;

/// Why an optical depth could not be computed as asked.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DepthError {
    /// The model (or a layer of a sum, named by `path`) has no closed-form optical depth.
    #[error("model `{model}`{} has no closed-form optical depth; use a numerical method such as `bounded`", path_suffix(.path))]
    NoClosedForm {
        /// The kind of the model without a closed form.
        model: &'static str,
        /// Where it sits inside sums, e.g. `layers[1]`; empty at top level.
        path: String,
    },
    /// The method is named but not served by this version of the library.
    #[error("method `{0}` is not available in this version of aerial; use `closed_form`")]
    Unavailable(&'static str),
    /// A method parameter is out of its range.
    #[error("`{field}` {rule}, got {value}")]
    BadParameter {
        /// The parameter's name.
        field: &'static str,
        /// The range it must lie in.
        rule: &'static str,
        /// The value given.
        value: f64,
    },
}

fn path_suffix(path: &str) -> String {
    if path.is_empty() {
        String::new()
    } else {
        format!(" (at {path})")
    }
}

impl DensityModel {
    /// Exact τ from t = 0 to `t_end` (`f64::INFINITY` for an unbounded ray).
    ///
    /// # Errors
    /// [`DepthError::NoClosedForm`] for `exponential_radial`, `radial_profile` and sums that
    /// contain them.
    pub fn closed_form_optical_depth(&self, ray: &Ray, t_end: f64) -> Result<f64, DepthError> {
        self.closed_form_optical_depth_between(ray, 0.0, t_end)
    }

    /// Exact τ over [`t_start`, `t_end`]; see [`ClosedForm::optical_depth_between`] for the
    /// contract.
    ///
    /// # Errors
    /// As [`closed_form_optical_depth`](Self::closed_form_optical_depth).
    pub fn closed_form_optical_depth_between(
        &self,
        ray: &Ray,
        t_start: f64,
        t_end: f64,
    ) -> Result<f64, DepthError> {
        match self {
            Self::Homogeneous(m) => Ok(m.optical_depth_between(ray, t_start, t_end)),
            Self::ExponentialMist(m) => Ok(m.optical_depth_between(ray, t_start, t_end)),
            Self::GaussianRadial(m) => Ok(m.optical_depth_between(ray, t_start, t_end)),
            Self::ExponentialRadial(_) | Self::RadialProfile(_) => Err(DepthError::NoClosedForm {
                model: self.kind(),
                path: String::new(),
            }),
            Self::Sum(sum) => {
                let mut tau = 0.0;
                for (i, layer) in sum.layers().iter().enumerate() {
                    tau += layer
                        .closed_form_optical_depth_between(ray, t_start, t_end)
                        .map_err(|e| match e {
                            DepthError::NoClosedForm { model, path } => DepthError::NoClosedForm {
                                model,
                                path: if path.is_empty() {
                                    format!("layers[{i}]")
                                } else {
                                    format!("layers[{i}].{path}")
                                },
                            },
                            other => other,
                        })?;
                }
                Ok(tau)
            }
        }
    }

    /// Whether [`closed_form_optical_depth`](Self::closed_form_optical_depth) succeeds.
    pub fn has_closed_form(&self) -> bool {
        match self {
            Self::Homogeneous(_) | Self::ExponentialMist(_) | Self::GaussianRadial(_) => true,
            Self::ExponentialRadial(_) | Self::RadialProfile(_) => false,
            Self::Sum(sum) => sum.layers().iter().all(Self::has_closed_form),
        }
    }
}
