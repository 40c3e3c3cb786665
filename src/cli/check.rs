//! `canopy check FILE...`: validate tree and world files without running
//! them. Diagnostics go to stderr; exit 0 when every file is valid (one `ok`
//! line each on stdout), 2 on any problem.
//!
//! `--format short` prints one `file:line:col: severity[code]: message` line
//! per problem on stdout (editors' problem matchers, CI annotations);
//! `--format json` one JSON document on stdout. Every diagnostic carries a
//! stable code (`canopy_diag::codes`).

use canopy_diag::{yaml, Diagnostic, SourceFile};
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Validate tree and world files without running them.
#[derive(Args, Debug)]
#[command(after_help = "Examples:
  canopy check trees/*.yaml sim/worlds/mall.yaml
  canopy check --format short trees/mission.yaml     # file:line:col: error[code]: message
  canopy check --format json trees/mission.yaml | jq '.files[].diagnostics[].code'

Exit codes: 0 every file is valid, 2 a problem in at least one file.")]
pub struct Cmd {
    /// Files to validate: tree files (with `trees:`) and world files (with
    /// `arena:`), told apart by their top-level keys.
    #[arg(required = true, value_name = "FILE")]
    pub files: Vec<PathBuf>,
    /// Read every file as this kind instead of telling it from its keys.
    #[arg(long, value_enum)]
    pub kind: Option<FileKind>,
    /// Print nothing for valid files.
    #[arg(short, long)]
    pub quiet: bool,
    /// How to report: `human` (rustc-like, on stderr), `short` (one line
    /// per problem, on stdout) or `json` (on stdout).
    #[arg(long, value_enum, default_value_t = Format::Human)]
    pub format: Format,
}

/// How `canopy check` reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Human,
    Short,
    Json,
}

/// A diagnostic as `--format json` writes it.
pub fn diagnostic_json(d: &Diagnostic) -> serde_json::Value {
    serde_json::json!({
        "code": d.code_str(),
        "severity": d.severity.as_str(),
        "message": d.message,
        "file": d.file.display().to_string(),
        "line": d.line,
        "col": d.col,
        "len": d.len,
        "node": d.node_path,
        "help": d.help,
        "notes": d.notes,
    })
}

/// What a file holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FileKind {
    Tree,
    World,
}

/// Top-level keys that only tree files have.
const TREE_KEYS: &[&str] = canopy_runtime::loader::TOP_LEVEL_KEYS;
/// Top-level keys that mark a world file.
const WORLD_KEYS: &[&str] = &[
    "arena",
    "pickup",
    "start",
    "stores",
    "signboards",
    "junctions",
];

/// Tells a tree file from a world file by its top-level keys; a file that
/// has neither is read as a tree file, whose loader explains what it lacks.
fn detect(file: &SourceFile) -> Result<FileKind, Vec<Diagnostic>> {
    let doc = yaml::parse(file).map_err(|d| vec![d])?;
    let has = |keys: &[&str]| {
        doc.as_map()
            .is_some_and(|m| m.iter().any(|(k, _)| keys.contains(&k.text.as_str())))
    };
    Ok(if !has(TREE_KEYS) && has(WORLD_KEYS) {
        FileKind::World
    } else {
        FileKind::Tree
    })
}

/// Validates one file: what it was read as, and a one-line summary.
fn check_one(path: &Path, forced: Option<FileKind>) -> Result<String, Vec<Diagnostic>> {
    let file =
        SourceFile::read(path).map_err(|e| vec![Diagnostic::error(e.to_string()).in_file(path)])?;
    let kind = match forced {
        Some(k) => k,
        None => detect(&file)?,
    };
    match kind {
        FileKind::Tree => {
            let set = canopy_runtime::loader::load_source(file, &super::registry())?;
            build_every_tree(&set)?;
            let includes = set.files.len() - 1;
            Ok(format!(
                "tree file: {} tree{}, main `{}`{}",
                set.trees.len(),
                if set.trees.len() == 1 { "" } else { "s" },
                set.main,
                match includes {
                    0 => String::new(),
                    1 => ", 1 included file".to_string(),
                    n => format!(", {n} included files"),
                }
            ))
        }
        FileKind::World => {
            canopy_sim::world::check_file(path)?;
            Ok("world file".to_string())
        }
    }
}

/// Builds each tree of a loaded file, so what only a leaf's factory checks
/// (e.g. a `policy` literal that is neither `rule` nor `llm`) is reported
/// before a run too, at the node that has it.
fn build_every_tree(set: &canopy_runtime::ir::TreeSet) -> Result<(), Vec<Diagnostic>> {
    use canopy_runtime::BuildError;
    let reg = super::registry();
    let mut diags = Vec::new();
    for (name, tree) in &set.trees {
        let Err(e) = canopy_runtime::Tree::build_named(set, name, &reg) else {
            continue;
        };
        let node_path = match &e {
            BuildError::Param { path, .. }
            | BuildError::Port { path, .. }
            | BuildError::Other { path, .. }
            | BuildError::UnknownLeaf { path, .. } => Some(path.clone()),
            BuildError::BlackboardConflict { first_path, .. } => Some(first_path.clone()),
            #[allow(unreachable_patterns)]
            _ => None,
        };
        let mut loc = None;
        if let Some(p) = &node_path {
            canopy_runtime::loader::path::walk(name, &tree.root, &mut |n, path| {
                if loc.is_none() && path == p {
                    loc = Some(n.loc.clone());
                }
            });
        }
        let mut d = Diagnostic::error(e.to_string());
        d = match loc.as_ref().map(|l| (l, SourceFile::read(&l.file))) {
            Some((l, Ok(f))) => {
                let at = f.offset_of(l.line as usize, l.col.saturating_sub(1) as usize);
                d.at(&f, canopy_diag::Span::point(at))
            }
            _ => d.in_file(set.files.first().cloned().unwrap_or_default()),
        };
        if let Some(p) = node_path {
            d = d.node(p);
        }
        diags.push(d);
    }
    if diags.is_empty() {
        Ok(())
    } else {
        Err(diags)
    }
}

pub fn run(cmd: Cmd) -> ExitCode {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    let mut bad_files = 0;
    let mut problems = 0;
    let mut json_files = Vec::new();
    for path in &cmd.files {
        let r = check_one(path, cmd.kind);
        if cmd.format == Format::Json {
            let (ok, summary, diags) = match &r {
                Ok(s) => (true, Some(s.clone()), Vec::new()),
                Err(d) => (false, None, d.iter().map(diagnostic_json).collect()),
            };
            json_files.push(serde_json::json!({
                "file": path.display().to_string(),
                "status": crate::status::of(ok), "ok": ok,
                "summary": summary, "diagnostics": diags,
            }));
        }
        match r {
            Ok(summary) => {
                if !cmd.quiet && cmd.format != Format::Json {
                    // A closed pipe only loses the ok lines; the exit code stays.
                    let _ = writeln!(stdout, "ok: {} ({summary})", path.display());
                }
            }
            Err(diags) => {
                bad_files += 1;
                problems += diags.len();
                match cmd.format {
                    Format::Human => super::color::eprint_diags(&canopy_diag::render_all(&diags)),
                    Format::Short => {
                        for d in &diags {
                            let _ = writeln!(stdout, "{}", d.short());
                        }
                    }
                    Format::Json => {}
                }
            }
        }
    }
    if cmd.format == Format::Json {
        let doc = serde_json::json!({
            "status": crate::status::of(bad_files == 0), "ok": bad_files == 0, "problems": problems, "files": json_files,
        });
        let _ = writeln!(
            stdout,
            "{}",
            serde_json::to_string_pretty(&doc).unwrap_or_default()
        );
    }
    if bad_files == 0 {
        return ExitCode::SUCCESS;
    }
    eprintln!(
        "error: {problems} problem{} in {bad_files} of {} file{}",
        if problems == 1 { "" } else { "s" },
        cmd.files.len(),
        if cmd.files.len() == 1 { "" } else { "s" },
    );
    ExitCode::from(2)
}
