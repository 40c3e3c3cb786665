//! The first divergence of two traces (`canopy trace diff`, `canopy replay`).

use super::*;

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

pub(super) fn same_end(a: &Option<EndRecord>, b: &Option<EndRecord>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(x), Some(y)) => x == y,
        _ => false,
    }
}

pub(super) fn diff_ticks(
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

pub(super) fn diff_headers(a: &Header, b: &Header) -> Vec<HeaderDiff> {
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
pub(super) fn json_diff(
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

pub(super) fn render_divergence(out: &mut String, d: &Divergence, name_a: &str, name_b: &str) {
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
