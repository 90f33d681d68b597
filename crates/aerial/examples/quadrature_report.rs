//! Evaluation counts and errors of every optical-depth method on the planetary test set
//! (Earth's Rayleigh and Mie layers in km, their sum, the chapter's planet; views from
//! space, the ground and inside), and the error-versus-evaluations plot.
//!
//! `cargo run --release -p aerial --example quadrature_report [RAYS_PER_PLANET]`
//! prints the tables quoted in BENCHMARKS.md and writes
//! `docs/images/error-vs-evaluations.png`. Errors are |T − T_ref| against the reference
//! integrator at rel_tol 1e−12.

#[path = "../tests/common/planetary.rs"]
mod planetary;

use aerial::depth::Method;
use plotters::prelude::*;

struct Stats {
    median: u64,
    p99: u64,
    max: u64,
    mean: f64,
    worst_error: f64,
    failures: usize,
}

fn stats(
    set: &[(usize, aerial::Ray, f64)],
    reference: &[f64],
    planets: &[planetary::Planet],
    method: Method,
    only: Option<usize>,
) -> Stats {
    let mut counts = Vec::new();
    let mut worst_error = 0.0f64;
    let mut failures = 0;
    for ((p, ray, t), t_ref) in set.iter().zip(reference) {
        if only.is_some_and(|o| o != *p) {
            continue;
        }
        match planets[*p].model.optical_depth(ray, *t, &method) {
            Ok(e) => {
                counts.push(e.evaluations);
                worst_error = worst_error.max(((-e.tau).exp() - t_ref).abs());
            }
            Err(_) => failures += 1,
        }
    }
    counts.sort_unstable();
    let at = |q: f64| {
        counts
            .get(((counts.len().max(1) - 1) as f64 * q).round() as usize)
            .copied()
            .unwrap_or(0)
    };
    Stats {
        median: at(0.5),
        p99: at(0.99),
        max: counts.last().copied().unwrap_or(0),
        mean: counts.iter().sum::<u64>() as f64 / counts.len().max(1) as f64,
        worst_error,
        failures,
    }
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .map_or(2500, |a| a.parse().expect("a count"));
    let planets = planetary::planets(&mut planetary::SplitMix(7));
    let set = planetary::set(n, 1);
    let reference: Vec<f64> = set
        .iter()
        .map(|(p, ray, t)| {
            let e = planets[*p]
                .model
                .optical_depth(ray, *t, &Method::Reference { rel_tol: 1e-12 })
                .unwrap();
            (-e.tau).exp()
        })
        .collect();
    let eps = Method::DEFAULT_EPSILON;

    // The smallest fixed step count whose worst error over the whole set is within ε.
    let worst_fixed =
        |steps: u64| stats(&set, &reference, &planets, Method::Fixed { steps }, None).worst_error;
    let (mut lo, mut hi) = (1u64, 1u64);
    while worst_fixed(hi) > eps {
        lo = hi;
        hi *= 2;
    }
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if worst_fixed(mid) > eps {
            lo = mid
        } else {
            hi = mid
        }
    }
    let matched_steps = hi;

    println!(
        "{} rays ({n} per planet), ε = 1/512, errors against reference (rel_tol 1e-12)\n",
        set.len()
    );
    println!("| method | planet | median | p99 | max | mean | worst \\|ΔT\\| | failures |");
    println!("|---|---|---|---|---|---|---|---|");
    let methods = [
        ("bounded", Method::Bounded { epsilon: eps }),
        ("bounded_chapter", Method::BoundedChapter { epsilon: eps }),
        ("march (k 35, 0.001, 1)", Method::CHAPTER_MARCH),
        (
            "fixed (matched)",
            Method::Fixed {
                steps: matched_steps,
            },
        ),
    ];
    for (name, method) in methods {
        for (i, planet) in planets
            .iter()
            .enumerate()
            .map(|(i, p)| (Some(i), p.name))
            .chain([(None, "all")])
        {
            let s = stats(&set, &reference, &planets, method, i);
            println!(
                "| {name} | {planet} | {} | {} | {} | {:.1} | {:.2e} | {} |",
                s.median, s.p99, s.max, s.mean, s.worst_error, s.failures
            );
        }
    }
    let ours = stats(
        &set,
        &reference,
        &planets,
        Method::Bounded { epsilon: eps },
        None,
    );
    println!(
        "\nfixed steps matching worst |ΔT| ≤ ε over the set: {matched_steps} ({} evaluations per ray); \
         ratio to bounded's mean: {:.0}×, to its median: {:.0}×",
        matched_steps + 1,
        (matched_steps + 1) as f64 / ours.mean,
        (matched_steps + 1) as f64 / ours.median as f64
    );

    // Error against cost, each method swept over its accuracy parameter (the chapter's
    // method fills its 1024 regions on most rays below ε = 1e−4, so its sweep stops there).
    let epsilons = [
        0.5,
        0.1,
        0.03,
        1e-2,
        1.0 / 512.0,
        5e-4,
        1e-4,
        1e-5,
        1e-6,
        1e-7,
        1e-8,
        1e-9,
    ];
    let sweep = |methods: Vec<Method>| -> Vec<(f64, f64)> {
        methods
            .into_iter()
            .map(|m| stats(&set, &reference, &planets, m, None))
            .filter(|s| s.failures == 0 && s.worst_error > 0.0)
            .map(|s| (s.mean, s.worst_error))
            .collect()
    };
    let series = [
        (
            "bounded (certified, this crate)",
            RED,
            sweep(
                epsilons
                    .iter()
                    .map(|&epsilon| Method::Bounded { epsilon })
                    .collect(),
            ),
        ),
        (
            "bounded_chapter (certified, the chapter's)",
            BLUE,
            sweep(
                epsilons
                    .iter()
                    .filter(|&&e| e >= 1e-4)
                    .map(|&epsilon| Method::BoundedChapter { epsilon })
                    .collect(),
            ),
        ),
        (
            "fixed-step trapezoid",
            BLACK,
            sweep(
                [2u64, 4, 8, 16, 32, 64, 128, 256, 512, 1024, 4096, 16384]
                    .iter()
                    .map(|&steps| Method::Fixed { steps })
                    .collect(),
            ),
        ),
        (
            "march, k = 35 (min_step = max_step/1000)",
            GREEN,
            sweep(
                [1.0, 0.3, 0.1, 0.03, 0.01, 0.003, 0.001]
                    .iter()
                    .map(|&max_step| Method::March {
                        k: 35.0,
                        min_step: max_step * 1e-3,
                        max_step,
                    })
                    .collect(),
            ),
        ),
    ];
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/images/error-vs-evaluations.png"
    );
    let font = std::fs::read("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")
        .expect("DejaVu Sans for the plot's text");
    plotters::style::register_font(
        "sans-serif",
        FontStyle::Normal,
        Box::leak(font.into_boxed_slice()),
    )
    .ok();
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).unwrap();
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Worst transmittance error vs mean density evaluations per ray (planetary set)",
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d((1.0f64..1e5).log_scale(), (1e-11f64..1.0).log_scale())
        .unwrap();
    chart
        .configure_mesh()
        .x_desc("mean density evaluations per ray")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&|y| format!("{y:.0e}"))
        .y_desc("worst |T − T_ref|")
        .label_style(("sans-serif", 14))
        .draw()
        .unwrap();
    for (name, color, points) in series {
        chart
            .draw_series(LineSeries::new(points.clone(), color.stroke_width(2)))
            .unwrap()
            .label(name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 3, color.filled())))
            .unwrap();
    }
    chart
        .draw_series(LineSeries::new(
            [(1.0, 1.0 / 512.0), (1e5, 1.0 / 512.0)],
            BLACK.mix(0.3),
        ))
        .unwrap()
        .label("ε = 1/512")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.3)));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .unwrap();
    root.present().unwrap();
    println!("wrote {path}");
}
