//! The inputs of the library fuzz targets and the properties they check, shared by the
//! targets (`integrators`, `scattering`) and by the test that replays their seeds in CI
//! (`crates/aerial/tests/fuzz_seeds.rs`), so that both decode the same bytes the same way.
//!
//! Executions are kept cheap (well under a millisecond) so that a run reaches 10⁶: the
//! streaming pass of `bounded` and the `reference` refinement get an evaluation budget of
//! [`BUDGET`] instead of their 10⁷–10⁸ (the code paths are the same, the best-effort and
//! `EpsilonNotMet` exits come sooner), and marches at most a few thousand steps.

use aerial::density::{
    DensityModel, ExponentialMist, ExponentialRadial, GaussianRadial, Homogeneous, RadialProfile,
    Sum,
};
use aerial::depth::{Method, bounded, reference};
use aerial::scatter::{PhysicalSky, Rgb, SingleScattering, StepRule, light_extinction};
use aerial::{DVec3, Ray};
use arbitrary::Arbitrary;

/// Density evaluations allowed to `bounded`'s streaming pass and to `reference`.
pub const BUDGET: u64 = 20_000;

/// One layer, from the constructor's arguments (most are refused).
#[derive(Arbitrary, Debug)]
pub enum Layer {
    Homogeneous(f64),
    Mist(f64, f64, [f64; 3], f64),
    Gaussian(f64, f64, [f64; 3]),
    Exponential(f64, f64, f64, f64, [f64; 3]),
    Profile([f64; 3], Vec<f64>, Vec<f64>),
}

/// An integrator and its parameters.
#[derive(Arbitrary, Debug)]
pub enum Which {
    ClosedForm,
    Bounded(f64),
    BoundedChapter(f64),
    March(f64, f64, f64),
    Fixed(u8),
    Reference(f64),
}

/// A model: the last accepted layer, or the sum of all of them.
#[derive(Arbitrary, Debug)]
pub struct Model {
    pub layers: Vec<Layer>,
    pub sum: bool,
}

/// The `integrators` target's input.
#[derive(Arbitrary, Debug)]
pub struct Input {
    pub model: Model,
    pub origin: [f64; 3],
    pub direction: [f64; 3],
    pub t_end: Option<f64>,
    pub method: Which,
}

fn layer(l: Layer) -> Option<DensityModel> {
    Some(match l {
        Layer::Homogeneous(a) => Homogeneous::new(a).ok()?.into(),
        Layer::Mist(a, b, up, base) => ExponentialMist::with_plane(a, b, DVec3::from(up), base)
            .ok()?
            .into(),
        Layer::Gaussian(a, b, c) => GaussianRadial::new(a, b, DVec3::from(c)).ok()?.into(),
        Layer::Exponential(a, b, r, m, c) => ExponentialRadial::new(a, b, r, m, DVec3::from(c))
            .ok()?
            .into(),
        Layer::Profile(c, radii, densities) => RadialProfile::new(DVec3::from(c), radii, densities)
            .ok()?
            .into(),
    })
}

impl Model {
    /// The model, or `None` where the constructors refused every layer or the sum.
    pub fn build(self) -> Option<DensityModel> {
        let mut layers: Vec<DensityModel> = self.layers.into_iter().filter_map(layer).collect();
        if self.sum {
            Sum::new(layers).ok().map(DensityModel::from)
        } else {
            layers.pop()
        }
    }
}

/// A ray from any finite origin within ±1e300 (beyond, points along the ray are ∞, where
/// no density is defined) and any direction the constructor accepts.
fn ray(origin: [f64; 3], direction: [f64; 3]) -> Option<Ray> {
    let origin = DVec3::from(origin.map(|c| {
        if c.is_finite() {
            c.clamp(-1e300, 1e300)
        } else {
            c
        }
    }));
    Ray::new(origin, DVec3::from(direction)).ok()
}

/// Every integrator on arbitrary models and rays: τ ≥ 0, finite or +∞, never NaN, or a
/// typed error; constructors return errors, never panic.
pub fn integrators(input: Input) {
    let Some(model) = input.model.build() else {
        return;
    };
    let Some(ray) = ray(input.origin, input.direction) else {
        return;
    };
    let mut t_end = input.t_end.map_or(f64::INFINITY, f64::abs);
    let method = match input.method {
        Which::ClosedForm => Method::ClosedForm,
        Which::Bounded(epsilon) => Method::Bounded { epsilon },
        Which::BoundedChapter(epsilon) => Method::BoundedChapter { epsilon },
        Which::March(k, min_step, max_step) => {
            // Up to 10⁸ steps (seconds) over a long support: at most 10⁴ here.
            t_end = t_end.min(1e3);
            Method::March {
                k,
                min_step: min_step.max(1e-3).max(t_end * 1e-4),
                max_step,
            }
        }
        Which::Fixed(steps) => Method::Fixed {
            steps: u64::from(steps),
        },
        Which::Reference(rel_tol) => Method::Reference { rel_tol },
    };
    // (What the library checks before the budgeted calls, which skip the checks.)
    let valid = method.validate().is_ok() && t_end >= 0.0;
    let result = match method {
        Method::Bounded { epsilon } if valid => {
            bounded::optical_depth_within(&model, &ray, t_end, epsilon, BUDGET)
        }
        Method::Reference { rel_tol } if valid => {
            reference::optical_depth_within(&model, &ray, t_end, rel_tol, BUDGET)
        }
        _ => model.optical_depth(&ray, t_end, &method),
    };
    if let Ok(e) = result {
        assert!(
            e.tau >= 0.0 && !e.tau.is_nan(),
            "τ = {} for {model:?} along {ray:?} to {t_end} by {method:?}",
            e.tau
        );
    }
}

/// Scales (exposure, irradiance, radiance, disc scale) are cut to this, so that their
/// product alone cannot overflow: what is checked is that the integration adds none.
pub const SCALE: f64 = 1e30;

fn scale(v: f64) -> f64 {
    if v.is_finite() { v.abs().min(SCALE) } else { v }
}

fn rgb(v: [f64; 3]) -> Rgb {
    Rgb::from(v.map(scale))
}

/// A distant light: direction toward it and colour·intensity.
#[derive(Arbitrary, Debug)]
pub struct Light {
    pub toward: [f64; 3],
    pub radiance: [f64; 3],
}

/// A field that keeps its default (the preset's or the chapter's) when `None`, so that
/// valid parameter sets are common.
pub type Field<T> = Option<T>;

/// The chapter's single scattering.
#[derive(Arbitrary, Debug)]
pub struct Single {
    pub extinction: Field<[f64; 3]>,
    pub exposure: Field<f64>,
    pub k: Field<f64>,
    pub min_step: Field<f64>,
    pub max_step: Field<f64>,
    /// τ toward the lights by bounded at this ε (closed form where the model has one).
    pub epsilon: Field<f64>,
    /// The error-controlled step rule at this tolerance instead of the chapter's.
    pub adaptive: Option<f64>,
}

/// A species' fields.
#[derive(Arbitrary, Debug)]
pub struct Species {
    pub scattering: Field<[f64; 3]>,
    pub absorption: Field<[f64; 3]>,
    pub scale_height: Field<f64>,
    pub model: Option<Model>,
}

/// The physical sky's fields.
#[derive(Arbitrary, Debug)]
pub struct Physical {
    pub meters_per_unit: Field<f64>,
    pub center: Field<[f64; 3]>,
    pub ground_radius: Field<f64>,
    pub top_radius: Field<f64>,
    pub rayleigh: Species,
    pub mie: Species,
    pub g: Field<f64>,
    pub ozone: Field<([f64; 3], f64, f64, f64)>,
    pub sun_angular_radius: Field<f64>,
    pub sun_irradiance: Field<[f64; 3]>,
    pub sun_disc_scale: Field<f64>,
    pub exposure: Field<f64>,
    pub steps: Field<u8>,
    pub epsilon: Field<f64>,
    /// An origin relative to the planet, in top radii (cut to ±4), instead of `origin`.
    pub near: Option<[f64; 3]>,
}

/// Which shader.
#[derive(Arbitrary, Debug)]
pub enum Shader {
    Single(Single, Model),
    Physical(Box<Physical>),
    /// `light_extinction` alone.
    Extinction(Model, [f64; 3], Which),
}

/// The `scattering` target's input.
#[derive(Arbitrary, Debug)]
pub struct ScatterInput {
    pub shader: Shader,
    pub origin: [f64; 3],
    pub direction: [f64; 3],
    pub t_end: Option<f64>,
    pub lights: Vec<Light>,
}

fn assert_colour(what: &str, c: Rgb, context: &dyn Fn() -> String) {
    assert!(
        c.is_finite() && c.min_element() >= 0.0,
        "{what} = {c} for {}",
        context()
    );
}

/// Single scattering, the physical sky and `light_extinction` on arbitrary models, rays and
/// lights: finite non-negative colours, transmittances in [0, 1], or a typed error.
pub fn scattering(input: ScatterInput) {
    let Some(ray) = ray(input.origin, input.direction) else {
        return;
    };
    let t_end = input.t_end.map_or(f64::INFINITY, f64::abs);
    // A few lights at most: each is a light ray per sample.
    let lights: Vec<(DVec3, Rgb)> = input
        .lights
        .into_iter()
        .take(3)
        .filter_map(|l| {
            let toward = Ray::new(DVec3::ZERO, DVec3::from(l.toward))
                .ok()?
                .direction();
            // A light's colour is the caller's: finite and ≥ 0.
            let radiance = rgb(l.radiance);
            radiance.is_finite().then_some((toward, radiance))
        })
        .collect();
    match input.shader {
        Shader::Extinction(model, point, which) => {
            let Some(model) = model.build() else {
                return;
            };
            let method = match which {
                Which::Bounded(epsilon) => Method::Bounded { epsilon },
                Which::BoundedChapter(epsilon) => Method::BoundedChapter { epsilon },
                _ => Method::ClosedForm,
            };
            let point = DVec3::from(point.map(|c| {
                if c.is_finite() {
                    c.clamp(-1e300, 1e300)
                } else {
                    c
                }
            }));
            for (toward, radiance) in &lights {
                if let Ok(t) = light_extinction(&model, point, *toward, *radiance, &method) {
                    assert!(
                        t.is_finite() && t.min_element() >= 0.0 && t.max_element() <= 1.0,
                        "light_extinction = {t} for {model:?} at {point} toward {toward} by {method:?}"
                    );
                }
            }
        }
        Shader::Single(s, model) => single(s, model, &ray, t_end, &lights),
        Shader::Physical(p) => physical(*p, ray, t_end, &lights),
    }
}

fn single(s: Single, model: Model, ray: &Ray, t_end: f64, lights: &[(DVec3, Rgb)]) {
    let Some(model) = model.build() else {
        return;
    };
    let d = SingleScattering::default();
    // At most ~500 samples (each a light ray per light) over at most 10³ units.
    let t_end = t_end.min(1e3);
    let min_step = s.min_step.unwrap_or(1e-3).max(t_end / 500.0);
    let max_step = s.max_step.unwrap_or(1.0);
    let shader = SingleScattering {
        extinction: s.extinction.map_or(d.extinction, Rgb::from),
        exposure: s.exposure.map_or(d.exposure, scale),
        step: match s.adaptive {
            Some(tolerance) => StepRule::Adaptive {
                tolerance,
                min_step,
                max_step,
                clear_step: None,
            },
            None => StepRule::Chapter {
                k: s.k.unwrap_or(35.0),
                min_step,
                max_step,
            },
        },
    };
    let method = if model.has_closed_form() {
        Method::ClosedForm
    } else {
        Method::Bounded {
            epsilon: s.epsilon.unwrap_or(Method::DEFAULT_EPSILON),
        }
    };
    // As the renderer: once a light ray fails the camera ray fails, and no more light rays
    // are asked for (each may spend the library's per-light-ray budget).
    let mut failed = false;
    let result = shader.march(&model, ray, t_end, |p| {
        let mut light = Rgb::ZERO;
        for (toward, radiance) in lights {
            if failed {
                break;
            }
            match light_extinction(&model, p, *toward, shader.extinction, &method) {
                Ok(t) => {
                    assert_colour("light extinction", t, &|| format!("{model:?} at {p}"));
                    light += *radiance * t;
                }
                Err(_) => failed = true,
            }
        }
        light
    });
    if let Ok(i) = result {
        let context = || format!("{shader:?} on {model:?} along {ray:?} to {t_end}");
        assert_colour("colour", i.color, &context);
        assert_colour("transmittance", i.transmittance, &context);
        assert!(i.transmittance.max_element() <= 1.0, "{}", context());
    }
}

fn physical(p: Physical, ray: Ray, t_end: f64, lights: &[(DVec3, Rgb)]) {
    let d = PhysicalSky::default();
    let species_model = |m: Option<Model>| m.and_then(Model::build);
    let mut sky = PhysicalSky {
        meters_per_unit: p.meters_per_unit.unwrap_or(d.meters_per_unit),
        center: p.center.map_or(d.center, DVec3::from),
        ground_radius: p.ground_radius.unwrap_or(d.ground_radius),
        top_radius: p.top_radius.unwrap_or(d.top_radius),
        sun_angular_radius: p.sun_angular_radius.unwrap_or(d.sun_angular_radius),
        sun_irradiance: p.sun_irradiance.map_or(d.sun_irradiance, rgb),
        sun_disc_scale: p.sun_disc_scale.map_or(d.sun_disc_scale, scale),
        exposure: p.exposure.map_or(d.exposure, scale),
        // At most 32 steps (each a light ray per light).
        steps: p.steps.map_or(d.steps.min(32), |s| u32::from(s % 33)),
        epsilon: p.epsilon.unwrap_or(d.epsilon),
        ..d.clone()
    };
    sky.rayleigh.scattering = p
        .rayleigh
        .scattering
        .map_or(d.rayleigh.scattering, Rgb::from);
    sky.mie.scattering = p.mie.scattering.map_or(d.mie.scattering, Rgb::from);
    sky.rayleigh.absorption = p
        .rayleigh
        .absorption
        .map_or(d.rayleigh.absorption, Rgb::from);
    sky.mie.absorption = p.mie.absorption.map_or(d.mie.absorption, Rgb::from);
    sky.rayleigh.scale_height = p.rayleigh.scale_height.unwrap_or(d.rayleigh.scale_height);
    sky.mie.scale_height = p.mie.scale_height.unwrap_or(d.mie.scale_height);
    sky.rayleigh.model = species_model(p.rayleigh.model);
    sky.mie.model = species_model(p.mie.model);
    sky.mie.g = p.g.unwrap_or(d.mie.g);
    if let Some((absorption, bottom, peak, top)) = p.ozone {
        sky.ozone.absorption = Rgb::from(absorption);
        (sky.ozone.bottom, sky.ozone.peak, sky.ozone.top) = (bottom, peak, top);
    }
    let Ok(built) = sky.build() else {
        return;
    };
    let ray = match p.near {
        Some(u) => {
            let offset = DVec3::from(u.map(|c| {
                if c.is_finite() {
                    c.clamp(-4.0, 4.0)
                } else {
                    0.0
                }
            }));
            let Ok(r) = Ray::new(
                sky.center + offset * (sky.top_radius / sky.meters_per_unit),
                ray.direction(),
            ) else {
                return;
            };
            r
        }
        None => ray,
    };
    let context = || format!("{sky:?} along {ray:?} to {t_end}");
    for (toward, radiance) in lights {
        assert_colour(
            "sun disc",
            built.sun_disc(ray.direction(), *toward, *radiance),
            &context,
        );
        if let Ok(t) = built.transmittance_to_space(ray.origin(), *toward) {
            assert_colour("transmittance to space", t, &context);
        }
    }
    let result = built.march(&ray, t_end, |_, visit| {
        for (toward, radiance) in lights {
            visit(*toward, *radiance);
        }
    });
    if let Ok(i) = result {
        assert_colour("colour", i.color, &context);
        assert_colour("transmittance", i.transmittance, &context);
        assert!(i.transmittance.max_element() <= 1.0, "{}", context());
    }
}
