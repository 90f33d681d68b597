//! What optical depth does to colour (the chapter's third element).
//!
//! [`transmittance`] is Beer's law; [`Haze`] is the chapter's "minimal Rayleigh" model, in
//! which τ becomes an RGB vector by per-channel extinction ratios and the extinguished
//! light is replaced by a fixed atmosphere colour; [`SingleScattering`] is the chapter's
//! shadowed, ray-marched single scattering (Figure 18.6), in which the replaced light is the
//! light actually reaching each point of the ray; [`PhysicalSky`] is Rayleigh + Mie single
//! scattering of sunlight with ozone absorption, in physical units.

mod haze;
mod physical;
mod single;
pub mod table;

pub use haze::{CommonBase, Haze, HazeError};
pub use physical::{
    Mie, Ozone, PhysicalSky, Preset, Rayleigh, Sky, cornette_shanks_mean_cosine,
    cornette_shanks_phase, rayleigh_phase,
};
use single::extinguish;
pub use single::{
    Inscatter, LightPath, MAX_STEPS, SingleScattering, StepRule, light_extinction,
    mist_under_overhead_light,
};
pub use table::TransmittanceTable;

/// Density evaluations one light ray (from a point of a camera ray toward a light, or
/// a transmittance-table node) may spend in `bounded` or `reference` per species before
/// it fails with [`DepthError::EpsilonNotMet`](crate::depth::DepthError::EpsilonNotMet)
/// (or `reference` stops): 2²⁰, some tens of milliseconds (the physical sky's two species
/// may spend it each). Rays of the planetary test set spend 2–13 at ε = 1/512
/// (BENCHMARKS.md); a render asks for one light ray per step and light, so the library's
/// full 2·10⁸ per ray would let one pathological model stall it for hours.
pub const LIGHT_RAY_EVALUATIONS: u64 = 1 << 20;

/// Beer's law: T = e^(−τ) for τ ≥ 0 (T = 0 for τ = +∞).
#[inline]
pub fn transmittance(tau: f64) -> f64 {
    (-tau).exp()
}

/// The first channel of `v` that fails `ok`, to name in an error (a NaN among finite
/// channels is the one reported: `min_element` would skip it).
pub(crate) fn first_failing(v: Rgb, ok: impl Fn(f64) -> bool) -> Option<f64> {
    v.to_array().into_iter().find(|&x| !ok(x))
}

/// Finite and ≥ 0: the rule for extinction ratios and colours.
pub(crate) fn finite_non_negative(x: f64) -> bool {
    x.is_finite() && x >= 0.0
}

/// The smallest channel of `v` above 0 (+∞ if none is).
pub(crate) fn least_positive(v: Rgb) -> f64 {
    v.to_array()
        .into_iter()
        .filter(|&k| k > 0.0)
        .fold(f64::INFINITY, f64::min)
}

/// A linear-RGB colour (Rec. 709 primaries), components in the scene's radiometric units.
pub type Rgb = glam::DVec3;
