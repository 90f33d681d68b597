//! `aerial render` and `aerial scenes`, run as the real binary.

mod common;

use common::{aerial, stderr};

#[test]
fn scenes_lists_the_builtins_and_shows_their_toml() {
    let dir = tempfile::tempdir().unwrap();
    let out = aerial(dir.path(), &["scenes"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let list = String::from_utf8(out.stdout).unwrap();
    for name in [
        "planes",
        "landscape",
        "planet",
        "mandala",
        "planet-shadowed",
        "sunset",
        "godrays",
        "earth-from-space",
    ] {
        assert!(
            list.lines().any(|l| l.starts_with(name)),
            "{name} missing from\n{list}"
        );
    }
    let out = aerial(dir.path(), &["scenes", "show", "planes"]);
    assert!(out.status.success());
    let toml = String::from_utf8(out.stdout).unwrap();
    assert!(
        toml.contains("[camera]") && toml.contains("exponential_mist"),
        "{toml}"
    );
    // What `show` prints is a scene file that renders.
    std::fs::write(dir.path().join("mine.toml"), &toml).unwrap();
    let out = aerial(
        dir.path(),
        &[
            "render",
            "mine.toml",
            "-o",
            "mine.png",
            "--width",
            "20",
            "--height",
            "10",
            "--samples",
            "1",
        ],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(
        image::open(dir.path().join("mine.png"))
            .unwrap()
            .into_rgb8()
            .dimensions(),
        (20, 10)
    );

    let out = aerial(dir.path(), &["scenes", "show", "nowhere"]);
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("no built-in scene `nowhere`"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn render_writes_png_and_exr_and_reports_time_and_rays_per_second() {
    let dir = tempfile::tempdir().unwrap();
    let out = aerial(
        dir.path(),
        &[
            "render",
            "planet",
            "-o",
            "p.png",
            "--width",
            "32",
            "--height",
            "18",
            "--samples",
            "2",
            "--threads",
            "2",
        ],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains("32×18") && err.contains("rays/s") && err.contains(" s:"),
        "{err}"
    );
    assert!(
        out.stdout.is_empty(),
        "no progress bar or chatter on stdout"
    );
    assert!(
        !err.contains('\r'),
        "no progress bar when stderr is not a terminal: {err:?}"
    );
    assert_eq!(
        image::open(dir.path().join("p.png"))
            .unwrap()
            .into_rgb8()
            .dimensions(),
        (32, 18)
    );

    let out = aerial(
        dir.path(),
        &[
            "render",
            "mandala",
            "-o",
            "m.exr",
            "--width",
            "8",
            "--height",
            "4",
            "--samples",
            "1",
        ],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let bytes = std::fs::read(dir.path().join("m.exr")).unwrap();
    assert_eq!(
        &bytes[..4],
        &[0x76, 0x2f, 0x31, 0x01],
        "OpenEXR magic number"
    );
}

#[test]
fn same_picture_whatever_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    for threads in ["1", "2"] {
        let name = format!("t{threads}.png");
        let out = aerial(
            dir.path(),
            &[
                "render",
                "planes",
                "-o",
                &name,
                "--width",
                "40",
                "--height",
                "24",
                "--samples",
                "4",
                "--threads",
                threads,
            ],
        );
        assert!(out.status.success(), "{}", stderr(&out));
    }
    assert_eq!(
        std::fs::read(dir.path().join("t1.png")).unwrap(),
        std::fs::read(dir.path().join("t2.png")).unwrap()
    );
}

#[test]
fn scene_file_errors_name_file_line_and_column_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bad.toml"),
        "[camera]\nposition = [0, 0, 1]\nlook_at = [0, 1, 1]\n\n[[object]]\nkind = \"sphere\"\nradius = -2\n",
    )
    .unwrap();
    let out = aerial(dir.path(), &["render", "bad.toml", "-o", "bad.png"]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.contains("bad.toml:7:10: `object[0].radius`: must be a finite number > 0, got -2"),
        "{err}"
    );
    assert!(!dir.path().join("bad.png").exists());

    let out = aerial(dir.path(), &["render", "no-such-scene"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("not a built-in scene"),
        "{}",
        stderr(&out)
    );

    let out = aerial(dir.path(), &["render", "planes", "-o", "x.jpg"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains(".png or .exr"), "{}", stderr(&out));

    let out = aerial(dir.path(), &["render", "planes", "--width", "0"]);
    assert!(!out.status.success());
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        names,
        ["bad.toml"],
        "nothing written, no temporary files left"
    );
}

#[test]
fn with_no_arguments_it_renders_the_default_landscape_to_aerial_png() {
    let dir = tempfile::tempdir().unwrap();
    let out = aerial(dir.path(), &[]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("builtin:landscape"),
        "{}",
        stderr(&out)
    );
    let img = image::open(dir.path().join("aerial.png"))
        .unwrap()
        .into_rgb8();
    assert_eq!(img.dimensions(), (960, 540));
}
