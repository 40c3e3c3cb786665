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
    after_help = "Examples:\n  canopy schema > tree-language.schema.json\n  canopy schema --out trees/tree-language.schema.json\n  canopy schema --kind world --out sim/worlds/world.schema.json\n  canopy schema --kind scenario --out tests/scenarios/scenario.schema.json\n  canopy schema --for trees/shopping_mission.yaml --out trees/project.schema.json   # knows the subtree names\n\nWhat a schema cannot check (subtree names that exist, world geometry, node paths\nof a scenario), `canopy check` and `canopy test` do.\nExit codes: 0 written, 2 the file cannot be written."
)]
pub struct Cmd {
    /// Which file format.
    #[arg(long, value_enum, default_value_t = Kind::Tree)]
    pub kind: Kind,
    /// Write the schema to this file (atomically) instead of stdout.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// A tree schema for one project: subtrees must name a tree defined by
    /// this tree file or the files it includes (catches subtree typos in
    /// the editor; regenerate when you add a tree).
    #[arg(long = "for", value_name = "TREE_FILE", conflicts_with = "kind")]
    pub for_file: Option<PathBuf>,
}

/// The names of the trees `file` and the files it includes (transitively)
/// define. Read loosely: a file with other mistakes still yields its names.
pub fn project_trees(file: &std::path::Path) -> Result<Vec<String>, String> {
    let mut names = std::collections::BTreeSet::new();
    let mut seen = std::collections::BTreeSet::new();
    let mut todo = vec![file.to_path_buf()];
    while let Some(f) = todo.pop() {
        let key = std::fs::canonicalize(&f).unwrap_or_else(|_| f.clone());
        if !seen.insert(key) {
            continue;
        }
        // A tree file is kilobytes; refuse to slurp anything huge.
        const MAX: u64 = 16 << 20;
        let len = std::fs::metadata(&f)
            .map_err(|e| format!("cannot read {}: {e}", f.display()))?
            .len();
        if len > MAX {
            return Err(format!(
                "{}: {len} bytes is too large for a tree file",
                f.display()
            ));
        }
        let text =
            std::fs::read_to_string(&f).map_err(|e| format!("cannot read {}: {e}", f.display()))?;
        let doc: serde_yaml::Value = serde_yaml::from_str(&text)
            .map_err(|e| format!("{}: not YAML: {e} (`canopy check` locates it)", f.display()))?;
        if let Some(trees) = doc.get("trees").and_then(serde_yaml::Value::as_mapping) {
            names.extend(trees.keys().filter_map(|k| k.as_str().map(str::to_string)));
        }
        let dir = f
            .parent()
            .map(std::path::Path::to_path_buf)
            .unwrap_or_default();
        if let Some(inc) = doc.get("include").and_then(serde_yaml::Value::as_sequence) {
            todo.extend(inc.iter().filter_map(|p| p.as_str()).map(|p| dir.join(p)));
        }
    }
    Ok(names.into_iter().collect())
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
    let text = match &cmd.for_file {
        None => text_of(cmd.kind),
        Some(f) => match project_trees(f) {
            Ok(names) => {
                let v = canopy_runtime::schema::json_schema_for(&super::registry(), Some(&names));
                let mut s = serde_json::to_string_pretty(&v).unwrap_or_default();
                s.push('\n');
                s
            }
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        },
    };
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
