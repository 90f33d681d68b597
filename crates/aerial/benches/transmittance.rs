//! The transmittance table (issue 5, item 3): its build time, and the cost of one light
//! extinction (the transmittance from a sample toward the light to space) read from it
//! against the exact path, on 1024 random samples of the shell with random light
//! directions (about half of them blocked by the ground on both paths), at ε = 1/512:
//!
//! - `earth`: the physical sky's preset in metres (`Sky::transmittance_to_space`: exact =
//!   Rayleigh and Mie by `bounded` + the ozone's Gauss–Legendre; table = Rayleigh + Mie
//!   interpolated + the same ozone);
//! - `chapter`: the chapter planet's e^(−r) atmosphere with single scattering's ratios
//!   k = (1, 2.25, 21) (exact = `light_extinction` by `bounded`; table = one lookup).
//!
//! `cargo bench -p aerial --bench transmittance`

use aerial::DVec3;
use aerial::density::{DensityModel, ExponentialRadial};
use aerial::depth::Method;
use aerial::scatter::{PhysicalSky, Rgb, TransmittanceTable, light_extinction};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;

#[path = "../tests/common/planetary.rs"]
mod planetary;
use planetary::SplitMix;

/// 1024 (point, direction toward the light) in the shell [ground, top] about the origin.
fn samples(ground: f64, top: f64) -> Vec<(DVec3, DVec3)> {
    let mut rng = SplitMix(5);
    (0..1024)
        .map(|_| {
            let r = ground + (top - ground) * rng.next_f64();
            (r * rng.unit(), rng.unit())
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let eps = Method::DEFAULT_EPSILON;
    let exact = PhysicalSky::default().build().unwrap();
    let chapter: DensityModel = ExponentialRadial::new(3.0, 200.0, 1.0, 1.05, DVec3::ZERO)
        .unwrap()
        .into();
    let k = Rgb::new(1.0, 2.25, 21.0);

    let mut build = c.benchmark_group("table_build");
    build
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5));
    build.bench_function("earth", |b| {
        b.iter(|| black_box(exact.clone().with_transmittance_table().unwrap()))
    });
    build.bench_function("chapter", |b| {
        b.iter(|| black_box(TransmittanceTable::for_model(&chapter, k, eps).unwrap()))
    });
    build.finish();

    let table = exact.clone().with_transmittance_table().unwrap();
    let earth = samples(6_360_000.0, 6_420_000.0);
    let chapter_table = TransmittanceTable::for_model(&chapter, k, eps).unwrap();
    let planet = samples(1.0, 1.05);
    let method = Method::Bounded { epsilon: eps };
    let mut light = c.benchmark_group("light_extinction");
    light.throughput(Throughput::Elements(1024));
    light.bench_function("earth_exact", |b| {
        b.iter(|| {
            earth
                .iter()
                .map(|&(p, w)| exact.transmittance_to_space(p, w).unwrap())
                .sum::<Rgb>()
        })
    });
    light.bench_function("earth_table", |b| {
        b.iter(|| {
            earth
                .iter()
                .map(|&(p, w)| table.transmittance_to_space(p, w).unwrap())
                .sum::<Rgb>()
        })
    });
    light.bench_function("chapter_exact", |b| {
        b.iter(|| {
            planet
                .iter()
                .map(|&(p, w)| light_extinction(&chapter, p, w, k, &method).unwrap())
                .sum::<Rgb>()
        })
    });
    light.bench_function("chapter_table", |b| {
        b.iter(|| {
            planet
                .iter()
                .map(|&(p, w)| chapter_table.transmittance(p, w))
                .sum::<Rgb>()
        })
    });
    light.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
