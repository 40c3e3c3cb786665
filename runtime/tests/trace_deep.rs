//! Reading a trace whose node table is one very deep chain: linear in the
//! number of nodes (on main each node walked its whole parent chain: a
//! 100,000-deep chain took 43–60 s), and a cycle is still found. The
//! renderings (`trace show`, `trace stats`) are linear too: a row's
//! indentation is capped, so the text grows with the node count, not with
//! node count times depth (on main a 100,000-deep chain indented to 20 GB).

use canopy_runtime::trace::analyze::{self, Moment, Window, MAX_INDENT};
use canopy_runtime::trace::reader::TraceReader;
use serde_json::json;

fn header(n: usize, cycle: bool) -> String {
    let nodes: Vec<_> = (0..n)
        .map(|i| {
            let parent = match i {
                0 if cycle => json!(n - 1),
                0 => json!(null),
                _ => json!(i - 1),
            };
            json!({"id": i, "parent": parent, "kind": "sequence", "leaf_type": null,
                   "name": null, "path": format!("n{i}"), "file": "t.yaml", "line": 1, "col": 1})
        })
        .collect();
    let h = json!({"type": "header", "format": "canopy-trace", "version": 1, "main": "main",
                   "nodes": nodes, "config": {}, "seed": 0, "rate_hz": 20.0});
    format!("{h}\n{{\"type\":\"tick\",\"tick\":0,\"t\":0.0,\"nodes\":[[{}, \"R\"]],\"halted\":[],\"bb\":{{}}}}\n", n - 1)
}

#[test]
fn a_deep_chain_reads_and_a_cycle_is_refused() {
    let text = header(100_000, false);
    let mut r = TraceReader::new(text.as_bytes(), "deep.jsonl").unwrap();
    assert_eq!(r.header().nodes.len(), 100_000);
    assert!(r.next_tick().unwrap().is_some());

    let text = header(1000, true);
    let e = TraceReader::new(text.as_bytes(), "cycle.jsonl")
        .err()
        .unwrap();
    assert!(
        e.to_string().contains("cycle of parents") || e.to_string().contains("root"),
        "{e}"
    );
}

#[test]
fn a_deep_chain_renders_in_space_linear_in_its_nodes() {
    let n = 100_000;
    let text = header(n, false);
    let mut r = TraceReader::new(text.as_bytes(), "deep.jsonl").unwrap();
    let snap = analyze::snapshot(&mut r, Moment::Last).unwrap();
    let shown = analyze::render_snapshot(r.header(), &snap);
    // A row: the capped indentation, "[depth N] ", the label, the state,
    // the location; all rows padded to the widest, which is bounded too.
    let row_bound = 2 * MAX_INDENT + 64;
    assert!(
        shown.len() < n * row_bound,
        "{} bytes for {n} nodes: not linear",
        shown.len()
    );
    assert_eq!(
        shown.lines().count(),
        n + 2,
        "one row per node, header, blackboard"
    );
    assert!(
        shown.contains("[depth 99999] sequence"),
        "the depth is said"
    );
    let mut r = TraceReader::new(text.as_bytes(), "deep.jsonl").unwrap();
    let st = analyze::stats(&mut r, Window::all()).unwrap();
    let stats = analyze::render_stats(r.header(), &st);
    assert!(stats.len() < n * (row_bound + 64), "{} bytes", stats.len());
    assert!(stats.contains("[depth 50000] sequence"));
}
