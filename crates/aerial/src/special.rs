//! The error-function family used by the closed forms.
//!
//! These are thin, named wrappers so that the choice of implementation is made in one
//! place. `erf`/`erfc` come from `libm` (the FreeBSD msun algorithms; measured in
//! `docs/special-functions.md`: erf within 0.67 ulp, erfc within 2.3 ulp); the scaled
//! complementary error function erfcx(x) = e^(x²)·erfc(x), which no libm offers, comes from
//! `puruspe` (≤ 2 ulp for x ≥ 0, about the cost of one `exp`; see
//! `docs/special-functions.md` for the comparison behind this choice). The integrators
//! only call it with x ≥ 0.

/// The error function erf(x) = (2/√π)·∫₀ˣ e^(−t²) dt.
#[inline]
pub fn erf(x: f64) -> f64 {
    libm::erf(x)
}

/// The complementary error function erfc(x) = 1 − erf(x), accurate where erf(x) → 1.
#[inline]
pub fn erfc(x: f64) -> f64 {
    libm::erfc(x)
}

/// The scaled complementary error function erfcx(x) = e^(x²)·erfc(x).
///
/// Decreasing, erfcx(0) = 1, erfcx(x) ~ 1/(x·√π) as x → ∞ (no underflow where erfc
/// would), erfcx(+∞) = 0; overflows to +∞ for x below about −26.6.
#[inline]
pub fn erfcx(x: f64) -> f64 {
    puruspe::erfcx(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values from mpmath at 30 digits (`erfc(x)*exp(x**2)`), independent of puruspe.
    #[test]
    #[allow(clippy::excessive_precision)] // mpmath digits kept as printed
    fn erfcx_matches_mpmath_values() {
        let cases = [
            (0.0, 1.0),
            (0.5, 0.615_690_344_192_925_874_9),
            (1.0, 0.427_583_576_155_807_004_4),
            (5.0, 0.110_704_637_733_068_626_4),
            (30.0, 0.018_795_888_861_416_751_5),
            (1e10, 5.641_895_835_477_562_869e-11),
        ];
        for (x, want) in cases {
            let got = erfcx(x);
            assert!(
                ((got - want) / want).abs() < 4e-16,
                "erfcx({x}) = {got}, want {want}"
            );
        }
        assert_eq!(erfcx(f64::INFINITY), 0.0);
        assert!(
            erfcx(f64::NAN).is_nan(),
            "NaN propagates instead of panicking"
        );
    }

    /// Against mpmath at 50 digits over the whole domain the integrators use, x ≥ 0:
    /// [0, 8] from `lanes/erfcx_reference.txt` (2232 points, every table interval end and
    /// its neighbours, tiny arguments) and [8, 10³⁰⁰] from `erfcx_large_reference.txt`
    /// (2100 points, log-spread, and dense just past 8; beyond 10⁴ by the asymptotic
    /// series), both from `tools/reference/`: within 2 ulp, the bound `docs/special-
    /// functions.md` measured for puruspe.
    #[test]
    fn erfcx_is_within_two_ulp_of_mpmath_from_0_to_1e300() {
        let files = [
            include_str!("lanes/erfcx_reference.txt"),
            include_str!("erfcx_large_reference.txt"),
        ];
        let mut worst = (0, 0.0);
        let mut points = 0;
        for line in files.iter().flat_map(|f| f.lines()) {
            let (x, want) = line.split_once(' ').expect("two fields");
            let (x, want): (f64, f64) = (x.parse().unwrap(), want.parse().unwrap());
            let error = crate::lanes::tests::ulps(erfcx(x), want);
            assert!(error <= 2, "erfcx({x:e}) = {:e}, mpmath {want:e}", erfcx(x));
            if error > worst.0 {
                worst = (error, x);
            }
            points += 1;
        }
        assert!(points > 4000, "{points} points");
        eprintln!(
            "erfcx: worst {} ulp (at {:e}) over {points} points",
            worst.0, worst.1
        );
    }
}
