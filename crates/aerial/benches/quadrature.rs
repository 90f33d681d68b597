//! ns per ray of the numerical optical-depth methods on the planetary test set (Earth's
//! Rayleigh and Mie layers in km, their sum, the chapter's planet; 1000 rays): the
//! certified bounded method and the chapter's at ε = 1/512, the fixed-step trapezoid at
//! the step count matching the same worst error over the set (from the
//! `quadrature_report` example), and the chapter's march with its defaults.

#[path = "../tests/common/planetary.rs"]
mod planetary;

use aerial::depth::Method;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;

/// The smallest step count whose worst |ΔT| over the planetary set is ≤ 1/512, as printed
/// by `cargo run --release -p aerial --example quadrature_report`.
const MATCHED_STEPS: u64 = 55;

fn bench(c: &mut Criterion) {
    let planets = planetary::planets(&mut planetary::SplitMix(7));
    let set = planetary::set(250, 1);
    let mut group = c.benchmark_group("quadrature");
    group.throughput(Throughput::Elements(set.len() as u64));
    let eps = Method::DEFAULT_EPSILON;
    for (name, method) in [
        ("bounded", Method::Bounded { epsilon: eps }),
        ("bounded_chapter", Method::BoundedChapter { epsilon: eps }),
        (
            "fixed_matched",
            Method::Fixed {
                steps: MATCHED_STEPS,
            },
        ),
        ("march", Method::CHAPTER_MARCH),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| {
                set.iter()
                    .map(|(p, ray, t)| {
                        planets[*p]
                            .model
                            .optical_depth(black_box(ray), *t, &method)
                            .map_or(0.0, |e| e.tau)
                    })
                    .sum::<f64>()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
