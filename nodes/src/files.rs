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

/// Replaces `path` with `bytes` atomically: writes a temp file next to it,
/// fsyncs it, renames it over `path`, then fsyncs the directory (best effort)
/// so the rename itself survives a power cut.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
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
        f.sync_all()?;
        drop(f);
        fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(err(e));
    }
    if let Ok(d) = File::open(&dir) {
        // Directory fsync is not supported everywhere; the data is already safe.
        let _ = d.sync_all();
    }
    Ok(())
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
