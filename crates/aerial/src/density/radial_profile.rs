use super::{Density, ModelError, Rule, check};
use glam::DVec3;

/// A tabulated radial profile: σ(r), r = |x − c|, linear between samples
/// (`radii[i]`, `densities[i]`), equal to `densities[0]` below `radii[0]` and 0 beyond the
/// last radius. Radii strictly increase and densities never increase, so σ is
/// non-increasing in r.
#[derive(Clone, Debug, PartialEq)]
pub struct RadialProfile {
    center: DVec3,
    radii: Vec<f64>,
    densities: Vec<f64>,
}

const NAME: &str = "radial_profile";

impl RadialProfile {
    /// A profile around `center` from samples (`radii[i]`, `densities[i]`).
    ///
    /// # Errors
    /// Fewer than one sample; lengths differ; a value not finite; a radius < 0 or not
    /// greater than the one before; a density < 0 or greater than the one before; a
    /// radius in (0, 2⁻⁵¹¹ ≈ 1.49·10⁻¹⁵⁴), whose square underflows
    /// ([`Rule::SquareUnderflows`]).
    ///
    /// (Refused rather than computed in a coordinate scaled by the profile's size: every
    /// integrator — the bounded ones, the reference, the march — finds a ray's crossings
    /// of the sample spheres from squared radii, so a scaled coordinate would have to be
    /// carried through all of them and cost the common case; a profile 10⁻¹⁵⁴ across is a
    /// choice of unit, which the caller can change.)
    pub fn new(center: DVec3, radii: Vec<f64>, densities: Vec<f64>) -> Result<Self, ModelError> {
        let center = check::finite_point(NAME, "center", center)?;
        if radii.is_empty() {
            return Err(ModelError::new(
                NAME,
                "radii",
                Rule::TooFew { len: 0, min: 1 },
            ));
        }
        if densities.len() != radii.len() {
            return Err(ModelError::new(
                NAME,
                "densities",
                Rule::WrongLength {
                    len: densities.len(),
                    expected: radii.len(),
                    other: "radii",
                },
            ));
        }
        for (i, pair) in radii.iter().zip(&densities).enumerate() {
            let (r, s) = (*pair.0, *pair.1);
            check::non_negative(NAME, &format!("radii[{i}]"), r)?;
            check::square_normal(NAME, &format!("radii[{i}]"), r)?;
            check::non_negative(NAME, &format!("densities[{i}]"), s)?;
            if i > 0 {
                let (r_prev, s_prev) = (radii[i - 1], densities[i - 1]);
                if !(r > r_prev) {
                    return Err(ModelError::new(
                        NAME,
                        &format!("radii[{i}]"),
                        Rule::NotIncreasing {
                            value: r,
                            previous: r_prev,
                        },
                    ));
                }
                if s > s_prev {
                    return Err(ModelError::new(
                        NAME,
                        &format!("densities[{i}]"),
                        Rule::Increasing {
                            value: s,
                            previous: s_prev,
                        },
                    ));
                }
            }
        }
        Ok(Self {
            center,
            radii,
            densities: densities.into_iter().map(|s| s + 0.0).collect(),
        })
    }

    /// The centre c.
    pub fn center(&self) -> DVec3 {
        self.center
    }
    /// The sample radii, strictly increasing.
    pub fn radii(&self) -> &[f64] {
        &self.radii
    }
    /// The sample densities, non-increasing.
    pub fn densities(&self) -> &[f64] {
        &self.densities
    }
    /// The outer radius (the last sample's) beyond which σ = 0.
    pub fn max_radius(&self) -> f64 {
        *self.radii.last().expect("validated non-empty")
    }

    /// σ at distance `r` from the centre: linear interpolation between samples. NaN for a
    /// NaN `r` (as the other models give NaN, or 0, for a NaN point; never a panic).
    pub fn density_at_radius(&self, r: f64) -> f64 {
        let radii = &self.radii;
        if r.is_nan() {
            return f64::NAN;
        }
        if r <= radii[0] {
            return self.densities[0];
        }
        // First index with radii[i] ≥ r; r > radii[0] so i ≥ 1.
        let i = radii.partition_point(|&ri| ri < r);
        if i == radii.len() {
            return 0.0;
        }
        let (r0, r1) = (radii[i - 1], radii[i]);
        let (s0, s1) = (self.densities[i - 1], self.densities[i]);
        let f = (r - r0) / (r1 - r0);
        // Convex combination: stays within [s1, s0] without overshoot.
        (s0 + f * (s1 - s0)).clamp(s1, s0)
    }
}

impl Density for RadialProfile {
    #[inline]
    fn density(&self, point: DVec3) -> f64 {
        self.density_at_radius((point - self.center).length())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_linearly_and_is_zero_beyond_last_radius() {
        let p = RadialProfile::new(DVec3::ZERO, vec![1.0, 2.0, 4.0], vec![3.0, 1.0, 0.5]).unwrap();
        assert_eq!(p.density_at_radius(0.0), 3.0);
        assert_eq!(p.density_at_radius(1.5), 2.0);
        assert_eq!(p.density_at_radius(3.0), 0.75);
        assert_eq!(p.density_at_radius(4.0), 0.5);
        assert_eq!(p.density_at_radius(4.000001), 0.0);
    }

    /// A NaN radius or point gives NaN; it indexed `radii[-1]` and panicked.
    #[test]
    fn a_nan_radius_is_nan_not_a_panic() {
        let p = RadialProfile::new(DVec3::ZERO, vec![1.0, 2.0], vec![3.0, 1.0]).unwrap();
        assert!(p.density_at_radius(f64::NAN).is_nan());
        assert!(p.density(DVec3::NAN).is_nan());
        assert_eq!(p.density_at_radius(f64::INFINITY), 0.0);
    }

    /// A radius whose square underflows is refused (its support was seen as empty: a
    /// profile of radii [0, 1e−300] had τ = 0 where it is 0.5); 0 and 2⁻⁵¹¹ are accepted.
    #[test]
    fn refuses_radii_whose_squares_underflow() {
        let e = RadialProfile::new(DVec3::ZERO, vec![0.0, 1e-300], vec![1e300, 0.0]).unwrap_err();
        assert_eq!(e.field, "radii[1]");
        assert!(matches!(e.rule, Rule::SquareUnderflows { value, .. } if value == 1e-300));
        assert!(e.to_string().contains("its square would underflow"), "{e}");
        let e = RadialProfile::new(DVec3::ZERO, vec![1e-160, 1.0], vec![1.0, 0.0]).unwrap_err();
        assert_eq!(e.field, "radii[0]");
        let min = 2f64.powi(-511);
        assert_eq!(min, check::MIN_RADIUS);
        assert!(min * min >= f64::MIN_POSITIVE);
        let below = f64::from_bits(min.to_bits() - 1);
        assert!(below * below < f64::MIN_POSITIVE);
        assert!(RadialProfile::new(DVec3::ZERO, vec![0.0, min], vec![1.0, 0.0]).is_ok());
        assert!(RadialProfile::new(DVec3::ZERO, vec![0.0, below], vec![1.0, 0.0]).is_err());
    }

    #[test]
    fn names_the_offending_element() {
        let e = RadialProfile::new(DVec3::ZERO, vec![1.0, 1.0], vec![1.0, 1.0]).unwrap_err();
        assert_eq!(e.field, "radii[1]");
        let e = RadialProfile::new(DVec3::ZERO, vec![1.0, 2.0], vec![1.0, 2.0]).unwrap_err();
        assert_eq!(e.field, "densities[1]");
        let e = RadialProfile::new(DVec3::ZERO, vec![1.0, 2.0], vec![1.0]).unwrap_err();
        assert_eq!(e.field, "densities");
        let e = RadialProfile::new(DVec3::ZERO, vec![], vec![]).unwrap_err();
        assert_eq!(e.field, "radii");
    }
}
