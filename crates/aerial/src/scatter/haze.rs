use super::{Rgb, transmittance};
use crate::lanes::{self, LANES};

/// The chapter's "minimal Rayleigh" haze: τ_c = k_c·τ per channel c, and
/// C = T_c·C_surface + (1 − T_c)·C_atmosphere with T_c = e^(−τ_c).
///
/// With the defaults — atmosphere colour (1.0, 0.65, 0.5), extinction ratios
/// k = (3.0, 7.5, 60.0) — black turns blue with distance and white turns orange.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "HazeSpec", into = "HazeSpec"))]
pub struct Haze {
    color: Rgb,
    extinction: Rgb,
}

/// A [`Haze`] parameter that is not allowed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("haze `{field}` must be finite and ≥ 0 in every channel, got {value:?}")]
pub struct HazeError {
    /// `color` or `extinction`.
    pub field: &'static str,
    /// The value given.
    pub value: [f64; 3],
}

impl Default for Haze {
    fn default() -> Self {
        Self {
            color: Rgb::new(1.0, 0.65, 0.5),
            extinction: Rgb::new(3.0, 7.5, 60.0),
        }
    }
}

impl Haze {
    /// A haze of atmosphere colour `color` with per-channel extinction ratios `extinction`.
    ///
    /// # Errors
    /// A component not finite or negative.
    pub fn new(color: Rgb, extinction: Rgb) -> Result<Self, HazeError> {
        for (field, value) in [("color", color), ("extinction", extinction)] {
            if !value.is_finite() || value.min_element() < 0.0 {
                return Err(HazeError {
                    field,
                    value: value.to_array(),
                });
            }
        }
        Ok(Self { color, extinction })
    }

    /// The atmosphere colour that replaces extinguished light.
    pub fn color(&self) -> Rgb {
        self.color
    }

    /// The per-channel extinction ratios k_c.
    pub fn extinction(&self) -> Rgb {
        self.extinction
    }

    /// Per-channel transmittance T_c = e^(−k_c·τ) of a path of optical depth `tau` ≥ 0
    /// (0·∞ is taken as 0: a channel with k_c = 0 is not extinguished).
    pub fn transmittance(&self, tau: f64) -> Rgb {
        let channel = |k: f64| {
            if k == 0.0 {
                1.0
            } else {
                transmittance(k * tau)
            }
        };
        Rgb::new(
            channel(self.extinction.x),
            channel(self.extinction.y),
            channel(self.extinction.z),
        )
    }

    /// The colour seen through a path of optical depth `tau` ≥ 0 (or +∞) in front of
    /// `surface`. (A τ < 0 or NaN is no optical depth: every integrator of
    /// [`depth`](crate::depth) returns τ ≥ 0, and the result of another would exceed the
    /// surface's and the air's colours, or be NaN.)
    ///
    /// A `tau` from `bounded` at ε certifies e^(−τ) within ε, not e^(−k_c·τ): a channel
    /// with k_c > 1 may be off by up to k_c·ε (measured 6.8ε in blue, k = 60, on grazing
    /// planetary rays). For every channel within ε, take the depths from
    /// [`LightPath::optical_depth_along`](super::LightPath::optical_depth_along) with these
    /// ratios and [`Haze::blend`] their e^(−τ_c).
    pub fn composite(&self, surface: Rgb, tau: f64) -> Rgb {
        self.blend(self.transmittance(tau), surface)
    }

    /// The colour seen through per-channel transmittance `t` (from [`Haze::transmittance`]
    /// or a [`CommonBase`] of this haze) in front of `surface`: t·surface + (1 − t)·color.
    #[inline]
    pub fn blend(&self, t: Rgb, surface: Rgb) -> Rgb {
        t * surface + (Rgb::ONE - t) * self.color
    }

    /// [`Haze::transmittance`] for [`LANES`] depths at once, channel by channel, by
    /// [`lanes::exp`] (within 2 ulp of libm's).
    #[inline(always)]
    pub fn transmittance_lanes(&self, tau: [f64; LANES]) -> [[f64; LANES]; 3] {
        let mut t = [[1.0; LANES]; 3];
        for (t, k) in t.iter_mut().zip(self.extinction.to_array()) {
            // A channel without extinction is not extinguished (not e^(−0·∞)).
            if k != 0.0 {
                let mut argument = [0.0; LANES];
                for (a, &tau) in argument.iter_mut().zip(&tau) {
                    *a = -(k * tau);
                }
                *t = lanes::exp(argument);
            }
        }
        t
    }

    /// The three channels' transmittances as powers of one exponential, where the
    /// extinction ratios allow it (see [`CommonBase`]); `None` where they do not.
    pub fn common_base(&self) -> Option<CommonBase> {
        CommonBase::of(self.extinction)
    }
}

/// Beer's law in three channels for one exponential: where every extinction ratio is a
/// whole multiple of one base, k_c = n_c·g with n_c ≤ [`CommonBase::MAX_EXPONENT`], then
/// e^(−k_c·τ) = x^(n_c) with x = e^(−g·τ): at most 6 squarings shared by the channels
/// and one product per set bit of each n_c (the chapter's (2, 5, 40): 5 squarings and 5
/// products) where [`Haze::transmittance`] costs three `exp`s.
///
/// Accuracy, u = 2⁻⁵³: x carries the rounding of g·τ (relative u in the exponent) and the
/// `exp`'s < 1 ulp (≤ 2u); the n-th power multiplies the latter by n and adds ≤ n·u of
/// its own (binary powering: the relative errors of the squarings add); and g is found
/// with n_c·g = k_c to within the rounding of the product (relative u in the exponent).
/// So the relative error of each channel is at most (3·n_c + 2·k_c·τ + 2)·u: below
/// 2⁻⁴⁴ for n_c ≤ 64 where k_c·τ ≤ 100 (T ≥ e^(−100) = 3.7·10⁻⁴⁴; the lanes' bound, 7n_c
/// in place of 3n_c, is 650u = 7.2·10⁻¹⁴ there, just above 2⁻⁴⁴), against (k_c·τ + 2)·u for the
/// three `exp`s — far below an `f32` film's 2⁻²⁴. Where some channel's T may be below
/// e^(−708) (g·τ·max n_c > 708) the channels are taken one `exp` each instead, e^(−(n_c·g)·τ),
/// so that no power is ever a subnormal number (x86 takes ~100 cycles per operation on
/// one); the bound holds there too.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommonBase {
    base: f64,
    exponents: [u32; 3],
    /// τ beyond which some channel's T may be below e^(−708): 708/(g·max n_c).
    deep: f64,
}

impl CommonBase {
    /// The largest exponent n_c accepted: the bound above grows with it.
    pub const MAX_EXPONENT: u32 = 64;

    /// The base g and exponents n_c of `extinction`, trying g = k_min/m for m = 1 … 8
    /// (k_min the least positive ratio) and keeping the first with every ratio a whole
    /// multiple 0 ≤ n_c ≤ [`CommonBase::MAX_EXPONENT`] (to the rounding of n_c·g);
    /// `None` if none does, or if every ratio is 0.
    pub fn of(extinction: Rgb) -> Option<Self> {
        let k_min = super::least_positive(extinction);
        if !k_min.is_finite() || !extinction.is_finite() {
            return None;
        }
        (1..=8u32).find_map(|m| {
            let base = k_min / f64::from(m);
            if !base.is_normal() {
                return None;
            }
            let mut exponents = [0u32; 3];
            for (n, k) in exponents.iter_mut().zip(extinction.to_array()) {
                let whole = (k / base).round();
                if !(0.0..=f64::from(Self::MAX_EXPONENT)).contains(&whole) || whole * base != k {
                    return None;
                }
                *n = whole as u32;
            }
            let largest = exponents.into_iter().max().unwrap_or(0);
            let deep = 708.0 / (base * f64::from(largest));
            Some(Self {
                base,
                exponents,
                deep,
            })
        })
    }

    /// The base g.
    pub fn base(&self) -> f64 {
        self.base
    }

    /// The exponents n_c, k_c = n_c·g.
    pub fn exponents(&self) -> [u32; 3] {
        self.exponents
    }

    /// T_c = e^(−k_c·τ) for τ ≥ 0, as x^(n_c) with x = e^(−g·τ) (T = 0 for τ = +∞, and 1
    /// in a channel with k_c = 0, as [`Haze::transmittance`]).
    #[inline]
    pub fn transmittance(&self, tau: f64) -> Rgb {
        if self.is_deep(tau) {
            return self.deep_transmittance(tau);
        }
        let [[a], [b], [c]] = self.powers([transmittance(self.base * tau)]);
        Rgb::new(a, b, c)
    }

    /// x^(n_c) for each channel c and lane: binary powering with the squarings shared by
    /// the channels (square = x^(2^j) at step j).
    #[inline(always)]
    fn powers<const N: usize>(&self, mut square: [f64; N]) -> [[f64; N]; 3] {
        let mut powers = [[1.0; N]; 3];
        let all = self.exponents[0] | self.exponents[1] | self.exponents[2];
        let mut bit = 1u32;
        while bit <= all {
            for (power, n) in powers.iter_mut().zip(self.exponents) {
                if n & bit != 0 {
                    for (p, s) in power.iter_mut().zip(&square) {
                        *p *= s;
                    }
                }
            }
            bit <<= 1;
            if bit <= all {
                for s in &mut square {
                    *s *= *s;
                }
            }
        }
        powers
    }

    /// Whether some channel's T at depth `tau` may be below e^(−708), where the powers
    /// would reach subnormal numbers (each operation on one costs x86 a microcode assist
    /// of ~100 cycles); below that depth every power x^j computed is ≥ the least T_c and
    /// so normal.
    #[inline]
    fn is_deep(&self, tau: f64) -> bool {
        tau > self.deep
    }

    /// [`CommonBase::deep_transmittance`] in the lanes of `tau` that are deep.
    #[cold]
    #[inline(never)]
    fn deep_lanes(&self, tau: &[f64; LANES], powers: &mut [[f64; LANES]; 3]) {
        for (lane, &t) in tau.iter().enumerate() {
            if self.is_deep(t) {
                let deep = self.deep_transmittance(t);
                for (power, value) in powers.iter_mut().zip(deep.to_array()) {
                    power[lane] = value;
                }
            }
        }
    }

    /// T_c = e^(−(n_c·g)·τ) channel by channel (libm: `exp` returns subnormals and 0
    /// without arithmetic on them), for depths [`CommonBase::is_deep`].
    #[cold]
    #[inline(never)]
    fn deep_transmittance(&self, tau: f64) -> Rgb {
        Rgb::from(self.exponents.map(|n| {
            if n == 0 {
                1.0
            } else {
                transmittance(f64::from(n) * self.base * tau)
            }
        }))
    }

    /// [`CommonBase::transmittance`] for [`LANES`] depths at once, channel by channel:
    /// the exponentials by [`lanes::exp`] (within 2 ulp of libm's, so within 3 ulp ≤ 6u:
    /// the bound above with 7·n_c in place of 3·n_c), the powers lane by lane.
    #[inline(always)]
    pub fn transmittance_lanes(&self, tau: [f64; LANES]) -> [[f64; LANES]; 3] {
        let mut argument = [0.0; LANES];
        for (a, &t) in argument.iter_mut().zip(&tau) {
            // A deep lane's powers are taken of 1 (nothing subnormal), then replaced.
            *a = if self.is_deep(t) {
                0.0
            } else {
                -(self.base * t)
            };
        }
        let mut powers = self.powers(lanes::exp(argument));
        if tau.iter().any(|&t| self.is_deep(t)) {
            self.deep_lanes(&tau, &mut powers);
        }
        powers
    }
}

#[cfg(feature = "serde")]
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct HazeSpec {
    #[serde(
        default = "default_color",
        deserialize_with = "crate::serde_exact::array"
    )]
    color: [f64; 3],
    #[serde(
        default = "default_extinction",
        deserialize_with = "crate::serde_exact::array"
    )]
    extinction: [f64; 3],
}

#[cfg(feature = "serde")]
fn default_color() -> [f64; 3] {
    Haze::default().color.to_array()
}

#[cfg(feature = "serde")]
fn default_extinction() -> [f64; 3] {
    Haze::default().extinction.to_array()
}

#[cfg(feature = "serde")]
impl TryFrom<HazeSpec> for Haze {
    type Error = HazeError;
    fn try_from(s: HazeSpec) -> Result<Self, HazeError> {
        Haze::new(Rgb::from(s.color), Rgb::from(s.extinction))
    }
}

#[cfg(feature = "serde")]
impl From<Haze> for HazeSpec {
    fn from(h: Haze) -> Self {
        Self {
            color: h.color.to_array(),
            extinction: h.extinction.to_array(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn black_turns_blue_and_white_turns_orange_with_depth() {
        let haze = Haze::default();
        let black = haze.composite(Rgb::ZERO, 0.05);
        assert!(black.z > black.y && black.y > black.x, "{black}");
        let white = haze.composite(Rgb::ONE, 0.05);
        assert!(white.x > white.y && white.y > white.z, "{white}");
    }

    #[test]
    fn composite_is_the_per_channel_beer_blend() {
        // Direct evaluation of C = T·S + (1 − T)·A with T = e^(−kτ), channel by channel.
        let haze = Haze::new(Rgb::new(0.2, 0.4, 0.8), Rgb::new(1.0, 2.0, 0.0)).unwrap();
        let surface = Rgb::new(0.9, 0.1, 0.5);
        let got = haze.composite(surface, 0.3);
        let t = [(-0.3f64).exp(), (-0.6f64).exp(), 1.0];
        let want = [
            t[0] * 0.9 + (1.0 - t[0]) * 0.2,
            t[1] * 0.1 + (1.0 - t[1]) * 0.4,
            0.5,
        ];
        assert!((got - Rgb::from(want)).abs().max_element() < 1e-16, "{got}");
        assert_eq!(
            haze.composite(surface, f64::INFINITY),
            Rgb::new(0.2, 0.4, 0.5)
        );
        assert_eq!(haze.composite(surface, 0.0), surface);
    }

    /// The powers, one depth at a time and in lanes, against the three `exp`s of
    /// [`Haze::transmittance`] (a different evaluation): every channel within the two
    /// paths' summed bounds, (3n + 3kτ + 4)·u (4n more in lanes),
    /// over τ from 10⁻³⁰⁰ to where T underflows, for the chapter's ratios and random
    /// bases and exponents; exactly 1 and 0 at τ = 0 and ∞.
    #[test]
    fn powers_of_one_exponential_match_three_exponentials() {
        let u = f64::EPSILON / 2.0;
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut cases = vec![Rgb::new(3.0, 7.5, 60.0), Rgb::new(60.0, 7.5, 3.0)];
        for _ in 0..200 {
            // Bases with few significant bits, so that the multiples are exact; the least
            // exponent at most 8, as `of` looks for.
            let base = [1.0, 1.5, 1.25, 1.75][(next() % 4) as usize]
                * 2f64.powi((next() % 40) as i32 - 20);
            let least = (1 + next() % 8) as f64;
            let n =
                |r: u64| [0.0, least + (r % (65 - least as u64)) as f64][(r >> 40) as usize % 2];
            cases.push(Rgb::new(n(next()), n(next()), least) * base);
        }
        let mut compared = 0;
        for k in cases {
            let haze = Haze::new(Rgb::ONE, k).unwrap();
            let powers = haze
                .common_base()
                .unwrap_or_else(|| panic!("{k} has a base"));
            let n = powers.exponents();
            assert_eq!(powers.transmittance(0.0), Rgb::ONE);
            let at_infinity = powers.transmittance(f64::INFINITY);
            assert_eq!(at_infinity, haze.transmittance(f64::INFINITY), "{k}");
            // To k·τ ≈ 1000: past the deep threshold and to where T underflows.
            let taus: Vec<f64> = (0..=3031)
                .map(|step| 10f64.powf(-300.0 + f64::from(step) * 0.1) / k.max_element())
                .collect();
            for chunk in taus.chunks_exact(LANES) {
                let in_lanes = powers.transmittance_lanes(chunk.try_into().unwrap());
                for (lane, &tau) in chunk.iter().enumerate() {
                    let (got, want) = (powers.transmittance(tau), haze.transmittance(tau));
                    for c in 0..3 {
                        let kt = k[c] * tau;
                        let lane_got = in_lanes[c][lane];
                        if want[c] < 2f64.powi(-1000) {
                            for g in [got[c], lane_got] {
                                assert!((g - want[c]).abs() < 2f64.powi(-1000), "{k} τ = {tau}");
                            }
                            continue;
                        }
                        // The lanes' exponential: 6u where libm's is 2u.
                        let n = f64::from(n[c]);
                        for (g, extra) in [(got[c], 0.0), (lane_got, 4.0 * n)] {
                            let bound = (3.0 * n + extra + 3.0 * kt + 4.0) * u;
                            let error = (g / want[c] - 1.0).abs();
                            assert!(
                                error <= bound,
                                "{k} τ = {tau} channel {c}: {error:e} > {bound:e}"
                            );
                        }
                        compared += 1;
                    }
                }
            }
        }
        assert!(compared > 500_000, "{compared}");
    }

    /// The chapter's powers (x², x⁵, x⁴⁰ of x = e^(−1.5τ), and reversed) against mpmath's
    /// e^(−k_c·τ) at 50 digits (`tools/reference/haze_reference.py`: 3041 depths from
    /// 10⁻³⁰⁰ to k·τ = 1000, dense around the hand-over to one `exp` per channel): every
    /// channel within the stated bound itself, (3n + 2kτ + 2)·u one depth at a time and
    /// (7n + 2kτ + 2)·u in lanes, not only within the sum of two paths' bounds as above.
    /// Results below the least normal number are compared absolutely, to two of their ulp
    /// beyond that relative bound.
    #[test]
    fn chapter_powers_are_within_their_bound_of_mpmath() {
        let u = f64::EPSILON / 2.0;
        let mut depths = Vec::new();
        let mut want = Vec::new();
        for line in include_str!("haze_reference.txt").lines() {
            let fields: Vec<f64> = line.split(' ').map(|f| f.parse().unwrap()).collect();
            depths.push(fields[0]);
            want.push(Rgb::new(fields[1], fields[2], fields[3]));
        }
        assert!(depths.len() > 3000, "{} depths", depths.len());
        let mut worst: f64 = 0.0;
        for (k, order) in [
            (Rgb::new(3.0, 7.5, 60.0), [0, 1, 2]),
            (Rgb::new(60.0, 7.5, 3.0), [2, 1, 0]),
        ] {
            let powers = Haze::new(Rgb::ONE, k).unwrap().common_base().unwrap();
            let n = powers.exponents();
            for (taus, wants) in depths.chunks(LANES).zip(want.chunks(LANES)) {
                let mut lanes = [0.0; LANES];
                lanes[..taus.len()].copy_from_slice(taus);
                let in_lanes = powers.transmittance_lanes(lanes);
                for (lane, (&tau, want)) in taus.iter().zip(wants).enumerate() {
                    let got = powers.transmittance(tau);
                    for c in 0..3 {
                        let want = want[order[c]];
                        let (n, kt) = (f64::from(n[c]), k[c] * tau);
                        for (g, bound) in [
                            (got[c], (3.0 * n + 2.0 * kt + 2.0) * u),
                            (in_lanes[c][lane], (7.0 * n + 2.0 * kt + 2.0) * u),
                        ] {
                            let error = (g - want).abs();
                            let allowed = if want >= f64::MIN_POSITIVE {
                                bound * want
                            } else {
                                bound * want + 2.0 * 5e-324
                            };
                            assert!(
                                error <= allowed,
                                "{k} τ = {tau:e} channel {c}: {g:e} against {want:e}"
                            );
                            if want >= f64::MIN_POSITIVE {
                                worst = worst.max(error / allowed);
                            }
                        }
                    }
                }
            }
        }
        eprintln!("powers: worst error {worst:.2} of the bound");
    }

    #[test]
    fn a_common_base_is_found_only_for_whole_multiples() {
        let chapter = Haze::default().common_base().unwrap();
        assert_eq!((chapter.base(), chapter.exponents()), (1.5, [2, 5, 40]));
        let with_zero = CommonBase::of(Rgb::new(0.0, 0.25, 1.0)).unwrap();
        assert_eq!((with_zero.base(), with_zero.exponents()), (0.25, [0, 1, 4]));
        assert_eq!(with_zero.transmittance(1e300), Rgb::new(1.0, 0.0, 0.0));
        // 84 > 64; π is no multiple of anything here; all zero; too far apart.
        for k in [
            Rgb::new(1.0, 2.25, 21.0),
            Rgb::new(1.0, std::f64::consts::PI, 2.0),
            Rgb::ZERO,
            Rgb::new(1.0, 1.0, 65.0),
        ] {
            assert_eq!(CommonBase::of(k), None, "{k}");
        }
    }

    #[test]
    fn rejects_negative_or_non_finite_parameters() {
        assert_eq!(
            Haze::new(Rgb::ONE, Rgb::new(1.0, -1.0, 0.0))
                .unwrap_err()
                .field,
            "extinction"
        );
        assert!(Haze::new(Rgb::splat(f64::NAN), Rgb::ONE).is_err());
    }
}
