//! Debugging a failed run from its trace, and editing a mission at launch,
//! end to end through the CLI: named paths, failure reasons, filters,
//! `trace bb`, `run --set`, replay of an edited tree and from elsewhere,
//! the parse_order literal, `canopy test` seeding the blackboard.

mod common;
use common::{canopy, canopy_in, repo_path as repo, text};
use std::path::Path;

fn header(trace: &Path) -> serde_json::Value {
    let t = std::fs::read_to_string(trace).unwrap();
    serde_json::from_str(t.lines().next().unwrap()).unwrap()
}

#[test]
fn a_failed_run_explained_from_its_trace() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = canopy(&[
        "run",
        "--fault",
        "grasp_fail=1",
        "--max-time",
        "100",
        "--set",
        "mission_bound.seconds=1400",
        "--quiet",
        "--out",
        &out.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let trace = out.join("trace.jsonl");
    let tr = trace.display().to_string();
    let h = header(&trace);
    assert_eq!(h["version"], 2);
    assert!(h["tree_hash"].as_str().unwrap().starts_with("sha256:"));
    assert_eq!(h["config"]["set"][0], "mission_bound.seconds=1400");
    // Subtrees are called by their tree, named nodes by their name.
    let paths: Vec<&str> = h["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n["path"].as_str().unwrap())
        .collect();
    assert!(paths.iter().any(|p| p.contains(" > main_controller > ")));
    assert!(!paths.iter().any(|p| p.contains(" > subtree")));

    // Every failure where it started, with its reason.
    let o = canopy(&["trace", "show", &tr, "--status", "failure"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let s = text(&o.stdout);
    assert!(
        s.lines()
            .any(|l| l.contains("> grasp  because: ") && l.contains("failure")),
        "{s}"
    );
    // A window that ends before the first grasp failure has none.
    let o = canopy(&["trace", "show", &tr, "--status", "failure", "--to", "5"]);
    assert!(!text(&o.stdout).contains("because: every wanted item"));

    // The grasp leaf by its named ancestor.
    let o = canopy(&[
        "trace",
        "transitions",
        &tr,
        "--node",
        "grasp_or_give_up/grasp",
        "--status",
        "failure",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let ts = v["transitions"].as_array().unwrap();
    assert!(!ts.is_empty());
    assert!(ts.iter().all(|t| t["to"] == "failure"));
    assert!(ts[0]["reason"].as_str().unwrap().contains("grasp"));

    // Who decided where to go, and when.
    let o = canopy(&["trace", "bb", &tr, "next_action"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("by "), "{}", text(&o.stdout));
    assert!(text(&o.stdout).contains("decide_next_action"));
    let o = canopy(&["trace", "bb", &tr, "next_acton"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("did you mean `next_action`?"));

    // The default moment is the last tick; a time past the end too.
    let o = canopy(&["trace", "show", &tr]);
    assert!(text(&o.stdout).starts_with("tree `shopping_mission` at tick 1999,"));
    let o = canopy(&["trace", "show", &tr, "--time", "5000"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(text(&o.stderr).contains("past the end"));
    // 112.35-style times land on their tick despite float drift.
    let o = canopy(&["trace", "show", &tr, "--time", "12.35", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["tick"], 247);
    // The summary keeps a bounded list and says how many it dropped.
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(s["failures_dropped"].is_u64(), "{s}");
}

#[test]
fn set_errors_are_located_in_the_override() {
    let o = canopy(&[
        "run",
        "--set",
        "approach/tag_approach.timeot=3",
        "--quiet",
        "--out",
        &std::env::temp_dir()
            .join("canopy-never")
            .display()
            .to_string(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = text(&o.stderr);
    assert!(e.contains("--> --set:1:23"), "{e}");
    assert!(e.contains("did you mean `timeout`?"), "{e}");
    assert_eq!(e.matches("error:").count(), 1, "{e}");
    let o = canopy(&["run", "--set", "approach/tag_approach.timeout=-1", "-q"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("out of range"));
    assert!(text(&o.stderr).contains("--> --set:1:31"));
    let o = canopy(&["run", "--set", "no_such_node.timeout=1", "-q"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("no node matches `no_such_node`"));
}

#[test]
fn set_changes_the_run() {
    // A 2 s mission bound ends the mission at once (the tree fails).
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let o = canopy(&[
        "run",
        "--set",
        "mission_bound.seconds=2",
        "--json",
        "--out",
        &out.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(s["sim_time_s"].as_f64().unwrap() < 10.0, "{s}");
    // And the replay re-applies it.
    let o = canopy(&["replay", &out.join("trace.jsonl").display().to_string()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}{}",
        text(&o.stdout),
        text(&o.stderr)
    );
}

#[test]
fn replay_works_from_anywhere_and_notices_an_edited_tree() {
    let proj = tempfile::tempdir().unwrap();
    let trees = proj.path().join("trees");
    std::fs::create_dir_all(&trees).unwrap();
    for f in ["shopping_mission.yaml", "main_controller.yaml"] {
        std::fs::copy(repo(&format!("trees/{f}")), trees.join(f)).unwrap();
    }
    let o = canopy_in(
        Some(proj.path()),
        &[
            "run",
            "--tree",
            "trees/shopping_mission.yaml",
            "--max-time",
            "20",
            "-q",
            "--out",
            "runs/a",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let trace = proj.path().join("runs/a/trace.jsonl");
    let elsewhere = tempfile::tempdir().unwrap();
    let o = canopy_in(
        Some(elsewhere.path()),
        &["replay", &trace.display().to_string()],
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}{}",
        text(&o.stdout),
        text(&o.stderr)
    );
    assert!(text(&o.stdout).contains("identical"));

    // Edit the tree: the replay says so.
    let p = trees.join("main_controller.yaml");
    let t = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, t.replace("seconds: 1500", "seconds: 1")).unwrap();
    let o = canopy_in(
        Some(elsewhere.path()),
        &["replay", &trace.display().to_string(), "--json"],
    );
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}{}",
        text(&o.stdout),
        text(&o.stderr)
    );
    assert!(text(&o.stderr).contains("the tree was edited"));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["tree_edited"], true);

    // A tree that no longer loads: one `error:` prefix.
    std::fs::write(&p, "trees: [").unwrap();
    let o = canopy_in(
        Some(elsewhere.path()),
        &["replay", &trace.display().to_string()],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        !text(&o.stderr).contains("error: error:"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn a_parse_order_literal_wins_over_the_run_order() {
    let dir = tempfile::tempdir().unwrap();
    let tree = dir.path().join("one.yaml");
    std::fs::write(
        &tree,
        format!(
            "include: [{}]\ntrees:\n  main:\n    sequence:\n      - parse_order: {{ text: \"1 medicine\" }}\n      - subtree: main_controller\n",
            repo("trees/main_controller.yaml")
        ),
    )
    .unwrap();
    let out = dir.path().join("r");
    let o = canopy(&[
        "run",
        "--tree",
        &tree.display().to_string(),
        "--max-time",
        "5",
        "--json",
        "--out",
        &out.display().to_string(),
    ]);
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(s["order"]["medicine"], 1, "{s}");
    assert_eq!(s["order"]["hamburger"], 0, "{s}");
}

#[test]
fn canopy_test_seeds_the_blackboard_like_run() {
    let dir = tempfile::tempdir().unwrap();
    let tree = dir.path().join("t.yaml");
    // parse_order reads `order_text`, which only the run's seeding writes.
    std::fs::write(&tree, "trees:\n  main:\n    parse_order: {}\n").unwrap();
    let scn = dir.path().join("s.yaml");
    std::fs::write(
        &scn,
        "max_ticks: 5\nexpect:\n  status: success\n  blackboard: { order_text: \"3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine\" }\n",
    )
    .unwrap();
    let o = canopy(&[
        "test",
        &tree.display().to_string(),
        "--scenario",
        &scn.display().to_string(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}{}",
        text(&o.stdout),
        text(&o.stderr)
    );
}

#[test]
fn the_summary_reports_mapping_coverage() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let o = canopy(&[
        "run",
        "--max-time",
        "60",
        "--json",
        "--out",
        &out.display().to_string(),
    ]);
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let seen = s["signboards_seen"].as_u64().unwrap();
    let total = s["signboards_total"].as_u64().unwrap();
    assert!(total > 0);
    // A minute in, the robot has read at least its first board, not all.
    assert!(seen >= 1 && seen < total, "{seen} of {total}");
    let cov = s["mapping_coverage"].as_f64().unwrap();
    assert!((cov - seen as f64 / total as f64).abs() < 1e-12);
    let o = canopy(&[
        "run",
        "--max-time",
        "60",
        "-q",
        "--out",
        &dir.path().join("t").display().to_string(),
    ]);
    assert!(text(&o.stdout).contains(&format!(
        "mapping coverage: {seen} of {total} signboards seen"
    )));
}
