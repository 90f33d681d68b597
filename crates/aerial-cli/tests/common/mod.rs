//! Running the real `aerial` binary, shared by the CLI integration tests.

#![allow(dead_code)]

use std::path::Path;
use std::process::{Child, Command, Output, Stdio};

/// `aerial ARGS` in `dir`, waited for.
pub fn aerial(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aerial"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run aerial")
}

/// The process's standard error as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// `aerial depth` started with all three standard streams piped.
pub fn spawn_depth() -> Child {
    Command::new(env!("CARGO_BIN_EXE_aerial"))
        .arg("depth")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start aerial depth")
}
