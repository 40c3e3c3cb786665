//! The tick trace: JSON Lines, one record per line.
//!
//! Line 1 is a [`Header`] (the tree as a node table, the run configuration
//! and seed); then one [`TickRecord`] per tick (every visited node's status,
//! the leaves halted, the blackboard entries written, why leaves failed);
//! optionally a final [`EndRecord`]. Each record carries a `"type"` tag:
//! `header`, `tick`, `end`.
//!
//! ```text
//! {"type":"header","format":"canopy-trace","version":2,"main":"main","nodes":[...],"config":{...},"seed":1,"rate_hz":20.0,"tree_hash":"sha256:..."}
//! {"type":"tick","tick":0,"t":0.0,"nodes":[[0,"R"],[1,"S"]],"halted":[],"bb":{"policy":"rule"}}
//! {"type":"tick","tick":7,"t":0.35,"nodes":[[0,"F"],[3,"F"]],"halted":[],"bb":{},"reasons":[[3,"tag lost at 0.53 m"]]}
//! {"type":"end","tick":41,"t":2.05,"status":"failure"}
//! ```
//!
//! # Versions
//! - **2** (written now): node paths use names and subtree tree names
//!   (`loader::path`); a tick may carry `reasons` (`[[node id, text]]`, the
//!   failure reason of each leaf that failed in that tick and gave one) and
//!   a `robot` object (free form, written by a per-tick hook of the
//!   embedding program; absent when none is installed); the header may
//!   carry `tree_hash` (the tree sources' digest, so a replay notices an
//!   edited tree).
//! - **1**: positional paths, no `reasons`, `robot` or `tree_hash`. Still
//!   read: the new fields are optional.

pub mod analyze;
pub mod reader;
pub mod writer;

use serde::{Deserialize, Serialize};

/// The value of the header's `format` field.
pub const FORMAT: &str = "canopy-trace";
/// The format version this crate writes.
pub const VERSION: u32 = 2;

/// The format versions this crate reads.
pub const READS_VERSIONS: &[u32] = &[1, 2];

/// One line of a trace.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Record {
    Header(Header),
    Tick(TickRecord),
    End(EndRecord),
}

/// The first line: what ran, and how.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Header {
    /// Always [`FORMAT`].
    pub format: String,
    /// [`VERSION`] when written by this crate.
    pub version: u32,
    /// Name of the tree that was ticked.
    pub main: String,
    /// Every node of the expanded tree, in id order (id 0 is the root).
    pub nodes: Vec<NodeInfo>,
    /// The run configuration (free form: tree file, world, order, policy...).
    pub config: serde_json::Value,
    pub seed: u64,
    pub rate_hz: f64,
    /// `sha256:<hex>` over the tree files as loaded (entry and includes, in
    /// reading order); absent in version 1 and for trees built in memory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tree_hash: Option<String>,
}

/// One node of the header's node table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeInfo {
    pub id: u32,
    /// `None` for the root.
    pub parent: Option<u32>,
    /// The node's keyword: a control kind (`sequence`, `repeat`, ...) or,
    /// for a leaf, the leaf kind written by the executor.
    pub kind: String,
    /// The registered leaf type, for leaves.
    pub leaf_type: Option<String>,
    /// The user-given `name:`, if any.
    pub name: Option<String>,
    /// E.g. `main > reactive_sequence[1] > repeat > sequence[2] > subtree`.
    pub path: String,
    pub file: String,
    pub line: u32,
    pub col: u32,
    /// Blackboard keys the leaf's output ports write (version 2; omitted
    /// when none): `canopy trace bb` names the writers from it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub writes: Vec<String>,
}

impl NodeInfo {
    /// What to call the node in listings: its name, else its leaf type,
    /// else (a subtree) the tree it runs, as its path says, else its kind.
    pub fn label(&self) -> &str {
        self.name
            .as_deref()
            .or(self.leaf_type.as_deref())
            .unwrap_or_else(|| match self.kind.as_str() {
                // A path's last segment is the node's own label, and a
                // subtree's is its tree (loader::path::label).
                "subtree" => self.path.rsplit(" > ").next().unwrap_or(&self.kind),
                _ => &self.kind,
            })
    }
}

/// A node status as written in a trace: `"S"`, `"F"`, `"R"`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum TraceStatus {
    #[serde(rename = "S")]
    Success,
    #[serde(rename = "F")]
    Failure,
    #[serde(rename = "R")]
    Running,
}

impl TraceStatus {
    /// Lower-case word: `success`, `failure`, `running`.
    pub fn word(self) -> &'static str {
        match self {
            TraceStatus::Success => "success",
            TraceStatus::Failure => "failure",
            TraceStatus::Running => "running",
        }
    }
}

impl From<crate::leaf::Status> for TraceStatus {
    fn from(s: crate::leaf::Status) -> Self {
        match s {
            crate::leaf::Status::Success => TraceStatus::Success,
            crate::leaf::Status::Failure => TraceStatus::Failure,
            crate::leaf::Status::Running => TraceStatus::Running,
        }
    }
}

impl From<TraceStatus> for crate::leaf::Status {
    fn from(s: TraceStatus) -> Self {
        match s {
            TraceStatus::Success => crate::leaf::Status::Success,
            TraceStatus::Failure => crate::leaf::Status::Failure,
            TraceStatus::Running => crate::leaf::Status::Running,
        }
    }
}

/// One tick.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TickRecord {
    /// Tick number, strictly increasing.
    pub tick: u64,
    /// Time of the tick on the run's clock, seconds, non-decreasing.
    pub t: f64,
    /// Every node visited this tick, with the status it returned.
    pub nodes: Vec<(u32, TraceStatus)>,
    /// Leaves halted this tick.
    pub halted: Vec<u32>,
    /// Leaves halted this tick *before* they were ticked again in it (a
    /// halt that preceded a restart); their entry in `nodes` is the later
    /// visit. Absent when empty.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub restarted: Vec<u32>,
    /// Blackboard entries written this tick (last write wins).
    pub bb: serde_json::Map<String, serde_json::Value>,
    /// `(leaf id, reason)` for each leaf that failed this tick and said why
    /// (version 2; omitted when empty).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub reasons: Vec<(u32, String)>,
    /// The robot's state this tick, as the embedding program's per-tick
    /// hook records it (version 2; omitted when no hook is installed). The
    /// runtime does not interpret it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<serde_json::Value>,
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndStatus {
    Success,
    Failure,
    Halted,
    /// The tick raised a [`crate::TickError`] (see [`EndRecord::message`]).
    Error,
}

impl EndStatus {
    pub fn word(self) -> &'static str {
        match self {
            EndStatus::Success => "success",
            EndStatus::Failure => "failure",
            EndStatus::Halted => "halted",
            EndStatus::Error => "error",
        }
    }
}

/// The optional last line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EndRecord {
    /// The last tick.
    pub tick: u64,
    pub t: f64,
    pub status: EndStatus,
    /// Leaves halted by the end of the run (`halt_all`, or after an error).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub halted: Vec<u32>,
    /// The error, when `status` is `error`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
}

#[cfg(test)]
mod tests {
    use super::NodeInfo;

    fn node(kind: &str, leaf_type: Option<&str>, name: Option<&str>, path: &str) -> NodeInfo {
        NodeInfo {
            id: 1,
            parent: Some(0),
            kind: kind.into(),
            leaf_type: leaf_type.map(Into::into),
            name: name.map(Into::into),
            path: path.into(),
            file: "t.yaml".into(),
            line: 1,
            col: 1,
            writes: Vec::new(),
        }
    }

    #[test]
    fn listings_call_a_node_by_name_leaf_type_subtree_tree_or_kind() {
        let named = node("subtree", None, Some("go"), "main > sequence[0] > go");
        assert_eq!(named.label(), "go");
        let leaf = node("action", Some("grasp"), None, "main > sequence[1] > grasp");
        assert_eq!(leaf.label(), "grasp");
        let sub = node("subtree", None, None, "main > sequence[2] > approach_tag");
        assert_eq!(sub.label(), "approach_tag");
        let control = node("sequence", None, None, "main > sequence");
        assert_eq!(control.label(), "sequence");
    }
}
