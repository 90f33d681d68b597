//! Musgrave fractals (fBm, ridged and hybrid multifractals) over gradient noise.
//!
//! These are the spectral sums of F. K. Musgrave, "Procedural Fractal Terrains" (chapter 16
//! of *Texturing & Modeling*), written out here rather than taken from the `noise` crate:
//! its `Fbm`, `RidgedMulti` and `HybridMulti` use other parameterisations (`persistence`
//! instead of the fractal increment H, an attenuation exponent instead of Musgrave's
//! offset/gain weighting, a rescaled output), so a scene written with Musgrave's published
//! parameters would not reproduce his terrains through them. Only the basis function,
//! seeded 3-D Perlin gradient noise ([`noise::Perlin`], values in [−1, 1]), comes from the
//! crate: its permutation table and its arithmetic, evaluated to the same bits by a
//! leaner hand-written `Lattice` (tested against the crate; a terrain's build went from
//! 0.39 to 0.12 s).
//!
//! With n(p) the basis, L the lacunarity and H the fractal increment, octave i samples
//! n(Lⁱ·p) and is weighted by the precomputed spectral exponent ωᵢ = L^(−i·H):
//!
//! - **fBm**: f = Σᵢ ωᵢ·n(Lⁱp).
//! - **ridged multifractal** (offset o, gain g): sᵢ = (o − |n(Lⁱp)|)²·wᵢ with w₀ = 1 and
//!   wᵢ₊₁ = clamp(g·sᵢ, 0, 1); f = Σᵢ ωᵢ·sᵢ.
//! - **hybrid multifractal** (offset o): sᵢ = (n(Lⁱp) + o)·ωᵢ, f = Σᵢ min(wᵢ, 1)·sᵢ with
//!   w₀ = 1 and wᵢ₊₁ = min(wᵢ, 1)·sᵢ.
//!
//! `octaves` may be fractional: ⌊octaves⌋ full octaves are summed and the next octave is
//! added multiplied by the remainder, so the fractal changes continuously with `octaves`.
//! This departs from Musgrave's printed code in two small ways, both deliberate: his fBm
//! loop `for (i = 0; i < octaves; i++)` runs ⌈octaves⌉ full octaves before adding the
//! remainder octave as well, and his hybrid adds the remainder octave as plain
//! `remainder·n·ωᵢ` (without the offset and the weight), which makes the result jump at
//! every integer `octaves`. His ridged code has no remainder term; here it gets the same one.
//!
//! Everything is deterministic for a given [`FractalSpec`] (including its `seed`).

use aerial::DVec3;
use noise::permutationtable::{NoiseHasher, PermutationTable};
use serde::{Deserialize, Serialize};

/// The largest number of octaves accepted.
pub const MAX_OCTAVES: f64 = 30.0;

/// A fractal's parameters, as written in a scene file: an object tagged by
/// `kind = "fbm" | "ridged" | "hybrid"`; every field may be omitted (defaults below) and
/// unknown fields are errors. Check it with [`FractalSpec::validate`] or build the
/// evaluator with [`Fractal::new`].
///
/// All fields are dimensionless: the fractal is a function of a point in *noise space*,
/// where the first octave's features are about one unit across (the caller scales its
/// coordinates, see `feature_size` in the terrain).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FractalSpec {
    /// Fractional Brownian motion: the plain spectral sum.
    Fbm {
        /// Fractal increment H (ωᵢ = lacunarity^(−i·H)); default 1. Larger is smoother.
        #[serde(default = "default_h")]
        h: f64,
        /// Frequency ratio between successive octaves, > 1; default 2.
        #[serde(default = "default_lacunarity")]
        lacunarity: f64,
        /// Number of octaves in (0, 30], fractional allowed; default 8.
        #[serde(default = "default_octaves")]
        octaves: f64,
        /// Seed of the Perlin basis; default 0.
        #[serde(default)]
        seed: u32,
    },
    /// Ridged multifractal: sharp ridges, smooth valleys (Musgrave's `RidgedMultifractal`).
    Ridged {
        /// Fractal increment H; default 1.
        #[serde(default = "default_h")]
        h: f64,
        /// Frequency ratio between successive octaves, > 1; default 2.
        #[serde(default = "default_lacunarity")]
        lacunarity: f64,
        /// Number of octaves in (0, 30]; default 8.
        #[serde(default = "default_octaves")]
        octaves: f64,
        /// Offset o in sᵢ = (o − |n|)²; default 1 (Musgrave: "should be ≈ 1").
        #[serde(default = "default_ridged_offset")]
        offset: f64,
        /// Gain g in wᵢ₊₁ = clamp(g·sᵢ, 0, 1); default 2.
        #[serde(default = "default_ridged_gain")]
        gain: f64,
        /// Seed of the Perlin basis; default 0.
        #[serde(default)]
        seed: u32,
    },
    /// Hybrid multifractal: smooth lowlands, rough peaks (Musgrave's `HybridMultifractal`).
    Hybrid {
        /// Fractal increment H; default 0.25 (Musgrave's suggestion).
        #[serde(default = "default_hybrid_h")]
        h: f64,
        /// Frequency ratio between successive octaves, > 1; default 2.
        #[serde(default = "default_lacunarity")]
        lacunarity: f64,
        /// Number of octaves in (0, 30]; default 8.
        #[serde(default = "default_octaves")]
        octaves: f64,
        /// Offset o in sᵢ = (n + o)·ωᵢ; default 0.7 (Musgrave's suggestion).
        #[serde(default = "default_hybrid_offset")]
        offset: f64,
        /// Seed of the Perlin basis; default 0.
        #[serde(default)]
        seed: u32,
    },
}

fn default_h() -> f64 {
    1.0
}
fn default_hybrid_h() -> f64 {
    0.25
}
fn default_lacunarity() -> f64 {
    2.0
}
fn default_octaves() -> f64 {
    8.0
}
fn default_ridged_offset() -> f64 {
    1.0
}
fn default_ridged_gain() -> f64 {
    2.0
}
fn default_hybrid_offset() -> f64 {
    0.7
}

impl Default for FractalSpec {
    /// The ridged multifractal with its defaults (Musgrave's mountain terrain).
    fn default() -> Self {
        Self::ridged()
    }
}

impl FractalSpec {
    /// fBm with every field at its default.
    pub fn fbm() -> Self {
        Self::Fbm {
            h: default_h(),
            lacunarity: default_lacunarity(),
            octaves: default_octaves(),
            seed: 0,
        }
    }

    /// The ridged multifractal with every field at its default.
    pub fn ridged() -> Self {
        Self::Ridged {
            h: default_h(),
            lacunarity: default_lacunarity(),
            octaves: default_octaves(),
            offset: default_ridged_offset(),
            gain: default_ridged_gain(),
            seed: 0,
        }
    }

    /// The hybrid multifractal with every field at its default.
    pub fn hybrid() -> Self {
        Self::Hybrid {
            h: default_hybrid_h(),
            lacunarity: default_lacunarity(),
            octaves: default_octaves(),
            offset: default_hybrid_offset(),
            seed: 0,
        }
    }

    /// The `kind` tag: `"fbm"`, `"ridged"` or `"hybrid"`.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Fbm { .. } => "fbm",
            Self::Ridged { .. } => "ridged",
            Self::Hybrid { .. } => "hybrid",
        }
    }

    /// The shared parameters (h, lacunarity, octaves, seed).
    fn common(&self) -> (f64, f64, f64, u32) {
        match *self {
            Self::Fbm {
                h,
                lacunarity,
                octaves,
                seed,
            }
            | Self::Ridged {
                h,
                lacunarity,
                octaves,
                seed,
                ..
            }
            | Self::Hybrid {
                h,
                lacunarity,
                octaves,
                seed,
                ..
            } => (h, lacunarity, octaves, seed),
        }
    }

    /// Checks every parameter.
    ///
    /// # Errors
    /// [`FractalError`] naming the first field out of range: `octaves` not in (0, 30];
    /// `lacunarity` not finite or ≤ 1, or so large that lacunarity^octaves overflows;
    /// `h` not finite or so negative that a spectral weight overflows; `offset` or `gain`
    /// not finite, or an `offset` so large that the fractal's values could overflow.
    pub fn validate(&self) -> Result<(), FractalError> {
        Fractal::new(self).map(|_| ())
    }
}

/// A fractal parameter out of range.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("fractal `{field}` {rule}, got {value}")]
pub struct FractalError {
    /// The field's name as written in the spec (`"octaves"`, `"lacunarity"`, …).
    pub field: &'static str,
    /// The range it must lie in.
    pub rule: &'static str,
    /// The value given.
    pub value: f64,
}

fn check(
    ok: bool,
    field: &'static str,
    rule: &'static str,
    value: f64,
) -> Result<(), FractalError> {
    if ok {
        Ok(())
    } else {
        Err(FractalError { field, rule, value })
    }
}

/// The spectral construction, with the per-kind parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Construction {
    Fbm,
    Ridged { offset: f64, gain: f64 },
    Hybrid { offset: f64 },
}

/// A validated fractal, ready to evaluate. Cheap to clone (the Perlin permutation table and
/// at most 31 weights).
#[derive(Clone, Debug)]
pub struct Fractal {
    spec: FractalSpec,
    construction: Construction,
    basis: Lattice,
    lacunarity: f64,
    /// ωᵢ = lacunarity^(−i·H), one per octave evaluated (full octaves, then the remainder
    /// octave if any).
    weights: Vec<f64>,
    /// The number of full octaves, ⌊octaves⌋.
    full_octaves: usize,
    /// octaves − ⌊octaves⌋: the weight of the last, partial octave.
    remainder: f64,
    bound: f64,
}

impl Fractal {
    /// Validates `spec` and precomputes the spectral weights.
    ///
    /// # Errors
    /// As [`FractalSpec::validate`].
    pub fn new(spec: &FractalSpec) -> Result<Self, FractalError> {
        let (h, lacunarity, octaves, seed) = spec.common();
        check(
            octaves > 0.0 && octaves <= MAX_OCTAVES,
            "octaves",
            "must be in (0, 30]",
            octaves,
        )?;
        check(
            lacunarity.is_finite() && lacunarity > 1.0,
            "lacunarity",
            "must be finite and > 1",
            lacunarity,
        )?;
        check(h.is_finite(), "h", "must be finite", h)?;
        let construction = match *spec {
            FractalSpec::Fbm { .. } => Construction::Fbm,
            FractalSpec::Ridged { offset, gain, .. } => {
                check(offset.is_finite(), "offset", "must be finite", offset)?;
                check(gain.is_finite(), "gain", "must be finite", gain)?;
                Construction::Ridged { offset, gain }
            }
            FractalSpec::Hybrid { offset, .. } => {
                check(offset.is_finite(), "offset", "must be finite", offset)?;
                Construction::Hybrid { offset }
            }
        };
        let full_octaves = octaves.floor() as usize;
        let remainder = octaves - octaves.floor();
        let count = full_octaves + usize::from(remainder > 0.0);
        check(
            lacunarity.powi(count as i32).is_finite(),
            "lacunarity",
            "must be small enough that lacunarity^octaves is finite",
            lacunarity,
        )?;
        let weights: Vec<f64> = (0..count)
            .map(|i| lacunarity.powf(-(i as f64) * h))
            .collect();
        check(
            weights.iter().all(|w| w.is_finite()),
            "h",
            "must not be so negative that lacunarity^(-i·h) overflows",
            h,
        )?;
        let mut fractal = Self {
            spec: *spec,
            construction,
            basis: Lattice::new(seed),
            lacunarity,
            weights,
            full_octaves,
            remainder,
            bound: 0.0,
        };
        fractal.bound = fractal.compute_bound();
        let offending = match construction {
            Construction::Fbm => ("h", h),
            Construction::Ridged { offset, .. } | Construction::Hybrid { offset } => {
                ("offset", offset)
            }
        };
        check(
            fractal.bound.is_finite(),
            offending.0,
            "is so large that the fractal's values could overflow",
            offending.1,
        )?;
        Ok(fractal)
    }

    /// The spec this fractal was built from.
    pub fn spec(&self) -> &FractalSpec {
        &self.spec
    }

    /// The octave's share: 1 for full octaves, the remainder for the last partial one.
    #[inline]
    fn share(&self, i: usize) -> f64 {
        if i < self.full_octaves {
            1.0
        } else {
            self.remainder
        }
    }

    /// The basis noise n(p) ∈ [−1, 1]: seeded 3-D Perlin noise, [`noise::Perlin`]`::get` to
    /// the bit (evaluated by `Lattice`) for coordinates of magnitude below 2⁴⁰. Larger
    /// coordinates are first reduced modulo 256 (exact in floating point), which leaves the
    /// value unchanged because the noise's lattice hash has period 256 and keeps the
    /// float→integer conversion in range for any finite input. Non-finite coordinates (for
    /// instance from a scaled coordinate overflowing) count as 0.
    pub fn basis(&self, p: DVec3) -> f64 {
        const SAFE: f64 = (1u64 << 40) as f64;
        let wrap = |x: f64| {
            if x.abs() < SAFE {
                return x;
            }
            let r = x.rem_euclid(256.0);
            // NaN for ±∞ and NaN input.
            if r.is_finite() && r < 256.0 { r } else { 0.0 }
        };
        self.basis.perlin([wrap(p.x), wrap(p.y), wrap(p.z)])
    }

    /// The fractal at `p` (noise-space coordinates, dimensionless). Finite for every
    /// input, and |value| ≤ [`Fractal::bound`].
    pub fn value(&self, p: DVec3) -> f64 {
        let mut p = p;
        let mut sum = 0.0;
        match self.construction {
            Construction::Fbm => {
                for (i, &omega) in self.weights.iter().enumerate() {
                    sum += self.share(i) * omega * self.basis(p);
                    p *= self.lacunarity;
                }
            }
            Construction::Ridged { offset, gain } => {
                let mut weight = 1.0;
                for (i, &omega) in self.weights.iter().enumerate() {
                    let ridge = offset - self.basis(p).abs();
                    let signal = ridge * ridge * weight;
                    sum += self.share(i) * omega * signal;
                    weight = (signal * gain).clamp(0.0, 1.0);
                    p *= self.lacunarity;
                }
            }
            Construction::Hybrid { offset } => {
                let mut weight = 1.0f64;
                for (i, &omega) in self.weights.iter().enumerate() {
                    weight = weight.min(1.0);
                    let signal = (self.basis(p) + offset) * omega;
                    sum += self.share(i) * weight * signal;
                    weight *= signal;
                    p *= self.lacunarity;
                }
            }
        }
        sum
    }

    /// A guaranteed bound B with |value(p)| ≤ B for every p, from |n| ≤ 1 and interval
    /// arithmetic on the weights (loose for the multifractals, exact in form for fBm:
    /// Σ shareᵢ·ωᵢ).
    pub fn bound(&self) -> f64 {
        self.bound
    }

    fn compute_bound(&self) -> f64 {
        let shares = self
            .weights
            .iter()
            .enumerate()
            .map(|(i, &w)| (self.share(i), w));
        match self.construction {
            Construction::Fbm => shares.map(|(c, w)| c * w).sum(),
            Construction::Ridged { offset, .. } => {
                // (o − |n|)² over |n| ∈ [0, 1] is at most max(o², (o − 1)²); weights ∈ [0, 1].
                let s = (offset * offset).max((offset - 1.0) * (offset - 1.0));
                shares.map(|(c, w)| c * w * s).sum()
            }
            Construction::Hybrid { offset } => {
                let mul = |(a, b): (f64, f64), (c, d): (f64, f64)| {
                    let p = [a * c, a * d, b * c, b * d];
                    (
                        p.iter().copied().fold(f64::INFINITY, f64::min),
                        p.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                    )
                };
                let mut weight = (1.0f64, 1.0f64);
                let mut bound = 0.0;
                for (c, omega) in shares {
                    weight = (weight.0.min(1.0), weight.1.min(1.0));
                    let signal = ((offset - 1.0) * omega, (offset + 1.0) * omega);
                    let term = mul(weight, signal);
                    bound += c * term.0.abs().max(term.1.abs());
                    weight = term;
                }
                bound
            }
        }
    }
}

/// The `noise` crate's 3-D Perlin noise (`noise::Perlin::get`, `noise::core::perlin::
/// perlin_3d`) evaluated to the same bits without its generic plumbing: the permutation
/// table is the crate's own (`PermutationTable::new(seed)`, read out once), and the
/// arithmetic is the crate's, operation for operation (its lattice corner — ⌊x⌋ from
/// truncation, one less for x ≤ 0 —, its twelve gradients, its quintic fade and
/// interpolation `b·t + a·(1 − t)`, its scale 2/√3 and clamp). Written here because the
/// crate's version, hashing each corner through a slice iterator and converting through
/// `NumCast`, took ~80 ns a call, most of a terrain's build; tested against the crate on
/// millions of points for several seeds (`lattice_noise_is_the_noise_crates_perlin`).
///
/// It is also a `noise` basis (`NoiseFn`, `Seedable`, `Default` as `noise::Perlin`), so the
/// crate's own fractals run on it unchanged: `noise::Fbm::<Lattice>` is `Fbm::<Perlin>`
/// to the bit (the sphere's continents).
#[derive(Clone)]
pub(crate) struct Lattice {
    seed: u32,
    values: [u8; 256],
}

impl std::fmt::Debug for Lattice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Lattice").field("seed", &self.seed).finish()
    }
}

impl Default for Lattice {
    /// Seed 0, as `noise::Perlin::default()`.
    fn default() -> Self {
        Self::new(0)
    }
}

impl noise::Seedable for Lattice {
    fn set_seed(self, seed: u32) -> Self {
        if self.seed == seed {
            self
        } else {
            Self::new(seed)
        }
    }

    fn seed(&self) -> u32 {
        self.seed
    }
}

impl noise::NoiseFn<f64, 3> for Lattice {
    /// As `noise::Perlin::get` for finite coordinates below 2⁶³ in magnitude (beyond, where
    /// the crate's conversion panics, this wraps the lattice index; NaN gives NaN).
    #[inline]
    fn get(&self, point: [f64; 3]) -> f64 {
        self.perlin(point)
    }
}

impl Lattice {
    pub(crate) fn new(seed: u32) -> Self {
        let table = PermutationTable::new(seed);
        let mut values = [0u8; 256];
        for (i, v) in values.iter_mut().enumerate() {
            // The table's hash of a single coordinate is its entry.
            *v = table.hash(&[i as isize]) as u8;
        }
        Self { seed, values }
    }

    /// The crate's hash of corner (x, y, z): values[values[values[x] ^ y] ^ z], each
    /// coordinate taken mod 256.
    #[inline(always)]
    fn hash(&self, x: isize, y: isize, z: isize) -> usize {
        let a = self.values[(x & 0xff) as usize] as usize ^ (y & 0xff) as usize;
        let b = self.values[a] as usize ^ (z & 0xff) as usize;
        self.values[b] as usize
    }

    /// Perlin noise at `p`: the crate's to the bit for finite |coordinates| < 2⁶³ (the
    /// integer corner fits in `isize`; its neighbours wrap, without a panic, only beyond);
    /// [`Fractal::basis`] keeps them below 2⁴⁰.
    #[inline]
    fn perlin(&self, p: [f64; 3]) -> f64 {
        const SCALE_FACTOR: f64 = 1.154_700_538_379_251_5;
        let corner = p.map(|x| {
            let t = x as isize;
            if x <= 0.0 { t.wrapping_sub(1) } else { t }
        });
        let d = [
            p[0] - corner[0] as f64,
            p[1] - corner[1] as f64,
            p[2] - corner[2] as f64,
        ];
        // The crate's twelve gradients (its hash & 15 → ±u ± v, u, v two of x, y, z), as a
        // table instead of its 16-way match, whose branches the hash makes unpredictable:
        // ±1·u is exactly ±u and u + (−v) exactly u − v, so the bits are the match's.
        const U: [usize; 16] = [0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 0, 0, 1, 1];
        const V: [usize; 16] = [1, 1, 1, 1, 2, 2, 2, 2, 2, 2, 2, 2, 1, 1, 2, 2];
        const SU: [f64; 16] = [
            1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0, -1.0, -1.0,
        ];
        const SV: [f64; 16] = [
            1.0, 1.0, -1.0, -1.0, 1.0, 1.0, -1.0, -1.0, 1.0, 1.0, -1.0, -1.0, 1.0, 1.0, 1.0, -1.0,
        ];
        let gradient = |ox: isize, oy: isize, oz: isize| {
            let xyz = [d[0] - ox as f64, d[1] - oy as f64, d[2] - oz as f64];
            let h = self.hash(
                corner[0].wrapping_add(ox),
                corner[1].wrapping_add(oy),
                corner[2].wrapping_add(oz),
            ) & 0b1111;
            SU[h] * xyz[U[h]] + SV[h] * xyz[V[h]]
        };
        let (g000, g100, g010, g110) = (
            gradient(0, 0, 0),
            gradient(1, 0, 0),
            gradient(0, 1, 0),
            gradient(1, 1, 0),
        );
        let (g001, g101, g011, g111) = (
            gradient(0, 0, 1),
            gradient(1, 0, 1),
            gradient(0, 1, 1),
            gradient(1, 1, 1),
        );
        let quintic = |t: f64| {
            let x = t.clamp(0.0, 1.0);
            x * x * x * (x * (x * 6.0 - 15.0) + 10.0)
        };
        let curve = d.map(quintic);
        let linear = |a: f64, b: f64, t: f64| b * t + a * (1.0 - t);
        let result = linear(
            linear(
                linear(g000, g001, curve[2]),
                linear(g010, g011, curve[2]),
                curve[1],
            ),
            linear(
                linear(g100, g101, curve[2]),
                linear(g110, g111, curve[2]),
                curve[1],
            ),
            curve[0],
        ) * SCALE_FACTOR;
        result.clamp(-1.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lattice noise against the `noise` crate's `Perlin::get` (the implementation it
    /// replaces), to the bit: 4 seeds × 500 000 points — uniform in ±4, in ±2⁴⁰, integers
    /// and half-integers (the lattice itself, where the corner rule matters), ±0.
    #[test]
    fn lattice_noise_is_the_noise_crates_perlin() {
        use noise::NoiseFn;
        let mut rng = crate::sampler::PixelRng::new(0xfeed_beef, 0, 0, 0);
        for seed in [0u32, 3, 11, 0xdead_beef] {
            let (ours, theirs) = (Lattice::new(seed), noise::Perlin::new(seed));
            for k in 0..500_000 {
                let mut draw = || match k % 5 {
                    0 => 8.0 * rng.next_f64() - 4.0,
                    1 => (rng.next_f64() - 0.5) * 2f64.powi(41),
                    2 => (200.0 * rng.next_f64() - 100.0).round(),
                    3 => (200.0 * rng.next_f64() - 100.0).round() + 0.5,
                    _ => [0.0, -0.0, 1e-300, -1e-300][(4.0 * rng.next_f64()) as usize],
                };
                let p = [draw(), draw(), draw()];
                assert_eq!(
                    ours.perlin(p).to_bits(),
                    theirs.get(p).to_bits(),
                    "seed {seed}, {p:?}"
                );
            }
            // The crate's fBm on either basis (the sphere's continents: 1 to 16 octaves).
            use noise::MultiFractal;
            for octaves in [1, 6, 16] {
                let ours = noise::Fbm::<Lattice>::new(seed).set_octaves(octaves);
                let theirs = noise::Fbm::<noise::Perlin>::new(seed).set_octaves(octaves);
                for _ in 0..20_000 {
                    let p = [0, 1, 2].map(|_| 12.0 * rng.next_f64() - 6.0);
                    assert_eq!(ours.get(p).to_bits(), theirs.get(p).to_bits(), "{p:?}");
                }
            }
        }
    }

    #[test]
    fn fractional_octaves_are_continuous() {
        for base in [
            FractalSpec::fbm(),
            FractalSpec::ridged(),
            FractalSpec::hybrid(),
        ] {
            let with = |o: f64| {
                let mut s = base;
                match &mut s {
                    FractalSpec::Fbm { octaves, .. }
                    | FractalSpec::Ridged { octaves, .. }
                    | FractalSpec::Hybrid { octaves, .. } => *octaves = o,
                }
                Fractal::new(&s).unwrap()
            };
            let p = DVec3::new(0.37, 1.91, 0.3);
            let (below, at) = (with(4.0 - 1e-12).value(p), with(4.0).value(p));
            assert!(
                (below - at).abs() < 1e-9,
                "{}: {below} vs {at}",
                base.kind()
            );
            let (three, half, four) = (with(3.0).value(p), with(3.5).value(p), with(4.0).value(p));
            assert!(
                (half - 0.5 * (three + four)).abs() < 1e-12,
                "{}",
                base.kind()
            );
        }
    }

    #[test]
    fn validation_names_the_field() {
        let bad = [
            (
                FractalSpec::Fbm {
                    h: 1.0,
                    lacunarity: 2.0,
                    octaves: 0.0,
                    seed: 0,
                },
                "octaves",
            ),
            (
                FractalSpec::Fbm {
                    h: 1.0,
                    lacunarity: 2.0,
                    octaves: 31.0,
                    seed: 0,
                },
                "octaves",
            ),
            (
                FractalSpec::Fbm {
                    h: 1.0,
                    lacunarity: 1.0,
                    octaves: 8.0,
                    seed: 0,
                },
                "lacunarity",
            ),
            (
                FractalSpec::Fbm {
                    h: 1.0,
                    lacunarity: 1e20,
                    octaves: 30.0,
                    seed: 0,
                },
                "lacunarity",
            ),
            (
                FractalSpec::Fbm {
                    h: f64::NAN,
                    lacunarity: 2.0,
                    octaves: 8.0,
                    seed: 0,
                },
                "h",
            ),
            (
                FractalSpec::Fbm {
                    h: -1e6,
                    lacunarity: 2.0,
                    octaves: 8.0,
                    seed: 0,
                },
                "h",
            ),
            (
                FractalSpec::Ridged {
                    h: 1.0,
                    lacunarity: 2.0,
                    octaves: 8.0,
                    offset: f64::INFINITY,
                    gain: 2.0,
                    seed: 0,
                },
                "offset",
            ),
            (
                FractalSpec::Ridged {
                    h: 1.0,
                    lacunarity: 2.0,
                    octaves: 8.0,
                    offset: 1.0,
                    gain: f64::NAN,
                    seed: 0,
                },
                "gain",
            ),
            (
                FractalSpec::Hybrid {
                    h: 0.25,
                    lacunarity: 2.0,
                    octaves: 8.0,
                    offset: 1e308,
                    seed: 0,
                },
                "offset",
            ),
        ];
        for (spec, field) in bad {
            let err = spec.validate().unwrap_err();
            assert_eq!(err.field, field, "{spec:?}: {err}");
        }
        for spec in [
            FractalSpec::fbm(),
            FractalSpec::ridged(),
            FractalSpec::hybrid(),
        ] {
            spec.validate().unwrap();
        }
    }

    #[test]
    fn basis_is_finite_for_any_input() {
        let f = Fractal::new(&FractalSpec::fbm()).unwrap();
        for x in [
            0.0,
            -0.0,
            -1e-300,
            -3.0,
            1e18,
            -1e19,
            1e300,
            f64::MAX,
            f64::INFINITY,
            f64::NAN,
        ] {
            let v = f.basis(DVec3::new(x, 0.5, x));
            assert!(v.is_finite() && v.abs() <= 1.0, "{x}: {v}");
        }
    }
}
