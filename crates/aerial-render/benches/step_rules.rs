//! Time per pixel ray of shadowed single scattering under each step rule, at equal image
//! error (issue 5, item 7): 48 pixel-centre rays of the built-in `godrays` (an 8 × 6 grid,
//! each marched through the scene's mist with a terrain shadow ray per sample, one
//! thread), under
//! - `chapter_k35`: the chapter's rule as the built-in had it (k = 35, steps 0.05–0.5 km);
//! - `chapter_k70`, `chapter_k140`: the same refined 2× and 4× (k = 70, 140), which on the
//!   step_rules example's grid bracket the image error of the adaptive rule below (max
//!   1.7e-2 and 6.5e-3 vs 1.5e-2, RMS 2.4e-3 and 1.1e-3 vs 1.4e-3);
//! - `adaptive`: the built-in's rule now (tolerance 1/64, max_step 0.5 km where the
//!   terrain can shadow the air, clear_step 8 km elsewhere).
//!
//! The errors of each against a fine reference are measured by
//! `cargo run --release -p aerial-render --example step_rules` (BENCHMARKS.md).
//!
//! `cargo bench -p aerial-render --bench step_rules`

use aerial::DVec3;
use aerial::scatter::{SingleScattering, StepRule};
use aerial_render::Rgb;
use aerial_render::atmosphere::Atmosphere;
use aerial_render::scene::builtin;
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;

fn rules(c: &mut Criterion) {
    let mut scene = builtin::find("godrays").unwrap().scene().unwrap();
    let base = scene.atmospheres.remove(0);
    let camera = scene.camera_for(8, 6);
    let rays: Vec<_> = (0..6)
        .flat_map(|j| (0..8).map(move |i| (i, j)))
        .map(|(i, j)| {
            let ray = camera.ray(f64::from(i) + 0.5, f64::from(j) + 0.5);
            let t_end = scene.nearest_hit(&ray).map_or(f64::INFINITY, |h| h.t);
            (ray, t_end, scene.radiance(&ray).unwrap())
        })
        .collect();
    let with = |step: StepRule| -> Atmosphere {
        let mut a = base.clone();
        a.single = Some(SingleScattering {
            step,
            ..a.single.unwrap()
        });
        a
    };
    let chapter = |s: f64| StepRule::Chapter {
        k: 35.0 / s,
        min_step: 0.05 * s,
        max_step: 0.5 * s,
    };
    let cases = [
        ("chapter_k35", with(chapter(1.0))),
        ("chapter_k70", with(chapter(1.0 / 2.0))),
        ("chapter_k140", with(chapter(1.0 / 4.0))),
        (
            "adaptive",
            with(StepRule::Adaptive {
                tolerance: 1.0 / 64.0,
                min_step: 1e-12,
                max_step: 0.5,
                clear_step: Some(8.0),
            }),
        ),
    ];
    let lights = |p: DVec3, visit: &mut dyn FnMut(DVec3, Rgb)| {
        for light in &scene.lights {
            if !scene.in_shadow_in_the_air(p, light.direction()) {
                visit(light.direction(), light.radiance());
            }
        }
    };
    let mut group = c.benchmark_group("godrays_pixel_rays");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5))
        .throughput(Throughput::Elements(rays.len() as u64));
    for (name, atmosphere) in &cases {
        group.bench_function(BenchmarkId::from_parameter(name), |b| {
            b.iter(|| {
                for (ray, t_end, surface) in &rays {
                    black_box(
                        atmosphere
                            .composite(ray, *t_end, *surface, &lights)
                            .unwrap(),
                    );
                }
            })
        });
    }
    group.finish();
}

criterion_group!(benches, rules);
criterion_main!(benches);
