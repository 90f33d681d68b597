use super::{Density, ModelError, check};
use glam::DVec3;

/// Homogeneous fog: σ = A everywhere (per unit length).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Homogeneous {
    density: f64,
}

impl Homogeneous {
    /// σ = `density` (A ≥ 0, per unit length).
    ///
    /// # Errors
    /// `density` not finite or negative.
    pub fn new(density: f64) -> Result<Self, ModelError> {
        Ok(Self {
            density: check::non_negative("homogeneous", "density", density)?,
        })
    }

    /// A, the constant density.
    pub fn density_value(&self) -> f64 {
        self.density
    }
}

impl Density for Homogeneous {
    #[inline]
    fn density(&self, _point: DVec3) -> f64 {
        self.density
    }
}
