//! `aerial render`: render a scene file or a built-in scene to PNG or EXR.

use aerial_render::output::{OutputError, check_writable, write_image_unless};
use aerial_render::render::{RenderError, RenderOptions};
use aerial_render::scene::{ImageSettings, Scene, Source, builtin};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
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

/// Whether the picture is being written to its temporary file: a signal then only sets
/// [`INTERRUPTED`] (every write checks it, so the encoder stops within a buffer and the
/// temporary file is removed), however many arrive; ending the process at once would
/// leave the temporary file behind.
static WRITING: AtomicBool = AtomicBool::new(false);

/// Exit status of a usage or input error (bad flags, bad scene file, a request over a limit).
pub const EXIT_USAGE: u8 = 2;
/// Exit status of a render stopped by a signal.
pub const EXIT_INTERRUPTED: u8 = 130;

/// Arguments of `aerial render`.
#[derive(clap::Args, Debug, Default)]
pub struct RenderArgs {
    /// A scene file (TOML) or the name of a built-in scene (`aerial scenes` lists them).
    #[arg(default_value = builtin::DEFAULT_SOURCE)]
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
            scene: builtin::DEFAULT_SOURCE.to_owned(),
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

/// Stops the render (or the writing of its picture) at the first signal; a second one
/// while rendering, or one while the scene is being prepared, ends the process at once.
fn install_interrupt_handler() {
    // Failing to install it (a handler already set) only loses clean interruption.
    let _ = ctrlc::set_handler(|| {
        if WRITING.load(Ordering::SeqCst) {
            INTERRUPTED.store(true, Ordering::SeqCst);
            return;
        }
        if PREPARING.load(Ordering::SeqCst) {
            // (A new line first where the spinner is drawn, to end its line.)
            let newline = if std::io::stderr().is_terminal() {
                "\n"
            } else {
                ""
            };
            eprintln!("{newline}aerial render: interrupted; no picture written");
            std::process::exit(i32::from(EXIT_INTERRUPTED));
        }
        if INTERRUPTED.swap(true, Ordering::SeqCst) {
            std::process::exit(i32::from(EXIT_INTERRUPTED));
        }
    });
}

/// The scene read and prepared, with a spinner on a terminal while that takes long (a
/// fine transmittance table takes seconds to minutes), and how long it took; `None` if
/// `before_building` stopped it (see [`Scene::open_with`]).
fn open_scene(
    name: &str,
    source: Source<'_>,
    before_building: &mut (dyn FnMut(&ImageSettings) -> bool + Send),
) -> Result<(Option<Scene>, std::time::Duration), Failure> {
    let start = std::time::Instant::now();
    let spinner = if std::io::stderr().is_terminal() {
        let spinner = ProgressBar::new_spinner();
        spinner.set_message(format!("reading and preparing {name}"));
        spinner.enable_steady_tick(std::time::Duration::from_millis(120));
        spinner
    } else {
        ProgressBar::hidden()
    };
    let scene = source.open_with(before_building);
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

/// What the command line asks of a scene whose file says `image`: its size and sampling
/// with the flags applied, within the limits, and a writable output path.
struct Request {
    width: u32,
    height: u32,
    samples: u32,
    output: PathBuf,
}

impl Request {
    /// # Errors
    /// A size over `--max-pixels` or `--max-rays` (input), an output name of no known
    /// format (input) or an unwritable destination (running).
    /// `scene_file` is the scene's own file, if it is one (the output may not be it).
    fn of(
        args: &RenderArgs,
        scene_file: Option<&Path>,
        image: &ImageSettings,
    ) -> Result<Self, Failure> {
        let w = args.width.unwrap_or(image.width);
        let h = args.height.unwrap_or(image.height);
        let spp = args.samples.unwrap_or(image.samples);
        let output = args
            .output
            .clone()
            .or_else(|| image.output.clone())
            .unwrap_or_else(|| PathBuf::from("aerial.png"));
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
        if let Some(scene) = scene_file
            && let (Ok(a), Ok(b)) = (scene.canonicalize(), output.canonicalize())
            && a == b
        {
            return Err(Failure::Input(format!(
                "the output `{}` is the scene file itself; name another file with -o",
                output.display()
            )));
        }
        // (The probe is a temporary file: a signal meanwhile must not end the process
        // before it is removed.)
        WRITING.store(true, Ordering::SeqCst);
        let writable = check_writable(&output);
        WRITING.store(false, Ordering::SeqCst);
        writable.map_err(output_failure)?;
        Ok(Self {
            width: w,
            height: h,
            samples: spp,
            output,
        })
    }
}

fn render(args: RenderArgs) -> Result<(), Failure> {
    install_interrupt_handler();
    let source = Source::of(&args.scene).map_err(|e| Failure::Input(e.to_string()))?;
    let scene_file = match source {
        Source::File(path) => Some(path),
        Source::Builtin(_) => None,
    };
    if let Some(path) = scene_file
        && builtin::find(&args.scene).is_some()
    {
        eprintln!(
            "aerial render: reading the file `{}`, not the built-in scene of that name \
             (builtin:{} names the built-in)",
            path.display(),
            args.scene
        );
    }
    // The size limits and the output are checked as soon as the scene's image settings
    // are read, before the slow part of preparing it (a terrain, a transmittance table).
    let mut request = None;
    let mut before_building = |image: &ImageSettings| {
        let checked = Request::of(&args, scene_file, image);
        let go_on = checked.is_ok();
        request = Some(checked);
        go_on
    };
    // Tables are built on rayon's pool: on `--threads` threads where asked.
    let (scene, prepared_in) = match args.threads {
        Some(threads) => aerial_render::render::thread_pool(threads as usize)
            .map_err(|e| Failure::Running(e.to_string()))?
            .install(|| open_scene(&args.scene, source, &mut before_building))?,
        None => open_scene(&args.scene, source, &mut before_building)?,
    };
    let request = request.expect("the scene's image settings were read")?;
    let mut scene = scene.expect("built once the request was checked");
    let Request {
        width: w,
        height: h,
        samples: spp,
        output,
    } = request;
    (scene.image.width, scene.image.height, scene.image.samples) = (w, h, spp);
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
    WRITING.store(true, Ordering::SeqCst);
    let writing = std::time::Instant::now();
    let written = write_image_unless(&film, &output, Some(&INTERRUPTED));
    WRITING.store(false, Ordering::SeqCst);
    written.map_err(output_failure)?;
    eprintln!(
        "{}: {w}×{h}, {spp} sample{} per pixel, in {:.2} s: {} rays, camera and shadow \
         ({:.2} M rays/s) → {} (written in {:.2} s)",
        scene.name,
        if spp == 1 { "" } else { "s" },
        stats.elapsed.as_secs_f64(),
        stats.rays(),
        stats.rays_per_second() / 1e6,
        output.display(),
        writing.elapsed().as_secs_f64()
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
