//! `canopy`: run, check, test and inspect behavior-tree missions.

use canopy::cli;
use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    // `canopy trace show ... | head`: a closed pipe ends the program quietly,
    // as for any Unix filter, instead of a panic in `println!`.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE at start-up,
    // before any thread exists; no handler runs Rust code.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = cli::Cli::parse();
    cli::dispatch(cli)
}
