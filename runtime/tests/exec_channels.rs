//! One writer to the base: exclusive channels, preemption order, violations.

mod exec_common;

use canopy_runtime::ir::OnFinish;
use canopy_runtime::{TickError, TickOutcome};
use exec_common::*;

#[test]
fn reactive_switch_halts_the_old_commander_before_the_new_one_commands() {
    let mut r = Rig::restarting(guarded_switch(
        "obstacle",
        rseq,
        mover("Avoid", "R"),
        mover("Cruise", "R"),
    ));
    r.tick_n(2);
    r.assert_log(&[
        "obstacle:start",
        "Cruise:start",
        "Cruise:cmd",
        "obstacle:start",
        "Cruise:running",
        "Cruise:cmd",
    ]);
    r.env.set_flag("obstacle", true);
    r.tick();
    // Cruise is halted before Avoid starts (halt before start): its stop
    // reaches the base before Avoid's first command.
    r.assert_log(&[
        "obstacle:start",
        "Cruise:halted",
        "Avoid:start",
        "Avoid:cmd",
    ]);
    r.env.set_flag("obstacle", false);
    r.tick();
    // The avoid branch failed as a whole: what ran below it is halted
    // at once, before the fallback moves on.
    r.assert_log(&[
        "obstacle:start",
        "Avoid:halted",
        "Cruise:start",
        "Cruise:cmd",
    ]);
}

#[test]
fn a_leaf_that_does_not_claim_is_halted_before_the_new_branch_starts() {
    let mut r = Rig::restarting(guarded_switch(
        "obstacle",
        seq,
        mock("Avoid", "R"),
        mock("Cruise", "R"),
    ));
    r.tick();
    r.env.set_flag("obstacle", true);
    r.env.take_log();
    r.tick();
    r.assert_log(&["obstacle:start", "Cruise:halted", "Avoid:start"]);
}

#[test]
fn two_commanders_in_one_tick_is_an_error_naming_both() {
    let mut r = Rig::ended(parallel(
        2,
        1,
        vec![mover("Left", "R"), mover("Right", "R")],
    ));
    let err = r.assert_base_violation("main > parallel[0] > Left", "main > parallel[1] > Right");
    assert!(err.to_string().contains("main > parallel[0] > Left"));
    // Everything is stopped, and the tree stays failed.
    assert_eq!(r.env.counts("Left").halted, 1);
    assert!(r.tree.running().is_empty());
    assert_eq!(r.try_tick().unwrap_err(), err);
    assert_eq!(r.env.counts("Left").start, 1);
}

#[test]
fn a_commander_that_finishes_hands_the_base_over_within_the_tick() {
    // Stop commands the base and succeeds; Go takes over in the same tick.
    let mut r = Rig::ended(seq(vec![mover("Stop", "R,S"), mover("Go", "R")]));
    r.tick();
    assert_eq!(r.tick(), TickOutcome::Running);
    assert_eq!(
        r.env.take_log()[2..],
        ["Stop:running", "Stop:cmd", "Go:start", "Go:cmd"]
    );
    assert_eq!(r.env.counts("Stop").halted, 0);
}

#[test]
fn a_commander_that_finished_in_an_earlier_tick_releases_the_base() {
    let mut r = Rig::ended(seq(vec![
        mover("First", "R,S"),
        mock("Gap", "R,S"),
        mover("Second", "R"),
    ]));
    r.assert_running(4);
    assert_eq!(r.env.counts("First").halted, 0);
    assert_eq!(r.env.counts("Second").start, 1);
}

#[test]
fn a_claim_against_a_concurrent_parallel_branch_is_a_violation_not_a_preemption() {
    // Right holds the base; in tick 1 Left (first child) starts commanding.
    // Right is a concurrent branch that the parallel ticks later in the
    // same tick: halting it would only restart it (halted and restarted
    // every tick), so the claim is refused, naming both.
    let mut r = Rig::ended(parallel(
        2,
        2,
        vec![
            seq(vec![mock("Delay", "R,S"), mover("Left", "R")]),
            mover("Right", "R"),
        ],
    ));
    r.tick();
    r.env.take_log();
    r.assert_base_violation(
        "main > parallel[1] > Right",
        "main > parallel[0] > sequence[1] > Left",
    );
    r.assert_log(&["Delay:running", "Left:start", "Right:halted"]);
    assert_eq!(r.env.counts("Right").start, 1, "never restarted");
}

#[test]
fn a_finished_writer_under_a_parallel_does_not_release_the_base_to_its_sibling() {
    // The issue-9 bypass: a "safety stop" that commands zero and finishes
    // within the tick, beside a driver. Either child order is an error in
    // the first tick, naming both leaves.
    let stopper = || repeat(None, seq(vec![cond("gate"), mover("Stop", "S")]));
    let orders = [
        (vec![stopper(), mover("Drive", "R")], "Stop", "Drive"),
        (vec![mover("Drive", "R"), stopper()], "Drive", "Stop"),
    ];
    for (kids, first, second) in orders {
        let mut r = Rig::ended(parallel(2, 1, kids));
        r.env.set_flag("gate", true);
        let err = r.try_tick().unwrap_err();
        let TickError::ExclusiveViolation {
            first: f,
            second: s,
            ..
        } = &err
        else {
            panic!("not a violation: {err}");
        };
        assert!(f.ends_with(first), "{err}");
        assert!(s.ends_with(second), "{err}");
        assert!(r.tree.running().is_empty());
    }
}

#[test]
fn a_leaf_starting_after_a_concurrent_writer_finished_in_the_tick_is_a_violation() {
    // Pulse commands and finishes every tick; Late starts commanding in
    // tick 1, after Pulse finished in that tick, but in a concurrent
    // branch: not a hand-over in sequence order.
    let mut r = Rig::ended(parallel(
        2,
        1,
        vec![
            repeat(None, mover("Pulse", "S")),
            seq(vec![mock("Wait", "R,S"), mover("Late", "R")]),
        ],
    ));
    assert!(r.try_tick().is_ok());
    r.assert_base_violation(
        "main > parallel[0] > repeat > Pulse",
        "main > parallel[1] > sequence[1] > Late",
    );
}

#[test]
fn parallel_branches_hand_over_across_ticks() {
    // First finishes in tick 1; Second starts commanding in tick 3.
    let mut r = Rig::ended(parallel(
        2,
        1,
        vec![
            mover("First", "R,S"),
            seq(vec![mock("Gap", "R,R,R,S"), mover("Second", "R,R,S")]),
        ],
    ));
    r.tick_n(5);
    assert_eq!(r.env.counts("Second").start, 1);
    assert_eq!(r.env.counts("First").halted, 0);
}

#[test]
fn leaf_errors_stop_the_tick() {
    use canopy_runtime::registry::Registry;
    use canopy_runtime::{Ctx, Leaf, LeafCategory, NodeSpec, Status};
    struct Broken;
    impl Leaf<Env> for Broken {
        fn on_start(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
            ctx.fail("the gripper driver is gone");
            Status::Failure
        }
    }
    let mut reg: Registry<Env> = registry();
    reg.register(
        NodeSpec {
            type_name: "broken",
            category: LeafCategory::Action,
            doc: "fails hard",
            params: vec![],
            ports: vec![],
        },
        Box::new(|_| Ok(Box::new(Broken))),
    );
    let set = tree_set(
        parallel(
            2,
            2,
            vec![mock("A", "R"), leaf("broken", &[], &[]), mock("B", "R")],
        ),
        OnFinish::End,
    );
    let mut tree = canopy_runtime::Tree::build(&set, &reg).unwrap();
    let mut env = Env::default();
    let err = tree.tick(&mut env, 0.0).unwrap_err();
    assert_eq!(
        err,
        TickError::Leaf {
            path: "main > parallel[1] > broken".into(),
            message: "the gripper driver is gone".into(),
        }
    );
    assert_eq!(
        env.counts("B").start,
        0,
        "no leaf is ticked after the error"
    );
    assert_eq!(env.counts("A").halted, 1);
}
