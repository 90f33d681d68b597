//! Single scattering, the physical sky and `light_extinction` on arbitrary models, rays
//! and lights: finite non-negative colours, transmittances in [0, 1], or a typed error
//! (see `inputs.rs`).
#![no_main]

#[allow(dead_code)]
mod inputs;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|input: inputs::ScatterInput| inputs::scattering(input));
