//! Replays the committed fuzz inputs of the scene reader (`fuzz/seeds/scene_parser`,
//! including any crash found and fixed) so that CI checks them without cargo-fuzz: each is
//! read to a scene or an error, never a panic, after the same capping of terrain and
//! planet resolutions as the target's (`fuzz/fuzz_targets/scene_input.rs`).

#[path = "../../../fuzz/fuzz_targets/scene_input.rs"]
mod scene_input;

use aerial_render::scene::Scene;

#[test]
fn scene_parser_seeds_read_without_panicking() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fuzz/seeds/scene_parser");
    let mut count = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let bytes = std::fs::read(&path).unwrap();
        let Ok(text) = std::str::from_utf8(&bytes) else {
            continue;
        };
        let name = path.display().to_string();
        let Some(text) = scene_input::capped(text) else {
            continue;
        };
        if let Ok(scene) = Scene::from_toml(&text, &name) {
            let _ = scene.camera_for(4, 3);
        }
        count += 1;
    }
    assert!(count >= 4, "{count} seeds");
}
