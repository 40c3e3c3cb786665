//! The generated JSON Schema is a valid draft-07 schema that accepts every
//! valid case file and rejects the shape errors it can express; the
//! generated reference lists every kind, leaf, parameter and port.

mod loader_support;

use canopy_runtime::{docs, schema};
use std::path::{Path, PathBuf};

fn cases_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/trees")
}

struct Validator {
    schemas: boon::Schemas,
    idx: boon::SchemaIndex,
}

impl Validator {
    fn new() -> Validator {
        let s = schema::json_schema(&loader_support::registry());
        let mut schemas = boon::Schemas::new();
        let mut compiler = boon::Compiler::new();
        compiler.set_default_draft(boon::Draft::V7);
        compiler
            .add_resource("file:///tree-language.schema.json", s)
            .expect("schema resource");
        let idx = compiler
            .compile("file:///tree-language.schema.json", &mut schemas)
            .unwrap_or_else(|e| panic!("schema does not compile: {e:#}"));
        Validator { schemas, idx }
    }

    fn check(&self, file: &str) -> Result<(), String> {
        let text = std::fs::read_to_string(cases_dir().join(file)).expect("case file");
        let yaml: serde_yaml::Value = serde_yaml::from_str(&text).expect("case is YAML");
        let instance = serde_json::to_value(yaml).expect("YAML converts to JSON");
        self.schemas
            .validate(&instance, self.idx)
            .map_err(|e| format!("{e:#}"))
    }

    /// Every case file of `files` passes the schema when `valid`, and is
    /// rejected by it when not.
    fn assert_verdicts(&self, valid: bool, files: &[&str]) {
        for f in files {
            match self.check(f) {
                Err(e) if valid => panic!("{f} rejected by the schema: {e}"),
                Ok(()) if !valid => panic!("{f} passed the schema"),
                _ => {}
            }
        }
    }
}

#[test]
fn schema_accepts_valid_cases() {
    Validator::new().assert_verdicts(
        true,
        &[
            "valid-all-kinds.yaml",
            "valid-subtree-remap.yaml",
            "valid-include.yaml",
            "lib/common.yaml",
        ],
    );
}

#[test]
fn schema_rejects_shape_errors() {
    Validator::new().assert_verdicts(
        false,
        &[
            "invalid-unknown-kind.yaml",
            "invalid-unknown-leaf.yaml",
            "invalid-unknown-param.yaml",
            "invalid-missing-param.yaml",
            "invalid-missing-port.yaml",
            "invalid-param-type.yaml",
            "invalid-param-range.yaml",
            "invalid-param-choice.yaml",
            "invalid-int-param-float.yaml",
            "invalid-output-literal.yaml",
            "invalid-child-count.yaml",
            "invalid-empty-composite.yaml",
            "invalid-decorator-no-child.yaml",
            "invalid-top-level-key.yaml",
            "invalid-unquoted-key.yaml",
            "invalid-bad-key.yaml",
            "invalid-multiple-keys.yaml",
            "invalid-bare-string-node.yaml",
            "invalid-on-finish.yaml",
        ],
    );
}

#[test]
fn schema_carries_registry_details() {
    let s = schema::json_schema(&loader_support::registry());
    let speed = &s["definitions"]["leaf_move_to"]["properties"]["move_to"]["properties"]["speed"];
    assert_eq!(speed["type"], "number");
    assert_eq!(speed["minimum"], 0.0);
    assert_eq!(speed["maximum"], 2.0);
    assert_eq!(speed["default"], 1.0);
    assert_eq!(speed["description"], "Speed, m/s. (0.0 ..= 2.0)");
    let mode = &s["definitions"]["leaf_move_to"]["properties"]["move_to"]["properties"]["mode"];
    assert_eq!(mode["enum"], serde_json::json!(["fast", "slow"]));
    let req = &s["definitions"]["leaf_move_to"]["properties"]["move_to"]["required"];
    assert_eq!(req, &serde_json::json!(["goal"]));
    // Deterministic text.
    let reg = loader_support::registry();
    assert_eq!(
        schema::json_schema_text(&reg),
        schema::json_schema_text(&reg)
    );
}

#[test]
fn reference_lists_everything() {
    let reg = loader_support::registry();
    let md = docs::markdown(&reg);
    for c in canopy_runtime::ir::CONTROLS {
        assert!(
            md.contains(&format!("| `{}` |", c.keyword)),
            "{}",
            c.keyword
        );
    }
    for spec in reg.specs() {
        assert!(md.contains(&format!("### `{}`", spec.type_name)));
        for p in &spec.params {
            assert!(md.contains(&format!("| `{}` |", p.name)), "{}", p.name);
        }
        for p in &spec.ports {
            assert!(md.contains(&format!("| `{}` |", p.name)), "{}", p.name);
        }
    }
    assert!(
        md.contains("| `speed` | float | `1.0` | 0.0 ..= 2.0 | Speed, m/s. |"),
        "{md}"
    );
    assert!(
        md.contains("| `threshold` | float | **required** | 0.0 ..= 1.0 | Confidence threshold. |")
    );
    assert!(md.contains("| `target` | out | `String` | `\"{target}\"` | a test port |"));
    assert!(md.contains("| `goal` | in | `f64` (or a literal) | **required** | a test port |"));
    assert!(md.contains("No parameters or ports: write `ok: {}`."));
}
