//! Every integrator on arbitrary models and rays: τ ≥ 0, finite or +∞, never NaN, or a
//! typed error; constructors return errors, never panic.
//!
//! Executions are kept cheap (well under a millisecond) so that a run reaches 10⁶: the
//! streaming pass of `bounded` and the `reference` refinement get an evaluation budget
//! of [`BUDGET`] instead of their 10⁷–10⁸ (the code paths are the same, the best-effort and
//! `EpsilonNotMet` exits come sooner), and the march at most 10⁴ steps.
#![no_main]

use aerial::density::{
    DensityModel, ExponentialMist, ExponentialRadial, GaussianRadial, Homogeneous, RadialProfile,
    Sum,
};
use aerial::depth::{Method, bounded, reference};
use aerial::{DVec3, Ray};
use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;

#[derive(Arbitrary, Debug)]
enum Layer {
    Homogeneous(f64),
    Mist(f64, f64, [f64; 3], f64),
    Gaussian(f64, f64, [f64; 3]),
    Exponential(f64, f64, f64, f64, [f64; 3]),
    Profile([f64; 3], Vec<f64>, Vec<f64>),
}

#[derive(Arbitrary, Debug)]
enum Which {
    ClosedForm,
    Bounded(f64),
    BoundedChapter(f64),
    March(f64, f64, f64),
    Fixed(u8),
    Reference(f64),
}

#[derive(Arbitrary, Debug)]
struct Input {
    layers: Vec<Layer>,
    sum: bool,
    origin: [f64; 3],
    direction: [f64; 3],
    t_end: Option<f64>,
    method: Which,
}

fn layer(l: Layer) -> Option<DensityModel> {
    Some(match l {
        Layer::Homogeneous(a) => Homogeneous::new(a).ok()?.into(),
        Layer::Mist(a, b, up, base) => ExponentialMist::with_plane(a, b, DVec3::from(up), base)
            .ok()?
            .into(),
        Layer::Gaussian(a, b, c) => GaussianRadial::new(a, b, DVec3::from(c)).ok()?.into(),
        Layer::Exponential(a, b, r, m, c) => ExponentialRadial::new(a, b, r, m, DVec3::from(c))
            .ok()?
            .into(),
        Layer::Profile(c, radii, densities) => RadialProfile::new(DVec3::from(c), radii, densities)
            .ok()?
            .into(),
    })
}

/// Density evaluations allowed to `bounded`'s streaming pass and to `reference`.
const BUDGET: u64 = 20_000;

fuzz_target!(|input: Input| {
    let mut layers: Vec<DensityModel> = input.layers.into_iter().filter_map(layer).collect();
    let model = if input.sum {
        match Sum::new(layers) {
            Ok(s) => s.into(),
            Err(_) => return,
        }
    } else {
        match layers.pop() {
            Some(m) => m,
            None => return,
        }
    };
    // Origins beyond ±1e300 put points along the ray at ∞, where no density is defined.
    let origin = DVec3::from(input.origin.map(|c| {
        if c.is_finite() {
            c.clamp(-1e300, 1e300)
        } else {
            c
        }
    }));
    let Ok(ray) = Ray::new(origin, DVec3::from(input.direction)) else {
        return;
    };
    let mut t_end = input.t_end.map_or(f64::INFINITY, f64::abs);
    let method = match input.method {
        Which::ClosedForm => Method::ClosedForm,
        Which::Bounded(epsilon) => Method::Bounded { epsilon },
        Which::BoundedChapter(epsilon) => Method::BoundedChapter { epsilon },
        Which::March(k, min_step, max_step) => {
            // Up to 10⁸ steps (seconds) over a long support: at most 10⁴ here.
            t_end = t_end.min(1e3);
            Method::March {
                k,
                min_step: min_step.max(1e-3).max(t_end * 1e-4),
                max_step,
            }
        }
        Which::Fixed(steps) => Method::Fixed {
            steps: u64::from(steps),
        },
        Which::Reference(rel_tol) => Method::Reference { rel_tol },
    };
    // (What the library checks before the budgeted calls, which skip the checks.)
    let valid = method.validate().is_ok() && t_end >= 0.0;
    let result = match method {
        Method::Bounded { epsilon } if valid => {
            bounded::optical_depth_within(&model, &ray, t_end, epsilon, BUDGET)
        }
        Method::Reference { rel_tol } if valid => {
            reference::optical_depth_within(&model, &ray, t_end, rel_tol, BUDGET)
        }
        _ => model.optical_depth(&ray, t_end, &method),
    };
    if let Ok(e) = result {
        assert!(
            e.tau >= 0.0 && !e.tau.is_nan(),
            "τ = {} for {model:?} along {ray:?} to {t_end} by {method:?}",
            e.tau
        );
    }
});
