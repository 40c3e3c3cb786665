//! Scenarios: tick a tree with chosen leaves replaced by scripted outcomes,
//! record the trace, and check expectations. This is `canopy test`'s
//! engine; the format is documented in `docs/scenarios.md`.
//!
//! ```yaml
//! tree: main                 # optional: which tree of the file
//! rate_hz: 20
//! max_ticks: 2000            # and/or max_time (seconds)
//! seed: 1
//! blackboard: { policy: rule }
//! substitute:
//!   - match: { path: "sequence[0] > explore_until_tag" }
//!     script: [running, running, success]
//!   - match: { leaf: decide_next_action }
//!     running_for: 3
//!     then: success
//!     writes: { next_action: "left---cafe" }
//! expect:
//!   status: success
//!   reached: ["pickup"]
//!   halted: ["explore_until_tag"]
//!   ticks_at_most: 500
//! ```
//!
//! The engine is generic over the environment `C`: the caller passes the
//! real registry and environment; matched leaves are built as
//! [`ScriptedLeaf`]s, every other leaf runs for real.

// Diagnostics travel only on the error path of reading a scenario; boxing
// them would buy nothing measurable.
#![allow(clippy::result_large_err)]

mod check;
mod observer;
mod parse;
mod run;
mod scripted;

use check::*;
use observer::*;
pub use run::{run, Check, RunSetup, ScenarioReport};
use scripted::*;
pub use scripted::{substitute, Hits, ScriptedLeaf};

use crate::exec::{RunEnd, Runner, Step, TickOutcome, TraceMeta, Tree};
use crate::ir::Value;
use crate::leaf::{BuildError, Ctx, Leaf, LeafConfig, Status};
use crate::registry::{BbType, Registry};
use crate::trace::analyze::{normalize_path, resolve_path, LookupError};
use crate::trace::writer::{TickView, TraceSink};
use crate::trace::{EndRecord, Header};
use canopy_diag::{did_you_mean, quoted_list, Diagnostic, Fields, SourceFile, Span, Yaml};
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::Path;
use std::sync::{Arc, Mutex};

/// Ticks run when a scenario gives neither `max_ticks` nor `max_time`.
pub const DEFAULT_MAX_TICKS: u64 = 10_000;

/// Top-level keys of a scenario file.
pub const TOP_LEVEL_KEYS: &[&str] = &[
    "tree",
    "rate_hz",
    "max_ticks",
    "max_time",
    "seed",
    "blackboard",
    "substitute",
    "expect",
];

pub(crate) const SUBSTITUTE_KEYS: &[&str] = &["match", "script", "running_for", "then", "writes"];
pub(crate) const MATCH_KEYS: &[&str] = &["path", "leaf"];
pub(crate) const EXPECT_KEYS: &[&str] = &[
    "status",
    "reached",
    "not_reached",
    "halted",
    "not_halted",
    "ticks_at_most",
    "ticks_at_least",
    "blackboard",
];
pub(crate) const STATUS_WORDS: &[&str] = &["success", "failure", "running"];
pub(crate) const FINAL_WORDS: &[&str] = &["success", "failure", "running", "error"];

/// A value with where it was written.
#[derive(Clone, Debug, PartialEq)]
pub struct Spanned<T> {
    pub value: T,
    pub span: Span,
}

/// Which leaves a substitution replaces.
#[derive(Clone, Debug, PartialEq)]
pub enum Matcher {
    /// The one leaf with this path (exact, or a unique ` > `-suffix).
    Path(String),
    /// Every leaf of this registered type.
    Leaf(String),
}

/// What a scripted leaf returns.
#[derive(Clone, Debug, PartialEq)]
pub enum Script {
    /// One status per tick of the leaf over the whole run (activations and
    /// halts do not rewind it); the last one repeats.
    Tape(Vec<Status>),
    /// Per activation: Running for `ticks` ticks, then `then`.
    RunningFor { ticks: u32, then: Status },
}

/// One `substitute:` entry.
#[derive(Clone, Debug, PartialEq)]
pub struct Substitution {
    pub matcher: Matcher,
    /// The span of the `match:` value, for diagnostics.
    pub match_span: Span,
    pub script: Script,
    /// Blackboard writes when the leaf finishes (Success or Failure): the
    /// key is one of the leaf's port names or a blackboard key.
    pub writes: Vec<(Spanned<String>, Value)>,
}

/// The final status a scenario may expect.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FinalStatus {
    Success,
    Failure,
    /// Still running when the tick or time limit was reached.
    Running,
    /// A tick raised an error (exclusive-channel violation, leaf failure).
    Error,
}

impl FinalStatus {
    pub fn word(self) -> &'static str {
        match self {
            FinalStatus::Success => "success",
            FinalStatus::Failure => "failure",
            FinalStatus::Running => "running",
            FinalStatus::Error => "error",
        }
    }
}

/// The `expect:` section.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Expectations {
    pub status: Option<Spanned<FinalStatus>>,
    /// Nodes ticked at least once.
    pub reached: Vec<Spanned<String>>,
    /// Nodes never ticked.
    pub not_reached: Vec<Spanned<String>>,
    /// Nodes halted at least once during the run (halts by the end of the
    /// run itself, at the tick limit, do not count).
    pub halted: Vec<Spanned<String>>,
    pub not_halted: Vec<Spanned<String>>,
    pub ticks_at_most: Option<Spanned<u64>>,
    pub ticks_at_least: Option<Spanned<u64>>,
    /// Final blackboard values, compared as the trace writes them (JSON).
    pub blackboard: Vec<(Spanned<String>, serde_json::Value)>,
}

impl Expectations {
    fn count(&self) -> usize {
        self.status.is_some() as usize
            + self.reached.len()
            + self.not_reached.len()
            + self.halted.len()
            + self.not_halted.len()
            + self.ticks_at_most.is_some() as usize
            + self.ticks_at_least.is_some() as usize
            + self.blackboard.len()
    }
}

/// A parsed scenario file.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub source: Arc<SourceFile>,
    pub tree: Option<Spanned<String>>,
    pub rate_hz: f64,
    pub max_ticks: Option<u64>,
    pub max_time: Option<f64>,
    pub seed: u64,
    /// Initial blackboard entries, converted by each entry's port type.
    pub blackboard: Vec<(Spanned<String>, Value)>,
    pub substitute: Vec<Substitution>,
    pub expect: Expectations,
}

/// The slowest scenario tick rate, Hz (a period of 100 s).
pub const MIN_RATE_HZ: f64 = 0.01;
