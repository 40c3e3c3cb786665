//! `canopy schema`: print the JSON Schema of the tree language, generated
//! from the leaf registry, for editors (YAML language server: add
//! `# yaml-language-server: $schema=<path>` at the top of a tree file).

use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

/// Print the JSON Schema of the tree language.
#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  canopy schema > tree-language.schema.json\n  canopy schema --out trees/tree-language.schema.json\n\nExit codes: 0 written, 2 the file cannot be written."
)]
pub struct Cmd {
    /// Write the schema to this file (atomically) instead of stdout.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

pub fn run(cmd: Cmd) -> ExitCode {
    let text = canopy_runtime::schema::json_schema_text(&super::registry());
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
