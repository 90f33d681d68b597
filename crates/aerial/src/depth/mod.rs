//! Optical depth τ = ∫ σ(o + t·d) dt along a ray (the chapter's second element).
//!
//! - [`ClosedForm`]: exact to 1e−12 relative (where the inputs' conditioning allows it:
//!   see its contract), for the models whose integral has a closed form
//!   (homogeneous, exponential mist, radial Gaussian, and sums of them).
//! - [`bounded`]: any model, transmittance certified within ε, second-order bracket.
//! - [`chapter`]: the chapter's bounded method (first order), for comparison.
//! - [`march`]: the chapter's adaptive ray march and the fixed-step trapezoid.
//! - [`mod@reference`]: adaptive Gauss–Legendre to a relative tolerance, for validation.
//!
//! [`Method`] names one of them with its parameters, and
//! [`DensityModel::optical_depth`] runs it.

mod along;
pub mod bounded;
pub mod chapter;
mod closed_form;
mod gauss_legendre;
pub mod march;
pub(crate) use march::{Support, support};
pub(crate) mod method;
pub mod reference;

pub use along::MAX_LAYERS;
pub use closed_form::{ClosedForm, DirectionLanes, MistFromOrigin};
pub use method::{Estimate, Method};

use crate::Ray;
use crate::density::DensityModel;

/// Why an optical depth could not be computed as asked.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DepthError {
    /// The model (or a layer of a sum, named by `path`) has no closed-form optical depth.
    #[error("model `{model}`{} has no closed-form optical depth; use a numerical method such as `bounded`", path_suffix(.path))]
    NoClosedForm {
        /// The kind of the model without a closed form.
        model: &'static str,
        /// Where it sits inside sums, e.g. `layers[1]`; empty at top level.
        path: String,
    },
    /// A model flattens to more leaf layers than the numerical integrators hold.
    #[error("the model has more than {max} layers, the most the numerical methods take")]
    TooManyLayers {
        /// The limit.
        max: usize,
    },
    /// The method could not certify the requested tolerance: not within its evaluation
    /// budget, or (`bounded`) not at all, its own rounding at this ray's scales being
    /// able to exceed it (`achieved` is then the error it could still back, +∞ for none).
    #[error(
        "could not certify epsilon = {epsilon:e} (best certified error {achieved:e}): within the evaluation budget, or beyond what the arithmetic's rounding at this ray's scales allows; raise epsilon (`bounded_chapter`: or use `bounded`, which needs far fewer evaluations)"
    )]
    EpsilonNotMet {
        /// The tolerance asked for.
        epsilon: f64,
        /// The smallest certified error reached.
        achieved: f64,
    },
    /// A transmittance table would need more nodes than it may hold for its ε: measured at
    /// the largest grid built, or foreseen from a smaller one (see
    /// [`TransmittanceTable::build`](crate::scatter::TransmittanceTable::build)).
    #[error(
        "the transmittance table cannot meet epsilon = {epsilon:e} within its {max_nodes} nodes (interpolation error {measured:.2e} at {nodes} nodes{}); raise epsilon, or integrate the light's path instead of tabulating it (in an `aerial` scene: transmittance = \"exact\")",
        if *.foreseen { ", falling with the nodes' spacing squared" } else { "" }
    )]
    TableTooFine {
        /// The tolerance asked for.
        epsilon: f64,
        /// The largest interpolation error measured on the last grid built.
        measured: f64,
        /// That grid's nodes.
        nodes: usize,
        /// The most nodes a table may hold.
        max_nodes: usize,
        /// Whether the failure was foreseen before the largest grid was built.
        foreseen: bool,
    },
    /// The transmittance table was asked for a model it cannot tabulate.
    #[error(
        "model `{model}` has no transmittance table: it needs exponential_radial, radial_profile or a sum of them about one centre; integrate the light's path instead (in an `aerial` scene: transmittance = \"exact\")"
    )]
    NoTable {
        /// The kind of the model.
        model: &'static str,
    },
    /// A method parameter is out of its range.
    #[error("`{field}` {rule}, got {}", crate::number::Short(*.value))]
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
    /// contain them; [`DepthError::BadParameter`] for a `t_end` that is NaN or < 0 (as
    /// every method's entry point).
    pub fn closed_form_optical_depth(&self, ray: &Ray, t_end: f64) -> Result<f64, DepthError> {
        method::checked(t_end, &Method::ClosedForm)?;
        self.closed_form_between_checked(ray, 0.0, t_end)
    }

    /// Exact τ over [`t_start`, `t_end`]; see [`ClosedForm::optical_depth_between`] for the
    /// accuracy.
    ///
    /// # Errors
    /// [`DepthError::NoClosedForm`] as
    /// [`closed_form_optical_depth`](Self::closed_form_optical_depth);
    /// [`DepthError::BadParameter`] for a `t_start` that is not finite, or a `t_end` that is
    /// NaN or below `t_start` (the trait's lenient τ = 0 for such segments is for callers
    /// that have checked their own bounds).
    pub fn closed_form_optical_depth_between(
        &self,
        ray: &Ray,
        t_start: f64,
        t_end: f64,
    ) -> Result<f64, DepthError> {
        if !t_start.is_finite() {
            return Err(DepthError::BadParameter {
                field: "t_start",
                rule: "must be finite",
                value: t_start,
            });
        }
        if !(t_end >= t_start) {
            return Err(DepthError::BadParameter {
                field: "t_end",
                rule: "must be ≥ t_start",
                value: t_end,
            });
        }
        self.closed_form_between_checked(ray, t_start, t_end)
    }

    /// [`closed_form_optical_depth_between`](Self::closed_form_optical_depth_between) once
    /// its bounds are checked.
    fn closed_form_between_checked(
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
                        .closed_form_between_checked(ray, t_start, t_end)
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
