//! `canopy`: Work with simulator world files (generate).

use clap::Args;
use std::process::ExitCode;

/// Work with simulator world files (generate).
#[derive(Args, Debug)]
pub struct Cmd {}

pub fn run(_cmd: Cmd) -> ExitCode {
    eprintln!("error: not built yet");
    ExitCode::from(2)
}
