//! Camera-like rays against many spheres: the bounding-volume hierarchy
//! (`Aggregate::nearest_hit`) against trying every sphere in order, for 25 (`mandala`'s
//! count) and 500 spheres scattered in a box, 1024 rays from outside it through it.
//!
//! `cargo bench -p aerial-render --bench aggregate`

use aerial::{DVec3, Ray};
use aerial_render::Rgb;
use aerial_render::sampler::PixelRng;
use aerial_render::shapes::{Aggregate, Shape, Sphere, in_order_nearest_hit};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("nearest hit, 1024 rays");
    group.throughput(Throughput::Elements(1024));
    for count in [25, 500] {
        let mut rng = PixelRng::new(0x5eed_0000 + count as u64, 0, 0, 0);
        let mut uniform = move || rng.next_f64();
        let spheres: Vec<Box<dyn Shape>> = (0..count)
            .map(|_| {
                let centre = DVec3::new(uniform(), uniform(), uniform()) * 20.0 - 10.0;
                let radius = 0.2 + 0.6 * uniform();
                Box::new(Sphere::new(centre, radius, Rgb::splat(0.5)).unwrap()) as Box<dyn Shape>
            })
            .collect();
        let aggregate = Aggregate::new(spheres);
        let eye = DVec3::new(0.0, -40.0, 3.0);
        let rays: Vec<Ray> = (0..1024)
            .map(|_| {
                let target = DVec3::new(uniform(), uniform(), uniform()) * 20.0 - 10.0;
                Ray::new(eye, (target - eye).normalize()).unwrap()
            })
            .collect();
        group.bench_with_input(BenchmarkId::new("Aggregate", count), &rays, |b, rays| {
            b.iter(|| {
                rays.iter()
                    .filter_map(|r| aggregate.nearest_hit(black_box(r)))
                    .count()
            })
        });
        group.bench_with_input(BenchmarkId::new("in order", count), &rays, |b, rays| {
            b.iter(|| {
                rays.iter()
                    .filter_map(|r| in_order_nearest_hit(aggregate.shapes(), black_box(r)))
                    .count()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
