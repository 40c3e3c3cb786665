//! `canopy world`: work with simulator world files.
//!
//! `canopy world gen --rows R --cols C --seed S [--out FILE]` writes a valid,
//! solvable grid mall (see `canopy_sim::gen`); the world is validated before
//! it is written, and `--out` replaces the file atomically.

use clap::{Args, Subcommand};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Work with simulator world files (generate).
#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  canopy world gen --rows 3 --cols 4 --seed 2 --out worlds/grid.yaml\n  canopy run --world worlds/grid.yaml\n\nThe format: docs/world-format.md.\nExit codes: 0 written, 2 bad input."
)]
pub struct Cmd {
    #[command(subcommand)]
    pub action: Action,
}

#[derive(Subcommand, Debug)]
pub enum Action {
    /// Generate a grid mall: a junction grid with corridors, stores of all
    /// four types, signboards that match the layout and a pickup zone.
    Gen(GenArgs),
}

#[derive(Args, Debug)]
pub struct GenArgs {
    /// Junction rows (along y), at least 2.
    #[arg(long)]
    pub rows: usize,
    /// Junction columns (along x), at least 2.
    #[arg(long)]
    pub cols: usize,
    /// Seed of the random store placement (same seed, same world).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write the world here instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(cmd: Cmd) -> ExitCode {
    match cmd.action {
        Action::Gen(g) => gen(g),
    }
}

fn gen(g: GenArgs) -> ExitCode {
    let params = canopy_sim::gen::GenParams::new(g.rows, g.cols, g.seed);
    let text = match canopy_sim::gen::generate_yaml(&params) {
        Ok(t) => t,
        Err(errors) => {
            for e in errors {
                eprintln!("error: {e}");
            }
            return ExitCode::from(2);
        }
    };
    match &g.out {
        None => {
            let mut out = std::io::stdout().lock();
            if let Err(e) = out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
                eprintln!("error: cannot write the world: {e}");
                return ExitCode::from(2);
            }
        }
        Some(path) => {
            if let Err(e) = write_atomic(path, &text) {
                eprintln!("error: cannot write `{}`: {e}", path.display());
                return ExitCode::from(2);
            }
        }
    }
    ExitCode::SUCCESS
}

/// Temp file in the same directory, fsync, rename.
fn write_atomic(path: &Path, text: &str) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "world.yaml".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(text.as_bytes())?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
