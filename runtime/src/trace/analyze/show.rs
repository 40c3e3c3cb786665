//! The tree's state at a moment (`canopy trace show`).

use super::*;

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

pub(super) fn apply(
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

pub(super) fn view(visit: Option<(u64, TraceStatus)>, halt: Option<u64>, now: u64) -> NodeView {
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
pub(super) fn indent(d: usize, label: &str) -> String {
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
