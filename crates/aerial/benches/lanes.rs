//! The lane-wise `exp`/`expm1` and what they serve against one value per libm call:
//! eight values at once (`aerial::lanes`) vs eight calls, and a camera's eight rays through
//! a mist (`MistFromOrigin::optical_depth_lanes` vs `optical_depth` per ray).
//!
//! `cargo bench -p aerial --bench lanes`

use aerial::Ray;
use aerial::density::ExponentialMist;
use aerial::lanes::{self, LANES};
use aerial::scatter::Haze;
use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let x: [f64; LANES] = std::array::from_fn(|i| -0.37 * (i as f64 + 1.0));
    let mut group = c.benchmark_group("eight values");
    group.bench_function("lanes::exp", |b| b.iter(|| lanes::exp(black_box(x))));
    group.bench_function("libm exp ×8", |b| b.iter(|| black_box(x).map(f64::exp)));
    group.bench_function("lanes::expm1", |b| b.iter(|| lanes::expm1(black_box(x))));
    group.bench_function("libm expm1 ×8", |b| {
        b.iter(|| black_box(x).map(f64::exp_m1))
    });
    let powers = Haze::default().common_base().expect("the chapter's ratios");
    group.bench_function("CommonBase::transmittance_lanes", |b| {
        b.iter(|| powers.transmittance_lanes(black_box(x).map(|v| -v)))
    });
    group.bench_function("Haze::transmittance ×8", |b| {
        let haze = Haze::default();
        b.iter(|| black_box(x).map(|v| haze.transmittance(-v)))
    });
    group.finish();

    let mist = ExponentialMist::new(0.0005, 0.15).expect("a mist");
    let origin = DVec3::new(0.0, -8.0, 2.2);
    let prepared = mist.from_origin(origin);
    let rays: [Ray; LANES] = std::array::from_fn(|i| {
        let d = DVec3::new(0.1 * i as f64 - 0.4, 1.0, 0.02 * i as f64 - 0.1);
        Ray::new(origin, d).expect("a ray")
    });
    let t_end: [f64; LANES] = std::array::from_fn(|i| 5.0 + 40.0 * i as f64);
    let mut group = c.benchmark_group("eight camera rays through a mist");
    group.bench_function("optical_depth_lanes", |b| {
        b.iter(|| prepared.optical_depth_lanes(black_box(&rays), black_box(t_end)))
    });
    group.bench_function("optical_depth ×8", |b| {
        b.iter(|| {
            let rays = black_box(&rays);
            let t_end = black_box(t_end);
            std::array::from_fn::<f64, LANES, _>(|i| prepared.optical_depth(&rays[i], t_end[i]))
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
