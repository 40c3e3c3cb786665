//! The tree-language JSON Schema under a real validator (check-jsonschema,
//! installed by `scripts/setup/jsonschema.sh`): every shipped tree passes,
//! and each kind of mistake gives exactly one error, at the mistake.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// Runs check-jsonschema on `files`; returns (success, stdout + stderr).
fn validate(files: &[PathBuf]) -> (bool, String) {
    let schema = repo("trees/tree-language.schema.json");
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
