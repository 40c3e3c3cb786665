//! The generated tree-language reference (Markdown): every control kind
//! and every registered leaf with its parameters and ports. `canopy nodes`
//! prints it; `docs/tree-language.md` carries it between markers, checked
//! by a test so it cannot go stale.

use crate::ir::{Value, CONTROLS};
use crate::registry::{LeafCategory, ParamType, PortDir, Registry};

/// The marker lines around the generated section of
/// `docs/tree-language.md`.
pub const BEGIN_MARKER: &str = "<!-- BEGIN GENERATED: `canopy nodes` -->";
pub const END_MARKER: &str = "<!-- END GENERATED -->";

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
    for c in CONTROLS {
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
