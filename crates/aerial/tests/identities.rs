//! The numerical methods against closed forms they do not use:
//! - the Chapman identity: for σ = A·e^(−(r − R)/H) without upper bound, τ from the ground
//!   along the horizontal to infinity is A·H·x·eˣ·K₁(x), x = R/H (values from mpmath's
//!   `besselk` at 40 digits);
//! - the exact optical depths of the mist, the Gaussian and sums of them (of different
//!   geometry), which the bounded method only sees through density evaluations.

mod common;

use aerial::density::{
    DensityModel, ExponentialMist, ExponentialRadial, GaussianRadial, Homogeneous, Sum,
};
use aerial::depth::Method;
use aerial::{DVec3, Ray};
use common::planetary::SplitMix;

/// (R, H, H·x·eˣ·K₁(x)) from mpmath: `H*x*exp(x)*besselk(1, x)` with x = R/H.
#[allow(clippy::excessive_precision)]
const CHAPMAN: [(f64, f64, f64); 2] = [
    (6360.0, 8.0, 282.838_299_200_346_026_142_851_9),
    (1.0, 0.005, 0.088_788_601_585_003_679_764_258_53),
];

const EPSILONS: [f64; 8] = [0.5, 0.1, 1.0 / 64.0, 1.0 / 512.0, 1e-4, 1e-6, 1e-8, 1e-9];

#[test]
fn horizontal_chapman_depth_matches_bessel_k1() {
    for (r, h, per_density) in CHAPMAN {
        // Scale the density so that τ = 1: the transmittance bound is then demanding.
        let density = 1.0 / per_density;
        let model: DensityModel =
            ExponentialRadial::new(density, 1.0 / h, r, r + 100.0 * h, DVec3::ZERO)
                .unwrap()
                .into();
        let ray = Ray::new(DVec3::new(0.0, 0.0, r), DVec3::X).unwrap();
        let exact = 1.0;
        let reference = model
            .optical_depth(&ray, f64::INFINITY, &Method::Reference { rel_tol: 1e-12 })
            .unwrap();
        assert!(
            ((reference.tau - exact) / exact).abs() < 1e-11,
            "R = {r}: reference τ = {} vs {exact}",
            reference.tau
        );
        for epsilon in EPSILONS {
            for method in [
                Method::Bounded { epsilon },
                Method::BoundedChapter { epsilon },
            ] {
                match model.optical_depth(&ray, f64::INFINITY, &method) {
                    Ok(e) => assert!(
                        ((-e.tau).exp() - (-exact).exp()).abs() <= epsilon,
                        "R = {r}, {method:?}: τ = {}",
                        e.tau
                    ),
                    // Only the chapter's first-order method may run out of room, and
                    // only below 1/512 (its 1024 regions hold the default ε here).
                    Err(err) => assert!(
                        matches!(method, Method::BoundedChapter { epsilon } if epsilon < 1.0 / 512.0),
                        "{method:?}: {err}"
                    ),
                }
            }
        }
    }
}

fn random_model(rng: &mut SplitMix) -> DensityModel {
    let mist = |rng: &mut SplitMix| -> DensityModel {
        let b = 10f64.powf(rng.range(-2.0, 2.0));
        ExponentialMist::with_plane(
            10f64.powf(rng.range(-2.0, 0.5)) * b,
            b,
            rng.unit(),
            rng.range(-1.0, 1.0) / b,
        )
        .unwrap()
        .into()
    };
    let gaussian = |rng: &mut SplitMix| -> DensityModel {
        let b = 10f64.powf(rng.range(-2.0, 2.0));
        let l = 1.0 / b.sqrt();
        GaussianRadial::new(
            10f64.powf(rng.range(-2.0, 0.5)) / l,
            b,
            rng.unit() * rng.range(0.0, 2.0) * l,
        )
        .unwrap()
        .into()
    };
    match (rng.next_f64() * 4.0) as u32 {
        0 => mist(rng),
        1 => gaussian(rng),
        2 => Sum::new(vec![
            mist(rng),
            gaussian(rng),
            Homogeneous::new(rng.range(0.0, 0.1)).unwrap().into(),
        ])
        .unwrap()
        .into(),
        _ => Sum::new(vec![gaussian(rng), gaussian(rng)]).unwrap().into(),
    }
}

#[test]
fn bounded_meets_epsilon_against_closed_forms_for_mist_gaussian_and_mixed_sums() {
    let mut rng = SplitMix(11);
    let mut evaluations = Vec::new();
    for _ in 0..2000 {
        let model = random_model(&mut rng);
        let ray = Ray::new(rng.unit() * rng.range(0.0, 3.0), rng.unit()).unwrap();
        let t_end = if rng.next_f64() < 0.3 {
            f64::INFINITY
        } else {
            10f64.powf(rng.range(-3.0, 1.5))
        };
        let exact = model.closed_form_optical_depth(&ray, t_end).unwrap();
        for epsilon in EPSILONS {
            let e = model
                .optical_depth(&ray, t_end, &Method::Bounded { epsilon })
                .unwrap_or_else(|err| panic!("{err} for {model:?} {ray:?} to {t_end}"));
            let error = ((-e.tau).exp() - (-exact).exp()).abs();
            assert!(
                error <= epsilon * (1.0 + 1e-9),
                "ε = {epsilon:e}: |ΔT| = {error:e} for {model:?} {ray:?} to {t_end}"
            );
            if epsilon == Method::DEFAULT_EPSILON {
                evaluations.push(e.evaluations);
            }
        }
    }
    evaluations.sort_unstable();
    println!(
        "evaluations at ε = 1/512: median {}, max {}",
        evaluations[1000], evaluations[1999]
    );
}
