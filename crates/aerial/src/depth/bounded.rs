//! Error-bounded optical depth with a second-order certified bracket.
//!
//! The model's layers are gathered into groups that share a coordinate and cut into pieces
//! on which every layer is monotone with a known convexity ([`along`](super::along)). On a
//! region [l, r] of width h with a layer's values f_l, f_m, f_r at its ends and midpoint,
//! the layer's integral is certified to lie in
//!
//! - convex:  [h·f_m, h·(f_l + 2·f_m + f_r)/4]  (tangent at the midpoint below, the two
//!   chords above),
//! - concave: the same two numbers the other way round,
//! - monotone only (a 2·10⁻⁹-wide collar around an inflection point):
//!   [h/2·(min(f_l,f_m) + min(f_m,f_r)), h/2·(max(f_l,f_m) + max(f_m,f_r))],
//!
//! each times the fold weight, and the region's bracket is the sum over its layers. The
//! bracket's width is O(h³·f''), so halving a region cuts its uncertainty by about 8 for
//! two new evaluations. With the totals τ ∈ [τ_lo, τ_hi], the true transmittance lies in
//! [e^(−τ_hi), e^(−τ_lo)]; the method returns the interval's midpoint, whose error is at
//! most half its width, and stops once that is ≤ ε. Until then it bisects the region of
//! widest bracket over all groups at once, so layers of different geometry (each group
//! in its own fold) share one ε wherever the uncertainty is largest.
//!
//! Storage is a fixed array of [`REGIONS`] regions on the stack; nothing is allocated per
//! ray. If it fills before ε is met, the method switches to a streaming pass that cuts
//! every piece into m equal regions and keeps only running sums, raising m by the observed
//! O(m⁻²) convergence until the bracket meets ε; it fails with
//! [`DepthError::EpsilonNotMet`] only past [`MAX_EVALUATIONS`].
//!
//! Floating-point rounding of σ and of the sums (~10⁻¹⁵ relative) is far below the
//! smallest ε served (10⁻⁹) and is not included in the bound.

use super::along::{
    self, Coverage, GAUSSIAN_TAIL_EXPONENT, Group, Grouping, MAX_GROUP, MAX_LAYERS, Piece, Shape,
    Values,
};
use super::{DepthError, Estimate};
use crate::Ray;
use crate::density::DensityModel;
use arrayvec::ArrayVec;

/// Regions held at once before the streaming pass takes over.
pub const REGIONS: usize = 256;
/// Evaluation budget after which [`DepthError::EpsilonNotMet`] is returned.
pub const MAX_EVALUATIONS: u64 = 200_000_000;
const PIECES: usize = 64;

/// The certified bracket (lower bound, width) of `weight`·∫ f over a region of width `h`
/// for one layer of the given shape.
#[inline]
fn layer_bracket(shape: Shape, f_l: f64, f_m: f64, f_r: f64) -> (f64, f64) {
    let (a, b) = match shape {
        Shape::Absent => (0.0, 0.0),
        Shape::Constant => (f_m, f_m),
        Shape::Convex | Shape::Concave => (f_m, 0.25 * (f_l + 2.0 * f_m + f_r)),
        Shape::Monotone => (
            0.5 * (f_l.min(f_m) + f_m.min(f_r)),
            0.5 * (f_l.max(f_m) + f_m.max(f_r)),
        ),
    };
    // Ordering the pair also absorbs rounding where f is almost linear.
    if a <= b { (a, b - a) } else { (b, a - b) }
}

/// The region's bracket: the sum over the group's layers, times weight·h.
#[inline]
fn bracket(p: &Piece, h: f64, f_l: &Values, f_m: &Values, f_r: &Values) -> (f64, f64) {
    let (mut lo, mut width) = (0.0, 0.0);
    for i in 0..MAX_GROUP {
        let (l, w) = layer_bracket(p.shapes[i], f_l[i], f_m[i], f_r[i]);
        lo += l;
        width += w;
    }
    (p.weight * h * lo, p.weight * h * width)
}

#[derive(Clone, Copy, Debug)]
struct Region {
    piece: Piece,
    f_l: Values,
    f_m: Values,
    f_r: Values,
    /// Certified lower bound of the region's integral and the bracket's width.
    lo: f64,
    width: f64,
}

impl Region {
    fn new(piece: Piece, f_l: Values, f_m: Values, f_r: Values) -> Self {
        let (lo, width) = bracket(&piece, piece.hi - piece.lo, &f_l, &f_m, &f_r);
        Self {
            piece,
            f_l,
            f_m,
            f_r,
            lo,
            width,
        }
    }
}

/// The transmittance interval's half-width for τ ∈ [lo, lo + width].
#[inline]
fn half_width(lo: f64, width: f64) -> f64 {
    0.5 * (-lo).exp() * -(-width).exp_m1()
}

/// The estimate at the middle of the certified transmittance interval.
fn midpoint(lo: f64, width: f64, evaluations: u64) -> Estimate {
    let t_mid = (-lo).exp() - half_width(lo, width);
    let tau = if t_mid > 0.0 {
        -t_mid.ln()
    } else {
        lo + 0.5 * width
    };
    Estimate {
        tau: tau.max(0.0),
        evaluations,
    }
}

/// The summed tail bounds beyond the pieces.
pub(crate) struct Tails {
    pub lo: f64,
    pub width: f64,
}

/// Emits the pieces of every group and sums the tails beyond them; `None` when τ is
/// infinite.
pub(crate) fn for_each_piece(
    groups: &[Group<'_>],
    t_end: f64,
    split_by_shape: bool,
    gaussian_tail: f64,
    emit: &mut impl FnMut(&Group<'_>, Piece),
) -> Option<Tails> {
    let (mut lo, mut hi) = (0.0, 0.0);
    for (i, group) in groups.iter().enumerate() {
        match group.pieces(i, t_end, split_by_shape, gaussian_tail, &mut |p| {
            emit(group, p)
        }) {
            Coverage::Infinite => return None,
            Coverage::Finite { tail_lo, tail_hi } => {
                lo += tail_lo;
                hi += tail_hi;
            }
        }
    }
    Some(Tails { lo, width: hi - lo })
}

/// The groups of `model` along `ray`, or the error for too many layers.
pub(crate) fn groups_of<'a>(
    model: &'a DensityModel,
    ray: &Ray,
    grouping: Grouping,
) -> Result<ArrayVec<Group<'a>, MAX_LAYERS>, DepthError> {
    along::groups(model, ray, grouping).ok_or(DepthError::TooManyLayers { max: MAX_LAYERS })
}

pub(crate) const INFINITE: Estimate = Estimate {
    tau: f64::INFINITY,
    evaluations: 0,
};

/// τ over [0, `t_end`] with the returned transmittance within `epsilon` of the true one.
pub fn optical_depth(
    model: &DensityModel,
    ray: &Ray,
    t_end: f64,
    epsilon: f64,
) -> Result<Estimate, DepthError> {
    let groups = groups_of(model, ray, Grouping::ByCoordinate)?;
    let mut pieces = ArrayVec::<Piece, PIECES>::new();
    let mut overflow = false;
    let Some(tails) = for_each_piece(&groups, t_end, true, GAUSSIAN_TAIL_EXPONENT, &mut |_, p| {
        overflow |= pieces.try_push(p).is_err();
    }) else {
        return Ok(INFINITE);
    };
    let mut evaluations = 0u64;
    if !overflow && pieces.len() <= REGIONS {
        let mut regions = ArrayVec::<Region, REGIONS>::new();
        let mut eval = |group: usize, x: f64| {
            evaluations += 1;
            groups[group].eval(x)
        };
        let mut last: Option<(usize, f64, Values)> = None;
        for p in &pieces {
            // Adjacent pieces of one group share an end point.
            let f_l = match last {
                Some((group, x, f)) if group == p.group && x == p.lo => f,
                _ => eval(p.group, p.lo),
            };
            let f_m = eval(p.group, 0.5 * (p.lo + p.hi));
            let f_r = eval(p.group, p.hi);
            last = Some((p.group, p.hi, f_r));
            regions.push(Region::new(*p, f_l, f_m, f_r));
        }
        let mut lo = tails.lo + regions.iter().map(|r| r.lo).sum::<f64>();
        let mut width = tails.width + regions.iter().map(|r| r.width).sum::<f64>();
        loop {
            if half_width(lo, width) <= epsilon {
                return Ok(midpoint(lo, width, evaluations));
            }
            if regions.is_full() {
                break;
            }
            let widest = (0..regions.len())
                .max_by(|&a, &b| regions[a].width.total_cmp(&regions[b].width))
                .expect("an uncertain total has a region");
            let r = regions[widest];
            let (l, rr) = (r.piece.lo, r.piece.hi);
            let m = 0.5 * (l + rr);
            if !(l < m && m < rr) || r.width == 0.0 {
                // Not splittable in f64 (or the uncertainty is all in the tails).
                break;
            }
            let f_lm = eval(r.piece.group, 0.5 * (l + m));
            let f_mr = eval(r.piece.group, 0.5 * (m + rr));
            let left = Region::new(Piece { hi: m, ..r.piece }, r.f_l, f_lm, r.f_m);
            let right = Region::new(Piece { lo: m, ..r.piece }, r.f_m, f_mr, r.f_r);
            lo += left.lo + right.lo - r.lo;
            width += left.width + right.width - r.width;
            regions[widest] = left;
            regions.push(right);
        }
    }
    streaming(&groups, t_end, epsilon, evaluations)
}

/// The storage-free fallback: each pass cuts every piece into `m` equal regions and keeps
/// only running sums.
fn streaming(
    groups: &[Group<'_>],
    t_end: f64,
    epsilon: f64,
    mut evaluations: u64,
) -> Result<Estimate, DepthError> {
    let mut m: u64 = 64;
    let mut best = f64::INFINITY;
    loop {
        let (mut lo, mut width) = (0.0, 0.0);
        let mut pieces = 0u64;
        let tails = for_each_piece(
            groups,
            t_end,
            true,
            GAUSSIAN_TAIL_EXPONENT,
            &mut |group, p| {
                pieces += 1;
                let h = (p.hi - p.lo) / m as f64;
                let mut f_l = group.eval(p.lo);
                evaluations += 1 + 2 * m;
                for i in 0..m {
                    let l = p.lo + h * i as f64;
                    let r = if i + 1 == m { p.hi } else { l + h };
                    let f_m = group.eval(0.5 * (l + r));
                    let f_r = group.eval(r);
                    let (region_lo, region_width) = bracket(&p, r - l, &f_l, &f_m, &f_r);
                    lo += region_lo;
                    width += region_width;
                    f_l = f_r;
                }
            },
        )
        .expect("an infinite τ returns before streaming");
        lo += tails.lo;
        width += tails.width;
        let half = half_width(lo, width);
        if half <= epsilon {
            return Ok(midpoint(lo, width, evaluations));
        }
        best = best.min(half);
        // The bracket shrinks as m⁻²: aim a quarter beyond the predicted m.
        let predicted = (m as f64 * (half / epsilon).sqrt() * 1.25).ceil() as u64;
        m = predicted.max(2 * m);
        if evaluations + (2 * m + 1) * pieces > MAX_EVALUATIONS {
            return Err(DepthError::EpsilonNotMet {
                epsilon,
                achieved: best,
            });
        }
    }
}
