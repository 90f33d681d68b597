//! The physical sky's radiance, [`Sky::march`] along whole view rays, against an
//! independent single-scattering integrator (tests/data/physical_sky_reference.jsonl,
//! written by tools/reference/physical_sky_reference.py from the physics: phase functions,
//! μ = view·sun, the ozone tent, the planet's shadow, units W·m⁻²·sr⁻¹·nm⁻¹; composite
//! Gauss–Legendre on both rays, two resolutions agreeing to ≤ 7·10⁻¹¹). Seventeen views:
//! from the ground (zenith, horizon, near and away from the sun, sun at 2° to 60°), in
//! twilight, from 10 km, and from space at 100 and 1000 km (nadir, limbs, down to the
//! ground); exposure 1, one sun of colour 1, the preset earth.
//!
//! The light's path is `bounded` at ε = 10⁻⁶, whose error moves the radiance by
//! ≈ 0.14·ε relative (measured: 1.4·10⁻⁶ at ε = 10⁻⁵, 1.4·10⁻⁷ at 10⁻⁶); smaller ε costs
//! more than the view ray's steps (≈ 0.25 ms a step at 10⁻⁷). The view ray's
//! equal midpoint steps converge at second order where the integrand is smooth, so the
//! lit views are checked on the Richardson value (4·L₁₀₂₄ − L₅₁₂)/3; the 64- and
//! 256-step errors' ratio checks the order (≈ 16). Where the view ray crosses the edge of
//! the planet's shadow the light jumps and the steps converge only at first order, with
//! an erratic sign (measured: 1·10⁻⁴ at 1024 steps, still 3·10⁻⁶–8·10⁻⁶ at 16 000):
//! those views are checked at 1024 steps with a looser bound. Run with `--nocapture` for
//! the errors.

use aerial::scatter::{PhysicalSky, Rgb, Sky};
use aerial::{DVec3, Ray};
use serde_json::Value;

const DATA: &str = include_str!("data/physical_sky_reference.jsonl");

/// The views whose ray crosses the edge of the planet's shadow (first-order steps).
const SHADOW_EDGE: [&str; 3] = [
    "twilight/zenith/sun-2",
    "twilight/el20/toward_sun-6",
    "space100km/limb5km_into_shadow/sun0",
];

/// The limb through the ozone layer, whose 64-step error is not yet in the asymptotic
/// regime (the tent's kinks on a 20 km tangent; measured ratio ≈ 7.5).
const PRE_ASYMPTOTIC: &str = "space100km/limb20km_az90/sun5";

struct Case {
    name: String,
    ray: Ray,
    sun: DVec3,
    radiance: Rgb,
    transmittance: Rgb,
}

fn vec3(v: &Value) -> [f64; 3] {
    let a = v.as_array().expect("an array of three");
    assert_eq!(a.len(), 3);
    [0, 1, 2].map(|i| match &a[i] {
        Value::String(s) => s.parse().expect("a decimal"),
        x => x.as_f64().expect("a number"),
    })
}

fn cases() -> Vec<Case> {
    DATA.lines()
        .map(|line| {
            let v: Value = serde_json::from_str(line).expect("reference line parses");
            Case {
                name: v["name"].as_str().expect("name").to_owned(),
                ray: Ray::new(
                    DVec3::from(vec3(&v["origin"])),
                    DVec3::from(vec3(&v["direction"])),
                )
                .unwrap(),
                sun: DVec3::from(vec3(&v["sun"])),
                radiance: Rgb::from(vec3(&v["radiance"])),
                transmittance: Rgb::from(vec3(&v["transmittance"])),
            }
        })
        .collect()
}

fn sky(steps: u32, epsilon: f64) -> Sky {
    PhysicalSky {
        exposure: 1.0,
        steps,
        epsilon,
        ..PhysicalSky::default()
    }
    .build()
    .unwrap()
}

/// (radiance, transmittance) of the view.
fn march(sky: &Sky, case: &Case) -> (Rgb, Rgb) {
    let got = sky
        .march(&case.ray, f64::INFINITY, |_, visit| {
            visit(case.sun, Rgb::ONE)
        })
        .unwrap();
    (got.color, got.transmittance)
}

/// The largest relative error over the channels.
fn rel(got: Rgb, want: Rgb) -> f64 {
    (got / want - 1.0).abs().max_element()
}

#[test]
fn the_reference_is_of_the_preset_earth() {
    // The generator's constants (its module doc); a change of the preset must regenerate.
    let p = PhysicalSky::default();
    assert_eq!((p.ground_radius, p.top_radius), (6_360_000.0, 6_420_000.0));
    assert_eq!(
        p.rayleigh.scattering,
        Rgb::new(5.802e-6, 13.558e-6, 33.1e-6)
    );
    assert_eq!(p.rayleigh.absorption, Rgb::ZERO);
    assert_eq!(p.rayleigh.scale_height, 8000.0);
    assert_eq!(p.mie.scattering, Rgb::splat(3.996e-6));
    assert!(
        ((p.mie.scattering + p.mie.absorption) / 4.44e-6 - 1.0)
            .abs()
            .max_element()
            < 1e-15
    );
    assert_eq!((p.mie.scale_height, p.mie.g), (1200.0, 0.8));
    assert_eq!(p.ozone.absorption, Rgb::new(0.650e-6, 1.881e-6, 0.085e-6));
    assert_eq!(
        (p.ozone.bottom, p.ozone.peak, p.ozone.top),
        (10_000.0, 25_000.0, 40_000.0)
    );
    assert_eq!(p.sun_irradiance, Rgb::new(1.474, 1.8504, 1.91198));
    assert_eq!(cases().len(), 17);
}

#[test]
fn lit_views_match_the_reference_to_3e_minus_6() {
    let (coarse, fine) = (sky(512, 1e-6), sky(1024, 1e-6));
    let (mut worst_l, mut worst_t, mut worst_1024): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for case in cases()
        .iter()
        .filter(|c| !SHADOW_EDGE.contains(&c.name.as_str()))
    {
        let (l1, t1) = march(&coarse, case);
        let (l2, t2) = march(&fine, case);
        let (l, t) = ((4.0 * l2 - l1) / 3.0, (4.0 * t2 - t1) / 3.0);
        let (el, et) = (rel(l, case.radiance), rel(t, case.transmittance));
        println!(
            "{:40} 1024 steps {:.1e}, extrapolated {el:.1e} (T {et:.1e})",
            case.name,
            rel(l2, case.radiance)
        );
        // Measured: ≤ 2·10⁻⁷ but for the limbs from space (1.6·10⁻⁶ through the ozone at
        // 20 km, 6·10⁻⁷ grazing from 1000 km), whose h⁴ terms are still visible at 512.
        assert!(el < 3e-6, "{}: {l} vs {}", case.name, case.radiance);
        // T's relative error is τ's absolute one. Measured ≤ 4·10⁻⁶ (the limb at 20 km;
        // 3·10⁻⁶ for the 0.1° view), in the ozone's channels: the tent's kinks, which the
        // extrapolation does not remove, crossed at shallow angles.
        assert!(et < 1e-5, "{}: T {t} vs {}", case.name, case.transmittance);
        worst_l = worst_l.max(el);
        worst_t = worst_t.max(et);
        worst_1024 = worst_1024.max(rel(l2, case.radiance));
    }
    println!(
        "lit views: worst relative error {worst_1024:.1e} at 1024 steps, {worst_l:.1e} \
         extrapolated (T {worst_t:.1e})"
    );
}

#[test]
fn the_view_ray_converges_at_second_order_and_64_steps_err_by_up_to_two_percent() {
    let (s64, s256) = (sky(64, 1e-6), sky(256, 1e-6));
    let (mut least, mut most): (f64, f64) = (f64::INFINITY, 0.0);
    for case in &cases() {
        let e64 = rel(march(&s64, case).0, case.radiance);
        let e256 = rel(march(&s256, case).0, case.radiance);
        println!(
            "{:40} 64 steps {e64:.2e}, 256 steps {e256:.2e}, ratio {:.1}",
            case.name,
            e64 / e256
        );
        least = least.min(e64);
        most = most.max(e64);
        // The error physical.rs documents for the default 64 steps.
        assert!(e64 < 0.02, "{}: {e64}", case.name);
        if SHADOW_EDGE.contains(&case.name.as_str()) || case.name == PRE_ASYMPTOTIC {
            continue;
        }
        // h² → (h/4)²: 16 (measured 15.5–17.0).
        let ratio = e64 / e256;
        assert!(
            (14.0..18.0).contains(&ratio),
            "{}: ratio {ratio}",
            case.name
        );
    }
    println!("64 steps: relative error {least:.1e} to {most:.1e}");
    assert!(
        most > 0.015,
        "the near-sun view's 64-step error ({most}) is documented as ≈ 1.9 %"
    );
}

#[test]
fn views_across_the_shadow_edge_match_at_first_order() {
    let fine = sky(1024, 1e-5);
    for case in cases()
        .iter()
        .filter(|c| SHADOW_EDGE.contains(&c.name.as_str()))
    {
        let (l, t) = march(&fine, case);
        let (el, et) = (rel(l, case.radiance), rel(t, case.transmittance));
        println!("{:40} 1024 steps {el:.1e} (T {et:.1e})", case.name);
        // Measured: 1.0·10⁻⁴, 9.1·10⁻⁵, 2.7·10⁻⁴ (the red channel, where the light at the
        // shadow's edge is brightest); T as a lit view's.
        assert!(el < 5e-4, "{}: {l} vs {}", case.name, case.radiance);
        assert!(et < 2e-5, "{}: T {t} vs {}", case.name, case.transmittance);
    }
}
