//! The tree, world and scenario JSON Schemas under a real validator
//! (check-jsonschema, installed by `scripts/setup/jsonschema.sh`): every
//! shipped file passes, and each kind of mistake gives exactly one error,
//! at the mistake.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// Runs check-jsonschema on `files`; returns (success, stdout + stderr).
fn validate(files: &[PathBuf]) -> (bool, String) {
    validate_with("trees/tree-language.schema.json", files)
}

fn validate_with(schema: &str, files: &[PathBuf]) -> (bool, String) {
    let schema = repo(schema);
    let out = Command::new("check-jsonschema")
        .arg("--schemafile")
        .arg(&schema)
        .args(files)
        .output()
        .unwrap_or_else(|e| {
            panic!("check-jsonschema is not installed ({e}): run scripts/setup/jsonschema.sh")
        });
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), text)
}

/// The error lines check-jsonschema prints for `file`.
fn errors_for<'a>(text: &'a str, file: &Path) -> Vec<&'a str> {
    let prefix = format!("{}::", file.display());
    text.lines()
        .map(str::trim)
        .filter(|l| l.starts_with(&prefix))
        .collect()
}

#[test]
fn shipped_trees_pass_and_mistakes_give_one_error_each() {
    let shipped: Vec<PathBuf> = [
        "shopping_mission",
        "main_controller",
        "fetch_one",
        "explore_mission",
    ]
    .iter()
    .map(|n| repo(&format!("trees/{n}.yaml")))
    .collect();
    let (ok, text) = validate(&shipped);
    assert!(ok, "{text}");

    let dir = tempfile::tempdir().unwrap();
    // (file stem, tree text, what the one error must mention)
    let cases: &[(&str, &str, &str)] = &[
        ("kind-typo", "trees:\n  main:\n    sequnce: []\n", "'sequnce' is not one of"),
        (
            "param-typo",
            "trees:\n  main:\n    tag_approach: { timeot: 3 }\n",
            "'timeot' was unexpected",
        ),
        (
            "param-range",
            "trees:\n  main:\n    tag_approach: { timeout: -1 }\n",
            "minimum",
        ),
        (
            "port-literal-type",
            "trees:\n  main:\n    parse_order: { text_in: 3 }\n",
            "is not of type 'string'",
        ),
        (
            "empty-name",
            "trees:\n  main:\n    wait: { seconds: 1, name: \"\" }\n",
            "non-empty",
        ),
        (
            "bad-subtree-name",
            "trees:\n  main:\n    subtree: { tree: \"two words\" }\n",
            "does not match",
        ),
        ("empty-trees", "trees: {}\n", "should be non-empty"),
        (
            "composite-key-typo",
            "trees:\n  main:\n    sequence: { name: s, children: [stop_base: {}], nmae: x }\n",
            "'nmae' was unexpected",
        ),
        (
            "nested-typo",
            "trees:\n  main:\n    timeout:\n      seconds: 3\n      child:\n        fallback:\n          - stop_bse: {}\n",
            "'stop_bse' is not one of",
        ),
    ];
    let files: Vec<PathBuf> = cases
        .iter()
        .map(|(stem, text, _)| {
            let p = dir.path().join(format!("{stem}.yaml"));
            std::fs::write(&p, text).unwrap();
            p
        })
        .collect();
    let (ok, text) = validate(&files);
    assert!(!ok, "{text}");
    for ((stem, _, want), f) in cases.iter().zip(&files) {
        let errs = errors_for(&text, f);
        assert_eq!(
            errs.len(),
            1,
            "{stem}: want one error, got:\n{}",
            errs.join("\n")
        );
        assert!(errs[0].contains(want), "{stem}: {}", errs[0]);
    }
}

/// Writes each case, validates them all against `schema`, and asserts one
/// error per case that mentions the expected text.
fn one_error_each(schema: &str, cases: &[(&str, &str, &str)]) {
    let dir = tempfile::tempdir().unwrap();
    let files: Vec<PathBuf> = cases
        .iter()
        .map(|(stem, text, _)| {
            let p = dir.path().join(format!("{stem}.yaml"));
            std::fs::write(&p, text).unwrap();
            p
        })
        .collect();
    let (ok, text) = validate_with(schema, &files);
    assert!(!ok, "{text}");
    for ((stem, _, want), f) in cases.iter().zip(&files) {
        let errs = errors_for(&text, f);
        assert_eq!(
            errs.len(),
            1,
            "{stem}: want one error, got:\n{}",
            errs.join("\n")
        );
        assert!(errs[0].contains(want), "{stem}: {}", errs[0]);
    }
}

#[test]
fn tree_schema_knows_the_policy_choices() {
    one_error_each(
        "trees/tree-language.schema.json",
        &[
            (
                "policy-typo",
                "trees:\n  main:\n    decide_next_action: { policy: grpah }\n",
                "'grpah' is not one of ['rule', 'graph', 'llm']",
            ),
            (
                "source-typo",
                "trees:\n  main:\n    parse_order: { source: LLM }\n",
                "'LLM' is not one of",
            ),
        ],
    );
    // A key and every choice pass.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("ok.yaml");
    std::fs::write(
        &p,
        "trees:\n  main:\n    sequence:\n      - decide_next_action: { policy: \"{mine}\" }\n      - decide_next_action: { policy: graph }\n      - parse_order: { source: llm }\n",
    )
    .unwrap();
    let (ok, text) = validate(&[p]);
    assert!(ok, "{text}");
}

const WORLD: &str = "sim/worlds/world.schema.json";

/// A small valid world to break one way at a time.
fn world(replace: (&str, &str)) -> String {
    let base = std::fs::read_to_string(repo("tests/worlds/valid-minimal.yaml")).unwrap();
    assert!(
        base.contains(replace.0),
        "valid-minimal.yaml has no `{}`",
        replace.0
    );
    base.replacen(replace.0, replace.1, 1)
}

#[test]
fn world_schema_passes_shipped_worlds_and_flags_one_error_per_mistake() {
    let (ok, text) = validate_with(
        WORLD,
        &[
            repo("sim/worlds/mall.yaml"),
            repo("tests/worlds/valid-minimal.yaml"),
            repo("tests/worlds/valid-thin-walls.yaml"),
        ],
    );
    assert!(ok, "{text}");
    // A generated world passes too.
    let dir = tempfile::tempdir().unwrap();
    let gen = dir.path().join("grid.yaml");
    let o = Command::new(env!("CARGO_BIN_EXE_canopy"))
        .args([
            "world", "gen", "--rows", "3", "--cols", "3", "--seed", "4", "--out",
        ])
        .arg(&gen)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (ok, text) = validate_with(WORLD, &[gen]);
    assert!(ok, "{text}");

    let cases = [
        (
            "top-typo",
            world(("pickup:", "pikcup: {min: [0, 0], max: [1, 1]}\npickup:")),
            "'pikcup' was unexpected",
        ),
        (
            "store-type",
            world(("type: cafe", "type: caffe")),
            "'caffe' is not one of",
        ),
        (
            "inventory-item",
            world(("inventory: {", "inventory: { burger: 1, ")),
            "'burger' is not one of",
        ),
        (
            "fault-range",
            world(("arena:", "faults: { tag_dropout: 1.5 }\narena:")),
            "1.5 is greater than the maximum of 1",
        ),
        (
            "fault-name",
            world(("arena:", "faults: { tag_droput: 0.1 }\narena:")),
            "'tag_droput' was unexpected",
        ),
        (
            "heading",
            world(("heading: ", "heading: NE #")),
            "'NE' is not one of",
        ),
        (
            "robot-key",
            world(("arena:", "robot: { max_speed: 1 }\narena:")),
            "'max_speed' was unexpected",
        ),
    ];
    let cases: Vec<(&str, &str, &str)> =
        cases.iter().map(|(a, b, c)| (*a, b.as_str(), *c)).collect();
    one_error_each(WORLD, &cases);
}

const SCENARIO: &str = "tests/scenarios/scenario.schema.json";

#[test]
fn scenario_schema_passes_shipped_scenarios_and_flags_one_error_per_mistake() {
    let shipped: Vec<PathBuf> = [
        "shopping-mission",
        "main-controller-gate",
        "main-controller-pickup",
        "main-controller-recovery",
        "main-controller-store",
        "explore-mission",
        "fetch-one",
    ]
    .iter()
    .map(|n| repo(&format!("tests/scenarios/{n}.yaml")))
    .collect();
    let (ok, text) = validate_with(SCENARIO, &shipped);
    assert!(ok, "{text}");
    one_error_each(
        SCENARIO,
        &[
            ("top-typo", "substitue: []\n", "'substitue' was unexpected"),
            (
                "status-typo",
                "expect: { status: succes }\n",
                "'succes' is not one of",
            ),
            (
                "leaf-typo",
                "substitute:\n  - match: { leaf: tag_aproach }\n    script: [success]\n",
                "'tag_aproach' is not one of",
            ),
            (
                "script-word",
                "substitute:\n  - match: { leaf: pickup }\n    script: [sucess]\n",
                "'sucess' is not one of",
            ),
            (
                "match-both",
                "substitute:\n  - match: { leaf: pickup, path: a }\n    script: [success]\n",
                "has too many properties",
            ),
            (
                "expect-typo",
                "expect: { reachd: [a] }\n",
                "'reachd' was unexpected",
            ),
            ("rate", "rate_hz: 0\n", "less than the minimum"),
        ],
    );
}

/// The generic schema checks a subtree name's form only (it cannot know a
/// project's trees); `canopy schema --for FILE` knows them, and `canopy
/// check` catches the typo either way.
#[test]
fn subtree_typos_caught_by_the_project_schema_and_by_check() {
    let dir = tempfile::tempdir().unwrap();
    let project = dir.path().join("project.schema.json");
    let o = Command::new(env!("CARGO_BIN_EXE_canopy"))
        .args(["schema", "--for", "trees/shopping_mission.yaml", "--out"])
        .arg(&project)
        .current_dir(repo("."))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let project = project.display().to_string();

    let shipped: Vec<PathBuf> = ["shopping_mission", "main_controller"]
        .iter()
        .map(|n| repo(&format!("trees/{n}.yaml")))
        .collect();
    let (ok, text) = validate_with(&project, &shipped);
    assert!(ok, "{text}");

    // A file of the project (it includes main_controller.yaml) with a typo.
    let typo = dir.path().join("typo.yaml");
    std::fs::write(
        &typo,
        format!(
            "include: [\"{}\"]\ntrees:\n  main:\n    sequence:\n      - subtree: main_controler\n      - subtree: {{ tree: approach_tag }}\n",
            repo("trees/main_controller.yaml").display()
        ),
    )
    .unwrap();
    let (ok, text) = validate_with(&project, std::slice::from_ref(&typo));
    let errs: Vec<String> = errors_for(&text, &typo)
        .iter()
        .map(|s| s.to_string())
        .collect();
    // The generic schema cannot tell; check can, with a suggestion.
    let (generic_ok, generic) = validate(std::slice::from_ref(&typo));
    let check = Command::new(env!("CARGO_BIN_EXE_canopy"))
        .args(["check", "--format", "json"])
        .arg(&typo)
        .output()
        .unwrap();
    assert!(!ok, "{text}");
    assert_eq!(errs.len(), 1, "{errs:?}");
    assert!(
        errs[0].contains("'main_controler' is not one of"),
        "{}",
        errs[0]
    );
    assert!(
        generic_ok,
        "the generic schema only checks the form: {generic}"
    );
    assert_eq!(check.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_slice(&check.stdout).unwrap();
    let d = &v["files"][0]["diagnostics"][0];
    assert_eq!(d["code"], "undefined-subtree", "{v}");
    assert_eq!(d["help"], "did you mean `main_controller`?", "{v}");

    // A missing file is a clear error, exit 2.
    let o = Command::new(env!("CARGO_BIN_EXE_canopy"))
        .args(["schema", "--for", "no/such.yaml"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no/such.yaml"));
}
