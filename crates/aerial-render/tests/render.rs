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
    assert!(
        scene.in_shadow(DVec3::new(0.0, 0.0, 0.0), up, up),
        "right under the sphere"
    );
    assert!(
        scene.in_shadow(DVec3::new(0.9, 0.3, 0.0), up, up),
        "under its rim"
    );
    assert!(
        !scene.in_shadow(DVec3::new(1.1, 0.0, 0.0), up, up),
        "beside it"
    );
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

#[test]
fn exr_round_trips_linear_floats_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.exr");
    let film = test_film();
    write_image(&film, &path).unwrap();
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
