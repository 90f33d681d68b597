//! A sphere, plain or painted with procedural continents.

use super::snow::smoothstep;
use super::{Hit, Shape};
use crate::Rgb;
use crate::fractal::Lattice;
use aerial::{DVec3, Ray};
use noise::{Fbm, MultiFractal, NoiseFn};

/// The sphere |x − center| = radius; its normal points outward.
#[derive(Clone, Debug)]
pub struct Sphere {
    center: DVec3,
    radius: f64,
    albedo: Rgb,
    pattern: Option<Continents>,
}

/// A planet's paint: fBm over the unit sphere of directions decides land or sea, and the
/// poles are ice.
#[derive(Clone, Debug)]
pub struct Continents {
    /// The `noise` crate's fBm over its Perlin basis, evaluated by [`Lattice`] (the same
    /// bits, several times faster).
    noise: Fbm<Lattice>,
    /// Albedo of the land.
    pub land: Rgb,
    /// Albedo of the sea.
    pub sea: Rgb,
    /// Albedo of the ice caps.
    pub ice: Rgb,
    /// Frequency of the noise on the unit sphere (larger: smaller continents).
    pub scale: f64,
    /// Noise value above which there is land (0 ≈ half land).
    pub sea_level: f64,
    /// |latitude| sine above which there is ice (1: no ice).
    pub ice_line: f64,
}

impl Continents {
    /// A pattern with `octaves` octaves of Perlin fBm seeded by `seed`.
    pub fn new(seed: u32, octaves: usize, land: Rgb, sea: Rgb, ice: Rgb) -> Self {
        Self {
            noise: Fbm::<Lattice>::new(seed).set_octaves(octaves.clamp(1, 16)),
            land,
            sea,
            ice,
            scale: 2.0,
            sea_level: 0.0,
            ice_line: 0.9,
        }
    }

    /// The albedo at unit normal `n` (the noise is 3-D, so the pattern has no seam).
    pub fn albedo(&self, n: DVec3) -> Rgb {
        let p = n * self.scale;
        let h = self.noise.get([p.x, p.y, p.z]);
        // A soft coast: blend over 0.02 in noise value.
        let land = smoothstep(self.sea_level - 0.01, self.sea_level + 0.01, h);
        // Land gets a little darker and greener with height.
        let ground = self.land * (1.0 - 0.6 * (h - self.sea_level).clamp(0.0, 0.6));
        let base = self.sea.lerp(ground, land);
        let wobble = 0.04 * self.noise.get([p.x * 3.0 + 11.0, p.y * 3.0, p.z * 3.0]);
        let ice = smoothstep(
            self.ice_line - 0.02,
            self.ice_line + 0.02,
            n.z.abs() + wobble,
        );
        base.lerp(self.ice, ice)
    }
}

impl Sphere {
    /// A sphere; `None` unless `radius` > 0.
    pub fn new(center: DVec3, radius: f64, albedo: Rgb) -> Option<Self> {
        (radius > 0.0 && radius.is_finite()).then_some(Self {
            center,
            radius,
            albedo,
            pattern: None,
        })
    }

    /// The same sphere painted with `pattern` instead of its plain albedo.
    pub fn with_pattern(self, pattern: Continents) -> Self {
        Self {
            pattern: Some(pattern),
            ..self
        }
    }

    /// The two distances where the ray's line meets the sphere, nearest first.
    ///
    /// Uses the closest-approach form (t_c = −d·v, r_c² = |v + t_c·d|²), which does not
    /// cancel for rays from far away, and the half-chord √(R² − r_c²).
    fn roots(&self, ray: &Ray) -> Option<(f64, f64)> {
        let v = ray.origin() - self.center;
        let t_c = -ray.direction().dot(v);
        let closest = v + t_c * ray.direction();
        let h2 = (self.radius - closest.length()) * (self.radius + closest.length());
        if h2 < 0.0 {
            return None;
        }
        let h = h2.sqrt();
        Some((t_c - h, t_c + h))
    }
}

impl Shape for Sphere {
    fn bounding_box(&self) -> Option<(DVec3, DVec3)> {
        let r = DVec3::splat(self.radius);
        Some((self.center - r, self.center + r))
    }

    fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<Hit> {
        let (t0, t1) = self.roots(ray)?;
        let t = if t0 > t_min { t0 } else { t1 };
        (t > t_min && t < t_max).then(|| {
            let point = ray.at(t);
            let outward = (point - self.center) / self.radius;
            Hit {
                t,
                point,
                // Seen from inside, the inner face: its normal points inward, so a light
                // (always outside the closed shell) reaches it only through the shell,
                // which blocks it. The pattern is painted by the outward normal.
                normal: super::plane::facing(outward, ray),
                albedo: self
                    .pattern
                    .as_ref()
                    .map_or(self.albedo, |p| p.albedo(outward)),
                scale: super::hit_scale(ray, self.center.abs().max_element() + self.radius),
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_from_outside_and_inside() {
        let s = Sphere::new(DVec3::new(0.0, 10.0, 0.0), 2.0, Rgb::ONE).unwrap();
        let r = Ray::new(DVec3::ZERO, DVec3::Y).unwrap();
        let h = s.intersect(&r, 0.0, f64::INFINITY).unwrap();
        assert!((h.t - 8.0).abs() < 1e-12 && (h.normal - DVec3::NEG_Y).length() < 1e-12);
        let inside = Ray::new(DVec3::new(0.0, 10.0, 0.0), DVec3::Z).unwrap();
        assert!((s.intersect(&inside, 0.0, f64::INFINITY).unwrap().t - 2.0).abs() < 1e-12);
        let miss = Ray::new(DVec3::new(2.01, 0.0, 0.0), DVec3::Y).unwrap();
        assert!(s.intersect(&miss, 0.0, f64::INFINITY).is_none());
        let behind = Ray::new(DVec3::ZERO, DVec3::NEG_Y).unwrap();
        assert!(s.intersect(&behind, 0.0, f64::INFINITY).is_none());
    }

    #[test]
    fn far_rays_do_not_lose_the_sphere_to_cancellation() {
        // A unit sphere seen from 1e9 away: the naive |v|² − β² form loses all digits.
        let s = Sphere::new(DVec3::ZERO, 1.0, Rgb::ONE).unwrap();
        let r = Ray::new(DVec3::new(0.5, -1e9, 0.0), DVec3::Y).unwrap();
        let h = s.intersect(&r, 0.0, f64::INFINITY).unwrap();
        assert!((h.point.y + 0.75f64.sqrt()).abs() < 1e-6, "{:?}", h.point);
    }
}
