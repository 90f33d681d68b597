//! A sphere.

use super::{Hit, Shape};
use crate::Rgb;
use aerial::{DVec3, Ray};

/// The sphere |x − center| = radius; its normal points outward.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    center: DVec3,
    radius: f64,
    albedo: Rgb,
}

impl Sphere {
    /// A sphere; `None` unless `radius` > 0.
    pub fn new(center: DVec3, radius: f64, albedo: Rgb) -> Option<Self> {
        (radius > 0.0 && radius.is_finite()).then_some(Self {
            center,
            radius,
            albedo,
        })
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
    fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<Hit> {
        let (t0, t1) = self.roots(ray)?;
        let t = if t0 > t_min { t0 } else { t1 };
        (t > t_min && t < t_max).then(|| {
            let point = ray.at(t);
            Hit {
                t,
                point,
                normal: (point - self.center) / self.radius,
                albedo: self.albedo,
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
