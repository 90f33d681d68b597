//! The `reference` integrator against independent mpmath values
//! (`tools/reference/reference_integrator.py`, committed output in
//! `tests/data/reference_integrator.jsonl`): long segments whose air lies within a few
//! scale lengths of one end or small inside (`a/…`, where a rule on the whole missed it
//! and τ = 0 or only the background was accepted), the independent check's queries on
//! which it converged falsely or ran to its budget with errors of up to 5 % (`b/…`),
//! short segments far from a radial centre whose fold coordinate t + β rounded their
//! length away (`c/…`, errors of up to 0.5 % at t_end = 10⁻¹²), and the check's random hard geometries.
//!
//! Contract under test, at rel_tol = 1e−12: relative error ≤ 10·rel_tol + 8·κ·2⁻⁵³, κ the
//! inputs' condition number (written by the generator: what their own rounding moves τ
//! by, as for the closed forms); +∞ exactly where τ is infinite; below 10⁻³⁰⁰ anything
//! below 10⁻²⁹⁷. Run against the integrator before this test was added (one 10-point rule
//! on each bare piece, σ from the ray's origin, tolerance per piece), it failed on 256 of
//! its 578 cases: τ = 0 for 0.83 (`a/2`) and for 1.07·10⁶ (`a/11`), 57 cases run to the
//! 5·10⁷-evaluation budget (`b/14`: 5 % off), errors of 0.5 % on the short segments
//! (`c/1`), and it took 148 s; now 0.05 s, at most 6·10⁴ evaluations a case.

mod common;

use aerial::depth::reference;
use common::reference_data::Case;
use serde::Deserialize;
use std::collections::BTreeMap;

const DATA: &str = include_str!("data/reference_integrator.jsonl");
const REL_TOL: f64 = 1e-12;
const UNDERFLOW: f64 = 1e-300;
/// Cases outside the contract for reasons this integrator does not yet address, reported
/// and not failed (each still checked to stay wrong the known way, so that a fix shows):
/// - `b/109`: σ itself is ~3·10³¹⁴ > `f64::MAX` on a segment of 1.2·10⁻¹¹ whose τ,
///   4·10³⁰³, is finite: σ is not representable, the answer is +∞;
/// - `b/285`: a radial layer whose fold coordinate |β| = 5.7·10⁴ has an ulp (7·10⁻¹²)
///   beyond the segment (9.3·10⁻¹³): β + t_end rounds to β and the shared piece builder
///   (`depth::along`) drops the segment for that layer, so 91 % of τ is missing.
const KNOWN: [(&str, &str); 2] = [("b/109", "inf"), ("b/285", "2.8088087855376e-15")];

/// The generator's κ beside each case (the case itself is read as the other files' are).
#[derive(Deserialize)]
struct Kappa {
    kappa: f64,
}

#[test]
fn reference_matches_mpmath_within_its_tolerance() {
    let mut worst: BTreeMap<String, (f64, String, usize, u64)> = BTreeMap::new();
    let mut failures = Vec::new();
    let mut checked = 0;
    for text in DATA.lines() {
        let case: Case = serde_json::from_str(text).expect("reference line parses");
        let Kappa { kappa } = serde_json::from_str(text).expect("reference line has κ");
        let (ray, t_end) = case.ray();
        let got = match reference::optical_depth(&case.model, &ray, t_end, REL_TOL) {
            Ok(got) => got,
            Err(e) => {
                failures.push(format!("{}: {e}", case.name));
                continue;
            }
        };
        checked += 1;
        let family = case.name.split('/').next().unwrap().to_owned();
        let entry = worst.entry(family).or_insert((0.0, String::new(), 0, 0));
        entry.2 += 1;
        entry.3 = entry.3.max(got.evaluations);
        let tau = got.tau;
        let ok = match case.tau.as_str() {
            "inf" => tau == f64::INFINITY,
            text => {
                let want: f64 = text.parse().unwrap();
                if want == f64::INFINITY {
                    tau == f64::INFINITY
                } else if want < UNDERFLOW {
                    tau < 1e3 * UNDERFLOW
                } else {
                    let rel = ((tau - want) / want).abs();
                    let allowed = 10.0 * REL_TOL + 8.0 * kappa * f64::EPSILON / 2.0;
                    let known = KNOWN.iter().any(|(name, _)| *name == case.name);
                    if rel / allowed > entry.0 && !known {
                        *entry = (rel / allowed, case.name.clone(), entry.2, entry.3);
                    }
                    rel <= allowed
                }
            }
        };
        if let Some((_, known)) = KNOWN.iter().find(|(name, _)| *name == case.name) {
            println!("known: {} gives {tau:e}, want {}", case.name, case.tau);
            assert!(!ok, "{} is right now: drop it from KNOWN", case.name);
            let known: f64 = known.parse().unwrap();
            assert!(
                tau == known || ((tau - known) / known).abs() < 1e-9,
                "{}: {tau:e}",
                case.name
            );
            continue;
        }
        if !ok {
            failures.push(format!(
                "{}: got {tau:e} ({} evaluations), want {} (κ = {kappa:.2e})",
                case.name, got.evaluations, case.tau
            ));
        }
    }
    for (family, (ratio, name, count, evaluations)) in &worst {
        println!(
            "{family:>7}: {count:>4} cases, worst error/allowed {ratio:.2e} ({name}), most evaluations {evaluations}"
        );
    }
    assert!(
        failures.is_empty(),
        "{} of {checked} cases outside the contract:\n{}",
        failures.len(),
        failures.join("\n")
    );
    assert!(checked > 500, "{checked}");
}

/// `REFERENCE_QUERIES=file [REL_TOL=t] cargo test --release --test reference_integrator -- --ignored
/// --nocapture`: τ and evaluations for each case line of the file (κ and τ not needed).
#[test]
#[ignore = "a measuring tool, not a check"]
fn report_queries() {
    let Ok(path) = std::env::var("REFERENCE_QUERIES") else {
        return;
    };
    let rel_tol = std::env::var("REL_TOL").map_or(REL_TOL, |t| t.parse().unwrap());
    for text in std::fs::read_to_string(path).unwrap().lines() {
        let case: Case = serde_json::from_str(text).expect("query line parses");
        let (ray, t_end) = case.ray();
        let got = reference::optical_depth(&case.model, &ray, t_end, rel_tol).unwrap();
        println!("{} {:e} {}", case.name, got.tau, got.evaluations);
    }
}
