use super::{Density, DensityModel, ModelError, Rule};
use glam::DVec3;

/// The sum of several density models (e.g. Rayleigh + Mie layers): σ = Σ σᵢ.
#[derive(Clone, Debug, PartialEq)]
pub struct Sum {
    layers: Vec<DensityModel>,
}

impl Sum {
    /// The sum of `layers` (already validated models). Any number of layers has a closed
    /// form where each does; the numerical methods (`bounded`, `bounded_chapter`,
    /// `reference`) take at most [`MAX_LAYERS`](crate::depth::MAX_LAYERS) leaves (nested
    /// sums flattened) and return [`DepthError::TooManyLayers`](crate::depth::DepthError::TooManyLayers) beyond.
    ///
    /// # Errors
    /// `layers` is empty.
    pub fn new(layers: Vec<DensityModel>) -> Result<Self, ModelError> {
        if layers.is_empty() {
            return Err(ModelError::new(
                "sum",
                "layers",
                Rule::TooFew { len: 0, min: 1 },
            ));
        }
        Ok(Self { layers })
    }

    /// The layers, in the order given.
    pub fn layers(&self) -> &[DensityModel] {
        &self.layers
    }
}

impl Density for Sum {
    fn density(&self, point: DVec3) -> f64 {
        self.layers.iter().map(|m| m.density(point)).sum()
    }
}
