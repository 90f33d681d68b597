//! Every closed-form optical depth against independent high-precision values: mpmath at
//! 60+ digits (`tools/reference/closed_form_reference.py`, committed output in
//! `tests/data/closed_form_reference.jsonl`), computed from the exact double inputs with
//! its own algebra and cross-checked there against numerical quadrature.
//!
//! Contract under test: relative error ≤ 1e−12 wherever the inputs' conditioning allows
//! it (κ·2⁻⁵³ ≤ 3·10⁻¹³, κ = Σᵢ |∂ln τ/∂ln xᵢ|: the generator drops the cases beyond, and
//! unbounded rays too close to level for the sign of up·d to be resolved, since there no
//! f64 evaluation can meet 1e−12; see `depth::closed_form`); +∞ exactly where τ is
//! infinite; 0 only where the true τ is below ~1e−300; never NaN.

mod common;

use aerial::density::DensityModel;
use common::reference_data;
use std::collections::BTreeMap;

const DATA: &str = include_str!("data/closed_form_reference.jsonl");
const TOLERANCE: f64 = 1e-12;
/// Below this the contract allows underflow to 0 or subnormal imprecision.
const UNDERFLOW: f64 = 1e-300;

#[test]
fn closed_forms_match_mpmath_to_1e_minus_12() {
    let checked = within_contract(|case| {
        let (ray, t_end) = case.ray();
        Some(
            case.model
                .closed_form_optical_depth(&ray, t_end)
                .expect("reference models have closed forms"),
        )
    });
    assert!(checked > 10_000, "{checked}");
}

/// The mist prepared for the ray's origin ([`MistFromOrigin`]: one `expm1` per ray, the
/// downward form ψ(u) = expm1(u)/u its own) against the same mpmath values and contract.
#[test]
fn mist_from_its_origin_matches_mpmath_to_1e_minus_12() {
    let checked = within_contract(|case| match &case.model {
        DensityModel::ExponentialMist(mist) => {
            let (ray, t_end) = case.ray();
            Some(mist.from_origin(ray.origin()).optical_depth(&ray, t_end))
        }
        _ => None,
    });
    assert!(checked > 2_000, "{checked}");
}

/// The mist's form in lanes ([`MistFromOrigin::optical_depth_lanes`]: ψ by its series,
/// no `expm1`) against the same mpmath values and contract, each case in every lane, on
/// the cases in its domain (|B·z_d·t_end| ≤ 1/2, or unbounded); the others it declines.
#[test]
fn mist_in_lanes_matches_mpmath_to_1e_minus_12() {
    use aerial::lanes::LANES;
    let checked = within_contract(|case| match &case.model {
        DensityModel::ExponentialMist(mist) => {
            let (ray, t_end) = case.ray();
            let d = ray.direction();
            let directions = [[d.x; LANES], [d.y; LANES], [d.z; LANES]];
            let lanes = mist
                .from_origin(ray.origin())
                .optical_depth_lanes(&directions, &[t_end; LANES])?;
            assert!(lanes.iter().all(|tau| tau.to_bits() == lanes[0].to_bits()));
            Some(lanes[0])
        }
        _ => None,
    });
    assert!(checked > 500, "{checked}");
}

/// Checks `tau` (None: not applicable) on every reference case against the contract,
/// prints the worst relative error per family and returns the cases checked.
fn within_contract(tau: impl Fn(&reference_data::Case) -> Option<f64>) -> usize {
    let mut worst: BTreeMap<String, (f64, String, usize)> = BTreeMap::new();
    let mut failures = Vec::new();
    let mut checked = 0;
    for case in reference_data::cases(DATA) {
        let family = case.name.split('/').next().unwrap().to_owned();
        let Some(got) = tau(&case) else {
            continue;
        };
        checked += 1;
        let entry = worst.entry(family).or_insert((0.0, String::new(), 0));
        entry.2 += 1;
        let ok = match case.tau.as_str() {
            "inf" => got == f64::INFINITY,
            text => {
                let want: f64 = text.parse().unwrap();
                if want == f64::INFINITY {
                    // Finite but beyond f64::MAX: the correctly rounded result is +∞.
                    got == f64::INFINITY
                } else if got.is_nan()
                    || got == f64::INFINITY && want.is_finite() && want < f64::MAX
                {
                    false
                } else if want < UNDERFLOW {
                    got < 1e3 * UNDERFLOW
                } else {
                    let rel = ((got - want) / want).abs();
                    if rel > entry.0 {
                        *entry = (rel, case.name.clone(), entry.2);
                    }
                    rel <= TOLERANCE
                }
            }
        };
        if !ok {
            failures.push(format!("{}: got {got:e}, want {}", case.name, case.tau));
        }
    }
    for (family, (rel, name, count)) in &worst {
        println!("{family:>18}: {count:>5} cases, worst relative error {rel:.2e} ({name})");
    }
    assert!(
        failures.is_empty(),
        "{} of {checked} cases outside the contract:\n{}",
        failures.len(),
        failures
            .iter()
            .take(40)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
    checked
}
