//! A two-sided parallelogram: a corner and two edge vectors.

use super::plane::{facing, plane_t};
use super::{Hit, Shape};
use crate::Rgb;
use aerial::{DVec3, Ray};

/// How far past its edges, in units of the edge, a wall still takes a hit (within the
/// 10⁻⁹ the shapes' hierarchy pads boxes by).
const EDGE: f64 = 1e-10;

/// The parallelogram {corner + a·edge_u + b·edge_v : a, b ∈ [0, 1]}; two-sided.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wall {
    corner: DVec3,
    normal: DVec3,
    /// Dual basis: a = (p − corner)·dual_u, b = (p − corner)·dual_v.
    dual_u: DVec3,
    dual_v: DVec3,
    /// The box of the four corners.
    bounds: (DVec3, DVec3),
    /// The largest |coordinate| of `bounds`: the wall's part of [`Hit::scale`], taken
    /// once.
    extent: f64,
    albedo: Rgb,
}

impl Wall {
    /// A wall; `None` when the edges are zero or parallel.
    pub fn new(corner: DVec3, edge_u: DVec3, edge_v: DVec3, albedo: Rgb) -> Option<Self> {
        let n = edge_u.cross(edge_v);
        let nn = n.length_squared();
        // Relative test: parallel (or zero) edges give a vanishing cross product.
        if nn.is_nan()
            || nn <= 1e-24 * edge_u.length_squared() * edge_v.length_squared()
            || !nn.is_finite()
        {
            return None;
        }
        let bounds = [
            corner,
            corner + edge_u,
            corner + edge_v,
            corner + edge_u + edge_v,
        ]
        .iter()
        .fold((corner, corner), |(lo, hi), &c| (lo.min(c), hi.max(c)));
        Some(Self {
            corner,
            normal: n / nn.sqrt(),
            dual_u: edge_v.cross(n) / nn,
            dual_v: n.cross(edge_u) / nn,
            bounds,
            extent: super::box_scale(bounds),
            albedo,
        })
    }
}

impl Shape for Wall {
    /// The box of the four corners (a hit point may be a few ulp outside it: the
    /// [`Aggregate`](super::Aggregate) pads boxes).
    fn bounding_box(&self) -> Option<(DVec3, DVec3)> {
        Some(self.bounds)
    }

    fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<Hit> {
        let t = plane_t(ray, self.corner, self.normal)?;
        if !(t > t_min && t < t_max) {
            return None;
        }
        let p = ray.at(t);
        let rel = p - self.corner;
        let a = rel.dot(self.dual_u);
        let b = rel.dot(self.dual_v);
        // Within 10⁻¹⁰ of the edges, so that walls sharing an edge leave no gap along it
        // for rays that land on it to within rounding (as the terrain and planet do).
        let inside = |w: f64| (-EDGE..=1.0 + EDGE).contains(&w);
        (inside(a) && inside(b)).then(|| Hit {
            t,
            point: p,
            normal: facing(self.normal, ray),
            albedo: self.albedo,
            scale: super::hit_scale(ray, self.extent),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_inside_and_misses_outside_the_parallelogram() {
        let w = Wall::new(
            DVec3::ZERO,
            DVec3::new(2.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 1.0),
            Rgb::ONE,
        )
        .unwrap();
        let down = |x: f64, z: f64| Ray::new(DVec3::new(x, -5.0, z), DVec3::Y).unwrap();
        let h = w.intersect(&down(1.5, 0.5), 0.0, f64::INFINITY).unwrap();
        assert!((h.t - 5.0).abs() < 1e-12);
        assert!((h.normal - DVec3::NEG_Y).length() < 1e-12, "faces the ray");
        assert!(
            w.intersect(&down(0.2, 0.9), 0.0, f64::INFINITY).is_none(),
            "left of the slanted edge"
        );
        assert!(w.intersect(&down(2.5, 0.6), 0.0, f64::INFINITY).is_some());
        assert!(
            w.intersect(&down(1.5, 0.5), 0.0, 4.0).is_none(),
            "beyond t_max"
        );
        assert!(Wall::new(DVec3::ZERO, DVec3::X, DVec3::X * 3.0, Rgb::ONE).is_none());
    }
}
