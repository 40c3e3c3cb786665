//! One status vocabulary across every `--json` output (docs/json-output.md):
//! each document that reports an outcome has a top-level `status` that
//! agrees with the exit code, and every status-valued field anywhere (node
//! states, a tree's end, transitions) is one of the same words.

mod common;
use common::canopy;
use serde_json::Value;
use std::path::Path;
use std::process::Output;

fn json_of(o: &Output) -> Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!(
            "not JSON ({e}):\n{}\n{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )
    })
}

/// The documented words, read from the doc itself so doc and code agree.
fn words() -> Vec<String> {
    let doc = std::fs::read_to_string(common::repo().join("docs/json-output.md")).unwrap();
    let table = doc
        .split("| word | meaning |")
        .nth(1)
        .and_then(|t| t.split("\n\n").next())
        .expect("docs/json-output.md has the word table");
    let ws: Vec<String> = table
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .map(str::to_string)
        .collect();
    assert_eq!(ws, canopy::status::WORDS, "docs/json-output.md's table");
    ws
}

/// Every string under a status-valued key, with its JSON path.
fn status_fields(v: &Value, path: &str, out: &mut Vec<(String, String)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let p = format!("{path}.{k}");
                if matches!(k.as_str(), "status" | "tree_status" | "end" | "from" | "to") {
                    if let Value::String(s) = x {
                        out.push((p.clone(), s.clone()));
                    }
                }
                status_fields(x, &p, out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                status_fields(x, &format!("{path}[{i}]"), out);
            }
        }
        _ => {}
    }
}

/// Checks the vocabulary of `v` and returns its top-level `status`.
fn check(what: &str, v: &Value, words: &[String]) -> Option<String> {
    let mut fields = Vec::new();
    status_fields(v, "$", &mut fields);
    for (p, s) in &fields {
        assert!(
            words.contains(s),
            "{what}: {p} = {s:?} is not a status word"
        );
    }
    v.get("status").and_then(Value::as_str).map(str::to_string)
}

fn outcome(what: &str, o: &Output, words: &[String], want: &str, code: i32) {
    assert_eq!(
        o.status.code(),
        Some(code),
        "{what}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = json_of(o);
    assert_eq!(check(what, &v, words).as_deref(), Some(want), "{what}: {v}");
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

#[test]
fn every_json_output_speaks_one_status_vocabulary() {
    let w = words();
    let dir = tempfile::tempdir().unwrap();
    let (ok_dir, bad_dir) = (dir.path().join("ok"), dir.path().join("bad"));

    // run --json and summary.json: a success and a failure (time bound).
    let o = canopy(&["run", "--json", "--out", &s(&ok_dir)]);
    outcome("run --json", &o, &w, "success", 0);
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(ok_dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(
        check("summary.json", &summary, &w).as_deref(),
        Some("success")
    );
    let o = canopy(&["run", "--json", "--max-time", "20", "--out", &s(&bad_dir)]);
    outcome("run --json (time bound)", &o, &w, "failure", 1);
    let trace_ok = s(&ok_dir.join("trace.jsonl"));
    let trace_bad = s(&bad_dir.join("trace.jsonl"));

    // The trace readers: no outcome, but their node states use the words.
    for args in [
        vec!["trace", "show", &trace_bad, "--json"],
        vec!["trace", "show", &trace_ok, "--status", "failure", "--json"],
        vec!["trace", "stats", &trace_ok, "--json"],
        vec![
            "trace",
            "transitions",
            &trace_ok,
            "--node",
            "approach",
            "--json",
        ],
        vec!["trace", "bb", &trace_ok, "next_action", "--json"],
    ] {
        let o = canopy(&args);
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        check(&args.join(" "), &json_of(&o), &w);
    }
    let stats = json_of(&canopy(&["trace", "stats", &trace_bad, "--json"]));
    assert!(w.contains(&stats["end"].as_str().unwrap_or("running").to_string()));

    // trace diff and replay: identical = success, different = failure.
    let o = canopy(&["trace", "diff", &trace_ok, &trace_ok, "--json"]);
    outcome("trace diff (same)", &o, &w, "success", 0);
    let o = canopy(&["trace", "diff", &trace_ok, &trace_bad, "--json"]);
    outcome("trace diff (different)", &o, &w, "failure", 1);
    let o = canopy(&["replay", &trace_bad, "--json"]);
    outcome("replay --json", &o, &w, "success", 0);

    // test --json: `status` is the verdict, `tree_status` the root's.
    let o = canopy(&[
        "test",
        "trees/shopping_mission.yaml",
        "--scenario",
        "tests/scenarios/shopping-mission.yaml",
        "--json",
        "--trace",
        &s(&dir.path().join("t.jsonl")),
    ]);
    outcome("test --json (pass)", &o, &w, "success", 0);
    assert_eq!(json_of(&o)["tree_status"], "success");
    let failing = dir.path().join("fail.yaml");
    let text =
        std::fs::read_to_string(common::repo().join("tests/scenarios/shopping-mission.yaml"))
            .unwrap()
            .replace("  status: success", "  status: failure");
    std::fs::write(&failing, text).unwrap();
    let o = canopy(&[
        "test",
        "trees/shopping_mission.yaml",
        "--scenario",
        &s(&failing),
        "--json",
        "--trace",
        &s(&dir.path().join("t2.jsonl")),
    ]);
    outcome("test --json (unmet expectation)", &o, &w, "failure", 1);
    assert_eq!(json_of(&o)["tree_status"], "success");

    // check --format json: per file and overall.
    let o = canopy(&["check", "--format", "json", "trees/shopping_mission.yaml"]);
    outcome("check (valid)", &o, &w, "success", 0);
    let o = canopy(&[
        "check",
        "--format",
        "json",
        "trees/shopping_mission.yaml",
        "tests/trees/invalid-unknown-kind.yaml",
    ]);
    outcome("check (a problem)", &o, &w, "failure", 2);
    let v = json_of(&o);
    assert_eq!(v["files"][0]["status"], "success");
    assert_eq!(v["files"][1]["status"], "failure");

    // eval: every episode line carries its summary's status.
    let ev = dir.path().join("eval");
    let o = canopy(&[
        "eval",
        "--seeds",
        "1",
        "--max-time",
        "20",
        "-q",
        "--json",
        "--out",
        &s(&ev),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    check("eval --json", &json_of(&o), &w);
    let lines = std::fs::read_to_string(ev.join("episodes.jsonl")).unwrap();
    for l in lines.lines() {
        let v: Value = serde_json::from_str(l).unwrap();
        assert_eq!(
            check("episodes.jsonl", &v, &w).as_deref(),
            Some("failure"),
            "{l}"
        );
    }
}
