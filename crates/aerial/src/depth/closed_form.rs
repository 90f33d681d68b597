//! Exact optical depths.
//!
//! Accuracy contract: for finite rays and segments, relative error ≤ 1e-12 against the
//! exact integral of the given double-precision inputs (measured worst cases are in
//! `tests/closed_form_reference.rs` and `BENCHMARKS.md`), over falloffs from 1e−3 to 1e5,
//! segment lengths from 1e−12 to 1e6 length scales and unbounded. Results are never NaN;
//! +∞ only where τ is infinite (or beyond `f64::MAX`); 0 only where τ underflows.

use super::gauss_legendre;
use crate::density::{ExponentialMist, GaussianRadial, Homogeneous};
use crate::special::{erf, erfcx};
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
    /// Taking the exponential at the denser end keeps both factors in range (φ ≤ 1), makes
    /// the formula symmetric under reversal, exact for level rays and continuous through
    /// them (no threshold on z_d). Unbounded: A·e^(−B·h_s)/(B·z_d) upward, +∞ otherwise.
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
                let near = a * (-b * h_start).exp();
                // Not 0/0 = NaN when σ underflowed and so did B·z_d.
                if near == 0.0 { 0.0 } else { near / (b * z_d) }
            } else {
                f64::INFINITY
            };
        }
        let h_low = h_start.min(altitude_at(t_end));
        let length = t_end - t_start;
        let slope = b * z_d.abs();
        let u = slope * length;
        a * (-b * h_low).exp() * length_phi(length, slope, u)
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
/// Both forms have the closed form's condition number (~u, from the rounding of u) and
/// its contract: relative error ≤ 1e−12 for finite rays (tested against the same mpmath
/// values), never NaN, +∞ only where τ is.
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
            sigma_origin: self.density_value() * (-self.falloff() * self.altitude(origin)).exp(),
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
        if ray.origin() != self.origin || !(t_end > 0.0) || sigma_o == 0.0 {
            return self.mist.optical_depth(ray, t_end);
        }
        let b = self.mist.falloff();
        let z_d = self.mist.up().dot(ray.direction());
        if t_end == f64::INFINITY {
            return if z_d > 0.0 {
                sigma_o / (b * z_d)
            } else {
                f64::INFINITY
            };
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
    ///   g ≈ √B·L·(2/√π)/erfcx(x_n) ≥ √B·L·(1.128 + 2·x_n) of its leading term, so its
    ///   relative error is ~ulp/g; the far term is dropped once it is below 2⁻⁶⁰ of the
    ///   near one (x_f² − x_n² > 42);
    ///   - g ≤ 0.05 (a short segment, where the integrand e^(−x²) varies by less than 5 %):
    ///     the 4-point Gauss–Legendre rule instead, relative error < 10⁻¹⁷.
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

        if p_start < 0.0 && p_end > 0.0 {
            let lead = (-b * rc2).exp();
            // As below: not ∞·0 = NaN when A/√B overflows and the Gaussian underflows.
            if lead == 0.0 {
                return 0.0;
            }
            let tau = scale * lead * (erf_saturated(k * p_end) + erf_saturated(-k * p_start));
            if tau.is_nan() {
                // ∞·0: A/√B overflowed while √B·L underflowed, so the integrand is
                // constant over the segment and the 4-point rule is exact.
                return a * gauss_legendre::integrate4(
                    0.5 * p_start + 0.5 * p_end,
                    0.5 * length,
                    |p| (-b * p.mul_add(p, rc2)).exp(),
                );
            }
            return tau;
        }
        // Same side: q_near ≤ q_far are the distances from the closest approach.
        let (q_near, q_far) = if p_start >= 0.0 {
            (p_start, p_end)
        } else {
            (-p_end, -p_start)
        };
        let (x_near, x_far) = (k * q_near, k * q_far);
        let k_len = k * length;
        if k_len * (1.13 + 2.0 * x_near) <= 0.05 {
            let mid = 0.5 * (q_near + q_far);
            return a * gauss_legendre::integrate4(mid, 0.5 * length, |q| {
                (-b * q.mul_add(q, rc2)).exp()
            });
        }
        // x_f² − x_n² = B·L·(q_n + q_f) without cancellation.
        let exponent_gap = k_len * (x_near + x_far);
        let lead = (-b * q_near.mul_add(q_near, rc2)).exp();
        if lead == 0.0 {
            return 0.0;
        }
        let far = if exponent_gap <= 42.0 {
            (-exponent_gap).exp() * erfcx(x_far)
        } else {
            0.0
        };
        scale * lead * (erfcx(x_near) - far)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
