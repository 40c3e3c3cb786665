//! `canopy`: Print the decision a policy makes at one junction.

use clap::Args;
use std::process::ExitCode;

/// Print the decision a policy makes at one junction.
#[derive(Args, Debug)]
pub struct Cmd {}

pub fn run(_cmd: Cmd) -> ExitCode {
    eprintln!("error: not built yet");
    ExitCode::from(2)
}
