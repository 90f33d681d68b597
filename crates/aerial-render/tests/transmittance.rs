//! The scene key `transmittance` (`auto` | `table` | `exact`): the light scenes' radiance
//! with the transmittance table against the exact path, and the key's errors located.
//!
//! For single scattering every sample's light is within ε of the exact one per channel
//! (the table's contract), so with one light of intensity 1 the pixel's in-scattered
//! colour C = exposure·Σ(1 − O)·Ī·dO is within exposure·ε·O ≤ exposure·ε. The exact path
//! here is the `reference` integrator (rel_tol 1e−10), independent of the table's nodes.

use aerial::{DVec3, Ray};
use aerial_render::scene::{Scene, builtin};

fn scene(name: &str, edit: impl Fn(&str) -> String) -> Scene {
    let src = edit(builtin::find(name).unwrap().toml);
    Scene::from_toml(&src, "test.toml").unwrap()
}

#[test]
fn planet_shadowed_with_the_table_is_within_exposure_times_epsilon_of_the_reference() {
    let table = scene("planet-shadowed", str::to_owned);
    let (_, _, top) = table.atmospheres[0].light_table().unwrap().shell();
    assert_eq!(top, 1.05);
    let exact = scene("planet-shadowed", |s| {
        s.replace(
            "method = { kind = \"bounded\" }",
            "method = { kind = \"reference\", rel_tol = 1e-10 }\ntransmittance = \"exact\"",
        )
    });
    assert!(exact.atmospheres[0].light_table().is_none());
    let (exposure, epsilon) = (1.6, 1.0 / 512.0);
    let eye = DVec3::new(0.0, -3.2, 0.6);
    let mut worst: f64 = 0.0;
    for i in 0..15 {
        for j in 0..9 {
            // A fan of rays over the planet and its limb.
            let target = DVec3::new(
                -1.1 + 0.157 * f64::from(i),
                0.0,
                -0.9 + 0.225 * f64::from(j),
            );
            let ray = Ray::new(eye, target - eye).unwrap();
            let a = table.radiance(&ray).unwrap();
            let b = exact.radiance(&ray).unwrap();
            let d = (a - b).abs().max_element();
            worst = worst.max(d);
            assert!(d <= exposure * epsilon, "ray to {target}: {a} vs {b}");
        }
    }
    println!(
        "planet-shadowed: worst |ΔC| = {worst:.2e} (bound {:.2e})",
        exposure * epsilon
    );
}

#[test]
fn sunset_with_the_table_matches_the_exact_path() {
    let table = scene("sunset", str::to_owned);
    let exact = scene("sunset", |s| {
        s.replace(
            "[[atmosphere]]",
            "[[atmosphere]]\ntransmittance = \"exact\"",
        )
    });
    let eye = DVec3::new(0.0, 0.0, 0.05);
    for d in [
        DVec3::Z,
        DVec3::new(0.3, 1.0, 0.03),
        DVec3::new(0.0, 1.0, 0.035),
        DVec3::new(0.0, -1.0, 0.5),
        DVec3::new(1.0, 0.2, 0.1),
    ] {
        let ray = Ray::new(eye, d).unwrap();
        let (a, b) = (table.radiance(&ray).unwrap(), exact.radiance(&ray).unwrap());
        // Each sample's sun transmittance is within ε = 1/512 absolute on both paths, so
        // their radiances differ by up to 2ε/T_sun relative: an empirical bound here,
        // 1.31ε the worst of these rays (14 Dec), held to 2ε.
        let rel = ((a - b).abs() / b.max(DVec3::splat(1e-300))).max_element();
        assert!(rel < 2.0 / 512.0, "{d}: {a} vs {b}");
    }
}

#[test]
fn the_transmittance_key_is_checked_with_its_location() {
    let godrays = builtin::find("godrays").unwrap().toml;
    // A planar mist: no table (its light has a closed form); `auto` leaves it exact.
    assert!(
        Scene::from_toml(godrays, "g.toml").unwrap().atmospheres[0]
            .light_table()
            .is_none()
    );
    let src = godrays.replace(
        "[[atmosphere]]",
        "[[atmosphere]]\ntransmittance = \"table\"",
    );
    let e = Scene::from_toml(&src, "bad.toml").unwrap_err().to_string();
    assert!(
        e.starts_with("bad.toml:") && e.contains("].transmittance`") && e.contains("radial"),
        "{e}"
    );
    let src = godrays.replace(
        "[[atmosphere]]",
        "[[atmosphere]]\ntransmittance = \"tabel\"",
    );
    let e = Scene::from_toml(&src, "bad.toml").unwrap_err().to_string();
    assert!(e.contains("tabel") && e.contains("transmittance"), "{e}");
    let planes = builtin::find("planes").unwrap().toml;
    let src = planes.replacen(
        "[atmosphere]\n",
        "[atmosphere]\ntransmittance = \"table\"\n",
        1,
    );
    assert_ne!(src, planes);
    let e = Scene::from_toml(&src, "bad.toml").unwrap_err().to_string();
    assert!(e.contains("single_scattering"), "{e}");

    // A physical sky whose Rayleigh layer is a planar mist: `auto` keeps the exact path,
    // `table` is an error.
    let sunset = builtin::find("sunset").unwrap().toml;
    let mist = sunset.replace(
        "preset = \"earth\",",
        "preset = \"earth\", rayleigh = { model = { kind = \"exponential_mist\", density = 1.0, falloff = 0.125 } },",
    );
    assert_ne!(mist, sunset);
    let scene = Scene::from_toml(&mist, "m.toml").unwrap();
    let sky = scene.atmospheres[0].physical.as_ref().unwrap();
    assert!(sky.transmittance_table().is_none());
    let src = mist.replace(
        "[[atmosphere]]",
        "[[atmosphere]]\ntransmittance = \"table\"",
    );
    let e = Scene::from_toml(&src, "bad.toml").unwrap_err().to_string();
    assert!(
        e.contains("transmittance") && e.contains("exponential_mist"),
        "{e}"
    );
}
