//! The atmosphere on every camera ray: a density model, the integrator that turns it into
//! an optical depth, and the scattering model that turns the depth into colour.

use crate::Rgb;
use aerial::density::{DensityModel, GaussianRadial, Homogeneous};
use aerial::depth::{ClosedForm, DepthError, DirectionLanes, Method, MistFromOrigin};
use aerial::lanes::LANES;
use aerial::scatter::{
    CommonBase, Haze, LightPath, SingleScattering, Sky, StepRule, TransmittanceTable,
};
use aerial::{DVec3, Ray};
use std::sync::Arc;

/// How the light's extinction toward each sample is computed (the scene key
/// `transmittance`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Transmittance {
    /// The table where it serves (the physical sky; single scattering on a radial model
    /// without a closed form), the exact path elsewhere.
    #[default]
    Auto,
    /// Interpolated from a [`TransmittanceTable`] (an error where none can be built).
    Table,
    /// Integrated per sample by the atmosphere's method (the physical sky: `bounded`).
    Exact,
}

/// One atmosphere of a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Atmosphere {
    /// Where the air is (fixed at construction: the culls and prepared paths follow it).
    model: DensityModel,
    /// How τ is integrated.
    method: Method,
    /// What τ does to colour (when `single` is `None`); see [`Atmosphere::with_haze`].
    haze: Haze,
    /// Shadowed single scattering instead of the haze: the air is lit by the scene's
    /// lights, extinguished on their way and cut off where objects shadow it.
    pub single: Option<SingleScattering>,
    /// The physical sky instead of both: Rayleigh + Mie single scattering of the lights
    /// with ozone absorption, the sun's disc on rays that reach space.
    pub physical: Option<Sky>,
    /// For single scattering with the table: the light's per-channel τ by (r, μ).
    light_table: Option<Arc<TransmittanceTable>>,
    /// For single scattering without it: the light's extinction by the method, every
    /// channel within a bounded ε.
    light_path: Option<Arc<PreparedPath>>,
    /// For the haze by `bounded` (and only then): the camera ray's per-channel τ, every
    /// channel's transmittance within max(ε, 2·(k_max/k_min)·10⁻⁹) (τ by the method alone
    /// certifies e^(−τ) only). Set with the haze ([`Atmosphere::with_haze`]).
    haze_path: Option<Arc<LightPath>>,
    /// For a radial Gaussian: its centre and the squared distance beyond which a ray's
    /// closest approach makes τ < [`NEGLIGIBLE_TAU`], so the ray can skip it.
    reach: Option<(DVec3, f64)>,
    /// Where the scene's objects can shadow this air, for the single-scattering march's
    /// step limits (`clear_step`). The scene reader sets it from the scene's objects and
    /// lights ([`ShadowRegion::of`]); a caller that changes them should set it again (a
    /// stale region changes only where steps may be long, never which points are lit).
    pub shadows: ShadowRegion,
    /// Σ over the scene's lights of colour·intensity, per channel: no point of the air
    /// receives more light (+∞, the default, where not known). With it, single
    /// scattering in an exponential mist stops an unbounded upward ray where the rest of
    /// it can add at most [`FAR_SKY_TAIL`] to any channel of the pixel, k_c·(exposure·
    /// I_c + S_c)·τ_rest with S the surface behind (the rest's light and the surface's
    /// dimming by it), instead of marching on to where the mist has fallen by e^(−40).
    /// The scene reader sets it from the lights; a caller that brightens them should set
    /// it again.
    pub light_bound: Rgb,
}

/// A [`LightPath`] through the atmosphere's model and by its method (both fixed at
/// construction) with the ratios it was prepared for, so that a shader set directly on
/// the public `single` since is not served a stale one (a cheap check per camera ray).
#[derive(Clone, Debug, PartialEq)]
struct PreparedPath {
    extinction: Rgb,
    path: LightPath,
}

impl PreparedPath {
    fn new(model: &DensityModel, method: &Method, extinction: Rgb) -> Result<Self, DepthError> {
        Ok(Self {
            extinction,
            path: LightPath::new(model, extinction, method)?,
        })
    }

    /// The prepared path if `cache` was made for `extinction`, else one made now in
    /// `owned`.
    fn of<'p>(
        cache: Option<&'p Self>,
        model: &DensityModel,
        method: &Method,
        extinction: Rgb,
        owned: &'p mut Option<LightPath>,
    ) -> Result<&'p LightPath, DepthError> {
        match cache {
            Some(p) if p.extinction == extinction => Ok(&p.path),
            _ => Ok(owned.insert(LightPath::new(model, extinction, method)?)),
        }
    }
}

/// Whether the haze's channels are certified one by one under `method`: `bounded`'s ε
/// holds for every channel's e^(−k_c·τ). (`bounded_chapter` keeps the chapter's
/// certificate, on e^(−τ): at the finer ε′ = ε/(2·k_max/k_min) the per-channel one needs,
/// the chapter's method fails on many rays, 1/512 against the haze's default ratios.)
fn certifies_per_channel(method: &Method) -> bool {
    matches!(method, Method::Bounded { .. })
}

/// What the far end of an unbounded single-scattering march may leave out of a pixel's
/// channel, as the march's own stop at opacity 1 − 10⁻⁹ does.
pub const FAR_SKY_TAIL: f64 = 1e-9;

/// Where objects can shadow the air: the points p whose ray toward some light,
/// p + s·toward for s ≥ 0, meets the box around every object.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum ShadowRegion {
    /// Anywhere: not known, or some object is unbounded.
    #[default]
    Anywhere,
    /// Nowhere: no objects or no lights.
    Nowhere,
    /// Inside the box [`lo`, `hi`] swept away from each light.
    Swept {
        /// The box's min corner.
        lo: DVec3,
        /// The box's max corner.
        hi: DVec3,
        /// Unit directions toward the lights.
        toward: Vec<DVec3>,
    },
}

impl ShadowRegion {
    /// The region of `objects` lit by distant lights from unit directions `toward`: the
    /// union of the objects' boxes, padded by 10⁻⁹ of its size against rounding.
    pub fn of(objects: &[Box<dyn crate::shapes::Shape>], toward: &[DVec3]) -> Self {
        if objects.is_empty() || toward.is_empty() {
            return Self::Nowhere;
        }
        let mut lo = DVec3::INFINITY;
        let mut hi = DVec3::NEG_INFINITY;
        for object in objects {
            match object.bounding_box() {
                Some((a, b)) if a.is_finite() && b.is_finite() => {
                    lo = lo.min(a);
                    hi = hi.max(b);
                }
                _ => return Self::Anywhere,
            }
        }
        let pad = DVec3::splat(1e-9 * (hi - lo).max_element().max(hi.abs().max_element()));
        Self::Swept {
            lo: lo - pad,
            hi: hi + pad,
            toward: toward.to_vec(),
        }
    }

    /// The span (t₀, t₁) of `ray` inside the region (the hull over the lights); (+∞, +∞)
    /// when it misses, (−∞, +∞) for [`ShadowRegion::Anywhere`].
    pub fn span(&self, ray: &Ray) -> (f64, f64) {
        match self {
            Self::Anywhere => (f64::NEG_INFINITY, f64::INFINITY),
            Self::Nowhere => (f64::INFINITY, f64::INFINITY),
            Self::Swept { lo, hi, toward } => toward
                .iter()
                .filter_map(|&l| swept_span(ray, *lo, *hi, l))
                .reduce(|(a, b), (c, d)| (a.min(c), b.max(d)))
                .unwrap_or((f64::INFINITY, f64::INFINITY)),
        }
    }
}

/// The t with o + t·d + s·l in the box [lo, hi] for some s ≥ 0, by eliminating s
/// (Fourier–Motzkin) from the constraints a·t + b·s ≤ c: the box's six faces and
/// −s ≤ 0. A constraint free of s bounds t directly; every pair with b > 0 (s ≤ (c − a·t)/b)
/// and b < 0 (s ≥ (c − a·t)/b) requires (a⁺/b⁺ − a⁻/b⁻)·t ≤ c⁺/b⁺ − c⁻/b⁻. The set is
/// convex, so the answer is an interval, or `None`.
fn swept_span(ray: &Ray, lo: DVec3, hi: DVec3, l: DVec3) -> Option<(f64, f64)> {
    let (o, d) = (ray.origin(), ray.direction());
    let mut rows = [(0.0, -1.0, 0.0); 7];
    for i in 0..3 {
        rows[2 * i] = (d[i], l[i], hi[i] - o[i]);
        rows[2 * i + 1] = (-d[i], -l[i], o[i] - lo[i]);
    }
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut bound = |a: f64, c: f64| {
        if a > 0.0 {
            t1 = t1.min(c / a);
        } else if a < 0.0 {
            t0 = t0.max(c / a);
        } else if c < 0.0 {
            t1 = f64::NEG_INFINITY;
        }
    };
    for &(a, b, c) in &rows {
        if b == 0.0 {
            bound(a, c);
        }
    }
    for &(ap, bp, cp) in rows.iter().filter(|r| r.1 > 0.0) {
        for &(an, bn, cn) in rows.iter().filter(|r| r.1 < 0.0) {
            bound(ap / bp - an / bn, cp / bp - cn / bn);
        }
    }
    (t0 <= t1).then_some((t0, t1))
}

/// Optical depths below this are skipped by the radial-Gaussian cull (k·τ is then far
/// below f32 resolution of any colour for every sensible extinction ratio k).
pub const NEGLIGIBLE_TAU: f64 = 1e-12;

/// The squared distance from `center` to the ray's line, |v − (d·v)·d|² with v = o − c
/// (no cancellation, unlike |v|² − (d·v)²).
#[inline]
fn closest_approach_squared(ray: &Ray, center: DVec3) -> f64 {
    let v = ray.origin() - center;
    (v - ray.direction().dot(v) * ray.direction()).length_squared()
}

/// τ of a whole line through σ = A·e^(−B·r²) passing at distance r_c from the centre is
/// A·√(π/B)·e^(−B·r_c²); the squared r_c beyond which that is below [`NEGLIGIBLE_TAU`].
fn gaussian_reach(model: &DensityModel) -> Option<(DVec3, f64)> {
    let DensityModel::GaussianRadial(g) = model else {
        return None;
    };
    let (a, b) = (g.density_value(), g.falloff());
    let total = a * (std::f64::consts::PI / b).sqrt();
    let r2 = if total > NEGLIGIBLE_TAU {
        (total / NEGLIGIBLE_TAU).ln() / b
    } else {
        0.0
    };
    r2.is_finite().then_some((g.center(), r2))
}

impl Atmosphere {
    /// An atmosphere, checked by integrating one probe ray so that a method that cannot
    /// serve the model (or is not available yet) is reported before rendering starts.
    ///
    /// # Errors
    /// The method's parameters are out of range, or it cannot serve this model; under
    /// `bounded`, the haze's ratios too far apart to certify per channel (as
    /// [`LightPath::new`]: `extinction`).
    pub fn new(model: DensityModel, method: Method, haze: Haze) -> Result<Self, DepthError> {
        method.validate()?;
        let probe = Ray::new(DVec3::ZERO, DVec3::new(0.0, 0.6, 0.8)).expect("unit probe");
        model.optical_depth(&probe, 1.0, &method)?;
        let reach = gaussian_reach(&model);
        Self {
            model,
            method,
            haze,
            single: None,
            physical: None,
            light_table: None,
            light_path: None,
            haze_path: None,
            reach,
            shadows: ShadowRegion::Anywhere,
            light_bound: Rgb::splat(f64::INFINITY),
        }
        .with_haze(haze)
    }

    /// Where the air is.
    pub fn model(&self) -> &DensityModel {
        &self.model
    }

    /// How τ is integrated.
    pub fn method(&self) -> Method {
        self.method
    }

    /// What τ does to colour (when `single` is `None`).
    pub fn haze(&self) -> Haze {
        self.haze
    }

    /// The same atmosphere with another haze (its per-channel path prepared again).
    ///
    /// # Errors
    /// As [`Atmosphere::new`] for the haze's ratios.
    pub fn with_haze(mut self, haze: Haze) -> Result<Self, DepthError> {
        self.haze_path = if certifies_per_channel(&self.method) {
            let path = LightPath::new(&self.model, haze.extinction(), &self.method)?;
            Some(Arc::new(path))
        } else {
            None
        };
        self.haze = haze;
        Ok(self)
    }

    /// The physical sky: its own species and integrators (`model` is its Rayleigh layer
    /// only for [`Atmosphere::optical_depth`]'s sake, integrated by `bounded`).
    pub fn physical(sky: Sky) -> Self {
        Self {
            model: sky.rayleigh_density().clone(),
            method: Method::Bounded {
                epsilon: 1.0 / 512.0,
            },
            haze: Haze::default(),
            single: None,
            physical: Some(sky),
            light_table: None,
            light_path: None,
            haze_path: None,
            reach: None,
            shadows: ShadowRegion::Anywhere,
            light_bound: Rgb::splat(f64::INFINITY),
        }
    }

    /// Where single scattering by `shader` along `ray` to `t_end` may stop in front of
    /// `surface`: `t_end`, except for an upward ray to infinity through an exponential
    /// mist with a finite [`Atmosphere::light_bound`] I. Stopping at t leaves out of
    /// channel c at most T_c·(exposure·I_c + S_c)·(1 − e^(−k_c·τ_rest)) ≤
    /// k_c·(exposure·I_c + S_c)·τ_rest, τ_rest = τ(t, ∞) = σ(o + t·d)/(B·z_d) (the rest's
    /// in-scattered light and the surface's dimming by it); t is where that is half of
    /// [`FAR_SKY_TAIL`] (the half covers the rounding of the logarithm):
    /// B·(h_o + z_d·t) = ln(A/(B·z_d·τ_cut)), or where the mist has fallen by e^(−40), the
    /// march's own end for such rays, if that is nearer (a very grazing ray through dense
    /// mist). 0 where the whole ray is that thin. (This bounds what is left out of the
    /// exact integral; the march's last step, cut to end there, errs within its rule.)
    fn march_end(&self, ray: &Ray, t_end: f64, shader: &SingleScattering, surface: Rgb) -> f64 {
        let DensityModel::ExponentialMist(mist) = &self.model else {
            return t_end;
        };
        let z_d = mist.up().dot(ray.direction());
        if t_end != f64::INFINITY || z_d <= 0.0 {
            return t_end;
        }
        let weight =
            (shader.extinction * (shader.exposure * self.light_bound + surface)).max_element();
        if !(weight > 0.0 && weight.is_finite()) {
            return t_end;
        }
        let tau_cut = 0.5 * FAR_SKY_TAIL / weight;
        let b = mist.falloff();
        let altitude = (mist.density_value() / (b * z_d * tau_cut)).ln() / b;
        let h_o = mist.altitude(ray.origin());
        let t = (altitude - h_o) / z_d;
        let support_end = (aerial::depth::march::MIST_TAIL_EXPONENT / b - h_o) / z_d;
        if t.is_finite() && t < support_end {
            t.max(0.0)
        } else {
            t_end
        }
    }

    /// The same atmosphere lit by shadowed single scattering (`shader`) instead of the
    /// haze; τ toward the lights is integrated by this atmosphere's method.
    ///
    /// # Errors
    /// The shader's parameters are out of range.
    pub fn with_single_scattering(mut self, shader: SingleScattering) -> Result<Self, DepthError> {
        shader.validate()?;
        self.light_path = Some(Arc::new(PreparedPath::new(
            &self.model,
            &self.method,
            shader.extinction,
        )?));
        self.single = Some(shader);
        Ok(self)
    }

    /// Single scattering's light extinction from a [`TransmittanceTable`] of this
    /// atmosphere's model and the shader's extinction ratios, at the method's ε
    /// (`bounded` or `bounded_chapter`; 1/512 for the others). Rays toward the light that
    /// meet the model's sea-level sphere (`radius`, first profile radius) are blocked,
    /// where the exact path integrates through the model's interior.
    ///
    /// # Errors
    /// No single scattering set; as [`TransmittanceTable::for_model`].
    pub fn with_light_table(mut self) -> Result<Self, DepthError> {
        let Some(shader) = &self.single else {
            return Err(DepthError::BadParameter {
                field: "transmittance",
                rule: "`table` is only used by `single_scattering` and `physical`",
                value: 0.0,
            });
        };
        let epsilon = match self.method {
            Method::Bounded { epsilon } | Method::BoundedChapter { epsilon } => epsilon,
            _ => Method::DEFAULT_EPSILON,
        };
        let table = TransmittanceTable::for_model(&self.model, shader.extinction, epsilon)?;
        self.light_table = Some(Arc::new(table));
        Ok(self)
    }

    /// Applies the scene's `transmittance` choice: builds the table where `choice` asks
    /// for it (see [`Transmittance`]).
    ///
    /// # Errors
    /// `table` where none can be built; as [`TransmittanceTable::build`].
    pub fn with_transmittance(mut self, choice: Transmittance) -> Result<Self, DepthError> {
        if choice == Transmittance::Exact {
            return Ok(self);
        }
        if let Some(sky) = &self.physical {
            match sky.clone().with_transmittance_table() {
                Ok(table) => self.physical = Some(table),
                // A species model the table cannot serve: `auto` keeps the exact path.
                Err(DepthError::NoTable { .. }) if choice == Transmittance::Auto => {}
                Err(e) => return Err(e),
            }
            return Ok(self);
        }
        let serves = self.single.is_some()
            && TransmittanceTable::supports(&self.model)
            && !self.model.has_closed_form();
        if choice == Transmittance::Auto && !serves {
            return Ok(self);
        }
        self.with_light_table()
    }

    /// The table single scattering's light extinction is read from, if any.
    pub fn light_table(&self) -> Option<&TransmittanceTable> {
        self.light_table.as_deref()
    }

    /// The fraction of a light's radiance toward the unit direction `toward` that reaches a
    /// surface at `point` (unit normal `normal`) through this atmosphere: for the physical
    /// sky its transmittance to space, e^(−τ_c) with τ the optical depth of all species
    /// from the point (lifted off the surface by 10⁻⁷ of its magnitude, so that a point on
    /// a ground sphere of the sky's radius is not taken for one below it; 0.64 m for the
    /// Earth, where the air changes over kilometres) toward the light; 1 for the haze and
    /// single-scattering models, whose chapter
    /// shaders light surfaces undimmed.
    ///
    /// # Errors
    /// As [`Sky::transmittance_to_space`].
    pub fn sunlight(&self, point: DVec3, normal: DVec3, toward: DVec3) -> Result<Rgb, DepthError> {
        match &self.physical {
            Some(sky) => {
                let eps = 1e-7 * (1.0 + point.abs().max_element());
                sky.transmittance_to_space(point + normal * eps, toward)
            }
            None => Ok(Rgb::ONE),
        }
    }

    /// The optical depth from the ray's origin to `t_end` (`f64::INFINITY`: unbounded).
    ///
    /// # Errors
    /// As [`DensityModel::optical_depth`].
    #[inline]
    pub fn optical_depth(&self, ray: &Ray, t_end: f64) -> Result<f64, DepthError> {
        Ok(self.model.optical_depth(ray, t_end, &self.method)?.tau)
    }

    /// Whether the radial-Gaussian cull skips this ray (τ < [`NEGLIGIBLE_TAU`] all along
    /// its line).
    #[inline]
    fn culls(&self, ray: &Ray) -> bool {
        self.reach
            .is_some_and(|(center, r2)| closest_approach_squared(ray, center) > r2)
    }

    /// Only the haze (neither single scattering nor the physical sky), not by `bounded`:
    /// its τ may be summed with other such atmospheres' of the same haze and composited
    /// once. (A `bounded` τ certifies e^(−τ) alone, so a `bounded` haze takes
    /// [`Atmosphere::composite`]'s per-channel path, ray by ray.)
    #[inline]
    pub(crate) fn is_plain_haze(&self) -> bool {
        self.single.is_none() && self.physical.is_none() && self.haze_path.is_none()
    }

    /// `color` seen through this atmosphere from the ray's origin to `t_end`. `lights`
    /// calls its visitor with (unit direction toward, radiance) of every light not blocked
    /// by an object from a point; single scattering and the physical sky use it, and the
    /// radiances must not exceed [`Atmosphere::light_bound`] in sum (the far-sky stop
    /// relies on it).
    ///
    /// # Errors
    /// As [`DensityModel::optical_depth`].
    #[inline]
    pub fn composite(
        &self,
        ray: &Ray,
        t_end: f64,
        color: Rgb,
        lights: &Lights<'_>,
    ) -> Result<Rgb, DepthError> {
        if self.culls(ray) {
            return Ok(color);
        }
        if let Some(sky) = &self.physical {
            let mut surface = color;
            if t_end == f64::INFINITY {
                if sky.ground_hit(ray).is_some() {
                    // A ray that meets no object but the sky's own ground: the ground is
                    // opaque, so neither the background nor the sun shows through it.
                    surface = Rgb::ZERO;
                } else {
                    lights(ray.origin(), &mut |toward, radiance| {
                        surface += sky.sun_disc(ray.direction(), toward, radiance);
                    });
                }
            }
            let inscatter = sky.march(ray, t_end, |p, visit| lights(p, visit))?;
            return Ok(inscatter.composite(surface));
        }
        let Some(shader) = &self.single else {
            return Ok(match &self.haze_path {
                Some(path) => self
                    .haze
                    .blend((-path.optical_depth_along(ray, t_end)?).exp(), color),
                None => self.haze.composite(color, self.optical_depth(ray, t_end)?),
            });
        };
        let t_end = self.march_end(ray, t_end, shader, color);
        if t_end == 0.0 {
            // (What the march gives for no air: T = 1, nothing in-scattered.)
            return Ok(color);
        }
        let shadows = match shader.step {
            StepRule::Adaptive {
                clear_step: Some(_),
                ..
            } => self.shadows.span(ray),
            _ => (f64::NEG_INFINITY, f64::INFINITY),
        };
        if let Some(table) = &self.light_table {
            let inscatter =
                shader.march_shadowed_within(&self.model, ray, t_end, shadows, |p| {
                    let mut light = Rgb::ZERO;
                    lights(p, &mut |toward, radiance| {
                        light += radiance * table.transmittance(p, toward);
                    });
                    light
                })?;
            return Ok(inscatter.composite(color));
        }
        // Prepared by `with_single_scattering`; made here if `single` was set directly.
        let mut owned = None;
        let path = PreparedPath::of(
            self.light_path.as_deref(),
            &self.model,
            &self.method,
            shader.extinction,
            &mut owned,
        )?;
        // The march stops at the first light ray that fails (each may spend its budget).
        let inscatter =
            shader.try_march_shadowed_within(&self.model, ray, t_end, shadows, |p| {
                let (mut light, mut failure) = (Rgb::ZERO, Ok(()));
                lights(p, &mut |toward, radiance| {
                    if failure.is_ok() {
                        match path.transmittance(p, toward) {
                            Ok(t) => light += radiance * t,
                            Err(e) => failure = Err(e),
                        }
                    }
                });
                failure.map(|()| light)
            })?;
        Ok(inscatter.composite(color))
    }
}

/// The scene's lights as seen from a point: calls the visitor with (unit direction toward
/// the light, radiance) for each light that no object blocks.
pub type Lights<'a> = dyn Fn(DVec3, &mut dyn FnMut(DVec3, Rgb)) + 'a;

/// `color` seen through several atmospheres: each is applied in turn, the first listed
/// nearest the surface, C ← haze_i.composite(C, τ_i). The transmitted surface term is
/// exact whatever the order (the product of the e^(−k·τ_i)); only the mixing of the
/// atmospheres' colours depends on it. For many rays, build a [`Composition`] once.
///
/// # Errors
/// As [`DensityModel::optical_depth`].
pub fn composite_all(
    atmospheres: &[Atmosphere],
    ray: &Ray,
    t_end: f64,
    color: Rgb,
    lights: &Lights<'_>,
) -> Result<Rgb, DepthError> {
    Composition::new(atmospheres, ray.origin()).composite(ray, t_end, color, lights)
}

/// A scene's atmospheres prepared for compositing many rays: their cull spheres in one
/// contiguous array, and which of them are plain hazes of the same colour and extinction.
///
/// Two exact economies over applying the atmospheres one by one:
/// - an atmosphere the ray's line misses (the radial-Gaussian cull) is the identity and
///   is skipped; for rays from the origin within a cone of directions (a tile of the
///   film), [`Composition::within_cone`] leaves out once for all of them those whose cull
///   holds for every direction of the cone;
/// - a run of plain hazes with the same colour h and extinction k, once the skipped ones
///   are left out, is applied as one haze of the summed depth, the same composition:
///   T₁·(T₂·C + (1 − T₂)·h) + (1 − T₁)·h = T₁T₂·C + (1 − T₁T₂)·h with
///   T₁T₂ = e^(−k·(τ₁ + τ₂)). One three-channel exponential per run instead of one per
///   atmosphere (the `mandala`'s 25 atmospheres are one run).
///
/// And one economy within rounding: where the extinction ratios are whole multiples of
/// one base (the chapter's (3, 7.5, 60) = 1.5·(2, 5, 40)), the three channels'
/// exponentials are powers of one ([`CommonBase`]: relative error ≤ (3n + 2kτ + 2)·2⁻⁵³,
/// ~10⁻¹⁴, where the three `exp`s have (kτ + 2)·2⁻⁵³; the film is `f32`).
#[derive(Clone, Debug)]
pub struct Composition<'a> {
    atmospheres: &'a [Atmosphere],
    /// Per atmosphere: centre and squared reach of its cull, r² = +∞ where it has none.
    cull: Vec<[f64; 4]>,
    /// The origin shared by most rays (the camera's), and per atmosphere v = origin − c
    /// with w = |v|²·(1 − 16u) − r² (u = 2⁻⁵³): a ray from there is culled iff (d·v)² < w.
    origin: DVec3,
    from_origin: Vec<[f64; 4]>,
    /// Per atmosphere: its cone cull for [`Composition::within_cone`], or `None` where a
    /// cone never leaves it out.
    cone_cull: Vec<Option<ConeCull>>,
    /// Per atmosphere: the index of the first atmosphere with an equal plain haze, or
    /// [`NOT_PLAIN`] when it also scatters light.
    haze_class: Vec<usize>,
    /// Per atmosphere: its τ by a closed form that cannot fail, where it has one (an
    /// exponential mist prepared for rays from `origin`: one `expm1` per ray instead of an
    /// `exp` and an `expm1`).
    depth: Vec<Option<ClosedDepth>>,
    /// Per atmosphere: its haze's channels as powers of one exponential, where they are.
    common_base: Vec<Option<CommonBase>>,
    /// Every atmosphere's index, in order: the candidates of a ray from anywhere.
    all: Vec<u32>,
}

/// A [`Composition`] for the rays from its origin within a cone of directions: only the
/// atmospheres whose cull fails for some direction of the cone are tried
/// ([`Composition::within_cone`]).
#[derive(Clone, Debug)]
pub struct ConeComposition<'c, 'a> {
    air: &'c Composition<'a>,
    candidates: Vec<u32>,
}

/// Angular margin of [`Composition::within_cone`], in radians: it exceeds by far the
/// rounding of the angles it compares (~10⁻¹⁵) and of the camera's ray directions, so an
/// atmosphere is left out only where the per-ray cull would skip it on every ray of the
/// cone (cos θ − cos(θ + δ) ≥ δ²/2 = 5·10⁻¹³, far above the per-ray test's rounding).
pub const CONE_MARGIN: f64 = 1e-6;

/// An atmosphere's part of [`Composition::within_cone`], taken once: v = origin − c, |v|,
/// and the limit λ = θ + [`CONE_MARGIN`] (θ = acos(√w/|v|), the cull's own half-angle) with
/// its cosine and sine, so that a tile costs a dot product and four products per
/// atmosphere instead of two `atan2`s and three square roots.
#[derive(Clone, Copy, Debug)]
struct ConeCull {
    offset: DVec3,
    length: f64,
    limit: f64,
    cos_limit: f64,
    sin_limit: f64,
}

impl ConeCull {
    /// From v and w = |v|²·(1 − 16u) − r² of the per-ray test; `None` where the cone would
    /// keep the atmosphere whatever its axis: no cull (w ≤ 0 or NaN), |v|² beyond f64
    /// (w = +∞, a centre ~10¹⁵⁴ away: the angles would not be sound), or λ ≥ π/2.
    fn new(offset: DVec3, w: f64) -> Option<Self> {
        if !(w > 0.0 && w.is_finite()) {
            return None;
        }
        let theta = (offset.length_squared() - w)
            .max(0.0)
            .sqrt()
            .atan2(w.sqrt());
        let limit = theta + CONE_MARGIN;
        let (sin_limit, cos_limit) = limit.sin_cos();
        (limit < std::f64::consts::FRAC_PI_2).then_some(Self {
            offset,
            length: offset.length(),
            limit,
            cos_limit,
            sin_limit,
        })
    }

    /// Whether every line within `half_angle` (< π/2, with sine and cosine `sin_h`,
    /// `cos_h`) of the unit `axis` is more than λ from v's: with Θ = h + λ < π/2,
    /// |axis·v| < cos Θ·|v|, cos Θ = cos h·cos λ − sin h·sin λ. The computed sides are
    /// within ~13u·|v| of the exact ones, and λ within a few ulp of θ + δ; the margin δ
    /// opens a gap of cos(h + θ) − cos(h + θ + δ) ≥ δ²/2 = 5·10⁻¹³ between them, so this
    /// holds only where the exact angle ψ between the lines exceeds h + θ + δ − 10⁻¹⁴. That
    /// leaves the per-ray test (d·v)² < w, whose own rounding is ~10⁻¹⁵ in cosine, a gap of
    /// ≥ 4.9·10⁻¹³ in cosine: every ray of the cone is culled by it. NaN (a non-finite
    /// axis) is not clear.
    #[inline]
    fn clear_of(&self, axis: DVec3, half_angle: f64, sin_h: f64, cos_h: f64) -> bool {
        if half_angle + self.limit >= std::f64::consts::FRAC_PI_2 {
            return false;
        }
        let cos_sum = cos_h * self.cos_limit - sin_h * self.sin_limit;
        axis.dot(self.offset).abs() < cos_sum * self.length
    }
}

/// The angle between `a` and `b` in [0, π], as atan2(|a × b|, a·b) (no loss near 0 and
/// π, where acos of the cosine loses half the digits).
fn angle_between(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

/// The circular cone around unit `directions`: axis their normalised sum, half-angle the
/// largest angle from it to one of them. Below π/2 it is convex, so it holds every positive
/// combination of them too (a tile's rays, from its corners': [`Composition::within_cone`]).
pub fn cone_around(directions: &[DVec3]) -> (DVec3, f64) {
    let axis = directions.iter().sum::<DVec3>().normalize_or_zero();
    let half_angle = directions
        .iter()
        .map(|&d| angle_between(axis, d))
        .fold(0.0, f64::max);
    (axis, half_angle)
}

/// A closed-form τ that cannot fail.
#[derive(Clone, Copy, Debug)]
enum ClosedDepth {
    Mist(MistFromOrigin),
    Gaussian(GaussianRadial),
    Homogeneous(Homogeneous),
}

impl ClosedDepth {
    fn of(a: &Atmosphere, origin: DVec3) -> Option<Self> {
        if a.method != Method::ClosedForm {
            return None;
        }
        match &a.model {
            DensityModel::ExponentialMist(m) => Some(Self::Mist(m.from_origin(origin))),
            DensityModel::GaussianRadial(g) => Some(Self::Gaussian(*g)),
            DensityModel::Homogeneous(h) => Some(Self::Homogeneous(*h)),
            _ => None,
        }
    }

    /// τ over [0, `t_end`], `t_end` ≥ 0.
    #[inline]
    fn optical_depth(&self, ray: &Ray, t_end: f64) -> f64 {
        match self {
            Self::Mist(m) => m.optical_depth(ray, t_end),
            Self::Gaussian(g) => g.optical_depth(ray, t_end),
            Self::Homogeneous(h) => h.optical_depth(ray, t_end),
        }
    }

    /// [`ClosedDepth::optical_depth`] for the `active` ones of [`LANES`] rays from `origin`
    /// (the prepared one, for a mist) along the unit `directions` at once by the model's
    /// form in lanes ([`MistFromOrigin::optical_depth_lanes`],
    /// [`GaussianRadial::optical_depth_lanes`], [`Homogeneous::optical_depth_lanes`]):
    /// the depths of the lanes it takes, 0 in the others, and the active lanes it leaves
    /// to the scalar form (the mist leaves all of them when one is outside its domain, the
    /// Gaussian each lane that neither of its forms in lanes takes). Only culled models
    /// (the radial Gaussian) have inactive lanes.
    #[inline(always)]
    fn optical_depth_lanes(
        &self,
        origin: DVec3,
        directions: &DirectionLanes,
        t_end: &[f64; LANES],
        active: &[bool; LANES],
    ) -> ([f64; LANES], [bool; LANES]) {
        match self {
            Self::Mist(m) => {
                debug_assert!(active.iter().all(|&a| a), "a mist has no cull");
                match m.optical_depth_lanes(directions, t_end) {
                    Some(tau) => (tau, [false; LANES]),
                    None => ([0.0; LANES], *active),
                }
            }
            Self::Gaussian(g) => g.optical_depth_lanes(origin, directions, t_end, active),
            Self::Homogeneous(h) => {
                debug_assert!(active.iter().all(|&a| a), "a fog has no cull");
                (h.optical_depth_lanes(t_end), [false; LANES])
            }
        }
    }
}

const NOT_PLAIN: usize = usize::MAX;

/// Whether a ray from the origin along the unit direction (`dx`, `dy`, `dz`) is kept by
/// the origin cull `[vx, vy, vz, w]` of an atmosphere ([`origin_cull`]): (d·v)² ≥ w. One
/// expression for the ray-by-ray path and the lanes, so the same bits.
#[inline(always)]
fn seen_from_origin(&[vx, vy, vz, w]: &[f64; 4], dx: f64, dy: f64, dz: f64) -> bool {
    let dv = dx * vx + dy * vy + dz * vz;
    dv * dv >= w
}

/// w = |v|²·(1 − 16u) − r² (u = 2⁻⁵³) of [`Composition::new`]'s cull from the origin, v
/// = origin − c and r² the squared reach: a ray from the origin is culled iff
/// (d·v)² < w (see there for the margin).
fn origin_cull(v: DVec3, r2: f64) -> f64 {
    v.length_squared() * (1.0 - 16.0 * f64::EPSILON / 2.0) - r2
}

impl<'a> Composition<'a> {
    /// Prepares `atmospheres` (in the order [`composite_all`] applies them) for rays from
    /// anywhere, the quickest from `origin`.
    ///
    /// From `origin` the cull asks whether |v|² − (d·v)², the squared distance of closest
    /// approach, exceeds r². Computed so, it may be off by a few ulp of |v|² (rounding of
    /// |v|², of d·v and of |d| = 1); the margin 16u·|v|² exceeds that bound, so a ray is
    /// culled only when its exact closest approach is beyond the reach.
    pub fn new(atmospheres: &'a [Atmosphere], origin: DVec3) -> Self {
        let cull: Vec<[f64; 4]> = atmospheres
            .iter()
            .map(|a| match a.reach {
                Some((c, r2)) => [c.x, c.y, c.z, r2],
                None => [0.0, 0.0, 0.0, f64::INFINITY],
            })
            .collect();
        let from_origin: Vec<[f64; 4]> = cull
            .iter()
            .map(|&[cx, cy, cz, r2]| {
                let v = origin - DVec3::new(cx, cy, cz);
                let w = origin_cull(v, r2);
                // NaN (r² = +∞ with |v|² = +∞) or −∞: never culled.
                [v.x, v.y, v.z, if w > 0.0 { w } else { f64::NEG_INFINITY }]
            })
            .collect();
        let cone_cull = from_origin
            .iter()
            .map(|&[vx, vy, vz, w]| ConeCull::new(DVec3::new(vx, vy, vz), w))
            .collect();
        let haze_class = atmospheres
            .iter()
            .map(|a| {
                if a.is_plain_haze() {
                    atmospheres
                        .iter()
                        .position(|b| b.is_plain_haze() && b.haze == a.haze)
                        .unwrap_or(NOT_PLAIN)
                } else {
                    NOT_PLAIN
                }
            })
            .collect();
        let depth = atmospheres
            .iter()
            .map(|a| ClosedDepth::of(a, origin))
            .collect();
        let common_base = atmospheres.iter().map(|a| a.haze.common_base()).collect();
        Self {
            atmospheres,
            cull,
            origin,
            from_origin,
            cone_cull,
            haze_class,
            depth,
            common_base,
            all: (0..atmospheres.len() as u32).collect(),
        }
    }

    /// The composition for rays from the origin whose unit directions lie within
    /// `half_angle` (radians) of the unit vector `axis`: atmosphere i is left out when the
    /// angle between the lines of `axis` and of v_i = origin − c_i exceeds the cone's
    /// half-angle plus the cull's own, θ_i = acos(√w_i/|v_i|) (a ray from the origin is
    /// culled iff (d·v_i)² < w_i, i.e. its line is more than θ_i from v_i's), plus
    /// [`CONE_MARGIN`], compared as cosines with the cull's angle taken once
    /// (`ConeCull::clear_of`). A half-angle of π/2 or more leaves everything in.
    pub fn within_cone(&self, axis: DVec3, half_angle: f64) -> ConeComposition<'_, 'a> {
        // A wide or NaN cone, or an axis without a direction, keeps everything; the test
        // below wants a unit axis.
        let Some(axis) = axis.try_normalize() else {
            return self.everywhere();
        };
        if half_angle.is_nan() || half_angle >= std::f64::consts::FRAC_PI_2 {
            return self.everywhere();
        }
        let (sin_h, cos_h) = half_angle.sin_cos();
        let candidates = self
            .all
            .iter()
            .copied()
            .filter(|&i| {
                self.cone_cull[i as usize]
                    .is_none_or(|cull| !cull.clear_of(axis, half_angle, sin_h, cos_h))
            })
            .collect();
        ConeComposition {
            air: self,
            candidates,
        }
    }

    /// Whether atmosphere i can act on the ray's line (its cull fails); `from_origin`:
    /// the ray starts at the prepared origin.
    #[inline]
    fn sees(&self, ray: &Ray, from_origin: bool, i: usize) -> bool {
        if from_origin {
            let d = ray.direction();
            seen_from_origin(&self.from_origin[i], d.x, d.y, d.z)
        } else {
            let [cx, cy, cz, r2] = self.cull[i];
            closest_approach_squared(ray, DVec3::new(cx, cy, cz)) <= r2
        }
    }

    /// `color` seen through all the atmospheres, as [`composite_all`].
    ///
    /// # Errors
    /// As [`DensityModel::optical_depth`].
    pub fn composite(
        &self,
        ray: &Ray,
        t_end: f64,
        color: Rgb,
        lights: &Lights<'_>,
    ) -> Result<Rgb, DepthError> {
        self.composite_among(&self.all, ray, t_end, color, lights)
    }

    /// [`Composition::composite`] trying only the atmospheres `candidates` (increasing
    /// indices; the others must be culled for this ray).
    fn composite_among(
        &self,
        candidates: &[u32],
        ray: &Ray,
        t_end: f64,
        mut color: Rgb,
        lights: &Lights<'_>,
    ) -> Result<Rgb, DepthError> {
        // The run of equal plain hazes being summed: its class and depth so far.
        let mut run: Option<(usize, f64)> = None;
        let flush = |run: Option<(usize, f64)>, color: Rgb| match run {
            Some((class, tau)) if tau > 0.0 => {
                let haze = &self.atmospheres[class].haze;
                match &self.common_base[class] {
                    Some(powers) => haze.blend(powers.transmittance(tau), color),
                    None => haze.composite(color, tau),
                }
            }
            _ => color,
        };
        let from_origin = ray.origin() == self.origin;
        for i in candidates.iter().map(|&i| i as usize) {
            if !self.sees(ray, from_origin, i) {
                continue;
            }
            let (a, class) = (&self.atmospheres[i], self.haze_class[i]);
            if class == NOT_PLAIN {
                color = flush(run.take(), color);
                color = a.composite(ray, t_end, color, lights)?;
                continue;
            }
            let tau = match &self.depth[i] {
                // (A negative or NaN t_end is left to the model's error.)
                Some(depth) if t_end >= 0.0 => depth.optical_depth(ray, t_end),
                _ => a.optical_depth(ray, t_end)?,
            };
            match &mut run {
                Some((current, sum)) if *current == class => *sum += tau,
                _ => {
                    color = flush(run.take(), color);
                    run = Some((class, tau));
                }
            }
        }
        Ok(flush(run, color))
    }

    /// Every atmosphere a candidate: the composition for rays from anywhere.
    pub fn everywhere(&self) -> ConeComposition<'_, 'a> {
        ConeComposition {
            air: self,
            candidates: self.all.clone(),
        }
    }
}

/// A tile's atmospheres when every candidate is a plain haze with a closed form (an
/// exponential mist, a radial Gaussian, a homogeneous fog: all the chapter's figures):
/// composited for [`LANES`] camera rays at once: one run of hazes (every candidate with
/// the same haze) by the depths' forms in lanes, Beer's law and the blend together
/// ([`RayLanes`]: no call per ray), the lanes an atmosphere's form leaves ray by ray
/// (that atmosphere only); several runs, or rays from elsewhere than the origin, by the
/// depths ray by ray (each with its cull, as [`Composition::composite`]) and Beer's law
/// in lanes ([`CommonBase::transmittance_lanes`] or [`Haze::transmittance_lanes`]). The
/// runs of equal hazes are the candidates' (an atmosphere culled on one ray adds τ = 0 to its
/// run, where the ray-by-ray path leaves it out and may merge its neighbours' runs: the
/// same composition by the merge identity), so each result is that of the ray alone to
/// within rounding: a few ulp in τ, ~7n ulp in a transmittance taken as an n-th power
/// (n ≤ 64).
#[derive(Clone, Debug)]
pub struct HazeLanes<'c> {
    air: &'c Composition<'c>,
    /// The runs of equal hazes, in order.
    runs: Vec<HazeRun>,
    /// Whether the runs hold every atmosphere (none left out by a cone, which holds only
    /// for rays from the origin).
    all: bool,
}

/// A run of [`HazeLanes`]: consecutive candidates with equal plain hazes.
#[derive(Clone, Debug)]
struct HazeRun {
    /// The [`Composition`]'s haze class of the run.
    class: usize,
    haze: Haze,
    /// The haze's channels as powers of one exponential, where they are.
    common_base: Option<CommonBase>,
    /// The atmospheres (index, closed form) whose depths the run sums.
    members: Vec<(usize, ClosedDepth)>,
}

/// [`LANES`] camera rays waiting for their air ([`HazeLanes::composite`]): each ray, its
/// unit direction and its colour also as lanes (one array per component, indexed by lane,
/// so that the lanes' arithmetic transposes nothing), where it ends, and whether it
/// starts at the origin of the ray [`RayLanes::new`] was given (compared as each lane is
/// set, where the ray is at hand: compared per batch, reading the rays back, it cost
/// `mandala` ~1 % of its frame).
#[derive(Clone, Debug)]
pub struct RayLanes {
    rays: [Ray; LANES],
    directions: DirectionLanes,
    t_end: [f64; LANES],
    color: [[f64; LANES]; 3],
    /// The origin of the ray [`RayLanes::new`] was given.
    origin: DVec3,
    /// Whether each lane's ray starts at `origin`.
    from_origin: [bool; LANES],
}

impl RayLanes {
    /// Every lane `ray`, ending at 0 with colour 0 (lanes not yet [`RayLanes::set`] are
    /// computed and dropped). Batches are quickest for rays from `ray`'s origin, when it is
    /// also the [`Composition`]'s.
    pub fn new(ray: Ray) -> Self {
        Self {
            origin: ray.origin(),
            from_origin: [true; LANES],
            rays: [ray; LANES],
            directions: ray
                .direction()
                .to_array()
                .map(|component| [component; LANES]),
            t_end: [0.0; LANES],
            color: [[0.0; LANES]; 3],
        }
    }

    /// Lane `lane` (< [`LANES`]) becomes `ray`, ending at `t_end` (≥ 0, or +∞ for none)
    /// where `color` is seen.
    #[inline]
    pub fn set(&mut self, lane: usize, ray: Ray, t_end: f64, color: Rgb) {
        self.rays[lane] = ray;
        self.from_origin[lane] = ray.origin() == self.origin;
        let d = ray.direction();
        (
            self.directions[0][lane],
            self.directions[1][lane],
            self.directions[2][lane],
        ) = (d.x, d.y, d.z);
        self.t_end[lane] = t_end;
        (
            self.color[0][lane],
            self.color[1][lane],
            self.color[2][lane],
        ) = (color.x, color.y, color.z);
    }

    /// Lane `to` becomes a copy of lane `from`.
    #[inline]
    pub fn copy_lane(&mut self, from: usize, to: usize) {
        let (ray, t_end) = (self.rays[from], self.t_end[from]);
        self.set(to, ray, t_end, self.color(from));
    }

    /// The colour of lane `lane`: as set, or seen through the air once composited.
    #[inline]
    pub fn color(&self, lane: usize) -> Rgb {
        Rgb::new(
            self.color[0][lane],
            self.color[1][lane],
            self.color[2][lane],
        )
    }

    /// The ray of lane `lane`.
    pub fn ray(&self, lane: usize) -> &Ray {
        &self.rays[lane]
    }

    /// Where the ray of lane `lane` ends.
    pub fn t_end(&self, lane: usize) -> f64 {
        self.t_end[lane]
    }
}

impl HazeLanes<'_> {
    /// Each lane's colour seen through the atmospheres along its ray to its end, in
    /// place; `false`, the colours untouched, if some end is not ≥ 0 or +∞, or if some ray
    /// is not from the origin while a cone left atmospheres out (the ray-by-ray path
    /// reports the one and tries every atmosphere for the other). One run of hazes on rays
    /// from the origin is taken by the depths' forms in lanes, without a call per ray where
    /// they all take the batch (e.g. [`MistFromOrigin::optical_depth_lanes`]); several
    /// runs, or rays from elsewhere, by the depths ray by ray and Beer's law in lanes.
    #[must_use]
    pub fn composite(&self, lanes: &mut RayLanes) -> bool {
        // Folds without a branch per lane (where `all` would stop at the first `false`).
        if !lanes.t_end.iter().fold(true, |ok, &t| ok & (t >= 0.0)) {
            return false;
        }
        let from_origin = if lanes.origin == self.air.origin {
            lanes.from_origin
        } else {
            lanes.rays.each_ref().map(|r| r.origin() == self.air.origin)
        };
        let all_from_origin = from_origin.iter().fold(true, |all, &from| all & from);
        if !all_from_origin && !self.all {
            return false;
        }
        if let [run] = &self.runs[..]
            && all_from_origin
        {
            let _ray_by_ray = composite_run_in_lanes(self.air, run, lanes);
            return true;
        }
        let (rays, t_end) = (&lanes.rays, &lanes.t_end);
        for HazeRun {
            haze,
            common_base,
            members,
            ..
        } in &self.runs
        {
            let mut tau = [0.0; LANES];
            for &(i, depth) in members {
                let culled = self.air.atmospheres[i].reach.is_some();
                for (lane, sum) in tau.iter_mut().enumerate() {
                    if !culled || self.air.sees(&rays[lane], from_origin[lane], i) {
                        *sum += depth.optical_depth(&rays[lane], t_end[lane]);
                    }
                }
            }
            let t = match common_base {
                Some(powers) => powers.transmittance_lanes(tau),
                None => haze.transmittance_lanes(tau),
            };
            blend_lanes(haze, &t, &mut lanes.color);
        }
        true
    }
}

/// `color` ← t·color + (1 − t)·haze colour in each channel and lane ([`Haze::blend`]'s
/// expression, so its bits).
#[inline(always)]
fn blend_lanes(haze: &Haze, t: &[[f64; LANES]; 3], color: &mut [[f64; LANES]; 3]) {
    for ((color, t), fog) in color.iter_mut().zip(t).zip(haze.color().to_array()) {
        for (c, &t) in color.iter_mut().zip(t) {
            *c = t * *c + (1.0 - t) * fog;
        }
    }
}

/// [`HazeLanes::composite`] for one run of hazes on rays from the origin: each depth by
/// its form in lanes ([`ClosedDepth::optical_depth_lanes`]), the lanes it leaves ray by
/// ray (that atmosphere only), then Beer's law and the blend, without a call or a branch
/// per ray otherwise. Returns for how many atmospheres some lane was taken ray by ray
/// (for the tests).
///
/// Compiled also for AVX2 with FMA, taken where the processor has them (a lane's
/// operation is then one instruction for four lanes, against two for SSE2): the same
/// operations in the same order, so the same bits on every machine. No multiply–add is
/// fused but the explicit `mul_add`s (the radial Gaussian's r_n², as its scalar form),
/// which are correctly rounded everywhere (one instruction here; in the baseline build
/// the `fma` of Rust's compiler-builtins, linked statically, not the system's libm). Not
/// for AVX-512: its 512-bit arithmetic lowers the core's clock for a while after, and
/// with it the whole frame's (`landscape` +1 → +7 %, `planet` +8 → +13 % over the frame without air,
/// paired; BENCHMARKS.md).
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn composite_run_in_lanes(air: &Composition<'_>, run: &HazeRun, lanes: &mut RayLanes) -> usize {
    let (directions, t_end) = (&lanes.directions, &lanes.t_end);
    let mut tau = [0.0; LANES];
    let mut ray_by_ray = 0;
    for &(i, depth) in &run.members {
        let mut active = [true; LANES];
        if air.atmospheres[i].reach.is_some() {
            let cull = &air.from_origin[i];
            let mut any = false;
            for (lane, active) in active.iter_mut().enumerate() {
                let d = |c: usize| directions[c][lane];
                *active = seen_from_origin(cull, d(0), d(1), d(2));
                any |= *active;
            }
            if !any {
                continue;
            }
        }
        let (mut depths, left) = depth.optical_depth_lanes(air.origin, directions, t_end, &active);
        if left.iter().fold(false, |any, &left| any | left) {
            ray_by_ray += 1;
            fill_ray_by_ray(&depth, &left, lanes, &mut depths);
        }
        for (sum, tau) in tau.iter_mut().zip(depths) {
            *sum += tau;
        }
    }
    let t = match &run.common_base {
        Some(powers) => powers.transmittance_lanes(tau),
        None => run.haze.transmittance_lanes(tau),
    };
    blend_lanes(&run.haze, &t, &mut lanes.color);
    ray_by_ray
}

/// `depths` ← the scalar form's depth in the `left` lanes (left as they are elsewhere):
/// the lanes an atmosphere's form in lanes leaves (a `mandala` ray ending past the
/// closest approach of another sphere's Gaussian, every lane of a mist batch with one
/// outside its form's domain).
#[cold]
#[inline(never)]
fn fill_ray_by_ray(
    depth: &ClosedDepth,
    left: &[bool; LANES],
    lanes: &RayLanes,
    depths: &mut [f64; LANES],
) {
    for (lane, depth_in_lane) in depths.iter_mut().enumerate() {
        if left[lane] {
            *depth_in_lane = depth.optical_depth(&lanes.rays[lane], lanes.t_end[lane]);
        }
    }
}

impl<'c> ConeComposition<'c, '_> {
    /// The tile's atmospheres in lanes, where every candidate is a plain haze with a
    /// closed form ([`HazeLanes`]); `None` otherwise, or if there are none.
    pub fn haze_lanes(&self) -> Option<HazeLanes<'c>> {
        let air = self.air;
        let mut runs: Vec<HazeRun> = Vec::new();
        for i in self.candidates.iter().map(|&i| i as usize) {
            let class = air.haze_class[i];
            let depth = air.depth[i]?;
            if class == NOT_PLAIN {
                return None;
            }
            match runs.last_mut() {
                Some(run) if run.class == class => run.members.push((i, depth)),
                _ => runs.push(HazeRun {
                    class,
                    haze: air.atmospheres[class].haze,
                    common_base: air.common_base[class],
                    members: vec![(i, depth)],
                }),
            }
        }
        if runs.is_empty() {
            return None;
        }
        let all = self.candidates.len() == air.atmospheres.len();
        Some(HazeLanes { air, runs, all })
    }

    /// `color` seen through all the atmospheres, as [`composite_all`], for a ray whose
    /// direction lies in the cone (from elsewhere than the origin every atmosphere is
    /// tried).
    ///
    /// # Errors
    /// As [`DensityModel::optical_depth`].
    #[inline]
    pub fn composite(
        &self,
        ray: &Ray,
        t_end: f64,
        color: Rgb,
        lights: &Lights<'_>,
    ) -> Result<Rgb, DepthError> {
        let candidates = if ray.origin() == self.air.origin {
            &self.candidates
        } else {
            &self.air.all
        };
        self.air
            .composite_among(candidates, ray, t_end, color, lights)
    }

    /// Whether [`ConeComposition::composite`] returns `ray`'s colour as it is, whatever
    /// its end: no atmosphere at all, or none left for a ray from the origin.
    #[inline]
    pub fn leaves_untouched(&self, ray: &Ray) -> bool {
        self.air.atmospheres.is_empty()
            || (self.candidates.is_empty() && ray.origin() == self.air.origin)
    }

    /// The atmospheres tried for rays from the origin.
    pub fn candidates(&self) -> &[u32] {
        &self.candidates
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::{PixelRng, random_unit};

    /// Whether the ray from `p` toward `l` meets the box [lo, hi], by the slab test: an
    /// independent check of [`swept_span`].
    fn reaches_box(p: DVec3, l: DVec3, lo: DVec3, hi: DVec3) -> bool {
        let (mut s0, mut s1) = (0.0f64, f64::INFINITY);
        for i in 0..3 {
            if l[i] == 0.0 {
                if p[i] < lo[i] || p[i] > hi[i] {
                    return false;
                }
            } else {
                let (a, b) = ((lo[i] - p[i]) / l[i], (hi[i] - p[i]) / l[i]);
                s0 = s0.max(a.min(b));
                s1 = s1.min(a.max(b));
            }
        }
        s0 <= s1
    }

    /// Random boxes, light directions and rays: every sampled point of a ray whose ray
    /// toward the light meets the box lies in the span (conservative), and the span's
    /// ends are attained (tight, to 10⁻⁹ of the span).
    #[test]
    fn the_swept_span_holds_exactly_the_points_that_see_the_box() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let unit = |next: &mut dyn FnMut() -> f64| loop {
            let v = DVec3::new(next(), next(), next());
            if v.length() > 0.1 && v.length() < 1.0 {
                break v.normalize();
            }
        };
        let mut hits = 0;
        for case in 0..2000 {
            let c = DVec3::new(next(), next(), next()) * 5.0;
            let half = DVec3::new(next().abs(), next().abs(), next().abs()) * 3.0 + 0.01;
            let (lo, hi) = (c - half, c + half);
            let l = if case % 4 == 0 {
                DVec3::Z
            } else {
                unit(&mut next)
            };
            let ray = Ray::new(DVec3::new(next(), next(), next()) * 10.0, unit(&mut next)).unwrap();
            let span = swept_span(&ray, lo, hi, l);
            for k in 0..=400 {
                let t = -40.0 + 0.2 * f64::from(k);
                if reaches_box(ray.at(t), l, lo, hi) {
                    hits += 1;
                    let (t0, t1) = span.expect("a point sees the box, so the span is not empty");
                    assert!(
                        t >= t0 - 1e-9 && t <= t1 + 1e-9,
                        "case {case}: t = {t} outside {t0}..{t1}"
                    );
                }
            }
            if let Some((t0, t1)) = span {
                let margin = 1e-9 * (1.0 + (t1 - t0).abs());
                for t in [t0, t1] {
                    if t.is_finite() {
                        let near = |p: DVec3| reaches_box(p, l, lo - margin, hi + margin);
                        assert!(
                            near(ray.at(t)),
                            "case {case}: end {t} of {t0}..{t1} sees no box"
                        );
                    }
                }
            }
        }
        assert!(hits > 5_000, "{hits}");
    }
    use aerial::density::GaussianRadial;

    #[test]
    fn the_gaussian_cull_only_skips_negligible_depths() {
        let model =
            DensityModel::from(GaussianRadial::new(1.0, 25.0, DVec3::new(0.0, 0.0, 5.0)).unwrap());
        let a = Atmosphere::new(model, Method::ClosedForm, Haze::default()).unwrap();
        let (_, r2) = a.reach.unwrap();
        for r in [
            0.0,
            0.5,
            0.9 * r2.sqrt(),
            0.999 * r2.sqrt(),
            1.001 * r2.sqrt(),
            2.0 * r2.sqrt(),
        ] {
            let ray = Ray::new(DVec3::new(r, -10.0, 5.0), DVec3::Y).unwrap();
            let tau = a.optical_depth(&ray, f64::INFINITY).unwrap();
            let culled = a
                .composite(&ray, f64::INFINITY, Rgb::ZERO, &|_, _| {})
                .unwrap()
                == Rgb::ZERO;
            if r * r > r2 {
                assert!(culled && tau < NEGLIGIBLE_TAU, "r = {r}: τ = {tau}");
            } else if tau > 1e-300 {
                assert!(!culled, "r = {r}: τ = {tau}");
            }
        }
    }

    /// Independent check of the run merging: the same atmospheres applied one at a time by
    /// [`Atmosphere::composite`] (a product of per-atmosphere transmittances and mixes),
    /// with a differently coloured haze splitting the runs, on rays through and past the
    /// Gaussians, to a finite and an infinite end.
    #[test]
    fn merged_runs_of_equal_hazes_match_compositing_one_at_a_time() {
        use aerial::density::ExponentialMist;
        let glow = Haze::new(Rgb::new(1.0, 0.65, 0.5), Rgb::new(60.0, 7.5, 3.0)).unwrap();
        let blue = Haze::new(Rgb::new(0.2, 0.4, 1.0), Rgb::new(3.0, 7.5, 60.0)).unwrap();
        let gaussian = |x: f64, haze| {
            let model = GaussianRadial::new(0.5, 6.0, DVec3::new(x, 0.0, 0.0)).unwrap();
            Atmosphere::new(model.into(), Method::ClosedForm, haze).unwrap()
        };
        let mist = ExponentialMist::new(0.02, 0.3).unwrap();
        let atmospheres = vec![
            gaussian(0.0, glow),
            gaussian(1.5, glow),
            gaussian(-1.5, glow),
            Atmosphere::new(mist.into(), Method::ClosedForm, blue).unwrap(),
            gaussian(3.0, glow),
            gaussian(30.0, glow),
        ];
        let surface = Rgb::new(0.05, 0.12, 0.2);
        for (i, y) in [-0.2, 0.0, 0.3, 0.9, 2.5].into_iter().enumerate() {
            let ray = Ray::new(
                DVec3::new(-8.0, y, 0.5),
                DVec3::new(1.0, 0.05 * i as f64, -0.02),
            )
            .unwrap();
            for t_end in [9.0, f64::INFINITY] {
                let merged = composite_all(&atmospheres, &ray, t_end, surface, &|_, _| {}).unwrap();
                let mut one_at_a_time = surface;
                for a in &atmospheres {
                    one_at_a_time = a.composite(&ray, t_end, one_at_a_time, &|_, _| {}).unwrap();
                }
                let error = (merged - one_at_a_time).abs().max_element();
                assert!(
                    error <= 1e-14 * one_at_a_time.max_element(),
                    "y = {y}, t_end = {t_end}: {merged} vs {one_at_a_time}"
                );
                assert_ne!(merged, surface, "the test ray must see the air");
            }
        }
    }

    /// A haze integrated by `bounded` has every channel within ε of the closed form's
    /// (a radial Gaussian has both), through `Atmosphere::composite` and through a
    /// `Composition` of two such atmospheres: τ by `bounded` alone certifies e^(−τ), and
    /// blue's e^(−60·τ) strayed up to several ε. Also after `with_haze` changes the haze
    /// (its per-channel path prepared again).
    #[test]
    fn a_bounded_haze_is_within_epsilon_in_every_channel() {
        let model: DensityModel = GaussianRadial::new(0.5, 6.0, DVec3::ZERO).unwrap().into();
        let surface = Rgb::new(0.05, 0.12, 0.9);
        let mut plain_worst = 0.0f64;
        for epsilon in [1.0 / 512.0, 1e-4] {
            let mut a =
                Atmosphere::new(model.clone(), Method::Bounded { epsilon }, Haze::default())
                    .unwrap();
            for haze in [
                Haze::default(),
                Haze::new(Rgb::ONE, Rgb::new(0.5, 20.0, 2.0)).unwrap(),
            ] {
                a = a.with_haze(haze).unwrap();
                let twice = [a.clone(), a.clone()];
                let mut worst = 0.0f64;
                for i in 0..400 {
                    let y = -1.2 + 2.4 * (f64::from(i) + 0.5) / 400.0;
                    let ray =
                        Ray::new(DVec3::new(-5.0, y, 0.1), DVec3::new(1.0, 0.0, 0.02)).unwrap();
                    let t_end = if i % 2 == 0 { f64::INFINITY } else { 5.0 };
                    let tau = model.closed_form_optical_depth(&ray, t_end).unwrap();
                    let expected = haze.composite(surface, tau);
                    let got = a.composite(&ray, t_end, surface, &|_, _| {}).unwrap();
                    // Each channel's colour moves by |ΔT|·|surface − air colour|.
                    let scale = (surface - haze.color()).abs().max_element();
                    worst = worst.max((got - expected).abs().max_element() / scale);
                    let both = composite_all(&twice, &ray, t_end, surface, &|_, _| {}).unwrap();
                    let expected_both = haze.composite(haze.composite(surface, tau), tau);
                    worst = worst.max((both - expected_both).abs().max_element() / (2.0 * scale));
                    let bounded = a.optical_depth(&ray, t_end).unwrap();
                    let plain = haze.composite(surface, bounded);
                    plain_worst =
                        plain_worst.max((plain - expected).abs().max_element() / (scale * epsilon));
                }
                assert!(
                    worst <= epsilon * (1.0 + 1e-9),
                    "ε = {epsilon}, {haze:?}: {worst}"
                );
            }
        }
        assert!(
            plain_worst > 1.5,
            "the plain τ's worst {plain_worst} ε: the test would not see the fault"
        );
    }

    /// The cull from the prepared origin, |v|² − (d·v)² with its margin, against the
    /// general one, |v − (d·v)·d|² (no cancellation), and against the optical depth itself:
    /// it never skips a ray the general test keeps unless that ray's whole-line τ is below
    /// [`NEGLIGIBLE_TAU`], and it disagrees only on rays grazing the reach (within 10⁻⁹).
    #[test]
    fn the_prepared_origin_cull_is_sound() {
        let centers: Vec<DVec3> = (0..70)
            .map(|i| {
                let a = f64::from(i) * 0.7;
                DVec3::new(3.0 * a.cos(), 3.0 * a.sin(), 0.1 * f64::from(i % 5))
            })
            .collect();
        let atmospheres: Vec<Atmosphere> = centers
            .iter()
            .map(|&c| {
                let model = GaussianRadial::new(0.5, 6.0, c).unwrap();
                Atmosphere::new(model.into(), Method::ClosedForm, Haze::default()).unwrap()
            })
            .collect();
        let eye = DVec3::new(0.3, -0.2, 16.0);
        let prepared = Composition::new(&atmospheres, eye);
        let general = Composition::new(&atmospheres, DVec3::splat(f64::NAN));
        let (mut kept, mut skipped) = (0, 0);
        for i in 0..20_000 {
            let (x, y) = (
                f64::from(i % 200) / 100.0 - 1.0,
                f64::from(i / 200) / 50.0 - 1.0,
            );
            let ray = Ray::new(eye, DVec3::new(0.4 * x, 0.25 * y, -1.0)).unwrap();
            for (i, a) in atmospheres.iter().enumerate() {
                let (f, g) = (prepared.sees(&ray, true, i), general.sees(&ray, false, i));
                if f {
                    kept += 1
                } else {
                    skipped += 1
                }
                if f != g {
                    let (c, r2) = a.reach.unwrap();
                    let v = ray.origin() - c;
                    let closest2 = (v - ray.direction().dot(v) * ray.direction()).length_squared();
                    assert!((closest2 / r2 - 1.0).abs() < 1e-9, "{closest2} vs {r2}");
                }
                if !f {
                    let line = ray.reversed_at(100.0);
                    assert!(a.optical_depth(&line, f64::INFINITY).unwrap() < NEGLIGIBLE_TAU);
                }
            }
        }
        assert!(
            kept > 10_000 && skipped > 10_000,
            "kept {kept}, skipped {skipped}"
        );
    }

    /// [`ConeComposition::leaves_untouched`] holds only where the composition returns the
    /// colour as it is: with no atmosphere, or for a ray from the origin in a cone that
    /// leaves every atmosphere out; not for a ray from elsewhere (every atmosphere is tried
    /// for it, and this one crosses the Gaussian) or in a cone that keeps it.
    #[test]
    fn only_a_composition_that_cannot_change_a_ray_leaves_it_untouched() {
        let c = DVec3::new(3.0, 0.0, 0.0);
        let gaussian = GaussianRadial::new(0.5, 6.0, c).unwrap();
        let atmospheres =
            vec![Atmosphere::new(gaussian.into(), Method::ClosedForm, Haze::default()).unwrap()];
        let eye = DVec3::new(0.0, 0.0, 16.0);
        let air = Composition::new(&atmospheres, eye);
        let up = Ray::new(eye, DVec3::Z).unwrap();
        let through = Ray::new(c - 5.0 * DVec3::Z, DVec3::Z).unwrap();
        let away = air.within_cone(DVec3::Z, 0.01);
        assert!(
            away.candidates().is_empty(),
            "the cone up leaves the Gaussian out"
        );
        assert!(away.leaves_untouched(&up));
        assert!(!away.leaves_untouched(&through));
        let black = Rgb::ZERO;
        let seen = away.composite(&through, 10.0, black, &|_, _| {}).unwrap();
        assert_ne!(seen, black, "the ray from elsewhere is changed");
        let toward = Ray::new(eye, c - eye).unwrap();
        let keeps = air.within_cone(toward.direction(), 0.01);
        assert!(!keeps.leaves_untouched(&toward));
        let none = Composition::new(&[], eye);
        assert!(none.everywhere().leaves_untouched(&through));
    }

    /// The cone's candidates against the per-ray cull on the rays themselves: on every
    /// sampled ray of every tile-sized cone (the corners, the edges, jittered interior
    /// points) no atmosphere left out is seen by the per-ray test, and the cones leave out
    /// most atmospheres (they are narrow against the spread of the centres).
    #[test]
    fn a_cone_leaves_out_only_atmospheres_culled_on_all_its_rays() {
        let atmospheres: Vec<Atmosphere> = (0..70)
            .map(|i| {
                let a = f64::from(i) * 0.7;
                let c = DVec3::new(3.0 * a.cos(), 3.0 * a.sin(), 0.1 * f64::from(i % 5));
                let model = GaussianRadial::new(0.5, 6.0 + f64::from(i % 3), c).unwrap();
                Atmosphere::new(model.into(), Method::ClosedForm, Haze::default()).unwrap()
            })
            .collect();
        let eye = DVec3::new(0.3, -0.2, 16.0);
        let air = Composition::new(&atmospheres, eye);
        let camera = crate::camera::Camera::new(eye, DVec3::ZERO, DVec3::Y, 45.0, 320, 180)
            .expect("a camera");
        let (mut left_out, mut tried, mut rays) = (0usize, 0usize, 0usize);
        let mut rng = PixelRng::new(0x2545_f491_4f6c_dd1d, 0, 0, 0);
        let mut jitter = move || rng.next_f64();
        for ty in 0..180 / 16 + 1 {
            for tx in 0..320 / 16 {
                let (x0, y0) = (f64::from(tx * 16), f64::from(ty * 16));
                let (x1, y1) = (x0 + 16.0, (y0 + 16.0).min(180.0));
                let (axis, half) = crate::render::film_cone(&camera, x0, y0, x1, y1);
                let cone = air.within_cone(axis, half);
                left_out += atmospheres.len() - cone.candidates().len();
                tried += atmospheres.len();
                for k in 0..300 {
                    let (x, y) = match k {
                        0..4 => [(x0, y0), (x1, y0), (x0, y1), (x1, y1)][k],
                        4..40 => (x0 + (x1 - x0) * f64::from(k as u32 - 4) / 36.0, y1),
                        _ => (x0 + jitter() * (x1 - x0), y0 + jitter() * (y1 - y0)),
                    };
                    let ray = camera.ray(x, y);
                    rays += 1;
                    for i in 0..atmospheres.len() {
                        if air.sees(&ray, true, i) {
                            assert!(
                                cone.candidates().contains(&(i as u32)),
                                "tile ({tx}, {ty}) ray ({x}, {y}) sees {i}, left out"
                            );
                        }
                    }
                }
            }
        }
        assert!(
            rays > 60_000 && left_out * 2 > tried,
            "{left_out} of {tried}"
        );
        // A cone of half a right angle or more keeps everything.
        assert_eq!(air.within_cone(DVec3::Z, 1.6).candidates().len(), 70);
    }

    /// These rays, ends and colours as lanes.
    fn ray_lanes(rays: &[Ray; LANES], t_end: &[f64; LANES], color: &[Rgb; LANES]) -> RayLanes {
        let mut lanes = RayLanes::new(rays[0]);
        for lane in 0..LANES {
            lanes.set(lane, rays[lane], t_end[lane], color[lane]);
        }
        lanes
    }

    /// The colours of [`HazeLanes::composite`] for these lanes (`None` where it declines).
    fn composited_in_lanes(
        lanes: &HazeLanes<'_>,
        rays: &[Ray; LANES],
        t_end: &[f64; LANES],
        color: &[Rgb; LANES],
    ) -> Option<[Rgb; LANES]> {
        let mut ray_lanes = ray_lanes(rays, t_end, color);
        lanes
            .composite(&mut ray_lanes)
            .then(|| std::array::from_fn(|lane| ray_lanes.color(lane)))
    }

    /// Asserts that each lane's `got` is `color` seen ray by ray through `air`
    /// ([`Composition::composite`]) in every channel to 10⁻¹³ relative plus 10⁻¹³
    /// absolute: the powers' bounds on the transmittance t (see the test below), which
    /// (1 − t)·haze colour keeps absolute where t ≈ 1.
    fn assert_as_ray_by_ray(
        air: &Composition<'_>,
        rays: &[Ray; LANES],
        t_end: &[f64; LANES],
        color: &[Rgb; LANES],
        got: &[Rgb; LANES],
        context: &str,
    ) {
        for lane in 0..LANES {
            let want = air
                .composite(&rays[lane], t_end[lane], color[lane], &|_, _| {})
                .unwrap();
            for c in 0..3 {
                let error = (got[lane][c] - want[c]).abs();
                assert!(
                    error <= 1e-13 * want[c].abs() + 1e-13,
                    "{context} lane {lane}: {} vs {want}",
                    got[lane]
                );
            }
        }
    }

    /// The lanes against the ray-by-ray composition (libm's `expm1` and `exp`, a
    /// different evaluation) on rays from a mist scene's eye in every direction, with ends
    /// near, far, 0 and +∞: three mists, two hazes (one with a channel without extinction
    /// and no common base, so the lanes' three-`exp` branch is taken). Every channel within
    /// 10⁻¹³ relative plus 10⁻¹³ absolute: the powers' bound on the transmittance t,
    /// (7n + 2kτ + 2)·2⁻⁵³ for the lanes and (3n + 2kτ + 2)·2⁻⁵³ for the ray alone, n ≤ 40
    /// here ([`CommonBase`]), carried into (1 − t)·haze colour, which keeps it absolute
    /// where t ≈ 1. (The deep depths, where the powers give way to
    /// one `exp` per channel, are below that tolerance here; `CommonBase`'s own tests
    /// compare them.)
    #[test]
    fn the_lanes_match_the_ray_by_ray_composition() {
        use aerial::density::ExponentialMist;
        let haze = Haze::new(Rgb::new(1.0, 0.65, 0.5), Rgb::new(3.0, 7.5, 60.0)).unwrap();
        let odd = Haze::new(Rgb::new(0.2, 0.4, 1.0), Rgb::new(0.0, 1.3, 2.9)).unwrap();
        assert!(odd.common_base().is_none());
        let mist = |a, b, h| {
            let model = ExponentialMist::new(a, b).unwrap();
            Atmosphere::new(model.into(), Method::ClosedForm, h).unwrap()
        };
        let atmospheres = vec![
            mist(0.02, 0.5, haze),
            mist(0.3, 0.05, haze),
            mist(0.01, 2.0, odd),
        ];
        let eye = DVec3::new(0.0, -8.0, 2.2);
        let air = Composition::new(&atmospheres, eye);
        let lanes = air
            .everywhere()
            .haze_lanes()
            .expect("three closed-form mists");
        let mut rng = PixelRng::new(0x2545_f491_4f6c_dd1d, 0, 0, 0);
        let mut next = move || rng.next_f64() * 2.0 - 1.0;
        let mut changed = 0;
        for batch in 0..5000 {
            let rays: [Ray; LANES] = std::array::from_fn(|_| {
                Ray::new(eye, DVec3::new(next(), next(), next() * 0.3)).unwrap()
            });
            let t_end: [f64; LANES] = std::array::from_fn(|i| match (batch + i) % 7 {
                0 => f64::INFINITY,
                1 => 0.0,
                2 => 1e-3 * next().abs(),
                _ => 10f64.powf(4.0 * next().abs()),
            });
            let color: [Rgb; LANES] = std::array::from_fn(|i| Rgb::splat(i as f64 / LANES as f64));
            let got =
                composited_in_lanes(&lanes, &rays, &t_end, &color).expect("every end is taken");
            assert_as_ray_by_ray(&air, &rays, &t_end, &color, &got, &format!("batch {batch}"));
            changed += (0..LANES).filter(|&lane| got[lane] != color[lane]).count();
        }
        // Most lanes change: all but those ending at 0 (one in seven).
        assert!(changed > 5000 * LANES / 2, "changed {changed}");
    }

    /// The one-run kernel ([`composite_run_in_lanes`]: the depths' forms in lanes, ψ's
    /// polynomial for a mist and one lanes `exp` for a Gaussian crossed whole) against
    /// the ray-by-ray composition (libm's `expm1`, `exp` and `erf`), on two single-run
    /// scenes: `planes`' mist with ends where walls and ground would put them, and a
    /// ring of radial Gaussians seen from above, with their culls, rays aimed at and
    /// between them, some ending inside a Gaussian short of its closest approach, or
    /// just past it (those lanes of that atmosphere then ray by ray). Every channel
    /// within 10⁻¹³ relative plus 10⁻¹³ absolute, as above.
    #[test]
    fn the_one_run_kernel_matches_the_ray_by_ray_composition() {
        use aerial::density::ExponentialMist;
        let haze = Haze::new(Rgb::new(1.0, 0.65, 0.5), Rgb::new(3.0, 7.5, 60.0)).unwrap();
        let atmosphere =
            |model: DensityModel| Atmosphere::new(model, Method::ClosedForm, haze).unwrap();
        let mist = vec![atmosphere(
            ExponentialMist::new(0.0005, 0.15).unwrap().into(),
        )];
        let ring: Vec<Atmosphere> = (0..8)
            .map(|i| {
                let angle = f64::from(i) * std::f64::consts::FRAC_PI_4;
                let c = 3.0 * DVec3::new(angle.cos(), angle.sin(), 0.0);
                atmosphere(GaussianRadial::new(0.5, 6.0, c).unwrap().into())
            })
            .collect();
        let mut rng = PixelRng::new(0x005e_ed0f_a1e5, 1, 2, 3);
        let mut next = move || rng.next_f64() * 2.0 - 1.0;
        for (name, atmospheres, eye) in [
            ("mist", &mist, DVec3::new(0.0, -8.0, 2.2)),
            ("ring", &ring, DVec3::new(0.0, 0.0, 16.0)),
        ] {
            let air = Composition::new(atmospheres, eye);
            let lanes = air.everywhere().haze_lanes().expect("one run");
            let [run] = &lanes.runs[..] else {
                panic!("{name}: one haze, one run");
            };
            // Atmospheres taken in lanes and ray by ray (culled ones count as in lanes).
            let (mut in_lanes, mut by_ray) = (0, 0);
            for batch in 0..3000 {
                let rays: [Ray; LANES] = std::array::from_fn(|_| {
                    let d = match name {
                        "mist" => DVec3::new(0.3 * next(), 1.0, 0.2 * next()),
                        _ => DVec3::new(4.0 * next(), 4.0 * next(), 0.0) - eye,
                    };
                    Ray::new(eye, d).unwrap()
                });
                let t_end: [f64; LANES] = std::array::from_fn(|lane| {
                    let d = rays[lane].direction();
                    match (name, (batch + lane) % 6) {
                        (_, 0) => f64::INFINITY,
                        // One lane in six of one batch in five far along: |x| > 1/2,
                        // outside the mist's form in lanes.
                        ("mist", 1) if batch % 5 == 0 => 1e4,
                        // The ground (z = 0), or a wall's top (z = 4).
                        ("mist", _) if d.z < 0.0 => -eye.z / d.z,
                        ("mist", _) => (4.0 - eye.z) / d.z.max(1e-3),
                        // Beyond the ring's plane, or (one lane in six of one batch
                        // in four) inside the Gaussians' layer, 0.3 short of the plane
                        // or 0.2 past it, which the Gaussians' form in lanes leaves and
                        // the kernel takes ray by ray.
                        (_, 1) if batch % 4 == 0 => {
                            let to_plane = -eye.z / d.z;
                            to_plane + [-0.3, 0.2][batch / 4 % 2] / -d.z
                        }
                        _ => 30.0,
                    }
                });
                let color: [Rgb; LANES] =
                    std::array::from_fn(|lane| Rgb::splat(lane as f64 / LANES as f64));
                let mut ray_lanes = ray_lanes(&rays, &t_end, &color);
                let ray_by_ray = composite_run_in_lanes(&air, run, &mut ray_lanes);
                (in_lanes, by_ray) = (
                    in_lanes + run.members.len() - ray_by_ray,
                    by_ray + ray_by_ray,
                );
                let got = std::array::from_fn(|lane| ray_lanes.color(lane));
                let context = format!("{name} batch {batch}");
                assert_as_ray_by_ray(&air, &rays, &t_end, &color, &got, &context);
            }
            // Both paths taken, each often.
            assert!(
                in_lanes > 1000 && by_ray > 100,
                "{name}: {in_lanes} in lanes, {by_ray} ray by ray"
            );
        }
    }

    /// [`HazeLanes::composite`] on one run whose rays do not all start at the origin (one
    /// lane from elsewhere, which the mist prepared for the origin would get wrong): the
    /// composition takes the depths ray by ray, each as [`Composition::composite`] gives
    /// it, within the powers' bound as above.
    #[test]
    fn one_run_with_a_ray_from_elsewhere_takes_the_depths_ray_by_ray() {
        use aerial::density::ExponentialMist;
        let haze = Haze::new(Rgb::new(1.0, 0.65, 0.5), Rgb::new(3.0, 7.5, 60.0)).unwrap();
        let model = ExponentialMist::new(0.02, 0.5).unwrap();
        let atmospheres = vec![Atmosphere::new(model.into(), Method::ClosedForm, haze).unwrap()];
        let eye = DVec3::new(0.0, -8.0, 2.2);
        let air = Composition::new(&atmospheres, eye);
        let lanes = air.everywhere().haze_lanes().expect("one mist");
        let mut rays: [Ray; LANES] = std::array::from_fn(|lane| {
            Ray::new(eye, DVec3::new(0.01 * lane as f64, 1.0, -0.05)).unwrap()
        });
        // From 3 below the eye: the mist is e^1.5 denser there.
        rays[5] = Ray::new(eye - 3.0 * DVec3::Z, DVec3::new(0.0, 1.0, 0.02)).unwrap();
        let t_end = [0.6; LANES];
        let color = [Rgb::splat(0.25); LANES];
        let got = composited_in_lanes(&lanes, &rays, &t_end, &color).expect("ends ≥ 0");
        assert_as_ray_by_ray(&air, &rays, &t_end, &color, &got, "one from elsewhere:");
        // And the lane from elsewhere is not what the origin's mist would give it.
        let from_eye = Ray::new(eye, rays[5].direction()).unwrap();
        let wrong = air.composite(&from_eye, 0.6, color[5], &|_, _| {}).unwrap();
        assert!(
            (got[5] - wrong).abs().max_element() > 1e-4,
            "{} vs {wrong}",
            got[5]
        );
    }

    /// The cosine form of the cone cull against the angles themselves (atan2 of the cross
    /// and dot products, a different evaluation): on 200 000 random cones and centres, an
    /// atmosphere the angles leave out with twice the margin is left out, and one they
    /// keep with half the margin is kept, so the cosine form is the angle rule to within
    /// rounding far below the margin.
    #[test]
    fn the_cone_cull_in_cosines_is_the_angle_rule_to_within_its_margin() {
        let angles_clear = |v: DVec3, w: f64, axis: DVec3, half: f64, margin: f64| {
            let alpha = angle_between(axis, v);
            let between_lines = alpha.min(std::f64::consts::PI - alpha);
            let theta = (v.length_squared() - w).max(0.0).sqrt().atan2(w.sqrt());
            between_lines - half > theta + margin
        };
        let mut rng = PixelRng::new(0x9e37_79b9_7f4a_7c15, 0, 0, 0);
        let (mut clear, mut kept) = (0, 0);
        for _ in 0..200_000 {
            let (axis, direction) = (random_unit(&mut rng), random_unit(&mut rng));
            let distance = 10f64.powf(6.0 * rng.next_f64() - 2.0);
            let v = direction * distance;
            // Reaches from far inside to just outside the distance, and cones from a
            // pixel's width to nearly a right angle.
            let r2 = (distance * rng.next_f64() * 1.2).powi(2);
            let w = origin_cull(v, r2);
            let half = 10f64.powf(-5.0 * rng.next_f64()) * 1.5;
            let got =
                ConeCull::new(v, if w > 0.0 { w } else { f64::NEG_INFINITY }).is_some_and(|c| {
                    let (sin_h, cos_h) = half.sin_cos();
                    c.clear_of(axis, half, sin_h, cos_h)
                });
            if angles_clear(v, w, axis, half, 2.0 * CONE_MARGIN) {
                assert!(
                    got,
                    "left out by the angles with 2δ: v {v}, w {w}, {axis}, {half}"
                );
            }
            if !angles_clear(v, w, axis, half, 0.5 * CONE_MARGIN) {
                assert!(
                    !got,
                    "kept by the angles with δ/2: v {v}, w {w}, {axis}, {half}"
                );
            }
            if got { clear += 1 } else { kept += 1 }
        }
        assert!(
            clear > 20_000 && kept > 20_000,
            "clear {clear}, kept {kept}"
        );
    }

    /// The cone cull right at its margin, built on purpose (random samples seldom come
    /// within δ of the boundary): for random v, w and half-angle h, an axis at angle
    /// h + θ + k·δ from v's line (θ the cull's own angle, δ = [`CONE_MARGIN`]) is left out
    /// for k = 1.5 and 3 and kept for k = −0.25, 0.25 and 0.5, the angles taken by atan2.
    /// A cone whose directions sum to zero (no axis) keeps everything.
    #[test]
    fn the_cone_cull_leaves_out_beyond_its_margin_and_keeps_within_it() {
        let mut rng = PixelRng::new(0x5eed_c0de, 0, 0, 0);
        for _ in 0..20_000 {
            let (v_hat, other) = (random_unit(&mut rng), random_unit(&mut rng));
            let distance = 10f64.powf(4.0 * rng.next_f64() - 1.0);
            let v = v_hat * distance;
            let r2 = (distance * (0.01 + 0.9 * rng.next_f64())).powi(2);
            let w = origin_cull(v, r2);
            let theta = (v.length_squared() - w).sqrt().atan2(w.sqrt());
            let half = 10f64.powf(-4.0 * rng.next_f64()) * 0.3;
            let Some(cull) = ConeCull::new(v, w) else {
                continue;
            };
            // A unit vector perpendicular to v̂, to turn the axis away from it.
            let across = (other - other.dot(v_hat) * v_hat).normalize();
            let (sin_h, cos_h) = half.sin_cos();
            for (k, clear) in [
                (-0.25, false),
                (0.25, false),
                (0.5, false),
                (1.5, true),
                (3.0, true),
            ] {
                let psi = half + theta + k * CONE_MARGIN;
                if psi >= std::f64::consts::FRAC_PI_2 - 1e-3 {
                    continue;
                }
                let axis = v_hat * psi.cos() + across * psi.sin();
                assert_eq!(
                    cull.clear_of(axis, half, sin_h, cos_h),
                    clear,
                    "k = {k}: v {v}, w {w}, h {half}, θ {theta}"
                );
            }
        }
        let atmospheres: Vec<Atmosphere> = (0..3)
            .map(|i| {
                let c = DVec3::new(5.0 * f64::from(i), 20.0, 0.0);
                let model = GaussianRadial::new(0.5, 6.0, c).unwrap();
                Atmosphere::new(model.into(), Method::ClosedForm, Haze::default()).unwrap()
            })
            .collect();
        let air = Composition::new(&atmospheres, DVec3::ZERO);
        let (axis, half) = cone_around(&[DVec3::X, -DVec3::X]);
        assert_eq!(air.within_cone(axis, half).candidates().len(), 3);
    }

    /// Walls have boxes now, so a scene of walls shadows the air only inside its swept
    /// box (a plane still makes it anywhere): the region holds every corner of the walls,
    /// and a ray far from them misses it.
    #[test]
    fn walls_bound_the_shadow_region_and_a_plane_unbounds_it() {
        use crate::shapes::{Plane, Shape, Wall};
        let corner = DVec3::new(-6.0, 20.0, 0.0);
        let (u, v) = (DVec3::new(4.0, 0.0, 1.0), DVec3::new(0.0, 0.5, 6.0));
        let wall = Wall::new(corner, u, v, Rgb::ONE).unwrap();
        let toward = [DVec3::new(0.3, 1.0, 0.2).normalize()];
        let walls: Vec<Box<dyn Shape>> = vec![Box::new(wall)];
        let region = ShadowRegion::of(&walls, &toward);
        let ShadowRegion::Swept { lo, hi, .. } = &region else {
            panic!("walls give a swept box");
        };
        for p in [corner, corner + u, corner + v, corner + u + v] {
            assert!(
                p.cmpge(*lo).all() && p.cmple(*hi).all(),
                "{p} outside {lo}..{hi}"
            );
        }
        let away = Ray::new(DVec3::new(0.0, 0.0, 50.0), DVec3::Z).unwrap();
        assert_eq!(region.span(&away).0, f64::INFINITY);
        let mut with_plane = walls;
        with_plane.push(Box::new(
            Plane::new(DVec3::ZERO, DVec3::Z, Rgb::ONE).unwrap(),
        ));
        assert_eq!(
            ShadowRegion::of(&with_plane, &toward),
            ShadowRegion::Anywhere
        );
    }

    /// A Gaussian ~10¹⁶⁰ away: |v|² overflows, its stored w is +∞ and the per-ray test
    /// (d·v)² ≥ w sees it on every ray with |d·v| > 1.3·10¹⁵⁴. The cone must keep it
    /// (it left it out before: the cull angle came out 0 from ∞ − ∞).
    #[test]
    fn a_cone_keeps_an_atmosphere_whose_distance_squared_overflows() {
        let far = GaussianRadial::new(1e-200, 1e-300, DVec3::new(0.0, 0.0, -1e160)).unwrap();
        let atmospheres =
            vec![Atmosphere::new(far.into(), Method::ClosedForm, Haze::default()).unwrap()];
        let air = Composition::new(&atmospheres, DVec3::ZERO);
        let ray = Ray::new(DVec3::ZERO, DVec3::new(0.01, 0.0, -1.0)).unwrap();
        assert!(air.sees(&ray, true, 0), "the per-ray test sees it");
        let cone = air.within_cone(DVec3::new(0.01, 0.0, -1.0).normalize(), 1e-3);
        assert_eq!(cone.candidates(), &[0]);
    }
}
