//! Evaluation counts and errors of every optical-depth method on the planetary test set.
//!
//! `cargo run --release -p aerial --example quadrature_report [RAYS_PER_PLANET]`
//! prints the tables quoted in BENCHMARKS.md.

#[path = "../tests/common/planetary.rs"]
mod planetary;

use aerial::depth::Method;
use std::time::Instant;

fn percentile(sorted: &[u64], p: f64) -> u64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .map_or(2500, |a| a.parse().expect("a count"));
    let planets = planetary::planets(&mut planetary::SplitMix(7));
    let set = planetary::set(n, 1);
    let start = Instant::now();
    let reference: Vec<f64> = set
        .iter()
        .map(|(p, ray, t)| {
            let e = planets[*p]
                .model
                .optical_depth(ray, *t, &Method::Reference { rel_tol: 1e-13 })
                .unwrap();
            (-e.tau).exp()
        })
        .collect();
    println!(
        "reference: {:.2} s for {} rays",
        start.elapsed().as_secs_f64(),
        set.len()
    );
    let eps = Method::DEFAULT_EPSILON;
    let methods = [
        ("bounded", Method::Bounded { epsilon: eps }),
        ("bounded_chapter", Method::BoundedChapter { epsilon: eps }),
        ("march", Method::CHAPTER_MARCH),
    ];
    println!("| method | planet | median | p99 | max | worst error | failures |");
    println!("|---|---|---|---|---|---|---|");
    for (name, method) in methods {
        for (pi, planet) in planets.iter().enumerate() {
            let mut counts = Vec::new();
            let mut worst = 0.0f64;
            let mut failures = 0;
            for ((p, ray, t), t_ref) in set.iter().zip(&reference) {
                if *p != pi {
                    continue;
                }
                match planet.model.optical_depth(ray, *t, &method) {
                    Ok(e) => {
                        counts.push(e.evaluations);
                        worst = worst.max(((-e.tau).exp() - t_ref).abs());
                    }
                    Err(_) => failures += 1,
                }
            }
            counts.sort_unstable();
            println!(
                "| {name} | {} | {} | {} | {} | {worst:.2e} | {failures} |",
                planet.name,
                percentile(&counts, 0.5),
                percentile(&counts, 0.99),
                counts.last().unwrap()
            );
        }
    }
}
