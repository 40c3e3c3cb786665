//! The CLI around the missions: `init`, embedded trees, `check --format`,
//! diagnostic codes, colour, `--help` on every command, completions,
//! `faults`, YAML syntax errors located at their cause.

mod common;
use common::{canopy, text};
use std::path::Path;
use std::process::{Command, Output};

fn canopy_env(dir: Option<&Path>, env: &[(&str, &str)], args: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_canopy"));
    c.args(args)
        .env_remove("NO_COLOR")
        .env_remove("CLICOLOR_FORCE");
    for (k, v) in env {
        c.env(k, v);
    }
    if let Some(d) = dir {
        c.current_dir(d);
    }
    c.output().expect("run canopy")
}

#[test]
fn init_writes_a_project_that_checks_runs_and_tests() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("proj");
    let o = canopy(&["init", &p.display().to_string()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let first = std::fs::read_to_string(p.join("trees/shopping_mission.yaml")).unwrap();
    assert!(first.starts_with("# yaml-language-server: $schema=tree-language.schema.json\n"));
    assert!(p.join("trees/tree-language.schema.json").exists());
    // The world's and the scenario's modelines name schemas written beside them.
    for (file, schema) in [
        ("worlds/mall.yaml", "worlds/world.schema.json"),
        (
            "scenarios/shopping-mission.yaml",
            "scenarios/scenario.schema.json",
        ),
    ] {
        let first = std::fs::read_to_string(p.join(file)).unwrap();
        assert!(
            first.starts_with("# yaml-language-server: $schema="),
            "{file}"
        );
        assert!(p.join(schema).is_file(), "{schema}");
    }
    assert!(p.join("README.md").exists());
    let o = canopy_env(
        Some(&p),
        &[],
        &[
            "check",
            "trees/shopping_mission.yaml",
            "trees/main_controller.yaml",
            "worlds/mall.yaml",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let o = canopy_env(
        Some(&p),
        &[],
        &[
            "test",
            "trees/shopping_mission.yaml",
            "--scenario",
            "scenarios/shopping-mission.yaml",
        ],
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}{}",
        text(&o.stdout),
        text(&o.stderr)
    );
    let o = canopy_env(
        Some(&p),
        &[],
        &[
            "run",
            "--tree",
            "trees/shopping_mission.yaml",
            "--world",
            "worlds/mall.yaml",
            "--max-time",
            "5",
            "-q",
            "--out",
            "runs/a",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    assert!(p.join("runs/a/trace.jsonl").exists());
    // Not over an existing project.
    let o = canopy(&["init", &p.display().to_string()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("is not empty"));
}

#[test]
fn the_default_tree_is_compiled_in() {
    // From a directory without trees/, `canopy run` still finds the mission.
    let dir = tempfile::tempdir().unwrap();
    let o = canopy_env(
        Some(dir.path()),
        &[],
        &["run", "--max-time", "3", "-q", "--out", "r"],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("r/summary.json")).unwrap())
            .unwrap();
    assert_eq!(s["order"]["hamburger"], 3);
}

#[test]
fn check_formats_carry_stable_codes() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("bad.yaml");
    std::fs::write(
        &f,
        "trees:\n  main:\n    sequnce:\n      - tag_aproach: {}\n      - subtree: nowhere\n",
    )
    .unwrap();
    let fs = f.display().to_string();
    let o = canopy(&["check", "--format", "json", &fs]);
    assert_eq!(o.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["ok"], false);
    let codes: Vec<&str> = v["files"][0]["diagnostics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["code"].as_str().unwrap())
        .collect();
    assert_eq!(codes, vec!["unknown-kind"], "{v}");
    let o = canopy(&["check", "--format", "short", &fs]);
    assert_eq!(o.status.code(), Some(2));
    let line = text(&o.stdout);
    assert_eq!(
        line.lines().next().unwrap(),
        format!("{fs}:3:5: error[unknown-kind]: unknown node kind `sequnce`")
    );
    // A well-formed tree with several problems: one code each.
    std::fs::write(
        &f,
        "trees:\n  main:\n    sequence:\n      - tag_aproach: {}\n      - subtree: nowhere\n      - wait: { seconds: -1 }\n",
    )
    .unwrap();
    let o = canopy(&["check", "--format", "json", &fs]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let mut codes: Vec<&str> = v["files"][0]["diagnostics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["code"].as_str().unwrap())
        .collect();
    codes.sort();
    assert_eq!(
        codes,
        vec!["out-of-range", "undefined-subtree", "unknown-leaf"],
        "{v}"
    );
    let o = canopy(&["check", "--format", "json", "trees/shopping_mission.yaml"]);
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["ok"], true);
}

#[test]
fn yaml_syntax_errors_point_at_the_unclosed_opener() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("q.yaml");
    std::fs::write(
        &f,
        "trees:\n  main:\n    parse_order: { text: \"abc }\n\n\n",
    )
    .unwrap();
    let o = canopy(&["check", "--format", "short", &f.display().to_string()]);
    let out = text(&o.stdout);
    assert!(out.contains(":3:26: error[yaml-syntax]"), "{out}");
}

#[test]
fn colour_only_on_request_or_a_terminal() {
    let bad = ["check", "tests/trees/invalid-subtree-cycle.yaml"];
    // Piped (the test captures stderr): no escape codes.
    let o = canopy(&bad);
    assert!(!text(&o.stderr).contains('\u{1b}'));
    // Forced: coloured; NO_COLOR wins over everything.
    let o = canopy_env(None, &[("CLICOLOR_FORCE", "1")], &bad);
    assert!(text(&o.stderr).contains("\u{1b}["), "{}", text(&o.stderr));
    let o = canopy_env(None, &[("CLICOLOR_FORCE", "1"), ("NO_COLOR", "1")], &bad);
    assert!(!text(&o.stderr).contains('\u{1b}'));
}

#[test]
fn every_command_has_an_example_and_exit_codes_in_its_help() {
    let cmds: &[&[&str]] = &[
        &[],
        &["run"],
        &["check"],
        &["schema"],
        &["nodes"],
        &["trace"],
        &["trace", "show"],
        &["trace", "transitions"],
        &["trace", "stats"],
        &["trace", "bb"],
        &["trace", "diff"],
        &["test"],
        &["replay"],
        &["decide"],
        &["world"],
        &["init"],
        &["faults"],
        &["completions"],
    ];
    for c in cmds {
        let mut args: Vec<&str> = c.to_vec();
        args.push("--help");
        let o = canopy(&args);
        assert_eq!(o.status.code(), Some(0), "{c:?}");
        let h = text(&o.stdout);
        assert!(h.contains("Example"), "{c:?} has no example:\n{h}");
        assert!(h.contains("Exit codes"), "{c:?} has no exit codes:\n{h}");
    }
    // Trace arguments are documented.
    let h = text(&canopy(&["trace", "show", "--help"]).stdout);
    assert!(h.contains("The trace file"), "{h}");
    assert!(h.contains("Print JSON"), "{h}");
    // run --help: the fault catalogue and the LLM environment.
    let h = text(&canopy(&["run", "--help"]).stdout);
    for f in canopy_sim::faults::FAULT_NAMES {
        assert!(h.contains(f), "run --help lacks fault {f}");
    }
    assert!(h.contains("0..=1"));
    assert!(h.contains("CANOPY_LLM_URL") && h.contains("OPENAI_API_KEY"));
}

#[test]
fn completions_and_faults() {
    for shell in ["bash", "zsh", "fish"] {
        let o = canopy(&["completions", shell]);
        assert_eq!(o.status.code(), Some(0));
        let s = text(&o.stdout);
        assert!(
            s.contains("transitions") && s.contains("--status"),
            "{shell}"
        );
    }
    let o = canopy(&["completions", "tcsh"]);
    assert_eq!(o.status.code(), Some(2));
    let o = canopy(&["faults"]);
    let s = text(&o.stdout);
    assert_eq!(s.lines().count(), 1 + canopy_sim::faults::FAULT_NAMES.len());
    assert!(s.contains("grasp_fail") && s.contains("stuck"));
}
