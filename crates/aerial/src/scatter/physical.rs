//! The physical sky: single scattering of sunlight by Rayleigh and Mie species, with ozone
//! absorption, in the manner of the published precomputed models (Bruneton's parameters
//! for the preset `earth`), but integrated directly along each ray.
//!
//! Radiance toward the eye along a view ray, per colour channel c,
//!
//! L_c = ∫ T_c(0, t) · Σ_lights E_c · T_c,sun(x) · (β_R,c·ρ_R(x)·P_R(μ) + β_M,c·ρ_M(x)·P_M(μ)) dt
//!
//! with x the point at distance t, μ the cosine between the view and light directions,
//! ρ the species' dimensionless density profiles (1 at the ground), β their scattering
//! coefficients, T_c(0, t) = e^(−∫₀ᵗ Σ_i κ_i,c·ρ_i) the transmittance back to the eye
//! (κ: extinction = scattering + absorption; ozone only absorbs) and T_c,sun(x) the
//! transmittance from x toward the light to space, 0 where the ground sphere blocks it.
//!
//! **Step rule.** The view ray's segment inside the top sphere (cut at the ground and at
//! `t_end`) is split into `steps` equal steps. On each step the coefficients and the
//! light are taken at its midpoint and integrated exactly as constants over the step
//! (the in-scattered term S·(1 − e^(−κ·h))/κ, then T ← T·e^(−κ·h)), so the result
//! conserves energy for any step count and converges at second order.
//! The view ray is not error-controlled (unlike the light's path, below): measured against
//! an independent integrator (`tests/physical_sky_reference.rs`, exact light path, 17
//! views), the default 64 steps err in radiance by 0.006 % (horizontal at 10 km) to
//! 0.05–0.55 % from the ground and 1.85 % 0.5° from a 30° sun; the error falls as 1/steps²
//! (÷ 15.2–16.7 from 64 to 256 steps on 13 of the views; 7.6 on a limb through the ozone,
//! not yet asymptotic at 64). Where the view ray crosses the edge of the planet's
//! shadow (twilight) the light jumps and the convergence is only first order (1·10⁻⁴ –
//! 3·10⁻⁴ at 1024 steps).
//!
//! **Light extinction.** τ toward the light of the Rayleigh and Mie species is
//! [`DensityModel::optical_depth`] with [`Method::Bounded`] at the sky's `epsilon`
//! (certified, ~2 evaluations per ray for exponential layers); that of the ozone tent is
//! a 5-point Gauss–Legendre rule on each piece between the ray's crossings of the tent's
//! three spheres (where the tent is smooth along the ray), accurate to rounding. With
//! [`Sky::with_transmittance_table`] the per-channel τ toward the light is instead
//! interpolated from a [`TransmittanceTable`] of (radius, zenith cosine), built from the
//! same integrators at ε/16 and measured to be within ε in transmittance (O(1) per sample).
//!
//! **Units.** Physical fields are in metres, m⁻¹, radians and W·m⁻²·nm⁻¹; positions
//! (`center`, rays) are in scene units, `meters_per_unit` metres each.

use super::table::below_ground;
use super::{Inscatter, Rgb, TransmittanceTable, extinguish};
use crate::Ray;
use crate::density::{Density, DensityModel, ExponentialRadial};
use crate::depth::{DepthError, Method};
use crate::ray::RayError;
use glam::DVec3;
use std::f64::consts::PI;
use std::sync::Arc;

/// Rayleigh phase function 3/(16π)·(1 + μ²), per steradian; μ = cosine of the scattering
/// angle. Integrates to 1 over the sphere, mean cosine 0.
#[inline]
pub fn rayleigh_phase(mu: f64) -> f64 {
    3.0 / (16.0 * PI) * (1.0 + mu * mu)
}

/// Cornette–Shanks phase function
/// 3/(8π)·(1 − g²)(1 + μ²)/((2 + g²)(1 + g² − 2gμ)^(3/2)), per steradian, |g| < 1.
/// Integrates to 1 over the sphere; its mean cosine is (3g/5)·(4 + g²)/(2 + g²)
/// ([`cornette_shanks_mean_cosine`]), a little above g.
#[inline]
pub fn cornette_shanks_phase(mu: f64, g: f64) -> f64 {
    let g2 = g * g;
    let denom = (2.0 + g2) * (1.0 + g2 - 2.0 * g * mu).powf(1.5);
    3.0 / (8.0 * PI) * (1.0 - g2) * (1.0 + mu * mu) / denom
}

/// The mean cosine ∫ μ·P dω of [`cornette_shanks_phase`]: (3g/5)·(4 + g²)/(2 + g²).
pub fn cornette_shanks_mean_cosine(g: f64) -> f64 {
    0.6 * g * (4.0 + g * g) / (2.0 + g * g)
}

/// The only preset so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum Preset {
    /// Earth as in Bruneton's precomputed atmospheric scattering (the defaults of every field).
    #[default]
    Earth,
}

/// A Rayleigh species (air molecules).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct Rayleigh {
    /// Scattering coefficient β per channel at the ground (density 1), m⁻¹.
    #[cfg_attr(
        feature = "serde",
        serde(deserialize_with = "crate::serde_exact::vec3")
    )]
    pub scattering: Rgb,
    /// Absorption coefficient per channel at the ground, m⁻¹.
    #[cfg_attr(
        feature = "serde",
        serde(deserialize_with = "crate::serde_exact::vec3")
    )]
    pub absorption: Rgb,
    /// Scale height H of the default exponential layer e^(−altitude/H), m.
    pub scale_height: f64,
    /// A density profile (dimensionless, scene units) instead of the exponential layer.
    pub model: Option<DensityModel>,
}

impl Default for Rayleigh {
    /// Earth: β = (5.802, 13.558, 33.1)·10⁻⁶ m⁻¹, no absorption, H = 8 km.
    fn default() -> Self {
        Self {
            scattering: Rgb::new(5.802e-6, 13.558e-6, 33.1e-6),
            absorption: Rgb::ZERO,
            scale_height: 8000.0,
            model: None,
        }
    }
}

/// A Mie species (aerosols).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct Mie {
    /// Scattering coefficient per channel at the ground (density 1), m⁻¹.
    #[cfg_attr(
        feature = "serde",
        serde(deserialize_with = "crate::serde_exact::vec3")
    )]
    pub scattering: Rgb,
    /// Absorption coefficient per channel at the ground, m⁻¹ (extinction − scattering).
    #[cfg_attr(
        feature = "serde",
        serde(deserialize_with = "crate::serde_exact::vec3")
    )]
    pub absorption: Rgb,
    /// Scale height H of the default exponential layer, m.
    pub scale_height: f64,
    /// Cornette–Shanks asymmetry g, dimensionless, in (−1, 1).
    pub g: f64,
    /// A density profile (dimensionless, scene units) instead of the exponential layer.
    pub model: Option<DensityModel>,
}

impl Default for Mie {
    /// Earth: scattering 3.996·10⁻⁶ m⁻¹, extinction 4.44·10⁻⁶ m⁻¹, H = 1.2 km, g = 0.8.
    fn default() -> Self {
        Self {
            scattering: Rgb::splat(3.996e-6),
            absorption: Rgb::splat(4.44e-6 - 3.996e-6),
            scale_height: 1200.0,
            g: 0.8,
            model: None,
        }
    }
}

/// Ozone: absorption only, density a tent in altitude (0 below `bottom`, rising linearly
/// to 1 at `peak`, falling linearly to 0 at `top`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct Ozone {
    /// Absorption coefficient per channel at the peak (density 1), m⁻¹.
    #[cfg_attr(
        feature = "serde",
        serde(deserialize_with = "crate::serde_exact::vec3")
    )]
    pub absorption: Rgb,
    /// Altitude where the tent starts, m.
    pub bottom: f64,
    /// Altitude of its peak, m.
    pub peak: f64,
    /// Altitude where it ends, m.
    pub top: f64,
}

impl Default for Ozone {
    /// Earth: (0.650, 1.881, 0.085)·10⁻⁶ m⁻¹, from 10 km to 40 km peaking at 25 km.
    fn default() -> Self {
        Self {
            absorption: Rgb::new(0.650e-6, 1.881e-6, 0.085e-6),
            bottom: 10_000.0,
            peak: 25_000.0,
            top: 40_000.0,
        }
    }
}

/// The physical sky's parameters. With the `serde` feature every field is optional
/// (defaults: the preset `earth`) and unknown fields are rejected. Reading them checks
/// only their shape; [`PhysicalSky::build`] checks the values (ranges, the ozone tent's
/// order, units) and names the field that is wrong.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct PhysicalSky {
    /// The preset the other fields default to.
    pub preset: Preset,
    /// Metres per scene unit (1: the scene is in metres).
    pub meters_per_unit: f64,
    /// Centre of the planet, scene units. A ray starting below the ground sphere sees
    /// nothing (colour 0, transmittance 0): for a scene in metres with the ground at z = 0,
    /// put the centre at [0, 0, −6 360 000].
    #[cfg_attr(
        feature = "serde",
        serde(deserialize_with = "crate::serde_exact::vec3")
    )]
    pub center: DVec3,
    /// Ground radius, m (6 360 km).
    pub ground_radius: f64,
    /// Radius of the top of the atmosphere, m (6 420 km).
    pub top_radius: f64,
    /// Air molecules.
    pub rayleigh: Rayleigh,
    /// Aerosols.
    pub mie: Mie,
    /// Ozone.
    pub ozone: Ozone,
    /// Angular radius of the sun's disc, rad (0.004675).
    pub sun_angular_radius: f64,
    /// Solar irradiance per channel at the top of the atmosphere, W·m⁻²·nm⁻¹
    /// (Bruneton's (1.474, 1.8504, 1.91198)); each light's colour·intensity scales it.
    #[cfg_attr(
        feature = "serde",
        serde(deserialize_with = "crate::serde_exact::vec3")
    )]
    pub sun_irradiance: Rgb,
    /// Factor on the sun disc's radiance, dimensionless (1: physical). The physical disc
    /// is ~10⁴ times brighter than the sky and clips to white in 8-bit output; a small
    /// factor keeps its reddened colour within range.
    pub sun_disc_scale: f64,
    /// Scale from radiance (W·m⁻²·sr⁻¹·nm⁻¹) to pixel values.
    pub exposure: f64,
    /// Steps along each view ray (see the module's step rule).
    pub steps: u32,
    /// ε of the bounded optical depths toward the light (certified |ΔT| ≤ ε).
    pub epsilon: f64,
}

impl Default for PhysicalSky {
    /// The preset `earth`, scene in metres, planet at the origin, exposure 10, 64 steps,
    /// ε = 1/512.
    fn default() -> Self {
        Self {
            preset: Preset::Earth,
            meters_per_unit: 1.0,
            center: DVec3::ZERO,
            ground_radius: 6_360_000.0,
            top_radius: 6_420_000.0,
            rayleigh: Rayleigh::default(),
            mie: Mie::default(),
            ozone: Ozone::default(),
            sun_angular_radius: 0.004675,
            sun_irradiance: Rgb::new(1.474, 1.8504, 1.91198),
            sun_disc_scale: 1.0,
            exposure: 10.0,
            steps: 64,
            epsilon: 1.0 / 512.0,
        }
    }
}

fn bad(field: &'static str, rule: &'static str, value: f64) -> DepthError {
    DepthError::BadParameter { field, rule, value }
}

/// The ray from `point` along `direction`, or an error naming the one that is wrong.
fn ray_toward(point: DVec3, direction: DVec3) -> Result<Ray, DepthError> {
    Ray::new(point, direction).map_err(|e| match e {
        RayError::NonFiniteOrigin(_) => bad("point", "must be finite", crate::ray::length(point)),
        RayError::NonFiniteDirection(_) | RayError::ZeroDirection(_) => bad(
            "direction",
            "must be a finite non-zero vector",
            crate::ray::length(direction),
        ),
    })
}

/// `v` as a unit vector (see `ray::as_unit`); `None` for a zero or non-finite `v`.
fn as_unit(v: DVec3) -> Option<DVec3> {
    crate::ray::as_unit(v).ok()
}

fn check_rgb(field: &'static str, v: Rgb) -> Result<(), DepthError> {
    match super::first_failing(v, super::finite_non_negative) {
        None => Ok(()),
        Some(value) => Err(bad(field, "must be finite and ≥ 0 in every channel", value)),
    }
}

fn check_positive(field: &'static str, v: f64) -> Result<(), DepthError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(bad(field, "must be finite and > 0", v))
    }
}

/// One scattering/absorbing species, in scene units. The profile is stored multiplied by
/// the species' smallest non-zero extinction per scene unit κ_min, so that its optical
/// depth τ_s is the least extinguished channel's and channel c's is x_c·τ_s with
/// x_c = κ_c/κ_min ≥ 1. `bounded` certifies e^(−τ_s) within ε′ by an interval
/// [τ_lo, τ_hi] around its answer; since x·e^(−xτ) ≤ x·e^(−τ) for x ≥ 1, channel c's
/// transmittance then errs by at most 2·x_c·ε′ (the answer is the interval's midpoint in
/// e^(−τ_s), not in e^(−x_c·τ_s)). Hence each species is integrated at
/// ε′ = ε/(4·spread), spread = κ_max/κ_min, and the two species together keep every
/// channel within ε. (Scaled by κ_max instead, the certificate says nothing about the
/// redder channels where blue is opaque: near the horizon their τ was off by 0.4. On the
/// dimensionless profile it would bound e^(−∫ρ), 0 for any ray of more than a few hundred
/// metres.)
#[derive(Clone, Debug, PartialEq)]
struct Species {
    /// κ_min·ρ, per scene unit.
    density: DensityModel,
    /// β/κ_min per channel.
    scattering: Rgb,
    /// κ/κ_min per channel.
    extinction: Rgb,
    /// κ_min per scene unit (1 where the species has no extinction).
    scale: f64,
    /// κ_max/κ_min ≥ 1.
    spread: f64,
}

impl Species {
    /// The integrator for this species' τ_s that keeps every channel within what
    /// `method` promises (see [`Species`]); other methods as given.
    fn method(&self, method: &Method) -> Method {
        match *method {
            Method::Bounded { epsilon } => Method::Bounded {
                epsilon: (epsilon / (4.0 * self.spread)).max(Method::MIN_EPSILON),
            },
            other => other,
        }
    }
}

fn species(
    profile: DensityModel,
    scattering: Rgb,
    extinction: Rgb,
    field: &'static str,
) -> Result<Species, DepthError> {
    let top = extinction.max_element();
    let least = super::least_positive(extinction);
    let (scale, spread) = if top > 0.0 {
        (least, top / least)
    } else {
        (1.0, 1.0)
    };
    if !spread.is_finite() {
        // κ_max/κ_min overflowed: the per-channel ratios would be ∞ (and ∞·0 = NaN).
        return Err(bad(
            field,
            "has extinction channels too far apart (largest over smallest non-zero beyond f64)",
            top,
        ));
    }
    if 4.0 * spread * Method::MIN_EPSILON > 0.5 {
        // Even at `bounded`'s least ε′ the per-channel certificate 4·spread·ε′ would be
        // void (and the light rays would run on toward the integrator's budget).
        return Err(bad(
            field.split('.').next().unwrap_or(field),
            "has extinction channels too far apart to certify: largest over smallest \
             non-zero extinction must be ≤ 1.25·10⁸",
            spread,
        ));
    }
    let density = profile
        .scaled(scale)
        .map_err(|_| bad(field, "gives a density out of range once scaled", scale))?;
    Ok(Species {
        density,
        scattering: scattering / scale,
        extinction: extinction / scale,
        scale,
        spread,
    })
}

/// A [`PhysicalSky`] made ready to render: profiles and coefficients in scene units.
#[derive(Clone, Debug, PartialEq)]
pub struct Sky {
    rayleigh: Species,
    mie: Species,
    g: f64,
    /// Ozone absorption per scene unit and the tent's radii (bottom, peak, top), scene units.
    ozone: Rgb,
    tent: [f64; 3],
    center: DVec3,
    ground: f64,
    top: f64,
    cos_sun: f64,
    solid_angle: f64,
    disc_scale: f64,
    irradiance: Rgb,
    exposure: f64,
    steps: u32,
    method: Method,
    epsilon: f64,
    /// The light's per-channel τ by (r, μ), when built.
    table: Option<Arc<TransmittanceTable>>,
}

impl PhysicalSky {
    /// Checks the parameters and converts them to scene units.
    ///
    /// # Errors
    /// [`DepthError::BadParameter`] naming the field out of range (coefficients finite and
    /// ≥ 0; lengths, `meters_per_unit` and `exposure`'s finiteness; `top_radius` >
    /// `ground_radius`; ozone `bottom` < `peak` < `top`; |g| < 1; sun radius in (0, π/2);
    /// 1 ≤ `steps` ≤ 10⁵; `epsilon` as for `bounded`).
    pub fn build(&self) -> Result<Sky, DepthError> {
        let mpu = self.meters_per_unit;
        check_positive("meters_per_unit", mpu)?;
        check_positive("ground_radius", self.ground_radius)?;
        if !(self.top_radius > self.ground_radius && self.top_radius.is_finite()) {
            return Err(bad(
                "top_radius",
                "must be finite and > ground_radius",
                self.top_radius,
            ));
        }
        if !self.center.is_finite() {
            return Err(bad("center", "must be finite", self.center.length()));
        }
        check_rgb("rayleigh.scattering", self.rayleigh.scattering)?;
        check_rgb("rayleigh.absorption", self.rayleigh.absorption)?;
        check_positive("rayleigh.scale_height", self.rayleigh.scale_height)?;
        check_rgb("mie.scattering", self.mie.scattering)?;
        check_rgb("mie.absorption", self.mie.absorption)?;
        check_positive("mie.scale_height", self.mie.scale_height)?;
        if !(self.mie.g.abs() < 1.0) {
            return Err(bad("mie.g", "must be in (−1, 1)", self.mie.g));
        }
        check_rgb("ozone.absorption", self.ozone.absorption)?;
        if !(self.ozone.absorption * mpu).is_finite() {
            return Err(bad(
                "ozone.absorption",
                "must stay finite in scene units (times meters_per_unit)",
                self.ozone.absorption.max_element(),
            ));
        }
        let o = self.ozone;
        // The bound that fails is the one named, with its own value: each finite first, so
        // that a NaN is not blamed on its neighbour.
        for (field, value) in [
            ("ozone.bottom", o.bottom),
            ("ozone.peak", o.peak),
            ("ozone.top", o.top),
        ] {
            if !value.is_finite() {
                return Err(bad(field, "must be finite", value));
            }
        }
        if !(o.bottom >= 0.0) {
            return Err(bad("ozone.bottom", "must be ≥ 0", o.bottom));
        }
        if !(o.bottom < o.peak) {
            return Err(bad("ozone.bottom", "must be below ozone.peak", o.bottom));
        }
        if !(o.peak < o.top) {
            return Err(bad("ozone.peak", "must be below ozone.top", o.peak));
        }
        let a = self.sun_angular_radius;
        if !(1e-9..PI / 2.0).contains(&a) {
            return Err(bad("sun_angular_radius", "must be in [1e-9, π/2) rad", a));
        }
        check_rgb("sun_irradiance", self.sun_irradiance)?;
        if !(self.sun_disc_scale >= 0.0 && self.sun_disc_scale.is_finite()) {
            return Err(bad(
                "sun_disc_scale",
                "must be finite and ≥ 0",
                self.sun_disc_scale,
            ));
        }
        if !(self.exposure >= 0.0 && self.exposure.is_finite()) {
            return Err(bad("exposure", "must be finite and ≥ 0", self.exposure));
        }
        if !(1..=100_000).contains(&self.steps) {
            return Err(bad(
                "steps",
                "must be in [1, 100000]",
                f64::from(self.steps),
            ));
        }
        let method = Method::Bounded {
            epsilon: self.epsilon,
        };
        method.validate()?;
        let ground = self.ground_radius / mpu;
        let top = self.top_radius / mpu;
        // Chords of the sky's spheres, and sums of their ends, must stay finite: radii
        // beyond f64::MAX/16 in scene units are refused (measured: τ is the same in metres
        // and in scene units to 1e−12 down to 1e−300 m per unit).
        const LARGEST_RADIUS: f64 = f64::MAX / 16.0;
        if !(top <= LARGEST_RADIUS && top > ground) {
            return Err(bad(
                "meters_per_unit",
                "must leave top_radius above ground_radius and below f64::MAX/16 in scene units",
                mpu,
            ));
        }
        let layer = |h: f64, model: &Option<DensityModel>, field| -> Result<_, DepthError> {
            Ok(match model {
                Some(m) => m.clone(),
                None => ExponentialRadial::new(1.0, mpu / h, ground, top, self.center)
                    .map_err(|_| bad(field, "gives no valid exponential layer", h))?
                    .into(),
            })
        };
        let tent = [
            ground + o.bottom / mpu,
            ground + o.peak / mpu,
            ground + o.top / mpu,
        ];
        if !(tent[0] < tent[1] && tent[1] < tent[2]) {
            return Err(bad(
                "ozone.peak",
                "must leave bottom < peak < top distinct in scene units",
                o.peak,
            ));
        }
        if !(tent[2] <= LARGEST_RADIUS) {
            return Err(bad(
                "meters_per_unit",
                "must leave the ozone's top below f64::MAX/16 in scene units",
                mpu,
            ));
        }
        let r = &self.rayleigh;
        let m = &self.mie;
        Ok(Sky {
            rayleigh: species(
                layer(r.scale_height, &r.model, "rayleigh.scale_height")?,
                r.scattering * mpu,
                (r.scattering + r.absorption) * mpu,
                "rayleigh.model",
            )?,
            mie: species(
                layer(m.scale_height, &m.model, "mie.scale_height")?,
                m.scattering * mpu,
                (m.scattering + m.absorption) * mpu,
                "mie.model",
            )?,
            g: m.g,
            ozone: o.absorption * mpu,
            tent,
            center: self.center,
            ground,
            top,
            cos_sun: a.cos(),
            // 2π(1 − cos α) without the cancellation that makes it 0 for α ≲ 1e−8.
            solid_angle: 4.0 * PI * (0.5 * a).sin().powi(2),
            disc_scale: self.sun_disc_scale,
            irradiance: self.sun_irradiance,
            exposure: self.exposure,
            steps: self.steps,
            method,
            epsilon: self.epsilon,
            table: None,
        })
    }
}

/// Densities (scaled per scene unit) above this are opaque over any step.
const DENSITY_CAP: f64 = f64::MAX / 16.0;

/// The 5-point Gauss–Legendre rule on [−1, 1]: (node, weight), symmetric.
#[allow(clippy::excessive_precision)]
const GL5: [(f64, f64); 3] = [
    (0.0, 0.568_888_888_888_888_888_89),
    (0.538_469_310_105_683_091_04, 0.478_628_670_499_366_468_04),
    (0.906_179_845_938_663_992_80, 0.236_926_885_056_189_087_51),
];

/// The ray's parameters where it crosses the sphere of radius `radius` about `center`,
/// (entry, exit), or None if it misses.
/// Where the squares overflow (b² − c = ∞ − ∞ far away, R² = ∞ at tiny units), from the
/// closest approach r_c instead: the half chord √(R − r_c)·√(R + r_c) about t = −b.
fn sphere_hits(ray: &Ray, center: DVec3, radius: f64) -> Option<(f64, f64)> {
    let oc = ray.origin() - center;
    let b = ray.direction().dot(oc);
    let c = oc.length_squared() - radius * radius;
    let disc = b * b - c;
    let half = if disc.is_finite() {
        if disc < 0.0 {
            return None;
        }
        disc.sqrt()
    } else {
        let rc = crate::ray::length(oc - b * ray.direction());
        if !(rc <= radius) {
            return None;
        }
        // (R + rc may overflow where R·R did: halved under the root.)
        (radius - rc).sqrt() * (0.5 * radius + 0.5 * rc).sqrt() * std::f64::consts::SQRT_2
    };
    Some((-b - half, -b + half))
}

impl Sky {
    /// The Rayleigh species' dimensionless density profile (scene units).
    pub fn rayleigh_density(&self) -> &DensityModel {
        &self.rayleigh.density
    }

    /// The dimensionless ozone density (the tent) at `point`.
    pub fn ozone_density(&self, point: DVec3) -> f64 {
        // (Scaled where |point − center|² overflows: the tent may lie near f64::MAX.)
        let r = crate::ray::length(point - self.center);
        let [lo, peak, hi] = self.tent;
        if r <= lo || r >= hi {
            0.0
        } else if r <= peak {
            (r - lo) / (peak - lo)
        } else {
            (hi - r) / (hi - peak)
        }
    }

    /// ∫ of the ozone tent along `ray` over [0, `t_end`] (scene units): Gauss–Legendre on
    /// the pieces between its crossings of the tent's spheres.
    pub fn ozone_depth(&self, ray: &Ray, t_end: f64) -> f64 {
        let Some((_, exit)) = sphere_hits(ray, self.center, self.tent[2]) else {
            return 0.0;
        };
        // (An exit beyond f64::MAX is past any representable point of the tent.)
        let end = exit.min(t_end).min(f64::MAX);
        if !(end > 0.0) {
            return 0.0;
        }
        let mut cuts = [0.0; 8];
        let mut n = 0;
        let closest = -ray.direction().dot(ray.origin() - self.center);
        let mut push = |t: f64| {
            if t > 0.0 && t < end {
                cuts[n] = t;
                n += 1;
            }
        };
        push(closest);
        for radius in self.tent {
            if let Some((a, b)) = sphere_hits(ray, self.center, radius) {
                push(a);
                push(b);
            }
        }
        let cuts = &mut cuts[..n];
        cuts.sort_by(f64::total_cmp);
        let mut total = 0.0;
        let mut from = 0.0;
        for &to in cuts.iter().chain(std::iter::once(&end)) {
            // (Not (from + to)/2: near f64::MAX in scene units the sum overflows, and the
            // rule then samples the ray at t = ∞, where 0·∞ in a direction's zero
            // component is NaN.)
            let half = (to - from) / 2.0;
            let mid = from + half;
            let mut sum = 0.0;
            for (node, weight) in GL5 {
                let f = |t: f64| self.ozone_density(ray.at(t));
                sum += if node == 0.0 {
                    weight * f(mid)
                } else {
                    weight * (f(mid - half * node) + f(mid + half * node))
                };
            }
            total += half * sum;
            from = to;
        }
        total
    }

    /// Per-channel optical depth from `point` along the unit `direction` to space, or
    /// `None` where the ground sphere blocks the way. Always integrated (the table is not
    /// used here): Rayleigh and Mie by `bounded` so that every channel's transmittance is
    /// within the sky's ε (each species scaled by its least channel's extinction and
    /// integrated at ε/(4·κ_max/κ_min)), ozone by Gauss–Legendre.
    ///
    /// # Errors
    /// As [`DensityModel::optical_depth`], within
    /// [`LIGHT_RAY_EVALUATIONS`](super::LIGHT_RAY_EVALUATIONS) per species.
    pub fn optical_depth_to_space(
        &self,
        point: DVec3,
        direction: DVec3,
    ) -> Result<Option<Rgb>, DepthError> {
        self.optical_depth_by(point, direction, &self.method)
    }

    /// As [`Sky::optical_depth_to_space`], Rayleigh and Mie integrated by `method` (a
    /// `bounded` ε is split between the species and channels so that each channel's
    /// transmittance is within it; ε/(4·κ_max/κ_min) per species, at least 10⁻⁹, so each
    /// channel is within max(ε, 4·(κ_max/κ_min)·10⁻⁹)).
    ///
    /// # Errors
    /// As [`DensityModel::optical_depth`].
    pub fn optical_depth_by(
        &self,
        point: DVec3,
        direction: DVec3,
        method: &Method,
    ) -> Result<Option<Rgb>, DepthError> {
        let ray = ray_toward(point, direction)?;
        if let Some((_, exit)) = sphere_hits(&ray, self.center, self.ground)
            && exit > 0.0
        {
            return Ok(None);
        }
        self.optical_depth_through(&ray, method).map(Some)
    }

    /// Per-channel τ along `ray` to space through the species, ignoring the ground.
    fn optical_depth_through(&self, ray: &Ray, method: &Method) -> Result<Rgb, DepthError> {
        let tau_o = self.ozone_depth(ray, f64::INFINITY);
        // (−extinguish: 0, not 0·∞, in a channel without extinction where τ = ∞.)
        Ok(self.scattering_depth(ray, method)? - extinguish(self.ozone, tau_o))
    }

    /// Per-channel τ of the Rayleigh and Mie species along `ray` to space, ignoring the
    /// ground.
    fn scattering_depth(&self, ray: &Ray, method: &Method) -> Result<Rgb, DepthError> {
        let tau_r = self
            .rayleigh
            .density
            .optical_depth_within(
                ray,
                f64::INFINITY,
                &self.rayleigh.method(method),
                super::LIGHT_RAY_EVALUATIONS,
            )?
            .tau;
        let tau_m = self
            .mie
            .density
            .optical_depth_within(
                ray,
                f64::INFINITY,
                &self.mie.method(method),
                super::LIGHT_RAY_EVALUATIONS,
            )?
            .tau;
        Ok(-(extinguish(self.rayleigh.extinction, tau_r) + extinguish(self.mie.extinction, tau_m)))
    }

    /// The same sky with the Rayleigh and Mie part of its light extinction interpolated
    /// from a [`TransmittanceTable`] over the shell from the ground to the top radius,
    /// built at the sky's ε from `bounded` at ε/16 (per channel, as
    /// [`Sky::optical_depth_to_space`]); what it
    /// stores and its error contract: see [`TransmittanceTable`]. Rays that meet the ground
    /// are blocked, as on the exact path. The ozone tent stays integrated per lookup (its
    /// Gauss–Legendre pieces, accurate to rounding): its τ has (μ − μ_t)^(3/2) kinks where
    /// the ray grazes one of the tent's three spheres, which a bilinear table resolves
    /// only at O(h^1.5), ~8 times the nodes of the smooth species at ε = 1/512.
    ///
    /// # Errors
    /// [`DepthError::NoTable`] where a species' `model` is not radial about the sky's
    /// centre with its density ending by the top radius (`exponential_radial`,
    /// `radial_profile` or sums of them); [`DepthError::BadParameter`] for an ε whose
    /// nodes could not be certified to ε/16 (below 6.4·10⁻⁸ times the largest species
    /// spread κ_max/κ_min: 3.7·10⁻⁷ for Earth); as [`TransmittanceTable::build`] (an ε
    /// below ~2·10⁻⁵ needs more than [`super::table::MAX_NODES`] nodes).
    pub fn with_transmittance_table(mut self) -> Result<Self, DepthError> {
        // The table assumes species radial about the sky's centre that end by its top.
        for species in [&self.rayleigh, &self.mie] {
            match TransmittanceTable::shell_of(&species.density) {
                Some((c, _, t)) if c == self.center && t <= self.top => {}
                _ => {
                    return Err(DepthError::NoTable {
                        model: species.density.kind(),
                    });
                }
            }
        }
        // Each species' ε′ = (ε/16)/(4·spread) must not fall below `bounded`'s least, or
        // the nodes would be looser than the table's contract asks (ε/16).
        let node_epsilon = self.epsilon / 16.0;
        for (species, field) in [(&self.rayleigh, "rayleigh"), (&self.mie, "mie")] {
            if 0.5 / 16.0 / (4.0 * species.spread) < Method::MIN_EPSILON {
                // No ε in range would do: the species' channels are what is wrong.
                return Err(bad(
                    field,
                    "has extinction channels too far apart for a transmittance table: \
                     largest over smallest ≤ 7.8·10⁶",
                    species.spread,
                ));
            }
        }
        let spread = self.rayleigh.spread.max(self.mie.spread);
        if node_epsilon / (4.0 * spread) < Method::MIN_EPSILON {
            return Err(bad(
                "epsilon",
                "must be ≥ 6.4·10⁻⁸ times the largest over smallest extinction of a species \
                 for a transmittance table: its nodes are certified to ε/16 (for a finer ε, \
                 integrate the light's path without the table)",
                self.epsilon,
            ));
        }
        let method = Method::Bounded {
            epsilon: node_epsilon,
        };
        let table =
            TransmittanceTable::build(self.center, self.ground, self.top, self.epsilon, |p, w| {
                let ray = Ray::new(p, w).expect("unit node direction");
                self.scattering_depth(&ray, &method)
            })?;
        self.table = Some(Arc::new(table));
        Ok(self)
    }

    /// The transmittance table, if [`Sky::with_transmittance_table`] built one.
    pub fn transmittance_table(&self) -> Option<&TransmittanceTable> {
        self.table.as_deref()
    }

    /// e^(−τ) per channel from `point` toward the light along `direction` (any length;
    /// normalised here), 0 where the ground blocks it: from the table when there is one,
    /// else integrated.
    ///
    /// # Errors
    /// As [`Sky::optical_depth_to_space`]; with the table, only for a `point` or
    /// `direction` that is not finite (or a zero `direction`).
    pub fn transmittance_to_space(
        &self,
        point: DVec3,
        direction: DVec3,
    ) -> Result<Rgb, DepthError> {
        if !point.is_finite() {
            return Err(bad("point", "must be finite", crate::ray::length(point)));
        }
        let Some(direction) = as_unit(direction) else {
            return Err(bad(
                "direction",
                "must be a finite non-zero vector",
                crate::ray::length(direction),
            ));
        };
        self.transmittance_to_space_unit(point, direction)
    }

    /// [`Sky::transmittance_to_space`] along a `direction` already unit, `point` finite.
    fn transmittance_to_space_unit(
        &self,
        point: DVec3,
        direction: DVec3,
    ) -> Result<Rgb, DepthError> {
        if let Some(table) = &self.table {
            let Some(tau) = table.optical_depth(point, direction) else {
                return Ok(Rgb::ZERO);
            };
            let ray = ray_toward(point, direction)?;
            return Ok((-(tau + self.ozone * self.ozone_depth(&ray, f64::INFINITY))).exp());
        }
        Ok(match self.optical_depth_to_space(point, direction)? {
            Some(tau) => (-tau).exp(),
            None => Rgb::ZERO,
        })
    }

    /// Where `ray` meets the ground sphere ahead of its origin (t > 0, scene units), if it
    /// does: where [`Sky::march`] ends a view ray. The ground is opaque and has no colour
    /// of its own here; a renderer that draws no object there should show nothing behind
    /// it (neither its background nor the sun's disc).
    pub fn ground_hit(&self, ray: &Ray) -> Option<f64> {
        sphere_hits(ray, self.center, self.ground)
            .map(|(hit, _)| hit)
            .filter(|&hit| hit > 0.0)
    }

    /// The sun's disc seen along the `view` direction for a light toward `to_light` with
    /// colour·intensity `radiance` (both directions of any length: normalised here, as
    /// [`Sky::march`]'s are): exposure·sun_disc_scale·E/Ω inside the disc (Ω = 2π(1 − cos α)
    /// its solid angle), 0 outside or for a zero or non-finite direction; not yet
    /// extinguished by the air.
    pub fn sun_disc(&self, view: DVec3, to_light: DVec3, radiance: Rgb) -> Rgb {
        let (Some(view), Some(to_light)) = (as_unit(view), as_unit(to_light)) else {
            return Rgb::ZERO;
        };
        if view.dot(to_light) >= self.cos_sun {
            self.exposure * self.disc_scale * self.irradiance * radiance / self.solid_angle
        } else {
            Rgb::ZERO
        }
    }

    /// Single scattering along `ray` over [0, `t_end`] (`f64::INFINITY`: to space or the
    /// ground). `lights(p, visit)` calls `visit(direction toward, colour·intensity)` for each
    /// light not blocked by an object at p (the direction of any length: normalised here);
    /// the ground is handled here.
    ///
    /// # Errors
    /// As [`DensityModel::optical_depth`]; [`DepthError::BadParameter`] for a `t_end` that
    /// is NaN or < 0, or (`toward`) a light direction that is zero or not finite.
    pub fn march(
        &self,
        ray: &Ray,
        t_end: f64,
        mut lights: impl FnMut(DVec3, &mut dyn FnMut(DVec3, Rgb)),
    ) -> Result<Inscatter, DepthError> {
        if !(t_end >= 0.0) {
            return Err(bad("t_end", "must be ≥ 0", t_end));
        }
        // Below the ground (beyond a hit's rounding, as the table's rule): nothing is seen.
        if below_ground(crate::ray::length(ray.origin() - self.center), self.ground) {
            return Ok(Inscatter {
                color: Rgb::ZERO,
                transmittance: Rgb::ZERO,
                evaluations: 0,
            });
        }
        let mut result = Inscatter {
            color: Rgb::ZERO,
            transmittance: Rgb::ONE,
            evaluations: 0,
        };
        let Some((enter, exit)) = sphere_hits(ray, self.center, self.top) else {
            return Ok(result);
        };
        let mut end = exit.min(t_end);
        if let Some(hit) = self.ground_hit(ray) {
            end = end.min(hit);
        }
        let start = enter.max(0.0);
        if !(end > start) {
            return Ok(result);
        }
        let h = (end - start) / f64::from(self.steps);
        let view = ray.direction();
        let mut failure = None;
        for i in 0..self.steps {
            if failure.is_some() {
                // The march fails anyway: no more steps, so no more light rays (each may
                // spend its budget).
                break;
            }
            let p = ray.at(start + (f64::from(i) + 0.5) * h);
            // Densities beyond f64::MAX/16 (over the channel ratio) are opaque over any
            // step; capped there, κ and β·ρ stay finite (∞·0 would be NaN below).
            let cap = |x: Rgb| DENSITY_CAP / x.max_element().max(1.0);
            let (rho_r, rho_m) = (
                self.rayleigh
                    .density
                    .density(p)
                    .min(cap(self.rayleigh.extinction)),
                self.mie.density.density(p).min(cap(self.mie.extinction)),
            );
            let rho_o = self.ozone_density(p);
            result.evaluations += 2;
            let kappa =
                self.rayleigh.extinction * rho_r + self.mie.extinction * rho_m + self.ozone * rho_o;
            let step_t = (-kappa * h).exp();
            // ∫₀ʰ e^(−κs) ds per channel, h where κ·h is negligible. β·that ≤ κ·that ≤ 1
            // is taken first, so that a large β cannot overflow the product.
            let weight = Rgb::new(
                span(kappa.x, h, step_t.x),
                span(kappa.y, h, step_t.y),
                span(kappa.z, h, step_t.z),
            );
            let (beta_r, beta_m) = (
                self.rayleigh.scattering * rho_r * weight,
                self.mie.scattering * rho_m * weight,
            );
            let mut source = Rgb::ZERO;
            if beta_r.max_element() > 0.0 || beta_m.max_element() > 0.0 {
                lights(p, &mut |toward, radiance| {
                    // After a failure, not the point's other lights either.
                    if failure.is_some() {
                        return;
                    }
                    // The phase functions need the cosine of a unit direction (one that is
                    // unit to rounding is taken as it is, bits unchanged; any other finite,
                    // non-zero one normalised without overflow or underflow).
                    let Some(toward) = as_unit(toward) else {
                        failure = Some(DepthError::BadParameter {
                            field: "toward",
                            rule: "must be a finite, non-zero direction",
                            value: crate::ray::length(toward),
                        });
                        return;
                    };
                    match self.transmittance_to_space_unit(p, toward) {
                        Ok(t) => {
                            let mu = view.dot(toward);
                            let phase = beta_r * rayleigh_phase(mu)
                                + beta_m * cornette_shanks_phase(mu, self.g);
                            source += self.irradiance * radiance * t * phase;
                        }
                        Err(e) => failure = Some(e),
                    }
                });
            }
            result.color += result.transmittance * source;
            result.transmittance *= step_t;
        }
        if let Some(e) = failure {
            return Err(e);
        }
        result.color *= self.exposure;
        Ok(result)
    }
}

/// ∫₀ʰ e^(−κs) ds = (1 − e^(−κh))/κ, given e^(−κh).
fn span(kappa: f64, h: f64, step_t: f64) -> f64 {
    if kappa * h > 1e-8 {
        (1.0 - step_t) / kappa
    } else {
        h * (1.0 - 0.5 * kappa * h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ f(μ) dω = 2π ∫₋₁¹ f(μ) dμ, with μ = 1 − 2u³ (dμ = 6u² du) so that the forward
    /// peak near μ = 1 is resolved, by composite Gauss–Legendre on 400 panels in u ∈ [0, 1].
    fn sphere_integral(f: impl Fn(f64) -> f64) -> f64 {
        let f = |u: f64| 6.0 * u * u * f(1.0 - 2.0 * u * u * u);
        let n = 400;
        let mut total = 0.0;
        for i in 0..n {
            let (a, b) = (i as f64 / n as f64, (i + 1) as f64 / n as f64);
            let (mid, half) = ((a + b) / 2.0, (b - a) / 2.0);
            for (node, weight) in GL5 {
                total += if node == 0.0 {
                    weight * f(mid) * half
                } else {
                    weight * (f(mid - half * node) + f(mid + half * node)) * half
                };
            }
        }
        2.0 * PI * total
    }

    #[test]
    fn phase_functions_integrate_to_one_with_the_stated_mean_cosine() {
        assert!((sphere_integral(rayleigh_phase) - 1.0).abs() < 1e-13);
        assert!(sphere_integral(|mu| mu * rayleigh_phase(mu)).abs() < 1e-15);
        for g in [-0.5, 0.0, 0.3, 0.8, 0.95] {
            let norm = sphere_integral(|mu| cornette_shanks_phase(mu, g));
            let mean = sphere_integral(|mu| mu * cornette_shanks_phase(mu, g));
            assert!((norm - 1.0).abs() < 1e-10, "g = {g}: ∫P = {norm}");
            let want = cornette_shanks_mean_cosine(g);
            assert!(
                (mean - want).abs() < 1e-10,
                "g = {g}: ⟨μ⟩ = {mean} vs {want}"
            );
        }
        // g = 0.8 gives ⟨μ⟩ = 0.8436…, not g.
        assert!((cornette_shanks_mean_cosine(0.8) - 0.843_636_363_636_363_6).abs() < 1e-15);
    }

    #[test]
    fn vertical_optical_depth_of_the_standard_atmosphere_matches_the_closed_form() {
        let params = PhysicalSky {
            epsilon: 1e-9,
            ..PhysicalSky::default()
        };
        let sky = params.build().unwrap();
        let ground = DVec3::new(0.0, 0.0, params.ground_radius);
        let span = params.top_radius - params.ground_radius;
        let up = Ray::new(ground, DVec3::Z).unwrap();
        for (species, h) in [
            (&sky.rayleigh, params.rayleigh.scale_height),
            (&sky.mie, params.mie.scale_height),
        ] {
            let got = species
                .density
                .optical_depth(&up, f64::INFINITY, &species.method(&sky.method))
                .unwrap()
                .tau;
            let want = species.scale * h * (1.0 - (-span / h).exp());
            assert!((got - want).abs() < 1e-8 * want, "H = {h}: {got} vs {want}");
        }
        // The tent: its area, (top − bottom)/2 = 15 km, to rounding.
        let got = sky.ozone_depth(&up, f64::INFINITY);
        assert!((got - 15_000.0).abs() < 1e-7, "{got}");
        // Total vertical τ: Rayleigh blue ≈ 0.265, so the sky is blue from the ground.
        let tau = sky
            .optical_depth_to_space(ground, DVec3::Z)
            .unwrap()
            .unwrap();
        assert!(tau.z > tau.y && tau.y > tau.x, "{tau}");
    }

    /// A horizontal ray from the ground: the species' τ by `bounded` against the
    /// `reference` integrator, the ozone tent's Gauss–Legendre pieces against a
    /// 10⁶-step trapezoid.
    #[test]
    fn horizontal_optical_depths_agree_with_independent_integrators() {
        let params = PhysicalSky {
            epsilon: 1e-9,
            ..PhysicalSky::default()
        };
        let sky = params.build().unwrap();
        let ray = Ray::new(DVec3::new(0.0, 0.0, params.ground_radius + 1.0), DVec3::X).unwrap();
        let reference = Method::Reference { rel_tol: 1e-10 };
        for species in [&sky.rayleigh, &sky.mie] {
            let got = species
                .density
                .optical_depth(&ray, f64::INFINITY, &species.method(&sky.method))
                .unwrap()
                .tau;
            let want = species
                .density
                .optical_depth(&ray, f64::INFINITY, &reference)
                .unwrap()
                .tau;
            // The certified promise: |ΔT| ≤ ε = 1e−9 (τ ≈ 9.4 for Rayleigh blue).
            let dt = ((-got).exp() - (-want).exp()).abs();
            assert!(
                dt <= 1e-9 && (got - want).abs() < 1e-5 * want,
                "{got} vs {want}"
            );
        }
        let got = sky.ozone_depth(&ray, f64::INFINITY);
        let (_, exit) = sphere_hits(&ray, sky.center, sky.tent[2]).unwrap();
        let n = 1_000_000;
        let h = exit / f64::from(n);
        let mut want = 0.5 * (sky.ozone_density(ray.at(0.0)) + sky.ozone_density(ray.at(exit)));
        for i in 1..n {
            want += sky.ozone_density(ray.at(f64::from(i) * h));
        }
        want *= h;
        assert!((got - want).abs() < 1e-6 * want, "{got} vs {want}");
    }

    #[test]
    fn zero_scattering_adds_nothing() {
        let params = PhysicalSky {
            rayleigh: Rayleigh {
                scattering: Rgb::ZERO,
                ..Rayleigh::default()
            },
            mie: Mie {
                scattering: Rgb::ZERO,
                ..Mie::default()
            },
            ..PhysicalSky::default()
        };
        let sky = params.build().unwrap();
        let eye = DVec3::new(0.0, 0.0, params.ground_radius + 2.0);
        let ray = Ray::new(eye, DVec3::new(0.0, 0.3, 1.0)).unwrap();
        let got = sky
            .march(&ray, f64::INFINITY, |_, visit| visit(DVec3::Y, Rgb::ONE))
            .unwrap();
        assert_eq!(got.color, Rgb::ZERO);
        // Still extinguished by the absorbers.
        assert!(got.transmittance.max_element() < 1.0);
    }

    #[test]
    fn the_sky_is_blue_overhead_and_red_toward_a_setting_sun() {
        let params = PhysicalSky::default();
        let sky = params.build().unwrap();
        let eye = DVec3::new(0.0, 0.0, params.ground_radius + 2.0);
        let sun = DVec3::new(0.0, 1.0, 0.01).normalize();
        let light = |_: DVec3, visit: &mut dyn FnMut(DVec3, Rgb)| visit(sun, Rgb::ONE);
        let zenith = sky
            .march(&Ray::new(eye, DVec3::Z).unwrap(), f64::INFINITY, light)
            .unwrap();
        assert!(zenith.color.z > zenith.color.y && zenith.color.y > zenith.color.x);
        let toward = sky
            .march(
                &Ray::new(eye, DVec3::new(0.0, 1.0, 0.02)).unwrap(),
                f64::INFINITY,
                light,
            )
            .unwrap();
        assert!(toward.color.x > toward.color.z, "{}", toward.color);
        // The sun itself, through the air, is red.
        let t = sky.transmittance_to_space(eye, sun).unwrap();
        assert!(t.x > 3.0 * t.y && t.y > t.z, "{t}");
        // Below the horizon the ground blocks it.
        let below = DVec3::new(0.0, 1.0, -0.01).normalize();
        assert_eq!(sky.transmittance_to_space(eye, below).unwrap(), Rgb::ZERO);
    }

    /// Directions of any length give what their unit vectors give: the table's lookup
    /// took `v·direction` as given (a direction 3 long read 0.657 for an exact 0.413), and
    /// the sun's disc compared a cosine with unnormalised vectors (the README's sun of
    /// length 1.001 showed a disc 2.8° wide). The unit vector's own answer is the reference.
    #[test]
    fn directions_of_any_length_are_normalised() {
        let params = PhysicalSky::default();
        let exact = params.build().unwrap();
        let table = params.build().unwrap().with_transmittance_table().unwrap();
        let eye = DVec3::new(0.0, 0.0, params.ground_radius + 50.0);
        let unit = DVec3::new(0.0, 1.0, 0.05).normalize();
        for sky in [&exact, &table] {
            let reference = sky.transmittance_to_space(eye, unit).unwrap();
            for scale in [3.0, 1e-3, 1e150] {
                let got = sky.transmittance_to_space(eye, scale * unit).unwrap();
                let relative = (got / reference - Rgb::ONE).abs().max_element();
                assert!(relative < 1e-12, "{scale}: {got} against {reference}");
            }
        }
        let sun = DVec3::new(0.0, 1.0, 0.05);
        let radiance = Rgb::ONE;
        let centre = exact.sun_disc(sun, sun, radiance);
        assert!(centre.min_element() > 0.0);
        assert_eq!(exact.sun_disc(3.0 * sun, 0.5 * sun, radiance), centre);
        // 2° off the sun (4.3 disc radii): outside, whatever the vectors' lengths.
        let off = DVec3::new(0.0, 1.0, (0.05f64.atan() + 2f64.to_radians()).tan());
        for (view, light) in [(off, sun), (off * 0.999, sun * 0.999), (off * 7.0, sun)] {
            assert_eq!(exact.sun_disc(view, light, radiance), Rgb::ZERO);
        }
        // Just inside the disc at a length far from 1.
        let inside = DVec3::new(0.0, 1.0, (0.05f64.atan() + 0.9 * 0.004675).tan());
        assert_eq!(
            exact.sun_disc(inside * 0.999, sun * 0.999, radiance),
            centre
        );
        assert_eq!(exact.sun_disc(DVec3::ZERO, sun, radiance), Rgb::ZERO);
        assert_eq!(exact.sun_disc(DVec3::NAN, sun, radiance), Rgb::ZERO);
    }

    /// A ray from below the ground sees nothing, as the `center` field's doc says (it was
    /// marched from the ground's far side, seeing sky through the planet).
    #[test]
    fn a_ray_from_below_the_ground_sees_nothing() {
        let params = PhysicalSky::default();
        let sky = params.build().unwrap();
        let light = |_: DVec3, visit: &mut dyn FnMut(DVec3, Rgb)| visit(DVec3::Z, Rgb::ONE);
        let below = Ray::new(DVec3::new(0.0, 0.0, params.ground_radius - 1.0), DVec3::Z).unwrap();
        let got = sky.march(&below, f64::INFINITY, light).unwrap();
        assert_eq!((got.color, got.transmittance), (Rgb::ZERO, Rgb::ZERO));
        // A point on the ground rounded just below it (a hit) still sees the sky.
        let on = DVec3::new(0.0, 0.0, params.ground_radius * (1.0 - 1e-12));
        let got = sky
            .march(&Ray::new(on, DVec3::Z).unwrap(), f64::INFINITY, light)
            .unwrap();
        assert!(got.color.min_element() > 0.0 && got.transmittance.min_element() > 0.0);
        // At 10⁻¹⁵⁰ m per unit the ground is 6.4·10¹⁵⁶ units out: a point 10¹⁵⁵ from the
        // centre is below it, though |p|² overflows (the test took glam's length, ∞).
        let tiny = PhysicalSky {
            meters_per_unit: 1e-150,
            ..PhysicalSky::default()
        }
        .build()
        .unwrap();
        let deep = Ray::new(DVec3::new(0.0, 0.0, 1e155), DVec3::Z).unwrap();
        let got = tiny.march(&deep, f64::INFINITY, light).unwrap();
        assert_eq!((got.color, got.transmittance), (Rgb::ZERO, Rgb::ZERO));
    }

    /// A NaN point is named as the point, not as the direction.
    #[test]
    fn a_bad_point_is_named_as_the_point() {
        let sky = PhysicalSky::default().build().unwrap();
        for call in [
            sky.transmittance_to_space(DVec3::NAN, DVec3::Z).map(|_| ()),
            sky.optical_depth_to_space(DVec3::NAN, DVec3::Z).map(|_| ()),
        ] {
            assert!(
                matches!(call, Err(DepthError::BadParameter { field: "point", .. })),
                "{call:?}"
            );
        }
        assert!(matches!(
            sky.transmittance_to_space(DVec3::ZERO, DVec3::ZERO),
            Err(DepthError::BadParameter {
                field: "direction",
                ..
            })
        ));
    }

    #[test]
    fn bad_parameters_are_named() {
        let params = PhysicalSky {
            mie: Mie {
                g: 1.0,
                ..Mie::default()
            },
            ..PhysicalSky::default()
        };
        assert!(matches!(
            params.build(),
            Err(DepthError::BadParameter { field: "mie.g", .. })
        ));
        // The ozone tent's bounds: the key that was moved past its neighbour is named.
        let ozone = |bottom, peak, top| PhysicalSky {
            ozone: Ozone {
                bottom,
                peak,
                top,
                ..Ozone::default()
            },
            ..PhysicalSky::default()
        };
        for (sky, field) in [
            (ozone(30e3, 25e3, 40e3), "ozone.bottom"),
            (ozone(10e3, 45e3, 40e3), "ozone.peak"),
            (ozone(10e3, 25e3, f64::INFINITY), "ozone.top"),
            (ozone(10e3, f64::NAN, 40e3), "ozone.peak"),
            (ozone(10e3, 25e3, f64::NAN), "ozone.top"),
            (ozone(-1.0, 25e3, 40e3), "ozone.bottom"),
        ] {
            match sky.build() {
                Err(DepthError::BadParameter { field: got, .. }) => assert_eq!(got, field),
                other => panic!("{field}: {other:?}"),
            }
        }
    }
}
