//! Shadowed single scattering: the chapter's ray-marched volume shader (Figure 18.6), as
//! corrected in DESIGN.md.
//!
//! Along the view ray, with the light I_c(p) reaching each sample p (per colour channel c:
//! the caller's Σ over lights of colour·intensity·visibility·e^(−k_c·τ_light(p)), see
//! [`light_extinction`]), each step of length h between samples i − 1 and i adds
//!
//! - τ_i = h·(σ_i + σ_(i−1))/2,
//! - Ī_c = (I_c,i·σ_i + I_c,(i−1)·σ_(i−1))/(σ_i + σ_(i−1)) (the σ-weighted light),
//! - dO_c = 1 − e^(−k_c·τ_i), dC_c = Ī_c·dO_c,
//!
//! accumulated front to back, C += (1 − O)·dC, O += (1 − O)·dO. The pixel is
//! exposure·C + (1 − O)·surface. No phase function. Steps follow the chapter's rule
//! h = clamp(1/(k·σ + 0.001), min_step, max_step), the last cut to land on the end; the
//! march stops early once every channel's opacity exceeds 1 − 10⁻⁹.

use super::Rgb;
use crate::Ray;
use crate::density::{Density, DensityModel};
use crate::depth::{DepthError, Method, Support, support};
use glam::DVec3;

/// The chapter's single-scattering march. With the `serde` feature every field is
/// optional (defaults as in [`Default`]) and unknown fields are rejected.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct SingleScattering {
    /// Per-channel extinction ratios k_c (the chapter's (1, 2.25, 21)).
    pub extinction: Rgb,
    /// Scale of the in-scattered light in the pixel.
    pub exposure: f64,
    /// Step control k: h = 1/(k·σ + 0.001).
    pub k: f64,
    /// Smallest step, scene units.
    pub min_step: f64,
    /// Largest step, scene units (small enough not to step over shadows).
    pub max_step: f64,
}

impl Default for SingleScattering {
    /// The chapter's values in its units (planet radius 1): k_c = (1, 2.25, 21), exposure 1,
    /// k = 35, steps in [0.001, 1].
    fn default() -> Self {
        Self {
            extinction: Rgb::new(1.0, 2.25, 21.0),
            exposure: 1.0,
            k: 35.0,
            min_step: 0.001,
            max_step: 1.0,
        }
    }
}

/// What the air along a view ray adds and leaves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inscatter {
    /// exposure·C: light scattered toward the eye.
    pub color: Rgb,
    /// 1 − O per channel: the fraction of the surface (or background) colour that gets through.
    pub transmittance: Rgb,
    /// Density evaluations spent (one per sample; the caller's light evaluations not counted).
    pub evaluations: u64,
}

impl Inscatter {
    /// The pixel: exposure·C + (1 − O)·`surface`.
    pub fn composite(&self, surface: Rgb) -> Rgb {
        self.color + self.transmittance * surface
    }
}

/// Samples a march may take before it reports failure.
pub const MAX_STEPS: u64 = 10_000_000;
const OPAQUE: f64 = 1.0 - 1e-9;

impl SingleScattering {
    /// Checks the parameters: extinction finite and ≥ 0, exposure finite and ≥ 0, and the
    /// step rule as for [`Method::March`].
    ///
    /// # Errors
    /// [`DepthError::BadParameter`] naming the parameter.
    pub fn validate(&self) -> Result<(), DepthError> {
        if !self.extinction.is_finite() || self.extinction.min_element() < 0.0 {
            return Err(DepthError::BadParameter {
                field: "extinction",
                rule: "must be finite and ≥ 0 in every channel",
                value: self.extinction.min_element(),
            });
        }
        if !(self.exposure >= 0.0 && self.exposure.is_finite()) {
            return Err(DepthError::BadParameter {
                field: "exposure",
                rule: "must be finite and ≥ 0",
                value: self.exposure,
            });
        }
        Method::March {
            k: self.k,
            min_step: self.min_step,
            max_step: self.max_step,
        }
        .validate()
    }

    /// Marches `ray` over [0, `t_end`] (`f64::INFINITY`: until the air ends or is opaque)
    /// through `model`, with `light(p)` the per-channel light reaching p.
    ///
    /// # Errors
    /// [`DepthError::BadParameter`] for a step rule that is not finite and positive or a
    /// march that would exceed [`MAX_STEPS`].
    pub fn march(
        &self,
        model: &DensityModel,
        ray: &Ray,
        t_end: f64,
        mut light: impl FnMut(DVec3) -> Rgb,
    ) -> Result<Inscatter, DepthError> {
        self.validate()?;
        let clear = Inscatter {
            color: Rgb::ZERO,
            transmittance: Rgb::ONE,
            evaluations: 0,
        };
        let (t_in, t_out) = match support(model, ray, t_end) {
            Support::Empty => return Ok(clear),
            Support::Interval(a, b) => (a, b),
            // Dense without end: march until opaque.
            Support::Infinite => (0.0, t_end),
        };
        let mut t = t_in;
        let mut sigma = model.density(ray.at(t));
        let mut lit = light(ray.at(t));
        let (mut color, mut opacity) = (Rgb::ZERO, Rgb::ZERO);
        let mut evaluations = 1u64;
        while t < t_out && opacity.min_element() < OPAQUE {
            let step = (1.0 / (self.k * sigma + 0.001)).clamp(self.min_step, self.max_step);
            let t_next = if step >= t_out - t { t_out } else { t + step };
            if !(t_next > t) {
                break;
            }
            let p = ray.at(t_next);
            let (sigma_next, lit_next) = (model.density(p), light(p));
            evaluations += 1;
            if evaluations > MAX_STEPS {
                return Err(DepthError::BadParameter {
                    field: "min_step",
                    rule: "must let the march finish within 10⁷ steps",
                    value: self.min_step,
                });
            }
            let sum = sigma + sigma_next;
            if sum > 0.0 {
                let tau = 0.5 * (t_next - t) * sum;
                let mean_light = (lit_next * sigma_next + lit * sigma) / sum;
                let d_opacity = Rgb::ONE - (-self.extinction * tau).exp();
                color += (Rgb::ONE - opacity) * mean_light * d_opacity;
                opacity += (Rgb::ONE - opacity) * d_opacity;
            }
            (t, sigma, lit) = (t_next, sigma_next, lit_next);
        }
        Ok(Inscatter {
            color: self.exposure * color,
            transmittance: Rgb::ONE - opacity,
            evaluations,
        })
    }
}

/// e^(−k_c·τ_light) per channel for the light reaching `point` from direction
/// `to_light` (a unit vector toward the light) through `model`, τ_light integrated to
/// infinity by `method` (closed form where the model has one, bounded otherwise).
///
/// # Errors
/// As [`DensityModel::optical_depth`]; a zero or non-finite `to_light`.
pub fn light_extinction(
    model: &DensityModel,
    point: DVec3,
    to_light: DVec3,
    extinction: Rgb,
    method: &Method,
) -> Result<Rgb, DepthError> {
    let ray = Ray::new(point, to_light).map_err(|_| DepthError::BadParameter {
        field: "to_light",
        rule: "must be a finite non-zero vector",
        value: to_light.length(),
    })?;
    let tau = model.optical_depth(&ray, f64::INFINITY, method)?.tau;
    Ok((-extinction * tau).exp())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::{ExponentialMist, Homogeneous};

    /// A horizontal view at altitude h through σ = A·e^(−B·z) with the light straight up:
    /// σ₀ = A·e^(−B·h) is constant along the view, τ_light = σ₀/B, so in closed form
    /// I_c = e^(−k_c·σ₀/B), O_c = 1 − e^(−k_c·σ₀·L) and C_c = I_c·O_c.
    #[test]
    fn matches_the_closed_form_of_a_level_view_under_an_overhead_light() {
        let (a, b, h, length) = (0.3, 0.8, 1.5, 40.0);
        let model: DensityModel = ExponentialMist::new(a, b).unwrap().into();
        let shader = SingleScattering {
            max_step: 0.37,
            ..SingleScattering::default()
        };
        let ray = Ray::new(DVec3::new(0.0, 0.0, h), DVec3::X).unwrap();
        let k = shader.extinction;
        let light =
            |p: DVec3| light_extinction(&model, p, DVec3::Z, k, &Method::ClosedForm).unwrap();
        let got = shader.march(&model, &ray, length, light).unwrap();
        let sigma0 = a * (-b * h).exp();
        let lit = (-k * sigma0 / b).exp();
        let opacity = Rgb::ONE - (-k * sigma0 * length).exp();
        let want_color = lit * opacity;
        assert!(
            (got.color - want_color).abs().max_element() < 1e-13,
            "{} vs {want_color}",
            got.color
        );
        assert!(
            (got.transmittance - (Rgb::ONE - opacity))
                .abs()
                .max_element()
                < 1e-13
        );
    }

    #[test]
    fn a_fully_shadowed_column_adds_nothing_but_extinction() {
        let model: DensityModel = Homogeneous::new(0.05).unwrap().into();
        let ray = Ray::new(DVec3::ZERO, DVec3::X).unwrap();
        let shader = SingleScattering::default();
        let got = shader.march(&model, &ray, 10.0, |_| Rgb::ZERO).unwrap();
        assert_eq!(got.color, Rgb::ZERO);
        // Beer's law per channel, independent of the march's steps for constant σ.
        let want = (-shader.extinction * 0.5).exp();
        assert!((got.transmittance - want).abs().max_element() < 1e-14);
    }

    #[test]
    fn zero_density_adds_nothing() {
        let model: DensityModel = Homogeneous::new(0.0).unwrap().into();
        let ray = Ray::new(DVec3::ZERO, DVec3::X).unwrap();
        let got = SingleScattering::default()
            .march(&model, &ray, f64::INFINITY, |_| Rgb::ONE)
            .unwrap();
        assert_eq!((got.color, got.transmittance), (Rgb::ZERO, Rgb::ONE));
    }

    #[test]
    fn an_endless_dense_ray_stops_once_opaque() {
        let model: DensityModel = Homogeneous::new(1.0).unwrap().into();
        let ray = Ray::new(DVec3::ZERO, DVec3::X).unwrap();
        let got = SingleScattering::default()
            .march(&model, &ray, f64::INFINITY, |_| Rgb::ONE)
            .unwrap();
        assert!(got.transmittance.max_element() < 1e-8);
        // With I = 1 everywhere, C = O: all extinguished light is replaced by the light.
        assert!((got.color - Rgb::ONE).abs().max_element() < 1e-8);
    }
}
