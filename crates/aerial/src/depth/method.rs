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
    #[cfg_attr(feature = "serde", serde(deserialize_with = "no_parameters"))]
    ClosedForm,
    /// Certified second-order bracket ([`bounded`](super::bounded)): the returned
    /// transmittance is within `epsilon` of the true one.
    Bounded {
        /// Absolute tolerance on the transmittance e^(−τ), in [1e−9, 0.5]; default 1/512.
        #[cfg_attr(feature = "serde", serde(default = "default_epsilon"))]
        epsilon: f64,
    },
    /// The chapter's first-order bounded method ([`chapter`](super::chapter)), same
    /// guarantee, more evaluations; fails rather than exceed its fixed storage.
    BoundedChapter {
        /// As for [`Method::Bounded`].
        #[cfg_attr(feature = "serde", serde(default = "default_epsilon"))]
        epsilon: f64,
    },
    /// The chapter's adaptive ray march; error measured, not promised.
    March {
        /// Step control: h = 1/(k·σ + 0.001); default 35.
        #[cfg_attr(feature = "serde", serde(default = "default_k"))]
        k: f64,
        /// Smallest step, scene units; default 0.001.
        #[cfg_attr(feature = "serde", serde(default = "default_min_step"))]
        min_step: f64,
        /// Largest step, scene units; default 1.
        #[cfg_attr(feature = "serde", serde(default = "default_max_step"))]
        max_step: f64,
    },
    /// The `steps`-step trapezoid rule; error measured, not promised.
    Fixed {
        /// Number of equal steps, ≥ 1.
        steps: u64,
    },
    /// Adaptive Gauss–Legendre to a relative tolerance, for validation.
    Reference {
        /// Relative tolerance, in [1e−15, 0.1]; default 1e−12.
        #[cfg_attr(feature = "serde", serde(default = "default_rel_tol"))]
        rel_tol: f64,
    },
}

/// The closed form's table holds `kind` alone. (serde reads a unit variant of an
/// internally tagged enum as "anything": `deny_unknown_fields` does not reach it, and
/// `{ kind = "closed_form", epsilon = 0.9 }` was read without a word.)
#[cfg(feature = "serde")]
fn no_parameters<'de, D: serde::Deserializer<'de>>(d: D) -> Result<(), D::Error> {
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct NoParameters {}
    <NoParameters as serde::Deserialize>::deserialize(d).map(|NoParameters {}| ())
}

#[cfg(feature = "serde")]
fn default_epsilon() -> f64 {
    Method::DEFAULT_EPSILON
}
// The chapter's march defaults, shared with the single-scattering step rule.
#[cfg(feature = "serde")]
pub(crate) fn default_k() -> f64 {
    35.0
}
#[cfg(feature = "serde")]
pub(crate) fn default_min_step() -> f64 {
    0.001
}
#[cfg(feature = "serde")]
pub(crate) fn default_max_step() -> f64 {
    1.0
}
#[cfg(feature = "serde")]
fn default_rel_tol() -> f64 {
    1e-12
}

fn in_range(
    field: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    rule: &'static str,
) -> Result<(), DepthError> {
    if value >= lo && value <= hi {
        Ok(())
    } else {
        Err(DepthError::BadParameter { field, rule, value })
    }
}

impl Method {
    /// The default transmittance tolerance of the bounded methods: 1/512, below half a
    /// step of 8-bit output.
    pub const DEFAULT_EPSILON: f64 = 1.0 / 512.0;

    /// The least tolerance the bounded methods accept (and so the finest certificate a
    /// caller that tightens ε, per channel or per node, can ask for).
    pub const MIN_EPSILON: f64 = 1e-9;

    /// The chapter's march with its defaults k = 35, min_step = 0.001, max_step = 1.
    pub const CHAPTER_MARCH: Method = Method::March {
        k: 35.0,
        min_step: 0.001,
        max_step: 1.0,
    };

    /// The method's name as written in its `"kind"` field.
    pub fn name(&self) -> &'static str {
        match self {
            Self::ClosedForm => "closed_form",
            Self::Bounded { .. } => "bounded",
            Self::BoundedChapter { .. } => "bounded_chapter",
            Self::March { .. } => "march",
            Self::Fixed { .. } => "fixed",
            Self::Reference { .. } => "reference",
        }
    }

    /// Checks the method's parameters.
    ///
    /// # Errors
    /// [`DepthError::BadParameter`] naming the parameter out of range.
    pub fn validate(&self) -> Result<(), DepthError> {
        match *self {
            Self::ClosedForm => Ok(()),
            Self::Bounded { epsilon } | Self::BoundedChapter { epsilon } => in_range(
                "epsilon",
                epsilon,
                Self::MIN_EPSILON,
                0.5,
                "must be in [1e-9, 0.5]",
            ),
            Self::March {
                k,
                min_step,
                max_step,
            } => {
                in_range("k", k, 0.0, f64::MAX, "must be finite and ≥ 0")?;
                in_range(
                    "min_step",
                    min_step,
                    f64::MIN_POSITIVE,
                    f64::MAX,
                    "must be finite and > 0",
                )?;
                in_range(
                    "max_step",
                    max_step,
                    min_step,
                    f64::MAX,
                    "must be finite and ≥ min_step",
                )
            }
            Self::Fixed { steps } => {
                in_range("steps", steps as f64, 1.0, 1e9, "must be in [1, 10⁹]")
            }
            Self::Reference { rel_tol } => {
                in_range("rel_tol", rel_tol, 1e-15, 0.1, "must be in [1e-15, 0.1]")
            }
        }
    }
}

/// An optical depth and what it cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// τ ≥ 0 (+∞ for an infinitely deep path).
    pub tau: f64,
    /// Density evaluations spent (0 for closed forms). For a sum, an evaluation of one
    /// layer at one point counts as one.
    pub evaluations: u64,
}

impl DensityModel {
    /// τ from t = 0 to `t_end` (`f64::INFINITY`: unbounded) by `method`.
    ///
    /// # Errors
    /// [`DepthError::BadParameter`] for the method's parameters out of range or a `t_end`
    /// that is NaN or < 0; [`DepthError::NoClosedForm`] where the method cannot serve this
    /// model; [`DepthError::TooManyLayers`] for a sum beyond [`MAX_LAYERS`](super::MAX_LAYERS)
    /// leaf layers (the numerical methods); [`DepthError::EpsilonNotMet`] where a bounded
    /// method could not certify its ε within the evaluation budget.
    pub fn optical_depth(
        &self,
        ray: &Ray,
        t_end: f64,
        method: &Method,
    ) -> Result<Estimate, DepthError> {
        self.optical_depth_within(ray, t_end, method, u64::MAX)
    }

    /// As [`DensityModel::optical_depth`], with at most `max_evaluations` spent by
    /// `bounded` (which then fails with [`DepthError::EpsilonNotMet`]; its first
    /// [`REGIONS`](super::bounded::REGIONS) bisections and its first streaming pass, 65
    /// evaluations per piece, are always spent) and `reference`
    /// (which then accepts its intervals as they stand), each also capped at its own
    /// `MAX_EVALUATIONS`. The other methods are bounded by their own parameters and ignore
    /// it.
    ///
    /// # Errors
    /// As [`DensityModel::optical_depth`].
    pub fn optical_depth_within(
        &self,
        ray: &Ray,
        t_end: f64,
        method: &Method,
        max_evaluations: u64,
    ) -> Result<Estimate, DepthError> {
        // Each integrator checks its parameters and `t_end` itself (`checked`).
        match *method {
            Method::ClosedForm => Ok(Estimate {
                tau: self.closed_form_optical_depth(ray, t_end)?,
                evaluations: 0,
            }),
            Method::Bounded { epsilon } => super::bounded::optical_depth_within(
                self,
                ray,
                t_end,
                epsilon,
                max_evaluations.min(super::bounded::MAX_EVALUATIONS),
            ),
            Method::BoundedChapter { epsilon } => {
                super::chapter::optical_depth(self, ray, t_end, epsilon)
            }
            Method::March {
                k,
                min_step,
                max_step,
            } => super::march::march(self, ray, t_end, k, min_step, max_step),
            Method::Fixed { steps } => super::march::fixed(self, ray, t_end, steps),
            Method::Reference { rel_tol } => super::reference::optical_depth_within(
                self,
                ray,
                t_end,
                rel_tol,
                max_evaluations.min(super::reference::MAX_EVALUATIONS),
            ),
        }
    }
}

/// The checks every entry point makes before integrating: `method`'s parameters
/// ([`Method::validate`]) and `t_end` ≥ 0 or +∞ (not NaN).
pub(crate) fn checked(t_end: f64, method: &Method) -> Result<(), DepthError> {
    method.validate()?;
    if !(t_end >= 0.0) {
        return Err(DepthError::BadParameter {
            field: "t_end",
            rule: "must be ≥ 0",
            value: t_end,
        });
    }
    Ok(())
}

#[cfg(all(test, feature = "serde"))]
mod serde_tests {
    use super::Method;

    fn read(json: &str) -> Result<Method, String> {
        serde_json::from_str(json).map_err(|e| e.to_string())
    }

    /// Every method's table refuses a key it does not take; `closed_form`, a unit
    /// variant, used to take any (serde does not apply `deny_unknown_fields` to it).
    /// Checked against the struct variants' own refusals, which serde's derive makes.
    #[test]
    fn every_method_refuses_keys_it_does_not_take_closed_form_included() {
        assert_eq!(read(r#"{"kind":"closed_form"}"#), Ok(Method::ClosedForm));
        for json in [
            r#"{"kind":"closed_form","epsilon":0.01}"#,
            r#"{"kind":"closed_form","banana":[1,"x"]}"#,
            r#"{"kind":"bounded","k":35}"#,
            r#"{"kind":"fixed","steps":4,"epsilon":0.01}"#,
        ] {
            let e = read(json).unwrap_err();
            assert!(e.contains("unknown field"), "{json}: {e}");
        }
        // And the round trip of the unit variant holds.
        let written = serde_json::to_string(&Method::ClosedForm).unwrap();
        assert_eq!(read(&written), Ok(Method::ClosedForm));
    }
}
