//! JSON Schema (draft-07, what the YAML language server reads best) of the
//! tree language, generated from the registry: editors complete kinds,
//! leaf types, parameters and ports, and flag wrong types and ranges.
//!
//! The schema checks shape, not everything the loader checks (subtree
//! names, cycles, blackboard types): `canopy check` stays the authority.
//!
//! Every choice between forms is an `if`/`then`/`else` on what the value
//! is (the node's single key, a list or a mapping, a `"{key}"` or a
//! literal), never an `anyOf` of alternatives, so a generic validator
//! reports one error where the problem is, not one per alternative, and an
//! editor offers each kind once.

use crate::docs::{dir_name, param_range};
use crate::ir::{Arity, ControlDefault, ControlParamType, ControlSpec, Value, CONTROLS};
use crate::registry::{NodeSpec, ParamType, PortDir, PortSpec, Registry};
use serde_json::{json, Map, Value as J};

/// The `$id` of the generated schema.
pub const SCHEMA_ID: &str = "urn:canopy:tree-language";

fn r(name: &str) -> J {
    json!({ "$ref": format!("#/definitions/{name}") })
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

/// `{ "type": ty }` with the bounds that are given.
fn bounded(ty: &str, min: Option<J>, max: Option<J>) -> J {
    let mut m = json!({ "type": ty });
    if let Some(a) = min {
        m["minimum"] = a;
    }
    if let Some(b) = max {
        m["maximum"] = b;
    }
    m
}

fn param_schema(ty: &ParamType) -> J {
    match ty {
        ParamType::Bool => json!({ "type": "boolean" }),
        ParamType::Int { min, max } => bounded("integer", min.map(J::from), max.map(J::from)),
        ParamType::Float { min, max } => bounded("number", min.map(J::from), max.map(J::from)),
        ParamType::Str { choices } => match choices {
            Some(c) => json!({ "type": "string", "enum": c }),
            None => json!({ "type": "string" }),
        },
    }
}

/// The literal form of a port type: number, integer, boolean, string.
fn literal_schema(type_name: &str) -> J {
    match type_name {
        "f64" | "f32" => json!({ "type": "number" }),
        "i64" | "u32" | "u64" | "usize" | "i32" => json!({ "type": "integer" }),
        "bool" => json!({ "type": "boolean" }),
        "String" => json!({ "type": "string" }),
        _ => json!({ "type": ["string", "number", "boolean"] }),
    }
}

/// `if` the value is a string in braces `then` a key, `else` `other`.
fn key_or(other: J) -> J {
    json!({
        "if": { "type": "string", "pattern": "^\\{" },
        "then": r("key"),
        "else": other,
    })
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
        // A string starting with a brace is always read as a key.
        let mut literal = literal_schema(p.ty.name);
        if !p.choices.is_empty() {
            literal["enum"] = json!(p.choices);
        }
        let mut s = key_or(literal);
        s["description"] = json!(description);
        s
    } else {
        json!({ "description": description, "allOf": [r("key")] })
    }
}

/// The list-or-mapping form of a composite.
fn composite(c: &ControlSpec, min: usize, max: Option<usize>) -> J {
    let (keyword, doc, extra) = (c.keyword, c.doc, control_params(c));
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
            "description": doc,
            "if": { "type": "array" },
            "then": list,
            "else": { "type": "object", "properties": props, "required": ["children"], "additionalProperties": false },
        }),
    )
}

fn decorator(c: &ControlSpec) -> J {
    let (keyword, doc, extra) = (c.keyword, c.doc, control_params(c));
    let mut props = Map::new();
    props.insert("name".into(), r("name"));
    props.insert("child".into(), r("node"));
    props.extend(extra);
    let mut req = vec![json!("child")];
    req.extend(required_params(c));
    single_key(
        keyword,
        json!({
            "description": doc,
            "type": "object",
            "properties": props,
            "required": req,
            "additionalProperties": false,
        }),
    )
}

/// The schema of a control kind's parameter.
fn control_param_schema(ty: ControlParamType) -> J {
    match ty {
        ControlParamType::Count | ControlParamType::Threshold => {
            json!({ "type": "integer", "minimum": 1 })
        }
        ControlParamType::Seconds { zero_ok: false } => {
            json!({ "type": "number", "exclusiveMinimum": 0 })
        }
        ControlParamType::Seconds { zero_ok: true } => json!({ "type": "number", "minimum": 0 }),
    }
}

fn control_params(c: &ControlSpec) -> Map<String, J> {
    c.params
        .iter()
        .map(|p| (p.name.to_string(), control_param_schema(p.ty)))
        .collect()
}

fn required_params(c: &ControlSpec) -> impl Iterator<Item = J> {
    c.params
        .iter()
        .filter(|p| p.default == ControlDefault::Required)
        .map(|p| json!(p.name))
}

/// `{ "<keyword>": ... }` for one control kind, from its arity and
/// parameters.
fn control_schema(c: &ControlSpec) -> J {
    let kw = c.keyword;
    match c.arity {
        Arity::Children { min, max, .. } => composite(c, min, max),
        Arity::Child { bare: false } => decorator(c),
        Arity::Child { bare: true } => single_key(
            kw,
            json!({
                "description": c.doc,
                // `{child: X}` / `{name: n, child: X}`, else the child itself.
                "if": { "type": "object", "anyOf": [{ "required": ["child"] }, { "required": ["name"] }] },
                "then": decorator(c)["properties"][kw].clone(),
                "else": r("node"),
            }),
        ),
        Arity::Leaf => {
            let mut props = Map::new();
            props.insert("name".into(), r("name"));
            props.extend(control_params(c));
            single_key(
                kw,
                json!({
                    "description": c.doc,
                    "type": "object",
                    "properties": props,
                    "required": required_params(c).collect::<Vec<_>>(),
                    "additionalProperties": false,
                }),
            )
        }
        Arity::Tree => single_key(
            kw,
            json!({
                "description": c.doc,
                "if": { "type": "string" },
                "then": r("subtree_name"),
                "else": {
                    "type": "object",
                    "properties": {
                        "name": r("name"),
                        "tree": r("subtree_name"),
                        "ports": {
                            "type": "object",
                            "additionalProperties": { "type": ["string", "number", "boolean"] },
                        },
                    },
                    "required": ["tree"],
                    "additionalProperties": false,
                },
            }),
        ),
    }
}

fn props(entries: &[(&str, J)]) -> Map<String, J> {
    entries
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect()
}

/// The definitions every tree file's schema shares: names, keys, the
/// long form of a tree.
fn shared_definitions(defs: &mut Map<String, J>, trees: Option<&[String]>) {
    defs.insert(
        "tree_name".into(),
        json!({
            "description": "The name of a tree of this file or an included one.",
            "type": "string",
            "pattern": "^[A-Za-z_][A-Za-z0-9_]*$",
        }),
    );
    let mut subtree_name = json!({
        "description": "The tree a subtree runs: one defined in this file or an included one (`canopy check` checks it).",
        "allOf": [r("tree_name")],
    });
    if let Some(names) = trees {
        subtree_name["enum"] = json!(names);
        subtree_name["description"] =
            json!("The tree a subtree runs: one of the project's trees (`canopy schema --for`).");
    }
    defs.insert("subtree_name".into(), subtree_name);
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
        json!({
            "description": "A name shown in node paths and traces (not empty, no `>` or `/`).",
            "type": ["string", "number"],
            "minLength": 1,
            "pattern": "^[^>/]*$",
        }),
    );
    defs.insert(
        "tree".into(),
        json!({
            // The long form has `root` or `on_finish`; anything else is the root node.
            "if": { "type": "object", "anyOf": [{ "required": ["root"] }, { "required": ["on_finish"] }] },
            "else": r("node"),
            "then": {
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
        }),
    );
}

/// The value schema of a leaf: its parameters and ports.
fn leaf_schema(spec: &NodeSpec) -> J {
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
    if required.is_empty() {
        json!({ "description": spec.doc, "if": { "type": "null" }, "else": args })
    } else {
        let mut a = args;
        a["description"] = json!(spec.doc);
        a
    }
}

/// The JSON Schema of a tree file for `registry`'s leaf types.
pub fn json_schema<C>(registry: &Registry<C>) -> J {
    json_schema_for(registry, None)
}

/// [`json_schema`] for one project: a subtree must name one of `trees`
/// (the trees a project's files define), so an editor flags a misspelt
/// subtree name and offers the real ones. A generic schema cannot know
/// them (they are keys of the file being checked and of its includes);
/// `canopy schema --for FILE` collects them.
pub fn json_schema_for<C>(registry: &Registry<C>, trees: Option<&[String]>) -> J {
    let mut defs = Map::new();
    // (keyword, definition name) of every kind, for the node's dispatch.
    let mut kinds: Vec<(String, String)> = Vec::new();
    let mut add = |name: String, schema: J, defs: &mut Map<String, J>| {
        let keyword = schema["required"][0]
            .as_str()
            .unwrap_or_default()
            .to_string();
        kinds.push((keyword, name.clone()));
        defs.insert(name, schema);
    };

    for c in CONTROLS {
        add(format!("kind_{}", c.keyword), control_schema(c), &mut defs);
    }

    for spec in registry.specs() {
        add(
            format!("leaf_{}", spec.type_name),
            single_key(spec.type_name, leaf_schema(spec)),
            &mut defs,
        );
    }

    // One key, its kind, chosen from the known ones (a typo is one error,
    // at the key); the kind's own schema then checks the value.
    let names: Vec<&str> = kinds.iter().map(|(k, _)| k.as_str()).collect();
    let dispatch: Vec<J> = kinds
        .iter()
        .map(|(k, def)| json!({ "if": { "required": [k] }, "then": r(def) }))
        .collect();
    defs.insert(
        "node".into(),
        json!({
            "description": "A node: a mapping with exactly one key, its kind (a control kind or a leaf type).",
            "type": "object",
            "minProperties": 1,
            "maxProperties": 1,
            "propertyNames": { "enum": names },
            "allOf": dispatch,
        }),
    );
    shared_definitions(&mut defs, trees);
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
                "minProperties": 1,
                "propertyNames": r("tree_name"),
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
    pretty(&json_schema(registry))
}

fn pretty(v: &J) -> String {
    let mut s = serde_json::to_string_pretty(v).unwrap_or_default();
    s.push('\n');
    s
}

/// The `$id` of the scenario schema.
pub const SCENARIO_SCHEMA_ID: &str = "urn:canopy:scenario";

/// The JSON Schema of a scenario file (`canopy test`, docs/scenarios.md),
/// from the keys and status words the scenario parser accepts and
/// `registry`'s leaf types (for `match: { leaf: ... }`).
///
/// The schema offers the status words in lower case (the parser also
/// accepts other cases). Whether a `path` names a leaf of the tree and a
/// `writes` key a port or entry, only `canopy test` can tell.
pub fn scenario_schema<C>(registry: &Registry<C>) -> J {
    use crate::scenario::{
        EXPECT_KEYS, FINAL_WORDS, MATCH_KEYS, MIN_RATE_HZ, STATUS_WORDS, SUBSTITUTE_KEYS,
        TOP_LEVEL_KEYS,
    };
    let leaves: Vec<&str> = registry.specs().map(|s| s.type_name).collect();
    let strings = json!({ "type": "array", "items": { "type": "string", "minLength": 1 } });
    let ticks = json!({ "type": "integer", "minimum": 0 });
    let entries = json!({ "type": ["object", "null"] });
    let described = |keys: &[&str], mut p: Map<String, J>| -> Map<String, J> {
        // Every key the parser knows has a schema; a new key without one
        // still validates (as anything) rather than being refused.
        for k in keys {
            p.entry(k.to_string()).or_insert(json!({}));
        }
        p
    };
    let matcher = json!({
        "description": "Which leaves: `path` (a node path, exact or a unique ` > `-suffix) or `leaf` (every leaf of a type), not both.",
        "type": "object",
        "properties": described(MATCH_KEYS, props(&[
            ("path", json!({ "type": "string", "minLength": 1 })),
            ("leaf", json!({ "enum": leaves })),
        ])),
        "minProperties": 1,
        "maxProperties": 1,
        "additionalProperties": false,
    });
    let substitution = json!({
        "description": "A leaf replaced by a script: `script` (one status per tick) or `running_for` ticks then `then`.",
        "type": "object",
        "properties": described(SUBSTITUTE_KEYS, props(&[
            ("match", matcher),
            ("script", json!({ "type": "array", "minItems": 1, "items": { "enum": STATUS_WORDS } })),
            ("running_for", json!({ "type": "integer", "minimum": 0, "maximum": u32::MAX })),
            ("then", json!({ "enum": ["success", "failure"], "default": "success" })),
            ("writes", json!({ "description": "Written when the leaf finishes: port names or blackboard keys.", "type": "object" })),
        ])),
        "required": ["match"],
        "additionalProperties": false,
    });
    let expect = json!({
        "description": "What must hold when the run ends.",
        "type": "object",
        "properties": described(EXPECT_KEYS, props(&[
            ("status", json!({ "description": "The root's final status (`error`: a tick raised an error).", "enum": FINAL_WORDS })),
            ("reached", strings.clone()),
            ("not_reached", strings.clone()),
            ("halted", strings.clone()),
            ("not_halted", strings),
            ("ticks_at_most", ticks.clone()),
            ("ticks_at_least", ticks),
            ("blackboard", json!({ "description": "Final blackboard entries (JSON values).", "type": "object" })),
        ])),
        "additionalProperties": false,
    });
    json!({
        "$schema": "http://json-schema.org/draft-07/schema#",
        "$id": SCENARIO_SCHEMA_ID,
        "title": "canopy scenario file",
        "description": "Scripted leaf outcomes and expectations for `canopy test` (docs/scenarios.md).",
        "type": "object",
        "properties": described(TOP_LEVEL_KEYS, props(&[
            ("tree", json!({ "description": "The tree to tick (default: the file's main tree).", "type": "string", "minLength": 1 })),
            ("rate_hz", json!({ "type": "number", "minimum": MIN_RATE_HZ, "maximum": 10_000.0, "default": 20.0 })),
            ("max_ticks", json!({ "type": "integer", "minimum": 1 })),
            ("max_time", json!({ "type": "number", "minimum": 0, "maximum": 1e9 })),
            ("seed", json!({ "type": "integer", "minimum": 0, "default": 0 })),
            ("blackboard", json!({ "description": "Entries set before the first tick, after the ones `canopy run` seeds.", "allOf": [entries] })),
            ("substitute", json!({ "type": "array", "items": substitution })),
            ("expect", expect),
        ])),
        "additionalProperties": false,
    })
}

/// [`scenario_schema`] pretty-printed with a trailing newline.
pub fn scenario_schema_text<C>(registry: &Registry<C>) -> String {
    let mut s = serde_json::to_string_pretty(&scenario_schema(registry)).unwrap_or_default();
    s.push('\n');
    s
}
