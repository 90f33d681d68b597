use super::{Rgb, transmittance};

/// The chapter's "minimal Rayleigh" haze: τ_c = k_c·τ per channel c, and
/// C = T_c·C_surface + (1 − T_c)·C_atmosphere with T_c = e^(−τ_c).
///
/// With the defaults — atmosphere colour (1.0, 0.65, 0.5), extinction ratios
/// k = (3.0, 7.5, 60.0) — black turns blue with distance and white turns orange.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "HazeSpec", into = "HazeSpec"))]
pub struct Haze {
    color: Rgb,
    extinction: Rgb,
}

/// A [`Haze`] parameter that is not allowed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("haze `{field}` must be finite and ≥ 0 in every channel, got {value:?}")]
pub struct HazeError {
    /// `color` or `extinction`.
    pub field: &'static str,
    /// The value given.
    pub value: [f64; 3],
}

impl Default for Haze {
    fn default() -> Self {
        Self {
            color: Rgb::new(1.0, 0.65, 0.5),
            extinction: Rgb::new(3.0, 7.5, 60.0),
        }
    }
}

impl Haze {
    /// A haze of atmosphere colour `color` with per-channel extinction ratios `extinction`.
    ///
    /// # Errors
    /// A component not finite or negative.
    pub fn new(color: Rgb, extinction: Rgb) -> Result<Self, HazeError> {
        for (field, value) in [("color", color), ("extinction", extinction)] {
            if !value.is_finite() || value.min_element() < 0.0 {
                return Err(HazeError {
                    field,
                    value: value.to_array(),
                });
            }
        }
        Ok(Self { color, extinction })
    }

    /// The atmosphere colour that replaces extinguished light.
    pub fn color(&self) -> Rgb {
        self.color
    }

    /// The per-channel extinction ratios k_c.
    pub fn extinction(&self) -> Rgb {
        self.extinction
    }

    /// Per-channel transmittance T_c = e^(−k_c·τ) of a path of optical depth `tau` ≥ 0
    /// (0·∞ is taken as 0: a channel with k_c = 0 is not extinguished).
    pub fn transmittance(&self, tau: f64) -> Rgb {
        let channel = |k: f64| {
            if k == 0.0 {
                1.0
            } else {
                transmittance(k * tau)
            }
        };
        Rgb::new(
            channel(self.extinction.x),
            channel(self.extinction.y),
            channel(self.extinction.z),
        )
    }

    /// The colour seen through a path of optical depth `tau` in front of `surface`.
    pub fn composite(&self, surface: Rgb, tau: f64) -> Rgb {
        let t = self.transmittance(tau);
        t * surface + (Rgb::ONE - t) * self.color
    }
}

#[cfg(feature = "serde")]
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct HazeSpec {
    #[serde(default = "default_color")]
    color: [f64; 3],
    #[serde(default = "default_extinction")]
    extinction: [f64; 3],
}

#[cfg(feature = "serde")]
fn default_color() -> [f64; 3] {
    Haze::default().color.to_array()
}

#[cfg(feature = "serde")]
fn default_extinction() -> [f64; 3] {
    Haze::default().extinction.to_array()
}

#[cfg(feature = "serde")]
impl TryFrom<HazeSpec> for Haze {
    type Error = HazeError;
    fn try_from(s: HazeSpec) -> Result<Self, HazeError> {
        Haze::new(Rgb::from(s.color), Rgb::from(s.extinction))
    }
}

#[cfg(feature = "serde")]
impl From<Haze> for HazeSpec {
    fn from(h: Haze) -> Self {
        Self {
            color: h.color.to_array(),
            extinction: h.extinction.to_array(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn black_turns_blue_and_white_turns_orange_with_depth() {
        let haze = Haze::default();
        let black = haze.composite(Rgb::ZERO, 0.05);
        assert!(black.z > black.y && black.y > black.x, "{black}");
        let white = haze.composite(Rgb::ONE, 0.05);
        assert!(white.x > white.y && white.y > white.z, "{white}");
    }

    #[test]
    fn composite_is_the_per_channel_beer_blend() {
        // Direct evaluation of C = T·S + (1 − T)·A with T = e^(−kτ), channel by channel.
        let haze = Haze::new(Rgb::new(0.2, 0.4, 0.8), Rgb::new(1.0, 2.0, 0.0)).unwrap();
        let surface = Rgb::new(0.9, 0.1, 0.5);
        let got = haze.composite(surface, 0.3);
        let t = [(-0.3f64).exp(), (-0.6f64).exp(), 1.0];
        let want = [
            t[0] * 0.9 + (1.0 - t[0]) * 0.2,
            t[1] * 0.1 + (1.0 - t[1]) * 0.4,
            0.5,
        ];
        assert!((got - Rgb::from(want)).abs().max_element() < 1e-16, "{got}");
        assert_eq!(
            haze.composite(surface, f64::INFINITY),
            Rgb::new(0.2, 0.4, 0.5)
        );
        assert_eq!(haze.composite(surface, 0.0), surface);
    }

    #[test]
    fn rejects_negative_or_non_finite_parameters() {
        assert_eq!(
            Haze::new(Rgb::ONE, Rgb::new(1.0, -1.0, 0.0))
                .unwrap_err()
                .field,
            "extinction"
        );
        assert!(Haze::new(Rgb::splat(f64::NAN), Rgb::ONE).is_err());
    }
}
