//! # aerial-render
//!
//! A small ray tracer that puts the [`aerial`] atmospheric models to work on the chapter's
//! scenes. Like pbrt, it keeps its parts apart: [`shapes`] (what rays hit), lights,
//! the camera, the atmosphere integrator that applies the `aerial` models along each camera
//! ray, the film, and scene files that describe all of them.

#![forbid(unsafe_code)]

pub mod fractal;
pub mod shapes;

/// Linear RGB colour (Rec. 709 primaries).
pub type Rgb = aerial::scatter::Rgb;
