use super::{Density, ModelError, Rule, check};
use crate::special::mul_exp;
use glam::DVec3;

/// Radial exponential atmosphere: σ = A·e^(−B·(r − R)) for r = |x − c| ≤ `max_radius`,
/// 0 beyond (the chapter's `rbound`).
///
/// A (`density`) is σ at sea level r = R (`radius`), per unit length; B (`falloff`) is per
/// unit length. Its optical depth (the Chapman function) has no closed form.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExponentialRadial {
    density: f64,
    falloff: f64,
    radius: f64,
    max_radius: f64,
    center: DVec3,
}

const NAME: &str = "exponential_radial";

impl ExponentialRadial {
    /// The default outer radius R + 40/B, where σ has fallen to e^(−40) ≈ 4·10⁻¹⁸ of A.
    pub fn default_max_radius(radius: f64, falloff: f64) -> f64 {
        radius + 40.0 / falloff
    }

    /// σ = `density`·e^(−`falloff`·(r − `radius`)) for r ≤ `max_radius`.
    ///
    /// # Errors
    /// A parameter not finite; `density` < 0; `falloff` ≤ 0; `radius` < 0;
    /// `max_radius` ≤ `radius`.
    pub fn new(
        density: f64,
        falloff: f64,
        radius: f64,
        max_radius: f64,
        center: DVec3,
    ) -> Result<Self, ModelError> {
        let density = check::non_negative(NAME, "density", density)?;
        let falloff = check::positive(NAME, "falloff", falloff)?;
        let radius = check::non_negative(NAME, "radius", radius)?;
        let max_radius = check::finite(NAME, "max_radius", max_radius)?;
        if !(max_radius > radius) {
            return Err(ModelError::new(
                NAME,
                "max_radius",
                Rule::NotAbove {
                    value: max_radius,
                    other: "radius",
                    bound: radius,
                },
            ));
        }
        let center = check::finite_point(NAME, "center", center)?;
        Ok(Self {
            density,
            falloff,
            radius,
            max_radius,
            center,
        })
    }

    /// A: σ at r = R.
    pub fn density_value(&self) -> f64 {
        self.density
    }
    /// B: the falloff, per unit length.
    pub fn falloff(&self) -> f64 {
        self.falloff
    }
    /// R: sea-level radius.
    pub fn radius(&self) -> f64 {
        self.radius
    }
    /// Outer radius beyond which σ = 0.
    pub fn max_radius(&self) -> f64 {
        self.max_radius
    }
    /// The centre c.
    pub fn center(&self) -> DVec3 {
        self.center
    }
    /// σ as a function of the distance `r` from the centre.
    #[inline]
    pub fn density_at_radius(&self, r: f64) -> f64 {
        // (An empty layer is 0 even where e^(B·R) overflows toward the centre: not 0·∞.)
        // A·e^(−B·(r − R)) by `mul_exp`: finite where the product is (a tiny A deep below
        // sea level, a huge A far above it), `A * exp` to the bit wherever the exponential
        // is a normal number.
        if r <= self.max_radius && self.density > 0.0 {
            mul_exp(self.density, -self.falloff * (r - self.radius))
        } else {
            0.0
        }
    }
}

impl Density for ExponentialRadial {
    #[inline]
    fn density(&self, point: DVec3) -> f64 {
        self.density_at_radius((point - self.center).length())
    }
}
