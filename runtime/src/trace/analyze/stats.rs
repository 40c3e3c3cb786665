//! One blackboard key's history and per-node statistics (`canopy trace bb`,
//! `canopy trace stats`).

use super::*;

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
