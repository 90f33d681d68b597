//! The serialized shape of the models: plain data with defaults, checked by the models'
//! constructors on conversion so that deserialization validates exactly as `new` does, and
//! errors inside a sum name the layer (`layers[1].falloff`).

use super::{
    DensityModel, ExponentialMist, ExponentialRadial, GaussianRadial, Homogeneous, ModelError,
    RadialProfile, Sum,
};
use glam::DVec3;
use serde::{Deserialize, Serialize};

#[derive(Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ModelSpec {
    Homogeneous(HomogeneousSpec),
    ExponentialMist(ExponentialMistSpec),
    GaussianRadial(GaussianRadialSpec),
    ExponentialRadial(ExponentialRadialSpec),
    RadialProfile(RadialProfileSpec),
    Sum(SumSpec),
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HomogeneousSpec {
    density: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExponentialMistSpec {
    density: f64,
    falloff: f64,
    #[serde(default = "z_up", deserialize_with = "crate::serde_exact::array")]
    up: [f64; 3],
    #[serde(default)]
    base: f64,
}

fn z_up() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaussianRadialSpec {
    density: f64,
    falloff: f64,
    #[serde(default, deserialize_with = "crate::serde_exact::array")]
    center: [f64; 3],
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExponentialRadialSpec {
    density: f64,
    falloff: f64,
    radius: f64,
    #[serde(default)]
    max_radius: Option<f64>,
    #[serde(default, deserialize_with = "crate::serde_exact::array")]
    center: [f64; 3],
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RadialProfileSpec {
    #[serde(default, deserialize_with = "crate::serde_exact::array")]
    center: [f64; 3],
    radii: Vec<f64>,
    densities: Vec<f64>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SumSpec {
    layers: Vec<ModelSpec>,
}

impl TryFrom<ModelSpec> for DensityModel {
    type Error = ModelError;

    fn try_from(spec: ModelSpec) -> Result<Self, ModelError> {
        Ok(match spec {
            ModelSpec::Homogeneous(s) => Homogeneous::new(s.density)?.into(),
            ModelSpec::ExponentialMist(s) => {
                ExponentialMist::with_plane(s.density, s.falloff, DVec3::from(s.up), s.base)?.into()
            }
            ModelSpec::GaussianRadial(s) => {
                GaussianRadial::new(s.density, s.falloff, DVec3::from(s.center))?.into()
            }
            ModelSpec::ExponentialRadial(s) => {
                // The default outer radius is only meaningful once falloff is known valid.
                let max_radius = match s.max_radius {
                    Some(m) => m,
                    None if s.falloff > 0.0 && s.falloff.is_finite() => {
                        ExponentialRadial::default_max_radius(s.radius, s.falloff)
                    }
                    None => f64::INFINITY,
                };
                ExponentialRadial::new(
                    s.density,
                    s.falloff,
                    s.radius,
                    max_radius,
                    DVec3::from(s.center),
                )
                .map_err(|e| match s.max_radius {
                    // Do not blame a field the user did not write when the default fails.
                    None if e.field == "max_radius" => ModelError {
                        field: "radius".into(),
                        ..e
                    },
                    _ => e,
                })?
                .into()
            }
            ModelSpec::RadialProfile(s) => {
                RadialProfile::new(DVec3::from(s.center), s.radii, s.densities)?.into()
            }
            ModelSpec::Sum(s) => {
                let layers = s
                    .layers
                    .into_iter()
                    .enumerate()
                    .map(|(i, layer)| {
                        DensityModel::try_from(layer).map_err(|e| e.within("layers", i))
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                Sum::new(layers)?.into()
            }
        })
    }
}

impl From<DensityModel> for ModelSpec {
    fn from(model: DensityModel) -> Self {
        match model {
            DensityModel::Homogeneous(m) => Self::Homogeneous(HomogeneousSpec {
                density: m.density_value(),
            }),
            DensityModel::ExponentialMist(m) => Self::ExponentialMist(ExponentialMistSpec {
                density: m.density_value(),
                falloff: m.falloff(),
                up: m.up().to_array(),
                base: m.base(),
            }),
            DensityModel::GaussianRadial(m) => Self::GaussianRadial(GaussianRadialSpec {
                density: m.density_value(),
                falloff: m.falloff(),
                center: m.center().to_array(),
            }),
            DensityModel::ExponentialRadial(m) => Self::ExponentialRadial(ExponentialRadialSpec {
                density: m.density_value(),
                falloff: m.falloff(),
                radius: m.radius(),
                max_radius: Some(m.max_radius()),
                center: m.center().to_array(),
            }),
            DensityModel::RadialProfile(m) => Self::RadialProfile(RadialProfileSpec {
                center: m.center().to_array(),
                radii: m.radii().to_vec(),
                densities: m.densities().to_vec(),
            }),
            DensityModel::Sum(m) => Self::Sum(SumSpec {
                layers: m.layers().iter().cloned().map(Self::from).collect(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(json: &str) -> Result<DensityModel, String> {
        serde_json::from_str(json).map_err(|e| e.to_string())
    }

    #[test]
    fn reads_the_documented_example_and_round_trips() {
        let m =
            parse(r#"{"kind":"gaussian_radial","density":3.0,"falloff":200.0,"center":[0,0,0]}"#)
                .unwrap();
        assert_eq!(
            m,
            GaussianRadial::new(3.0, 200.0, DVec3::ZERO).unwrap().into()
        );
        let back: DensityModel = serde_json::from_str(&serde_json::to_string(&m).unwrap()).unwrap();
        assert_eq!(back, m);
    }

    /// A mist over a tilted plane reads back equal to itself, and `scaled` keeps its `up`:
    /// normalising the stored unit vector again changed its low bits (4431 of 10 000 such
    /// round trips compared unequal), and serde_json without its `float_roundtrip`
    /// feature read some shortest decimals back 1 ulp off (the workspace turns it on, for
    /// `aerial depth`'s input too). Directions from a fixed-seed proptest runner.
    #[test]
    fn a_tilted_mist_round_trips_bit_for_bit() {
        use proptest::strategy::{Strategy, ValueTree};
        let mut runner = proptest::test_runner::TestRunner::deterministic();
        let component = -1.0e3..1.0e3f64;
        let strategy = (component.clone(), component.clone(), component);
        for _ in 0..10_000 {
            let (x, y, z) = strategy.new_tree(&mut runner).unwrap().current();
            let Ok(mist) = ExponentialMist::with_plane(0.5, 0.3, DVec3::new(x, y, z), 1.5) else {
                continue; // (a zero vector)
            };
            let m = DensityModel::from(mist);
            let back: DensityModel =
                serde_json::from_str(&serde_json::to_string(&m).unwrap()).unwrap();
            assert_eq!(back, m, "up {:?}", mist.up());
            let DensityModel::ExponentialMist(scaled) = m.scaled(2.0).unwrap() else {
                panic!()
            };
            assert_eq!(scaled.up(), mist.up());
        }
    }

    #[test]
    fn applies_defaults() {
        let m =
            parse(r#"{"kind":"exponential_radial","density":3,"falloff":200,"radius":1}"#).unwrap();
        let DensityModel::ExponentialRadial(m) = m else {
            panic!()
        };
        assert_eq!(m.max_radius(), 1.0 + 40.0 / 200.0);
        let m = parse(r#"{"kind":"exponential_mist","density":1,"falloff":2}"#).unwrap();
        let DensityModel::ExponentialMist(m) = m else {
            panic!()
        };
        assert_eq!((m.up(), m.base()), (DVec3::Z, 0.0));
    }

    #[test]
    fn rejects_unknown_fields_and_kinds() {
        let e = parse(r#"{"kind":"homogeneous","density":1,"colour":2}"#).unwrap_err();
        assert!(e.contains("unknown field `colour`"), "{e}");
        let e = parse(r#"{"kind":"fog","density":1}"#).unwrap_err();
        assert!(e.contains("unknown variant `fog`"), "{e}");
    }

    #[test]
    fn validation_errors_name_the_field_inside_sums() {
        let e = parse(
            r#"{"kind":"sum","layers":[{"kind":"homogeneous","density":1},
                {"kind":"exponential_mist","density":1,"falloff":-2}]}"#,
        )
        .unwrap_err();
        assert!(e.contains("`layers[1].falloff` must be > 0, got -2"), "{e}");
        let e = parse(r#"{"kind":"sum","layers":[]}"#).unwrap_err();
        assert!(e.contains("`layers` must have at least 1"), "{e}");
        let e = parse(r#"{"kind":"exponential_mist","density":1,"falloff":1,"up":[0,0,0]}"#)
            .unwrap_err();
        assert!(e.contains("`up` must be a non-zero vector"), "{e}");
        let e = parse(
            r#"{"kind":"exponential_radial","density":1,"falloff":1,"radius":2,"max_radius":1}"#,
        )
        .unwrap_err();
        assert!(
            e.contains("`max_radius` must be > `radius` (2), got 1"),
            "{e}"
        );
    }
}
