//! σ = A·e^(−X) where e^(−X) alone over- or underflows in f64 while the product is an
//! ordinary number (a tiny A far below a mist's base, a huge A far above it or far from a
//! Gaussian): densities, closed forms (scalar, prepared for an origin, in lanes) and the
//! bounded method against mpmath (`tests/data/extreme_scales_reference.jsonl`, written by
//! `tools/reference/extreme_scales_reference.py`: the reproducers of the numerical check's
//! finding 2 and a sweep of A from 5e−324 to 1.7e308). Before `special::mul_exp` these gave
//! ∞ or 0 (the bounded method a missed certificate, by up to 0.55 in T).

use aerial::density::{Density, DensityModel, RadialProfile, Rule};
use aerial::depth::{ClosedForm, Method};
use aerial::lanes::LANES;
use aerial::{DVec3, Ray};
use serde::Deserialize;

const U: f64 = f64::EPSILON / 2.0;

#[derive(Deserialize)]
struct Line {
    name: String,
    check: String,
    model: DensityModel,
    point: Option<[f64; 3]>,
    origin: Option<[f64; 3]>,
    direction: Option<[f64; 3]>,
    t_end: Option<f64>,
    sigma: Option<String>,
    tau: Option<String>,
    kappa: Option<f64>,
}

fn lines() -> Vec<Line> {
    include_str!("data/extreme_scales_reference.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).expect("reference line parses"))
        .collect()
}

/// The closed forms' contract: 1e−12 where κ·u ≤ 3e−13, else ~κ·u (here 4·κ·u).
fn tolerance(kappa: f64) -> f64 {
    if kappa * U <= 3e-13 {
        1e-12
    } else {
        4.0 * kappa * U
    }
}

/// `got` against the exact `want` (parsed: beyond the range it is 0 or ∞) within `rel`.
fn close(got: f64, want: f64, rel: f64) -> bool {
    if want == f64::INFINITY {
        return got == f64::INFINITY;
    }
    if want < f64::MIN_POSITIVE {
        // A true underflow: 0 or a subnormal near the true one.
        return (got - want).abs() <= rel * want + 4.0 * f64::from_bits(1);
    }
    ((got - want) / want).abs() <= rel
}

#[test]
fn densities_are_their_products_where_the_exponential_alone_leaves_the_range() {
    let mut worst: f64 = 0.0;
    let mut n = 0;
    for line in lines().iter().filter(|l| l.check == "density") {
        let want: f64 = line.sigma.as_deref().unwrap().parse().unwrap();
        let point = DVec3::from(line.point.unwrap());
        let got = line.model.density(point);
        let kappa = line.kappa.expect("κ for every density");
        // The exponent is a rounded −B·h: ~κ·u, κ ≈ 2|X| here.
        let rel = (kappa + 8.0) * U;
        assert!(
            close(got, want, rel),
            "{}: σ = {got:e}, mpmath {want:e} (κ = {kappa:.0})",
            line.name
        );
        if want >= f64::MIN_POSITIVE && want.is_finite() {
            worst = worst.max(((got - want) / want).abs() / (kappa * U));
        }
        n += 1;
    }
    assert!(n > 120, "{n} densities");
    eprintln!("densities: {n}, worst error {worst:.3} κ·u");
}

#[test]
fn closed_forms_are_within_the_contract_at_extreme_scales() {
    let mut n = 0;
    let mut worst: f64 = 0.0;
    for line in lines().iter().filter(|l| l.check == "closed_form") {
        let want: f64 = line.tau.as_deref().unwrap().parse().unwrap();
        let origin = DVec3::from(line.origin.unwrap());
        let ray = Ray::new(origin, DVec3::from(line.direction.unwrap())).unwrap();
        let t_end = line.t_end.unwrap_or(f64::INFINITY);
        let kappa = line.kappa.unwrap_or(0.0);
        let rel = tolerance(kappa);
        let got = line.model.closed_form_optical_depth(&ray, t_end).unwrap();
        assert!(
            close(got, want, rel),
            "{}: τ = {got:e}, mpmath {want:e} (κ = {kappa:.0})",
            line.name
        );
        if want >= f64::MIN_POSITIVE && want.is_finite() {
            worst = worst.max(((got - want) / want).abs());
        }
        n += 1;
        let directions = [0, 1, 2].map(|axis| [ray.direction()[axis]; LANES]);
        match &line.model {
            DensityModel::ExponentialMist(mist) => {
                // Prepared for the origin, ray by ray and in lanes.
                let prepared = mist.from_origin(origin);
                let one = prepared.optical_depth(&ray, t_end);
                assert!(close(one, want, rel), "{}: from origin {one:e}", line.name);
                if let Some(lanes) = prepared.optical_depth_lanes(&directions, &[t_end; LANES]) {
                    assert!(
                        close(lanes[0], want, rel),
                        "{}: lanes {:e}",
                        line.name,
                        lanes[0]
                    );
                }
            }
            DensityModel::GaussianRadial(g) => {
                let (tau, left) =
                    g.optical_depth_lanes(origin, &directions, &[t_end; LANES], &[true; LANES]);
                if !left[0] {
                    assert!(
                        close(tau[0], want, rel),
                        "{}: lanes {:e}",
                        line.name,
                        tau[0]
                    );
                }
                assert_eq!(g.optical_depth(&ray, t_end).to_bits(), got.to_bits());
            }
            _ => {}
        }
    }
    assert!(n > 100, "{n} closed forms");
    eprintln!("closed forms: {n}, worst relative error {worst:.3e}");
}

#[test]
fn the_bounded_method_certifies_at_extreme_scales() {
    let (mut n, mut refused) = (0, 0);
    for line in lines().iter().filter(|l| l.check == "bounded") {
        let want: f64 = line.tau.as_deref().unwrap().parse().unwrap();
        let ray = Ray::new(
            DVec3::from(line.origin.unwrap()),
            DVec3::from(line.direction.unwrap()),
        )
        .unwrap();
        let t_end = line.t_end.unwrap_or(f64::INFINITY);
        for epsilon in [1.0 / 512.0, 1e-9] {
            let e = match line
                .model
                .optical_depth(&ray, t_end, &Method::Bounded { epsilon })
            {
                Ok(e) => e,
                // `bounded` refuses where its own rounding allowance may exceed ε (a
                // horizontal mist ray 10⁴⁷ long, Gaussians 10¹⁶⁰ from the origin with
                // B = 10⁻³⁰⁰: exponent scales B·|x| far beyond 10⁸): an error, not a
                // certificate it cannot back, is within its contract there. Refusing
                // anything else is a failure.
                Err(err) => {
                    assert!(
                        line.name.contains("huge") || line.name.contains("B1e-300"),
                        "{} at ε = {epsilon:e}: {err}",
                        line.name
                    );
                    refused += 1;
                    continue;
                }
            };
            let error = ((-e.tau).exp() - (-want).exp()).abs();
            assert!(
                error <= epsilon,
                "{} at ε = {epsilon:e}: τ = {:e}, mpmath {want:e}, |ΔT| = {error:e}",
                line.name,
                e.tau
            );
            n += 1;
        }
    }
    assert!(n >= 14 && refused <= 10, "{n} bounded, {refused} refused");
}

/// The report's profile (radii [0, 1e−300], τ = 0.5 where `bounded` gave 0: r² underflowed,
/// so its support looked empty) is refused when built, naming the radius.
#[test]
fn a_profile_whose_squared_radii_underflow_is_refused() {
    let json = r#"{"kind":"radial_profile","radii":[0,1e-300],"densities":[1e300,0]}"#;
    let err = serde_json::from_str::<DensityModel>(json)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("radii[1]") && err.contains("underflow"),
        "{err}"
    );
    let e = RadialProfile::new(DVec3::ZERO, vec![0.0, 1e-300], vec![1e300, 0.0]).unwrap_err();
    assert!(matches!(e.rule, Rule::SquareUnderflows { .. }));
    // The smallest radius accepted, 2⁻⁵¹¹, integrates: τ through the centre of a profile
    // 1 − r/r₁ scaled by 1/r₁ over [−r₁, r₁] is ∫(1 − |s|/r₁)/r₁ ds = 1 (the ray tilted
    // as in the report: the centre is on it).
    let r1 = 2f64.powi(-511);
    let model: DensityModel = RadialProfile::new(DVec3::ZERO, vec![0.0, r1], vec![1.0 / r1, 0.0])
        .unwrap()
        .into();
    let ray = Ray::new(
        DVec3::new(-2.0 * r1, 0.0, -0.2 * r1),
        DVec3::new(1.0, 0.0, 0.1),
    )
    .unwrap();
    // (By `reference`: `bounded` refuses here, its absolute rounding allowance for
    // squares near the normal range's edge being beyond any ε.)
    let e = model
        .optical_depth(&ray, 5.0, &Method::Reference { rel_tol: 1e-12 })
        .unwrap();
    assert!((e.tau - 1.0).abs() <= 1e-10, "τ = {}", e.tau);
}

/// Where the factors are in range the products are the old ones to the bit: the mist's
/// closed form is A·e^(−B·h_low)·L·φ(u) as written, for random ordinary rays.
#[test]
fn in_range_the_mist_is_the_product_as_written() {
    let mist = aerial::density::ExponentialMist::new(0.02, 0.5).unwrap();
    let mut state = 3u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..20_000 {
        let o = DVec3::new(next() * 50.0, next() * 50.0, next() * 30.0);
        let ray = Ray::new(o, DVec3::new(next(), next(), next())).unwrap();
        let t = (next() + 1.0) * 100.0;
        let got = mist.optical_depth(&ray, t);
        // The old expression.
        let z_d = ray.direction().z;
        let (h0, h1) = (o.z, z_d.mul_add(t, o.z));
        let slope = 0.5 * z_d.abs();
        let u = slope * t;
        let phi = if u == 0.0 {
            t
        } else if u <= 1.0 {
            t * (-(-u).exp_m1() / u)
        } else {
            -(-u).exp_m1() / slope
        };
        let old = 0.02 * (-0.5 * h0.min(h1)).exp() * phi;
        assert_eq!(got.to_bits(), old.to_bits(), "{ray:?} to {t}");
        let p = ray.at(t);
        assert_eq!(
            mist.density(p).to_bits(),
            (0.02 * (-0.5 * p.z).exp()).to_bits()
        );
    }
}
