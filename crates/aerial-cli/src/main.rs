//! `aerial`: the command-line front end of the aerial library.

mod depth;
mod render;
mod scenes;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Atmospheric models after Musgrave, Gritz & Worley: optical depths and pictures.
#[derive(Parser)]
#[command(
    name = "aerial",
    version,
    about,
    after_help = "With no command at all, `aerial` renders the default built-in scene \
                  (landscape) to aerial.png, as `aerial render` does."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Optical depth along rays: a JSON query per line on stdin, a JSON answer per line
    ///
    /// Input, one object per line:
    ///   {"model": MODEL, "origin": [x,y,z], "direction": [x,y,z] (any length),
    ///    "t_end": number|null (null: unbounded), "method": METHOD, PARAMETERS...}
    /// MODEL, an object tagged by "kind" (z up):
    ///   {"kind": "homogeneous", "density": A}
    ///   {"kind": "exponential_mist", "density": A, "falloff": B, "up": [0,0,1], "base": 0}
    ///   {"kind": "gaussian_radial", "density": A, "falloff": B, "center": [0,0,0]}
    ///   {"kind": "exponential_radial", "density": A, "falloff": B, "radius": R,
    ///    "max_radius": R + 40/B, "center": [0,0,0]}
    ///   {"kind": "radial_profile", "center": [..], "radii": [..], "densities": [..]}
    ///   {"kind": "sum", "layers": [MODEL, ...]}
    /// METHOD and its PARAMETERS, beside it in the query (defaults in brackets):
    ///   "closed_form" (the default; homogeneous, exponential_mist, gaussian_radial, sums)
    ///   "bounded", "epsilon" [1/512]: transmittance certified within epsilon
    ///   "bounded_chapter", "epsilon" [1/512]: the chapter's bounded method
    ///   "march", "k" [35], "min_step" [0.001], "max_step" [1]: the chapter's ray march
    ///   "fixed", "steps" (required): the fixed-step trapezoid
    ///   "reference", "rel_tol" [1e-12]: adaptive Gauss-Legendre
    /// Output, one line per input line, in order, flushed whenever no more input is
    /// waiting (a caller that writes one query and waits gets its answer at once):
    ///   {"tau": number|null, "transmittance": number, "evaluations": n}
    ///   or {"error": "line N: ..."}; exit status 1 if any line was an error.
    /// README.md ("aerial depth") has the ranges of every field and each method's promise.
    #[command(verbatim_doc_comment)]
    Depth,
    /// Render a scene (a TOML file or a built-in name) to PNG or EXR.
    Render(render::RenderArgs),
    /// List the built-in scenes; `aerial scenes show NAME` prints one's TOML.
    Scenes {
        #[command(subcommand)]
        command: Option<scenes::ScenesCommand>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Some(Command::Depth) => depth::run(std::io::stdin().lock(), std::io::stdout().lock()),
        Some(Command::Render(args)) => render::run(args),
        Some(Command::Scenes { command }) => scenes::run(command),
        None => render::run(render::RenderArgs::default_render()),
    }
}
