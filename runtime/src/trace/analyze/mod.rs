//! What the `canopy trace` commands compute from a trace: the tree's state
//! at a moment, a node's activations, every failure in a window, one
//! blackboard key's history, per-node statistics, and the first divergence
//! of two traces. Each function streams the ticks once.
//!
//! Statuses in every output here (and so in every `--json`) are the words
//! `success`, `failure`, `running`, `halted` ([`NodeState`]); the trace file
//! itself keeps its one-letter codes.

use super::reader::{TraceError, TraceReader};
use super::{EndRecord, EndStatus, Header, NodeInfo, TickRecord, TraceStatus};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::BufRead;

mod diff;
mod paths;
mod show;
mod stats;
mod timeline;

pub use diff::*;
pub use paths::*;
pub use show::*;
pub use stats::*;
pub use timeline::*;

/// A moment of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Moment {
    /// The tick with this number (or the last tick before it when ticks skip).
    Tick(u64),
    /// The last tick at or before this time, seconds (a time past the end
    /// is the last tick).
    Time(f64),
    /// The last tick of the trace.
    Last,
}

impl std::fmt::Display for Moment {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Moment::Tick(n) => write!(f, "tick {n}"),
            Moment::Time(t) => write!(f, "time {t} s"),
            Moment::Last => write!(f, "the last tick"),
        }
    }
}

/// Tick times are sums of periods and carry rounding error: a time typed
/// as `112.35` must land on the tick stamped `112.35000000000001`.
pub const TIME_EPS: f64 = 1e-6;

/// A window of a run: ticks whose time and number lie within every bound
/// given (bounds inclusive; `None` is open).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Window {
    pub from_t: Option<f64>,
    pub to_t: Option<f64>,
    pub from_tick: Option<u64>,
    pub to_tick: Option<u64>,
}

impl Window {
    /// The whole run.
    pub fn all() -> Window {
        Window::default()
    }

    /// Whether the tick is inside the window.
    pub fn contains(&self, tick: u64, t: f64) -> bool {
        self.from_t.is_none_or(|f| t + TIME_EPS >= f)
            && self.to_t.is_none_or(|x| t <= x + TIME_EPS)
            && self.from_tick.is_none_or(|f| tick >= f)
            && self.to_tick.is_none_or(|x| tick <= x)
    }

    /// Whether every later tick is past the window (reading may stop).
    pub fn is_past(&self, tick: u64, t: f64) -> bool {
        self.to_t.is_some_and(|x| t > x + TIME_EPS) || self.to_tick.is_some_and(|x| tick > x)
    }
}

/// Errors of the analyses: the trace's own, or a question it cannot answer.
#[derive(Debug, thiserror::Error)]
pub enum AnalyzeError {
    #[error(transparent)]
    Trace(#[from] TraceError),
    #[error("{file}: the trace has no ticks")]
    NoTicks { file: String },
    #[error("{file}: {moment} is before the first tick (tick {first_tick} at {first_t} s)")]
    BeforeStart {
        file: String,
        moment: Moment,
        first_tick: u64,
        first_t: f64,
    },
    #[error("{file}: {moment} is after the last tick (tick {last_tick} at {last_t} s)")]
    AfterEnd {
        file: String,
        moment: Moment,
        last_tick: u64,
        last_t: f64,
    },
    #[error(transparent)]
    Lookup(#[from] LookupError),
}

/// A node query that names no node, or several.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LookupError {
    #[error(
        "no node matches `{query}`{}",
        canopy_diag::did_you_mean_clause(suggestions)
    )]
    Unknown {
        query: String,
        suggestions: Vec<String>,
    },
    #[error("`{query}` matches {} nodes; say which:\n{}", candidates.len(), list(candidates))]
    Ambiguous {
        query: String,
        candidates: Vec<String>,
    },
}

fn list(items: &[String]) -> String {
    items
        .iter()
        .map(|c| format!("  {c}"))
        .collect::<Vec<_>>()
        .join("\n")
}
