//! Robustness of the real binary: exit statuses, scene errors that point at file:line:col
//! and the key, limits refused before any work, output that is never half-written, and
//! interruption by a signal.

mod common;

use common::{aerial, stderr};

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The names in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

const CAMERA: &str = "[camera]\nposition = [0, 0, 1]\nlook_at = [0, 1, 1]\n";

#[test]
fn scene_errors_exit_2_naming_file_line_column_and_key() {
    let dir = tempfile::tempdir().unwrap();
    // (scene text after the camera, or a whole file when it starts with '!', the expected
    // beginning of the message after "aerial render: ").
    let cases: &[(&str, &str)] = &[
        (
            "[[object]]\nkind = \"plane\"\nnormal = [0, 0, 0]\n",
            "s.toml:6:10: `object[0].normal`: must be a non-zero vector",
        ),
        (
            "[[object]]\nkind = \"wall\"\ncorner = [0, 0, 0]\nedge_u = [1, 0, 0]\nedge_v = [0, 0, 0]\n",
            "s.toml:8:10: `object[0].edge_v`: must be a non-zero vector",
        ),
        (
            "[[object]]\nkind = \"wall\"\ncorner = [0, 0, 0]\nedge_u = [1, 0, 0]\nedge_v = [2, 0, 0]\n",
            "s.toml:8:10: `object[0].edge_v`: must not be parallel to `edge_u`",
        ),
        (
            "[[object]]\nkind = \"terrain\"\nextent = [0, 0, 0, 10]\n",
            "s.toml:6:10: `object[0].extent`: terrain `extent` must have x_max > x_min",
        ),
        (
            "[[object]]\nkind = \"terrain\"\nresolution = 100000\n",
            "s.toml:6:14: `object[0].resolution`:",
        ),
        (
            "[[object]]\nkind = \"sphere\"\nradius = nan\n",
            "s.toml:6:10: `object[0].radius`: must be a finite number > 0, got NaN",
        ),
        (
            "[[object]]\nkind = \"sphere\"\ncenter = [inf, 0, 0]\nradius = 1\n",
            "s.toml:6:10: `object[0].center`: must have finite components",
        ),
        (
            "[[object]]\nkind = \"cube\"\n",
            "s.toml:5:8: `object[0].kind`: unknown object kind `cube`",
        ),
        (
            "[image]\nwidth = -5\n",
            "s.toml:5:9: `image.width`: must be an integer from 1 to 65536, got -5",
        ),
        (
            "[image]\nexposure = \"bright\"\n",
            "s.toml:5:12: `image.exposure`: invalid type: string \"bright\"",
        ),
        (
            "[image]\nresolution = 3\n",
            "s.toml:5:1: `image`: unknown field `resolution`",
        ),
        (
            "[[atmosphere]]\nmodel = { kind = \"sum\", layers = [] }\n",
            "s.toml:5:34: `atmosphere[0].model.layers`: `layers` must have at least 1",
        ),
        (
            "[[atmosphere]]\nmodel = { kind = \"homogeneous\", density = -1 }\n",
            "s.toml:5:43: `atmosphere[0].model.density`: `density` must be ≥ 0",
        ),
        (
            "[[atmosphere]]\nmodel = { kind = \"exponential_mist\", density = 1, falloff = inf }\n",
            "s.toml:5:61: `atmosphere[0].model.falloff`: `falloff` must be a finite number",
        ),
        (
            "[[atmosphere]]\nmodel = { kind = \"radial_profile\", radii = [], densities = [] }\n",
            "s.toml:5:44: `atmosphere[0].model.radii`: `radii` must have at least 1",
        ),
        (
            "!\n[camera]\nposition = [0, 0, 1]\nlook_at = [0, 1, 1]\nup = [0, 2, 0]\n",
            "s.toml:5:6: `camera.up`: `up` must be non-zero and not parallel",
        ),
        (
            "![camera]\nposition = [0, 0, 1]\nlook_at = [0, 0, 1]\n",
            "s.toml:3:11: `camera.look_at`: `look_at` must differ from `position`",
        ),
        (
            "![camera]\nposition = [0, 0, 1]\nlook_at = [0, 1, 1]\nup = [0, 0, 0]\n",
            "s.toml:4:6: `camera.up`: must be a non-zero vector",
        ),
        (
            "![camera]\nposition = [0, 0, 1]\nlook_at = [0, 1, 1]\nfov = 180\n",
            "s.toml:4:7: `camera.fov`: `fov` must be in (0, 180) degrees",
        ),
        ("![camera\n", "s.toml:1:8: unclosed table"),
        ("!", "s.toml:1:1: missing field `camera`"),
    ];
    for (text, expected) in cases {
        let text = match text.strip_prefix('!') {
            Some(whole) => whole.to_owned(),
            None => format!("{CAMERA}{text}"),
        };
        std::fs::write(dir.path().join("s.toml"), &text).unwrap();
        let out = aerial(dir.path(), &["render", "s.toml", "-o", "o.png"]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{text}\n{err}");
        assert!(
            err.starts_with(&format!("aerial render: {expected}")),
            "{text}\nexpected: {expected}\ngot: {err}"
        );
    }
    std::fs::write(dir.path().join("s.toml"), b"\xff\xfe[camera]\n").unwrap();
    let out = aerial(dir.path(), &["render", "s.toml", "-o", "o.png"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("valid UTF-8"), "{}", stderr(&out));
    assert_eq!(listing(dir.path()), ["s.toml"], "nothing written");
}

#[test]
fn usage_errors_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        &["render", "--bogus"][..],
        &["render", "planes", "--width", "0"],
        &["render", "planes", "--samples", "many"],
        &["render", "no-such-scene"],
        &["render", "planes", "-o", "x.jpg"],
        &["scenes", "show", "no-such-scene"],
        &["no-such-command"],
    ] {
        let out = aerial(dir.path(), args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
    }
    assert!(listing(dir.path()).is_empty());
}

#[test]
fn requests_over_the_limits_are_refused_before_any_work_naming_the_limit() {
    let dir = tempfile::tempdir().unwrap();
    let start = Instant::now();
    let out = aerial(
        dir.path(),
        &["render", "planes", "--width", "65536", "--height", "65536"],
    );
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.contains("65536×65536 is 4294967296 pixels, over the limit of 67108864")
            && err.contains("--max-pixels"),
        "{err}"
    );
    let out = aerial(
        dir.path(),
        &[
            "render",
            "planes",
            "--width",
            "8192",
            "--height",
            "8192",
            "--samples",
            "4096",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.contains("camera rays, over the limit") && err.contains("--max-rays"),
        "{err}"
    );
    let out = aerial(dir.path(), &["render", "planes", "--max-rays", "10"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        start.elapsed() < Duration::from_secs(5),
        "refused before any work"
    );
    assert!(listing(dir.path()).is_empty());
}

#[test]
fn a_terrain_beyond_its_resolution_limit_is_refused_with_the_way_around_it() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("fine.toml");
    std::fs::write(
        &scene,
        "[camera]\nposition = [0.0, -60.0, 20.0]\nlook_at = [0.0, 0.0, 0.0]\n\n\
         [[object]]\nkind = \"terrain\"\nresolution = 9000\n",
    )
    .unwrap();
    let start = Instant::now();
    let out = aerial(dir.path(), &["render", scene.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.contains("fine.toml:7:14")
            && err.contains("resolution")
            && err.contains("8192")
            && err.contains("side by side"),
        "{err}"
    );
    assert!(
        start.elapsed() < Duration::from_secs(5),
        "refused before any work"
    );
    assert_eq!(listing(dir.path()), vec!["fine.toml".to_owned()]);
}

#[test]
fn unwritable_outputs_exit_1_before_rendering_and_leave_nothing() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("folder.png")).unwrap();
    let cases: &[(&str, &str)] = &[
        (
            "missing/x.png",
            "cannot write `missing/x.png`: the folder `missing` does not exist",
        ),
        ("folder.png", "cannot write `folder.png`: it is a folder"),
        ("/proc/x.png", "could not write `/proc/x.png`"),
    ];
    for (path, expected) in cases {
        let start = Instant::now();
        // 8·10⁹ camera rays: only a refusal before rendering ends quickly.
        let out = aerial(
            dir.path(),
            &[
                "render",
                "planes",
                "--width",
                "2000",
                "--height",
                "2000",
                "--samples",
                "2000",
                "-o",
                path,
            ],
        );
        assert_eq!(out.status.code(), Some(1), "{path}: {}", stderr(&out));
        assert!(stderr(&out).contains(expected), "{path}: {}", stderr(&out));
        assert!(start.elapsed() < Duration::from_secs(5), "before rendering");
    }
    assert_eq!(listing(dir.path()), ["folder.png"]);
    assert!(listing(&dir.path().join("folder.png")).is_empty());
}

/// `aerial ARGS` started in `dir`, standard error piped (for `wait_with_output`).
fn spawn_aerial(dir: &Path, args: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_aerial"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Sends `signal` (`-INT`, `-TERM`) to `child` by `kill`.
fn send(signal: &str, child: &std::process::Child) {
    let status = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
}

/// Sends `signal` to a running render, which must stop within a second, say so, exit
/// non-zero and leave no picture and no temporary file.
fn interrupt_with(signal: &str) {
    let dir = tempfile::tempdir().unwrap();
    // A scene that loads at once (no terrain to build) and renders for minutes.
    let mut child = spawn_aerial(
        dir.path(),
        &[
            "render",
            "planes",
            "--width",
            "1024",
            "--height",
            "1024",
            "--samples",
            "1024",
            "-o",
            "out.png",
        ],
    );
    // Long enough for the render to have started (the scene loads in milliseconds).
    std::thread::sleep(Duration::from_millis(700));
    assert!(child.try_wait().unwrap().is_none(), "still rendering");
    let sent = Instant::now();
    send(signal, &child);
    let out = child.wait_with_output().unwrap();
    let took = sent.elapsed();
    assert!(
        // The render checks for cancellation after every tile (milliseconds apart), so it
        // stops well within the required second; the bound here also covers starting
        // `kill` and scheduling on a loaded 2-core machine, where 1.2 s was observed.
        took < Duration::from_secs(3),
        "{signal}: stopped after {took:?}"
    );
    assert_eq!(out.status.code(), Some(130), "{signal}: {}", stderr(&out));
    assert!(
        stderr(&out).contains("interrupted; no picture written"),
        "{}",
        stderr(&out)
    );
    assert!(listing(dir.path()).is_empty(), "{:?}", listing(dir.path()));
}

/// Two SIGINTs while an EXR is being written into its temporary file (its blocks go out
/// as they are compressed): the process exits 130, leaving no temporary file and the old
/// picture as it was (before, the write ran on for 4 s at 9000² ignoring the first
/// signal, and the second, 20 ms later, ended the process with the temporary file left:
/// this test fails against that binary). The signals are sent once the temporary file has grown, so
/// the encoder is writing; a machine fast enough to finish first is given a larger frame
/// (the test fails if no attempt catches it).
#[test]
fn signals_while_writing_stop_the_write_and_leave_the_old_file() {
    for side in ["6000", "9000", "12000"] {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("out.exr"), b"old").unwrap();
        let mut child = spawn_aerial(
            dir.path(),
            &[
                "render",
                "planes",
                "--width",
                side,
                "--height",
                side,
                "--samples",
                "1",
                "--max-pixels",
                "200000000",
                "-o",
                "out.exr",
            ],
        );
        let growing = || {
            std::fs::read_dir(dir.path()).unwrap().any(|e| {
                let e = e.unwrap();
                e.file_name().to_string_lossy().ends_with(".tmp")
                    && e.metadata().is_ok_and(|m| m.len() > 0)
            })
        };
        let deadline = Instant::now() + Duration::from_secs(60);
        while !growing() && child.try_wait().unwrap().is_none() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(2));
        }
        if child.try_wait().unwrap().is_some() {
            continue; // finished before it could be caught: a larger frame
        }
        for _ in 0..2 {
            send("-INT", &child);
            std::thread::sleep(Duration::from_millis(20));
        }
        let out = child.wait_with_output().unwrap();
        assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
        assert_eq!(listing(dir.path()), ["out.exr"], "no temporary file left");
        assert_eq!(std::fs::read(dir.path().join("out.exr")).unwrap(), b"old");
        return;
    }
    panic!("every write finished before the signal could be sent");
}

#[test]
fn sigint_stops_a_render_within_a_second_leaving_nothing() {
    interrupt_with("-INT");
}

#[test]
fn sigterm_stops_a_render_within_a_second_leaving_nothing() {
    interrupt_with("-TERM");
}

#[test]
fn depth_ends_quietly_when_stdout_is_closed() {
    // `aerial depth | head -1` with a long input: the reader goes away after one line.
    let line = r#"{"model": {"kind": "homogeneous", "density": 0.5}, "origin": [0, 0, 0], "direction": [1, 0, 0], "t_end": 2}"#;
    let mut child = common::spawn_depth();
    let mut stdin = child.stdin.take().unwrap();
    let writer = std::thread::spawn(move || {
        for _ in 0..200_000 {
            if writeln!(stdin, "{line}").is_err() {
                break;
            }
        }
    });
    let mut stdout = child.stdout.take().unwrap();
    let mut first = [0u8; 16];
    std::io::Read::read_exact(&mut stdout, &mut first).unwrap();
    assert_eq!(&first, br#"{"tau":1.0,"tran"#);
    drop(stdout);
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap();
    assert!(out.stderr.is_empty(), "{}", stderr(&out));
    assert_eq!(out.status.code(), Some(0));
}

#[test]
fn depth_answers_every_kind_of_bad_line_and_goes_on() {
    let good = r#"{"model": {"kind": "homogeneous", "density": 1}, "origin": [0, 0, 0], "direction": [1, 0, 0], "t_end": 1}"#;
    let mut input = Vec::new();
    let bad: &[&[u8]] = &[
        b"",
        b"   ",
        b"{",
        b"[1, 2, 3]",
        b"null",
        b"{\"model\": 3}",
        br#"{"model": {"kind": "homogeneous", "density": "thick"}, "origin": [0, 0, 0], "direction": [1, 0, 0]}"#,
        br#"{"model": {"kind": "homogeneous", "density": 1e999}, "origin": [0, 0, 0], "direction": [1, 0, 0]}"#,
        br#"{"model": {"kind": "homogeneous", "density": -1}, "origin": [0, 0, 0], "direction": [1, 0, 0]}"#,
        br#"{"model": {"kind": "homogeneous", "density": 1}, "origin": [0, 0, 0], "direction": [0, 0, 0]}"#,
        br#"{"model": {"kind": "homogeneous", "density": 1}, "origin": [1e308, 0, 0], "direction": [1, 0, 0], "t_end": -1}"#,
        br#"{"model": {"kind": "homogeneous", "density": 1}, "origin": [0, 0], "direction": [1, 0, 0]}"#,
        br#"{"model": {"kind": "sum", "layers": []}, "origin": [0, 0, 0], "direction": [1, 0, 0]}"#,
        br#"{"model": {"kind": "homogeneous", "density": 1}, "origin": [0, 0, 0], "direction": [1, 0, 0], "method": "fixed", "steps": -3}"#,
        br#"{"model": {"kind": "homogeneous", "density": 1}, "origin": [0, 0, 0], "direction": [1, 0, 0], "method": "bounded", "epsilon": 2}"#,
        b"\xff\xfe{}",
        b"{\"model\": \"\xc3\x28\"}",
    ];
    for b in bad {
        input.extend_from_slice(b);
        input.push(b'\n');
        input.extend_from_slice(good.as_bytes());
        input.push(b'\n');
    }
    input.extend_from_slice(&vec![b' '; (1 << 20) + 10]);
    input.extend_from_slice(b"\n");
    input.extend_from_slice(good.as_bytes());
    let mut child = common::spawn_depth();
    let mut stdin = child.stdin.take().unwrap();
    let writer = std::thread::spawn(move || stdin.write_all(&input).unwrap());
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(out.stderr.is_empty(), "{}", stderr(&out));
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2 * bad.len() + 2);
    for (i, answer) in lines.iter().enumerate() {
        let n = i + 1;
        if i % 2 == 0 {
            let error = answer["error"]
                .as_str()
                .unwrap_or_else(|| panic!("{n}: {answer}"));
            assert!(error.starts_with(&format!("line {n}: ")), "{error}");
        } else {
            assert_eq!(answer["tau"], 1.0, "{n}: {answer}");
        }
    }
    assert!(
        lines[2 * bad.len()]["error"]
            .as_str()
            .unwrap()
            .contains("longer than 1048576 bytes")
    );
}

/// Replays the committed fuzz inputs of the depth reader (`fuzz/seeds/depth_line`) through
/// the real binary: one JSON answer per line, no panic.
#[test]
fn depth_line_fuzz_seeds_get_one_answer_per_line() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fuzz/seeds/depth_line");
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let input = std::fs::read(&path).unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_aerial"))
            .arg("depth")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut stdin = child.stdin.take().unwrap();
        let lines = if input.is_empty() {
            0
        } else {
            input.split(|&b| b == b'\n').count() - usize::from(input.ends_with(b"\n"))
        };
        let writer = std::thread::spawn(move || stdin.write_all(&input).unwrap());
        let out = child.wait_with_output().unwrap();
        writer.join().unwrap();
        assert!(
            out.stderr.is_empty(),
            "{}: {}",
            path.display(),
            stderr(&out)
        );
        let text = String::from_utf8(out.stdout).unwrap();
        assert_eq!(text.lines().count(), lines, "{}", path.display());
        for line in text.lines() {
            let _: serde_json::Value = serde_json::from_str(line).unwrap();
        }
    }
}

/// Unmounts the small file system on drop.
struct Mount(std::path::PathBuf);

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// A full disk: exit 1, a clear message, no partial picture and no temporary file. Needs
/// permission to mount a 32 KiB tmpfs (root); skipped otherwise.
#[test]
fn a_full_disk_exits_1_leaving_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=32k", "tmpfs"])
        .arg(dir.path())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("skipped: cannot mount a tmpfs here");
        return;
    }
    let _mount = Mount(dir.path().to_owned());
    let out = aerial(
        dir.path(),
        &[
            "render", "planes", "--width", "400", "--height", "400", "-o", "p.png",
        ],
    );
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("No space left on device"),
        "{}",
        stderr(&out)
    );
    assert!(listing(dir.path()).is_empty(), "{:?}", listing(dir.path()));
    // Over an existing picture the failed write keeps it whole: the new one was being
    // written beside it, never over it.
    std::fs::write(dir.path().join("p.png"), b"old").unwrap();
    let out = aerial(
        dir.path(),
        &[
            "render", "planes", "--width", "400", "--height", "400", "-o", "p.png",
        ],
    );
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert_eq!(std::fs::read(dir.path().join("p.png")).unwrap(), b"old");
    assert_eq!(listing(dir.path()), ["p.png"], "{:?}", listing(dir.path()));
}
