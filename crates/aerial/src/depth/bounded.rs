//! Error-bounded optical depth with a second-order certified bracket.
//!
//! The model's layers are gathered into groups that share a coordinate and cut into pieces
//! on which every layer is monotone with a known shape (the private `along` module). On a
//! region [l, r] of width h with a layer's values f_l, f_r at its ends, the layer's
//! integral is certified to lie in a bracket:
//!
//! - **log-concave** layers (mist, radial Gaussian, radial exponential: ln σ is linear or
//!   concave in the ray coordinate on the whole fold, since ρ = √(s² + r_c²) is convex):
//!   ln f lies above its chord and below its end tangents, whose slopes a and the log-ratio
//!   δ = ln(f_r/f_l) are known in closed form without further evaluations
//!   (a = −B·z_d, −2B·s, −B·s/ρ; δ = a difference of exponents), so with
//!   E(z) = expm1(z)/z,
//!   - below: h·f_l·E(δ) (the logarithmic mean of f_l and f_r times h),
//!   - above: f_l·u*·E(a_l·u*) + f_r·(h − u*)·E(−a_r·(h − u*)), u* = (δ − a_r·h)/(a_l − a_r)
//!     where the two log-tangents cross. For an exact exponential (the planar mist) the two
//!     coincide: one region is exact.
//! - **concave** layers (a profile between samples): the chord below, the envelope of the
//!   end tangents (slopes from the sample slope: σ'(r)·s/ρ) above;
//! - in any case between h·min(f_l, f_r) and h·max(f_l, f_r), since it is monotone;
//!
//! each times the fold weight, and the region's bracket is the sum over its layers. The
//! width is O(h³·(ln f)'') and each bisection costs one evaluation. With the totals
//! τ ∈ [τ_lo, τ_hi], the true transmittance lies in [e^(−τ_hi), e^(−τ_lo)]; the method
//! returns the interval's midpoint, whose error is at most half its width, and stops once
//! that is ≤ ε. Until then it bisects the region of widest bracket over all groups at
//! once, so layers of different geometry (each group in its own fold) share one ε wherever
//! the uncertainty is largest.
//!
//! Storage is a fixed array of [`REGIONS`] regions on the stack; nothing is allocated per
//! ray. If it fills before ε is met, the method switches to a streaming pass that cuts
//! every piece into m equal regions and keeps only running sums, raising m by the observed
//! O(m⁻²) convergence until the bracket meets ε; it fails with
//! [`DepthError::EpsilonNotMet`] past [`MAX_EVALUATIONS`] or as soon as a finer pass does
//! not narrow the bracket (the rest is in the tails, or σ is beyond what f64 resolves).
//!
//! **Rounding** is bounded and included, for the models of any real scene (the condition
//! below). Each term (a layer's σ, its bracket formula) is within (S + ~760)·u relative of
//! its exact value (u = 2⁻⁵³): σ = A·e^(−X) carries X·u from the rounding of the `exp`'s
//! argument (X ≤ 745 where σ is a normal number; smaller σ are below 10⁻³⁰⁸ and count
//! nothing), and X itself the rounding of the coordinate it is B times: S = B·ρ for a
//! radial layer at radius ρ (ρ = √(s² + r_c²) to a few u), S = B·|x| for a mist at a point
//! x. The bracket formulas add a few u. The totals are sums of positive terms: over at most
//! [`REGIONS`] + 64 terms in the bisection stage, ≤ 320u relative; in the streaming pass,
//! up to [`MAX_EVALUATIONS`] terms, compensated (Neumaier), ≤ 2u plus a second-order
//! N·u² < 10⁻²³. So the computed bracket is within (S + 1100)·u·τ_hi of the exact one, and
//! the transmittance within (S + 1100)·u·τ·e^(−τ) ≤ (S + 1100)·u/e of it, which is below
//! [`ROUNDING`] for S ≤ 2·10⁵: the stop test asks for ε − [`ROUNDING`] (ε ≥ 10⁻⁹, so that
//! is never void). S is R/H for a planet's air near its ground (~800 for Earth's Rayleigh
//! layer, ~5300 for its Mie layer, in any unit), and for a mist the distance from the
//! origin in falloff lengths where the air still counts; beyond S = 2·10⁵ the bound grows
//! as S·u/e. (Plainly summed, 10⁸ streaming terms erred by 2.3·10⁻⁹ relative, beyond the
//! smallest ε.)

use super::along::{
    self, Coverage, GAUSSIAN_TAIL_EXPONENT, Group, Grouping, MAX_LAYERS, Piece, Shape, Values,
};
use super::{DepthError, Estimate};
use crate::Ray;
use crate::density::DensityModel;
use arrayvec::ArrayVec;

/// Regions held at once before the streaming pass takes over.
pub const REGIONS: usize = 256;
/// Evaluation budget after which [`DepthError::EpsilonNotMet`] is returned.
pub const MAX_EVALUATIONS: u64 = 200_000_000;
/// What rounding can move the transmittance by, at most, for exponents' scales S ≤ 2·10⁵
/// (the module's "Rounding"): the bracket's half-width must be within ε less this, 1 % of
/// the smallest ε.
pub const ROUNDING: f64 = 1e-11;

/// A sum of `f64`s with Neumaier's compensation: within 2u of the exact sum plus
/// O(N·u²)·Σ|xᵢ| for N terms, where a plain sum errs by up to (N − 1)·u·Σ|xᵢ|.
#[derive(Clone, Copy, Default)]
struct CompensatedSum {
    sum: f64,
    /// The low-order parts lost from `sum` so far.
    compensation: f64,
}

impl CompensatedSum {
    #[inline]
    fn add(&mut self, x: f64) {
        let t = self.sum + x;
        // Whichever of the two is larger keeps its bits; the other's lost part is exact.
        self.compensation += if self.sum.abs() >= x.abs() {
            (self.sum - t) + x
        } else {
            (x - t) + self.sum
        };
        self.sum = t;
    }

    /// The sum (an infinite one as it is: the compensation would be NaN).
    #[inline]
    fn value(self) -> f64 {
        if self.sum.is_finite() {
            self.sum + self.compensation
        } else {
            self.sum
        }
    }
}
const PIECES: usize = 64;

/// The certified bracket (lower bound, width) of ∫ f over a region of width `h` for one
/// layer of the given shape, from its end values and slopes:
/// `g_l`, `g_r` are the end slopes of a concave layer and the end log-slopes of a
/// log-concave one, whose log-ratio ln(f_r/f_l) is `delta`.
#[inline]
fn layer_bracket(
    shape: Shape,
    h: f64,
    (f_l, f_r): (f64, f64),
    (g_l, g_r): (f64, f64),
    delta: f64,
) -> (f64, f64) {
    let (low, high) = (f_l.min(f_r), f_l.max(f_r));
    if high == f64::INFINITY && shape != Shape::Absent {
        // σ overflowed: τ is beyond f64 and the transmittance is 0 to within any ε.
        return (f64::INFINITY, 0.0);
    }
    let (a, b) = match shape {
        Shape::Absent => return (0.0, 0.0),
        Shape::Constant => (f_l, f_l),
        Shape::Monotone => (low, high),
        Shape::LogConcave if low > 0.0 => {
            let (a_l, a_r) = (g_l, g_r);
            let below = f_l * e_ratio(delta);
            let da = a_l - a_r;
            let above = if da > 0.0 {
                let u = ((delta - a_r * h) / da).clamp(0.0, h);
                let v = h - u;
                (f_l * u * e_ratio(a_l * u) + f_r * v * e_ratio(-a_r * v)) / h
            } else {
                below
            };
            (below.clamp(low, high), above.clamp(low, high))
        }
        // A log-concave layer that underflowed to 0 at an end: monotonicity only.
        Shape::LogConcave => (low, high),
        Shape::Concave => {
            let chord = 0.5 * (f_l + f_r);
            let dg = g_l - g_r;
            let envelope = if dg != 0.0 {
                let u = ((f_r - f_l - g_r * h) / dg).clamp(0.0, h);
                let v = h - u;
                (f_l * u + 0.5 * g_l * u * u + f_r * v - 0.5 * g_r * v * v) / h
            } else {
                chord
            };
            // Both are averages over the region; clamp into the monotone bounds.
            (chord.clamp(low, high), envelope.clamp(low, high))
        }
    };
    // Ordering the pair also absorbs rounding where f is almost linear.
    if a <= b {
        (h * a, h * (b - a))
    } else {
        (h * b, h * (a - b))
    }
}

/// E(z) = (e^z − 1)/z, E(0) = 1: ∫₀ˣ e^(a·u) du = x·E(a·x).
#[inline]
fn e_ratio(z: f64) -> f64 {
    if z == 0.0 { 1.0 } else { z.exp_m1() / z }
}

/// The region's bracket: the sum over the group's layers, times the fold weight.
#[inline]
fn bracket(group: &Group<'_>, p: &Piece, f_l: &Values, f_r: &Values) -> (f64, f64) {
    let (l, r) = (p.lo, p.hi);
    let (h, inside) = (r - l, 0.5 * l + 0.5 * r);
    let (mut lo, mut width) = (0.0, 0.0);
    for i in 0..group.len() {
        let shape = p.shapes[i];
        let (slopes, delta) = match shape {
            Shape::Concave => (
                (
                    group.profile_slope(i, l, inside),
                    group.profile_slope(i, r, inside),
                ),
                0.0,
            ),
            Shape::LogConcave => (
                (group.log_slope(i, l), group.log_slope(i, r)),
                group.log_ratio(i, l, r),
            ),
            _ => ((0.0, 0.0), 0.0),
        };
        let (a, w) = layer_bracket(shape, h, (f_l[i], f_r[i]), slopes, delta);
        lo += a;
        width += w;
    }
    (p.weight * lo, p.weight * width)
}

#[derive(Clone, Copy, Debug)]
struct Region {
    piece: Piece,
    f_l: Values,
    f_r: Values,
    /// Certified lower bound of the region's integral and the bracket's width.
    lo: f64,
    width: f64,
}

impl Region {
    fn new(group: &Group<'_>, piece: Piece, f_l: Values, f_r: Values) -> Self {
        let (lo, width) = bracket(group, &piece, &f_l, &f_r);
        Self {
            piece,
            f_l,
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
    optical_depth_within(model, ray, t_end, epsilon, MAX_EVALUATIONS)
}

/// As [`optical_depth`], failing with [`DepthError::EpsilonNotMet`] where the streaming
/// pass would exceed `max_evaluations` (in place of [`MAX_EVALUATIONS`]; the first
/// [`REGIONS`] bisections and the first streaming pass, 65 evaluations per piece, are
/// always spent).
pub fn optical_depth_within(
    model: &DensityModel,
    ray: &Ray,
    t_end: f64,
    epsilon: f64,
    max_evaluations: u64,
) -> Result<Estimate, DepthError> {
    bracket_within(model, ray, t_end, epsilon, max_evaluations).map(Bracket::estimate)
}

/// The certified bracket behind [`optical_depth`]: the true τ lies in [`lo`, `lo` +
/// `width`] (exact sum), up to the module's rounding bound, so the true transmittance
/// lies in [e^(−(lo + width)), e^(−lo)] to within [`ROUNDING`] (for the exponents' scales
/// of the module's rounding note), and that interval's
/// half-width is ≤ ε − [`ROUNDING`] (or τ is infinite: `lo` = +∞).
///
/// [`lo`]: Bracket::lo
/// [`width`]: Bracket::width
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bracket {
    /// The lower bound of τ (+∞ where τ is infinite).
    pub lo: f64,
    /// The bracket's width, ≥ 0.
    pub width: f64,
    /// Density evaluations spent, as [`Estimate::evaluations`].
    pub evaluations: u64,
}

impl Bracket {
    /// An infinite τ: nothing gets through.
    const INFINITE: Self = Self {
        lo: f64::INFINITY,
        width: 0.0,
        evaluations: 0,
    };

    /// The certified transmittance interval [e^(−(lo + width)), e^(−lo)] (to within
    /// [`ROUNDING`]), low end first; (0, 0) where τ is infinite.
    pub fn transmittance(&self) -> (f64, f64) {
        if self.lo == f64::INFINITY {
            (0.0, 0.0)
        } else {
            ((-(self.lo + self.width)).exp(), (-self.lo).exp())
        }
    }

    /// The estimate [`optical_depth`] returns: τ at the middle of the transmittance
    /// interval.
    pub fn estimate(self) -> Estimate {
        if self.lo == f64::INFINITY {
            Estimate {
                tau: f64::INFINITY,
                evaluations: self.evaluations,
            }
        } else {
            midpoint(self.lo, self.width, self.evaluations)
        }
    }
}

/// The bracket [`optical_depth`] certifies its answer by, for `epsilon` (see [`Bracket`]).
///
/// # Errors
/// As [`optical_depth`].
pub fn certified_bracket(
    model: &DensityModel,
    ray: &Ray,
    t_end: f64,
    epsilon: f64,
) -> Result<Bracket, DepthError> {
    bracket_within(model, ray, t_end, epsilon, MAX_EVALUATIONS)
}

/// As [`certified_bracket`], with the budget of [`optical_depth_within`].
fn bracket_within(
    model: &DensityModel,
    ray: &Ray,
    t_end: f64,
    epsilon: f64,
    max_evaluations: u64,
) -> Result<Bracket, DepthError> {
    super::method::checked(t_end, &super::Method::Bounded { epsilon })?;
    let groups = groups_of(model, ray, Grouping::ByCoordinate)?;
    let mut pieces = ArrayVec::<Piece, PIECES>::new();
    let mut overflow = false;
    let Some(tails) = for_each_piece(&groups, t_end, true, GAUSSIAN_TAIL_EXPONENT, &mut |_, p| {
        overflow |= pieces.try_push(p).is_err();
    }) else {
        return Ok(Bracket::INFINITE);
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
            let f_r = eval(p.group, p.hi);
            last = Some((p.group, p.hi, f_r));
            regions.push(Region::new(&groups[p.group], *p, f_l, f_r));
        }
        let mut lo = tails.lo + regions.iter().map(|r| r.lo).sum::<f64>();
        let mut width = tails.width + regions.iter().map(|r| r.width).sum::<f64>();
        if lo == f64::INFINITY {
            // σ overflowed: the lower bound is already infinite (no bisection can help).
            return Ok(Bracket {
                evaluations,
                ..Bracket::INFINITE
            });
        }
        loop {
            if half_width(lo, width) <= epsilon - ROUNDING {
                // Kept up to date by differences, the totals lose what is small beside a
                // region that was once huge: certify on the sums taken afresh.
                let fresh = (
                    tails.lo + regions.iter().map(|r| r.lo).sum::<f64>(),
                    tails.width + regions.iter().map(|r| r.width).sum::<f64>(),
                );
                if fresh == (lo, width) {
                    return Ok(Bracket {
                        lo,
                        width,
                        evaluations,
                    });
                }
                (lo, width) = fresh;
                continue;
            }
            if regions.is_full() {
                break;
            }
            // (No region: the uncertainty is all in the tails.)
            let Some(widest) =
                (0..regions.len()).max_by(|&a, &b| regions[a].width.total_cmp(&regions[b].width))
            else {
                break;
            };
            let r = regions[widest];
            let (l, rr) = (r.piece.lo, r.piece.hi);
            let m = 0.5 * l + 0.5 * rr;
            if !(l < m && m < rr) || r.width == 0.0 {
                // Not splittable in f64 (or the uncertainty is all in the tails).
                break;
            }
            let f_m = eval(r.piece.group, m);
            let group = &groups[r.piece.group];
            let left = Region::new(group, Piece { hi: m, ..r.piece }, r.f_l, f_m);
            let right = Region::new(group, Piece { lo: m, ..r.piece }, f_m, r.f_r);
            lo += left.lo + right.lo - r.lo;
            width += left.width + right.width - r.width;
            regions[widest] = left;
            regions.push(right);
        }
    }
    streaming(&groups, t_end, epsilon, evaluations, max_evaluations)
}

/// The storage-free fallback: each pass cuts every piece into `m` equal regions and keeps
/// only running sums.
fn streaming(
    groups: &[Group<'_>],
    t_end: f64,
    epsilon: f64,
    mut evaluations: u64,
    max_evaluations: u64,
) -> Result<Bracket, DepthError> {
    let mut m: u64 = 64;
    let mut best = f64::INFINITY;
    loop {
        let (mut lo, mut width) = (CompensatedSum::default(), CompensatedSum::default());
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
                evaluations += 1 + m;
                for i in 0..m {
                    let l = p.lo + h * i as f64;
                    let r = if i + 1 == m { p.hi } else { l + h };
                    let f_r = group.eval(r);
                    let sub = Piece { lo: l, hi: r, ..p };
                    let (region_lo, region_width) = bracket(group, &sub, &f_l, &f_r);
                    lo.add(region_lo);
                    width.add(region_width);
                    f_l = f_r;
                }
            },
        )
        .expect("an infinite τ returns before streaming");
        lo.add(tails.lo);
        width.add(tails.width);
        let (lo, width) = (lo.value(), width.value());
        if lo == f64::INFINITY {
            return Ok(Bracket {
                evaluations,
                ..Bracket::INFINITE
            });
        }
        let half = half_width(lo, width);
        if half <= epsilon - ROUNDING {
            return Ok(Bracket {
                lo,
                width,
                evaluations,
            });
        }
        if half >= best {
            // Finer regions did not narrow the bracket: what is left is in the tails or
            // beyond what the brackets can resolve, and more passes would not help.
            return Err(DepthError::EpsilonNotMet {
                epsilon,
                achieved: best + ROUNDING,
            });
        }
        best = half;
        // The bracket shrinks as m⁻²: aim a quarter beyond the predicted m.
        let predicted = (m as f64 * (half / epsilon).sqrt() * 1.25).ceil() as u64;
        m = predicted.max(2 * m).min(max_evaluations);
        if evaluations.saturating_add((m + 1).saturating_mul(pieces)) > max_evaluations {
            return Err(DepthError::EpsilonNotMet {
                epsilon,
                achieved: best + ROUNDING,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::CompensatedSum;

    /// N equal terms x sum to N·x exactly, whose correctly rounded value is one
    /// multiplication (N exact in f64): a closed form for the sum. The compensated sum is
    /// within 2u of it; a plain sum of the same terms is far off, so the comparison can fail.
    #[test]
    fn compensated_sum_of_equal_terms_is_n_times_the_term_to_two_ulp() {
        const U: f64 = f64::EPSILON / 2.0;
        for (n, x) in [
            (10_000_000u64, 0.1),
            (3_000_000, 1.0 / 3.0),
            (5_000_000, 7e-3),
        ] {
            let exact = n as f64 * x;
            let mut compensated = CompensatedSum::default();
            let mut plain = 0.0;
            for _ in 0..n {
                compensated.add(x);
                plain += x;
            }
            let error = |s: f64| (s - exact).abs() / exact;
            assert!(
                error(compensated.value()) <= 2.0 * U,
                "{n} × {x}: compensated {:e}",
                error(compensated.value())
            );
            assert!(
                error(plain) > 100.0 * U,
                "{n} × {x}: the plain sum is already close ({:e}), so this case tests nothing",
                error(plain)
            );
        }
    }

    #[test]
    fn compensated_sum_keeps_an_infinite_sum_infinite() {
        let mut sum = CompensatedSum::default();
        sum.add(1.0);
        sum.add(f64::INFINITY);
        sum.add(2.0);
        assert_eq!(sum.value(), f64::INFINITY);
    }
}
