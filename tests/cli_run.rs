//! `canopy run` and `canopy replay` through the binary: exit codes, bad
//! input, the JSON summary, the output files, determinism and replay.

mod common;
use common::{canopy, text};
use std::path::{Path, PathBuf};
use std::process::Command;

fn out_arg(dir: &Path) -> String {
    dir.display().to_string()
}

fn read_json(p: &Path) -> serde_json::Value {
    let t = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&t).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn jsonl_lines(p: &Path) -> Vec<serde_json::Value> {
    let t = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    t.lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{}: {e}: {l}", p.display())))
        .collect()
}

#[test]
fn a_short_run_fails_with_exit_1_and_leaves_every_file_valid() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = canopy(&[
        "run",
        "--max-time",
        "30",
        "--out",
        &out_arg(&out),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let stdout = text(&o.stdout);
    assert!(
        stdout.contains("FAILED") && stdout.contains("time limit"),
        "{stdout}"
    );
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["success"], false);
    assert_eq!(s["order"]["hamburger"], 3);
    assert_eq!(s["order"]["medicine"], 1);
    // The trace: a header, one line per tick (flushed), an end line.
    let trace = jsonl_lines(&out.join("trace.jsonl"));
    assert_eq!(trace[0]["type"], "header");
    assert_eq!(trace[0]["config"]["policy"], "rule");
    assert_eq!(trace[0]["config"]["seed"], 1);
    assert!(trace.len() > 500, "{} trace lines", trace.len());
    assert_eq!(trace.last().unwrap()["type"], "end");
    // The controller's states are tree nodes the trace names.
    let nodes = trace[0]["nodes"].as_array().unwrap();
    for state in [
        "main_gate",
        "explore",
        "approach",
        "mapping",
        "wait_next_action",
        "enter_store",
        "grasp",
        "pickup",
    ] {
        assert!(
            nodes.iter().any(|n| n["name"] == state),
            "no node named {state} in the trace header"
        );
    }
    jsonl_lines(&out.join("history.jsonl"));
    jsonl_lines(&out.join("llm_log.jsonl"));
    let order = read_json(&out.join("order.json"));
    assert!(order.is_object(), "{order}");
    read_json(&out.join("semantic_map.json"));
}

#[test]
fn the_default_mission_succeeds_with_exit_0_and_a_json_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = canopy(&["run", "--json", "--no-trace", "--out", &out_arg(&out)]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}\n{}",
        text(&o.stdout),
        text(&o.stderr)
    );
    let s: serde_json::Value =
        serde_json::from_slice(&o.stdout).expect("stdout is the JSON summary only");
    for key in [
        "success",
        "reason",
        "sim_time_s",
        "wall_time_s",
        "ticks",
        "order",
        "collected",
        "stores_entered",
        "junctions_mapped",
        "distance_m",
        "collisions",
        "recoveries",
        "llm_calls",
        "policy_fallbacks",
        "llm_faults",
        "agreement_rate",
        "seed",
        "faults",
    ] {
        assert!(s.get(key).is_some(), "summary lacks {key}: {s}");
    }
    assert_eq!(s["success"], true);
    assert_eq!(s["collected"]["hamburger"], 3);
    assert_eq!(s["collected"]["iced_coffee"], 2);
    assert_eq!(s["collected"]["hot_coffee"], 3);
    assert_eq!(s["collected"]["medicine"], 1);
    assert!(
        !out.join("trace.jsonl").exists(),
        "--no-trace wrote a trace"
    );
    assert_eq!(read_json(&out.join("summary.json")), s);
    // The history in the original text form, one stamped line per event.
    let text = std::fs::read_to_string(out.join("historical_robot_trajectory.json")).unwrap();
    assert!(text.lines().count() > 5, "{text}");
    assert!(text.lines().all(|l| l.starts_with('[')), "{text}");
    assert!(
        text.contains("the robot has stopped at junction 1"),
        "{text}"
    );
}

#[test]
fn bad_input_exits_2_with_a_diagnostic() {
    let dir = tempfile::tempdir().unwrap();
    let bad_tree = dir.path().join("bad.yaml");
    std::fs::write(
        &bad_tree,
        "trees:\n  main:\n    sequence:\n      - wall_avoidd: {}\n",
    )
    .unwrap();
    let o = canopy(&[
        "run",
        "--tree",
        &bad_tree.display().to_string(),
        "--out",
        &out_arg(&dir.path().join("a")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(
        err.contains("bad.yaml:4") && err.contains("wall_avoid"),
        "{err}"
    );

    let o = canopy(&[
        "run",
        "--fault",
        "tag_dropuot=0.3",
        "--out",
        &out_arg(&dir.path().join("b")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("did you mean `tag_dropout`"),
        "{}",
        text(&o.stderr)
    );

    let o = canopy(&[
        "run",
        "--fault",
        "tag_dropout=2",
        "--out",
        &out_arg(&dir.path().join("c")),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));

    let o = canopy(&[
        "run",
        "--order",
        "nothing at all, thanks",
        "--out",
        &out_arg(&dir.path().join("d")),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));

    let o = canopy(&[
        "run",
        "--world",
        "no/such/world.yaml",
        "--out",
        &out_arg(&dir.path().join("e")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("no/such/world.yaml"),
        "{}",
        text(&o.stderr)
    );

    let o = canopy(&[
        "run",
        "--max-time",
        "-5",
        "--out",
        &out_arg(&dir.path().join("f")),
    ]);
    assert_eq!(o.status.code(), Some(2));

    let o = canopy(&["run", "--sed", "3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("--seed"), "{}", text(&o.stderr));

    let o = canopy(&["run", "--policy", "oracle"]);
    assert_eq!(o.status.code(), Some(2));

    let o = canopy(&["replay", "no/such/trace.jsonl"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn two_runs_with_one_seed_write_identical_traces_and_replay_confirms_it() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str| -> PathBuf {
        let out = dir.path().join(name);
        let o = canopy(&[
            "run",
            "--seed",
            "5",
            "--max-time",
            "60",
            "--quiet",
            "--out",
            &out_arg(&out),
        ]);
        assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
        out.join("trace.jsonl")
    };
    let a = run("a");
    let b = run("b");
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());

    let o = canopy(&["replay", &a.display().to_string()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}\n{}",
        text(&o.stdout),
        text(&o.stderr)
    );
    assert!(text(&o.stdout).contains("identical"));

    // A trace whose recorded ticks were altered no longer replays.
    let t = std::fs::read_to_string(&a).unwrap();
    let mut lines: Vec<String> = t.lines().map(str::to_string).collect();
    let k = lines.len() / 2;
    let mut rec: serde_json::Value = serde_json::from_str(&lines[k]).unwrap();
    rec["nodes"] = serde_json::json!([[0, "F"]]);
    lines[k] = serde_json::to_string(&rec).unwrap();
    let tampered = dir.path().join("tampered.jsonl");
    std::fs::write(&tampered, lines.join("\n") + "\n").unwrap();
    let o = canopy(&["replay", &tampered.display().to_string()]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}\n{}",
        text(&o.stdout),
        text(&o.stderr)
    );
    let stdout = text(&o.stdout);
    assert!(
        stdout.contains("DIFFERS") && stdout.contains("divergence"),
        "{stdout}"
    );
}

#[test]
fn a_run_killed_mid_mission_leaves_valid_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("killed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_canopy"))
        .args(["run", "--quiet", "--out", &out_arg(&out)])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env_remove("CANOPY_LLM_URL")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn canopy");
    // Wait until the run is well under way (the trace has many ticks),
    // then kill it without warning.
    let trace = out.join("trace.jsonl");
    let mut waited = 0;
    while std::fs::metadata(&trace).map_or(0, |m| m.len()) < 200_000 && waited < 600 {
        std::thread::sleep(std::time::Duration::from_millis(50));
        waited += 1;
    }
    let finished = child.try_wait().expect("try_wait").is_some();
    child.kill().ok();
    child.wait().ok();
    assert!(!finished, "the run ended before it could be killed");
    // Every file present is valid: the summary (written at the start), the
    // trace (each line a whole record), the history and the LLM log.
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["success"], false);
    let lines = jsonl_lines(&trace);
    assert_eq!(lines[0]["type"], "header");
    assert!(lines.len() > 100);
    assert!(lines[1..]
        .iter()
        .all(|l| l["type"] == "tick" || l["type"] == "end"));
    jsonl_lines(&out.join("history.jsonl"));
    jsonl_lines(&out.join("llm_log.jsonl"));
    read_json(&out.join("order.json"));
}

#[test]
fn a_run_resumes_from_an_existing_semantic_map_and_rejects_a_broken_one() {
    let dir = tempfile::tempdir().unwrap();
    // The authors' own file (a copy kept in the repository): loaded and
    // carried into the run's map.
    let authors = "nodes/tests/fixtures/original/semantic_map.json";
    let out = dir.path().join("authors");
    let o = canopy(&[
        "run",
        "--map",
        authors,
        "--max-time",
        "5",
        "--quiet",
        "--no-trace",
        "--out",
        &out_arg(&out),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let original = read_json(&Path::new(env!("CARGO_MANIFEST_DIR")).join(authors));
    let map = read_json(&out.join("semantic_map.json"));
    assert!(original.as_array().is_some_and(|a| !a.is_empty()));
    assert_eq!(
        map.as_array().map(Vec::len),
        original.as_array().map(Vec::len)
    );
    // A map from a previous run (junctions mapped for 60 s).
    let first = dir.path().join("first");
    let o = canopy(&[
        "run",
        "--max-time",
        "60",
        "--quiet",
        "--no-trace",
        "--out",
        &out_arg(&first),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let first_map = read_json(&first.join("semantic_map.json"));
    let n = first_map.as_array().map_or(0, Vec::len);
    assert!(n >= 1, "{first_map}");
    let second = dir.path().join("second");
    let map_arg = first.join("semantic_map.json").display().to_string();
    let o = canopy(&[
        "run",
        "--map",
        &map_arg,
        "--max-time",
        "5",
        "--quiet",
        "--no-trace",
        "--out",
        &out_arg(&second),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(read_json(&second.join("semantic_map.json")), first_map);

    let broken = dir.path().join("broken.json");
    std::fs::write(&broken, "[{\"name\": 3}").unwrap();
    let o = canopy(&[
        "run",
        "--map",
        &broken.display().to_string(),
        "--out",
        &out_arg(&dir.path().join("b")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("broken.json"),
        "{}",
        text(&o.stderr)
    );
}
