//! The step rules of shadowed single scattering at equal image error (issue 5, items 1
//! and 7): the chapter's h = clamp(1/(k·σ + 0.001), min_step, max_step) against the
//! error-controlled [`StepRule::Adaptive`].
//!
//! Three sets of pixel rays: a grid of pixel centres of the built-in `godrays` and
//! `planet-shadowed` (each ray marched through the scene's atmosphere exactly as the
//! renderer does, one shadow ray per sample), and oblique mist rays under an overhead
//! light with shadow stripes, whose exact answer is [`mist_under_overhead_light`]. The
//! scene sets' reference is the adaptive rule at tolerance 10⁻⁷ with a sixteenth of the
//! scene's `max_step`; the same at a quarter is printed against it (the chapter's rule, a different step choice, converges toward it as k grows). Each
//! rule is swept over its parameter: the chapter's k with its step limits scaled by the
//! same factor (k/s, s·min_step, s·max_step: the scene's step field refined uniformly,
//! until a ray costs 40 000 samples), the adaptive tolerance from 1/4 to 1/65536 at the
//! scene's `max_step` and at 4 and 1/4 times it, and (scenes) with `clear_step` 16 and 64
//! times larger outside the region the objects can shadow. Errors are per
//! channel of the pixel exposure·C + T·S (S the shaded surface or background), linear
//! colour; cost is samples per ray (= shadow-ray evaluations: one light) and wall time.
//!
//! Run: `cargo run --release -p aerial-render --example step_rules [-- GRID_WIDTH]`
//! (default 48 pixels across). Prints the tables for BENCHMARKS.md and writes
//! docs/images/step-rules.png.

use aerial::density::{DensityModel, ExponentialMist};
use aerial::scatter::{SingleScattering, StepRule, mist_under_overhead_light};
use aerial::{DVec3, Ray};
use aerial_render::Rgb;
use aerial_render::atmosphere::Atmosphere;
use aerial_render::scene::{Scene, builtin};
use plotters::prelude::*;
use rayon::prelude::*;
use std::cell::Cell;
use std::time::Instant;

/// One pixel ray: the ray, where it ends, what lies behind the air there.
struct PixelRay {
    ray: Ray,
    t_end: f64,
    surface: Rgb,
}

/// What one rule costs and gives on a set.
struct Run {
    pixels: Vec<Rgb>,
    samples: u64,
    shadow_rays: u64,
    seconds: f64,
}

trait Case: Sync {
    fn name(&self) -> &str;
    fn chapter(&self) -> StepRule;
    fn max_step(&self) -> f64;
    fn run(&self, rule: StepRule) -> Run;
    /// Whether the march is told where objects can shadow the air (the renderer's
    /// shadow region), so that `clear_step` applies.
    fn knows_shadows(&self) -> bool {
        false
    }
    /// The exact pixels, where known.
    fn exact(&self) -> Option<Vec<Rgb>> {
        None
    }
}

struct SceneCase {
    name: String,
    scene: Scene,
    atmosphere: Atmosphere,
    rays: Vec<PixelRay>,
    /// The chapter's rule the scene has (or had, before it moved to the adaptive one).
    chapter: StepRule,
}

impl SceneCase {
    fn new(name: &str, grid: u32, chapter: StepRule) -> Self {
        let mut scene = builtin::find(name).unwrap().scene().unwrap();
        let atmosphere = scene.atmospheres.remove(0);
        assert!(scene.atmospheres.is_empty(), "one atmosphere");
        let height = (grid * scene.image.height).div_ceil(scene.image.width);
        let camera = scene.camera_for(grid, height);
        let mut rays = Vec::new();
        for j in 0..height {
            for i in 0..grid {
                let ray = camera.ray(f64::from(i) + 0.5, f64::from(j) + 0.5);
                let t_end = scene.nearest_hit(&ray).map_or(f64::INFINITY, |h| h.t);
                // Without its atmosphere the scene shows the shaded surface or background.
                let surface = scene.radiance(&ray).unwrap();
                rays.push(PixelRay {
                    ray,
                    t_end,
                    surface,
                });
            }
        }
        Self {
            name: name.to_string(),
            scene,
            atmosphere,
            rays,
            chapter,
        }
    }
}

impl Case for SceneCase {
    fn name(&self) -> &str {
        &self.name
    }
    fn chapter(&self) -> StepRule {
        self.chapter
    }
    fn knows_shadows(&self) -> bool {
        true
    }
    fn max_step(&self) -> f64 {
        match self.chapter() {
            StepRule::Chapter { max_step, .. } | StepRule::Adaptive { max_step, .. } => max_step,
        }
    }
    fn run(&self, rule: StepRule) -> Run {
        let mut atmosphere = self.atmosphere.clone();
        atmosphere.single = Some(SingleScattering {
            step: rule,
            ..atmosphere.single.unwrap()
        });
        let lights = self.scene.lights.len() as u64;
        let start = Instant::now();
        let results: Vec<(Rgb, u64)> = self
            .rays
            .par_iter()
            .map(|r| {
                let shadow = Cell::new(0u64);
                let lights = |p: DVec3, visit: &mut dyn FnMut(DVec3, Rgb)| {
                    for light in &self.scene.lights {
                        shadow.set(shadow.get() + 1);
                        if !self.scene.in_shadow_in_the_air(p, light.direction()) {
                            visit(light.direction(), light.radiance());
                        }
                    }
                };
                let pixel = atmosphere
                    .composite(&r.ray, r.t_end, r.surface, &lights)
                    .unwrap();
                (pixel, shadow.get())
            })
            .collect();
        let seconds = start.elapsed().as_secs_f64();
        let shadow_rays = results.iter().map(|r| r.1).sum::<u64>();
        Run {
            pixels: results.iter().map(|r| r.0).collect(),
            samples: shadow_rays / lights,
            shadow_rays,
            seconds,
        }
    }
}

/// Oblique rays through σ = 0.3·e^(−0.8·z) under an overhead light, shadowed in stripes
/// of width 0.7 along x, ending on a surface of colour 0.5.
struct MistCase {
    mist: ExponentialMist,
    rays: Vec<(Ray, f64, Vec<f64>)>,
}

const STRIPE: f64 = 0.7;
const MIST_SURFACE: f64 = 0.5;

impl MistCase {
    fn new(count: usize) -> Self {
        let mist = ExponentialMist::new(0.3, 0.8).unwrap();
        let rays = (0..count)
            .map(|i| {
                let u = (i as f64 + 0.5) / count as f64;
                // Elevations from −0.1 to 0.6, altitudes 0.2 to 3, lengths 5 to 40.
                let z_d = -0.1 + 0.7 * u;
                let h0 = 0.2 + 2.8 * ((i * 7) % count) as f64 / count as f64;
                let length = 5.0 + 35.0 * ((i * 13) % count) as f64 / count as f64;
                let d_x = (1.0 - z_d * z_d).sqrt();
                let ray = Ray::new(DVec3::new(0.0, 0.0, h0), DVec3::new(d_x, 0.0, z_d)).unwrap();
                let mut edges = Vec::new();
                let mut n = 1.0;
                while n * STRIPE / d_x < length {
                    edges.push(n * STRIPE / d_x);
                    n += 1.0;
                }
                (ray, length, edges)
            })
            .collect();
        Self { mist, rays }
    }
}

impl Case for MistCase {
    fn name(&self) -> &str {
        "mist (closed form)"
    }
    fn chapter(&self) -> StepRule {
        StepRule::CHAPTER
    }
    fn max_step(&self) -> f64 {
        1.0
    }
    fn run(&self, rule: StepRule) -> Run {
        let shader = SingleScattering {
            step: rule,
            ..SingleScattering::default()
        };
        let k = shader.extinction;
        let (a, b) = (self.mist.density_value(), self.mist.falloff());
        let model = DensityModel::from(self.mist);
        let start = Instant::now();
        let results: Vec<(Rgb, u64)> = self
            .rays
            .par_iter()
            .map(|(ray, length, _)| {
                let light = |p: DVec3| {
                    if (p.x / STRIPE).floor() as i64 % 2 != 0 {
                        Rgb::ZERO
                    } else {
                        (-k * a * (-b * p.z).exp() / b).exp()
                    }
                };
                let got = shader.march(&model, ray, *length, light).unwrap();
                (got.composite(Rgb::splat(MIST_SURFACE)), got.evaluations)
            })
            .collect();
        let seconds = start.elapsed().as_secs_f64();
        let samples = results.iter().map(|r| r.1).sum::<u64>();
        Run {
            pixels: results.iter().map(|r| r.0).collect(),
            samples,
            shadow_rays: samples,
            seconds,
        }
    }
    fn exact(&self) -> Option<Vec<Rgb>> {
        let k = SingleScattering::default().extinction;
        Some(
            self.rays
                .iter()
                .map(|(ray, length, edges)| {
                    mist_under_overhead_light(&self.mist, ray, *length, edges, k)
                        .composite(Rgb::splat(MIST_SURFACE))
                })
                .collect(),
        )
    }
}

/// (max, RMS) of the per-channel differences.
fn errors(got: &[Rgb], want: &[Rgb]) -> (f64, f64) {
    let (mut max, mut sum) = (0.0f64, 0.0);
    for (g, w) in got.iter().zip(want) {
        let d = (*g - *w).abs();
        max = max.max(d.max_element());
        sum += d.length_squared();
    }
    (max, (sum / (3 * got.len()) as f64).sqrt())
}

/// One point of a sweep.
#[derive(Clone, Copy)]
struct Point {
    parameter: f64,
    samples: f64,
    shadow: f64,
    micros: f64,
    max: f64,
    rms: f64,
}

fn sweep(case: &dyn Case, reference: &[Rgb], rules: &[(f64, StepRule)]) -> Vec<Point> {
    rules
        .iter()
        .map(|&(parameter, rule)| {
            let run = case.run(rule);
            let n = run.pixels.len() as f64;
            let (max, rms) = errors(&run.pixels, reference);
            if std::env::var_os("STEP_RULES_DEBUG").is_some() {
                let worst = (0..reference.len())
                    .max_by(|&i, &j| {
                        let e = |i: usize| (run.pixels[i] - reference[i]).abs().max_element();
                        e(i).total_cmp(&e(j))
                    })
                    .unwrap();
                eprintln!(
                    "{} {rule:?}: worst pixel {worst}: {} vs reference {}",
                    case.name(),
                    run.pixels[worst],
                    reference[worst]
                );
            }
            Point {
                parameter,
                samples: run.samples as f64 / n,
                shadow: run.shadow_rays as f64 / n,
                micros: run.seconds * 1e6 / n,
                max,
                rms,
            }
        })
        .collect()
}

/// Samples per ray (and µs per ray) at which the sweep's `error` (max or RMS) first falls
/// to `target`, interpolated log-log between the bracketing points; `None` if never.
fn at_error(points: &[Point], target: f64, error: impl Fn(&Point) -> f64) -> Option<(f64, f64)> {
    let mut sorted = points.to_vec();
    sorted.sort_by(|a, b| a.samples.total_cmp(&b.samples));
    if error(&sorted[0]) <= target {
        return Some((sorted[0].samples, sorted[0].micros));
    }
    for w in sorted.windows(2) {
        let (p, q) = (w[0], w[1]);
        let (ep, eq) = (error(&p), error(&q));
        if ep > target && eq <= target {
            let f = (target.ln() - ep.ln()) / (eq.ln() - ep.ln());
            let lerp = |a: f64, b: f64| (a.ln() + f * (b.ln() - a.ln())).exp();
            return Some((lerp(p.samples, q.samples), lerp(p.micros, q.micros)));
        }
    }
    None
}

fn main() {
    let grid: u32 = std::env::args()
        .nth(1)
        .map_or(48, |s| s.parse().expect("grid width"));
    let cases: Vec<Box<dyn Case>> = vec![
        Box::new(MistCase::new(256)),
        Box::new(SceneCase::new(
            "planet-shadowed",
            grid,
            StepRule::Chapter {
                k: 35.0,
                min_step: 0.0002,
                max_step: 0.0015,
            },
        )),
        // godrays had the chapter's rule until the adaptive one replaced it.
        Box::new(SceneCase::new(
            "godrays",
            grid,
            StepRule::Chapter {
                k: 35.0,
                min_step: 0.05,
                max_step: 0.5,
            },
        )),
    ];
    let scales: Vec<f64> = (-3..=8).map(|i| 0.5f64.powi(i)).collect();
    let tolerances = [
        1.0 / 4.0,
        1.0 / 16.0,
        1.0 / 64.0,
        1.0 / 256.0,
        1.0 / 1024.0,
        1.0 / 4096.0,
        1.0 / 16384.0,
        1.0 / 65536.0,
    ];
    let mut panels = Vec::new();
    println!(
        "| set | rule | parameter | samples/ray | shadow rays/ray | µs/ray (2 threads) | max error | RMS error |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let mut summary = Vec::new();
    let mut rms_summary = Vec::new();
    for case in &cases {
        let started = Instant::now();
        let max_step = case.max_step();
        let reference = case.exact().unwrap_or_else(|| {
            let fine = |divisor: f64| StepRule::Adaptive {
                tolerance: 1e-7,
                min_step: 1e-12,
                max_step: max_step / divisor,
                clear_step: None,
            };
            let reference = case.run(fine(16.0));
            // The reference's own sampling error, estimated against four times coarser
            // sample spacing (an upper estimate: most of it is the coarser one's).
            let coarser = case.run(fine(4.0));
            let (check_max, check_rms) = errors(&coarser.pixels, &reference.pixels);
            eprintln!(
                "{}: reference {:.0} samples/ray, {:.1} s; max_step/4 against it: max {check_max:.2e}, RMS {check_rms:.2e}",
                case.name(),
                reference.samples as f64 / reference.pixels.len() as f64,
                reference.seconds
            );
            println!(
                "\n{}: reference = adaptive, tolerance 1e-7, max_step/16; the same at max_step/4 differs from it by max {check_max:.2e}, RMS {check_rms:.2e}\n",
                case.name()
            );
            reference.pixels
        });
        let StepRule::Chapter {
            k,
            min_step,
            max_step: chapter_max,
        } = case.chapter()
        else {
            panic!("the built-in uses the chapter's rule")
        };
        let chapter_rules: Vec<(f64, StepRule)> = scales
            .iter()
            .map(|&s| {
                (
                    k / s,
                    StepRule::Chapter {
                        k: k / s,
                        min_step: min_step * s,
                        max_step: chapter_max * s,
                    },
                )
            })
            .collect();
        // Refine until a ray costs more than 40 000 samples.
        let mut chapter: Vec<Point> = Vec::new();
        for rule in &chapter_rules {
            if chapter.last().is_some_and(|p| p.samples > 40_000.0) {
                break;
            }
            chapter.extend(sweep(case.as_ref(), &reference, std::slice::from_ref(rule)));
        }
        let mut series = vec![("chapter".to_string(), chapter)];
        let mut variants = vec![(4.0, None), (1.0, None), (0.25, None)];
        if case.knows_shadows() {
            variants.extend([(1.0, Some(16.0)), (0.25, Some(64.0)), (0.0625, Some(256.0))]);
        }
        for (factor, clear) in variants {
            let rules: Vec<(f64, StepRule)> = tolerances
                .iter()
                .map(|&tolerance| {
                    (
                        tolerance,
                        StepRule::Adaptive {
                            tolerance,
                            min_step: 1e-12,
                            max_step: factor * max_step,
                            clear_step: clear.map(|c: f64| c * max_step),
                        },
                    )
                })
                .collect();
            let clear = clear.map_or(String::new(), |c| format!(", clear_step ×{c}"));
            series.push((
                format!("adaptive, max_step ×{factor}{clear}"),
                sweep(case.as_ref(), &reference, &rules),
            ));
        }
        for (rule, points) in &series {
            for p in points {
                let parameter = if rule == "chapter" {
                    format!("k = {:.0}", p.parameter)
                } else {
                    format!("tol = 1/{:.0}", 1.0 / p.parameter)
                };
                println!(
                    "| {} | {rule} | {parameter} | {:.0} | {:.0} | {:.0} | {:.2e} | {:.2e} |",
                    case.name(),
                    p.samples,
                    p.shadow,
                    p.micros,
                    p.max,
                    p.rms
                );
            }
        }
        for target in [1.0 / 512.0, 1.0 / 4096.0] {
            for (rule, points) in &series[1..] {
                summary.push((
                    format!("{}, {rule}", case.name()),
                    target,
                    at_error(&series[0].1, target, |p| p.max),
                    at_error(points, target, |p| p.max),
                ));
            }
        }
        for target in [1.0 / 2048.0, 1.0 / 8192.0] {
            for (rule, points) in &series[1..] {
                rms_summary.push((
                    format!("{}, {rule}", case.name()),
                    target,
                    at_error(&series[0].1, target, |p| p.rms),
                    at_error(points, target, |p| p.rms),
                ));
            }
        }
        eprintln!("{}: {:.0} s", case.name(), started.elapsed().as_secs_f64());
        panels.push((case.name().to_string(), series));
    }
    print_summary("max error", &summary);
    print_summary("RMS error", &rms_summary);
    plot(&panels);
}

/// A rule's name and, at an error target, the chapter's and its cost (samples, µs).
type Summary = (String, f64, Option<(f64, f64)>, Option<(f64, f64)>);

/// The equal-error table for one error measure.
fn print_summary(measure: &str, summary: &[Summary]) {
    println!();
    println!(
        "| set, adaptive rule | {measure} | chapter samples/ray | adaptive samples/ray | ratio | chapter µs/ray | adaptive µs/ray | ratio |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let show = |v: Option<(f64, f64)>, i: usize| {
        v.map_or("not reached".to_string(), |v| {
            format!("{:.0}", if i == 0 { v.0 } else { v.1 })
        })
    };
    for (name, target, c, a) in summary {
        let ratio = |i: usize| match (c, a) {
            (Some(c), Some(a)) => {
                let (c, a) = if i == 0 { (c.0, a.0) } else { (c.1, a.1) };
                format!("{:.1}×", c / a)
            }
            _ => "—".to_string(),
        };
        println!(
            "| {name} | 1/{:.0} | {} | {} | {} | {} | {} | {} |",
            1.0 / target,
            show(*c, 0),
            show(*a, 0),
            ratio(0),
            show(*c, 1),
            show(*a, 1),
            ratio(1)
        );
    }
}

/// A rule's name and its sweep.
type Series = (String, Vec<Point>);

fn plot(panels: &[(String, Vec<Series>)]) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/images/step-rules.png"
    );
    let font = std::fs::read("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")
        .expect("DejaVu Sans for the plot's text");
    plotters::style::register_font(
        "sans-serif",
        FontStyle::Normal,
        Box::leak(font.into_boxed_slice()),
    )
    .ok();
    let root = BitMapBackend::new(path, (1500, 520)).into_drawing_area();
    root.fill(&WHITE).unwrap();
    let areas = root.split_evenly((1, panels.len()));
    for (area, (name, series)) in areas.iter().zip(panels) {
        // The chapter's sweep and three of the adaptive ones, on common axes.
        let shown: Vec<&Series> = series
            .iter()
            .filter(|s| {
                matches!(
                    s.0.as_str(),
                    "chapter"
                        | "adaptive, max_step ×1"
                        | "adaptive, max_step ×1, clear_step ×16"
                        | "adaptive, max_step ×0.0625, clear_step ×256"
                )
            })
            .collect();
        let (x_min, x_max, y_min, y_max) = (2.0, 1e5, 1e-6, 1.0);
        let mut chart = ChartBuilder::on(area)
            .caption(name.as_str(), ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d((x_min..x_max).log_scale(), (y_min..y_max).log_scale())
            .unwrap();
        chart
            .configure_mesh()
            .x_desc("samples (= shadow rays) per ray")
            .y_desc("max pixel error (linear)")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| format!("{y:.0e}"))
            .label_style(("sans-serif", 14))
            .draw()
            .unwrap();
        let colors = [RED, BLUE, GREEN, MAGENTA];
        for ((label, points), &color) in shown.iter().copied().zip(&colors) {
            let label = if label == "chapter" {
                "chapter, k swept (steps scaled)".to_string()
            } else {
                format!("{label}, tolerance swept")
            };
            let line: Vec<(f64, f64)> = points.iter().map(|p| (p.samples, p.max)).collect();
            chart
                .draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))
                .unwrap()
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(line.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .unwrap();
        }
        for (target, label) in [(1.0 / 512.0, "1/512"), (1.0 / 4096.0, "1/4096")] {
            chart
                .draw_series(LineSeries::new(
                    [(x_min, target), (x_max, target)],
                    BLACK.mix(0.3),
                ))
                .unwrap()
                .label(label)
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.3)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .position(SeriesLabelPosition::LowerLeft)
            .draw()
            .unwrap();
    }
    root.present().unwrap();
    println!("\nwrote {path}");
}
