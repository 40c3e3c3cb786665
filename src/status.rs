//! The one status vocabulary of canopy's machine-readable output: every
//! `--json` document, `summary.json`, `report.json`/`episodes.jsonl` and
//! the tick trace write a status as one of these lower-case words
//! (docs/json-output.md).
//!
//! A document that reports an outcome has a top-level `status`: the
//! outcome of what the command ran, the same answer as its exit code.
//! Node and tree statuses use the same words under their own keys
//! (`tree_status`, `end`, `from`/`to`, a trace's node states).

/// Done, and it worked (exit code 0).
pub const SUCCESS: &str = "success";
/// Done, and it did not work: a failed mission, an unmet expectation,
/// traces that differ, a file with problems (exit code 1, or 2 for
/// `check`, whose problems are bad input).
pub const FAILURE: &str = "failure";
/// Not finished: a node mid-action, or a run whose periodic
/// `summary.json` was written before its end (a killed run leaves it).
pub const RUNNING: &str = "running";
/// A node stopped by its parent before it finished (trace only).
pub const HALTED: &str = "halted";
/// A run stopped by Ctrl-C or SIGTERM; its files are complete up to then
/// (exit code 130).
pub const INTERRUPTED: &str = "interrupted";
/// A tick raised an error (a scenario's tree status only).
pub const ERROR: &str = "error";

/// Every word, for documentation and tests.
pub const WORDS: [&str; 6] = [SUCCESS, FAILURE, RUNNING, HALTED, INTERRUPTED, ERROR];

/// `success` or `failure`.
pub fn of(ok: bool) -> &'static str {
    if ok {
        SUCCESS
    } else {
        FAILURE
    }
}
