//! The trace analyses on the hand-made fixture `tests/traces/small.jsonl`:
//!
//! ```text
//! id path                                                     ticks 0..6 (t = 0.0 .. 0.6, 10 Hz)
//! 0  main > reactive_sequence                                 R R R F R R S
//! 1  main > reactive_sequence[0] > gate_open                  S S S F S S S
//! 2  main > reactive_sequence[1] > sequence                   R R R - R R S
//! 3  main > reactive_sequence[1] > sequence[0] > tag_approach R R S - R S -
//! 4  main > reactive_sequence[1] > sequence[1] > wait         - - R h - R S   (h: halted)
//! bb writes: t0 policy=rule, t2 tag_pose=[1,2], t4 policy=llm, t6 done=true; end: success
//! ```
//! Every expected number below is worked out by hand from that table.

use canopy_runtime::trace::analyze::{
    self, resolve_node, LookupError, Moment, NodeState, NodeView, Window,
};
use canopy_runtime::trace::reader::TraceReader;
use canopy_runtime::trace::EndStatus;
use serde_json::json;
use std::io::BufReader;
use std::path::PathBuf;

fn open(name: &str) -> TraceReader<BufReader<std::fs::File>> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/traces")
        .join(name);
    TraceReader::open(p).unwrap()
}

/// Every transition of node `id` in the fixture `name`.
fn transitions_of(name: &str, id: u32) -> Vec<analyze::Transition> {
    analyze::transitions(&mut open(name), id, Window::all(), None).unwrap()
}

/// The transitions of node `id` in the fixture `name` as `(tick, to)`,
/// each checked to start from the state the one before it ended in (the
/// first from none).
fn steps(name: &str, id: u32) -> Vec<(u64, NodeState)> {
    let t = transitions_of(name, id);
    let mut from = None;
    for x in &t {
        assert_eq!(x.from, from, "{name}, node {id}, tick {}", x.tick);
        from = Some(x.to);
    }
    t.iter().map(|x| (x.tick, x.to)).collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

#[test]
fn snapshot_at_a_tick_with_a_halt() {
    let mut r = open("small.jsonl");
    let s = analyze::snapshot(&mut r, Moment::Tick(3)).unwrap();
    assert_eq!((s.tick, s.t), (3, 0.3));
    use NodeState::*;
    assert_eq!(s.nodes[0], NodeView::Visited { status: Failure });
    assert_eq!(s.nodes[1], NodeView::Visited { status: Failure });
    assert_eq!(
        s.nodes[2],
        NodeView::Earlier {
            status: Running,
            tick: 2
        }
    );
    assert_eq!(
        s.nodes[3],
        NodeView::Earlier {
            status: Success,
            tick: 2
        }
    );
    assert_eq!(
        s.nodes[4],
        NodeView::Halted {
            tick: 3,
            this_tick: true
        }
    );
    assert_eq!(s.bb.len(), 2);
    assert_eq!(s.bb["policy"].value, json!("rule"));
    assert_eq!(s.bb["policy"].tick, 0);
    assert_eq!(s.bb["tag_pose"].value, json!([1.0, 2.0]));
}

#[test]
fn snapshot_at_a_time() {
    let mut r = open("small.jsonl");
    let s = analyze::snapshot(&mut r, Moment::Time(0.45)).unwrap();
    assert_eq!(s.tick, 4);
    assert_eq!(
        s.nodes[3],
        NodeView::Visited {
            status: NodeState::Running
        }
    );
    // Halted at tick 3, not visited at 4: still shown as halted.
    assert_eq!(
        s.nodes[4],
        NodeView::Halted {
            tick: 3,
            this_tick: false
        }
    );
    assert_eq!(s.bb["policy"].value, json!("llm"));
    assert_eq!(s.bb["policy"].tick, 4);

    let s0 = analyze::snapshot(&mut open("small.jsonl"), Moment::Tick(0)).unwrap();
    assert_eq!(s0.nodes[4], NodeView::NeverVisited);
    // Within the last tick's period still belongs to the last tick.
    let s6 = analyze::snapshot(&mut open("small.jsonl"), Moment::Time(0.65)).unwrap();
    assert_eq!(s6.tick, 6);
}

#[test]
fn snapshot_out_of_range() {
    use analyze::AnalyzeError;
    let e = analyze::snapshot(&mut open("small.jsonl"), Moment::Tick(7)).unwrap_err();
    assert!(
        matches!(e, AnalyzeError::AfterEnd { last_tick: 6, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("small.jsonl"));
    // A time past the end is the last tick, said so.
    let s = analyze::snapshot(&mut open("small.jsonl"), Moment::Time(0.75)).unwrap();
    assert_eq!(s.tick, 6);
    assert!(s.past_end);
    let e = analyze::snapshot(&mut open("small.jsonl"), Moment::Time(-1.0)).unwrap_err();
    assert!(
        matches!(e, AnalyzeError::BeforeStart { first_tick: 0, .. }),
        "{e}"
    );
}

#[test]
fn rendered_snapshot_is_an_indented_tree() {
    let mut r = open("small.jsonl");
    let s = analyze::snapshot(&mut r, Moment::Tick(3)).unwrap();
    let text = analyze::render_snapshot(r.header(), &s);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "tree `main` at tick 3, t = 0.300 s");
    assert!(lines[1].starts_with("  reactive_sequence "), "{text}");
    assert!(lines[1].contains("FAILURE"), "{text}");
    assert!(lines[2].starts_with("    gate_open "), "{text}");
    assert!(lines[3].starts_with("    sequence "), "{text}");
    assert!(
        lines[3].contains("running  last visited at tick 2"),
        "{text}"
    );
    assert!(lines[4].starts_with("      approach "), "{text}");
    assert!(lines[5].starts_with("      wait "), "{text}");
    assert!(lines[5].contains("HALTED"), "{text}");
    assert!(lines[5].contains("trees/small.yaml:7"), "{text}");
    assert_eq!(lines[6], "blackboard:");
    assert_eq!(lines[7], "  policy = \"rule\"  (written at tick 0)");
    assert_eq!(lines[8], "  tag_pose = [1.0,2.0]  (written at tick 2)");
}

#[test]
fn transitions_of_a_leaf_and_of_a_halted_node() {
    use NodeState::*;
    assert_eq!(
        steps("small.jsonl", 3),
        [(0, Running), (2, Success), (4, Running), (5, Success)]
    );
    assert!(close(transitions_of("small.jsonl", 3)[2].t, 0.4));
    assert_eq!(
        steps("small.jsonl", 4),
        [(2, Running), (3, Halted), (5, Running), (6, Success)]
    );
}

#[test]
fn stats_by_hand() {
    let mut r = open("small.jsonl");
    let s = analyze::stats(&mut r, Window::all()).unwrap();
    assert_eq!(s.ticks, 7);
    assert_eq!((s.first_tick, s.last_tick), (Some(0), Some(6)));
    assert!(close(s.duration, 0.6));
    assert_eq!(s.end, Some(EndStatus::Success));
    // (visited, success, failure, running, time running, halts)
    let want = [
        (7, 1, 1, 5, 0.5, 0),
        (7, 6, 1, 0, 0.0, 0),
        (6, 1, 0, 5, 0.5, 0),
        (5, 2, 0, 3, 0.3, 0),
        (3, 1, 0, 2, 0.2, 1),
    ];
    for (i, w) in want.iter().enumerate() {
        let n = &s.nodes[i];
        assert_eq!(
            (n.ticks_visited, n.success, n.failure, n.running, n.halts),
            (w.0, w.1, w.2, w.3, w.5),
            "node {i}"
        );
        assert!(
            close(n.time_running, w.4),
            "node {i}: {} s running",
            n.time_running
        );
    }
    let text = analyze::render_stats(r.header(), &s);
    assert!(
        text.starts_with("7 ticks (ticks 0..6), 0.600 s, end: success"),
        "{text}"
    );
    assert!(text.contains("approach"), "{text}");
}

#[test]
fn running_in_the_last_tick_counts_one_period() {
    // small-prefix ends at tick 4 with the root, sequence and approach Running.
    let s = analyze::stats(&mut open("small-prefix.jsonl"), Window::all()).unwrap();
    assert!(
        close(s.nodes[3].time_running, 0.3),
        "0.2 (t0,t1) + 0.1 (t4)"
    );
    assert!(close(s.nodes[0].time_running, 0.4));
    assert_eq!(s.end, None);
}

#[test]
fn diff_identical() {
    let r = analyze::diff(&mut open("small.jsonl"), &mut open("small.jsonl")).unwrap();
    assert!(r.identical);
    assert_eq!(r.ticks_compared, 7);
    assert!(analyze::render_diff(&r, "a", "b").contains("identical (7 ticks)"));
}

#[test]
fn diff_finds_header_and_first_tick_divergence() {
    let r = analyze::diff(&mut open("small.jsonl"), &mut open("small-diverge.jsonl")).unwrap();
    assert!(!r.identical);
    let fields: Vec<_> = r.header.iter().map(|h| h.field.as_str()).collect();
    assert_eq!(fields, vec!["seed", "config/policy"]);
    assert_eq!(r.header[1].a, json!("rule"));
    assert_eq!(r.header[1].b, json!("llm"));
    let d = r.divergence.as_ref().unwrap();
    assert_eq!(d.index, 2);
    assert_eq!(d.a.as_ref().unwrap().tick, 2);
    assert_eq!(d.b.as_ref().unwrap().tick, 2);
    let nodes: Vec<_> = d
        .nodes
        .iter()
        .map(|n| (n.path.as_str(), n.a, n.b))
        .collect();
    assert_eq!(
        nodes,
        vec![
            (
                "main > reactive_sequence[1] > sequence[0] > tag_approach",
                Some(NodeState::Success),
                Some(NodeState::Running)
            ),
            (
                "main > reactive_sequence[1] > sequence[1] > wait",
                Some(NodeState::Running),
                None
            ),
        ]
    );
    assert_eq!(d.bb.len(), 1);
    assert_eq!(d.bb[0].key, "tag_pose");
    assert_eq!(d.bb[0].b, Some(json!([1.0, 2.5])));
    let text = analyze::render_diff(&r, "A.jsonl", "B.jsonl");
    assert!(text.contains("seed: A = 7, B = 8"), "{text}");
    assert!(
        text.contains("first divergence at tick record #2"),
        "{text}"
    );
    assert!(
        text.contains("node main > reactive_sequence[1] > sequence[1] > wait: A = running, B = -"),
        "{text}"
    );
}

#[test]
fn diff_when_one_trace_stops_early() {
    let r = analyze::diff(&mut open("small.jsonl"), &mut open("small-prefix.jsonl")).unwrap();
    assert!(r.header.is_empty());
    let d = r.divergence.unwrap();
    assert_eq!(d.index, 5);
    assert_eq!(d.a.unwrap().tick, 5);
    assert!(d.b.is_none());
    assert_eq!(d.end_b, None);
    assert_eq!(d.nodes.len(), 5, "every node A visited at tick 5");
    // And the other way round the longer side is B.
    let r = analyze::diff(&mut open("small-prefix.jsonl"), &mut open("small.jsonl")).unwrap();
    let d = r.divergence.unwrap();
    assert!(d.a.is_none() && d.b.is_some());
}

#[test]
fn node_lookup() {
    let r = open("small.jsonl");
    let h = r.header();
    assert_eq!(resolve_node(h, "main > reactive_sequence").unwrap(), 0);
    assert_eq!(resolve_node(h, "reactive_sequence").unwrap(), 0, "suffix");
    assert_eq!(resolve_node(h, "sequence").unwrap(), 2, "suffix");
    assert_eq!(resolve_node(h, "wait").unwrap(), 4);
    assert_eq!(resolve_node(h, "approach").unwrap(), 3, "substring");
    assert_eq!(
        resolve_node(h, "... > sequence[1]>wait").unwrap(),
        4,
        "normalised"
    );
    match resolve_node(h, "[1]") {
        Err(LookupError::Ambiguous { candidates, .. }) => assert_eq!(candidates.len(), 3),
        other => panic!("{other:?}"),
    }
    match resolve_node(h, "tag_aproach") {
        Err(e @ LookupError::Unknown { .. }) => {
            let LookupError::Unknown { suggestions, .. } = &e else {
                unreachable!()
            };
            assert_eq!(
                suggestions[0],
                "main > reactive_sequence[1] > sequence[0] > tag_approach"
            );
            assert!(e.to_string().contains("did you mean"));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn halts_by_the_end_of_the_run_count_in_stats_and_transitions() {
    // small-stopped: small-prefix plus an end record halting tag_approach (3).
    let s = analyze::stats(&mut open("small-stopped.jsonl"), Window::all()).unwrap();
    assert_eq!(s.end, Some(EndStatus::Halted));
    assert_eq!(s.nodes[3].halts, 1);
    assert_eq!(s.nodes[4].halts, 1, "the halt at tick 3 only");
    let t = transitions_of("small-stopped.jsonl", 3);
    let last = t.last().unwrap();
    assert_eq!(
        (last.tick, last.from, last.to),
        (4, Some(NodeState::Running), NodeState::Halted)
    );
    // Same ticks, different end: diff reports it at the end.
    let r = analyze::diff(
        &mut open("small-prefix.jsonl"),
        &mut open("small-stopped.jsonl"),
    )
    .unwrap();
    let d = r.divergence.unwrap();
    assert_eq!(d.index, 5);
    assert_eq!((d.end_a, d.end_b), (None, Some(EndStatus::Halted)));
}

// ------------------------------------------------ version 2 (small-v2.jsonl)
//
// id path                                                   ticks 0..5 (10 Hz; t3 = 0.30000000000000004)
// 0  main > guard                                           R R F R R F
// 1  main > guard[0] > gate_open                            S S F S S S   (t2: "gate closed")
// 2  main > guard[1] > approach                             R R - R R F
// 3  main > guard[1] > approach > sequence                  R R - R R F
// 4  main > guard[1] > approach > sequence[0] > tag_approach R S - S - -  (writes tag_pose)
// 5  main > guard[1] > approach > sequence[1] > grasp        - R h R R F  (t5: "grasp slipped at 0.12 m")

#[test]
fn version_1_and_2_both_read() {
    assert_eq!(open("small.jsonl").header().version, 1);
    let r = open("small-v2.jsonl");
    assert_eq!(r.header().version, 2);
    assert!(r
        .header()
        .tree_hash
        .as_deref()
        .unwrap()
        .starts_with("sha256:"));
    assert_eq!(r.header().nodes[4].writes, vec!["tag_pose".to_string()]);
}

#[test]
fn named_paths_resolve_by_named_ancestors() {
    let r = open("small-v2.jsonl");
    let h = r.header();
    assert_eq!(resolve_node(h, "approach/tag_approach").unwrap(), 4);
    assert_eq!(resolve_node(h, "guard > approach > grasp").unwrap(), 5);
    assert_eq!(resolve_node(h, "guard/gate_open").unwrap(), 1);
    assert_eq!(resolve_node(h, "approach").unwrap(), 2, "suffix");
    // The positional form still works.
    assert_eq!(
        resolve_node(h, "guard[1] > approach > sequence[0] > tag_approach").unwrap(),
        4
    );
    assert!(matches!(
        resolve_node(h, "approach/nothing"),
        Err(LookupError::Unknown { .. })
    ));
}

#[test]
fn reasons_reach_snapshot_transitions_and_events() {
    let mut r = open("small-v2.jsonl");
    let s = analyze::snapshot(&mut r, Moment::Tick(2)).unwrap();
    assert_eq!(s.reasons.get(&1).map(String::as_str), Some("gate closed"));
    let text = analyze::render_snapshot(r.header(), &s);
    assert!(text.contains("because: gate closed"), "{text}");

    let t = transitions_of("small-v2.jsonl", 5);
    let last = t.last().unwrap();
    assert_eq!(last.to, NodeState::Failure);
    assert_eq!(last.reason.as_deref(), Some("grasp slipped at 0.12 m"));

    // Failures where they started: the leaves, not the composites above.
    let ev = analyze::events(
        &mut open("small-v2.jsonl"),
        NodeState::Failure,
        Window::all(),
        true,
    )
    .unwrap();
    let got: Vec<_> = ev
        .iter()
        .map(|e| (e.tick, e.id, e.reason.as_deref()))
        .collect();
    assert_eq!(
        got,
        vec![
            (2, 1, Some("gate closed")),
            (5, 5, Some("grasp slipped at 0.12 m"))
        ]
    );
    // Every failing node, in a window.
    let w = Window {
        from_t: Some(0.45),
        ..Window::all()
    };
    let ev = analyze::events(&mut open("small-v2.jsonl"), NodeState::Failure, w, false).unwrap();
    let ids: Vec<u32> = ev.iter().map(|e| e.id).collect();
    assert_eq!(ids, vec![0, 2, 3, 5]);
}

#[test]
fn transitions_list_every_activation() {
    use NodeState::*;
    // tag_approach succeeds at t1 and again (a new activation) at t3.
    assert_eq!(
        steps("small-v2.jsonl", 4),
        [(0, Running), (1, Success), (3, Success)]
    );
    // Filtered by status and window.
    let w = Window {
        from_tick: Some(2),
        ..Window::all()
    };
    let t = analyze::transitions(&mut open("small-v2.jsonl"), 4, w, Some(Success)).unwrap();
    assert_eq!(t.len(), 1);
    assert_eq!(t[0].tick, 3);
}

#[test]
fn time_lands_on_the_tick_despite_float_drift_and_past_the_end_is_the_last_tick() {
    // Tick 3 is stamped 0.30000000000000004; 0.3 means that tick.
    let s = analyze::snapshot(&mut open("small-v2.jsonl"), Moment::Time(0.3)).unwrap();
    assert_eq!(s.tick, 3);
    let s = analyze::snapshot(&mut open("small-v2.jsonl"), Moment::Time(99.0)).unwrap();
    assert_eq!((s.tick, s.past_end), (5, true));
    let s = analyze::snapshot(&mut open("small-v2.jsonl"), Moment::Last).unwrap();
    assert_eq!((s.tick, s.past_end), (5, false));
}

#[test]
fn blackboard_history_names_the_writers() {
    let h = analyze::bb_history(&mut open("small-v2.jsonl"), "tag_pose", Window::all()).unwrap();
    let got: Vec<_> = h.iter().map(|w| (w.tick, w.value.clone())).collect();
    assert_eq!(got, vec![(1, json!([1.0, 2.0])), (3, json!([1.0, 3.0]))]);
    assert_eq!(
        h[0].writers,
        vec!["main > guard[1] > approach > sequence[0] > tag_approach".to_string()]
    );
    // Written by the program (no leaf writes `policy`).
    let h = analyze::bb_history(&mut open("small-v2.jsonl"), "policy", Window::all()).unwrap();
    assert_eq!(h.len(), 1);
    assert!(h[0].writers.is_empty());
}

#[test]
fn stats_over_a_window() {
    let w = Window {
        from_tick: Some(3),
        to_tick: Some(4),
        ..Window::all()
    };
    let s = analyze::stats(&mut open("small-v2.jsonl"), w).unwrap();
    assert_eq!(s.ticks, 2);
    assert_eq!(s.nodes[1].success, 2);
    assert_eq!(s.nodes[5].failure, 0);
    assert_eq!(s.end, None, "the end lies outside the window");
}

#[test]
fn diff_puts_behaviour_first_and_counts_moved_nodes() {
    // The same run with the tree written elsewhere: only locations differ.
    let text = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/traces/small-v2.jsonl"),
    )
    .unwrap();
    let moved = text.replace("\"line\":10", "\"line\":20");
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("moved.jsonl");
    std::fs::write(&p, moved).unwrap();
    let r = analyze::diff(
        &mut open("small-v2.jsonl"),
        &mut TraceReader::open(&p).unwrap(),
    )
    .unwrap();
    assert!(r.divergence.is_none());
    assert_eq!(r.header.len(), 1);
    assert!(r.header[0].location_only);
    let out = analyze::render_diff(&r, "a", "b");
    assert!(out.starts_with("behaviour is identical"), "{out}");
    assert!(
        out.contains("1 node(s) are the same but written elsewhere"),
        "{out}"
    );
    // Statuses in --json are words.
    let d = analyze::diff(&mut open("small.jsonl"), &mut open("small-diverge.jsonl")).unwrap();
    let j = serde_json::to_value(&d).unwrap();
    assert_eq!(j["divergence"]["nodes"][0]["a"], json!("success"));
}
