//! The chapter's adaptive ray march and the fixed-step trapezoid a user would write.
//! Neither promises an error; their errors are measured in the tests and benchmarks.
//!
//! Both integrate the whole model σ over the part of the ray where it is not negligible:
//! [0, t_end] clipped to the outer sphere of radial layers of bounded support, to the sphere
//! where a Gaussian has fallen by e^(−50), and, for an upward mist ray to infinity, to the
//! altitude where it has fallen by e^(−40).

use super::along::GAUSSIAN_TAIL_EXPONENT;

/// Where the integrators end an upward exponential-mist ray to infinity: at the altitude
/// where σ has fallen by e^(−this) from the base (the part left out is below
/// 4·10⁻¹⁸ of the base density's depth over one length scale, 1/B).
pub const MIST_TAIL_EXPONENT: f64 = 40.0;
use super::{DepthError, Estimate, Method};
use crate::Ray;
use crate::density::{Density, DensityModel};

/// Where along a ray σ matters.
pub(crate) enum Support {
    /// Nowhere: τ = 0.
    Empty,
    /// On [t_in, t_out].
    Interval(f64, f64),
    /// Without end: τ = ∞.
    Infinite,
}

pub(crate) fn support(model: &DensityModel, ray: &Ray, t_end: f64) -> Support {
    let clip_sphere = |center: crate::DVec3, radius: f64| {
        let v = ray.origin() - center;
        let d = ray.direction();
        let beta = d.dot(v);
        let rc2 = (v - beta * d).length_squared();
        let r2 = radius * radius;
        if rc2 >= r2 {
            return Support::Empty;
        }
        let s_m = (r2 - rc2).sqrt();
        let (t_in, t_out) = ((-beta - s_m).max(0.0), (-beta + s_m).min(t_end));
        if t_in < t_out {
            Support::Interval(t_in, t_out)
        } else {
            Support::Empty
        }
    };
    match model {
        DensityModel::Homogeneous(m) if m.density_value() == 0.0 => Support::Empty,
        DensityModel::Homogeneous(_) if t_end == f64::INFINITY => Support::Infinite,
        DensityModel::Homogeneous(_) => Support::Interval(0.0, t_end),
        DensityModel::ExponentialMist(m) if m.density_value() == 0.0 => Support::Empty,
        DensityModel::ExponentialMist(m) if t_end == f64::INFINITY => {
            let z_d = m.up().dot(ray.direction());
            if z_d <= 0.0 {
                Support::Infinite
            } else {
                let h0 = m.altitude(ray.origin());
                let t_out = ((MIST_TAIL_EXPONENT / m.falloff() - h0) / z_d).max(0.0);
                if t_out > 0.0 {
                    Support::Interval(0.0, t_out)
                } else {
                    Support::Empty
                }
            }
        }
        DensityModel::ExponentialMist(_) => Support::Interval(0.0, t_end),
        DensityModel::GaussianRadial(m) => {
            clip_sphere(m.center(), (GAUSSIAN_TAIL_EXPONENT / m.falloff()).sqrt())
        }
        DensityModel::ExponentialRadial(m) => clip_sphere(m.center(), m.max_radius()),
        DensityModel::RadialProfile(m) => clip_sphere(m.center(), m.max_radius()),
        DensityModel::Sum(sum) => {
            let mut union: Option<(f64, f64)> = None;
            for layer in sum.layers() {
                match support(layer, ray, t_end) {
                    Support::Infinite => return Support::Infinite,
                    Support::Empty => {}
                    Support::Interval(a, b) => {
                        union = Some(union.map_or((a, b), |(u, v)| (u.min(a), v.max(b))));
                    }
                }
            }
            union.map_or(Support::Empty, |(a, b)| Support::Interval(a, b))
        }
    }
}

const INFINITE: Estimate = Estimate {
    tau: f64::INFINITY,
    evaluations: 0,
};
const NOTHING: Estimate = Estimate {
    tau: 0.0,
    evaluations: 0,
};

/// Step budget of the march, after which it reports failure instead of looping on.
pub const MAX_MARCH_STEPS: u64 = 100_000_000;

/// The chapter's adaptive trapezoid: step h = clamp(1/(k·σ + 0.001), `min_step`,
/// `max_step`) from the σ at the current point, the last step cut to land on the end.
pub fn march(
    model: &DensityModel,
    ray: &Ray,
    t_end: f64,
    k: f64,
    min_step: f64,
    max_step: f64,
) -> Result<Estimate, DepthError> {
    super::method::checked(
        t_end,
        &Method::March {
            k,
            min_step,
            max_step,
        },
    )?;
    let (t_in, t_out) = match support(model, ray, t_end) {
        Support::Empty => return Ok(NOTHING),
        Support::Infinite => return Ok(INFINITE),
        // A support radius or altitude that overflows (falloff below ~1e−307) would make
        // the interval infinite and the steps NaN: stop at a quarter of the largest float
        // (points on the ray stay finite).
        Support::Interval(a, b) => (a, b.min(f64::MAX / 4.0)),
    };
    let mut t = t_in;
    let mut sigma = model.density(ray.at(t));
    let mut tau = 0.0;
    let mut evaluations = 1u64;
    while t < t_out {
        let step = (1.0 / (k * sigma + 0.001))
            .clamp(min_step, max_step)
            .min(t_out - t);
        let t_next = if step >= t_out - t { t_out } else { t + step };
        if !(t_next > t) {
            // A step below the spacing of doubles at t makes no progress: stopping here
            // would answer the τ so far (0 at the start) as if the march were done. The
            // step is min_step or (clamped to it) max_step: the one that is too short.
            let (field, value) = if step >= max_step {
                ("max_step", max_step)
            } else {
                ("min_step", min_step)
            };
            return Err(DepthError::BadParameter {
                field,
                rule: "must exceed the spacing of doubles along the ray (a shorter step \
                       does not move t)",
                value,
            });
        }
        let sigma_next = model.density(ray.at(t_next));
        // (Halving the sum, not the subnormal step: 0·∞ would be NaN where σ overflows.)
        tau += (t_next - t) * (0.5 * (sigma + sigma_next));
        evaluations += 1;
        if evaluations > MAX_MARCH_STEPS {
            return Err(DepthError::BadParameter {
                field: "min_step",
                rule: "must allow the march to finish within 10⁸ steps (the air along \
                       this ray is too long for such steps: raise min_step, or take \
                       `bounded`, which needs no steps)",
                value: min_step,
            });
        }
        (t, sigma) = (t_next, sigma_next);
    }
    Ok(Estimate { tau, evaluations })
}

/// The `steps`-step trapezoid rule over the support.
pub fn fixed(
    model: &DensityModel,
    ray: &Ray,
    t_end: f64,
    steps: u64,
) -> Result<Estimate, DepthError> {
    super::method::checked(t_end, &Method::Fixed { steps })?;
    let (t_in, t_out) = match support(model, ray, t_end) {
        Support::Empty => return Ok(NOTHING),
        Support::Infinite => return Ok(INFINITE),
        // A support radius or altitude that overflows (falloff below ~1e−307) would make
        // the interval infinite and the steps NaN: stop at a quarter of the largest float
        // (points on the ray stay finite).
        Support::Interval(a, b) => (a, b.min(f64::MAX / 4.0)),
    };
    let h = (t_out - t_in) / steps as f64;
    let ends = 0.5 * (model.density(ray.at(t_in)) + model.density(ray.at(t_out)));
    let inner: f64 = (1..steps)
        .map(|i| model.density(ray.at(t_in + h * i as f64)))
        .sum();
    let sum = ends + inner;
    Ok(Estimate {
        // σ that overflowed stays ∞ even where the step underflowed to 0.
        tau: if sum == f64::INFINITY {
            f64::INFINITY
        } else {
            h * sum
        },
        evaluations: steps + 1,
    })
}
