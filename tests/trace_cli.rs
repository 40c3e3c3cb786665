//! `canopy trace ...` end to end on the fixture traces: outputs, exit codes,
//! and located errors.

mod common;
use common::{canopy, text};
use std::path::PathBuf;

fn fixture(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/traces")
        .join(name)
        .display()
        .to_string()
}

#[test]
fn show_at_tick() {
    let o = canopy(&["trace", "show", &fixture("small.jsonl"), "--tick", "3"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    assert!(
        out.starts_with("tree `main` at tick 3, t = 0.300 s\n"),
        "{out}"
    );
    assert!(out.contains("wait           HALTED   this tick"), "{out}");
    assert!(
        out.contains("tag_pose = [1.0,2.0]  (written at tick 2)"),
        "{out}"
    );
}

#[test]
fn show_json_at_time() {
    let o = canopy(&[
        "trace",
        "show",
        &fixture("small.jsonl"),
        "--time",
        "0.45",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["tick"], 4);
    assert_eq!(v["nodes"][3]["state"], "visited");
    assert_eq!(v["nodes"][3]["status"], "running");
    assert_eq!(v["nodes"][4]["state"], "halted");
    assert_eq!(v["nodes"][4]["tick"], 3);
    assert_eq!(v["bb"]["policy"]["value"], "llm");
}

#[test]
fn show_needs_a_moment_in_range() {
    let o = canopy(&["trace", "show", &fixture("small.jsonl"), "--tick", "9"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("tick 9 is after the last tick (tick 6"));
    // No moment: the last tick.
    let o = canopy(&["trace", "show", &fixture("small.jsonl")]);
    assert_eq!(o.status.code(), Some(0));
    assert!(text(&o.stdout).starts_with("tree `main` at tick 6,"));
    let o = canopy(&[
        "trace",
        "show",
        &fixture("small.jsonl"),
        "--tick",
        "1",
        "--time",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(2), "clap usage error");
}

#[test]
fn transitions_by_suffix_and_errors() {
    let o = canopy(&[
        "trace",
        "transitions",
        &fixture("small.jsonl"),
        "--node",
        "sequence[1] > wait",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], "main > reactive_sequence[1] > sequence[1] > wait");
    assert_eq!(lines.len(), 5, "{out}");
    assert!(lines[2].contains("tick      3") && lines[2].ends_with("running -> halted"));

    let o = canopy(&[
        "trace",
        "transitions",
        &fixture("small.jsonl"),
        "--node",
        "tag_aproach",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("did you mean"),
        "{}",
        text(&o.stderr)
    );
    let o = canopy(&[
        "trace",
        "transitions",
        &fixture("small.jsonl"),
        "--node",
        "[1]",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("matches 3 nodes"));
}

#[test]
fn stats_json() {
    let o = canopy(&["trace", "stats", &fixture("small.jsonl"), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["ticks"], 7);
    assert_eq!(v["end"], "success");
    assert_eq!(v["nodes"][4]["halts"], 1);
    assert_eq!(v["nodes"][3]["running"], 3);
    let tr = v["nodes"][3]["time_running"].as_f64().unwrap();
    assert!((tr - 0.3).abs() < 1e-9);
}

#[test]
fn diff_exit_codes() {
    let same = canopy(&[
        "trace",
        "diff",
        &fixture("small.jsonl"),
        &fixture("small.jsonl"),
    ]);
    assert_eq!(same.status.code(), Some(0));
    assert!(text(&same.stdout).contains("identical"));
    let d = canopy(&[
        "trace",
        "diff",
        &fixture("small.jsonl"),
        &fixture("small-diverge.jsonl"),
        "--json",
    ]);
    assert_eq!(d.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&d.stdout).unwrap();
    assert_eq!(v["identical"], false);
    assert_eq!(v["divergence"]["index"], 2);
    let bad = canopy(&[
        "trace",
        "diff",
        &fixture("small.jsonl"),
        &fixture("corrupt-unknown-node.jsonl"),
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(text(&bad.stderr).contains("corrupt-unknown-node.jsonl:4: unknown node id 9"));
}

#[test]
fn truncated_trace_is_used_up_to_the_cut_with_a_warning() {
    let o = canopy(&["trace", "stats", &fixture("corrupt-truncated.jsonl")]);
    assert_eq!(o.status.code(), Some(0));
    let err = text(&o.stderr);
    assert!(
        err.contains("corrupt-truncated.jsonl:6: last line is cut mid-way"),
        "{err}"
    );
    assert!(err.contains("using the 4 complete tick(s)"), "{err}");
    assert!(text(&o.stdout).starts_with("4 ticks (ticks 0..3)"));
}

#[test]
fn every_corrupt_fixture_exits_2_naming_its_line() {
    let cases = [
        ("corrupt-bad-json.jsonl", 4),
        ("corrupt-no-header.jsonl", 1),
        ("corrupt-header-not-first.jsonl", 1),
        ("corrupt-unknown-node.jsonl", 4),
        ("corrupt-unknown-halted.jsonl", 5),
        ("corrupt-tick-backwards.jsonl", 5),
        ("corrupt-time-backwards.jsonl", 5),
        ("corrupt-wrong-type.jsonl", 3),
        ("corrupt-after-end.jsonl", 10),
        ("corrupt-bad-format.jsonl", 1),
        ("corrupt-bad-version.jsonl", 1),
        ("corrupt-missing-field.jsonl", 3),
        ("corrupt-bad-status.jsonl", 3),
        ("corrupt-empty.jsonl", 1),
        ("corrupt-blank-line.jsonl", 4),
        ("corrupt-bad-parent.jsonl", 1),
    ];
    for (name, line) in cases {
        let o = canopy(&["trace", "stats", &fixture(name)]);
        assert_eq!(o.status.code(), Some(2), "{name}");
        let err = text(&o.stderr);
        assert!(err.contains(&format!("{name}:{line}: ")), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
}
