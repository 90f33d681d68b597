//! Robustness of the library API on extreme inputs: constructors given any `f64`
//! (NaN, ±∞, ±0, subnormals, 1e300) return a typed error or a model and never panic, and
//! every integrator, for every model and finite ray it accepts, returns τ ≥ 0 that is
//! finite or +∞ — never NaN, never negative — or a typed error.

use aerial::density::{
    DensityModel, ExponentialMist, ExponentialRadial, GaussianRadial, Homogeneous, RadialProfile,
    Sum,
};
use aerial::depth::{DepthError, Method};
use aerial::{DVec3, Ray};
use proptest::prelude::*;

/// Any `f64`, weighted toward the awkward ones.
fn any_f64() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        2 => prop::sample::select(vec![
            0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1e-300, -1e-300, 1e-150,
            1.0, -1.0, 0.5, 1e150, -1e150, 1e300, -1e300, f64::MAX, -f64::MAX, f64::INFINITY,
            f64::NEG_INFINITY, f64::NAN, 1e-12, 1e12,
        ]),
        1 => any::<f64>(),
        2 => -1e3..1e3f64,
        1 => (-300.0..300.0f64).prop_map(|e| 10f64.powf(e)),
    ]
}

/// A finite `f64` from the awkward set.
fn finite_f64() -> impl Strategy<Value = f64> + Clone {
    any_f64().prop_map(|v| if v.is_finite() { v } else { 0.0 })
}

/// A coordinate of a ray's origin: finite, up to ±1e300 (beyond that, points along the
/// ray overflow to ∞ and a density there is undefined).
fn coordinate() -> impl Strategy<Value = f64> + Clone {
    finite_f64().prop_map(|v| v.clamp(-1e300, 1e300))
}

fn vec3(component: impl Strategy<Value = f64> + Clone) -> impl Strategy<Value = DVec3> {
    (component.clone(), component.clone(), component).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

/// Directions, including ones almost parallel to the z (up) axis.
fn direction() -> impl Strategy<Value = DVec3> {
    prop_oneof![
        vec3(finite_f64()),
        (finite_f64(), finite_f64(), prop::bool::ANY).prop_map(|(x, y, up)| {
            DVec3::new(x * 1e-300, y * 1e-300, if up { 1.0 } else { -1.0 })
        }),
        (-1e-8..1e-8f64, prop::bool::ANY).prop_map(|(x, up)| DVec3::new(
            x,
            0.0,
            if up { 1.0 } else { -1.0 }
        )),
    ]
}

/// A single model from any parameters the constructor accepts (`None` when it refuses).
fn single() -> impl Strategy<Value = Option<DensityModel>> {
    prop_oneof![
        any_f64().prop_map(|a| Homogeneous::new(a).ok().map(DensityModel::from)),
        (any_f64(), any_f64(), vec3(any_f64()), any_f64()).prop_map(|(a, b, up, base)| {
            ExponentialMist::with_plane(a, b, up, base)
                .ok()
                .map(DensityModel::from)
        }),
        (any_f64(), any_f64(), vec3(any_f64()))
            .prop_map(|(a, b, c)| GaussianRadial::new(a, b, c).ok().map(DensityModel::from)),
        (any_f64(), any_f64(), any_f64(), any_f64(), vec3(any_f64())).prop_map(
            |(a, b, r, m, c)| ExponentialRadial::new(a, b, r, m, c)
                .ok()
                .map(DensityModel::from)
        ),
        (
            vec3(any_f64()),
            prop::collection::vec(any_f64(), 0..5),
            prop::collection::vec(any_f64(), 0..5)
        )
            .prop_map(|(c, mut radii, mut densities)| {
                // Often sorted, so that the constructor accepts it.
                if radii.len() % 2 == 0 {
                    radii.sort_by(f64::total_cmp);
                    densities.sort_by(|a, b| b.total_cmp(a));
                }
                RadialProfile::new(c, radii, densities)
                    .ok()
                    .map(DensityModel::from)
            }),
    ]
}

fn model() -> impl Strategy<Value = Option<DensityModel>> {
    prop_oneof![
        3 => single(),
        1 => prop::collection::vec(single(), 0..4).prop_map(|layers| {
            Sum::new(layers.into_iter().flatten().collect())
                .ok()
                .map(DensityModel::from)
        }),
    ]
}

fn method() -> impl Strategy<Value = Method> {
    prop_oneof![
        Just(Method::ClosedForm),
        prop::sample::select(vec![1e-9, 1.0 / 512.0, 0.5])
            .prop_map(|epsilon| Method::Bounded { epsilon }),
        prop::sample::select(vec![1e-6, 1.0 / 512.0, 0.5])
            .prop_map(|epsilon| Method::BoundedChapter { epsilon }),
        Just(Method::CHAPTER_MARCH),
        (1u64..64).prop_map(|steps| Method::Fixed { steps }),
        prop::sample::select(vec![1e-12, 1e-6]).prop_map(|rel_tol| Method::Reference { rel_tol }),
    ]
}

fn t_end() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::INFINITY),
        finite_f64().prop_map(f64::abs),
        (0.0..1e3f64),
    ]
}

proptest! {
    // A fixed seed: the same cases, and the same few seconds, on every run (tools/fuzz.sh
    // and the `integrators` fuzz target search further).
    #![proptest_config(ProptestConfig {
        cases: 1000,
        rng_seed: proptest::test_runner::RngSeed::Fixed(18),
        // Most generated models or rays are invalid (so that invalid ones are tried too):
        // the valid 1000 take ~2600 rejections.
        max_global_rejects: 20_000,
        ..ProptestConfig::default()
    })]

    /// 1000 valid model–ray–method cases (invalid ones are rejected and drawn again, not
    /// counted: before, 725 of 1000 returned without a check).
    #[test]
    fn every_integrator_returns_non_negative_tau_never_nan(
        m in model(),
        origin in vec3(coordinate()),
        d in direction(),
        t_end in t_end(),
        method in method(),
    ) {
        let (Some(m), Ok(ray)) = (m, Ray::new(origin, d)) else {
            // Rejected and drawn again, not counted as one of the cases.
            return Err(TestCaseError::reject("an invalid model or ray"));
        };
        // The march takes up to 10⁸ steps over a long support: keep it short here.
        let t_end = if matches!(method, Method::March { .. }) { t_end.min(1e3) } else { t_end };
        if let Ok(estimate) = m.optical_depth(&ray, t_end, &method) {
            let tau = estimate.tau;
            prop_assert!(
                tau >= 0.0 && tau.is_sign_positive() && !tau.is_nan(),
                "τ = {tau} for {m:?} along {ray:?} to {t_end} by {method:?}"
            );
        }
    }

    #[test]
    fn rays_and_methods_refuse_bad_values_with_errors(
        origin in vec3(any_f64()),
        d in vec3(any_f64()),
        x in any_f64(),
        steps in any::<u64>(),
    ) {
        // The verdicts the docs promise, written out here from the documented ranges.
        let finite = |v: DVec3| v.is_finite();
        let ray = Ray::new(origin, d);
        if !finite(origin) || !finite(d) || d == DVec3::ZERO {
            prop_assert!(ray.is_err(), "{origin:?} {d:?}");
        } else if d.abs().max_element() >= 1e-150 {
            prop_assert!(ray.is_ok(), "{origin:?} {d:?}");
        }
        for (method, field, ok) in method_verdicts(x, steps) {
            check_verdict(&method, field, ok)?;
        }
    }
}

/// Each method built from `x` (or `steps`), the field a refusal must name, and whether the
/// documented ranges accept it: ε in [1e−9, 0.5]; k finite ≥ 0, min_step finite > 0 (at
/// least the least normal number), max_step finite ≥ min_step; steps in [1, 10⁹]; rel_tol
/// in [1e−15, 0.1].
fn method_verdicts(x: f64, steps: u64) -> [(Method, &'static str, bool); 6] {
    let epsilon_ok = (1e-9..=0.5).contains(&x);
    let step_ok = x.is_finite() && x >= f64::MIN_POSITIVE;
    [
        (Method::Bounded { epsilon: x }, "epsilon", epsilon_ok),
        (Method::BoundedChapter { epsilon: x }, "epsilon", epsilon_ok),
        (
            Method::March {
                k: x,
                min_step: x,
                max_step: x,
            },
            if x.is_finite() && x >= 0.0 {
                "min_step"
            } else {
                "k"
            },
            step_ok,
        ),
        (
            Method::March {
                k: 35.0,
                min_step: x,
                max_step: 1.0,
            },
            if step_ok { "max_step" } else { "min_step" },
            step_ok && x <= 1.0,
        ),
        (
            Method::Fixed { steps },
            "steps",
            (1..=1_000_000_000).contains(&steps),
        ),
        (
            Method::Reference { rel_tol: x },
            "rel_tol",
            (1e-15..=0.1).contains(&x),
        ),
    ]
}

fn check_verdict(method: &Method, field: &str, ok: bool) -> Result<(), TestCaseError> {
    match method.validate() {
        Ok(()) => prop_assert!(ok, "{method:?} accepted"),
        Err(DepthError::BadParameter { field: named, .. }) => {
            prop_assert!(!ok, "{method:?} refused");
            prop_assert_eq!(named, field, "{:?}", method);
        }
        Err(other) => prop_assert!(false, "{method:?}: {other}"),
    }
    Ok(())
}

/// [`method_verdicts`] at and beside every documented bound, where random values rarely
/// fall.
#[test]
fn method_ranges_hold_at_their_ends() {
    let mut xs = vec![
        f64::NAN,
        f64::INFINITY,
        -f64::INFINITY,
        0.0,
        -0.0,
        f64::MIN_POSITIVE,
    ];
    for bound in [1e-9, 0.5, 1e-15, 0.1, 1.0, f64::MAX] {
        xs.extend([bound, bound.next_up(), bound.next_down()]);
    }
    for x in xs {
        for steps in [0, 1, 1_000_000_000, 1_000_000_001] {
            for (method, field, ok) in method_verdicts(x, steps) {
                check_verdict(&method, field, ok).unwrap();
            }
        }
    }
}

/// The cases the property test found (each gave τ = NaN before the fix noted).
#[test]
fn regressions_found_by_the_property_test() {
    let all = [
        Method::ClosedForm,
        Method::Bounded {
            epsilon: Method::DEFAULT_EPSILON,
        },
        Method::BoundedChapter {
            epsilon: Method::DEFAULT_EPSILON,
        },
        Method::CHAPTER_MARCH,
        Method::Fixed { steps: 1 },
        Method::Fixed { steps: 7 },
        Method::Reference { rel_tol: 1e-12 },
    ];
    let gaussian_subnormal_falloff =
        |a| DensityModel::from(GaussianRadial::new(a, 5e-324, DVec3::ZERO).unwrap());
    let mist = |a, up, base| {
        DensityModel::from(
            ExponentialMist::with_plane(a, 1.0, DVec3::new(0.0, 0.0, up), base).unwrap(),
        )
    };
    let cases = [
        // Support radius √(50/B) overflowed: an infinite piece (fixed, reference).
        (gaussian_subnormal_falloff(0.0), DVec3::ZERO, f64::INFINITY),
        (gaussian_subnormal_falloff(1.0), DVec3::ZERO, f64::INFINITY),
        // ... and a piece end near f64::MAX whose midpoint overflowed (reference).
        (
            gaussian_subnormal_falloff(0.0),
            DVec3::new(0.0, 0.0, 1e300),
            f64::INFINITY,
        ),
        // σ overflowed to ∞ over a subnormal step: 0·∞ (march, fixed, reference).
        (mist(3.6e230, 1.0, 403.0), DVec3::ZERO, 5e-324),
        (mist(963.0, 1.0, 3.2e271), DVec3::ZERO, 5e-324),
        // A segment to f64::MAX: midpoints of its halves overflowed (reference).
        (mist(5e-324, -1.0, 0.0), DVec3::ZERO, f64::MAX),
    ];
    for (m, origin, t_end) in &cases {
        let ray = Ray::new(*origin, DVec3::Z).unwrap();
        for method in &all {
            let t_end = if matches!(method, Method::March { .. }) {
                t_end.min(1e3)
            } else {
                *t_end
            };
            if let Ok(e) = m.optical_depth(&ray, t_end, method) {
                assert!(
                    e.tau >= 0.0 && !e.tau.is_nan(),
                    "τ = {} for {m:?} to {t_end} by {method:?}",
                    e.tau
                );
            }
        }
    }
}

/// An empty layer whose exponential overflows is 0, not 0·∞ = NaN (found by the property
/// test: a sum with an empty mist, looking down to 1e300).
#[test]
fn empty_layers_stay_zero_where_their_exponential_overflows() {
    use aerial::density::Density;
    let mist = ExponentialMist::with_plane(0.0, 1e-150, DVec3::Z, 0.0).unwrap();
    assert_eq!(mist.density(DVec3::new(0.0, 0.0, -1e300)), 0.0);
    let radial = ExponentialRadial::new(0.0, 1.0, 1e3, 2e3, DVec3::ZERO).unwrap();
    assert_eq!(radial.density(DVec3::ZERO), 0.0);
    let sum = DensityModel::from(
        Sum::new(vec![
            ExponentialMist::with_plane(1e-150, 339.0, DVec3::Z, 0.0)
                .unwrap()
                .into(),
            mist.into(),
        ])
        .unwrap(),
    );
    let ray = Ray::new(DVec3::ZERO, -DVec3::Z).unwrap();
    let e = sum
        .optical_depth(&ray, 1e300, &Method::Fixed { steps: 1 })
        .unwrap();
    assert_eq!(e.tau, f64::INFINITY);
}

/// A/√B overflowing where e^(−B·r_c²) underflows gave ∞·0 = NaN in the closed form (found
/// by the property test).
#[test]
fn gaussian_closed_form_with_overflowing_scale_and_underflowing_gaussian() {
    let m = DensityModel::from(GaussianRadial::new(7.2e215, 5e-324, DVec3::ZERO).unwrap());
    let ray = Ray::new(
        DVec3::new(0.0, 0.0, -1.2e274),
        DVec3::new(-8.2e-9, 0.0, 1.0),
    )
    .unwrap();
    let e = m
        .optical_depth(&ray, f64::INFINITY, &Method::ClosedForm)
        .unwrap();
    assert_eq!(e.tau, 0.0);
}

/// An upward unbounded mist ray whose σ and B·z_d both underflow gave 0/0 = NaN in the
/// closed form (found by the `integrators` fuzz target, inside a sum with a homogeneous
/// layer: ∞ + NaN).
#[test]
fn mist_closed_form_with_underflowing_density_and_slope() {
    let mist = ExponentialMist::with_plane(
        5.16e-272,
        6.02e-83,
        DVec3::new(-1.0, 0.0, -7.9e-308),
        -2.14e132,
    )
    .unwrap();
    let sum = DensityModel::from(
        Sum::new(vec![Homogeneous::new(1.1e86).unwrap().into(), mist.into()]).unwrap(),
    );
    let ray = Ray::new(
        DVec3::new(5.16, -8.0e-74, 1.25e103),
        DVec3::new(-6.73e-266, -1.0, 0.0),
    )
    .unwrap();
    let e = DensityModel::from(mist)
        .optical_depth(&ray, f64::INFINITY, &Method::ClosedForm)
        .unwrap();
    assert_eq!(e.tau, 0.0);
    let e = sum
        .optical_depth(&ray, f64::INFINITY, &Method::ClosedForm)
        .unwrap();
    assert_eq!(e.tau, f64::INFINITY);
}

/// σ that overflows at the ray's start (B = 2.9e296 just below the base): the certified
/// lower bound is already ∞, so `bounded` answers ∞ at once instead of bisecting and
/// streaming for seconds to report that ε was not met (found by the `integrators` fuzz
/// target as a timeout).
#[test]
fn bounded_answers_infinity_at_once_when_sigma_overflows() {
    let m = DensityModel::from(
        ExponentialMist::with_plane(
            5.16e-272,
            2.86e296,
            DVec3::new(2.14e187, 4.5e63, -4.23e255),
            5.76e-235,
        )
        .unwrap(),
    );
    let ray = Ray::new(
        DVec3::new(9.3e-91, 7.04e-9, 7.04e-9),
        DVec3::new(7.04e-9, 7.04e-9, -5.15e179),
    )
    .unwrap();
    for epsilon in [0.5, 1.0 / 512.0, 7e-9] {
        let e = m
            .optical_depth(&ray, f64::INFINITY, &Method::Bounded { epsilon })
            .unwrap();
        assert_eq!(e.tau, f64::INFINITY);
        assert!(e.evaluations < 100, "{}", e.evaluations);
    }
}

/// A/√B overflowing while √B·L underflows gave ∞·0 = NaN in the Gaussian's crossing closed
/// form (found by the `integrators` fuzz target); τ is then A·L.
#[test]
fn gaussian_closed_form_with_overflowing_scale_over_a_tiny_crossing() {
    let m = DensityModel::from(
        GaussianRadial::new(1.428e200, 8.35e-322, DVec3::new(0.0, 0.0, 2.3e-322)).unwrap(),
    );
    let ray = Ray::new(DVec3::ZERO, DVec3::new(-9.5e-60, -1.68e-20, 1.0)).unwrap();
    let t_end = 3.1e-205;
    let e = m.optical_depth(&ray, t_end, &Method::ClosedForm).unwrap();
    assert!(
        (e.tau / (1.428e200 * t_end) - 1.0).abs() < 1e-12,
        "{}",
        e.tau
    );
}

/// Every method but the march on one model and ray, to infinity.
fn all_depths(m: &DensityModel, ray: &Ray, epsilon: f64) -> Vec<(Method, f64, u64)> {
    [
        Method::Bounded { epsilon },
        Method::BoundedChapter { epsilon: 1e-3 },
        Method::Reference { rel_tol: 1e-9 },
    ]
    .into_iter()
    .map(|method| {
        let e = m
            .optical_depth(ray, f64::INFINITY, &method)
            .unwrap_or_else(|err| panic!("{method:?}: {err}"));
        (method, e.tau, e.evaluations)
    })
    .collect()
}

/// The three inputs of fuzz/open (now seeds `*-gaussian-wider-than-sqrt-max*`): a
/// Gaussian whose scale 1/√B (~10¹⁵⁵) lies beyond where s² overflows, so σ was evaluated
/// as 0 there; `bounded` bisected toward a density it could not see and then streamed
/// 2·10⁸ evaluations (4–10 s) to report ε not met, `reference` returned 0 or 4e−6, the
/// chapter's method failed with a NaN error. Checked against the closed form (erf, no
/// quadrature): reference to 1e−9 relative, the bounded methods certify T = 0, each in
/// a few hundred evaluations.
#[test]
fn gaussians_wider_than_the_square_root_of_f64_max_against_the_closed_form() {
    let slow = |y: f64| {
        (
            GaussianRadial::new(
                4.65841985210791e-10,
                2.44611764561e-312,
                DVec3::new(
                    6.058405037016092e-86,
                    7.041529113171147e-9,
                    3.781900098643028e-9,
                ),
            ),
            Ray::new(
                DVec3::new(8.043912497678489e-305, y, 2.1167907608782505e-6),
                DVec3::new(
                    -595821443.5175245,
                    7.041529113198572e-9,
                    7.041529113171147e-9,
                ),
            ),
            1.3257942947686887e-6,
        )
    };
    let timeout = (
        GaussianRadial::new(
            4.65841985210791e-10,
            8.682150938096726e-309,
            DVec3::new(
                7.041529113171147e-9,
                1.1025320198984105e-302,
                7.041529113171096e-9,
            ),
        ),
        Ray::new(
            DVec3::new(
                7.041529113171147e-9,
                7.041529113171147e-9,
                -86952231362.24313,
            ),
            DVec3::new(
                -0.13872549019607472,
                7.1970527071742674e-9,
                7.041529113171147e-9,
            ),
        ),
        3.1039858061144827e-6,
    );
    for (g, ray, epsilon) in [
        slow(1.4916681475911094e-154),
        slow(1.491678105550307e-154),
        timeout,
    ] {
        let (m, ray) = (DensityModel::from(g.unwrap()), ray.unwrap());
        let exact = m
            .optical_depth(&ray, f64::INFINITY, &Method::ClosedForm)
            .unwrap()
            .tau;
        assert!(exact > 1e144 && exact.is_finite(), "{exact}");
        for (method, tau, evaluations) in all_depths(&m, &ray, epsilon) {
            assert!(evaluations < 1000, "{method:?}: {evaluations} evaluations");
            if matches!(method, Method::Reference { .. }) {
                assert!(
                    (tau / exact - 1.0).abs() < 1e-9,
                    "{method:?}: {tau} vs {exact}"
                );
            } else {
                // Certified transmittance e^(−τ) within ε of e^(−exact) = 0.
                assert!((-tau).exp() <= epsilon.max(1e-3), "{method:?}: τ = {tau}");
            }
        }
    }
}

/// A radial exponential layer 10¹⁶⁰ across, seen from its centre (s² overflows beyond
/// ~1.3·10¹⁵⁴, r_max² at once, so the layer was seen as empty, τ = 0): against
/// ∫₀^r_max A·e^(−B·s) ds = A·(1 − e^(−B·r_max))/B with B·r_max = 1.
#[test]
fn radial_exponential_wider_than_the_square_root_of_f64_max_against_its_integral() {
    let (a, b, r_max) = (2e-160, 1e-160, 1e160);
    let m = DensityModel::from(ExponentialRadial::new(a, b, 0.0, r_max, DVec3::ZERO).unwrap());
    let exact = a * -(-b * r_max).exp_m1() / b;
    for direction in [DVec3::X, DVec3::new(0.3, -0.4, 0.5)] {
        let ray = Ray::new(DVec3::ZERO, direction).unwrap();
        for (method, tau, _) in all_depths(&m, &ray, 1e-6) {
            let tolerance = match method {
                Method::Reference { .. } => 1e-9 * exact,
                Method::Bounded { epsilon } => epsilon / (-exact).exp(),
                _ => 1e-3 / (-exact).exp(),
            };
            assert!(
                (tau - exact).abs() <= tolerance,
                "{method:?}: {tau} vs {exact}"
            );
        }
    }
}

/// A Gaussian 1.6·10⁵² ahead of the ray: the first regions' estimates (~10²¹) dwarf the
/// true τ ≈ 3.8·10⁻⁵, and the totals kept by differences came out at τ = −3.8·10⁻⁵ in the
/// chapter's method (found by the `integrators` fuzz target, seed
/// `crash-chapter-negative-tau-by-cancellation`). Against the Gaussian's closed form (the
/// radial exponential layer of the sum lies far off the ray): both bounded methods within
/// their ε in transmittance (or, for the chapter's at the smallest ε, out of regions).
#[test]
fn bounded_methods_sum_their_totals_afresh_after_huge_regions() {
    let gaussian = GaussianRadial::new(
        4.65841985210791e-10,
        4.656888212605258e-10,
        DVec3::new(3.06e-322, 1.6482990183968e52, 5.1615253169390586e-272),
    )
    .unwrap();
    let far = ExponentialRadial::new(
        6.6180543e-317,
        1.6482990169855808e52,
        9.379803605113385e-307,
        6.0198652718559565e-83,
        DVec3::new(3.373863764917623e-241, -8577.5, 6.716542521232055e291),
    )
    .unwrap();
    let sum = DensityModel::from(Sum::new(vec![far.into(), gaussian.into()]).unwrap());
    let ray = Ray::new(
        DVec3::new(
            2.0615508228713795e-239,
            -3.934865364420599e-262,
            0.180449142349037,
        ),
        DVec3::new(
            5.14643e-319,
            1.0280097805342727e194,
            1.6010613004595312e-251,
        ),
    )
    .unwrap();
    let exact = DensityModel::from(gaussian)
        .optical_depth(&ray, f64::INFINITY, &Method::ClosedForm)
        .unwrap()
        .tau;
    assert!(exact > 3e-5 && exact < 4e-5, "{exact}");
    for epsilon in [7.041530676990387e-9, 1e-6, 1.0 / 512.0] {
        for method in [
            Method::BoundedChapter { epsilon },
            Method::Bounded { epsilon },
        ] {
            let tau = match sum.optical_depth(&ray, f64::INFINITY, &method) {
                Ok(e) => e.tau,
                // The chapter's 1024 regions do not reach the smallest ε: it says so.
                Err(aerial::depth::DepthError::EpsilonNotMet { .. })
                    if epsilon < 1e-8 && matches!(method, Method::BoundedChapter { .. }) =>
                {
                    continue;
                }
                // `bounded` refuses what its rounding allowance cannot certify: the centre
                // lies 1.6·10⁵² from the origin, so the fold's r_c may carry an error of
                // ~u·|o − c| ≈ 10³⁶, far beyond the Gaussian's width (its answer is right
                // here only because the ray and the centre lie on axes).
                Err(aerial::depth::DepthError::EpsilonNotMet { achieved, .. })
                    if matches!(method, Method::Bounded { .. }) =>
                {
                    assert!(achieved > epsilon, "{achieved}");
                    continue;
                }
                Err(e) => panic!("{method:?}: {e}"),
            };
            assert!(tau >= 0.0, "{method:?}: τ = {tau}");
            assert!(
                ((-tau).exp() - (-exact).exp()).abs() <= epsilon,
                "{method:?}: τ = {tau} vs {exact}"
            );
        }
    }
}

/// The budgeted entry points (used by the fuzz target to keep executions short).
/// `bounded` on a ray whose 99 profile pieces overflow its stack, beside a narrow Gaussian
/// (several streaming passes at ε = 1e−9): with the full budget within ε of `reference`,
/// itself within 1e−7 of a 10⁶-step trapezoid; with half the evaluations that took, it
/// says ε was not met. `reference` at 1e−15 on a profile passed 10⁻³ from its centre:
/// with the full budget mpmath's value to 1e−14; with half, it stops within the budget
/// (no bisection starts that would pass it) and is still within 1e−6.
#[test]
fn budgeted_bounded_and_reference_stop_at_their_budget() {
    use aerial::depth::{bounded, reference};
    let radii: Vec<f64> = (1..=100).map(f64::from).collect();
    let densities: Vec<f64> = radii.iter().map(|r| 1e-2 * (1.0 - r / 100.0)).collect();
    let profile = RadialProfile::new(DVec3::ZERO, radii, densities).unwrap();
    // A narrow Gaussian beside it needs several streaming passes at this ε.
    let narrow = GaussianRadial::new(1.0, 1.0, DVec3::new(10.0, 3.0, 0.0)).unwrap();
    let m = DensityModel::from(Sum::new(vec![profile.into(), narrow.into()]).unwrap());
    let ray = Ray::new(DVec3::new(-200.0, 0.5, 0.0), DVec3::X).unwrap();
    let trapezoid = m
        .optical_depth(&ray, f64::INFINITY, &Method::Fixed { steps: 1_000_000 })
        .unwrap()
        .tau;
    let epsilon = 1e-9;
    let full = bounded::optical_depth(&m, &ray, f64::INFINITY, epsilon).unwrap();
    let precise = reference::optical_depth(&m, &ray, f64::INFINITY, 1e-13).unwrap();
    assert!(((-full.tau).exp() - (-precise.tau).exp()).abs() <= epsilon);
    assert!(
        (precise.tau / trapezoid - 1.0).abs() < 1e-7,
        "{} {trapezoid}",
        precise.tau
    );
    let budget = full.evaluations / 2;
    assert!(budget > 1000, "{}", full.evaluations);
    assert!(matches!(
        bounded::optical_depth_within(&m, &ray, f64::INFINITY, epsilon, budget),
        Err(aerial::depth::DepthError::EpsilonNotMet { .. })
    ));
    // The Gaussian is exact on its first pieces now (one scale each): its full run is
    // the closed form's to 1e−12 and spends nothing on bisection.
    let g = DensityModel::from(GaussianRadial::new(1.0, 1e-12, DVec3::new(0.0, 1e6, 0.0)).unwrap());
    let ray = Ray::new(DVec3::new(-3e6, 0.0, 0.0), DVec3::X).unwrap();
    let precise = reference::optical_depth(&g, &ray, f64::INFINITY, 1e-15).unwrap();
    let exact = g
        .optical_depth(&ray, f64::INFINITY, &Method::ClosedForm)
        .unwrap()
        .tau;
    assert!(
        (precise.tau / exact - 1.0).abs() < 1e-12,
        "{} {exact}",
        precise.tau
    );
    // A profile passed 10⁻³ from its centre has a kink of scale r_c in ρ = √(s² + r_c²),
    // which only bisection toward the closest approach resolves.
    let p = DensityModel::from(
        RadialProfile::new(DVec3::ZERO, vec![0.0, 100.0], vec![1.0, 0.0]).unwrap(),
    );
    let ray = Ray::new(DVec3::new(-200.0, 1e-3, 0.0), DVec3::X).unwrap();
    let precise = reference::optical_depth(&p, &ray, f64::INFINITY, 1e-15).unwrap();
    // mpmath: 2·∫₀^√(10⁴ − r_c²) (1 − √(s² + r_c²)/100) ds.
    let exact = 99.999_999_872_939_27;
    assert!(
        (precise.tau / exact - 1.0).abs() < 1e-14,
        "{} {exact}",
        precise.tau
    );
    let budget = precise.evaluations / 2;
    assert!(budget > 200, "{}", precise.evaluations);
    let cut = reference::optical_depth_within(&p, &ray, f64::INFINITY, 1e-15, budget).unwrap();
    assert!(cut.evaluations <= budget, "{} > {budget}", cut.evaluations);
    assert!(
        (cut.tau / precise.tau - 1.0).abs() < 1e-6,
        "{} {}",
        cut.tau,
        precise.tau
    );
}

/// A radial exponential layer 10⁸⁴ thick (B = 3.5·10⁻⁸³) in a support 3.5·10¹⁸⁶ across,
/// seen from 2.9·10⁴⁷ off its centre: no rule on the whole piece saw it (`reference`
/// answered 0; `bounded` streamed 2·10⁸ evaluations, 6 s per light ray in the physical
/// sky found by the `scattering` fuzz target). Cut where it has fallen by e^(−tail) with
/// the rest bounded, both agree with ∫₀^∞ A·e^(−B·ρ) ds ≈ A/B (the ray starts at its
/// closest approach, where r_c·B ≈ 10⁻³⁵, so ρ − r_c ≈ s wherever σ is not negligible):
/// τ = A/B to 1e−9 (reference), within ε in T (bounded).
#[test]
fn radial_exponential_far_thinner_than_its_support_against_a_over_b() {
    let (a, b) = (1.9e-85, 4.2168820700737156e-80 / 1200.0);
    let m = DensityModel::from(
        ExponentialRadial::new(
            a,
            b,
            1.728947099826944e-224,
            3.4721958138107804e186,
            DVec3::ZERO,
        )
        .unwrap(),
    );
    let ray = Ray::new(DVec3::new(0.0, -2.9444959457890165e47, 0.0), -DVec3::X).unwrap();
    let exact = a / b;
    for (method, tau, evaluations) in all_depths(&m, &ray, 1e-9) {
        assert!(evaluations < 10_000, "{method:?}: {evaluations}");
        let ok = match method {
            Method::Reference { .. } => (tau / exact - 1.0).abs() < 1e-9,
            Method::Bounded { epsilon } => ((-tau).exp() - (-exact).exp()).abs() <= epsilon,
            _ => ((-tau).exp() - (-exact).exp()).abs() <= 1e-3,
        };
        assert!(ok, "{method:?}: τ = {tau} vs {exact}");
    }
}

mod scattering {
    //! Single scattering, `light_extinction` and the physical sky on extreme inputs: finite
    //! colours ≥ 0 and transmittances in [0, 1], or a typed error.
    use super::*;
    use aerial::scatter::{PhysicalSky, Rgb, SingleScattering, light_extinction};

    fn assert_colour(c: Rgb, what: &str) {
        assert!(c.is_finite() && c.min_element() >= 0.0, "{what} = {c}");
    }

    /// Extinction ratios per channel, 0 and extremes included.
    fn extinction() -> impl Strategy<Value = Rgb> {
        let k = || prop::sample::select(vec![0.0, 5e-324, 1.0, 2.25, 21.0, 1e300]);
        (k(), k(), k()).prop_map(|(x, y, z)| Rgb::new(x, y, z))
    }

    fn radiance() -> impl Strategy<Value = Rgb> {
        vec3(0.0..1e3f64)
    }

    proptest! {
        // Inputs a model, ray or sky refuses are rejected and drawn again (the refusal
        // itself ran, without a panic), so that 400 cases reach the colours' checks.
        #![proptest_config(ProptestConfig {
            cases: 400,
            rng_seed: proptest::test_runner::RngSeed::Fixed(19),
            max_global_rejects: 20_000,
            ..ProptestConfig::default()
        })]

        #[test]
        fn single_scattering_gives_finite_non_negative_colours(
            m in model(),
            origin in vec3(coordinate()),
            d in direction(),
            t_end in 0.0..1e3f64,
            k in extinction(),
            toward in vec3(finite_f64()),
            light in radiance(),
        ) {
            let (Some(m), Ok(ray)) = (m, Ray::new(origin, d)) else {
                return Err(TestCaseError::reject("refused"));
            };
            let shader = SingleScattering {
                extinction: k,
                step: aerial::scatter::StepRule::Chapter {
                    k: 35.0,
                    min_step: (t_end / 200.0).max(1e-3),
                    max_step: 1.0,
                },
                ..SingleScattering::default()
            };
            let method = if m.has_closed_form() {
                Method::ClosedForm
            } else {
                Method::Bounded { epsilon: Method::DEFAULT_EPSILON }
            };
            let result = shader.march(&m, &ray, t_end, |p| {
                match light_extinction(&m, p, toward, k, &method) {
                    Ok(t) => {
                        assert_colour(t, "light extinction");
                        assert!(t.max_element() <= 1.0);
                        light * t
                    }
                    Err(_) => Rgb::ZERO,
                }
            });
            if let Ok(i) = result {
                assert_colour(i.color, "colour");
                assert_colour(i.transmittance, "transmittance");
                prop_assert!(i.transmittance.max_element() <= 1.0);
            }
        }

        #[test]
        fn the_physical_sky_gives_finite_non_negative_colours(
            mpu in prop::sample::select(vec![1.0, 1e3, 4.8e-299, 3.2e-319, 1e300]),
            rayleigh in model(),
            mie in model(),
            origin in vec3(coordinate()),
            near in prop::bool::ANY,
            d in direction(),
            t_end in t_end(),
            toward in vec3(finite_f64()),
            light in radiance(),
        ) {
            let sky = PhysicalSky {
                meters_per_unit: mpu,
                steps: 8,
                ..PhysicalSky::default()
            };
            let mut sky = sky;
            sky.rayleigh.model = rayleigh;
            sky.mie.model = mie;
            let Ok(built) = sky.build() else {
                return Err(TestCaseError::reject("refused"));
            };
            // Half the rays start within two top radii of the planet.
            let origin = if near {
                (origin / 1e300).clamp(DVec3::splat(-1.0), DVec3::splat(1.0))
                    * (2.0 * sky.top_radius / mpu)
            } else {
                origin
            };
            let (Ok(ray), Ok(light_ray)) = (Ray::new(origin, d), Ray::new(DVec3::ZERO, toward))
            else {
                return Err(TestCaseError::reject("refused"));
            };
            let toward = light_ray.direction();
            assert_colour(built.sun_disc(ray.direction(), toward, light), "sun disc");
            if let Ok(i) = built.march(&ray, t_end, |_, visit| visit(toward, light)) {
                assert_colour(i.color, "colour");
                assert_colour(i.transmittance, "transmittance");
                prop_assert!(i.transmittance.max_element() <= 1.0);
            }
        }
    }

    /// τ = ∞ through an endless fog: e^(−k·∞) is 0 where k > 0 and 1 (not e^(−0·∞) = NaN)
    /// where k = 0.
    #[test]
    fn light_extinction_in_a_channel_without_extinction_at_infinite_depth_is_one() {
        let fog = DensityModel::from(Homogeneous::new(0.5).unwrap());
        let t = light_extinction(
            &fog,
            DVec3::ZERO,
            DVec3::X,
            Rgb::new(0.0, 1.0, 21.0),
            &Method::ClosedForm,
        )
        .unwrap();
        assert_eq!(t, Rgb::new(1.0, 0.0, 0.0));
    }

    /// σ = ∞ at the eye (a mist 10³⁰⁰ below its base, found by the `scattering` fuzz
    /// target: the σ-weighted light was ∞/∞ = NaN): the first step is opaque, so the pixel
    /// is the light there and nothing of the surface, and a channel with k = 0 stays clear
    /// (an endless fog otherwise never finished: that channel never turns opaque).
    #[test]
    fn single_scattering_through_an_overflowing_density_is_the_light_there() {
        let mist = DensityModel::from(
            ExponentialMist::with_plane(1.52e-47, 1.52e-47, DVec3::ONE, 1.52e-47).unwrap(),
        );
        let ray = Ray::new(DVec3::new(0.0, 0.0, -1e300), DVec3::Z).unwrap();
        let shader = SingleScattering::default();
        let light = Rgb::new(0.25, 0.5, 1.0);
        let got = shader.march(&mist, &ray, 1.0, |_| light).unwrap();
        assert_eq!((got.color, got.transmittance), (light, Rgb::ZERO));
        let fog = DensityModel::from(Homogeneous::new(1.0).unwrap());
        let clear_red = SingleScattering {
            extinction: Rgb::new(0.0, 1.0, 1.0),
            ..shader
        };
        let got = clear_red
            .march(&fog, &ray, f64::INFINITY, |_| light)
            .unwrap();
        assert_eq!(got.transmittance.x, 1.0);
        assert!(got.transmittance.y < 1e-8 && (got.color.y - light.y).abs() < 1e-8);
    }

    /// The `scattering` target's slow unit (15 s): a species whose extinction channels are
    /// so far apart (here 2·10¹³⁰ against 10⁻¹⁷⁰) that even at `bounded`'s least ε′ = 10⁻⁹
    /// the per-channel certificate 4·spread·ε′ is void; its light rays ran on toward the
    /// 2·10⁸-evaluation budget. Refused at build, naming the species, beyond spread
    /// 1.25·10⁸ (the sky) and 2.5·10⁸ (a single-scattering light path under a bounded
    /// method: 2·spread·ε′ > 1/2); just inside the limits they build; a closed form has no
    /// limit.
    #[test]
    fn extinction_channels_too_far_apart_to_certify_are_refused_at_build() {
        use aerial::scatter::LightPath;
        let far = PhysicalSky {
            rayleigh: aerial::scatter::Rayleigh {
                absorption: Rgb::new(2e130, 0.0, 0.0),
                scattering: Rgb::new(1e-170, 1e-170, 1e-170),
                ..PhysicalSky::default().rayleigh
            },
            ..PhysicalSky::default()
        };
        let err = far.build().unwrap_err().to_string();
        assert!(
            err.contains("rayleigh") && err.contains("too far apart"),
            "{err}"
        );
        let inside = PhysicalSky {
            rayleigh: aerial::scatter::Rayleigh {
                absorption: Rgb::ZERO,
                scattering: Rgb::new(1e-6, 1e-6, 0.999 * 1.25e8 * 1e-6),
                ..PhysicalSky::default().rayleigh
            },
            ..PhysicalSky::default()
        };
        assert!(inside.build().is_ok());
        let fog = DensityModel::from(Homogeneous::new(1.0).unwrap());
        let bounded = Method::Bounded {
            epsilon: 1.0 / 512.0,
        };
        let spread = Rgb::new(1.0, 1.0, 1.001 * 2.5e8);
        let err = LightPath::new(&fog, spread, &bounded)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("extinction") && err.contains("far apart"),
            "{err}"
        );
        assert!(LightPath::new(&fog, Rgb::new(1.0, 1.0, 0.999 * 2.5e8), &bounded).is_ok());
        assert!(LightPath::new(&fog, spread, &Method::ClosedForm).is_ok());
    }

    /// The two `scattering` fuzz crashes (NaN colours): the Earth sky seen from 10³⁰⁰ away
    /// (b² − c was ∞ − ∞ in the sphere test), whose ray misses the air, so nothing is
    /// added and everything passes; and at 4.8·10⁻²⁹⁹ m per unit (the top sphere's half
    /// chord √(R² − r_c²) overflowed), whose ray starts 10⁻²⁰⁹ units from the centre of a
    /// planet 1.3·10³⁰⁵ units across, below its ground, so it sees nothing: colour 0,
    /// transmittance 0 (as `PhysicalSky::center` documents).
    #[test]
    fn the_physical_sky_far_away_and_at_tiny_units_adds_nothing() {
        for (mpu, origin, d, transmittance) in [
            (
                1.0,
                DVec3::new(0.0, -1e300, 0.0),
                DVec3::new(1.0, 1.1e-13, 0.0),
                Rgb::ONE,
            ),
            (
                4.7783097267017134e-299,
                DVec3::splat(-1.565e-209),
                DVec3::X,
                Rgb::ZERO,
            ),
        ] {
            let sky = PhysicalSky {
                meters_per_unit: mpu,
                steps: 32,
                ..PhysicalSky::default()
            };
            let ray = Ray::new(origin, d).unwrap();
            let got = sky
                .build()
                .unwrap()
                .march(&ray, f64::INFINITY, |_, visit| visit(DVec3::Z, Rgb::ONE))
                .unwrap();
            assert_eq!((got.color, got.transmittance), (Rgb::ZERO, transmittance));
        }
    }

    /// A sun 10⁻⁹ rad across: Ω = 2π(1 − cos α) was 0 in f64 (disc radiance ∞); now
    /// against the small-angle value π·α² to 1e−9 relative.
    #[test]
    fn a_tiny_sun_disc_has_the_small_angle_solid_angle() {
        let alpha = 1e-9;
        let sky = PhysicalSky {
            sun_angular_radius: alpha,
            exposure: 1.0,
            ..PhysicalSky::default()
        };
        let built = sky.build().unwrap();
        let disc = built.sun_disc(DVec3::Z, DVec3::Z, Rgb::ONE);
        let want = sky.sun_irradiance / (std::f64::consts::PI * alpha * alpha);
        assert!(
            ((disc - want) / want).abs().max_element() < 1e-9,
            "{disc} vs {want}"
        );
        assert!(
            PhysicalSky {
                sun_angular_radius: 1e-10,
                ..PhysicalSky::default()
            }
            .build()
            .is_err()
        );
    }
}

/// Eight spikes far narrower than the ray (Gaussians with 1/√falloff = 1e−40, τ = 1e−3
/// across each: closed form), each inside a wide Gaussian of the same centre, whose cut
/// stretches the spike's piece to ~70: with the stack of 256 regions full, the equal
/// regions of the streaming pass narrow the τ bracket only as m⁻¹, and within a budget of
/// 2²⁰ evaluations `bounded` reports ε not met (with its full 2·10⁸ it streams for some
/// 20 s to the same end: not run here). The same pairs with spikes 10³⁹ times wider still
/// need streaming passes at ε = 1e−9 and are certified, within ε of the closed form.
#[test]
fn spikes_beyond_a_budget_are_refused_and_resolvable_ones_certified() {
    use aerial::depth::bounded;
    let ray = Ray::new(DVec3::new(-60.0, 0.0, 0.0), DVec3::X).unwrap();
    for t_end in [100.0, f64::INFINITY] {
        let narrow = spikes(8, 1e80, true);
        let exact = narrow
            .optical_depth(&ray, t_end, &Method::ClosedForm)
            .unwrap()
            .tau;
        assert!(exact > 8e-3, "{exact}");
        assert!(matches!(
            bounded::optical_depth_within(&narrow, &ray, t_end, 1.0 / 512.0, 1 << 20),
            Err(DepthError::EpsilonNotMet { .. })
        ));
        let wide = spikes(8, 1e2, true);
        let exact = wide
            .optical_depth(&ray, t_end, &Method::ClosedForm)
            .unwrap()
            .tau;
        let epsilon = 1e-9;
        let e = wide
            .optical_depth(&ray, t_end, &Method::Bounded { epsilon })
            .unwrap();
        assert!(e.evaluations > 10_000, "{}", e.evaluations);
        assert!(
            ((-e.tau).exp() - (-exact).exp()).abs() <= epsilon,
            "{} {exact}",
            e.tau
        );
    }
}

/// `n` Gaussian spikes on the x axis in [−50, 46], τ = 1e−3 across each, each with a wide
/// Gaussian (1/√falloff = 10, peak 1e−4) of the same centre if `paired`.
fn spikes(n: u32, falloff: f64, paired: bool) -> DensityModel {
    let mut layers: Vec<DensityModel> = Vec::new();
    for i in 0..n {
        let center = DVec3::new(-50.0 + 96.0 / f64::from(n) * f64::from(i) + 0.37, 0.0, 0.0);
        let density = 1e-3 * (falloff / std::f64::consts::PI).sqrt();
        layers.push(
            GaussianRadial::new(density, falloff, center)
                .unwrap()
                .into(),
        );
        if paired {
            layers.push(GaussianRadial::new(1e-4, 1e-2, center).unwrap().into());
        }
    }
    DensityModel::from(Sum::new(layers).unwrap())
}

/// A light ray that `bounded` certifies only with more than 2²⁰ evaluations (the paired
/// spikes above at ε = 1e−9, to infinity) is more than a light ray may spend:
/// `LightPath` reports ε not met instead of spending it at every step of every pixel.
/// A light ray within the budget (the spikes alone) is answered, within ε of the
/// closed form.
#[test]
fn light_rays_stop_at_their_evaluation_budget() {
    use aerial::scatter::{LIGHT_RAY_EVALUATIONS, LightPath};
    let (point, to_light) = (DVec3::new(-60.0, 0.0, 0.0), DVec3::X);
    let ray = Ray::new(point, to_light).unwrap();
    let method = Method::Bounded { epsilon: 1e-9 };
    let model = spikes(8, 1e2, true);
    let full = model.optical_depth(&ray, f64::INFINITY, &method).unwrap();
    assert!(
        full.evaluations > LIGHT_RAY_EVALUATIONS,
        "{}",
        full.evaluations
    );
    let light = LightPath::new(&model, DVec3::ONE, &method).unwrap();
    assert!(matches!(
        light.transmittance(point, to_light),
        Err(DepthError::EpsilonNotMet { .. })
    ));
    let easy = spikes(8, 1e2, false);
    let light = LightPath::new(&easy, DVec3::ONE, &method).unwrap();
    let t = light.transmittance(point, to_light).unwrap();
    let exact = easy
        .optical_depth(&ray, f64::INFINITY, &Method::ClosedForm)
        .unwrap()
        .tau;
    assert!(
        (t - DVec3::splat((-exact).exp())).abs().max_element() <= 1e-9,
        "{t} {exact}"
    );
}

/// A Gaussian and a radial exponential layer of the same centre, on rays to infinity:
/// the Gaussian's tail cut used to end the whole group's piece, cutting off the
/// exponential layer's support beyond it (`bounded` 0.0073 and `reference` 0.026 for
/// τ = 0.1093). Checked against a 10⁶-step trapezoid (no pieces) and against the sum of
/// each layer alone (linearity: the exponential by `reference` in a group of its own, the
/// Gaussian by its closed form), for rays starting before, at and after the closest
/// approach (from −80 the cut is passed on both sides). A Gaussian alone on finite rays
/// (now cut as well, on both sides) against its closed form.
#[test]
fn a_gaussian_does_not_cut_off_a_wider_layer_of_the_same_centre() {
    use aerial::density::ExponentialRadial;
    let g = GaussianRadial::new(1.0, 100.0, DVec3::ZERO).unwrap();
    let e = ExponentialRadial::new(0.01, 0.1, 1.0, 50.0, DVec3::ZERO).unwrap();
    let sum = DensityModel::from(Sum::new(vec![g.into(), e.into()]).unwrap());
    let (g, e) = (DensityModel::from(g), DensityModel::from(e));
    let reference = Method::Reference { rel_tol: 1e-13 };
    for start in [-80.0, -30.0, -0.01, 0.0, 0.05, 20.0] {
        for t_end in [f64::INFINITY, 40.0] {
            let ray = Ray::new(DVec3::new(start, 0.1, 0.0), DVec3::X).unwrap();
            let alone = e.optical_depth(&ray, t_end, &reference).unwrap().tau
                + g.optical_depth(&ray, t_end, &Method::ClosedForm)
                    .unwrap()
                    .tau;
            let trapezoid = sum
                .optical_depth(&ray, t_end, &Method::Fixed { steps: 1_000_000 })
                .unwrap()
                .tau;
            assert!(
                (trapezoid / alone - 1.0).abs() < 1e-6,
                "{trapezoid} {alone}"
            );
            let precise = sum.optical_depth(&ray, t_end, &reference).unwrap().tau;
            assert!(
                (precise / alone - 1.0).abs() < 1e-12,
                "{start} {t_end}: {precise} {alone}"
            );
            for epsilon in [1.0 / 512.0, 1e-6, 1e-9] {
                let tau = sum
                    .optical_depth(&ray, t_end, &Method::Bounded { epsilon })
                    .unwrap()
                    .tau;
                assert!(
                    ((-tau).exp() - (-alone).exp()).abs() <= epsilon,
                    "{start} {t_end} {epsilon}: {tau} {alone}"
                );
            }
        }
    }
    for start in [-80.0, -1.0, -0.01, 0.05, 20.0] {
        for t_end in [0.02, 1.0, 40.0, 100.0, f64::INFINITY] {
            let ray = Ray::new(DVec3::new(start, 0.1, 0.0), DVec3::X).unwrap();
            let exact = g
                .optical_depth(&ray, t_end, &Method::ClosedForm)
                .unwrap()
                .tau;
            let precise = g.optical_depth(&ray, t_end, &reference).unwrap().tau;
            assert!(
                (precise - exact).abs() <= 1e-12 * exact,
                "{start} {t_end}: {precise} {exact}"
            );
            for epsilon in [1.0 / 512.0, 1e-9] {
                let tau = g
                    .optical_depth(&ray, t_end, &Method::Bounded { epsilon })
                    .unwrap()
                    .tau;
                assert!(
                    ((-tau).exp() - (-exact).exp()).abs() <= epsilon,
                    "{start} {t_end} {epsilon}: {tau} {exact}"
                );
            }
        }
    }
}

/// A Gaussian beside a radial exponential layer of the same centre whose support reaches
/// 10¹⁰⁰ (found in review): the Gaussian's presence used to disable the exponential's own
/// cut, and `bounded` could not certify ε (achieved 6e−3); the group is now cut at the
/// farthest reach of either. Against the sum of each layer alone (the exponential in a
/// group of its own, the Gaussian by its closed form), with a handful of evaluations.
#[test]
fn a_gaussian_does_not_disable_a_thin_layers_cut() {
    use aerial::density::ExponentialRadial;
    let g = GaussianRadial::new(1.0, 1.0, DVec3::ZERO).unwrap();
    let e = ExponentialRadial::new(1.0, 1.0, 1.0, 1e100, DVec3::ZERO).unwrap();
    let sum = DensityModel::from(Sum::new(vec![g.into(), e.into()]).unwrap());
    let (g, e) = (DensityModel::from(g), DensityModel::from(e));
    let epsilon = 1.0 / 512.0;
    for start in [-5.0, 0.3, 4.0] {
        let ray = Ray::new(DVec3::new(start, 1.5, 0.0), DVec3::X).unwrap();
        let alone = e
            .optical_depth(&ray, f64::INFINITY, &Method::Bounded { epsilon: 1e-9 })
            .unwrap()
            .tau
            + g.optical_depth(&ray, f64::INFINITY, &Method::ClosedForm)
                .unwrap()
                .tau;
        let got = sum
            .optical_depth(&ray, f64::INFINITY, &Method::Bounded { epsilon })
            .unwrap();
        assert!(
            ((-got.tau).exp() - (-alone).exp()).abs() <= epsilon + 1e-9,
            "{start}: {} {alone}",
            got.tau
        );
        assert!(got.evaluations < 100, "{}", got.evaluations);
    }
}

/// `MistFromOrigin` downward where expm1(u)/slope overflows but τ does not (found in
/// review: +∞ for τ = 3.7e302): it falls back to the closed form, and stays within 1e−12
/// of it on either side of the overflow.
#[test]
fn mist_from_origin_is_finite_where_tau_is() {
    use aerial::density::ExponentialMist;
    use aerial::depth::ClosedForm;
    let mist = ExponentialMist::new(1e-6, 1e-5).unwrap();
    let origin = DVec3::new(0.0, 0.0, 1e3);
    let ray = Ray::new(origin, -DVec3::Z).unwrap();
    let prepared = mist.from_origin(origin);
    for length in [1e7, 6.9e7, 6.99e7, 7e7] {
        let (fast, closed) = (
            prepared.optical_depth(&ray, length),
            mist.optical_depth(&ray, length),
        );
        assert!(
            closed.is_finite() && (length < 6e7 || closed > 1e295),
            "{closed}"
        );
        assert!(
            (fast - closed).abs() <= 1e-12 * closed,
            "L = {length}: {fast} {closed}"
        );
    }
}

/// Found by the `scattering` fuzz target: with 2.5e−304 m per scene unit the ozone tent's
/// spheres lay near f64::MAX in scene units; the Gauss–Legendre midpoint (from + to)/2 and
/// the half chord √(R − r_c)·√(R + r_c) overflowed, and the rule sampled the ray at t = ∞
/// (NaN transmittance). Such skies (radii beyond f64::MAX/16 in scene units) are now
/// refused at build. Below that, the tent's radius |p − c| no longer overflows at
/// |p| > 1.3e154 (the ozone was 0 everywhere there): by unit invariance the depths in
/// metres equal those in scene units times the metres per unit (ozone to 1e−12, Rayleigh
/// and Mie to 1e−12 as well), at 1e−10, 1e−200 and 1e−300 m per unit.
#[test]
fn sky_depths_are_the_same_in_metres_and_in_extreme_scene_units() {
    use aerial::scatter::PhysicalSky;
    let params = |mpu: f64| PhysicalSky {
        meters_per_unit: mpu,
        ground_radius: 1.0,
        top_radius: 4.1e4,
        ..PhysicalSky::default()
    };
    let (p, toward) = (
        DVec3::new(0.0, 0.0, 2e4),
        DVec3::new(1.0, 0.0, 0.1).normalize(),
    );
    let meters = params(1.0).build().unwrap();
    let ray = |mpu: f64| Ray::new(p / mpu, toward).unwrap();
    let ozone = meters.ozone_depth(&ray(1.0), f64::INFINITY);
    let tau = meters.optical_depth_to_space(p, toward).unwrap().unwrap();
    assert!(ozone > 1e4, "{ozone}");
    for mpu in [1e-10, 1e-200, 1e-300] {
        let sky = params(mpu).build().unwrap();
        let got = sky.ozone_depth(&ray(mpu), f64::INFINITY) * mpu;
        assert!((got / ozone - 1.0).abs() < 1e-12, "{mpu:e}: {got} {ozone}");
        let got = sky
            .optical_depth_to_space(p / mpu, toward)
            .unwrap()
            .unwrap();
        // At 10⁻³⁰⁰ m per unit the upper air's σ is subnormal (down to ~10⁻³²¹, a few
        // bits), which the certificate's rounding allowance counts: `bounded` refines
        // further there and answers within its ε, not to 10⁻¹² of the metres' answer.
        let tolerance = if mpu < 1e-250 { 1e-6 } else { 1e-12 };
        assert!(
            (got / tau - DVec3::ONE).abs().max_element() < tolerance,
            "{mpu:e}: {got} {tau}"
        );
    }
    assert!(matches!(
        params(2.5e-304).build(),
        Err(DepthError::BadParameter {
            field: "meters_per_unit",
            ..
        })
    ));
}

/// Once a light ray fails, the physical sky's march fails at once instead of asking for
/// the rest of its light rays (each may spend `LIGHT_RAY_EVALUATIONS`: the `scattering`
/// fuzz target found a camera ray taking 7.8 s so). The Rayleigh layer is the paired
/// spikes above, whose light rays along the axis `bounded` cannot certify (their rounding
/// allowance): the lights are asked for up to the first step that fails, the first of 64
/// (before: at every step).
#[test]
fn a_failed_light_ray_ends_the_physical_march() {
    use aerial::scatter::{PhysicalSky, Rayleigh};
    let sky = PhysicalSky {
        ground_radius: 1.0,
        top_radius: 200.0,
        rayleigh: Rayleigh {
            model: Some(spikes(8, 1e80, true)),
            ..Rayleigh::default()
        },
        ..PhysicalSky::default()
    }
    .build()
    .unwrap();
    // From x = −40 toward the ground at x = −1: every light ray toward −x crosses the
    // spike at x = −49.63.
    let ray = Ray::new(DVec3::new(-40.0, 0.0, 0.0), DVec3::X).unwrap();
    let mut asked = 0;
    let result = sky.march(&ray, f64::INFINITY, |_, visit| {
        asked += 1;
        visit(-DVec3::X, DVec3::ONE);
    });
    assert!(
        matches!(result, Err(DepthError::EpsilonNotMet { .. })),
        "{result:?}"
    );
    // The first light ray already fails: a spike 10⁻⁴⁰ wide seen from ~10 units, where
    // the fold's radius carries an error of ~u·|o − c| ≈ 10⁻¹⁵, is beyond what `bounded`
    // certifies (its rounding allowance; before it was, steps 1–4 resolved one spike ahead
    // each and step 5 failed on two).
    assert_eq!(asked, 1);
}

/// A step whose midpoint rounds onto one of its ends is taken as it is — and the march
/// used to stay at its start after taking it, going round 10⁷ times until it failed (a ray
/// of length 5e−324, found by the `scattering` fuzz target). Now such a march ends after
/// a sample or two, with the transmittance of so short a path: 1 (Beer's law, exactly to
/// rounding).
#[test]
fn a_step_below_rounding_moves_the_march_on() {
    use aerial::density::Homogeneous;
    use aerial::scatter::{SingleScattering, StepRule};
    let model = DensityModel::from(Homogeneous::new(0.5).unwrap());
    let shader = SingleScattering {
        step: StepRule::Adaptive {
            tolerance: 1.0 / 512.0,
            min_step: 1e-3,
            max_step: 1.0,
            clear_step: None,
        },
        ..SingleScattering::default()
    };
    let ray = Ray::new(DVec3::ZERO, DVec3::X).unwrap();
    let mut samples = 0u64;
    let result = shader
        .march(&model, &ray, 5e-324, |_| {
            samples += 1;
            DVec3::ONE
        })
        .unwrap();
    assert!(samples <= 4, "{samples}");
    assert_eq!(result.transmittance, DVec3::ONE);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    /// Beer's law as powers in lanes against the scalar powers, at any depth (0, tiny,
    /// deep, +∞, NaN) and any base with the chapter's exponents: the same up to the
    /// lanes' `exp` (≤ 3 ulp of libm's, so ≤ 4·n ulp after the n-th power), or both below
    /// 1e−290, or both NaN.
    #[test]
    fn the_powers_in_lanes_give_the_scalar_powers_on_any_depth(
        scale in (-30.0..30.0f64).prop_map(|e| 2f64.powf(e.round())),
        taus in prop::collection::vec(any_f64(), aerial::lanes::LANES),
    ) {
        let taus: [f64; aerial::lanes::LANES] = taus.try_into().unwrap();
        use aerial::scatter::CommonBase;
        let Some(powers) = CommonBase::of(aerial::scatter::Rgb::new(3.0, 7.5, 60.0) * scale) else {
            return Err(TestCaseError::fail("the chapter's ratios have a base"));
        };
        let taus = taus.map(f64::abs);
        let lanes = powers.transmittance_lanes(taus);
        for (lane, &tau) in taus.iter().enumerate() {
            let alone = powers.transmittance(tau);
            for (c, n) in powers.exponents().into_iter().enumerate() {
                let (got, want) = (lanes[c][lane], alone[c]);
                let same = got.to_bits() == want.to_bits()
                    || (got.is_nan() && want.is_nan())
                    || got.max(want) < 1e-290
                    || (got / want - 1.0).abs() <= 8.0 * f64::from(n) * f64::EPSILON;
                prop_assert!(same, "τ = {:e} channel {}: {:e} vs {:e}", tau, c, got, want);
            }
        }
    }
}

/// The physical sky's phase functions take the cosine between unit directions; a light
/// direction of another length is normalised first (it gave NaN colours: the
/// Cornette–Shanks phase of a "cosine" of 2), and a zero or NaN one is an error, not a NaN
/// colour. Against the same march with the unit direction given.
#[test]
fn the_physical_sky_takes_a_light_direction_of_any_length() {
    use aerial::scatter::PhysicalSky;
    let sky = PhysicalSky::default().build().unwrap();
    let eye = DVec3::new(0.0, 0.0, 6_360_050.0);
    let ray = Ray::new(eye, DVec3::new(0.0, 1.0, 0.2).normalize()).unwrap();
    let sun = DVec3::new(0.0, 1.0, 0.05).normalize();
    let march =
        |toward: DVec3| sky.march(&ray, f64::INFINITY, |_, visit| visit(toward, DVec3::ONE));
    let unit = march(sun).unwrap();
    assert!(unit.color.min_element() > 0.0, "{:?}", unit.color);
    for scale in [10.0, 1e-170, 1e200] {
        let scaled = march(scale * sun).unwrap();
        let relative = (scaled.color / unit.color - DVec3::ONE).abs().max_element();
        assert!(
            relative < 1e-12,
            "{scale:e}: {:?} {:?}",
            scaled.color,
            unit.color
        );
    }
    for t_end in [f64::NAN, -1.0] {
        assert!(matches!(
            sky.march(&ray, t_end, |_, visit| visit(sun, DVec3::ONE)),
            Err(DepthError::BadParameter { field: "t_end", .. })
        ));
    }
    for bad in [DVec3::ZERO, DVec3::splat(f64::NAN)] {
        assert!(
            matches!(
                march(bad),
                Err(DepthError::BadParameter {
                    field: "toward",
                    ..
                })
            ),
            "{bad}"
        );
    }
}

/// Every public integrator checks its parameters and `t_end` as `DensityModel::
/// optical_depth` does (`Method::validate`): they panicked in `clamp` (a NaN or reversed
/// step range), or returned τ < 0 for t_end < 0, τ = ∞ for 0 steps, τ = 0 for k < 0.
#[test]
fn every_integrator_refuses_what_its_method_refuses() {
    use aerial::depth::{bounded, chapter, march, reference};
    let m = DensityModel::from(ExponentialMist::new(0.5, 0.3).unwrap());
    let ray = Ray::new(DVec3::new(0.0, 0.0, 1.0), DVec3::new(0.0, 0.8, 0.6)).unwrap();
    let refused = |r: Result<aerial::depth::Estimate, DepthError>| {
        matches!(r, Err(DepthError::BadParameter { .. }))
    };
    assert!(refused(march::march(&m, &ray, 10.0, 35.0, f64::NAN, 1.0)));
    assert!(refused(march::march(&m, &ray, 10.0, 35.0, 2.0, 1.0)));
    assert!(refused(march::march(&m, &ray, 10.0, -1.0, 0.001, 1.0)));
    // Steps below the spacing of doubles where the air begins (t ≈ 2 into the shell, 4.4e−16
    // apart) make no progress: refused, naming the bound that made the step that short (it
    // answered τ = 0 as if done).
    let shell = DensityModel::from(
        aerial::density::ExponentialRadial::new(3.0, 200.0, 1.0, 1.05, DVec3::ZERO).unwrap(),
    );
    let toward = Ray::new(DVec3::new(0.0, -3.0, 1.01), DVec3::Y).unwrap();
    // A dense shell (σ = 4.5·10¹⁵ where the ray enters) asks for steps of 1/(35·σ) ≈ 6·10⁻¹⁸,
    // below min_step = 10⁻¹⁷: then min_step is the step that is too short.
    let dense = DensityModel::from(
        aerial::density::ExponentialRadial::new(1e20, 200.0, 1.0, 1.05, DVec3::ZERO).unwrap(),
    );
    for (model, min_step, max_step, field) in [
        (&shell, 1e-20, 1e-20, "max_step"),
        (&shell, 1e-20, 1e-17, "max_step"),
        (&dense, 1e-17, 1.0, "min_step"),
    ] {
        let got = march::march(model, &toward, f64::INFINITY, 35.0, min_step, max_step);
        assert!(
            matches!(got, Err(DepthError::BadParameter { field: f, .. }) if f == field),
            "{min_step} {max_step}: {got:?}"
        );
    }
    assert!(refused(march::fixed(&m, &ray, -1.0, 10)));
    assert!(refused(march::fixed(&m, &ray, 10.0, 0)));
    assert!(refused(bounded::optical_depth(&m, &ray, -1.0, 1e-3)));
    assert!(refused(bounded::optical_depth(&m, &ray, f64::NAN, 1e-3)));
    assert!(refused(bounded::optical_depth(&m, &ray, 10.0, 0.0)));
    assert!(refused(chapter::optical_depth(&m, &ray, 10.0, 0.9)));
    assert!(refused(reference::optical_depth(&m, &ray, 10.0, 0.0)));
    assert!(matches!(
        m.closed_form_optical_depth(&ray, -1.0),
        Err(DepthError::BadParameter { field: "t_end", .. })
    ));
    // The segment form: a NaN, reversed or infinite-start segment is refused (it answered
    // Ok(0), the trait's lenient value), also within a sum; an empty one is τ = 0.
    let sum = DensityModel::from(aerial::density::Sum::new(vec![m.clone(), m.clone()]).unwrap());
    for model in [&m, &sum] {
        for (t_start, t_end, field) in [
            (0.0, f64::NAN, "t_end"),
            (0.0, -5.0, "t_end"),
            (3.0, 2.0, "t_end"),
            (f64::NAN, 1.0, "t_start"),
            (f64::NEG_INFINITY, 1.0, "t_start"),
            (f64::INFINITY, f64::INFINITY, "t_start"),
        ] {
            let r = model.closed_form_optical_depth_between(&ray, t_start, t_end);
            assert!(
                matches!(r, Err(DepthError::BadParameter { field: f, .. }) if f == field),
                "[{t_start}, {t_end}]: {r:?}"
            );
        }
        assert_eq!(
            model.closed_form_optical_depth_between(&ray, 2.0, 2.0),
            Ok(0.0)
        );
    }
    // And they agree with each other where the parameters are good (the closed form as
    // the reference).
    let exact = m.closed_form_optical_depth(&ray, 10.0).unwrap();
    let fixed = march::fixed(&m, &ray, 10.0, 10_000).unwrap().tau;
    assert!((fixed / exact - 1.0).abs() < 1e-6, "{fixed} {exact}");
    let certified = bounded::optical_depth(&m, &ray, 10.0, 1e-6).unwrap().tau;
    assert!(((-certified).exp() - (-exact).exp()).abs() <= 1e-6);
}
