//! `canopy`: List the registered node types (the tree-language reference).

use clap::Args;
use std::process::ExitCode;

/// List the registered node types (the tree-language reference).
#[derive(Args, Debug)]
pub struct Cmd {}

pub fn run(_cmd: Cmd) -> ExitCode {
    eprintln!("error: not built yet");
    ExitCode::from(2)
}
