//! Frame times of the built-in scenes (issue 4, item 10): each at 640×360 with 1 sample per
//! pixel, on 1 and on 2 threads, and on 1 thread without its atmospheres, to show what the
//! closed-form atmosphere costs. Throughput is in rays (camera + shadow) per second. The
//! ratios (two-thread speedup, the machine's own ceiling, the atmosphere's share) are
//! measured pair by pair in `benches/paired.rs`.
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
    // The four chapter figures with closed-form hazes (issue 4). The scenes that light the
    // air (issue 5) march every camera ray with shadow rays per sample; their frame times
    // are in their own bench.
    for name in ["landscape", "planes", "planet", "mandala"] {
        let full = scene(name);
        let rays = full.render(&options(2)).unwrap().1.rays();
        group.throughput(Throughput::Elements(rays));
        for threads in [1, 2] {
            group.bench_with_input(
                BenchmarkId::new(name, format!("{threads}_threads")),
                &threads,
                |bench, &t| bench.iter(|| black_box(full.render(&options(t)).unwrap())),
            );
        }
        let mut bare = scene(name);
        bare.atmospheres.clear();
        group.bench_function(BenchmarkId::new(name, "1_thread_no_atmosphere"), |bench| {
            bench.iter(|| black_box(bare.render(&options(1)).unwrap()))
        });
    }
    group.finish();
}

criterion_group!(benches, frames);
criterion_main!(benches);
