//! The scene-file reader on arbitrary text: an error or a scene, never a panic.
//!
//! Terrains and planets build their meshes when read (up to 8192² samples or 6·1024²
//! cells: seconds), so where the text is TOML their `resolution` is capped here (terrain
//! 33, planet 4, fractal octaves 8), scattering atmospheres integrate their light rays
//! instead of building a transmittance table (`transmittance = "exact"`), and the capped
//! document is read instead; every other
//! field, and all text that is not TOML, reaches the reader as given (seeds with
//! terrains: `seeds/scene_parser/landscape.toml`, `godrays.toml`).
#![no_main]

use aerial_render::scene::Scene;
use libfuzzer_sys::fuzz_target;
mod scene_input;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Some(text) = scene_input::capped(text) else {
        return;
    };
    if let Ok(scene) = Scene::from_toml(&text, "fuzz.toml") {
        // Whatever was accepted can make its camera.
        let _ = scene.camera_for(4, 3);
    }
});
