//! `canopy check`, `canopy schema` and `canopy nodes` end to end, and the
//! checked-in generated files (`trees/tree-language.schema.json`, the
//! reference section of `docs/tree-language.md`) against what the binary
//! generates now, so neither can go stale.

mod common;
use canopy_runtime::testing::expect_text;
use common::{canopy, text};
use std::path::{Path, PathBuf};

#[test]
fn world_and_scenario_schemas_are_current() {
    for (kind, rel) in [
        ("world", "sim/worlds/world.schema.json"),
        ("scenario", "tests/scenarios/scenario.schema.json"),
    ] {
        let out = canopy(&["schema", "--kind", kind]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        // Stale: `canopy schema --kind KIND --out FILE`, or CANOPY_BLESS=1.
        expect_text(&common::repo().join(rel), &text(&out.stdout));
        let shipped = std::fs::read_to_string(common::repo().join(rel)).expect("checked in");
        let v: serde_json::Value = serde_json::from_str(&shipped).expect("schema is JSON");
        assert_eq!(v["$schema"], "http://json-schema.org/draft-07/schema#");
        assert_eq!(
            v["additionalProperties"], false,
            "{rel}: unknown keys are errors"
        );
    }
}

/// Every shipped tree, world and scenario starts with the editor modeline,
/// and the schema it names exists beside it.
#[test]
fn shipped_files_carry_the_modeline() {
    let mut files: Vec<PathBuf> = vec![common::repo().join("sim/worlds/mall.yaml")];
    for dir in ["trees", "trees/ros1"] {
        for e in std::fs::read_dir(common::repo().join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "yaml") {
                files.push(p);
            }
        }
    }
    for s in [
        "shopping-mission",
        "main-controller-gate",
        "main-controller-pickup",
        "main-controller-recovery",
        "main-controller-store",
        "explore-mission",
        "fetch-one",
    ] {
        files.push(common::repo().join(format!("tests/scenarios/{s}.yaml")));
    }
    assert!(files.len() >= 13);
    for f in files {
        let t = std::fs::read_to_string(&f).unwrap();
        let first = t.lines().next().unwrap_or_default();
        let schema = first
            .strip_prefix("# yaml-language-server: $schema=")
            .unwrap_or_else(|| panic!("{}: no modeline on line 1: {first}", f.display()));
        let target = f.parent().unwrap().join(schema);
        assert!(
            target.is_file(),
            "{}: names {}, which does not exist",
            f.display(),
            target.display()
        );
    }
}

#[test]
fn shipped_schema_is_current() {
    let out = canopy(&["schema"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    // Stale: `canopy schema --out trees/tree-language.schema.json`, or CANOPY_BLESS=1.
    let path = common::repo().join("trees/tree-language.schema.json");
    expect_text(&path, &text(&out.stdout));
    let shipped = std::fs::read_to_string(&path).expect("checked in");
    let v: serde_json::Value = serde_json::from_str(&shipped).expect("schema is JSON");
    assert_eq!(v["$schema"], "http://json-schema.org/draft-07/schema#");
    // One dispatch per kind, selected by the node's single key.
    assert!(v["definitions"]["node"]["allOf"]
        .as_array()
        .is_some_and(|a| a.len() > 14));
    let kinds = v["definitions"]["node"]["propertyNames"]["enum"]
        .as_array()
        .unwrap();
    assert!(kinds.contains(&serde_json::json!("sequence")));
    assert!(kinds.contains(&serde_json::json!("tag_approach")));
}

#[test]
fn docs_reference_is_current() {
    let out = canopy(&["nodes"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let doc =
        std::fs::read_to_string(common::repo().join("docs/tree-language.md")).expect("docs exist");
    let section = canopy_runtime::docs::generated_section(&doc).expect("doc has the markers");
    assert!(
        section == text(&out.stdout).trim(),
        "docs/tree-language.md is stale: run `canopy nodes --update-doc docs/tree-language.md`"
    );
    assert!(section.contains("### `"), "no leaf listed");
}

#[test]
fn world_format_doc_lists_every_fault() {
    // The faults table of docs/world-format.md is prose beside the fault
    // table in code: every knob `canopy faults` prints must have its row.
    let doc =
        std::fs::read_to_string(common::repo().join("docs/world-format.md")).expect("docs exist");
    let rows: Vec<&str> = doc
        .lines()
        .skip_while(|l| !l.starts_with("## `faults:`"))
        .take_while(|l| !l.starts_with("## `perception:`"))
        .filter(|l| l.starts_with("| `"))
        .collect();
    let missing: Vec<&str> = canopy_sim::faults::FAULT_NAMES
        .iter()
        .copied()
        .filter(|name| !rows.iter().any(|r| r.starts_with(&format!("| `{name}` |"))))
        .collect();
    assert!(
        missing.is_empty(),
        "docs/world-format.md's faults table lacks {missing:?}"
    );
    assert_eq!(rows.len(), canopy_sim::faults::FAULT_COUNT, "{rows:#?}");
}

#[test]
fn adding_a_leaf_doc_quotes_the_source_as_it_is() {
    // docs/adding-a-leaf.md teaches by quoting the source: every Rust block
    // must stand, line for line (indentation aside), in the file the text
    // before it names, so a refactor of a leaf cannot leave the guide stale.
    let repo = common::repo();
    let doc = std::fs::read_to_string(repo.join("docs/adding-a-leaf.md")).expect("docs exist");
    let mut checked = 0;
    let mut rest = doc.as_str();
    while let Some(open) = rest.find("```rust\n") {
        let before = &rest[..open];
        let body_start = open + "```rust\n".len();
        let close = rest[body_start..].find("```").expect("closed block") + body_start;
        let block: Vec<&str> = rest[body_start..close].lines().map(str::trim).collect();
        let file = before
            .rsplit('`')
            .find(|w| w.starts_with("nodes/src/") && w.ends_with(".rs"))
            .unwrap_or_else(|| panic!("no source file named before block {:?}", block[0]));
        let src = std::fs::read_to_string(repo.join(file)).expect(file);
        let lines: Vec<&str> = src.lines().map(str::trim).collect();
        assert!(
            lines.windows(block.len()).any(|w| w == block.as_slice()),
            "docs/adding-a-leaf.md quotes {file} as it no longer is:\n{}",
            block.join("\n")
        );
        checked += 1;
        rest = &rest[close + 3..];
    }
    assert!(checked >= 4, "only {checked} blocks checked");
}

#[test]
fn nodes_json_lists_leaves() {
    let out = canopy(&["nodes", "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(v["controls"].as_array().map(Vec::len), Some(14));
    let leaves = v["leaves"].as_array().expect("leaves");
    assert!(!leaves.is_empty());
    assert!(leaves
        .iter()
        .all(|l| l["type_name"].is_string() && l["params"].is_array()));
}

#[test]
fn check_accepts_valid_tree_and_world_files() {
    let out = canopy(&[
        "check",
        "tests/trees/cli/controls-only.yaml",
        "sim/worlds/mall.yaml",
    ]);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(
        stdout.contains("ok: tests/trees/cli/controls-only.yaml (tree file: 2 trees, main `main`)"),
        "{stdout}"
    );
    assert!(
        stdout.contains("ok: sim/worlds/mall.yaml (world file)"),
        "{stdout}"
    );
}

#[test]
fn check_reports_problems_with_location_and_exit_2() {
    let out = canopy(&[
        "check",
        "tests/trees/cli/controls-only.yaml",
        "tests/trees/cli/typo.yaml",
        "tests/trees/invalid-yaml-syntax.yaml",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = text(&out.stderr);
    for want in [
        "error: unknown node kind `sequnce`",
        " --> tests/trees/cli/typo.yaml:7:13",
        "7 |             sequnce:",
        "  |             ^^^^^^^",
        "= node: main > reactive_sequence[1] > repeat > sequnce",
        "= help: did you mean `sequence`?",
        "error: YAML syntax error",
        "tests/trees/invalid-yaml-syntax.yaml:6:11",
        "error: 2 problems in 2 of 3 files",
    ] {
        assert!(stderr.contains(want), "missing `{want}` in:\n{stderr}");
    }
    // The valid file is still reported ok.
    assert!(text(&out.stdout).contains("ok: tests/trees/cli/controls-only.yaml"));
}

#[test]
fn check_bad_input_never_panics() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cases: &[(&str, &[u8])] = &[
        ("binary.yaml", &[0xff, 0xfe, 0x00, 0x41]),
        ("empty.yaml", b""),
        ("list.yaml", b"- a\n- b\n"),
        ("world-typo.yaml", b"arena: { min: [0, 0], max: 3 }\n"),
    ];
    for (name, bytes) in cases {
        std::fs::write(dir.path().join(name), bytes).expect("write");
    }
    let mut args = vec!["check".to_string()];
    args.extend(
        cases
            .iter()
            .map(|(n, _)| dir.path().join(n).display().to_string()),
    );
    args.push(Path::new("no/such/file.yaml").display().to_string());
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = canopy(&args);
    assert_eq!(out.status.code(), Some(2));
    let stderr = text(&out.stderr);
    assert!(stderr.contains("is not valid UTF-8"), "{stderr}");
    assert!(stderr.contains("this file is empty"), "{stderr}");
    assert!(
        stderr.contains("cannot read `no/such/file.yaml`"),
        "{stderr}"
    );
    assert!(stderr.contains("world-typo.yaml:1:"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.contains("in 5 of 5 files"), "{stderr}");
}

#[test]
fn schema_out_writes_the_same_text() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("schema.json");
    let out = canopy(&["schema", "--out", &path.display().to_string()]);
    assert!(out.status.success());
    let written = std::fs::read_to_string(&path).expect("written");
    assert_eq!(written, text(&canopy(&["schema"]).stdout));
}

#[test]
fn check_builds_the_trees_so_leaf_factory_errors_are_located() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("bad_policy.yaml");
    std::fs::write(
        &f,
        "trees:\n  main:\n    sequence:\n      - decide_next_action: { policy: rulez }\n",
    )
    .unwrap();
    let out = canopy(&["check", f.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("expected `rule`, `graph` or `llm`, found `rulez`"),
        "{err}"
    );
    assert!(err.contains("bad_policy.yaml:4:9"), "{err}");
    assert!(
        err.contains("= node: main > sequence[0] > decide_next_action"),
        "{err}"
    );
}
