//! JSON Schema (draft-07, what the YAML language server reads best) of the
//! tree language, generated from the registry: editors complete kinds,
//! leaf types, parameters and ports, and flag wrong types and ranges.
//!
//! The schema checks shape, not everything the loader checks (subtree
//! names, cycles, blackboard types): `canopy check` stays the authority.

use crate::docs::{dir_name, param_range, CONTROL_DOCS};
use crate::ir::Value;
use crate::registry::{ParamType, PortDir, PortSpec, Registry};
use serde_json::{json, Map, Value as J};

/// The `$id` of the generated schema.
pub const SCHEMA_ID: &str = "urn:canopy:tree-language";

fn r(name: &str) -> J {
    json!({ "$ref": format!("#/definitions/{name}") })
}

fn doc_of(keyword: &str) -> String {
    CONTROL_DOCS
        .iter()
        .find(|c| c.keyword == keyword)
        .map(|c| c.doc.to_string())
        .unwrap_or_default()
}

/// `{ "<keyword>": <value schema> }` with that one key required.
fn single_key(keyword: &str, value: J) -> J {
    let mut props = Map::new();
    props.insert(keyword.to_string(), value);
    json!({
        "type": "object",
        "properties": props,
        "required": [keyword],
        "additionalProperties": false,
    })
}

fn json_value(v: &Value) -> J {
    match v {
        Value::Bool(b) => json!(b),
        Value::Int(i) => json!(i),
        Value::Float(f) => json!(f),
        Value::Str(s) => json!(s),
    }
}

fn param_schema(ty: &ParamType) -> J {
    match ty {
        ParamType::Bool => json!({ "type": "boolean" }),
        ParamType::Int { min, max } => {
            let mut m = json!({ "type": "integer" });
            if let Some(a) = min {
                m["minimum"] = json!(a);
            }
            if let Some(b) = max {
                m["maximum"] = json!(b);
            }
            m
        }
        ParamType::Float { min, max } => {
            let mut m = json!({ "type": "number" });
            if let Some(a) = min {
                m["minimum"] = json!(a);
            }
            if let Some(b) = max {
                m["maximum"] = json!(b);
            }
            m
        }
        ParamType::Str { choices } => match choices {
            Some(c) => json!({ "type": "string", "enum": c }),
            None => json!({ "type": "string" }),
        },
    }
}

fn port_schema(p: &PortSpec) -> J {
    let unbound = match (p.required, p.default_key) {
        (true, _) => "required".to_string(),
        (false, Some(k)) => format!("default \"{{{k}}}\""),
        (false, None) => "optional".to_string(),
    };
    let description = format!(
        "{} ({} port, {}, {unbound})",
        p.doc,
        dir_name(p.dir),
        p.ty.name
    );
    if p.dir == PortDir::In && p.ty.from_literal.is_some() {
        json!({
            "description": description,
            // A string in braces is always read as a key, never a literal.
            "anyOf": [r("key"), {
                "type": ["string", "number", "boolean"],
                "not": { "type": "string", "pattern": "^\\{.*\\}$" },
            }],
        })
    } else {
        json!({ "description": description, "allOf": [r("key")] })
    }
}

/// The list-or-mapping form of a composite.
fn composite(keyword: &str, extra: Map<String, J>, min: u64, max: Option<u64>) -> J {
    let mut list = json!({ "type": "array", "items": r("node"), "minItems": min });
    if let Some(m) = max {
        list["maxItems"] = json!(m);
    }
    let mut props = Map::new();
    props.insert("name".into(), r("name"));
    props.insert("children".into(), list.clone());
    props.extend(extra);
    single_key(
        keyword,
        json!({
            "description": doc_of(keyword),
            "anyOf": [
                list,
                { "type": "object", "properties": props, "required": ["children"], "additionalProperties": false },
            ],
        }),
    )
}

fn decorator(keyword: &str, extra: Map<String, J>, required: &[&str]) -> J {
    let mut props = Map::new();
    props.insert("name".into(), r("name"));
    props.insert("child".into(), r("node"));
    props.extend(extra);
    let mut req = vec![json!("child")];
    req.extend(required.iter().map(|s| json!(s)));
    single_key(
        keyword,
        json!({
            "description": doc_of(keyword),
            "type": "object",
            "properties": props,
            "required": req,
            "additionalProperties": false,
        }),
    )
}

fn props(entries: &[(&str, J)]) -> Map<String, J> {
    entries
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect()
}

/// The JSON Schema of a tree file for `registry`'s leaf types.
pub fn json_schema<C>(registry: &Registry<C>) -> J {
    let mut defs = Map::new();
    let mut kinds = Vec::new();
    let mut add = |name: String, schema: J, defs: &mut Map<String, J>| {
        kinds.push(r(&name));
        defs.insert(name, schema);
    };

    for kw in [
        "sequence",
        "reactive_sequence",
        "fallback",
        "reactive_fallback",
    ] {
        add(
            format!("kind_{kw}"),
            composite(kw, Map::new(), 1, None),
            &mut defs,
        );
    }
    let threshold = json!({ "type": "integer", "minimum": 1 });
    add(
        "kind_parallel".into(),
        composite(
            "parallel",
            props(&[
                ("success_threshold", threshold.clone()),
                ("failure_threshold", threshold),
            ]),
            1,
            None,
        ),
        &mut defs,
    );
    for kw in ["inverter", "force_success", "force_failure"] {
        let wrapped = decorator(kw, Map::new(), &[]);
        let direct = r("node");
        add(
            format!("kind_{kw}"),
            single_key(
                kw,
                json!({
                    "description": doc_of(kw),
                    "anyOf": [wrapped["properties"][kw].clone(), direct],
                }),
            ),
            &mut defs,
        );
    }
    add(
        "kind_timeout".into(),
        decorator(
            "timeout",
            props(&[(
                "seconds",
                json!({ "type": "number", "exclusiveMinimum": 0 }),
            )]),
            &["seconds"],
        ),
        &mut defs,
    );
    add(
        "kind_retry".into(),
        decorator(
            "retry",
            props(&[("attempts", json!({ "type": "integer", "minimum": 1 }))]),
            &["attempts"],
        ),
        &mut defs,
    );
    add(
        "kind_repeat".into(),
        decorator(
            "repeat",
            props(&[("count", json!({ "type": "integer", "minimum": 1 }))]),
            &[],
        ),
        &mut defs,
    );
    add(
        "kind_wait".into(),
        single_key(
            "wait",
            json!({
                "description": doc_of("wait"),
                "type": "object",
                "properties": { "name": r("name"), "seconds": { "type": "number", "minimum": 0 } },
                "required": ["seconds"],
                "additionalProperties": false,
            }),
        ),
        &mut defs,
    );
    add(
        "kind_if_then_else".into(),
        composite("if_then_else", Map::new(), 2, Some(3)),
        &mut defs,
    );
    add(
        "kind_subtree".into(),
        single_key(
            "subtree",
            json!({
                "description": doc_of("subtree"),
                "anyOf": [
                    { "type": "string" },
                    {
                        "type": "object",
                        "properties": {
                            "name": r("name"),
                            "tree": { "type": "string" },
                            "ports": {
                                "type": "object",
                                "additionalProperties": { "type": ["string", "number", "boolean"] },
                            },
                        },
                        "required": ["tree"],
                        "additionalProperties": false,
                    },
                ],
            }),
        ),
        &mut defs,
    );

    for spec in registry.specs() {
        let mut p = Map::new();
        p.insert("name".into(), r("name"));
        let mut required = Vec::new();
        for param in &spec.params {
            let mut s = param_schema(&param.ty);
            let range = param_range(&param.ty);
            let mut description = param.doc.to_string();
            if !range.is_empty() {
                description.push_str(&format!(" ({})", range.replace("\\|", "|")));
            }
            s["description"] = json!(description);
            match &param.default {
                Some(d) => s["default"] = json_value(d),
                None => required.push(json!(param.name)),
            }
            p.insert(param.name.to_string(), s);
        }
        for port in &spec.ports {
            if port.required {
                required.push(json!(port.name));
            }
            p.insert(port.name.to_string(), port_schema(port));
        }
        let args = json!({
            "type": "object",
            "properties": p,
            "required": required,
            "additionalProperties": false,
        });
        // `leaf: {}` and `leaf:` (null) both mean "no arguments".
        let value = if required.is_empty() {
            json!({ "description": spec.doc, "anyOf": [args, { "type": "null" }] })
        } else {
            let mut a = args;
            a["description"] = json!(spec.doc);
            a
        };
        add(
            format!("leaf_{}", spec.type_name),
            single_key(spec.type_name, value),
            &mut defs,
        );
    }

    defs.insert(
        "node".into(),
        json!({
            "description": "A node: a mapping with exactly one key, its kind (a control kind or a leaf type).",
            "anyOf": kinds,
        }),
    );
    defs.insert(
        "key".into(),
        json!({
            "description": "A blackboard key, written \"{name}\".",
            "type": "string",
            "pattern": "^\\{[A-Za-z_][A-Za-z0-9_]*\\}$",
        }),
    );
    defs.insert(
        "name".into(),
        json!({ "description": "A name shown in node paths and traces.", "type": ["string", "number"] }),
    );
    defs.insert(
        "tree".into(),
        json!({
            "anyOf": [
                r("node"),
                {
                    "type": "object",
                    "properties": {
                        "on_finish": {
                            "description": "end: the run ends with the root's status (a mission); restart: the root is ticked again (a controller).",
                            "enum": ["end", "restart"],
                            "default": "end",
                        },
                        "root": r("node"),
                    },
                    "required": ["root"],
                    "additionalProperties": false,
                },
            ],
        }),
    );
    let description = "A canopy tree file: named behavior trees (see `canopy nodes`).";
    json!({
        "$schema": "http://json-schema.org/draft-07/schema#",
        "$id": SCHEMA_ID,
        "title": "canopy tree file",
        "description": description,
        "type": "object",
        "properties": {
            "trees": {
                "description": "The trees of this file, by name.",
                "type": "object",
                "propertyNames": { "pattern": "^[A-Za-z_][A-Za-z0-9_]*$" },
                "additionalProperties": r("tree"),
            },
            "include": {
                "description": "Other tree files (paths relative to this file) whose trees this file may use.",
                "type": "array",
                "items": { "type": "string" },
            },
            "main_tree": {
                "description": "The tree a run starts from (default: `main`, or the only tree).",
                "type": "string",
            },
        },
        "additionalProperties": false,
        "definitions": defs,
    })
}

/// [`json_schema`] as pretty-printed JSON with a trailing newline, the form
/// `canopy schema` prints and `trees/tree-language.schema.json` holds.
pub fn json_schema_text<C>(registry: &Registry<C>) -> String {
    let mut s = serde_json::to_string_pretty(&json_schema(registry)).unwrap_or_default();
    s.push('\n');
    s
}
