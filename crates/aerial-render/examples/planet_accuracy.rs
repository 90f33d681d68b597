//! How far the relief planets of the built-in scenes depart from their fractal: the mesh's
//! radius (point location and the patch formula) against R + H(u) at 200 000 random
//! directions, with the time to build each mesh.
//!
//! `cargo run --release -p aerial-render --example planet_accuracy`

use aerial::DVec3;
use aerial_render::scene::builtin;
use aerial_render::shapes::{Planet, PlanetSpec};

fn main() {
    for name in ["planet-shadowed", "earth-from-space"] {
        let scene: toml::Table = toml::from_str(builtin::find(name).expect("built-in").toml)
            .expect("the built-ins parse");
        let object = scene["object"]
            .as_array()
            .and_then(|objects| {
                objects
                    .iter()
                    .find(|o| o["kind"].as_str() == Some("planet"))
            })
            .and_then(toml::Value::as_table)
            .expect("a planet");
        let mut keys = object.clone();
        keys.remove("kind");
        let spec: PlanetSpec = toml::Value::Table(keys).try_into().expect("a planet spec");
        let start = std::time::Instant::now();
        let planet = Planet::new(&spec).expect("a valid planet");
        let build = start.elapsed();
        // xorshift64: deterministic directions, uniform by rejection from the cube.
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let (mut worst, mut sum, mut count) = (0.0f64, 0.0, 0);
        while count < 200_000 {
            let v = DVec3::new(next(), next(), next());
            if !(0.1..=1.0).contains(&v.length()) {
                continue;
            }
            let u = v.normalize();
            let e = (planet.mesh_radius(u) - spec.radius - planet.height(u, true)).abs();
            worst = worst.max(e);
            sum += e;
            count += 1;
        }
        println!(
            "{name}: resolution {}, built in {:.2} s; |mesh − fractal| max {worst:.3e}, mean {:.3e} scene units (amplitude {}, radius {})",
            spec.resolution,
            build.as_secs_f64(),
            sum / f64::from(count),
            spec.amplitude,
            spec.radius
        );
    }
}
