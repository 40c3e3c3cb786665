//! Crash-safe file writing: every file a run writes is either replaced
//! atomically (temp file in the same directory, fsync, rename) or appended
//! line by line with a flush, so a run killed at any moment leaves valid files.

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{mpsc, Arc, Mutex};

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

/// A JSON input file that does not parse: which, where, and why.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{}: invalid JSON at line {line}, column {column}: {message}", .path.display())]
pub struct JsonSyntaxError {
    pub path: PathBuf,
    pub line: usize,
    pub column: usize,
    /// serde_json's message.
    pub message: String,
}

impl JsonSyntaxError {
    /// The error `e` of parsing the file at `path`.
    pub fn new(path: &Path, e: &serde_json::Error) -> Self {
        JsonSyntaxError {
            path: path.to_path_buf(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        }
    }
}

/// A value that could not be written as JSON, for `path`.
fn serialise_error(path: &Path, e: serde_json::Error) -> FileError {
    FileError::new(
        "serialise",
        path,
        io::Error::new(io::ErrorKind::InvalidData, e),
    )
}

/// `value` as pretty JSON (2-space indent, trailing newline, as the
/// original Python `json.dump(..., indent=2)` files); `path` names the file
/// in the error.
pub fn json_bytes<T: serde::Serialize + ?Sized>(
    path: &Path,
    value: &T,
) -> Result<Vec<u8>, FileError> {
    let mut bytes = serde_json::to_vec_pretty(value).map_err(|e| serialise_error(path, e))?;
    bytes.push(b'\n');
    Ok(bytes)
}

/// Serialises `value` as [`json_bytes`] does and writes it atomically.
pub fn write_json_atomic<T: serde::Serialize + ?Sized>(
    path: &Path,
    value: &T,
) -> Result<(), FileError> {
    write_atomic(path, &json_bytes(path, value)?)
}

/// A JSON Lines file opened for appending: every [`JsonlWriter::append`]
/// writes one complete line and flushes it (or, after
/// [`JsonlWriter::queued`], hands it whole to a [`FileQueue`]), so a crash
/// loses at most the line being written.
#[derive(Debug)]
pub struct JsonlWriter {
    lines: LineWriter,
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
            lines: LineWriter::direct(path, f),
        })
    }

    /// Creates `path` empty (truncating an existing file) for appending.
    pub fn create(path: &Path) -> Result<Self, FileError> {
        Ok(JsonlWriter {
            lines: LineWriter::create(path)?,
        })
    }

    /// From now on lines go through `queue` (after what was written).
    pub fn queued(self, queue: &FileQueue) -> Result<Self, FileError> {
        Ok(JsonlWriter {
            lines: self.lines.queued(queue)?,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.lines.path
    }

    /// Appends one value as a single JSON line and flushes (or queues it).
    pub fn append<T: serde::Serialize + ?Sized>(&mut self, value: &T) -> Result<(), FileError> {
        let path = &self.lines.path;
        let mut line = serde_json::to_vec(value).map_err(|e| serialise_error(path, e))?;
        line.push(b'\n');
        self.lines.out.write_line(path, line)
    }
}

// ------------------------------------------------------------ writer thread

/// Jobs queued at most before a writer waits ([`FileQueue`]).
pub const QUEUE_CAPACITY: usize = 1024;

enum Job {
    /// Atomic replacement ([`replace_file`]).
    Replace {
        path: PathBuf,
        bytes: Vec<u8>,
        sync: bool,
    },
    /// Bytes appended to a file (whole lines; the file was created by the
    /// producer, so a missing directory is seen there, outside any tick).
    Append { path: Arc<PathBuf>, bytes: Vec<u8> },
    /// Answered once every job before it is done.
    Flush(mpsc::SyncSender<()>),
}

#[derive(Debug, Default)]
struct QueueState {
    /// Write failures not yet taken ([`FileQueue::take_errors`]).
    errors: Mutex<Vec<String>>,
    /// Jobs queued so far.
    jobs: AtomicU64,
    /// Times a producer found the queue full and waited for the writer.
    waits: AtomicU64,
    /// Jobs that failed.
    failed: AtomicU64,
}

/// What a [`FileQueue`] has done so far (for a run's summary).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct QueueStats {
    /// Writes queued.
    pub jobs: u64,
    /// Writes that found the queue full ([`QUEUE_CAPACITY`]) and waited for
    /// the disk: back-pressure. Nothing is ever dropped; a wait is the
    /// price of a disk slower than the run.
    pub waits: u64,
    /// Writes that failed (each is also reported by [`FileQueue::take_errors`]).
    pub failed: u64,
}

/// File writes done on a writer thread, so a tick never waits on a disk
/// (an fsync can take tens of milliseconds). Writes to one file happen in
/// the order they were queued, with the same guarantees as the direct
/// functions: replacements are atomic (temp file, fsync, rename) and
/// appends write whole lines. The queue is bounded ([`QUEUE_CAPACITY`]):
/// a producer that finds it full waits, counted in [`QueueStats::waits`];
/// nothing is dropped. A failed write is kept for [`FileQueue::take_errors`].
/// [`FileQueue::flush`] waits until everything queued is on disk (the end
/// of a run, a signal). Clones share the queue and the thread; the thread
/// ends when the last clone is dropped, after the jobs still queued.
#[derive(Clone, Debug)]
pub struct FileQueue {
    // Field order matters: a clone's sender is dropped before its share of
    // the joiner, so the last clone's drop closes the queue, then waits for
    // the thread to write what is left (a process that ends right after
    // loses nothing).
    tx: mpsc::SyncSender<Job>,
    state: Arc<QueueState>,
    _joiner: Arc<Joiner>,
}

/// Joins the writer thread when the last [`FileQueue`] clone goes.
#[derive(Debug)]
struct Joiner(Option<std::thread::JoinHandle<()>>);

impl Drop for Joiner {
    fn drop(&mut self) {
        if let Some(h) = self.0.take() {
            let _ = h.join();
        }
    }
}

impl FileQueue {
    /// Starts the writer thread.
    pub fn start() -> Result<FileQueue, FileError> {
        Self::with_capacity(QUEUE_CAPACITY)
    }

    /// As [`FileQueue::start`] with another bound (tests of back-pressure).
    pub fn with_capacity(capacity: usize) -> Result<FileQueue, FileError> {
        let (tx, rx) = mpsc::sync_channel::<Job>(capacity.max(1));
        let state = Arc::new(QueueState::default());
        let st = state.clone();
        let handle = std::thread::Builder::new()
            .name("canopy-files".into())
            .spawn(move || writer_loop(rx, &st))
            .map_err(|e| FileError::new("start the writer thread for", Path::new("files"), e))?;
        Ok(FileQueue {
            tx,
            state,
            _joiner: Arc::new(Joiner(Some(handle))),
        })
    }

    fn send(&self, job: Job) {
        self.state.jobs.fetch_add(1, Ordering::Relaxed);
        match self.tx.try_send(job) {
            Ok(()) => {}
            Err(mpsc::TrySendError::Full(job)) => {
                self.state.waits.fetch_add(1, Ordering::Relaxed);
                if let Err(mpsc::SendError(job)) = self.tx.send(job) {
                    self.lost(&job);
                }
            }
            Err(mpsc::TrySendError::Disconnected(job)) => self.lost(&job),
        }
    }

    /// The writer thread is gone (it panicked): the write is reported, not
    /// silently dropped.
    fn lost(&self, job: &Job) {
        let what = match job {
            Job::Replace { path, .. } => format!("write {}", path.display()),
            Job::Append { path, .. } => format!("append to {}", path.display()),
            Job::Flush(_) => return,
        };
        self.state.failed.fetch_add(1, Ordering::Relaxed);
        push_error(
            &self.state,
            format!("{what}: the file writer thread stopped"),
        );
    }

    /// Queues an atomic replacement of `path` ([`replace_file`]).
    pub fn replace(&self, path: PathBuf, bytes: Vec<u8>, sync: bool) {
        self.send(Job::Replace { path, bytes, sync });
    }

    /// Queues `bytes` (whole lines) to be appended to `path`.
    pub fn append(&self, path: &Arc<PathBuf>, bytes: Vec<u8>) {
        self.send(Job::Append {
            path: path.clone(),
            bytes,
        });
    }

    /// Waits until every write queued before this call is done (or failed).
    pub fn flush(&self) {
        let (ack, done) = mpsc::sync_channel(1);
        self.send(Job::Flush(ack));
        // An error here means the thread is gone; its jobs were reported.
        let _ = done.recv();
    }

    /// The write failures since the last call, oldest first.
    pub fn take_errors(&self) -> Vec<String> {
        match self.state.errors.lock() {
            Ok(mut e) => std::mem::take(&mut *e),
            Err(p) => std::mem::take(&mut *p.into_inner()),
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> QueueStats {
        QueueStats {
            jobs: self.state.jobs.load(Ordering::Relaxed),
            waits: self.state.waits.load(Ordering::Relaxed),
            failed: self.state.failed.load(Ordering::Relaxed),
        }
    }
}

/// Errors kept at most between two [`FileQueue::take_errors`] (a failing
/// disk fails every write; the count goes on in [`QueueStats::failed`]).
const MAX_QUEUED_ERRORS: usize = 64;

fn push_error(state: &QueueState, message: String) {
    let mut e = match state.errors.lock() {
        Ok(e) => e,
        Err(p) => p.into_inner(),
    };
    if e.len() < MAX_QUEUED_ERRORS {
        e.push(message);
    }
}

fn writer_loop(rx: mpsc::Receiver<Job>, state: &QueueState) {
    // Append handles stay open; a run appends to a handful of files.
    let mut open: Vec<(Arc<PathBuf>, File)> = Vec::new();
    for job in rx {
        let result = match job {
            Job::Replace { path, bytes, sync } => {
                replace_file(&path, &bytes, sync).map_err(|e| e.to_string())
            }
            Job::Append { path, bytes } => {
                let i = match open.iter().position(|(p, _)| *p == path) {
                    Some(i) => Ok(i),
                    None => OpenOptions::new()
                        .append(true)
                        .open(path.as_path())
                        .map(|f| {
                            open.push((path.clone(), f));
                            open.len() - 1
                        }),
                };
                i.and_then(|i| open[i].1.write_all(&bytes))
                    .map_err(|e| FileError::new("append to", &path, e).to_string())
            }
            Job::Flush(ack) => {
                let _ = ack.send(());
                Ok(())
            }
        };
        if let Err(message) = result {
            state.failed.fetch_add(1, Ordering::Relaxed);
            push_error(state, message);
        }
    }
}

/// Where a line-oriented file goes: straight to the file (flushed per
/// line), or through a [`FileQueue`].
#[derive(Debug)]
enum LineOut {
    Direct(BufWriter<File>),
    Queued(FileQueue, Arc<PathBuf>),
}

impl LineOut {
    fn write_line(&mut self, path: &Path, line: Vec<u8>) -> Result<(), FileError> {
        match self {
            LineOut::Direct(out) => out
                .write_all(&line)
                .and_then(|_| out.flush())
                .map_err(|e| FileError::new("append to", path, e)),
            LineOut::Queued(q, p) => {
                q.append(p, line);
                Ok(())
            }
        }
    }
}

/// A text file written line by line (each line complete and flushed, or
/// queued whole): `historical_robot_trajectory.json`.
#[derive(Debug)]
pub struct LineWriter {
    path: PathBuf,
    out: LineOut,
}

impl LineWriter {
    /// Creates (truncates) `path`.
    pub fn create(path: &Path) -> Result<Self, FileError> {
        let f = File::create(path).map_err(|e| FileError::new("create", path, e))?;
        Ok(LineWriter::direct(path, f))
    }

    /// Writes `f`, opened at `path`, directly.
    fn direct(path: &Path, f: File) -> Self {
        LineWriter {
            path: path.to_path_buf(),
            out: LineOut::Direct(BufWriter::new(f)),
        }
    }

    /// From now on lines go through `queue` (after what was written).
    pub fn queued(mut self, queue: &FileQueue) -> Result<Self, FileError> {
        if let LineOut::Direct(out) = &mut self.out {
            out.flush()
                .map_err(|e| FileError::new("append to", &self.path, e))?;
        }
        self.out = LineOut::Queued(queue.clone(), Arc::new(self.path.clone()));
        Ok(self)
    }

    /// Appends `line` and a newline.
    pub fn line(&mut self, line: &str) -> Result<(), FileError> {
        let mut bytes = Vec::with_capacity(line.len() + 1);
        bytes.extend_from_slice(line.as_bytes());
        bytes.push(b'\n');
        self.out.write_line(&self.path, bytes)
    }
}

/// An [`io::Write`] whose every `flush` queues what was written since as
/// one append to `path` on a [`FileQueue`]: give it to a trace writer that
/// flushes per line (`canopy_runtime::trace::writer::JsonlWriter`), and
/// the tick hands its line to the writer thread instead of the disk.
/// Created files are truncated at once (errors are seen here, before the run).
#[derive(Debug)]
pub struct QueuedFile {
    queue: FileQueue,
    path: Arc<PathBuf>,
    buf: Vec<u8>,
}

impl QueuedFile {
    /// Creates (truncates) `path`, whose writes then go through `queue`.
    pub fn create(path: &Path, queue: &FileQueue) -> Result<Self, FileError> {
        File::create(path).map_err(|e| FileError::new("create", path, e))?;
        Ok(QueuedFile {
            queue: queue.clone(),
            path: Arc::new(path.to_path_buf()),
            buf: Vec::new(),
        })
    }
}

impl Write for QueuedFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.buf.extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        if !self.buf.is_empty() {
            let next = Vec::with_capacity(self.buf.len());
            self.queue
                .append(&self.path, std::mem::replace(&mut self.buf, next));
        }
        Ok(())
    }
}

impl Drop for QueuedFile {
    fn drop(&mut self) {
        let _ = self.flush();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn queued_writes_land_in_order_and_flush_waits_for_them() {
        let dir = tempfile::tempdir().unwrap();
        let q = FileQueue::with_capacity(2).unwrap();
        let p = dir.path().join("t.jsonl");
        let mut f = QueuedFile::create(&p, &q).unwrap();
        for i in 0..200 {
            writeln!(f, "{{\"i\":{i}}}").unwrap();
            f.flush().unwrap();
        }
        let m = dir.path().join("m.json");
        for i in 0..50 {
            q.replace(m.clone(), format!("{i}\n").into_bytes(), i % 10 == 0);
        }
        q.flush();
        let text = fs::read_to_string(&p).unwrap();
        let want: String = (0..200).map(|i| format!("{{\"i\":{i}}}\n")).collect();
        assert_eq!(text, want);
        assert_eq!(
            fs::read_to_string(&m).unwrap(),
            "49\n",
            "the last replacement wins"
        );
        let s = q.stats();
        assert_eq!(s.jobs, 251, "200 appends, 50 replacements, 1 flush");
        assert_eq!(s.failed, 0);
        assert!(q.take_errors().is_empty());
        let names: Vec<_> = fs::read_dir(dir.path()).unwrap().flatten().collect();
        assert_eq!(names.len(), 2, "no temp file left: {names:?}");
    }

    #[test]
    fn dropping_the_last_clone_writes_what_is_queued() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("h.jsonl");
        {
            let q = FileQueue::with_capacity(4).unwrap();
            let mut w = JsonlWriter::create(&p).unwrap().queued(&q).unwrap();
            drop(q);
            for i in 0..100 {
                w.append(&serde_json::json!({ "i": i })).unwrap();
            }
        }
        assert_eq!(fs::read_to_string(&p).unwrap().lines().count(), 100);
    }

    #[test]
    fn a_full_queue_makes_the_writer_wait_and_counts_it() {
        let dir = tempfile::tempdir().unwrap();
        let q = FileQueue::with_capacity(1).unwrap();
        let m = dir.path().join("m.json");
        // Synced replacements are slow next to queuing: the one-slot
        // queue fills, and every write still lands.
        for i in 0..40 {
            q.replace(m.clone(), format!("{i}").into_bytes(), true);
        }
        q.flush();
        assert_eq!(fs::read_to_string(&m).unwrap(), "39");
        let s = q.stats();
        assert!(s.waits > 0, "{s:?}");
        assert_eq!(s.failed, 0);
    }

    #[test]
    fn a_failed_queued_write_is_reported_with_its_path() {
        let dir = tempfile::tempdir().unwrap();
        let q = FileQueue::start().unwrap();
        let bad = dir.path().join("missing").join("summary.json");
        q.replace(bad, b"{}".to_vec(), true);
        q.replace(dir.path().join("ok.json"), b"{}".to_vec(), false);
        q.flush();
        let errors = q.take_errors();
        assert_eq!(errors.len(), 1, "{errors:?}");
        assert!(errors[0].contains("missing/summary.json"), "{errors:?}");
        assert_eq!(q.stats().failed, 1);
        assert!(q.take_errors().is_empty(), "taken once");
    }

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
