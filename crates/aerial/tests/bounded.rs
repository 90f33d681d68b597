//! The guarantee of the bounded methods, checked against the reference integrator (an
//! independent algorithm: adaptive Gauss–Legendre to 1e−11 relative) on the planetary set,
//! and by sweeping ε kurbo-style from 0.5 down to 1e−9.

mod common;

use aerial::depth::Method;
use common::planetary::{self, Planet};

fn transmittance(planet: &Planet, ray: &aerial::Ray, t_end: f64, method: Method) -> (f64, u64) {
    let e = planet
        .model
        .optical_depth(ray, t_end, &method)
        .unwrap_or_else(|err| panic!("{} {method:?}: {err} for {ray:?} to {t_end}", planet.name));
    ((-e.tau).exp(), e.evaluations)
}

/// Where the reference itself is uncertain (1e−11 relative in τ) the bound gets this
/// much slack; it is many orders below every ε tested.
const REFERENCE_SLACK: f64 = 1e-10;

#[test]
fn bounded_transmittance_is_within_epsilon_of_the_reference_on_10k_rays_per_model() {
    let planets = planetary::planets(&mut planetary::SplitMix(7));
    let reference = Method::Reference { rel_tol: 1e-11 };
    let mut worst = vec![0.0f64; planets.len()];
    for (p, ray, t_end) in planetary::set(10_000, 1) {
        let planet = &planets[p];
        let (t_ref, _) = transmittance(planet, &ray, t_end, reference);
        let epsilon = Method::DEFAULT_EPSILON;
        let (t, _) = transmittance(planet, &ray, t_end, Method::Bounded { epsilon });
        let error = (t - t_ref).abs();
        worst[p] = worst[p].max(error);
        assert!(
            error <= epsilon + REFERENCE_SLACK,
            "{}: |{t} − {t_ref}| > ε for {ray:?} to {t_end}",
            planet.name
        );
    }
    for (planet, w) in planets.iter().zip(worst) {
        println!(
            "{:>20}: worst |T − T_ref| = {w:.3e} (ε = {:.3e})",
            planet.name,
            Method::DEFAULT_EPSILON
        );
    }
}

#[test]
fn the_bound_holds_at_every_epsilon_from_half_down_to_1e_minus_9() {
    let planets = planetary::planets(&mut planetary::SplitMix(7));
    let reference = Method::Reference { rel_tol: 1e-11 };
    let epsilons = [
        0.5,
        0.1,
        1.0 / 64.0,
        1.0 / 512.0,
        1e-4,
        1e-5,
        1e-6,
        1e-7,
        1e-8,
        1e-9,
    ];
    for (p, ray, t_end) in planetary::set(60, 2) {
        let planet = &planets[p];
        let (t_ref, _) = transmittance(planet, &ray, t_end, reference);
        let mut previous_evaluations = 0;
        for epsilon in epsilons {
            let (t, n) = transmittance(planet, &ray, t_end, Method::Bounded { epsilon });
            assert!(
                (t - t_ref).abs() <= epsilon + REFERENCE_SLACK,
                "{} ε = {epsilon:e}: |{t} − {t_ref}| for {ray:?} to {t_end}",
                planet.name
            );
            // A tighter tolerance never needs fewer evaluations.
            assert!(
                n >= previous_evaluations,
                "{} ε = {epsilon:e}: {n} < {previous_evaluations}",
                planet.name
            );
            previous_evaluations = n;
        }
    }
}

#[test]
fn the_chapters_method_meets_epsilon_or_says_it_cannot() {
    let planets = planetary::planets(&mut planetary::SplitMix(7));
    let reference = Method::Reference { rel_tol: 1e-11 };
    for epsilon in [0.1, 1.0 / 512.0, 1e-4] {
        for (p, ray, t_end) in planetary::set(300, 3) {
            let planet = &planets[p];
            let (t_ref, _) = transmittance(planet, &ray, t_end, reference);
            match planet
                .model
                .optical_depth(&ray, t_end, &Method::BoundedChapter { epsilon })
            {
                Ok(e) => assert!(
                    ((-e.tau).exp() - t_ref).abs() <= epsilon + REFERENCE_SLACK,
                    "{} ε = {epsilon:e} for {ray:?}",
                    planet.name
                ),
                Err(aerial::depth::DepthError::EpsilonNotMet { achieved, .. }) => {
                    assert!(achieved > epsilon)
                }
                Err(e) => panic!("{e}"),
            }
        }
    }
}

#[test]
fn bounded_meets_epsilon_on_random_radial_profiles_and_sums_with_them() {
    use aerial::density::{DensityModel, ExponentialRadial, RadialProfile, Sum};
    use aerial::{DVec3, Ray};
    let mut rng = planetary::SplitMix(5);
    for _ in 0..1500 {
        let center = rng.unit() * rng.range(0.0, 0.5);
        let n = 1 + (rng.next_f64() * 12.0) as usize;
        let mut radii = Vec::new();
        let mut densities = Vec::new();
        let (mut r, mut d) = (rng.range(0.2, 1.0), rng.range(0.5, 5.0));
        for _ in 0..n {
            radii.push(r);
            densities.push(d);
            r += rng.range(0.01, 0.3);
            // Flat steps now and then exercise the constant pieces.
            d *= if rng.next_f64() < 0.2 {
                1.0
            } else {
                rng.range(0.1, 0.95)
            };
        }
        let profile: DensityModel = RadialProfile::new(center, radii, densities).unwrap().into();
        let model = if rng.next_f64() < 0.3 {
            let other = ExponentialRadial::new(
                rng.range(0.5, 3.0),
                rng.range(1.0, 50.0),
                0.8,
                1.6,
                DVec3::ZERO,
            )
            .unwrap()
            .into();
            Sum::new(vec![profile, other]).unwrap().into()
        } else {
            profile
        };
        let ray = Ray::new(rng.unit() * rng.range(0.0, 3.0), rng.unit()).unwrap();
        let t_end = if rng.next_f64() < 0.4 {
            f64::INFINITY
        } else {
            rng.range(0.0, 4.0)
        };
        let t_ref = (-model
            .optical_depth(&ray, t_end, &Method::Reference { rel_tol: 1e-11 })
            .unwrap()
            .tau)
            .exp();
        for epsilon in [0.5, 1.0 / 64.0, 1.0 / 512.0, 1e-5, 1e-9] {
            let e = model
                .optical_depth(&ray, t_end, &Method::Bounded { epsilon })
                .unwrap();
            assert!(
                ((-e.tau).exp() - t_ref).abs() <= epsilon + REFERENCE_SLACK,
                "ε = {epsilon:e} for {model:?} {ray:?} to {t_end}"
            );
        }
    }
}
