//! The atmosphere on every camera ray: a density model, the integrator that turns it into
//! an optical depth, and the scattering model that turns the depth into colour.

use crate::Rgb;
use aerial::density::DensityModel;
use aerial::depth::{DepthError, Method};
use aerial::scatter::Haze;
use aerial::{DVec3, Ray};

/// One atmosphere of a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Atmosphere {
    /// Where the air is.
    pub model: DensityModel,
    /// How τ is integrated.
    pub method: Method,
    /// What τ does to colour.
    pub haze: Haze,
}

impl Atmosphere {
    /// An atmosphere, checked by integrating one probe ray so that a method that cannot
    /// serve the model (or is not available yet) is reported before rendering starts.
    ///
    /// # Errors
    /// The method's parameters are out of range, or it cannot serve this model.
    pub fn new(model: DensityModel, method: Method, haze: Haze) -> Result<Self, DepthError> {
        method.validate()?;
        let probe = Ray::new(DVec3::ZERO, DVec3::new(0.0, 0.6, 0.8)).expect("unit probe");
        model.optical_depth(&probe, 1.0, &method)?;
        Ok(Self {
            model,
            method,
            haze,
        })
    }

    /// The optical depth from the ray's origin to `t_end` (`f64::INFINITY`: unbounded).
    ///
    /// # Errors
    /// As [`DensityModel::optical_depth`].
    #[inline]
    pub fn optical_depth(&self, ray: &Ray, t_end: f64) -> Result<f64, DepthError> {
        Ok(self.model.optical_depth(ray, t_end, &self.method)?.tau)
    }

    /// `color` seen through this atmosphere from the ray's origin to `t_end`.
    ///
    /// # Errors
    /// As [`DensityModel::optical_depth`].
    #[inline]
    pub fn composite(&self, ray: &Ray, t_end: f64, color: Rgb) -> Result<Rgb, DepthError> {
        Ok(self.haze.composite(color, self.optical_depth(ray, t_end)?))
    }
}

/// `color` seen through several atmospheres: each is applied in turn, the first listed
/// nearest the surface, C ← haze_i.composite(C, τ_i). The transmitted surface term is
/// exact whatever the order (the product of the e^(−k·τ_i)); only the mixing of the
/// atmospheres' colours depends on it.
///
/// # Errors
/// As [`DensityModel::optical_depth`].
pub fn composite_all(
    atmospheres: &[Atmosphere],
    ray: &Ray,
    t_end: f64,
    mut color: Rgb,
) -> Result<Rgb, DepthError> {
    for a in atmospheres {
        color = a.composite(ray, t_end, color)?;
    }
    Ok(color)
}
