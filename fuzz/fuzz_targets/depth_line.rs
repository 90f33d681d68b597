//! `aerial depth` on arbitrary input streams: one answer line per input line, each a
//! JSON object with `tau` (≥ 0 or null) or `error`, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[allow(dead_code)]
#[path = "../../crates/aerial-cli/src/depth.rs"]
mod depth;

fuzz_target!(|data: &[u8]| {
    // The march and the reference may take seconds on some valid queries (10⁸ steps,
    // 5·10⁷ evaluations); their parameters are fuzzed through the `integrators` target.
    if data.windows(5).any(|w| w == b"march" || w == b"feren") {
        return;
    }
    let mut out = Vec::new();
    let _ = depth::run(data, &mut out);
    let lines = if data.is_empty() {
        0
    } else {
        data.split(|&b| b == b'\n').count() - usize::from(data.ends_with(b"\n"))
    };
    let text = std::str::from_utf8(&out).expect("answers are UTF-8");
    let answers: Vec<_> = text.lines().collect();
    assert_eq!(answers.len(), lines, "one answer per line");
    for answer in answers {
        let v: serde_json::Value = serde_json::from_str(answer).expect("answers are JSON");
        if v.get("error").is_none() {
            match &v["tau"] {
                serde_json::Value::Null => {}
                t => assert!(t.as_f64().is_some_and(|t| t >= 0.0), "{answer}"),
            }
            let tr = v["transmittance"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&tr), "{answer}");
        }
    }
});
