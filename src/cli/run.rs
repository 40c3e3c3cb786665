//! `canopy`: Run a mission in the built-in simulator.

use clap::Args;
use std::process::ExitCode;

/// Run a mission in the built-in simulator.
#[derive(Args, Debug, Default)]
pub struct Cmd {}

pub fn run(_cmd: Cmd) -> ExitCode {
    eprintln!("error: not built yet");
    ExitCode::from(2)
}
