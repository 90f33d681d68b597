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
    // With the least share of the cases it must answer at each ε (measured 14 Dec: all at
    // 0.1 and 1/512, 470 of 1200 at 10⁻⁴, where its 1024 regions run out on grazing rays).
    for (epsilon, least_share) in [(0.1, 1.0), (1.0 / 512.0, 1.0), (1e-4, 0.35)] {
        let (mut answered, mut cases) = (0, 0);
        for (p, ray, t_end) in planetary::set(300, 3) {
            let planet = &planets[p];
            let (t_ref, _) = transmittance(planet, &ray, t_end, reference);
            cases += 1;
            match planet
                .model
                .optical_depth(&ray, t_end, &Method::BoundedChapter { epsilon })
            {
                Ok(e) => {
                    assert!(
                        ((-e.tau).exp() - t_ref).abs() <= epsilon + REFERENCE_SLACK,
                        "{} ε = {epsilon:e} for {ray:?}",
                        planet.name
                    );
                    answered += 1;
                }
                Err(aerial::depth::DepthError::EpsilonNotMet { achieved, .. }) => {
                    assert!(achieved > epsilon)
                }
                Err(e) => panic!("{e}"),
            }
        }
        // The method must mostly answer, or "meets ε or says it cannot" checks nothing.
        eprintln!("chapter ε = {epsilon:e}: {answered} of {cases} answered");
        assert!(
            answered as f64 >= least_share * cases as f64,
            "ε = {epsilon:e}: {answered}/{cases}"
        );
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

/// The certificate itself, not only its midpoint: for mists, radial Gaussians and their
/// sums (whose closed forms, relative error ≤ 1e−12, are an independent algorithm), on
/// random rays and at every ε of the sweep, the true transmittance lies inside the
/// bracket [e^(−(lo + width)), e^(−lo)] that `bounded` reports, and the bracket's
/// half-width is within ε. The slack is the closed form's own error in T (≤ 1e−12·τ·e^(−τ)
/// < 4·10⁻¹³) plus the rounding bound, a hundredth of the smallest ε (10⁻⁹), so a
/// bracket that missed the truth by more would fail.
#[test]
fn the_certified_bracket_contains_the_closed_form_transmittance() {
    use aerial::density::DensityModel;
    use aerial::density::{ExponentialMist, GaussianRadial, Sum};
    use aerial::depth::bounded::{ROUNDING, certified_bracket};
    use aerial::{DVec3, Ray};
    let mut rng = planetary::SplitMix(0xb4ac);
    let mist: DensityModel = ExponentialMist::new(0.3, 0.5).unwrap().into();
    let gaussian: DensityModel = GaussianRadial::new(2.0, 0.04, DVec3::new(1.0, 30.0, 2.0))
        .unwrap()
        .into();
    let sum: DensityModel = Sum::new(vec![mist.clone(), gaussian.clone()])
        .unwrap()
        .into();
    let slack = 4e-13 + ROUNDING;
    let mut checked = 0;
    for model in [&mist, &gaussian, &sum] {
        for n in 0..150 {
            let origin = DVec3::new(
                rng.range(-5.0, 5.0),
                rng.range(-5.0, 5.0),
                rng.range(0.0, 6.0),
            );
            let direction = DVec3::new(
                rng.range(-1.0, 1.0),
                rng.range(0.2, 1.0),
                rng.range(-0.6, 0.6),
            );
            let ray = Ray::new(origin, direction.normalize()).unwrap();
            let t_end = if n % 5 == 0 {
                f64::INFINITY
            } else {
                rng.range(0.1, 80.0)
            };
            let truth = (-model.closed_form_optical_depth(&ray, t_end).unwrap()).exp();
            for epsilon in [0.5, 1.0 / 64.0, 1.0 / 512.0, 1e-5, 1e-7, 1e-9] {
                let b = certified_bracket(model, &ray, t_end, epsilon).unwrap();
                let (t_lo, t_hi) = b.transmittance();
                assert_eq!((t_lo, t_hi), ((-(b.lo + b.width)).exp(), (-b.lo).exp()));
                // At these scales the allowance is the fixed one.
                assert_eq!(b.rounding, ROUNDING);
                assert!(
                    t_lo - slack <= truth && truth <= t_hi + slack,
                    "ε = {epsilon:e}: T = {truth} outside [{t_lo}, {t_hi}] for {ray:?} to {t_end}"
                );
                assert!(
                    0.5 * (t_hi - t_lo) <= epsilon,
                    "ε = {epsilon:e}: {t_lo}..{t_hi}"
                );
                // The bracket is the one behind `optical_depth`'s answer.
                let estimate = Method::Bounded { epsilon }
                    .validate()
                    .and_then(|()| {
                        aerial::depth::bounded::optical_depth(model, &ray, t_end, epsilon)
                    })
                    .unwrap();
                assert_eq!(b.estimate(), estimate);
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 3 * 150 * 6);
}

/// A haze's channels through a bounded τ: `LightPath::optical_depth_along` certifies every
/// channel's e^(−k_c·τ) within ε, where the plain τ (certified for e^(−τ) only) let blue,
/// k = 60, stray by several ε. Grazing and finite rays through the chapter's planet
/// (e^(−200·(r − 1)), no closed form) against the reference integrator, with the haze's
/// default ratios (3, 7.5, 60) and with ratios below 1 (0.25, 0.5, 1).
#[test]
fn haze_channels_along_a_ray_are_certified_per_channel_against_the_reference() {
    use aerial::density::{DensityModel, ExponentialRadial};
    use aerial::scatter::{Haze, LightPath, Rgb};
    use aerial::{DVec3, Ray};
    let air =
        DensityModel::from(ExponentialRadial::new(3.0, 200.0, 1.0, 1.05, DVec3::ZERO).unwrap());
    let reference = Method::Reference { rel_tol: 1e-12 };
    let mut plain_worst = 0.0f64;
    for ratios in [Rgb::new(3.0, 7.5, 60.0), Rgb::new(0.25, 0.5, 1.0)] {
        let haze = Haze::new(Rgb::new(1.0, 0.65, 0.5), ratios).unwrap();
        for epsilon in [1.0 / 512.0, 1e-5] {
            let method = Method::Bounded { epsilon };
            let path = LightPath::new(&air, ratios, &method).unwrap();
            let mut worst = 0.0f64;
            for i in 0..1500 {
                let y = 1.0 + 0.05 * (f64::from(i) + 0.5) / 1500.0;
                let ray = Ray::new(
                    DVec3::new(-2.0, y, 0.0),
                    DVec3::new(1.0, 0.01 * f64::from(i % 7), 0.0),
                )
                .unwrap();
                let t_end = if i % 3 == 0 {
                    f64::INFINITY
                } else {
                    1.0 + f64::from(i % 5)
                };
                let exact = air.optical_depth(&ray, t_end, &reference).unwrap().tau;
                let expected = haze.transmittance(exact);
                let got = (-path.optical_depth_along(&ray, t_end).unwrap()).exp();
                worst = worst.max((got - expected).abs().max_element());
                let plain = air.optical_depth(&ray, t_end, &method).unwrap().tau;
                plain_worst = plain_worst
                    .max((haze.transmittance(plain) - expected).abs().max_element() / epsilon);
            }
            assert!(
                worst <= epsilon + REFERENCE_SLACK,
                "{ratios} at ε = {epsilon}: {worst}"
            );
        }
    }
    // What the test guards against: the plain τ strays beyond ε in some channel.
    assert!(
        plain_worst > 1.5,
        "plain τ's worst channel error {plain_worst} ε"
    );
    // And the segment form checks its bounds as every entry point does.
    let path = LightPath::new(&air, Rgb::ONE, &Method::Bounded { epsilon: 1e-3 }).unwrap();
    let ray = Ray::new(DVec3::new(-2.0, 1.0, 0.0), DVec3::X).unwrap();
    assert!(path.optical_depth_along(&ray, -1.0).is_err());
    assert!(path.optical_depth_along(&ray, f64::NAN).is_err());
}

/// The hard cases of the independent check (`/work/reports/numcheck.md`, findings 3 and 4)
/// against mpmath (`tools/reference/bounded_reference.py`, committed output in
/// `tests/data/bounded_reference.jsonl`), the truth taken for the ray as the library
/// receives it (the normalised doubles, asserted here to be kept as written):
///
/// - long finite upward mist rays (t_end 1e60..1e300, σ underflowing to 0 at the far end)
///   must be answered at every ε, within ε, in a handful of evaluations (before the fix
///   every ε failed with "best certified error 0.5" beyond t_end ≈ 1e60);
/// - at large exponent scales (S ≈ 10⁹: a mist 9·10³ units out with B = 6.4·10⁴, radial
///   exponentials with R/H = 10⁸) and on rays 10⁻⁸ and 10⁻¹² from level under a tilted
///   `up`, `bounded` either certifies (the truth inside its bracket widened by its
///   `rounding`, the midpoint within ε) or refuses with `EpsilonNotMet` naming more than ε,
///   and answers at ε = 1/512 (before the fix it answered at 10⁻⁹ on the mist and on two of
///   the radial rays with errors of 1.1·10⁻⁹ to 3.4·10⁻⁹).
///
/// Run against the code before the fix (with [`ROUNDING`] in place of `rounding`), this
/// test failed on the first long mist ray and on the mist at large S.
///
/// [`ROUNDING`]: aerial::depth::bounded::ROUNDING
#[test]
fn bounded_certifies_or_refuses_on_long_rays_and_large_scales_against_mpmath() {
    use aerial::DVec3;
    use aerial::density::DensityModel;
    use aerial::depth::DepthError;
    use aerial::depth::bounded::certified_bracket;
    use common::reference_data;
    const DATA: &str = include_str!("data/bounded_reference.jsonl");
    let (mut answered, mut refused) = (0, 0);
    for case in reference_data::cases(DATA) {
        let (ray, t_end) = case.ray();
        assert_eq!(
            ray.direction(),
            DVec3::from(case.direction),
            "{}",
            case.name
        );
        if let DensityModel::ExponentialMist(m) = &case.model
            && case.name.starts_with("tilted/")
        {
            assert_eq!(m.up(), DVec3::new(0.0, 0.6, 0.8));
        }
        let tau: f64 = case.tau.parse().unwrap();
        let truth = (-tau).exp();
        for epsilon in [1.0 / 512.0, 1e-4, 1e-6, 1e-9] {
            match certified_bracket(&case.model, &ray, t_end, epsilon) {
                Ok(b) => {
                    let (t_lo, t_hi) = b.transmittance();
                    assert!(
                        t_lo - b.rounding <= truth && truth <= t_hi + b.rounding,
                        "{} ε = {epsilon:e}: T = {truth} outside [{t_lo}, {t_hi}] ± {}",
                        case.name,
                        b.rounding
                    );
                    let t = (-b.estimate().tau).exp();
                    assert!(
                        (t - truth).abs() <= epsilon,
                        "{} ε = {epsilon:e}: |{t} − {truth}|",
                        case.name
                    );
                    if case.name.starts_with("long_mist") {
                        assert!(b.evaluations <= 8, "{}: {}", case.name, b.evaluations);
                    }
                    answered += 1;
                }
                Err(DepthError::EpsilonNotMet { achieved, .. }) => {
                    assert!(
                        !case.name.starts_with("long_mist") && epsilon < 1.0 / 512.0,
                        "{} refused at ε = {epsilon:e}",
                        case.name
                    );
                    assert!(achieved > epsilon, "{}: {achieved}", case.name);
                    eprintln!("{} ε = {epsilon:e}: refused, {achieved:.2e}", case.name);
                    refused += 1;
                }
                Err(e) => panic!("{}: {e}", case.name),
            }
        }
    }
    eprintln!("{answered} answered, {refused} refused");
    assert!(
        answered >= 40 && refused >= 4,
        "{answered} answered, {refused} refused"
    );
}
