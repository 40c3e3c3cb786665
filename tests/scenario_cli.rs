//! `canopy test TREE --scenario FILE` end to end over the real leaf
//! library and the simulator: exit codes, the PASS/FAIL report, the trace.

use std::path::PathBuf;
use std::process::{Command, Output};

fn fixture(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/scenarios")
        .join(name)
        .display()
        .to_string()
}

fn canopy(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_canopy"))
        .args(args)
        .output()
        .expect("run canopy")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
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
