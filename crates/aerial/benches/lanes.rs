//! The lane-wise `exp` and Beer's law in lanes against one value per libm call:
//! `LANES` values at once (`aerial::lanes`, `CommonBase::transmittance_lanes`) vs as many
//! calls.
//!
//! `cargo bench -p aerial --bench lanes`

use aerial::lanes::{self, LANES};
use aerial::scatter::Haze;
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let x: [f64; LANES] = std::array::from_fn(|i| -0.37 * (i as f64 + 1.0));
    let mut group = c.benchmark_group(format!("{LANES} values"));
    group.bench_function("lanes::exp", |b| b.iter(|| lanes::exp(black_box(x))));
    group.bench_function("libm exp, one call each", |b| {
        b.iter(|| black_box(x).map(f64::exp))
    });
    let powers = Haze::default().common_base().expect("the chapter's ratios");
    group.bench_function("CommonBase::transmittance_lanes", |b| {
        b.iter(|| powers.transmittance_lanes(black_box(x).map(|v| -v)))
    });
    group.bench_function("Haze::transmittance, one call each", |b| {
        let haze = Haze::default();
        b.iter(|| black_box(x).map(|v| haze.transmittance(-v)))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
