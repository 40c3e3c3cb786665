//! Halt before start: a branch that is left is halted before the newly
//! chosen child is ticked, whatever kind of node leaves it; the trace
//! shows a halt that came before a restart; an `on_halted` error never
//! leaves other leaves running.

mod exec_common;

use canopy_runtime::ir::{NodeDef, OnFinish};
use canopy_runtime::registry::Registry;
use canopy_runtime::trace::analyze::{snapshot, transitions, Moment, NodeState, NodeView, Window};
use canopy_runtime::trace::reader::TraceReader;
use canopy_runtime::trace::writer::{JsonlWriter, SharedBuffer};
use canopy_runtime::trace::TraceStatus;
use canopy_runtime::{Ctx, Leaf, LeafCategory, NodeSpec, Status, TickError, TraceMeta, Tree};
use exec_common::*;

/// Runs `root`, opening `flag` after the first tick, and returns the log
/// of the second tick.
fn switch_log(root: NodeDef, flag: &str, open: bool) -> Vec<String> {
    let mut r = Rig::restarting(root);
    r.env.set_flag(flag, !open);
    r.tick();
    r.env.set_flag(flag, open);
    r.next_tick_log()
}

/// The log of the second tick of `root` (a tree that ends).
fn second_tick_log(root: NodeDef) -> Vec<String> {
    let mut r = Rig::ended(root);
    r.tick();
    r.next_tick_log()
}

/// `parent` over `[reactive over [flag, Old], New]`: when `flag` turns
/// `open` the reactive node ends, and Old is halted before New starts.
fn assert_old_halted_before_new_starts(
    parent: fn(Vec<NodeDef>) -> NodeDef,
    reactive: fn(Vec<NodeDef>) -> NodeDef,
    flag: &str,
    open: bool,
) {
    let old = reactive(vec![cond(flag), mock("Old", "R")]);
    let log = switch_log(parent(vec![old, mock("New", "R")]), flag, open);
    assert!(before(&log, "Old:halted", "New:start"), "{log:?}");
}

fn before(log: &[String], a: &str, b: &str) -> bool {
    let pos = |x: &str| log.iter().position(|l| l == x);
    matches!((pos(a), pos(b)), (Some(i), Some(j)) if i < j)
}

#[test]
fn a_reactive_sequence_that_fails_under_a_fallback_halts_before_the_next_child_starts() {
    // On main the new leaf started first and the old one was halted at the
    // end of the tick ("New:start" before "Old:halted").
    assert_old_halted_before_new_starts(fallback, rseq, "ok", false);
}

#[test]
fn a_reactive_fallback_that_succeeds_under_a_sequence_halts_before_the_next_child_starts() {
    assert_old_halted_before_new_starts(seq, rfallback, "done", true);
}

#[test]
fn a_reactive_fallback_switching_to_a_higher_priority_action_halts_first() {
    let log = switch_log(
        guarded_switch("urgent", rseq, mock("New", "R"), mock("Old", "R")),
        "urgent",
        true,
    );
    assert_eq!(log, ["urgent:start", "Old:halted", "New:start"]);
}

#[test]
fn a_parallel_reaching_its_threshold_halts_before_the_next_child_starts() {
    let log = second_tick_log(seq(vec![
        parallel(1, 2, vec![mock("Quick", "R,S"), mock("Old", "R")]),
        mock("New", "R"),
    ]));
    assert!(before(&log, "Old:halted", "New:start"), "{log:?}");
}

#[test]
fn a_reactive_sequence_child_that_starts_running_drops_the_later_ones_at_once() {
    // First succeeds in tick 0 and runs in tick 1: Later is halted within
    // the reactive sequence's tick, before the parallel ticks Other.
    let log = second_tick_log(parallel(
        2,
        2,
        vec![
            rseq(vec![mock("First", "S,R"), mock("Later", "R")]),
            mock("Other", "R"),
        ],
    ));
    assert!(before(&log, "Later:halted", "Other:running"), "{log:?}");
}

#[test]
fn a_leaf_halted_and_restarted_in_one_tick_is_running_in_the_trace() {
    // Urgent is tried first (Old halted before it starts); it fails at
    // once, so Old starts again and ends the tick Running.
    let mut r = Rig::restarting(guarded_switch(
        "urgent",
        rseq,
        mock("Urgent", "F"),
        mock("Old", "R"),
    ));
    let buf = SharedBuffer::new();
    let meta = TraceMeta {
        config: serde_json::json!({}),
        seed: 1,
        rate_hz: 20.0,
    };
    r.tree
        .set_trace(Box::new(JsonlWriter::new(buf.clone())), &meta)
        .unwrap();
    r.tick();
    r.env.set_flag("urgent", true);
    r.tick();
    assert_eq!(
        r.env.take_log()[2..],
        ["urgent:start", "Old:halted", "Urgent:start", "Old:start"]
    );
    let old = r.id("Old");
    assert_eq!(r.tree.running(), [old]);
    let text = buf.text();
    let line = text.lines().nth(2).unwrap();
    assert!(
        line.contains(&format!("\"halted\":[{old}],\"restarted\":[{old}]")),
        "{line}"
    );

    let mut rd = TraceReader::new(text.as_bytes(), "t.jsonl").unwrap();
    let snap = snapshot(&mut rd, Moment::Tick(1)).unwrap();
    assert_eq!(
        snap.nodes[old as usize],
        NodeView::Visited {
            status: TraceStatus::Running.into()
        },
        "not HALTED: it was restarted after the halt"
    );
    let mut rd = TraceReader::new(text.as_bytes(), "t.jsonl").unwrap();
    let tr: Vec<_> = transitions(&mut rd, old, Window::all(), None)
        .unwrap()
        .iter()
        .map(|t| t.to)
        .collect();
    assert_eq!(
        tr,
        [NodeState::Running, NodeState::Halted, NodeState::Running]
    );
}

/// Runs while ticked; its `on_halted` reports an error.
struct BadHalt;
impl Leaf<Env> for BadHalt {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
        ctx.env.event("Bad", "start");
        Status::Running
    }
    fn on_halted(&mut self, ctx: &mut Ctx<'_, Env>) {
        ctx.env.event("Bad", "halted");
        ctx.fail("cannot stop the motor");
    }
}

fn bad_registry() -> Registry<Env> {
    let mut reg = registry();
    reg.register(
        NodeSpec {
            type_name: "bad_halt",
            category: LeafCategory::Action,
            doc: "fails when halted",
            params: vec![],
            ports: vec![],
        },
        Box::new(|_| Ok(Box::new(BadHalt))),
    );
    reg
}

fn build(root: NodeDef) -> Tree<Env> {
    Tree::build(&tree_set(root, OnFinish::Restart), &bad_registry()).unwrap()
}

#[test]
fn an_on_halted_error_during_a_switch_halts_every_leaf() {
    // Keep runs beside the switch; Bad is left when `go` opens and fails
    // in on_halted. On main Keep (and the new branch) stayed Running.
    let mut tree = build(parallel(
        2,
        2,
        vec![
            guarded_switch("go", seq, mock("New", "R"), leaf("bad_halt", &[], &[])),
            mock("Keep", "R"),
        ],
    ));
    let mut env = Env::default();
    tree.tick(&mut env, 0.0).unwrap();
    env.set_flag("go", true);
    let err = tree.tick(&mut env, 0.05).unwrap_err();
    assert!(matches!(err, TickError::Leaf { .. }), "{err}");
    assert!(
        tree.running().is_empty(),
        "still running: {:?}",
        tree.running()
    );
    assert_eq!(env.counts("Keep").halted, 1);
    assert_eq!(env.counts("New").start, 0, "nothing starts after the error");
}

#[test]
fn halt_all_halts_every_leaf_when_an_on_halted_fails() {
    let mut tree = build(parallel(
        2,
        2,
        vec![
            if_then_else(vec![
                cond("a"),
                leaf("bad_halt", &[], &[]),
                mock("Other", "R"),
            ]),
            mock("Keep", "R"),
        ],
    ));
    let mut env = Env::default();
    env.set_flag("a", true);
    tree.tick(&mut env, 0.0).unwrap();
    assert_eq!(tree.running().len(), 3, "{:?}", tree.running());
    let err = tree.halt_all(&mut env, 0.05).unwrap_err();
    assert!(matches!(err, TickError::Leaf { .. }), "{err}");
    assert!(tree.running().is_empty());
    assert_eq!(env.counts("Keep").halted, 1);
}
