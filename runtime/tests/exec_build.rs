//! Building trees from the IR: blackboard slots and ports, literals,
//! subtree remapping, and build errors instead of panics.

mod exec_common;

use canopy_runtime::ir::{ControlKind, OnFinish, PortBinding, Value};
use canopy_runtime::{BuildError, TickOutcome, Tree};
use exec_common::*;

#[test]
fn ports_read_blackboard_entries_and_literals() {
    let mut r = Rig::ended(seq(vec![
        writer("W", "goal", 42),
        reader("FromKey", PortBinding::Key("goal".into())),
        reader("FromLiteral", PortBinding::Literal(Value::Int(7))),
        reader("Unset", PortBinding::Key("never_written".into())),
    ]));
    r.tick();
    assert_eq!(
        r.env.seen,
        vec![
            ("FromKey".to_string(), Some(42)),
            ("FromLiteral".to_string(), Some(7)),
            ("Unset".to_string(), None),
        ]
    );
    assert_eq!(r.tree.blackboard().get_by_key::<i64>("goal"), Some(&42));
    assert_eq!(
        r.tree.blackboard().keys(),
        ["goal".to_string(), "never_written".to_string()]
    );
}

#[test]
fn subtree_remapping_reaches_the_leaves() {
    // The loader applies remapping to leaf bindings: inside the subtree
    // `{target}` became the parent's `{goal}`.
    let mut r = Rig::ended(seq(vec![
        writer("W", "goal", 9),
        subtree(
            "use_target",
            &[("target", "goal")],
            seq(vec![reader("Inner", PortBinding::Key("goal".into()))]),
        ),
    ]));
    assert_eq!(
        r.tick(),
        TickOutcome::Finished(canopy_runtime::Status::Success)
    );
    assert_eq!(r.env.seen, vec![("Inner".to_string(), Some(9))]);
    assert!(r
        .tree
        .node_by_path("main > sequence[1] > use_target > sequence[0] > Inner")
        .is_some());
}

#[test]
fn a_literal_that_does_not_convert_is_a_build_error() {
    let set = tree_set(
        reader("Bad", PortBinding::Literal(Value::Str("seven".into()))),
        OnFinish::End,
    );
    let err = Tree::build(&set, &registry()).err().expect("must fail");
    assert!(
        matches!(&err, BuildError::Port { path, port, .. } if path == "main > Bad" && port == "in"),
        "{err}"
    );
}

#[test]
fn blackboard_type_conflict_is_a_build_error() {
    let set = tree_set(
        seq(vec![
            writer("W", "x", 1),
            leaf(
                "speed_writer",
                &[],
                &[("out", PortBinding::Key("x".into()))],
            ),
        ]),
        OnFinish::End,
    );
    let err = Tree::build(&set, &registry()).err().expect("must fail");
    match err {
        BuildError::BlackboardConflict {
            key,
            first_path,
            second_path,
            first_type,
            second_type,
        } => {
            assert_eq!(key, "x");
            assert_eq!(first_path, "main > sequence[0] > W");
            assert_eq!(second_path, "main > sequence[1] > speed_writer");
            assert_eq!((first_type.as_str(), second_type.as_str()), ("i64", "f64"));
        }
        other => panic!("wrong error: {other}"),
    }
}

#[test]
fn malformed_ir_is_an_error_not_a_panic() {
    let reg = registry();
    let cases = vec![
        (seq(vec![]), "at least one child"),
        (rfallback(vec![]), "at least one child"),
        (control(ControlKind::Inverter, vec![]), "exactly one child"),
        (
            control(ControlKind::IfThenElse, vec![cond("a")]),
            "two or three children",
        ),
        (parallel(3, 1, vec![mock("A", "S")]), "success_threshold"),
        (timeout(f64::NAN, mock("A", "S")), "seconds"),
        (retry(0, mock("A", "S")), "attempts"),
        (repeat(Some(0), mock("A", "S")), "count"),
        (
            leaf("no_such_leaf", &[], &[]),
            "unknown leaf type `no_such_leaf`",
        ),
        (
            leaf(
                "mock",
                &[
                    ("name", Value::Str("A".into())),
                    ("script", Value::Str("X".into())),
                    ("claim", Value::Bool(false)),
                ],
                &[],
            ),
            "`X` is not S, F or R",
        ),
        (
            leaf(
                "writer",
                &[("value", Value::Int(1))],
                &[("out", PortBinding::Literal(Value::Int(1)))],
            ),
            "must be bound to a blackboard key",
        ),
        (
            leaf("writer", &[("value", Value::Int(1))], &[]),
            "required port",
        ),
        (
            leaf(
                "reader",
                &[],
                &[
                    ("in", PortBinding::Key("a".into())),
                    ("extra", PortBinding::Key("b".into())),
                ],
            ),
            "not declared",
        ),
    ];
    for (root, want) in cases {
        let err = Tree::build(&tree_set(root, OnFinish::End), &reg)
            .err()
            .expect("must fail");
        let msg = err.to_string();
        assert!(msg.contains(want), "`{msg}` should mention `{want}`");
        assert!(msg.starts_with("main >") || msg.contains("main >"), "{msg}");
    }
    let mut set = tree_set(mock("A", "S"), OnFinish::End);
    set.main = "other".into();
    assert!(Tree::build(&set, &reg).is_err());
}

#[test]
fn non_finite_or_backward_time_does_not_break_the_clock() {
    let mut r = Rig::ended(seq(vec![wait(0.1), mock("A", "S")]));
    let env = &mut r.env;
    assert_eq!(r.tree.tick(env, 1.0).unwrap(), TickOutcome::Running);
    assert_eq!(r.tree.tick(env, f64::NAN).unwrap(), TickOutcome::Running);
    assert_eq!(r.tree.tick(env, 0.5).unwrap(), TickOutcome::Running);
    assert_eq!(
        r.tree.tick(env, 1.1).unwrap(),
        TickOutcome::Finished(canopy_runtime::Status::Success)
    );
}

#[test]
fn runner_ticks_at_its_rate_until_the_tree_finishes() {
    let set = tree_set(seq(vec![wait(1.0), mock("A", "S")]), OnFinish::End);
    let mut tree = Tree::build(&set, &registry()).unwrap();
    let mut env = Env::default();
    let clock = canopy_runtime::ManualClock::new();
    let runner = canopy_runtime::Runner::new(10.0).unwrap();
    let mut steps = vec![];
    let report = runner
        .run(&mut tree, &mut env, &clock, |_, step| {
            steps.push(step.now);
            clock.advance(step.period);
            std::ops::ControlFlow::Continue(())
        })
        .unwrap();
    assert_eq!(
        report.end,
        canopy_runtime::RunEnd::Finished(canopy_runtime::Status::Success)
    );
    assert_eq!(report.ticks, 11);
    assert_eq!(report.t_last, 1.0);
    assert_eq!(steps.len(), 10);
    assert_eq!(steps[3], 0.3);
    assert!(canopy_runtime::Runner::new(0.0).is_none());
    assert!(canopy_runtime::Runner::new(f64::INFINITY).is_none());

    // Stopping from the step function halts what runs.
    let set = tree_set(mock("A", "R"), OnFinish::End);
    let mut tree = Tree::build(&set, &registry()).unwrap();
    let mut env = Env::default();
    let report = canopy_runtime::Runner::default()
        .run(&mut tree, &mut env, &clock, |_, step| {
            clock.advance(step.period);
            if step.ticks == 3 {
                std::ops::ControlFlow::Break(())
            } else {
                std::ops::ControlFlow::Continue(())
            }
        })
        .unwrap();
    assert_eq!(report.end, canopy_runtime::RunEnd::Stopped);
    assert_eq!(report.ticks, 3);
    assert_eq!(env.counts("A").halted, 1);
}

#[test]
fn node_paths_follow_the_loader_rules() {
    let root = rseq(vec![
        cond("ok"),
        repeat(
            None,
            seq(vec![
                named(mock("A", "S"), "first"),
                timeout(1.0, parallel(1, 1, vec![mock("B", "R"), wait(0.5)])),
                if_then_else(vec![cond("c"), inverter(mock("T", "S")), mock("E", "S")]),
                subtree("sub", &[], fallback(vec![mock("C", "S")])),
            ]),
        ),
    ]);
    let set = tree_set(root.clone(), OnFinish::End);
    let tree = Tree::build(&set, &registry()).unwrap();
    let mut want = vec![];
    canopy_runtime::loader::path::walk("main", &root, &mut |_, p| want.push(p.to_string()));
    let got: Vec<String> = tree.nodes().iter().map(|n| n.path.clone()).collect();
    assert_eq!(got, want);
    assert!(got.contains(
        &"main > reactive_sequence[1] > repeat > sequence[1] > timeout > parallel[0] > B"
            .to_string()
    ));
    // Ids are preorder; `end` bounds each subtree.
    for n in tree.nodes() {
        assert!(n.end > n.id);
        if let Some(p) = n.parent {
            let parent = &tree.nodes()[p as usize];
            assert!(p < n.id && n.end <= parent.end);
        }
    }
}
