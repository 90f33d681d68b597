//! The ratios of issue 4, item 10, for the four chapter scenes at 640×360, 1 sample per
//! pixel: the two-thread speedup (target ≥ 1.8×) beside the machine's own two-thread
//! ceiling, and what the closed-form atmosphere adds to a one-thread frame (target ≤ 10 %).
//!
//! Not a criterion bench: criterion times one function at a time, and the ratio of two of
//! its medians taken minutes apart carries the drift of a shared host between them (we
//! measured ±30 % a minute apart). Here each ratio is taken from 60 pairs of frames
//! rendered back to back in alternating order, reported as the ratio of the least times
//! of the two (noise on a shared host only adds time), and in brackets the median (p10–
//! p90) of the 60 per-pair ratios (`AERIAL_PAIRS=N` takes N pairs instead).
//! - speedup: (one-thread frame) / (two-thread frame);
//! - ceiling: 2 × (one-thread frame) / (two independent one-thread frames rendered at once,
//!   sharing nothing but the cores);
//! - atmosphere: (one-thread frame) / (the same without its atmospheres) − 1.
//!
//! `cargo bench -p aerial-render --bench paired` (~3 min; scene names filter, e.g.
//! `-- planes`; `AERIAL_SPP=4` renders 4 samples per pixel instead of 1: a change can win
//! at one and lose at the other, as one did on 13 Dec, BENCHMARKS.md)

use aerial_render::render::RenderOptions;
use aerial_render::scene::{Scene, builtin};
use std::time::Instant;

/// Pairs per ratio: 60, or `AERIAL_PAIRS` from the environment (more for a noisier host).
fn pairs() -> usize {
    from_environment("AERIAL_PAIRS").unwrap_or(60)
}

/// Samples per pixel: 1 (the setting), or `AERIAL_SPP` from the environment.
fn samples() -> u32 {
    from_environment("AERIAL_SPP").unwrap_or(1)
}

/// The variable `name` parsed, if set and well formed.
fn from_environment<T: std::str::FromStr>(name: &str) -> Option<T> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

fn main() {
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    for name in ["landscape", "planes", "planet", "mandala"] {
        if !filters.is_empty() && !filters.iter().any(|f| name.contains(f.as_str())) {
            continue;
        }
        let at_640x360 = || {
            let mut scene = builtin::find(name).unwrap().scene().unwrap();
            scene.image.width = 640;
            scene.image.height = 360;
            scene.image.samples = samples();
            scene
        };
        let scene = at_640x360();
        let mut bare = at_640x360();
        bare.atmospheres.clear();
        let frame = |s: &Scene, threads| {
            let options = RenderOptions {
                threads: Some(threads),
                progress: None,
                cancel: None,
            };
            let start = Instant::now();
            std::hint::black_box(s.render(&options).unwrap());
            start.elapsed().as_secs_f64()
        };
        let one = || frame(&scene, 1);
        let two = || frame(&scene, 2);
        let independent = || {
            let start = Instant::now();
            std::thread::scope(|s| {
                let other = s.spawn(one);
                one();
                other.join().unwrap();
            });
            start.elapsed().as_secs_f64()
        };
        let without = || frame(&bare, 1);
        // Warm-up: caches, the allocator, the frequency governor.
        for _ in 0..3 {
            one();
            two();
            without();
        }
        let speedup = paired(one, two, |a, b| a / b);
        let ceiling = paired(one, independent, |a, b| 2.0 * a / b);
        let atmosphere = paired(one, without, |a, b| a / b - 1.0);
        println!(
            "{name:>10}: speedup {}  ceiling {}  atmosphere {} (least {:.2} ms, without {:.2} ms)",
            summary(&speedup, "×", 1.0, 2),
            summary(&ceiling, "×", 1.0, 2),
            summary(&atmosphere, " %", 100.0, 0),
            atmosphere.least.0 * 1e3,
            atmosphere.least.1 * 1e3,
        );
    }
}

/// Timings of `a` and `b` over [`pairs`] pairs run back to back, `a` first in even pairs
/// and second in odd ones: the sorted per-pair `ratio(a, b)`s, and `ratio` of the two
/// least times (noise on a shared host only adds time, so the least of many interleaved
/// runs is the steadiest estimate of each).
struct Paired {
    sorted: Vec<f64>,
    of_least: f64,
    /// The two least times, seconds.
    least: (f64, f64),
}

fn paired(a: impl Fn() -> f64, b: impl Fn() -> f64, ratio: impl Fn(f64, f64) -> f64) -> Paired {
    let (mut least_a, mut least_b) = (f64::INFINITY, f64::INFINITY);
    let mut sorted: Vec<f64> = (0..pairs())
        .map(|i| {
            let (ta, tb) = if i % 2 == 0 {
                let ta = a();
                (ta, b())
            } else {
                let tb = b();
                (a(), tb)
            };
            (least_a, least_b) = (least_a.min(ta), least_b.min(tb));
            ratio(ta, tb)
        })
        .collect();
    sorted.sort_by(f64::total_cmp);
    Paired {
        sorted,
        of_least: ratio(least_a, least_b),
        least: (least_a, least_b),
    }
}

/// "least-time ratio, median (p10–p90) of the pairs", scaled by `scale`, to `digits`.
fn summary(p: &Paired, unit: &str, scale: f64, digits: usize) -> String {
    let at = |q: usize| p.sorted[(p.sorted.len() - 1) * q / 100] * scale;
    format!(
        "{:.digits$}{unit} [pairs {:.digits$} ({:.digits$}–{:.digits$})]",
        p.of_least * scale,
        at(50),
        at(10),
        at(90)
    )
}
