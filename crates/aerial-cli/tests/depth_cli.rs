//! `aerial depth` run as a real process: answers against closed forms worked by hand,
//! one output line per input line in order, per-line errors, exit status.

mod common;

use std::io::Write;

fn run_depth(input: &[u8]) -> (Vec<serde_json::Value>, i32) {
    let mut child = common::spawn_depth();
    child.stdin.take().unwrap().write_all(input).unwrap();
    let out = child.wait_with_output().unwrap();
    let lines = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("every output line is JSON"))
        .collect();
    (lines, out.status.code().unwrap())
}

#[test]
fn answers_each_line_in_order_with_hand_worked_values() {
    // Homogeneous: τ = A·t = 0.1·5; the direction (1,1,1) is normalised so t is distance.
    // Level mist at altitude 1: τ = A·e^(−B)·t = 0.02·e^(−0.5)·100.
    // Gaussian through the centre, unbounded: τ = A·√π/√B = 3·√π/√200.
    let input = br#"{"model":{"kind":"homogeneous","density":0.1},"origin":[0,0,0],"direction":[1,1,1],"t_end":5}
{"model":{"kind":"exponential_mist","density":0.02,"falloff":0.5},"origin":[0,0,1],"direction":[0,3,0],"t_end":100,"method":"closed_form","epsilon":0.001}
{"model":{"kind":"gaussian_radial","density":3,"falloff":200,"center":[0,0,0]},"origin":[0,-2,0],"direction":[0,1,0],"t_end":null}
"#;
    let (lines, status) = run_depth(input);
    assert_eq!(status, 0);
    let expected = [
        0.5,
        2.0 * (-0.5f64).exp(),
        3.0 * std::f64::consts::PI.sqrt() / 200f64.sqrt(),
    ];
    assert_eq!(lines.len(), 3);
    for (line, want) in lines.iter().zip(expected) {
        let tau = line["tau"].as_f64().unwrap();
        assert!((tau - want).abs() <= 4e-16 * want, "{line} vs {want}");
        let t = line["transmittance"].as_f64().unwrap();
        assert!((t - (-want).exp()).abs() <= 1e-15, "{line}");
        assert_eq!(line["evaluations"], 0);
    }
}

#[test]
fn infinite_depth_is_null_with_zero_transmittance() {
    let input = br#"{"model":{"kind":"exponential_mist","density":1,"falloff":1},"origin":[0,0,0],"direction":[1,0,-0.1]}"#;
    let (lines, status) = run_depth(input);
    assert_eq!(status, 0);
    assert_eq!(
        lines[0],
        serde_json::json!({"tau": null, "transmittance": 0.0, "evaluations": 0})
    );
}

#[test]
fn bad_lines_get_an_error_naming_the_line_and_the_stream_goes_on() {
    let good = r#"{"model":{"kind":"homogeneous","density":1},"origin":[0,0,0],"direction":[1,0,0],"t_end":2}"#;
    let bad = [
        ("not json", "invalid JSON"),
        ("", "empty line"),
        (
            r#"{"model":{"kind":"homogeneous","density":1},"origin":[0,0,0]}"#,
            "missing field `direction`",
        ),
        (
            r#"{"model":{"kind":"homogeneous","density":-1},"origin":[0,0,0],"direction":[1,0,0]}"#,
            "`density` must be ≥ 0, got -1",
        ),
        (
            r#"{"model":{"kind":"fog"},"origin":[0,0,0],"direction":[1,0,0]}"#,
            "unknown variant `fog`",
        ),
        (
            r#"{"model":{"kind":"homogeneous","density":1},"origin":[0,0,0],"direction":[0,0,0]}"#,
            "direction must be non-zero",
        ),
        (
            r#"{"model":{"kind":"homogeneous","density":1},"origin":[0,0,0],"direction":[1,0,0],"t_end":-1}"#,
            "`t_end` must be ≥ 0 or null, got -1",
        ),
        (
            // Written short, as the library writes numbers (it was 303 characters).
            r#"{"model":{"kind":"homogeneous","density":1},"origin":[0,0,0],"direction":[1,0,0],"t_end":-1e-300}"#,
            "`t_end` must be ≥ 0 or null, got -1e-300",
        ),
        (
            r#"{"model":{"kind":"homogeneous","density":1},"origin":[0,0,0],"direction":[1,0,0],"method":"magic"}"#,
            "unknown method `magic`",
        ),
        (
            r#"{"model":{"kind":"homogeneous","density":1},"origin":[0,0,0],"direction":[1,0,0],"colour":1}"#,
            "unknown field `colour`",
        ),
        (
            r#"{"model":{"kind":"exponential_radial","density":1,"falloff":1,"radius":1},"origin":[0,0,0],"direction":[1,0,0]}"#,
            "no closed-form optical depth",
        ),
    ];
    let mut input = String::new();
    for (line, _) in &bad {
        input.push_str(line);
        input.push('\n');
        input.push_str(good);
        input.push('\n');
    }
    let (lines, status) = run_depth(input.as_bytes());
    assert_eq!(status, 1, "any error line makes the exit status 1");
    assert_eq!(lines.len(), 2 * bad.len());
    for (i, (_, wanted)) in bad.iter().enumerate() {
        let error = lines[2 * i]["error"]
            .as_str()
            .unwrap_or_else(|| panic!("{}", lines[2 * i]));
        assert!(
            error.starts_with(&format!("line {}: ", 2 * i + 1)),
            "{error}"
        );
        assert!(error.contains(wanted), "{error} should contain {wanted}");
        assert_eq!(
            lines[2 * i + 1]["tau"],
            2.0,
            "the stream goes on after an error"
        );
    }
}

#[test]
fn invalid_utf8_is_a_line_error() {
    let (lines, status) = run_depth(b"\xff\xfe\n");
    assert_eq!(status, 1);
    assert!(lines[0]["error"].as_str().unwrap().contains("UTF-8"));
}

#[test]
#[allow(clippy::excessive_precision)] // mpmath digits kept as printed
fn the_committed_example_file_answers_every_line() {
    let input = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/queries.jsonl"
    ))
    .unwrap();
    let (lines, status) = run_depth(&input);
    assert_eq!(status, 0);
    assert_eq!(lines.len(), input.iter().filter(|&&b| b == b'\n').count());
    assert!(lines.iter().all(|l| l.get("tau").is_some()));
    // The closed-form lines against τ worked out by hand and evaluated with mpmath at 30
    // digits: σ_o·L for the level mist ray, σ_o/(B·z_d) up to infinity, ∞ (null) down,
    // the Gaussian's A·e^(−B·r_c²)·√π/(2√B)·(erf(√B·s₁) − erf(√B·s₀)), A·L for the fog,
    // and the fog plus the mist, σ_o·(1 − e^(−B·z_d·L))/(B·z_d).
    let exact = [
        Some(1.213_061_319_425_266_847),
        Some(0.485_830_679_821_270_029),
        None,
        Some(0.744_064_145_771_650_605),
        Some(0.080_716_065_503_404_895_9),
        Some(0.5),
        Some(3.712_336_684_749_267_878),
    ];
    for (i, want) in exact.iter().enumerate() {
        let tau = lines[i]["tau"].as_f64();
        match want {
            Some(want) => {
                let got = tau.unwrap_or_else(|| panic!("line {}: {}", i + 1, lines[i]));
                assert!(
                    ((got - want) / want).abs() <= 1e-12,
                    "line {}: {got} vs {want}",
                    i + 1
                );
            }
            None => assert!(lines[i]["tau"].is_null(), "line {}: {}", i + 1, lines[i]),
        }
    }
    // The numerical lines count their evaluations and answer a finite positive τ.
    for line in &lines[exact.len()..] {
        let tau = line["tau"].as_f64().unwrap_or_else(|| panic!("{line}"));
        assert!(tau > 0.0 && tau.is_finite(), "{line}");
        assert!(
            line["evaluations"].as_u64().is_some_and(|n| n > 0),
            "{line}"
        );
    }
}

/// Chapman identity: σ = A·e^(−(r − R)/H) from the ground along the horizontal to infinity
/// has τ = A·H·x·eˣ·K₁(x), x = R/H; for R = 6360, H = 8: 282.838299200346026 per unit A
/// (mpmath `besselk`). A = 1/282.838… makes τ = 1.
#[test]
fn numerical_methods_answer_with_their_evaluation_counts() {
    let model = r#"{"kind":"exponential_radial","density":0.003535589072721933,"falloff":0.125,"radius":6360,"max_radius":7160}"#;
    let ray = r#""origin":[0,0,6360],"direction":[1,0,0]"#;
    let line = |method: &str| format!(r#"{{"model":{model},{ray},{method}}}"#);
    let input = [
        line(r#""method":"bounded""#),
        line(r#""method":"bounded","epsilon":1e-9"#),
        line(r#""method":"bounded_chapter","epsilon":0.01"#),
        line(r#""method":"reference","rel_tol":1e-12"#),
        line(r#""method":"fixed","steps":1000"#),
        line(r#""method":"march","k":35,"min_step":0.001,"max_step":1"#),
    ]
    .join("\n");
    let (lines, status) = run_depth(input.as_bytes());
    assert_eq!(status, 0, "{lines:?}");
    let t_true = (-1.0f64).exp();
    let t = |i: usize| lines[i]["transmittance"].as_f64().unwrap();
    let n = |i: usize| lines[i]["evaluations"].as_u64().unwrap();
    assert!((t(0) - t_true).abs() <= 1.0 / 512.0, "{}", lines[0]);
    assert!((t(1) - t_true).abs() <= 1e-9, "{}", lines[1]);
    assert!(n(1) > n(0) && n(0) > 0);
    assert!((t(2) - t_true).abs() <= 0.01, "{}", lines[2]);
    assert!(
        (lines[3]["tau"].as_f64().unwrap() - 1.0).abs() < 1e-10,
        "{}",
        lines[3]
    );
    assert_eq!(n(4), 1001, "fixed counts its N + 1 points");
    assert!(n(5) > 1 && lines[5]["tau"].as_f64().unwrap() > 0.5);
}

#[test]
fn method_parameters_are_checked() {
    let head = r#"{"model":{"kind":"homogeneous","density":1},"origin":[0,0,0],"direction":[1,0,0],"t_end":1,"#;
    let bad = [
        (r#""method":"fixed"}"#, "method `fixed` needs `steps`"),
        (
            r#""method":"bounded","steps":3}"#,
            "`steps` does not apply to method `bounded`",
        ),
        (
            r#""method":"bounded","epsilon":0.9}"#,
            "`epsilon` must be in [1e-9, 0.5]",
        ),
        (
            r#""method":"fixed","steps":0}"#,
            "`steps` must be in [1, 10⁹]",
        ),
        (
            r#""method":"march","min_step":-1}"#,
            "`min_step` must be finite and > 0",
        ),
        (
            r#""method":"reference","rel_tol":0}"#,
            "`rel_tol` must be in",
        ),
    ];
    let input: String = bad
        .iter()
        .map(|(tail, _)| format!("{head}{tail}\n"))
        .collect();
    let (lines, status) = run_depth(input.as_bytes());
    assert_eq!(status, 1);
    assert_eq!(lines.len(), bad.len(), "{lines:?}");
    for (line, (_, wanted)) in lines.iter().zip(bad) {
        let error = line["error"].as_str().unwrap_or_else(|| panic!("{line}"));
        assert!(error.contains(wanted), "{error} should contain {wanted}");
    }
}

/// A caller that waits for each answer before it writes the next query (a program driving
/// `aerial depth` over pipes) gets each answer at once: the output was flushed only when
/// the next read found nothing buffered, and that read blocked until the next query, so
/// the caller and the tool waited on each other until stdin closed.
#[test]
fn answers_each_line_while_the_caller_waits() {
    use std::io::BufRead;
    use std::sync::mpsc;
    use std::time::Duration;
    let mut child = common::spawn_depth();
    let mut stdin = child.stdin.take().unwrap();
    let stdout = child.stdout.take().unwrap();
    let (send, answers) = mpsc::channel();
    let reader = std::thread::spawn(move || {
        for line in std::io::BufReader::new(stdout).lines() {
            if send.send(line.unwrap()).is_err() {
                break;
            }
        }
    });
    for t_end in [1, 2, 3] {
        writeln!(
            stdin,
            r#"{{"model":{{"kind":"homogeneous","density":0.5}},"origin":[0,0,0],"direction":[1,0,0],"t_end":{t_end}}}"#
        )
        .unwrap();
        stdin.flush().unwrap();
        let answer = answers
            .recv_timeout(Duration::from_secs(20))
            .expect("an answer while stdin stays open");
        let value: serde_json::Value = serde_json::from_str(&answer).unwrap();
        assert_eq!(value["tau"], 0.5 * f64::from(t_end), "{answer}");
    }
    drop(stdin);
    assert!(child.wait().unwrap().success());
    reader.join().unwrap();
}
