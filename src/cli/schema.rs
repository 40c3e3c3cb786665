//! `canopy`: Print the JSON Schema of the tree language.

use clap::Args;
use std::process::ExitCode;

/// Print the JSON Schema of the tree language.
#[derive(Args, Debug)]
pub struct Cmd {}

pub fn run(_cmd: Cmd) -> ExitCode {
    eprintln!("error: not built yet");
    ExitCode::from(2)
}
