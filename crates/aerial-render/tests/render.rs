//! The properties that make a picture trustworthy (issue 4, item 9): colour perspective
//! along the walls of `planes`, density 0 gives the surface colours, output independent of
//! the thread count, shadows, and image files that round-trip.

use aerial::{DVec3, Ray};
use aerial_render::output::{to_srgb8, write_image};
use aerial_render::render::{Film, RenderOptions};
use aerial_render::scene::{Scene, builtin};

fn planes() -> Scene {
    builtin::find("planes").unwrap().scene().unwrap()
}

fn small(mut scene: Scene, width: u32, height: u32, samples: u32) -> Scene {
    scene.image.width = width;
    scene.image.height = height;
    scene.image.samples = samples;
    scene
}

/// The colour seen looking from the camera at the point `target`, which must be the first
/// thing the ray hits.
fn seen(scene: &Scene, target: DVec3) -> DVec3 {
    let eye = scene.view.position;
    let ray = Ray::new(eye, target - eye).unwrap();
    let hit = scene.nearest_hit(&ray).expect("the ray hits the wall");
    assert!(
        (hit.point - target).length() < 1e-6 * (target - eye).length(),
        "{hit:?}"
    );
    scene.radiance(&ray).unwrap()
}

#[test]
fn black_wall_turns_blue_and_white_wall_loses_blue_with_distance() {
    let scene = planes();
    let distances = [10.0, 30.0, 100.0, 300.0, 1000.0];
    let black: Vec<DVec3> = distances
        .iter()
        .map(|&y| seen(&scene, DVec3::new(-2.0, y, 1.5)))
        .collect();
    let white: Vec<DVec3> = distances
        .iter()
        .map(|&y| seen(&scene, DVec3::new(2.0, y, 1.5)))
        .collect();
    for w in black.windows(2) {
        assert!(
            w[1].z > w[0].z,
            "black wall: blue rises with distance: {black:?}"
        );
    }
    // Blue − red, the blueness of the black wall, rises while it reads blue (at the far end
    // the haze colour itself, salmon, takes over: the chapter's "distant" regime).
    for w in black[..3].windows(2) {
        assert!(
            w[1].z - w[1].x > w[0].z - w[0].x,
            "black wall: blueness rises: {black:?}"
        );
    }
    for c in &black[..4] {
        assert!(c.z > c.y && c.y > c.x, "black wall reads blue: {c}");
    }
    for w in white.windows(2) {
        assert!(
            w[1].z < w[0].z,
            "white wall: blue falls with distance: {white:?}"
        );
        assert!(
            w[1].x / w[1].z > w[0].x / w[0].z,
            "white wall: red/blue rises: {white:?}"
        );
    }
    for c in &white {
        assert!(c.x >= c.y && c.y >= c.z, "white wall reads orange: {c}");
    }
}

fn with_density_zero(toml: &str) -> Scene {
    let toml = toml.replace("density = 0.0005", "density = 0.0");
    assert_ne!(
        toml,
        builtin::find("planes").unwrap().toml,
        "the replacement applied"
    );
    Scene::from_toml(&toml, "planes-clear").unwrap()
}

#[test]
fn atmosphere_of_density_zero_gives_the_surface_colours() {
    let clear = small(
        with_density_zero(builtin::find("planes").unwrap().toml),
        48,
        27,
        1,
    );
    let mut bare = small(planes(), 48, 27, 1);
    bare.atmospheres.clear();
    let (a, _) = clear.render(&RenderOptions::default()).unwrap();
    let (b, _) = bare.render(&RenderOptions::default()).unwrap();
    assert_eq!(a, b);
    // And those are the walls' albedos under the scene's white ambient light: the pixel
    // left of centre is the black wall, right of centre the white one.
    assert_eq!(a.get(16, 13), [0.0, 0.0, 0.0]);
    assert_eq!(a.get(31, 13), [1.0, 1.0, 1.0]);
}

fn render_with(scene: &Scene, threads: usize) -> Film {
    scene
        .render(&RenderOptions {
            threads: Some(threads),
            progress: None,
            cancel: None,
        })
        .unwrap()
        .0
}

#[test]
fn output_is_byte_identical_whatever_the_thread_count() {
    for name in ["planes", "planet", "mandala"] {
        let scene = small(builtin::find(name).unwrap().scene().unwrap(), 70, 41, 3);
        let one = render_with(&scene, 1);
        for threads in [2, 3] {
            let other = render_with(&scene, threads);
            assert_eq!(
                to_srgb8(&one),
                to_srgb8(&other),
                "{name} with {threads} threads"
            );
            assert_eq!(one, other, "{name} with {threads} threads");
        }
    }
}

#[test]
fn a_point_behind_a_sphere_from_the_light_is_in_shadow() {
    let scene = Scene::from_toml(
        r#"
        [camera]
        position = [0.0, -10.0, 3.0]
        look_at = [0.0, 0.0, 0.0]
        [ambient]
        color = [0.1, 0.1, 0.1]
        [[light]]
        kind = "distant"
        direction = [0.0, 0.0, 1.0]
        [[object]]
        kind = "sphere"
        center = [0.0, 0.0, 2.0]
        radius = 1.0
        [[object]]
        kind = "plane"
        color = [1.0, 1.0, 1.0]
        "#,
        "shadow.toml",
    )
    .unwrap();
    let up = DVec3::Z;
    // The floor's hit at (x, y), found by a ray straight down from just above it.
    let floor = |x: f64, y: f64| {
        let ray = Ray::new(DVec3::new(x, y, 0.5), -up).unwrap();
        let hit = scene.nearest_hit(&ray).unwrap();
        assert!((hit.point - DVec3::new(x, y, 0.0)).length() < 1e-12);
        hit
    };
    assert!(
        scene.in_shadow(&floor(0.0, 0.0), up),
        "right under the sphere"
    );
    assert!(scene.in_shadow(&floor(0.9, 0.3), up), "under its rim");
    assert!(!scene.in_shadow(&floor(1.1, 0.0), up), "beside it");
    // And the shading shows it: the shadowed floor gets the ambient term only.
    let shadowed = seen(&scene, DVec3::new(0.0, -0.5, 0.0));
    let lit = seen(&scene, DVec3::new(2.0, -0.5, 0.0));
    assert!(
        (shadowed - DVec3::splat(0.1)).length() < 1e-12,
        "{shadowed}"
    );
    assert!((lit - DVec3::splat(1.1)).length() < 1e-12, "{lit}");
}

fn test_film() -> Film {
    let (width, height) = (13, 7);
    Film {
        width,
        height,
        pixels: (0..width * height)
            .map(|i| [i as f32 / 91.0, 0.5, 2.5 - i as f32 * 0.01])
            .collect(),
    }
}

#[test]
fn png_round_trips_as_dithered_srgb() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.png");
    let film = test_film();
    write_image(&film, &path).unwrap();
    let img = image::open(&path).unwrap().into_rgb8();
    assert_eq!(img.dimensions(), (film.width, film.height));
    assert_eq!(img.into_raw(), to_srgb8(&film));
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["out.png"], "no temporary file left behind");
}

/// Written and read back by the exr crate's reader, every float exactly: a small ramp
/// and a rendered frame (many scan-line blocks of real float noise, through the lossless
/// PIZ compression).
#[test]
fn exr_round_trips_linear_floats_exactly() {
    let rendered = small(
        builtin::find("planes").unwrap().scene().unwrap(),
        200,
        120,
        2,
    )
    .render(&RenderOptions::default())
    .unwrap()
    .0;
    for film in [test_film(), rendered] {
        exr_round_trip(&film);
    }
}

fn exr_round_trip(film: &Film) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.exr");
    write_image(film, &path).unwrap();
    let read = exr::prelude::read_first_rgba_layer_from_file(
        &path,
        |res, _| (res.width(), vec![[0f32; 3]; res.width() * res.height()]),
        |(w, px), pos, (r, g, b, _a): (f32, f32, f32, f32)| px[pos.y() * *w + pos.x()] = [r, g, b],
    )
    .unwrap();
    let size = read.layer_data.size;
    assert_eq!(
        (size.width() as u32, size.height() as u32),
        (film.width, film.height)
    );
    assert_eq!(read.layer_data.channel_data.pixels.1, film.pixels);
}

#[test]
fn a_failed_write_leaves_nothing_behind_and_keeps_the_old_file() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-such-folder").join("out.png");
    assert!(write_image(&test_film(), &missing).is_err());
    assert!(!missing.exists());
    // A write abandoned at the last moment (cancelled: the picture is encoded, then not
    // renamed into place) leaves an existing file as it was and no temporary file: it
    // was written beside it, never over it. (A full disk is the CLI tests'.)
    let path = dir.path().join("out.png");
    std::fs::write(&path, b"old").unwrap();
    let cancel = std::sync::atomic::AtomicBool::new(true);
    for name in ["out.png", "out.exr"] {
        let target = dir.path().join(name);
        if name != "out.png" {
            std::fs::write(&target, b"old").unwrap();
        }
        assert!(matches!(
            aerial_render::output::write_image_unless(&test_film(), &target, Some(&cancel)),
            Err(aerial_render::output::OutputError::Cancelled(_))
        ));
        assert_eq!(std::fs::read(&target).unwrap(), b"old", "{name}");
    }
    let mut names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["out.exr", "out.png"]);
    // Not cancelled, it is replaced whole.
    write_image(&test_film(), &path).unwrap();
    assert!(image::open(&path).is_ok());
}

#[test]
fn every_builtin_reads_and_renders() {
    for b in builtin::SCENES {
        let scene = small(b.scene().unwrap(), 16, 9, 1);
        let (film, stats) = scene.render(&RenderOptions::default()).unwrap();
        assert_eq!(stats.camera_rays, 16 * 9, "{}", b.name);
        assert!(
            film.pixels
                .iter()
                .flatten()
                .all(|c| c.is_finite() && *c >= 0.0),
            "{}",
            b.name
        );
    }
    assert!(builtin::find(builtin::DEFAULT).is_some());
}

/// A wall 1 tall on a floor, the sun 10° up: its shadow is 1/tan 10° = 5.6713 long (a
/// closed form), wherever the scene sits in the world. The shadow's end is found by
/// bisection along the floor at heights 0, 10⁵ and 6.36·10⁶ (a planet's surface in
/// metres, centred at the origin), and must be within what the shadow ray's start off the
/// floor moves it by: the offset 2⁻³⁰·(|point| + the hit's scale: the probing ray's
/// origin and the plane's point, each ~z0) times cot 10°, 0.1 at the planet's surface. (An offset of 10⁻⁷·|point|, and as much of the ray skipped, as
/// before, gave 2.06 there.)
#[test]
fn a_shadow_has_its_closed_form_length_wherever_the_scene_sits() {
    let elevation = 10f64.to_radians();
    let want = 1.0 / elevation.tan();
    for z0 in [0.0, 1e5, 6.36e6] {
        let scene = Scene::from_toml(
            &format!(
                r#"
                [camera]
                position = [0.0, -10.0, {}]
                look_at = [0.0, 0.0, {z0:e}]
                [[light]]
                kind = "distant"
                direction = [0.0, {:e}, {:e}]
                [[object]]
                kind = "plane"
                point = [0.0, 0.0, {z0:e}]
                [[object]]
                kind = "wall"
                corner = [-5.0, 0.0, {z0:e}]
                edge_u = [10.0, 0.0, 0.0]
                edge_v = [0.0, 0.0, 1.0]
                "#,
                z0 + 3.0,
                -elevation.cos(),
                elevation.sin()
            ),
            "shadow.toml",
        )
        .unwrap();
        let light = scene.lights[0].direction();
        let shadowed = |y: f64| {
            let ray = Ray::new(DVec3::new(0.0, y, z0 + 0.5), -DVec3::Z).unwrap();
            scene.in_shadow(&scene.nearest_hit(&ray).unwrap(), light)
        };
        let (mut lit_beyond, mut dark_before) = (10.0, 0.01);
        assert!(shadowed(dark_before) && !shadowed(lit_beyond), "z0 = {z0}");
        for _ in 0..60 {
            let mid = 0.5 * (dark_before + lit_beyond);
            if shadowed(mid) {
                dark_before = mid;
            } else {
                lit_beyond = mid;
            }
        }
        let offset = (3.0 * z0.abs() + 20.0) / (1u64 << 30) as f64;
        let allowed = offset / elevation.tan() + 1e-9 * (1.0 + z0);
        assert!(
            (dark_before - want).abs() <= allowed,
            "z0 = {z0}: shadow {dark_before}, closed form {want}, allowed ±{allowed:e}"
        );
    }
}

/// A sphere of radius 6.36·10⁹ (the Earth in millimetres) centred below the origin: every
/// point of its top that faces the light is lit (nothing else is in the scene), though the
/// hits lie near the origin where |point| is small beside the sphere's own coordinates.
#[test]
fn a_huge_sphere_does_not_shadow_itself() {
    let r = 6.36e9;
    let scene = Scene::from_toml(
        &format!(
            r#"
            [camera]
            position = [0.0, -10.0, 10.0]
            look_at = [0.0, 0.0, 0.0]
            [[light]]
            kind = "distant"
            direction = [0.3, -0.5, 0.8]
            [[object]]
            kind = "sphere"
            center = [0.0, 0.0, {:e}]
            radius = {r:e}
            "#,
            -r
        ),
        "huge.toml",
    )
    .unwrap();
    let light = scene.lights[0].direction();
    let mut shadowed = 0;
    for i in 0..4000 {
        let (x, y) = (
            f64::from(i % 64) * 31.7 - 1000.0,
            f64::from(i / 64) * 29.3 - 900.0,
        );
        let ray = Ray::new(DVec3::new(x, y, 10.0), -DVec3::Z).unwrap();
        let hit = scene.nearest_hit(&ray).unwrap();
        assert!(hit.normal.dot(light) > 0.5);
        shadowed += usize::from(scene.in_shadow(&hit, light));
    }
    assert_eq!(shadowed, 0, "of 4000 points facing the light");
}

/// Two coplanar walls sharing an oblique edge: rays aimed at points of the edge itself
/// (where rounding puts the hit on either side by an ulp) meet one wall or the other,
/// never neither. A brute-force count over 20 000 such rays.
#[test]
fn walls_sharing_an_edge_leave_no_gap_along_it() {
    let scene = Scene::from_toml(
        r#"
        [camera]
        position = [0.0, -5.0, 1.0]
        look_at = [0.0, 0.0, 0.0]
        [ambient]
        color = [1.0, 1.0, 1.0]
        [[object]]
        kind = "wall"
        corner = [-1.3, 0.0, -0.7]
        edge_u = [1.7, 0.3, 0.2]
        edge_v = [0.1, 0.0, 1.9]
        [[object]]
        kind = "wall"
        corner = [0.4, 0.3, -0.5]
        edge_u = [1.1, 0.19411764705882353, 0.12941176470588237]
        edge_v = [0.1, 0.0, 1.9]
        "#,
        "edge.toml",
    )
    .unwrap();
    let (a, edge) = (DVec3::new(0.4, 0.3, -0.5), DVec3::new(0.1, 0.0, 1.9));
    let eye = DVec3::new(0.3, -5.0, 1.1);
    let mut gaps = 0;
    for i in 0..20_000 {
        let target = a + edge * (f64::from(i) + 0.5) / 20_000.0;
        let ray = Ray::new(eye, target - eye).unwrap();
        gaps += usize::from(scene.nearest_hit(&ray).is_none());
    }
    assert_eq!(gaps, 0, "of 20 000 rays at the shared edge");
}

/// From inside a sphere, with the light outside, the inner face is lit by the ambient
/// term alone: the closed shell blocks the light (before, the outward normal let it
/// through, at full albedo).
#[test]
fn a_sphere_seen_from_inside_is_lit_by_the_ambient_term_only() {
    let scene = Scene::from_toml(
        r#"
        [camera]
        position = [0.0, 0.0, 0.0]
        look_at = [0.0, 0.0, 1.0]
        up = [0.0, 1.0, 0.0]
        [ambient]
        color = [0.1, 0.1, 0.1]
        [[light]]
        kind = "distant"
        direction = [0.2, 0.3, 1.0]
        [[object]]
        kind = "sphere"
        radius = 10.0
        color = [0.5, 0.5, 0.5]
        "#,
        "inside.toml",
    )
    .unwrap();
    for d in [
        DVec3::Z,
        DVec3::NEG_Z,
        DVec3::new(1.0, 0.2, 0.1),
        DVec3::new(0.3, -1.0, 0.5),
    ] {
        let color = scene.radiance(&Ray::new(DVec3::ZERO, d).unwrap()).unwrap();
        assert!(
            (color - DVec3::splat(0.05)).abs().max_element() < 1e-15,
            "{d}: {color}"
        );
    }
}

/// A unit sphere seen from 10⁸ and 10⁹ away (a hit computed from a far origin carries
/// that origin's rounding): every hit whose normal faces the light is lit. With the
/// shadow ray's offset sized by the hit and the shape alone, 1096 of 2000 shadowed
/// themselves at 10⁸.
#[test]
fn a_small_sphere_seen_from_far_away_does_not_shadow_itself() {
    for distance in [1e3, 1e8, 1e9] {
        let scene = Scene::from_toml(
            &format!(
                r#"
                [camera]
                position = [0.0, {:e}, 0.0]
                look_at = [0.0, 0.0, 0.0]
                [[light]]
                kind = "distant"
                direction = [0.0, -1.0, 0.0]
                [[object]]
                kind = "sphere"
                radius = 1.0
                "#,
                -distance
            ),
            "far.toml",
        )
        .unwrap();
        let eye = DVec3::new(0.0, -distance, 0.0);
        let mut shadowed = 0;
        for i in 0..2000 {
            let (x, z) = (
                f64::from(i % 50) / 50.0 - 0.49,
                f64::from(i / 50) / 40.0 - 0.49,
            );
            let ray = Ray::new(eye, DVec3::new(x, 0.0, z) - eye).unwrap();
            let hit = scene.nearest_hit(&ray).unwrap();
            // The light along −y, toward the camera: every visible point faces it.
            let light = hit.normal;
            shadowed += usize::from(scene.in_shadow(&hit, light));
        }
        assert_eq!(
            shadowed, 0,
            "from {distance:e}: of 2000 hits facing the light"
        );
    }
}

/// The physical sky's ground sphere is opaque: a ray that meets no object but that
/// ground sees only the air in front of it, neither the background nor the sun's disc
/// (they were composited through the short path of air and showed through the ground,
/// the disc's lower half brighter than its upper). Checked against the library's sky
/// marched along the same ray over an opaque black ground (T·0 + in-scatter), and
/// against a ray through the upper half of the same disc, which keeps it.
#[test]
fn the_physical_skys_ground_hides_the_background_and_the_sun() {
    use aerial::scatter::PhysicalSky;
    // Kilometres; the eye 2 m up, the sun's centre on the horizon (half its disc below).
    let sun = DVec3::new(0.0, 1.0, 0.0);
    let src = "[image]\nwidth = 4\nheight = 4\n\
        [camera]\nposition = [0, 0, 0.002]\nlook_at = [0, 1, 0.002]\n\
        [background]\ncolor = [0.0, 0.3, 0.0]\n\
        [[light]]\nkind = \"distant\"\ndirection = [0, 1, 0]\n\
        [[atmosphere]]\ntransmittance = \"exact\"\n\
        scattering = { kind = \"physical\", meters_per_unit = 1000.0, \
        center = [0.0, 0.0, -6360.0], sun_disc_scale = 1e-4 }\n";
    let scene = Scene::from_toml(src, "sky.toml").unwrap();
    let sky = PhysicalSky {
        meters_per_unit: 1000.0,
        center: DVec3::new(0.0, 0.0, -6360.0),
        sun_disc_scale: 1e-4,
        ..PhysicalSky::default()
    }
    .build()
    .unwrap();
    let eye = DVec3::new(0.0, 0.0, 0.002);
    // 0.2 mrad below and above the sun's centre: inside its disc (radius 4.675 mrad).
    let below = Ray::new(eye, sun + DVec3::new(0.0, 0.0, -0.002)).unwrap();
    let above = Ray::new(eye, sun + DVec3::new(0.0, 0.0, 0.002)).unwrap();
    assert!(sky.ground_hit(&below).is_some() && sky.ground_hit(&above).is_none());
    let march = |ray: &Ray| {
        sky.march(ray, f64::INFINITY, |_, visit| visit(sun, DVec3::ONE))
            .unwrap()
    };
    let ground = march(&below);
    assert_eq!(
        scene.radiance(&below).unwrap(),
        ground.composite(DVec3::ZERO)
    );
    let disc = sky.sun_disc(above.direction(), sun, DVec3::ONE);
    let background = DVec3::new(0.0, 0.3, 0.0);
    assert!(disc.min_element() > 0.0);
    assert_eq!(
        scene.radiance(&above).unwrap(),
        march(&above).composite(background + disc)
    );
}
