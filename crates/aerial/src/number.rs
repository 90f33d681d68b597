//! Numbers as error messages write them.

use std::fmt;

/// `x` for a reader: positional where that is short (0, and 10⁻⁴ ≤ |x| < 10¹⁵: `0.5`,
/// `-12`, `0.0001`), in scientific notation otherwise (`1e-7`, `1e300`), where Rust's `{}`
/// writes every digit (`0.0000001`, 1e300 as 301 digits). Either way the shortest digits
/// that read back as `x`; NaN and the infinities as Rust writes them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Short(pub f64);

impl fmt::Display for Short {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        let magnitude = x.abs();
        if x == 0.0 || !x.is_finite() || (1e-4..1e15).contains(&magnitude) {
            write!(f, "{x}")
        } else {
            write!(f, "{x:e}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Short;

    #[test]
    fn short_numbers_read_back_as_themselves() {
        for (x, written) in [
            (0.5, "0.5"),
            (-12.0, "-12"),
            (1e-4, "0.0001"),
            (1e-7, "1e-7"),
            (-2.5e-30, "-2.5e-30"),
            (1e300, "1e300"),
            (123456789012345.0, "123456789012345"),
            (1e15, "1e15"),
            (0.0, "0"),
            (f64::INFINITY, "inf"),
        ] {
            let s = Short(x).to_string();
            assert_eq!(s, written);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{s}");
        }
        assert_eq!(Short(f64::NAN).to_string(), "NaN");
    }
}
