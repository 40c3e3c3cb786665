//! Source-located diagnostics shared by the tree loader and the world loader.
//!
//! - [`SourceFile`] and [`Span`]: a file's text and byte ranges in it;
//! - [`yaml`]: a spanned YAML document model ([`Yaml`]) that never panics;
//! - [`Diagnostic`]: an error with `file:line:col`, node path, help and
//!   notes, rendered rustc-like with the source line and a caret;
//! - [`did_you_mean`] and [`Fields`]: the checks every loader needs.

// A Diagnostic is a few hundred bytes and only ever travels on the error
// path of loading a file; boxing it would buy nothing measurable.
#![allow(clippy::result_large_err)]

pub mod codes;
pub mod diagnostic;
pub mod fields;
pub mod source;
pub mod suggest;
pub mod yaml;

pub use diagnostic::{
    cap_per_file, render_all, sort_dedup, Diagnostic, Related, Severity, MAX_PER_FILE,
};
pub use fields::{
    found_text, missing_key, out_of_range, quoted_list, unknown_key, wrong_type, Fields,
};
pub use source::{check_input_file, ReadError, SourceFile, Span, MAX_FILE_BYTES};
pub use suggest::{did_you_mean, did_you_mean_clause, near_paths};
pub use yaml::{Key, Scalar, Yaml, YamlKind, YamlType};

/// Reads and parses a YAML file in one step; any failure (unreadable,
/// not UTF-8, bad syntax) is a located diagnostic.
pub fn load_yaml(path: &std::path::Path) -> Result<(std::sync::Arc<SourceFile>, Yaml), Diagnostic> {
    let file =
        SourceFile::read(path).map_err(|e| Diagnostic::error(e.to_string()).in_file(path))?;
    let doc = yaml::parse(&file)?;
    Ok((file, doc))
}
