//! ns per ray of each closed-form optical depth, with one `libm::exp` and one `libm::erf`
//! call timed in the same run for scale. Each benchmark runs over a batch of 1024 varied
//! inputs (criterion reports time per batch; BENCHMARKS.md divides by 1024).

use aerial::density::{ExponentialMist, GaussianRadial, Homogeneous};
use aerial::depth::ClosedForm;
use aerial::{DVec3, Ray};
use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;

const BATCH: usize = 1024;

/// A small deterministic generator (SplitMix64) so the batches are the same in every run.
struct SplitMix(u64);
impl SplitMix {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
}

/// Camera-like rays: origins near the ground or around a planet, spread of directions,
/// 3/4 with a finite hit distance and 1/4 unbounded.
fn rays(rng: &mut SplitMix, origin_radius: f64, t_scale: f64) -> Vec<(Ray, f64)> {
    (0..BATCH)
        .map(|i| {
            let o = DVec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(0.0, 1.0),
            ) * origin_radius;
            let d = DVec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-0.3, 0.5),
            );
            let t_end = if i % 4 == 3 {
                f64::INFINITY
            } else {
                rng.range(0.01, 1.0) * t_scale
            };
            (Ray::new(o, d).unwrap(), t_end)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let mut rng = SplitMix(0x5EED);
    let mut group = c.benchmark_group("closed_form");
    group.throughput(Throughput::Elements(BATCH as u64));

    let xs: Vec<f64> = (0..BATCH).map(|_| rng.range(-4.0, 4.0)).collect();
    group.bench_function("libm_exp", |b| {
        b.iter(|| xs.iter().map(|&x| libm::exp(black_box(x))).sum::<f64>())
    });
    group.bench_function("libm_erf", |b| {
        b.iter(|| xs.iter().map(|&x| libm::erf(black_box(x))).sum::<f64>())
    });

    let homogeneous = Homogeneous::new(0.1).unwrap();
    let mist = ExponentialMist::new(0.02, 0.5).unwrap();
    let gaussian = GaussianRadial::new(3.0, 2.0, DVec3::ZERO).unwrap();
    let ground_rays = rays(&mut rng, 5.0, 200.0);
    let planet_rays: Vec<_> = rays(&mut rng, 1.5, 3.0)
        .into_iter()
        .map(|(r, t)| {
            (
                Ray::new(
                    r.origin() + DVec3::new(0.0, -2.5, 0.0),
                    r.direction() + DVec3::Y,
                )
                .unwrap(),
                t,
            )
        })
        .collect();

    group.bench_function("homogeneous", |b| {
        b.iter_batched_ref(
            || ground_rays.clone(),
            |rays| {
                rays.iter()
                    .map(|(r, t)| homogeneous.optical_depth(black_box(r), *t))
                    .sum::<f64>()
            },
            BatchSize::LargeInput,
        )
    });
    group.bench_function("exponential_mist", |b| {
        b.iter(|| {
            ground_rays
                .iter()
                .map(|(r, t)| mist.optical_depth(black_box(r), *t))
                .sum::<f64>()
        })
    });
    // A camera's rays: one origin, the mist by its closed form and prepared for that
    // origin (`MistFromOrigin`).
    let camera = DVec3::new(0.3, -2.0, 1.5);
    let camera_rays: Vec<_> = ground_rays
        .iter()
        .map(|(r, t)| (Ray::new(camera, r.direction()).unwrap(), *t))
        .collect();
    let prepared = mist.from_origin(camera);
    group.bench_function("exponential_mist_one_origin", |b| {
        b.iter(|| {
            camera_rays
                .iter()
                .map(|(r, t)| mist.optical_depth(black_box(r), *t))
                .sum::<f64>()
        })
    });
    group.bench_function("exponential_mist_from_origin", |b| {
        b.iter(|| {
            camera_rays
                .iter()
                .map(|(r, t)| prepared.optical_depth(black_box(r), *t))
                .sum::<f64>()
        })
    });
    group.bench_function("gaussian_radial", |b| {
        b.iter(|| {
            planet_rays
                .iter()
                .map(|(r, t)| gaussian.optical_depth(black_box(r), *t))
                .sum::<f64>()
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
