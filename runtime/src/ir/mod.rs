//! The loaded, validated form of a tree file: what the loader produces and
//! the executor builds from. Subtrees are already expanded (each `subtree`
//! node keeps one child: the expanded tree) and port remapping already
//! applied to every leaf's bindings.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

mod control;
pub use control::{
    control_spec, is_control, Arity, ControlArgs, ControlDefault, ControlParam, ControlParamType,
    ControlSpec, CONTROLS,
};

/// Where a node was written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SourceLoc {
    pub file: Arc<PathBuf>,
    /// 1-based.
    pub line: u32,
    /// 1-based.
    pub col: u32,
}

impl std::fmt::Display for SourceLoc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}:{}", self.file.display(), self.line, self.col)
    }
}

/// A literal value written in a tree file.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
}

/// What a leaf port is bound to.
#[derive(Clone, Debug, PartialEq)]
pub enum PortBinding {
    /// `"{key}"`: a blackboard entry (key after subtree remapping).
    Key(String),
    /// A literal, allowed for input ports only.
    Literal(Value),
}

/// Control-flow and decorator kinds, with their own parameters.
#[derive(Clone, Debug, PartialEq)]
pub enum ControlKind {
    Sequence,
    ReactiveSequence,
    Fallback,
    ReactiveFallback,
    /// Succeeds when `success_threshold` children succeeded, fails when
    /// `failure_threshold` failed; the remaining running children are halted.
    Parallel {
        success_threshold: usize,
        failure_threshold: usize,
    },
    Inverter,
    ForceSuccess,
    ForceFailure,
    /// Fails (halting the child) once the child has run `seconds`.
    Timeout {
        seconds: f64,
    },
    /// Re-runs a failing child up to `attempts` times in all.
    Retry {
        attempts: u32,
    },
    /// Re-runs a succeeding child `count` times in all (`None`: forever);
    /// fails as soon as the child fails.
    Repeat {
        count: Option<u32>,
    },
    /// Running for `seconds`, then Success.
    Wait {
        seconds: f64,
    },
    /// Three children: condition, then-branch, else-branch (optional: two
    /// children means "else Failure").
    IfThenElse,
    /// The expanded tree `tree`, with `remap` (subtree port -> parent key).
    Subtree {
        tree: String,
        remap: BTreeMap<String, PortBinding>,
    },
}

/// One node of a loaded tree.
#[derive(Clone, Debug, PartialEq)]
pub enum NodeKind {
    Control(ControlKind),
    Leaf {
        /// Registered leaf type, e.g. `tag_approach`.
        type_name: String,
        /// Every declared parameter, defaults filled in, types checked.
        params: BTreeMap<String, Value>,
        /// Every declared port that is bound (required ones always are).
        ports: BTreeMap<String, PortBinding>,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct NodeDef {
    pub kind: NodeKind,
    /// Optional user-given name (`name:` key).
    pub name: Option<String>,
    pub children: Vec<NodeDef>,
    pub loc: SourceLoc,
}

impl NodeDef {
    /// `sequence`, `tag_approach`, ...
    pub fn keyword(&self) -> &str {
        match &self.kind {
            NodeKind::Control(c) => c.keyword(),
            NodeKind::Leaf { type_name, .. } => type_name,
        }
    }
}

/// What a tree does when its root finishes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OnFinish {
    /// A mission: the run ends with the root's status.
    End,
    /// A controller: the root is restarted on the next tick.
    Restart,
}

/// One named tree.
#[derive(Clone, Debug, PartialEq)]
pub struct TreeDef {
    pub name: String,
    pub root: NodeDef,
    pub on_finish: OnFinish,
    pub loc: SourceLoc,
}

/// Every tree of a file and of its includes.
#[derive(Clone, Debug, PartialEq)]
pub struct TreeSet {
    pub trees: BTreeMap<String, TreeDef>,
    /// The tree a run starts from (`main_tree:` key, else `main`, else the
    /// only tree).
    pub main: String,
    /// Every file read, the entry file first.
    pub files: Vec<PathBuf>,
    /// `sha256:<hex>` over the text of `files`, in order (each file's
    /// length, then its bytes); `None` for sets built in memory. Traces
    /// record it so a replay notices an edited tree.
    pub digest: Option<String>,
}
