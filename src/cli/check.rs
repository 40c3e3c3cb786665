//! `canopy`: Validate tree and world files without running them.

use clap::Args;
use std::process::ExitCode;

/// Validate tree and world files without running them.
#[derive(Args, Debug)]
pub struct Cmd {}

pub fn run(_cmd: Cmd) -> ExitCode {
    eprintln!("error: not built yet");
    ExitCode::from(2)
}
