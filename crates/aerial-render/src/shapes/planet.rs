//! A planet with relief: a sphere displaced radially by a Musgrave fractal.
//!
//! **The height function.** With c the centre, R the radius and u = (x − c)/|x − c| the
//! unit direction, the ground is at radius R + H(u), where
//! H(u) = max(amplitude · f(u · R/feature_size + o), sea_level) and f is the scene's
//! [`fractal`](crate::fractal) (o is a fixed offset that keeps the lattice zeros of the
//! Perlin basis off the axes). The noise is 3-D and evaluated on the sphere of directions,
//! so the relief has no seam and nothing special happens at the poles. Without a
//! `sea_level` there is no clamp.
//!
//! **The mesh.** H is sampled at the vertices of a *cube sphere*: each of the six faces of
//! the cube [−1, 1]³ carries an N × N grid of cells in equi-angular gnomonic coordinates
//! (a_i = tan(π/4·(2i/N − 1)), the same along both axes), vertex (f, i, j) lying in the
//! direction of the face point (a_i, a_j) projected from the centre. Every grid line and
//! every cell diagonal (from (i, j) to (i+1, j+1)) is then a great circle: the cone over a
//! cell, or over a block of cells, is cut out by planes through the centre. Each cell is
//! split along its diagonal into two triangles.
//!
//! Over a triangle with vertices v₁, v₂, v₃ (relative to c, at radii R + hₖ) the surface is
//! the sphere through the three vertices of the form |p|² − L·p − K = 0 with
//! K = (R + s)², s the sea level (0 without one): L solves L·vₖ = |vₖ|² − K. In direction u
//! its radius is the positive root of ρ² − (L·u)·ρ − K = 0,
//! ρ(u) = (L·u + √((L·u)² + 4K))/2 — one root, so the ground is star-shaped about c. Two
//! triangles sharing an edge agree on it (both spheres meet the plane of the edge and c in
//! the same circle, fixed by the two shared vertices), so the surface is continuous and
//! watertight. Where all three heights equal s, L = 0 and the patch *is* the sphere R + s:
//! the sea is an exact sphere, and with `amplitude` = 0 (and no sea above 0) the planet is
//! exactly the sphere of radius R.
//!
//! **Intersection** is exact for this surface, up to rounding: per triangle, the ray meets
//! the patch sphere at the roots of a quadratic (closest-approach form, as for
//! [`Sphere`](super::Sphere)), kept if the point lies in the triangle's cone (to within
//! 10⁻⁹ in gnomonic coordinates, so shared edges never leak). Triangles are found through a
//! min–max quadtree per face: each node bounds the heights of its vertices, and with them
//! the ground's radius over its cone by a certified shell [ρ_lo, ρ_hi] (below); a ray
//! visits a node only where it is inside the node's cone, inside ρ_hi and not wholly
//! inside ρ_lo, children nearest first. A shadow ray to infinity that passes inside the
//! lowest root shell is inside the solid planet there, so blocked, and is answered
//! without the quadtree ([`Planet::crosses_core`]).
//!
//! *The shell.* Any direction in a node's cone is u = q/|q| with q = Σ wₖvₖ a convex
//! combination of vertices of the node's triangles, so L·u = Σ wₖ(|vₖ|² − K)/|q| with
//! |q| ≤ R + h_max and |q| ≥ q·m ≥ (R + h_min)·cos α (m the direction of the node's centre,
//! α its largest angle to a corner of the node). That bounds L·u, and ρ increases with L·u.
//! The bound is padded by 10⁻⁸·R plus 10⁻⁶ of the node's height range for rounding and the
//! triangle tolerance, and stored as `f32` rounded outward.
//!
//! **Accuracy.** Against the mesh: the returned distance is the nearest root to rounding
//! (tested against intersecting every triangle, 10⁻⁹ relative). Against the fractal: the
//! mesh interpolates H exactly at the vertices; between them it is off by the fractal's
//! detail finer than a cell (measured in the tests and stated in `docs/scene-format.md`).
//!
//! **Shading.** The normal comes from H itself by central differences one cell apart
//! (n ∝ u − ∇H/(R + H), ∇ the gradient over the unit sphere), so it is smooth and agrees
//! with the mesh at the scale of a cell; the sea is flat (n = u). The albedo is `ocean`
//! below the sea level, else `rock` below the snow line and `snow` above it (a smoothstep
//! over `snow_blend`), with faces steeper than `snow_slope` kept rock, as on the terrain.

use super::snow::{self, SnowCover};
use super::{Hit, Shape};
use crate::Rgb;
use crate::fractal::{Fractal, FractalError, FractalSpec};
use aerial::{DVec3, Ray};
use serde::{Deserialize, Serialize};

/// The fewest cells per cube-face edge.
pub const MIN_RESOLUTION: usize = 1;
/// The most cells per cube-face edge (1024: about 120 MiB of heights and shells).
pub const MAX_RESOLUTION: usize = 1024;

/// Tolerance (gnomonic units) on a point's cell coordinates when accepting a triangle hit.
const CONE_EPS: f64 = 1e-9;
/// Node cones are widened by this much (gnomonic units), covering `CONE_EPS`.
const NODE_PAD: f64 = 2e-9;
/// A node is entered when its parameter interval [t0, t1] has t0 − t1 ≤ this times
/// max(|t0|, |t1|, 1), so intervals closed up by rounding still count.
const SLAB_REL: f64 = 1e-12;
/// Offset added to the noise coordinates (keeps the basis's lattice zeros off the axes).
const NOISE_OFFSET: DVec3 = DVec3::new(0.3127, 0.5791, 0.1931);

/// A planet as written in a scene file. Every field may be omitted (defaults below);
/// unknown fields are errors. Lengths are in scene units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanetSpec {
    /// Centre (scene units); default `[0, 0, 0]`.
    #[serde(deserialize_with = "aerial::serde_exact::array")]
    pub center: [f64; 3],
    /// Radius R of height 0 (scene units), > 0; default 1.
    pub radius: f64,
    /// Height = `amplitude` · fractal (scene units per fractal unit); default 0.02. Any
    /// finite value; 0 is the plain sphere.
    pub amplitude: f64,
    /// The height function; default the ridged multifractal with its defaults.
    pub fractal: FractalSpec,
    /// Size on the ground of the first octave's features (scene units, > 0): the fractal
    /// is evaluated at u·R/`feature_size`; default 0.5.
    pub feature_size: f64,
    /// Cells per cube-face edge, in [1, 1024]; default 256. The mesh has
    /// 6·resolution² cells of two triangles; memory about 19 bytes per cell.
    pub resolution: usize,
    /// Height of the sea above R (scene units); lower ground is flooded to this radius and
    /// painted `ocean`. Default: no sea.
    pub sea_level: Option<f64>,
    /// Albedo below the snow line, linear RGB in [0, 1]; default `[0.22, 0.2, 0.18]`.
    #[serde(deserialize_with = "aerial::serde_exact::array")]
    pub rock: [f64; 3],
    /// Albedo above the snow line, linear RGB in [0, 1]; default `[0.9, 0.9, 0.92]`.
    #[serde(deserialize_with = "aerial::serde_exact::array")]
    pub snow: [f64; 3],
    /// Albedo of the sea, linear RGB in [0, 1]; default `[0.02, 0.05, 0.12]`.
    #[serde(deserialize_with = "aerial::serde_exact::array")]
    pub ocean: [f64; 3],
    /// Height above R where snow begins (scene units); default 0.03.
    pub snow_line: f64,
    /// Width of the rock-to-snow smoothstep, centred on `snow_line` (scene units, ≥ 0);
    /// default 0.005.
    pub snow_blend: f64,
    /// Steepest slope that holds snow (degrees from the local horizontal, in (0, 90]);
    /// 90 disables the slope rule; default 50.
    pub snow_slope: f64,
}

impl Default for PlanetSpec {
    fn default() -> Self {
        Self {
            center: [0.0; 3],
            radius: 1.0,
            amplitude: 0.02,
            fractal: FractalSpec::default(),
            feature_size: 0.5,
            resolution: 256,
            sea_level: None,
            rock: [0.22, 0.2, 0.18],
            snow: [0.9, 0.9, 0.92],
            ocean: [0.02, 0.05, 0.12],
            snow_line: 0.03,
            snow_blend: 0.005,
            snow_slope: 50.0,
        }
    }
}

/// Why a [`PlanetSpec`] was rejected.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum PlanetError {
    /// A planet field is out of range.
    #[error("planet `{field}` {rule}, got {value}")]
    BadParameter {
        /// The field's name (`"radius"`, `"resolution"`, `"rock"`, …).
        field: &'static str,
        /// The range it must lie in.
        rule: &'static str,
        /// The offending value (for colours the component).
        value: f64,
    },
    /// The `fractal` is invalid.
    #[error("planet `fractal.{}` {}, got {}", .0.field, .0.rule, .0.value)]
    Fractal(#[from] FractalError),
}

impl PlanetError {
    /// The offending field's path in the spec, e.g. `"amplitude"` or `"fractal.octaves"`.
    pub fn field(&self) -> String {
        match self {
            Self::BadParameter { field, .. } => (*field).to_owned(),
            Self::Fractal(e) => format!("fractal.{}", e.field),
        }
    }
}

fn check(ok: bool, field: &'static str, rule: &'static str, value: f64) -> Result<(), PlanetError> {
    if ok {
        Ok(())
    } else {
        Err(PlanetError::BadParameter { field, rule, value })
    }
}

/// Face f = 2k + (1 if negative): the face of the cube whose outward normal is ±e_k. Its
/// local coordinates of a point p are (n, u, v) = (±p_k, p_(k+1), p_(k+2)) (indices mod 3),
/// and its gnomonic coordinates (a, b) = (u/n, v/n).
#[inline]
fn to_face(face: usize, p: DVec3) -> DVec3 {
    let k = face / 2;
    let s = if face.is_multiple_of(2) { 1.0 } else { -1.0 };
    DVec3::new(s * p[k], p[(k + 1) % 3], p[(k + 2) % 3])
}

/// The world point with local coordinates `l` = (n, u, v) on `face` (inverse of
/// [`to_face`]).
#[inline]
fn from_face(face: usize, l: DVec3) -> DVec3 {
    let k = face / 2;
    let s = if face.is_multiple_of(2) { 1.0 } else { -1.0 };
    let mut p = DVec3::ZERO;
    p[k] = s * l.x;
    p[(k + 1) % 3] = l.y;
    p[(k + 2) % 3] = l.z;
    p
}

/// |p| with the squares summed smallest first, so that vectors with the same components
/// in another order (a vertex shared by two faces) get bit-identical lengths.
#[inline]
fn symmetric_length(p: DVec3) -> f64 {
    let mut s = [p.x * p.x, p.y * p.y, p.z * p.z];
    s.sort_by(f64::total_cmp);
    (s[0] + s[1] + s[2]).sqrt()
}

/// The positive root of ρ² − x·ρ − K = 0, without cancellation for either sign of x.
#[inline]
fn radial_root(x: f64, k: f64) -> f64 {
    let s = (x * x + 4.0 * k).sqrt();
    if x >= 0.0 {
        0.5 * (x + s)
    } else {
        2.0 * k / (s - x)
    }
}

/// The largest f32 ≤ x.
fn f32_down(x: f64) -> f32 {
    let y = x as f32;
    if f64::from(y) > x { y.next_down() } else { y }
}

/// The smallest f32 ≥ x.
fn f32_up(x: f64) -> f32 {
    let y = x as f32;
    if f64::from(y) < x { y.next_up() } else { y }
}

/// The interval of t where `alpha + beta·t ≥ 0`, intersected into `[lo, hi]`.
#[inline]
fn half_line(alpha: f64, beta: f64, lo: &mut f64, hi: &mut f64) {
    if beta > 0.0 {
        *lo = lo.max(-alpha / beta);
    } else if beta < 0.0 {
        *hi = hi.min(-alpha / beta);
    } else if alpha < 0.0 {
        *lo = f64::INFINITY;
    }
}

/// The parameters where the ray o + t·d (|d| = 1) meets the sphere |p − c| = r, nearest
/// first (closest-approach form).
#[inline]
fn ball(o: DVec3, d: DVec3, c: DVec3, r: f64) -> Option<(f64, f64)> {
    let v = o - c;
    let tc = -d.dot(v);
    let closest = (v + tc * d).length();
    let h2 = (r - closest) * (r + closest);
    if h2 < 0.0 || h2.is_nan() {
        return None;
    }
    let h = h2.sqrt();
    Some((tc - h, tc + h))
}

/// One cell's corners (i, j), (i+1, j), (i, j+1), (i+1, j+1): positions relative to the
/// centre and heights.
struct Cell {
    at: (usize, usize),
    v: [DVec3; 4],
    h: [f64; 4],
}

/// Where a ray met the mesh.
#[derive(Clone, Copy, Debug)]
struct MeshHit {
    t: f64,
}

/// The ray in a face's local coordinates, with the search window.
struct LocalRay {
    /// Origin relative to the centre, world axes.
    o: DVec3,
    d: DVec3,
    /// Origin and direction in the face's (n, u, v).
    lo: DVec3,
    ld: DVec3,
    /// The far end of the search window.
    limit: f64,
    /// The ray's closest approach to the centre: its parameter and distance.
    tc: f64,
    rc: f64,
}

impl LocalRay {
    fn new(face: usize, o: DVec3, d: DVec3, limit: f64) -> Self {
        let tc = -d.dot(o);
        Self {
            o,
            d,
            lo: to_face(face, o),
            ld: to_face(face, d),
            limit,
            tc,
            rc: (o + tc * d).length(),
        }
    }

    /// Where the ray meets the sphere of radius r about the centre, nearest first.
    #[inline]
    fn shell(&self, r: f64) -> Option<(f64, f64)> {
        let h2 = (r - self.rc) * (r + self.rc);
        (h2 >= 0.0).then(|| {
            let h = h2.sqrt();
            (self.tc - h, self.tc + h)
        })
    }
}

/// A relief planet, ready to intersect. Immutable and `Sync`.
pub struct Planet {
    spec: PlanetSpec,
    center: DVec3,
    radius: f64,
    /// K = (R + s)².
    k: f64,
    /// The sea level s (0 without a sea), as used in the heights.
    sea: Option<f64>,
    fractal: Fractal,
    /// R / feature_size.
    frequency: f64,
    /// N, cells per face edge.
    n: usize,
    /// Gnomonic coordinate a_i of grid line i, i in 0..=N; exactly ±1 at the ends.
    grid: Vec<f64>,
    /// Heights per face, (N+1)² each, row-major in j: face·(N+1)² + j·(N+1) + i.
    heights: Vec<f64>,
    /// Level k of the quadtree (k = 0: cells) holds, per face, side_k² nodes of
    /// [ρ_lo − R, ρ_hi − R] as outward-rounded f32; side_k = ⌈N/2^k⌉.
    levels: Vec<Vec<[f32; 2]>>,
    /// The loosest of the six faces' shells, [ρ_lo − R, ρ_hi − R].
    top: [f64; 2],
    /// The largest |coordinate| of the bounding box: the planet's part of
    /// [`Hit::scale`], taken once.
    extent: f64,
    cover: SnowCover,
    ocean: Rgb,
}

impl std::fmt::Debug for Planet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Planet")
            .field("spec", &self.spec)
            .finish_non_exhaustive()
    }
}

impl Planet {
    /// Validates `spec`, samples the fractal at the 6·(N+1)² vertices (on all available
    /// cores) and builds the shells. Deterministic. N = 512 takes about 0.8 s on two cores
    /// with eight or nine octaves (`examples/planet_accuracy.rs`), N = 256 a quarter of that.
    ///
    /// # Errors
    /// [`PlanetError::BadParameter`] naming the first bad field: a non-finite value
    /// anywhere; `radius` ≤ 0; `feature_size` ≤ 0; `resolution` outside [1, 1024]; a colour
    /// component outside [0, 1]; `snow_blend` < 0; `snow_slope` outside (0, 90]; relief
    /// (|amplitude|·the fractal's bound, or |sea_level|) reaching half the radius.
    /// [`PlanetError::Fractal`] for an invalid `fractal`.
    pub fn new(spec: &PlanetSpec) -> Result<Self, PlanetError> {
        for v in spec.center {
            check(v.is_finite(), "center", "must be finite", v)?;
        }
        check(
            spec.radius.is_finite() && spec.radius > 0.0,
            "radius",
            "must be finite and > 0",
            spec.radius,
        )?;
        check(
            spec.amplitude.is_finite(),
            "amplitude",
            "must be finite",
            spec.amplitude,
        )?;
        check(
            spec.feature_size.is_finite() && spec.feature_size > 0.0,
            "feature_size",
            "must be finite and > 0",
            spec.feature_size,
        )?;
        check(
            (MIN_RESOLUTION..=MAX_RESOLUTION).contains(&spec.resolution),
            "resolution",
            "must be in [1, 1024]",
            spec.resolution as f64,
        )?;
        let bad = |(field, rule, value)| PlanetError::BadParameter { field, rule, value };
        let cover = SnowCover::new(
            spec.rock,
            spec.snow,
            spec.snow_line,
            spec.snow_blend,
            spec.snow_slope,
        )
        .map_err(bad)?;
        let ocean = snow::colour(spec.ocean, "ocean").map_err(bad)?;
        if let Some(s) = spec.sea_level {
            check(s.is_finite(), "sea_level", "must be finite", s)?;
            check(
                s.abs() < 0.5 * spec.radius,
                "sea_level",
                "must be less than half the radius in magnitude",
                s,
            )?;
        }
        let fractal = Fractal::new(&spec.fractal)?;
        let frequency = spec.radius / spec.feature_size;
        check(
            frequency.is_finite(),
            "feature_size",
            "is so small against the radius that the noise frequency overflows",
            spec.feature_size,
        )?;
        check(
            spec.amplitude.abs() * fractal.bound() < 0.5 * spec.radius,
            "amplitude",
            "times the fractal's bound must be less than half the radius",
            spec.amplitude,
        )?;
        let n = spec.resolution;
        let quarter = std::f64::consts::FRAC_PI_4;
        let mut grid: Vec<f64> = (0..=n)
            .map(|i| (quarter * (2.0 * i as f64 / n as f64 - 1.0)).tan())
            .collect();
        // Exactly symmetric, exactly ±1 at the ends and 0 in the middle.
        for i in 0..=n / 2 {
            let a = if i == 0 { -1.0 } else { grid[i] };
            grid[i] = a;
            grid[n - i] = -a;
        }
        if n.is_multiple_of(2) {
            grid[n / 2] = 0.0;
        }
        let radius = spec.radius;
        let sea = spec.sea_level;
        let s = sea.unwrap_or(0.0);
        let mut planet = Self {
            spec: spec.clone(),
            center: DVec3::from(spec.center),
            radius,
            k: (radius + s) * (radius + s),
            sea,
            fractal,
            frequency,
            n,
            grid,
            heights: Vec::new(),
            levels: Vec::new(),
            top: [0.0; 2],
            extent: 0.0,
            cover,
            ocean,
        };
        planet.heights = planet.sample_heights();
        planet.levels = planet.build_levels();
        let roots = planet.levels.last().expect("at least one level");
        planet.top = roots
            .iter()
            .fold([f64::INFINITY, f64::NEG_INFINITY], |t, r| {
                [t[0].min(f64::from(r[0])), t[1].max(f64::from(r[1]))]
            });
        planet.extent = super::box_scale(planet.bounding_box().expect("a planet is bounded"));
        Ok(planet)
    }

    /// The spec this planet was built from.
    pub fn spec(&self) -> &PlanetSpec {
        &self.spec
    }

    /// Cells per cube-face edge, N.
    pub fn resolution(&self) -> usize {
        self.n
    }

    /// K = (R + s)² of the patch spheres |p − c|² − L·(p − c) − K = 0 (s the sea level, 0
    /// without a sea).
    pub fn patch_constant(&self) -> f64 {
        self.k
    }

    /// The height function H(u) (scene units above the radius) at unit direction `u`,
    /// before the sea clamp when `flood` is false.
    pub fn height(&self, u: DVec3, flood: bool) -> f64 {
        let p = u * self.frequency + NOISE_OFFSET;
        let h = self.spec.amplitude * self.fractal.value(p);
        match self.sea {
            Some(s) if flood => h.max(s),
            _ => h,
        }
    }

    /// The unit direction of grid vertex (i, j) of `face` (both in 0..=N).
    fn direction(&self, face: usize, i: usize, j: usize) -> DVec3 {
        let p = from_face(face, DVec3::new(1.0, self.grid[i], self.grid[j]));
        p / symmetric_length(p)
    }

    #[inline]
    fn h(&self, face: usize, i: usize, j: usize) -> f64 {
        let m = self.n + 1;
        self.heights[face * m * m + j * m + i]
    }

    /// World position of vertex (i, j) of `face` (face in 0..6 as ±x, ±y, ±z; i, j in
    /// 0..=N), at radius R + H. `None` out of range. Vertices on a cube edge are shared
    /// bit for bit by the faces that meet there.
    pub fn vertex(&self, face: usize, i: usize, j: usize) -> Option<DVec3> {
        (face < 6 && i <= self.n && j <= self.n)
            .then(|| self.center + self.direction(face, i, j) * (self.radius + self.h(face, i, j)))
    }

    fn sample_heights(&self) -> Vec<f64> {
        let m = self.n + 1;
        let mut heights = vec![0.0; 6 * m * m];
        super::fill_in_parallel(&mut heights, |k, h| {
            let (face, j, i) = (k / (m * m), (k / m) % m, k % m);
            *h = self.height(self.direction(face, i, j), true);
        });
        heights
    }

    /// Cells covered by node (x, y) of level `level`, as grid-line ranges [i0, i1].
    #[inline]
    fn node_span(&self, level: usize, x: usize, y: usize) -> (usize, usize, usize, usize) {
        let (i0, j0) = (x << level, y << level);
        let (i1, j1) = (
            ((x + 1) << level).min(self.n),
            ((y + 1) << level).min(self.n),
        );
        (i0, i1, j0, j1)
    }

    #[inline]
    fn side(&self, level: usize) -> usize {
        self.n.div_ceil(1 << level)
    }

    /// [ρ_lo − R, ρ_hi − R] over the cone of grid lines [i0, i1] × [j0, j1] of `face`,
    /// given the range [h_min, h_max] of the heights of its vertices (see the module notes).
    fn shell(&self, face: usize, span: (usize, usize, usize, usize), hr: [f64; 2]) -> [f32; 2] {
        let (i0, i1, j0, j1) = span;
        let corners = [
            self.direction(face, i0, j0),
            self.direction(face, i1, j0),
            self.direction(face, i0, j1),
            self.direction(face, i1, j1),
        ];
        let m = corners.iter().copied().sum::<DVec3>().normalize();
        let cos_alpha = corners
            .iter()
            .map(|c| c.dot(m))
            .fold(f64::INFINITY, f64::min)
            .min(1.0);
        let r = self.radius;
        let (r_min, r_max) = (r + hr[0], r + hr[1]);
        let base = self.k.sqrt();
        let c = |h: f64| (h - (base - r)) * (r + h + base);
        let (c_min, c_max) = (c(hr[0]), c(hr[1]));
        let (q_lo, q_hi) = (r_min * cos_alpha, r_max);
        let x_lo = c_min / if c_min >= 0.0 { q_hi } else { q_lo };
        let x_hi = c_max / if c_max >= 0.0 { q_lo } else { q_hi };
        let pad = 1e-8 * r + 1e-6 * (hr[1] - hr[0]);
        [
            f32_down(radial_root(x_lo, self.k) - r - pad),
            f32_up(radial_root(x_hi, self.k) - r + pad),
        ]
    }

    fn build_levels(&self) -> Vec<Vec<[f32; 2]>> {
        let n = self.n;
        // Height ranges per node, level by level.
        let mut ranges: Vec<[f64; 2]> = Vec::with_capacity(6 * n * n);
        for face in 0..6 {
            for j in 0..n {
                for i in 0..n {
                    let hs = [
                        self.h(face, i, j),
                        self.h(face, i + 1, j),
                        self.h(face, i, j + 1),
                        self.h(face, i + 1, j + 1),
                    ];
                    ranges.push([
                        hs.iter().copied().fold(f64::INFINITY, f64::min),
                        hs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                    ]);
                }
            }
        }
        let mut levels = Vec::new();
        let mut level = 0;
        loop {
            let side = self.side(level);
            // In parallel: the finest level has 6·N² shells.
            let mut shells = vec![[0.0f32; 2]; 6 * side * side];
            super::fill_in_parallel(&mut shells, |idx, shell| {
                let face = idx / (side * side);
                let (y, x) = ((idx % (side * side)) / side, idx % side);
                *shell = self.shell(face, self.node_span(level, x, y), ranges[idx]);
            });
            levels.push(shells);
            if side == 1 {
                break;
            }
            let up = self.side(level + 1);
            let mut next = vec![[f64::INFINITY, f64::NEG_INFINITY]; 6 * up * up];
            for (idx, r) in ranges.iter().enumerate() {
                let face = idx / (side * side);
                let (y, x) = ((idx % (side * side)) / side, idx % side);
                let p = &mut next[face * up * up + (y / 2) * up + x / 2];
                p[0] = p[0].min(r[0]);
                p[1] = p[1].max(r[1]);
            }
            ranges = next;
            level += 1;
        }
        levels
    }

    /// The parameter window [t0, t1] ⊂ [t_lo, t_hi] where the ray is inside the cone of
    /// the whole `face` (widened by `NODE_PAD`).
    fn face_window(&self, ray: &LocalRay, t_lo: f64, t_hi: f64) -> (f64, f64) {
        let (a0, a1) = (-1.0 - NODE_PAD, 1.0 + NODE_PAD);
        let (o, d) = (ray.lo, ray.ld);
        let (mut t0, mut t1) = (t_lo, t_hi);
        half_line(o.y - a0 * o.x, d.y - a0 * d.x, &mut t0, &mut t1);
        half_line(a1 * o.x - o.y, a1 * d.x - d.y, &mut t0, &mut t1);
        half_line(o.z - a0 * o.x, d.z - a0 * d.x, &mut t0, &mut t1);
        half_line(a1 * o.x - o.z, a1 * d.x - d.z, &mut t0, &mut t1);
        (t0, t1)
    }

    /// Whether the window [t0, t1] of the ray can meet the ground of node (x, y): it must
    /// reach inside the node's outer sphere and not lie wholly inside its inner one (where
    /// there is no ground). |p(t)|² = r_c² + (t − t_c)² is smallest at the window's point
    /// nearest t_c and largest at one of its ends, so no square root is taken.
    fn in_shell(
        &self,
        ray: &LocalRay,
        face: usize,
        level: usize,
        (x, y): (usize, usize),
        (t0, t1): (f64, f64),
    ) -> bool {
        let side = self.side(level);
        let [lo, hi] = self.levels[level][face * side * side + y * side + x];
        let r2 = |t: f64| {
            let s = t - ray.tc;
            ray.rc * ray.rc + s * s
        };
        let outer = self.radius + f64::from(hi);
        let inner = self.radius + f64::from(lo);
        r2(ray.tc.clamp(t0, t1.max(t0))) <= outer * outer && r2(t0).max(r2(t1)) >= inner * inner
    }

    /// The two halves of `window` on either side of the plane through the centre holding
    /// grid line `line` (u = a·n in `pick`'s coordinate: u = y for columns, z for rows),
    /// each widened by `NODE_PAD` — the same half-planes the children's own cones have.
    fn split(
        &self,
        ray: &LocalRay,
        line: usize,
        rows: bool,
        window: (f64, f64),
    ) -> [(f64, f64); 2] {
        let a = self.grid[line];
        let (ou, du) = if rows {
            (ray.lo.z, ray.ld.z)
        } else {
            (ray.lo.y, ray.ld.y)
        };
        let (alpha, beta) = (ou - a * ray.lo.x, du - a * ray.ld.x);
        let (pa, pb) = (NODE_PAD * ray.lo.x, NODE_PAD * ray.ld.x);
        let mut below = window;
        half_line(pa - alpha, pb - beta, &mut below.0, &mut below.1);
        let mut above = window;
        half_line(pa + alpha, pb + beta, &mut above.0, &mut above.1);
        [below, above]
    }

    /// The corners of cell (i, j) of `face`.
    fn cell(&self, face: usize, (i, j): (usize, usize)) -> Cell {
        let at = [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)];
        let h = at.map(|(a, b)| self.h(face, a, b));
        let mut v = [DVec3::ZERO; 4];
        for (k, &(a, b)) in at.iter().enumerate() {
            v[k] = self.direction(face, a, b) * (self.radius + h[k]);
        }
        Cell { at: (i, j), v, h }
    }

    /// The nearest root in (t_lo, t_hi) of the ray with the patch over one triangle of
    /// `cell`, `upper` choosing which: lower {00, 10, 11}, upper {00, 11, 01}.
    fn triangle(
        &self,
        ray: &LocalRay,
        cell: &Cell,
        upper: bool,
        t_lo: f64,
        t_hi: f64,
    ) -> Option<f64> {
        let (i, j) = cell.at;
        let pick = if upper { [0, 3, 2] } else { [0, 1, 3] };
        let r = self.radius;
        let base = self.k.sqrt();
        let h = pick.map(|k| cell.h[k]);
        let v = pick.map(|k| cell.v[k]);
        // L·v₁ = c₁, L·(v₂ − v₁) = c₂ − c₁, L·(v₃ − v₁) = c₃ − c₁, with
        // cₖ = (R + hₖ)² − K = (hₖ − s)(R + hₖ + R + s), by Cramer's rule.
        let c1 = (h[0] - (base - r)) * (r + h[0] + base);
        let dc2 = (h[1] - h[0]) * (2.0 * r + h[0] + h[1]);
        let dc3 = (h[2] - h[0]) * (2.0 * r + h[0] + h[2]);
        let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
        let n12 = e1.cross(e2);
        let det = v[0].dot(n12);
        let l = (c1 * n12 + dc2 * e2.cross(v[0]) + dc3 * v[0].cross(e1)) / det;
        let centre = 0.5 * l;
        let rho = (self.k + centre.length_squared()).sqrt();
        let (r0, r1) = ball(ray.o, ray.d, centre, rho)?;
        let (ga0, ga1) = (self.grid[i], self.grid[i + 1]);
        let (gb0, gb1) = (self.grid[j], self.grid[j + 1]);
        let inside = |t: f64| {
            let p = ray.lo + t * ray.ld;
            if p.x <= 0.0 {
                return false;
            }
            let (a, b) = (p.y / p.x, p.z / p.x);
            if a < ga0 - CONE_EPS || a > ga1 + CONE_EPS || b < gb0 - CONE_EPS || b > gb1 + CONE_EPS
            {
                return false;
            }
            // Side of the diagonal from (ga0, gb0) to (ga1, gb1): > 0 below (lower).
            let (da, db) = (ga1 - ga0, gb1 - gb0);
            let side = ((a - ga0) * db - (b - gb0) * da) / da.hypot(db);
            if upper {
                side <= CONE_EPS
            } else {
                side >= -CONE_EPS
            }
        };
        [r0, r1]
            .into_iter()
            .find(|&t| t > t_lo && t < t_hi && inside(t))
    }

    /// Depth-first, nearest-first walk of one node, given the window of the ray inside its
    /// cone; updates `best`. Returns true to stop (an occlusion query found a hit). Each
    /// node splits its window at its children's two dividing planes (kd-tree fashion), so a
    /// child costs only its shell test.
    #[allow(clippy::too_many_arguments)]
    fn visit(
        &self,
        ray: &LocalRay,
        face: usize,
        level: usize,
        node: (usize, usize),
        window: (f64, f64),
        t_lo: f64,
        best: &mut Option<MeshHit>,
        any: bool,
    ) -> bool {
        let t_hi = best.map_or(ray.limit, |b| b.t);
        let (w0, w1) = (window.0, window.1.min(t_hi));
        let slack = SLAB_REL * w0.abs().max(w1.abs()).max(1.0);
        if w0 > w1 + slack || !self.in_shell(ray, face, level, node, (w0, w1)) {
            return false;
        }
        if level == 0 {
            let cell = self.cell(face, node);
            for upper in [false, true] {
                let t_hi = best.map_or(ray.limit, |b| b.t);
                if let Some(t) = self.triangle(ray, &cell, upper, t_lo, t_hi) {
                    *best = Some(MeshHit { t });
                    if any {
                        return true;
                    }
                }
            }
            return false;
        }
        let child_side = self.side(level - 1);
        let (cx, cy) = (2 * node.0, 2 * node.1);
        let whole = [(w0, w1), (f64::INFINITY, f64::NEG_INFINITY)];
        let cols = if cx + 1 < child_side {
            self.split(ray, (cx + 1) << (level - 1), false, (w0, w1))
        } else {
            whole
        };
        let rows = if cy + 1 < child_side {
            self.split(ray, (cy + 1) << (level - 1), true, (w0, w1))
        } else {
            whole
        };
        let mut children: [(f64, f64, (usize, usize)); 4] =
            [(f64::INFINITY, f64::NEG_INFINITY, (0, 0)); 4];
        let mut count = 0;
        for (dy, row) in rows.iter().enumerate() {
            for (dx, col) in cols.iter().enumerate() {
                let (a, b) = (row.0.max(col.0), row.1.min(col.1));
                if a <= b + slack {
                    children[count] = (a, b, (cx + dx, cy + dy));
                    count += 1;
                }
            }
        }
        let children = &mut children[..count];
        children.sort_by(|a, b| a.0.total_cmp(&b.0));
        for &(a, b, child) in children.iter() {
            if best.is_some_and(|h| a > h.t) {
                break;
            }
            if self.visit(ray, face, level - 1, child, (a, b), t_lo, best, any) {
                return true;
            }
        }
        false
    }

    fn trace(&self, ray: &Ray, t_min: f64, t_max: f64, any: bool) -> Option<MeshHit> {
        let o = ray.origin() - self.center;
        let d = ray.direction();
        let top = self.levels.len() - 1;
        // The whole planet's shell first: most shadow rays from the air pass above it.
        let (hi, lo) = (self.top[1], self.top[0]);
        let whole = LocalRay::new(0, o, d, t_max);
        match (whole.shell(self.radius + hi), whole.shell(self.radius + lo)) {
            (None, _) => return None,
            (Some((s0, s1)), _) if s1 <= t_min || s0 >= t_max => return None,
            (_, Some((u0, u1))) if u0 < t_min && t_max < u1 => return None,
            _ => {}
        }
        let mut faces: [((f64, f64), usize); 6] = [((f64::INFINITY, 0.0), 0); 6];
        let mut count = 0;
        let mut locals: [Option<LocalRay>; 6] = Default::default();
        for (face, local) in locals.iter_mut().enumerate() {
            let lr = LocalRay::new(face, o, d, t_max);
            let window = self.face_window(&lr, t_min, t_max);
            let slack = SLAB_REL * window.0.abs().max(window.1.abs()).max(1.0);
            if window.0 <= window.1 + slack {
                faces[count] = (window, face);
                count += 1;
                *local = Some(lr);
            }
        }
        let faces = &mut faces[..count];
        faces.sort_by(|a, b| a.0.0.total_cmp(&b.0.0));
        let mut best = None;
        for &(window, face) in faces.iter() {
            if best.is_some_and(|b: MeshHit| window.0 > b.t) {
                break;
            }
            let lr = locals[face].as_ref().expect("set above");
            if self.visit(lr, face, top, (0, 0), window, t_min, &mut best, any) {
                break;
            }
        }
        best
    }

    /// The nearest hit by testing every triangle of the mesh, without the quadtree (slow:
    /// for tests and measurements).
    pub fn intersect_every_triangle(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<f64> {
        let o = ray.origin() - self.center;
        let d = ray.direction();
        let mut best: Option<f64> = None;
        for face in 0..6 {
            let lr = LocalRay::new(face, o, d, t_max);
            for j in 0..self.n {
                for i in 0..self.n {
                    let cell = self.cell(face, (i, j));
                    for upper in [false, true] {
                        let hi = best.unwrap_or(t_max);
                        if let Some(t) = self.triangle(&lr, &cell, upper, t_min, hi) {
                            best = Some(t);
                        }
                    }
                }
            }
        }
        best
    }

    /// The ground's radius (relative to the centre) on the mesh in unit direction `u`,
    /// from the patch formula ρ(u) = (L·u + √((L·u)² + 4K))/2 of the triangle whose cone
    /// holds u (found by point location, not by a ray).
    pub fn mesh_radius(&self, u: DVec3) -> f64 {
        let face = {
            let a = u.abs();
            let k = if a.x >= a.y && a.x >= a.z {
                0
            } else if a.y >= a.z {
                1
            } else {
                2
            };
            2 * k + usize::from(u[k] < 0.0)
        };
        let l = to_face(face, u);
        let (a, b) = (l.y / l.x, l.z / l.x);
        let locate = |g: f64| {
            let i = self.grid.partition_point(|&x| x <= g).saturating_sub(1);
            i.min(self.n - 1)
        };
        let (i, j) = (locate(a), locate(b));
        let (ga0, ga1, gb0, gb1) = (
            self.grid[i],
            self.grid[i + 1],
            self.grid[j],
            self.grid[j + 1],
        );
        let upper = (a - ga0) * (gb1 - gb0) < (b - gb0) * (ga1 - ga0);
        let corners = if upper {
            [(i, j), (i + 1, j + 1), (i, j + 1)]
        } else {
            [(i, j), (i + 1, j), (i + 1, j + 1)]
        };
        let v =
            corners.map(|(a, b)| self.direction(face, a, b) * (self.radius + self.h(face, a, b)));
        let c = v.map(|v| v.length_squared() - self.k);
        // Solve L·vₖ = cₖ directly (Cramer on the vertices themselves).
        let det = v[0].dot(v[1].cross(v[2]));
        let lvec =
            (c[0] * v[1].cross(v[2]) + c[1] * v[2].cross(v[0]) + c[2] * v[0].cross(v[1])) / det;
        radial_root(lvec.dot(u), self.k)
    }

    fn albedo(&self, height: f64, cos_slope: f64) -> Rgb {
        if self.sea.is_some_and(|s| height < s) {
            self.ocean
        } else {
            self.cover.albedo(height, cos_slope)
        }
    }

    fn shade(&self, ray: &Ray, t: f64) -> Option<Hit> {
        let point = ray.at(t);
        let u = (point - self.center).normalize();
        let height = self.height(u, false);
        let flooded = self.sea.is_some_and(|s| height < s);
        let normal = if flooded || self.spec.amplitude == 0.0 {
            u
        } else {
            // Central differences one cell (π/(2N) radians) apart on the unit sphere.
            let delta = std::f64::consts::FRAC_PI_2 / self.n as f64;
            let t1 = u.any_orthonormal_vector();
            let t2 = u.cross(t1);
            let at = |dir: DVec3| self.height((u + delta * dir).normalize(), true);
            let g1 = (at(t1) - at(-t1)) / (2.0 * delta);
            let g2 = (at(t2) - at(-t2)) / (2.0 * delta);
            let r = self.radius + height.max(self.sea.unwrap_or(f64::NEG_INFINITY));
            (u - (g1 * t1 + g2 * t2) / r).normalize()
        };
        let albedo = self.albedo(height, normal.dot(u));
        let ok = t.is_finite() && point.is_finite() && normal.is_finite();
        ok.then_some(Hit {
            t,
            point,
            normal,
            albedo,
            scale: super::hit_scale(ray, self.extent),
        })
    }
}

impl Shape for Planet {
    /// The cube around the sphere of radius R + (the highest shell of the quadtree's
    /// roots), outside which the tracer finds no hit.
    fn bounding_box(&self) -> Option<(DVec3, DVec3)> {
        let r = DVec3::splat(self.radius + self.top[1].max(0.0));
        Some((self.center - r, self.center + r))
    }

    fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<Hit> {
        let hit = self.trace(ray, t_min, t_max, false)?;
        self.shade(ray, hit.t)
    }

    /// A ray to infinity that passes inside the ground's inner sphere is answered without
    /// the quadtree ([`Planet::crosses_core`]); the others are traced.
    fn occludes(&self, ray: &Ray, t_min: f64, t_max: f64) -> bool {
        (t_max == f64::INFINITY && self.crosses_core(ray, t_min))
            || self.trace(ray, t_min, t_max, true).is_some()
    }
}

impl Planet {
    /// Whether `ray`, unbounded, certainly meets the ground after `t_min`: at its closest
    /// approach to the centre, after `t_min`, it is inside the sphere of radius R + ρ_lo
    /// (the least of the quadtree roots' certified shells, below the ground everywhere by
    /// at least its padding of 10⁻⁸·R), so inside the solid planet; going on to infinity
    /// it leaves it, and the watertight mesh has a hit where it does, wherever it began.
    /// (The margin 10⁻¹²·R on both tests is far above the rounding of the closest
    /// approach and far below the shell's padding.) A shadow ray from the air on the
    /// planet's night side, most of them in a scene such as `planet-shadowed`, costs a
    /// dot product instead of a descent to the first triangle. (The margin covers the
    /// rounding of the approach for origins within ~10⁴·R of the centre; farther, the
    /// shell's own padding still does, up to ~10⁸·R.) Public for the tests that check it
    /// against the brute force.
    pub fn crosses_core(&self, ray: &Ray, t_min: f64) -> bool {
        let o = ray.origin() - self.center;
        let d = ray.direction();
        let tc = -d.dot(o);
        let margin = 1e-12 * self.radius;
        let core = self.radius + self.top[0] - margin;
        tc > t_min + margin && core > 0.0 && (o + tc * d).length() < core
    }
}
