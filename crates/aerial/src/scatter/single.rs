//! Shadowed single scattering: the chapter's ray-marched volume shader (Figure 18.6), as
//! corrected in `docs/errata.md`, with the chapter's step rule or an error-controlled one.
//!
//! Along the view ray, with the light I_c(p) reaching each sample p (per colour channel c:
//! the caller's Σ over lights of colour·intensity·visibility·e^(−k_c·τ_light(p)), see
//! [`light_extinction`]), each step of length h between samples i − 1 and i adds
//!
//! - τ_i = h·(σ_i + σ_(i−1))/2,
//! - Ī_c = (I_c,i·σ_i + I_c,(i−1)·σ_(i−1))/(σ_i + σ_(i−1)) (the σ-weighted light),
//! - dO_c = 1 − e^(−k_c·τ_i), dC_c = Ī_c·dO_c,
//!
//! accumulated front to back, C += (1 − O)·dC, O += (1 − O)·dO. The pixel is
//! exposure·C + (1 − O)·surface. No phase function. As h → 0 this converges to
//! C_c = ∫ I_c·k_c·σ·e^(−k_c·τ(0,t)) dt and 1 − O_c = e^(−k_c·τ(0,L)); a step's error is
//! O(h³) where σ and I are smooth and O(h·|ΔI|·dO) across a shadow edge where I jumps.
//! The march stops early once every channel with k_c > 0 is opaque to 1 − 10⁻⁹ (the others
//! stay clear).
//!
//! Steps follow a [`StepRule`]: the chapter's h = clamp(1/(k·σ + 0.001), min_step,
//! max_step), or [`StepRule::Adaptive`], which chooses each step from a local error
//! estimate so that the estimated pixel error stays within a tolerance (see there).

use super::Rgb;
use crate::Ray;
use crate::density::{Density, DensityModel};
use crate::depth::{DepthError, Method, Support, support};
use arrayvec::ArrayVec;
use glam::DVec3;

/// How the single-scattering march chooses its steps. With the `serde` feature: a table
/// tagged by `kind` (`"chapter"` or `"adaptive"`), every other field optional (defaults
/// below), unknown fields rejected.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)
)]
pub enum StepRule {
    /// The chapter's rule: h = clamp(1/(k·σ + 0.001), `min_step`, `max_step`) from σ at the
    /// current sample, the last step cut to land on the end. It promises no error: with
    /// the defaults a step can jump a thin shell or smear a shadow edge over `max_step`.
    Chapter {
        /// Step control k ≥ 0 (per unit optical depth); default 35.
        #[cfg_attr(feature = "serde", serde(default = "default_k"))]
        k: f64,
        /// Smallest step, scene units, > 0; default 0.001.
        #[cfg_attr(feature = "serde", serde(default = "default_min_step"))]
        min_step: f64,
        /// Largest step, scene units, ≥ `min_step`; default 1.
        #[cfg_attr(feature = "serde", serde(default = "default_max_step"))]
        max_step: f64,
    },
    /// Error-controlled steps. Each trial step [t, t + 2h] (two sample spacings h) is
    /// integrated twice by the per-step formula, as one step of 2h (coarse) and as two
    /// steps of h composed (fine); the march keeps the fine result and takes the
    /// difference as its error. Where σ and I are smooth the local error is O(h³) and
    /// fine − coarse ≈ −3·(error of fine), so the estimate is 3× on the safe side; across
    /// one jump of I (a shadow edge) in a step of constant σ, |fine − coarse| =
    /// k·σ·h·|ΔI|/2 bounds the fine result's error k·σ·|ΔI|·|x − h/2| wherever the edge
    /// lies (x ∈ [0, h] its distance from the start of its half).
    ///
    /// Per channel c the step's estimated share of the pixel's error is
    /// e_c = T_c·(exposure·|dC_fine − dC_coarse| + w_c·|dO_fine − dO_coarse|), with T_c the
    /// transmittance before the step and w_c = max(1, exposure·max(F_c, I_c of its three
    /// samples)), F = 0 on a ray's first pass (see below). This is the first-order
    /// propagation of a step's errors (Δb, Δa) in (dC, 1 − dO) to the pixel
    /// exposure·C + T·S: ΔP = T_(i−1)·(exposure·Δb − Δa·R_i), where R_i =
    /// (exposure·(C_N − C_i) + T_N·S)/T_i is the pixel seen from the step's end (C_i, T_i
    /// after step i, N the last step). R_i is a convex combination of S and the exposed
    /// σ-weighted lights of the steps behind, so R_i ≤ max(1, exposure·(the brightest light
    /// behind)) for surfaces S in [0, 1]. The weight w takes R to be like the local light.
    /// That fails where shadowed air lies in front of brightly lit air at high exposure
    /// (w = 1, R ≈ exposure·I behind): by the first pass alone, pixels were off by up to
    /// 3.9× `tolerance` at exposure 100 (`tests/adaptive_exposure.rs`).
    ///
    /// A step is accepted when e_c ≤ (`tolerance`/2)·T_c·dO_c for every channel: its share
    /// of the visible opacity, so these budgets sum to at most (`tolerance`/2)·(1 −
    /// T_final) over the ray. Otherwise it is bisected (its midpoint becomes its end; the
    /// right half is kept and tried next, so no sample is evaluated twice). Where a
    /// bisection does not at least halve e/budget (a discontinuity: across a jump e ∝ h
    /// like the budget, where smooth e ∝ h³), the step is also accepted once e_c ≤
    /// budget_c + `tolerance`/(2·j·(j + 1)), j the number of such steps so far on the ray;
    /// Σ_j 1/(j·(j + 1)) = 1, so these allowances sum to at most `tolerance`/2 however
    /// many shadow edges the ray crosses.
    ///
    /// **The check after a pass.** Over its accepted steps a pass also sums, per channel,
    /// D = Σ T_(i−1)·exposure·|Δb_i| and W = Σ T_(i−1)·w_i·|Δa_i| (D + W = Σ e, the accepted
    /// estimates), and E = Σ T_(i−1)·|Δa_i|·R_i at S = 1, the opacity errors as they
    /// propagate. E needs C_N and T_N, known only at the end, and is kept in running
    /// sums: with r_i = T_(i−1)·|Δa_i|/T_i, A = Σ r_i and B = Σ r_i·C_i,
    /// E = (exposure·C_N + T_N)·A − exposure·B. A step that leaves T_i < 10⁻⁹ in a channel
    /// (the quotient would scale rounding by 1/T_i, or be 0/0) counts with the bound
    /// R_i ≤ max(1, exposure·(the brightest light of the pass's samples)) instead. Elsewhere
    /// the sums' rounding is within about 10⁻⁷ of that bound. If in some channel E > W and
    /// D + E > `tolerance`, the ray is marched again from its first sample, with F the
    /// brightest light per channel among the samples so far. Then w_i ≥ R_i at every step,
    /// unless the new pass samples brighter light than any before it. If it does and
    /// breaks the check too, a third pass follows, and no fourth. A ray whose first pass
    /// passes the check is marched once: the same samples and bits as without the check.
    ///
    /// **Contract.** The pass returned has D + E ≤ `tolerance` per channel (for E ≤ W,
    /// because D + W ≤ `tolerance`; for E > W, by the check). There are two exceptions:
    /// steps whose spacing has shrunk to `min_step` are accepted as they are, and a third
    /// pass that finds brighter light still and breaks the check is returned anyway (no
    /// test case takes a third pass). So the pixel exposure·C + T·S is within `tolerance`
    /// in every channel for surface colours S in [0, 1], to first order in the steps'
    /// errors, to the extent that each step's estimate bounds its error (asymptotically
    /// with the factor 3 to spare, exactly for one edge per step) and no feature narrower
    /// than `max_step` (`clear_step` outside the caller's shadow span) hides between
    /// samples. The early stop at opacity 1 − 10⁻⁹ adds at most 10⁻⁹·R, R the pixel seen
    /// from there (the light beyond it unsampled). Tested against closed forms (smooth,
    /// striped, random; shadowed-then-lit at exposures 25–100) and fine marches;
    /// BENCHMARKS.md shows where features narrower than `max_step` break it (thin shafts of
    /// light in `godrays`). A second pass costs its samples again: on shadowed-then-lit
    /// mists it took 24–51 % more samples at exposures 16–100, and none more on rays lit
    /// throughout or lit first; `godrays` never takes one, up to exposure 100.
    ///
    /// After a smooth step the next spacing is h·min(2, 0.9/√r), r = max_c e_c/budget_c
    /// (e ∝ h³ against a budget ∝ h), after a discontinuity the spacing tried before it,
    /// never below `min_step`, nor above `clear_step` outside the shadow span nor
    /// `max_step` within it (a step about to enter the span ends at its start).
    Adaptive {
        /// Tolerance on each channel of the pixel, linear colour, in [1e−8, 0.5];
        /// default 1/512.
        #[cfg_attr(feature = "serde", serde(default = "default_tolerance"))]
        tolerance: f64,
        /// Smallest sample spacing, scene units, > 0: a floor against endless bisection;
        /// default 10⁻¹² (bisection ends without it wherever σ and I are bounded).
        #[cfg_attr(feature = "serde", serde(default = "default_adaptive_min_step"))]
        min_step: f64,
        /// Largest sample spacing, scene units, ≥ `min_step`: features narrower than this
        /// (a thin shell, a thin shadow) can fall between samples unseen; default 1.
        #[cfg_attr(feature = "serde", serde(default = "default_max_step"))]
        max_step: f64,
        /// Largest sample spacing, scene units, ≥ `max_step`, outside the span where the
        /// caller of [`SingleScattering::march_shadowed_within`] says objects may shadow
        /// the light (there I is smooth, and only density features bound the spacing);
        /// default (`None`): `max_step` everywhere.
        #[cfg_attr(
            feature = "serde",
            serde(default, skip_serializing_if = "Option::is_none")
        )]
        clear_step: Option<f64>,
    },
}

#[cfg(feature = "serde")]
use crate::depth::method::{default_k, default_max_step, default_min_step};
#[cfg(feature = "serde")]
fn default_tolerance() -> f64 {
    StepRule::DEFAULT_TOLERANCE
}
#[cfg(feature = "serde")]
fn default_adaptive_min_step() -> f64 {
    StepRule::DEFAULT_ADAPTIVE_MIN_STEP
}

impl StepRule {
    /// The chapter's values in its units: k = 35, steps in [0.001, 1].
    pub const CHAPTER: Self = Self::Chapter {
        k: 35.0,
        min_step: 0.001,
        max_step: 1.0,
    };
    /// Default tolerance of [`StepRule::Adaptive`]: 1/512 of linear colour, about half a level
    /// of 8-bit sRGB output at mid-grey (a few levels in the darkest tones, where sRGB is
    /// steep).
    pub const DEFAULT_TOLERANCE: f64 = 1.0 / 512.0;
    /// Default `min_step` of [`StepRule::Adaptive`].
    pub const DEFAULT_ADAPTIVE_MIN_STEP: f64 = 1e-12;

    /// The adaptive rule at `tolerance` with the default step limits (10⁻¹², 1).
    pub fn adaptive(tolerance: f64) -> Self {
        Self::Adaptive {
            tolerance,
            min_step: Self::DEFAULT_ADAPTIVE_MIN_STEP,
            max_step: 1.0,
            clear_step: None,
        }
    }

    /// Checks the parameters: k finite and ≥ 0, tolerance in [1e−8, 0.5], `min_step`
    /// finite and > 0, `max_step` finite and ≥ `min_step`, `clear_step` finite and ≥
    /// `max_step`.
    ///
    /// # Errors
    /// [`DepthError::BadParameter`] naming the parameter.
    pub fn validate(&self) -> Result<(), DepthError> {
        match *self {
            Self::Chapter {
                k,
                min_step,
                max_step,
            } => Method::March {
                k,
                min_step,
                max_step,
            }
            .validate(),
            Self::Adaptive {
                tolerance,
                min_step,
                max_step,
                clear_step,
            } => {
                if let Some(clear) = clear_step
                    && !(clear >= max_step && clear.is_finite())
                {
                    return Err(DepthError::BadParameter {
                        field: "clear_step",
                        rule: "must be finite and ≥ max_step",
                        value: clear,
                    });
                }
                if !(1e-8..=0.5).contains(&tolerance) {
                    return Err(DepthError::BadParameter {
                        field: "tolerance",
                        rule: "must be in [1e-8, 0.5]",
                        value: tolerance,
                    });
                }
                // The same limits as the chapter's rule.
                Method::March {
                    k: 0.0,
                    min_step,
                    max_step,
                }
                .validate()
            }
        }
    }
}

/// The chapter's single-scattering march. With the `serde` feature every field is
/// optional (defaults as in [`Default`]), unknown fields are rejected, and the chapter's
/// rule may also be given by the flat keys `k`, `min_step`, `max_step` instead of `step`
/// (not both; missing flat keys take the chapter's values). Reading checks the shape;
/// [`SingleScattering::validate`] (which every march calls) checks the values.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(try_from = "RawSingleScattering")
)]
pub struct SingleScattering {
    /// Per-channel extinction ratios k_c (the chapter's (1, 2.25, 21)).
    pub extinction: Rgb,
    /// Scale of the in-scattered light in the pixel.
    pub exposure: f64,
    /// How steps are chosen.
    pub step: StepRule,
}

impl Default for SingleScattering {
    /// The chapter's values in its units (planet radius 1): k_c = (1, 2.25, 21), exposure 1;
    /// steps by [`StepRule::Adaptive`] at tolerance 1/512 (spacing in [10⁻¹², 1]), which
    /// reaches a given image error with fewer samples than the chapter's rule on every set
    /// measured (BENCHMARKS.md, "Single-scattering step rules"); [`StepRule::CHAPTER`] is
    /// the chapter's k = 35, steps in [0.001, 1].
    fn default() -> Self {
        Self {
            extinction: Rgb::new(1.0, 2.25, 21.0),
            exposure: 1.0,
            step: StepRule::adaptive(StepRule::DEFAULT_TOLERANCE),
        }
    }
}

/// The scene-file form: `step`, or the chapter's rule by its flat keys.
#[cfg(feature = "serde")]
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSingleScattering {
    #[serde(default, deserialize_with = "crate::serde_exact::option_vec3")]
    extinction: Option<Rgb>,
    exposure: Option<f64>,
    step: Option<StepRule>,
    k: Option<f64>,
    min_step: Option<f64>,
    max_step: Option<f64>,
}

#[cfg(feature = "serde")]
impl TryFrom<RawSingleScattering> for SingleScattering {
    type Error = &'static str;

    fn try_from(raw: RawSingleScattering) -> Result<Self, Self::Error> {
        let d = Self::default();
        let flat = raw.k.is_some() || raw.min_step.is_some() || raw.max_step.is_some();
        let step = match raw.step {
            Some(_) if flat => {
                return Err(
                    "give the step rule either as `step = { kind = ... }` or by the flat keys `k`, `min_step`, `max_step` (the chapter's rule), not both",
                );
            }
            Some(step) => step,
            None if !flat => d.step,
            None => {
                let StepRule::Chapter {
                    k,
                    min_step,
                    max_step,
                } = StepRule::CHAPTER
                else {
                    unreachable!("CHAPTER is the chapter's rule")
                };
                StepRule::Chapter {
                    k: raw.k.unwrap_or(k),
                    min_step: raw.min_step.unwrap_or(min_step),
                    max_step: raw.max_step.unwrap_or(max_step),
                }
            }
        };
        Ok(Self {
            extinction: raw.extinction.unwrap_or(d.extinction),
            exposure: raw.exposure.unwrap_or(d.exposure),
            step,
        })
    }
}

/// What the air along a view ray adds and leaves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inscatter {
    /// exposure·C: light scattered toward the eye.
    pub color: Rgb,
    /// 1 − O per channel: the fraction of the surface (or background) colour that gets through.
    pub transmittance: Rgb,
    /// Density evaluations spent: one per sample of [`SingleScattering::march`] (over all
    /// passes of [`StepRule::Adaptive`]), two per
    /// step of [`Sky::march`](super::Sky::march) (Rayleigh and Mie); the light rays'
    /// evaluations not counted.
    pub evaluations: u64,
}

impl Inscatter {
    /// The pixel: exposure·C + (1 − O)·`surface`.
    pub fn composite(&self, surface: Rgb) -> Rgb {
        self.color + self.transmittance * surface
    }
}

/// Samples a march may take before it reports failure.
pub const MAX_STEPS: u64 = 10_000_000;
const OPAQUE: f64 = 1.0 - 1e-9;

/// One sample of the view ray: where, σ there, the light there.
#[derive(Clone, Copy)]
struct Sample {
    t: f64,
    sigma: f64,
    light: Rgb,
}

/// One step between samples `a` and `b` by the chapter's formula: (dO, dC) per channel,
/// dO_c = 1 − e^(−k_c·τ) (by expm1, exact to rounding for small τ), dC = Ī·dO.
#[inline]
fn step(extinction: Rgb, a: &Sample, b: &Sample) -> (Rgb, Rgb) {
    // (Halves summed: σ near f64::MAX must not overflow into ∞/∞ = NaN.)
    let mean_sigma = 0.5 * a.sigma + 0.5 * b.sigma;
    if !(mean_sigma > 0.0) {
        return (Rgb::ZERO, Rgb::ZERO);
    }
    let tau = (b.t - a.t) * mean_sigma;
    let w = 0.5 * b.sigma / mean_sigma;
    let mean_light = a.light * (1.0 - w) + b.light * w;
    let minus = extinguish(extinction, tau);
    let d_opacity = Rgb::new(
        -libm::expm1(minus.x),
        -libm::expm1(minus.y),
        -libm::expm1(minus.z),
    );
    (d_opacity, mean_light * d_opacity)
}

/// −k_c·τ per channel, 0 (not −0·∞ = NaN) in a channel with k_c = 0 where τ = +∞.
pub(crate) fn extinguish(k: Rgb, tau: f64) -> Rgb {
    Rgb::select(k.cmpeq(Rgb::ZERO), Rgb::ZERO, -k * tau)
}

/// The limits of [`StepRule::Adaptive`] on one ray.
#[derive(Clone, Copy)]
struct Spacing {
    tolerance: f64,
    min_step: f64,
    max_step: f64,
    clear_step: f64,
    /// The span of t where objects may shadow the light.
    shadows: (f64, f64),
}

/// Passes [`StepRule::Adaptive`] takes at most over one ray (see there).
const MAX_PASSES: u32 = 3;

/// Transmittance after a step below which its R_i = X_i/T_i (see [`Audit`]) is bounded,
/// not computed: the quotient multiplies X_i's absolute rounding by 1/T_i, here at most
/// 10⁹·2⁻⁵³ ≈ 10⁻⁷ relative to the bound (and where T_i underflows to 0 it is 0/0).
const CLEAR_ENOUGH: f64 = 1.0 - OPAQUE;

/// What one pass of [`StepRule::Adaptive`] accounted for, per channel, summed over its
/// accepted steps i: T_(i−1) and T_i the transmittance before and after the step, C_i the
/// (unexposed) colour after it, Δa_i and Δb_i its estimated errors in dO and dC, w_i the
/// weight of Δa_i.
struct Audit {
    /// D = Σ T_(i−1)·exposure·|Δb_i|.
    colour: Rgb,
    /// W = Σ T_(i−1)·w_i·|Δa_i|: what the accepted estimates allowed for opacity errors.
    weighted: Rgb,
    /// A = Σ r_i, r_i = T_(i−1)·|Δa_i|/T_i, over the steps with T_i ≥ [`CLEAR_ENOUGH`].
    ratios: Rgb,
    /// B = Σ r_i·C_i over the same steps.
    ratios_colour: Rgb,
    /// Σ T_(i−1)·|Δa_i| over the other steps (T_i < [`CLEAR_ENOUGH`]).
    opaque: Rgb,
    /// The largest light among the pass's samples.
    brightest: Rgb,
}

impl Audit {
    /// Adds an accepted step: `colour` = T_(i−1)·exposure·|Δb_i|, `weighted` =
    /// T_(i−1)·w_i·|Δa_i|, `opacity` = T_(i−1)·|Δa_i|, `acc` after the step.
    #[inline]
    fn step(&mut self, colour: Rgb, weighted: Rgb, opacity: Rgb, acc: &Accumulator) {
        self.colour += colour;
        self.weighted += weighted;
        let after = Rgb::ONE - acc.opacity;
        let clear = after.cmpge(Rgb::splat(CLEAR_ENOUGH));
        let r = Rgb::select(clear, opacity / after, Rgb::ZERO);
        self.ratios += r;
        self.ratios_colour += r * acc.color;
        self.opaque += Rgb::select(clear, Rgb::ZERO, opacity);
    }

    /// E = Σ T_(i−1)·|Δa_i|·R_i, the opacity errors propagated to the pixel through the
    /// pixel seen from each step's end, R_i = X_i/T_i with X_i = exposure·(C_N − C_i) +
    /// T_N·S at S = 1 (its largest for surfaces ≤ 1), from `acc` at the end of the pass:
    /// (exposure·C_N + T_N)·A − exposure·B over the clear steps, and R_i bounded by
    /// max(1, exposure·`brightest`) over the others (R_i is a convex combination of S and
    /// the exposed σ-weighted lights of the steps behind).
    fn propagated(&self, exposure: f64, acc: &Accumulator) -> Rgb {
        let seen_from_end = exposure * acc.color + (Rgb::ONE - acc.opacity);
        let clear = (seen_from_end * self.ratios - exposure * self.ratios_colour).max(Rgb::ZERO);
        clear + self.opaque * (exposure * self.brightest).max(Rgb::ONE)
    }

    /// Whether, in some channel, the propagated opacity error exceeds what the steps
    /// allowed for and the estimated pixel error D + E exceeds `tolerance`.
    fn breaks(&self, tolerance: f64, exposure: f64, acc: &Accumulator) -> bool {
        let propagated = self.propagated(exposure, acc);
        (propagated.cmpgt(self.weighted) & (self.colour + propagated).cmpgt(Rgb::splat(tolerance)))
            .any()
    }
}

/// The running front-to-back sums and the samples spent.
struct Accumulator {
    color: Rgb,
    opacity: Rgb,
    evaluations: u64,
    /// The channels with k_c > 0: one with k_c = 0 never gains opacity (nor colour), so
    /// only these decide when the march is opaque.
    live: glam::BVec3,
}

impl Accumulator {
    /// C += (1 − O)·dC, O += (1 − O)·dO.
    #[inline]
    fn add(&mut self, (d_opacity, d_color): (Rgb, Rgb)) {
        let visible = Rgb::ONE - self.opacity;
        self.color += visible * d_color;
        self.opacity += visible * d_opacity;
    }

    fn opaque(&self) -> bool {
        Rgb::select(self.live, self.opacity, Rgb::ONE).min_element() >= OPAQUE
    }

    /// Counts one more sample; fails past [`MAX_STEPS`].
    fn count(&mut self, min_step: f64) -> Result<(), DepthError> {
        self.evaluations += 1;
        if self.evaluations > MAX_STEPS {
            return Err(DepthError::BadParameter {
                field: "min_step",
                rule: "must let the march finish within 10⁷ samples (the adaptive \
                       rule's `tolerance` is absolute, on the pixel's linear colour: a pixel \
                       lit far above 1 needs more samples for it; raise tolerance or \
                       min_step, or lower the light or the exposure)",
                value: min_step,
            });
        }
        Ok(())
    }
}

impl SingleScattering {
    /// Checks the parameters: extinction finite and ≥ 0, exposure finite and ≥ 0, and the
    /// step rule ([`StepRule::validate`]).
    ///
    /// # Errors
    /// [`DepthError::BadParameter`] naming the parameter.
    pub fn validate(&self) -> Result<(), DepthError> {
        if let Some(value) = super::first_failing(self.extinction, super::finite_non_negative) {
            return Err(DepthError::BadParameter {
                field: "extinction",
                rule: "must be finite and ≥ 0 in every channel",
                value,
            });
        }
        if !(self.exposure >= 0.0 && self.exposure.is_finite()) {
            return Err(DepthError::BadParameter {
                field: "exposure",
                rule: "must be finite and ≥ 0",
                value: self.exposure,
            });
        }
        self.step.validate()
    }

    /// Marches `ray` over [0, `t_end`] (`f64::INFINITY`: until the air ends or is opaque)
    /// through `model`, with `light(p)` the per-channel light reaching p (called for each
    /// sample: in no particular order along the ray, as the adaptive rule refines between
    /// samples it has taken, and possibly more than once at a point, the whole ray again
    /// where the adaptive rule takes another pass; a `light` that keeps state along the
    /// ray must not rely on the order).
    ///
    /// # Errors
    /// [`DepthError::BadParameter`] for parameters out of range ([`Self::validate`]) or a
    /// march that would exceed [`MAX_STEPS`] samples (counted over all passes, so a ray that
    /// [`StepRule::Adaptive`] marches again can reach it where its first pass did not).
    pub fn march(
        &self,
        model: &DensityModel,
        ray: &Ray,
        t_end: f64,
        light: impl FnMut(DVec3) -> Rgb,
    ) -> Result<Inscatter, DepthError> {
        self.march_shadowed_within(model, ray, t_end, (f64::NEG_INFINITY, f64::INFINITY), light)
    }

    /// As [`Self::march`] with a light that can fail (a [`LightPath`]'s transmittance,
    /// say): the march stops at the first failure, asking for no more light, and
    /// returns it.
    ///
    /// # Errors
    /// As [`Self::march`], or the light's error.
    pub fn try_march(
        &self,
        model: &DensityModel,
        ray: &Ray,
        t_end: f64,
        light: impl FnMut(DVec3) -> Result<Rgb, DepthError>,
    ) -> Result<Inscatter, DepthError> {
        self.try_march_shadowed_within(model, ray, t_end, (f64::NEG_INFINITY, f64::INFINITY), light)
    }

    /// As [`Self::march`], told that objects can shadow the light only for t in
    /// `shadows` = (t₀, t₁): elsewhere `light` must be free of discontinuities (no
    /// object between the point and any light), and [`StepRule::Adaptive`] spaces its
    /// samples up to `clear_step` there instead of `max_step` (the chapter's rule ignores
    /// it). A step about to cross into the span ends at t₀.
    ///
    /// # Errors
    /// As [`Self::march`].
    pub fn march_shadowed_within(
        &self,
        model: &DensityModel,
        ray: &Ray,
        t_end: f64,
        shadows: (f64, f64),
        mut light: impl FnMut(DVec3) -> Rgb,
    ) -> Result<Inscatter, DepthError> {
        self.try_march_shadowed_within(model, ray, t_end, shadows, |p| Ok(light(p)))
    }

    /// As [`Self::march_shadowed_within`] with a light that can fail (its light rays
    /// integrated to a bounded ε, say): the march stops at the first failure, asking for
    /// no more light, and returns it.
    ///
    /// # Errors
    /// As [`Self::march`], or the light's error.
    pub fn try_march_shadowed_within(
        &self,
        model: &DensityModel,
        ray: &Ray,
        t_end: f64,
        shadows: (f64, f64),
        mut light: impl FnMut(DVec3) -> Result<Rgb, DepthError>,
    ) -> Result<Inscatter, DepthError> {
        self.validate()?;
        let (t_in, t_out) = match support(model, ray, t_end) {
            Support::Empty => {
                return Ok(Inscatter {
                    color: Rgb::ZERO,
                    transmittance: Rgb::ONE,
                    evaluations: 0,
                });
            }
            Support::Interval(a, b) => (a, b),
            // Dense without end: march until opaque.
            Support::Infinite => (0.0, t_end),
        };
        let mut sample = |t: f64| {
            let p = ray.at(t);
            Ok(Sample {
                t,
                // σ above f64::MAX/16 is opaque over any step; capped there, the
                // σ-weighted mean of the light stays finite.
                sigma: model.density(p).min(f64::MAX / 16.0),
                light: light(p)?,
            })
        };
        let mut acc = Accumulator {
            color: Rgb::ZERO,
            opacity: Rgb::ZERO,
            evaluations: 1,
            live: self.extinction.cmpgt(Rgb::ZERO),
        };
        let first = sample(t_in)?;
        match self.step {
            StepRule::Chapter {
                k,
                min_step,
                max_step,
            } => {
                let mut a = first;
                while a.t < t_out && !acc.opaque() {
                    let h = (1.0 / (k * a.sigma + 0.001)).clamp(min_step, max_step);
                    let t_next = if h >= t_out - a.t { t_out } else { a.t + h };
                    if !(t_next > a.t) {
                        break;
                    }
                    acc.count(min_step)?;
                    let b = sample(t_next)?;
                    acc.add(step(self.extinction, &a, &b));
                    a = b;
                }
            }
            StepRule::Adaptive {
                tolerance,
                min_step,
                max_step,
                clear_step,
            } => {
                let limits = Spacing {
                    tolerance,
                    min_step,
                    max_step,
                    clear_step: clear_step.unwrap_or(max_step),
                    shadows,
                };
                // First with w from each step's own samples; again, from scratch, with w
                // at least exposure·(the brightest light seen so far) while the first
                // pass's opacity errors, propagated through the pixel behind them, break
                // the tolerance (see `StepRule::Adaptive`).
                let mut floor = Rgb::ZERO;
                for pass in 1..=MAX_PASSES {
                    let audit =
                        self.adaptive(&mut acc, first, t_out, limits, floor, &mut sample)?;
                    let brighter = audit.brightest.cmpgt(floor).any();
                    if pass == MAX_PASSES
                        || !brighter
                        || !audit.breaks(tolerance, self.exposure, &acc)
                    {
                        break;
                    }
                    floor = floor.max(audit.brightest);
                    acc.color = Rgb::ZERO;
                    acc.opacity = Rgb::ZERO;
                }
            }
        }
        Ok(Inscatter {
            color: self.exposure * acc.color,
            transmittance: Rgb::ONE - acc.opacity,
            evaluations: acc.evaluations,
        })
    }

    /// One march of [`StepRule::Adaptive`] from sample `a` to `t_out` into `acc`, each
    /// step's opacity error weighted by w = max(1, exposure·max(`floor`, its samples'
    /// light)); returns the sums that tell whether that weight was enough.
    fn adaptive(
        &self,
        acc: &mut Accumulator,
        mut a: Sample,
        t_out: f64,
        limits: Spacing,
        floor: Rgb,
        sample: &mut impl FnMut(f64) -> Result<Sample, DepthError>,
    ) -> Result<Audit, DepthError> {
        let Spacing {
            tolerance,
            min_step,
            max_step,
            clear_step,
            shadows: (s_0, s_1),
        } = limits;
        let share = 0.5 * tolerance;
        // Right halves of rejected steps, nearest last, tried next with their end sample.
        let mut pending: ArrayVec<Sample, 64> = ArrayVec::new();
        let mut spacing = max_step;
        let mut edges = 0u32;
        let mut audit = Audit {
            colour: Rgb::ZERO,
            weighted: Rgb::ZERO,
            ratios: Rgb::ZERO,
            ratios_colour: Rgb::ZERO,
            opaque: Rgb::ZERO,
            brightest: a.light,
        };
        let exposed_floor = self.exposure * floor;
        while a.t < t_out && !acc.opaque() {
            let mut b = match pending.pop() {
                Some(b) => b,
                None => {
                    // Up to clear_step outside the shadow span, max_step within it; a
                    // step that would enter it stops at its start.
                    let mut t_b = a.t + 2.0 * spacing.min(clear_step);
                    if a.t < s_0 && t_b > s_0 {
                        t_b = s_0;
                    } else if a.t >= s_0 && a.t < s_1 {
                        t_b = t_b.min(a.t + 2.0 * spacing.min(max_step));
                    }
                    if t_b >= t_out {
                        t_b = t_out;
                    }
                    if !(t_b > a.t) {
                        break;
                    }
                    acc.count(min_step)?;
                    let b = sample(t_b)?;
                    audit.brightest = audit.brightest.max(b.light);
                    b
                }
            };
            let tried = 0.5 * (b.t - a.t);
            let mut last_ratio = f64::INFINITY;
            let mut rough = false;
            loop {
                let t_m = a.t + 0.5 * (b.t - a.t);
                if !(t_m > a.t && t_m < b.t) {
                    // Spacing below rounding: take the step as it is. (And move on: a
                    // ray of length 5e−324 went round this branch 10⁷ times, found by
                    // the `scattering` fuzz target.)
                    acc.add(step(self.extinction, &a, &b));
                    a = b;
                    break;
                }
                acc.count(min_step)?;
                let m = sample(t_m)?;
                audit.brightest = audit.brightest.max(m.light);
                let (o_c, c_c) = step(self.extinction, &a, &b);
                let (o_1, c_1) = step(self.extinction, &a, &m);
                let (o_2, c_2) = step(self.extinction, &m, &b);
                let o_f = o_1 + (Rgb::ONE - o_1) * o_2;
                let c_f = c_1 + (Rgb::ONE - o_1) * c_2;
                let visible = Rgb::ONE - acc.opacity;
                let behind = (self.exposure * a.light.max(m.light).max(b.light))
                    .max(Rgb::ONE)
                    .max(exposed_floor);
                let error =
                    visible * (self.exposure * (c_f - c_c).abs() + behind * (o_f - o_c).abs());
                let budget = share * visible * o_f;
                let ratio = (0..3)
                    .map(|c| {
                        if error[c] == 0.0 {
                            0.0
                        } else {
                            error[c] / budget[c]
                        }
                    })
                    .fold(0.0, f64::max);
                let h = t_m - a.t;
                rough |= ratio > 0.5 * last_ratio;
                let accepted = if ratio <= 1.0 || h <= min_step {
                    Some(false)
                } else if rough {
                    let allowance = share / (f64::from(edges + 1) * f64::from(edges + 2));
                    (error.cmple(budget + allowance).all()).then_some(true)
                } else {
                    None
                };
                match accepted {
                    Some(edge) => {
                        acc.add((o_f, c_f));
                        let opacity_error = visible * (o_f - o_c).abs();
                        audit.step(
                            visible * (self.exposure * (c_f - c_c).abs()),
                            behind * opacity_error,
                            opacity_error,
                            acc,
                        );
                        spacing = if edge {
                            edges += 1;
                            tried
                        } else if ratio > 0.0 {
                            h * (0.9 / ratio.sqrt()).min(2.0)
                        } else {
                            2.0 * h
                        }
                        .min(clear_step)
                        // (Not below the floor: after a step accepted at min_step with
                        // r > 1, h·0.9/√r would shrink the spacing to nothing, step after
                        // step — found by the `scattering` fuzz target, 10⁷ samples on a
                        // ray 500 min_steps long.)
                        .max(min_step);
                        a = b;
                        break;
                    }
                    None => {
                        if pending.try_push(b).is_err() {
                            // Deeper than 64 halvings (below f64's resolution of the
                            // ray): drop the oldest waypoint, it is sampled again later.
                            pending.remove(0);
                            pending.push(b);
                        }
                        b = m;
                        last_ratio = ratio;
                    }
                }
            }
        }
        Ok(audit)
    }
}

/// The light's extinction toward many samples through one model, prepared once:
/// e^(−k_c·τ_light) per channel with τ_light from the sample toward the light to infinity.
///
/// With a `bounded` (or `bounded_chapter`) method at ε, a certificate on e^(−τ) alone
/// says little about e^(−k_c·τ) for the other channels (where blue with k = 21 is opaque,
/// red's τ may be far off). So the model is scaled by the smallest non-zero ratio k_min
/// and integrated at ε′ = ε/(2·k_max/k_min), at least 10⁻⁹ (so each channel is within
/// max(ε, 2·(k_max/k_min)·10⁻⁹); ratios beyond 2.5·10⁸, where that exceeds 1/2, are an
/// error): the integrator's interval
/// [τ_lo, τ_hi] on the scaled τ_s holds e^(−τ_s) within 2ε′, and since x·e^(−xτ) ≤
/// x·e^(−τ) for x = k_c/k_min ≥ 1, every channel's transmittance is within
/// 2·(k_max/k_min)·ε′ = ε. Other methods are used as given (closed forms are exact; the
/// others promise no transmittance bound).
#[derive(Clone, Debug, PartialEq)]
pub struct LightPath {
    model: DensityModel,
    ratios: Rgb,
    method: Method,
}

impl LightPath {
    /// Prepares the light's extinction through `model` with per-channel ratios
    /// `extinction` (finite, ≥ 0) by `method`.
    ///
    /// # Errors
    /// Ratios out of range or overflowing the model once scaled; the method's parameters.
    pub fn new(model: &DensityModel, extinction: Rgb, method: &Method) -> Result<Self, DepthError> {
        method.validate()?;
        if let Some(value) = super::first_failing(extinction, super::finite_non_negative) {
            return Err(DepthError::BadParameter {
                field: "extinction",
                rule: "must be finite and ≥ 0 in every channel",
                value,
            });
        }
        let k_max = extinction.max_element();
        let k_min = super::least_positive(extinction);
        if k_max == 0.0 {
            return Ok(Self {
                model: model.clone(),
                ratios: Rgb::ZERO,
                method: *method,
            });
        }
        let spread = k_max / k_min;
        if !spread.is_finite() {
            // The per-channel ratios would be ∞ (and ∞·0 = NaN where τ = 0).
            return Err(DepthError::BadParameter {
                field: "extinction",
                rule: "must not have channels so far apart that their ratio overflows",
                value: k_max,
            });
        }
        let bounded = matches!(
            method,
            Method::Bounded { .. } | Method::BoundedChapter { .. }
        );
        if bounded && 2.0 * spread * Method::MIN_EPSILON > 0.5 {
            // Even at `bounded`'s least ε′ = 10⁻⁹ the per-channel certificate would be void.
            return Err(DepthError::BadParameter {
                field: "extinction",
                rule: "must not have channels too far apart to certify: largest over \
                       smallest non-zero ratio ≤ 2.5·10⁸",
                value: spread,
            });
        }
        let method = match *method {
            Method::Bounded { epsilon } => Method::Bounded {
                epsilon: (epsilon / (2.0 * spread)).max(Method::MIN_EPSILON),
            },
            Method::BoundedChapter { epsilon } => Method::BoundedChapter {
                epsilon: (epsilon / (2.0 * spread)).max(Method::MIN_EPSILON),
            },
            other => other,
        };
        let model = model.scaled(k_min).map_err(|_| DepthError::BadParameter {
            field: "extinction",
            rule: "must not overflow the model's density once multiplied in",
            value: k_min,
        })?;
        Ok(Self {
            model,
            ratios: extinction / k_min,
            method,
        })
    }

    /// e^(−k_c·τ_light) per channel for the light reaching `point` from the unit
    /// direction `to_light`.
    ///
    /// # Errors
    /// As [`DensityModel::optical_depth`], within
    /// [`LIGHT_RAY_EVALUATIONS`](super::LIGHT_RAY_EVALUATIONS) per call; a zero or
    /// non-finite `to_light`.
    pub fn transmittance(&self, point: DVec3, to_light: DVec3) -> Result<Rgb, DepthError> {
        Ok((-self.optical_depth(point, to_light)?).exp())
    }

    /// k_c·τ_light per channel (see [`LightPath::transmittance`]).
    ///
    /// # Errors
    /// As [`LightPath::transmittance`].
    pub fn optical_depth(&self, point: DVec3, to_light: DVec3) -> Result<Rgb, DepthError> {
        let ray = Ray::new(point, to_light).map_err(|e| match e {
            crate::ray::RayError::NonFiniteOrigin(_) => DepthError::BadParameter {
                field: "point",
                rule: "must be finite",
                value: crate::ray::length(point),
            },
            _ => DepthError::BadParameter {
                field: "to_light",
                rule: "must be a finite non-zero vector",
                value: crate::ray::length(to_light),
            },
        })?;
        if self.ratios == Rgb::ZERO {
            return Ok(Rgb::ZERO);
        }
        let tau = self
            .model
            .optical_depth_within(
                &ray,
                f64::INFINITY,
                &self.method,
                super::LIGHT_RAY_EVALUATIONS,
            )
            .map_err(|e| self.in_channel_terms(e))?
            .tau;
        // (0, not 0·∞, in a channel without extinction where τ = ∞.)
        Ok(-extinguish(self.ratios, tau))
    }

    /// An [`EpsilonNotMet`](DepthError::EpsilonNotMet) of the scaled integration (at
    /// ε′ = ε/(2·k_max/k_min)) said in the channels' terms: the ε asked for and the
    /// per-channel error reached, each 2·k_max/k_min times the scaled one's.
    fn in_channel_terms(&self, e: DepthError) -> DepthError {
        match e {
            DepthError::EpsilonNotMet { epsilon, achieved } => {
                let factor = 2.0 * self.ratios.max_element();
                DepthError::EpsilonNotMet {
                    epsilon: epsilon * factor,
                    achieved: achieved * factor,
                }
            }
            other => other,
        }
    }

    /// k_c·τ per channel along `ray` over [0, `t_end`] (`f64::INFINITY`: unbounded), with
    /// the same per-channel certificate as [`LightPath::transmittance`]: every channel's
    /// e^(−k_c·τ) within a `bounded` ε. The segment form, for a camera ray seen through
    /// a [`Haze`](super::Haze) of these ratios: `haze.blend((−depths).exp(), surface)`
    /// (τ from [`DensityModel::optical_depth`] at ε certifies e^(−τ) alone; with the
    /// haze's default ratios (3, 7.5, 60) blue's e^(−60·τ) may then be off by up to
    /// 60·ε).
    ///
    /// # Errors
    /// As [`DensityModel::optical_depth`] (its full evaluation budget).
    pub fn optical_depth_along(&self, ray: &Ray, t_end: f64) -> Result<Rgb, DepthError> {
        if self.ratios == Rgb::ZERO {
            crate::depth::method::checked(t_end, &self.method)?;
            return Ok(Rgb::ZERO);
        }
        let tau = self
            .model
            .optical_depth(ray, t_end, &self.method)
            .map_err(|e| self.in_channel_terms(e))?
            .tau;
        Ok(-extinguish(self.ratios, tau))
    }
}

/// e^(−k_c·τ_light) per channel for the light reaching `point` from direction
/// `to_light` (a unit vector toward the light) through `model`, τ_light integrated to
/// infinity by `method` (closed form where the model has one, bounded otherwise), every
/// channel within a `bounded` ε ([`LightPath`], prepared on each call: prepare one for many
/// samples).
///
/// # Errors
/// As [`LightPath::new`] and [`LightPath::transmittance`].
pub fn light_extinction(
    model: &DensityModel,
    point: DVec3,
    to_light: DVec3,
    extinction: Rgb,
    method: &Method,
) -> Result<Rgb, DepthError> {
    LightPath::new(model, extinction, method)?.transmittance(point, to_light)
}

/// φ(x) = (1 − e^(−x))/x, φ(0) = 1, without cancellation for small |x|.
fn phi(x: f64) -> f64 {
    if x == 0.0 { 1.0 } else { -libm::expm1(-x) / x }
}

/// The exact limit (steps → 0) of [`SingleScattering::march`] with exposure 1 for a
/// straight ray through exponential mist σ = A·e^(−B·z) (z the altitude along the mist's
/// `up`) over [0, `length`], lit by one light of colour 1 straight up the mist's `up`
/// (τ_light = σ/B, so I_c = e^(−k_c·σ/B)), the light cut off on alternate intervals: lit
/// on [0, `edges[0]`), dark on [`edges[0]`, `edges[1]`), lit again, … (`edges` increasing
/// in (0, `length`); empty: lit throughout). A reference for the march's step rules that
/// takes no steps.
///
/// With u = σ along the ray and z_d = up·d, σ·dt = −du/(B·z_d), so a lit interval
/// [t_a, t_b] adds, seen from t_a, ∫ I_c·k_c·σ·e^(−k_c·τ(t_a,t)) dt =
/// k_c·τ_ab·e^(−k_c·u_a/B)·φ(α_c·(u_a − u_b)), α_c = (k_c/B)·(1/z_d − 1),
/// τ_ab = (u_a − u_b)/(B·z_d), u_a − u_b = −u_a·expm1(−B·z_d·(t_b − t_a)), φ(x) =
/// (1 − e^(−x))/x (for z_d = 0: τ_ab = u_a·(t_b − t_a) and α_c·(u_a − u_b) → k_c·τ_ab);
/// intervals compose front to back through T_c = e^(−k_c·τ(0, t_a)). Errors: a few ulps
/// per interval (every difference is taken by expm1).
///
/// `evaluations` is 0.
pub fn mist_under_overhead_light(
    mist: &crate::density::ExponentialMist,
    ray: &Ray,
    length: f64,
    edges: &[f64],
    extinction: Rgb,
) -> Inscatter {
    let (a, b) = (mist.density_value(), mist.falloff());
    let (h0, z_d) = (mist.altitude(ray.origin()), mist.up().dot(ray.direction()));
    let (mut color, mut tau, mut t_a) = (Rgb::ZERO, 0.0, 0.0);
    for (i, &t_b) in edges.iter().chain([length].iter()).enumerate() {
        let u_a = a * (-b * (h0 + z_d * t_a)).exp();
        let (du, tau_ab) = if z_d == 0.0 {
            (0.0, u_a * (t_b - t_a))
        } else {
            let du = -u_a * libm::expm1(-b * z_d * (t_b - t_a));
            (du, du / (b * z_d))
        };
        if i % 2 == 0 {
            for c in 0..3 {
                let k = extinction[c];
                let alpha_du = if z_d == 0.0 {
                    k * tau_ab
                } else {
                    k / b * (1.0 / z_d - 1.0) * du
                };
                color[c] += (-k * tau).exp() * k * tau_ab * (-k * u_a / b).exp() * phi(alpha_du);
            }
        }
        tau += tau_ab;
        t_a = t_b;
    }
    Inscatter {
        color,
        transmittance: (-extinction * tau).exp(),
        evaluations: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::{ExponentialMist, Homogeneous};

    /// A horizontal view at altitude h through σ = A·e^(−B·z) with the light straight up:
    /// σ₀ = A·e^(−B·h) is constant along the view, τ_light = σ₀/B, so in closed form
    /// I_c = e^(−k_c·σ₀/B), O_c = 1 − e^(−k_c·σ₀·L) and C_c = I_c·O_c.
    #[test]
    fn matches_the_closed_form_of_a_level_view_under_an_overhead_light() {
        let (a, b, h, length) = (0.3, 0.8, 1.5, 40.0);
        let model: DensityModel = ExponentialMist::new(a, b).unwrap().into();
        let shader = SingleScattering {
            step: StepRule::Chapter {
                k: 35.0,
                min_step: 0.001,
                max_step: 0.37,
            },
            ..SingleScattering::default()
        };
        let ray = Ray::new(DVec3::new(0.0, 0.0, h), DVec3::X).unwrap();
        let k = shader.extinction;
        let light =
            |p: DVec3| light_extinction(&model, p, DVec3::Z, k, &Method::ClosedForm).unwrap();
        let got = shader.march(&model, &ray, length, light).unwrap();
        let sigma0 = a * (-b * h).exp();
        let lit = (-k * sigma0 / b).exp();
        let opacity = Rgb::ONE - (-k * sigma0 * length).exp();
        let want_color = lit * opacity;
        assert!(
            (got.color - want_color).abs().max_element() < 1e-13,
            "{} vs {want_color}",
            got.color
        );
        assert!(
            (got.transmittance - (Rgb::ONE - opacity))
                .abs()
                .max_element()
                < 1e-13
        );
        // The same through a fallible light (a `LightPath`'s, integrated by `bounded`),
        // within the light's certified ε.
        let path = LightPath::new(&model, k, &Method::Bounded { epsilon: 1e-9 }).unwrap();
        let fallible = shader
            .try_march(&model, &ray, length, |p| path.transmittance(p, DVec3::Z))
            .unwrap();
        assert!((fallible.color - want_color).abs().max_element() < 1e-8);
    }

    /// A light that fails on its third call, under both step rules: the march returns
    /// that error and asks for no light after it.
    #[test]
    fn a_failing_light_ends_the_march_with_its_error() {
        let model: DensityModel = ExponentialMist::new(0.3, 0.8).unwrap().into();
        let ray = Ray::new(DVec3::new(0.0, 0.0, 1.5), DVec3::X).unwrap();
        let everywhere = (f64::NEG_INFINITY, f64::INFINITY);
        for step in [StepRule::CHAPTER, StepRule::adaptive(1e-3)] {
            let shader = SingleScattering {
                step,
                ..SingleScattering::default()
            };
            let mut calls = 0;
            let failed = shader.try_march_shadowed_within(&model, &ray, 40.0, everywhere, |_| {
                calls += 1;
                if calls == 3 {
                    Err(DepthError::EpsilonNotMet {
                        epsilon: 1e-3,
                        achieved: 7.0,
                    })
                } else {
                    Ok(Rgb::ONE)
                }
            });
            assert!(
                matches!(failed, Err(DepthError::EpsilonNotMet { achieved, .. }) if achieved == 7.0),
                "{failed:?}"
            );
            assert_eq!(calls, 3, "{step:?}");
        }
    }

    #[test]
    fn a_fully_shadowed_column_adds_nothing_but_extinction() {
        let model: DensityModel = Homogeneous::new(0.05).unwrap().into();
        let ray = Ray::new(DVec3::ZERO, DVec3::X).unwrap();
        let shader = SingleScattering::default();
        let got = shader.march(&model, &ray, 10.0, |_| Rgb::ZERO).unwrap();
        assert_eq!(got.color, Rgb::ZERO);
        // Beer's law per channel, independent of the march's steps for constant σ.
        let want = (-shader.extinction * 0.5).exp();
        assert!((got.transmittance - want).abs().max_element() < 1e-14);
    }

    #[test]
    fn zero_density_adds_nothing() {
        let model: DensityModel = Homogeneous::new(0.0).unwrap().into();
        let ray = Ray::new(DVec3::ZERO, DVec3::X).unwrap();
        let got = SingleScattering::default()
            .march(&model, &ray, f64::INFINITY, |_| Rgb::ONE)
            .unwrap();
        assert_eq!((got.color, got.transmittance), (Rgb::ZERO, Rgb::ONE));
    }

    #[test]
    fn an_endless_dense_ray_stops_once_opaque() {
        let model: DensityModel = Homogeneous::new(1.0).unwrap().into();
        let ray = Ray::new(DVec3::ZERO, DVec3::X).unwrap();
        let got = SingleScattering::default()
            .march(&model, &ray, f64::INFINITY, |_| Rgb::ONE)
            .unwrap();
        assert!(got.transmittance.max_element() < 1e-8);
        // With I = 1 everywhere, C = O: all extinguished light is replaced by the light.
        assert!((got.color - Rgb::ONE).abs().max_element() < 1e-8);
    }

    /// The points where a ray from the origin with horizontal component `d_x` crosses
    /// x = n·`stripe` (n ≥ 1) before `length`: the edges of shadow stripes lit where
    /// ⌊x/stripe⌋ is even.
    fn stripe_edges(d_x: f64, length: f64, stripe: f64) -> Vec<f64> {
        let mut edges = Vec::new();
        if stripe.is_finite() && d_x > 0.0 {
            let mut n = 1.0;
            while n * stripe / d_x < length {
                edges.push(n * stripe / d_x);
                n += 1.0;
            }
        }
        edges
    }

    /// The rays of the closed-form tests: (altitude, (d_x, z_d), length).
    fn oblique_rays() -> [(f64, (f64, f64), f64); 4] {
        let dir = |z: f64| ((1.0 - z * z).sqrt(), z);
        [
            (1.5, dir(0.2), 30.0),
            (2.5, dir(-0.04), 40.0),
            (0.2, dir(0.7), 10.0),
            (1.5, dir(0.0), 25.0),
        ]
    }

    /// Worst of |ΔC_c| + |ΔT_c| over the channels and rays (the pixel error for surfaces
    /// ≤ 1 at exposure 1) of `rule` against [`mist_under_overhead_light`], and the samples spent.
    fn error_against_closed_form(rule: StepRule, stripe: f64) -> (f64, u64) {
        error_with_stripes_before(rule, stripe, f64::INFINITY)
    }

    /// As [`error_against_closed_form`] with the stripes only where x < `x_end` (lit
    /// beyond), the march told so by [`SingleScattering::march_shadowed_within`].
    fn error_with_stripes_before(rule: StepRule, stripe: f64, x_end: f64) -> (f64, u64) {
        let (a, b) = (0.3, 0.8);
        let model: DensityModel = ExponentialMist::new(a, b).unwrap().into();
        let shader = SingleScattering {
            step: rule,
            ..SingleScattering::default()
        };
        let k = shader.extinction;
        let (mut worst, mut samples) = (0.0f64, 0);
        for (h0, (d_x, z_d), length) in oblique_rays() {
            let ray = Ray::new(DVec3::new(0.0, 0.0, h0), DVec3::new(d_x, 0.0, z_d)).unwrap();
            let light = |p: DVec3| {
                if stripe.is_finite() && p.x < x_end && (p.x / stripe).floor() as i64 % 2 != 0 {
                    Rgb::ZERO
                } else {
                    (-k * a * (-b * p.z).exp() / b).exp()
                }
            };
            let span = (f64::NEG_INFINITY, x_end / d_x);
            let got = shader
                .march_shadowed_within(&model, &ray, length, span, light)
                .unwrap();
            let mut edges = stripe_edges(d_x, length, stripe);
            edges.retain(|&t| t * d_x < x_end);
            if edges.len() % 2 == 1 {
                // Dark from the last edge to x_end, lit again beyond it.
                edges.push(x_end / d_x);
            }
            let want = mist_under_overhead_light(
                &ExponentialMist::new(a, b).unwrap(),
                &ray,
                length,
                &edges,
                k,
            );
            let err =
                (got.color - want.color).abs() + (got.transmittance - want.transmittance).abs();
            worst = worst.max(err.max_element());
            samples += got.evaluations;
        }
        (worst, samples)
    }

    const TOLERANCES: [f64; 8] = [0.1, 1e-2, 1.0 / 512.0, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7];

    /// The adaptive rule against the closed form (no march involved) on smooth oblique,
    /// grazing and level views, tolerance swept over six decades: the error stays within
    /// the tolerance and the cost grows as it tightens.
    #[test]
    fn adaptive_steps_meet_their_tolerance_against_the_oblique_view_closed_form() {
        let mut last = 0;
        for tolerance in TOLERANCES {
            let (err, samples) =
                error_against_closed_form(StepRule::adaptive(tolerance), f64::INFINITY);
            assert!(err <= tolerance, "tolerance {tolerance:e}: error {err:e}");
            assert!(
                samples >= last,
                "tolerance {tolerance:e}: {samples} < {last} samples"
            );
            last = samples;
        }
    }

    /// As above with the light cut off in stripes across the rays (shadow edges: I jumps
    /// between 0 and its full value every 0.7 along x), against the closed form summed
    /// over the lit intervals.
    #[test]
    fn adaptive_steps_meet_their_tolerance_across_shadow_edges_against_the_closed_form() {
        for tolerance in TOLERANCES {
            let (err, _) = error_against_closed_form(StepRule::adaptive(tolerance), 0.7);
            assert!(err <= tolerance, "tolerance {tolerance:e}: error {err:e}");
        }
    }

    /// Random mists, rays and stripe widths (each at least the sample spacing, so the
    /// contract covers them): the adaptive rule's pixel error against the closed form stays
    /// within the tolerance at every one of 300 rays and 5 tolerances.
    #[test]
    fn adaptive_steps_meet_their_tolerance_on_random_rays_against_the_closed_form() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = move |lo: f64, hi: f64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            lo + (hi - lo) * ((state >> 11) as f64 / (1u64 << 53) as f64)
        };
        let mut worst = 0.0f64;
        for case in 0..300 {
            let (a, b) = (uniform(0.01, 1.0), uniform(0.1, 2.0));
            let mist = ExponentialMist::new(a, b).unwrap();
            let model: DensityModel = mist.into();
            let z_d = uniform(-0.3, 0.8);
            let d_x = (1.0 - z_d * z_d).sqrt();
            let h0 = uniform(0.0, 3.0);
            let length = uniform(1.0, 50.0);
            let max_step = uniform(0.05, 1.0);
            let stripe = uniform(1.0, 4.0) * max_step;
            let extinction = Rgb::new(uniform(0.5, 2.0), uniform(1.0, 5.0), uniform(2.0, 30.0));
            let tolerance = [0.1, 1e-2, 1e-3, 1e-4, 1e-6][case % 5];
            let shader = SingleScattering {
                extinction,
                exposure: 1.0,
                step: StepRule::Adaptive {
                    tolerance,
                    min_step: 1e-12,
                    max_step,
                    clear_step: None,
                },
            };
            let ray = Ray::new(DVec3::new(0.0, 0.0, h0), DVec3::new(d_x, 0.0, z_d)).unwrap();
            let light = |p: DVec3| {
                if (p.x / stripe).floor() as i64 % 2 != 0 {
                    Rgb::ZERO
                } else {
                    (-extinction * a * (-b * p.z).exp() / b).exp()
                }
            };
            let got = shader.march(&model, &ray, length, light).unwrap();
            let want = mist_under_overhead_light(
                &mist,
                &ray,
                length,
                &stripe_edges(d_x, length, stripe),
                extinction,
            );
            let err = ((got.color - want.color).abs()
                + (got.transmittance - want.transmittance).abs())
            .max_element();
            assert!(
                err <= tolerance,
                "case {case}: tolerance {tolerance:e}, error {err:e}"
            );
            worst = worst.max(err / tolerance);
        }
        assert!(
            worst > 1e-3,
            "the cases test something: worst error/tolerance {worst}"
        );
    }

    /// Told where shadows can be (stripes only for x < 8, at most 8 along each ray), the
    /// adaptive rule spaces its samples up to `clear_step` beyond and still meets its
    /// tolerance against the closed form, with fewer samples than at `max_step` throughout.
    #[test]
    fn adaptive_steps_told_where_shadows_end_meet_their_tolerance_with_fewer_samples() {
        for tolerance in [1e-2, 1.0 / 512.0, 1e-4, 1e-6] {
            let capped = StepRule::Adaptive {
                tolerance,
                min_step: 1e-12,
                max_step: 0.1,
                clear_step: None,
            };
            let free = StepRule::Adaptive {
                tolerance,
                min_step: 1e-12,
                max_step: 0.1,
                clear_step: Some(10.0),
            };
            let (err_capped, n_capped) = error_with_stripes_before(capped, 0.7, 8.0);
            let (err_free, n_free) = error_with_stripes_before(free, 0.7, 8.0);
            assert!(
                err_capped <= tolerance && err_free <= tolerance,
                "{err_capped:e} {err_free:e}"
            );
            assert!(
                n_free < n_capped,
                "tolerance {tolerance:e}: {n_free} vs {n_capped} samples"
            );
        }
    }

    /// The closed form itself against a brute-force march (10⁶ chapter steps per ray,
    /// whose O(h) error at the edges is ~1e−5): a check of the test's reference.
    #[test]
    fn the_striped_closed_form_agrees_with_a_very_fine_march() {
        let fine = StepRule::Chapter {
            k: 0.0,
            min_step: 4e-5,
            max_step: 4e-5,
        };
        let (err, _) = error_against_closed_form(fine, 0.7);
        assert!(err < 1e-4, "{err:e}");
        let (err, _) = error_against_closed_form(fine, f64::INFINITY);
        assert!(err < 1e-8, "{err:e}");
    }

    /// The chapter's rule on the same rays for comparison: with its defaults its error is
    /// far above 1/512 (a fact the benchmarks quantify, not a contract).
    #[test]
    fn the_chapters_rule_converges_to_the_same_closed_form() {
        let (coarse, _) = error_against_closed_form(StepRule::CHAPTER, f64::INFINITY);
        let fine = StepRule::Chapter {
            k: 35.0,
            min_step: 1e-4,
            max_step: 1e-3,
        };
        let (err, _) = error_against_closed_form(fine, f64::INFINITY);
        assert!(err < 1e-5 && err < coarse, "{err:e} vs defaults {coarse:e}");
    }

    #[test]
    fn step_rules_are_validated() {
        for bad in [
            StepRule::adaptive(0.0),
            StepRule::adaptive(0.6),
            StepRule::adaptive(f64::NAN),
            StepRule::Adaptive {
                tolerance: 1e-3,
                min_step: 0.0,
                max_step: 1.0,
                clear_step: None,
            },
            StepRule::Adaptive {
                tolerance: 1e-3,
                min_step: 2.0,
                max_step: 1.0,
                clear_step: None,
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }

    /// A per-channel integration that cannot meet its ε reports the ε the caller asked
    /// for, not the scaled ε′ = ε/(2·k_max/k_min) it ran at (1/512 was reported as
    /// 4.9·10⁻⁵ for the haze's ratios), and the error reached in the same terms.
    #[test]
    fn epsilon_not_met_is_said_in_the_callers_terms() {
        let planet: DensityModel =
            crate::density::ExponentialRadial::new(3.0, 200.0, 1.0, 1.05, DVec3::ZERO)
                .unwrap()
                .into();
        let epsilon = 1.0 / 512.0;
        let path = LightPath::new(
            &planet,
            Rgb::new(3.0, 7.5, 60.0),
            &Method::BoundedChapter { epsilon },
        )
        .unwrap();
        let failure = (0..2000)
            .find_map(|i| {
                let y = 1.0 + 0.05 * f64::from(i) / 2000.0;
                let ray = Ray::new(DVec3::new(-2.0, y, 0.0), DVec3::X).unwrap();
                path.optical_depth_along(&ray, f64::INFINITY).err()
            })
            .expect("the chapter's method fails somewhere at ε′ = ε/40");
        match failure {
            DepthError::EpsilonNotMet {
                epsilon: said,
                achieved,
            } => {
                assert!((said / epsilon - 1.0).abs() < 1e-12, "said ε = {said}");
                assert!(achieved > said, "{achieved}");
            }
            other => panic!("{other:?}"),
        }
    }

    /// A bad channel is the one reported: a NaN among good ones was reported as the good
    /// channels' least (`min_element` skips NaN), so the message said "got 1".
    #[test]
    fn the_bad_channel_is_the_one_named() {
        let model: DensityModel = crate::density::Homogeneous::new(1.0).unwrap().into();
        for (extinction, expected) in [
            (Rgb::new(f64::NAN, 1.0, 1.0), f64::NAN),
            (Rgb::new(1.0, 2.0, -3.0), -3.0),
            (Rgb::new(1.0, f64::INFINITY, 2.0), f64::INFINITY),
        ] {
            let shader = SingleScattering {
                extinction,
                ..SingleScattering::default()
            };
            let light = LightPath::new(&model, extinction, &Method::ClosedForm);
            for got in [shader.validate(), light.map(|_| ())] {
                match got {
                    Err(DepthError::BadParameter {
                        field: "extinction",
                        value,
                        ..
                    }) => assert!(
                        value == expected || (value.is_nan() && expected.is_nan()),
                        "{extinction}: got {value}"
                    ),
                    other => panic!("{extinction}: {other:?}"),
                }
            }
        }
        let light = LightPath::new(&model, Rgb::ONE, &Method::ClosedForm).unwrap();
        assert!(matches!(
            light.optical_depth(DVec3::NAN, DVec3::Z),
            Err(DepthError::BadParameter { field: "point", .. })
        ));
        assert!(matches!(
            light.optical_depth(DVec3::ZERO, DVec3::ZERO),
            Err(DepthError::BadParameter {
                field: "to_light",
                ..
            })
        ));
    }
}
