//! The atmosphere on every camera ray: a density model, the integrator that turns it into
//! an optical depth, and the scattering model that turns the depth into colour.

use crate::Rgb;
use aerial::density::DensityModel;
use aerial::depth::{DepthError, Method};
use aerial::scatter::{Haze, SingleScattering, Sky, light_extinction};
use aerial::{DVec3, Ray};

/// One atmosphere of a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Atmosphere {
    /// Where the air is.
    pub model: DensityModel,
    /// How τ is integrated.
    pub method: Method,
    /// What τ does to colour (when `single` is `None`).
    pub haze: Haze,
    /// Shadowed single scattering instead of the haze: the air is lit by the scene's
    /// lights, extinguished on their way and cut off where objects shadow it.
    pub single: Option<SingleScattering>,
    /// The physical sky instead of both: Rayleigh + Mie single scattering of the lights
    /// with ozone absorption, the sun's disc on rays that reach space.
    pub physical: Option<Sky>,
    /// For a radial Gaussian: its centre and the squared distance beyond which a ray's
    /// closest approach makes τ < [`NEGLIGIBLE_TAU`], so the ray can skip it.
    reach: Option<(DVec3, f64)>,
}

/// Optical depths below this are skipped by the radial-Gaussian cull (k·τ is then far
/// below f32 resolution of any colour for every sensible extinction ratio k).
pub const NEGLIGIBLE_TAU: f64 = 1e-12;

/// τ of a whole line through σ = A·e^(−B·r²) passing at distance r_c from the centre is
/// A·√(π/B)·e^(−B·r_c²); the squared r_c beyond which that is below [`NEGLIGIBLE_TAU`].
fn gaussian_reach(model: &DensityModel) -> Option<(DVec3, f64)> {
    let DensityModel::GaussianRadial(g) = model else {
        return None;
    };
    let (a, b) = (g.density_value(), g.falloff());
    let total = a * (std::f64::consts::PI / b).sqrt();
    let r2 = if total > NEGLIGIBLE_TAU {
        (total / NEGLIGIBLE_TAU).ln() / b
    } else {
        0.0
    };
    r2.is_finite().then_some((g.center(), r2))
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
        let reach = gaussian_reach(&model);
        Ok(Self {
            model,
            method,
            haze,
            single: None,
            physical: None,
            reach,
        })
    }

    /// The physical sky: its own species and integrators (`model` is its Rayleigh layer
    /// only for [`Atmosphere::optical_depth`]'s sake, integrated by `bounded`).
    pub fn physical(sky: Sky) -> Self {
        Self {
            model: sky.rayleigh_density().clone(),
            method: Method::Bounded {
                epsilon: 1.0 / 512.0,
            },
            haze: Haze::default(),
            single: None,
            physical: Some(sky),
            reach: None,
        }
    }

    /// The same atmosphere lit by shadowed single scattering (`shader`) instead of the
    /// haze; τ toward the lights is integrated by this atmosphere's method.
    ///
    /// # Errors
    /// The shader's parameters are out of range.
    pub fn with_single_scattering(mut self, shader: SingleScattering) -> Result<Self, DepthError> {
        shader.validate()?;
        self.single = Some(shader);
        Ok(self)
    }

    /// The optical depth from the ray's origin to `t_end` (`f64::INFINITY`: unbounded).
    ///
    /// # Errors
    /// As [`DensityModel::optical_depth`].
    #[inline]
    pub fn optical_depth(&self, ray: &Ray, t_end: f64) -> Result<f64, DepthError> {
        Ok(self.model.optical_depth(ray, t_end, &self.method)?.tau)
    }

    /// `color` seen through this atmosphere from the ray's origin to `t_end`. `lights`
    /// calls its visitor with (unit direction toward, radiance) of every light not blocked
    /// by an object from a point; only single scattering uses it.
    ///
    /// # Errors
    /// As [`DensityModel::optical_depth`].
    #[inline]
    pub fn composite(
        &self,
        ray: &Ray,
        t_end: f64,
        color: Rgb,
        lights: &Lights<'_>,
    ) -> Result<Rgb, DepthError> {
        if let Some((center, r2)) = self.reach {
            let v = ray.origin() - center;
            let closest = v - ray.direction().dot(v) * ray.direction();
            if closest.length_squared() > r2 {
                return Ok(color);
            }
        }
        if let Some(sky) = &self.physical {
            let mut surface = color;
            if t_end == f64::INFINITY {
                lights(ray.origin(), &mut |toward, radiance| {
                    surface += sky.sun_disc(ray.direction(), toward, radiance);
                });
            }
            let inscatter = sky.march(ray, t_end, |p, visit| lights(p, visit))?;
            return Ok(inscatter.composite(surface));
        }
        let Some(shader) = &self.single else {
            return Ok(self.haze.composite(color, self.optical_depth(ray, t_end)?));
        };
        let mut failure = None;
        let inscatter = shader.march(&self.model, ray, t_end, |p| {
            let mut light = Rgb::ZERO;
            lights(p, &mut |toward, radiance| match light_extinction(
                &self.model,
                p,
                toward,
                shader.extinction,
                &self.method,
            ) {
                Ok(t) => light += radiance * t,
                Err(e) => failure = Some(e),
            });
            light
        })?;
        match failure {
            Some(e) => Err(e),
            None => Ok(inscatter.composite(color)),
        }
    }
}

/// The scene's lights as seen from a point: calls the visitor with (unit direction toward
/// the light, radiance) for each light that no object blocks.
pub type Lights<'a> = dyn Fn(DVec3, &mut dyn FnMut(DVec3, Rgb)) + 'a;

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
    lights: &Lights<'_>,
) -> Result<Rgb, DepthError> {
    for a in atmospheres {
        color = a.composite(ray, t_end, color, lights)?;
    }
    Ok(color)
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerial::density::GaussianRadial;

    #[test]
    fn the_gaussian_cull_only_skips_negligible_depths() {
        let model =
            DensityModel::from(GaussianRadial::new(1.0, 25.0, DVec3::new(0.0, 0.0, 5.0)).unwrap());
        let a = Atmosphere::new(model, Method::ClosedForm, Haze::default()).unwrap();
        let (_, r2) = a.reach.unwrap();
        for r in [
            0.0,
            0.5,
            0.9 * r2.sqrt(),
            0.999 * r2.sqrt(),
            1.001 * r2.sqrt(),
            2.0 * r2.sqrt(),
        ] {
            let ray = Ray::new(DVec3::new(r, -10.0, 5.0), DVec3::Y).unwrap();
            let tau = a.optical_depth(&ray, f64::INFINITY).unwrap();
            let culled = a
                .composite(&ray, f64::INFINITY, Rgb::ZERO, &|_, _| {})
                .unwrap()
                == Rgb::ZERO;
            if r * r > r2 {
                assert!(culled && tau < NEGLIGIBLE_TAU, "r = {r}: τ = {tau}");
            } else if tau > 1e-300 {
                assert!(!culled, "r = {r}: τ = {tau}");
            }
        }
    }
}
