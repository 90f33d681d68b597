//! The reference integrator: adaptive Gauss–Legendre to a relative tolerance, for
//! validation.
//!
//! **Pieces.** The bounded method's pieces (split at the closest approach, profile
//! samples and outer radii, so that the integrand is smooth on every piece) are cut
//! further from what each layer knows about itself, so that no feature of the integrand
//! can hide between the nodes of a rule: for each layer its length scale ℓ on the piece
//! from the end where it is densest (`along::Group::feature_scale`: 1/(B·|up·d|) for a mist
//! from its lower end; for a Gaussian from the piece's start in |s|, 1/√B at the closest
//! approach, ~1/(2B·|s|) beyond; for a radial exponential ~√(2ρ/B) or 1/B there,
//! ~ρ/(B·|s|) beyond), cuts at ℓ, 2ℓ, 4ℓ, … from that end. The first sub-piece is one
//! scale long, so the 10-point rule resolves the densest part of every layer; the k-th
//! (k ≥ 2, [2^(k−2)·ℓ, 2^(k−1)·ℓ]) holds a mist at most e^(−2^(k−2)) of its densest value
//! (the other layers fall at least as fast in their own scales), so a sub-piece that is long
//! compared with the scale is one where the layer no longer counts. (A single rule on a
//! segment 10⁶ scales long has no node within 10⁴ scales of its ends: a mist below one
//! end was answered 0, and the steps of a profile inside it, or the near end of a
//! downward ray, were missed alike.) That costs 30 evaluations per sub-piece, about
//! log₂(L/ℓ) per layer on a segment of length L.
//!
//! **Evaluation.** Each sub-piece is evaluated at offsets from an anchor (its piece's
//! start, or its end where a mist is densest there: an offset of −1 from t_end = 10¹⁰⁰ is
//! exact, t_end − 1 rounds to t_end), each layer from one reference value on it and the closed-form difference of its exponent (or of ρ) to
//! there (`along::Anchored`): the nodes share that value's rounding and differ from one another
//! by ~u (u = 2⁻⁵³), where σ taken from the ray's origin carries an independent
//! S·u at every node (S = B·|x| for a mist at x, B·ρ for a radial layer; 10⁻⁹ at S = 10⁷,
//! which no tolerance below it could see through, so bisection ran to the budget and
//! stopped with errors of 5 %). The offsets also keep a radial segment's length, which the
//! fold coordinate s = t + β rounds away when |β| ≫ t_end (to ~ulp(β)/t_end relative, 10⁻⁶
//! at t_end = 10⁻⁸ km 1000 km from a centre).
//!
//! **Refinement.** Every sub-piece starts with its 10-point rule and the rules on its two
//! halves; an interval's error estimate is the difference of the two. Globally, the
//! interval of largest estimate is bisected (its halves each get their own two halves,
//! 40 evaluations) until the estimates sum to at most `rel_tol` times the current total.
//! The estimate bounds the error of the halves' sum (which is far smaller for a smooth
//! integrand), so the result is within ~`rel_tol` relative. An interval whose estimate is
//! at the rounding of the rule itself ([`NOISE`]·u of its value), or at depth
//! [`MAX_DEPTH`], is final: refining it only reshuffles rounding.
//!
//! **Error contract.** Relative error ≲ `rel_tol` plus ~(X + 8)·u from the rounding of
//! each layer's reference values (X ≤ ~750, the exponent where σ is still a normal
//! number), plus what the inputs' own rounding moves τ by (κ·u, κ = Σᵢ|∂ln τ/∂ln xᵢ|, as
//! for the closed forms: a mist far from its base plane in falloff lengths, a ray nearly
//! level and long). Past the evaluation budget the result is best effort, with the
//! remaining error spread evenly. Not covered: a σ beyond `f64::MAX` on a segment short
//! enough for τ to be finite (answered +∞), and a radial layer on a segment shorter than
//! half an ulp of its fold coordinate |β| (β + t_end rounds to β and the shared pieces
//! drop it: that layer counts 0). Unbounded Gaussians are cut where the rest is below
//! e^(−750) of the density there; the upward mist gets its exact tail.

use super::along::{Anchored, Group, Grouping, Piece};
use super::bounded::{INFINITE, for_each_piece, groups_of};
use super::{DepthError, Estimate};
use crate::Ray;
use crate::density::DensityModel;
use std::collections::BinaryHeap;

/// Positive nodes and weights of the 10-point Gauss–Legendre rule (mpmath, 40 digits;
/// `python3 tools/reference/gauss_legendre.py 10`).
#[allow(clippy::excessive_precision)]
const GL10: [(f64, f64); 5] = [
    (0.973_906_528_517_171_720_08, 0.066_671_344_308_688_137_594),
    (0.865_063_366_688_984_510_73, 0.149_451_349_150_580_593_15),
    (0.679_409_568_299_024_406_23, 0.219_086_362_515_982_044),
    (0.433_395_394_129_247_190_8, 0.269_266_719_309_996_355_09),
    (0.148_874_338_981_631_210_88, 0.295_524_224_714_752_870_17),
];

/// ∫ σ over offsets [`lo`, `hi`] of an anchored piece by the 10-point rule.
fn gl10(f: &Anchored, lo: f64, hi: f64, evaluations: &mut u64) -> f64 {
    // Halves summed, not the sum halved: the same value, without overflow near f64::MAX.
    let (mid, half) = (0.5 * lo + 0.5 * hi, 0.5 * (hi - lo));
    *evaluations += 10;
    let sum = GL10
        .iter()
        .map(|&(x, w)| w * (f.eval_sum(mid - half * x) + f.eval_sum(mid + half * x)))
        .sum::<f64>();
    // σ that overflowed stays ∞ even where the half-width underflowed to 0.
    if sum == f64::INFINITY {
        f64::INFINITY
    } else {
        half * sum
    }
}

/// Deepest bisection of one sub-piece.
pub const MAX_DEPTH: u32 = 40;
/// Evaluations after which intervals are accepted as they stand (a tolerance far below
/// the noise of σ would otherwise refine without end); the result is then best effort.
pub const MAX_EVALUATIONS: u64 = 50_000_000;
/// An interval whose two estimates agree to within this many u of its value is final:
/// the rule's own rounding (ten products summed, σ to a few u) is of that order.
pub const NOISE: f64 = 64.0;

/// An interval of offsets on an anchored sub-piece, with its rules on its halves and
/// their disagreement with the rule on the whole.
#[derive(Clone, Copy, Debug)]
struct Interval {
    piece: usize,
    lo: f64,
    hi: f64,
    left: f64,
    right: f64,
    /// weight·|left + right − whole|: the ordering key.
    error: f64,
    depth: u32,
}

impl Interval {
    fn new(
        piece: usize,
        (lo, hi): (f64, f64),
        whole: f64,
        (f, weight): (&Anchored, f64),
        depth: u32,
        evaluations: &mut u64,
    ) -> Self {
        let mid = 0.5 * lo + 0.5 * hi;
        let (left, right) = (gl10(f, lo, mid, evaluations), gl10(f, mid, hi, evaluations));
        let error = weight * (left + right - whole).abs();
        Self {
            piece,
            lo,
            hi,
            left,
            right,
            error: if error.is_nan() { 0.0 } else { error },
            depth,
        }
    }

    fn value(&self) -> f64 {
        self.left + self.right
    }

    /// Whether bisecting it further can tell anything.
    fn is_final(&self, weight: f64) -> bool {
        let mid = 0.5 * self.lo + 0.5 * self.hi;
        self.error <= NOISE * f64::EPSILON * 0.5 * weight * self.value()
            || !self.value().is_finite()
            || self.depth >= MAX_DEPTH
            || !(mid > self.lo && mid < self.hi)
    }
}

impl PartialEq for Interval {
    fn eq(&self, other: &Self) -> bool {
        self.error.total_cmp(&other.error).is_eq()
    }
}
impl Eq for Interval {}
impl PartialOrd for Interval {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Interval {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.error.total_cmp(&other.error)
    }
}

/// The intervals still open for bisection (ordered by their error) and the running sums
/// of the refinement: τ over all intervals, the open ones' errors, τ over the final ones.
#[derive(Default)]
struct Open {
    heap: BinaryHeap<Interval>,
    total: f64,
    error: f64,
    settled: f64,
}

impl Open {
    /// Counts `interval` (of a piece with fold weight `weight`) into the total, and into
    /// the settled sum if it is final, else into the open intervals and their error.
    fn file(&mut self, interval: Interval, weight: f64) {
        self.total += weight * interval.value();
        if interval.is_final(weight) {
            self.settled += weight * interval.value();
        } else {
            self.error += interval.error;
            self.heap.push(interval);
        }
    }
}

/// Calls `emit(from_end, w0, w1)` for the sub-pieces of the piece `p` of true length
/// `length`: offsets [w0, w1] from its start (`from_end` false) or from its end (true,
/// offsets ≤ 0), cut at ℓ·2ᵏ from the densest end of each layer of scale ℓ on it (see the
/// module's "Pieces"). Offsets from the end a layer is densest at are exact however long
/// the piece (t_end − 1 rounds to t_end = 10¹⁰⁰, an offset of −1 from it does not); where
/// layers are densest at both ends, each half is measured from its own end.
fn partition(group: &Group<'_>, p: &Piece, length: f64, emit: &mut impl FnMut(bool, f64, f64)) {
    let (mut from_lo, mut from_hi) = (Vec::new(), Vec::new());
    for i in 0..group.len() {
        let Some((scale, at_hi)) = group.feature_scale(i, p.lo, p.shapes[i]) else {
            continue;
        };
        let cuts = if at_hi { &mut from_hi } else { &mut from_lo };
        let mut offset = scale;
        while offset < length {
            cuts.push(offset);
            offset *= 2.0;
        }
    }
    let split = if from_hi.is_empty() {
        length
    } else if from_lo.is_empty() {
        0.0
    } else {
        0.5 * length
    };
    let mut emit_half = |from_end: bool, mut cuts: Vec<f64>, lo: f64, hi: f64| {
        cuts.retain(|&c| c > lo && c < hi);
        cuts.sort_by(f64::total_cmp);
        cuts.dedup();
        let mut w = lo;
        for cut in cuts.into_iter().chain(std::iter::once(hi)) {
            if cut > w {
                emit(from_end, w, cut);
                w = cut;
            }
        }
    };
    if split > 0.0 {
        let cuts = from_lo.iter().copied();
        let mirrored = from_hi.iter().map(|&o| length - o);
        emit_half(false, cuts.chain(mirrored).collect(), 0.0, split);
    }
    if split < length {
        let cuts = from_hi.iter().map(|&o| -o);
        let mirrored = from_lo.iter().map(|&o| o - length);
        emit_half(true, cuts.chain(mirrored).collect(), split - length, 0.0);
    }
}

/// τ over [0, `t_end`] to relative tolerance `rel_tol`.
pub fn optical_depth(
    model: &DensityModel,
    ray: &Ray,
    t_end: f64,
    rel_tol: f64,
) -> Result<Estimate, DepthError> {
    optical_depth_within(model, ray, t_end, rel_tol, MAX_EVALUATIONS)
}

/// As [`optical_depth`], with `max_evaluations` in place of [`MAX_EVALUATIONS`]: past it
/// the intervals are accepted as they stand (best effort; every sub-piece still gets its
/// first three 10-point rules, and no bisection starts that would pass the budget).
pub fn optical_depth_within(
    model: &DensityModel,
    ray: &Ray,
    t_end: f64,
    rel_tol: f64,
    max_evaluations: u64,
) -> Result<Estimate, DepthError> {
    super::method::checked(t_end, &super::Method::Reference { rel_tol })?;
    let groups = groups_of(model, ray, Grouping::ByCoordinate)?;
    let mut evaluations = 0u64;
    // The anchored sub-pieces with their fold weights, and their intervals.
    let mut pieces: Vec<(Anchored, f64)> = Vec::new();
    let mut open = Open::default();
    let tails = for_each_piece(&groups, t_end, true, 750.0, &mut |group, p| {
        let (e_start, e_end) = (
            group.boundary_residual(p.lo, t_end),
            group.boundary_residual(p.hi, t_end),
        );
        let length = (p.hi - p.lo) + (e_end - e_start);
        partition(group, &p, length, &mut |from_end, w0, w1| {
            let anchor = if from_end {
                (p.hi, e_end)
            } else {
                (p.lo, e_start)
            };
            let f = group.anchored(anchor, (w0, w1), &p.shapes);
            let whole = gl10(&f, w0, w1, &mut evaluations);
            let piece = pieces.len();
            let interval =
                Interval::new(piece, (w0, w1), whole, (&f, p.weight), 0, &mut evaluations);
            pieces.push((f, p.weight));
            open.file(interval, p.weight);
        });
    });
    let Some(tails) = tails else {
        return Ok(INFINITE);
    };
    if open.total == f64::INFINITY {
        return Ok(Estimate {
            tau: f64::INFINITY,
            evaluations,
        });
    }
    while open.error > rel_tol * open.total && evaluations + 40 <= max_evaluations {
        let Some(interval) = open.heap.pop() else {
            break;
        };
        let (f, weight) = (&pieces[interval.piece].0, pieces[interval.piece].1);
        let mid = 0.5 * interval.lo + 0.5 * interval.hi;
        let depth = interval.depth + 1;
        let halves = [
            Interval::new(
                interval.piece,
                (interval.lo, mid),
                interval.left,
                (f, weight),
                depth,
                &mut evaluations,
            ),
            Interval::new(
                interval.piece,
                (mid, interval.hi),
                interval.right,
                (f, weight),
                depth,
                &mut evaluations,
            ),
        ];
        open.total -= weight * interval.value();
        open.error -= interval.error;
        for half in halves {
            open.file(half, weight);
        }
        open.error = open.error.max(0.0);
    }
    // The sum of positive terms, afresh (the running total is for the stopping test).
    let tau = open.settled
        + open
            .heap
            .iter()
            .map(|i| pieces[i.piece].1 * i.value())
            .sum::<f64>();
    // The mist's tail is exact (width 0); the Gaussian's is below e^(−750) relative.
    Ok(Estimate {
        tau: tau + tails.lo,
        evaluations,
    })
}
