//! `canopy`: Re-run a trace's recorded configuration and compare.

use clap::Args;
use std::process::ExitCode;

/// Re-run a trace's recorded configuration and compare.
#[derive(Args, Debug)]
pub struct Cmd {}

pub fn run(_cmd: Cmd) -> ExitCode {
    eprintln!("error: not built yet");
    ExitCode::from(2)
}
