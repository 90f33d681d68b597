//! # aerial-render
//!
//! A small ray tracer that puts the [`aerial`] atmospheric models to work on the chapter's
//! scenes. Like pbrt, it keeps its parts apart: [`shapes`] (what rays hit), [`light`]s,
//! the [`camera`], the [`atmosphere`] that applies the `aerial` models along each camera
//! ray, the [`render`] loop and its film, [`output`] files, and [`scene`] files that
//! describe all of them.
//!
//! ```
//! use aerial_render::{render::RenderOptions, scene::builtin};
//!
//! let mut scene = builtin::find("planes").unwrap().scene()?;
//! scene.image.width = 32;
//! scene.image.height = 18;
//! let (film, stats) = scene.render(&RenderOptions::default())?;
//! assert_eq!(film.pixels.len(), 32 * 18);
//! assert_eq!(stats.camera_rays, 32 * 18 * u64::from(scene.image.samples));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod atmosphere;
pub mod camera;
pub mod fractal;
pub mod light;
pub mod output;
pub mod render;
pub mod sampler;
pub mod scene;
pub mod shapes;

/// Linear RGB colour (Rec. 709 primaries).
pub type Rgb = aerial::scatter::Rgb;

/// `v` normalised: glam's `try_normalize` (the bits every picture was made with) where
/// |v|² is well inside the normal range, and [`aerial::try_normalize`] beyond it (glam
/// refuses |v| above ~10¹⁵⁴ as zero, and below ~10⁻¹⁵⁴ its |v|² is subnormal or zero:
/// a few bits, or none, of the length); `None` only for a zero or non-finite `v`.
#[inline]
pub(crate) fn normalized(v: aerial::DVec3) -> Option<aerial::DVec3> {
    if (1e-290..=1e290).contains(&v.length_squared()) {
        v.try_normalize()
    } else {
        aerial::try_normalize(v)
    }
}
