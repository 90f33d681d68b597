//! Exact optical depths.
//!
//! Accuracy contract: for finite rays and segments, relative error ≤ 1e-12 against the
//! exact integral of the given double-precision inputs (measured worst cases are in
//! `tests/closed_form_reference.rs` and `BENCHMARKS.md`), over falloffs from 1e−3 to 1e5,
//! segment lengths from 1e−12 to 1e6 length scales and unbounded. Results are never NaN;
//! +∞ only where τ is infinite (or beyond `f64::MAX`); 0 only where τ underflows.

use super::gauss_legendre;
use crate::Ray;
use crate::density::{ExponentialMist, GaussianRadial, Homogeneous};
use crate::special::{erf, erfcx};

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
                a * (-b * h_start).exp() / (b * z_d)
            } else {
                f64::INFINITY
            };
        }
        let h_low = h_start.min(altitude_at(t_end));
        let length = t_end - t_start;
        let slope = b * z_d.abs();
        let u = slope * length;
        // L·φ(u), written so that neither a subnormal slope (u ≤ 1) nor an overflowing
        // u·L (u > 1) spoils it.
        let length_phi = if u == 0.0 {
            length
        } else if u <= 1.0 {
            length * (-(-u).exp_m1() / u)
        } else {
            -(-u).exp_m1() / slope
        };
        a * (-b * h_low).exp() * length_phi
    }
}

impl ClosedForm for GaussianRadial {
    /// With v = o − c, β = d·v and r_c² = |v − β·d|² (the squared distance of closest
    /// approach, computed without the cancellation of |v|² − β²), r(t)² = (t + β)² + r_c²
    /// and, for p = t + β, x = √B·p:
    ///
    /// τ = A·√π/(2√B)·e^(−B·r_c²)·[erf(x_e) − erf(x_s)].
    ///
    /// Evaluated in one of four forms so that nothing cancels, underflows or overflows:
    /// - a short segment (√B·L ≤ 1 and √B·L·|x_mid| ≤ 1, where the integrand varies by at
    ///   most a factor e^1.25): the 8-point Gauss–Legendre rule, whose error for such an
    ///   entire integrand is below 1e−16 relatively;
    /// - both ends beyond the closest approach (0 ≤ x_s): with erfc = e^(−x²)·erfcx,
    ///   A·√π/(2√B)·e^(−B·r_s²)·[erfcx(x_s) − e^(−B·L·(p_s + p_e))·erfcx(x_e)], where the
    ///   bracket keeps at least 63 % of its leading term once the short case is excluded;
    /// - both ends before it: the mirror image;
    /// - the closest approach inside: erf(x_e) + erf(−x_s), a sum of positive terms.
    fn optical_depth_between(&self, ray: &Ray, t_start: f64, t_end: f64) -> f64 {
        let a = self.density_value();
        if !(t_end > t_start) || a == 0.0 {
            return 0.0;
        }
        let b = self.falloff();
        let k = b.sqrt();
        let v = ray.origin() - self.center();
        let d = ray.direction();
        let beta = d.dot(v);
        let rc2 = (v - beta * d).length_squared();
        let length = t_end - t_start;
        let (p_start, p_end) = (beta + t_start, beta + t_end);

        let k_len = k * length;
        let p_mid = beta + 0.5 * (t_start + t_end);
        if k_len <= 1.0 && k_len * (k * p_mid).abs() <= 1.0 {
            let half = 0.5 * length;
            return a * gauss_legendre::integrate8(p_mid, half, |p| (-b * p.mul_add(p, rc2)).exp());
        }

        let scale = a * (0.5 * core::f64::consts::PI.sqrt()) / k;
        let (x_start, x_end) = (k * p_start, k * p_end);
        if x_start >= 0.0 || x_end <= 0.0 {
            // Same side of the closest approach: q_near ≤ q_far are the distances from it.
            let (q_near, q_far) = if x_start >= 0.0 {
                (p_start, p_end)
            } else {
                (-p_end, -p_start)
            };
            let lead = (-b * q_near.mul_add(q_near, rc2)).exp();
            if lead == 0.0 {
                return 0.0;
            }
            let far = if q_far == f64::INFINITY {
                0.0
            } else {
                (-b * length * (q_near + q_far)).exp() * erfcx(k * q_far)
            };
            scale * lead * (erfcx(k * q_near) - far)
        } else {
            scale * (-b * rc2).exp() * (erf(x_end) + erf(-x_start))
        }
    }
}
