//! `history.jsonl`: the appending writer and the readers.

use super::event::{Event, EventKind, HistoryClock};
use super::facts::HistoryFacts;
use super::text::{parse_text_log, render_line, utc, TextLog};
use crate::files::{FileError, FileQueue, JsonlWriter, LineWriter};
use std::path::{Path, PathBuf};

/// Appends events to `history.jsonl`, one flushed line each, and keeps the
/// running [`HistoryFacts`].
#[derive(Debug)]
pub struct HistoryWriter {
    clock: HistoryClock,
    out: JsonlWriter,
    facts: HistoryFacts,
    /// The original text form, appended per event (times in UTC).
    text: Option<LineWriter>,
}

impl HistoryWriter {
    /// Creates (truncates) `path`.
    pub fn create(path: &Path, clock: HistoryClock) -> Result<Self, FileError> {
        Ok(HistoryWriter {
            clock,
            out: JsonlWriter::create(path)?,
            facts: HistoryFacts::default(),
            text: None,
        })
    }

    /// Also writes the original text log (`historical_robot_trajectory.json`)
    /// at `path` (created, truncated), one line per event as it happens, so
    /// a killed run leaves it as current as `history.jsonl`.
    pub fn with_text(mut self, path: &Path) -> Result<Self, FileError> {
        self.text = Some(LineWriter::create(path)?);
        Ok(self)
    }

    /// From now on both files are written through `queue` (the writer
    /// thread: a tick recording an event does not wait on the disk).
    pub fn queued(mut self, queue: &FileQueue) -> Result<Self, FileError> {
        self.out = self.out.queued(queue)?;
        self.text = match self.text.take() {
            Some(t) => Some(t.queued(queue)?),
            None => None,
        };
        Ok(self)
    }

    /// Continues an existing `history.jsonl` (a resumed run): its events
    /// rebuild the facts, new events are appended. A missing file starts empty.
    pub fn open_append(path: &Path, clock: HistoryClock) -> Result<Self, HistoryError> {
        let facts = match std::fs::metadata(path) {
            Ok(_) => HistoryFacts::from_events(&read_jsonl(path)?),
            Err(_) => HistoryFacts::default(),
        };
        Ok(HistoryWriter {
            clock,
            out: JsonlWriter::open_append(path)?,
            facts,
            text: None,
        })
    }

    /// Records an event at robot time `t`: writes it and updates the facts.
    pub fn record(&mut self, t: f64, kind: EventKind) -> Result<Event, FileError> {
        let ev = self.clock.event(t, kind);
        self.out.append(&ev)?;
        self.facts.apply(&ev);
        if let Some(w) = self.text.as_mut() {
            if let Some(line) = render_line(&ev, utc()) {
                w.line(&line)?;
            }
        }
        Ok(ev)
    }

    pub fn facts(&self) -> &HistoryFacts {
        &self.facts
    }

    pub fn clock(&self) -> HistoryClock {
        self.clock
    }
}

/// A history file that could not be read.
#[derive(Debug, thiserror::Error)]
pub enum HistoryError {
    #[error(transparent)]
    File(#[from] FileError),
    /// Not a readable input file (a device, too large, not UTF-8).
    #[error("history: {0}")]
    Read(#[from] canopy_diag::ReadError),
    #[error("history {path}: line {line}: {message}")]
    Line {
        path: PathBuf,
        line: usize,
        message: String,
    },
}

/// Reads a `history.jsonl` file. Blank lines are skipped; a bad line is an
/// error naming the line, except a truncated last line (a crash mid-write),
/// which is dropped.
pub fn read_jsonl(path: &Path) -> Result<Vec<Event>, HistoryError> {
    let text = crate::files::read_text(path)?;
    parse_jsonl(&text, path)
}

/// Parses JSON Lines history text; `path` names the source in errors.
pub fn parse_jsonl(text: &str, path: &Path) -> Result<Vec<Event>, HistoryError> {
    let mut out = Vec::new();
    let complete = text.ends_with('\n');
    let lines: Vec<&str> = text.lines().collect();
    for (i, line) in lines.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<Event>(line) {
            Ok(ev) => out.push(ev),
            Err(_) if i + 1 == lines.len() && !complete => break,
            Err(e) => {
                return Err(HistoryError::Line {
                    path: path.to_path_buf(),
                    line: i + 1,
                    message: e.to_string(),
                })
            }
        }
    }
    Ok(out)
}

/// Reads a history file of either kind: JSON Lines (a `.jsonl` name, or a
/// first non-blank line starting with `{`) or the original text log.
/// Returns the events and the text parser's warnings.
pub fn read_any(path: &Path) -> Result<TextLog, HistoryError> {
    let text = crate::files::read_text(path)?;
    let is_jsonl = path.extension().is_some_and(|e| e == "jsonl")
        || text
            .lines()
            .find(|l| !l.trim().is_empty())
            .is_some_and(|l| l.trim_start().starts_with('{'));
    if is_jsonl {
        Ok(TextLog {
            events: parse_jsonl(&text, path)?,
            warnings: Vec::new(),
        })
    } else {
        Ok(parse_text_log(&text))
    }
}
