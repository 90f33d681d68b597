//! Shapes: what camera and shadow rays hit.

mod aggregate;
mod plane;
pub mod planet;
mod snow;
mod sphere;
pub mod terrain;
mod wall;

pub use aggregate::{Aggregate, in_order_nearest_hit};
pub use plane::Plane;
pub use planet::{Planet, PlanetError, PlanetSpec};
pub use sphere::{Continents, Sphere};
pub use wall::Wall;

use crate::Rgb;
use aerial::{DVec3, Ray};

/// Where a ray meets a surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Distance along the (unit-direction) ray.
    pub t: f64,
    /// The hit point, `ray.at(t)`.
    pub point: DVec3,
    /// Unit shading normal. Two-sided shapes (walls, planes) return it facing the ray
    /// (`normal · direction ≤ 0`).
    pub normal: DVec3,
    /// Diffuse albedo at the hit, linear RGB in [0, 1].
    pub albedo: Rgb,
    /// The magnitude of the coordinates the hit was computed from: the ray origin's
    /// largest |coordinate| plus the shape's own (the largest |coordinate| of its box: its
    /// centre and radius, corner and edges, extent and heights; a plane's |point|). The
    /// hit point's rounding error is a few u = 2⁻⁵³ times |point| plus this, wherever the
    /// shape and the camera sit in the world: what a shadow ray from the hit must clear
    /// ([`Scene::in_shadow`](crate::scene::Scene::in_shadow)).
    pub scale: f64,
}

/// The largest |coordinate| of the box (`lo`, `hi`): a bounded shape's own part of
/// [`Hit::scale`].
#[inline]
pub(crate) fn box_scale((lo, hi): (DVec3, DVec3)) -> f64 {
    lo.abs().max(hi.abs()).max_element()
}

/// [`Hit::scale`] of a hit along `ray` on a shape whose own coordinates reach `shape`.
#[inline]
pub(crate) fn hit_scale(ray: &Ray, shape: f64) -> f64 {
    ray.origin().abs().max_element() + shape
}

/// A surface that rays can hit.
pub trait Shape: Send + Sync {
    /// The nearest hit with `t_min < t < t_max` (`t_max` may be `f64::INFINITY`). The hit
    /// must not depend on `t_max` beyond the cut: with a larger `t_max` the same hit, to
    /// the bit, wherever it was below the smaller one ([`Aggregate`] calls shapes with
    /// other bounds than a loop over them in order would, and answers as that loop).
    fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<Hit>;

    /// Whether any hit exists with `t_min < t < t_max` (shadow rays). Shapes override
    /// this when an early exit is cheaper than finding the nearest hit.
    fn occludes(&self, ray: &Ray, t_min: f64, t_max: f64) -> bool {
        self.intersect(ray, t_min, t_max).is_some()
    }

    /// An axis-aligned box (min corner, max corner) that contains every point a ray can
    /// hit, or `None` when the shape is unbounded or does not say (then it may shadow
    /// the air anywhere).
    fn bounding_box(&self) -> Option<(DVec3, DVec3)> {
        None
    }

    /// Prepares quicker answers to [`Shape::occludes`] for shadow rays toward distant
    /// lights in the unit directions `toward`, where the shape has them (the terrain's
    /// horizons); the answers must stay exactly those without (rays in other directions,
    /// as toward lights changed later, are answered the slow way). Worth it where many
    /// shadow rays leave the air: the scene reader calls it when an atmosphere marches
    /// (single scattering, the physical sky). Default: nothing.
    fn prepare_for_lights(&mut self, _toward: &[DVec3]) {}
}

/// Sets every item of `out` by `fill(index, item)`, on scoped std threads, one contiguous
/// chunk per available core: for the shapes' build-time tables (heights, shells), whose
/// items are independent, so the result does not depend on the thread count. Not rayon:
/// a rayon iterator in the relief planet's shell build moved the codegen of the render's
/// tile loop, code it never runs, so that the bare `planes` frame took 25 % longer in the
/// CLI (BENCHMARKS.md, the renderer's CLI timer).
pub(crate) fn fill_in_parallel<T: Send>(out: &mut [T], fill: impl Fn(usize, &mut T) + Sync) {
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get());
    let per = out.len().div_ceil(threads).max(1);
    let fill = &fill;
    std::thread::scope(|scope| {
        for (chunk, items) in out.chunks_mut(per).enumerate() {
            scope.spawn(move || {
                for (k, item) in items.iter_mut().enumerate() {
                    fill(chunk * per + k, item);
                }
            });
        }
    });
}

/// The lesser of two numbers known not to be NaN, as one instruction (`f64::min` also
/// orders NaN, which costs the slab tests of the hierarchy and the terrain a fix-up each).
#[inline(always)]
pub(crate) fn smaller(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// The greater of two numbers known not to be NaN (see [`smaller`]).
#[inline(always)]
pub(crate) fn larger(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}
