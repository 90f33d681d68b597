//! `aerial`: the command-line front end of the aerial library.

mod depth;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Atmospheric models after Musgrave, Gritz & Worley: optical depths and pictures.
#[derive(Parser)]
#[command(name = "aerial", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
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
    Depth,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Depth => depth::run(std::io::stdin().lock(), std::io::stdout().lock()),
    }
}
