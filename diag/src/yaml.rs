//! A spanned YAML document model: every node and every mapping key knows
//! where it was written.
//!
//! Syntax is checked twice: by serde_yaml (libyaml, the reference parser,
//! whose messages users know) and by yaml-rust2's marked event parser,
//! which gives the positions. Anchors, aliases and tags are rejected with a
//! clear error (tree and world files have no use for them, and rejecting
//! them rules out alias bombs); duplicate keys and excessive nesting are
//! errors too.

use crate::diagnostic::Diagnostic;
use crate::source::{SourceFile, Span};
use yaml_rust2::parser::{Event, Parser};
use yaml_rust2::scanner::{Marker, TScalarStyle};

/// Nesting limit used by [`parse`]: deep enough for any hand-written file,
/// shallow enough that recursive consumers cannot overflow the stack.
pub const DEFAULT_MAX_DEPTH: usize = 256;

/// A scalar as written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Scalar {
    /// The value after YAML unquoting/unescaping.
    pub raw: String,
    /// Written in quotes or as a block scalar: always a string.
    pub quoted: bool,
}

/// A mapping key (always a scalar in the files canopy reads).
#[derive(Clone, Debug, PartialEq)]
pub struct Key {
    pub text: String,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum YamlKind {
    /// Keys in file order, no duplicates.
    Map(Vec<(Key, Yaml)>),
    Seq(Vec<Yaml>),
    Scalar(Scalar),
}

/// One YAML node with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Yaml {
    pub kind: YamlKind,
    pub span: Span,
}

/// The type of a node as a user reads it in a message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum YamlType {
    Map,
    Seq,
    Null,
    Bool,
    Int,
    Float,
    Str,
}

impl YamlType {
    /// `a mapping`, `a list`, `null`, `a boolean`, ...
    pub fn describe(self) -> &'static str {
        match self {
            YamlType::Map => "a mapping",
            YamlType::Seq => "a list",
            YamlType::Null => "null",
            YamlType::Bool => "a boolean",
            YamlType::Int => "an integer",
            YamlType::Float => "a number",
            YamlType::Str => "a string",
        }
    }
}

impl Scalar {
    fn plain(&self) -> Option<&str> {
        (!self.quoted).then_some(self.raw.as_str())
    }

    /// YAML 1.2 core-schema null: empty, `~`, `null`.
    pub fn is_null(&self) -> bool {
        matches!(self.plain(), Some("" | "~" | "null" | "Null" | "NULL"))
    }

    pub fn as_bool(&self) -> Option<bool> {
        match self.plain()? {
            "true" | "True" | "TRUE" => Some(true),
            "false" | "False" | "FALSE" => Some(false),
            _ => None,
        }
    }

    /// Decimal, `0x` hex or `0o` octal integers (plain scalars only).
    pub fn as_i64(&self) -> Option<i64> {
        let s = self.plain()?;
        let (neg, body) = match s.strip_prefix('-') {
            Some(b) => (true, b),
            None => (false, s.strip_prefix('+').unwrap_or(s)),
        };
        let parsed = if let Some(h) = body.strip_prefix("0x") {
            i64::from_str_radix(h, 16).ok()
        } else if let Some(o) = body.strip_prefix("0o") {
            i64::from_str_radix(o, 8).ok()
        } else if !body.is_empty() && body.bytes().all(|b| b.is_ascii_digit()) {
            body.parse::<i64>().ok()
        } else {
            None
        }?;
        Some(if neg { parsed.checked_neg()? } else { parsed })
    }

    /// Any number (integers convert), including `.inf` and `.nan`.
    pub fn as_f64(&self) -> Option<f64> {
        if let Some(i) = self.as_i64() {
            return Some(i as f64);
        }
        let s = self.plain()?;
        match s {
            ".inf" | ".Inf" | ".INF" | "+.inf" | "+.Inf" | "+.INF" => Some(f64::INFINITY),
            "-.inf" | "-.Inf" | "-.INF" => Some(f64::NEG_INFINITY),
            ".nan" | ".NaN" | ".NAN" => Some(f64::NAN),
            _ => {
                // Rust's parser also takes "inf", "nan", "infinity": not YAML.
                let ok = s
                    .bytes()
                    .all(|b| b.is_ascii_digit() || matches!(b, b'.' | b'e' | b'E' | b'+' | b'-'))
                    && s.bytes().any(|b| b.is_ascii_digit());
                if ok {
                    s.parse::<f64>().ok()
                } else {
                    None
                }
            }
        }
    }

    pub fn yaml_type(&self) -> YamlType {
        if self.is_null() {
            YamlType::Null
        } else if self.as_bool().is_some() {
            YamlType::Bool
        } else if self.as_i64().is_some() {
            YamlType::Int
        } else if self.as_f64().is_some() {
            YamlType::Float
        } else {
            YamlType::Str
        }
    }
}

impl Yaml {
    pub fn yaml_type(&self) -> YamlType {
        match &self.kind {
            YamlKind::Map(_) => YamlType::Map,
            YamlKind::Seq(_) => YamlType::Seq,
            YamlKind::Scalar(s) => s.yaml_type(),
        }
    }

    /// `a mapping`, `a list`, `a string`, ... (for "expected X, found Y").
    pub fn describe(&self) -> &'static str {
        self.yaml_type().describe()
    }

    pub fn as_map(&self) -> Option<&[(Key, Yaml)]> {
        match &self.kind {
            YamlKind::Map(m) => Some(m),
            _ => None,
        }
    }

    pub fn as_seq(&self) -> Option<&[Yaml]> {
        match &self.kind {
            YamlKind::Seq(s) => Some(s),
            _ => None,
        }
    }

    pub fn as_scalar(&self) -> Option<&Scalar> {
        match &self.kind {
            YamlKind::Scalar(s) => Some(s),
            _ => None,
        }
    }

    pub fn is_null(&self) -> bool {
        self.as_scalar().is_some_and(Scalar::is_null)
    }

    pub fn as_bool(&self) -> Option<bool> {
        self.as_scalar()?.as_bool()
    }

    pub fn as_i64(&self) -> Option<i64> {
        self.as_scalar()?.as_i64()
    }

    pub fn as_f64(&self) -> Option<f64> {
        self.as_scalar()?.as_f64()
    }

    /// A string: any quoted scalar, or a plain one that is not null, a
    /// boolean or a number.
    pub fn as_str(&self) -> Option<&str> {
        let s = self.as_scalar()?;
        (s.quoted || s.yaml_type() == YamlType::Str).then_some(s.raw.as_str())
    }

    /// The scalar's text whatever its type (e.g. for names written `1`).
    pub fn scalar_text(&self) -> Option<&str> {
        self.as_scalar().map(|s| s.raw.as_str())
    }

    /// The value under `key` in a mapping.
    pub fn get(&self, key: &str) -> Option<&Yaml> {
        self.entry(key).map(|(_, v)| v)
    }

    /// The key and value under `key` in a mapping.
    pub fn entry(&self, key: &str) -> Option<(&Key, &Yaml)> {
        self.as_map()?
            .iter()
            .find(|(k, _)| k.text == key)
            .map(|(k, v)| (k, v))
    }

    /// The span of the node's first line only (for underlining a mapping or
    /// list, which may run over many lines): the first key of a mapping.
    pub fn head_span(&self) -> Span {
        match &self.kind {
            YamlKind::Map(m) => m.first().map(|(k, _)| k.span).unwrap_or(self.span),
            _ => self.span,
        }
    }
}

/// Parses a whole file into one document (empty text gives a null scalar).
pub fn parse(file: &SourceFile) -> Result<Yaml, Diagnostic> {
    parse_with_depth(file, DEFAULT_MAX_DEPTH)
}

/// [`parse`] with an explicit nesting limit (mappings and lists count one
/// level each).
pub fn parse_with_depth(file: &SourceFile, max_depth: usize) -> Result<Yaml, Diagnostic> {
    parse_with_limits(file, max_depth, MAX_VALUES)
}

/// [`parse_with_depth`] with an explicit bound on the values (scalars,
/// lists, mappings and mapping keys, each counting one).
pub fn parse_with_limits(
    file: &SourceFile,
    max_depth: usize,
    max_values: usize,
) -> Result<Yaml, Diagnostic> {
    // The value bound first, by a scan of the events that builds nothing
    // and stops at the bound: a huge file costs a bounded prefix (the
    // syntax pass below loads a whole document's events at once).
    if let Some(d) = past_value_bound(file, max_values) {
        return Err(d);
    }
    if let Err(e) = serde_yaml::from_str::<serde::de::IgnoredAny>(&file.text) {
        let msg = e.to_string();
        // serde_yaml's own recursion limit is lower than ours, and it
        // reports duplicate keys and extra documents without a precise
        // place; the event pass below reports those with locations.
        // An alias bomb trips serde_yaml's repetition limit: the event pass
        // names the anchor it starts from instead of a "syntax error".
        let ours = [
            "recursion limit exceeded",
            "repetition limit exceeded",
            "duplicate entry",
            "more than one document",
        ];
        if !ours.iter().any(|m| msg.contains(m)) {
            return Err(serde_error(file, &e));
        }
    }
    Builder::new(file, max_depth, max_values).run()
}

/// The most YAML values (scalars, lists, mappings, keys) one file may hold:
/// far above any tree or world a person writes (a big generated mall has
/// tens of thousands), low enough that refusing a wrong file stays cheap.
pub const MAX_VALUES: usize = 500_000;

fn too_many_values(file: &SourceFile, max_values: usize, at: usize) -> Diagnostic {
    Diagnostic::error(format!(
        "this file holds more than {max_values} YAML values; no tree or world is \
         that large (a generated file? split it into files that `include` each other)"
    ))
    .at(file, Span::point(at))
}

/// The error for a document holding more than `max_values` values
/// (scalars, keys included, lists and mappings), found by a scan of its
/// events that builds nothing; `None` when it holds fewer, or when the scan
/// meets what the passes after it explain better (a syntax error, an alias).
fn past_value_bound(file: &SourceFile, max_values: usize) -> Option<Diagnostic> {
    let mut parser = Parser::new_from_str(&file.text);
    let mut values = 0usize;
    loop {
        match parser.next_token() {
            Ok((Event::Alias(_) | Event::StreamEnd, _)) | Err(_) => return None,
            Ok((Event::Scalar(..) | Event::SequenceStart(..) | Event::MappingStart(..), m)) => {
                values += 1;
                if values > max_values {
                    let at = file.offset_of(m.line(), m.col());
                    return Some(too_many_values(file, max_values, at));
                }
            }
            Ok(_) => {}
        }
    }
}

fn serde_error(file: &SourceFile, e: &serde_yaml::Error) -> Diagnostic {
    // libyaml's text reads "WHAT at line L column C, while parsing X at line
    // L2 column C2"; the location line shows the first place, a note the
    // context.
    let full = e.to_string();
    let (head, context) = match full.split_once(", while ") {
        Some((h, c)) => (h.to_string(), Some(format!("while {c}"))),
        None => (full.clone(), None),
    };
    let head = match head.find(" at line ") {
        Some(i) => head[..i].to_string(),
        None => head,
    };
    let mut d = Diagnostic::error(format!("YAML syntax error: {head}"));
    // Line and column (characters), which stay right on non-ASCII lines
    // whatever unit libyaml's index counts in.
    let at = |line: usize, col: usize| Span::point(file.offset_of(line, col.saturating_sub(1)));
    let main = e.location().map(|l| (l.line(), l.column()));
    // An unclosed quote or bracket is reported where the file ends; the
    // place that opened it (libyaml's context) is where to look.
    let ctx_loc = context.as_deref().and_then(line_col_in);
    let at_end = main.is_some_and(|(l, _)| {
        let last = file.text.trim_end().lines().count().max(1);
        l > last || file.offset_of(l, 0) >= file.text.trim_end().len()
    });
    d = match (main, ctx_loc) {
        (Some(_), Some((l, c))) if at_end => {
            let what = context.clone().unwrap_or_default();
            d.at(file, at(l, c))
                .note(format!("{what}; the file ends before it is closed"))
        }
        (Some((l, c)), _) => {
            let d = d.at(file, at(l, c));
            match &context {
                Some(c) => d.note(c.clone()),
                None => d,
            }
        }
        (None, _) => d.at(file, Span::point(0)),
    };
    d
}

/// `... at line L column C` → `(L, C)`.
fn line_col_in(text: &str) -> Option<(usize, usize)> {
    let i = text.rfind(" at line ")?;
    let rest = &text[i + " at line ".len()..];
    let (l, rest) = rest.split_once(" column ")?;
    let c: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    Some((l.trim().parse().ok()?, c.parse().ok()?))
}

enum Frame {
    Map {
        start: usize,
        entries: Vec<(Key, Yaml)>,
        pending_key: Option<Key>,
    },
    Seq {
        start: usize,
        items: Vec<Yaml>,
    },
}

struct Builder<'a> {
    file: &'a SourceFile,
    max_depth: usize,
    stack: Vec<Frame>,
    root: Option<Yaml>,
    documents: usize,
    /// Values (scalars, keys included, lists, mappings) so far, and the bound.
    values: usize,
    max_values: usize,
}

impl<'a> Builder<'a> {
    fn new(file: &'a SourceFile, max_depth: usize, max_values: usize) -> Self {
        Builder {
            file,
            max_depth,
            stack: Vec::new(),
            root: None,
            documents: 0,
            values: 0,
            max_values,
        }
    }

    /// Counts one value; past the bound, the error.
    fn count(&mut self, at: usize) -> Result<(), Diagnostic> {
        self.values += 1;
        if self.values > self.max_values {
            return Err(too_many_values(self.file, self.max_values, at));
        }
        Ok(())
    }

    fn offset(&self, m: &Marker) -> usize {
        self.file.offset_of(m.line(), m.col())
    }

    fn err(&self, msg: impl Into<String>, at: usize) -> Diagnostic {
        Diagnostic::error(msg).at(self.file, Span::point(at))
    }

    /// The span of a scalar token starting at `start`, found in the source.
    fn scalar_span(&self, start: usize, value: &str, style: TScalarStyle) -> Span {
        let rest = self.file.text.get(start..).unwrap_or("");
        let line_end = rest.find(['\n', '\r']).unwrap_or(rest.len());
        let line = &rest[..line_end];
        let len = match style {
            TScalarStyle::Plain => {
                if !value.is_empty() && line.starts_with(value) {
                    value.len()
                } else {
                    line.trim_end().len()
                }
            }
            TScalarStyle::SingleQuoted | TScalarStyle::DoubleQuoted => {
                let q = if matches!(style, TScalarStyle::SingleQuoted) {
                    '\''
                } else {
                    '"'
                };
                closing_quote(line, q).unwrap_or(line.trim_end().len())
            }
            _ => line.trim_end().len(),
        };
        Span::new(start, start + len)
    }

    fn run(mut self) -> Result<Yaml, Diagnostic> {
        let mut parser = Parser::new_from_str(&self.file.text);
        loop {
            let (ev, mark) = match parser.next_token() {
                Ok(x) => x,
                Err(e) => {
                    let at = self.offset(e.marker());
                    // The scanner caps flow nesting at 255 levels itself.
                    if e.info().contains("recursion limit") {
                        return Err(self.too_deep(at));
                    }
                    return Err(self.err(format!("YAML syntax error: {}", e.info()), at));
                }
            };
            let at = self.offset(&mark);
            match ev {
                Event::StreamEnd => break,
                Event::StreamStart | Event::Nothing | Event::DocumentEnd => {}
                Event::DocumentStart => {
                    self.documents += 1;
                    if self.documents > 1 {
                        return Err(self.err("a file must hold exactly one YAML document", at));
                    }
                }
                Event::Alias(_) => {
                    return Err(self
                        .err("YAML aliases (`*name`) are not supported", at)
                        .help("write the value out in full, or use an `include`/`subtree`"));
                }
                Event::Scalar(value, style, anchor, tag) => {
                    self.check_anchor_tag(anchor, tag.is_some(), at)?;
                    self.count(at)?;
                    let span = self.scalar_span(at, &value, style);
                    let quoted = !matches!(style, TScalarStyle::Plain);
                    self.push_value(
                        Yaml {
                            kind: YamlKind::Scalar(Scalar { raw: value, quoted }),
                            span,
                        },
                        at,
                    )?;
                }
                Event::SequenceStart(anchor, tag) => {
                    self.check_anchor_tag(anchor, tag.is_some(), at)?;
                    self.count(at)?;
                    self.open(
                        Frame::Seq {
                            start: at,
                            items: Vec::new(),
                        },
                        at,
                    )?;
                }
                Event::MappingStart(anchor, tag) => {
                    self.check_anchor_tag(anchor, tag.is_some(), at)?;
                    self.count(at)?;
                    self.open(
                        Frame::Map {
                            start: at,
                            entries: Vec::new(),
                            pending_key: None,
                        },
                        at,
                    )?;
                }
                Event::SequenceEnd | Event::MappingEnd => {
                    let node = match self.stack.pop() {
                        Some(Frame::Seq { start, items }) => Yaml {
                            kind: YamlKind::Seq(items),
                            span: Span::new(start, at),
                        },
                        Some(Frame::Map { start, entries, .. }) => Yaml {
                            kind: YamlKind::Map(entries),
                            span: Span::new(start, at),
                        },
                        None => return Err(self.err("YAML syntax error: unbalanced end", at)),
                    };
                    self.push_value(node, at)?;
                }
            }
        }
        Ok(self.root.unwrap_or(Yaml {
            kind: YamlKind::Scalar(Scalar {
                raw: String::new(),
                quoted: false,
            }),
            span: Span::point(0),
        }))
    }

    fn check_anchor_tag(&self, anchor: usize, tagged: bool, at: usize) -> Result<(), Diagnostic> {
        if anchor != 0 {
            // The event's mark lies after the anchor; point at the `&`.
            let amp = self
                .file
                .text
                .get(..at)
                .and_then(|t| t.rfind('&'))
                .unwrap_or(at);
            return Err(self
                .err("YAML anchors (`&name`) are not supported", amp)
                .help("write the value out in full, or use an `include`/`subtree`"));
        }
        if tagged {
            return Err(self.err("YAML tags (`!tag`) are not supported", at));
        }
        Ok(())
    }

    fn too_deep(&self, at: usize) -> Diagnostic {
        self.err(
            format!("YAML nesting deeper than {} levels", self.max_depth),
            at,
        )
    }

    fn open(&mut self, frame: Frame, at: usize) -> Result<(), Diagnostic> {
        if self.stack.len() >= self.max_depth {
            return Err(self.too_deep(at));
        }
        self.stack.push(frame);
        Ok(())
    }

    fn push_value(&mut self, node: Yaml, at: usize) -> Result<(), Diagnostic> {
        let file = self.file;
        match self.stack.last_mut() {
            None => {
                self.root = Some(node);
                Ok(())
            }
            Some(Frame::Seq { items, .. }) => {
                items.push(node);
                Ok(())
            }
            Some(Frame::Map {
                entries,
                pending_key,
                ..
            }) => match pending_key.take() {
                Some(key) => {
                    entries.push((key, node));
                    Ok(())
                }
                None => {
                    let YamlKind::Scalar(s) = node.kind else {
                        return Err(Diagnostic::error(
                            "mapping keys must be plain strings, not lists or mappings",
                        )
                        .at(file, Span::point(at)));
                    };
                    if let Some((first, _)) = entries.iter().find(|(k, _)| k.text == s.raw) {
                        return Err(Diagnostic::error(format!("duplicate key `{}`", s.raw))
                            .at(file, node.span)
                            .related("first written here", file, first.span, None));
                    }
                    *pending_key = Some(Key {
                        text: s.raw,
                        span: node.span,
                    });
                    Ok(())
                }
            },
        }
    }
}

/// Byte length up to and including the closing quote of a quoted scalar
/// that starts at `line[0]`.
fn closing_quote(line: &str, q: char) -> Option<usize> {
    let mut chars = line.char_indices().skip(1).peekable();
    while let Some((i, c)) = chars.next() {
        if q == '"' && c == '\\' {
            chars.next();
        } else if c == q {
            if q == '\'' && chars.peek().map(|(_, c)| *c) == Some('\'') {
                chars.next();
                continue;
            }
            return Some(i + c.len_utf8());
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(text: &str) -> Result<Yaml, Diagnostic> {
        parse(&SourceFile::new("t.yaml", text))
    }

    #[test]
    fn spans_and_types() {
        let text = "a:\n  b: [1, 2.5, \"x\", true, ~]\n  'c d': plain text\n";
        let y = p(text).unwrap();
        let a = y.get("a").unwrap();
        let (bk, b) = a.entry("b").unwrap();
        assert_eq!(&text[bk.span.start..bk.span.end], "b");
        let items = b.as_seq().unwrap();
        assert_eq!(items[0].as_i64(), Some(1));
        assert_eq!(items[1].as_f64(), Some(2.5));
        assert_eq!(items[1].as_i64(), None);
        assert_eq!(items[2].as_str(), Some("x"));
        assert_eq!(&text[items[2].span.start..items[2].span.end], "\"x\"");
        assert_eq!(items[3].as_bool(), Some(true));
        assert!(items[4].is_null());
        let (ck, c) = a.entry("c d").unwrap();
        assert_eq!(&text[ck.span.start..ck.span.end], "'c d'");
        assert_eq!(&text[c.span.start..c.span.end], "plain text");
        assert_eq!(
            a.as_map()
                .unwrap()
                .iter()
                .map(|(k, _)| k.text.as_str())
                .collect::<Vec<_>>(),
            ["b", "c d"]
        );
    }

    #[test]
    fn spans_on_non_ascii_lines() {
        let text = "a: \"é€\"\nb: [ü, 'ä', x]\n";
        let y = p(text).unwrap();
        let items = y.get("b").unwrap().as_seq().unwrap();
        let spans: Vec<&str> = items
            .iter()
            .map(|i| &text[i.span.start..i.span.end])
            .collect();
        assert_eq!(spans, ["ü", "'ä'", "x"]);
        let a = y.get("a").unwrap();
        assert_eq!(&text[a.span.start..a.span.end], "\"é€\"");
    }

    #[test]
    fn quoted_numbers_are_strings() {
        let y = p("x: '5'").unwrap();
        assert_eq!(y.get("x").unwrap().as_i64(), None);
        assert_eq!(y.get("x").unwrap().as_str(), Some("5"));
    }

    #[test]
    fn errors() {
        let e = p("a: 1\na: 2\n").unwrap_err();
        assert!(e.message.contains("duplicate"), "{e}");
        assert_eq!((e.line, e.col), (2, 1));
        assert_eq!(e.related.len(), 1);
        let e = p("a: &x 1\nb: *x\n").unwrap_err();
        assert!(e.message.contains("anchors"), "{e}");
        let e = p("a: [1, 2\n").unwrap_err();
        assert!(e.message.starts_with("YAML syntax error"), "{e}");
        assert!(e.line >= 1);
        let e = p("a: 1\n---\nb: 2\n").unwrap_err();
        assert!(e.message.contains("one YAML document"), "{e}");
        let deep = "[".repeat(300) + &"]".repeat(300);
        let e = p(&deep).unwrap_err();
        assert!(e.message.contains("nesting"), "{e}");
        let block: String = (0..300)
            .map(|i| format!("{}- \n", "  ".repeat(i)))
            .collect();
        let e = p(&block).unwrap_err();
        assert!(e.message.contains("nesting deeper than 256"), "{e}");
        assert_eq!(e.line, 257);
        let e = p("? [a]\n: 1\n").unwrap_err();
        assert!(e.message.contains("keys"), "{e}");
    }

    #[test]
    fn syntax_error_column_on_non_ascii_line() {
        let e = p("a: \"é€\" ]\n").unwrap_err();
        assert!(e.message.starts_with("YAML syntax error"), "{e}");
        assert_eq!((e.line, e.col), (1, 9), "{e}");
    }

    #[test]
    fn empty_is_null() {
        assert!(p("").unwrap().is_null());
        assert!(p("# only a comment\n").unwrap().is_null());
    }
}
