//! Scene-file errors name file:line:col and the key, with the library's validation rules.

use aerial_render::scene::{Scene, SceneError};

const CAMERA: &str = "[camera]\nposition = [0, 0, 1]\nlook_at = [0, 1, 1]\n";

fn error(body: &str) -> SceneError {
    let src = format!("{CAMERA}{body}");
    Scene::from_toml(&src, "bad.toml").expect_err(&src)
}

#[track_caller]
fn check(body: &str, line: usize, column: usize, key: &str, message: &str) {
    let e = error(body);
    let shown = e.to_string();
    assert!(
        shown.starts_with(&format!("bad.toml:{line}:{column}: ")),
        "{shown}"
    );
    assert_eq!(e.key, key, "{shown}");
    assert!(e.message.contains(message), "{shown}");
}

#[test]
fn unknown_keys_are_errors_at_the_key() {
    check("[foo]\nx = 1\n", 4, 2, "", "unknown field `foo`");
    check(
        "[image]\nwidht = 3\n",
        5,
        1,
        "image",
        "unknown field `widht`",
    );
    check(
        "[[object]]\nkind = \"sphere\"\nradius = 1\nradus = 2\n",
        7,
        1,
        "object[0]",
        "unknown field `radus`",
    );
    check(
        "[atmosphere]\nmodel = { kind = \"homogeneous\", density = 1, colour = 2 }\n",
        5,
        55,
        "atmosphere.model.colour",
        "unknown field `colour`",
    );
    check(
        "[atmosphere]\nmodl = 1\n",
        5,
        1,
        "atmosphere",
        "unknown field `modl`",
    );
    check(
        "[[object]]\nkind = \"cube\"\n",
        5,
        8,
        "object[0].kind",
        "unknown object kind `cube`",
    );
}

#[test]
fn wrong_types_are_errors_at_the_value() {
    check(
        "[image]\nwidth = \"wide\"\n",
        5,
        9,
        "image.width",
        "invalid type",
    );
    check(
        "[[object]]\nkind = \"sphere\"\nradius = [1]\n",
        6,
        10,
        "object[0].radius",
        "invalid type",
    );
    check(
        "[[object]]\nkind = \"sphere\"\nradius = 1\ncenter = [0, 0]\n",
        7,
        10,
        "object[0].center",
        "length 2",
    );
}

#[test]
fn invalid_values_are_errors_with_the_library_messages() {
    check(
        "[[object]]\nkind = \"sphere\"\nradius = -1\n",
        6,
        10,
        "object[0].radius",
        "> 0, got -1",
    );
    check(
        "[atmosphere]\nmodel = { kind = \"exponential_mist\", density = 0.02, falloff = -0.5 }\n",
        5,
        64,
        "atmosphere.model.falloff",
        "`falloff` must be > 0, got -0.5",
    );
    check(
        "[[atmosphere]]\nmodel = { kind = \"sum\", layers = [\n  { kind = \"homogeneous\", density = 1 },\n  { kind = \"homogeneous\", density = -1 } ] }\n",
        7,
        37,
        "atmosphere[0].model.layers[1].density",
        "`layers[1].density` must be ≥ 0, got -1",
    );
    check(
        "[atmosphere]\nmodel = { kind = \"homogeneous\", density = 1 }\nscattering = { kind = \"haze\", extinction = [1, -2, 3] }\n",
        6,
        44,
        "atmosphere.scattering.extinction",
        "haze `extinction` must be finite and ≥ 0",
    );
    check(
        "[atmosphere]\nmodel = { kind = \"homogeneous\", density = 1 }\nmethod = { kind = \"bounded\", epsilon = 2 }\n",
        6,
        40,
        "atmosphere.method.epsilon",
        "`epsilon` must be",
    );
    check(
        "[atmosphere]\nmodel = { kind = \"exponential_radial\", density = 1, falloff = 1, radius = 1 }\n",
        5,
        9,
        "atmosphere.model",
        "no closed-form optical depth",
    );
    check(
        "[[light]]\nkind = \"distant\"\ndirection = [0, 0, 0]\n",
        6,
        13,
        "light[0].direction",
        "non-zero",
    );
    check(
        "[image]\nsamples = 0\n",
        5,
        11,
        "image.samples",
        "from 1 to 4096",
    );
    check(
        "[image]\noutput = \"x.jpg\"\n",
        5,
        10,
        "image.output",
        ".png or .exr",
    );
    check(
        "[[object]]\nkind = \"wall\"\ncorner = [0, 0, 0]\nedge_u = [1, 0, 0]\nedge_v = [2, 0, 0]\n",
        8,
        10,
        "object[0].edge_v",
        "parallel",
    );
    check(
        "[background]\ncolor = [0, nan, 0]\n",
        5,
        9,
        "background.color",
        "finite channels",
    );
}

#[test]
fn camera_problems_point_at_the_camera_key() {
    let e = Scene::from_toml(
        "[camera]\nposition = [0, 0, 1]\nlook_at = [0, 0, 1]\n",
        "cam.toml",
    )
    .unwrap_err();
    assert_eq!(
        (e.line, e.column, e.key.as_str()),
        (3, 11, "camera.look_at"),
        "{e}"
    );
    let e = Scene::from_toml(
        "[camera]\nposition = [0, 0, 1]\nlook_at = [0, 1, 1]\nfov = 180\n",
        "cam.toml",
    )
    .unwrap_err();
    assert_eq!(
        (e.line, e.column, e.key.as_str()),
        (4, 7, "camera.fov"),
        "{e}"
    );
    let e = Scene::from_toml("[image]\nwidth = 3\n", "cam.toml").unwrap_err();
    assert!(e.message.contains("missing field `camera`"), "{e}");
    let e = Scene::from_toml("[camera\n", "cam.toml").unwrap_err();
    assert_eq!((e.line, e.column), (1, 8), "{e}");
}

#[test]
fn a_bounded_method_without_epsilon_takes_the_documented_default() {
    let src = format!(
        "{CAMERA}[atmosphere]\nmodel = {{ kind = \"homogeneous\", density = 1 }}\nmethod = {{ kind = \"bounded\" }}\n"
    );
    let scene = Scene::from_toml(&src, "m.toml").unwrap();
    assert_eq!(
        scene.atmospheres[0].method(),
        aerial::depth::Method::Bounded {
            epsilon: 1.0 / 512.0
        }
    );
    // And an ε out of range is an error at its key.
    let src = src.replace("\"bounded\"", "\"bounded\", epsilon = 2.0");
    let e = Scene::from_toml(&src, "m.toml").unwrap_err();
    assert_eq!(
        (e.line, e.key.as_str()),
        (6, "atmosphere.method.epsilon"),
        "{e}"
    );
}

#[test]
fn the_example_in_the_scene_format_document_reads() {
    let doc = include_str!("../../../docs/scene-format.md");
    let example = doc
        .split("```toml\n")
        .nth(1)
        .and_then(|rest| rest.split("```").next())
        .expect("a toml example");
    let scene = Scene::from_toml(example, "scene-format.md").unwrap();
    assert_eq!(
        (scene.image.width, scene.image.height, scene.image.samples),
        (640, 360, 4)
    );
    assert_eq!(
        (
            scene.lights.len(),
            scene.objects.len(),
            scene.atmospheres.len()
        ),
        (1, 2, 1)
    );
}

#[test]
fn defaults_are_the_documented_ones() {
    let scene = Scene::from_toml(CAMERA, "min.toml").unwrap();
    assert_eq!(
        (scene.image.width, scene.image.height, scene.image.samples),
        (640, 360, 4)
    );
    assert_eq!(
        (
            scene.image.exposure,
            scene.image.seed,
            scene.image.output.clone()
        ),
        (1.0, 0, None)
    );
    assert_eq!(scene.view.fov, 45.0);
    assert_eq!(scene.view.up, aerial::DVec3::Z);
    assert_eq!(scene.background, aerial::DVec3::ZERO);
    assert_eq!(scene.ambient, aerial::DVec3::splat(0.05));
    let src = format!("{CAMERA}[atmosphere]\nmodel = {{ kind = \"homogeneous\", density = 1 }}\n");
    let a = &Scene::from_toml(&src, "a.toml").unwrap().atmospheres[0];
    assert_eq!(a.method(), aerial::depth::Method::ClosedForm);
    assert_eq!(a.haze(), aerial::scatter::Haze::default());
}

#[test]
fn planet_errors_point_at_the_planet_key() {
    let planet = "[[object]]\nkind = \"planet\"\n";
    check(
        &format!("{planet}resolution = 8\namplitude = 0.4\n"),
        7,
        13,
        "object[0].amplitude",
        "planet `amplitude` times the fractal's bound must be less than half the radius, got 0.4",
    );
    check(
        &format!("{planet}resolution = 8\nfractal = {{ kind = \"fbm\", octaves = 40 }}\n"),
        7,
        37,
        "object[0].fractal.octaves",
        "planet `fractal.octaves` must be in (0, 30], got 40",
    );
    check(
        &format!("{planet}resolution = 2000\n"),
        6,
        14,
        "object[0].resolution",
        "must be in [1, 1024]",
    );
    check(
        &format!("{planet}sea_level = \"high\"\n"),
        6,
        13,
        "object[0].sea_level",
        "invalid type",
    );
    check(
        &format!("{planet}mountains = 3\n"),
        6,
        1,
        "object[0]",
        "unknown field `mountains`",
    );
    let ok = format!(
        "{CAMERA}{planet}resolution = 4\nsea_level = 0.01\nfractal = {{ kind = \"hybrid\", seed = 3 }}\n"
    );
    Scene::from_toml(&ok, "ok.toml").unwrap();
}

/// Errors inside the second of several lights (and inside a second object and
/// atmosphere) name the entry's index: the whole message, file:line:col included.
#[test]
fn errors_in_array_entries_name_their_index() {
    let shown = |body: &str| error(body).to_string();
    let light = "[[light]]\nkind = \"distant\"\ndirection = [0, 0, 1]\n";
    assert_eq!(
        shown(&format!(
            "{light}[[light]]\nkind = \"distant\"\ndirection = [0, 0, 1]\nintensity = -2\n"
        )),
        "bad.toml:10:13: `light[1].intensity`: must be a finite number ≥ 0, got -2"
    );
    let object = "[[object]]\nkind = \"sphere\"\nradius = 1\n";
    assert_eq!(
        shown(&format!(
            "{object}[[object]]\nkind = \"sphere\"\nradius = -1\n"
        )),
        "bad.toml:9:10: `object[1].radius`: must be a finite number > 0, got -1"
    );
    let atmosphere = "[[atmosphere]]\nmodel = { kind = \"homogeneous\", density = 1 }\n";
    assert_eq!(
        shown(&format!(
            "{atmosphere}[[atmosphere]]\nmodel = {{ kind = \"homogeneous\", density = -1 }}\n"
        )),
        "bad.toml:7:43: `atmosphere[1].model.density`: `density` must be ≥ 0, got -1 (in homogeneous)"
    );
}

/// Inside a table tagged by `kind` serde's error names no field (it reads the table
/// whole); the reader finds the one value the message names in the source, and points at
/// it by its key. Where two values match, it keeps the whole table rather than guess.
#[test]
fn wrong_types_inside_tagged_tables_point_at_their_field() {
    check(
        "[atmosphere]\nmodel = { kind = \"homogeneous\", density = \"thick\" }\n",
        5,
        43,
        "atmosphere.model.density",
        "invalid type: string \"thick\", expected a number",
    );
    check(
        "[atmosphere]\nmodel = { kind = \"sum\", layers = [{ kind = \"homogeneous\", density = 0.1 }, { kind = \"homogeneous\", density = \"x\" }] }\n",
        5,
        110,
        "atmosphere.model.layers[1].density",
        "expected a number",
    );
    check(
        "[[object]]\nkind = \"terrain\"\nfractal = { kind = \"ridged\", octaves = \"many\" }\n",
        6,
        40,
        "object[0].fractal.octaves",
        "expected a number",
    );
    check(
        "[atmosphere]\nmodel = { kind = \"homogeneous\", density = 0.1 }\nmethod = { kind = \"fixed\", steps = 1.5 }\n",
        6,
        36,
        "atmosphere.method.steps",
        "expected a whole number",
    );
    // Matched by value and kind, not by spelling: the string "0.5" (escaped) is the
    // falloff, not the number 0.5 beside it.
    check(
        "[atmosphere]\nmodel = { kind = \"exponential_mist\", density = 0.5, falloff = \"0\\u002E5\" }\n",
        5,
        63,
        "atmosphere.model.falloff",
        "invalid type: string \"0.5\"",
    );
    check(
        "[atmosphere]\nmodel = { kind = \"exponential_mist\", density = \"x\", falloff = \"x\" }\n",
        5,
        9,
        "atmosphere.model",
        "invalid type",
    );
}

#[test]
fn a_duplicate_key_or_table_is_named() {
    check(
        "[image]\nwidth = 4\nwidth = 5\n",
        6,
        1,
        "image.width",
        "duplicate key `width`",
    );
    check(
        "[[light]]\nkind = \"distant\"\n[[light]]\nkind = \"distant\"\nkind = \"distant\"\n",
        8,
        1,
        "light[1].kind",
        "duplicate key `kind`",
    );
    let twice = error("[image]\nwidth = 3\n[image]\nheight = 4\n").to_string();
    assert!(
        twice.ends_with("duplicate table `image`: a table is written once"),
        "{twice}"
    );
    check(
        "[atmosphere]\nmodel = { kind = \"homogeneous\", density = 0.1 }\n[[atmosphere]]\nmodel = { kind = \"homogeneous\", density = 0.1 }\n",
        6,
        3,
        "",
        "duplicate table `atmosphere`: `[atmosphere]` and `[[atmosphere]]` do not mix",
    );
    check(
        "[atmosphere]\n[atmosphere.model]\nkind = \"homogeneous\"\ndensity = 0.1\n[atmosphere.model]\nkind = \"homogeneous\"\n",
        8,
        13,
        "",
        "duplicate table `atmosphere.model`",
    );
}

#[test]
fn single_scattering_and_table_errors_point_at_their_key() {
    const MIST: &str = "model = { kind = \"exponential_mist\", density = 0.02, falloff = 0.5 }\n";
    check(
        &format!(
            "[atmosphere]\n{MIST}method = {{ kind = \"bounded\" }}\nscattering = {{ kind = \"single_scattering\", exposure = -1 }}\n"
        ),
        7,
        55,
        "atmosphere.scattering.exposure",
        "must be finite and ≥ 0",
    );
    check(
        &format!(
            "[atmosphere]\n{MIST}method = {{ kind = \"bounded\" }}\nscattering = {{ kind = \"single_scattering\", step = {{ kind = \"adaptive\", tolerance = 1.0 }} }}\n"
        ),
        7,
        84,
        "atmosphere.scattering.step.tolerance",
        "must be in [1e-8, 0.5]",
    );
    check(
        &format!("[atmosphere]\n{MIST}transmittance = \"table\"\n"),
        6,
        17,
        "atmosphere.transmittance",
        "a `haze` has none",
    );
    // The table `auto` builds for the physical sky: its error is the sky's `epsilon`'s,
    // foreseen from the error's fall (in about a second), not after minutes of building.
    check(
        "[atmosphere]\nscattering = { kind = \"physical\", epsilon = 1e-5 }\n",
        5,
        45,
        "atmosphere.scattering.epsilon",
        "the transmittance table cannot meet epsilon = 1e-5",
    );
}

/// Rust writes 1e300 as 301 digits and −1e−30 with 29 zeros; messages write them short.
#[test]
fn extreme_values_are_written_short_in_messages() {
    let e = error("[[object]]\nkind = \"sphere\"\nradius = -1e-30\n");
    assert!(e.message.ends_with("got -1e-30"), "{e}");
    let e = error("[[object]]\nkind = \"terrain\"\nheight_scale = 1e300\n");
    assert!(e.message.ends_with("got 1e300"), "{e}");
    // Ordinary numbers stay as they are.
    let e = error("[[object]]\nkind = \"sphere\"\nradius = -1.5\n");
    assert!(e.message.ends_with("got -1.5"), "{e}");
}

/// A `bounded` haze whose ratios are too far apart to certify per channel is refused at
/// the haze's `extinction`, where it was written (the error named the method's key).
#[test]
fn a_bounded_haze_too_spread_to_certify_names_its_extinction() {
    let src = "[camera]\nposition = [0, 0, 1]\nlook_at = [0, 1, 1]\n\n[atmosphere]\nmodel = { kind = \"homogeneous\", density = 0.1 }\nmethod = { kind = \"bounded\", epsilon = 0.002 }\nscattering = { kind = \"haze\", extinction = [1e-9, 1.0, 1.0] }\n";
    let e = Scene::from_toml(src, "s.toml").unwrap_err();
    assert_eq!(e.key, "atmosphere.scattering.extinction", "{e}");
    assert_eq!((e.line, e.column), (8, 44), "{e}");
    // By the closed form it renders as before (nothing to certify).
    let src = src.replace(
        "kind = \"bounded\", epsilon = 0.002",
        "kind = \"closed_form\"",
    );
    assert!(Scene::from_toml(&src, "s.toml").is_ok());
}

/// Every fixed-length array of a scene refuses extra elements, as it refuses missing ones
/// (toml leaves the elements past the third unread, and serde's own arrays and glam's
/// vectors do not look: `[1, 1, 1, "x"]` used to read as `[1, 1, 1]`). Each case writes
/// one array with a fourth (fifth for `extent`) element, marked by the value 9.5 found
/// nowhere else, and the error must point at that array with its key. Checked against
/// the source text itself: the line and column are those of the array's `[`.
#[test]
fn arrays_with_extra_elements_are_errors_at_the_array() {
    let camera_with = |field: &str, v: &str| {
        let mut c = String::from("[camera]\n");
        for (k, d) in [
            ("position", "[0, 0, 1]"),
            ("look_at", "[0, 1, 1]"),
            ("up", "[0, 0, 1]"),
        ] {
            c += &format!("{k} = {}\n", if k == field { v } else { d });
        }
        c
    };
    let cases: Vec<(String, &str)> = vec![
        (camera_with("position", "[0, 0, 1, 9.5]"), "camera.position"),
        (camera_with("look_at", "[0, 1, 1, 9.5]"), "camera.look_at"),
        (camera_with("up", "[0, 0, 1, 9.5]"), "camera.up"),
        ("[background]\ncolor = [0, 0, 0, 9.5]\n".into(), "background.color"),
        ("[ambient]\ncolor = [0, 0, 0, \"9.5\"]\n".into(), "ambient.color"),
        (
            "[[light]]\nkind = \"distant\"\ndirection = [0, 0, 1, 9.5]\n".into(),
            "light[0].direction",
        ),
        (
            "[[light]]\nkind = \"distant\"\ndirection = [0, 0, 1]\ncolor = [1, 1, 1, 9.5]\n".into(),
            "light[0].color",
        ),
        (
            "[[object]]\nkind = \"plane\"\ncolor = [0.1, 0.2, 0.3, 9.5]\n".into(),
            "object[0].color",
        ),
        (
            "[[object]]\nkind = \"plane\"\nnormal = [0, 0, 1, 9.5]\n".into(),
            "object[0].normal",
        ),
        (
            "[[object]]\nkind = \"wall\"\ncorner = [0, 0, 0, 9.5]\nedge_u = [1, 0, 0]\nedge_v = [0, 0, 1]\n"
                .into(),
            "object[0].corner",
        ),
        (
            "[[object]]\nkind = \"sphere\"\nradius = 1\ncenter = [0, 0, 0, 9.5]\n".into(),
            "object[0].center",
        ),
        (
            "[[object]]\nkind = \"terrain\"\nresolution = 4\nextent = [0, 0, 1, 1, 9.5]\n".into(),
            "object[0].extent",
        ),
        (
            "[[object]]\nkind = \"terrain\"\nresolution = 4\nsnow = [1, 1, 1, 9.5]\n".into(),
            "object[0].snow",
        ),
        (
            "[[object]]\nkind = \"planet\"\nresolution = 1\nocean = [0, 0, 0.1, 9.5]\n".into(),
            "object[0].ocean",
        ),
        (
            "[[object]]\nkind = \"planet\"\nresolution = 1\ncenter = [0, 0, 0, 9.5]\n".into(),
            "object[0].center",
        ),
        (
            "[atmosphere]\nmodel = { kind = \"homogeneous\", density = 1 }\nscattering = { kind = \"haze\", extinction = [1, 2, 3, 9.5] }\n"
                .into(),
            "atmosphere.scattering.extinction",
        ),
        (
            "[atmosphere]\nmodel = { kind = \"homogeneous\", density = 1 }\nscattering = { kind = \"haze\", color = [1, 1, 1, 9.5] }\n"
                .into(),
            "atmosphere.scattering.color",
        ),
        (
            "[atmosphere]\nmodel = { kind = \"homogeneous\", density = 1 }\nscattering = { kind = \"single_scattering\", extinction = [1, 2, 3, 9.5] }\n"
                .into(),
            "atmosphere.scattering.extinction",
        ),
        (
            "[atmosphere]\nscattering = { kind = \"physical\", sun_irradiance = [1, 1, 1, 9.5] }\n".into(),
            "atmosphere.scattering.sun_irradiance",
        ),
        (
            "[atmosphere]\nscattering = { kind = \"physical\", center = [0, 0, 0, 9.5] }\n".into(),
            "atmosphere.scattering.center",
        ),
        (
            "[atmosphere]\nscattering = { kind = \"physical\", rayleigh = { scattering = [1e-6, 1e-6, 1e-6, 9.5] } }\n"
                .into(),
            "atmosphere.scattering.rayleigh.scattering",
        ),
        (
            "[atmosphere]\nscattering = { kind = \"physical\", ozone = { absorption = [0, 0, 0, 9.5] } }\n".into(),
            "atmosphere.scattering.ozone.absorption",
        ),
    ];
    for (body, key) in cases {
        let src = if body.starts_with("[camera]") {
            body.clone()
        } else {
            format!("{CAMERA}{body}")
        };
        let e = Scene::from_toml(&src, "bad.toml").expect_err(&src);
        let shown = e.to_string();
        let at = src.find("9.5").unwrap();
        let open = src[..at].rfind('[').unwrap();
        let line = src[..open].matches('\n').count() + 1;
        let column = open - src[..open].rfind('\n').map_or(0, |n| n + 1) + 1;
        assert!(
            shown.starts_with(&format!("bad.toml:{line}:{column}: ")),
            "{key}: {shown}"
        );
        assert_eq!(e.key, key, "{shown}");
        assert!(e.message.contains("invalid length"), "{shown}");
    }
}

/// `{ kind = "closed_form" }` takes no other key, as every other method refuses the keys
/// it does not take (it used to read `epsilon = 0.9, banana = [1]` without a word).
#[test]
fn the_closed_form_method_refuses_any_other_key() {
    let model = "model = { kind = \"homogeneous\", density = 1 }";
    check(
        &format!("[atmosphere]\n{model}\nmethod = {{ kind = \"closed_form\", epsilon = 0.9 }}\n"),
        6,
        44,
        "atmosphere.method.epsilon",
        "unknown field `epsilon`, there are no fields",
    );
    check(
        &format!("[atmosphere]\n{model}\nmethod = {{ kind = \"bounded\", steps = 4 }}\n"),
        6,
        38,
        "atmosphere.method.steps",
        "unknown field `steps`, expected `epsilon`",
    );
}

/// Inside a tagged table (a fractal, a model) serde's errors come after buffering, with
/// the whole table's span: an out-of-range value and a wrong-length array are found by
/// their value or length and named exactly (they named the table), as wrong types were.
#[test]
fn an_out_of_range_value_or_wrong_length_inside_a_tagged_table_is_named() {
    check(
        "[[object]]\nkind = \"terrain\"\nresolution = 4\nfractal = { kind = \"fbm\", seed = 4294967296 }\n",
        7,
        34,
        "object[0].fractal.seed",
        "expected a whole number in [0, 4294967295]",
    );
    check(
        "[atmosphere]\nmodel = { kind = \"gaussian_radial\", density = 1, falloff = 1, center = [0, 0] }\n",
        5,
        72,
        "atmosphere.model.center",
        "invalid length 2, expected an array of length 3",
    );
    check(
        "[atmosphere]\nmodel = { kind = \"sum\", layers = [{ kind = \"exponential_mist\", density = 1, falloff = 1, up = [0, 0, 1, 0] }] }\n",
        5,
        95,
        "atmosphere.model.layers[0].up",
        "invalid length 4",
    );
}
