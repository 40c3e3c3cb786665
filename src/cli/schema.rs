//! `canopy schema`: print the JSON Schema of a tree file (generated from
//! the leaf registry), a world file (from the simulator's file-format
//! types) or a scenario file, for editors (YAML language server: add
//! `# yaml-language-server: $schema=<path>` at the top of the file) and CI
//! validators. The shipped copies are `trees/tree-language.schema.json`,
//! `sim/worlds/world.schema.json` and `tests/scenarios/scenario.schema.json`
//! (a test keeps them current).

use clap::{Args, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;

/// Which file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Kind {
    /// A tree file (trees/*.yaml).
    Tree,
    /// A world file (sim/worlds/mall.yaml, `canopy world gen`).
    World,
    /// A scenario file (`canopy test --scenario`).
    Scenario,
}

/// Print the JSON Schema of tree, world or scenario files.
#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  canopy schema > tree-language.schema.json\n  canopy schema --out trees/tree-language.schema.json\n  canopy schema --kind world --out sim/worlds/world.schema.json\n  canopy schema --kind scenario --out tests/scenarios/scenario.schema.json\n\nWhat a schema cannot check (subtree names that exist, world geometry, node paths\nof a scenario), `canopy check` and `canopy test` do.\nExit codes: 0 written, 2 the file cannot be written."
)]
pub struct Cmd {
    /// Which file format.
    #[arg(long, value_enum, default_value_t = Kind::Tree)]
    pub kind: Kind,
    /// Write the schema to this file (atomically) instead of stdout.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// The schema text of `kind`, as `canopy schema --kind` prints it.
pub fn text_of(kind: Kind) -> String {
    match kind {
        Kind::Tree => canopy_runtime::schema::json_schema_text(&super::registry()),
        Kind::World => canopy_sim::schema::world_schema_text(),
        Kind::Scenario => canopy_runtime::schema::scenario_schema_text(&super::registry()),
    }
}

pub fn run(cmd: Cmd) -> ExitCode {
    let text = text_of(cmd.kind);
    match cmd.out {
        None => emit(&text),
        Some(path) => match write_atomic(&path, &text) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: cannot write `{}`: {e}", path.display());
                ExitCode::from(2)
            }
        },
    }
}

/// Writes `text` to stdout; a closed pipe (`canopy schema | head`) is not
/// an error.
pub(crate) fn emit(text: &str) -> ExitCode {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: cannot write to stdout: {e}");
            ExitCode::from(2)
        }
    }
}

/// Temp file beside the target, fsync, rename: a reader never sees half a
/// file.
pub(crate) fn write_atomic(path: &std::path::Path, text: &str) -> std::io::Result<()> {
    use std::io::Write;
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let mut f = std::fs::File::create(&tmp)?;
    f.write_all(text.as_bytes())?;
    f.sync_all()?;
    drop(f);
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}
