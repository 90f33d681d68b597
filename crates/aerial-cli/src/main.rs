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
    /// Optical depth along rays: one JSON object per input line on stdin, one JSON line
    /// per input line on stdout.
    ///
    /// Input:  {"model": MODEL, "origin": [x,y,z], "direction": [x,y,z], "t_end": number|null,
    ///          "method": "closed_form", "epsilon": number}
    /// Output: {"tau": number|null, "transmittance": number, "evaluations": n}
    ///         or {"error": "line N: ..."}; exit status 1 if any line was an error.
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
