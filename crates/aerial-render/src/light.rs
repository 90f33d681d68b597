//! Lights. Only distant (directional) lights: the sun of the chapter's landscapes.

use crate::Rgb;
use aerial::DVec3;

/// A light infinitely far away in `direction` (unit, pointing *toward* the light),
/// delivering irradiance `color · intensity` on a surface facing it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DistantLight {
    direction: DVec3,
    radiance: Rgb,
}

impl DistantLight {
    /// A light toward `direction` (normalised here; `None` when zero or not finite).
    pub fn new(direction: DVec3, color: Rgb, intensity: f64) -> Option<Self> {
        let direction = crate::normalized(direction)?;
        Some(Self {
            direction,
            radiance: color * intensity,
        })
    }

    /// Unit vector toward the light.
    pub fn direction(&self) -> DVec3 {
        self.direction
    }

    /// `color · intensity`.
    pub fn radiance(&self) -> Rgb {
        self.radiance
    }
}
