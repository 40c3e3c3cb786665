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

/// Normalises a node path as typed: `a>b [1] >  c` → `a > b[1] > c`;
/// `/` separates segments too (`approach/tag_approach`); a leading `...`
/// (written `... > x`) is dropped, it only says "suffix".
pub fn normalize_path(q: &str) -> String {
    let parts: Vec<String> = q
        .split(['>', '/'])
        .map(|p| p.split_whitespace().collect::<String>())
        .filter(|p| !p.is_empty())
        .collect();
    let parts: Vec<&str> = parts
        .iter()
        .map(String::as_str)
        .skip_while(|p| *p == "..." || *p == "…")
        .collect();
    parts.join(" > ")
}

/// Whether a typed segment names a path segment: equal, or equal once the
/// path segment's child index is dropped (`steps` names `steps[1]`).
fn seg_matches(query: &str, seg: &str) -> bool {
    query == seg
        || (!query.ends_with(']')
            && seg
                .rfind('[')
                .is_some_and(|i| seg.ends_with(']') && &seg[..i] == query))
}

/// A segment that stands for an unnamed node (`sequence[1]`, `repeat`).
fn is_positional(seg: &str) -> bool {
    let base = seg.split('[').next().unwrap_or(seg);
    crate::ir::is_control(base)
}

/// Whether the typed segments `q` occur in `path` in order, the last one
/// being the path's last segment (`approach > tag_approach` names
/// `main > ... > approach > fallback[0] > tag_approach`). `strict`: only
/// unnamed (positional) segments may lie between two matched ones, so the
/// query lists every named ancestor below its first segment.
fn subsequence_matches(q: &[&str], path: &str, strict: bool) -> bool {
    let segs: Vec<&str> = path.split(" > ").collect();
    let (Some(ql), Some(pl)) = (q.last(), segs.last()) else {
        return false;
    };
    if !seg_matches(ql, pl) {
        return false;
    }
    // Match the ancestors right to left, from the segment before the last.
    let mut end = segs.len() - 1;
    for qs in q[..q.len() - 1].iter().rev() {
        let mut found = None;
        for k in (0..end).rev() {
            if seg_matches(qs, segs[k]) {
                found = Some(k);
                break;
            }
            if strict && !is_positional(segs[k]) {
                return false;
            }
        }
        match found {
            Some(k) => end = k,
            None => return false,
        }
    }
    true
}

/// Finds the one path `query` names among `paths`: an exact match, else the
/// only path ending with it at a ` > ` boundary, else the only path whose
/// segments contain the query's in order ending at the node itself (named
/// ancestors and subtrees are enough: `approach/tag_approach`; first with
/// only unnamed nodes between them, then with anything between), else the
/// only path that contains it as text. Returns the index into `paths`.
pub fn resolve_path(paths: &[&str], query: &str) -> Result<usize, LookupError> {
    let q = normalize_path(query);
    if q.is_empty() {
        return Err(LookupError::Unknown {
            query: query.to_string(),
            suggestions: Vec::new(),
        });
    }
    if let Some(i) = paths.iter().position(|p| *p == q) {
        return Ok(i);
    }
    let pick = |hits: Vec<usize>| -> Option<Result<usize, LookupError>> {
        // A subtree whose root has the tree's own name (`approach >
        // approach`) matches twice, on one line of descent: the root, the
        // named node, is meant (the subtree node itself is transparent).
        let nested = hits.windows(2).all(|w| {
            paths[w[1]].starts_with(paths[w[0]])
                && paths[w[1]][paths[w[0]].len()..].starts_with(" > ")
        });
        match hits.len() {
            0 => None,
            1 => Some(Ok(hits[0])),
            _ if nested => hits.last().map(|&i| Ok(i)),
            _ => Some(Err(LookupError::Ambiguous {
                query: query.to_string(),
                candidates: hits.iter().map(|&i| paths[i].to_string()).collect(),
            })),
        }
    };
    let tail = format!(" > {q}");
    let suffix: Vec<usize> = (0..paths.len())
        .filter(|&i| paths[i].ends_with(&tail))
        .collect();
    if let Some(r) = pick(suffix) {
        return r;
    }
    let q_segs: Vec<&str> = q.split(" > ").collect();
    for strict in [true, false] {
        let subseq: Vec<usize> = (0..paths.len())
            .filter(|&i| subsequence_matches(&q_segs, paths[i], strict))
            .collect();
        if let Some(r) = pick(subseq) {
            return r;
        }
    }
    let sub: Vec<usize> = (0..paths.len())
        .filter(|&i| paths[i].contains(q.as_str()))
        .collect();
    if let Some(r) = pick(sub) {
        return r;
    }
    Err(LookupError::Unknown {
        query: query.to_string(),
        suggestions: canopy_diag::near_paths(paths, &q),
    })
}

/// Finds a node of a trace by path (see [`resolve_path`]).
pub fn resolve_node(header: &Header, query: &str) -> Result<u32, LookupError> {
    let paths: Vec<&str> = header.nodes.iter().map(|n| n.path.as_str()).collect();
    resolve_path(&paths, query).map(|i| i as u32)
}

/// Children of each node, in id order.
pub fn children(header: &Header) -> Vec<Vec<u32>> {
    let mut ch = vec![Vec::new(); header.nodes.len()];
    for n in &header.nodes {
        if let Some(p) = n.parent {
            ch[p as usize].push(n.id);
        }
    }
    ch
}

/// The root's id.
pub fn root(header: &Header) -> u32 {
    header
        .nodes
        .iter()
        .find(|n| n.parent.is_none())
        .map(|n| n.id)
        .unwrap_or(0)
}

/// Node ids in depth-first order with their depth (root depth 0).
pub fn preorder(header: &Header) -> Vec<(u32, usize)> {
    let ch = children(header);
    let mut out = Vec::with_capacity(header.nodes.len());
    let mut stack = vec![(root(header), 0usize)];
    while let Some((id, d)) = stack.pop() {
        out.push((id, d));
        for &c in ch[id as usize].iter().rev() {
            stack.push((c, d + 1));
        }
    }
    out
}

// ---------------------------------------------------------------- show

/// A node's state at a moment.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum NodeView {
    /// Not visited at or before the moment.
    NeverVisited,
    /// Visited at the moment's tick.
    Visited { status: NodeState },
    /// Last visited at an earlier tick, returning `status`.
    Earlier { status: NodeState, tick: u64 },
    /// Halted at `tick` (at or after its last visit) and not visited since.
    Halted { tick: u64, this_tick: bool },
}

/// A blackboard entry as of a moment.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BbEntry {
    pub value: serde_json::Value,
    /// The tick that wrote it last.
    pub tick: u64,
}

/// The tree at one tick.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Snapshot {
    pub tick: u64,
    pub t: f64,
    /// Indexed by node id.
    pub nodes: Vec<NodeView>,
    pub bb: BTreeMap<String, BbEntry>,
    /// Why leaves failed in this tick, by node id.
    pub reasons: BTreeMap<u32, String>,
    /// The robot record of this tick, when the trace has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robot: Option<serde_json::Value>,
    /// The moment asked for lies past the last tick (this is the last tick).
    pub past_end: bool,
}

/// Replays `r` up to `at` and returns the state then. Reads no further
/// than the first tick after the moment.
pub fn snapshot<R: BufRead>(r: &mut TraceReader<R>, at: Moment) -> Result<Snapshot, AnalyzeError> {
    let n = r.header().nodes.len();
    let mut last_visit: Vec<Option<(u64, TraceStatus)>> = vec![None; n];
    let mut last_halt: Vec<Option<u64>> = vec![None; n];
    let mut bb: BTreeMap<String, BbEntry> = BTreeMap::new();
    let mut cur: Option<(u64, f64)> = None;
    let mut first: Option<(u64, f64)> = None;
    let file = r.file().display().to_string();
    let mut saw_later = false;
    let mut reasons = BTreeMap::new();
    let mut robot = None;
    while let Some(tk) = r.next_tick()? {
        if first.is_none() {
            first = Some((tk.tick, tk.t));
        }
        let past = match at {
            Moment::Tick(k) => tk.tick > k,
            Moment::Time(t) => tk.t > t + TIME_EPS,
            Moment::Last => false,
        };
        if past {
            saw_later = true;
            break;
        }
        apply(&tk, &mut last_visit, &mut last_halt, &mut bb);
        reasons = tk.reasons.iter().cloned().collect();
        robot = tk.robot;
        cur = Some((tk.tick, tk.t));
    }
    let Some((first_tick, first_t)) = first else {
        return Err(AnalyzeError::NoTicks { file });
    };
    let Some((tick, t)) = cur else {
        return Err(AnalyzeError::BeforeStart {
            file,
            moment: at,
            first_tick,
            first_t,
        });
    };
    // A tick number past the last tick is a mistake; a time past the end
    // is "the state at the end" (said in `past_end`; a time within the
    // last tick's period belongs to that tick anyway).
    let past_end = !saw_later
        && match at {
            Moment::Tick(k) => {
                if k > tick {
                    return Err(AnalyzeError::AfterEnd {
                        file,
                        moment: at,
                        last_tick: tick,
                        last_t: t,
                    });
                }
                false
            }
            Moment::Time(x) => x - t >= 1.0 / r.header().rate_hz,
            Moment::Last => false,
        };
    let nodes = (0..n)
        .map(|i| view(last_visit[i], last_halt[i], tick))
        .collect();
    Ok(Snapshot {
        tick,
        t,
        nodes,
        bb,
        reasons,
        robot,
        past_end,
    })
}

fn apply(
    tk: &TickRecord,
    last_visit: &mut [Option<(u64, TraceStatus)>],
    last_halt: &mut [Option<u64>],
    bb: &mut BTreeMap<String, BbEntry>,
) {
    for &(id, s) in &tk.nodes {
        last_visit[id as usize] = Some((tk.tick, s));
    }
    for &id in &tk.halted {
        last_halt[id as usize] = Some(tk.tick);
    }
    // Halted, then ticked again in the same tick: the visit is the later
    // state (a leaf restarted and Running is not HALTED).
    for &id in &tk.restarted {
        last_halt[id as usize] = None;
    }
    for (k, v) in &tk.bb {
        bb.insert(
            k.clone(),
            BbEntry {
                value: v.clone(),
                tick: tk.tick,
            },
        );
    }
}

fn view(visit: Option<(u64, TraceStatus)>, halt: Option<u64>, now: u64) -> NodeView {
    match (visit, halt) {
        // A halt recorded in the same tick as a visit came after it.
        (Some((vt, _)), Some(ht)) if ht >= vt => NodeView::Halted {
            tick: ht,
            this_tick: ht == now,
        },
        (None, Some(ht)) => NodeView::Halted {
            tick: ht,
            this_tick: ht == now,
        },
        (Some((vt, status)), _) if vt == now => NodeView::Visited {
            status: status.into(),
        },
        (Some((vt, status)), _) => NodeView::Earlier {
            status: status.into(),
            tick: vt,
        },
        (None, None) => NodeView::NeverVisited,
    }
}

/// Indentation levels drawn in full; deeper rows say their depth instead,
/// so a row costs at most this much whatever the depth (a trace whose node
/// table is a chain 100,000 deep renders in linear time and space).
pub const MAX_INDENT: usize = 32;

/// `label` indented for depth `d` (two spaces a level, up to [`MAX_INDENT`]).
fn indent(d: usize, label: &str) -> String {
    if d <= MAX_INDENT {
        format!("{}{label}", "  ".repeat(d))
    } else {
        format!("{}[depth {d}] {label}", "  ".repeat(MAX_INDENT))
    }
}

/// Renders a snapshot as an indented tree plus the blackboard.
pub fn render_snapshot(header: &Header, s: &Snapshot) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "tree `{}` at tick {}, t = {:.3} s{}",
        header.main,
        s.tick,
        s.t,
        if s.past_end {
            " (the trace ends here)"
        } else {
            ""
        }
    );
    let rows: Vec<(String, &NodeInfo, &NodeView)> = preorder(header)
        .into_iter()
        .map(|(id, d)| {
            let node = &header.nodes[id as usize];
            (indent(d, node.label()), node, &s.nodes[id as usize])
        })
        .collect();
    let width = rows.iter().map(|r| r.0.chars().count()).max().unwrap_or(0);
    for (label, node, v) in rows {
        let state = match v {
            NodeView::NeverVisited => "-        not visited yet".to_string(),
            NodeView::Visited { status } => format!("{:<8}", status.word().to_uppercase()),
            NodeView::Earlier { status, tick } => {
                format!("{:<8} last visited at tick {tick}", status.word())
            }
            NodeView::Halted {
                this_tick: true, ..
            } => format!("{:<8} this tick", "HALTED"),
            NodeView::Halted { tick, .. } => format!("{:<8} at tick {tick}", "halted"),
        };
        let loc = format!("{}:{}", node.file, node.line);
        let _ = writeln!(out, "  {label:<width$}  {}  {loc}", state.trim_end());
        if let Some(why) = s.reasons.get(&node.id) {
            let _ = writeln!(out, "  {:width$}    because: {why}", "");
        }
    }
    if s.bb.is_empty() {
        let _ = writeln!(out, "blackboard: (empty)");
    } else {
        let _ = writeln!(out, "blackboard:");
        for (k, e) in &s.bb {
            let _ = writeln!(out, "  {k} = {}  (written at tick {})", e.value, e.tick);
        }
    }
    out
}

// ---------------------------------------------------------- transitions

/// A node's observable state, for transitions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NodeState {
    Success,
    Failure,
    Running,
    Halted,
}

impl NodeState {
    pub fn word(self) -> &'static str {
        match self {
            NodeState::Success => "success",
            NodeState::Failure => "failure",
            NodeState::Running => "running",
            NodeState::Halted => "halted",
        }
    }
}

impl From<TraceStatus> for NodeState {
    fn from(s: TraceStatus) -> Self {
        match s {
            TraceStatus::Success => NodeState::Success,
            TraceStatus::Failure => NodeState::Failure,
            TraceStatus::Running => NodeState::Running,
        }
    }
}

/// One step of a node's history: an activation (a visit after it had
/// finished, been halted or never run: every activation is listed, also
/// one that ends with the same status as the one before), a change of
/// status while active, or a halt. `from` is `None` at the first visit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Transition {
    pub tick: u64,
    pub t: f64,
    pub from: Option<NodeState>,
    pub to: NodeState,
    /// Why the leaf failed, when `to` is `failure` and it said.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// Every activation and state change of node `id` inside `window`,
/// optionally only those ending in `status`.
pub fn transitions<R: BufRead>(
    r: &mut TraceReader<R>,
    id: u32,
    window: Window,
    status: Option<NodeState>,
) -> Result<Vec<Transition>, TraceError> {
    let mut out = Vec::new();
    let mut state: Option<NodeState> = None;
    let keep = |to: NodeState| status.is_none_or(|s| s == to);
    while let Some(tk) = r.next_tick()? {
        if window.is_past(tk.tick, tk.t) {
            break;
        }
        let inside = window.contains(tk.tick, tk.t);
        let mut push = |to: NodeState, state: &mut Option<NodeState>, reason: Option<String>| {
            // Running -> Running is the same activation; anything else is
            // a change, or a new activation after the node finished.
            let same = *state == Some(to) && to == NodeState::Running;
            if !same && inside && keep(to) {
                out.push(Transition {
                    tick: tk.tick,
                    t: tk.t,
                    from: *state,
                    to,
                    reason,
                });
            }
            *state = Some(to);
        };
        let visit = tk.nodes.iter().find(|(n, _)| *n == id).map(|&(_, s)| s);
        let reason = || {
            tk.reasons
                .iter()
                .find(|(n, _)| *n == id)
                .map(|(_, r)| r.clone())
        };
        let halted = tk.halted.contains(&id);
        if halted && tk.restarted.contains(&id) {
            // The halt came before the visit.
            push(NodeState::Halted, &mut state, None);
            if let Some(s) = visit {
                push(s.into(), &mut state, reason());
            }
            continue;
        }
        if let Some(s) = visit {
            push(s.into(), &mut state, reason());
        }
        if halted {
            push(NodeState::Halted, &mut state, None);
        }
    }
    // Leaves halted by the end of the run itself (tick limit, error).
    if let Some(e) = r.end() {
        if e.halted.contains(&id)
            && state != Some(NodeState::Halted)
            && window.contains(e.tick, e.t)
            && keep(NodeState::Halted)
        {
            out.push(Transition {
                tick: e.tick,
                t: e.t,
                from: state,
                to: NodeState::Halted,
                reason: None,
            });
        }
    }
    Ok(out)
}

// ------------------------------------------------------------- events

/// A node returning a status (or being halted) at a tick.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Event {
    pub tick: u64,
    pub t: f64,
    pub id: u32,
    pub path: String,
    pub status: NodeState,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// Every visit returning `status` (or, for `halted`, every halt) inside
/// `window`, in tick order then node id. With `origins_only`, a node is
/// left out when one of its children returned the same status in the same
/// tick, and so are conditions that give no reason (a guard answering "no"
/// is its job): for
/// failures that keeps where each failure started (an action, a timeout
/// firing, an inverter) and drops the composites it propagated through.
pub fn events<R: BufRead>(
    r: &mut TraceReader<R>,
    status: NodeState,
    window: Window,
    origins_only: bool,
) -> Result<Vec<Event>, TraceError> {
    let header = r.header().clone();
    let mut out = Vec::new();
    let mut same_below = vec![0u64; header.nodes.len()];
    let push = |out: &mut Vec<Event>, tick: u64, t: f64, id: u32, reason: Option<String>| {
        out.push(Event {
            tick,
            t,
            id,
            path: header.nodes[id as usize].path.clone(),
            status,
            reason,
        });
    };
    while let Some(tk) = r.next_tick()? {
        if window.is_past(tk.tick, tk.t) {
            break;
        }
        if !window.contains(tk.tick, tk.t) {
            continue;
        }
        if status == NodeState::Halted {
            for &id in &tk.halted {
                push(&mut out, tk.tick, tk.t, id, None);
            }
            continue;
        }
        // Ticks are numbered from 0: mark with tick + 1 so 0 means unset.
        for &(id, s) in &tk.nodes {
            if NodeState::from(s) == status {
                if let Some(p) = header.nodes[id as usize].parent {
                    same_below[p as usize] = tk.tick + 1;
                }
            }
        }
        for &(id, s) in &tk.nodes {
            if NodeState::from(s) == status {
                let reason = tk
                    .reasons
                    .iter()
                    .find(|(n, _)| *n == id)
                    .map(|(_, r)| r.clone());
                if origins_only
                    && (same_below[id as usize] == tk.tick + 1
                        || (header.nodes[id as usize].kind == "condition" && reason.is_none()))
                {
                    continue;
                }
                push(&mut out, tk.tick, tk.t, id, reason);
            }
        }
    }
    if status == NodeState::Halted {
        if let Some(e) = r.end().cloned() {
            if window.contains(e.tick, e.t) {
                for &id in &e.halted {
                    push(&mut out, e.tick, e.t, id, None);
                }
            }
        }
    }
    Ok(out)
}

// ---------------------------------------------------------- blackboard

/// One write of a blackboard key.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BbWrite {
    pub tick: u64,
    pub t: f64,
    pub value: serde_json::Value,
    /// The leaves visited in that tick whose output ports write the key
    /// (empty: the embedding program wrote it, e.g. the run's initial
    /// entries). Version 1 traces do not say, so this is always empty there.
    pub writers: Vec<String>,
}

/// Every write of `key` inside `window`.
pub fn bb_history<R: BufRead>(
    r: &mut TraceReader<R>,
    key: &str,
    window: Window,
) -> Result<Vec<BbWrite>, TraceError> {
    let header = r.header().clone();
    let mut out = Vec::new();
    while let Some(tk) = r.next_tick()? {
        if window.is_past(tk.tick, tk.t) {
            break;
        }
        if !window.contains(tk.tick, tk.t) {
            continue;
        }
        let Some(v) = tk.bb.get(key) else { continue };
        let writers = tk
            .nodes
            .iter()
            .map(|&(id, _)| &header.nodes[id as usize])
            .filter(|n| n.writes.iter().any(|w| w == key))
            .map(|n| n.path.clone())
            .collect();
        out.push(BbWrite {
            tick: tk.tick,
            t: tk.t,
            value: v.clone(),
            writers,
        });
    }
    Ok(out)
}

/// Every blackboard key a trace mentions (written in a tick, or written by
/// a leaf according to the header), sorted.
pub fn bb_keys(header: &Header) -> Vec<String> {
    let mut keys: Vec<String> = header
        .nodes
        .iter()
        .flat_map(|n| n.writes.iter().cloned())
        .collect();
    keys.sort();
    keys.dedup();
    keys
}

// ---------------------------------------------------------------- stats

/// Per-node counts over a whole trace.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NodeStats {
    pub id: u32,
    pub path: String,
    pub ticks_visited: u64,
    pub success: u64,
    pub failure: u64,
    pub running: u64,
    /// Seconds spent Running: a Running status at a tick counts until the
    /// next tick; in the trace's last tick it counts one period (1/rate_hz).
    pub time_running: f64,
    /// Halts during ticks plus the halt by the run's end, if any.
    pub halts: u64,
}

/// Statistics of a trace.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TraceStats {
    pub ticks: u64,
    pub first_tick: Option<u64>,
    pub last_tick: Option<u64>,
    /// Time from the first to the last tick, seconds.
    pub duration: f64,
    pub end: Option<EndStatus>,
    pub nodes: Vec<NodeStats>,
}

/// Computes [`TraceStats`] over the ticks inside `window`, in one pass.
pub fn stats<R: BufRead>(r: &mut TraceReader<R>, window: Window) -> Result<TraceStats, TraceError> {
    let mut nodes: Vec<NodeStats> = r
        .header()
        .nodes
        .iter()
        .map(|n| NodeStats {
            id: n.id,
            path: n.path.clone(),
            ticks_visited: 0,
            success: 0,
            failure: 0,
            running: 0,
            time_running: 0.0,
            halts: 0,
        })
        .collect();
    let period = 1.0 / r.header().rate_hz;
    let mut running_prev: Vec<u32> = Vec::new();
    let mut prev_t: Option<f64> = None;
    let (mut ticks, mut first_tick, mut last_tick, mut first_t) = (0u64, None, None, 0.0);
    let mut last_t = 0.0;
    let mut cut = false;
    while let Some(tk) = r.next_tick()? {
        if window.is_past(tk.tick, tk.t) {
            cut = true;
            break;
        }
        if !window.contains(tk.tick, tk.t) {
            continue;
        }
        if let Some(pt) = prev_t {
            let dt = tk.t - pt;
            for &id in &running_prev {
                nodes[id as usize].time_running += dt;
            }
        } else {
            first_tick = Some(tk.tick);
            first_t = tk.t;
        }
        running_prev.clear();
        for &(id, s) in &tk.nodes {
            let n = &mut nodes[id as usize];
            n.ticks_visited += 1;
            match s {
                TraceStatus::Success => n.success += 1,
                TraceStatus::Failure => n.failure += 1,
                TraceStatus::Running => {
                    n.running += 1;
                    running_prev.push(id);
                }
            }
        }
        for &id in &tk.halted {
            nodes[id as usize].halts += 1;
        }
        ticks += 1;
        last_tick = Some(tk.tick);
        last_t = tk.t;
        prev_t = Some(tk.t);
    }
    for &id in &running_prev {
        nodes[id as usize].time_running += period;
    }
    if let Some(e) = r.end().filter(|e| !cut && window.contains(e.tick, e.t)) {
        for &id in &e.halted {
            nodes[id as usize].halts += 1;
        }
    }
    Ok(TraceStats {
        ticks,
        first_tick,
        last_tick,
        duration: if ticks > 0 { last_t - first_t } else { 0.0 },
        end: r.end().filter(|_| !cut).map(|e| e.status),
        nodes,
    })
}

/// Renders stats as a table, nodes in tree order.
pub fn render_stats(header: &Header, s: &TraceStats) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} ticks ({}), {:.3} s, end: {}",
        s.ticks,
        match (s.first_tick, s.last_tick) {
            (Some(a), Some(b)) => format!("ticks {a}..{b}"),
            _ => "none".into(),
        },
        s.duration,
        s.end.map(|e| e.word()).unwrap_or("none recorded")
    );
    let rows: Vec<(String, &NodeStats)> = preorder(header)
        .into_iter()
        .map(|(id, d)| {
            (
                indent(d, header.nodes[id as usize].label()),
                &s.nodes[id as usize],
            )
        })
        .collect();
    let w = rows
        .iter()
        .map(|r| r.0.chars().count())
        .max()
        .unwrap_or(4)
        .max(4);
    let _ = writeln!(
        out,
        "{:<w$}  {:>7} {:>7} {:>7} {:>7} {:>10} {:>6}",
        "node", "visited", "success", "failure", "running", "running_s", "halts"
    );
    for (label, n) in rows {
        let _ = writeln!(
            out,
            "{label:<w$}  {:>7} {:>7} {:>7} {:>7} {:>10.3} {:>6}",
            n.ticks_visited, n.success, n.failure, n.running, n.time_running, n.halts
        );
    }
    out
}

// ----------------------------------------------------------------- diff

/// A header field that differs between two traces.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HeaderDiff {
    /// `seed`, `rate_hz`, `main`, `config/<json pointer>`, `nodes/<path>`, ...
    pub field: String,
    pub a: serde_json::Value,
    pub b: serde_json::Value,
    /// Only where a node is written differs (file, line, column): the
    /// same node, moved in the source. Not a behavioural difference.
    pub location_only: bool,
}

/// A node whose status differs at the divergent tick (`None`: not visited).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NodeDiff {
    pub path: String,
    pub a: Option<NodeState>,
    pub b: Option<NodeState>,
}

/// A blackboard write that differs at the divergent tick (`None`: not written).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BbDiff {
    pub key: String,
    pub a: Option<serde_json::Value>,
    pub b: Option<serde_json::Value>,
}

/// A tick as seen in one trace at the divergence.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TickAt {
    pub tick: u64,
    pub t: f64,
}

/// The first point where two traces differ. `index` counts tick records
/// from 0; a side without a tick there has ended (`end_*` tells how).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Divergence {
    pub index: u64,
    pub a: Option<TickAt>,
    pub b: Option<TickAt>,
    pub nodes: Vec<NodeDiff>,
    /// Paths halted in one trace and not the other.
    pub halted: Vec<NodeDiff>,
    pub bb: Vec<BbDiff>,
    pub end_a: Option<EndStatus>,
    pub end_b: Option<EndStatus>,
}

/// How two traces compare.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DiffReport {
    pub identical: bool,
    pub header: Vec<HeaderDiff>,
    pub divergence: Option<Divergence>,
    /// Tick records compared (those before the divergence are equal).
    pub ticks_compared: u64,
}

/// Compares two traces: headers, then tick by tick until the first
/// difference. Nodes are compared by path, so traces of edited trees still
/// line up where their paths agree.
pub fn diff<A: BufRead, B: BufRead>(
    a: &mut TraceReader<A>,
    b: &mut TraceReader<B>,
) -> Result<DiffReport, TraceError> {
    let header = diff_headers(a.header(), b.header());
    let paths_a: Vec<String> = a.header().nodes.iter().map(|n| n.path.clone()).collect();
    let paths_b: Vec<String> = b.header().nodes.iter().map(|n| n.path.clone()).collect();
    let mut index = 0u64;
    let divergence = loop {
        let (ta, tb) = (a.next_tick()?, b.next_tick()?);
        match (ta, tb) {
            (None, None) => {
                let (ea, eb) = (a.end().cloned(), b.end().cloned());
                if !same_end(&ea, &eb) {
                    break Some(Divergence {
                        index,
                        a: ea.as_ref().map(|e| TickAt {
                            tick: e.tick,
                            t: e.t,
                        }),
                        b: eb.as_ref().map(|e| TickAt {
                            tick: e.tick,
                            t: e.t,
                        }),
                        nodes: Vec::new(),
                        halted: Vec::new(),
                        bb: Vec::new(),
                        end_a: ea.map(|e| e.status),
                        end_b: eb.map(|e| e.status),
                    });
                }
                break None;
            }
            (ta, tb) => {
                if let Some(d) = diff_ticks(index, ta.as_ref(), tb.as_ref(), &paths_a, &paths_b) {
                    // A side that ran out may still have an end record to show.
                    let end_a = if ta.is_none() {
                        a.end().map(|e| e.status)
                    } else {
                        None
                    };
                    let end_b = if tb.is_none() {
                        b.end().map(|e| e.status)
                    } else {
                        None
                    };
                    break Some(Divergence { end_a, end_b, ..d });
                }
            }
        }
        index += 1;
    };
    Ok(DiffReport {
        identical: header.is_empty() && divergence.is_none(),
        header,
        divergence,
        ticks_compared: index,
    })
}

fn same_end(a: &Option<EndRecord>, b: &Option<EndRecord>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(x), Some(y)) => x == y,
        _ => false,
    }
}

fn diff_ticks(
    index: u64,
    ta: Option<&TickRecord>,
    tb: Option<&TickRecord>,
    paths_a: &[String],
    paths_b: &[String],
) -> Option<Divergence> {
    let statuses = |t: Option<&TickRecord>, paths: &[String]| -> BTreeMap<String, NodeState> {
        t.map(|t| {
            t.nodes
                .iter()
                .map(|&(id, s)| (paths[id as usize].clone(), s.into()))
                .collect()
        })
        .unwrap_or_default()
    };
    let halts = |t: Option<&TickRecord>, paths: &[String]| -> BTreeMap<String, NodeState> {
        t.map(|t| {
            t.halted
                .iter()
                .map(|&id| (paths[id as usize].clone(), NodeState::Halted))
                .collect()
        })
        .unwrap_or_default()
    };
    let cmp = |x: BTreeMap<String, NodeState>, y: BTreeMap<String, NodeState>| {
        let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
        keys.sort();
        keys.dedup();
        keys.into_iter()
            .filter(|k| x.get(*k) != y.get(*k))
            .map(|k| NodeDiff {
                path: k.clone(),
                a: x.get(k).copied(),
                b: y.get(k).copied(),
            })
            .collect::<Vec<_>>()
    };
    let nodes = cmp(statuses(ta, paths_a), statuses(tb, paths_b));
    let halted = cmp(halts(ta, paths_a), halts(tb, paths_b));
    let empty = serde_json::Map::new();
    let (ba, bbb) = (
        ta.map(|t| &t.bb).unwrap_or(&empty),
        tb.map(|t| &t.bb).unwrap_or(&empty),
    );
    let mut keys: Vec<&String> = ba.keys().chain(bbb.keys()).collect();
    keys.sort();
    keys.dedup();
    let bb: Vec<BbDiff> = keys
        .into_iter()
        .filter(|k| ba.get(*k) != bbb.get(*k))
        .map(|k| BbDiff {
            key: k.clone(),
            a: ba.get(k).cloned(),
            b: bbb.get(k).cloned(),
        })
        .collect();
    let at = |t: Option<&TickRecord>| {
        t.map(|t| TickAt {
            tick: t.tick,
            t: t.t,
        })
    };
    let clock_differs = match (ta, tb) {
        (Some(x), Some(y)) => x.tick != y.tick || x.t != y.t,
        _ => true,
    };
    if !clock_differs && nodes.is_empty() && halted.is_empty() && bb.is_empty() {
        return None;
    }
    Some(Divergence {
        index,
        a: at(ta),
        b: at(tb),
        nodes,
        halted,
        bb,
        end_a: None,
        end_b: None,
    })
}

fn diff_headers(a: &Header, b: &Header) -> Vec<HeaderDiff> {
    use serde_json::json;
    let mut out = Vec::new();
    let mut field = |name: &str, x: serde_json::Value, y: serde_json::Value| {
        if x != y {
            out.push(HeaderDiff {
                field: name.to_string(),
                a: x,
                b: y,
                location_only: false,
            });
        }
    };
    field("version", json!(a.version), json!(b.version));
    field("tree_hash", json!(a.tree_hash), json!(b.tree_hash));
    field("main", json!(a.main), json!(b.main));
    field("seed", json!(a.seed), json!(b.seed));
    field("rate_hz", json!(a.rate_hz), json!(b.rate_hz));
    let mut cfg = Vec::new();
    json_diff("config", &a.config, &b.config, &mut cfg);
    out.extend(cfg);
    // Node tables, keyed by path.
    let na: BTreeMap<&str, &NodeInfo> = a.nodes.iter().map(|n| (n.path.as_str(), n)).collect();
    let nb: BTreeMap<&str, &NodeInfo> = b.nodes.iter().map(|n| (n.path.as_str(), n)).collect();
    let describe = |n: Option<&&NodeInfo>| match n {
        None => serde_json::Value::Null,
        Some(n) => json!({
            "kind": n.kind, "leaf_type": n.leaf_type, "name": n.name,
            "file": n.file, "line": n.line, "col": n.col,
        }),
    };
    let what =
        |n: Option<&&NodeInfo>| n.map(|n| (n.kind.clone(), n.leaf_type.clone(), n.name.clone()));
    let mut paths: Vec<&str> = na.keys().chain(nb.keys()).copied().collect();
    paths.sort();
    paths.dedup();
    for p in paths {
        let (x, y) = (describe(na.get(p)), describe(nb.get(p)));
        if x != y {
            out.push(HeaderDiff {
                field: format!("nodes/{p}"),
                a: x,
                b: y,
                location_only: what(na.get(p)) == what(nb.get(p)),
            });
        }
    }
    out
}

/// Lists the leaves where two JSON values differ, as `prefix/key/...`.
fn json_diff(
    prefix: &str,
    a: &serde_json::Value,
    b: &serde_json::Value,
    out: &mut Vec<HeaderDiff>,
) {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                let (va, vb) = (
                    x.get(k).unwrap_or(&Value::Null),
                    y.get(k).unwrap_or(&Value::Null),
                );
                if x.get(k) != y.get(k) {
                    json_diff(&format!("{prefix}/{k}"), va, vb, out);
                }
            }
        }
        _ if a != b => out.push(HeaderDiff {
            field: prefix.to_string(),
            a: a.clone(),
            b: b.clone(),
            location_only: false,
        }),
        _ => {}
    }
}

/// Renders a diff report for people: the first behavioural divergence
/// first (by node path), then the header fields that differ, with nodes
/// that only moved in their source file counted, not listed.
pub fn render_diff(r: &DiffReport, name_a: &str, name_b: &str) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    if r.identical {
        let _ = writeln!(out, "traces are identical ({} ticks)", r.ticks_compared);
        return out;
    }
    match &r.divergence {
        None => {
            let _ = writeln!(
                out,
                "behaviour is identical ({} ticks); only the headers differ",
                r.ticks_compared
            );
        }
        Some(d) => render_divergence(&mut out, d, name_a, name_b),
    }
    let (moved, other): (Vec<&HeaderDiff>, Vec<&HeaderDiff>) =
        r.header.iter().partition(|h| h.location_only);
    if !other.is_empty() {
        let _ = writeln!(out, "headers differ:");
        for h in &other {
            let _ = writeln!(out, "  {}: A = {}, B = {}", h.field, h.a, h.b);
        }
    }
    if !moved.is_empty() {
        let _ = writeln!(
            out,
            "{} node(s) are the same but written elsewhere in the source (file, line); --json lists them",
            moved.len()
        );
    }
    out
}

fn render_divergence(out: &mut String, d: &Divergence, name_a: &str, name_b: &str) {
    use std::fmt::Write;
    let side = |t: &Option<TickAt>, end: Option<EndStatus>| match (t, end) {
        (Some(t), _) => format!("tick {} at {:.3} s", t.tick, t.t),
        (None, Some(e)) => format!("ended ({})", e.word()),
        (None, None) => "no more ticks".to_string(),
    };
    let _ = writeln!(
        out,
        "first divergence at tick record #{} (A = {name_a}: {}; B = {name_b}: {})",
        d.index,
        side(&d.a, d.end_a),
        side(&d.b, d.end_b)
    );
    if d.a.is_some() && d.b.is_some() && (d.end_a.is_some() || d.end_b.is_some()) {
        let _ = writeln!(
            out,
            "  end: A = {}, B = {}",
            d.end_a.map(|e| e.word()).unwrap_or("none"),
            d.end_b.map(|e| e.word()).unwrap_or("none")
        );
    }
    let st = |s: Option<NodeState>| s.map(|s| s.word()).unwrap_or("-");
    for n in &d.nodes {
        let _ = writeln!(out, "  node {}: A = {}, B = {}", n.path, st(n.a), st(n.b));
    }
    for n in &d.halted {
        let _ = writeln!(out, "  halt {}: A = {}, B = {}", n.path, st(n.a), st(n.b));
    }
    let v = |x: &Option<serde_json::Value>| {
        x.as_ref()
            .map(|v| v.to_string())
            .unwrap_or_else(|| "(not written)".into())
    };
    for b in &d.bb {
        let _ = writeln!(out, "  bb {}: A = {}, B = {}", b.key, v(&b.a), v(&b.b));
    }
}
