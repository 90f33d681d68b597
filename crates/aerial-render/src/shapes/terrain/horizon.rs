//! A terrain's horizon toward one distant light: for every point of a grid of strips and
//! bins aligned with the light, a height above which the shadow ray toward the light
//! certainly meets no triangle. It answers most shadow rays from the air at once (the
//! single-scattering march casts hundreds per camera ray, almost all of them lit and
//! each a full descent through the quadtree otherwise); the rest are traced.
//!
//! **Construction**, in grid space (cells of unit size, heights w above `base`). Let ĝ be
//! the light's horizontal direction there and r the rise per unit of horizontal travel
//! toward it (r = l_z/|g|, g = (l_x/Δx, l_y/Δy)). Coordinates s = (u, v)·ĝ along the light
//! and q = (u, v)·n̂ across it (n̂ ⊥ ĝ) cut the plane into strips of width c across and bins
//! of length c along (c ≥ 1 cells, so that at most ~4·10⁶ bins are stored). A shadow ray
//! keeps its q, so it stays in its strip, and rises r·c per bin it crosses. With M(b) the
//! greatest vertex height of every cell that meets bin b of a strip (each bin widened by δ
//! on every side), a point of bin b at height w reaches bin b + j (j ≥ 1) having travelled
//! more than (j − 1)·c − 2δ ≥ (j − 1)·c·(1 − 2δ) horizontally (j ≥ 2; for j = 1 it has not
//! descended), so its ray is above every triangle it passes over if
//!
//! w > E(b) = max(M(b), F(b + 1)),  F(b) = max(M(b), F(b + 1) − d),  F(B) = −∞,
//! d = r·c·(1 − 2δ),
//!
//! F(b) being max_j [M(b + j) − j·d]. Points upstream of the grid (s before the first bin)
//! take E of the first bin (they travel farther); points past the last bin, or outside
//! every strip, are lit (their rays never pass over the grid).
//!
//! **Margins.** δ = 10⁻⁶ cells covers the rounding of s and q (below 10⁻¹¹ cells for the
//! points this answers: within 2N cells of the grid); a cell first met in bin b + j ≥ b + 2
//! is passed over only beyond that bin's widened start, a rise of r·δ more than d counts.
//! E is raised by 10⁻⁶ of the heights' range plus 10⁻⁷ of their magnitude and rounded up
//! to `f32`. In height, that covers what lets the trace accept a hit a little above its
//! triangles: their acceptance tolerance (10⁻¹⁰ cells, at most 2.2·10⁻¹⁰ of the range)
//! and the rounding of its plane test (~10⁻¹⁵ of the heights' magnitude plus ~2·10⁻¹¹ of
//! the range). So where this says lit, [`Heightfield::trace`] finds no hit (tested
//! against it on random points, directions and terrains).

use super::heightfield::Heightfield;
use aerial::{DVec3, Ray};

/// Widening of every strip and bin, in cells (see the module's margins).
const DELTA: f64 = 1e-6;
/// The most bins stored per light (~16 MiB of `f32`); coarser strips beyond.
const MAX_BINS: f64 = 4.0e6;

/// The horizon of a [`Heightfield`] toward one distant light (see the module).
pub(super) struct Horizon {
    /// The unit direction toward the light, as [`Ray::new`] normalises it: the shadow
    /// rays this answers have exactly this direction.
    toward: DVec3,
    /// ĝ and n̂ in grid space.
    along: [f64; 2],
    across: [f64; 2],
    /// s and q of the first bin's and first strip's start (widened by δ).
    s0: f64,
    q0: f64,
    /// 1/c.
    inv_size: f64,
    strips: usize,
    bins: usize,
    /// E per strip (row) and bin, padded and rounded up; −∞ where no terrain lies ahead.
    clear: Vec<f32>,
}

impl Horizon {
    /// The horizon of `field` toward a distant light in direction `toward`; `None` when
    /// the light is not above the horizon (l_z ≤ 0) or `toward` is not finite and
    /// non-zero (every shadow ray is then traced).
    pub fn new(field: &Heightfield, toward: DVec3) -> Option<Self> {
        Self::with_most_bins(field, toward, MAX_BINS)
    }

    /// [`Horizon::new`] storing at most about `most` bins (coarser strips beyond).
    fn with_most_bins(field: &Heightfield, toward: DVec3, most: f64) -> Option<Self> {
        let toward = Ray::new(DVec3::ZERO, toward).ok()?.direction();
        // (A NaN component was refused by `Ray::new`.)
        if toward.z <= 0.0 {
            return None;
        }
        let n = field.n();
        let cells = (n - 1) as f64;
        let [gx, gy, _] = field.direction_to_grid(toward);
        let g = [gx, gy];
        let length = g[0].hypot(g[1]);
        if !length.is_finite() {
            return None;
        }
        // Straight up: any orientation, and no bin is reached from another.
        let (along, rise) = if length > 0.0 {
            ([g[0] / length, g[1] / length], toward.z / length)
        } else {
            ([1.0, 0.0], f64::INFINITY)
        };
        let across = [-along[1], along[0]];
        let corners = [[0.0, 0.0], [cells, 0.0], [0.0, cells], [cells, cells]];
        let project = |axis: [f64; 2]| {
            let values = corners.map(|[u, v]| u * axis[0] + v * axis[1]);
            let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (lo - DELTA, hi + DELTA)
        };
        let ((s_lo, s_hi), (q_lo, q_hi)) = (project(along), project(across));
        let size = ((s_hi - s_lo) * (q_hi - q_lo) / most)
            .sqrt()
            .ceil()
            .max(1.0);
        let bins = ((s_hi - s_lo) / size).ceil() as usize;
        let strips = ((q_hi - q_lo) / size).ceil() as usize;

        // The last cell's index along each axis.
        let last = n - 2;
        let [lo, hi] = field.range();
        let pad = 1e-6 * (hi - lo) + 1e-7 * lo.abs().max(hi.abs());
        let drop = rise * size * (1.0 - 2.0 * DELTA);
        let mut clear = vec![f32::NEG_INFINITY; strips * bins];
        let mut rows: Vec<&mut [f32]> = clear.chunks_mut(bins).collect();
        crate::shapes::fill_in_parallel(&mut rows, |k, row| {
            let q = [
                q_lo + k as f64 * size - DELTA,
                q_lo + (k + 1) as f64 * size + DELTA,
            ];
            // F(b + 1) while bin b is filled, from the last bin back.
            let mut ahead = f64::NEG_INFINITY;
            for (b, e) in row.iter_mut().enumerate().rev() {
                let s = [
                    s_lo + b as f64 * size - DELTA,
                    s_lo + (b + 1) as f64 * size + DELTA,
                ];
                let highest = region_max(field, last, along, across, s, q);
                let bound = highest.max(ahead);
                *e = if bound == f64::NEG_INFINITY {
                    f32::NEG_INFINITY
                } else {
                    ((bound + pad) as f32).next_up()
                };
                ahead = highest.max(ahead - drop);
            }
        });
        Some(Self {
            toward,
            along,
            across,
            s0: s_lo,
            q0: q_lo,
            inv_size: 1.0 / size,
            strips,
            bins,
            clear,
        })
    }

    /// The unit direction toward the light that this horizon answers for.
    pub fn toward(&self) -> DVec3 {
        self.toward
    }

    /// Whether the ray from `point` toward the light certainly passes above every
    /// triangle of `field`, the heightfield this horizon was built for (`false`: not
    /// known, trace it). Points farther than 2N cells from the grid, or not finite, are
    /// not known.
    #[inline]
    pub fn lit(&self, field: &Heightfield, point: DVec3) -> bool {
        let [u, v, w] = field.to_grid(point);
        let cells = (field.n() - 1) as f64;
        let near = -2.0 * cells..=3.0 * cells;
        // (Also false for NaN.)
        if !(near.contains(&u) && near.contains(&v)) {
            return false;
        }
        let s = u * self.along[0] + v * self.along[1];
        let q = u * self.across[0] + v * self.across[1];
        let k = ((q - self.q0) * self.inv_size).floor();
        let b = ((s - self.s0) * self.inv_size).floor();
        if k < 0.0 || k >= self.strips as f64 || b >= self.bins as f64 {
            return true;
        }
        let b = b.max(0.0) as usize;
        w > f64::from(self.clear[k as usize * self.bins + b])
    }
}

/// The greatest vertex height of the cells (i, j ∈ [0, `last`]) that meet the bounding
/// box of the region s ∈ `s`, q ∈ `q` (grid coordinates s = (u, v)·`along`, q = (u, v)·
/// `across`); −∞ where none does.
fn region_max(
    field: &Heightfield,
    last: usize,
    along: [f64; 2],
    across: [f64; 2],
    s: [f64; 2],
    q: [f64; 2],
) -> f64 {
    let corner = |s: f64, q: f64| [s * along[0] + q * across[0], s * along[1] + q * across[1]];
    let points = [
        corner(s[0], q[0]),
        corner(s[1], q[0]),
        corner(s[0], q[1]),
        corner(s[1], q[1]),
    ];
    let range = |axis: usize| {
        let lo = points.iter().map(|p| p[axis]).fold(f64::INFINITY, f64::min);
        let hi = points
            .iter()
            .map(|p| p[axis])
            .fold(f64::NEG_INFINITY, f64::max);
        // A point on a grid line lies in the cells on both sides of it.
        let (first, end) = ((lo - DELTA).floor(), (hi + DELTA).floor());
        if end < 0.0 || first > last as f64 {
            None
        } else {
            Some((first.max(0.0) as usize, end.min(last as f64) as usize))
        }
    };
    let (Some((i0, i1)), Some((j0, j1))) = (range(0), range(1)) else {
        return f64::NEG_INFINITY;
    };
    // The cells' vertices: columns i0 ..= i1 + 1, rows j0 ..= j1 + 1.
    let highest = (j0..=j1 + 1)
        .flat_map(|j| &field.row(j)[i0..=i1 + 1])
        .fold(f32::NEG_INFINITY, |m, &h| m.max(h));
    f64::from(highest)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::PixelRng;
    use crate::shapes::terrain::heightfield::Frame;

    /// A random n × n heightfield over a random frame: rough noise of amplitude `relief`
    /// on a few broad hills (so that long shadows and deep valleys both occur).
    fn random_field(rng: &mut PixelRng, n: usize, relief: f64) -> Heightfield {
        let frame = Frame {
            x_min: -50.0 + 100.0 * rng.next_f64(),
            y_min: -50.0 + 100.0 * rng.next_f64(),
            dx: 0.05 + 2.0 * rng.next_f64(),
            dy: 0.05 + 2.0 * rng.next_f64(),
            base: -5.0 + 10.0 * rng.next_f64(),
        };
        let hills: Vec<[f64; 3]> = (0..4)
            .map(|_| {
                let c = [rng.next_f64() * n as f64, rng.next_f64() * n as f64];
                [c[0], c[1], 3.0 * relief * rng.next_f64()]
            })
            .collect();
        let heights = (0..n * n)
            .map(|k| {
                let (i, j) = ((k % n) as f64, (k / n) as f64);
                let broad: f64 = hills
                    .iter()
                    .map(|&[x, y, h]| {
                        h * (-((i - x).powi(2) + (j - y).powi(2)) / (0.05 * (n * n) as f64)).exp()
                    })
                    .sum();
                (broad + relief * (rng.next_f64() - 0.5)) as f32
            })
            .collect();
        Heightfield::new(n, frame, heights)
    }

    /// A direction toward the light: mostly low suns, some steep, some along the axes,
    /// some straight up.
    fn random_light(rng: &mut PixelRng) -> DVec3 {
        let azimuth = std::f64::consts::TAU * rng.next_f64();
        let elevation = match rng.next_u64() % 8 {
            // Exactly straight up (cos(π/2) is not 0).
            0 => return DVec3::Z,
            1 => 1.2,
            _ => 0.01 + 0.3 * rng.next_f64(),
        };
        let (sin_a, cos_a) = match rng.next_u64() % 6 {
            0 => (0.0, 1.0),
            1 => (1.0, 0.0),
            _ => azimuth.sin_cos(),
        };
        let flat = elevation.cos();
        DVec3::new(flat * cos_a, flat * sin_a, elevation.sin())
    }

    /// Whether the trace finds the terrain on the ray from `p` toward `toward` (any t > 0).
    fn traced(field: &Heightfield, p: DVec3, toward: DVec3) -> bool {
        let ray = Ray::new(p, toward).unwrap();
        field.trace(&ray, 0.0, f64::INFINITY, true).is_some()
    }

    /// Soundness against the quadtree trace, an independent intersector: wherever
    /// the horizon says lit, the trace finds no triangle toward the light. The points are
    /// spread over and around the grid, just above and below the surface, and on rays that
    /// graze a vertex from just above and just below (shadow edges at their sharpest).
    /// Also checks that the horizon decides: most points the trace finds lit and well
    /// above the ground it answers itself.
    #[test]
    fn where_the_horizon_says_lit_the_trace_finds_no_terrain() {
        let mut rng = PixelRng::new(7, 1, 2, 3);
        let (mut decided, mut clear_high) = (0usize, 0usize);
        for case in 0..40 {
            let n = [2, 3, 17, 64, 129][case % 5];
            let relief = [0.01, 1.0, 20.0][case % 3];
            let field = random_field(&mut rng, n, relief);
            let toward = random_light(&mut rng);
            // Every other case with coarse strips (several cells per strip and bin), as
            // terrains finer than ~1400² samples have.
            let most = if case % 2 == 0 { MAX_BINS } else { 60.0 };
            let horizon = Horizon::with_most_bins(&field, toward, most)
                .expect("the light is above the horizon");
            let frame = *field.frame();
            let cells = (n - 1) as f64;
            let [lo, hi] = field.range();
            let world = |u: f64, v: f64| {
                DVec3::new(frame.x_min + u * frame.dx, frame.y_min + v * frame.dy, 0.0)
            };
            let mut check = |p: DVec3, high: bool| {
                let lit = horizon.lit(&field, p);
                if lit {
                    assert!(
                        !traced(&field, p, toward),
                        "case {case}: {p:?} toward {toward:?} said lit, but the trace hits"
                    );
                }
                if high && !traced(&field, p, toward) {
                    clear_high += 1;
                    decided += usize::from(lit);
                }
            };
            for _ in 0..400 {
                // Anywhere over and around the grid, from below its lowest to above its top.
                // (Out to the 2N-cell limit of what the horizon answers, and past it.)
                let (u, v) = (
                    cells * (5.4 * rng.next_f64() - 2.2),
                    cells * (5.4 * rng.next_f64() - 2.2),
                );
                let w = lo - 1.0 + (hi - lo + 2.0) * 1.5 * rng.next_f64();
                let p = world(u, v) + DVec3::Z * (frame.base + w);
                check(p, w > hi - 0.2 * (hi - lo));
                // Just above or below the surface.
                let (u, v) = (cells * rng.next_f64(), cells * rng.next_f64());
                let ground = world(u, v);
                let h = field.height_at(ground.x, ground.y).unwrap();
                let offset = (hi - lo + 1.0) * 10f64.powf(-9.0 + 9.0 * rng.next_f64());
                for sign in [1.0, -1.0] {
                    check(ground + DVec3::Z * (frame.base + h + sign * offset), false);
                }
                // Rays grazing vertex (i, j) just above and below, from some way back.
                let (i, j) = (
                    (rng.next_u64() % n as u64) as usize,
                    (rng.next_u64() % n as u64) as usize,
                );
                let vertex = field.vertex(i, j);
                let back = (frame.dx + frame.dy) * cells * rng.next_f64();
                let miss = (hi - lo + 1.0) * 10f64.powf(-8.0 + 6.0 * rng.next_f64());
                for sign in [1.0, -1.0] {
                    check(vertex + DVec3::Z * (sign * miss) - back * toward, false);
                }
            }
        }
        assert!(
            decided * 10 >= clear_high * 7,
            "the horizon answered only {decided} of {clear_high} high lit points"
        );
    }

    /// Below the horizon (light under it) there is none; straight up there is one.
    #[test]
    fn a_light_below_the_horizon_has_no_horizon() {
        let mut rng = PixelRng::new(1, 0, 0, 0);
        let field = random_field(&mut rng, 9, 1.0);
        assert!(Horizon::new(&field, DVec3::new(1.0, 0.0, 0.0)).is_none());
        assert!(Horizon::new(&field, DVec3::new(1.0, 0.0, -0.1)).is_none());
        assert!(Horizon::new(&field, DVec3::new(f64::NAN, 0.0, 1.0)).is_none());
        assert!(Horizon::new(&field, DVec3::Z).is_some());
    }
}
