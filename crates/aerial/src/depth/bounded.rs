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
//! A log-concave layer whose smaller end underflowed (a piece far longer than the layer's
//! scale: an upward mist ray to t_end = 10¹⁰⁰) is bracketed from its larger end alone:
//! the chord of the exact δ below, that end's tangent above (ln f is concave on the whole
//! piece), so big·h·E(δ) ≤ ∫ f ≤ big·h·E(a·h). For the mist the two coincide, so such a
//! piece is exact in its two evaluations; before, it fell back to [0, h·σ₀], which 256
//! bisections could not narrow. (Every log-concave bracket is taken from its larger end,
//! mirroring an increasing layer, so that no E(z) multiplies a small end's error by e^|δ|.)
//!
//! **Rounding** is bounded and included, at every scale, for the ray and model as the
//! library holds them: the normalised doubles of `direction` and of a mist's `up` (the
//! exact real direction the caller meant can differ by u, and a problem ill-conditioned in
//! it, a ray nearly level under a tilted `up`, differs by its own κ·u; that is the input's
//! rounding, not the method's, and is not covered). The bound (u = 2⁻⁵³, first order made
//! rigorous by taking e^((S + K)·u) − 1 for (S + K)·u):
//!
//! - Each σ = A·e^(−X) computed at a point is within e^((S_x + 3)·u) − 1 relative of σ at
//!   the exact point, where S_x (`along::Group::rounding_scale`) bounds the rounding of X per
//!   u: B·(|t| + 7|x| + 2|base|) for a mist at x = o + t·d (x̂ to u·(|t| + |x|), the dot and
//!   the subtraction 5u·|x| + u·|base|, the product u·X ≤ u·B·(|x| + |base|)); for a radial
//!   layer ρ is within u·(7.1·|v| + 3ρ) of √(s² + r_c²), v = o − c (β = d·v, w = v − β·d
//!   and r_c² all round with |v|), so S_x = B·(8|v| + 5ρ + 2R) for a radial exponential
//!   and B·ρ·(15|v| + 5ρ) for a Gaussian. A profile's σ(ρ) is linear, so its error is
//!   absolute: h·u·(|σ'|·(8|v| + 5ρ) + 8σ) per region. A value below L = max(A, 1)·2⁻¹⁰²²
//!   (e^(−X) or σ subnormal) is known only to within L·2⁻⁵² absolutely: a bracket adds that
//!   times the value's coefficient in its formula (h, or the right tangent's v·E(−a·v)),
//!   and h·L·2⁻⁵² where both ends are 0 (`along::Group::underflow_level`).
//! - The bracket formulas add their own scale: E(z) = expm1(z)/z moves by at most
//!   |Δz|·min(1, 1/|z|) relative for z ≤ 0 and |Δz| for z ≥ 0, so the chord's E(δ) adds
//!   4|δ|·min(1, 1/|δ|) (δ to 4u relative) plus δ's own rounding (`along::Group::ratio_scale`:
//!   3·B·h·min(1, 1/|δ|) for a mist, whose δ = −B·(up·d)·h carries up·d's 3u; the ends'
//!   S_x for a radial exponential); the right tangent's E(−a·v) adds 6|a·h|; an unbounded
//!   mist's tail σ/(B·up·d) adds 3/|up·d| (`along::Group::tail_scale`). Any crossing point of
//!   the tangents bounds from above, so its rounding is harmless.
//! - A radial group's fold moves the segment's ends by u·(4.1|v| + |β| + t_end) and a
//!   support edge s_e = √(r_max² − r_c²) by min(D/(2s_e), √D), D ≤ u·(15|v|·r_c + 3r_c² +
//!   3r_max²) (`along::Group::segment_rounding`); σ there is at most the group's largest end
//!   value, so 4u·σ_max·(that) is added absolutely. The planar group's t is exact.
//! - K = `FIXED` = 1100 covers the rest: exp and expm1 (≤ 1 ulp), the formulas' few
//!   products, and the totals, sums of positive terms: over at most [`REGIONS`] + 64 terms
//!   in the bisection stage, ≤ 320u relative; in the streaming pass compensated
//!   (Neumaier), ≤ 2u plus N·u² < 10⁻²³. (Plainly summed, 10⁸ streaming terms erred by
//!   2.3·10⁻⁹ relative, beyond the smallest ε.)
//!
//! With S the largest scale of any region's terms (a running maximum: a sub-region's
//! scales are at most its parent's, |x| and ρ being convex along the ray) and `abs` the
//! absolute parts, both ends of the computed τ bracket are within
//! Δτ = (e^((S + K)·u) − 1)·τ_hi + abs of the exact ones, so the transmittance interval's
//! ends are within Δτ·e^(−(τ_lo − Δτ)) (|e^(−x) − e^(−y)| ≤ e^(−min(x, y))·|x − y|). The
//! stop test asks for a half-width ≤ ε minus that allowance, taken at least [`ROUNDING`]
//! (10⁻¹¹, 1 % of the smallest ε), which it is for the models of any real scene: S ≈ 10⁴
//! for Earth's Rayleigh layer seen from 2·10⁴ km, ~2·10⁵ for its Mie layer, so their
//! evaluation counts are those of a fixed allowance. Beyond, the allowance grows as
//! S·u·τ·e^(−τ) (a mist 9·10³ falloff lengths from the origin with B = 6.4·10⁴: S ≈ 4·10⁹,
//! allowance 2.7·10⁻⁷; R/H = 10⁸: ~10⁻⁷), and where it alone cannot be brought below ε
//! (the relative part at the better end of the bracket already ≥ ε; S only grows) the
//! method refuses at once with [`DepthError::EpsilonNotMet`] rather than return a
//! certificate it cannot back. The bound is a worst case: at those scales the errors seen
//! against mpmath were 10 to 100 times below it.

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
/// The least rounding allowance (the module's "Rounding"): what rounding can move the
/// transmittance by, at most, for exponents' scales S up to ~2·10⁵, 1 % of the smallest ε.
/// The allowance is larger at larger S ([`Bracket::rounding`]).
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

/// One layer's certified bracket on a region, with what bounds its rounding.
#[derive(Clone, Copy, Debug)]
struct LayerBracket {
    /// Lower bound of ∫ f over the region.
    lo: f64,
    width: f64,
    /// The formula's rounding scale (per u, relative; the module's "Rounding").
    scale: f64,
    /// Which end values (left, right) the bracket used: their point scales count.
    uses: (bool, bool),
    /// An absolute bound on the error of the integral from values below the underflow
    /// level, each within level·u of its exact value.
    abs: f64,
}

/// The certified bracket of ∫ f over a region of width `h` for one layer of the given
/// shape, from its end values and slopes:
/// `g_l`, `g_r` are the end slopes of a concave layer and the end log-slopes of a
/// log-concave one, whose log-ratio ln(f_r/f_l) is `delta`; `level` is the layer's
/// underflow level ([`Group::underflow_level`]).
///
/// [`Group::underflow_level`]: super::along::Group::underflow_level
#[inline]
fn layer_bracket(
    shape: Shape,
    h: f64,
    (f_l, f_r): (f64, f64),
    (g_l, g_r): (f64, f64),
    delta: f64,
    level: f64,
) -> LayerBracket {
    let (low, high) = (f_l.min(f_r), f_l.max(f_r));
    let mut out = LayerBracket {
        lo: 0.0,
        width: 0.0,
        scale: 0.0,
        uses: (true, true),
        abs: 0.0,
    };
    if high == f64::INFINITY && shape != Shape::Absent {
        // σ overflowed: τ is beyond f64 and the transmittance is 0 to within any ε.
        out.lo = f64::INFINITY;
        return out;
    }
    let (a, b) = match shape {
        Shape::Absent => {
            out.uses = (false, false);
            return out;
        }
        Shape::Constant => (f_l, f_l),
        Shape::Monotone => (low, high),
        Shape::LogConcave => {
            // Anchored at the larger end: an increasing layer is mirrored (x → l + r − x),
            // which swaps and negates the end log-slopes and negates δ, so that every E(z)
            // below has z ≤ 0 but the right tangent's, and a small end's relative error
            // is never multiplied by e^|δ|.
            let (big, small, a_big, a_small, d) = if f_l >= f_r {
                (f_l, f_r, g_l, g_r, delta)
            } else {
                (f_r, f_l, -g_r, -g_l, -delta)
            };
            let g = if d == 0.0 {
                1.0
            } else {
                (1.0 / d.abs()).min(1.0)
            };
            // A value below the level is within `err` of its exact value (absolutely):
            // counted through its coefficient in the formula (at most h, but for the right
            // tangent's v·E(−a·v)).
            // (2⁻⁵²: level·u is not representable for level = 2⁻¹⁰²².)
            let err = level * f64::EPSILON;
            if big == 0.0 {
                // Both ends underflowed: the truth is within [0, h·err].
                out.abs = h * err;
                out.uses = (false, false);
                (0.0, 0.0)
            } else if small == 0.0 {
                // The small end underflowed (a piece far longer than the layer's scale):
                // ln f lies above the chord of the exact δ and below the big end's
                // tangent on the whole piece, so big·E(δ) ≤ mean ≤ big·E(a_big·h): the
                // small end's value is not needed. For an exponential (the mist) the two
                // coincide, however long the piece.
                out.uses = (f_l >= f_r, f_l < f_r);
                out.scale = 4.0 * d.abs() * g + 3.0;
                out.abs = if big < level { h * err } else { 0.0 };
                let below = big * e_ratio(d);
                let above = big * e_ratio(a_big * h);
                (below.clamp(low, high), above.clamp(low, high))
            } else {
                let below = big * e_ratio(d);
                let da = a_big - a_small;
                out.scale = 4.0 * d.abs() * g;
                out.abs = if big < level { h * err } else { 0.0 };
                let above = if da > 0.0 {
                    // Any crossing point gives an upper bound; its rounding is harmless.
                    let u = ((d - a_small * h) / da).clamp(0.0, h);
                    let v = h - u;
                    out.scale += 6.0 * (a_small * h).abs();
                    let right = v * e_ratio(-a_small * v);
                    let above = (big * u * e_ratio(a_big * u) + small * right) / h;
                    // (Where the bound is clamped to the big end, the small one is unused.)
                    if small < level && above < high {
                        out.abs += right * err;
                    }
                    above
                } else {
                    below
                };
                (below.clamp(low, high), above.clamp(low, high))
            }
        }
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
    (out.lo, out.width) = if a <= b {
        (h * a, h * (b - a))
    } else {
        (h * b, h * (a - b))
    };
    out
}

/// E(z) = (e^z − 1)/z, E(0) = 1: ∫₀ˣ e^(a·u) du = x·E(a·x).
#[inline]
fn e_ratio(z: f64) -> f64 {
    if z == 0.0 { 1.0 } else { z.exp_m1() / z }
}

/// What bounds a bracket's rounding (the module's "Rounding").
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Slack {
    /// The largest rounding scale S of the terms: each is within e^((S + [`FIXED`])·u) − 1
    /// relative of its exact value.
    scale: f64,
    /// An absolute bound on τ's error beyond that (underflowed values, profiles' ρ).
    abs: f64,
}

/// The region's bracket: the sum over the group's layers, times the fold weight, with its
/// rounding slack.
#[inline]
fn bracket(group: &Group<'_>, p: &Piece, f_l: &Values, f_r: &Values) -> (f64, f64, Slack) {
    let (l, r) = (p.lo, p.hi);
    let (h, inside) = (r - l, 0.5 * l + 0.5 * r);
    let (mut lo, mut width) = (0.0, 0.0);
    let mut slack = Slack::default();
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
        let level = group.underflow_level(i);
        let b = layer_bracket(shape, h, (f_l[i], f_r[i]), slopes, delta, level);
        lo += b.lo;
        width += b.width;
        if shape == Shape::Absent {
            continue;
        }
        let mut scale = b.scale;
        if b.uses.0 {
            scale += group.rounding_scale(i, l);
        }
        if b.uses.1 {
            scale += group.rounding_scale(i, r);
        }
        if shape == Shape::LogConcave {
            scale += group.ratio_scale(i, l, r, delta);
        }
        slack.scale = slack.scale.max(scale);
        slack.abs += b.abs;

        if let Some(rho_rounding) = group.profile_rounding(i, r, inside) {
            // σ(ρ) moves by |σ'|·Δρ, the interpolation by a few u of its values, and a
            // subnormal one by 2⁻¹⁰⁷⁴.
            slack.abs +=
                h * (U * (rho_rounding + 8.0 * f_l[i].max(f_r[i]))) + h * 4.0 * f64::from_bits(1);
        }
    }
    slack.abs *= p.weight;
    (p.weight * lo, p.weight * width, slack)
}

#[derive(Clone, Copy, Debug)]
struct Region {
    piece: Piece,
    f_l: Values,
    f_r: Values,
    /// Certified lower bound of the region's integral and the bracket's width.
    lo: f64,
    width: f64,
    slack: Slack,
}

impl Region {
    fn new(group: &Group<'_>, piece: Piece, f_l: Values, f_r: Values) -> Self {
        let (lo, width, slack) = bracket(group, &piece, &f_l, &f_r);
        Self {
            piece,
            f_l,
            f_r,
            lo,
            width,
            slack,
        }
    }
}

/// u = 2⁻⁵³.
const U: f64 = f64::EPSILON / 2.0;
/// The constant part of every term's relative rounding, per u (the module's "Rounding").
const FIXED: f64 = 1100.0;

/// What rounding can move the transmittance by, at most, for τ's computed bracket
/// [`lo`, `lo` + `width`] whose terms have the largest scale `scale` and the absolute
/// slack `abs` (the module's "Rounding"); at least [`ROUNDING`].
fn allowance(lo: f64, width: f64, scale: f64, abs: f64) -> f64 {
    let eta = ((scale + FIXED) * U).exp_m1() * 1.01;
    let hi = lo + width;
    let dtau = if hi > 0.0 { eta * hi } else { 0.0 } + 1.01 * abs;
    if dtau.is_nan() {
        return f64::INFINITY;
    }
    // |e^(−x) − e^(−y)| ≤ e^(−min(x, y))·|x − y|, both ends within dtau of the exact ones.
    let bound = dtau * (-(lo - dtau)).exp() * 1.01;
    if bound.is_nan() {
        f64::INFINITY
    } else {
        bound.max(ROUNDING)
    }
}

/// Whether no narrowing of τ's bracket [`lo`, `lo` + `width`] can bring the relative part
/// of the allowance below `epsilon` (the scale only grows, and τ e^(−τ) is unimodal, so its
/// least on the bracket is at an end).
fn never_certifiable(lo: f64, width: f64, scale: f64, epsilon: f64) -> bool {
    let eta = ((scale + FIXED) * U).exp_m1();
    let hi = lo + width;
    let least = (lo * (-lo).exp()).min(hi * (-hi).exp());
    eta * least >= epsilon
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
/// lies in [e^(−(lo + width)), e^(−lo)] to within [`rounding`] (≥ [`ROUNDING`], larger at
/// large exponent scales: the module's "Rounding"), and that interval's half-width is
/// ≤ ε − [`rounding`] (or τ is infinite: `lo` = +∞).
///
/// [`rounding`]: Bracket::rounding
///
/// [`lo`]: Bracket::lo
/// [`width`]: Bracket::width
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bracket {
    /// The lower bound of τ (+∞ where τ is infinite).
    pub lo: f64,
    /// The bracket's width, ≥ 0.
    pub width: f64,
    /// What rounding can move the transmittance interval's ends by, at most (the module's
    /// "Rounding"): ≥ [`ROUNDING`], and the half-width is ≤ ε − this.
    pub rounding: f64,
    /// Density evaluations spent, as [`Estimate::evaluations`].
    pub evaluations: u64,
}

impl Bracket {
    /// An infinite τ: nothing gets through.
    const INFINITE: Self = Self {
        lo: f64::INFINITY,
        width: 0.0,
        rounding: ROUNDING,
        evaluations: 0,
    };

    /// The certified transmittance interval [e^(−(lo + width)), e^(−lo)] (to within
    /// [`rounding`](Self::rounding)), low end first; (0, 0) where τ is infinite.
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
        let mut ends = EndSlack::new(&groups, t_end);
        let mut last: Option<(usize, f64, Values)> = None;
        for p in &pieces {
            // Adjacent pieces of one group share an end point.
            let f_l = match last {
                Some((group, x, f)) if group == p.group && x == p.lo => f,
                _ => eval(p.group, p.lo),
            };
            let f_r = eval(p.group, p.hi);
            last = Some((p.group, p.hi, f_r));
            ends.piece(&groups[p.group], p, &f_l, &f_r);
            regions.push(Region::new(&groups[p.group], *p, f_l, f_r));
        }
        let fixed = ends.slack();
        let mut scale = regions
            .iter()
            .map(|r| r.slack.scale)
            .fold(fixed.scale, f64::max);
        let total = |regions: &ArrayVec<Region, REGIONS>| {
            (
                tails.lo + regions.iter().map(|r| r.lo).sum::<f64>(),
                tails.width + regions.iter().map(|r| r.width).sum::<f64>(),
                fixed.abs + regions.iter().map(|r| r.slack.abs).sum::<f64>(),
            )
        };
        let (mut lo, mut width, mut abs) = total(&regions);
        if lo == f64::INFINITY {
            // σ overflowed: the lower bound is already infinite (no bisection can help).
            return Ok(Bracket {
                evaluations,
                ..Bracket::INFINITE
            });
        }
        loop {
            let rounding = allowance(lo, width, scale, abs);
            if half_width(lo, width) <= epsilon - rounding {
                // Kept up to date by differences, the totals lose what is small beside a
                // region that was once huge: certify on the sums taken afresh.
                let fresh = total(&regions);
                if fresh == (lo, width, abs) {
                    return Ok(Bracket {
                        lo,
                        width,
                        rounding,
                        evaluations,
                    });
                }
                (lo, width, abs) = fresh;
                continue;
            }
            if never_certifiable(lo, width, scale, epsilon) {
                // The exponents' scale puts rounding beyond ε whatever the bracket.
                return Err(DepthError::EpsilonNotMet {
                    epsilon,
                    achieved: half_width(lo, width) + rounding,
                });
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
            abs += left.slack.abs + right.slack.abs - r.slack.abs;
            scale = scale.max(left.slack.scale).max(right.slack.scale);
            regions[widest] = left;
            regions.push(right);
        }
    }
    streaming(&groups, t_end, epsilon, evaluations, max_evaluations)
}

/// The slack of a ray's segment ends and of its tails, gathered from the first pass over
/// the pieces (the module's "Rounding"): a radial group's fold moves the segment's ends
/// and the support edges by up to u·[`Group::segment_rounding`], where σ is at most the
/// largest value at a piece end (σ peaks at the end nearest the closest approach); an
/// unbounded ray's tails are taken at the last piece ends, with their own scales.
///
/// [`Group::segment_rounding`]: super::along::Group::segment_rounding
struct EndSlack<'g, 'a> {
    groups: &'g [Group<'a>],
    t_end: f64,
    peak: [f64; MAX_LAYERS],
    scale: f64,
}

impl<'g, 'a> EndSlack<'g, 'a> {
    fn new(groups: &'g [Group<'a>], t_end: f64) -> Self {
        Self {
            groups,
            t_end,
            peak: [0.0; MAX_LAYERS],
            scale: 0.0,
        }
    }

    fn piece(&mut self, group: &Group<'_>, p: &Piece, f_l: &Values, f_r: &Values) {
        let sum = |f: &Values| f[..group.len()].iter().sum::<f64>();
        self.peak[p.group] = self.peak[p.group].max(sum(f_l)).max(sum(f_r));
        if self.t_end == f64::INFINITY {
            for (i, (&shape, &value)) in p.shapes.iter().zip(f_r).take(group.len()).enumerate() {
                // (A tail from a value below the level is within the pieces' slack.)
                if shape != Shape::Absent && value >= group.underflow_level(i) {
                    self.scale = self.scale.max(group.tail_scale(i, p.hi));
                }
            }
        }
    }

    fn slack(&self) -> Slack {
        let abs = self
            .groups
            .iter()
            .zip(self.peak)
            .map(|(g, peak)| g.segment_rounding(self.t_end, peak))
            .sum();
        Slack {
            scale: self.scale,
            abs,
        }
    }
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
        let mut slack = Slack::default();
        let mut ends = EndSlack::new(groups, t_end);
        let tails = for_each_piece(
            groups,
            t_end,
            true,
            GAUSSIAN_TAIL_EXPONENT,
            &mut |group, p| {
                pieces += 1;
                let h = (p.hi - p.lo) / m as f64;
                let mut f_l = group.eval(p.lo);
                ends.piece(group, &p, &f_l, &f_l);
                evaluations += 1 + m;
                for i in 0..m {
                    let l = p.lo + h * i as f64;
                    let r = if i + 1 == m { p.hi } else { l + h };
                    let f_r = group.eval(r);
                    let sub = Piece { lo: l, hi: r, ..p };
                    let (region_lo, region_width, region_slack) = bracket(group, &sub, &f_l, &f_r);
                    lo.add(region_lo);
                    width.add(region_width);
                    slack.scale = slack.scale.max(region_slack.scale);
                    slack.abs += region_slack.abs;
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
        let fixed = ends.slack();
        let (scale, abs) = (slack.scale.max(fixed.scale), slack.abs + fixed.abs);
        let half = half_width(lo, width);
        let rounding = allowance(lo, width, scale, abs);
        if half <= epsilon - rounding {
            return Ok(Bracket {
                lo,
                width,
                rounding,
                evaluations,
            });
        }
        if rounding >= epsilon {
            // Rounding alone is beyond ε: finer passes cannot help.
            return Err(DepthError::EpsilonNotMet {
                epsilon,
                achieved: half + rounding,
            });
        }
        if half >= best {
            // Finer regions did not narrow the bracket: what is left is in the tails or
            // beyond what the brackets can resolve, and more passes would not help.
            return Err(DepthError::EpsilonNotMet {
                epsilon,
                achieved: best + rounding,
            });
        }
        best = half;
        // The bracket shrinks as m⁻²: aim a quarter beyond the predicted m.
        let predicted = (m as f64 * (half / epsilon).sqrt() * 1.25).ceil() as u64;
        m = predicted.max(2 * m).min(max_evaluations);
        if evaluations.saturating_add((m + 1).saturating_mul(pieces)) > max_evaluations {
            return Err(DepthError::EpsilonNotMet {
                epsilon,
                achieved: best + rounding,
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
