//! Diagnostics and their rustc-like plain-text rendering.

use crate::source::{SourceFile, Span};
use std::fmt;
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Severity {
    Error,
    Warning,
    Note,
}

impl Severity {
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Error => "error",
            Severity::Warning => "warning",
            Severity::Note => "note",
        }
    }
}

/// A second location that belongs to a diagnostic (e.g. the other port of a
/// blackboard type conflict). Rendered as a `note:` block after the main one.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Related {
    pub message: String,
    pub file: PathBuf,
    pub line: usize,
    pub col: usize,
    pub node_path: Option<String>,
    /// The source line, captured when the location was set.
    pub source_line: Option<String>,
    /// Characters to underline from `col` (at least one caret).
    pub len: usize,
}

/// One problem found in an input file, with where it is.
///
/// Built with [`Diagnostic::error`] and the chained setters; rendered with
/// [`Diagnostic::render`] (or `Display`, which is the same text).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    pub severity: Severity,
    pub message: String,
    pub file: PathBuf,
    /// 1-based; 0 when the problem has no line (e.g. an unreadable file).
    pub line: usize,
    /// 1-based, in characters; 0 when unknown.
    pub col: usize,
    pub node_path: Option<String>,
    pub help: Option<String>,
    pub notes: Vec<String>,
    pub related: Vec<Related>,
    /// The offending source line, captured when the location was set.
    pub source_line: Option<String>,
    /// Characters to underline from `col` (at least one caret).
    pub len: usize,
    /// A stable code naming the kind of problem (see [`crate::codes`]);
    /// `None`: classified from the message.
    pub code: Option<&'static str>,
}

/// Where a span starts and how much of its first line to underline.
fn locate(file: &SourceFile, span: Span) -> (usize, usize, Option<String>, usize) {
    let (line, col) = file.line_col(span.start);
    let text = file.line_text(line).map(str::to_string);
    let (end_line, end_col) = file.line_col(span.end);
    let len = match &text {
        Some(t) => {
            let line_chars = t.trim_end().chars().count();
            let end = if end_line == line {
                end_col
            } else {
                line_chars + 1
            };
            end.min(line_chars + 1).saturating_sub(col).max(1)
        }
        None => 1,
    };
    (line, col, text, len)
}

impl Diagnostic {
    /// An error with no location yet.
    pub fn error(message: impl Into<String>) -> Diagnostic {
        Diagnostic::new(Severity::Error, message)
    }

    /// A warning with no location yet.
    pub fn warning(message: impl Into<String>) -> Diagnostic {
        Diagnostic::new(Severity::Warning, message)
    }

    pub fn new(severity: Severity, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            severity,
            message: message.into(),
            file: PathBuf::new(),
            line: 0,
            col: 0,
            node_path: None,
            help: None,
            notes: Vec::new(),
            related: Vec::new(),
            source_line: None,
            len: 1,
            code: None,
        }
    }

    /// Sets the stable code (see [`crate::codes`]).
    pub fn code(mut self, code: &'static str) -> Diagnostic {
        self.code = Some(code);
        self
    }

    /// The stable code: the explicit one, else classified from the message.
    pub fn code_str(&self) -> &'static str {
        self.code
            .unwrap_or_else(|| crate::codes::classify(&self.message))
    }

    /// `file:line:col: severity[code]: message`, one line (editors, CI).
    pub fn short(&self) -> String {
        format!(
            "{}:{}:{}: {}[{}]: {}",
            self.file.display(),
            self.line,
            self.col,
            self.severity.as_str(),
            self.code_str(),
            self.message.replace('\n', " ")
        )
    }

    /// Locates the diagnostic at `span` of `file` (captures the source line).
    pub fn at(mut self, file: &SourceFile, span: Span) -> Diagnostic {
        let (line, col, text, len) = locate(file, span);
        self.file = file.path.clone();
        self.line = line;
        self.col = col;
        self.source_line = text;
        self.len = len;
        self
    }

    /// Names a file without a position (unreadable file, missing include).
    pub fn in_file(mut self, path: impl Into<PathBuf>) -> Diagnostic {
        self.file = path.into();
        self
    }

    pub fn node(mut self, path: impl Into<String>) -> Diagnostic {
        self.node_path = Some(path.into());
        self
    }

    pub fn maybe_node(mut self, path: Option<&str>) -> Diagnostic {
        self.node_path = path.map(str::to_string);
        self
    }

    pub fn help(mut self, help: impl Into<String>) -> Diagnostic {
        self.help = Some(help.into());
        self
    }

    /// Sets `help: did you mean `x`?` when there is a suggestion.
    pub fn suggest(self, suggestion: Option<String>) -> Diagnostic {
        match suggestion {
            Some(s) => self.help(format!("did you mean `{s}`?")),
            None => self,
        }
    }

    pub fn note(mut self, note: impl Into<String>) -> Diagnostic {
        self.notes.push(note.into());
        self
    }

    /// Adds a second location, rendered as a `note:` with its own snippet.
    pub fn related(
        mut self,
        message: impl Into<String>,
        file: &SourceFile,
        span: Span,
        node_path: Option<&str>,
    ) -> Diagnostic {
        let (line, col, source_line, len) = locate(file, span);
        self.related.push(Related {
            message: message.into(),
            file: file.path.clone(),
            line,
            col,
            node_path: node_path.map(str::to_string),
            source_line,
            len,
        });
        self
    }

    /// `file:line:col` (or just the file when there is no position).
    pub fn location(&self) -> String {
        if self.line == 0 {
            self.file.display().to_string()
        } else {
            format!("{}:{}:{}", self.file.display(), self.line, self.col)
        }
    }

    /// Sort key: file, line, column, then message (deterministic output).
    pub fn sort_key(&self) -> (PathBuf, usize, usize, String) {
        (self.file.clone(), self.line, self.col, self.message.clone())
    }

    /// The rustc-like plain-text form, ending in a newline:
    ///
    /// ```text
    /// error: unknown leaf type `tag_aproach`
    ///  --> trees/main.yaml:7:11
    ///   |
    /// 7 |         - tag_aproach: { target_distance: 0.32 }
    ///   |           ^^^^^^^^^^^
    ///   = node: main > sequence[0] > tag_aproach
    ///   = help: did you mean `tag_approach`?
    /// ```
    pub fn render(&self) -> String {
        let mut out = String::new();
        let width = self
            .related
            .iter()
            .map(|r| r.line)
            .chain(std::iter::once(self.line))
            .max()
            .unwrap_or(0)
            .to_string()
            .len();
        out.push_str(&format!("{}: {}\n", self.severity.as_str(), self.message));
        snippet(
            &mut out,
            width,
            &self.location(),
            self.line,
            self.col,
            self.source_line.as_deref(),
            self.len,
        );
        let pad = " ".repeat(width);
        if let Some(p) = &self.node_path {
            out.push_str(&format!("{pad} = node: {p}\n"));
        }
        for n in &self.notes {
            out.push_str(&format!("{pad} = note: {n}\n"));
        }
        if let Some(h) = &self.help {
            out.push_str(&format!("{pad} = help: {h}\n"));
        }
        for r in &self.related {
            out.push_str(&format!("note: {}\n", r.message));
            let loc = format!("{}:{}:{}", r.file.display(), r.line, r.col);
            snippet(
                &mut out,
                width,
                &loc,
                r.line,
                r.col,
                r.source_line.as_deref(),
                r.len,
            );
            if let Some(p) = &r.node_path {
                out.push_str(&format!("{pad} = node: {p}\n"));
            }
        }
        out
    }
}

fn snippet(
    out: &mut String,
    width: usize,
    location: &str,
    line: usize,
    col: usize,
    source_line: Option<&str>,
    len: usize,
) {
    let pad = " ".repeat(width);
    out.push_str(&format!("{pad}--> {location}\n"));
    let Some(text) = source_line else {
        return;
    };
    if line == 0 {
        return;
    }
    out.push_str(&format!("{pad} |\n"));
    out.push_str(&format!("{line:>width$} | {text}\n"));
    // Copy tabs so the caret lines up however the terminal expands them;
    // a wide (CJK) character takes two columns, a combining mark none.
    use unicode_width::UnicodeWidthChar;
    let lead: String = text
        .chars()
        .take(col.saturating_sub(1))
        .flat_map(|c| {
            let (ch, n) = if c == '\t' {
                ('\t', 1)
            } else {
                (' ', c.width().unwrap_or(0))
            };
            std::iter::repeat_n(ch, n)
        })
        .collect();
    // Past the end of the line (a missing value) a caret is one column.
    let mut under = text.chars().skip(col.saturating_sub(1));
    let carets: usize = (0..len.max(1))
        .map(|_| under.next().map_or(1, |c| c.width().unwrap_or(0)))
        .sum();
    out.push_str(&format!("{pad} | {lead}{}\n", "^".repeat(carets.max(1))));
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render())
    }
}

impl std::error::Error for Diagnostic {}

/// Renders several diagnostics, each followed by a blank line.
pub fn render_all(diags: &[Diagnostic]) -> String {
    let mut out = String::new();
    for d in diags {
        out.push_str(&d.render());
        out.push('\n');
    }
    out
}

/// Sorts diagnostics by location and drops exact duplicates.
pub fn sort_dedup(diags: &mut Vec<Diagnostic>) {
    diags.sort_by_key(|a| a.sort_key());
    diags.dedup();
}

/// The most diagnostics shown per file; the rest are counted.
pub const MAX_PER_FILE: usize = 50;

/// Keeps the first [`MAX_PER_FILE`] diagnostics of each file (in the
/// current order) and ends each cut file's list with one error saying how
/// many more there were, so a broken file cannot flood the terminal.
pub fn cap_per_file(diags: &mut Vec<Diagnostic>) {
    use std::collections::BTreeMap;
    let mut seen: BTreeMap<PathBuf, usize> = BTreeMap::new();
    let mut kept = Vec::with_capacity(diags.len().min(MAX_PER_FILE * 2));
    for d in diags.drain(..) {
        let n = seen.entry(d.file.clone()).or_insert(0);
        *n += 1;
        if *n <= MAX_PER_FILE {
            kept.push(d);
        }
    }
    for (file, n) in seen {
        if n > MAX_PER_FILE {
            kept.push(
                Diagnostic::error(format!(
                    "and {} more errors in this file (only the first {MAX_PER_FILE} are shown)",
                    n - MAX_PER_FILE
                ))
                .in_file(file),
            );
        }
    }
    *diags = kept;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_rustc_like() {
        let f = SourceFile::new("t.yaml", "trees:\n  main:\n    sequnce: []\n");
        let start = f.text.find("sequnce").unwrap();
        let d = Diagnostic::error("unknown node kind `sequnce`")
            .at(&f, Span::new(start, start + 7))
            .node("main > sequnce")
            .suggest(Some("sequence".into()));
        assert_eq!(
            d.render(),
            "error: unknown node kind `sequnce`\n \
             --> t.yaml:3:5\n  |\n3 |     sequnce: []\n  |     ^^^^^^^\n  \
             = node: main > sequnce\n  = help: did you mean `sequence`?\n"
        );
    }

    #[test]
    fn caret_sits_under_wide_characters() {
        // Each CJK character takes two terminal columns.
        let f = SourceFile::new("t.yaml", "名前: 注文 bad\n");
        let start = f.text.find("bad").unwrap();
        let d = Diagnostic::error("x").at(&f, Span::new(start, start + 3));
        let r = d.render();
        let lines: Vec<&str> = r.lines().collect();
        assert_eq!(lines[3], "1 | 名前: 注文 bad");
        assert_eq!(lines[4], "  |            ^^^");
        // And a wide character underlined takes two carets.
        let s = f.text.find("注文").unwrap();
        let d = Diagnostic::error("x").at(&f, Span::new(s, s + "注文".len()));
        assert!(d.render().contains("  |       ^^^^\n"), "{}", d.render());
    }

    #[test]
    fn related_location_and_tabs() {
        let f = SourceFile::new("t.yaml", "a:\n\tb: 1\nc: 2\n");
        let b = f.text.find('b').unwrap();
        let c = f.text.find('c').unwrap();
        let d = Diagnostic::error("x").at(&f, Span::point(b)).related(
            "other",
            &f,
            Span::point(c),
            Some("p"),
        );
        let r = d.render();
        assert!(r.contains("2 | \tb: 1\n  | \t^\n"), "{r}");
        assert!(r.contains("note: other\n --> t.yaml:3:1\n"), "{r}");
        assert!(r.contains("  = node: p\n"), "{r}");
    }

    #[test]
    fn no_position() {
        let d = Diagnostic::error("cannot read").in_file("missing.yaml");
        assert_eq!(d.render(), "error: cannot read\n --> missing.yaml\n");
    }
}
