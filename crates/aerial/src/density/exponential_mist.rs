use super::{Density, ModelError, Rule, check};
use crate::ray::{UnitVectorError, as_unit};
use crate::special::mul_exp;
use glam::DVec3;

/// Exponential mist over a plane: σ = A·e^(−B·h), h = up·x − base the altitude above the
/// base plane along the unit `up` vector.
///
/// A (`density`) is σ at the base plane, per unit length; B (`falloff`) is per unit length,
/// so 1/B is the scale height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExponentialMist {
    density: f64,
    falloff: f64,
    up: DVec3,
    base: f64,
}

const NAME: &str = "exponential_mist";

impl ExponentialMist {
    /// Mist σ = `density`·e^(−`falloff`·z) over the plane z = 0.
    ///
    /// # Errors
    /// `density` not finite or < 0; `falloff` not finite or ≤ 0.
    pub fn new(density: f64, falloff: f64) -> Result<Self, ModelError> {
        Self::with_plane(density, falloff, DVec3::Z, 0.0)
    }

    /// Mist over the plane `up·x = base`; `up` is normalised here (kept as given when it
    /// is unit to rounding, so that a model rebuilt from its own [`up`](Self::up) is equal).
    ///
    /// # Errors
    /// As [`new`](Self::new), and `up` zero or not finite, `base` not finite.
    pub fn with_plane(
        density: f64,
        falloff: f64,
        up: DVec3,
        base: f64,
    ) -> Result<Self, ModelError> {
        let density = check::non_negative(NAME, "density", density)?;
        let falloff = check::positive(NAME, "falloff", falloff)?;
        let up = as_unit(check::finite_point(NAME, "up", up)?).map_err(|e| match e {
            UnitVectorError::Zero | UnitVectorError::NonFinite => {
                ModelError::new(NAME, "up", Rule::ZeroVector)
            }
        })?;
        let base = check::finite(NAME, "base", base)?;
        Ok(Self {
            density,
            falloff,
            up,
            base,
        })
    }

    /// A: σ at the base plane.
    pub fn density_value(&self) -> f64 {
        self.density
    }
    /// B: the falloff with altitude, per unit length.
    pub fn falloff(&self) -> f64 {
        self.falloff
    }
    /// The unit up vector.
    pub fn up(&self) -> DVec3 {
        self.up
    }
    /// The base plane's offset along `up`.
    pub fn base(&self) -> f64 {
        self.base
    }
    /// Altitude h = up·x − base of a point.
    #[inline]
    pub fn altitude(&self, point: DVec3) -> f64 {
        self.up.dot(point) - self.base
    }
}

impl Density for ExponentialMist {
    #[inline]
    fn density(&self, point: DVec3) -> f64 {
        if self.density == 0.0 {
            // 0 even for a NaN point, as before `mul_exp` (which gives 0 for a = 0 and a
            // finite exponent, and NaN for a NaN one).
            return 0.0;
        }
        // A·e^(−B·h) by `mul_exp`: not ∞ for a tiny A far below the base (A = 10⁻³¹⁰,
        // h = −714: σ ≈ 1.2), nor 0 for a huge A far above it; `A * exp` to the bit
        // wherever e^(−B·h) is a normal number.
        mul_exp(self.density, -self.falloff * self.altitude(point))
    }
}
