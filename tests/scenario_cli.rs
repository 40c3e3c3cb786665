//! `canopy test TREE --scenario FILE` end to end over the real leaf
//! library and the simulator: exit codes, the PASS/FAIL report, the trace.

mod common;
use common::{canopy, text};
use std::path::PathBuf;

fn fixture(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/scenarios")
        .join(name)
        .display()
        .to_string()
}

#[test]
fn passing_scenario_exits_0_and_writes_a_readable_trace() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("t.jsonl");
    let trace = trace.to_str().unwrap();
    let o = canopy(&[
        "test",
        &fixture("shop.yaml"),
        "--scenario",
        &fixture("shop-pass.yaml"),
        "--trace",
        trace,
    ]);
    let out = text(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}{}", text(&o.stderr));
    assert!(out.contains("6 ticks, t = 0.250 s, root success"), "{out}");
    assert!(
        out.contains("PASS reached main > sequence[1] > fallback[1] > backup  (ticked 3 times)"),
        "{out}"
    );
    assert!(out.contains("PASSED: 4 expectation(s)"), "{out}");
    assert!(out.contains(&format!("trace: {trace}")), "{out}");
    // The trace reads back: backup ran 3 ticks, 2 of them Running.
    let s = canopy(&["trace", "stats", trace, "--json"]);
    assert_eq!(s.status.code(), Some(0), "{}", text(&s.stderr));
    let v: serde_json::Value = serde_json::from_slice(&s.stdout).unwrap();
    assert_eq!(v["ticks"], 6);
    assert_eq!(v["end"], "success");
    let backup = v["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|n| n["path"] == "main > sequence[1] > fallback[1] > backup")
        .unwrap();
    assert_eq!(backup["running"], 2);
    assert_eq!(backup["success"], 1);
}

#[test]
fn failing_expectation_exits_1_and_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("t.jsonl");
    let o = canopy(&[
        "test",
        &fixture("shop.yaml"),
        "--scenario",
        &fixture("shop-fail.yaml"),
        "--trace",
        trace.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["passed"], false);
    let failed: Vec<&str> = v["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["passed"] == false)
        .map(|c| c["what"].as_str().unwrap())
        .collect();
    assert_eq!(
        failed,
        vec!["reached main > sequence[1] > fallback[1] > backup"]
    );
}

#[test]
fn bad_scenario_exits_2_with_locations() {
    let o = canopy(&[
        "test",
        &fixture("shop.yaml"),
        "--scenario",
        &fixture("mini-bad.yaml"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(err.contains("mini-bad.yaml:2:1"), "{err}");
    assert!(err.contains("did you mean `substitute`?"), "{err}");
    let o = canopy(&[
        "test",
        &fixture("shop.yaml"),
        "--scenario",
        &fixture("mini-bad-paths.yaml"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(err.contains("mini-bad-paths.yaml:3:12"), "{err}");
    assert!(
        err.contains("no leaf of tree `main` has the path `sequence[0] > akt`"),
        "{err}"
    );
    let o = canopy(&[
        "test",
        &fixture("no-such-tree.yaml"),
        "--scenario",
        &fixture("shop-pass.yaml"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("no-such-tree.yaml"));
}

fn shipped(rel: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join(rel)
        .display()
        .to_string()
}

/// The scenarios of the shipped trees pass: an edit of the trees that
/// breaks the controller's behaviour shows up here.
#[test]
fn shipped_tree_scenarios_pass() {
    for (tree, scn) in [
        ("trees/main_controller.yaml", "main-controller-pickup.yaml"),
        ("trees/main_controller.yaml", "main-controller-gate.yaml"),
        ("trees/shopping_mission.yaml", "shopping-mission.yaml"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let trace = dir.path().join("t.jsonl");
        let o = canopy(&[
            "test",
            &shipped(tree),
            "--scenario",
            &fixture(scn),
            "--trace",
            trace.to_str().unwrap(),
        ]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{scn}:\n{}{}",
            text(&o.stdout),
            text(&o.stderr)
        );
    }
}

#[test]
fn gate_closing_halts_the_wall_avoider_as_the_trace_shows() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("gate.jsonl");
    let trace = trace.to_str().unwrap();
    let o = canopy(&[
        "test",
        &shipped("trees/main_controller.yaml"),
        "--scenario",
        &fixture("main-controller-gate.yaml"),
        "--trace",
        trace,
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stdout));
    let t = canopy(&[
        "trace",
        "transitions",
        trace,
        "--node",
        "explore[1] > wall_avoid",
        "--json",
    ]);
    assert_eq!(t.status.code(), Some(0), "{}", text(&t.stderr));
    let v: serde_json::Value = serde_json::from_slice(&t.stdout).unwrap();
    let tr: Vec<(u64, &str)> = v["transitions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| (x["tick"].as_u64().unwrap(), x["to"].as_str().unwrap()))
        .collect();
    // Ticks 0..=4 Running, the gate closes at tick 5.
    assert_eq!(tr, vec![(0, "running"), (5, "halted")]);
}
