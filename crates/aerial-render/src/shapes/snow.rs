//! The rock-and-snow colouring shared by the fractal terrain and the relief planet.

use crate::Rgb;

/// Width (degrees) of the soft transition from snow to rock around the snow slope.
pub(crate) const SNOW_SLOPE_BLEND_DEG: f64 = 10.0;

/// A field out of range: its name, the rule it breaks and the offending value.
pub(crate) type Bad = (&'static str, &'static str, f64);

fn check(ok: bool, field: &'static str, rule: &'static str, value: f64) -> Result<(), Bad> {
    if ok {
        Ok(())
    } else {
        Err((field, rule, value))
    }
}

/// An albedo: every component in [0, 1].
pub(crate) fn colour(c: [f64; 3], field: &'static str) -> Result<Rgb, Bad> {
    for v in c {
        check(
            (0.0..=1.0).contains(&v),
            field,
            "components must be in [0, 1]",
            v,
        )?;
    }
    Ok(Rgb::from(c))
}

/// `rock` below the snow line and `snow` above it, blended by a smoothstep of width
/// `blend` (scene units) centred on `line`, with faces steeper than `slope` degrees from
/// the local horizontal kept rock (a 10° soft transition centred there; 90 disables it).
#[derive(Clone, Copy, Debug)]
pub(crate) struct SnowCover {
    rock: Rgb,
    snow: Rgb,
    line: f64,
    blend: f64,
    slope: f64,
}

impl SnowCover {
    /// Checks the fields in this order: `rock`, `snow` (albedos), `snow_line` (finite),
    /// `snow_blend` (finite, ≥ 0), `snow_slope` (in (0, 90]).
    pub(crate) fn new(
        rock: [f64; 3],
        snow: [f64; 3],
        line: f64,
        blend: f64,
        slope: f64,
    ) -> Result<Self, Bad> {
        let rock = colour(rock, "rock")?;
        let snow = colour(snow, "snow")?;
        check(line.is_finite(), "snow_line", "must be finite", line)?;
        check(
            blend.is_finite() && blend >= 0.0,
            "snow_blend",
            "must be finite and ≥ 0",
            blend,
        )?;
        check(
            slope > 0.0 && slope <= 90.0,
            "snow_slope",
            "must be in (0, 90] degrees",
            slope,
        )?;
        Ok(Self {
            rock,
            snow,
            line,
            blend,
            slope,
        })
    }

    /// The albedo at `height` (scene units, measured as `line` is) on ground whose unit
    /// normal has cosine `cos_slope` with the local vertical.
    pub(crate) fn albedo(&self, height: f64, cos_slope: f64) -> Rgb {
        let half = 0.5 * self.blend;
        let by_height = smoothstep(self.line - half, self.line + half, height);
        let by_slope = if self.slope >= 90.0 {
            1.0
        } else {
            let slope = cos_slope.clamp(-1.0, 1.0).acos().to_degrees();
            let half = 0.5 * SNOW_SLOPE_BLEND_DEG;
            1.0 - smoothstep(self.slope - half, self.slope + half, slope)
        };
        self.rock.lerp(self.snow, by_height * by_slope)
    }
}

/// 0 below `e0`, 1 above `e1`, the cubic smoothstep between (a step at `e0` when
/// `e1 ≤ e0`).
pub(crate) fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    if e1 <= e0 {
        return if x >= e0 { 1.0 } else { 0.0 };
    }
    let s = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smoothstep_limits() {
        assert_eq!(smoothstep(1.0, 3.0, 0.0), 0.0);
        assert_eq!(smoothstep(1.0, 3.0, 2.0), 0.5);
        assert_eq!(smoothstep(1.0, 3.0, 9.0), 1.0);
        assert_eq!(smoothstep(1.0, 1.0, 0.999), 0.0);
        assert_eq!(smoothstep(1.0, 1.0, 1.0), 1.0);
    }
}
