//! Frame times of the scenes that light the air (issue 5, item 7), each at 640×360 with 1
//! sample per pixel on 2 threads, with the light's extinction read from the transmittance
//! table (`transmittance = "auto"`, the default) and integrated per sample
//! (`transmittance = "exact"`): `planet-shadowed` (single scattering, `bounded`),
//! `sunset` (physical sky), `earth-from-space` when it is built in, and `godrays`, whose
//! planar mist has a closed-form light extinction and no table (measured once).
//!
//! Frames take from ~1 s to ~1 min, so every group runs criterion's minimum of 10 samples
//! in flat sampling, one frame each: the slow frames make this bench take ~20 min.
//! Select a scene with a filter, e.g.
//! `cargo bench -p aerial-render --bench light -- planet-shadowed`.

use aerial_render::render::RenderOptions;
use aerial_render::scene::{Scene, builtin};
use criterion::{BenchmarkId, Criterion, SamplingMode, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;

fn scene(name: &str, exact: bool) -> Option<Scene> {
    let mut toml = builtin::find(name)?.toml.to_owned();
    if exact {
        toml = toml.replace(
            "[[atmosphere]]",
            "[[atmosphere]]\ntransmittance = \"exact\"",
        );
    }
    let mut s = Scene::from_toml(&toml, name).unwrap();
    s.image.width = 640;
    s.image.height = 360;
    s.image.samples = 1;
    Some(s)
}

fn frames(c: &mut Criterion) {
    let options = RenderOptions {
        threads: Some(2),
        progress: None,
        cancel: None,
    };
    let mut group = c.benchmark_group("light_640x360_1spp");
    group
        .sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(1))
        .measurement_time(Duration::from_secs(1));
    for name in ["planet-shadowed", "sunset", "earth-from-space", "godrays"] {
        let variants: &[(&str, bool)] = if name == "godrays" {
            &[("closed_form", false)]
        } else {
            &[("table", false), ("exact", true)]
        };
        for &(label, exact) in variants {
            let Some(s) = scene(name, exact) else {
                continue;
            };
            group.bench_function(BenchmarkId::new(name, label), |b| {
                b.iter(|| black_box(s.render(&options).unwrap()))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, frames);
criterion_main!(benches);
