//! An infinite two-sided plane.

use super::{Hit, Shape};
use crate::Rgb;
use aerial::{DVec3, Ray};

/// The plane through `point` with unit `normal`; two-sided.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    point: DVec3,
    normal: DVec3,
    albedo: Rgb,
}

impl Plane {
    /// The plane through `point` orthogonal to `normal` (normalised here; must be non-zero).
    pub fn new(point: DVec3, normal: DVec3, albedo: Rgb) -> Option<Self> {
        Some(Self {
            point,
            normal: crate::normalized(normal)?,
            albedo,
        })
    }
}

/// Distance along `ray` to the plane `n·x = n·p`, if the ray is not parallel to it.
#[inline]
pub(crate) fn plane_t(ray: &Ray, point: DVec3, normal: DVec3) -> Option<f64> {
    let denom = normal.dot(ray.direction());
    if denom == 0.0 {
        return None;
    }
    let t = normal.dot(point - ray.origin()) / denom;
    t.is_finite().then_some(t)
}

/// `normal` flipped to face against the ray.
#[inline]
pub(crate) fn facing(normal: DVec3, ray: &Ray) -> DVec3 {
    if normal.dot(ray.direction()) > 0.0 {
        -normal
    } else {
        normal
    }
}

impl Shape for Plane {
    fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<Hit> {
        let t = plane_t(ray, self.point, self.normal)?;
        (t > t_min && t < t_max).then(|| Hit {
            t,
            point: ray.at(t),
            normal: facing(self.normal, ray),
            albedo: self.albedo,
            scale: super::hit_scale(ray, self.point.abs().max_element()),
        })
    }
}
