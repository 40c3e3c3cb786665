//! `canopy`: Read tick traces: show, transitions, stats, diff.

use clap::Args;
use std::process::ExitCode;

/// Read tick traces: show, transitions, stats, diff.
#[derive(Args, Debug)]
pub struct Cmd {}

pub fn run(_cmd: Cmd) -> ExitCode {
    eprintln!("error: not built yet");
    ExitCode::from(2)
}
