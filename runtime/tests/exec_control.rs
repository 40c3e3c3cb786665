//! Control-flow semantics, asserted on call counts of instrumented leaves
//! (the way BehaviorTree.CPP's tests do).

mod exec_common;

use canopy_runtime::ir::OnFinish;
use canopy_runtime::{Status, TickOutcome};
use exec_common::*;

use Status::{Failure, Success};
use TickOutcome::{Finished, Restarting};

fn c(start: u32, running: u32, halted: u32) -> Counts {
    Counts {
        start,
        running,
        halted,
    }
}

#[test]
fn memory_sequence_resumes_the_running_child() {
    let mut r = Rig::ended(seq(vec![
        mock("A", "S"),
        mock("B", "R,R,S"),
        mock("C", "S"),
    ]));
    assert_eq!(r.tick(), TickOutcome::Running);
    assert_eq!(r.tick(), TickOutcome::Running);
    assert_eq!(r.tick(), Finished(Success));
    r.assert_counts("A", c(1, 0, 0), "A is not ticked again");
    r.assert_counts("B", c(1, 2, 0), "");
    r.assert_counts("C", c(1, 0, 0), "");
    // An ended mission ticks nothing more.
    assert_eq!(r.tick(), Finished(Success));
    r.assert_counts("A", c(1, 0, 0), "");
}

#[test]
fn reactive_sequence_rechecks_earlier_children_every_tick() {
    let mut r = Rig::ended(rseq(vec![mock("A", "S"), mock("B", "R,R,S")]));
    r.tick_n(2);
    assert_eq!(r.tick(), Finished(Success));
    r.assert_counts("A", c(3, 0, 0), "A runs anew each tick");
    r.assert_counts("B", c(1, 2, 0), "B keeps running, not restarted");
}

#[test]
fn reactive_sequence_halts_the_running_child_when_a_condition_fails() {
    let mut r = Rig::ended(rseq(vec![cond("ok"), mock("B", "R")]));
    r.env.set_flag("ok", true);
    r.tick_n(2);
    r.env.set_flag("ok", false);
    assert_eq!(r.tick(), Finished(Failure));
    r.assert_counts("B", c(1, 1, 1), "B halted in the tick ok failed");
}

#[test]
fn memory_fallback_does_not_retry_failed_children() {
    let mut r = Rig::ended(fallback(vec![mock("A", "F"), mock("B", "R,R,S")]));
    for outcome in [
        TickOutcome::Running,
        TickOutcome::Running,
        Finished(Success),
    ] {
        assert_eq!(r.tick(), outcome);
        r.assert_counts("A", c(1, 0, 0), "failed once, never ticked again");
    }
    r.assert_counts("B", c(1, 2, 0), "");
}

#[test]
fn reactive_fallback_switches_to_a_higher_priority_branch() {
    // The first branch is a composite: its state must survive the
    // reactive parent's re-walk (bonsai would reset it every tick).
    let mut r = Rig::ended(guarded_switch(
        "urgent",
        seq,
        mock("Act", "R,R,R,S"),
        mock("Idle", "R"),
    ));
    r.tick();
    r.assert_counts("Idle", c(1, 0, 0), "");
    r.env.set_flag("urgent", true);
    r.tick();
    r.assert_counts("Idle", c(1, 0, 1), "Idle halted on the switch");
    r.assert_counts("Act", c(1, 0, 0), "");
    r.tick_n(2);
    r.assert_counts(
        "Act",
        c(1, 2, 0),
        "the wrapped sequence kept its progress across ticks",
    );
    assert_eq!(r.tick(), Finished(Success));
    r.assert_counts("Act", c(1, 3, 0), "");
}

#[test]
fn composite_under_reactive_parent_restarts_after_being_halted() {
    let mut r = Rig::ended(rseq(vec![
        cond("go"),
        seq(vec![mock("A", "S"), mock("B", "R")]),
    ]));
    r.env.set_flag("go", true);
    r.tick_n(2);
    r.assert_counts("A", c(1, 0, 0), "");
    r.assert_counts("B", c(1, 1, 0), "");
    r.env.set_flag("go", false);
    assert_eq!(r.tick(), Finished(Failure));
    r.assert_counts("B", c(1, 1, 1), "");
}

#[test]
fn if_then_else_picks_a_branch_once() {
    for (flag, then_starts, else_starts) in [(true, 1, 0), (false, 0, 1)] {
        let mut r = Rig::ended(if_then_else(vec![
            cond("c"),
            mock("Then", "R,S"),
            mock("Else", "R,S"),
        ]));
        r.env.set_flag("c", flag);
        assert_eq!(r.tick(), TickOutcome::Running);
        r.env.set_flag("c", !flag);
        assert_eq!(r.tick(), Finished(Success));
        assert_eq!(
            r.env.counts("c").start,
            1,
            "the condition is not re-checked"
        );
        assert_eq!(r.env.counts("Then").start, then_starts);
        assert_eq!(r.env.counts("Else").start, else_starts);
    }
    // Without an else branch a false condition fails.
    let mut r = Rig::ended(if_then_else(vec![cond("c"), mock("Then", "S")]));
    assert_eq!(r.tick(), Finished(Failure));
    assert_eq!(r.env.counts("Then").start, 0);
}

#[test]
fn decorators_map_statuses() {
    for (node, want) in [
        (inverter(mock("A", "S")), Failure),
        (inverter(mock("A", "F")), Success),
        (force_success(mock("A", "F")), Success),
        (force_failure(mock("A", "S")), Failure),
    ] {
        let mut r = Rig::ended(node);
        assert_eq!(r.tick(), Finished(want));
    }
    let mut r = Rig::ended(inverter(mock("A", "R,F")));
    assert_eq!(r.tick(), TickOutcome::Running);
    assert_eq!(r.tick(), Finished(Success));
}

#[test]
fn retry_runs_a_failing_child_again_on_the_next_tick() {
    let mut r = Rig::ended(retry(3, mock("A", "F,F,S")));
    assert_eq!(r.tick(), TickOutcome::Running);
    assert_eq!(r.tick(), TickOutcome::Running);
    assert_eq!(r.tick(), Finished(Success));
    r.assert_counts("A", c(3, 0, 0), "");

    let mut r = Rig::ended(retry(2, mock("A", "F")));
    assert_eq!(r.tick(), TickOutcome::Running);
    assert_eq!(r.tick(), Finished(Failure));
    assert_eq!(r.env.counts("A").start, 2, "gives up after 2 attempts");
}

#[test]
fn retry_restarts_a_composite_child_from_its_first_child() {
    let mut r = Rig::ended(retry(2, seq(vec![mock("A", "S"), mock("B", "F,S")])));
    assert_eq!(r.tick(), TickOutcome::Running);
    assert_eq!(r.tick(), Finished(Success));
    assert_eq!(r.env.counts("A").start, 2);
    assert_eq!(r.env.counts("B").start, 2);
}

#[test]
fn repeat_counts_successes_and_stops_on_failure() {
    let mut r = Rig::ended(repeat(Some(3), mock("A", "S")));
    assert_eq!(r.tick(), TickOutcome::Running);
    assert_eq!(r.tick(), TickOutcome::Running);
    assert_eq!(r.tick(), Finished(Success));
    assert_eq!(r.env.counts("A").start, 3);

    let mut r = Rig::ended(repeat(None, mock("A", "S,R,S,F")));
    let mut outcomes = vec![];
    for _ in 0..4 {
        outcomes.push(r.tick());
    }
    assert_eq!(
        outcomes,
        vec![
            TickOutcome::Running,
            TickOutcome::Running,
            TickOutcome::Running,
            Finished(Failure)
        ]
    );
    r.assert_counts("A", c(3, 1, 0), "");
}

#[test]
fn repeat_forever_over_an_instant_child_does_one_iteration_per_tick() {
    let mut r = Rig::ended(repeat(None, seq(vec![mock("A", "S"), mock("B", "S")])));
    r.assert_running(50);
    assert_eq!(r.env.counts("A").start, 50);
    assert_eq!(r.env.counts("B").start, 50);
}

#[test]
fn wait_runs_on_the_injected_clock() {
    let mut r = Rig::ended(seq(vec![wait(0.5), mock("A", "S")]));
    // 20 Hz: ticks 0..9 at t = 0.0 .. 0.45 are waiting; t = 0.5 goes on.
    r.assert_running(10);
    assert_eq!(r.env.counts("A").start, 0);
    assert_eq!(r.tick(), Finished(Success));
    assert_eq!(r.env.counts("A").start, 1);
}

#[test]
fn wait_does_not_depend_on_the_tick_rate() {
    let mut tree = canopy_runtime::Tree::build(
        &tree_set(seq(vec![wait(1.0), mock("A", "S")]), OnFinish::End),
        &registry(),
    )
    .unwrap();
    let mut env = Env::default();
    let mut ticks = 0;
    let mut t = 0.0;
    while tree.tick(&mut env, t).unwrap() == TickOutcome::Running {
        ticks += 1;
        t += 0.3;
    }
    // t = 0.0, 0.3, 0.6, 0.9 wait; 1.2 >= 1.0 goes on.
    assert_eq!(ticks, 4);
    assert_eq!(env.counts("A").start, 1);
}

#[test]
fn timeout_halts_its_child_in_the_tick_it_fires() {
    let mut r = Rig::ended(fallback(vec![
        timeout(0.5, mock("Slow", "R")),
        mock("Recover", "S"),
    ]));
    r.assert_running(10);
    r.assert_counts("Slow", c(1, 9, 0), "");
    r.env.take_log();
    // t = 0.5: the timeout fires; Slow is halted (not ticked once more)
    // before the fallback's next child starts.
    assert_eq!(r.tick(), Finished(Success));
    r.assert_log(&["Slow:halted", "Recover:start"]);
}

#[test]
fn timeout_passes_a_child_that_finishes_in_time() {
    let mut r = Rig::ended(timeout(1.0, mock("A", "R,R,S")));
    r.tick_n(2);
    assert_eq!(r.tick(), Finished(Success));
    r.assert_counts("A", c(1, 2, 0), "");
}

#[test]
fn timeout_restarts_its_clock_when_it_starts_again() {
    let mut r = Rig::ended(repeat(Some(2), timeout(0.3, mock("A", "R,R,S"))));
    // Each attempt needs 0.1 s of its 0.3 s; the second attempt starts at
    // t = 0.15, so a timer kept from the first would fire at 0.3.
    let mut n = 0;
    while r.tick() == TickOutcome::Running {
        n += 1;
        assert!(n < 20);
    }
    assert_eq!(r.tree.tick(&mut r.env, 10.0).unwrap(), Finished(Success));
    assert_eq!(r.env.counts("A").start, 2);
    assert_eq!(r.env.counts("A").halted, 0);
}

#[test]
fn parallel_succeeds_at_its_threshold_and_halts_the_rest() {
    let mut r = Rig::ended(parallel(
        2,
        3,
        vec![mock("A", "R,S"), mock("B", "R,R,S"), mock("C", "R")],
    ));
    assert_eq!(r.tick(), TickOutcome::Running);
    assert_eq!(r.tick(), TickOutcome::Running);
    r.env.take_log();
    assert_eq!(r.tick(), Finished(Success));
    r.assert_log(&["B:running", "C:halted"]);
    r.assert_counts("A", c(1, 1, 0), "a finished child is not re-ticked");
    r.assert_counts("C", c(1, 1, 1), "");
}

#[test]
fn parallel_fails_at_its_failure_threshold() {
    let mut r = Rig::ended(parallel(
        3,
        1,
        vec![mock("A", "R"), mock("B", "R,F"), mock("C", "R")],
    ));
    r.tick();
    r.env.take_log();
    assert_eq!(r.tick(), Finished(Failure));
    // C is not ticked once the threshold is reached; A and C are halted.
    r.assert_log(&["A:running", "B:running", "A:halted", "C:halted"]);
}

#[test]
fn parallel_fails_when_success_becomes_unreachable() {
    let mut r = Rig::ended(parallel(
        2,
        2,
        vec![mock("A", "F"), mock("B", "R"), mock("C", "R,F")],
    ));
    assert_eq!(r.tick(), TickOutcome::Running);
    assert_eq!(r.tick(), Finished(Failure), "failure threshold 2 reached");
    let mut r = Rig::ended(parallel(
        3,
        3,
        vec![mock("A", "F"), mock("B", "R,S"), mock("C", "R")],
    ));
    assert_eq!(
        r.tick(),
        Finished(Failure),
        "one failure makes 3 successes of 3 impossible"
    );
    assert_eq!(r.env.counts("B").halted, 1);
    assert_eq!(r.env.counts("C").halted, 1);
}

#[test]
fn restart_tree_restarts_its_root_and_end_tree_ends() {
    let mut r = Rig::restarting(seq(vec![mock("A", "S"), mock("B", "R,S,R")]));
    assert_eq!(r.tick(), TickOutcome::Running);
    assert_eq!(r.tick(), Restarting(Success));
    assert_eq!(r.tick(), TickOutcome::Running);
    assert_eq!(r.env.counts("A").start, 2);
    assert!(!r.tree.is_finished());

    let mut r = Rig::ended(seq(vec![mock("A", "S"), mock("B", "R,S")]));
    r.tick();
    assert_eq!(r.tick(), Finished(Success));
    assert!(r.tree.is_finished());
    assert_eq!(r.tick(), Finished(Success));
    assert_eq!(r.env.counts("A").start, 1);
}

#[test]
fn root_finishing_halts_what_still_runs() {
    // The second branch keeps running until the first succeeds.
    let mut r = Rig::restarting(rfallback(vec![cond("done"), mock("Work", "R")]));
    r.tick_n(2);
    r.env.set_flag("done", true);
    assert_eq!(r.tick(), Restarting(Success));
    r.assert_counts("Work", c(1, 1, 1), "");
    r.env.set_flag("done", false);
    r.tick();
    r.assert_counts("Work", c(2, 1, 1), "on_start again after a halt");
}

#[test]
fn halt_all_halts_and_resets() {
    let mut r = Rig::ended(seq(vec![
        mock("A", "S"),
        parallel(2, 1, vec![mock("B", "R"), mock("C", "R")]),
    ]));
    r.tick_n(2);
    r.env.take_log();
    r.tree.halt_all(&mut r.env, 1.0).unwrap();
    r.assert_log(&["B:halted", "C:halted"]);
    assert!(r.tree.running().is_empty());
    // A later tick starts from the root again.
    r.tick();
    assert_eq!(r.env.counts("A").start, 2);
    r.assert_counts("B", c(2, 1, 1), "");
}

#[test]
fn halted_leaf_starts_again_when_ticked_again() {
    let mut r = Rig::restarting(rseq(vec![cond("go"), mock("A", "R")]));
    // Open for two ticks, closed for one (A halted), open for two again.
    for (go, ticks) in [(true, 2), (false, 1), (true, 2)] {
        r.env.set_flag("go", go);
        r.tick_n(ticks);
    }
    r.assert_counts("A", c(2, 2, 1), "");
}
