//! A node's activations and a window's failures and halts, in order
//! (`canopy trace node`, `canopy trace events`).

use super::*;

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
