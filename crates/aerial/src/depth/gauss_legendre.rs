//! Gauss–Legendre rules on [−1, 1], nodes and weights from mpmath at 40 digits
//! (Newton's method on Pₙ; `python3 tools/reference/gauss_legendre.py 4`).

/// The 4-point rule's positive nodes and their weights; the rule is symmetric.
/// Exact for polynomials of degree ≤ 7. For f = e^(a·z) on [−1, 1] its relative error is
/// about 2.9·10⁻⁷·a⁸ (the Gauss remainder f⁽⁸⁾(ξ)·2⁹(4!)⁴/(9·(8!)³)), below 10⁻¹⁷ for
/// |a| ≤ 0.05.
#[allow(clippy::excessive_precision)] // 20 digits as printed by mpmath; rounding is the compiler's.
pub const GL4: [(f64, f64); 2] = [
    (0.861_136_311_594_052_575_22, 0.347_854_845_137_453_857_37),
    (0.339_981_043_584_856_264_8, 0.652_145_154_862_546_142_63),
];

/// ∫ f over [mid − half, mid + half] by the 4-point rule (the closed forms take
/// [`sum4`], to look at the sum before the factor `half`).
#[cfg(test)]
pub fn integrate4(mid: f64, half: f64, f: impl Fn(f64) -> f64) -> f64 {
    half * sum4(mid, half, f)
}

/// The 4-point rule's weighted sum Σ wᵢ·f(mid ± half·zᵢ), [`integrate4`] without its
/// factor `half` (so that `half * sum4(..)` is `integrate4`'s bits).
#[inline]
pub fn sum4(mid: f64, half: f64, f: impl Fn(f64) -> f64) -> f64 {
    let mut sum = 0.0;
    for (node, weight) in GL4 {
        let dx = half * node;
        sum += weight * (f(mid - dx) + f(mid + dx));
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_sum_to_two_and_rule_is_exact_for_degree_seven() {
        let total: f64 = GL4.iter().map(|(_, w)| 2.0 * w).sum();
        assert!((total - 2.0).abs() < 4e-16);
        // Closed forms: ∫₀¹ x⁶ dx = 1/7, ∫₋₁¹ x⁷ dx = 0, and ∫₀¹ x⁸ dx = 1/9 is NOT exact.
        let got = integrate4(0.5, 0.5, |x| x.powi(6));
        assert!((got - 1.0 / 7.0).abs() < 1e-16, "{got}");
        assert!(integrate4(0.0, 1.0, |x| x.powi(7)).abs() < 1e-16);
        assert!((integrate4(0.5, 0.5, |x| x.powi(8)) - 1.0 / 9.0).abs() > 1e-6);
    }

    /// The 4-point rule's truncation error on e^(a·z) over [−1, 1], a = 0.05, is
    /// 5.6·10⁻¹⁸ relative (mpmath): below what f64 resolves, so the computed integral is
    /// the closed form's to within rounding (a 3-point rule errs by 5·10⁻¹³ and fails).
    #[test]
    fn a_slowly_varying_exponential_is_integrated_to_rounding() {
        // ∫₋₁¹ e^(a·z) dz = 2·sinh(a)/a in closed form.
        let a = 0.05f64;
        let got = integrate4(0.0, 1.0, |z| (a * z).exp());
        let want = 2.0 * a.sinh() / a;
        assert!(((got - want) / want).abs() < 1e-16, "{got} vs {want}");
    }
}
