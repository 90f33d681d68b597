//! The atmosphere of eight camera rays of `planes` (spread over the frame, each to its
//! own hit) at once (`HazeLanes::composite`: the mist's τ ray by ray, Beer's law for the
//! eight as powers of one exponential, the blend) against the same eight rays one by one
//! (`Composition::composite`): `cargo bench -p aerial-render --bench lanes`.

use aerial::Ray;
use aerial::lanes::LANES;
use aerial_render::Rgb;
use aerial_render::atmosphere::Composition;
use aerial_render::scene::builtin;
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let scene = builtin::find("planes").unwrap().scene().unwrap();
    let air = Composition::new(&scene.atmospheres, scene.view.position);
    let everywhere = air.everywhere();
    let lanes = everywhere.haze_lanes().expect("planes takes the lanes");
    let camera = scene.camera();
    // Eight rays spread over the frame, each to its own hit (walls, ground, sky).
    let rays: [Ray; LANES] =
        std::array::from_fn(|i| camera.ray(40.0 + 79.0 * i as f64, 20.0 + 43.0 * i as f64));
    let t_end: [f64; LANES] =
        std::array::from_fn(|i| scene.nearest_hit(&rays[i]).map_or(f64::INFINITY, |h| h.t));
    let color = [Rgb::new(0.1, 0.1, 0.1); LANES];
    let mut group = c.benchmark_group("planes' air, eight rays");
    group.bench_function("HazeLanes::composite", |b| {
        b.iter(|| lanes.composite(black_box(&rays), black_box(t_end), black_box(color)))
    });
    group.bench_function("Composition::composite ×8", |b| {
        b.iter(|| {
            let rays = black_box(&rays);
            let t_end = black_box(t_end);
            std::array::from_fn::<Rgb, LANES, _>(|i| {
                air.composite(&rays[i], t_end[i], color[i], &|_, _| {})
                    .unwrap_or(Rgb::ZERO)
            })
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
