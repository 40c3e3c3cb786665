//! The tick trace as the executor writes it: header, per-tick statuses
//! (composites derived), halts, blackboard writes, end lines, determinism.

mod exec_common;

use canopy_runtime::ir::{OnFinish, PortBinding};
use canopy_runtime::trace::reader::TraceReader;
use canopy_runtime::trace::writer::{JsonlWriter, SharedBuffer};
use canopy_runtime::trace::{EndStatus, Record, TraceStatus};
use canopy_runtime::{TickOutcome, TraceMeta, Tree};
use exec_common::*;
use serde_json::json;

fn meta() -> TraceMeta {
    TraceMeta {
        config: json!({"tree": "trees/test.yaml", "world": "none"}),
        seed: 7,
        rate_hz: 20.0,
    }
}

/// Attaches a JSONL writer over a shared buffer.
fn traced(r: &mut Rig) -> SharedBuffer {
    let buf = SharedBuffer::new();
    r.tree
        .set_trace(Box::new(JsonlWriter::new(buf.clone())), &meta())
        .unwrap();
    buf
}

fn records(buf: &SharedBuffer) -> Vec<Record> {
    buf.text()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("bad line {l}: {e}")))
        .collect()
}

fn ticks(buf: &SharedBuffer) -> Vec<canopy_runtime::trace::TickRecord> {
    records(buf)
        .into_iter()
        .filter_map(|r| match r {
            Record::Tick(t) => Some(t),
            _ => None,
        })
        .collect()
}

/// Reads a whole trace back: how many tick lines it has and how it ended.
fn read_back(bytes: &[u8]) -> (usize, Option<EndStatus>) {
    let mut rd = TraceReader::new(bytes, "mem.jsonl").unwrap();
    let mut n = 0;
    while rd.next_tick().unwrap().is_some() {
        n += 1;
    }
    (n, rd.end().map(|e| e.status))
}

use TraceStatus::{Failure as F, Running as R, Success as S};

#[test]
fn header_lists_the_expanded_tree() {
    let mut r = Rig::restarting(rseq(vec![
        cond("ok"),
        repeat(
            None,
            seq(vec![
                mock("A", "S"),
                wait(0.1),
                subtree("approach", &[], seq(vec![mock("B", "S")])),
            ]),
        ),
    ]));
    let buf = traced(&mut r);
    let recs = records(&buf);
    let Record::Header(h) = &recs[0] else {
        panic!("first line is not the header")
    };
    assert_eq!(h.format, "canopy-trace");
    assert_eq!(h.version, 2);
    assert_eq!(h.main, "main");
    assert_eq!(h.seed, 7);
    assert_eq!(h.rate_hz, 20.0);
    assert_eq!(h.config["world"], "none");
    let paths: Vec<_> = h.nodes.iter().map(|n| n.path.as_str()).collect();
    assert_eq!(
        paths,
        vec![
            "main > reactive_sequence",
            "main > reactive_sequence[0] > ok",
            "main > reactive_sequence[1] > repeat",
            "main > reactive_sequence[1] > repeat > sequence",
            "main > reactive_sequence[1] > repeat > sequence[0] > A",
            "main > reactive_sequence[1] > repeat > sequence[1] > wait",
            "main > reactive_sequence[1] > repeat > sequence[2] > approach",
            "main > reactive_sequence[1] > repeat > sequence[2] > approach > sequence",
            "main > reactive_sequence[1] > repeat > sequence[2] > approach > sequence[0] > B",
        ]
    );
    let parents: Vec<_> = h.nodes.iter().map(|n| n.parent).collect();
    assert_eq!(
        parents,
        vec![
            None,
            Some(0),
            Some(0),
            Some(2),
            Some(3),
            Some(3),
            Some(3),
            Some(6),
            Some(7)
        ]
    );
    assert_eq!(h.nodes[1].kind, "condition");
    assert_eq!(h.nodes[1].leaf_type.as_deref(), Some("cond"));
    assert_eq!(h.nodes[4].kind, "action");
    assert_eq!(h.nodes[4].name.as_deref(), Some("A"));
    assert_eq!(h.nodes[5].kind, "wait");
    assert_eq!(h.nodes[5].leaf_type, None);
    assert_eq!(h.nodes[0].file, "trees/test.yaml");
    assert_eq!((h.nodes[0].line, h.nodes[0].col), (1, 1));
}

#[test]
fn ticks_carry_every_visited_node_with_derived_composite_statuses() {
    let mut r = Rig::ended(rseq(vec![
        cond("ok"),
        seq(vec![mock("A", "S"), mock("B", "R")]),
    ]));
    let buf = traced(&mut r);
    r.env.set_flag("ok", true);
    r.tick_n(2);
    r.env.set_flag("ok", false);
    assert_eq!(
        r.tick(),
        TickOutcome::Finished(canopy_runtime::Status::Failure)
    );
    let t = ticks(&buf);
    assert_eq!(t.len(), 3);
    assert_eq!(t[0].tick, 0);
    assert_eq!(t[0].t, 0.0);
    assert_eq!(t[0].nodes, vec![(0, R), (1, S), (2, R), (3, S), (4, R)]);
    assert_eq!(t[1].tick, 1);
    assert_eq!(t[1].t, 0.05);
    assert_eq!(
        t[1].nodes,
        vec![(0, R), (1, S), (2, R), (4, R)],
        "the memory sequence resumes at B"
    );
    assert_eq!(t[2].nodes, vec![(0, F), (1, F)]);
    assert_eq!(t[2].halted, vec![4]);
    match records(&buf).last() {
        Some(Record::End(e)) => {
            assert_eq!(e.status, EndStatus::Failure);
            assert_eq!(e.tick, 2);
            assert_eq!(e.t, 0.1);
        }
        other => panic!("no end line: {other:?}"),
    }
}

#[test]
fn decorator_and_boundary_statuses() {
    let mut r = Rig::ended(seq(vec![
        inverter(mock("A", "F")),
        force_failure(mock("B", "S")),
    ]));
    let buf = traced(&mut r);
    r.tick();
    assert_eq!(
        ticks(&buf)[0].nodes,
        vec![(0, F), (1, S), (2, F), (3, F), (4, S)]
    );

    let mut r = Rig::ended(fallback(vec![
        timeout(0.05, mock("Slow", "R")),
        retry(2, mock("Flaky", "F,S")),
        if_then_else(vec![cond("c"), mock("T", "S")]),
    ]));
    let buf = traced(&mut r);
    r.tick_n(3);
    let t = ticks(&buf);
    // 0 fallback, 1 timeout, 2 Slow, 3 retry, 4 Flaky, 5 if, 6 c, 7 T
    assert_eq!(t[0].nodes, vec![(0, R), (1, R), (2, R)]);
    assert_eq!(t[1].nodes, vec![(0, R), (1, F), (3, R), (4, F)]);
    assert_eq!(t[1].halted, vec![2], "the timeout halted Slow");
    assert_eq!(t[2].nodes, vec![(0, S), (3, S), (4, S)]);
}

#[test]
fn parallel_and_wait_in_the_trace() {
    let mut r = Rig::ended(parallel(1, 2, vec![wait(0.1), mock("Spin", "R")]));
    let buf = traced(&mut r);
    r.tick_n(3);
    let t = ticks(&buf);
    assert_eq!(t[0].nodes, vec![(0, R), (1, R), (2, R)]);
    // The wait reaches the threshold first: Spin is halted, not ticked.
    assert_eq!(t[2].nodes, vec![(0, S), (1, S)]);
    assert_eq!(t[2].halted, vec![2]);
}

#[test]
fn blackboard_writes_appear_in_the_tick_that_wrote_them() {
    let mut r = Rig::ended(seq(vec![
        writer("W", "goal", 42),
        mock("Gap", "R,S"),
        reader("Rd", PortBinding::Key("goal".into())),
        leaf(
            "speed_writer",
            &[],
            &[("out", PortBinding::Key("speed".into()))],
        ),
    ]));
    let buf = traced(&mut r);
    r.tick_n(2);
    let t = ticks(&buf);
    assert_eq!(t[0].bb.get("goal"), Some(&json!(42)));
    assert_eq!(t[0].bb.len(), 1);
    assert_eq!(t[1].bb.get("speed"), Some(&json!(1.5)));
    assert!(!t[1].bb.contains_key("goal"), "only this tick's writes");
    assert_eq!(r.env.seen, vec![("Rd".to_string(), Some(42))]);
}

#[test]
fn glue_writes_show_in_the_next_tick() {
    let mut r = Rig::ended(seq(vec![
        mock("Gap", "R"),
        reader("Rd", PortBinding::Key("goal".into())),
    ]));
    let buf = traced(&mut r);
    assert!(r.tree.blackboard_mut().set_by_key("goal", 5i64));
    assert!(
        !r.tree.blackboard_mut().set_by_key("goal", 5.0f64),
        "wrong type"
    );
    assert!(
        !r.tree.blackboard_mut().set_by_key("nope", 5i64),
        "unknown key"
    );
    r.tick_n(2);
    let t = ticks(&buf);
    assert_eq!(t[0].bb.get("goal"), Some(&json!(5)));
    assert!(t[1].bb.is_empty());
}

#[test]
fn halt_all_writes_an_end_line_with_the_halts() {
    let mut r = Rig::restarting(parallel(2, 2, vec![mock("A", "R"), mock("B", "R")]));
    let buf = traced(&mut r);
    r.tick();
    r.tree.halt_all(&mut r.env, 0.07).unwrap();
    match records(&buf).last() {
        Some(Record::End(e)) => {
            assert_eq!(e.status, EndStatus::Halted);
            assert_eq!(e.halted, vec![1, 2]);
            assert_eq!(e.t, 0.07);
            assert_eq!(e.tick, 0);
        }
        other => panic!("no end line: {other:?}"),
    }
    // The reader accepts the whole trace.
    assert_eq!(read_back(&buf.contents()), (1, Some(EndStatus::Halted)));
}

#[test]
fn an_error_is_traced_with_its_message() {
    let mut r = Rig::ended(parallel(2, 2, vec![mover("L", "R"), mover("Rt", "R")]));
    let buf = traced(&mut r);
    assert!(r.try_tick().is_err());
    let recs = records(&buf);
    let Some(Record::Tick(t)) = recs.get(1) else {
        panic!("no tick line")
    };
    assert_eq!(t.halted, vec![1]);
    match recs.last() {
        Some(Record::End(e)) => {
            assert_eq!(e.status, EndStatus::Error);
            assert!(e
                .message
                .as_deref()
                .unwrap_or("")
                .contains("main > parallel[1] > Rt"));
        }
        other => panic!("no end line: {other:?}"),
    }
}

fn run_once() -> Vec<u8> {
    let root = rfallback(vec![
        rseq(vec![
            cond("ok"),
            seq(vec![mock("A", "S"), wait(0.2), writer("W", "k", 3)]),
        ]),
        repeat(Some(3), retry(2, mock("B", "F,S,R,S"))),
    ]);
    let set = tree_set(root, OnFinish::Restart);
    let mut tree = Tree::build(&set, &registry()).unwrap();
    let buf = SharedBuffer::new();
    tree.set_trace(Box::new(JsonlWriter::new(buf.clone())), &meta())
        .unwrap();
    let mut env = Env::default();
    let clock = canopy_runtime::ManualClock::new();
    let runner = canopy_runtime::Runner::default().with_max_ticks(60);
    let mut k = 0u32;
    runner
        .run(&mut tree, &mut env, &clock, |env, step| {
            // A scripted, seeded-looking pattern of flag flips.
            k = k.wrapping_mul(1103515245).wrapping_add(12345);
            env.set_flag("ok", !(k >> 16).is_multiple_of(3));
            clock.advance(step.period);
            std::ops::ControlFlow::Continue(())
        })
        .unwrap();
    buf.contents()
}

#[test]
fn same_inputs_give_the_same_trace_bytes() {
    let a = run_once();
    let b = run_once();
    assert!(a.len() > 1000, "a real trace");
    assert_eq!(a, b);
    // ...and it reads back cleanly.
    assert_eq!(read_back(&a), (60, Some(EndStatus::Halted)));
}
