//! Scenes: what to render. A [`Scene`] is read from a TOML scene file (see
//! `docs/scene-format.md`) or taken from the [built-in scenes](builtin), and validated
//! completely before any ray is traced: every error names `file:line:col` and the key.

pub mod builtin;
mod file;
mod values;

pub use file::SceneError;

use crate::Rgb;
use crate::atmosphere::Atmosphere;
use crate::light::DistantLight;
use crate::shapes::Aggregate;
use aerial::DVec3;
use std::path::{Path, PathBuf};

/// Image settings: size, sampling, exposure, output file.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageSettings {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Samples per pixel (stratified and jittered; 1 = the pixel centre).
    pub samples: u32,
    /// Linear scale applied to the final colour.
    pub exposure: f64,
    /// Where to write the picture when the command line does not say (`-o` wins).
    pub output: Option<PathBuf>,
    /// Seed of the per-pixel sample jitter.
    pub seed: u64,
}

impl Default for ImageSettings {
    fn default() -> Self {
        Self {
            width: 640,
            height: 360,
            samples: 4,
            exposure: 1.0,
            output: None,
            seed: 0,
        }
    }
}

/// The camera's placement (the image size completes it into a [`Camera`](crate::camera::Camera)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Eye point.
    pub position: DVec3,
    /// A point the camera looks at.
    pub look_at: DVec3,
    /// Up direction (need not be orthogonal to the view).
    pub up: DVec3,
    /// Vertical field of view, degrees.
    pub fov: f64,
}

/// A scene ready to render.
pub struct Scene {
    /// Where it came from: a file path or `builtin:NAME`.
    pub name: String,
    /// Image settings.
    pub image: ImageSettings,
    /// Camera placement.
    pub view: View,
    /// Colour of rays that hit nothing, before the atmosphere acts.
    pub background: Rgb,
    /// Ambient irradiance added to every surface.
    pub ambient: Rgb,
    /// Distant lights.
    pub lights: Vec<DistantLight>,
    /// Surfaces, with their bounding-volume hierarchy.
    pub objects: Aggregate,
    /// Atmospheres, applied in order (the first nearest the surface).
    pub atmospheres: Vec<Atmosphere>,
}

impl std::fmt::Debug for Scene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scene")
            .field("name", &self.name)
            .field("image", &self.image)
            .field("view", &self.view)
            .field("lights", &self.lights.len())
            .field("objects", &self.objects.len())
            .field("atmospheres", &self.atmospheres.len())
            .finish()
    }
}

/// Why a scene could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The scene file could not be read.
    #[error("could not read scene file `{path}`: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The scene file is wrong.
    #[error("{0}")]
    Scene(#[from] SceneError),
}

impl Scene {
    /// Reads a scene from TOML text; `file` names it in error messages.
    ///
    /// # Errors
    /// [`SceneError`] naming `file:line:col`, the key and what is wrong.
    pub fn from_toml(source: &str, file: &str) -> Result<Self, SceneError> {
        file::parse(source, file)
    }

    /// Reads a scene file.
    ///
    /// # Errors
    /// [`LoadError`].
    pub fn load(path: &Path) -> Result<Self, LoadError> {
        let source = std::fs::read_to_string(path).map_err(|source| LoadError::Io {
            path: path.to_owned(),
            source,
        })?;
        Ok(Self::from_toml(&source, &path.display().to_string())?)
    }

    /// A scene named like a built-in (`landscape`) or a path to a TOML file: an argument
    /// that names an existing file is read as one, otherwise as a built-in name.
    ///
    /// # Errors
    /// [`LoadError`]; an unknown name that is not a file either is reported as a missing
    /// file, listing the built-ins.
    pub fn open(name_or_path: &str) -> Result<Self, LoadError> {
        let path = Path::new(name_or_path);
        if !path.exists() {
            if let Some(b) = builtin::find(name_or_path) {
                return Ok(b.scene()?);
            }
            return Err(LoadError::Io {
                path: path.to_owned(),
                source: std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    format!(
                        "no such file, and not a built-in scene (built-ins: {})",
                        builtin::SCENES
                            .iter()
                            .map(|s| s.name)
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ),
            });
        }
        Self::load(path)
    }
}
