//! The error-function family used by the closed forms, and [`mul_exp`], a·e^x without a
//! spurious overflow or underflow of its factors.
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

/// a·e^x for a ≥ 0, without the spurious overflow or underflow of its two factors.
///
/// The densities A·e^(−B·h) and the closed forms are such products, and e^x alone leaves
/// the range (x > 709.78 or x < −708.40) while a·e^x may be an ordinary number: A = 10⁻³¹⁰
/// 714 scale heights below a mist's base is σ ≈ 1.2, not 10⁻³¹⁰·∞ = ∞; A = 10³⁰⁰ 800
/// above it is σ ≈ 3.7·10⁻⁴⁸, not 10³⁰⁰·0 = 0.
///
/// - Where e^x is a normal finite number: `a * x.exp()`, to the bit (the cost of the
///   fix there is one well-predicted comparison).
/// - Elsewhere (e^x overflowed, or underflowed to 0 or to a subnormal, or x is NaN):
///   `scaled_exp(&[a], &[], x)`, which forms the product without leaving the range:
///   within ~2 ulp of a·e^x for the given doubles a and x, +∞ only where a·e^x exceeds
///   `f64::MAX`, 0 only where it underflows. Its relative error is far below the
///   |x|·u ≥ 708·u (u = 2⁻⁵³) that the rounding of x alone carries wherever this path is
///   taken (x is itself a rounded product, −B·h, so a·e^x inherits that much from its
///   inputs whichever way it is evaluated: the conditioning of the input exponent).
///   A simpler exp(ln a + x) would be within ~(|ln a| + |x|)·u, of the same order.
///
/// a = 0 gives 0 (not 0·∞); a NaN x gives NaN.
#[inline]
pub fn mul_exp(a: f64, x: f64) -> f64 {
    let e = x.exp();
    if is_positive_normal(e) {
        a * e
    } else if underflows_surely(a, x) {
        // (Far above a mist's base and the like: 0 without the call.)
        0.0
    } else {
        scaled_exp(&[a], &[], x)
    }
}

/// Whether `bound`·e^x is surely below 2⁻¹⁰⁸⁰ (so rounds to 0), judged from the binary
/// exponent of `bound` ≥ 0 alone (no logarithm): `bound` < 2^(E − 1022) for its biased
/// exponent E (subnormals and 0 included). False for a non-finite `bound` or a NaN x.
/// The quick exit of the slow paths, for the common case of a density that truly
/// underflows (a ray far from a Gaussian, far above a mist).
#[inline(always)]
pub(crate) fn underflows_surely(bound: f64, x: f64) -> bool {
    let biased = (bound.to_bits() >> 52) & 0x7ff;
    (biased < 0x7ff) & (x * core::f64::consts::LOG2_E + (biased as f64 - 1022.0) < -1080.0)
}

/// Whether `v` is a normal, finite, positive number (not 0, subnormal, +∞, NaN or
/// negative): one integer comparison (2⁻¹⁰²² ≤ v ≤ f64::MAX as bit patterns, the
/// others wrapping around above the range).
#[inline(always)]
pub(crate) fn is_positive_normal(v: f64) -> bool {
    const LOW: u64 = f64::MIN_POSITIVE.to_bits();
    const SPAN: u64 = f64::INFINITY.to_bits() - f64::MIN_POSITIVE.to_bits();
    v.to_bits().wrapping_sub(LOW) < SPAN
}

/// (Π `numerators` / Π `denominators`)·e^x without an intermediate overflow or
/// underflow: the slow path of [`mul_exp`] and of the closed forms, where some factor or
/// e^x left the range while the product need not.
///
/// Every factor is split exactly as m·2^k (m in [½, 1), `frexp`, subnormals included)
/// and x as n·ln 2 + r (|r| ≤ ln 2/2, Cody–Waite: n·ln2_hi and x − n·ln2_hi exact);
/// the result is (Π m / Π m′)·e^r, a number between 2⁻⁴ and 2³, scaled by 2^(n + Σk)
/// once at the end (exact unless the result is subnormal, then rounded there). So it is
/// within ~3 ulp of the exact value for the given doubles (one rounding per factor, the
/// `exp` of r, and r's own, ≤ |r|·u). +∞ when it exceeds f64::MAX, 0 when it is below
/// the smallest subnormal.
///
/// Factors must be ≥ 0: a zero numerator gives 0, a zero denominator +∞ (0 if a
/// numerator is also 0); a non-finite or negative factor, or a NaN x, gives the plain
/// product (Π numerators·e^x/Π denominators, with its NaN or ∞).
#[cold]
#[inline(never)]
pub(crate) fn scaled_exp(numerators: &[f64], denominators: &[f64], x: f64) -> f64 {
    let all = || numerators.iter().chain(denominators);
    if x.is_nan() || all().any(|&f| !(f.is_finite() && f >= 0.0)) {
        let num: f64 = numerators.iter().product();
        let den: f64 = denominators.iter().product();
        return num * x.exp() / den;
    }
    if numerators.contains(&0.0) {
        return 0.0;
    }
    if denominators.contains(&0.0) {
        return f64::INFINITY;
    }
    let (mut m, mut k) = (1.0, 0i32);
    for &f in numerators {
        let (mf, kf) = libm::frexp(f);
        m *= mf;
        k += kf;
    }
    for &f in denominators {
        let (mf, kf) = libm::frexp(f);
        m /= mf;
        k -= kf;
    }
    // log₂ of the result is within [−4, 3] of x·log₂e + k: decide the clear cases here
    // (which also keeps n small enough for the exact reduction below).
    let log2 = x * core::f64::consts::LOG2_E + f64::from(k);
    if log2 > 1100.0 {
        return f64::INFINITY;
    }
    if log2 < -1200.0 {
        return 0.0;
    }
    // fdlibm's split of ln 2: LN2_HI has 32 significant bits, so n·LN2_HI is exact for
    // |n| < 2²¹ (here |n| < 2¹⁴).
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000); // 6.93147180369123816490e-1
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76); // 1.90821492927058770002e-10
    let n = (x * core::f64::consts::LOG2_E).round();
    let r = (x - n * LN2_HI) - n * LN2_LO;
    // n is within ±2¹⁴ here, so the conversion is exact.
    libm::scalbn(m * r.exp(), n as i32 + k)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `mul_exp` is `a * x.exp()` to the bit wherever e^x is a normal number (every
    /// 1/64 of the exponent's range and its edges, a over 30 binades), and elsewhere the
    /// product without the factors' overflow or underflow.
    #[test]
    fn mul_exp_is_the_product_in_range_and_scaled_outside() {
        for i in -45_400..=45_400 {
            let x = f64::from(i) / 64.0;
            for a in [1e-300, 3e-17, 0.02, 1.0, 7.5, 1e150, 1.7e308, 5e-324] {
                let e = x.exp();
                if e >= f64::MIN_POSITIVE && e.is_finite() {
                    assert_eq!(mul_exp(a, x).to_bits(), (a * e).to_bits(), "{a:e}·e^{x}");
                }
            }
        }
        for x in [-708.396_418_532_264_1, 709.782_712_893_383_9] {
            assert_eq!(mul_exp(2.0, x).to_bits(), (2.0 * x.exp()).to_bits());
        }
        // A·e^x = 1 with e^x out of range (A = e^(−x) rounded, so 1 within ~|x|·u).
        for (a, x) in [
            (1e-310f64, 713.8),
            (1e300, -690.8),
            (5e-324, 744.44),
            (1.7e308, -709.7),
        ] {
            let want = (a.ln() + x).exp();
            assert!((mul_exp(a, x) / want - 1.0).abs() < 1e-12, "{a:e}·e^{x}");
        }
        assert_eq!(mul_exp(0.0, 800.0), 0.0);
        assert_eq!(mul_exp(1e-300, 2000.0), f64::INFINITY);
        assert_eq!(mul_exp(1e300, -2000.0), 0.0);
        assert_eq!(mul_exp(1.0, f64::NEG_INFINITY), 0.0);
        assert_eq!(mul_exp(1e-300, f64::INFINITY), f64::INFINITY);
        assert!(mul_exp(1.0, f64::NAN).is_nan());
        // A subnormal result, correctly placed: 2⁻¹⁰⁶⁰ = 2⁻¹⁰⁰⁰·e^(−60·ln 2).
        let got = mul_exp(2f64.powi(-1000), -60.0 * core::f64::consts::LN_2);
        assert!((got / 2f64.powi(-1060) - 1.0).abs() < 1e-4, "{got:e}");
        // Factors apart: (1e300·1e300/1e-300)·e^(−2072.3) ≈ 1.
        let x = -(900.0 * core::f64::consts::LN_10);
        let got = scaled_exp(&[1e300, 1e300], &[1e-300], x);
        assert!((got - 1.0).abs() < 1e-12, "{got:e}");
    }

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
