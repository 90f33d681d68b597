//! Shadowed single scattering in a scene (the built-in `planet-shadowed`, Figure 18.6):
//! air in the planet's shadow adds nothing, lit air adds light reddened by nothing but
//! the extinction ratios (blue, k = 21, scatters most), and the scattering kind is read
//! from scene files with its errors located.

mod common;

use aerial::{DVec3, Ray};
use aerial_render::scene::{Scene, builtin};

/// The built-in's source with its planet's mesh coarsened (512 → 64 cells per cube-face
/// edge) so that the tests do not spend their time building it.
fn source() -> String {
    let toml = builtin::find("planet-shadowed").unwrap().toml;
    assert!(toml.contains("resolution = 512"));
    toml.replace("resolution = 512", "resolution = 64")
}

fn scene() -> Scene {
    Scene::from_toml(&source(), "planet-shadowed.toml").unwrap()
}

/// `atmosphere` composited by hand on a `width` × `height` grid of `scene`'s pixel-centre
/// rays, in front of the surface `scene` shows there (its own atmospheres removed by the
/// caller) plus `behind`, with a shadow ray per light and sample as the renderer casts
/// them; the pixels and the samples marched.
fn march_pixels(
    scene: &Scene,
    atmosphere: &aerial_render::atmosphere::Atmosphere,
    (width, height): (u32, u32),
    behind: aerial_render::Rgb,
) -> (Vec<aerial_render::Rgb>, u64) {
    let camera = scene.camera_for(width, height);
    let samples = std::cell::Cell::new(0u64);
    let mut pixels = Vec::new();
    for j in 0..height {
        for i in 0..width {
            let ray = camera.ray(f64::from(i) + 0.5, f64::from(j) + 0.5);
            let t_end = scene.nearest_hit(&ray).map_or(f64::INFINITY, |h| h.t);
            let surface = scene.radiance(&ray).unwrap() + behind;
            let lights = |p: DVec3, visit: &mut dyn FnMut(DVec3, aerial_render::Rgb)| {
                for light in &scene.lights {
                    samples.set(samples.get() + 1);
                    if !scene.in_shadow_in_the_air(p, light.direction()) {
                        visit(light.direction(), light.radiance());
                    }
                }
            };
            pixels.push(atmosphere.composite(&ray, t_end, surface, &lights).unwrap());
        }
    }
    (pixels, samples.get())
}

/// The largest difference in any channel between two sets of pixels.
fn worst_difference(a: &[aerial_render::Rgb], b: &[aerial_render::Rgb]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (*x - *y).abs().max_element())
        .fold(0.0, f64::max)
}

#[test]
fn air_in_the_planets_shadow_adds_nothing_and_lit_air_glows_blue() {
    let scene = scene();
    let light = DVec3::new(1.0, 0.35, 0.15).normalize();
    let side = light.cross(DVec3::Z).normalize();
    // A ray perpendicular to the light passing 1.02 from the centre (inside the 1.05
    // shell) on the night side: every air point it crosses, −1.02·light + s·side with
    // |s| ≤ 0.25, lies in the planet's shadow cylinder.
    let through = |closest: DVec3| {
        let ray = Ray::new(closest - side * 3.0, side).unwrap();
        scene.radiance(&ray).unwrap()
    };
    let dark = through(-light * 1.02);
    assert!(dark.max_element() < 1e-12, "shadowed air scattered {dark}");
    // The mirror ray on the day side.
    let lit = through(light * 1.02);
    assert!(
        lit.z > lit.y && lit.y > lit.x && lit.x > 0.0,
        "lit air scattered {lit}"
    );
}

#[test]
fn single_scattering_parameters_are_checked_with_their_location() {
    let src = source().replace("max_step = 0.0015", "max_step = -1.0");
    let e = Scene::from_toml(&src, "bad.toml").unwrap_err().to_string();
    let at = common::location_of("bad.toml", &src, "max_step = -1.0", "-1.0");
    assert!(e.starts_with(&at), "{e}, not at {at}");
    assert!(e.contains("max_step"), "{e}");
    let src = source().replace("exposure = 1.6,", "exposure = 1.6, glow = 2.0,");
    let e = Scene::from_toml(&src, "bad.toml").unwrap_err().to_string();
    assert!(e.contains("unknown field `glow`"), "{e}");
}

#[test]
fn the_step_rule_is_read_from_a_step_table_or_the_chapters_flat_keys() {
    use aerial::scatter::StepRule;
    let source = source();
    let toml = source.as_str();
    let flat = "k = 35.0, min_step = 0.0002, max_step = 0.0015";
    assert!(toml.contains(flat));
    let read = |src: &str| {
        let scene = Scene::from_toml(src, "s.toml")?;
        Ok::<_, aerial_render::scene::SceneError>(scene.atmospheres[0].single.unwrap().step)
    };
    let chapter = StepRule::Chapter {
        k: 35.0,
        min_step: 0.0002,
        max_step: 0.0015,
    };
    assert_eq!(read(toml).unwrap(), chapter);
    let table = toml.replace(
        flat,
        r#"step = { kind = "chapter", k = 35.0, min_step = 0.0002, max_step = 0.0015 }"#,
    );
    assert_eq!(read(&table).unwrap(), chapter);
    let adaptive = toml.replace(flat, r#"step = { kind = "adaptive", tolerance = 1e-3 }"#);
    assert_eq!(
        read(&adaptive).unwrap(),
        StepRule::Adaptive {
            tolerance: 1e-3,
            min_step: StepRule::DEFAULT_ADAPTIVE_MIN_STEP,
            max_step: 1.0,
            clear_step: None,
        }
    );
    let both = toml.replace(flat, r#"k = 35.0, step = { kind = "adaptive" }"#);
    let e = read(&both).unwrap_err().to_string();
    assert!(e.starts_with("s.toml:") && e.contains("not both"), "{e}");
    let bad = toml.replace(flat, r#"step = { kind = "adaptive", tolerance = 0.0 }"#);
    let e = read(&bad).unwrap_err().to_string();
    assert!(e.contains("tolerance") && e.contains("[1e-8, 0.5]"), "{e}");
    let unknown = toml.replace(flat, r#"step = { kind = "fixed" }"#);
    let e = read(&unknown).unwrap_err().to_string();
    assert!(e.contains("fixed"), "{e}");
}

/// The adaptive rule in the renderer, told the region the objects can shadow (long steps
/// outside it), against a much finer march of the same scene that is not (tolerance
/// 10⁻⁷, a quarter of the sample spacing, no long steps): within the tolerance on a grid
/// of pixel rays of `planet-shadowed` and `godrays`, with fewer samples.
#[test]
fn adaptive_steps_with_the_shadow_region_stay_within_tolerance_of_a_fine_march() {
    use aerial::scatter::{SingleScattering, StepRule};
    use aerial_render::Rgb;
    for (name, max_step, tolerance) in [
        ("planet-shadowed", 0.0015, 1.0 / 512.0),
        ("godrays", 0.125, 1.0 / 64.0),
    ] {
        let mut scene = builtin::find(name).unwrap().scene().unwrap();
        let atmosphere = scene.atmospheres.remove(0);
        assert!(matches!(
            atmosphere.shadows,
            aerial_render::atmosphere::ShadowRegion::Swept { .. }
        ));
        let run = |rule: StepRule| {
            let mut a = atmosphere.clone();
            a.single = Some(SingleScattering {
                step: rule,
                ..a.single.unwrap()
            });
            march_pixels(&scene, &a, (8, 5), Rgb::ZERO)
        };
        let (want, fine_samples) = run(StepRule::Adaptive {
            tolerance: 1e-7,
            min_step: 1e-12,
            max_step: max_step / 4.0,
            clear_step: None,
        });
        let (got, samples) = run(StepRule::Adaptive {
            tolerance,
            min_step: 1e-12,
            max_step,
            clear_step: Some(64.0 * max_step),
        });
        let worst = worst_difference(&got, &want);
        assert!(worst <= tolerance, "{name}: error {worst:e}");
        assert!(
            samples * 10 < fine_samples,
            "{name}: {samples} vs {fine_samples}"
        );
    }
}

/// The terrain's horizons answer shadow rays from the air without changing one: `godrays`
/// (a small frame) renders to the same bits as with a terrain built without them, whose
/// every shadow ray is traced through the quadtree.
#[test]
fn the_terrains_horizon_leaves_the_godrays_film_bit_identical() {
    use aerial_render::render::RenderOptions;
    use aerial_render::shapes::terrain::{Terrain, TerrainSpec};
    use aerial_render::shapes::{Aggregate, Shape};
    let builtin = builtin::find("godrays").unwrap();
    let mut prepared = builtin.scene().unwrap();
    (
        prepared.image.width,
        prepared.image.height,
        prepared.image.samples,
    ) = (48, 27, 1);
    // The same terrain, built from the scene's own table, not prepared for the light.
    let doc: toml::Table = toml::from_str(builtin.toml).unwrap();
    let mut table = doc["object"].as_array().unwrap()[0]
        .as_table()
        .unwrap()
        .clone();
    assert_eq!(table.remove("kind").unwrap().as_str(), Some("terrain"));
    let spec: TerrainSpec = table.try_into().unwrap();
    let mut traced = builtin.scene().unwrap();
    traced.image = prepared.image.clone();
    traced.objects = Aggregate::new(vec![
        Box::new(Terrain::new(&spec).unwrap()) as Box<dyn Shape>
    ]);
    let options = RenderOptions {
        threads: Some(2),
        progress: None,
        cancel: None,
    };
    let (a, _) = prepared.render(&options).unwrap();
    let (b, _) = traced.render(&options).unwrap();
    let mut lit = 0;
    for y in 0..27 {
        for x in 0..48 {
            let (p, q) = (a.get(x, y), b.get(x, y));
            assert_eq!(p.map(f32::to_bits), q.map(f32::to_bits), "pixel ({x}, {y})");
            lit += usize::from(p[0] > 0.0);
        }
    }
    assert!(lit > 48 * 27 / 2, "only {lit} pixels lit");
}

/// An upward ray to infinity stops where the rest of the mist can add at most 10⁻⁹ to
/// the exact integral (`Atmosphere::march_end`, from the scene's light bound): on a grid
/// of `godrays`' pixel rays the pixels are within 10⁻⁹ of the march to the mist's e^(−40)
/// altitude (no light bound; the two marches share every step but their last few, whose
/// own errors are far smaller here), with far fewer samples.
#[test]
fn the_march_stops_where_the_rest_of_the_sky_is_negligible() {
    use aerial_render::Rgb;
    let mut scene = builtin::find("godrays").unwrap().scene().unwrap();
    // The air is composited by hand, in front of the bare surface.
    let cut = &scene.atmospheres.remove(0);
    assert_eq!(cut.light_bound, scene.lights[0].radiance());
    let mut full = cut.clone();
    full.light_bound = Rgb::splat(f64::INFINITY);
    // The black sky behind, and a bright one (the bound's surface term).
    for behind in [Rgb::ZERO, Rgb::splat(1.5)] {
        let (got, cut_samples) = march_pixels(&scene, cut, (16, 9), behind);
        let (want, full_samples) = march_pixels(&scene, &full, (16, 9), behind);
        let worst = worst_difference(&got, &want);
        assert!(worst <= 1e-9, "behind {behind}: error {worst:e}");
        assert!(
            cut_samples * 4 < full_samples * 3,
            "behind {behind}: {cut_samples} vs {full_samples} samples"
        );
    }
}
