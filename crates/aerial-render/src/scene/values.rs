//! Scene-file value types that validate themselves while being read, so that a bad value
//! is reported at its own line and column.

use aerial::DVec3;
use serde::Deserialize;
use serde::de::{Deserializer, Error};

fn fmt3(v: [f64; 3]) -> String {
    format!("[{}, {}, {}]", v[0], v[1], v[2])
}

/// A point or vector with finite components.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Finite3(pub DVec3);

impl<'de> Deserialize<'de> for Finite3 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v: [f64; 3] = aerial::serde_exact::array(d)?;
        if v.iter().all(|c| c.is_finite()) {
            Ok(Self(DVec3::from(v)))
        } else {
            Err(D::Error::custom(format!(
                "must have finite components, got {}",
                fmt3(v)
            )))
        }
    }
}

/// A non-zero vector with finite components (a direction; not normalised here).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Direction(pub DVec3);

impl<'de> Deserialize<'de> for Direction {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let Finite3(v) = Finite3::deserialize(d)?;
        if crate::normalized(v).is_some() {
            Ok(Self(v))
        } else {
            Err(D::Error::custom(format!(
                "must be a non-zero vector, got {}",
                fmt3(v.to_array())
            )))
        }
    }
}

/// A linear RGB colour, finite and ≥ 0 in every channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Color(pub DVec3);

impl<'de> Deserialize<'de> for Color {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v: [f64; 3] = aerial::serde_exact::array(d)?;
        if v.iter().all(|c| c.is_finite() && *c >= 0.0) {
            Ok(Self(DVec3::from(v)))
        } else {
            Err(D::Error::custom(format!(
                "must be a colour with finite channels ≥ 0, got {}",
                fmt3(v)
            )))
        }
    }
}

/// A diffuse albedo: linear RGB in [0, 1] per channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Albedo(pub DVec3);

impl<'de> Deserialize<'de> for Albedo {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v: [f64; 3] = aerial::serde_exact::array(d)?;
        if v.iter().all(|c| (0.0..=1.0).contains(c)) {
            Ok(Self(DVec3::from(v)))
        } else {
            Err(D::Error::custom(format!(
                "must be an albedo with every channel in [0, 1], got {}",
                fmt3(v)
            )))
        }
    }
}

/// A finite number.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Finite(pub f64);

impl<'de> Deserialize<'de> for Finite {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = f64::deserialize(d)?;
        if v.is_finite() {
            Ok(Self(v))
        } else {
            Err(D::Error::custom(format!(
                "must be a finite number, got {v}"
            )))
        }
    }
}

/// A finite number > 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Positive(pub f64);

impl<'de> Deserialize<'de> for Positive {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = f64::deserialize(d)?;
        if v.is_finite() && v > 0.0 {
            Ok(Self(v))
        } else {
            Err(D::Error::custom(format!(
                "must be a finite number > 0, got {v}"
            )))
        }
    }
}

/// A finite number ≥ 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NonNegative(pub f64);

impl<'de> Deserialize<'de> for NonNegative {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = f64::deserialize(d)?;
        if v.is_finite() && v >= 0.0 {
            Ok(Self(v + 0.0))
        } else {
            Err(D::Error::custom(format!(
                "must be a finite number ≥ 0, got {v}"
            )))
        }
    }
}

/// An integer in `MIN..=MAX`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Count<const MIN: u32, const MAX: u32>(pub u32);

impl<'de, const MIN: u32, const MAX: u32> Deserialize<'de> for Count<MIN, MAX> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = i64::deserialize(d)?;
        if (i64::from(MIN)..=i64::from(MAX)).contains(&v) {
            Ok(Self(v as u32))
        } else {
            Err(D::Error::custom(format!(
                "must be an integer from {MIN} to {MAX}, got {v}"
            )))
        }
    }
}
