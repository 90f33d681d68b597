//! Replays the committed inputs of the library fuzz targets (`fuzz/seeds/integrators`,
//! `fuzz/seeds/scattering`) through the same decoding and checks as the targets
//! (`fuzz/fuzz_targets/inputs.rs`), so that every crash once found stays fixed in CI.

#[path = "../../../fuzz/fuzz_targets/inputs.rs"]
mod inputs;

use arbitrary::{Arbitrary, Unstructured};

/// Decodes each seed as libfuzzer-sys does (too short for the type: skipped) and runs
/// `check` on it; returns the number decoded.
fn replay<'a, T: Arbitrary<'a>>(dir: &str, bytes: &'a [Vec<u8>], check: fn(T)) -> usize {
    let mut decoded = 0;
    for data in bytes {
        if data.len() < T::size_hint(0).0 {
            continue;
        }
        if let Ok(input) = T::arbitrary_take_rest(Unstructured::new(data)) {
            check(input);
            decoded += 1;
        }
    }
    assert!(decoded > 0, "no seed of {dir} decoded");
    decoded
}

fn seeds(target: &str) -> (String, Vec<Vec<u8>>) {
    let dir = format!("{}/../../fuzz/seeds/{target}", env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{dir}: {e}"))
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let bytes = files.iter().map(|p| std::fs::read(p).unwrap()).collect();
    (dir, bytes)
}

#[test]
fn integrators_seeds_give_non_negative_tau() {
    let (dir, bytes) = seeds("integrators");
    let n = replay(&dir, &bytes, inputs::integrators);
    assert!(n >= 15, "{n} seeds decoded");
}

#[test]
fn scattering_seeds_give_finite_non_negative_colours() {
    let (dir, bytes) = seeds("scattering");
    replay(&dir, &bytes, inputs::scattering);
}
