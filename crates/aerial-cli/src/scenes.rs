//! `aerial scenes`: list the built-in scenes, or print one's TOML to start from.

use aerial_render::scene::builtin;
use std::io::Write;
use std::process::ExitCode;

/// What `aerial scenes` was asked.
#[derive(clap::Subcommand, Debug)]
pub enum ScenesCommand {
    /// Print a built-in scene's TOML (redirect it to a file to start a scene of your own).
    Show {
        /// The scene's name.
        name: String,
    },
}

/// Runs `aerial scenes [show NAME]`.
pub fn run(command: Option<ScenesCommand>) -> ExitCode {
    let mut out = std::io::stdout().lock();
    // The names' column, as wide as the longest.
    let width = builtin::SCENES
        .iter()
        .map(|s| s.name.len())
        .max()
        .unwrap_or(0);
    let result = match command {
        None => builtin::SCENES.iter().try_for_each(|s| {
            let default = if s.name == builtin::DEFAULT {
                " (default)"
            } else {
                ""
            };
            writeln!(out, "{:<width$}  {}{default}", s.name, s.about)
        }),
        Some(ScenesCommand::Show { name }) => match builtin::find(&name) {
            Some(s) => out.write_all(s.toml.as_bytes()),
            None => {
                let names: Vec<_> = builtin::SCENES.iter().map(|s| s.name).collect();
                eprintln!(
                    "aerial scenes: no built-in scene `{name}`; there are: {}",
                    names.join(", ")
                );
                return ExitCode::from(crate::render::EXIT_USAGE);
            }
        },
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // A closed pipe (`aerial scenes | head -1`) is not worth a message.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("aerial scenes: {e}");
            ExitCode::FAILURE
        }
    }
}
