//! The built-in scenes: the chapter's figures, as TOML embedded in the binary.

use super::{Scene, SceneError};

/// A built-in scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Builtin {
    /// Its name on the command line.
    pub name: &'static str,
    /// One line about it.
    pub about: &'static str,
    /// The scene file.
    pub toml: &'static str,
}

impl Builtin {
    /// The scene, read from its embedded TOML.
    ///
    /// # Errors
    /// Only if the embedded file is broken (the tests read every built-in).
    pub fn scene(&self) -> Result<Scene, SceneError> {
        Scene::from_toml(self.toml, &format!("builtin:{}", self.name))
    }

    /// [`Builtin::scene`] with [`Scene::load_with`]'s hook.
    ///
    /// # Errors
    /// As [`Builtin::scene`].
    pub fn scene_with(
        &self,
        before_building: &mut dyn FnMut(&super::ImageSettings) -> bool,
    ) -> Result<Option<Scene>, SceneError> {
        super::file::parse_with(
            self.toml,
            &format!("builtin:{}", self.name),
            before_building,
        )
    }
}

/// The name of the scene rendered when none is given.
pub const DEFAULT: &str = "landscape";

/// [`DEFAULT`] as the command line names it whatever files there are:
/// `builtin:landscape`.
pub const DEFAULT_SOURCE: &str = "builtin:landscape";

/// Every built-in scene, the default first.
pub const SCENES: &[Builtin] = &[
    Builtin {
        name: "landscape",
        about: "Figures 18.2/18.3: fractal mountains with snow in exponential mist; distant white peaks redden, dark slopes turn blue",
        toml: include_str!("../../scenes/landscape.toml"),
    },
    Builtin {
        name: "planes",
        about: "Figure 18.5: a black and a white wall receding into exponential mist; black turns blue, white orange",
        toml: include_str!("../../scenes/planes.toml"),
    },
    Builtin {
        name: "planet",
        about: "Figure 18.4: a planet seen from space in a radial Gaussian atmosphere, colour perspective toward the limb",
        toml: include_str!("../../scenes/planet.toml"),
    },
    Builtin {
        name: "mandala",
        about: "Figure 18.1: no light at all; planetary atmospheres with the extinction order reversed, a red-gold haze",
        toml: include_str!("../../scenes/mandala.toml"),
    },
    Builtin {
        name: "planet-shadowed",
        about: "Figure 18.6: an e^(-r) atmosphere around a planet with mountains, ray-marched with shadowed single scattering; the planet and its mountains shadow the air",
        toml: include_str!("../../scenes/planet-shadowed.toml"),
    },
    Builtin {
        name: "sunset",
        about: "The physical sky (Rayleigh + Mie + ozone, preset earth) from 50 m up, the sun 2° above the horizon: blue zenith, reddened sun and horizon",
        toml: include_str!("../../scenes/sunset.toml"),
    },
    Builtin {
        name: "earth-from-space",
        about: "The physical sky seen from 1000 km up at the limb across the terminator: blue limb, reddened terminator band, dark night side, over a relief planet with seas",
        toml: include_str!("../../scenes/earth-from-space.toml"),
    },
    Builtin {
        name: "godrays",
        about: "A low sun behind fractal mountains: shafts of light and shadow in the mist (shadowed single scattering with error-controlled steps)",
        toml: include_str!("../../scenes/godrays.toml"),
    },
];

/// The built-in scene called `name`.
pub fn find(name: &str) -> Option<&'static Builtin> {
    SCENES.iter().find(|s| s.name == name)
}
