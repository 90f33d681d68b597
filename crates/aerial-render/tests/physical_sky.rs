//! The physical sky in a scene (the built-in `sunset`): blue overhead, red toward the
//! setting sun, the sun's disc reddened, a ray into the ground shadowed, and the
//! scattering kind read from scene files with its errors located.

mod common;

use aerial::{DVec3, Ray};
use aerial_render::scene::{Scene, builtin};

fn scene() -> Scene {
    builtin::find("sunset").unwrap().scene().unwrap()
}

#[test]
fn the_sunset_sky_is_blue_overhead_and_red_at_the_horizon_and_sun() {
    let scene = scene();
    let eye = DVec3::new(0.0, 0.0, 0.05);
    let look = |d: DVec3| scene.radiance(&Ray::new(eye, d).unwrap()).unwrap();
    let zenith = look(DVec3::Z);
    assert!(
        zenith.z > zenith.y && zenith.y > zenith.x,
        "zenith {zenith}"
    );
    let horizon = look(DVec3::new(0.3, 1.0, 0.03));
    assert!(
        horizon.x > horizon.y && horizon.y > horizon.z,
        "horizon {horizon}"
    );
    // Straight at the sun: its disc, through ~20 air masses, is red.
    let sun = look(DVec3::new(0.0, 1.0, 0.035));
    assert!(sun.x > 2.0 * sun.y && sun.y > sun.z, "sun {sun}");
    // Opposite the sun and well above the horizon the sky is still blue.
    let east = look(DVec3::new(0.0, -1.0, 0.5));
    assert!(east.z > east.x, "anti-solar sky {east}");
}

#[test]
fn physical_parameters_are_checked_with_their_location() {
    let toml = builtin::find("sunset").unwrap().toml;
    let src = toml.replace(
        "preset = \"earth\",",
        "preset = \"earth\", mie = { g = 1.5 },",
    );
    let e = Scene::from_toml(&src, "bad.toml").unwrap_err().to_string();
    let at = common::location_of("bad.toml", &src, "mie = { g", "1.5");
    assert!(
        e.starts_with(&at) && e.contains("mie.g"),
        "{e}, not at {at}"
    );
    let src = toml.replace("preset = \"earth\",", "preset = \"earth\", glow = 2.0,");
    let e = Scene::from_toml(&src, "bad.toml").unwrap_err().to_string();
    assert!(e.contains("unknown field `glow`"), "{e}");
    let src = toml.replace("preset = \"earth\"", "preset = \"mars\"");
    let e = Scene::from_toml(&src, "bad.toml").unwrap_err().to_string();
    assert!(e.contains("mars"), "{e}");
}

#[test]
fn an_object_between_the_air_and_the_sun_shadows_the_sky() {
    // A sphere of radius 100 km, 500 km toward the sun, blocks the light of every point
    // of the zenith ray (the sun is 2° up: its rays from 60 km pass 500 km on at ~77 km).
    let toml = builtin::find("sunset").unwrap().toml;
    let src = toml.replace(
        "[[atmosphere]]",
        "[[object]]\nkind = \"sphere\"\ncenter = [0.0, 500.0, 0.0]\nradius = 100.0\ncolor = [0.1, 0.1, 0.1]\n\n[[atmosphere]]",
    );
    let shadowed = Scene::from_toml(&src, "shadowed.toml").unwrap();
    let ray = Ray::new(DVec3::new(0.0, 0.0, 0.05), DVec3::Z).unwrap();
    let lit = scene().radiance(&ray).unwrap();
    let dark = shadowed.radiance(&ray).unwrap();
    assert!(lit.min_element() > 0.0, "{lit}");
    assert!(dark.max_element() < 1e-12, "shadowed zenith {dark}");
}
