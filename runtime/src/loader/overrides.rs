//! Parameter overrides at launch: `PATH.PARAM=VALUE` applied to a loaded
//! [`TreeSet`] before it is built, validated like the tree file itself.
//!
//! `canopy run --set` is one front end; a ROS node maps its private
//! parameters onto the same mechanism (one [`Override::keyed`] per
//! parameter, `wall_avoid/forward_speed: 0.3`, with its own `origin` so
//! errors say where the value came from).
//!
//! - `PATH` names one node of the main tree, as `canopy trace` does: a full
//!   path, a unique suffix (a bare `name:` or leaf type is one), or the
//!   named ancestors only (`approach/tag_approach`). See
//!   [`crate::trace::analyze::resolve_path`].
//! - `PARAM` is a parameter the node's leaf type declares (`canopy nodes`),
//!   or the number of a control node: `seconds` (timeout, wait), `attempts`
//!   (retry), `count` (repeat).
//! - or, for an override made [`Override::leaf_type_or_node`], a leaf type
//!   (`wall_avoid`: every leaf of that type) before a node path.
//! - `VALUE` is a YAML scalar (`3.5`, `true`, `rule`, `"a b"`), checked
//!   against the parameter's type and range exactly as in a tree file.
//!
//! Errors are [`Diagnostic`]s located in the override text itself (its
//! `origin`, column of the bad part, a caret), so they read like tree
//! errors:
//!
//! ```text
//! error: parameter `timeout` of `tag_approach`: 0 is out of range (min 0.1)
//!  --> --set:1:29
//!   |
//! 1 | approach/tag_approach.timeout=0
//!   |                               ^
//! ```
//!
//! ```
//! use canopy_runtime::loader::overrides::{apply, Override};
//! # use canopy_runtime::Registry;
//! # fn demo(set: &mut canopy_runtime::ir::TreeSet, reg: &Registry<()>) {
//! let o = Override::parse("approach/tag_approach.timeout=30", "--set").unwrap();
//! apply(set, &[o], reg).unwrap();
//! # }
//! ```

// A Diagnostic travels only on the error path of reading a few overrides at
// launch (as in canopy-diag); boxing it would buy nothing measurable.
#![allow(clippy::result_large_err)]

use super::node::NodeParser;
use crate::ir::{control_spec, ControlKind, ControlParamType, NodeDef, NodeKind, TreeSet, Value};
use crate::loader::path;
use crate::registry::{LeafCategory, NodeSpec, ParamSpec, ParamType, Registry};
use canopy_diag::{did_you_mean, quoted_list, Diagnostic, SourceFile, Span};
use std::collections::BTreeSet;
use std::sync::Arc;

/// One `PATH.PARAM=VALUE` setting, parsed but not yet checked against a tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// The node, as typed.
    pub path: String,
    pub param: String,
    /// The value's text (a YAML scalar).
    pub value: String,
    /// The whole setting as given, and where it came from (`--set`, a ROS
    /// parameter name): diagnostics show and name them.
    pub text: String,
    pub origin: String,
    path_span: Span,
    param_span: Span,
    value_span: Span,
    /// The path may name a leaf type: every leaf of it.
    by_type: bool,
}

impl Override {
    /// Parses `PATH.PARAM=VALUE` (the last `.` before the first `=` splits
    /// path and parameter).
    pub fn parse(text: &str, origin: &str) -> Result<Override, Diagnostic> {
        let file = SourceFile::new(origin, text);
        let bad = |msg: &str, span: Span| {
            Diagnostic::error(msg.to_string())
                .at(&file, span)
                .help("write PATH.PARAM=VALUE, e.g. `approach/tag_approach.timeout=30`")
        };
        let Some(eq) = text.find('=') else {
            return Err(bad(
                "an override needs `=` and a value",
                Span::new(text.len(), text.len()),
            ));
        };
        let lhs = &text[..eq];
        let Some(dot) = lhs.rfind('.') else {
            return Err(bad(
                "an override names a node and a parameter: PATH.PARAM",
                Span::new(0, eq),
            ));
        };
        let (p, param) = (lhs[..dot].trim(), lhs[dot + 1..].trim());
        if p.is_empty() {
            return Err(bad("the node path is empty", Span::new(0, dot.max(1))));
        }
        if param.is_empty() {
            return Err(bad("the parameter name is empty", Span::new(dot, eq)));
        }
        let value = text[eq + 1..].trim();
        if value.is_empty() {
            return Err(bad(
                "the value is empty",
                Span::new(eq, text.len().max(eq + 1)),
            ));
        }
        Ok(Override {
            path: p.to_string(),
            param: param.to_string(),
            value: value.to_string(),
            text: text.to_string(),
            origin: origin.to_string(),
            path_span: Span::new(0, dot),
            param_span: Span::new(dot + 1, eq),
            value_span: Span::new(eq + 1, text.len()),
            by_type: false,
        })
    }

    /// A setting in the form of a parameter file, `KEY: VALUE` (what ROS
    /// private parameters are): the last `/` of `KEY` splits path and
    /// parameter, and leading `~` or `/` namespace marks are not part of
    /// the path (`~approach/tag_approach/timeout`). `value` is a YAML scalar.
    pub fn keyed(key: &str, value: &str, origin: &str) -> Result<Override, Diagnostic> {
        let text = format!("{key}: {value}");
        let file = SourceFile::new(origin, text.as_str());
        let start = key.len() - key.trim_start_matches(['~', '/']).len();
        let bad = |msg: &str, span: Span| {
            Diagnostic::error(msg.to_string())
                .at(&file, span)
                .help("name a node and a parameter, e.g. `approach/tag_approach/timeout`")
        };
        let Some(slash) = key[start..].rfind('/').map(|i| i + start) else {
            return Err(bad(
                "an override names a node and a parameter: PATH/PARAM",
                Span::new(start, key.len().max(start + 1)),
            ));
        };
        if key[slash + 1..].trim().is_empty() {
            return Err(bad(
                "the parameter name is empty",
                Span::new(slash, key.len()),
            ));
        }
        if value.trim().is_empty() {
            return Err(bad("the value is empty", Span::new(key.len(), text.len())));
        }
        Ok(Override {
            path: key[start..slash].to_string(),
            param: key[slash + 1..].to_string(),
            value: value.to_string(),
            origin: origin.to_string(),
            path_span: Span::new(start, slash),
            param_span: Span::new(slash + 1, key.len()),
            value_span: Span::new(key.len() + 2, text.len()),
            text,
            by_type: false,
        })
    }

    /// Lets the path name a leaf type: the override then sets the
    /// parameter on every leaf of that type in the main tree (a ROS node's
    /// `~wall_avoid/forward_speed`). A path that is no leaf type is
    /// resolved as a node path.
    pub fn leaf_type_or_node(mut self) -> Override {
        self.by_type = true;
        self
    }

    fn file(&self) -> Arc<SourceFile> {
        SourceFile::new(&self.origin, self.text.as_str())
    }
}

/// Applies `overrides` in order to the main tree of `set` (a later one for
/// the same parameter wins). Every problem is reported, not just the first.
pub fn apply<C>(
    set: &mut TreeSet,
    overrides: &[Override],
    registry: &Registry<C>,
) -> Result<(), Vec<Diagnostic>> {
    apply_counted(set, overrides, registry).map(|_| ())
}

/// [`apply`], returning how many node parameters were set (a leaf-type
/// override counts each leaf).
pub fn apply_counted<C>(
    set: &mut TreeSet,
    overrides: &[Override],
    registry: &Registry<C>,
) -> Result<usize, Vec<Diagnostic>> {
    let mut diags = Vec::new();
    let mut applied = 0;
    let main = set.main.clone();
    let Some(tree) = set.trees.get_mut(&main) else {
        return Err(vec![Diagnostic::error(format!(
            "no main tree `{main}` to override"
        ))]);
    };
    // Every node's path and leaf type (`None`: a control node), in preorder.
    let mut paths = Vec::new();
    let mut types: Vec<Option<String>> = Vec::new();
    path::walk(&main, &tree.root, &mut |n, p| {
        paths.push(p.to_string());
        types.push(match &n.kind {
            NodeKind::Leaf { type_name, .. } => Some(type_name.clone()),
            NodeKind::Control(_) => None,
        });
    });
    for o in overrides {
        let file = o.file();
        let by_type: Vec<usize> = if o.by_type && registry.spec(&o.path).is_some() {
            (0..types.len())
                .filter(|&i| types[i].as_deref() == Some(o.path.as_str()))
                .collect()
        } else {
            Vec::new()
        };
        let targets = if !by_type.is_empty() {
            by_type
        } else {
            let refs: Vec<&str> = paths.iter().map(String::as_str).collect();
            match crate::trace::analyze::resolve_path(&refs, &o.path) {
                Ok(i) => vec![i],
                Err(e) => {
                    let mut d = Diagnostic::error(format!("{}: {e}", o.origin))
                        .at(&file, o.path_span)
                        .note(format!("paths start with the main tree, `{main}`"));
                    if o.by_type {
                        d = d.note(if registry.spec(&o.path).is_some() {
                            format!("the tree has no leaf of type `{}`", o.path)
                        } else {
                            format!("`{}` is no leaf type either (`canopy nodes`)", o.path)
                        });
                    }
                    diags.push(d);
                    continue;
                }
            }
        };
        for idx in targets {
            let Some(node) = nth_preorder(&mut tree.root, idx) else {
                continue;
            };
            match set_one(node, &paths[idx], o, &file, registry) {
                Ok(()) => applied += 1,
                Err(d) => {
                    diags.push(d);
                    // One report per override, not one per leaf.
                    break;
                }
            }
        }
    }
    if diags.is_empty() {
        Ok(applied)
    } else {
        Err(diags)
    }
}

/// Parses every `PATH.PARAM=VALUE` of `texts` (all errors reported).
pub fn parse_all(texts: &[String], origin: &str) -> Result<Vec<Override>, Vec<Diagnostic>> {
    let mut out = Vec::new();
    let mut diags = Vec::new();
    for t in texts {
        match Override::parse(t, origin) {
            Ok(o) => out.push(o),
            Err(d) => diags.push(d),
        }
    }
    if diags.is_empty() {
        Ok(out)
    } else {
        Err(diags)
    }
}

/// The node at preorder index `i` (the order of [`path::walk`]).
fn nth_preorder(root: &mut NodeDef, i: usize) -> Option<&mut NodeDef> {
    let mut left = i;
    let mut cur = root;
    loop {
        if left == 0 {
            return Some(cur);
        }
        left -= 1;
        let mut next = None;
        for (k, c) in cur.children.iter().enumerate() {
            let size = count(c);
            if left < size {
                next = Some(k);
                break;
            }
            left -= size;
        }
        cur = &mut cur.children[next?];
    }
}

fn count(n: &NodeDef) -> usize {
    1 + n.children.iter().map(count).sum::<usize>()
}

/// The numbers a control node takes, as parameter specs. A parallel's
/// thresholds depend on its children and are not overridable.
fn control_params(c: &ControlKind) -> Vec<ParamSpec> {
    c.spec()
        .params
        .iter()
        .filter_map(|p| {
            let ty = match p.ty {
                ControlParamType::Seconds { .. } => ParamType::Float {
                    min: Some(0.0),
                    max: None,
                },
                ControlParamType::Count => ParamType::Int {
                    min: Some(1),
                    max: Some(u32::MAX as i64),
                },
                ControlParamType::Threshold => return None,
            };
            Some(ParamSpec {
                name: p.name,
                ty,
                default: None,
                doc: p.doc,
            })
        })
        .collect()
}

fn set_one<C>(
    node: &mut NodeDef,
    node_path: &str,
    o: &Override,
    file: &Arc<SourceFile>,
    registry: &Registry<C>,
) -> Result<(), Diagnostic> {
    let (spec_name, params): (String, Vec<ParamSpec>) = match &node.kind {
        NodeKind::Leaf { type_name, .. } => match registry.spec(type_name) {
            Some(s) => (type_name.clone(), s.params.clone()),
            None => (type_name.clone(), Vec::new()),
        },
        NodeKind::Control(c) => (c.keyword().to_string(), control_params(c)),
    };
    let Some(p) = params.iter().find(|p| p.name == o.param) else {
        let names: Vec<&str> = params.iter().map(|p| p.name).collect();
        let mut d = Diagnostic::error(format!("`{spec_name}` has no parameter `{}`", o.param))
            .at(file, o.param_span)
            .node(node_path.to_string())
            .suggest(did_you_mean(&o.param, names.iter().copied()));
        d = if names.is_empty() {
            d.note(format!("`{spec_name}` takes no parameters"))
        } else {
            d.note(format!(
                "parameters of `{spec_name}`: {}",
                quoted_list(&names)
            ))
        };
        return Err(d);
    };
    // Parse the value in place (same byte offsets as in `text`), so the
    // loader's own checks locate their errors in the override.
    let padded: String = o
        .text
        .char_indices()
        .flat_map(|(i, ch)| {
            let keep = i >= o.value_span.start;
            let n = ch.len_utf8();
            let s: Vec<char> = if keep { vec![ch] } else { vec![' '; n] };
            s
        })
        .collect();
    let pfile = SourceFile::new(&o.origin, padded);
    let yaml = canopy_diag::yaml::parse(&pfile).map_err(|d| d.node(node_path.to_string()))?;
    let mut diags = Vec::new();
    let names = BTreeSet::new();
    let spec = NodeSpec {
        type_name: "",
        category: LeafCategory::Action,
        doc: "",
        params: Vec::new(),
        ports: Vec::new(),
    };
    let spec = match &node.kind {
        NodeKind::Leaf { type_name, .. } => registry.spec(type_name).cloned().unwrap_or(spec),
        NodeKind::Control(_) => spec,
    };
    let value = {
        let mut parser = NodeParser {
            reg: registry,
            file,
            tree_names: &names,
            diags: &mut diags,
        };
        parser.param(&spec_named(&spec, &spec_name), p, &yaml, node_path)
    };
    let Some(value) = value else {
        return Err(diags.into_iter().next().unwrap_or_else(|| {
            Diagnostic::error(format!("bad value for `{}`", o.param)).at(file, o.value_span)
        }));
    };
    match &mut node.kind {
        NodeKind::Leaf { params, .. } => {
            params.insert(o.param.clone(), value);
        }
        NodeKind::Control(c) => {
            let f = match value {
                Value::Float(f) => f,
                Value::Int(i) => i as f64,
                _ => 0.0,
            };
            match c {
                ControlKind::Timeout { seconds } | ControlKind::Wait { seconds } => {
                    if f <= 0.0 {
                        return Err(Diagnostic::error(format!(
                            "`{}` must be more than 0 seconds",
                            o.param
                        ))
                        .at(file, o.value_span)
                        .node(node_path.to_string()));
                    }
                    *seconds = f;
                }
                ControlKind::Retry { attempts } => *attempts = f as u32,
                ControlKind::Repeat { count } => *count = Some(f as u32),
                _ => {}
            }
        }
    }
    Ok(())
}

/// `spec` with its type name (control nodes have none in the registry).
fn spec_named(spec: &NodeSpec, name: &str) -> NodeSpec {
    let mut s = spec.clone();
    if s.type_name.is_empty() {
        s.type_name = control_spec(name).map_or("node", |c| c.keyword);
    }
    s
}
