//! All of a scene's shapes behind one query: a bounding-volume hierarchy over those with a
//! [`Shape::bounding_box`], the unbounded ones (planes) tried one by one.
//!
//! The answers are those of trying every shape in order (the scene's order): the nearest
//! hit, and among hits at the same distance the one of the first shape. So a picture does
//! not depend on how the tree was cut. Written here rather than taken from a crate: the
//! Rust BVH crates are built on `nalgebra` points or `f32`, where the shapes here are
//! `glam` `f64` trait objects with their own nearest-hit contract.
//!
//! The tree is cut by the surface-area heuristic over the boxes' centres, sorted along
//! each axis (cost 1 per node visited, as a box test costs about what a sphere does, and
//! 1 per shape tried); where the tree would be one leaf the shapes are tried in order.
//!
//! A node is skipped only where no hit can be. A shape's hit at t has its exact point
//! o + t·d within a few ulp of |o| + |t| + the shape's coordinates of the exact surface
//! (the rounding of t, of o + t·d and of the shape's own tests), so: boxes are padded by
//! 10⁻⁹ of their size and coordinates plus 10⁻³⁰⁰ (flat walls get volume), each ray grows
//! them by a further 10⁻⁹·max|o| + 10⁻²⁹⁰ (origins far from small shapes), and the slab
//! interval is widened by 4 ulp of its ends (the rounding of the quotients). This holds
//! for hits nearer than 4·10¹⁷ (see `Slabs`: directions parallel to an axis).

use super::{Hit, Shape, larger, smaller};
use aerial::{DVec3, Ray};
use arrayvec::ArrayVec;

/// Shapes in a leaf at most (a leaf is also made where cutting would not pay).
const MAX_LEAF: usize = 8;
/// Groups of at most this many shapes are never cut: trying four spheres or walls costs
/// about what the box tests of a cut would (`planes`' two walls were 4.4 ms slower per
/// frame cut in two).
const ALWAYS_LEAF: usize = 4;
/// From this depth on the cuts are at the median. Below it a group of n ≤ 2³² shapes
/// takes at most 32 median levels down to ≤ `MAX_LEAF` and then at most `MAX_LEAF` −
/// `ALWAYS_LEAF` surface-area cuts, so the deepest node is at `MEDIAN_DEPTH` + 36.
const MEDIAN_DEPTH: usize = 40;
/// Entries of the traversal stack: the deepest node's depth plus two (a popped interior
/// node's slot and its second child), with room to spare; `build` checks the depth.
const STACK: usize = MEDIAN_DEPTH + 32 + MAX_LEAF - ALWAYS_LEAF + 8;
/// The traversal stack of node indices. Not an array: a `[u32; STACK]` was zeroed for
/// each ray by a call to `memset` (glibc's AVX-512 one on this machine); without it
/// `mandala`'s frame went 14.2 → 11.6–12.0 ms and its two-thread speedup 1.67–1.80× →
/// 1.93–1.95× (paired bench, BENCHMARKS.md "Traversal stacks without zeroing").
type Stack = ArrayVec<u32, STACK>;
/// Cost of visiting a node (a box test), against 1 for trying a shape: about what a
/// sphere or a wall costs.
const TRAVERSAL_COST: f64 = 1.0;

/// A scene's shapes with their hierarchy.
pub struct Aggregate {
    shapes: Vec<Box<dyn Shape>>,
    /// Shapes without a box, in order.
    unbounded: Vec<u32>,
    /// The tree, depth first: a node's first child follows it.
    nodes: Vec<Node>,
    /// Shape indices, leaf by leaf.
    leaf_shapes: Vec<u32>,
}

/// A node: its padded box, and either a leaf's run of `leaf_shapes` (`count` > 0) or the
/// index of its second child (`count` = 0, the first child being the next node).
#[derive(Clone, Copy, Debug)]
struct Node {
    lo: DVec3,
    hi: DVec3,
    start: u32,
    count: u32,
    /// The axis the children were cut along: the nearer child along the ray is visited
    /// first.
    axis: u8,
}

/// A bounded shape while the tree is built.
#[derive(Clone, Copy)]
struct Item {
    index: u32,
    lo: DVec3,
    hi: DVec3,
    centre: DVec3,
}

impl Aggregate {
    /// The hierarchy over `shapes` (kept in their order for ties).
    pub fn new(shapes: Vec<Box<dyn Shape>>) -> Self {
        let mut unbounded = Vec::new();
        let mut items = Vec::new();
        for (index, shape) in shapes.iter().enumerate() {
            let index = index as u32;
            match shape.bounding_box().and_then(|(lo, hi)| padded(lo, hi)) {
                Some((lo, hi)) => items.push(Item {
                    index,
                    lo,
                    hi,
                    centre: 0.5 * lo + 0.5 * hi,
                }),
                None => unbounded.push(index),
            }
        }
        let mut aggregate = Self {
            shapes,
            unbounded,
            nodes: Vec::new(),
            leaf_shapes: Vec::new(),
        };
        if !items.is_empty() {
            aggregate.build(&mut items, 0);
        }
        aggregate
    }

    /// The shapes, in the scene's order.
    pub fn shapes(&self) -> &[Box<dyn Shape>] {
        &self.shapes
    }

    /// How many shapes.
    pub fn len(&self) -> usize {
        self.shapes.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.shapes.is_empty()
    }

    /// The nodes of the tree (for tests and statistics).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// The depth of the deepest node (0: the root alone, or no tree).
    pub fn depth(&self) -> usize {
        let mut deepest = 0;
        let mut stack = vec![(0usize, 0usize)];
        while let Some((node, depth)) = stack.pop() {
            let Some(n) = self.nodes.get(node) else { break };
            deepest = deepest.max(depth);
            if n.count == 0 {
                stack.push((node + 1, depth + 1));
                stack.push((n.start as usize, depth + 1));
            }
        }
        deepest
    }

    /// Appends the subtree over `items` (non-empty) at `depth`; returns its node index.
    fn build(&mut self, items: &mut [Item], depth: usize) -> usize {
        debug_assert!(depth + 2 < STACK, "tree deeper than the traversal stack");
        let (lo, hi) = items
            .iter()
            .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), item| {
                (lo.min(item.lo), hi.max(item.hi))
            });
        let node = self.nodes.len();
        self.nodes.push(Node {
            lo,
            hi,
            start: 0,
            count: 0,
            axis: 0,
        });
        let cut = if depth >= MEDIAN_DEPTH && items.len() > MAX_LEAF {
            Some((largest_axis(items), items.len() / 2))
        } else {
            best_cut(items, surface_area(lo, hi))
        };
        match cut {
            Some((axis, at)) => {
                sort_along(items, axis);
                let (first, second) = items.split_at_mut(at);
                self.build(first, depth + 1);
                let second = self.build(second, depth + 1) as u32;
                self.nodes[node].start = second;
                self.nodes[node].axis = axis as u8;
            }
            None => {
                self.nodes[node].start = self.leaf_shapes.len() as u32;
                self.nodes[node].count = items.len() as u32;
                // In scene order within the leaf (any order gives the same answers).
                let mut indices: Vec<u32> = items.iter().map(|i| i.index).collect();
                indices.sort_unstable();
                self.leaf_shapes.extend(indices);
            }
        }
        node
    }

    /// The nearest hit with 0 < t < +∞ over every shape, the first shape's among equal
    /// distances: the same hit as trying the shapes in order with
    /// [`Shape::intersect`]`(ray, 0, t of the best so far)`.
    #[inline]
    pub fn nearest_hit(&self, ray: &Ray) -> Option<Hit> {
        if self.nodes.len() <= 1 {
            // No tree worth its boxes: the shapes in order, as the contract says.
            return in_order_nearest_hit(&self.shapes, ray);
        }
        let mut best: Option<(Hit, u32)> = None;
        let consider = |index: u32, best: &mut Option<(Hit, u32)>| {
            // A later shape must be strictly nearer; an earlier one may tie.
            let limit = match best {
                None => f64::INFINITY,
                Some((hit, first)) if index < *first => hit.t.next_up(),
                Some((hit, _)) => hit.t,
            };
            if let Some(hit) = self.shapes[index as usize].intersect(ray, 0.0, limit) {
                let better = match best {
                    None => true,
                    Some((b, first)) => hit.t < b.t || (hit.t == b.t && index < *first),
                };
                if better {
                    *best = Some((hit, index));
                }
            }
        };
        for &index in &self.unbounded {
            consider(index, &mut best);
        }
        {
            let slabs = Slabs::new(ray);
            let mut stack = Stack::new();
            stack.push(0);
            while let Some(index) = stack.pop() {
                let node = self.nodes[index as usize];
                let reach = best.map_or(f64::INFINITY, |(hit, _)| hit.t);
                if !slabs.meets(node.lo, node.hi, reach) {
                    continue;
                }
                if node.count > 0 {
                    let run = node.start as usize..(node.start + node.count) as usize;
                    for &index in &self.leaf_shapes[run] {
                        consider(index, &mut best);
                    }
                } else {
                    let first = index + 1;
                    // The nearer child is popped first.
                    let (near, far) = if slabs.negative[node.axis as usize] {
                        (node.start, first)
                    } else {
                        (first, node.start)
                    };
                    stack.push(far);
                    stack.push(near);
                }
            }
        }
        best.map(|(hit, _)| hit)
    }

    /// Whether some shape has a hit with `t_min` < t < `t_max` (a shadow ray).
    pub fn occludes(&self, ray: &Ray, t_min: f64, t_max: f64) -> bool {
        if self.nodes.len() <= 1 {
            return self.shapes.iter().any(|s| s.occludes(ray, t_min, t_max));
        }
        if self
            .unbounded
            .iter()
            .any(|&i| self.shapes[i as usize].occludes(ray, t_min, t_max))
        {
            return true;
        }
        let slabs = Slabs::new(ray);
        let mut stack = Stack::new();
        stack.push(0);
        while let Some(index) = stack.pop() {
            let node = self.nodes[index as usize];
            if !slabs.meets_between(node.lo, node.hi, t_min, t_max) {
                continue;
            }
            if node.count > 0 {
                let run = node.start as usize..(node.start + node.count) as usize;
                if self.leaf_shapes[run]
                    .iter()
                    .any(|&i| self.shapes[i as usize].occludes(ray, t_min, t_max))
                {
                    return true;
                }
            } else {
                stack.push(node.start);
                stack.push(index + 1);
            }
        }
        false
    }
}

impl From<Vec<Box<dyn Shape>>> for Aggregate {
    fn from(shapes: Vec<Box<dyn Shape>>) -> Self {
        Self::new(shapes)
    }
}

impl FromIterator<Box<dyn Shape>> for Aggregate {
    fn from_iter<I: IntoIterator<Item = Box<dyn Shape>>>(shapes: I) -> Self {
        Self::new(shapes.into_iter().collect())
    }
}

impl Default for Aggregate {
    /// No shapes.
    fn default() -> Self {
        Self::new(Vec::new())
    }
}

impl std::fmt::Debug for Aggregate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Aggregate")
            .field("shapes", &self.shapes.len())
            .field("unbounded", &self.unbounded.len())
            .field("nodes", &self.nodes.len())
            .finish()
    }
}

/// The nearest hit over `shapes` tried in order, each bounded by the best so far: what
/// [`Aggregate::nearest_hit`] answers, without a tree (the reference its tests and
/// benches compare with; small scenes take it).
#[inline]
pub fn in_order_nearest_hit(shapes: &[Box<dyn Shape>], ray: &Ray) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    for shape in shapes {
        let t_max = best.map_or(f64::INFINITY, |h| h.t);
        if let Some(h) = shape.intersect(ray, 0.0, t_max) {
            best = Some(h);
        }
    }
    best
}

/// The box grown by 10⁻⁹ of its largest extent or coordinate plus 10⁻³⁰⁰; `None` if it
/// is not finite, empty or too large for the heuristic's areas (then the shape is tried
/// on every ray).
fn padded(lo: DVec3, hi: DVec3) -> Option<(DVec3, DVec3)> {
    if !(lo.is_finite() && hi.is_finite() && lo.cmple(hi).all()) {
        return None;
    }
    let size = (hi - lo)
        .max_element()
        .max(lo.abs().max(hi.abs()).max_element());
    let pad = DVec3::splat(1e-9 * size + 1e-300);
    let (lo, hi) = (lo - pad, hi + pad);
    // Extents beyond ~10¹⁵⁴ would overflow the surface areas: such a shape is tried on
    // every ray instead of spoiling every cut's cost.
    (lo.is_finite() && hi.is_finite() && surface_area(lo, hi).is_finite()).then_some((lo, hi))
}

/// Half the surface area of a box (the heuristic needs only ratios).
fn surface_area(lo: DVec3, hi: DVec3) -> f64 {
    let e = (hi - lo).max(DVec3::ZERO);
    e.x * e.y + e.y * e.z + e.z * e.x
}

/// The axis along which the boxes' centres spread most.
fn largest_axis(items: &[Item]) -> usize {
    let (lo, hi) = items
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), item| {
            (lo.min(item.centre), hi.max(item.centre))
        });
    let e = hi - lo;
    if e.x >= e.y && e.x >= e.z {
        0
    } else if e.y >= e.z {
        1
    } else {
        2
    }
}

/// Sorts by centre along `axis`, ties by scene order (so the tree is deterministic).
fn sort_along(items: &mut [Item], axis: usize) {
    items.sort_by(|a, b| {
        a.centre[axis]
            .total_cmp(&b.centre[axis])
            .then(a.index.cmp(&b.index))
    });
}

/// The cheapest cut of `items` (axis, count in the first part) by the surface-area
/// heuristic, or `None` where a leaf is as cheap (and `items` fit in one).
fn best_cut(items: &mut [Item], area: f64) -> Option<(usize, usize)> {
    let n = items.len();
    if n <= ALWAYS_LEAF {
        return None;
    }
    let mut best: Option<(f64, usize, usize)> = None;
    let mut suffix = vec![0.0; n];
    for axis in 0..3 {
        sort_along(items, axis);
        let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for i in (0..n).rev() {
            (lo, hi) = (lo.min(items[i].lo), hi.max(items[i].hi));
            suffix[i] = surface_area(lo, hi);
        }
        let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for at in 1..n {
            (lo, hi) = (lo.min(items[at - 1].lo), hi.max(items[at - 1].hi));
            let cost = TRAVERSAL_COST
                + (surface_area(lo, hi) * at as f64 + suffix[at] * (n - at) as f64)
                    / area.max(f64::MIN_POSITIVE);
            if cost.is_finite() && best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, at));
            }
        }
    }
    match best {
        Some((cost, axis, at)) => (cost < n as f64 || n > MAX_LEAF).then_some((axis, at)),
        // No finite cost (areas too large or too small to compare): the median.
        None => (n > MAX_LEAF).then(|| (largest_axis(items), n / 2)),
    }
}

/// A ray prepared for box tests: origin, reciprocal direction, the direction's signs and
/// its growth of the boxes. A direction component below the least normal number in
/// magnitude (zero or subnormal) is taken as that number with its sign, so that the
/// reciprocal is finite and no 0·∞ = NaN arises. The ray then moves along that axis by
/// less than 2.3·10⁻³⁰⁸·t, below the growth of the boxes (≥ 10⁻²⁹⁰) for every
/// t < 4·10¹⁷, so up to there its slab is all of t or none of it, as the parallel ray's.
struct Slabs {
    /// −o − g and −o + g, g = 10⁻⁹·max|o| + 10⁻²⁹⁰ how far each box is grown for this
    /// ray: the near face's offset is lo + (−o − g), the far face's hi + (−o + g) (their
    /// roundings, ~u·(|o| + |lo|), far inside g and the boxes' own pad).
    shift_lo: DVec3,
    shift_hi: DVec3,
    inverse: DVec3,
    negative: [bool; 3],
}

/// Widening of the slab interval: the quotients (b − o)·(1/d) carry at most 3 roundings
/// (~1.5 ulp relative), so 4 ulp on each side keeps every t the ray is in the box.
const WIDEN: f64 = 4.0 * f64::EPSILON;

impl Slabs {
    fn new(ray: &Ray) -> Self {
        let d = ray.direction();
        let normal = |x: f64| {
            if x.abs() < f64::MIN_POSITIVE {
                f64::MIN_POSITIVE.copysign(x)
            } else {
                x
            }
        };
        let origin = ray.origin();
        let grow = DVec3::splat(1e-9 * origin.abs().max_element() + 1e-290);
        Self {
            shift_lo: -origin - grow,
            shift_hi: grow - origin,
            inverse: DVec3::new(1.0 / normal(d.x), 1.0 / normal(d.y), 1.0 / normal(d.z)),
            negative: [d.x < 0.0, d.y < 0.0, d.z < 0.0],
        }
    }

    /// The ray's parameters [t_near, t_far] inside the grown box, widened (±∞ where a
    /// difference or quotient overflows; NaN only for a face exactly at the origin, which
    /// the growth keeps away for finite rays).
    #[inline]
    fn interval(&self, lo: DVec3, hi: DVec3) -> (f64, f64) {
        let a = (lo + self.shift_lo) * self.inverse;
        let b = (hi + self.shift_hi) * self.inverse;
        let t_near = larger(
            larger(smaller(a.x, b.x), smaller(a.y, b.y)),
            smaller(a.z, b.z),
        );
        let t_far = smaller(
            smaller(larger(a.x, b.x), larger(a.y, b.y)),
            larger(a.z, b.z),
        );
        (t_near - WIDEN * t_near.abs(), t_far + WIDEN * t_far.abs())
    }

    /// Whether the ray can meet the box at some 0 < t ≤ `reach`.
    #[inline]
    fn meets(&self, lo: DVec3, hi: DVec3, reach: f64) -> bool {
        let (near, far) = self.interval(lo, hi);
        near <= far && far >= 0.0 && near <= reach
    }

    /// Whether the ray can meet the box at some `t_min` < t < `t_max`.
    #[inline]
    fn meets_between(&self, lo: DVec3, hi: DVec3, t_min: f64, t_max: f64) -> bool {
        let (near, far) = self.interval(lo, hi);
        near <= far && far >= t_min && near <= t_max
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Plane, Sphere, Wall};
    use super::*;
    use crate::Rgb;
    use crate::sampler::PixelRng;

    /// A hit's every number as bits (so that −0 against 0, or NaN, would count).
    fn bits(hit: Option<Hit>) -> Option<[u64; 10]> {
        hit.map(|h| {
            let [a, b, c] = h.point.to_array();
            let [d, e, f] = h.normal.to_array();
            let [g, i, j] = h.albedo.to_array();
            [h.t, a, b, c, d, e, f, g, i, j].map(f64::to_bits)
        })
    }

    struct Random(PixelRng);
    impl Random {
        fn uniform(&mut self) -> f64 {
            self.0.next_f64()
        }
        fn in_cube(&mut self, half: f64) -> DVec3 {
            DVec3::new(self.uniform(), self.uniform(), self.uniform()) * (2.0 * half)
                - DVec3::splat(half)
        }
        fn unit(&mut self) -> DVec3 {
            crate::sampler::random_unit(&mut self.0)
        }
    }

    /// Random spheres (some repeated exactly, so that hits tie), axis-aligned and oblique
    /// walls, and now and then a plane.
    fn random_shapes(random: &mut Random, count: usize) -> Vec<Box<dyn Shape>> {
        let mut shapes: Vec<Box<dyn Shape>> = Vec::new();
        let mut spheres: Vec<(DVec3, f64)> = Vec::new();
        let colour = |i: usize| Rgb::splat(i as f64 / 1000.0);
        for i in 0..count {
            let shape: Box<dyn Shape> = match i % 7 {
                0..=3 => {
                    let (centre, radius) = (random.in_cube(10.0), 0.05 + random.uniform());
                    spheres.push((centre, radius));
                    Box::new(Sphere::new(centre, radius, colour(i)).unwrap())
                }
                4 => {
                    // An axis-aligned wall: its box is flat.
                    let corner = random.in_cube(10.0);
                    let (u, v) = match i % 3 {
                        0 => (DVec3::X, DVec3::Y),
                        1 => (DVec3::Y, DVec3::Z),
                        _ => (DVec3::Z, DVec3::X),
                    };
                    let (a, b) = (1.0 + 3.0 * random.uniform(), 1.0 + 3.0 * random.uniform());
                    Box::new(Wall::new(corner, u * a, v * b, colour(i)).unwrap())
                }
                5 => {
                    let corner = random.in_cube(10.0);
                    let (u, v) = (random.unit() * 3.0, random.unit() * 2.0);
                    Box::new(Wall::new(corner, u, v, colour(i)).unwrap())
                }
                _ if i % 21 == 6 => {
                    Box::new(Plane::new(random.in_cube(10.0), random.unit(), colour(i)).unwrap())
                }
                _ => {
                    // The same sphere as an earlier one, another colour: its hits tie.
                    let pick = (random.uniform() * spheres.len() as f64) as usize;
                    let (centre, radius) = spheres[pick.min(spheres.len() - 1)];
                    Box::new(Sphere::new(centre, radius, colour(i)).unwrap())
                }
            };
            shapes.push(shape);
        }
        shapes
    }

    /// Against the shapes one by one in order (the loop without a tree): the same
    /// nearest hit, to the bit, and the same shadow answers, on random scenes of 1 to 300
    /// shapes and rays from inside and outside, axis-aligned ones among them.
    #[test]
    fn the_tree_answers_as_the_shapes_one_by_one() {
        let mut random = Random(PixelRng::new(0x1234_5678_9abc_def1, 0, 0, 0));
        let (mut hits, mut rays) = (0, 0);
        for scene in 0..60 {
            let count = 1 + (scene * 37) % 300;
            let shapes = random_shapes(&mut random, count);
            let aggregate = Aggregate::new(shapes);
            for k in 0..400 {
                let origin = random.in_cube(14.0);
                let direction = match k % 10 {
                    0 => DVec3::X,
                    1 => -DVec3::Y,
                    2 => DVec3::Z,
                    _ => random.unit(),
                };
                let ray = Ray::new(origin, direction).unwrap();
                rays += 1;
                let want = in_order_nearest_hit(aggregate.shapes(), &ray);
                assert_eq!(
                    bits(aggregate.nearest_hit(&ray)),
                    bits(want),
                    "scene {scene} ray {k}"
                );
                hits += usize::from(want.is_some());
                let t_max = 1.0 + 20.0 * random.uniform();
                let shadow = aggregate
                    .shapes()
                    .iter()
                    .any(|s| s.occludes(&ray, 1e-6, t_max));
                assert_eq!(aggregate.occludes(&ray, 1e-6, t_max), shadow);
            }
        }
        assert!(hits > rays / 4 && hits < rays, "{hits} hits of {rays} rays");
    }

    /// No shapes: no hit and no shadow, whatever the ray (against nothing to try).
    #[test]
    fn an_empty_aggregate_has_no_hits() {
        let empty = Aggregate::default();
        let ray = Ray::new(DVec3::ZERO, DVec3::Z).unwrap();
        assert!(empty.is_empty() && empty.nearest_hit(&ray).is_none());
        assert!(!empty.occludes(&ray, 0.0, f64::INFINITY));
        let one: Aggregate =
            [Box::new(Sphere::new(DVec3::Z * 3.0, 1.0, Rgb::ONE).unwrap()) as Box<dyn Shape>]
                .into_iter()
                .collect();
        assert_eq!(one.nearest_hit(&ray).map(|h| h.t), Some(2.0));
    }

    /// Twenty copies of one sphere, the first red: every ray that hits them gets the red
    /// one, as trying the shapes in order gives. Equal boxes make every cut along x with
    /// the first copy in the first part, so the ray along −x reaches it last.
    #[test]
    fn a_tie_goes_to_the_first_shape() {
        let first = Rgb::new(1.0, 0.0, 0.0);
        let mut shapes: Vec<Box<dyn Shape>> = Vec::new();
        for i in 0..20 {
            let albedo = if i == 0 {
                first
            } else {
                Rgb::splat(f64::from(i) / 20.0)
            };
            shapes.push(Box::new(Sphere::new(DVec3::ZERO, 1.0, albedo).unwrap()));
        }
        let aggregate = Aggregate::new(shapes);
        assert!(aggregate.node_count() > 2, "{aggregate:?}");
        for d in [
            DVec3::X,
            DVec3::Y,
            DVec3::Z,
            -DVec3::X,
            -DVec3::Y,
            -DVec3::Z,
        ] {
            let ray = Ray::new(DVec3::splat(0.1) - 5.0 * d, d).unwrap();
            assert_eq!(
                aggregate.nearest_hit(&ray).unwrap().albedo,
                first,
                "along {d}"
            );
        }
    }

    /// The margins where they matter, against the shapes in order: origins 10⁶ to 10⁹ away
    /// from shapes a few units across (rays aimed at points of them), rays along an axis
    /// from origins exactly on a box's face or a wall's plane, and a cluster of spheres of
    /// sizes 2⁻ᵏ that makes a deep tree (the median cuts past `MEDIAN_DEPTH`).
    #[test]
    fn the_tree_answers_as_the_shapes_in_order_at_the_margins() {
        let mut random = Random(PixelRng::new(0x0dd_ba11, 0, 0, 0));
        // Far origins.
        for scene in 0..20 {
            let shapes = random_shapes(&mut random, 40 + scene * 7);
            let aggregate = Aggregate::new(shapes);
            for _ in 0..300 {
                let distance = 10f64.powf(6.0 + 3.0 * random.uniform());
                let origin = random.unit() * distance;
                let target = random.in_cube(10.0);
                let ray = Ray::new(origin, (target - origin).normalize()).unwrap();
                let want = in_order_nearest_hit(aggregate.shapes(), &ray);
                assert_eq!(
                    bits(aggregate.nearest_hit(&ray)),
                    bits(want),
                    "from {origin}"
                );
            }
        }
        // Origins on faces: spheres' box faces and axis-aligned walls' planes.
        let mut shapes: Vec<Box<dyn Shape>> = Vec::new();
        let mut faces = Vec::new();
        for i in 0..30 {
            let c = random.in_cube(10.0);
            let r = 0.3 + random.uniform();
            shapes.push(Box::new(Sphere::new(c, r, Rgb::splat(0.5)).unwrap()));
            faces.push((c, r));
            let corner = random.in_cube(10.0);
            let wall = Wall::new(
                corner,
                DVec3::Y * 2.0,
                DVec3::Z * 3.0,
                Rgb::splat(f64::from(i)),
            );
            shapes.push(Box::new(wall.unwrap()));
            faces.push((corner, 0.0));
        }
        let aggregate = Aggregate::new(shapes);
        let mut hits = 0;
        for &(c, r) in &faces {
            for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
                for sign in [1.0, -1.0] {
                    // On the face x = c.x ± r (the sphere's box face, the wall's plane),
                    // moving along another axis: through the face's centre (for a sphere,
                    // tangent at its extreme point) or off it.
                    let along = if axis == DVec3::X { DVec3::Y } else { DVec3::X };
                    let off =
                        0.3 * random.in_cube(1.0) * f64::from(u8::from(random.uniform() < 0.5));
                    let origin = c + sign * r * axis - 12.0 * along + off;
                    let origin = origin - (origin - c).dot(axis) * axis + sign * r * axis;
                    for d in [along, -along] {
                        let ray = Ray::new(origin, d).unwrap();
                        let want = in_order_nearest_hit(aggregate.shapes(), &ray);
                        hits += usize::from(want.is_some());
                        assert_eq!(bits(aggregate.nearest_hit(&ray)), bits(want), "{ray:?}");
                        let shadow = aggregate
                            .shapes()
                            .iter()
                            .any(|s| s.occludes(&ray, 0.0, 30.0));
                        assert_eq!(aggregate.occludes(&ray, 0.0, 30.0), shadow, "{ray:?}");
                    }
                }
            }
        }
        assert!(hits > 20, "{hits} hits");
        // A deep tree: each sphere's box dwarfs the rest, so the surface-area cuts peel one
        // at a time until the median takes over.
        let shapes: Vec<Box<dyn Shape>> = (0..300)
            .map(|k| {
                let size = 0.5f64.powi(k);
                let sphere = Sphere::new(DVec3::splat(size), 0.4 * size, Rgb::splat(0.5));
                Box::new(sphere.unwrap()) as Box<dyn Shape>
            })
            .collect();
        let aggregate = Aggregate::new(shapes);
        assert!(
            aggregate.depth() > MEDIAN_DEPTH,
            "depth {}",
            aggregate.depth()
        );
        assert!(aggregate.depth() + 2 < STACK, "depth {}", aggregate.depth());
        for _ in 0..2000 {
            let target = DVec3::splat(0.5f64.powf(40.0 * random.uniform()) * 1.2);
            let origin = target + random.unit() * 3.0;
            let ray = Ray::new(origin, (target - origin).normalize()).unwrap();
            let want = in_order_nearest_hit(aggregate.shapes(), &ray);
            assert_eq!(bits(aggregate.nearest_hit(&ray)), bits(want), "{ray:?}");
        }
    }
}
