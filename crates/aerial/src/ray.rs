use glam::DVec3;

/// A ray with a unit-length direction; `t` measures distance along it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    origin: DVec3,
    direction: DVec3,
}

/// Why a [`Ray`] could not be built.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RayError {
    /// The origin has a NaN or infinite component.
    #[error("ray origin must be finite, got {0:?}")]
    NonFiniteOrigin([f64; 3]),
    /// The direction has a NaN or infinite component.
    #[error("ray direction must be finite, got {0:?}")]
    NonFiniteDirection([f64; 3]),
    /// The direction is the zero vector (or so small that it cannot be normalised).
    #[error("ray direction must be non-zero, got {0:?}")]
    ZeroDirection([f64; 3]),
}

impl Ray {
    /// A ray from `origin` along `direction`, which is normalised here.
    ///
    /// # Errors
    /// [`RayError`] when a component is not finite or the direction is zero.
    #[inline]
    pub fn new(origin: DVec3, direction: DVec3) -> Result<Self, RayError> {
        if !origin.is_finite() {
            return Err(RayError::NonFiniteOrigin(origin.to_array()));
        }
        let direction = unit_vector(direction).map_err(|e| match e {
            UnitVectorError::NonFinite => RayError::NonFiniteDirection(direction.to_array()),
            UnitVectorError::Zero => RayError::ZeroDirection(direction.to_array()),
        })?;
        Ok(Self { origin, direction })
    }

    /// The ray's origin.
    #[inline]
    pub fn origin(&self) -> DVec3 {
        self.origin
    }

    /// The ray's unit direction.
    #[inline]
    pub fn direction(&self) -> DVec3 {
        self.direction
    }

    /// The point at distance `t` along the ray, `origin + t·direction`.
    #[inline]
    pub fn at(&self, t: f64) -> DVec3 {
        self.origin + t * self.direction
    }

    /// The same line traversed the other way from the point at `t`: `reversed_at(t).at(s)`
    /// is `self.at(t − s)`.
    pub fn reversed_at(&self, t: f64) -> Self {
        Self {
            origin: self.at(t),
            direction: -self.direction,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum UnitVectorError {
    NonFinite,
    Zero,
}

/// `v / |v|`, computed without overflow or underflow for any finite non-zero `v`: directly
/// when |v|² is comfortably inside the normal range (every camera and shadow ray), else
/// after scaling by the largest component.
#[inline]
pub(crate) fn unit_vector(v: DVec3) -> Result<DVec3, UnitVectorError> {
    let length_squared = v.length_squared();
    // Within these bounds no square overflowed, and the squares that underflowed are below
    // 2⁻¹⁰²² of the sum: |v| is as accurate as after scaling. NaN fails the test.
    if (1e-290..=1e290).contains(&length_squared) {
        return Ok(v / length_squared.sqrt());
    }
    unit_vector_scaled(v)
}

/// `v / |v|` for every finite non-zero `v`, `None` for a zero or non-finite one: glam's
/// `DVec3::try_normalize` without its range limits (its |v|² overflows above ~10¹⁵⁴, so
/// it refuses such vectors; below ~10⁻¹⁵⁴ |v|² is subnormal, and its result is not of
/// unit length, until below ~10⁻¹⁶² it is 0 and refused). The same bits as `v / |v|`
/// where |v|² is in the normal range.
#[inline]
pub fn try_normalize(v: DVec3) -> Option<DVec3> {
    unit_vector(v).ok()
}

/// `v` as a unit vector, kept bit for bit when it is one to rounding (|v|² within 4ε of
/// 1, as any normalised vector is), else [`unit_vector`]: so that normalising twice (a
/// model read back from its own serialisation, a caller's unit vector passed in) changes
/// nothing.
#[inline]
pub(crate) fn as_unit(v: DVec3) -> Result<DVec3, UnitVectorError> {
    if (v.length_squared() - 1.0).abs() <= 4.0 * f64::EPSILON {
        Ok(v)
    } else {
        unit_vector(v)
    }
}

/// |`v`| without overflow: from |v|² where that is finite, else after scaling by the
/// largest component (finite for any finite `v`).
#[inline]
pub(crate) fn length(v: DVec3) -> f64 {
    let length_squared = v.length_squared();
    if length_squared.is_finite() {
        length_squared.sqrt()
    } else {
        let m = v.abs().max_element();
        m * (v / m).length()
    }
}

#[cold]
fn unit_vector_scaled(v: DVec3) -> Result<DVec3, UnitVectorError> {
    if !v.is_finite() {
        return Err(UnitVectorError::NonFinite);
    }
    let scale = v.abs().max_element();
    if scale == 0.0 {
        return Err(UnitVectorError::Zero);
    }
    let w = v / scale;
    Ok(w / w.length())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalises_tiny_and_huge_directions_without_underflow_or_overflow() {
        for scale in [1e-320, 1e-300, 1.0, 1e300, f64::MAX / 8.0] {
            let ray = Ray::new(DVec3::ZERO, DVec3::new(3.0, 0.0, 4.0) * scale).unwrap();
            let d = ray.direction();
            assert!(
                (d - DVec3::new(0.6, 0.0, 0.8)).length() < 1e-15,
                "{scale}: {d}"
            );
        }
    }

    /// The direct path against the scaled one (a different computation of the same
    /// quotient) on directions whose components span 10⁻¹⁴⁰ to 10¹⁴⁰ and differ in scale:
    /// the same unit vector to within 2 ulp per component.
    #[test]
    fn the_direct_and_the_scaled_normalisation_agree() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..100_000 {
            let scale = 10f64.powf(280.0 * next() - 140.0);
            let mut component = || (2.0 * next() - 1.0) * 10f64.powf(-6.0 * next());
            let v = DVec3::new(component(), component(), component()) * scale;
            let direct = unit_vector(v).unwrap();
            let scaled = unit_vector_scaled(v).unwrap();
            let error = (direct - scaled).abs().max_element();
            assert!(error <= 4.5e-16, "{v}: {direct} vs {scaled}");
        }
    }

    #[test]
    fn rejects_zero_and_non_finite_input() {
        assert_eq!(
            Ray::new(DVec3::ZERO, DVec3::ZERO),
            Err(RayError::ZeroDirection([0.0; 3]))
        );
        assert!(matches!(
            Ray::new(DVec3::ZERO, DVec3::new(f64::NAN, 0.0, 1.0)),
            Err(RayError::NonFiniteDirection(_))
        ));
        assert!(matches!(
            Ray::new(DVec3::new(f64::INFINITY, 0.0, 0.0), DVec3::X),
            Err(RayError::NonFiniteOrigin(_))
        ));
    }
}
