//! Frame times of the built-in scenes (issue 4, item 10): each at 640×360 with 1 sample per
//! pixel, on 1 and on 2 threads, and on 1 thread without its atmospheres, to show what the
//! closed-form atmosphere costs. Throughput is in rays (camera + shadow) per second.
//!
//! `cargo bench -p aerial-render --bench render`

use aerial_render::render::RenderOptions;
use aerial_render::scene::{Scene, builtin};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;

fn scene(name: &str) -> Scene {
    let mut s = builtin::find(name).unwrap().scene().unwrap();
    s.image.width = 640;
    s.image.height = 360;
    s.image.samples = 1;
    s
}

fn options(threads: usize) -> RenderOptions<'static> {
    RenderOptions {
        threads: Some(threads),
        progress: None,
        cancel: None,
    }
}

fn frames(c: &mut Criterion) {
    let mut group = c.benchmark_group("frame_640x360_1spp");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    // The single-scattering scenes (issue 5) march every camera ray with a shadow ray
    // per sample; their frame times are measured separately.
    for b in builtin::SCENES
        .iter()
        .filter(|b| !matches!(b.name, "planet-shadowed" | "godrays"))
    {
        let full = scene(b.name);
        let rays = full.render(&options(2)).unwrap().1.rays();
        group.throughput(Throughput::Elements(rays));
        for threads in [1, 2] {
            group.bench_with_input(
                BenchmarkId::new(b.name, format!("{threads}_threads")),
                &threads,
                |bench, &t| bench.iter(|| black_box(full.render(&options(t)).unwrap())),
            );
        }
        let mut bare = scene(b.name);
        bare.atmospheres.clear();
        group.bench_function(
            BenchmarkId::new(b.name, "1_thread_no_atmosphere"),
            |bench| bench.iter(|| black_box(bare.render(&options(1)).unwrap())),
        );
    }
    group.finish();
}

criterion_group!(benches, frames);
criterion_main!(benches);
