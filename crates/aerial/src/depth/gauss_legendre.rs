//! Gauss–Legendre rules on [−1, 1], nodes and weights from mpmath at 40 digits
//! (Newton's method on Pₙ; see `tools/reference/gauss_legendre.py`).

/// The 8-point rule's positive nodes and their weights; the rule is symmetric.
/// Exact for polynomials of degree ≤ 15.
pub const GL8: [(f64, f64); 4] = [
    (0.960_289_856_497_536_231_68, 0.101_228_536_290_376_259_15),
    (0.796_666_477_413_626_739_59, 0.222_381_034_453_374_470_54),
    (0.525_532_409_916_328_985_82, 0.313_706_645_877_887_287_34),
    (0.183_434_642_495_649_804_94, 0.362_683_783_378_361_982_97),
];

/// ∫ f over [mid − half, mid + half] by the 8-point rule.
#[inline]
pub fn integrate8(mid: f64, half: f64, f: impl Fn(f64) -> f64) -> f64 {
    let mut sum = 0.0;
    for (node, weight) in GL8 {
        let dx = half * node;
        sum += weight * (f(mid - dx) + f(mid + dx));
    }
    half * sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_sum_to_two_and_rule_is_exact_for_degree_fifteen() {
        let total: f64 = GL8.iter().map(|(_, w)| 2.0 * w).sum();
        assert!((total - 2.0).abs() < 4e-16);
        // ∫₀¹ x¹⁴ dx = 1/15 (degree 14 even part) and ∫₋₁¹ x¹⁵ = 0, closed forms.
        let got = integrate8(0.5, 0.5, |x| x.powi(14));
        assert!((got - 1.0 / 15.0).abs() < 1e-16, "{got}");
        assert!(integrate8(0.0, 1.0, |x| x.powi(15)).abs() < 1e-16);
    }
}
