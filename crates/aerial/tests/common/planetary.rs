//! The planetary test set shared by the tests and the benchmarks: Earth in km (Rayleigh,
//! Mie, and both) and the chapter's planet, seen from space (grazing the limb, hitting the
//! planet), from the ground (horizon, zenith, upward) and from inside the atmosphere, with
//! t_end at the planet hit or unbounded. Deterministic for a seed.

#![allow(dead_code)]

use aerial::density::{DensityModel, ExponentialRadial, Sum};
use aerial::{DVec3, Ray};

/// SplitMix64, so that the set is the same in every run and on every machine.
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
    pub fn unit(&mut self) -> DVec3 {
        let z = self.range(-1.0, 1.0);
        let phi = self.range(0.0, std::f64::consts::TAU);
        let s = (1.0 - z * z).sqrt();
        DVec3::new(s * phi.cos(), s * phi.sin(), z)
    }
}

/// A planet: ground radius, top of the atmosphere, and the atmosphere.
pub struct Planet {
    pub name: &'static str,
    pub ground: f64,
    pub top: f64,
    pub model: DensityModel,
}

fn exponential(density: f64, scale_height: f64, ground: f64, top: f64) -> DensityModel {
    ExponentialRadial::new(density, 1.0 / scale_height, ground, top, DVec3::ZERO)
        .unwrap()
        .into()
}

/// Earth (km) with a Rayleigh density of `rayleigh` per km at the ground.
pub fn earth_rayleigh(rayleigh: f64) -> Planet {
    Planet {
        name: "earth_rayleigh",
        ground: 6360.0,
        top: 6420.0,
        model: exponential(rayleigh, 8.0, 6360.0, 6420.0),
    }
}

pub fn earth_mie() -> Planet {
    Planet {
        name: "earth_mie",
        ground: 6360.0,
        top: 6420.0,
        model: exponential(0.0044, 1.2, 6360.0, 6420.0),
    }
}

pub fn earth_rayleigh_mie(rayleigh: f64) -> Planet {
    Planet {
        name: "earth_rayleigh_mie",
        ground: 6360.0,
        top: 6420.0,
        model: Sum::new(vec![
            exponential(rayleigh, 8.0, 6360.0, 6420.0),
            exponential(0.0044, 1.2, 6360.0, 6420.0),
        ])
        .unwrap()
        .into(),
    }
}

/// The chapter's planet: R = 1, density 3, falloff 200, max_radius 1.05.
pub fn chapter_planet() -> Planet {
    Planet {
        name: "chapter",
        ground: 1.0,
        top: 1.05,
        model: ExponentialRadial::new(3.0, 200.0, 1.0, 1.05, DVec3::ZERO)
            .unwrap()
            .into(),
    }
}

/// Distance along `ray` to the sphere |x| = `radius` from outside or on it, if hit.
pub fn hit_sphere(ray: &Ray, radius: f64) -> Option<f64> {
    let o = ray.origin();
    let d = ray.direction();
    let beta = d.dot(o);
    let rc2 = (o - beta * d).length_squared();
    if rc2 >= radius * radius || beta >= 0.0 {
        return None;
    }
    let half = (radius * radius - rc2).sqrt();
    let t = -beta - half;
    (t > 0.0).then_some(t)
}

/// The view families of the set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    SpaceGrazing,
    SpaceHit,
    GroundHorizon,
    GroundZenith,
    GroundUp,
    Inside,
}

pub const VIEWS: [View; 6] = [
    View::SpaceGrazing,
    View::SpaceHit,
    View::GroundHorizon,
    View::GroundZenith,
    View::GroundUp,
    View::Inside,
];

/// One ray of `view` for `planet`, with its t_end (planet hit, or +∞).
pub fn ray(planet: &Planet, view: View, rng: &mut SplitMix) -> (Ray, f64) {
    let (ground, top) = (planet.ground, planet.top);
    let up = rng.unit();
    // A unit vector perpendicular to `up`.
    let side = up.any_orthonormal_vector();
    let (origin, direction) = match view {
        View::SpaceGrazing | View::SpaceHit => {
            let distance = ground * rng.range(1.5, 4.0);
            let impact = if view == View::SpaceGrazing {
                rng.range(ground, top)
            } else {
                rng.range(0.0, ground)
            };
            let origin = up * distance;
            // Aim at the point at `impact` from the centre, perpendicular to the view.
            let target = side * impact;
            (origin, target - origin)
        }
        View::GroundHorizon | View::GroundZenith | View::GroundUp => {
            let origin = up * (ground + (top - ground) * rng.range(1e-5, 1e-3));
            let elevation = match view {
                View::GroundHorizon => rng.range(-0.5, 2.0).to_radians(),
                View::GroundZenith => rng.range(85.0, 90.0).to_radians(),
                _ => rng.range(2.0, 85.0).to_radians(),
            };
            (origin, up * elevation.sin() + side * elevation.cos())
        }
        View::Inside => (up * rng.range(ground, top), rng.unit()),
    };
    let ray = Ray::new(origin, direction).unwrap();
    let t_end = hit_sphere(&ray, ground).unwrap_or(f64::INFINITY);
    (ray, t_end)
}

/// The four planets of the set, Rayleigh density drawn in [0.0058, 0.0331] per km.
pub fn planets(rng: &mut SplitMix) -> Vec<Planet> {
    vec![
        earth_rayleigh(rng.range(0.0058, 0.0331)),
        earth_mie(),
        earth_rayleigh_mie(rng.range(0.0058, 0.0331)),
        chapter_planet(),
    ]
}

/// `n` rays per planet, cycling through the views.
pub fn set(n: usize, seed: u64) -> Vec<(usize, Ray, f64)> {
    let mut rng = SplitMix(seed);
    let planets = planets(&mut SplitMix(7));
    let mut out = Vec::with_capacity(n * planets.len());
    for (p, planet) in planets.iter().enumerate() {
        for i in 0..n {
            let (ray, t_end) = ray(planet, VIEWS[i % VIEWS.len()], &mut rng);
            out.push((p, ray, t_end));
        }
    }
    out
}
