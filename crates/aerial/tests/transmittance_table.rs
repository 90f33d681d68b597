//! The transmittance table against references it is not built from:
//! - the physical sky's table at random (r, μ) against the `reference` integrator
//!   (adaptive Gauss–Legendre, rel_tol 1e−12; the table's nodes come from `bounded`) and
//!   the ozone tent's Gauss–Legendre pieces, at several ε;
//! - the chapter planet's single-scattering table (k = (1, 2.25, 21)) against `reference`;
//! - the Chapman identity: for σ = A·e^(−(r − R)/H), τ along the horizontal from radius r
//!   to infinity is A·e^(−(r−R)/H)·H·x·eˣ·K₁(x), x = r/H, with x·eˣ·K₁(x) from Hankel's
//!   asymptotic series (independent of every integrator; x ≥ 200 here, where the series
//!   is exact to rounding).
//!
//! - the exact path's `LightPath` (bounded on the model scaled by the smallest ratio)
//!   against `reference` in every channel, ratios from 0.1 to 21.
//!
//! Run with `--nocapture` to see each table's resolution and measured errors.

mod common;

use aerial::density::{DensityModel, ExponentialRadial};
use aerial::depth::Method;
use aerial::scatter::{LightPath, PhysicalSky, Rgb, TransmittanceTable};
use aerial::{DVec3, Ray};
use common::planetary::SplitMix;

const REFERENCE: Method = Method::Reference { rel_tol: 1e-12 };

/// A random (r, μ) ray of the shell [ground, top] about the origin that does not meet the
/// ground: r uniform in altitude (every fourth within 1% of the ground), μ uniform in
/// [μ_h, 1] (every fourth within 0.01 of the horizon μ_h), in a random azimuth.
fn random_ray(rng: &mut SplitMix, ground: f64, top: f64, n: usize) -> (DVec3, DVec3) {
    let span = top - ground;
    let r = if n.is_multiple_of(4) {
        ground + rng.range(0.0, 0.01) * span
    } else {
        ground + rng.range(0.0, 1.0) * span
    };
    let mu_h = -((r - ground) * (r + ground)).sqrt() / r;
    let mu = if n % 4 == 1 {
        mu_h + rng.range(1e-9, 0.01)
    } else {
        rng.range(mu_h, 1.0)
    };
    let up = rng.unit();
    let side = up.any_orthonormal_vector();
    let dir = mu * up + ((1.0 - mu) * (1.0 + mu)).max(0.0).sqrt() * side;
    (r * up, dir.normalize())
}

#[test]
fn physical_sky_table_is_within_epsilon_of_the_reference_integrator() {
    for epsilon in [1.0 / 64.0, 1.0 / 512.0, 4e-4] {
        let params = PhysicalSky {
            meters_per_unit: 1000.0,
            epsilon,
            ..PhysicalSky::default()
        };
        let sky = params.build().unwrap().with_transmittance_table().unwrap();
        let table = sky.transmittance_table().unwrap();
        let (ground, top) = (6360.0, 6420.0);
        let mut rng = SplitMix(0x7ab1e + epsilon.to_bits());
        let mut worst: f64 = 0.0;
        for n in 0..1000 {
            let (p, w) = random_ray(&mut rng, ground, top, n);
            let want = sky.optical_depth_by(p, w, &REFERENCE).unwrap();
            // With the table: its Rayleigh + Mie, the ozone integrated per lookup.
            let got = sky.transmittance_to_space(p, w).unwrap();
            let Some(want) = want else {
                // A ray this close to the horizon may round either way.
                continue;
            };
            let dt = (got - (-want).exp()).abs().max_element();
            worst = worst.max(dt);
            assert!(
                dt <= epsilon,
                "ε = {epsilon}: r = {}, ΔT = {dt}",
                p.length()
            );
        }
        println!(
            "physical sky ε = {epsilon:e}: {:?} nodes, build-measured {:.2e}, vs reference {worst:.2e} over 1000 random (r, μ), {} node evaluations",
            table.resolution(),
            table.measured_error(),
            table.evaluations()
        );
    }
}

#[test]
fn the_table_and_the_exact_path_agree_on_what_the_ground_blocks() {
    let sky = PhysicalSky::default()
        .build()
        .unwrap()
        .with_transmittance_table()
        .unwrap();
    let table = sky.transmittance_table().unwrap();
    let mut rng = SplitMix(7);
    let (ground, top) = (6_360_000.0, 6_420_000.0);
    let mut blocked = 0;
    for _ in 0..2000 {
        let r = ground + rng.range(0.0, 1.0) * (top - ground);
        let p = r * rng.unit();
        let w = rng.unit();
        let exact = sky.optical_depth_to_space(p, w).unwrap();
        assert_eq!(exact.is_none(), table.optical_depth(p, w).is_none());
        blocked += usize::from(exact.is_none());
    }
    assert!(blocked > 500, "{blocked}");
}

#[test]
fn single_scattering_table_of_the_chapter_planet_is_within_epsilon_of_reference() {
    let model: DensityModel = ExponentialRadial::new(3.0, 200.0, 1.0, 1.05, DVec3::ZERO)
        .unwrap()
        .into();
    let k = Rgb::new(1.0, 2.25, 21.0);
    for epsilon in [1.0 / 64.0, 1.0 / 512.0, 4e-4] {
        let table = TransmittanceTable::for_model(&model, k, epsilon).unwrap();
        let mut rng = SplitMix(0x5ca7 + epsilon.to_bits());
        let mut worst: f64 = 0.0;
        for n in 0..1000 {
            let (p, w) = random_ray(&mut rng, 1.0, 1.05, n);
            let Some(got) = table.optical_depth(p, w) else {
                continue;
            };
            let ray = Ray::new(p, w).unwrap();
            let tau = model
                .optical_depth(&ray, f64::INFINITY, &REFERENCE)
                .unwrap()
                .tau;
            let dt = ((-got).exp() - (-k * tau).exp()).abs().max_element();
            worst = worst.max(dt);
            assert!(dt <= epsilon, "ε = {epsilon}: ΔT = {dt}");
        }
        println!(
            "chapter planet ε = {epsilon:e}: {:?} nodes, build-measured {:.2e}, vs reference {worst:.2e}, {} node evaluations",
            table.resolution(),
            table.measured_error(),
            table.evaluations()
        );
    }
}

/// x·eˣ·K₁(x) by Hankel's asymptotic series Σ a_k(1)/xᵏ·√(πx/2),
/// a_k(ν) = Π_{j=1..k} (4ν² − (2j − 1)²) / (k!·8ᵏ); for x ≥ 200 the terms fall below
/// 10⁻¹⁷ of the sum by k = 6 (the least term is near k = 2x).
fn x_ex_k1(x: f64) -> f64 {
    let (mut term, mut sum) = (1.0, 1.0);
    for k in 1..12 {
        let j = f64::from(2 * k - 1);
        term *= (4.0 - j * j) / (f64::from(k) * 8.0 * x);
        sum += term;
    }
    (std::f64::consts::PI * x / 2.0).sqrt() * sum
}

#[test]
fn horizontal_depths_from_the_table_match_the_chapman_identity() {
    // (R, H) of Earth in km and of the chapter's planet; the top at R + 30 H, where the
    // cut changes the horizontal τ from 8 H by less than e^(−22) relative.
    for (radius, h) in [(6360.0, 8.0), (1.0, 0.005)] {
        // τ ≈ 1 along the ground's horizontal, so that the transmittance is sensitive.
        let density = 1.0 / (h * x_ex_k1(radius / h));
        let model: DensityModel =
            ExponentialRadial::new(density, 1.0 / h, radius, radius + 30.0 * h, DVec3::ZERO)
                .unwrap()
                .into();
        for epsilon in [1.0 / 64.0, 1.0 / 512.0] {
            let table = TransmittanceTable::for_model(&model, Rgb::ONE, epsilon).unwrap();
            let mut rng = SplitMix(99);
            for _ in 0..500 {
                // Altitudes up to 8 H, where τ is still ≈ 3·10⁻⁴.
                let r = radius + h * 8.0 * rng.next_f64().powi(2);
                let up = rng.unit();
                let w = up.any_orthonormal_vector();
                let exact = density * (-(r - radius) / h).exp() * h * x_ex_k1(r / h);
                let got = table.optical_depth(r * up, w).unwrap().x;
                let dt = ((-got).exp() - (-exact).exp()).abs();
                assert!(dt <= epsilon, "R = {radius}, ε = {epsilon}: ΔT = {dt}");
            }
        }
    }
}

#[test]
fn the_exact_light_path_is_within_epsilon_in_every_channel() {
    let model: DensityModel = ExponentialRadial::new(3.0, 200.0, 1.0, 1.05, DVec3::ZERO)
        .unwrap()
        .into();
    // A red ratio below 1 and a blue one of 21: e^(−τ) alone certifies neither.
    let k = Rgb::new(0.1, 2.25, 21.0);
    for epsilon in [1.0 / 64.0, 1.0 / 512.0, 1e-5] {
        let path = LightPath::new(&model, k, &Method::Bounded { epsilon }).unwrap();
        let mut rng = SplitMix(0x11947 + epsilon.to_bits());
        let (mut worst, mut worst_plain): (f64, f64) = (0.0, 0.0);
        for n in 0..2000 {
            let (p, w) = random_ray(&mut rng, 1.0, 1.05, n);
            let ray = Ray::new(p, w).unwrap();
            let tau = model
                .optical_depth(&ray, f64::INFINITY, &REFERENCE)
                .unwrap()
                .tau;
            let got = path.transmittance(p, w).unwrap();
            let dt = (got - (-k * tau).exp()).abs().max_element();
            worst = worst.max(dt);
            // For the record: bounded at ε on the unscaled model, as before the fix.
            let plain = model
                .optical_depth(&ray, f64::INFINITY, &Method::Bounded { epsilon })
                .unwrap()
                .tau;
            let plain_dt = ((-k * plain).exp() - (-k * tau).exp()).abs().max_element();
            worst_plain = worst_plain.max(plain_dt);
            assert!(dt <= epsilon, "ε = {epsilon}: ΔT = {dt}");
        }
        println!(
            "light path ε = {epsilon:e}: worst |ΔT| {worst:.2e} (bounded at ε on e^(−τ) alone: {worst_plain:.2e})"
        );
    }
}

/// The table's contract asks its nodes to be within ε/16; `bounded` certifies a channel
/// to no better than 10⁻⁹ per unit of the extinction's spread (largest over smallest
/// ratio, its least ε′ = 10⁻⁹ shared out by the spread). An ε below what the nodes can
/// meet is refused at once, naming `epsilon`, rather than built on nodes looser than the
/// contract; just above it the build proceeds (to its own cap).
#[test]
fn a_table_finer_than_its_nodes_can_be_certified_is_refused() {
    let model: DensityModel = ExponentialRadial::new(3.0, 200.0, 1.0, 1.05, DVec3::ZERO)
        .unwrap()
        .into();
    // The chapter's ratios: spread 21, so the least ε is 16·2·21·10⁻⁹ = 6.72·10⁻⁷.
    let k = Rgb::new(1.0, 2.25, 21.0);
    let refused = |result: Result<TransmittanceTable, aerial::depth::DepthError>| {
        matches!(
            result,
            Err(aerial::depth::DepthError::BadParameter {
                field: "epsilon",
                ..
            })
        )
    };
    assert!(refused(TransmittanceTable::for_model(&model, k, 6.7e-7)));
    assert!(refused(TransmittanceTable::for_model(
        &model,
        Rgb::ONE,
        1.5e-8
    )));
    // Above the floor the parameter check passes (the build may still find the grid cap).
    assert!(!refused(TransmittanceTable::for_model(&model, k, 6.8e-7)));
    // No extinction needs nothing certified: any ε in range builds (τ = 0 everywhere).
    assert!(TransmittanceTable::for_model(&model, Rgb::ZERO, 1e-9).is_ok());
    // Channels so far apart that no ε could serve name the extinction, not ε.
    assert!(matches!(
        TransmittanceTable::for_model(&model, Rgb::new(1.0, 1.0, 2e7), 0.5),
        Err(aerial::depth::DepthError::BadParameter {
            field: "extinction",
            ..
        })
    ));
    // The physical sky: Rayleigh's spread 33.1/5.802 = 5.70, least ε 64·5.70·10⁻⁹.
    let sky = |epsilon| {
        PhysicalSky {
            meters_per_unit: 1000.0,
            epsilon,
            ..PhysicalSky::default()
        }
        .build()
        .unwrap()
        .with_transmittance_table()
        .map(|_| ())
    };
    assert!(matches!(
        sky(3.6e-7),
        Err(aerial::depth::DepthError::BadParameter {
            field: "epsilon",
            ..
        })
    ));
    assert!(matches!(
        sky(3.7e-7),
        Err(aerial::depth::DepthError::TableTooFine { .. })
    ));
}

/// A node whose τ is NaN in one channel only is refused, naming that channel's value: the
/// check took the channels' `min_element`, which skips a NaN, and built on it.
#[test]
fn a_node_nan_in_one_channel_is_refused() {
    for bad in [
        Rgb::new(0.1, f64::NAN, 0.2),
        Rgb::new(f64::NAN, 0.1, 0.2),
        Rgb::new(0.1, 0.2, -1.0),
    ] {
        let built = TransmittanceTable::build(DVec3::ZERO, 1.0, 1.05, 1e-3, |_, _| Ok(bad));
        match built {
            Err(aerial::depth::DepthError::BadParameter {
                field: "tau",
                value,
                ..
            }) => assert!(value.is_nan() || value == -1.0, "{value}"),
            other => panic!("{bad}: {other:?}"),
        }
    }
}

/// `values()` holds the nodes as documented: a lookup written here from the module's
/// parametrisation (x_r = ρ/H, x_μ = (d − d_min)/(d_max − d_min)) and the documented layout
/// (node (i, j) at `values()[i·n_μ + j]`), bilinear in (x_r, x_μ), gives what
/// `optical_depth` gives, as a caller uploading the table would need.
#[test]
fn the_exported_nodes_interpolate_as_the_table_does() {
    let model: DensityModel = ExponentialRadial::new(3.0, 200.0, 1.0, 1.05, DVec3::ZERO)
        .unwrap()
        .into();
    let table =
        TransmittanceTable::for_model(&model, Rgb::new(1.0, 2.25, 21.0), 1.0 / 64.0).unwrap();
    let (center, ground, top) = table.shell();
    assert_eq!((center, ground, top), (DVec3::ZERO, 1.0, 1.05));
    let (n_r, n_mu) = table.resolution();
    let values = table.values();
    assert_eq!(values.len(), n_r * n_mu);
    let lookup = |p: DVec3, w: DVec3| {
        let r = p.length();
        let mu = p.dot(w) / r;
        let h = (top * top - ground * ground).sqrt();
        let rho = (r * r - ground * ground).max(0.0).sqrt();
        let d = (r * r * (mu * mu - 1.0) + top * top).max(0.0).sqrt() - r * mu;
        let (d_min, d_max) = (top - r, rho + h);
        let u = (rho / h).clamp(0.0, 1.0) * (n_r - 1) as f64;
        let v = ((d - d_min) / (d_max - d_min)).clamp(0.0, 1.0) * (n_mu - 1) as f64;
        let (i, j) = ((u as usize).min(n_r - 2), (v as usize).min(n_mu - 2));
        let (fu, fv) = (u - i as f64, v - j as f64);
        let at = |i: usize, j: usize| values[i * n_mu + j];
        let lower = at(i, j) * (1.0 - fv) + at(i, j + 1) * fv;
        let upper = at(i + 1, j) * (1.0 - fv) + at(i + 1, j + 1) * fv;
        lower * (1.0 - fu) + upper * fu
    };
    let mut rng = SplitMix(11);
    for n in 0..2000 {
        let (p, w) = random_ray(&mut rng, ground, top, n);
        let got = table
            .optical_depth(p, w)
            .expect("the ray misses the ground");
        let mine = lookup(p, w);
        let scale = got.abs().max_element().max(1e-300);
        assert!(
            (got - mine).abs().max_element() <= 1e-9 * scale,
            "{p} {w}: table {got}, from values() {mine}"
        );
    }
}
