//! Scenes: what to render. A [`Scene`] is read from a TOML scene file (see
//! `docs/scene-format.md`) or taken from the [built-in scenes](builtin), and validated
//! completely before any ray is traced: every error names `file:line:col` and the key.

pub mod builtin;
mod file;
mod values;

pub use file::{SceneError, in_plain_terms};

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
    /// The scene file is larger than [`MAX_SCENE_BYTES`] (or never ends: a device).
    #[error("scene file `{path}` is larger than {max} bytes; a scene is a short text file", max = MAX_SCENE_BYTES)]
    TooLarge {
        /// The file.
        path: PathBuf,
    },
}

/// The largest scene file read: 64 MiB. Scenes are a few kilobytes (a radial profile of
/// 10⁵ samples is ~2 MB); this only keeps a wrong path (`/dev/zero`, a video) from
/// exhausting memory.
pub const MAX_SCENE_BYTES: u64 = 64 << 20;

/// Where a scene name points: a file, or a built-in scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source<'a> {
    /// A scene file at this path.
    File(&'a Path),
    /// The built-in scene of this name.
    Builtin(&'static builtin::Builtin),
}

impl<'a> Source<'a> {
    /// What `name_or_path` names: `builtin:NAME` is always the built-in; otherwise an
    /// existing file (not a folder) is read as a file, else a built-in's name is the
    /// built-in.
    ///
    /// # Errors
    /// [`LoadError::Io`] for an unknown `builtin:` name, or a name that is neither a file
    /// nor a built-in (listing the built-ins).
    pub fn of(name_or_path: &'a str) -> Result<Self, LoadError> {
        let unknown = |path: &str, what: &str| LoadError::Io {
            path: PathBuf::from(path),
            source: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!(
                    "{what} (built-ins: {})",
                    builtin::SCENES
                        .iter()
                        .map(|s| s.name)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ),
        };
        if let Some(name) = name_or_path.strip_prefix("builtin:") {
            return builtin::find(name)
                .map(Source::Builtin)
                .ok_or_else(|| unknown(name_or_path, "not a built-in scene"));
        }
        let path = Path::new(name_or_path);
        if path.is_file() {
            return Ok(Source::File(path));
        }
        if let Some(b) = builtin::find(name_or_path) {
            return Ok(Source::Builtin(b));
        }
        if path.exists() {
            // A folder or a device: let reading it say why it is not a scene.
            return Ok(Source::File(path));
        }
        Err(unknown(
            name_or_path,
            "no such file, and not a built-in scene",
        ))
    }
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
        Ok(Self::load_with(path, &mut |_| true)?.expect("a hook that goes on"))
    }

    /// The text of a scene file, at most [`MAX_SCENE_BYTES`].
    fn read_source(path: &Path) -> Result<String, LoadError> {
        use std::io::Read;
        let io = |source| LoadError::Io {
            path: path.to_owned(),
            source,
        };
        let file = std::fs::File::open(path).map_err(io)?;
        let mut bytes = Vec::new();
        file.take(MAX_SCENE_BYTES + 1)
            .read_to_end(&mut bytes)
            .map_err(io)?;
        if bytes.len() as u64 > MAX_SCENE_BYTES {
            return Err(LoadError::TooLarge {
                path: path.to_owned(),
            });
        }
        String::from_utf8(bytes).map_err(|e| {
            let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
            let line = valid.iter().filter(|&&b| b == b'\n').count() + 1;
            let column = valid.iter().rev().take_while(|&&b| b != b'\n').count() + 1;
            LoadError::Io {
                path: path.to_owned(),
                source: std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    format!("not valid UTF-8 at line {line}, byte {column} of the line"),
                ),
            }
        })
    }

    /// [`Scene::load`], calling `before_building` with the file's image settings before
    /// the slow part (terrains, transmittance tables) is built; `Ok(None)` if it returns
    /// `false` (a caller's own check failed: the caller says why).
    ///
    /// # Errors
    /// As [`Scene::load`].
    pub fn load_with(
        path: &Path,
        before_building: &mut dyn FnMut(&ImageSettings) -> bool,
    ) -> Result<Option<Self>, LoadError> {
        let source = Self::read_source(path)?;
        Ok(file::parse_with(
            &source,
            &path.display().to_string(),
            before_building,
        )?)
    }

    /// A scene named like a built-in (`landscape`, or `builtin:landscape` whatever files
    /// there are) or a path to a TOML file (see [`Source::of`]).
    ///
    /// # Errors
    /// [`LoadError`]; an unknown name that is not a file either is reported as a missing
    /// file, listing the built-ins.
    pub fn open(name_or_path: &str) -> Result<Self, LoadError> {
        Ok(Self::open_with(name_or_path, &mut |_| true)?.expect("a hook that goes on"))
    }

    /// [`Scene::open`] with [`Scene::load_with`]'s hook, for files and built-ins alike.
    ///
    /// # Errors
    /// As [`Scene::open`].
    pub fn open_with(
        name_or_path: &str,
        before_building: &mut dyn FnMut(&ImageSettings) -> bool,
    ) -> Result<Option<Self>, LoadError> {
        Source::of(name_or_path)?.open_with(before_building)
    }
}

impl Source<'_> {
    /// The scene this names, with [`Scene::load_with`]'s hook (for a caller that resolved
    /// the name once, to say which it took).
    ///
    /// # Errors
    /// As [`Scene::load`] or [`Builtin::scene`](builtin::Builtin::scene).
    pub fn open_with(
        self,
        before_building: &mut dyn FnMut(&ImageSettings) -> bool,
    ) -> Result<Option<Scene>, LoadError> {
        match self {
            Source::File(path) => Scene::load_with(path, before_building),
            Source::Builtin(b) => Ok(b.scene_with(before_building)?),
        }
    }
}
