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

/// The same files byte for byte, PNG and EXR, at 1 and 2 render threads and from run to
/// run (the EXR's blocks were written in the order the encoder's own threads finished
/// them, which `--threads` does not set: a different file each run).
#[test]
fn same_picture_whatever_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    for (threads, name) in [
        ("1", "t1.png"),
        ("2", "t2.png"),
        ("1", "t1.exr"),
        ("2", "t2.exr"),
        ("2", "again.exr"),
    ] {
        let out = aerial(
            dir.path(),
            &[
                "render",
                "planes",
                "-o",
                name,
                // Large enough for many EXR blocks (64 tiles of 64², as it was).
                "--width",
                "512",
                "--height",
                "512",
                "--samples",
                "4",
                "--threads",
                threads,
            ],
        );
        assert!(out.status.success(), "{}", stderr(&out));
    }
    let read = |name: &str| std::fs::read(dir.path().join(name)).unwrap();
    assert_eq!(read("t1.png"), read("t2.png"));
    assert_eq!(read("t1.exr"), read("t2.exr"));
    assert_eq!(read("t2.exr"), read("again.exr"));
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

/// The size limits and the output are checked once the image settings are read, before
/// the objects and atmospheres are built: a scene whose object is wrong, asked for a
/// `.jpg` or an oversized frame, gets the request's error, not the object's (it was built
/// first, so a slow terrain or table cost its whole time before a typo in `-o` showed).
#[test]
fn the_request_is_checked_before_the_scene_is_built() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bad-object.toml"),
        "[camera]\nposition = [0, 0, 1]\nlook_at = [0, 1, 1]\n\n[[object]]\nkind = \"sphere\"\nradius = -2\n",
    )
    .unwrap();
    let out = aerial(dir.path(), &["render", "bad-object.toml", "-o", "x.jpg"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains(".png or .exr"), "{}", stderr(&out));
    assert!(!stderr(&out).contains("radius"), "{}", stderr(&out));
    let out = aerial(
        dir.path(),
        &[
            "render",
            "bad-object.toml",
            "--width",
            "60000",
            "--height",
            "60000",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--max-pixels"), "{}", stderr(&out));
    let out = aerial(
        dir.path(),
        &["render", "bad-object.toml", "-o", "no/such/folder/x.png"],
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(!stderr(&out).contains("radius"), "{}", stderr(&out));
    // With a good request the object's own error is reported as before.
    let out = aerial(dir.path(), &["render", "bad-object.toml", "-o", "x.png"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("bad-object.toml:7:10"),
        "{}",
        stderr(&out)
    );
}

/// A folder named like a built-in does not hide it; a file named like one is read, with a
/// note; `builtin:NAME` is the built-in whatever files there are, and plain `aerial`
/// always renders the built-in default.
#[test]
fn names_that_are_both_a_file_and_a_built_in() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("planes")).unwrap();
    let small = ["--width", "16", "--height", "9", "--samples", "1"];
    let run = |args: &[&str]| aerial(dir.path(), &[args, &small[..]].concat());
    let out = run(&["render", "planes", "-o", "a.png"]);
    assert!(
        out.status.success(),
        "a folder hid the built-in: {}",
        stderr(&out)
    );
    std::fs::write(
        dir.path().join("landscape"),
        "[camera]\nposition = [0, 0, 1]\nlook_at = [0, 1, 1]\n",
    )
    .unwrap();
    let out = run(&["render", "landscape", "-o", "file.png"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("not the built-in"),
        "{}",
        stderr(&out)
    );
    assert!(stderr(&out).contains("landscape: 16×9"), "{}", stderr(&out));
    let out = run(&["render", "builtin:landscape", "-o", "builtin.png"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("builtin:landscape: 16×9"),
        "{}",
        stderr(&out)
    );
    assert_ne!(
        std::fs::read(dir.path().join("file.png")).unwrap(),
        std::fs::read(dir.path().join("builtin.png")).unwrap()
    );
    let out = run(&["render", "builtin:nothing"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("not a built-in scene"),
        "{}",
        stderr(&out)
    );
}

/// A scene path that is not a short text file is refused without reading it all
/// (`/dev/zero` grew until memory ran out), and text that is not UTF-8 is placed.
#[test]
fn huge_and_binary_scene_files_are_refused_with_a_reason() {
    let dir = tempfile::tempdir().unwrap();
    if std::path::Path::new("/dev/zero").exists() {
        let out = aerial(dir.path(), &["render", "/dev/zero"]);
        assert_eq!(out.status.code(), Some(2));
        assert!(stderr(&out).contains("larger than"), "{}", stderr(&out));
    }
    std::fs::write(
        dir.path().join("latin1.toml"),
        b"[image]\nwidth = 16 # caf\xe9\n",
    )
    .unwrap();
    let out = aerial(dir.path(), &["render", "latin1.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("not valid UTF-8 at line 2, byte 17"),
        "{}",
        stderr(&out)
    );
}

/// Small things a newcomer met: `-o .png` is a PNG (the standard library sees no
/// extension in it), an output that is the scene file itself is refused before it is
/// overwritten, an unwritable folder is named without the temporary file's random name,
/// and the last line says what its ray count holds and how long writing took.
#[test]
fn output_names_the_newcomer_met() {
    let dir = tempfile::tempdir().unwrap();
    let small = ["--width", "8", "--height", "8", "--samples", "1"];
    let out = aerial(
        dir.path(),
        &[&["render", "planes", "-o", ".png"], &small[..]].concat(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(image::load_from_memory(&std::fs::read(dir.path().join(".png")).unwrap()).is_ok());
    assert!(
        stderr(&out).contains("rays, camera and shadow"),
        "{}",
        stderr(&out)
    );
    assert!(stderr(&out).contains("(written in "), "{}", stderr(&out));
    let scene = "[camera]\nposition = [0, 0, 1]\nlook_at = [0, 1, 1]\n";
    std::fs::write(dir.path().join("scene.png"), scene).unwrap();
    let out = aerial(dir.path(), &["render", "scene.png", "-o", "scene.png"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("is the scene file itself"),
        "{}",
        stderr(&out)
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("scene.png")).unwrap(),
        scene
    );
    // A folder no file can be created in, even by root (Linux's /sys).
    if std::path::Path::new("/sys").is_dir() {
        let out = aerial(
            dir.path(),
            &[&["render", "planes", "-o", "/sys/x.png"], &small[..]].concat(),
        );
        assert_eq!(out.status.code(), Some(1));
        assert!(
            stderr(&out).contains("cannot create a file in `/sys`: "),
            "{}",
            stderr(&out)
        );
        assert!(!stderr(&out).contains(".aerial-"), "{}", stderr(&out));
    }
}
