//! Deterministic per-pixel random numbers and stratified sample positions.
//!
//! Every pixel seeds its own generator from (scene seed, x, y), so a pixel's samples do
//! not depend on which thread renders it or in what order: output is byte-identical
//! whatever the thread count.

/// SplitMix64 step: a well-mixed 64-bit hash of its input.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A small counter-based generator (SplitMix64), seeded per pixel.
#[derive(Clone, Debug)]
pub struct PixelRng {
    state: u64,
}

impl PixelRng {
    /// The generator of pixel (`x`, `y`) under `seed`, with `stream` separating uses
    /// (sample jitter, dither).
    pub fn new(seed: u64, x: u32, y: u32, stream: u64) -> Self {
        let key = (u64::from(x) << 32) | u64::from(y);
        Self {
            state: mix64(mix64(seed ^ mix64(stream)) ^ key),
        }
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        mix64(self.state)
    }

    /// Uniform in [0, 1).
    #[inline]
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// The stratification grid for `n` samples: `(columns, rows)` with columns·rows = n and the
/// grid as square as n's divisors allow (n = 6 → 3×2, n = 7 → 7×1).
pub fn strata(n: u32) -> (u32, u32) {
    let n = n.max(1);
    let mut rows = (f64::from(n).sqrt()) as u32;
    while rows > 1 && !n.is_multiple_of(rows) {
        rows -= 1;
    }
    let rows = rows.max(1);
    (n / rows, rows)
}

/// Sample `i` of `n` within a pixel, as an offset in [0, 1)²: one jittered point per
/// stratum; a single sample sits at the pixel centre.
#[inline]
pub fn sample_offset(i: u32, (cols, rows): (u32, u32), rng: &mut PixelRng) -> (f64, f64) {
    if cols * rows == 1 {
        return (0.5, 0.5);
    }
    let (cx, cy) = (i % cols, i / cols);
    (
        (f64::from(cx) + rng.next_f64()) / f64::from(cols),
        (f64::from(cy) + rng.next_f64()) / f64::from(rows),
    )
}

/// A direction drawn uniformly over the unit sphere (z uniform in [−1, 1], the azimuth
/// uniform): for tests.
#[cfg(test)]
pub(crate) fn random_unit(rng: &mut PixelRng) -> aerial::DVec3 {
    let z = 2.0 * rng.next_f64() - 1.0;
    let phi = std::f64::consts::TAU * rng.next_f64();
    let s = (1.0 - z * z).sqrt();
    aerial::DVec3::new(s * phi.cos(), s * phi.sin(), z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strata_are_as_square_as_possible() {
        assert_eq!(strata(1), (1, 1));
        assert_eq!(strata(4), (2, 2));
        assert_eq!(strata(6), (3, 2));
        assert_eq!(strata(7), (7, 1));
        assert_eq!(strata(16), (4, 4));
    }

    #[test]
    fn one_sample_per_stratum() {
        let grid = strata(16);
        let mut rng = PixelRng::new(7, 3, 4, 0);
        let mut seen = [false; 16];
        for i in 0..16 {
            let (u, v) = sample_offset(i, grid, &mut rng);
            assert!((0.0..1.0).contains(&u) && (0.0..1.0).contains(&v));
            let cell = (v * 4.0) as usize * 4 + (u * 4.0) as usize;
            assert!(!seen[cell]);
            seen[cell] = true;
        }
    }

    #[test]
    fn generators_depend_on_pixel_not_on_order() {
        let a: Vec<u64> = (0..4)
            .map({
                let mut r = PixelRng::new(1, 10, 20, 0);
                move |_| r.next_u64()
            })
            .collect();
        let mut r = PixelRng::new(1, 10, 20, 0);
        assert_eq!(a, (0..4).map(|_| r.next_u64()).collect::<Vec<_>>());
        assert_ne!(PixelRng::new(1, 10, 21, 0).next_u64(), a[0]);
        assert_ne!(PixelRng::new(1, 20, 10, 0).next_u64(), a[0]);
    }
}
