//! The atmosphere of eight camera rays at once (`HazeLanes::composite`: the depths ray by
//! ray, Beer's law for the eight as powers of one exponential, the blend) against the
//! same eight rays one by one (`ConeComposition::composite`): for `planes`, rays spread
//! over the frame, each to its own hit; for `mandala`, rays of one tile with the tile's
//! atmospheres as the renderer culls them. `cargo bench -p aerial-render --bench lanes`.

use aerial::Ray;
use aerial::lanes::LANES;
use aerial_render::Rgb;
use aerial_render::atmosphere::Composition;
use aerial_render::camera::Camera;
use aerial_render::render::{TILE, film_cone};
use aerial_render::scene::builtin;
use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use std::hint::black_box;

/// Eight rays of the tile ([`TILE`] pixels square) whose top-left pixel is (`x0`, `y0`),
/// spread over it, with the tile's atmospheres as the renderer culls them (the cone of
/// its corners).
fn tile_rays(camera: &Camera, x0: f64, y0: f64) -> ([Ray; LANES], (DVec3, f64)) {
    let side = f64::from(TILE);
    let rays = std::array::from_fn(|i| {
        let i = i as f64;
        camera.ray(
            x0 + 0.5 + side / 8.4 * i,
            y0 + 0.5 + (side / 3.0 * i) % side,
        )
    });
    (rays, film_cone(camera, x0, y0, x0 + side, y0 + side))
}

fn bench(c: &mut Criterion) {
    // `planes`: anywhere over the frame (one mist, no cull); `mandala`: a tile beside a
    // small sphere of the ring, three of its radial Gaussians in the tile's cone.
    for (name, tile) in [("planes", None), ("mandala", Some((384.0, 176.0)))] {
        let scene = builtin::find(name).unwrap().scene().unwrap();
        let air = Composition::new(&scene.atmospheres, scene.view.position);
        let camera = scene.camera();
        let (rays, cone) = match tile {
            // Eight rays spread over the frame, each to its own hit (walls, ground, sky).
            None => (
                std::array::from_fn(|i| camera.ray(40.0 + 79.0 * i as f64, 20.0 + 43.0 * i as f64)),
                None,
            ),
            Some((x0, y0)) => {
                let (rays, cone) = tile_rays(&camera, x0, y0);
                (rays, Some(cone))
            }
        };
        let tile_air = match cone {
            Some((axis, half_angle)) => air.within_cone(axis, half_angle),
            None => air.everywhere(),
        };
        let lanes = tile_air
            .haze_lanes()
            .expect("the chapter's scenes take the lanes");
        let t_end: [f64; LANES] =
            std::array::from_fn(|i| scene.nearest_hit(&rays[i]).map_or(f64::INFINITY, |h| h.t));
        let color = [Rgb::new(0.1, 0.1, 0.1); LANES];
        let mut group = c.benchmark_group(format!(
            "{name}, air of eight rays ({} atmospheres)",
            tile_air.candidates().len()
        ));
        group.bench_function("HazeLanes::composite", |b| {
            b.iter(|| {
                let mut color = black_box(color);
                let taken = lanes.composite(black_box(&rays), black_box(&t_end), &mut color);
                (taken, color)
            })
        });
        group.bench_function("ConeComposition::composite ×8", |b| {
            b.iter(|| {
                let rays = black_box(&rays);
                let t_end = black_box(t_end);
                std::array::from_fn::<Rgb, LANES, _>(|i| {
                    tile_air
                        .composite(&rays[i], t_end[i], color[i], &|_, _| {})
                        .unwrap_or(Rgb::ZERO)
                })
            })
        });
        if let Some((axis, half_angle)) = cone {
            // The per-tile cull itself, once per tile of the frame.
            group.bench_function("Composition::within_cone", |b| {
                b.iter(|| air.within_cone(black_box(axis), black_box(half_angle)))
            });
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
