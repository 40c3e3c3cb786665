//! `canopy nodes`: the tree-language reference generated from the leaf
//! registry: every control kind and leaf type with its parameters and
//! ports, as Markdown (the section `docs/tree-language.md` carries) or JSON.

use canopy_runtime::docs;
use canopy_runtime::registry::{LeafCategory, ParamType, Registry};
use clap::Args;
use serde_json::{json, Value as J};
use std::path::PathBuf;
use std::process::ExitCode;

/// List the registered node types (the tree-language reference).
#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  canopy nodes | less\n  canopy nodes --json | jq '.leaves[].type_name'\n\nExit codes: 0 printed, 2 the Markdown file cannot be updated."
)]
pub struct Cmd {
    /// Print JSON instead of Markdown.
    #[arg(long)]
    pub json: bool,
    /// Rewrite the generated section of this Markdown file (between its
    /// `BEGIN GENERATED` and `END GENERATED` markers) instead of printing.
    #[arg(long, value_name = "FILE", conflicts_with = "json")]
    pub update_doc: Option<PathBuf>,
}

fn value_json(v: &canopy_runtime::ir::Value) -> J {
    use canopy_runtime::ir::Value;
    match v {
        Value::Bool(b) => json!(b),
        Value::Int(i) => json!(i),
        Value::Float(f) => json!(f),
        Value::Str(s) => json!(s),
    }
}

/// The registry as JSON: control kinds and leaf specs.
pub fn reference_json<C>(reg: &Registry<C>) -> J {
    let controls: Vec<J> = canopy_runtime::ir::CONTROLS
        .iter()
        .map(|c| json!({ "kind": c.keyword, "form": c.form, "doc": c.doc }))
        .collect();
    let leaves: Vec<J> = reg
        .specs()
        .map(|s| {
            let params: Vec<J> = s
                .params
                .iter()
                .map(|p| {
                    let mut o = json!({
                        "name": p.name,
                        "type": docs::param_type_name(&p.ty),
                        "required": p.default.is_none(),
                        "doc": p.doc,
                    });
                    if let Some(d) = &p.default {
                        o["default"] = value_json(d);
                    }
                    match &p.ty {
                        ParamType::Int { min, max } => {
                            o["min"] = json!(min);
                            o["max"] = json!(max);
                        }
                        ParamType::Float { min, max } => {
                            o["min"] = json!(min);
                            o["max"] = json!(max);
                        }
                        ParamType::Str { choices: Some(c) } => o["choices"] = json!(c),
                        _ => {}
                    }
                    o
                })
                .collect();
            let ports: Vec<J> = s
                .ports
                .iter()
                .map(|p| {
                    json!({
                        "name": p.name,
                        "direction": docs::dir_name(p.dir),
                        "type": p.ty.name,
                        "required": p.required,
                        "default_key": p.default_key,
                        "literal": p.ty.from_literal.is_some(),
                        "doc": p.doc,
                    })
                })
                .collect();
            json!({
                "type_name": s.type_name,
                "category": match s.category {
                    LeafCategory::Action => "action",
                    LeafCategory::Condition => "condition",
                },
                "doc": s.doc,
                "params": params,
                "ports": ports,
            })
        })
        .collect();
    json!({ "controls": controls, "leaves": leaves })
}

pub fn run(cmd: Cmd) -> ExitCode {
    let reg = super::registry();
    if cmd.json {
        let mut text = serde_json::to_string_pretty(&reference_json(&reg)).unwrap_or_default();
        text.push('\n');
        return super::schema::emit(&text);
    }
    let md = docs::markdown(&reg);
    let Some(path) = cmd.update_doc else {
        return super::schema::emit(&md);
    };
    let doc = match canopy_nodes::files::read_text(&path) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let Some(new) = docs::splice(&doc, &md) else {
        eprintln!(
            "error: `{}` has no generated section: add the lines `{}` and `{}`",
            path.display(),
            docs::BEGIN_MARKER,
            docs::END_MARKER
        );
        return ExitCode::from(2);
    };
    match super::schema::write_atomic(&path, &new) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: cannot write `{}`: {e}", path.display());
            ExitCode::from(2)
        }
    }
}
