//! The atmosphere of `LANES` camera rays at once (`HazeLanes::composite`: the depths, Beer's
//! law as powers of one exponential and the blend, in lanes) against the same rays one by
//! one (`ConeComposition::composite`): for `planes`, rays spread
//! over the frame, each to its own hit; for `mandala`, rays of one tile with the tile's
//! atmospheres as the renderer culls them. `cargo bench -p aerial-render --bench lanes`.

use aerial::Ray;
use aerial::lanes::LANES;
use aerial_render::Rgb;
use aerial_render::atmosphere::{Composition, RayLanes};
use aerial_render::camera::Camera;
use aerial_render::render::{TILE, film_cone};
use aerial_render::scene::builtin;
use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use std::hint::black_box;

/// `LANES` rays of the tile ([`TILE`] pixels square) whose top-left pixel is (`x0`, `y0`),
/// spread over it, with the tile's atmospheres as the renderer culls them (the cone of
/// its corners).
fn tile_rays(camera: &Camera, x0: f64, y0: f64) -> ([Ray; LANES], (DVec3, f64)) {
    let side = f64::from(TILE);
    let rays = std::array::from_fn(|i| {
        let i = i as f64;
        camera.ray(
            x0 + 0.5 + (side - 1.0) * i / (LANES - 1) as f64,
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
            // Rays spread over the frame, each to its own hit (walls, ground, sky).
            None => (
                std::array::from_fn(|i| {
                    let f = i as f64 / LANES as f64;
                    camera.ray(10.0 + 620.0 * f, (10.0 + 1340.0 * f) % 350.0)
                }),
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
        let mut ray_lanes = RayLanes::new(rays[0]);
        for (lane, ray) in rays.iter().enumerate() {
            ray_lanes.set(lane, *ray, t_end[lane], color[lane]);
        }
        let mut group = c.benchmark_group(format!(
            "{name}, air of {LANES} rays ({} atmospheres)",
            tile_air.candidates().len()
        ));
        group.bench_function("HazeLanes::composite", |b| {
            // Composited again and again in place: the colours tend to the haze's.
            b.iter(|| lanes.composite(black_box(&mut ray_lanes)))
        });
        group.bench_function("ConeComposition::composite, ray by ray", |b| {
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
