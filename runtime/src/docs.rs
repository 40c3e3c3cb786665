//! The generated tree-language reference (Markdown): every control kind
//! and every registered leaf with its parameters and ports. `canopy nodes`
//! prints it; `docs/tree-language.md` carries it between markers, checked
//! by a test so it cannot go stale.

use crate::ir::Value;
use crate::registry::{LeafCategory, ParamType, PortDir, Registry};

/// The marker lines around the generated section of
/// `docs/tree-language.md`.
pub const BEGIN_MARKER: &str = "<!-- BEGIN GENERATED: `canopy nodes` -->";
pub const END_MARKER: &str = "<!-- END GENERATED -->";

/// One control or decorator kind, for docs and schema.
#[derive(Clone, Copy, Debug)]
pub struct ControlDoc {
    pub keyword: &'static str,
    /// How it is written.
    pub form: &'static str,
    /// What it does.
    pub doc: &'static str,
}

/// Every control and decorator kind, in the order the docs list them.
pub const CONTROL_DOCS: &[ControlDoc] = &[
    ControlDoc {
        keyword: "sequence",
        form: "`sequence: [child, ...]` or `{ name, children }`",
        doc: "Ticks children in order; fails at the first failure, succeeds when all succeed. A running child is resumed on the next tick (earlier children are not re-ticked).",
    },
    ControlDoc {
        keyword: "reactive_sequence",
        form: "`reactive_sequence: [child, ...]` or `{ name, children }`",
        doc: "Like `sequence`, but re-ticks every child from the first on each tick; a child that fails halts the running one.",
    },
    ControlDoc {
        keyword: "fallback",
        form: "`fallback: [child, ...]` or `{ name, children }`",
        doc: "Ticks children in order until one succeeds; fails when all fail. A running child is resumed on the next tick.",
    },
    ControlDoc {
        keyword: "reactive_fallback",
        form: "`reactive_fallback: [child, ...]` or `{ name, children }`",
        doc: "Like `fallback`, but re-ticks from the first child on each tick; a higher-priority child that succeeds halts the running one.",
    },
    ControlDoc {
        keyword: "parallel",
        form: "`parallel: { success_threshold: N, failure_threshold: M, children: [...] }` (or a plain list)",
        doc: "Ticks all children each tick; succeeds once N succeeded (default: all), fails once M failed (default: 1); the others are halted. Thresholds are 1..=number of children.",
    },
    ControlDoc {
        keyword: "inverter",
        form: "`inverter: <child>` or `{ child, name }`",
        doc: "Success becomes Failure and Failure becomes Success; Running stays.",
    },
    ControlDoc {
        keyword: "force_success",
        form: "`force_success: <child>` or `{ child, name }`",
        doc: "Success once the child finishes, whatever its result.",
    },
    ControlDoc {
        keyword: "force_failure",
        form: "`force_failure: <child>` or `{ child, name }`",
        doc: "Failure once the child finishes, whatever its result.",
    },
    ControlDoc {
        keyword: "timeout",
        form: "`timeout: { seconds: S, child }`",
        doc: "Fails, halting the child, once the child has been running S seconds (S > 0) of tree time.",
    },
    ControlDoc {
        keyword: "retry",
        form: "`retry: { attempts: N, child }`",
        doc: "Re-runs a failing child up to N times in all (N >= 1); fails when the last attempt fails.",
    },
    ControlDoc {
        keyword: "repeat",
        form: "`repeat: { count: N, child }` (`count` optional: forever)",
        doc: "Re-runs a succeeding child N times in all (N >= 1), or forever; fails as soon as the child fails.",
    },
    ControlDoc {
        keyword: "wait",
        form: "`wait: { seconds: S }`",
        doc: "Running for S seconds of tree time (S >= 0), then Success.",
    },
    ControlDoc {
        keyword: "if_then_else",
        form: "`if_then_else: [condition, then, else]` (else optional)",
        doc: "Ticks the condition; then the then-branch on Success, the else-branch (or Failure) on Failure.",
    },
    ControlDoc {
        keyword: "subtree",
        form: "`subtree: NAME` or `{ tree: NAME, ports: { key: \"{parent_key}\" | literal } }`",
        doc: "Runs the tree NAME in place. `ports` renames the subtree's blackboard keys to the parent's (or gives input ports a literal); keys not listed are shared under the same name.",
    },
];

/// A literal as written in a tree file.
pub fn value_text(v: &Value) -> String {
    match v {
        Value::Bool(b) => b.to_string(),
        Value::Int(i) => i.to_string(),
        Value::Float(f) => format!("{f:?}"),
        Value::Str(s) => format!("\"{s}\""),
    }
}

/// `float`, `integer`, ... for tables.
pub fn param_type_name(t: &ParamType) -> &'static str {
    match t {
        ParamType::Bool => "bool",
        ParamType::Int { .. } => "integer",
        ParamType::Float { .. } => "float",
        ParamType::Str { .. } => "string",
    }
}

/// The admissible values of a parameter type, e.g. `0.0 ..= 2.0`, `≥ 1`,
/// `` `fast` \| `slow` ``; empty when unrestricted.
pub fn param_range(t: &ParamType) -> String {
    fn bounds<T: std::fmt::Debug>(min: &Option<T>, max: &Option<T>) -> String {
        match (min, max) {
            (Some(a), Some(b)) => format!("{a:?} ..= {b:?}"),
            (Some(a), None) => format!(">= {a:?}"),
            (None, Some(b)) => format!("<= {b:?}"),
            (None, None) => String::new(),
        }
    }
    match t {
        ParamType::Bool => String::new(),
        ParamType::Int { min, max } => bounds(min, max),
        ParamType::Float { min, max } => bounds(min, max),
        ParamType::Str { choices } => choices
            .map(|c| {
                c.iter()
                    .map(|s| format!("`{s}`"))
                    .collect::<Vec<_>>()
                    .join(" \\| ")
            })
            .unwrap_or_default(),
    }
}

pub fn dir_name(d: PortDir) -> &'static str {
    match d {
        PortDir::In => "in",
        PortDir::Out => "out",
        PortDir::InOut => "inout",
    }
}

fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// The reference: control kinds, then every leaf type, sorted by name.
pub fn markdown<C>(registry: &Registry<C>) -> String {
    let mut out = String::new();
    out.push_str("## Control and decorator kinds\n\n");
    out.push_str("| kind | written as | what it does |\n|---|---|---|\n");
    for c in CONTROL_DOCS {
        out.push_str(&format!(
            "| `{}` | {} | {} |\n",
            c.keyword,
            cell(c.form),
            cell(c.doc)
        ));
    }
    out.push_str("\nEvery node also accepts `name: \"...\"`, shown in node paths and traces.\n");
    out.push_str("\n## Leaf types\n");
    for spec in registry.specs() {
        let cat = match spec.category {
            LeafCategory::Action => "action",
            LeafCategory::Condition => "condition",
        };
        out.push_str(&format!(
            "\n### `{}` ({cat})\n\n{}\n",
            spec.type_name, spec.doc
        ));
        if spec.params.is_empty() && spec.ports.is_empty() {
            out.push_str(&format!(
                "\nNo parameters or ports: write `{}: {{}}`.\n",
                spec.type_name
            ));
            continue;
        }
        if !spec.params.is_empty() {
            out.push_str(
                "\n| parameter | type | default | range | description |\n|---|---|---|---|---|\n",
            );
            for p in &spec.params {
                let default = match &p.default {
                    Some(v) => format!("`{}`", value_text(v)),
                    None => "**required**".to_string(),
                };
                out.push_str(&format!(
                    "| `{}` | {} | {} | {} | {} |\n",
                    p.name,
                    param_type_name(&p.ty),
                    default,
                    param_range(&p.ty),
                    cell(p.doc)
                ));
            }
        }
        if !spec.ports.is_empty() {
            out.push_str(
                "\n| port | direction | type | when unbound | description |\n|---|---|---|---|---|\n",
            );
            for p in &spec.ports {
                let unbound = if p.required {
                    "**required**".to_string()
                } else if let Some(k) = p.default_key {
                    format!("`\"{{{k}}}\"`")
                } else {
                    "unbound".to_string()
                };
                let literal = if p.dir == PortDir::In && p.ty.from_literal.is_some() {
                    " (or a literal)"
                } else {
                    ""
                };
                out.push_str(&format!(
                    "| `{}` | {} | `{}`{literal} | {unbound} | {} |\n",
                    p.name,
                    dir_name(p.dir),
                    p.ty.name,
                    cell(p.doc)
                ));
            }
        }
    }
    out
}

/// Replaces the text between [`BEGIN_MARKER`] and [`END_MARKER`] in `doc`
/// with `generated`; `None` when the markers are missing or out of order.
pub fn splice(doc: &str, generated: &str) -> Option<String> {
    let b = doc.find(BEGIN_MARKER)? + BEGIN_MARKER.len();
    let e = doc[b..].find(END_MARKER)? + b;
    Some(format!(
        "{}\n\n{}\n{}",
        &doc[..b],
        generated.trim_end(),
        &doc[e..]
    ))
}

/// The generated section of `doc` as it stands (for staleness checks).
pub fn generated_section(doc: &str) -> Option<&str> {
    let b = doc.find(BEGIN_MARKER)? + BEGIN_MARKER.len();
    let e = doc[b..].find(END_MARKER)? + b;
    Some(doc[b..e].trim())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::loader::CONTROL_KINDS;

    #[test]
    fn every_control_kind_is_documented() {
        let documented: Vec<&str> = CONTROL_DOCS.iter().map(|c| c.keyword).collect();
        assert_eq!(documented, CONTROL_KINDS);
    }

    #[test]
    fn splice_round_trips() {
        let doc = format!("# T\n\nintro\n\n{BEGIN_MARKER}\nold\n{END_MARKER}\n\ntail\n");
        let new = splice(&doc, "new text\n").unwrap();
        assert_eq!(generated_section(&new), Some("new text"));
        assert!(new.starts_with("# T\n\nintro\n\n"));
        assert!(new.ends_with(&format!("{END_MARKER}\n\ntail\n")));
        assert_eq!(splice(&new, "new text"), Some(new.clone()));
        assert!(splice("no markers", "x").is_none());
    }

    #[test]
    fn ranges_and_values() {
        assert_eq!(
            param_range(&ParamType::Float {
                min: Some(0.0),
                max: Some(2.0)
            }),
            "0.0 ..= 2.0"
        );
        assert_eq!(
            param_range(&ParamType::Int {
                min: Some(1),
                max: None
            }),
            ">= 1"
        );
        assert_eq!(
            param_range(&ParamType::Str {
                choices: Some(&["a", "b"])
            }),
            "`a` \\| `b`"
        );
        assert_eq!(value_text(&Value::Float(1.0)), "1.0");
        assert_eq!(value_text(&Value::Str("x".into())), "\"x\"");
    }
}
