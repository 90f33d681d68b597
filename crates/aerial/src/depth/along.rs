//! A model seen along one ray: its leaf layers gathered into groups that share a
//! coordinate, and the group's range cut into pieces on which every layer is monotone
//! with a known convexity.
//!
//! Radial layers with the same centre form one group and use the chapter's fold: with
//! s = t − t_c measured from the ray's point of closest approach to the centre,
//! r(s) = √(s² + r_c²) is symmetric in s, so the part of the ray before the closest
//! approach is reflected onto s ≥ 0 and counted with weight 2 where it overlaps the part
//! after it. On s ≥ 0 a density non-increasing in r is non-increasing in s. Planar layers
//! (homogeneous fog, mists) form one group in the coordinate t itself. Evaluating a group
//! at a point evaluates all its layers there and counts as one density evaluation.

use crate::Ray;
use crate::density::{
    Density, DensityModel, ExponentialMist, ExponentialRadial, GaussianRadial, RadialProfile,
};
use crate::special::mul_exp;
use arrayvec::ArrayVec;

/// Most leaf layers an integrator flattens out of nested sums.
pub const MAX_LAYERS: usize = 16;
/// Most layers in one group (beyond, a new group with the same coordinate is opened).
pub const MAX_GROUP: usize = 4;

/// Per-layer values of a group at one point.
pub type Values = [f64; MAX_GROUP];

/// The shape of a layer's function on a piece, which decides the certified bracket.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// Zero here (outside the layer's support, or no such layer).
    Absent,
    /// Constant.
    Constant,
    /// Concave (f'' ≤ 0): chord below, end tangents above.
    Concave,
    /// Log-concave ((ln f)'' ≤ 0) and positive: the exponential of the log-chord below,
    /// of the end log-tangents above.
    LogConcave,
    /// Only known to be monotone.
    Monotone,
}

/// An interval [`lo`, `hi`] of a group's coordinate (t for the planar group, |s| for a
/// radial one), counted `weight` times, with the shape of each layer on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece {
    pub group: usize,
    pub lo: f64,
    pub hi: f64,
    pub weight: f64,
    pub shapes: [Shape; MAX_GROUP],
}

/// What lies beyond the pieces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Coverage {
    /// The pieces plus a tail whose integral lies in [`tail_lo`, `tail_hi`].
    Finite { tail_lo: f64, tail_hi: f64 },
    /// τ is infinite (an unbounded ray through a density that never thins out).
    Infinite,
}

#[derive(Clone, Copy, Debug)]
enum Leaf<'a> {
    Homogeneous(f64),
    Mist(&'a ExponentialMist),
    Gaussian(&'a GaussianRadial),
    Exponential(&'a ExponentialRadial),
    Profile(&'a RadialProfile),
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Coord {
    Planar,
    Radial {
        center: crate::DVec3,
        /// β = d·(o − c): s = t + β.
        beta: f64,
        /// The distance of closest approach.
        approach: Approach,
        /// |o − c|, the origin's distance from the centre (what the rounding of β and
        /// r_c scales with).
        offset: f64,
    },
}

/// The ray's closest approach to a centre, r_c, and radii along the ray
/// ρ(s) = √(s² + r_c²) computed without overflow: from r_c² where the squares are finite,
/// by scaling where they are not (|s| or r_c beyond ~1.3·10¹⁵⁴), so that a layer whose
/// scale is that large is not seen as 0 there.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Approach {
    /// r_c² (+∞ when it overflowed).
    rc2: f64,
    /// r_c, finite whenever the offset from the centre is.
    rc: f64,
}

impl Approach {
    /// ρ at ray coordinate |s| = `x`.
    #[inline]
    fn radius(&self, x: f64) -> f64 {
        let r2 = x.mul_add(x, self.rc2);
        if r2.is_finite() {
            r2.sqrt()
        } else {
            x.hypot(self.rc)
        }
    }

    /// |s| where ρ = `r` (0 when the ray passes outside `r`).
    #[inline]
    fn s_at(&self, r: f64) -> f64 {
        let r2 = r * r;
        if r2.is_finite() && self.rc2.is_finite() {
            (r2 - self.rc2).max(0.0).sqrt()
        } else {
            (r - self.rc).max(0.0).sqrt() * (r + self.rc).sqrt()
        }
    }

    /// B·ρ² at |s| = `x` for a Gaussian of falloff B, finite wherever it is below f64::MAX.
    #[inline]
    fn gaussian_exponent(&self, falloff: f64, x: f64) -> f64 {
        let r2 = x.mul_add(x, self.rc2);
        if r2.is_finite() {
            falloff * r2
        } else {
            let q = falloff.sqrt() * x.hypot(self.rc);
            q * q
        }
    }
}

/// Layers that share a coordinate along one ray.
#[derive(Clone, Debug)]
pub struct Group<'a> {
    coord: Coord,
    leaves: ArrayVec<Leaf<'a>, MAX_GROUP>,
    ray: Ray,
}

/// How leaves are gathered into groups.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Grouping {
    /// Radial layers by centre, all planar layers together.
    ByCoordinate,
    /// Radial layers by centre (their sum is still monotone), each planar layer alone (a
    /// sum of mists with different `up` need not be monotone along the ray).
    Monotone,
}

/// The groups of `model` along `ray`; `None` if nested sums hold more than
/// [`MAX_LAYERS`] leaves.
pub fn groups<'a>(
    model: &'a DensityModel,
    ray: &Ray,
    grouping: Grouping,
) -> Option<ArrayVec<Group<'a>, MAX_LAYERS>> {
    let mut leaves = ArrayVec::<Leaf<'a>, MAX_LAYERS>::new();
    if !collect(model, &mut leaves) {
        return None;
    }
    let mut groups = ArrayVec::<Group<'a>, MAX_LAYERS>::new();
    for leaf in leaves {
        let coord = match leaf {
            Leaf::Homogeneous(_) | Leaf::Mist(_) => Coord::Planar,
            Leaf::Gaussian(m) => radial_coord(ray, m.center()),
            Leaf::Exponential(m) => radial_coord(ray, m.center()),
            Leaf::Profile(m) => radial_coord(ray, m.center()),
        };
        let joinable = |g: &Group<'_>| {
            g.coord == coord
                && !g.leaves.is_full()
                && (grouping == Grouping::ByCoordinate || coord != Coord::Planar)
        };
        match groups.iter_mut().find(|g| joinable(g)) {
            Some(g) => g.leaves.push(leaf),
            None => {
                let mut leaves = ArrayVec::new();
                leaves.push(leaf);
                groups.push(Group {
                    coord,
                    leaves,
                    ray: *ray,
                });
            }
        }
    }
    Some(groups)
}

fn collect<'a>(model: &'a DensityModel, out: &mut ArrayVec<Leaf<'a>, MAX_LAYERS>) -> bool {
    let leaf = match model {
        DensityModel::Sum(sum) => return sum.layers().iter().all(|m| collect(m, out)),
        DensityModel::Homogeneous(m) => Leaf::Homogeneous(m.density_value()),
        DensityModel::ExponentialMist(m) => Leaf::Mist(m),
        DensityModel::GaussianRadial(m) => Leaf::Gaussian(m),
        DensityModel::ExponentialRadial(m) => Leaf::Exponential(m),
        DensityModel::RadialProfile(m) => Leaf::Profile(m),
    };
    out.try_push(leaf).is_ok()
}

fn radial_coord(ray: &Ray, center: crate::DVec3) -> Coord {
    let v = ray.origin() - center;
    let d = ray.direction();
    let beta = d.dot(v);
    let w = v - beta * d;
    let (rc2, rc) = (w.length_squared(), crate::ray::length(w));
    Coord::Radial {
        center,
        beta,
        approach: Approach { rc2, rc },
        offset: crate::ray::length(v),
    }
}

/// Where the integrators cut an unbounded Gaussian: B·(S² − s₀²) = this, so the part left
/// out is below e^(−50) ≈ 2·10⁻²² of the density at s₀ (and is bounded analytically).
pub const GAUSSIAN_TAIL_EXPONENT: f64 = 50.0;

/// `r` moved back onto the outer radius when rounding alone put it outside: a piece that
/// ends at the support's edge is evaluated there from the inside (σ jumps to 0 beyond).
#[inline]
fn onto_support(r: f64, r_max: f64) -> f64 {
    if r > r_max && r <= r_max * (1.0 + 8.0 * f64::EPSILON) {
        r_max
    } else {
        r
    }
}

/// The sample interval [r_(j−1), r_j] of profile `p` that holds radius `r`: `Some(j)`,
/// j ≥ 1, clamped to the last interval beyond the last radius; `None` at or below the
/// first radius, where σ is constant.
#[inline]
fn sample_interval(p: &RadialProfile, r: f64) -> Option<usize> {
    let radii = p.radii();
    (r > radii[0]).then(|| radii.partition_point(|&ri| ri < r).min(radii.len() - 1))
}

impl Leaf<'_> {
    /// σ at ray coordinate |s| = `x` (radial leaves).
    #[inline]
    fn radial(&self, x: f64, c: &Approach) -> f64 {
        match *self {
            Leaf::Gaussian(g) => mul_exp(g.density_value(), -c.gaussian_exponent(g.falloff(), x)),
            Leaf::Exponential(e) => e.density_at_radius(onto_support(c.radius(x), e.max_radius())),
            Leaf::Profile(p) => p.density_at_radius(onto_support(c.radius(x), p.max_radius())),
            Leaf::Homogeneous(_) | Leaf::Mist(_) => unreachable!("planar leaf"),
        }
    }

    /// The end of the leaf's support in |s| (∞ for the Gaussian, 0 when the ray misses it).
    fn support_end(&self, c: &Approach) -> f64 {
        let r_max = match *self {
            Leaf::Exponential(e) => e.max_radius(),
            Leaf::Profile(p) => p.max_radius(),
            _ => return f64::INFINITY,
        };
        c.s_at(r_max)
    }

    /// The first place after `x` where the leaf's shape may change (radial leaves, |s|).
    fn next_break(&self, x: f64, c: &Approach) -> f64 {
        let mut next = f64::INFINITY;
        let mut consider = |b: f64| {
            if b > x && b < next {
                next = b;
            }
        };
        consider(self.support_end(c));
        match *self {
            Leaf::Gaussian(_) | Leaf::Exponential(_) => {}
            Leaf::Profile(p) => {
                // The first sample radius whose crossing lies beyond x (the search on r²
                // can land on the crossing at x itself through rounding: step past it).
                let r_x2 = x.mul_add(x, c.rc2);
                let radii = p.radii();
                let mut i = if r_x2.is_finite() {
                    radii.partition_point(|&r| r * r <= r_x2)
                } else {
                    let r_x = c.radius(x);
                    radii.partition_point(|&r| r <= r_x)
                };
                while i < radii.len() && c.s_at(radii[i]) <= x {
                    i += 1;
                }
                if i < radii.len() {
                    consider(c.s_at(radii[i]));
                }
            }
            Leaf::Homogeneous(_) | Leaf::Mist(_) => {}
        }
        next
    }

    /// The leaf's shape on a piece whose midpoint is `x` (radial, |s|).
    fn radial_shape(&self, x: f64, c: &Approach) -> Shape {
        if x >= self.support_end(c) {
            return Shape::Absent;
        }
        match *self {
            // ln σ = ln A − B·(s² + r_c²) and ln A − B·(√(s² + r_c²) − R) are concave in s
            // (ρ = √(s² + r_c²) is convex), over the whole fold: no split is needed.
            Leaf::Gaussian(_) | Leaf::Exponential(_) => Shape::LogConcave,
            Leaf::Profile(p) => {
                // σ linear in r with slope ≤ 0 between samples and ρ convex in s: f is
                // concave on each piece (linear where r_c = 0), constant below r₀.
                let densities = p.densities();
                let Some(i) = sample_interval(p, c.radius(x)) else {
                    return Shape::Constant;
                };
                if densities[i] == densities[i - 1] {
                    Shape::Constant
                } else {
                    Shape::Concave
                }
            }
            Leaf::Homogeneous(_) | Leaf::Mist(_) => unreachable!("planar leaf"),
        }
    }
}

impl Group<'_> {
    /// Number of layers in the group.
    pub fn len(&self) -> usize {
        self.leaves.len()
    }

    /// Each layer's σ at coordinate `x` (t for the planar group, |s| for radial ones).
    #[inline]
    pub fn eval(&self, x: f64) -> Values {
        let mut out = [0.0; MAX_GROUP];
        match self.coord {
            Coord::Planar => {
                let p = self.ray.at(x);
                for (o, leaf) in out.iter_mut().zip(&self.leaves) {
                    *o = match *leaf {
                        Leaf::Homogeneous(a) => a,
                        Leaf::Mist(m) => m.density(p),
                        _ => unreachable!("radial leaf in the planar group"),
                    };
                }
            }
            Coord::Radial { approach, .. } => {
                for (o, leaf) in out.iter_mut().zip(&self.leaves) {
                    *o = leaf.radial(x, &approach);
                }
            }
        }
        out
    }

    /// For a profile layer `i`: d/dx of σ at `x` on the piece whose interior contains
    /// `inside` (the one-sided derivative at a piece's end): σ'(r)·s/ρ with σ'(r) the
    /// sample slope there. Zero for the other layers (only profiles use it).
    #[inline]
    pub fn profile_slope(&self, i: usize, x: f64, inside: f64) -> f64 {
        let (Coord::Radial { approach, .. }, Leaf::Profile(p)) = (self.coord, self.leaves[i])
        else {
            return 0.0;
        };
        let rho = approach.radius(x);
        // dρ/ds = s/ρ (→ 1 at s = 0 when r_c = 0, where ρ = s).
        let drho = if rho > 0.0 { x / rho } else { 1.0 };
        let (radii, densities) = (p.radii(), p.densities());
        let Some(j) = sample_interval(p, approach.radius(inside)) else {
            return 0.0;
        };
        (densities[j] - densities[j - 1]) / (radii[j] - radii[j - 1]) * drho
    }

    /// For a log-concave layer `i`: d(ln σ)/dx at `x` (no evaluation needed: −B·z_d for
    /// the mist, −2B·s for the Gaussian, −B·s/ρ for the radial exponential).
    #[inline]
    pub fn log_slope(&self, i: usize, x: f64) -> f64 {
        match (self.coord, self.leaves[i]) {
            (Coord::Planar, Leaf::Mist(m)) => -m.falloff() * m.up().dot(self.ray.direction()),
            (Coord::Radial { .. }, Leaf::Gaussian(g)) => -2.0 * g.falloff() * x,
            (Coord::Radial { approach, .. }, Leaf::Exponential(e)) => {
                let rho = approach.radius(x);
                -e.falloff() * if rho > 0.0 { x / rho } else { 1.0 }
            }
            _ => 0.0,
        }
    }

    /// For a log-concave layer `i`: ln(σ(`x_r`)/σ(`x_l`)) in closed form (−B·z_d·Δt,
    /// −B·(s_r² − s_l²), −B·(ρ_r − ρ_l) = −B·(s_r² − s_l²)/(ρ_r + ρ_l)), free of the
    /// cancellation of a logarithm of two nearby values.
    #[inline]
    pub fn log_ratio(&self, i: usize, x_l: f64, x_r: f64) -> f64 {
        let squares = (x_r - x_l) * (x_r + x_l);
        match (self.coord, self.leaves[i]) {
            (Coord::Planar, Leaf::Mist(m)) => {
                -m.falloff() * m.up().dot(self.ray.direction()) * (x_r - x_l)
            }
            // Where the squares overflow, in factors that do not (each ≤ the exact value).
            (Coord::Radial { .. }, Leaf::Gaussian(g)) if squares.is_finite() => {
                -g.falloff() * squares
            }
            (Coord::Radial { .. }, Leaf::Gaussian(g)) => {
                let root = g.falloff().sqrt();
                -(root * (x_r - x_l)) * (root * (x_r + x_l))
            }
            (Coord::Radial { approach, .. }, Leaf::Exponential(e)) => {
                let (rho_l, rho_r) = (approach.radius(x_l), approach.radius(x_r));
                if !squares.is_finite() {
                    -e.falloff() * ((x_r - x_l) * ((x_r + x_l) / (rho_l + rho_r)))
                } else if rho_l + rho_r > 0.0 {
                    -e.falloff() * squares / (rho_l + rho_r)
                } else {
                    0.0
                }
            }
            _ => 0.0,
        }
    }

    /// Layer `i`'s rounding scale S at coordinate `x` (the bounded module's "Rounding"):
    /// σ computed there is within e^((S + 3)·u) − 1 relative of σ at the exact point of the
    /// ray it describes. 0 for layers with no exponent (homogeneous; a profile's rounding is
    /// absolute, see [`Group::profile_radial_slope`]).
    #[inline]
    pub fn rounding_scale(&self, i: usize, x: f64) -> f64 {
        match (self.coord, self.leaves[i]) {
            (Coord::Planar, Leaf::Mist(m)) => {
                // x̂ = o + t·d to u·(|t| + |x|) per unit direction, the altitude's dot and
                // subtraction add 4u·|x| + u·(|x| + |base|), X = B·h its own u·X.
                // (B first throughout: the scale is invariant under a change of unit, its
                // factors are not.)
                let (b, p) = (m.falloff(), crate::ray::length(self.ray.at(x)));
                b * x.abs() + 7.0 * (b * p) + 2.0 * (b * m.base().abs())
            }
            (
                Coord::Radial {
                    approach, offset, ..
                },
                Leaf::Gaussian(g),
            ) => {
                // Δρ ≤ u·(7.1·|v| + 3ρ) (β, w = v − β·d and r_c² round with |v|), so
                // Δ(B·ρ²) ≤ u·B·ρ·(14.2·|v| + 5ρ).
                let b_rho = g.falloff() * approach.radius(x);
                15.0 * (b_rho * offset) + 5.0 * (b_rho * approach.radius(x))
            }
            (
                Coord::Radial {
                    approach, offset, ..
                },
                Leaf::Exponential(e),
            ) => {
                // Δ(B·(ρ − R)) ≤ u·B·(7.1·|v| + 3ρ + 2·(ρ + R)).
                let b = e.falloff();
                8.0 * (b * offset) + 5.0 * (b * approach.radius(x)) + 2.0 * (b * e.radius())
            }
            _ => 0.0,
        }
    }

    /// The value below which layer `i`'s σ = A·e^(−X) may come from a subnormal e^(−X) or
    /// be subnormal itself (max(A, 1)·2⁻¹⁰²²), so that only its absolute error, at most
    /// that level times 2⁻⁵², is known; 2⁻¹⁰²² for a profile, 0 for a homogeneous layer.
    #[inline]
    pub fn underflow_level(&self, i: usize) -> f64 {
        f64::MIN_POSITIVE
            * match self.leaves[i] {
                Leaf::Homogeneous(_) => 0.0,
                Leaf::Mist(m) => m.density_value().max(1.0),
                Leaf::Gaussian(g) => g.density_value().max(1.0),
                Leaf::Exponential(e) => e.density_value().max(1.0),
                Leaf::Profile(_) => 1.0,
            }
    }

    /// Layer `i`'s rounding scale for a tail bound taken at `x` (an unbounded ray's end):
    /// σ(x)'s own, plus 3/|up·d| for a mist, whose tail σ(x)/(B·up·d) divides by the
    /// rounded up·d (within 3u of the exact dot of unit vectors).
    #[inline]
    pub fn tail_scale(&self, i: usize, x: f64) -> f64 {
        let own = self.rounding_scale(i, x);
        match (self.coord, self.leaves[i]) {
            (Coord::Planar, Leaf::Mist(m)) => own + 3.0 / m.up().dot(self.ray.direction()).abs(),
            _ => own,
        }
    }

    /// Layer `i`'s rounding scale of its closed-form log-ratio δ over [`x_l`, `x_r`]
    /// beyond its own 4u relative, times the sensitivity min(1, 1/|δ|) of
    /// E(δ) = expm1(δ)/δ to it: 3·B·h for a mist (the rounded up·d), the ends' ρ for a
    /// radial exponential, 0 for a Gaussian (δ from the coordinates themselves).
    #[inline]
    pub fn ratio_scale(&self, i: usize, x_l: f64, x_r: f64, delta: f64) -> f64 {
        let g = if delta == 0.0 {
            1.0
        } else {
            (1.0 / delta.abs()).min(1.0)
        };
        match (self.coord, self.leaves[i]) {
            // 3·B·h·min(1, 1/|δ|), h/|δ| first (B·h may overflow where 3/|up·d| does not).
            (Coord::Planar, Leaf::Mist(m)) => {
                3.0 * m.falloff() * ((x_r - x_l) / delta.abs().max(1.0))
            }
            (Coord::Radial { .. }, Leaf::Exponential(_)) => {
                (self.rounding_scale(i, x_l) + self.rounding_scale(i, x_r)) * g
            }
            _ => 0.0,
        }
    }

    /// For a profile layer `i`: the absolute rounding of its σ at |s| = `x` per unit u
    /// from that of ρ there, |dσ/dr|·(8·|v| + 5ρ) (ρ as in [`Group::rounding_scale`], and
    /// the interpolation's r − r₀), with dσ/dr the slope of the sample interval that holds
    /// ρ(`inside`); `None` for the other layers.
    #[inline]
    pub fn profile_rounding(&self, i: usize, x: f64, inside: f64) -> Option<f64> {
        let (
            Coord::Radial {
                approach, offset, ..
            },
            Leaf::Profile(p),
        ) = (self.coord, self.leaves[i])
        else {
            return None;
        };
        let (radii, densities) = (p.radii(), p.densities());
        let Some(j) = sample_interval(p, approach.radius(inside)) else {
            return Some(0.0);
        };
        let slope = (densities[j - 1] - densities[j]) / (radii[j] - radii[j - 1]);
        Some(8.0 * (slope * offset) + 5.0 * (slope * approach.radius(x)))
    }

    /// The absolute slack, in τ, of how far rounding can move the ends of the ray's
    /// segment and the layers' support edges in the group's coordinate, where σ is at most
    /// `peak` (the bounded module's "Rounding"): the fold's β = d·(o − c) is within
    /// 4.02u·|o − c| of its exact value and β + t_end rounds by u·|β + t_end|; a support
    /// edge s_e = √(r_max² − r_c²) moves by min(D/(2·s_e), √D) for
    /// D = Δ(r_c²) + Δ(r_max²) ≤ u·(15·|v|·r_c + 3r_c² + 3r_max²); each moved end counts
    /// 4u·`peak` per unit length (both sides of the fold, weight 2), an edge its layer's σ
    /// there (at most `peak`). 0 for the planar group, whose t is exact.
    pub fn segment_rounding(&self, t_end: f64, peak: f64) -> f64 {
        let Coord::Radial {
            beta,
            approach,
            offset,
            ..
        } = self.coord
        else {
            return 0.0;
        };
        if peak == 0.0 {
            return 0.0;
        }
        const U: f64 = f64::EPSILON / 2.0;
        // Each product with `peak` first: the slack is invariant under a change of unit.
        let mut ends = 4.1 * (peak * offset) + peak * beta.abs();
        if t_end.is_finite() {
            ends += peak * t_end;
        }
        let mut edges = 0.0;
        for leaf in &self.leaves {
            // σ at the edge (where it jumps to 0), not the peak: an edge far beyond the air
            // moves nothing.
            let (r_max, edge) = match *leaf {
                Leaf::Exponential(e) => (e.max_radius(), e.density_at_radius(e.max_radius())),
                Leaf::Profile(p) => (p.max_radius(), p.density_at_radius(p.max_radius())),
                _ => continue,
            };
            if !r_max.is_finite() || edge == 0.0 {
                continue;
            }
            let peak = edge.min(peak);
            let rc = approach.rc;
            let s_e = approach.s_at(r_max);
            // peak·D/(2·s_e) and peak·√D per u, in factors that do not overflow
            // (√(a + b + c) ≤ √a + √b + √c).
            let linear = 7.5 * (peak * offset) * (rc / s_e)
                + 1.5 * (peak * rc) * (rc / s_e)
                + 1.5 * (peak * r_max) * (r_max / s_e);
            let root =
                peak * ((15.0 * offset).sqrt() * rc.sqrt() + 1.8 * rc + 1.8 * r_max) / U.sqrt();
            edges += linear.min(root);
        }
        4.0 * U * (ends + edges)
    }

    /// The group's total σ at coordinate `x`.
    #[inline]
    pub fn eval_sum(&self, x: f64) -> f64 {
        self.eval(x)[..self.len()].iter().sum()
    }

    /// Calls `emit` with the pieces that cover the group over t ∈ [0, `t_end`]
    /// (`t_end` may be +∞) and returns what lies beyond them. With `split_by_shape`
    /// pieces are cut wherever a layer's shape may change (a profile's samples); without
    /// it only at the fold and every shape is [`Shape::Monotone`]. `gaussian_tail` is the exponent at which an
    /// unbounded Gaussian is cut (see [`GAUSSIAN_TAIL_EXPONENT`]).
    pub fn pieces(
        &self,
        index: usize,
        t_end: f64,
        split_by_shape: bool,
        gaussian_tail: f64,
        emit: &mut impl FnMut(Piece),
    ) -> Coverage {
        let nothing = Coverage::Finite {
            tail_lo: 0.0,
            tail_hi: 0.0,
        };
        if t_end == 0.0 {
            return nothing;
        }
        let mut shapes = [Shape::Absent; MAX_GROUP];
        match self.coord {
            Coord::Planar => {
                let (mut t_cut, mut any) = (0.0f64, false);
                for (shape, leaf) in shapes.iter_mut().zip(&self.leaves) {
                    let (density, z_d_falloff) = match *leaf {
                        Leaf::Homogeneous(a) => (a, 0.0),
                        Leaf::Mist(m) => (
                            m.density_value(),
                            m.up().dot(self.ray.direction()) * m.falloff(),
                        ),
                        _ => unreachable!(),
                    };
                    if density == 0.0 {
                        continue;
                    }
                    any = true;
                    // ln σ is linear in t: log-concave (and log-convex).
                    *shape = if z_d_falloff == 0.0 {
                        Shape::Constant
                    } else if split_by_shape {
                        Shape::LogConcave
                    } else {
                        Shape::Monotone
                    };
                    if t_end == f64::INFINITY {
                        if z_d_falloff <= 0.0 {
                            return Coverage::Infinite;
                        }
                        // Upward to infinity: two scale lengths along the ray, then the
                        // exact tail ∫_T^∞ σ dt = σ(T)/(B·z_d).
                        // (At most a quarter of the largest float: a subnormal B·z_d
                        // would give an infinite piece, and sums of its ends overflow.)
                        t_cut = t_cut.max(2.0 / z_d_falloff).min(f64::MAX / 4.0);
                    }
                }
                if !any {
                    return nothing;
                }
                let end = if t_end.is_finite() { t_end } else { t_cut };
                emit(Piece {
                    group: index,
                    lo: 0.0,
                    hi: end,
                    weight: 1.0,
                    shapes,
                });
                if t_end.is_finite() {
                    return nothing;
                }
                let values = self.eval(end);
                let mut tail = 0.0;
                for (leaf, value) in self.leaves.iter().zip(values) {
                    if let Leaf::Mist(m) = *leaf
                        && m.density_value() > 0.0
                    {
                        tail += value / (m.falloff() * m.up().dot(self.ray.direction()));
                    }
                }
                Coverage::Finite {
                    tail_lo: tail,
                    tail_hi: tail,
                }
            }
            Coord::Radial { beta, approach, .. } => {
                let support = self
                    .leaves
                    .iter()
                    .map(|l| l.support_end(&approach))
                    .fold(0.0, f64::max);
                let (mut a, mut b) = (beta.max(-support), (beta + t_end).min(support));
                // Each layer's reach from s₀ (the point of [a, b] nearest the closest
                // approach): a Gaussian or a radial exponential where it has fallen by
                // e^(−tail) from its value at s₀ (an exponential at most to its support's
                // end), a profile at its support's end. Past the farthest reach S, on each
                // side of the closest approach that goes beyond it, what is left is bounded:
                // a Gaussian's by the Mills ratio ∫_S^∞ e^(−B·s²) ds ≤ e^(−B·S²)/(2BS); an
                // exponential's by ∫_S^∞ σ ds ≤ σ(S)·ρ(S)/(B·S), since ρ is convex,
                // ρ(s) ≥ ρ(S) + (s − S)·S/ρ(S). (Else a spike far narrower than the ray, or
                // a layer 10⁸⁴ thick inside a support of 10¹⁸⁶, is left for bisection to
                // find or is invisible to every rule on the whole piece.)
                let s0 = if b < 0.0 { -b } else { a.max(0.0) };
                let reach = self
                    .leaves
                    .iter()
                    .map(|l| match *l {
                        Leaf::Gaussian(g) => {
                            let cut = (s0 * s0 + gaussian_tail / g.falloff()).sqrt();
                            if cut.is_finite() {
                                cut
                            } else {
                                s0.hypot(gaussian_tail.sqrt() / g.falloff().sqrt())
                            }
                        }
                        Leaf::Exponential(e) => {
                            let end = l.support_end(&approach);
                            let cut =
                                approach.s_at(approach.radius(s0) + gaussian_tail / e.falloff());
                            if cut > s0 { cut.min(end) } else { end }
                        }
                        _ => l.support_end(&approach),
                    })
                    .fold(0.0, f64::max)
                    // A falloff below ~1e−307 overflows a cut: stop at a quarter of the
                    // largest float rather than make an infinite piece (NaN quadrature),
                    // so that sums of piece ends cannot overflow either.
                    .min(f64::MAX / 4.0);
                let sides = f64::from(u8::from(reach < b)) + f64::from(u8::from(reach < -a));
                let mut tail_hi = 0.0;
                if sides > 0.0 && reach > 0.0 {
                    let r = approach.radius(reach);
                    for leaf in &self.leaves {
                        tail_hi += sides
                            * match *leaf {
                                Leaf::Gaussian(g) => {
                                    leaf.radial(reach, &approach) / (2.0 * g.falloff() * reach)
                                }
                                Leaf::Exponential(e) if leaf.support_end(&approach) > reach => {
                                    leaf.radial(reach, &approach) * (r / reach) / e.falloff()
                                }
                                _ => 0.0,
                            };
                    }
                    (a, b) = (a.max(-reach), b.min(reach));
                }
                if !(a < b) {
                    return Coverage::Finite {
                        tail_lo: 0.0,
                        tail_hi,
                    };
                }
                let mut folded = |lo: f64, hi: f64, weight: f64| {
                    let mut x = lo;
                    while x < hi {
                        let next = if split_by_shape {
                            self.leaves
                                .iter()
                                .map(|l| l.next_break(x, &approach))
                                .fold(hi, f64::min)
                        } else {
                            hi
                        };
                        let mid = 0.5 * x + 0.5 * next;
                        for (shape, leaf) in shapes.iter_mut().zip(&self.leaves) {
                            *shape = match leaf.radial_shape(mid, &approach) {
                                Shape::Absent => Shape::Absent,
                                _ if !split_by_shape => Shape::Monotone,
                                s => s,
                            };
                        }
                        emit(Piece {
                            group: index,
                            lo: x,
                            hi: next,
                            weight,
                            shapes,
                        });
                        x = next;
                    }
                };
                if a < 0.0 && b > 0.0 {
                    let (near, far) = ((-a).min(b), (-a).max(b));
                    folded(0.0, near, 2.0);
                    folded(near, far, 1.0);
                } else if b <= 0.0 {
                    folded(-b, -a, 1.0);
                } else {
                    folded(a, b, 1.0);
                }
                Coverage::Finite {
                    tail_lo: 0.0,
                    tail_hi,
                }
            }
        }
    }
}

/// One layer of a group on one piece, evaluated from a reference point of the piece
/// rather than from the ray's origin (see [`Anchored`]).
#[derive(Clone, Copy, Debug)]
enum Local {
    /// σ = `value` on the whole piece (a homogeneous layer, a constant or absent one).
    Constant(f64),
    /// Mist: σ = σ_r·e^(−k·(w − w_r)), k = B·z_d, w_r the piece's denser end.
    Planar { sigma_r: f64, k: f64, w_r: f64 },
    /// Gaussian: σ = σ_a·e^(−B·q), q = s² − a² = v·(2a + v).
    Gaussian { sigma_a: f64, falloff: f64 },
    /// Radial exponential: σ = σ_a·e^(−B·(ρ − ρ_a)), ρ − ρ_a = q/(ρ + ρ_a).
    Exponential { sigma_a: f64, falloff: f64 },
    /// Profile between two samples: σ = σ_a + m·(ρ − ρ_a), kept within [`lo`, `hi`].
    Linear {
        sigma_a: f64,
        slope: f64,
        lo: f64,
        hi: f64,
    },
}

/// A group on one piece, evaluated at offsets w ∈ [0, `len`] from the piece's start x₀
/// (in the group's coordinate: t for the planar group, |s| for a radial one) with each
/// layer's value taken once at a reference point of the piece and the rest from the
/// difference of its exponent (or of ρ) to there, in closed form:
///
/// - mist: ln σ is linear in t, so σ(w) = σ_r·e^(−B·z_d·(w − w_r)), σ_r at the piece's
///   denser end (from the origin's altitude and z_d·t, as the closed form);
/// - radial layers, with a = x₀ and s = a + v (v = w plus the start's residual, below):
///   s² − a² = v·(2a + v) =: q, ρ² = ρ_a² + q, ρ − ρ_a = q/(ρ + ρ_a); so the Gaussian is
///   σ_a·e^(−B·q), the exponential σ_a·e^(−B·(ρ − ρ_a)), a profile between samples
///   σ_a + m·(ρ − ρ_a).
///
/// Why: evaluated from the ray's origin, each node's σ carries its own rounding of the
/// exponent, up to S·u relative (S = B·|x| for a mist at a point x, B·ρ for a radial
/// layer, u = 2⁻⁵³), independently from node to node: noise no tolerance below S·u can
/// see through (at S = 10⁷ that is 10⁻⁹). Here the nodes of a piece share σ_r's rounding
/// (a common factor, which moves τ by S·u as the inputs' own rounding does) and differ
/// among themselves only by the rounding of the small differences, ~u relative. And a
/// radial piece's coordinate |s| = |t + β| is a double that rounds the segment away when
/// |β| ≫ t_end (a segment of 10⁻⁸ at |β| = 700 spans only ~10⁵ doubles): the offsets w
/// keep it, and the residual `e₀` (x₀'s true value is x₀ + e₀; see
/// [`Group::boundary_residual`]) puts the end back that the sum β + t_end rounded.
#[derive(Clone, Debug)]
pub struct Anchored {
    layers: ArrayVec<Local, MAX_GROUP>,
    /// x₀ and its residual (radial pieces; 0 for planar ones).
    a: f64,
    e: f64,
    /// ρ_a² = a² + r_c² (∞ where it overflowed) and ρ_a; r_c.
    rho_a2: f64,
    rho_a: f64,
    rc: f64,
}

impl Anchored {
    /// The group's total σ at offset `w` from the piece's start.
    #[inline]
    pub fn eval_sum(&self, w: f64) -> f64 {
        let v = w + self.e;
        // q = s² − a², in factors where the product overflows (only beyond ~10¹⁵⁴).
        let radial = self
            .layers
            .iter()
            .any(|l| !matches!(l, Local::Constant(_) | Local::Planar { .. }));
        let (q, drho) = if radial {
            let q = v * (2.0 * self.a + v);
            let r2 = self.rho_a2 + q;
            let rho = if r2.is_finite() {
                r2.sqrt()
            } else {
                (self.a + v).hypot(self.rc)
            };
            let sum = rho + self.rho_a;
            let drho = if q.is_finite() {
                if sum > 0.0 { q / sum } else { 0.0 }
            } else {
                v * ((2.0 * self.a + v) / sum)
            };
            (q, drho)
        } else {
            (0.0, 0.0)
        };
        let mut total = 0.0;
        for layer in &self.layers {
            total += match *layer {
                Local::Constant(value) => value,
                Local::Planar { sigma_r, k, w_r } => scaled(sigma_r, -k * (w - w_r)),
                Local::Gaussian { sigma_a, falloff } if q.is_finite() => {
                    scaled(sigma_a, -falloff * q)
                }
                Local::Gaussian { sigma_a, falloff } => {
                    let root = falloff.sqrt();
                    scaled(sigma_a, -(root * v) * (root * (2.0 * self.a + v)))
                }
                Local::Exponential { sigma_a, falloff } => scaled(sigma_a, -falloff * drho),
                Local::Linear {
                    sigma_a,
                    slope,
                    lo,
                    hi,
                } => slope.mul_add(drho, sigma_a).clamp(lo, hi),
            };
        }
        total
    }
}

/// σ_ref·e^x: 0 where σ_ref is, ∞ where it overflowed (σ beyond `f64::MAX` at the piece's
/// densest point, whose first sub-piece is at least one scale or one ulp long: τ is ∞,
/// not 0·∞ = NaN, nor 0 where the exponential underflowed at every node).
#[inline]
fn scaled(sigma_ref: f64, x: f64) -> f64 {
    if sigma_ref == 0.0 || sigma_ref == f64::INFINITY {
        sigma_ref
    } else {
        sigma_ref * x.exp()
    }
}

impl Group<'_> {
    /// The residual of a piece boundary `x` (in the group's coordinate) that stands for
    /// the segment's end: a radial group's pieces end at |s| = |β + t_end| rounded to a
    /// double b, whose exact value is b + e (e by Knuth's two-sum, exact); every other
    /// boundary (0, β itself, the closest approach, sample and support radii, cuts) is the
    /// double it is. 0 for the planar group, whose coordinate t is the ray's own.
    pub fn boundary_residual(&self, x: f64, t_end: f64) -> f64 {
        let Coord::Radial { beta, .. } = self.coord else {
            return 0.0;
        };
        if !t_end.is_finite() {
            return 0.0;
        }
        let b = beta + t_end;
        let bb = b - beta;
        let e = (beta - (b - bb)) + (t_end - bb);
        if b == 0.0 || e == 0.0 {
            0.0
        } else if x == b {
            e
        } else if x == -b {
            -e
        } else {
            0.0
        }
    }

    /// Layer `i`'s length scale on the piece [`lo`, `hi`] of shape `shape`, measured from
    /// the end where it is densest, and whether that end is `hi`: the distance over which
    /// ln σ changes by 1 from there (none where σ is constant, absent, or only a profile's
    /// samples and the closest approach, which are piece ends already, shape it).
    ///
    /// - mist: 1/(B·|z_d|), from the lower end;
    /// - Gaussian, from s = lo: B·((lo + δ)² − lo²) = 1, δ = c/(lo + √(lo² + c)), c = 1/B
    ///   (1/√B at the closest approach, ~1/(2B·lo) far from it);
    /// - radial exponential, from s = lo: B·(ρ(lo + δ) − ρ_lo) = 1,
    ///   δ = m/(lo + √(lo² + m)), m = c·(2ρ_lo + c) (~√(2ρ/B) at the closest approach
    ///   when B·r_c ≫ 1, ~1/B when the ray passes near the centre, ~ρ/(B·lo) further on).
    pub fn feature_scale(&self, i: usize, lo: f64, shape: Shape) -> Option<(f64, bool)> {
        if matches!(shape, Shape::Absent | Shape::Constant) {
            return None;
        }
        let scale = match (self.coord, self.leaves[i]) {
            (Coord::Planar, Leaf::Mist(m)) => {
                let k = m.falloff() * m.up().dot(self.ray.direction());
                return (k != 0.0)
                    .then(|| (1.0 / k.abs(), k < 0.0))
                    .filter(|(l, _)| l.is_finite() && *l > 0.0);
            }
            (Coord::Radial { .. }, Leaf::Gaussian(g)) => {
                let c = 1.0 / g.falloff();
                c / (lo + lo.hypot(c.sqrt()))
            }
            (Coord::Radial { approach, .. }, Leaf::Exponential(e)) => {
                let c = 1.0 / e.falloff();
                let m = c * (2.0 * approach.radius(lo) + c);
                m / (lo + lo.hypot(m.sqrt()))
            }
            _ => return None,
        };
        (scale.is_finite() && scale > 0.0).then_some((scale, false))
    }

    /// The group on offsets [`w0`, `w1`] from the anchor x_a = `x` (true value `x + e`),
    /// an end of a piece whose layers have shapes `shapes`, for evaluation at offsets from
    /// x_a (see [`Anchored`]): the anchor is the piece's start or, for the part of a planar
    /// piece nearer its end where a mist is densest there, its end (offsets ≤ 0), so that
    /// points within a scale of either end are resolved however long the piece.
    pub fn anchored(
        &self,
        (x, e): (f64, f64),
        (w0, w1): (f64, f64),
        shapes: &[Shape; MAX_GROUP],
    ) -> Anchored {
        let (lo, e_lo) = (x, e);
        let mut layers = ArrayVec::new();
        match self.coord {
            Coord::Planar => {
                let origin = self.ray.origin();
                for (leaf, shape) in self.leaves.iter().zip(shapes) {
                    layers.push(match (*leaf, shape) {
                        (_, Shape::Absent) => Local::Constant(0.0),
                        (Leaf::Homogeneous(a), _) => Local::Constant(a),
                        (Leaf::Mist(m), _) => {
                            let z_d = m.up().dot(self.ray.direction());
                            let k = m.falloff() * z_d;
                            // The denser end: where the exponent is smallest. Its altitude
                            // is the anchor's (one rounding) plus the offset's climb, so
                            // that an offset below the anchor's ulp still counts.
                            let w_r = if k < 0.0 { w1 } else { w0 };
                            let h = if z_d == 0.0 {
                                m.altitude(origin)
                            } else {
                                z_d.mul_add(w_r, z_d.mul_add(lo, m.altitude(origin)))
                            };
                            let sigma_r = mul_exp(m.density_value(), -(m.falloff() * h));
                            Local::Planar { sigma_r, k, w_r }
                        }
                        _ => unreachable!("radial leaf in the planar group"),
                    });
                }
                Anchored {
                    layers,
                    a: lo,
                    e: 0.0,
                    rho_a2: 0.0,
                    rho_a: 0.0,
                    rc: 0.0,
                }
            }
            Coord::Radial { approach, .. } => {
                let (a, e) = (lo, e_lo);
                let rho_a2 = a.mul_add(a, approach.rc2);
                let rho_a = approach.radius(a);
                // The piece's interior, for the profile's sample interval.
                let inside = approach.radius(a + (0.5 * w0 + 0.5 * w1));
                for (leaf, shape) in self.leaves.iter().zip(shapes) {
                    layers.push(match (*leaf, shape) {
                        (_, Shape::Absent) => Local::Constant(0.0),
                        (Leaf::Gaussian(g), _) => Local::Gaussian {
                            sigma_a: mul_exp(
                                g.density_value(),
                                -approach.gaussian_exponent(g.falloff(), a),
                            ),
                            falloff: g.falloff(),
                        },
                        (Leaf::Exponential(x), _) => Local::Exponential {
                            sigma_a: if onto_support(rho_a, x.max_radius()) <= x.max_radius() {
                                mul_exp(x.density_value(), -(x.falloff() * (rho_a - x.radius())))
                            } else {
                                0.0
                            },
                            falloff: x.falloff(),
                        },
                        (Leaf::Profile(p), _) => {
                            let (radii, densities) = (p.radii(), p.densities());
                            if let Some(j) = sample_interval(p, inside) {
                                let slope =
                                    (densities[j] - densities[j - 1]) / (radii[j] - radii[j - 1]);
                                // σ at ρ_a on the line through the interval's samples.
                                let f = (rho_a - radii[j - 1]) / (radii[j] - radii[j - 1]);
                                let sigma_a =
                                    f.mul_add(densities[j] - densities[j - 1], densities[j - 1]);
                                Local::Linear {
                                    sigma_a,
                                    slope,
                                    lo: densities[j],
                                    hi: densities[j - 1],
                                }
                            } else {
                                Local::Constant(densities[0])
                            }
                        }
                        _ => unreachable!("planar leaf in a radial group"),
                    });
                }
                Anchored {
                    layers,
                    a,
                    e,
                    rho_a2,
                    rho_a,
                    rc: approach.rc,
                }
            }
        }
    }
}
