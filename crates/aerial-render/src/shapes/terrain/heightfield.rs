//! A regular heightfield of triangles with a min–max quadtree over its cells.
//!
//! Work happens in *grid space*: u = (x − x_min)/Δx, v = (y − y_min)/Δy, w = z − base, so
//! that vertex (i, j) sits at the integer point (i, j) and a ray keeps its parameter t
//! (the map is affine per axis). Cell (i, j) spans [i, i+1]×[j, j+1]; with local
//! coordinates a = u − i, b = v − j it is split along the diagonal a = b into
//! the *lower* triangle (b ≤ a: vertices (i, j), (i+1, j), (i+1, j+1)) and the *upper*
//! triangle (a ≤ b: vertices (i, j), (i+1, j+1), (i, j+1)).

use crate::shapes::{larger, smaller};
use aerial::{DVec3, Ray};
use arrayvec::ArrayVec;

/// Tolerance on a cell's local coordinates (in cells) when accepting a triangle hit, so
/// that rounding cannot open cracks along shared edges and vertices.
const TRIANGLE_EPS: f64 = 1e-10;
/// Node boxes are widened vertically by this fraction of their height range (covering
/// the triangle tolerance: a triangle extended by ε cells rises at most 2ε·range above its
/// vertices)…
const BOX_PAD_RANGE: f64 = 1e-9;
/// …plus this fraction of the heights' magnitude (covering rounding in the slab test).
/// Horizontally no padding is needed: every node face lies on an integer grid line u = k
/// (or v = k), and the ray's parameter there is computed by the same expression for every
/// node that shares the face, so neighbouring boxes meet exactly.
const BOX_PAD_ABS: f64 = 1e-12;
/// A box is entered when its parameter interval [t0, t1] has t0 − t1 ≤ this times |t1|,
/// so that an interval closed up by rounding (a ray through a box's edge or corner, or
/// over a flat node) still counts.
const SLAB_REL: f64 = 1e-12;
/// Traversal stack capacity: a depth-first walk holds at most 3 pending siblings per level
/// plus one, and 8191 cells per side need 13 levels.
const STACK: usize = 40;
/// Pending nodes: level, x, y and where the ray enters. An `ArrayVec`, not an array: a
/// 960-byte array is zeroed for each ray by a call to `memset` (as `Aggregate`'s stack
/// was, see there).
type Stack = ArrayVec<(u8, u32, u32, f64), STACK>;

/// Where a ray met the heightfield.
#[derive(Clone, Copy, Debug)]
pub(super) struct CellHit {
    /// Distance along the world ray.
    pub t: f64,
    /// The cell's column (x index) and row (y index).
    pub i: usize,
    pub j: usize,
    /// Which triangle: `false` lower (b ≤ a), `true` upper (a ≤ b).
    pub upper: bool,
    /// Local coordinates of the hit in the cell, clamped to the triangle.
    pub a: f64,
    pub b: f64,
}

/// The placement of the grid in the world.
#[derive(Clone, Copy, Debug)]
pub(super) struct Frame {
    pub x_min: f64,
    pub y_min: f64,
    /// Vertex spacing in x and y (scene units).
    pub dx: f64,
    pub dy: f64,
    /// z of height 0.
    pub base: f64,
}

/// [min, max] of heights; `EMPTY` for the unused slots of a block.
type Range = [f32; 2];
const EMPTY: Range = [f32::INFINITY, f32::NEG_INFINITY];

/// One level k ≥ 1 of the pyramid: nodes covering 2^k × 2^k cells, stored in blocks of
/// four siblings so that a parent's children are read together: node (x, y) is slot
/// (y mod 2)·2 + (x mod 2) of block (⌊y/2⌋·parents + ⌊x/2⌋).
struct Level {
    /// Nodes per side.
    side: usize,
    /// Nodes per side of the level above, ⌈side/2⌉.
    parents: usize,
    blocks: Vec<[Range; 4]>,
}

impl Level {
    #[inline]
    fn children_of(&self, px: usize, py: usize) -> &[Range; 4] {
        &self.blocks[py * self.parents + px]
    }

    fn get(&self, x: usize, y: usize) -> Range {
        self.children_of(x / 2, y / 2)[(y % 2) * 2 + x % 2]
    }
}

/// An n × n grid of heights (relative to `base`) and its min–max pyramid.
pub(super) struct Heightfield {
    n: usize,
    frame: Frame,
    inv_dx: f64,
    inv_dy: f64,
    /// Row-major: `heights[j * n + i]` is vertex (i, j).
    heights: Vec<f32>,
    /// `levels[k − 1]` holds level k ≥ 1, its ranges padded (see [`padded`]); level 0
    /// (single cells) is implicit, read from the heights. The last level has one node.
    levels: Vec<Level>,
    /// [min, max] of all heights, exact.
    range: Range,
    /// The heights one step past each border ([`Heightfield::with_ring`]), for the
    /// normals there: empty where the field was given none.
    ring: Ring,
}

/// Heights one vertex step outside a field's borders: `west[j]` at i = −1, `east[j]` at
/// i = n, `south[i]` at j = −1, `north[i]` at j = n.
#[derive(Clone, Debug, Default)]
pub(super) struct Ring {
    pub west: Vec<f32>,
    pub east: Vec<f32>,
    pub south: Vec<f32>,
    pub north: Vec<f32>,
}

/// A ray in grid space.
struct GridRay {
    o: [f64; 3],
    d: [f64; 3],
    inv: [f64; 3],
    /// Whether the ray moves along the axis (`inv` is finite).
    moves: [bool; 3],
}

impl GridRay {
    /// The ray's parameters at the grid lines `lines` of one horizontal axis.
    #[inline]
    fn planes(&self, axis: usize, lines: [usize; 3]) -> [f64; 3] {
        lines.map(|l| (l as f64 - self.o[axis]) * self.inv[axis])
    }

    /// The parameter interval the ray spends between lines `k` and `k + 1` of `planes`
    /// (coordinates `lines`), or `None` when it never does. (No NaN reaches the slab
    /// tests: `inv` is finite and nonzero where the ray moves, the lines and heights are
    /// finite (the heights are: `Terrain::new` checks them) or ±∞ for an empty range, and
    /// `t_min`, `t_max` were checked, `best` being only ever a hit's t between them.)
    #[inline]
    fn span(
        &self,
        axis: usize,
        planes: &[f64; 3],
        lines: &[usize; 3],
        k: usize,
    ) -> Option<(f64, f64)> {
        if self.moves[axis] {
            let (a, b) = (planes[k], planes[k + 1]);
            Some((smaller(a, b), larger(a, b)))
        } else {
            let o = self.o[axis];
            (lines[k] as f64 <= o && o <= lines[k + 1] as f64)
                .then_some((f64::NEG_INFINITY, f64::INFINITY))
        }
    }

    /// The interval the ray spends between heights `range` (already padded), or `None`.
    #[inline]
    fn z_span(&self, range: Range) -> Option<(f64, f64)> {
        let (lo, hi) = (f64::from(range[0]), f64::from(range[1]));
        if self.moves[2] {
            let a = (lo - self.o[2]) * self.inv[2];
            let b = (hi - self.o[2]) * self.inv[2];
            Some((smaller(a, b), larger(a, b)))
        } else {
            (lo <= self.o[2] && self.o[2] <= hi).then_some((f64::NEG_INFINITY, f64::INFINITY))
        }
    }
}

/// Whether a slab interval [t0, t1] is non-empty, allowing for rounding (`SLAB_REL`).
#[inline]
fn entered(t0: f64, t1: f64) -> bool {
    t0 <= t1 || t0 - t1 <= SLAB_REL * t1.abs()
}

/// `range` widened by the box padding and rounded outward to `f32`; `EMPTY` stays empty.
fn padded(range: Range) -> Range {
    if range[0] > range[1] {
        return range;
    }
    let (lo, hi) = (f64::from(range[0]), f64::from(range[1]));
    let pad = BOX_PAD_RANGE * (hi - lo) + BOX_PAD_ABS * lo.abs().max(hi.abs());
    let (lo, hi) = (lo - pad, hi + pad);
    // One f32 step past the rounded value: outward whichever way the conversion rounded.
    [(lo as f32).next_down(), (hi as f32).next_up()]
}

impl Heightfield {
    /// Builds the pyramid over `heights` (row-major, `n * n`, finite, `n ≥ 2`).
    pub fn new(n: usize, frame: Frame, heights: Vec<f32>) -> Self {
        debug_assert!(n >= 2 && heights.len() == n * n);
        // The slab tests' plain min/max need finite heights (`Terrain::new` checks them).
        debug_assert!(heights.iter().all(|h| h.is_finite()));
        let cells = n - 1;
        let mut levels: Vec<Level> = Vec::new();
        for side in level_sides(cells) {
            let child_side = levels.last().map_or(cells, |l| l.side);
            let parents = side.div_ceil(2);
            let mut blocks = vec![[EMPTY; 4]; parents * parents];
            for y in 0..side {
                for x in 0..side {
                    let mut r = EMPTY;
                    for cy in (2 * y)..(2 * y + 2).min(child_side) {
                        for cx in (2 * x)..(2 * x + 2).min(child_side) {
                            let c = match levels.last() {
                                Some(l) => l.get(cx, cy),
                                None => cell_range(&heights, n, cx, cy),
                            };
                            r = [r[0].min(c[0]), r[1].max(c[1])];
                        }
                    }
                    blocks[(y / 2) * parents + x / 2][(y % 2) * 2 + x % 2] = r;
                }
            }
            levels.push(Level {
                side,
                parents,
                blocks,
            });
        }
        debug_assert!(3 * levels.len() < STACK);
        let range = match levels.last() {
            Some(l) => l.get(0, 0),
            None => cell_range(&heights, n, 0, 0),
        };
        for level in &mut levels {
            for block in &mut level.blocks {
                *block = block.map(padded);
            }
        }
        Self {
            n,
            frame,
            inv_dx: 1.0 / frame.dx,
            inv_dy: 1.0 / frame.dy,
            heights,
            levels,
            range,
            ring: Ring::default(),
        }
    }

    /// The field with the heights just outside its borders (each of length n), so that
    /// border normals are central differences too: tiles of one fractal side by side
    /// then shade alike along their shared edge (one-sided differences there turned
    /// normals by 16° on average, 68° at worst, between two tiles).
    pub fn with_ring(mut self, ring: Ring) -> Self {
        debug_assert!(
            [&ring.west, &ring.east, &ring.south, &ring.north]
                .iter()
                .all(|side| side.len() == self.n)
        );
        self.ring = ring;
        self
    }

    /// Samples per side.
    pub fn n(&self) -> usize {
        self.n
    }

    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    /// Height of vertex (i, j) above `base`.
    #[inline]
    pub fn h(&self, i: usize, j: usize) -> f64 {
        f64::from(self.heights[j * self.n + i])
    }

    /// Heights above `base` of row j's vertices (i = 0 … N − 1).
    #[inline]
    pub fn row(&self, j: usize) -> &[f32] {
        &self.heights[j * self.n..(j + 1) * self.n]
    }

    /// [min, max] height above `base` over the whole grid.
    pub fn range(&self) -> [f64; 2] {
        self.range.map(f64::from)
    }

    /// World position of vertex (i, j).
    pub fn vertex(&self, i: usize, j: usize) -> DVec3 {
        DVec3::new(
            self.frame.x_min + i as f64 * self.frame.dx,
            self.frame.y_min + j as f64 * self.frame.dy,
            self.frame.base + self.h(i, j),
        )
    }

    /// Unit normal of the smooth surface at vertex (i, j), from central differences of the
    /// heights (at the border with the [`Ring`]'s heights past it, one-sided without
    /// one); always has z > 0.
    pub fn vertex_normal(&self, i: usize, j: usize) -> DVec3 {
        let n = self.n;
        let ring = |side: &Vec<f32>, k: usize| side.get(k).map(|&h| f64::from(h));
        let west = if i > 0 {
            Some(self.h(i - 1, j))
        } else {
            ring(&self.ring.west, j)
        };
        let east = if i + 1 < n {
            Some(self.h(i + 1, j))
        } else {
            ring(&self.ring.east, j)
        };
        let south = if j > 0 {
            Some(self.h(i, j - 1))
        } else {
            ring(&self.ring.south, i)
        };
        let north = if j + 1 < n {
            Some(self.h(i, j + 1))
        } else {
            ring(&self.ring.north, i)
        };
        let slope =
            |before: Option<f64>, after: Option<f64>, at: f64, step: f64| match (before, after) {
                (Some(b), Some(a)) => (a - b) / (2.0 * step),
                (None, Some(a)) => (a - at) / step,
                (Some(b), None) => (at - b) / step,
                (None, None) => 0.0,
            };
        let here = self.h(i, j);
        let hx = slope(west, east, here, self.frame.dx);
        let hy = slope(south, north, here, self.frame.dy);
        DVec3::new(-hx, -hy, 1.0).normalize()
    }

    /// The three vertices of the hit triangle with their barycentric weights.
    pub fn barycentric(&self, hit: &CellHit) -> [((usize, usize), f64); 3] {
        let (i, j, a, b) = (hit.i, hit.j, hit.a, hit.b);
        if hit.upper {
            [((i, j), 1.0 - b), ((i, j + 1), b - a), ((i + 1, j + 1), a)]
        } else {
            [((i, j), 1.0 - a), ((i + 1, j), a - b), ((i + 1, j + 1), b)]
        }
    }

    /// World point `p` in grid space, [u, v, w] = [(x − x_min)/Δx, (y − y_min)/Δy,
    /// z − base]: the one map the trace, [`Heightfield::height_at`] and the horizons use.
    #[inline]
    pub fn to_grid(&self, p: DVec3) -> [f64; 3] {
        [
            (p.x - self.frame.x_min) * self.inv_dx,
            (p.y - self.frame.y_min) * self.inv_dy,
            p.z - self.frame.base,
        ]
    }

    /// World direction `d` in grid space, [d_x/Δx, d_y/Δy, d_z] (a ray keeps its t).
    #[inline]
    pub fn direction_to_grid(&self, d: DVec3) -> [f64; 3] {
        [d.x * self.inv_dx, d.y * self.inv_dy, d.z]
    }

    /// Surface height above `base` at world (x, y); `None` outside the grid or for
    /// non-finite input.
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        let [u, v, _] = self.to_grid(DVec3::new(x, y, 0.0));
        let last = (self.n - 1) as f64;
        if !((0.0..=last).contains(&u) && (0.0..=last).contains(&v)) {
            return None;
        }
        let i = (u.floor() as usize).min(self.n - 2);
        let j = (v.floor() as usize).min(self.n - 2);
        let (a, b) = (u - i as f64, v - j as f64);
        let [h00, h10, h01, h11] = self.corners(i, j);
        Some(if b <= a {
            h00 + (h10 - h00) * a + (h11 - h10) * b
        } else {
            h00 + (h11 - h01) * a + (h01 - h00) * b
        })
    }

    /// Heights of cell (i, j)'s corners (i, j), (i+1, j), (i, j+1), (i+1, j+1).
    #[inline]
    fn corners(&self, i: usize, j: usize) -> [f64; 4] {
        let k = j * self.n + i;
        let h = &self.heights;
        [h[k], h[k + 1], h[k + self.n], h[k + self.n + 1]].map(f64::from)
    }

    fn grid_ray(&self, ray: &Ray) -> Option<GridRay> {
        let (o, d) = (
            self.to_grid(ray.origin()),
            self.direction_to_grid(ray.direction()),
        );
        if !o.iter().chain(&d).all(|c| c.is_finite()) {
            return None;
        }
        let inv = d.map(|c| 1.0 / c);
        Some(GridRay {
            o,
            d,
            inv,
            moves: inv.map(f64::is_finite),
        })
    }

    /// The nearest hit with `t_min < t < t_max` or, with `any`, the first one found.
    ///
    /// Depth first through the pyramid: at each node the four children's boxes are
    /// slab-tested together (their ranges are stored side by side, and the three grid
    /// lines bounding them are shared), and those the ray enters before the nearest hit so
    /// far are pushed so that they pop front to back; at the lowest level the cells'
    /// triangles are tested directly in that order.
    pub fn trace(&self, ray: &Ray, t_min: f64, t_max: f64, any: bool) -> Option<CellHit> {
        if t_min.is_nan() || t_max.is_nan() || t_min >= t_max {
            return None;
        }
        let r = self.grid_ray(ray)?;
        let cells = self.n - 1;
        if self.levels.is_empty() {
            return self.hit_cell(&r, 0, 0, t_min, t_max);
        }
        // Children in order of the ray's horizontal direction: front to back for the
        // children a straight line can cross (it never crosses both off-diagonal ones).
        let flip = [usize::from(r.d[0] < 0.0), usize::from(r.d[1] < 0.0)];
        let order = [(0, 0), (1, 0), (0, 1), (1, 1)].map(|(cx, cy)| (cx ^ flip[0], cy ^ flip[1]));

        let root = self.levels.len();
        let top_lines = [0, cells, cells];
        let (px, py) = (r.planes(0, top_lines), r.planes(1, top_lines));
        let mut t0 = t_min;
        let mut t1 = t_max;
        for span in [
            r.span(0, &px, &top_lines, 0),
            r.span(1, &py, &top_lines, 0),
            r.z_span(padded(self.range)),
        ] {
            let (a, b) = span?;
            t0 = larger(t0, a);
            t1 = smaller(t1, b);
        }
        if !entered(t0, t1) {
            return None;
        }
        let mut stack = Stack::new();
        stack.push((root as u8, 0, 0, t0));
        let mut best = t_max;
        let mut found = None;
        while let Some((level, x, y, t_enter)) = stack.pop() {
            if t_enter > best {
                continue;
            }
            let (level, x, y) = (usize::from(level), x as usize, y as usize);
            // The children's level, their size in cells, and the grid lines bounding them.
            let child = level - 1;
            let size = 1usize << child;
            let lines = |c: usize| {
                let start = 2 * c * size;
                [
                    start,
                    (start + size).min(cells),
                    (start + 2 * size).min(cells),
                ]
            };
            let (lx, ly) = (lines(x), lines(y));
            let (px, py) = (r.planes(0, lx), r.planes(1, ly));
            let ranges = if child == 0 {
                self.cell_block(x, y)
            } else {
                *self.levels[child - 1].children_of(x, y)
            };
            let mut pending = [(0usize, 0usize, 0.0f64); 4];
            let mut count = 0;
            for (cx, cy) in order {
                // A child past the grid's edge has a zero-width span: skip it.
                if lx[cx] == lx[cx + 1] || ly[cy] == ly[cy + 1] {
                    continue;
                }
                let (Some(sx), Some(sy), Some(sz)) = (
                    r.span(0, &px, &lx, cx),
                    r.span(1, &py, &ly, cy),
                    r.z_span(ranges[cy * 2 + cx]),
                ) else {
                    continue;
                };
                let t0 = larger(larger(t_min, sx.0), larger(sy.0, sz.0));
                let t1 = smaller(smaller(best, sx.1), smaller(sy.1, sz.1));
                if !entered(t0, t1) {
                    continue;
                }
                let (i, j) = (2 * x + cx, 2 * y + cy);
                if child > 0 {
                    pending[count] = (i, j, t0);
                    count += 1;
                } else if let Some(hit) = self.hit_cell(&r, i, j, t_min, best) {
                    best = hit.t;
                    found = Some(hit);
                    if any {
                        return found;
                    }
                }
            }
            for &(i, j, t0) in pending[..count].iter().rev() {
                stack.push((child as u8, i as u32, j as u32, t0));
            }
        }
        found
    }

    /// The padded ranges of the (up to) four cells of the level-1 node (x, y), in block
    /// order; cells past the grid's edge are `EMPTY`.
    #[inline]
    fn cell_block(&self, x: usize, y: usize) -> [Range; 4] {
        let cells = self.n - 1;
        let mut block = [EMPTY; 4];
        for cy in 0..2 {
            for cx in 0..2 {
                let (i, j) = (2 * x + cx, 2 * y + cy);
                if i < cells && j < cells {
                    block[cy * 2 + cx] = padded(cell_range(&self.heights, self.n, i, j));
                }
            }
        }
        block
    }

    /// The nearer of the ray's hits on the two triangles of cell (i, j) with
    /// `t_min < t < t_max`.
    #[inline]
    fn hit_cell(&self, r: &GridRay, i: usize, j: usize, t_min: f64, t_max: f64) -> Option<CellHit> {
        let [h00, h10, h01, h11] = self.corners(i, j);
        let a0 = r.o[0] - i as f64;
        let b0 = r.o[1] - j as f64;
        let mut best: Option<CellHit> = None;
        for upper in [false, true] {
            // The triangle's plane w = h00 + pa·a + pb·b; the ray meets it where
            // f0 + t·f1 = 0.
            let (pa, pb) = if upper {
                (h11 - h01, h01 - h00)
            } else {
                (h10 - h00, h11 - h10)
            };
            let f1 = r.d[2] - pa * r.d[0] - pb * r.d[1];
            if f1 == 0.0 {
                continue;
            }
            let f0 = r.o[2] - h00 - pa * a0 - pb * b0;
            let t = -f0 / f1;
            let limit = best.map_or(t_max, |h| h.t);
            if !(t > t_min && t < limit) {
                continue;
            }
            let a = a0 + t * r.d[0];
            let b = b0 + t * r.d[1];
            let inside = if upper {
                a >= -TRIANGLE_EPS && b <= 1.0 + TRIANGLE_EPS && a <= b + TRIANGLE_EPS
            } else {
                b >= -TRIANGLE_EPS && a <= 1.0 + TRIANGLE_EPS && b <= a + TRIANGLE_EPS
            };
            if inside {
                // Clamp onto the triangle so that barycentric weights are in [0, 1].
                let (a, b) = if upper {
                    let b = b.clamp(0.0, 1.0);
                    (a.clamp(0.0, b), b)
                } else {
                    let a = a.clamp(0.0, 1.0);
                    (a, b.clamp(0.0, a))
                };
                best = Some(CellHit {
                    t,
                    i,
                    j,
                    upper,
                    a,
                    b,
                });
            }
        }
        best
    }
}

/// Nodes per side of levels 1, 2, … over `cells` cells per side, down to one node.
fn level_sides(cells: usize) -> Vec<usize> {
    let mut sides = Vec::new();
    let mut side = cells;
    while side > 1 {
        side = side.div_ceil(2);
        sides.push(side);
    }
    sides
}

/// [min, max] of the four corner heights of cell (i, j).
#[inline]
fn cell_range(heights: &[f32], n: usize, i: usize, j: usize) -> Range {
    let k = j * n + i;
    let c = [
        heights[k],
        heights[k + 1],
        heights[k + n],
        heights[k + n + 1],
    ];
    [
        c[0].min(c[1]).min(c[2].min(c[3])),
        c[0].max(c[1]).max(c[2].max(c[3])),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn traversal_stack_fits_the_largest_grid() {
        assert_eq!(level_sides(1), Vec::<usize>::new());
        assert_eq!(level_sides(2), vec![1]);
        assert_eq!(level_sides(5), vec![3, 2, 1]);
        let deepest = level_sides(super::super::MAX_RESOLUTION - 1).len();
        assert_eq!(deepest, 13);
        assert!(3 * deepest < STACK);
    }

    #[test]
    fn padding_rounds_outward() {
        for r in [
            [0.0f32, 0.0],
            [1.0, 1.0],
            [-3.5, 7.25],
            [1e6, 1e6 + 1.0],
            [-1e-3, 0.1],
        ] {
            let p = padded(r);
            assert!(p[0] < r[0] && p[1] > r[1], "{r:?} → {p:?}");
        }
        assert_eq!(padded(EMPTY), EMPTY);
    }
}
