//! Exact optical depths.
//!
//! Accuracy contract: relative error ≤ 1e-12 against the exact integral of the given
//! double-precision inputs (measured worst cases are in `tests/closed_form_reference.rs`
//! and `BENCHMARKS.md`), over falloffs from 1e−3 to 1e5, segment lengths from 1e−12 to 1e6
//! length scales and unbounded, **for inputs whose condition number κ has κ·2⁻⁵³ ≤ 3·10⁻¹³**
//! (κ = Σᵢ |∂ln τ/∂ln xᵢ| over the input doubles xᵢ). Elsewhere the error is ~κ·2⁻⁵³, which
//! no evaluation in f64 avoids: the inputs' own rounding moves τ by that much. The
//! ill-conditioned rays are those nearly level in a mist and very long, e.g. A = B = 1,
//! up = (0, 0.6, 0.8), d = (0.3, −0.8, 0.6 + 10⁻⁵), t = 10⁶ or ∞: κ·2⁻⁵³ ≈ 3·10⁻¹² (errors
//! of 3.4·10⁻¹² measured against mpmath); for a direction 10⁻⁸ from level, 6·10⁻⁹. Results
//! are never NaN; +∞ only where τ is infinite (or beyond `f64::MAX`); 0 only where τ
//! underflows.

use super::gauss_legendre;
use crate::density::{ExponentialMist, GaussianRadial, Homogeneous};
use crate::lanes::LANES;
use crate::special::{erf, erfcx, is_positive_normal, mul_exp, scaled_exp, underflows_surely};
use crate::{DVec3, Ray};

/// Models whose optical depth has a closed form.
pub trait ClosedForm {
    /// τ = ∫ σ(o + t·d) dt over [`t_start`, `t_end`].
    ///
    /// `t_start` is finite; `t_end` may be `f64::INFINITY`. An empty or reversed segment
    /// (`t_end ≤ t_start`, or a NaN bound) has τ = 0. The result is ≥ 0, never NaN.
    fn optical_depth_between(&self, ray: &Ray, t_start: f64, t_end: f64) -> f64;

    /// τ from the ray origin to `t_end` (`f64::INFINITY` for an unbounded ray).
    fn optical_depth(&self, ray: &Ray, t_end: f64) -> f64 {
        self.optical_depth_between(ray, 0.0, t_end)
    }
}

impl ClosedForm for Homogeneous {
    /// τ = A·(t_end − t_start).
    fn optical_depth_between(&self, _ray: &Ray, t_start: f64, t_end: f64) -> f64 {
        let a = self.density_value();
        if !(t_end > t_start) || a == 0.0 {
            return 0.0;
        }
        a * (t_end - t_start)
    }
}

impl ClosedForm for ExponentialMist {
    /// With altitudes h_s, h_e at the segment's ends, length L, z_d = up·d and
    /// u = B·|z_d|·L:
    ///
    /// τ = A·e^(−B·min(h_s, h_e))·L·φ(u),  φ(u) = (1 − e^(−u))/u = −expm1(−u)/u, φ(0) = 1.
    ///
    /// Taking the exponential at the denser end keeps L·φ(u) ≤ L (φ ≤ 1), makes the formula
    /// symmetric under reversal, exact for level rays and continuous through them (no
    /// threshold on z_d). Unbounded: A·e^(−B·h_s)/(B·z_d) upward, +∞ otherwise.
    ///
    /// The product is taken as written wherever e^(−B·h) and τ are normal numbers; where
    /// either is not (e^(−B·h) overflowed for a tiny A far below the base, or underflowed
    /// for a huge A far above it, or an intermediate product left the range while τ need
    /// not: a short ray, a nearly level one), by `special::scaled_exp` with every factor kept
    /// apart, so that τ is +∞ or 0 only where it is beyond the range.
    fn optical_depth_between(&self, ray: &Ray, t_start: f64, t_end: f64) -> f64 {
        let a = self.density_value();
        if !(t_end > t_start) || a == 0.0 {
            return 0.0;
        }
        let b = self.falloff();
        let z_d = self.up().dot(ray.direction());
        let h_origin = self.altitude(ray.origin());
        let altitude_at = |t: f64| {
            if z_d == 0.0 {
                h_origin
            } else {
                z_d.mul_add(t, h_origin)
            }
        };
        let h_start = altitude_at(t_start);
        if t_end == f64::INFINITY {
            return if z_d > 0.0 {
                unbounded_mist(a, b, z_d, -b * h_start)
            } else {
                f64::INFINITY
            };
        }
        let h_low = h_start.min(altitude_at(t_end));
        let length = t_end - t_start;
        let slope = b * z_d.abs();
        let u = slope * length;
        let exponent = -b * h_low;
        let e = exponent.exp();
        let length_factor = length_phi(length, slope, u);
        let tau = a * e * length_factor;
        // (`&`: one branch, taken in range.)
        if is_positive_normal(e) & is_positive_normal(tau) {
            tau
        } else if underflows_surely(a * length_factor, exponent) {
            0.0
        } else {
            let (numerator, denominator) = length_phi_parts(length, slope, u);
            scaled_exp(&[a, numerator], &[denominator], exponent)
        }
    }
}

/// An exponential mist prepared for many rays from one origin (a camera's): its density
/// there, σ_o = A·e^(−B·h_o), is taken once, so that each ray from the origin costs one
/// `expm1` where [`ClosedForm::optical_depth`] costs an `exp` and an `expm1`.
///
/// With z_d = up·d, slope B·|z_d| and u = B·|z_d|·L over [0, L]:
/// - upward or level (z_d ≥ 0, the origin the denser end): τ = σ_o·L·φ(u),
///   φ(u) = −expm1(−u)/u, the mist's closed form itself, to the bit;
/// - downward: e^(−B·h_end) = σ_o·e^u/A, so τ = σ_o·L·ψ(u) with ψ(u) = expm1(u)/u, within
///   ~u ulp of the closed form, the conditioning both share (u ≤ 700, σ_o normal and the
///   result finite; else, or from another origin, the closed form itself).
///
/// σ_o is A·e^(−B·h_o) by [`mul_exp`](crate::special::mul_exp): the product as written
/// (so "to the bit" above) wherever e^(−B·h_o) is a normal number, and within ~2 ulp of
/// it where that factor alone over- or underflows; where σ_o itself is not a normal
/// number, every ray goes to the closed form.
///
/// Both forms have the closed form's condition number (~u, from the rounding of u) and
/// its contract: relative error ≤ 1e−12 for finite rays (tested against the same mpmath
/// values), never NaN, +∞ only where τ is.
///
/// For a frame's camera rays, [`MistFromOrigin::optical_depth_lanes`] takes
/// [`LANES`] at once (the unit directions as three arrays) and returns `None` when
/// some lane is outside its quick domain; the batch then goes ray by ray:
///
/// ```
/// use aerial::density::ExponentialMist;
/// use aerial::lanes::LANES;
/// use aerial::{DVec3, Ray};
///
/// let eye = DVec3::new(0.0, 0.0, 2.0);
/// let mist = ExponentialMist::new(0.0005, 0.15)?.from_origin(eye);
/// // 32 rays fanning out from the eye, each to a surface 50 units away.
/// let rays: [Ray; LANES] = std::array::from_fn(|i| {
///     Ray::new(eye, DVec3::new(i as f64 / 31.0 - 0.5, 1.0, -0.05)).unwrap()
/// });
/// let t_end = [50.0; LANES];
/// let directions = [0, 1, 2].map(|axis| std::array::from_fn(|i| rays[i].direction()[axis]));
/// let tau = mist
///     .optical_depth_lanes(&directions, &t_end)
///     .unwrap_or_else(|| std::array::from_fn(|i| mist.optical_depth(&rays[i], t_end[i])));
/// for i in 0..LANES {
///     let one = mist.optical_depth(&rays[i], t_end[i]);
///     assert!((tau[i] / one - 1.0).abs() < 1e-14); // within a few ulp of the scalar form
/// }
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MistFromOrigin {
    mist: ExponentialMist,
    origin: DVec3,
    sigma_origin: f64,
}

impl ExponentialMist {
    /// The mist prepared for rays from `origin` (see [`MistFromOrigin`]).
    pub fn from_origin(&self, origin: DVec3) -> MistFromOrigin {
        MistFromOrigin {
            mist: *self,
            origin,
            // By `mul_exp`: the normal number σ_o is where e^(−B·h_o) alone is not (a
            // tiny A far below the base, a huge one far above it).
            sigma_origin: mul_exp(
                self.density_value(),
                -self.falloff() * self.altitude(origin),
            ),
        }
    }
}

impl MistFromOrigin {
    /// The origin the mist was prepared for.
    pub fn origin(&self) -> DVec3 {
        self.origin
    }

    /// τ over [0, `t_end`] along `ray` (`f64::INFINITY`: unbounded), as
    /// [`ClosedForm::optical_depth`]; the quick forms apply when the ray starts at
    /// [`MistFromOrigin::origin`].
    #[inline]
    pub fn optical_depth(&self, ray: &Ray, t_end: f64) -> f64 {
        let sigma_o = self.sigma_origin;
        // σ_o 0, subnormal or +∞ (it underflowed or overflowed itself, while τ need not):
        // the closed form, which keeps the factors apart there.
        if ray.origin() != self.origin || !(t_end > 0.0) || !is_positive_normal(sigma_o) {
            return self.mist.optical_depth(ray, t_end);
        }
        let b = self.mist.falloff();
        let z_d = self.mist.up().dot(ray.direction());
        if t_end == f64::INFINITY {
            return self.unbounded_depth(z_d);
        }
        let length = t_end;
        let slope = b * z_d.abs();
        let u = slope * length;
        // L·φ(u) upward as the closed form; L·ψ(u) downward, written the same way.
        let length_factor = if z_d >= 0.0 || u == 0.0 {
            length_phi(length, slope, u)
        } else if u <= 700.0 && sigma_o >= f64::MIN_POSITIVE {
            let tau = sigma_o
                * if u <= 1.0 {
                    length * (u.exp_m1() / u)
                } else {
                    u.exp_m1() / slope
                };
            // expm1(u)/slope overflows for a slope below ~e^700/f64::MAX, where σ_o·τ
            // may still be finite: the closed form then.
            return if tau.is_finite() {
                tau
            } else {
                self.mist.optical_depth(ray, t_end)
            };
        } else {
            return self.mist.optical_depth(ray, t_end);
        };
        sigma_o * length_factor
    }
}

/// The unit directions of [`LANES`] rays, one array per component (`[x, y, z]`, each
/// indexed by lane), as the forms in lanes take them: each lane's arithmetic then reads
/// its own element of three arrays, with nothing to transpose.
pub type DirectionLanes = [[f64; LANES]; 3];

/// `a·d` in each lane of `d`.
///
/// A loop, not `std::array::from_fn`: that one stayed an out-of-line call, compiled for
/// the baseline target, from the renderer's AVX2 kernel (1.5 % of `mandala`'s frame).
#[inline(always)]
fn dot_lanes(a: DVec3, d: &DirectionLanes) -> [f64; LANES] {
    let mut dot = [0.0; LANES];
    for (lane, dot) in dot.iter_mut().enumerate() {
        *dot = a.x * d[0][lane] + a.y * d[1][lane] + a.z * d[2][lane];
    }
    dot
}

impl MistFromOrigin {
    /// [`MistFromOrigin::optical_depth`] for [`LANES`] rays from the origin at once, along
    /// the unit `directions` to `t_end`, without a call or a branch per ray so that the
    /// compiler evaluates the lanes together, where every lane is in the quick domain:
    /// σ_o is a normal number, and each `t_end` is +∞ or finite, ≥ 0, with
    /// |x| ≤ 1/2, x = −B·z_d·t_end. `None` if some lane is not (or a result
    /// overflows): then ray by ray.
    ///
    /// With x signed, one expression serves both directions: τ = σ_o·L·ψ(x), ψ(x) =
    /// expm1(x)/x (upward x = −u and ψ(−u) = φ(u); downward ψ(u)), ψ by a polynomial
    /// of degree 12 (interpolating at the Chebyshev nodes), no `expm1` and no division.
    /// Unbounded rays: σ_o/(B·z_d) upward, +∞ otherwise, the same bits as the scalar
    /// form. Within a few ulp of it for finite rays (tested), so the contract holds:
    /// relative error ≤ 1e−12 (tested against the same mpmath values).
    #[inline(always)]
    pub fn optical_depth_lanes(
        &self,
        directions: &DirectionLanes,
        t_end: &[f64; LANES],
    ) -> Option<[f64; LANES]> {
        let sigma_o = self.sigma_origin;
        let b = self.mist.falloff();
        let z_d = dot_lanes(self.mist.up(), directions);
        // The domain first, so that a batch outside it costs no polynomial.
        let mut x = [0.0; LANES];
        let mut quick = sigma_o >= f64::MIN_POSITIVE;
        let mut unbounded = false;
        for ((x, &z_d), &length) in x.iter_mut().zip(&z_d).zip(t_end) {
            *x = -(b * z_d) * length;
            let bounded = length < f64::INFINITY;
            unbounded |= !bounded;
            // (`&` rather than `&&`: no branch per lane.)
            quick &= (length >= 0.0) & (!bounded | (x.abs() <= PSI_DOMAIN));
        }
        if !quick {
            return None;
        }
        let mut tau = [0.0; LANES];
        let mut finite = true;
        for ((tau, &x), &length) in tau.iter_mut().zip(&x).zip(t_end) {
            *tau = sigma_o * (length * psi(x));
            finite &= (length == f64::INFINITY) | (*tau < f64::INFINITY);
        }
        if !finite {
            return None;
        }
        // The division only for batches with some ray to infinity.
        if unbounded {
            for ((tau, &z_d), &length) in tau.iter_mut().zip(&z_d).zip(t_end) {
                if length == f64::INFINITY {
                    *tau = self.unbounded_depth(z_d);
                }
            }
        }
        Some(tau)
    }

    /// τ to infinity from the origin along a direction with up·d = `z_d`: σ_o/(B·z_d)
    /// upward, +∞ otherwise (the scalar form's and the lanes' one expression). Where the
    /// quotient is not a normal number (B·z_d underflowed, or the quotient left the
    /// range), by [`scaled_exp`] with B and z_d apart.
    #[inline(always)]
    fn unbounded_depth(&self, z_d: f64) -> f64 {
        if z_d > 0.0 {
            let b = self.mist.falloff();
            let tau = self.sigma_origin / (b * z_d);
            if is_positive_normal(tau) {
                tau
            } else {
                scaled_exp(&[self.sigma_origin], &[b, z_d], 0.0)
            }
        } else {
            f64::INFINITY
        }
    }
}

impl GaussianRadial {
    /// [`ClosedForm::optical_depth`] over [0, `t_end`] for the `active` ones of
    /// [`LANES`] rays from `origin` along the unit `directions` at once, without a call or
    /// a branch per ray, in the lanes the scalar form takes by one of two of its forms:
    /// - the ray crosses the Gaussian whole: its closest approach lies inside the segment
    ///   and both ends are ≥ 6/√B from it, so that both erfs are exactly 1 and
    ///   τ = (A·√π/(2√B)·e^(−B·r_c²))·2, one `exp`;
    /// - both ends lie on one side of the closest approach (a ray that ends on a surface
    ///   inside the Gaussian before reaching it: the planet's, the mandala's spheres),
    ///   the segment not short and the far end's term dropped by the scalar form
    ///   (x_f² − x_n² > 42), x_n < 8: τ = A·√π/(2√B)·e^(−B·r_n²)·erfcx(x_n), one `exp`
    ///   and one [`lanes::erfcx`](crate::lanes::erfcx), with r_n² = q_n² + r_c² by a fused
    ///   multiply–add as there (correctly rounded on every machine, so the same bits).
    ///
    /// By [`lanes::exp`](crate::lanes::exp) (within 2 ulp of libm's) and `lanes::erfcx`
    /// (within 3 ulp of `puruspe`'s): within 4 ulp of the scalar form for the first and 8
    /// for the second (tested). Returns those depths, and the active lanes it leaves to
    /// the scalar form (the others, or where e^x or the product is not a normal number
    /// and τ does not surely underflow), which hold 0 as the inactive ones do. A lane's
    /// result does not depend on the other lanes.
    #[inline(always)]
    pub fn optical_depth_lanes(
        &self,
        origin: DVec3,
        directions: &DirectionLanes,
        t_end: &[f64; LANES],
        active: &[bool; LANES],
    ) -> ([f64; LANES], [bool; LANES]) {
        let (a, b, k) = (self.density_value(), self.falloff(), self.sqrt_falloff());
        let mut left = [false; LANES];
        if a == 0.0 {
            return ([0.0; LANES], left);
        }
        let v = origin - self.center();
        let beta = dot_lanes(v, directions);
        // The forms first, so that a batch with no lane in them costs no exp; the one-side
        // form's test only for batches with an active lane that does not cross whole (in
        // `mandala` most cross whole).
        let mut whole = [false; LANES];
        let mut one_side = [false; LANES];
        let mut q_near = [0.0; LANES];
        let mut any_not_whole = false;
        for lane in 0..LANES {
            let (p_start, p_end) = (beta[lane], beta[lane] + t_end[lane]);
            // p_start = β ≤ −6/√B and p_end = β + t_end ≥ 6/√B (t_end = +∞ included).
            let crosses = (k * p_end >= ERF_IS_ONE) & (-k * p_start >= ERF_IS_ONE);
            whole[lane] = active[lane] & crosses;
            any_not_whole |= active[lane] & !crosses;
        }
        let mut any_one_side = false;
        if any_not_whole {
            for lane in 0..LANES {
                let (p_start, p_end) = (beta[lane], beta[lane] + t_end[lane]);
                // The scalar form's one-side branch, as it computes it (length = t_end).
                let same_side = !closest_approach_inside(p_start, p_end);
                let (near, far) = one_side_ends(p_start, p_end);
                let (x_near, x_far) = (k * near, k * far);
                let k_len = k * t_end[lane];
                // (The scalar form returns 0 unless t_end > 0: a NaN end is left to it.)
                one_side[lane] = active[lane]
                    & !whole[lane]
                    & (t_end[lane] > 0.0)
                    & same_side
                    & !one_side_is_short(k_len, x_near)
                    & !far_term_kept(k_len * (x_near + x_far))
                    & (x_near < crate::lanes::ERFCX_DOMAIN);
                q_near[lane] = near;
                any_one_side |= one_side[lane];
            }
        }
        let mut any = false;
        for lane in 0..LANES {
            let taken = whole[lane] | one_side[lane];
            left[lane] = active[lane] & !taken;
            any |= taken;
        }
        if !any {
            return ([0.0; LANES], left);
        }
        let mut exponent = [0.0; LANES];
        for (lane, exponent) in exponent.iter_mut().enumerate() {
            let beta = beta[lane];
            let d = DVec3::new(
                directions[0][lane],
                directions[1][lane],
                directions[2][lane],
            );
            let rc2 = (v - beta * d).length_squared();
            let q = q_near[lane];
            // A lane not taken computes e⁰ = 1 and drops it (−∞ would send the batch to
            // libm's subnormal results).
            *exponent = if whole[lane] {
                -b * rc2
            } else if one_side[lane] {
                -b * q.mul_add(q, rc2)
            } else {
                0.0
            };
        }
        let lead = crate::lanes::exp(exponent);
        // erfcx(x_n) where a lane takes the one-side form (1 elsewhere, unused).
        let bracket = if any_one_side {
            let mut x = [0.0; LANES];
            for ((x, &q), &one_side) in x.iter_mut().zip(&q_near).zip(&one_side) {
                *x = if one_side { k * q } else { 0.0 };
            }
            crate::lanes::erfcx(x)
        } else {
            [1.0; LANES]
        };
        let scale = self.scale();
        let mut tau = [0.0; LANES];
        for lane in 0..LANES {
            // As the scalar form: the product where e^x and τ are normal numbers; 0 where
            // the Gaussian surely underflows (not ∞·0); the scalar form where the product
            // left the range while τ may not have. The one-side bracket less its dropped
            // far term, 0.
            let factor = if whole[lane] { 2.0 } else { bracket[lane] };
            let taken = whole[lane] | one_side[lane];
            let t = scale * lead[lane] * factor;
            let in_range = is_positive_normal(lead[lane]) & is_positive_normal(t);
            let zero = gaussian_underflows(2.0 * scale, exponent[lane]);
            tau[lane] = if taken & in_range { t } else { 0.0 };
            left[lane] |= taken & !in_range & !zero;
        }
        (tau, left)
    }
}

impl Homogeneous {
    /// [`ClosedForm::optical_depth`] over [0, `t_end`] (each ≥ 0 or +∞) for [`LANES`]
    /// rays at once: τ = A·t_end, the scalar form's bits (0 for A = 0, not 0·∞).
    #[inline(always)]
    pub fn optical_depth_lanes(&self, t_end: &[f64; LANES]) -> [f64; LANES] {
        let a = self.density_value();
        // A loop, not `map` (see `dot_lanes`).
        let mut tau = [0.0; LANES];
        for (tau, &t) in tau.iter_mut().zip(t_end) {
            *tau = if a == 0.0 || !(t > 0.0) { 0.0 } else { a * t };
        }
        tau
    }
}

/// The |x| up to which [`psi`] is taken by its polynomial: 1/2. A camera ray to a surface
/// has |x| = B·|Δh|, the falloff times the height it climbs or falls: 0.33 at most in
/// `planes`.
const PSI_DOMAIN: f64 = 0.5;

/// ψ on [−½, ½] by its interpolant of degree 12 at the Chebyshev nodes, coefficients of
/// x⁰ … x¹² rounded to doubles (`tools/reference/polynomials.py`, at 50 digits): relative
/// truncation error 0.075 u, the largest over 20 001 points of the interval with the
/// coefficients' rounding (the Taylor polynomial needs degree 14 for as little).
const PSI_COEFFICIENTS: [f64; 13] = [
    1.0,
    0.5,
    0.16666666666666666,
    0.041666666666667664,
    0.0083333333333334,
    0.0013888888888569297,
    0.0001984126984105686,
    2.480158773980975e-05,
    2.755731951602831e-06,
    2.7557027169443954e-07,
    2.50519137456348e-08,
    2.0970151215169475e-09,
    1.6121291390767837e-10,
];

/// ψ(x) = expm1(x)/x = Σ xᵏ/(k + 1)!, ψ(0) = 1, for |x| ≤ [`PSI_DOMAIN`], by
/// [`PSI_COEFFICIENTS`] and Estrin's scheme ([`estrin`](crate::lanes::estrin)):
/// truncation ~0.075 u, and as Σ|c_k·xᵏ| ≈ ψ(|x|) ≤ 1.65·ψ(x) (κ = ψ(½)/ψ(−½))
/// the roundings stay within a few ulp: ≤ 3 ulp of libm's `expm1(x)/x` measured
/// (tested). No fused multiply–add: the same bits on every machine.
#[inline(always)]
fn psi(x: f64) -> f64 {
    crate::lanes::estrin(x, &PSI_COEFFICIENTS)
}

/// L·φ(u), φ(u) = −expm1(−u)/u = (1 − e^(−u))/u, φ(0) = 1, for u = slope·L ≥ 0: written
/// so that neither a subnormal slope (u ≤ 1) nor an overflowing u·L (u > 1) spoils it.
#[inline]
fn length_phi(length: f64, slope: f64, u: f64) -> f64 {
    if u == 0.0 {
        length
    } else if u <= 1.0 {
        length * (-(-u).exp_m1() / u)
    } else {
        -(-u).exp_m1() / slope
    }
}

/// L·φ(u) as a numerator over a denominator, each finite where L·φ(u) is: (L·φ(u), 1)
/// for u ≤ 1, (−expm1(−u), B·|z_d|) beyond (where the quotient may overflow while τ
/// need not): for [`scaled_exp`], off the hot path.
fn length_phi_parts(length: f64, slope: f64, u: f64) -> (f64, f64) {
    if u > 1.0 {
        (-(-u).exp_m1(), slope)
    } else {
        (length_phi(length, slope, u), 1.0)
    }
}

/// The mist's τ to infinity upward (z_d > 0) from a point where its exponent is
/// `exponent` = −B·h: A·e^(−B·h)/(B·z_d), as the product is written where e^(−B·h) and
/// τ are normal numbers, else by [`scaled_exp`] (so not 0 where σ underflowed but B·z_d
/// is small, nor ∞ where B·z_d underflowed).
#[inline]
fn unbounded_mist(a: f64, b: f64, z_d: f64, exponent: f64) -> f64 {
    let e = exponent.exp();
    let tau = a * e / (b * z_d);
    if is_positive_normal(e) & is_positive_normal(tau) {
        tau
    } else if e == 0.0 && underflows_surely(a / (b * z_d), exponent) {
        0.0
    } else {
        scaled_exp(&[a], &[b, z_d], exponent)
    }
}

/// Whether the radial Gaussian's closest approach lies inside the segment, p_start < 0 <
/// p_end (p measured from it along the ray); else both ends lie on one side.
#[inline(always)]
fn closest_approach_inside(p_start: f64, p_end: f64) -> bool {
    (p_start < 0.0) & (p_end > 0.0)
}

/// The distances q_near ≤ q_far of a one-side segment's ends from the radial Gaussian's
/// closest approach.
#[inline(always)]
fn one_side_ends(p_start: f64, p_end: f64) -> (f64, f64) {
    if p_start >= 0.0 {
        (p_start, p_end)
    } else {
        (-p_end, -p_start)
    }
}

/// Whether the radial Gaussian's one-side segment is short enough for the 4-point rule:
/// g ≈ √B·L·(1.13 + 2·x_n) ≤ 0.05 (`k_len` = √B·L). NaN is not short.
#[inline(always)]
fn one_side_is_short(k_len: f64, x_near: f64) -> bool {
    k_len * (1.13 + 2.0 * x_near) <= 0.05
}

/// Whether the radial Gaussian's one-side far term is kept: x_f² − x_n² = `exponent_gap`
/// ≤ 42 (beyond, it is below 2⁻⁶⁰ of the near one). NaN is not kept.
#[inline(always)]
fn far_term_kept(exponent_gap: f64) -> bool {
    exponent_gap <= 42.0
}

/// erf(x) rounds to 1 for x ≥ 5.93 (1 − erf(6) = 2.2·10⁻¹⁷ < u/4); from 6 on `libm::erf`
/// returns exactly 1.0 (tested), which this returns without the call. Rays that cross a
/// whole Gaussian (most of them in a scene such as `mandala`) have both ends there.
#[inline]
fn erf_saturated(x: f64) -> f64 {
    if x >= ERF_IS_ONE { 1.0 } else { erf(x) }
}

/// From here on `libm::erf` is exactly 1.0.
const ERF_IS_ONE: f64 = 6.0;

impl ClosedForm for GaussianRadial {
    /// With v = o − c, β = d·v and r_c² = |v − β·d|² (the squared distance of closest
    /// approach, computed without the cancellation of |v|² − β²), r(t)² = (t + β)² + r_c²
    /// and, for p = t + β, x = √B·p:
    ///
    /// τ = A·√π/(2√B)·e^(−B·r_c²)·[erf(x_e) − erf(x_s)].
    ///
    /// Evaluated in one of four forms so that nothing cancels, underflows or overflows:
    /// - the closest approach inside the segment (x_s < 0 < x_e): erf(x_e) + erf(−x_s), a
    ///   sum of positive terms, accurate even for tiny segments;
    /// - both ends on one side, at distances q_n ≤ q_f from the closest approach
    ///   (x_n = √B·q_n ≥ 0): with erfc(x) = e^(−x²)·erfcx(x), which neither underflows
    ///   nor costs more than one `exp`,
    ///   A·√π/(2√B)·e^(−B·r_n²)·[erfcx(x_n) − e^(−B·L·(q_n + q_f))·erfcx(x_f)]
    ///   (r_n the radius at the near end). The bracket keeps a fraction
    ///   g ≈ √B·L·(2/√π)/erfcx(x_n) of its leading term (at least √B·L·(x_n +
    ///   √(x_n² + 4/π)) by the erfcx bound, and between 0.84 and 1.0003 times
    ///   √B·L·(1.128 + 2·x_n), the switch's cheaper estimate below, so that this form
    ///   serves down to a true g ≈ 0.042), and its relative error is
    ///   ~ulp/g; the far term is dropped once it is below 2⁻⁶⁰ of the near one
    ///   (x_f² − x_n² > 42: e^(−42) = 5.7·10⁻¹⁹ < 2⁻⁶⁰, erfcx decreasing);
    ///   - √B·L·(1.128 + 2·x_n) ≤ 0.05 (a short segment, where the integrand e^(−x²)
    ///     varies by less than 5 %): the 4-point Gauss–Legendre rule instead, relative
    ///     error < 1.4·10⁻¹⁷ (its worst, at the switch with x_n = 0, against mpmath).
    fn optical_depth_between(&self, ray: &Ray, t_start: f64, t_end: f64) -> f64 {
        let a = self.density_value();
        if !(t_end > t_start) || a == 0.0 {
            return 0.0;
        }
        let b = self.falloff();
        let k = self.sqrt_falloff();
        let v = ray.origin() - self.center();
        let d = ray.direction();
        let beta = d.dot(v);
        let rc2 = (v - beta * d).length_squared();
        let length = t_end - t_start;
        let (p_start, p_end) = (beta + t_start, beta + t_end);
        let scale = self.scale();

        if closest_approach_inside(p_start, p_end) {
            let exponent = -b * rc2;
            let lead = exponent.exp();
            // 0 where the Gaussian truly underflows (and not ∞·0 = NaN when A/√B
            // overflowed): the bracket is ≤ 2.
            if !is_positive_normal(lead) && gaussian_underflows(2.0 * scale, exponent) {
                return 0.0;
            }
            let bracket = erf_saturated(k * p_end) + erf_saturated(-k * p_start);
            let tau = scale * lead * bracket;
            if is_positive_normal(lead) & is_positive_normal(tau) {
                return tau;
            }
            if bracket >= f64::MIN_POSITIVE {
                return self.out_of_range(exponent, bracket, 0.0, v - beta * d);
            }
            // √B·L underflowed (with A/√B overflowing, ∞·0): the integrand is constant
            // over the segment and the 4-point rule is exact.
            return gaussian_gl4(a, b, rc2, 0.5 * p_start + 0.5 * p_end, 0.5 * length);
        }
        // Same side: q_near ≤ q_far are the distances from the closest approach.
        let (q_near, q_far) = one_side_ends(p_start, p_end);
        let (x_near, x_far) = (k * q_near, k * q_far);
        let k_len = k * length;
        if one_side_is_short(k_len, x_near) {
            let mid = 0.5 * (q_near + q_far);
            return gaussian_gl4(a, b, rc2, mid, 0.5 * length);
        }
        // x_f² − x_n² = B·L·(q_n + q_f) without cancellation.
        let exponent_gap = k_len * (x_near + x_far);
        let exponent = -b * q_near.mul_add(q_near, rc2);
        let lead = exponent.exp();
        // (The bracket is ≤ 1.)
        if !is_positive_normal(lead) && gaussian_underflows(scale, exponent) {
            return 0.0;
        }
        let far = if far_term_kept(exponent_gap) {
            (-exponent_gap).exp() * erfcx(x_far)
        } else {
            0.0
        };
        let bracket = erfcx(x_near) - far;
        let tau = scale * lead * bracket;
        if is_positive_normal(lead) & is_positive_normal(tau) {
            tau
        } else {
            self.out_of_range(exponent, bracket, q_near, v - beta * d)
        }
    }
}

/// Whether the radial Gaussian's τ ≤ `bound`·e^x (x = −B·r², r² finite) surely
/// underflows to 0; not where r² overflowed (x = −∞ though B·r² may be moderate).
#[inline(always)]
fn gaussian_underflows(bound: f64, exponent: f64) -> bool {
    (exponent > f64::NEG_INFINITY) & underflows_surely(bound, exponent)
}

impl GaussianRadial {
    /// τ = A·√π/(2√B)·e^x·`bracket`, x = −B·(q² + r_c²), q = `q` and r_c = |`offset`|,
    /// where the product as written left the range (e^x or A·√π/(2√B) overflowed or
    /// underflowed, or the product did while τ need not): by [`scaled_exp`], with x
    /// from (√B·√(q² + r_c²))² where q² + r_c² overflowed.
    #[cold]
    #[inline(never)]
    fn out_of_range(&self, exponent: f64, bracket: f64, q: f64, offset: DVec3) -> f64 {
        let exponent = if exponent > f64::NEG_INFINITY {
            exponent
        } else {
            let x = self.sqrt_falloff() * q.hypot(crate::ray::length(offset));
            -(x * x)
        };
        // √π/2 as `GaussianRadial::new` forms it.
        let half_sqrt_pi = 0.5 * core::f64::consts::PI.sqrt();
        scaled_exp(
            &[self.density_value(), half_sqrt_pi, bracket],
            &[self.sqrt_falloff()],
            exponent,
        )
    }
}

/// The radial Gaussian's τ over a short segment [`mid` − `half`, `mid` + `half`] of the
/// coordinate q along the ray from its closest approach (r² = q² + `rc2`) by the 4-point
/// rule, A·∫e^(−B·r²): as written (the bits of `A * integrate4`) where the rule's sum
/// and τ are normal numbers, else with the exponent at `mid` taken out and put back by
/// [`scaled_exp`] (the integrand varies by < 5 % over the segment, so what is left is
/// near 1).
#[inline]
fn gaussian_gl4(a: f64, b: f64, rc2: f64, mid: f64, half: f64) -> f64 {
    let sum = gauss_legendre::sum4(mid, half, |q| (-b * q.mul_add(q, rc2)).exp());
    let tau = a * (half * sum);
    if is_positive_normal(sum) & is_positive_normal(tau) {
        tau
    } else {
        gaussian_gl4_scaled(a, b, rc2, mid, half)
    }
}

#[cold]
#[inline(never)]
fn gaussian_gl4_scaled(a: f64, b: f64, rc2: f64, mid: f64, half: f64) -> f64 {
    let at_mid = -b * mid.mul_add(mid, rc2);
    if !at_mid.is_finite() {
        return 0.0;
    }
    let sum = gauss_legendre::sum4(mid, half, |q| (-b * q.mul_add(q, rc2) - at_mid).exp());
    scaled_exp(&[a, half, sum], &[], at_mid)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::lanes::tests::ulps;

    /// A uniform number in [−1, 1) from a SplitMix64 state (a test's own stream).
    fn uniform(state: &mut u64) -> f64 {
        *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 * 2f64.powi(-52) - 1.0
    }

    /// ψ's polynomial against libm's `expm1(x)/x` (a different algorithm, itself within
    /// ~1.5 ulp): within 3 ulp on 200 001 points of [−1/2, 1/2] and near 0 in every
    /// binade, exactly 1 at 0. (The Taylor polynomial of the same degree, 12, fails: its
    /// first term left out is 2⁻¹³/14!.)
    #[test]
    fn psi_is_expm1_over_x_to_a_few_ulp() {
        assert_eq!(psi(0.0), 1.0);
        let mut xs: Vec<f64> = (-100_000..=100_000)
            .map(|i| PSI_DOMAIN * f64::from(i) / 100_000.0)
            .collect();
        for e in -1000..-1 {
            xs.extend([2f64.powi(e), -(2f64.powi(e))]);
        }
        let mut worst = 0;
        for x in xs.into_iter().filter(|&x| x != 0.0) {
            let error = ulps(psi(x), x.exp_m1() / x);
            assert!(
                error <= 3,
                "ψ({x:e}) = {:e}, expm1(x)/x = {:e}",
                psi(x),
                x.exp_m1() / x
            );
            worst = worst.max(error);
        }
        eprintln!("ψ: worst {worst} ulp from expm1(x)/x");
    }

    /// ψ against mpmath's expm1(x)/x at 50 digits (`tools/reference/psi_erfcx_reference.py`:
    /// 2001 points of [−1/2, 1/2], its ends and their neighbours, every third binade of
    /// tiny |x| down to 2⁻¹⁰⁰⁰): within 3 ulp of the true value, not only of libm's
    /// `expm1(x)/x` (itself up to ~1.5 ulp off).
    #[test]
    fn psi_is_within_three_ulp_of_mpmath() {
        let mut worst = (0, 0.0);
        let mut points = 0;
        for line in include_str!("psi_reference.txt").lines() {
            let (x, want) = line.split_once(' ').expect("two fields");
            let (x, want): (f64, f64) = (x.parse().unwrap(), want.parse().unwrap());
            let error = ulps(psi(x), want);
            assert!(error <= 3, "ψ({x:e}) = {:e}, mpmath {want:e}", psi(x));
            if error > worst.0 {
                worst = (error, x);
            }
            points += 1;
        }
        assert!(points > 3000, "{points} points");
        eprintln!("ψ: worst {} ulp from mpmath (at {:e})", worst.0, worst.1);
    }

    /// The mist's form in lanes against its scalar form from the same origin, on rays in
    /// every direction with ends from 0 to far, and +∞: where it answers, finite depths
    /// within 6 ulp (ψ's ≤ 3 and the products', against the scalar form's `expm1`) and
    /// unbounded ones to the bit; it declines exactly the batches with a lane outside
    /// |B·z_d·t_end| ≤ 1/2, and answers every batch inside.
    #[test]
    fn the_mist_in_lanes_is_its_scalar_form() {
        let mist = ExponentialMist::new(0.02, 0.5).unwrap();
        let origin = DVec3::new(3.0, -8.0, 2.2);
        let prepared = mist.from_origin(origin);
        let mut state = 7;
        let (mut answered, mut declined, mut worst) = (0, 0, 0);
        for batch in 0..4000 {
            let rays: [Ray; LANES] = std::array::from_fn(|_| {
                let d = DVec3::new(
                    uniform(&mut state),
                    uniform(&mut state),
                    uniform(&mut state),
                );
                Ray::new(origin, d).unwrap()
            });
            // Ends within 1 (|x| ≤ 1/2 whatever the direction) in most batches, so that
            // many batches are in the domain, and near the domain's edge in one in four.
            let far = if batch % 4 == 0 { 0.7 } else { 0.5 };
            let t_end: [f64; LANES] = std::array::from_fn(|lane| match (batch + lane) % 9 {
                0 => f64::INFINITY,
                1 => 0.0,
                _ => far * (uniform(&mut state) + 1.0),
            });
            let directions = std::array::from_fn(|c| rays.map(|r| r.direction()[c]));
            let inside = (0..LANES).all(|lane| {
                t_end[lane] == f64::INFINITY
                    || (0.5 * rays[lane].direction().z * t_end[lane]).abs() <= PSI_DOMAIN
            });
            let Some(lanes) = prepared.optical_depth_lanes(&directions, &t_end) else {
                assert!(!inside, "batch {batch} declined");
                declined += 1;
                continue;
            };
            assert!(inside, "batch {batch} answered outside the domain");
            answered += 1;
            for lane in 0..LANES {
                let want = prepared.optical_depth(&rays[lane], t_end[lane]);
                let got = lanes[lane];
                if t_end[lane] == f64::INFINITY {
                    assert_eq!(got.to_bits(), want.to_bits(), "batch {batch} lane {lane}");
                } else {
                    let error = ulps(got, want);
                    assert!(error <= 6, "batch {batch} lane {lane}: {got:e} vs {want:e}");
                    worst = worst.max(error);
                }
            }
        }
        eprintln!("mist in lanes: worst {worst} ulp; {answered} answered, {declined} declined");
        assert!(
            answered > 500 && declined > 500,
            "{answered} answered, {declined} declined"
        );
    }

    /// The forms the lanes must take for a ray with β = d·(o − c) ending at `t_end`, by the
    /// scalar form's rules written out here: whether it crosses whole (both ends ≥ 6/√B
    /// from the closest approach), whether it takes the one-side form (not whole, a
    /// positive end, the closest approach outside the segment, not short, the far term
    /// dropped, x_n below 8), and q_n, the near end's distance from the closest approach.
    fn lane_forms(k: f64, beta: f64, t_end: f64) -> (bool, bool, f64) {
        let (p_start, p_end) = (beta, beta + t_end);
        let whole = k * p_end >= ERF_IS_ONE && -k * p_start >= ERF_IS_ONE;
        let (near, far) = if p_start >= 0.0 {
            (p_start, p_end)
        } else {
            (-p_end, -p_start)
        };
        let k_len = k * t_end;
        let one_side = !whole
            && t_end > 0.0
            && !(p_start < 0.0 && p_end > 0.0)
            && k_len * (1.13 + 2.0 * k * near) > 0.05
            && k_len * (k * near + k * far) > 42.0
            && k * near < 8.0;
        (whole, one_side, near)
    }

    /// The radial Gaussian's form in lanes against its scalar form (libm's `exp`,
    /// `puruspe`'s erfcx), on rays from outside through it at every offset, some ending
    /// before their closest approach (on a surface inside the Gaussian), some lanes
    /// inactive: it takes exactly the active lanes that cross the Gaussian whole (a
    /// closest approach at least 6/√B from both ends), within 4 ulp, and those whose ends
    /// lie on one side of the closest approach with the scalar form's far term dropped
    /// and x_n < 8, within 8 ulp; it leaves the other active lanes to the scalar form,
    /// and those and the inactive ones hold 0.
    #[test]
    fn the_gaussian_in_lanes_is_its_scalar_form() {
        let gaussian = GaussianRadial::new(0.5, 6.0, DVec3::new(3.0, 0.0, 0.0)).unwrap();
        let origin = DVec3::new(0.0, 0.0, 16.0);
        let k = gaussian.sqrt_falloff();
        let mut state = 11;
        let (mut whole_lanes, mut one_side_lanes, mut left) = (0, 0, 0);
        for batch in 0..4000 {
            let rays: [Ray; LANES] = std::array::from_fn(|_| {
                let aim = gaussian.center()
                    + 1.5
                        * DVec3::new(
                            uniform(&mut state),
                            uniform(&mut state),
                            uniform(&mut state),
                        );
                Ray::new(origin, aim - origin).unwrap()
            });
            let beta = |lane: usize| rays[lane].direction().dot(origin - gaussian.center());
            let t_end: [f64; LANES] = std::array::from_fn(|lane| match (batch + lane) % 5 {
                0 => f64::INFINITY,
                // Up to 0.6 past the closest approach: the scalar form's erfs.
                1 => -beta(lane) + 0.3 * (uniform(&mut state) + 1.0),
                // Up to 1.5 before the closest approach, on a surface inside.
                2 | 3 => -beta(lane) - 0.75 * (uniform(&mut state) + 1.0),
                _ => 40.0 * (uniform(&mut state) + 1.5),
            });
            let active: [bool; LANES] = std::array::from_fn(|lane| (batch * 7 + lane) % 4 != 0);
            let directions = std::array::from_fn(|c| rays.map(|r| r.direction()[c]));
            let (lanes, leaves) =
                gaussian.optical_depth_lanes(origin, &directions, &t_end, &active);
            for lane in 0..LANES {
                let got = lanes[lane];
                let (crosses, one_side, _) = lane_forms(k, beta(lane), t_end[lane]);
                let (whole, side) = (active[lane] && crosses, active[lane] && one_side);
                assert_eq!(
                    leaves[lane],
                    active[lane] && !whole && !side,
                    "batch {batch} lane {lane}"
                );
                if !whole && !side {
                    assert_eq!(got, 0.0);
                    left += usize::from(active[lane]);
                    continue;
                }
                let want = gaussian.optical_depth(&rays[lane], t_end[lane]);
                let tolerance = if whole { 4 } else { 8 };
                whole_lanes += usize::from(whole);
                one_side_lanes += usize::from(side);
                assert!(
                    ulps(got, want) <= tolerance || got.max(want) < 1e-300,
                    "batch {batch} lane {lane}: {got:e} vs {want:e}"
                );
            }
        }
        assert!(
            whole_lanes > 10_000 && one_side_lanes > 10_000 && left > 500,
            "{whole_lanes} whole, {one_side_lanes} one side, {left} left"
        );
    }

    /// The same from origins inside the Gaussian, rays leaving its centre or passing it
    /// (so both one-side cases, x_n up to the table's end at 8), with ends at +∞, finite,
    /// 0, negative and NaN: it takes exactly the lanes its rule names, within 4 ulp
    /// (whole) and 8 ulp (one side) of the scalar form; every other lane, those with a
    /// bad end among them, is left to the scalar form and holds 0.
    #[test]
    fn the_gaussian_in_lanes_from_inside_is_its_scalar_form() {
        let gaussian = GaussianRadial::new(0.5, 6.0, DVec3::new(3.0, 0.0, 0.0)).unwrap();
        let k = gaussian.sqrt_falloff();
        let mut state = 29;
        let (mut leaving, mut far_out, mut whole_lanes) = (0, 0, 0);
        for batch in 0..3000 {
            let mut offset = || {
                DVec3::new(
                    uniform(&mut state),
                    uniform(&mut state),
                    uniform(&mut state),
                )
            };
            let origin = gaussian.center() + 4.0 * offset();
            let rays: [Ray; LANES] = std::array::from_fn(|_| Ray::new(origin, offset()).unwrap());
            let t_end: [f64; LANES] = std::array::from_fn(|lane| match (batch + lane) % 8 {
                0 | 1 => f64::INFINITY,
                2 => f64::NAN,
                3 => 0.0,
                4 => -1.0,
                _ => 10.0 * (uniform(&mut state) + 1.0),
            });
            let active = [true; LANES];
            let directions = std::array::from_fn(|c| rays.map(|r| r.direction()[c]));
            let (lanes, leaves) =
                gaussian.optical_depth_lanes(origin, &directions, &t_end, &active);
            for lane in 0..LANES {
                let beta = rays[lane].direction().dot(origin - gaussian.center());
                let (whole, side, near) = lane_forms(k, beta, t_end[lane]);
                assert_eq!(leaves[lane], !whole && !side, "batch {batch} lane {lane}");
                if !whole && !side {
                    assert_eq!(lanes[lane], 0.0, "batch {batch} lane {lane}");
                    continue;
                }
                let want = gaussian.optical_depth(&rays[lane], t_end[lane]);
                let tolerance = if whole { 4 } else { 8 };
                assert!(
                    ulps(lanes[lane], want) <= tolerance || lanes[lane].max(want) < 1e-300,
                    "batch {batch} lane {lane}: {:e} vs {want:e}",
                    lanes[lane]
                );
                whole_lanes += usize::from(whole);
                leaving += usize::from(side && beta >= 0.0);
                far_out += usize::from(side && k * near > 7.0);
            }
        }
        assert!(
            leaving > 10_000 && far_out > 100 && whole_lanes > 100,
            "{leaving} leaving, {far_out} with x_n > 7, {whole_lanes} whole"
        );
    }

    /// The radial Gaussian's form as it was before `scaled_exp` (products as written, 0
    /// where e^(−B·r²) underflowed): the form now is the same to the bit wherever that
    /// exponential and τ are normal numbers, on rays in every direction, crossing,
    /// ending before and short, from inside and outside.
    fn old_gaussian(g: &GaussianRadial, ray: &Ray, t_end: f64) -> f64 {
        let (a, b, k, scale) = (g.density_value(), g.falloff(), g.sqrt_falloff(), g.scale());
        let v = ray.origin() - g.center();
        let d = ray.direction();
        let beta = d.dot(v);
        let rc2 = (v - beta * d).length_squared();
        let (p_start, p_end) = (beta, beta + t_end);
        if closest_approach_inside(p_start, p_end) {
            let lead = (-b * rc2).exp();
            if lead == 0.0 {
                return 0.0;
            }
            return scale * lead * (erf_saturated(k * p_end) + erf_saturated(-k * p_start));
        }
        let (q_near, q_far) = one_side_ends(p_start, p_end);
        let (x_near, x_far) = (k * q_near, k * q_far);
        let k_len = k * t_end;
        if one_side_is_short(k_len, x_near) {
            let mid = 0.5 * (q_near + q_far);
            // (`a * integrate4(..)`, where `integrate4` is `half * sum4(..)`.)
            let half = 0.5 * t_end;
            return a
                * (half * gauss_legendre::sum4(mid, half, |q| (-b * q.mul_add(q, rc2)).exp()));
        }
        let exponent_gap = k_len * (x_near + x_far);
        let lead = (-b * q_near.mul_add(q_near, rc2)).exp();
        if lead == 0.0 {
            return 0.0;
        }
        let far = if far_term_kept(exponent_gap) {
            (-exponent_gap).exp() * erfcx(x_far)
        } else {
            0.0
        };
        scale * lead * (erfcx(x_near) - far)
    }

    #[test]
    fn in_range_the_gaussian_is_its_old_form_to_the_bit() {
        let mut state = 41;
        let mut compared = 0;
        for (a, b) in [(0.5, 6.0), (3.0, 2.0), (1e-3, 1e-3), (40.0, 1e4)] {
            let g = GaussianRadial::new(a, b, DVec3::new(1.0, -2.0, 0.5)).unwrap();
            let width = 1.0 / g.sqrt_falloff();
            for _ in 0..20_000 {
                let mut offset = || {
                    DVec3::new(
                        uniform(&mut state),
                        uniform(&mut state),
                        uniform(&mut state),
                    )
                };
                let origin = g.center() + 12.0 * width * offset();
                let ray = Ray::new(origin, offset()).unwrap();
                let t_end = match state % 4 {
                    0 => f64::INFINITY,
                    1 => 1e-4 * width * (uniform(&mut state) + 1.0),
                    _ => 20.0 * width * (uniform(&mut state) + 1.0),
                };
                let old = old_gaussian(&g, &ray, t_end);
                if old >= f64::MIN_POSITIVE {
                    let new = g.optical_depth(&ray, t_end);
                    assert_eq!(new.to_bits(), old.to_bits(), "{g:?}: {ray:?} to {t_end}");
                    compared += 1;
                }
            }
        }
        assert!(compared > 50_000, "{compared}");
    }

    /// The shortcut against the call it skips: `libm::erf` is exactly 1.0 from 6 on (a
    /// sweep over every binade up to f64::MAX, and +∞), so skipping it changes no bit;
    /// below 6 the call is made.
    #[test]
    fn erf_is_exactly_one_where_the_shortcut_skips_it() {
        let mut x = ERF_IS_ONE;
        while x.is_finite() {
            for step in 0..64 {
                let y = x * (1.0 + f64::from(step) / 64.0);
                assert_eq!(erf(y), 1.0, "erf({y:e})");
                assert_eq!(erf_saturated(y), erf(y));
            }
            x *= 2.0;
        }
        assert_eq!(erf(f64::INFINITY), 1.0);
        // Below the threshold the value is the call's, and not yet 1 well below it.
        for i in 0..1000 {
            let y = 5.0 + f64::from(i) * 1e-3;
            assert_eq!(erf_saturated(y).to_bits(), erf(y).to_bits());
        }
        assert!(erf(5.0) < 1.0);
    }
}
