//! Fixed-length arrays of numbers read with their length checked at both ends (feature
//! `serde`).
//!
//! serde's own `[f64; N]` (and glam's `DVec3`) read the first N elements and leave the
//! rest to the format; JSON refuses what is left, but `toml` drops it, so
//! `color = [1, 1, 1, "x"]` read as `[1, 1, 1]`. Every fixed-length field of this crate's
//! serialised shapes is read through these functions instead (`#[serde(deserialize_with
//! = "aerial::serde_exact::vec3")]`), which refuse a longer array as serde refuses a
//! shorter one: "invalid length 4, expected an array of length 3". A renderer with its
//! own scene types can use them the same way.

use glam::DVec3;
use serde::de::{Deserializer, Error, IgnoredAny, SeqAccess, Visitor};
use std::fmt;
use std::marker::PhantomData;

struct Exactly<const N: usize>(PhantomData<[f64; N]>);

impl<'de, const N: usize> Visitor<'de> for Exactly<N> {
    type Value = [f64; N];

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "an array of length {N}")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[f64; N], A::Error> {
        let mut out = [0.0; N];
        for (i, slot) in out.iter_mut().enumerate() {
            *slot = seq
                .next_element()?
                .ok_or_else(|| A::Error::invalid_length(i, &self))?;
        }
        // Count what is left (of any type) so that the message gives the whole length.
        let mut length = N;
        while seq.next_element::<IgnoredAny>()?.is_some() {
            length += 1;
        }
        if length == N {
            Ok(out)
        } else {
            Err(A::Error::invalid_length(length, &self))
        }
    }
}

/// Exactly `N` numbers.
///
/// # Errors
/// The format's error for a value that is not an array or an element that is not a
/// number; serde's `invalid_length` for an array of any other length.
pub fn array<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
    d.deserialize_tuple(N, Exactly::<N>(PhantomData))
}

/// Exactly three numbers, as a vector (a point, a direction or an RGB colour).
///
/// # Errors
/// As [`array()`].
pub fn vec3<'de, D: Deserializer<'de>>(d: D) -> Result<DVec3, D::Error> {
    array::<D, 3>(d).map(DVec3::from)
}

/// [`vec3`] for an optional field (`#[serde(default, deserialize_with = ...)]`): a field
/// written is read as [`vec3`] reads it.
///
/// # Errors
/// As [`array()`].
pub fn option_vec3<'de, D: Deserializer<'de>>(d: D) -> Result<Option<DVec3>, D::Error> {
    vec3(d).map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize, Debug)]
    struct Holder {
        #[serde(deserialize_with = "vec3")]
        v: DVec3,
    }

    /// serde_json refuses trailing elements by itself; these functions must agree with it
    /// on every length, and keep the values of an exact one.
    #[test]
    fn lengths_other_than_three_are_refused_as_serde_json_refuses_them() {
        let ok: Holder = serde_json::from_str(r#"{"v": [1, 2.5, -3]}"#).unwrap();
        assert_eq!(ok.v, DVec3::new(1.0, 2.5, -3.0));
        for bad in ["[]", "[1]", "[1, 2]", "[1, 2, 3, 4]", r#"[1, 2, 3, "x"]"#] {
            let ours = serde_json::from_str::<Holder>(&format!(r#"{{"v": {bad}}}"#));
            let theirs = serde_json::from_str::<[f64; 3]>(bad);
            assert!(ours.is_err() && theirs.is_err(), "{bad}: {ours:?}");
        }
        let long = serde_json::from_str::<Holder>(r#"{"v": [1, 2, 3, 4, 5]}"#).unwrap_err();
        assert!(
            long.to_string()
                .contains("invalid length 5, expected an array of length 3"),
            "{long}"
        );
    }
}
