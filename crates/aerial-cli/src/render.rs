//! `aerial render`: render a scene file or a built-in scene to PNG or EXR.

use aerial_render::output::{OutputError, check_writable, write_image_unless};
use aerial_render::render::{RenderError, RenderOptions};
use aerial_render::scene::{Scene, builtin};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

/// Default of `--max-pixels`: an 8192×8192 picture (about 2 GB while rendering).
pub const MAX_PIXELS: u64 = 8192 * 8192;
/// Default of `--max-rays`: width × height × samples camera rays (hours on a few cores).
pub const MAX_RAYS: u64 = 10_000_000_000;

/// Set by SIGINT/SIGTERM/SIGHUP; the render checks it before every pixel.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Whether the scene is still being read and prepared (its tables built), which checks no
/// flag: a signal then ends the process at once (nothing is written yet).
static PREPARING: AtomicBool = AtomicBool::new(true);

/// Exit status of a usage or input error (bad flags, bad scene file, a request over a limit).
pub const EXIT_USAGE: u8 = 2;
/// Exit status of a render stopped by a signal.
pub const EXIT_INTERRUPTED: u8 = 130;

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
    /// Refuse pictures of more than this many pixels (width × height), before any work.
    #[arg(long, default_value_t = MAX_PIXELS, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_pixels: u64,
    /// Refuse renders of more than this many camera rays (width × height × samples),
    /// before any work.
    #[arg(long, default_value_t = MAX_RAYS, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_rays: u64,
}

impl RenderArgs {
    /// What `aerial` with no arguments does: the default scene to `aerial.png`.
    pub fn default_render() -> Self {
        Self {
            scene: builtin::DEFAULT.to_owned(),
            max_pixels: MAX_PIXELS,
            max_rays: MAX_RAYS,
            ..Self::default()
        }
    }
}

/// Why `aerial render` stopped, and so its exit status.
enum Failure {
    /// Bad input (scene, flags, a request over a limit): exit 2.
    Input(String),
    /// A failure while running (output, atmosphere, threads): exit 1.
    Running(String),
    /// A signal: exit 130.
    Interrupted,
}

/// Runs `aerial render`; messages go to stderr. Exit status 0 on success, 2 for usage
/// and input errors, 1 for failures while running, 130 when interrupted by a signal.
pub fn run(args: RenderArgs) -> ExitCode {
    match render(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(message)) => {
            eprintln!("aerial render: {message}");
            ExitCode::from(EXIT_USAGE)
        }
        Err(Failure::Running(message)) => {
            eprintln!("aerial render: {message}");
            ExitCode::FAILURE
        }
        Err(Failure::Interrupted) => {
            eprintln!("aerial render: interrupted; no picture written");
            ExitCode::from(EXIT_INTERRUPTED)
        }
    }
}

/// Stops the render at the first signal; a second one, or one while the scene is being
/// prepared, ends the process at once.
fn install_interrupt_handler() {
    // Failing to install it (a handler already set) only loses clean interruption.
    let _ = ctrlc::set_handler(|| {
        if PREPARING.load(Ordering::SeqCst) {
            eprintln!("\naerial render: interrupted; no picture written");
            std::process::exit(i32::from(EXIT_INTERRUPTED));
        }
        if INTERRUPTED.swap(true, Ordering::SeqCst) {
            std::process::exit(i32::from(EXIT_INTERRUPTED));
        }
    });
}

/// The scene read and prepared, with a spinner on a terminal while that takes long (a
/// fine transmittance table takes seconds to minutes), and how long it took.
fn open_scene(name: &str) -> Result<(Scene, std::time::Duration), Failure> {
    let start = std::time::Instant::now();
    let spinner = if std::io::stderr().is_terminal() {
        let spinner = ProgressBar::new_spinner();
        spinner.set_message(format!("reading and preparing {name}"));
        spinner.enable_steady_tick(std::time::Duration::from_millis(120));
        spinner
    } else {
        ProgressBar::hidden()
    };
    let scene = Scene::open(name);
    spinner.finish_and_clear();
    PREPARING.store(false, Ordering::SeqCst);
    let scene = scene.map_err(|e| Failure::Input(e.to_string()))?;
    Ok((scene, start.elapsed()))
}

fn output_failure(e: OutputError) -> Failure {
    match e {
        OutputError::UnknownFormat(_) => Failure::Input(e.to_string()),
        OutputError::Cancelled(_) => Failure::Interrupted,
        _ => Failure::Running(e.to_string()),
    }
}

fn render(args: RenderArgs) -> Result<(), Failure> {
    install_interrupt_handler();
    // Tables are built on rayon's pool: on `--threads` threads where asked.
    let (mut scene, prepared_in) = match args.threads {
        Some(threads) => aerial_render::render::thread_pool(threads as usize)
            .map_err(|e| Failure::Running(e.to_string()))?
            .install(|| open_scene(&args.scene))?,
        None => open_scene(&args.scene)?,
    };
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
    let (w, h, spp) = (scene.image.width, scene.image.height, scene.image.samples);
    let pixels = u64::from(w) * u64::from(h);
    if pixels > args.max_pixels {
        return Err(Failure::Input(format!(
            "{w}×{h} is {pixels} pixels, over the limit of {} (raise it with --max-pixels)",
            args.max_pixels
        )));
    }
    let rays = pixels * u64::from(spp);
    if rays > args.max_rays {
        return Err(Failure::Input(format!(
            "{w}×{h} at {spp} samples per pixel is {rays} camera rays, over the limit of {} \
             (raise it with --max-rays)",
            args.max_rays
        )));
    }
    // Fail on a bad file name or an unwritable destination before spending the render time.
    check_writable(&output).map_err(output_failure)?;
    if INTERRUPTED.load(Ordering::SeqCst) {
        return Err(Failure::Interrupted);
    }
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
        cancel: Some(&INTERRUPTED),
    };
    let rendered = scene.render(&options);
    bar.finish_and_clear();
    let (film, stats) = rendered.map_err(|e| match e {
        RenderError::Cancelled => Failure::Interrupted,
        RenderError::Size { .. } | RenderError::Memory { .. } => Failure::Input(e.to_string()),
        _ => Failure::Running(e.to_string()),
    })?;
    write_image_unless(&film, &output, Some(&INTERRUPTED)).map_err(output_failure)?;
    eprintln!(
        "{}: {w}×{h}, {spp} sample{} per pixel, in {:.2} s: {} rays ({:.2} M rays/s) → {}",
        scene.name,
        if spp == 1 { "" } else { "s" },
        stats.elapsed.as_secs_f64(),
        stats.rays(),
        stats.rays_per_second() / 1e6,
        output.display()
    );
    // Reading the scene is quick unless it builds a table; then say what that cost.
    if prepared_in.as_secs_f64() >= 0.5 {
        eprintln!(
            "(reading and preparing the scene took {:.2} s more)",
            prepared_in.as_secs_f64()
        );
    }
    Ok(())
}
