//! Streaming reader of tick traces.
//!
//! Reads one line at a time (a trace of a long run never sits in memory
//! whole) and checks each record as it comes: the header first, known node
//! ids, strictly increasing tick numbers, non-decreasing times, nothing after
//! the `end` record. Every error names the file and the 1-based line.
//!
//! A run killed mid-write leaves its last line cut. With
//! [`TraceReader::allow_truncated_tail`] the reader stops cleanly before
//! such a line and keeps the error in [`TraceReader::truncation`], so a
//! command can use the complete ticks and warn about the rest.

use super::{EndRecord, Header, Record, TickRecord, FORMAT, READS_VERSIONS, VERSION};
use std::collections::HashSet;
use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

/// What is wrong with a trace.
#[derive(Debug, thiserror::Error)]
pub enum TraceErrorKind {
    #[error("cannot read: {0}")]
    Io(#[from] std::io::Error),
    #[error("empty file: a trace starts with a header line")]
    Empty,
    #[error("empty line")]
    EmptyLine,
    #[error("last line is cut mid-way (truncated trace): {0}")]
    Truncated(String),
    #[error("not valid JSON: {0}")]
    BadJson(String),
    #[error("not a trace record: {0}")]
    BadRecord(String),
    #[error("the first line must be the header, found a `{0}` record")]
    HeaderMissing(&'static str),
    #[error("a second header record (the header belongs on line 1 only)")]
    SecondHeader,
    #[error("not a canopy trace: format is `{0}`, expected `{FORMAT}`")]
    BadFormat(String),
    #[error(
        "trace format version {0} is not supported (this canopy reads versions 1 to {VERSION})"
    )]
    UnsupportedVersion(u32),
    #[error("bad node table: {0}")]
    BadNodeTable(String),
    #[error("bad header: {0}")]
    BadHeader(String),
    #[error("unknown node id {id} in `{field}` (the header declares ids 0..{count})")]
    UnknownNode {
        id: u32,
        field: &'static str,
        count: usize,
    },
    #[error("node {0} listed twice in one tick")]
    DuplicateNode(u32),
    #[error("tick number {got} does not increase (previous tick {prev})")]
    NonMonotonicTick { prev: u64, got: u64 },
    #[error("time {got} s goes backwards (previous tick at {prev} s)")]
    NonMonotonicTime { prev: f64, got: f64 },
    #[error("time {0} is not a finite number")]
    BadTime(f64),
    #[error("a record after the `end` record")]
    AfterEnd,
    #[error("not a regular file")]
    NotAFile,
    #[error("line longer than {MAX_LINE_BYTES} bytes")]
    LineTooLong,
}

/// The longest trace line read (a header of a very large tree stays far
/// below; a file without newlines cannot exhaust memory).
pub const MAX_LINE_BYTES: u64 = 64 * 1024 * 1024;

/// A trace error with its location.
#[derive(Debug, thiserror::Error)]
#[error("{}{}: {kind}", file.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct TraceError {
    pub file: PathBuf,
    /// 1-based line; `None` when the file could not be opened.
    pub line: Option<usize>,
    pub kind: TraceErrorKind,
}

impl TraceError {
    /// Whether this is a last line cut mid-way (the lines before it are whole).
    pub fn is_truncated(&self) -> bool {
        matches!(self.kind, TraceErrorKind::Truncated(_))
    }
}

/// Reads a trace record by record; see the module docs.
pub struct TraceReader<R> {
    src: R,
    file: PathBuf,
    line: usize,
    buf: String,
    header: Header,
    last: Option<(u64, f64)>,
    ticks_read: u64,
    end: Option<EndRecord>,
    allow_truncated: bool,
    truncation: Option<TraceError>,
    failed: bool,
}

impl TraceReader<BufReader<File>> {
    /// Opens a trace file and reads its header.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, TraceError> {
        let path = path.as_ref();
        let io = |e| TraceError {
            file: path.to_path_buf(),
            line: None,
            kind: TraceErrorKind::Io(e),
        };
        // Devices and FIFOs are refused, as for tree and world files:
        // `/dev/zero` would never end.
        if !std::fs::metadata(path).map_err(io)?.is_file() {
            return Err(TraceError {
                file: path.to_path_buf(),
                line: None,
                kind: TraceErrorKind::NotAFile,
            });
        }
        let f = File::open(path).map_err(io)?;
        TraceReader::new(BufReader::new(f), path)
    }
}

/// One line as read: its text and whether it ended with a newline.
enum Line {
    Eof,
    Text { complete: bool },
}

impl<R: BufRead> TraceReader<R> {
    /// Reads the header from `src`; `file` names the source in errors.
    pub fn new(src: R, file: impl Into<PathBuf>) -> Result<Self, TraceError> {
        let mut r = TraceReader {
            src,
            file: file.into(),
            line: 0,
            buf: String::new(),
            header: Header {
                format: String::new(),
                version: 0,
                main: String::new(),
                nodes: Vec::new(),
                config: serde_json::Value::Null,
                seed: 0,
                rate_hz: 0.0,
                tree_hash: None,
            },
            last: None,
            ticks_read: 0,
            end: None,
            allow_truncated: false,
            truncation: None,
            failed: false,
        };
        let complete = match r.read_line()? {
            Line::Eof => {
                r.line = 1;
                return Err(r.err(TraceErrorKind::Empty));
            }
            Line::Text { complete } => complete,
        };
        let header = match r.parse(complete)? {
            Record::Header(h) => h,
            Record::Tick(_) => return Err(r.err(TraceErrorKind::HeaderMissing("tick"))),
            Record::End(_) => return Err(r.err(TraceErrorKind::HeaderMissing("end"))),
        };
        check_header(&header).map_err(|k| r.err(k))?;
        r.header = header;
        Ok(r)
    }

    /// Stop before a cut last line instead of failing; see [`Self::truncation`].
    pub fn allow_truncated_tail(mut self, allow: bool) -> Self {
        self.allow_truncated = allow;
        self
    }

    pub fn header(&self) -> &Header {
        &self.header
    }

    /// The file name used in errors.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// The `end` record, once read.
    pub fn end(&self) -> Option<&EndRecord> {
        self.end.as_ref()
    }

    /// The cut last line that was skipped (only with `allow_truncated_tail`).
    pub fn truncation(&self) -> Option<&TraceError> {
        self.truncation.as_ref()
    }

    /// Tick records returned so far.
    pub fn ticks_read(&self) -> u64 {
        self.ticks_read
    }

    /// The next tick, or `None` at the end of the trace (after an `end`
    /// record, at end of file, or before a skipped cut last line).
    pub fn next_tick(&mut self) -> Result<Option<TickRecord>, TraceError> {
        if self.failed {
            return Ok(None);
        }
        let res = self.next_tick_inner();
        if res.is_err() {
            self.failed = true;
        }
        res
    }

    fn next_tick_inner(&mut self) -> Result<Option<TickRecord>, TraceError> {
        loop {
            let complete = match self.read_line()? {
                Line::Eof => return Ok(None),
                Line::Text { complete } => complete,
            };
            let rec = match self.parse(complete) {
                Ok(rec) => rec,
                Err(e) if e.is_truncated() && self.allow_truncated => {
                    self.truncation = Some(e);
                    return Ok(None);
                }
                Err(e) => return Err(e),
            };
            if self.end.is_some() {
                return Err(self.err(TraceErrorKind::AfterEnd));
            }
            match rec {
                Record::Header(_) => return Err(self.err(TraceErrorKind::SecondHeader)),
                Record::Tick(t) => {
                    self.check_tick(&t)?;
                    self.last = Some((t.tick, t.t));
                    self.ticks_read += 1;
                    return Ok(Some(t));
                }
                Record::End(e) => {
                    self.check_time(e.tick, e.t, true)?;
                    let count = self.header.nodes.len();
                    if let Some(&id) = e.halted.iter().find(|&&id| id as usize >= count) {
                        return Err(self.err(TraceErrorKind::UnknownNode {
                            id,
                            field: "halted",
                            count,
                        }));
                    }
                    self.end = Some(e);
                    // Keep reading: anything after `end` is an error.
                }
            }
        }
    }

    fn read_line(&mut self) -> Result<Line, TraceError> {
        use std::io::Read;
        self.buf.clear();
        let n = (&mut self.src)
            .take(MAX_LINE_BYTES + 1)
            .read_line(&mut self.buf)
            .map_err(|e| TraceError {
                file: self.file.clone(),
                line: Some(self.line + 1),
                kind: TraceErrorKind::Io(e),
            })?;
        if n == 0 {
            return Ok(Line::Eof);
        }
        self.line += 1;
        if n as u64 > MAX_LINE_BYTES {
            self.buf = String::new();
            return Err(self.err(TraceErrorKind::LineTooLong));
        }
        let complete = self.buf.ends_with('\n');
        Ok(Line::Text { complete })
    }

    fn parse(&mut self, complete: bool) -> Result<Record, TraceError> {
        let text = self.buf.trim_end_matches(['\n', '\r']);
        if text.trim().is_empty() {
            return Err(self.err(TraceErrorKind::EmptyLine));
        }
        // First as plain JSON, so syntax errors and shape errors read apart.
        let value: serde_json::Value = match serde_json::from_str(text) {
            Ok(v) => v,
            Err(e) if !complete && e.is_eof() => {
                return Err(self.err(TraceErrorKind::Truncated(json_msg(&e))))
            }
            Err(e) => return Err(self.err(TraceErrorKind::BadJson(json_msg(&e)))),
        };
        serde_json::from_value(value)
            .map_err(|e| self.err(TraceErrorKind::BadRecord(e.to_string())))
    }

    fn check_tick(&self, t: &TickRecord) -> Result<(), TraceError> {
        self.check_time(t.tick, t.t, false)?;
        let count = self.header.nodes.len();
        let mut seen = HashSet::with_capacity(t.nodes.len());
        for &(id, _) in &t.nodes {
            self.known_nodes("nodes", [id], count)?;
            if !seen.insert(id) {
                return Err(self.err(TraceErrorKind::DuplicateNode(id)));
            }
        }
        self.known_nodes("halted", t.halted.iter().copied(), count)?;
        self.known_nodes("restarted", t.restarted.iter().copied(), count)?;
        self.known_nodes("reasons", t.reasons.iter().map(|&(id, _)| id), count)
    }

    /// The first of `ids` (from the tick's `field`) that is not one of the
    /// header's `count` nodes, as the error.
    fn known_nodes(
        &self,
        field: &'static str,
        ids: impl IntoIterator<Item = u32>,
        count: usize,
    ) -> Result<(), TraceError> {
        match ids.into_iter().find(|&id| id as usize >= count) {
            Some(id) => Err(self.err(TraceErrorKind::UnknownNode { id, field, count })),
            None => Ok(()),
        }
    }

    fn check_time(&self, tick: u64, t: f64, is_end: bool) -> Result<(), TraceError> {
        if !t.is_finite() {
            return Err(self.err(TraceErrorKind::BadTime(t)));
        }
        if let Some((pt, ptime)) = self.last {
            // The end record repeats the last tick's number.
            let bad_tick = if is_end { tick < pt } else { tick <= pt };
            if bad_tick {
                return Err(self.err(TraceErrorKind::NonMonotonicTick {
                    prev: pt,
                    got: tick,
                }));
            }
            if t < ptime {
                return Err(self.err(TraceErrorKind::NonMonotonicTime {
                    prev: ptime,
                    got: t,
                }));
            }
        }
        Ok(())
    }

    fn err(&self, kind: TraceErrorKind) -> TraceError {
        TraceError {
            file: self.file.clone(),
            line: Some(self.line),
            kind,
        }
    }
}

impl<R: BufRead> Iterator for TraceReader<R> {
    type Item = Result<TickRecord, TraceError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_tick().transpose()
    }
}

/// serde_json's message with its position given as a column only (the
/// line it counts is always 1: each record is parsed alone).
fn json_msg(e: &serde_json::Error) -> String {
    let full = e.to_string();
    let msg = match full.rfind(" at line ") {
        Some(i) => &full[..i],
        None => &full,
    };
    format!("{msg} (column {})", e.column())
}

/// Checks the header's own consistency: format, version, node table.
fn check_header(h: &Header) -> Result<(), TraceErrorKind> {
    if h.format != FORMAT {
        return Err(TraceErrorKind::BadFormat(h.format.clone()));
    }
    if !READS_VERSIONS.contains(&h.version) {
        return Err(TraceErrorKind::UnsupportedVersion(h.version));
    }
    if !(h.rate_hz.is_finite() && h.rate_hz > 0.0) {
        return Err(TraceErrorKind::BadHeader(format!(
            "rate_hz must be a positive number, got {}",
            h.rate_hz
        )));
    }
    if h.nodes.is_empty() {
        return Err(TraceErrorKind::BadNodeTable("no nodes".into()));
    }
    let n = h.nodes.len();
    let mut paths = HashSet::with_capacity(n);
    let mut roots = 0;
    for (i, node) in h.nodes.iter().enumerate() {
        if node.id as usize != i {
            return Err(TraceErrorKind::BadNodeTable(format!(
                "entry {i} has id {}; ids must be 0, 1, 2, ... in order",
                node.id
            )));
        }
        match node.parent {
            None => roots += 1,
            Some(p) if p as usize >= n => {
                return Err(TraceErrorKind::BadNodeTable(format!(
                    "node {i} (`{}`) has unknown parent {p}",
                    node.path
                )))
            }
            Some(p) if p as usize == i => {
                return Err(TraceErrorKind::BadNodeTable(format!(
                    "node {i} (`{}`) is its own parent",
                    node.path
                )))
            }
            Some(_) => {}
        }
        if !paths.insert(node.path.as_str()) {
            return Err(TraceErrorKind::BadNodeTable(format!(
                "two nodes share the path `{}`",
                node.path
            )));
        }
    }
    if roots != 1 {
        return Err(TraceErrorKind::BadNodeTable(format!(
            "{roots} nodes without a parent; exactly one root expected"
        )));
    }
    // Every chain of parents must reach the root (no cycles). Each node is
    // walked once: a chain stops at a node already known to reach the root,
    // so a deep chain costs n steps, not n * depth.
    const UNKNOWN: u8 = 0;
    const ON_PATH: u8 = 1;
    const REACHES_ROOT: u8 = 2;
    let mut state = vec![UNKNOWN; n];
    let mut path = Vec::new();
    for start in 0..n {
        let mut cur = start;
        while state[cur] == UNKNOWN {
            state[cur] = ON_PATH;
            path.push(cur);
            match h.nodes[cur].parent {
                Some(p) => cur = p as usize,
                None => break,
            }
        }
        if state[cur] == ON_PATH && h.nodes[cur].parent.is_some() {
            return Err(TraceErrorKind::BadNodeTable(format!(
                "node {cur} (`{}`) is on a cycle of parents",
                h.nodes[cur].path
            )));
        }
        for &k in &path {
            state[k] = REACHES_ROOT;
        }
        path.clear();
    }
    Ok(())
}
