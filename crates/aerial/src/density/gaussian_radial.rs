use super::{Density, ModelError, check};
use crate::special::mul_exp;
use glam::DVec3;

/// Radial Gaussian atmosphere: σ = A·e^(−B·r²), r = |x − c|.
///
/// A (`density`) is σ at the centre, per unit length; B (`falloff`) is per unit length
/// squared, so 1/√B is the length scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaussianRadial {
    density: f64,
    falloff: f64,
    center: DVec3,
    /// √B, taken once for the closed form.
    sqrt_falloff: f64,
    /// The closed form's A·√π/(2√B), taken once (the same expression, so the same bits).
    scale: f64,
}

const NAME: &str = "gaussian_radial";

impl GaussianRadial {
    /// σ = `density`·e^(−`falloff`·|x − `center`|²).
    ///
    /// # Errors
    /// `density` not finite or < 0; `falloff` not finite or ≤ 0; `center` not finite.
    pub fn new(density: f64, falloff: f64, center: DVec3) -> Result<Self, ModelError> {
        let density = check::non_negative(NAME, "density", density)?;
        let falloff = check::positive(NAME, "falloff", falloff)?;
        let sqrt_falloff = falloff.sqrt();
        Ok(Self {
            density,
            falloff,
            center: check::finite_point(NAME, "center", center)?,
            sqrt_falloff,
            scale: density * (0.5 * core::f64::consts::PI.sqrt()) / sqrt_falloff,
        })
    }

    /// A: σ at the centre.
    pub fn density_value(&self) -> f64 {
        self.density
    }
    /// B: the falloff, per unit length squared.
    pub fn falloff(&self) -> f64 {
        self.falloff
    }
    /// The centre c.
    pub fn center(&self) -> DVec3 {
        self.center
    }
    /// √B.
    #[inline]
    pub(crate) fn sqrt_falloff(&self) -> f64 {
        self.sqrt_falloff
    }
    /// A·√π/(2√B): the τ of a whole line through the centre is twice this.
    #[inline]
    pub(crate) fn scale(&self) -> f64 {
        self.scale
    }
    /// σ as a function of the distance `r` from the centre.
    #[inline]
    pub fn density_at_radius(&self, r: f64) -> f64 {
        mul_exp(self.density, -self.falloff * r * r)
    }
}

impl Density for GaussianRadial {
    #[inline]
    fn density(&self, point: DVec3) -> f64 {
        // A·e^(−B·r²) by `mul_exp`: not 0 for a huge A where e^(−B·r²) alone underflows;
        // `A * exp` to the bit wherever the exponential is a normal number.
        mul_exp(
            self.density,
            -self.falloff * (point - self.center).length_squared(),
        )
    }
}
