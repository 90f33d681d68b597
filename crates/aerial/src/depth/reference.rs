//! The reference integrator: adaptive Gauss–Legendre to a relative tolerance, on the same
//! pieces as the bounded method (split at the closest approach, profile
//! samples and outer radii), so that the integrand is smooth on every piece. An interval
//! is accepted when the 10-point rule on it and the sum of the rules on its halves agree
//! to within its share (by length) of `rel_tol` times the piece's first estimate; the
//! pieces' contributions are positive, so the total meets `rel_tol` to the accuracy of
//! those first estimates. σ itself carries rounding noise (at Earth scale the altitude
//! √(s² + r_c²) − R is known to ~10⁻¹² km, a relative 10⁻¹³ in σ), so tolerances below
//! ~10⁻¹³ cannot be met and bisection stops at depth [`MAX_DEPTH`]. Unbounded Gaussians are cut where the rest is below e^(−750) of the
//! density there; the upward mist gets its exact tail.

use super::along::{Group, Grouping, Piece};
use super::bounded::{INFINITE, for_each_piece, groups_of};
use super::{DepthError, Estimate};
use crate::Ray;
use crate::density::DensityModel;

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

fn gl10(group: &Group<'_>, lo: f64, hi: f64, evaluations: &mut u64) -> f64 {
    // Halves summed, not the sum halved: the same value, without overflow near f64::MAX.
    let (mid, half) = (0.5 * lo + 0.5 * hi, 0.5 * (hi - lo));
    *evaluations += 10;
    let sum = GL10
        .iter()
        .map(|&(x, w)| w * (group.eval_sum(mid - half * x) + group.eval_sum(mid + half * x)))
        .sum::<f64>();
    // σ that overflowed stays ∞ even where the half-width underflowed to 0.
    if sum == f64::INFINITY {
        f64::INFINITY
    } else {
        half * sum
    }
}

/// Deepest bisection of one piece.
pub const MAX_DEPTH: u32 = 40;
/// Evaluations after which intervals are accepted as they stand (a tolerance far below
/// the noise of σ would otherwise refine without end); the result is then best effort.
pub const MAX_EVALUATIONS: u64 = 50_000_000;

fn adaptive(
    group: &Group<'_>,
    p: &Piece,
    rel_tol: f64,
    max_evaluations: u64,
    evaluations: &mut u64,
) -> f64 {
    let mut total = 0.0;
    let first = gl10(group, p.lo, p.hi, evaluations);
    let tolerance_per_length = rel_tol * first / (p.hi - p.lo);
    let mut stack = vec![(p.lo, p.hi, first, 0u32)];
    while let Some((lo, hi, whole, depth)) = stack.pop() {
        let mid = 0.5 * lo + 0.5 * hi;
        let (left, right) = (
            gl10(group, lo, mid, evaluations),
            gl10(group, mid, hi, evaluations),
        );
        let halves = left + right;
        let tolerance = (tolerance_per_length * (hi - lo)).max(rel_tol * halves);
        if (halves - whole).abs() <= tolerance
            || halves < 1e-300
            || !halves.is_finite()
            || depth >= MAX_DEPTH
            || *evaluations > max_evaluations
        {
            total += halves;
        } else {
            stack.push((lo, mid, left, depth + 1));
            stack.push((mid, hi, right, depth + 1));
        }
    }
    p.weight * total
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
/// the intervals are accepted as they stand (best effort; each piece not yet begun still
/// gets its first three 10-point rules).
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
    let mut tau = 0.0;
    let tails = for_each_piece(&groups, t_end, true, 750.0, &mut |group, p| {
        tau += adaptive(group, &p, rel_tol, max_evaluations, &mut evaluations);
    });
    Ok(match tails {
        None => INFINITE,
        // The mist's tail is exact (width 0); the Gaussian's is below e^(−750) relative.
        Some(t) => Estimate {
            tau: tau + t.lo,
            evaluations,
        },
    })
}
