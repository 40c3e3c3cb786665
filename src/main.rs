//! `canopy`: run, check, test and inspect behavior-tree missions.

use canopy::cli;
use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    cli::dispatch(cli)
}
