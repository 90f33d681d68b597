//! `aerial render`: render a scene file or a built-in scene to PNG or EXR.

use aerial_render::output::write_image;
use aerial_render::render::RenderOptions;
use aerial_render::scene::{Scene, builtin};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `aerial render`.
#[derive(clap::Args, Debug, Default)]
pub struct RenderArgs {
    /// A scene file (TOML) or the name of a built-in scene (`aerial scenes` lists them).
    #[arg(default_value = builtin::DEFAULT)]
    pub scene: String,
    /// Output file: .png (8-bit sRGB, dithered) or .exr (linear float). Default: the
    /// scene's `image.output`, else `aerial.png`.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Image width in pixels (overrides the scene).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub width: Option<u32>,
    /// Image height in pixels (overrides the scene).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub height: Option<u32>,
    /// Samples per pixel (overrides the scene).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub samples: Option<u32>,
    /// Render threads (default: one per core).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
}

impl RenderArgs {
    /// What `aerial` with no arguments does: the default scene to `aerial.png`.
    pub fn default_render() -> Self {
        Self {
            scene: builtin::DEFAULT.to_owned(),
            ..Self::default()
        }
    }
}

/// Runs `aerial render`; messages go to stderr.
pub fn run(args: RenderArgs) -> ExitCode {
    match render(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("aerial render: {message}");
            ExitCode::FAILURE
        }
    }
}

fn render(args: RenderArgs) -> Result<(), String> {
    let mut scene = Scene::open(&args.scene).map_err(|e| e.to_string())?;
    if let Some(w) = args.width {
        scene.image.width = w;
    }
    if let Some(h) = args.height {
        scene.image.height = h;
    }
    if let Some(s) = args.samples {
        scene.image.samples = s;
    }
    let output = args
        .output
        .or_else(|| scene.image.output.clone())
        .unwrap_or_else(|| PathBuf::from("aerial.png"));
    // Fail on a bad file name before spending the render time.
    aerial_render::output::Format::of(&output).map_err(|e| e.to_string())?;

    let (w, h, spp) = (scene.image.width, scene.image.height, scene.image.samples);
    let bar = if std::io::stderr().is_terminal() {
        let bar = ProgressBar::with_draw_target(
            Some(u64::from(w) * u64::from(h)),
            ProgressDrawTarget::stderr(),
        );
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} {wide_bar} {percent:>3}% {elapsed_precise} (eta {eta})",
            )
            .expect("valid template"),
        );
        bar
    } else {
        ProgressBar::hidden()
    };
    let progress = |pixels: u64| bar.inc(pixels);
    let options = RenderOptions {
        threads: args.threads.map(|t| t as usize),
        progress: Some(&progress),
    };
    let (film, stats) = scene.render(&options).map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    write_image(&film, &output).map_err(|e| e.to_string())?;
    eprintln!(
        "{}: {w}×{h}, {spp} sample{} per pixel, in {:.2} s: {} rays ({:.2} M rays/s) → {}",
        scene.name,
        if spp == 1 { "" } else { "s" },
        stats.elapsed.as_secs_f64(),
        stats.rays(),
        stats.rays_per_second() / 1e6,
        output.display()
    );
    Ok(())
}
