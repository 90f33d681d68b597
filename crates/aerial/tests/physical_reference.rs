//! The physical sky's optical depths through the standard atmosphere (preset earth)
//! against committed mpmath columns (tests/data/physical_reference.jsonl, written by
//! tools/reference/physical_reference.py: two independent 40-digit quadratures agreeing to
//! ≥ 28 digits): vertical, horizontal, slanted and downward rays from the ground and from
//! 1 to 59.9 km, and rays in a rotated frame. Channel c's optical depth is
//! τ_c = β_R,c·N_R + κ_M·N_M + κ_O,c·N_O with the preset's coefficients (m⁻¹) and the
//! columns N (m). Checked for the `reference` integrator (relative), `bounded` at several ε
//! and the transmittance table (|ΔT_c| ≤ ε in every channel). Run with `--nocapture` for
//! the worst errors.

mod common;

use aerial::DVec3;
use aerial::depth::Method;
use aerial::scatter::{PhysicalSky, Rgb, Sky};
use common::reference_data::{PhysicalCase, physical_cases};

const DATA: &str = include_str!("data/physical_reference.jsonl");

fn parse(s: &str) -> f64 {
    s.parse().expect("decimal column")
}

/// τ_c of a line from its columns and the preset's coefficients.
fn expected(params: &PhysicalSky, case: &PhysicalCase) -> Rgb {
    let (n_r, n_m, n_o) = (parse(&case.rayleigh), parse(&case.mie), parse(&case.ozone));
    (params.rayleigh.scattering + params.rayleigh.absorption) * n_r
        + (params.mie.scattering + params.mie.absorption) * n_m
        + params.ozone.absorption * n_o
}

fn sky(params: &PhysicalSky) -> Sky {
    params.build().unwrap()
}

/// The library's τ_c by `method`, the scene in units of `meters_per_unit` metres.
fn library(sky: &Sky, case: &PhysicalCase, meters_per_unit: f64, method: &Method) -> Rgb {
    let origin = DVec3::from(case.origin) / meters_per_unit;
    sky.optical_depth_by(origin, DVec3::from(case.direction), method)
        .unwrap()
        .unwrap_or_else(|| panic!("{}: the library says the ground blocks it", case.name))
}

#[test]
fn reference_integrator_matches_the_mpmath_columns() {
    let params = PhysicalSky::default();
    let sky = sky(&params);
    let method = Method::Reference { rel_tol: 1e-12 };
    let mut worst: f64 = 0.0;
    for case in physical_cases(DATA) {
        let want = expected(&params, &case);
        let got = library(&sky, &case, 1.0, &method);
        let rel = ((got - want).abs() / want).max_element();
        worst = worst.max(rel);
        // rel_tol 1e-12 on each species; the rays' conditioning (Mie near the horizon
        // moves by ~5000× a relative change of the origin) leaves ~1e-12 more.
        assert!(rel < 1e-11, "{}: {got} vs {want}", case.name);
    }
    println!(
        "reference: worst relative error {worst:.2e} over {} rays",
        DATA.lines().count()
    );
}

#[test]
fn bounded_is_within_epsilon_in_every_channel() {
    for epsilon in [1.0 / 64.0, 1.0 / 512.0, 1e-4, 1e-6, 1e-7] {
        let params = PhysicalSky {
            epsilon,
            ..PhysicalSky::default()
        };
        let sky = sky(&params);
        let method = Method::Bounded { epsilon };
        let mut worst: f64 = 0.0;
        for case in physical_cases(DATA) {
            let want = expected(&params, &case);
            let got = library(&sky, &case, 1.0, &method);
            let dt = ((-got).exp() - (-want).exp()).abs().max_element();
            worst = worst.max(dt);
            assert!(dt <= epsilon, "ε = {epsilon}, {}: ΔT = {dt:e}", case.name);
        }
        println!("bounded ε = {epsilon:e}: worst |ΔT| {worst:.2e}");
    }
}

#[test]
fn the_transmittance_table_is_within_epsilon_in_every_channel() {
    for epsilon in [1.0 / 64.0, 1.0 / 512.0] {
        let params = PhysicalSky {
            epsilon,
            ..PhysicalSky::default()
        };
        let sky = sky(&params).with_transmittance_table().unwrap();
        let mut worst: f64 = 0.0;
        for case in physical_cases(DATA) {
            let want = (-expected(&params, &case)).exp();
            let got = sky
                .transmittance_to_space(DVec3::from(case.origin), DVec3::from(case.direction))
                .unwrap();
            let dt = (got - want).abs().max_element();
            worst = worst.max(dt);
            assert!(dt <= epsilon, "ε = {epsilon}, {}: ΔT = {dt:e}", case.name);
        }
        println!("table ε = {epsilon:e}: worst |ΔT| {worst:.2e}");
    }
}

#[test]
fn a_scene_in_kilometres_gives_the_same_depths() {
    let params = PhysicalSky {
        meters_per_unit: 1000.0,
        ..PhysicalSky::default()
    };
    let sky = sky(&params);
    let method = Method::Reference { rel_tol: 1e-12 };
    for case in physical_cases(DATA) {
        let want = expected(&params, &case);
        let got = library(&sky, &case, 1000.0, &method);
        let rel = ((got - want).abs() / want).max_element();
        assert!(rel < 1e-11, "{}: {got} vs {want}", case.name);
    }
}
