//! Fractal terrain: a heightfield with a min–max quadtree.
//!
//! A [`Terrain`] samples a Musgrave [`fractal`](crate::fractal) on an N × N grid over a
//! rectangle of the xy plane (z is up), joins the samples into two triangles per grid cell,
//! and intersects rays with those triangles exactly, in `f64`, through a min–max quadtree:
//! a pyramid of per-node minimum and maximum heights whose boxes are tested with the slab
//! method, children front to back, so a ray visits O(log N) nodes where it passes high
//! over the ground and only the cells it actually skims otherwise.
//!
//! **Triangulation.** Vertex (i, j) is at x = x_min + i·Δx, y = y_min + j·Δy with
//! Δx = (x_max − x_min)/(N − 1), Δy likewise; cell (i, j) has corners (i, j), (i+1, j),
//! (i, j+1), (i+1, j+1) and is split along the diagonal from (i, j) to (i+1, j+1) into the
//! triangles {(i, j), (i+1, j), (i+1, j+1)} and {(i, j), (i+1, j+1), (i, j+1)}. Triangle
//! hits are accepted with a tolerance of 10⁻¹⁰ cell widths, so shared edges and vertices
//! never leak; node boxes are padded to match.
//!
//! **Shading.** The normal is smooth: per-vertex normals from central differences of the
//! heights, interpolated with the hit's barycentric weights and normalised. It always
//! points up (n·z > 0): the terrain is the top of the ground, also when a ray meets it from
//! below. The albedo is `rock` below the snow line and `snow` above it, blended with a
//! smoothstep over `snow_blend`, and faces steeper than `snow_slope` stay rock.
//!
//! The terrain covers its extent only: rays that pass outside the rectangle miss it.
//!
//! **Shadow rays from the air.** Prepared for the scene's distant lights
//! ([`Shape::prepare_for_lights`]), the terrain keeps a horizon toward each: a height per
//! strip and bin of a light-aligned grid above which a point's shadow ray certainly clears
//! every triangle (`horizon.rs`). A shadow ray toward such a light from above it is
//! answered at once, the same answer the quadtree would give; the others are traced.

mod heightfield;
mod horizon;

use super::snow::SnowCover;
use super::{Hit, Shape};
use crate::Rgb;
use crate::fractal::{Fractal, FractalError, FractalSpec};
use aerial::{DVec3, Ray};
use heightfield::{CellHit, Frame, Heightfield, Ring};
use horizon::Horizon;
use serde::{Deserialize, Serialize};

/// The fewest grid samples per side.
pub const MIN_RESOLUTION: usize = 2;
/// The most grid samples per side (8192² heights take 256 MiB as `f32`).
pub const MAX_RESOLUTION: usize = 8192;

/// The fractal is sampled on the plane z = this in noise space, away from the integer
/// lattice where Perlin noise vanishes (1/π: for any rational lacunarity, no octave's
/// scaled z is an integer).
const NOISE_SLICE: f64 = std::f64::consts::FRAC_1_PI;

/// A terrain as written in a scene file. Every field may be omitted (defaults below);
/// unknown fields are errors. Lengths are in scene units; z is up.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainSpec {
    /// The rectangle covered, `[x_min, y_min, x_max, y_max]` (scene units);
    /// default `[-50, -50, 50, 50]`. Must have positive, finite width and depth.
    #[serde(deserialize_with = "aerial::serde_exact::array")]
    pub extent: [f64; 4],
    /// z of height 0 (scene units); default 0.
    pub base: f64,
    /// Height = `base` + `height_scale` · fractal (scene units per fractal unit); default 10.
    /// The fractal's own range depends on its kind (about [−1, 1] for fBm, [0, 2] for the
    /// default ridged multifractal).
    pub height_scale: f64,
    /// Grid samples per side, in [2, 8192]; default 512. The grid has
    /// (resolution − 1)² cells, two triangles each.
    pub resolution: usize,
    /// The height function; default the ridged multifractal with its defaults.
    pub fractal: FractalSpec,
    /// Horizontal size of the first octave's features (scene units): the fractal is
    /// evaluated at (x, y)/`feature_size`; default 40. Must be finite and > 0.
    pub feature_size: f64,
    /// Albedo below the snow line, linear RGB in [0, 1]; default `[0.22, 0.2, 0.18]`.
    #[serde(deserialize_with = "aerial::serde_exact::array")]
    pub rock: [f64; 3],
    /// Albedo above the snow line, linear RGB in [0, 1]; default `[0.9, 0.9, 0.92]`.
    #[serde(deserialize_with = "aerial::serde_exact::array")]
    pub snow: [f64; 3],
    /// Height above `base` where snow begins (scene units), the middle of the blend;
    /// default 15 (about the 80th percentile of the default terrain's heights).
    pub snow_line: f64,
    /// Width of the smoothstep blend from rock to snow, centred on `snow_line` (scene
    /// units, ≥ 0; 0 is a hard edge); default 2.
    pub snow_blend: f64,
    /// Steepest slope that holds snow (degrees from horizontal, in (0, 90]); steeper faces
    /// stay rock, with a 10° soft transition centred here. 90 disables the slope rule;
    /// default 50.
    pub snow_slope: f64,
}

impl Default for TerrainSpec {
    fn default() -> Self {
        Self {
            extent: [-50.0, -50.0, 50.0, 50.0],
            base: 0.0,
            height_scale: 10.0,
            resolution: 512,
            fractal: FractalSpec::default(),
            feature_size: 40.0,
            rock: [0.22, 0.2, 0.18],
            snow: [0.9, 0.9, 0.92],
            snow_line: 15.0,
            snow_blend: 2.0,
            snow_slope: 50.0,
        }
    }
}

/// Why a [`TerrainSpec`] was rejected.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum TerrainError {
    /// A terrain field is out of range.
    #[error("terrain `{field}` {rule}, got {value}")]
    BadParameter {
        /// The field's name (`"extent"`, `"resolution"`, `"rock"`, …).
        field: &'static str,
        /// The range it must lie in.
        rule: &'static str,
        /// The offending value (for `extent` the width or depth, for colours the
        /// component).
        value: f64,
    },
    /// The `fractal` is invalid.
    #[error("terrain `fractal.{}` {}, got {}", .0.field, .0.rule, .0.value)]
    Fractal(#[from] FractalError),
}

impl TerrainError {
    /// The offending field's path in the spec, e.g. `"snow_blend"` or `"fractal.octaves"`.
    pub fn field(&self) -> String {
        match self {
            Self::BadParameter { field, .. } => (*field).to_owned(),
            Self::Fractal(e) => format!("fractal.{}", e.field),
        }
    }
}

fn check(
    ok: bool,
    field: &'static str,
    rule: &'static str,
    value: f64,
) -> Result<(), TerrainError> {
    if ok {
        Ok(())
    } else {
        Err(TerrainError::BadParameter { field, rule, value })
    }
}

/// A fractal heightfield, ready to intersect. Immutable and `Sync`: share it between
/// render threads by reference.
pub struct Terrain {
    spec: TerrainSpec,
    field: Heightfield,
    /// The largest |coordinate| of [`Terrain::bounds`]: the terrain's part of
    /// [`Hit::scale`], taken once.
    extent: f64,
    cover: SnowCover,
    /// Horizons toward the lights given to [`Shape::prepare_for_lights`].
    horizons: Vec<Horizon>,
}

impl std::fmt::Debug for Terrain {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Terrain")
            .field("spec", &self.spec)
            .field("height_range", &self.field.range())
            .field("horizons", &self.horizons.len())
            .finish_non_exhaustive()
    }
}

impl Terrain {
    /// Validates `spec`, samples the fractal on the grid (on all available cores) and
    /// builds the quadtree. Deterministic: the same spec gives the same terrain.
    /// A 2048² terrain takes about 2 s on two cores (see the `terrain` bench); memory is
    /// about 7 bytes per sample (4 for the `f32` height, under 3 for the pyramid), and up
    /// to ~16 MiB per light once [`Shape::prepare_for_lights`] builds its horizon.
    ///
    /// # Errors
    /// [`TerrainError::BadParameter`] naming the first bad field: a non-finite value
    /// anywhere; an extent of zero or negative width or depth (or one too small to split
    /// into `resolution − 1` cells); `resolution` outside [2, 8192]; `feature_size` ≤ 0;
    /// a colour component outside [0, 1]; `snow_blend` < 0; `snow_slope` outside (0, 90];
    /// a `height_scale` so large that heights overflow `f32`.
    /// [`TerrainError::Fractal`] for an invalid `fractal`.
    pub fn new(spec: &TerrainSpec) -> Result<Self, TerrainError> {
        let [x_min, y_min, x_max, y_max] = spec.extent;
        for v in spec.extent {
            check(v.is_finite(), "extent", "must be finite", v)?;
        }
        let (width, depth) = (x_max - x_min, y_max - y_min);
        check(
            width > 0.0 && width.is_finite(),
            "extent",
            "must have x_max > x_min (a positive, finite width)",
            width,
        )?;
        check(
            depth > 0.0 && depth.is_finite(),
            "extent",
            "must have y_max > y_min (a positive, finite depth)",
            depth,
        )?;
        let n = spec.resolution;
        check(
            (MIN_RESOLUTION..=MAX_RESOLUTION).contains(&n),
            "resolution",
            "must be in [2, 8192]: 8192² heights (256 MiB) are the most one terrain's \
             quadtree is built for; for finer ground, split the extent into several terrain \
             objects side by side (the fractal is evaluated in world coordinates, so tiles of \
             equal spacing share their edge heights)",
            n as f64,
        )?;
        let cells = (n - 1) as f64;
        let (dx, dy) = (width / cells, depth / cells);
        check(
            dx.is_normal() && (1.0 / dx).is_finite(),
            "extent",
            "width is too small to split into resolution − 1 cells",
            width,
        )?;
        check(
            dy.is_normal() && (1.0 / dy).is_finite(),
            "extent",
            "depth is too small to split into resolution − 1 cells",
            depth,
        )?;
        check(spec.base.is_finite(), "base", "must be finite", spec.base)?;
        check(
            spec.height_scale.is_finite(),
            "height_scale",
            "must be finite",
            spec.height_scale,
        )?;
        check(
            spec.feature_size.is_finite() && spec.feature_size > 0.0,
            "feature_size",
            "must be finite and > 0",
            spec.feature_size,
        )?;
        let cover = SnowCover::new(
            spec.rock,
            spec.snow,
            spec.snow_line,
            spec.snow_blend,
            spec.snow_slope,
        )
        .map_err(|(field, rule, value)| TerrainError::BadParameter {
            field,
            rule,
            value,
        })?;
        let fractal = Fractal::new(&spec.fractal)?;
        let max_height = spec.height_scale.abs() * fractal.bound();
        check(
            max_height < f64::from(f32::MAX) / 2.0 && (spec.base + max_height).is_finite(),
            "height_scale",
            "is so large that heights overflow",
            spec.height_scale,
        )?;
        let frame = Frame {
            x_min,
            y_min,
            dx,
            dy,
            base: spec.base,
        };
        let heights = sample_heights(&fractal, n, &frame, spec.feature_size, spec.height_scale);
        let ring = sample_ring(&fractal, n, &frame, spec.feature_size, spec.height_scale);
        let mut terrain = Self {
            spec: spec.clone(),
            field: Heightfield::new(n, frame, heights).with_ring(ring),
            extent: 0.0,
            cover,
            horizons: Vec::new(),
        };
        terrain.extent = super::box_scale(terrain.bounds());
        Ok(terrain)
    }

    /// The spec this terrain was built from.
    pub fn spec(&self) -> &TerrainSpec {
        &self.spec
    }

    /// Grid samples per side, N.
    pub fn resolution(&self) -> usize {
        self.field.n()
    }

    /// World position of grid vertex (i, j), i along x and j along y, both in [0, N):
    /// x = x_min + i·Δx, y = y_min + j·Δy, z = `base` + height. `None` out of range.
    pub fn vertex(&self, i: usize, j: usize) -> Option<DVec3> {
        let n = self.field.n();
        (i < n && j < n).then(|| self.field.vertex(i, j))
    }

    /// z of the triangulated surface above world (x, y); `None` outside the extent.
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        self.field
            .height_at(x, y)
            .map(|h| self.field.frame().base + h)
    }

    /// The axis-aligned box enclosing the surface, `(min corner, max corner)`.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        let [lo, hi] = self.field.range();
        let top = self.field.vertex(self.field.n() - 1, self.field.n() - 1);
        let f = self.field.frame();
        (
            DVec3::new(f.x_min, f.y_min, f.base + lo),
            DVec3::new(top.x, top.y, f.base + hi),
        )
    }

    /// Whether a horizon says `ray` (toward its light, from t_min ≥ 0 on) clears every
    /// triangle.
    #[inline]
    fn horizon_clears(&self, ray: &Ray, t_min: f64) -> bool {
        t_min >= 0.0
            && self
                .horizons
                .iter()
                .any(|h| h.toward() == ray.direction() && h.lit(&self.field, ray.origin()))
    }

    /// The albedo of ground at `height` above `base` with unit normal `normal`.
    fn albedo(&self, height: f64, normal: DVec3) -> Rgb {
        self.cover.albedo(height, normal.z)
    }

    fn shade(&self, ray: &Ray, hit: &CellHit) -> Option<Hit> {
        let normal = self
            .field
            .barycentric(hit)
            .iter()
            .map(|&((i, j), w)| w * self.field.vertex_normal(i, j))
            .sum::<DVec3>()
            .normalize();
        let point = ray.at(hit.t);
        let albedo = self.albedo(point.z - self.spec.base, normal);
        let ok = hit.t.is_finite() && point.is_finite() && normal.is_finite();
        ok.then_some(Hit {
            t: hit.t,
            point,
            normal,
            albedo,
            scale: super::hit_scale(ray, self.extent),
        })
    }
}

impl Shape for Terrain {
    fn bounding_box(&self) -> Option<(DVec3, DVec3)> {
        Some(self.bounds())
    }

    fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<Hit> {
        let hit = self.field.trace(ray, t_min, t_max, false)?;
        self.shade(ray, &hit)
    }

    /// A shadow ray toward a prepared light is answered by its horizon where that is
    /// sure (the same answer as the trace, in a few nanoseconds), traced otherwise.
    fn occludes(&self, ray: &Ray, t_min: f64, t_max: f64) -> bool {
        !self.horizon_clears(ray, t_min) && self.field.trace(ray, t_min, t_max, true).is_some()
    }

    /// Builds the horizon toward each light above the horizon (a conservative height
    /// per strip and bin of a light-aligned grid, at most ~4·10⁶ bins, ~16 MiB, each;
    /// for a 1024² terrain ~45 ms on two cores).
    fn prepare_for_lights(&mut self, toward: &[DVec3]) {
        for &l in toward {
            let Ok(ray) = Ray::new(DVec3::ZERO, l) else {
                continue;
            };
            if self.horizons.iter().any(|h| h.toward() == ray.direction()) {
                continue;
            }
            if let Some(h) = Horizon::new(&self.field, l) {
                self.horizons.push(h);
            }
        }
    }
}

/// Heights above `base` of every grid vertex, row-major, computed on all available cores
/// (each sample is independent, so the result does not depend on the thread count).
fn sample_heights(
    fractal: &Fractal,
    n: usize,
    frame: &Frame,
    feature_size: f64,
    height_scale: f64,
) -> Vec<f32> {
    let mut heights = vec![0.0f32; n * n];
    super::fill_in_parallel(&mut heights, |k, h| {
        *h = height_at_vertex(
            fractal,
            frame,
            feature_size,
            height_scale,
            (k % n) as f64,
            (k / n) as f64,
        );
    });
    heights
}

/// The height of grid vertex (i, j), which may lie outside the grid (the [`Ring`]): the
/// fractal in world coordinates, so a neighbouring tile with the same spacing has it too.
fn height_at_vertex(
    fractal: &Fractal,
    frame: &Frame,
    feature_size: f64,
    height_scale: f64,
    i: f64,
    j: f64,
) -> f32 {
    let inv_feature = 1.0 / feature_size;
    let x = frame.x_min + i * frame.dx;
    let y = frame.y_min + j * frame.dy;
    let p = DVec3::new(x * inv_feature, y * inv_feature, NOISE_SLICE);
    (height_scale * fractal.value(p)) as f32
}

/// The heights one step past each border of the n × n grid.
fn sample_ring(
    fractal: &Fractal,
    n: usize,
    frame: &Frame,
    feature_size: f64,
    height_scale: f64,
) -> Ring {
    let at = |i: f64, j: f64| height_at_vertex(fractal, frame, feature_size, height_scale, i, j);
    let along = |f: &dyn Fn(f64) -> f32| (0..n).map(|k| f(k as f64)).collect::<Vec<f32>>();
    let last = n as f64;
    Ring {
        west: along(&|j| at(-1.0, j)),
        east: along(&|j| at(last, j)),
        south: along(&|i| at(i, -1.0)),
        north: along(&|i| at(i, last)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn albedo_blends_by_height_and_slope() {
        let spec = TerrainSpec {
            resolution: 2,
            snow_line: 5.0,
            snow_blend: 2.0,
            snow_slope: 40.0,
            ..TerrainSpec::default()
        };
        let t = Terrain::new(&spec).unwrap();
        let (rock, snow) = (Rgb::from(spec.rock), Rgb::from(spec.snow));
        assert_eq!(t.albedo(3.9, DVec3::Z), rock);
        assert_eq!(t.albedo(6.1, DVec3::Z), snow);
        assert!((t.albedo(5.0, DVec3::Z) - 0.5 * (rock + snow)).length() < 1e-15);
        // 60° slope: above the snow line, still rock.
        let steep = DVec3::new(60f64.to_radians().sin(), 0.0, 60f64.to_radians().cos());
        assert_eq!(t.albedo(100.0, steep), rock);
    }

    /// A terrain prepared for its lights answers every shadow ray as the same terrain
    /// unprepared (the quadtree trace alone), on points spread through the air over it;
    /// one horizon per distinct light above the horizon.
    #[test]
    fn prepared_shadow_rays_answer_as_the_trace_alone() {
        let spec = TerrainSpec {
            resolution: 65,
            ..TerrainSpec::default()
        };
        let traced = Terrain::new(&spec).unwrap();
        let mut prepared = Terrain::new(&spec).unwrap();
        let low_sun = DVec3::new(0.3, 1.0, 0.12);
        let below = DVec3::new(0.0, 1.0, -0.1);
        prepared.prepare_for_lights(&[low_sun, below, low_sun * 2.0]);
        assert_eq!(prepared.horizons.len(), 1);
        let mut rng = crate::sampler::PixelRng::new(3, 1, 4, 1);
        let (mut shadowed, mut lit) = (0, 0);
        // Rays toward the sun the trace finds lit, and of those the horizon's answers.
        let (mut sunlit, mut cleared) = (0, 0);
        for _ in 0..20_000 {
            let p = DVec3::new(
                -60.0 + 120.0 * rng.next_f64(),
                -60.0 + 120.0 * rng.next_f64(),
                25.0 * rng.next_f64(),
            );
            for toward in [low_sun, below] {
                let ray = Ray::new(p, toward).unwrap();
                let occluded = traced.occludes(&ray, 1e-9, f64::INFINITY);
                if toward == low_sun && !occluded {
                    sunlit += 1;
                    cleared += usize::from(prepared.horizon_clears(&ray, 1e-9));
                }
                assert_eq!(
                    prepared.occludes(&ray, 1e-9, f64::INFINITY),
                    occluded,
                    "{p:?}"
                );
                (shadowed, lit) = if occluded {
                    (shadowed + 1, lit)
                } else {
                    (shadowed, lit + 1)
                };
            }
        }
        assert!(
            shadowed > 1000 && lit > 1000,
            "{shadowed} shadowed, {lit} lit"
        );
        // The horizon answers most of them itself (it is used, and it decides).
        assert!(
            cleared * 2 > sunlit,
            "the horizon cleared {cleared} of {sunlit} sunlit rays"
        );
    }
}
