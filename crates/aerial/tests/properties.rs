//! Invariants of the exact optical depths, property-tested over the models' whole
//! parameter domain. Each property is a physical identity that the closed forms do not
//! use internally: additivity over a split segment, monotonicity in the segment's end,
//! invariance under reversing the segment, non-negativity.

use aerial::density::{DensityModel, ExponentialMist, GaussianRadial, Homogeneous, Sum};
use aerial::{DVec3, Ray};
use proptest::prelude::*;

/// log-uniform in [10^lo, 10^hi].
fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo..hi).prop_map(|e: f64| 10f64.powf(e))
}

fn unit_vector() -> impl Strategy<Value = DVec3> {
    (-1.0..1.0f64, 0.0..std::f64::consts::TAU).prop_map(|(z, phi)| {
        let s = (1.0 - z * z).sqrt();
        DVec3::new(s * phi.cos(), s * phi.sin(), z)
    })
}

/// A model and its length scale L (1/B for the mist, 1/√B for the Gaussian).
fn model() -> impl Strategy<Value = (DensityModel, f64)> {
    let mist = (
        log_uniform(-3.0, 3.0),
        log_uniform(-3.0, 5.0),
        unit_vector(),
        -2.0..2.0f64,
    )
        .prop_map(|(a, b, up, base)| {
            let m = ExponentialMist::with_plane(a, b, up, base / b).unwrap();
            (DensityModel::from(m), 1.0 / b)
        });
    let gauss = (
        log_uniform(-3.0, 3.0),
        log_uniform(-3.0, 5.0),
        unit_vector(),
        0.0..3.0f64,
    )
        .prop_map(|(a, b, c, r)| {
            let l = 1.0 / b.sqrt();
            let m = GaussianRadial::new(a, b, c * r * l).unwrap();
            (DensityModel::from(m), l)
        });
    let homogeneous = log_uniform(-3.0, 3.0)
        .prop_map(|a| (DensityModel::from(Homogeneous::new(a).unwrap()), 1.0));
    let single = prop_oneof![mist, gauss, homogeneous];
    prop_oneof![
        3 => single.clone(),
        1 => (single.clone(), single).prop_map(|((m1, l1), (m2, l2))| {
            (DensityModel::from(Sum::new(vec![m1, m2]).unwrap()), l1.min(l2))
        }),
    ]
}

/// A model, a ray starting within a few length scales of its features, and the scale.
fn case() -> impl Strategy<Value = (DensityModel, Ray, f64)> {
    (model(), unit_vector(), unit_vector(), 0.0..4.0f64).prop_map(|((m, l), o, d, r)| {
        let ray = Ray::new(o * r * l, d).unwrap();
        (m, ray, l)
    })
}

fn tau(m: &DensityModel, ray: &Ray, t0: f64, t1: f64) -> f64 {
    m.closed_form_optical_depth_between(ray, t0, t1).unwrap()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    a == b || (a - b).abs() <= rel * a.abs().max(b.abs()) || a.max(b) < 1e-290
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4000))]

    #[test]
    fn tau_is_non_negative_and_never_nan((m, ray, l) in case(), s in log_uniform(-13.0, 7.0)) {
        let t = tau(&m, &ray, 0.0, s * l);
        prop_assert!(t >= 0.0, "τ = {t}");
        let t = tau(&m, &ray, 0.0, f64::INFINITY);
        prop_assert!(t >= 0.0, "unbounded τ = {t}");
    }

    #[test]
    fn tau_is_additive_over_a_split_segment(
        (m, ray, l) in case(), s in log_uniform(-6.0, 4.0), f in 0.01..0.99f64,
    ) {
        let (b, a) = (s * l, f * s * l);
        let whole = tau(&m, &ray, 0.0, b);
        let parts = tau(&m, &ray, 0.0, a) + tau(&m, &ray, a, b);
        prop_assert!(close(whole, parts, 1e-13), "whole {whole} vs parts {parts}");
        let unbounded = tau(&m, &ray, 0.0, f64::INFINITY);
        let split = whole + tau(&m, &ray, b, f64::INFINITY);
        prop_assert!(close(unbounded, split, 1e-13) || unbounded == f64::INFINITY,
            "unbounded {unbounded} vs split {split}");
    }

    #[test]
    fn tau_is_monotone_in_t_end((m, ray, l) in case(), s in log_uniform(-12.0, 6.0), g in 1.0..2.0f64) {
        let shorter = tau(&m, &ray, 0.0, s * l);
        let longer = tau(&m, &ray, 0.0, g * s * l);
        // Exact τ is non-decreasing; allow the few-ulp rounding of two separate evaluations.
        prop_assert!(longer >= shorter * (1.0 - 1e-14), "{shorter} > {longer}");
        prop_assert!(tau(&m, &ray, 0.0, f64::INFINITY) >= longer * (1.0 - 1e-14));
    }

    #[test]
    fn reversing_a_segment_leaves_tau_unchanged((m, ray, l) in case(), s in log_uniform(-6.0, 3.0)) {
        let len = s * l;
        let forward = tau(&m, &ray, 0.0, len);
        let backward = tau(&m, &ray.reversed_at(len), 0.0, len);
        // The reversed ray's origin is the rounded end point, a different ray by up to an
        // ulp of |end| ≈ κ·L (κ = (len + 8L)/L here): the exact τ changes by a relative
        // ~B·δh = κ·ε for the mist and ~2·(r_c/L)·κ·ε ≤ 54·κ·ε for a non-underflowing
        // Gaussian. That is the problem's conditioning, not the integrator's error.
        let kappa = (len + 8.0 * l) / l;
        let tolerance = 1e-13 + 64.0 * f64::EPSILON * kappa;
        prop_assert!(close(forward, backward, tolerance), "{forward} vs {backward}");
    }
}
