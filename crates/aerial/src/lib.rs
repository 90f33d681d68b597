//! # aerial
//!
//! Atmospheric models after Musgrave, Gritz & Worley, "Atmospheric Models" (chapter 18 of
//! *Texturing & Modeling: A Procedural Approach*), with the chapter's misprints corrected and
//! its numerics taken to full double precision.
//!
//! The crate is organised by the chapter's three elements:
//!
//! 1. [`density`] — *where the air is*: density models σ(x) ≥ 0 (extinction per unit length).
//! 2. [`depth`] — *how much air a ray crosses*: optical depth τ = ∫ σ(o + t·d) dt, exact in
//!    closed form where the model allows it, and for every model by an integrator whose
//!    transmittance is certified within ε ([`depth::bounded`], which also returns the
//!    certified interval itself).
//! 3. [`scatter`] — *what the air does to colour*: Beer's law T = e^(−τ), the chapter's
//!    "minimal Rayleigh" RGB haze, its shadowed single scattering (the ray-marched
//!    volume shader of Figure 18.6, with an error-controlled step rule beside the
//!    chapter's), a physical Rayleigh + Mie + ozone sky in physical units, and a
//!    precomputed transmittance table for the light's way through radial atmospheres.
//!
//! Beside them: [`lanes`], `exp` and erfcx for arrays of values at once (erfcx on
//! [0, 8) only: [`special::erfcx`] is the scalar one for every x), for the batched forms
//! of the depths (many camera rays from one origin, e.g.
//! [`MistFromOrigin`](depth::MistFromOrigin)); [`special`], the erf family. The
//! chapter's misprints and their corrections are listed in the repository's
//! `docs/errata.md`.
//!
//! Features (both default): `serde`, the models' and the physical sky's serialised shapes
//! (checked on reading as their constructors check); `parallel`, the transmittance table
//! built on rayon's pool (without it, on the calling thread: the same table).
//!
//! Conventions: right-handed world, z up; all maths in `f64`; a [`Ray`] has a unit direction
//! and `t` is distance along it; colours are linear RGB. Units are the caller's own: a
//! density is per unit length, a falloff per unit length (or per unit length squared for the
//! Gaussian), and τ is dimensionless.
//!
//! ```
//! use aerial::{density::{DensityModel, ExponentialMist}, Ray};
//! use glam::DVec3;
//!
//! let mist = DensityModel::from(ExponentialMist::new(0.02, 0.5)?);
//! let ray = Ray::new(DVec3::new(0.0, 0.0, 1.0), DVec3::new(0.0, 1.0, 0.0))?;
//! // Horizontal ray at altitude 1 through σ = 0.02·e^(−0.5·z): τ = 0.02·e^(−0.5)·100.
//! let tau = mist.closed_form_optical_depth(&ray, 100.0)?;
//! assert!((tau - 2.0 * (-0.5f64).exp()).abs() < 1e-15);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![forbid(unsafe_code)]
// `!(a > b)` is used on purpose: it is true when either side is NaN, which is how the
// validators and integrators reject NaN input without a separate test.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
#![warn(missing_docs)]

pub mod density;
pub mod depth;
pub mod lanes;
mod number;
mod ray;
pub mod scatter;
#[cfg(feature = "serde")]
pub mod serde_exact;
pub mod special;

pub use glam::DVec3;
pub use ray::{Ray, RayError, try_normalize};

/// The README's library example, compiled and run as a doctest so that it stays true.
#[doc = include_str!("../../../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
