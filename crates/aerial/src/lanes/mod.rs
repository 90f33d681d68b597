//! `exp` over [`LANES`] values at once, written without branches or calls so that the
//! compiler evaluates the lanes together in vector registers (libm's is one value per
//! call and cannot be vectorised): Beer's law in lanes
//! ([`CommonBase::transmittance_lanes`](crate::scatter::CommonBase::transmittance_lanes),
//! [`Haze::transmittance_lanes`](crate::scatter::Haze::transmittance_lanes)) and the radial
//! Gaussian's depth in lanes, for the renderer's batches of samples; and [`estrin`], the
//! polynomial evaluation these and the mist's ψ share.
//!
//! Written here because no stable-Rust crate does it well: SLEEF's Rust ports need the
//! nightly `portable_simd`, and `wide`'s four-lane `exp` (its SIMD chosen when the crate is
//! compiled, so SSE2 on the baseline target) measured slower than libm for our three
//! channels.
//!
//! Cody–Waite reduction x = n·ln 2 + r, |r| ≤ ln 2/2 + 2⁻⁴⁰, with ln 2 split so that
//! n·ln2_hi is exact (ln2_hi has 32 significant bits, |n| ≤ 1100), then a polynomial of
//! degree 11 on r by Estrin's scheme, interpolating at the Chebyshev nodes (relative
//! truncation error ~0.151 u, u = 2⁻⁵³, measured with the coefficients' rounding; the
//! Taylor polynomial would need degree 13), and scaling by 2ⁿ, an exact power of two,
//! for x in [−708, 709] (2ⁿ and the result normal); outside it, libm. No fused
//! multiply–add is used, so every lane's result is bitwise the same whatever instructions
//! the compiler picks: renders do not depend on the machine's vector width.
//!
//! [`erfcx`], the scaled complementary error function e^(x²)·erfc(x) on [0, 8), by a
//! table of polynomials (the radial Gaussian's depth for rays that end inside it).
//!
//! Accuracy (tested against libm, which is within 1 ulp, on a sweep of 10⁶ points):
//! [`exp`] within 2 ulp of libm; NaN for NaN, 0 below −746 and +∞ above 710, as libm's.
//! Measured, with its budget derived: the polynomial's truncation 0.15u (u = 2⁻⁵³), the
//! reduction r = x − n·ln 2 exact to |r|·u (ln 2's high part has 32 bits, so n·ln2_hi is
//! exact), Estrin's rounding for a polynomial whose terms fall fast (κ ≤ 2), the scaling
//! by 2ⁿ exact: ~2 ulp from the true value (a review's emulation of these operations
//! against mpmath found 2.15 at most; the committed test is against libm).
//! Results below e^(−708) are left to libm, so that no result is a subnormal number (x86
//! takes a microcode assist of ~100 cycles for each operation on one). The powers of a
//! tiny r inside the polynomial can be (r⁸ for |r| ~ 10⁻⁴⁰, x = r): harmless to the
//! result, slow, and never met by the depths of a scene.

mod erfcx_table;

/// The lane count of [`exp`] and of the renderer's batches: eight AVX2 registers, sixteen
/// SSE2 ones. Measured on `planes`, the atmosphere's cost over the frame without it fell
/// from +28 % to +14 % to +10 % from 8 to 16 to 32 lanes (CLI timer, BENCHMARKS.md; the
/// renderer's kernel built for AVX-512 then, for AVX2 since): the fixed work per batch is
/// shared by more samples, and each operation has independent registers to interleave
/// where one would wait on its own latency.
pub const LANES: usize = 32;

/// 1.5·2⁵²: adding and subtracting it rounds a double of magnitude below 2⁵¹ to the
/// nearest integer (ties to even) without a call.
const ROUND: f64 = 6_755_399_441_055_744.0;
/// 2⁵²: the bits of 2⁵² + k, for an integer 0 ≤ k < 2⁵², end in k.
const TWO_52: f64 = 4_503_599_627_370_496.0;
/// ln 2 = LN2_HI + LN2_LO; LN2_HI has its low 21 bits zero (fdlibm's split).
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);

/// eʳ on |r| ≤ ln 2/2 + 2⁻⁴⁰ by its interpolant of degree 11 at the Chebyshev nodes,
/// coefficients of r⁰ … r¹¹ rounded to doubles (`tools/reference/polynomials.py`, at 50
/// digits): relative truncation error 0.151 u, the largest over 20 001 points of the
/// interval with the coefficients' rounding (the Taylor polynomial needs degree 13 for as
/// little); two multiply–adds fewer per lane than that (`mandala`'s air is mostly
/// `exp`s).
const EXP_COEFFICIENTS: [f64; 12] = [
    1.0,
    1.0,
    0.5000000000000019,
    0.1666666666666668,
    0.0416666666664881,
    0.008333333333319601,
    0.0013888888952314775,
    0.00019841269890047113,
    2.480148548232849e-05,
    2.755724091857897e-06,
    2.7632639639041426e-07,
    2.511003760596408e-08,
];

/// 2ᵏ for an integer-valued `k` in [−1022, 1023], from its bits (no call, no branch).
#[inline(always)]
fn power_of_two(k: f64) -> f64 {
    f64::from_bits((k + (1023.0 + TWO_52)).to_bits() << 52)
}

/// x clamped to [[`SUBNORMAL_EXP`], [`OVERFLOW_EXP`]] (NaN passes), its n = round(x/ln 2)
/// (in [−1021, 1023]) and r = x − n·ln 2.
#[inline(always)]
fn reduce(x: f64) -> (f64, f64) {
    // (`clamp` passes NaN through.)
    let x = x.clamp(SUBNORMAL_EXP, OVERFLOW_EXP);
    let n = (x * std::f64::consts::LOG2_E + ROUND) - ROUND;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    (n, r)
}

/// A round bound below 1023.5·ln 2 = 709.44, above which n = round(x/ln 2) would reach
/// 1024 and 2ⁿ would not be a double: [`exp`] leaves the lanes above 709 to libm (e⁷⁰⁹ =
/// 8.2·10³⁰⁷ and up: far beyond any transmittance or density).
const OVERFLOW_EXP: f64 = 709.0;

/// Near where eˣ turns subnormal (below −708.396): [`exp`] leaves the lanes below it to
/// libm, so that no lane's arithmetic is on subnormal numbers (which cost x86 a microcode
/// assist of ~100 cycles per operation; with the powers of `CommonBase` kept normal the
/// same way, eight rays of `planes` went from 290 to 228 ns, BENCHMARKS.md).
const SUBNORMAL_EXP: f64 = -708.0;

/// Σ c_k·xᵏ by Estrin's scheme: pairs c_2i + c_2i+1·x, then pairs of those with x², and
/// so on with x⁴, x⁸, …: for degree n a chain of ⌈log₂(n + 1)⌉ multiply–adds where
/// Horner's rule has n, so that a lane's polynomial is not one long chain of dependent
/// operations (in lanes, latency is what the batch waits for). Additions and
/// multiplications only, each rounded: for coefficients and |x| such that
/// Σ|c_k·xᵏ| ≤ κ·|Σ c_k·xᵏ| and whose terms fall fast with k (as for `exp`, ψ and
/// `erfcx` here: xᵏ by squarings carries ~k·u, weighted by a term that is small beside the
/// sum for large k), the result is within ~(log₂ n + 2)·κ ulp. No fused
/// multiply–add: the same bits on every machine. `N` ≥ 1 (checked when compiled).
#[inline(always)]
pub fn estrin<const N: usize>(x: f64, coefficients: &[f64; N]) -> f64 {
    const { assert!(N >= 1, "a polynomial has at least one coefficient") };
    let mut level = *coefficients;
    let mut len = N;
    let mut power = x;
    while len > 1 {
        let half = len.div_ceil(2);
        for i in 0..half {
            level[i] = if 2 * i + 1 < len {
                level[2 * i] + level[2 * i + 1] * power
            } else {
                level[2 * i]
            };
        }
        len = half;
        power *= power;
    }
    level[0]
}

/// eˣ in each lane (see the module's accuracy statement).
#[inline(always)]
pub fn exp(x: [f64; LANES]) -> [f64; LANES] {
    let mut out = [0.0; LANES];
    for (out, &x) in out.iter_mut().zip(&x) {
        let (n, r) = reduce(x);
        // p ∈ [0.70, 1.42] and 2ⁿ ∈ [2⁻¹⁰²¹, 2¹⁰²³]: a normal product, exact scaling.
        *out = estrin(r, &EXP_COEFFICIENTS) * power_of_two(n);
    }
    if x.iter().fold(false, |any, &x| any | !in_range(x)) {
        exp_out_of_range(&x, &mut out);
    }
    out
}

/// Whether [`exp`] takes `x` in lanes: in [[`SUBNORMAL_EXP`], [`OVERFLOW_EXP`]] (not NaN).
#[inline(always)]
fn in_range(x: f64) -> bool {
    (SUBNORMAL_EXP..=OVERFLOW_EXP).contains(&x)
}

/// The lanes of [`exp`] outside its range (results subnormal, 0, beyond e⁷⁰⁹ or NaN), by
/// libm.
#[cold]
#[inline(never)]
fn exp_out_of_range(x: &[f64; LANES], out: &mut [f64; LANES]) {
    for (out, &x) in out.iter_mut().zip(x) {
        if !in_range(x) {
            *out = x.exp();
        }
    }
}

/// The end of [`erfcx`]'s domain: [0, 8).
pub const ERFCX_DOMAIN: f64 = 8.0;

/// erfcx(x) = e^(x²)·erfc(x) in each lane, for x in [0, [`ERFCX_DOMAIN`]) (other lanes
/// give NaN; callers take only lanes inside it): on [j/4, (j + 1)/4) the interpolant of
/// degree 11 in t = x − (j + ½)/4 (exact for j ≥ 1 by Sterbenz's lemma, within u/16 for
/// j = 0), coefficients looked up per lane (`erfcx_table`; truncation ≤ 0.852 u with
/// their rounding), by Estrin's scheme: within 3 ulp of erfcx (tested against mpmath on
/// 2232 points, and against `puruspe::erfcx`, a different algorithm, on 10⁶). No fused
/// multiply–add.
#[inline(always)]
pub fn erfcx<const N: usize>(x: [f64; N]) -> [f64; N] {
    let mut out = [0.0; N];
    for (out, &x) in out.iter_mut().zip(&x) {
        // `as` saturates, and NaN gives 0: an index in range whatever x.
        let scaled = 4.0 * x;
        let j = (scaled as usize).min(erfcx_table::ERFCX_COEFFICIENTS.len() - 1);
        let t = x - (j as f64 + 0.5) * 0.25;
        let value = estrin(t, &erfcx_table::ERFCX_COEFFICIENTS[j]);
        *out = if (0.0..ERFCX_DOMAIN).contains(&x) {
            value
        } else {
            f64::NAN
        };
    }
    out
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Distance in units in the last place of `want`, counting through zero and the
    /// subnormals as the ordered bit patterns do.
    pub(crate) fn ulps(got: f64, want: f64) -> u64 {
        let key = |x: f64| {
            let b = x.to_bits() as i64;
            if b < 0 { i64::MIN - b } else { b }
        };
        key(got).abs_diff(key(want))
    }

    /// Points of [lo, hi]: a uniform sweep plus values clustered near 0 of every binade.
    fn sweep(lo: f64, hi: f64, count: usize) -> Vec<f64> {
        let mut xs: Vec<f64> = (0..count)
            .map(|i| lo + (hi - lo) * i as f64 / (count - 1) as f64)
            .collect();
        for e in -1074..0 {
            let tiny = 2f64.powi(e);
            xs.extend([tiny, -tiny, 1.37 * tiny, -1.37 * tiny]);
        }
        xs.retain(|x| (lo..=hi).contains(x));
        xs
    }

    fn worst(f: fn([f64; LANES]) -> [f64; LANES], libm: fn(f64) -> f64, xs: &[f64]) -> u64 {
        let mut worst = 0;
        for chunk in xs.chunks(LANES) {
            let mut lanes = [0.0; LANES];
            lanes[..chunk.len()].copy_from_slice(chunk);
            let got = f(lanes);
            for (&x, &y) in chunk.iter().zip(&got) {
                let error = ulps(y, libm(x));
                assert!(error <= 3, "x = {x:e}: {y:e} against {:e}", libm(x));
                worst = worst.max(error);
            }
        }
        worst
    }

    /// Against libm's `exp` (glibc: within 1 ulp, a different algorithm): within 2 ulp
    /// on 10⁶ points over the whole finite-result range and near 0, down to the
    /// subnormal results.
    #[test]
    fn exp_is_within_two_ulp_of_libm() {
        let xs = sweep(-745.0, 709.7, 1_000_000);
        let worst = worst(exp, f64::exp, &xs);
        eprintln!("exp: worst {worst} ulp from libm");
        assert!(worst <= 2, "{worst} ulp");
    }

    /// At and about the ends of the range taken in lanes, [−708, 709] (outside, libm):
    /// within 2 ulp of libm on either side of each end, libm's own value outside.
    #[test]
    fn the_range_ends_are_seamless() {
        let ends = [SUBNORMAL_EXP, OVERFLOW_EXP];
        let mut x = [0.0; LANES];
        let mut i = 0;
        for end in ends {
            for step in [-3i64, -2, -1, 0, 1, 2, 3] {
                x[i] = f64::from_bits((end.to_bits() as i64 + step) as u64);
                i += 1;
            }
        }
        x[i..i + 3].copy_from_slice(&[709.5, 709.78, -708.39]);
        let got = exp(x);
        for (&x, &got) in x.iter().zip(&got) {
            if in_range(x) {
                assert!(
                    ulps(got, x.exp()) <= 2,
                    "e^{x:e} = {got:e}, libm {:e}",
                    x.exp()
                );
            } else {
                assert_eq!(got.to_bits(), x.exp().to_bits(), "e^{x:e}");
            }
        }
    }

    /// Against mpmath's e^(x²)·erfc(x) at 50 digits (`tools/reference/erfcx_reference.py`:
    /// 2001 evenly spaced points of [0, 8], every interval end and its neighbours, tiny
    /// arguments): within 3 ulp; NaN outside [0, 8).
    #[test]
    fn erfcx_is_within_three_ulp_of_mpmath() {
        let mut xs = Vec::new();
        let mut want = Vec::new();
        for line in include_str!("erfcx_reference.txt").lines() {
            let (x, value) = line.split_once(' ').expect("two fields");
            let x: f64 = x.parse().unwrap();
            if x < ERFCX_DOMAIN {
                xs.push(x);
                want.push(value.parse::<f64>().unwrap());
            }
        }
        assert!(xs.len() > 2000, "{} points", xs.len());
        let mut worst = 0;
        for (chunk, want) in xs.chunks(LANES).zip(want.chunks(LANES)) {
            let mut lanes = [0.0; LANES];
            lanes[..chunk.len()].copy_from_slice(chunk);
            let got = erfcx(lanes);
            for ((&x, &got), &want) in chunk.iter().zip(&got).zip(want) {
                let error = ulps(got, want);
                assert!(error <= 3, "erfcx({x:e}) = {got:e}, mpmath {want:e}");
                worst = worst.max(error);
            }
        }
        eprintln!("erfcx: worst {worst} ulp from mpmath");
        let outside = erfcx([-1e-300, -1.0, 8.0, 1e300, f64::INFINITY, f64::NAN]);
        assert!(outside.iter().all(|v| v.is_nan()), "{outside:?}");
    }

    /// Against `puruspe::erfcx` (Chebyshev fits of another form, within ~2 ulp of
    /// mpmath on the points above): within 3 ulp on 10⁶ points of [0, 8).
    #[test]
    fn erfcx_is_within_three_ulp_of_puruspe() {
        let xs: Vec<f64> = (0..1_000_000).map(|i| f64::from(i) * 8e-6).collect();
        let mut worst = 0;
        for chunk in xs.chunks(LANES) {
            let mut lanes = [0.0; LANES];
            lanes[..chunk.len()].copy_from_slice(chunk);
            for (&x, &got) in chunk.iter().zip(&erfcx(lanes)) {
                let error = ulps(got, puruspe::erfcx(x));
                assert!(
                    error <= 3,
                    "erfcx({x:e}) = {got:e}, puruspe {:e}",
                    puruspe::erfcx(x)
                );
                worst = worst.max(error);
            }
        }
        eprintln!("erfcx: worst {worst} ulp from puruspe");
    }

    #[test]
    fn the_ends_and_nan_are_those_of_libm() {
        let mut x = [0.0; LANES];
        x[..8].copy_from_slice(&[
            f64::NEG_INFINITY,
            -800.0,
            -746.0,
            f64::INFINITY,
            711.0,
            f64::NAN,
            0.0,
            -0.0,
        ]);
        let e = exp(x);
        assert_eq!(e[..5], [0.0, 0.0, 0.0, f64::INFINITY, f64::INFINITY]);
        assert!(e[5].is_nan());
        assert_eq!((e[6], e[7]), (1.0, 1.0));
    }
}
