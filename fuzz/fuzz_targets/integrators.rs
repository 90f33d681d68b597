//! Every integrator on arbitrary models and rays: τ ≥ 0, finite or +∞, never NaN, or a
//! typed error; constructors return errors, never panic (see `inputs.rs`).
#![no_main]

#[allow(dead_code)]
mod inputs;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|input: inputs::Input| inputs::integrators(input));
