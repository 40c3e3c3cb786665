//! Source files and byte-offset <-> line/column conversion.

use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A byte range `start..end` in a [`SourceFile`]'s text.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Span {
    pub start: usize,
    pub end: usize,
}

impl Span {
    pub fn new(start: usize, end: usize) -> Span {
        Span {
            start,
            end: end.max(start),
        }
    }

    /// An empty span at `at` (rendered as a single caret).
    pub fn point(at: usize) -> Span {
        Span { start: at, end: at }
    }
}

/// A file's path and text, with a line table for locating spans.
#[derive(Debug, PartialEq, Eq)]
pub struct SourceFile {
    pub path: PathBuf,
    pub text: String,
    /// Byte offset where each line starts (line 1 at index 0).
    line_starts: Vec<usize>,
}

/// Errors reading a source file from disk.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("cannot read `{path}`: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("`{path}` is not valid UTF-8: line {line}, column {col} (byte offset {offset})")]
    NotUtf8 {
        path: PathBuf,
        offset: usize,
        line: usize,
        col: usize,
    },
    #[error("`{path}` is not a regular file")]
    NotAFile { path: PathBuf },
    #[error("`{path}` is too large ({size} bytes; the limit is {limit})")]
    TooLarge {
        path: PathBuf,
        size: u64,
        limit: u64,
    },
}

/// The largest file [`SourceFile::read`] accepts: far above any tree or
/// world file, low enough that a wrong path cannot exhaust memory.
pub const MAX_FILE_BYTES: u64 = 16 * 1024 * 1024;

/// Checks that `path` is an input file canopy may read whole: a regular
/// file (devices and FIFOs are refused: `/dev/zero` would never end) of at
/// most `limit` bytes. Returns its size. Readers that do not go through
/// [`SourceFile::read`] (images, traces) call this first, so every input
/// gets the same messages.
pub fn check_input_file(path: &Path, limit: u64) -> Result<u64, ReadError> {
    let meta = std::fs::metadata(path).map_err(|source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if !meta.is_file() {
        return Err(ReadError::NotAFile {
            path: path.to_path_buf(),
        });
    }
    if meta.len() > limit {
        return Err(ReadError::TooLarge {
            path: path.to_path_buf(),
            size: meta.len(),
            limit,
        });
    }
    Ok(meta.len())
}

impl SourceFile {
    /// Wraps in-memory text (tests, stdin) under a display path.
    pub fn new(path: impl Into<PathBuf>, text: impl Into<String>) -> Arc<SourceFile> {
        let text = text.into();
        let line_starts = line_starts(&text);
        Arc::new(SourceFile {
            path: path.into(),
            text,
            line_starts,
        })
    }

    /// Reads a regular file of at most [`MAX_FILE_BYTES`]; invalid UTF-8 is
    /// an error, not a lossy conversion. (Devices and FIFOs are refused:
    /// reading `/dev/zero` would never end.)
    pub fn read(path: &Path) -> Result<Arc<SourceFile>, ReadError> {
        use std::io::Read;
        let io = |source| ReadError::Io {
            path: path.to_path_buf(),
            source,
        };
        let len = check_input_file(path, MAX_FILE_BYTES)?;
        let too_large = |size| ReadError::TooLarge {
            path: path.to_path_buf(),
            size,
            limit: MAX_FILE_BYTES,
        };
        let mut bytes = Vec::with_capacity(len as usize);
        std::fs::File::open(path)
            .map_err(io)?
            .take(MAX_FILE_BYTES + 1)
            .read_to_end(&mut bytes)
            .map_err(io)?;
        if bytes.len() as u64 > MAX_FILE_BYTES {
            return Err(too_large(bytes.len() as u64));
        }
        Self::from_bytes(path, bytes)
    }

    /// Wraps raw bytes, rejecting invalid UTF-8 (located by line and
    /// column). A leading UTF-8 byte-order mark, which some editors write,
    /// is dropped.
    pub fn from_bytes(path: &Path, mut bytes: Vec<u8>) -> Result<Arc<SourceFile>, ReadError> {
        if bytes.starts_with(&[0xEF, 0xBB, 0xBF]) {
            bytes.drain(..3);
        }
        match String::from_utf8(bytes) {
            Ok(text) => Ok(SourceFile::new(path, text)),
            Err(e) => {
                let offset = e.utf8_error().valid_up_to();
                let good = &e.as_bytes()[..offset];
                let line = good.iter().filter(|&&b| b == b'\n').count() + 1;
                let start = good.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
                // The valid prefix is UTF-8: count characters, not bytes.
                let col = std::str::from_utf8(&good[start..]).map_or(0, |s| s.chars().count()) + 1;
                Err(ReadError::NotUtf8 {
                    path: path.to_path_buf(),
                    offset,
                    line,
                    col,
                })
            }
        }
    }

    /// Number of lines (at least 1).
    pub fn line_count(&self) -> usize {
        self.line_starts.len()
    }

    /// The text of 1-based `line`, without its line break.
    pub fn line_text(&self, line: usize) -> Option<&str> {
        let start = *self.line_starts.get(line.checked_sub(1)?)?;
        let end = self
            .line_starts
            .get(line)
            .copied()
            .unwrap_or(self.text.len());
        let s = self.text.get(start..end)?;
        Some(s.trim_end_matches(['\n', '\r']))
    }

    /// 1-based line and column (in characters) of a byte offset, clamped to
    /// the text.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let offset = floor_char_boundary(&self.text, offset.min(self.text.len()));
        let idx = match self.line_starts.binary_search(&offset) {
            Ok(i) => i,
            Err(i) => i.saturating_sub(1),
        };
        let start = self.line_starts.get(idx).copied().unwrap_or(0);
        let col = self
            .text
            .get(start..offset)
            .map(|s| s.chars().count())
            .unwrap_or(0);
        (idx + 1, col + 1)
    }

    /// Byte offset of a 1-based line and 0-based character column, clamped
    /// to the line.
    pub fn offset_of(&self, line: usize, col0: usize) -> usize {
        let Some(text) = self.line_text(line) else {
            return self.text.len();
        };
        let start = self.line_starts[line - 1];
        let within: usize = text.chars().take(col0).map(char::len_utf8).sum();
        start + within
    }
}

fn line_starts(text: &str) -> Vec<usize> {
    let mut starts = vec![0];
    let bytes = text.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'\n' => starts.push(i + 1),
            // A lone CR is a line break in YAML too; CRLF counts once.
            b'\r' if bytes.get(i + 1) != Some(&b'\n') => starts.push(i + 1),
            _ => {}
        }
        i += 1;
    }
    starts
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while i > 0 && !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_and_columns() {
        let f = SourceFile::new("x.yaml", "ab\r\ncé d\rlast");
        assert_eq!(f.line_count(), 3);
        assert_eq!(f.line_text(2), Some("cé d"));
        assert_eq!(f.line_text(3), Some("last"));
        assert_eq!(f.line_text(4), None);
        let d = f.text.find('d').unwrap();
        assert_eq!(f.line_col(d), (2, 4));
        assert_eq!(f.offset_of(2, 3), d);
        assert_eq!(f.line_col(10_000), (3, 5));
    }

    #[test]
    fn read_refuses_non_files_and_bad_utf8() {
        let dir = std::env::temp_dir();
        assert!(matches!(
            SourceFile::read(&dir),
            Err(ReadError::NotAFile { .. })
        ));
        assert!(matches!(
            SourceFile::read(Path::new("/definitely/not/here.yaml")),
            Err(ReadError::Io { .. })
        ));
        assert!(matches!(
            SourceFile::from_bytes(Path::new("x"), vec![b'a', 0xff]),
            Err(ReadError::NotUtf8 { offset: 1, .. })
        ));
    }
}
