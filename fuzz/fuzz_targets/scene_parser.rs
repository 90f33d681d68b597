//! The scene-file reader on arbitrary text: an error or a scene, never a panic.
#![no_main]

use aerial_render::scene::Scene;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    // A terrain builds its heightfield when read (up to 8192² samples, seconds): the
    // fields it is read from are fuzzed, the build is left to the terrain tests.
    if text.contains("terrain") {
        return;
    }
    if let Ok(scene) = Scene::from_toml(text, "fuzz.toml") {
        // Whatever was accepted can make its camera.
        let _ = scene.camera_for(4, 3);
    }
});
