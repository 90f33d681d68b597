//! The numerical methods on models without closed forms (Earth's Rayleigh and Mie layers
//! in km, their sum, the chapter's planet, a tabulated profile) against an external
//! high-precision reference: mpmath quadrature at 30+ digits, cross-checked by a second
//! quadrature (`tools/reference/planetary_reference.py`, committed output in
//! `tests/data/planetary_reference.jsonl`).

mod common;

use aerial::Ray;
use aerial::depth::Method;
use common::reference_data::{self, Case};

const DATA: &str = include_str!("data/planetary_reference.jsonl");

fn cases() -> impl Iterator<Item = (Case, Ray, f64, f64)> {
    reference_data::cases(DATA).map(|case| {
        let (ray, t_end) = case.ray();
        let tau: f64 = case.tau.parse().unwrap();
        (case, ray, t_end, tau)
    })
}

#[test]
fn reference_integrator_agrees_with_mpmath_to_1e_minus_10() {
    let mut worst = (0.0f64, String::new());
    for (case, ray, t_end, want) in cases() {
        let got = case
            .model
            .optical_depth(&ray, t_end, &Method::Reference { rel_tol: 1e-12 })
            .unwrap()
            .tau;
        let rel = if want == 0.0 {
            got
        } else {
            ((got - want) / want).abs()
        };
        if rel > worst.0 {
            worst = (rel, case.name.clone());
        }
        assert!(rel <= 1e-10, "{}: {got} vs {want}", case.name);
    }
    println!(
        "reference: worst relative error {:.2e} ({})",
        worst.0, worst.1
    );
}

#[test]
fn bounded_methods_meet_epsilon_against_mpmath() {
    let (mut chapter_cases, mut chapter_answered) = (0, 0);
    for epsilon in [0.5, 1.0 / 64.0, 1.0 / 512.0, 1e-4, 1e-6, 1e-9] {
        let mut worst = 0.0f64;
        for (case, ray, t_end, want) in cases() {
            let t_true = (-want).exp();
            let e = case
                .model
                .optical_depth(&ray, t_end, &Method::Bounded { epsilon })
                .unwrap();
            let error = ((-e.tau).exp() - t_true).abs();
            worst = worst.max(error);
            assert!(
                error <= epsilon,
                "{} ε = {epsilon:e}: |ΔT| = {error:e}",
                case.name
            );
            let chapter = Method::BoundedChapter { epsilon };
            if epsilon >= 1e-4 {
                chapter_cases += 1;
                if let Ok(e) = case.model.optical_depth(&ray, t_end, &chapter) {
                    let error = ((-e.tau).exp() - t_true).abs();
                    assert!(
                        error <= epsilon,
                        "{} chapter ε = {epsilon:e}: |ΔT| = {error:e}",
                        case.name
                    );
                    chapter_answered += 1;
                }
            }
        }
        println!("bounded ε = {epsilon:.1e}: worst |ΔT| = {worst:.2e}");
    }
    // The chapter's checks above run only where it answers: it must mostly (2379 of
    // 2808 cases on 14 Dec), or they check nothing.
    println!("chapter: {chapter_answered} of {chapter_cases} answered");
    assert!(
        chapter_answered * 4 >= chapter_cases * 3,
        "chapter answered {chapter_answered} of {chapter_cases}"
    );
}
