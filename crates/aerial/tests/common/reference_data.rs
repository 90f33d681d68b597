//! The committed mpmath reference files (`tests/data/*.jsonl`, one case a line, written by
//! the scripts in `tools/reference/`).

#![allow(dead_code)]

use aerial::density::DensityModel;
use aerial::{DVec3, Ray};
use serde::Deserialize;

/// One reference line: a model, a ray, its end (null: unbounded) and τ as a decimal string
/// ("inf" where infinite; possibly beyond the f64 range either way).
#[derive(Deserialize)]
pub struct Case {
    pub name: String,
    pub model: DensityModel,
    pub origin: [f64; 3],
    pub direction: [f64; 3],
    pub t_end: Option<f64>,
    pub tau: String,
}

impl Case {
    /// The ray (the direction normalised as the library does) and t_end (+∞ for null).
    pub fn ray(&self) -> (Ray, f64) {
        let ray = Ray::new(DVec3::from(self.origin), DVec3::from(self.direction)).unwrap();
        (ray, self.t_end.unwrap_or(f64::INFINITY))
    }
}

/// The cases of a reference file's text.
pub fn cases(data: &str) -> impl Iterator<Item = Case> + '_ {
    data.lines()
        .map(|line| serde_json::from_str(line).expect("reference line parses"))
}

/// One line of `physical_reference.jsonl`: a ray in metres about the planet's centre and the
/// columns (m) of the preset earth's dimensionless Rayleigh, Mie and ozone densities from
/// its origin to the top of the atmosphere, as decimal strings.
#[derive(Deserialize)]
pub struct PhysicalCase {
    pub name: String,
    pub origin: [f64; 3],
    pub direction: [f64; 3],
    pub rayleigh: String,
    pub mie: String,
    pub ozone: String,
}

/// The cases of `physical_reference.jsonl`'s text.
pub fn physical_cases(data: &str) -> impl Iterator<Item = PhysicalCase> + '_ {
    data.lines()
        .map(|line| serde_json::from_str(line).expect("reference line parses"))
}
