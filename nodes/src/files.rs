//! Crash-safe file writing: every file a run writes is either replaced
//! atomically (temp file in the same directory, fsync, rename) or appended
//! line by line with a flush, so a run killed at any moment leaves valid files.

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// An I/O failure on a named file.
#[derive(Debug, thiserror::Error)]
#[error("{action} {path}: {source}")]
pub struct FileError {
    /// What was being done ("write", "read", "append to", ...).
    pub action: &'static str,
    pub path: PathBuf,
    #[source]
    pub source: io::Error,
}

impl FileError {
    pub fn new(action: &'static str, path: &Path, source: io::Error) -> Self {
        FileError {
            action,
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Reads an input file (a map, a history) as text under the limits tree and
/// world files have, with the same messages: a regular file (devices and
/// FIFOs are refused: `/dev/zero` would never end) of at most
/// [`canopy_diag::MAX_FILE_BYTES`], valid UTF-8 (a leading BOM is dropped).
pub fn read_text(path: &Path) -> Result<String, canopy_diag::ReadError> {
    let f = canopy_diag::SourceFile::read(path)?;
    let text = match std::sync::Arc::try_unwrap(f) {
        Ok(f) => f.text,
        Err(f) => f.text.clone(),
    };
    Ok(match text.strip_prefix('\u{feff}') {
        Some(t) => t.to_string(),
        None => text,
    })
}

/// Replaces `path` with `bytes` atomically: writes a temp file next to it,
/// fsyncs it, renames it over `path`, then fsyncs the directory (best effort)
/// so the rename itself survives a power cut.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    replace_file(path, bytes, true)
}

/// As [`write_atomic`]; with `sync` false the data is not forced to disk
/// (the replacement is still atomic for readers and for a killed process,
/// not for a power cut): for files rewritten often, like a run's
/// in-progress summary.
pub fn replace_file(path: &Path, bytes: &[u8], sync: bool) -> Result<(), FileError> {
    let err = |e| FileError::new("write", path, e);
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let file_name = path
        .file_name()
        .ok_or_else(|| err(io::Error::new(io::ErrorKind::InvalidInput, "no file name")))?;
    // The pid keeps two processes writing the same file from sharing a temp name.
    let tmp = dir.join(format!(
        ".{}.tmp.{}",
        file_name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        if sync {
            f.sync_all()?;
        }
        drop(f);
        fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(err(e));
    }
    if let Some(d) = sync.then(|| File::open(&dir).ok()).flatten() {
        // Directory fsync is not supported everywhere; the data is already safe.
        let _ = d.sync_all();
    }
    remove_stale_temps(&dir, &file_name.to_string_lossy());
    Ok(())
}

/// Removes the temporary files a killed writer of `name` left in `dir`
/// (`.name.tmp.<pid>`): the target was just replaced, so they are stale.
fn remove_stale_temps(dir: &Path, name: &str) {
    let prefix = format!(".{name}.tmp.");
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let n = e.file_name();
        let n = n.to_string_lossy();
        let pid_part = n.strip_prefix(&prefix);
        if pid_part.is_some_and(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit())) {
            let _ = fs::remove_file(e.path());
        }
    }
}

/// Serialises `value` as pretty JSON (2-space indent, trailing newline, as
/// the original Python `json.dump(..., indent=2)` files) and writes it atomically.
pub fn write_json_atomic<T: serde::Serialize + ?Sized>(
    path: &Path,
    value: &T,
) -> Result<(), FileError> {
    let mut bytes = serde_json::to_vec_pretty(value).map_err(|e| {
        FileError::new(
            "serialise",
            path,
            io::Error::new(io::ErrorKind::InvalidData, e),
        )
    })?;
    bytes.push(b'\n');
    write_atomic(path, &bytes)
}

/// A JSON Lines file opened for appending: every [`JsonlWriter::append`]
/// writes one complete line and flushes it, so a crash loses at most the
/// line being written.
#[derive(Debug)]
pub struct JsonlWriter {
    path: PathBuf,
    out: BufWriter<File>,
}

impl JsonlWriter {
    /// Opens (creating if needed) `path` for appending.
    pub fn open_append(path: &Path) -> Result<Self, FileError> {
        let f = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| FileError::new("open", path, e))?;
        Ok(JsonlWriter {
            path: path.to_path_buf(),
            out: BufWriter::new(f),
        })
    }

    /// Creates `path` empty (truncating an existing file) for appending.
    pub fn create(path: &Path) -> Result<Self, FileError> {
        let f = File::create(path).map_err(|e| FileError::new("create", path, e))?;
        Ok(JsonlWriter {
            path: path.to_path_buf(),
            out: BufWriter::new(f),
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one value as a single JSON line and flushes.
    pub fn append<T: serde::Serialize + ?Sized>(&mut self, value: &T) -> Result<(), FileError> {
        let mut line = serde_json::to_vec(value).map_err(|e| {
            FileError::new(
                "serialise",
                &self.path,
                io::Error::new(io::ErrorKind::InvalidData, e),
            )
        })?;
        line.push(b'\n');
        self.out
            .write_all(&line)
            .and_then(|_| self.out.flush())
            .map_err(|e| FileError::new("append to", &self.path, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_write_removes_the_temp_files_a_killed_writer_left() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("semantic_map.json");
        let stale = dir.path().join(".semantic_map.json.tmp.4242");
        let other = dir.path().join(".order.json.tmp.4242");
        let keep = dir.path().join(".semantic_map.json.tmp.notes");
        for p in [&stale, &other, &keep] {
            fs::write(p, b"{").unwrap();
        }
        write_atomic(&target, b"{}\n").unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"{}\n");
        assert!(!stale.exists(), "the stale temp file is gone");
        assert!(
            other.exists(),
            "another file's temp is left to its own writer"
        );
        assert!(keep.exists(), "only `.name.tmp.<pid>` names are removed");
    }

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.json");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two");
        let names: Vec<_> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
    }

    #[test]
    fn atomic_write_into_missing_dir_is_an_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("nope").join("a.json");
        let e = write_atomic(&p, b"x").unwrap_err();
        assert!(e.to_string().contains("a.json"), "{e}");
    }

    #[test]
    fn jsonl_appends_complete_lines() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("h.jsonl");
        {
            let mut w = JsonlWriter::create(&p).unwrap();
            w.append(&serde_json::json!({"a": 1})).unwrap();
        }
        {
            let mut w = JsonlWriter::open_append(&p).unwrap();
            w.append(&serde_json::json!({"b": 2})).unwrap();
            // Flushed already: visible before the writer is dropped.
            assert_eq!(fs::read_to_string(&p).unwrap(), "{\"a\":1}\n{\"b\":2}\n");
        }
    }
}
