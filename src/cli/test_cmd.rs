//! `canopy`: Tick a tree against a scenario of scripted leaf outcomes and check expectations.

use clap::Args;
use std::process::ExitCode;

/// Tick a tree against a scenario of scripted leaf outcomes and check expectations.
#[derive(Args, Debug)]
pub struct Cmd {}

pub fn run(_cmd: Cmd) -> ExitCode {
    eprintln!("error: not built yet");
    ExitCode::from(2)
}
