//! Subtree expansion: every `subtree` node gets the named tree's root as its
//! single child, with port keys remapped; then blackboard types are checked
//! across the whole expanded tree.

use super::node::{literal_for, RawBinding, RawKind, RawNode, RawPort, RawRemap};
use super::{RawTree, MAX_EXPANDED_NODES, MAX_TREE_DEPTH};
use crate::ir::{ControlKind, NodeDef, NodeKind, PortBinding, SourceLoc, TreeDef, Value};
use crate::registry::{BbType, PortDir};
use canopy_diag::{did_you_mean, Diagnostic, SourceFile, Span};
use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;

/// One subtree level: its remap (values written in the enclosing
/// namespace) and the keys its body looked up.
struct Scope<'a> {
    tree: &'a str,
    remap: &'a BTreeMap<String, RawRemap>,
    file: &'a Arc<SourceFile>,
    used: BTreeSet<String>,
}

enum Resolved {
    Key(String),
    /// A literal given in the remap of scope `scope`, under key `key`.
    Literal {
        value: Value,
        scope: usize,
        key: String,
    },
}

struct Binding {
    ty: BbType,
    file: Arc<SourceFile>,
    span: Span,
    path: String,
}

pub(crate) struct Expander<'a> {
    pub raw: &'a BTreeMap<String, RawTree>,
    pub diags: &'a mut Vec<Diagnostic>,
    too_deep: bool,
    /// Nodes built so far, over all trees (bounded by `MAX_EXPANDED_NODES`).
    built: usize,
    too_big: bool,
    /// Key -> the first binding of each type seen for it.
    bb: BTreeMap<String, Vec<Binding>>,
}

fn path_of(prefix: &str, raw: &RawNode) -> String {
    format!("{prefix} > {}", raw.label())
}

pub(crate) fn loc(file: &SourceFile, path: &Arc<std::path::PathBuf>, span: Span) -> SourceLoc {
    let (line, col) = file.line_col(span.start);
    SourceLoc {
        file: path.clone(),
        line: line as u32,
        col: col as u32,
    }
}

impl<'a> Expander<'a> {
    pub fn new(raw: &'a BTreeMap<String, RawTree>, diags: &'a mut Vec<Diagnostic>) -> Self {
        Expander {
            raw,
            diags,
            too_deep: false,
            built: 0,
            too_big: false,
            bb: BTreeMap::new(),
        }
    }

    /// Expands tree `name`; `None` when some part could not be built (the
    /// reason is reported, now or by the parser before).
    pub fn tree(&mut self, name: &str) -> Option<TreeDef> {
        let t = self.raw.get(name)?;
        self.too_deep = false;
        self.bb.clear();
        let mut scopes = Vec::new();
        let mut stack = vec![name.to_string()];
        let root = self.node(&t.root, t, name, &mut scopes, &mut stack, 1)?;
        Some(TreeDef {
            name: name.to_string(),
            root,
            on_finish: t.on_finish,
            loc: loc(&t.file, &t.loc_file, t.key_span),
        })
    }

    fn resolve(key: &str, scopes: &mut [Scope<'_>]) -> Resolved {
        let mut k = key.to_string();
        for i in (0..scopes.len()).rev() {
            scopes[i].used.insert(k.clone());
            if let Some(r) = scopes[i].remap.get(&k) {
                match &r.binding {
                    RawBinding::Literal(v) => {
                        return Resolved::Literal {
                            value: v.clone(),
                            scope: i,
                            key: k,
                        }
                    }
                    RawBinding::Key(k2) => k = k2.clone(),
                }
            }
        }
        Resolved::Key(k)
    }

    fn record(&mut self, key: &str, ty: BbType, file: &Arc<SourceFile>, span: Span, path: &str) {
        let entry = self.bb.entry(key.to_string()).or_default();
        if entry.iter().any(|b| b.ty == ty) {
            return;
        }
        if let Some(first) = entry.first() {
            let d = Diagnostic::error(format!(
                "blackboard type conflict: key `{key}` is bound as `{}` here but as `{}` elsewhere",
                ty.name, first.ty.name
            ))
            .at(file, span)
            .node(path)
            .related(
                format!("`{key}` is bound as `{}` here", first.ty.name),
                &first.file,
                first.span,
                Some(&first.path),
            );
            self.diags.push(d);
        }
        entry.push(Binding {
            ty,
            file: file.clone(),
            span,
            path: path.to_string(),
        });
    }

    fn node(
        &mut self,
        raw: &'a RawNode,
        tree: &'a RawTree,
        prefix: &str,
        scopes: &mut Vec<Scope<'a>>,
        stack: &mut Vec<String>,
        depth: usize,
    ) -> Option<NodeDef> {
        let path = path_of(prefix, raw);
        if matches!(raw.kind, RawKind::Invalid) || self.too_big {
            return None;
        }
        // Subtrees used several times at several levels multiply: bound the
        // expansion so a small file cannot make the loader build billions of
        // nodes.
        self.built += 1;
        if self.built > MAX_EXPANDED_NODES {
            self.too_big = true;
            self.diags.push(
                Diagnostic::error(format!(
                    "the trees expand to more than {MAX_EXPANDED_NODES} nodes (subtrees used many times inside each other)"
                ))
                .at(&tree.file, raw.span)
                .node(path_of(prefix, raw)),
            );
            return None;
        }
        if depth > MAX_TREE_DEPTH {
            if !self.too_deep {
                self.too_deep = true;
                self.diags.push(
                    Diagnostic::error(format!(
                        "tree nesting deeper than {MAX_TREE_DEPTH} levels once subtrees are expanded"
                    ))
                    .at(&tree.file, raw.span)
                    .node(path),
                );
            }
            return None;
        }
        let loc = loc(&tree.file, &tree.loc_file, raw.span);
        match &raw.kind {
            RawKind::Invalid => None,
            RawKind::Control(k) => {
                let mut children = Vec::with_capacity(raw.children.len());
                let mut ok = true;
                for (i, c) in raw.children.iter().enumerate() {
                    let child_prefix = format!("{prefix} > {}", raw.child_segment(i));
                    match self.node(c, tree, &child_prefix, scopes, stack, depth + 1) {
                        Some(n) => children.push(n),
                        None => ok = false,
                    }
                }
                ok.then(|| NodeDef {
                    kind: NodeKind::Control(k.clone()),
                    name: raw.name.clone(),
                    children,
                    loc,
                })
            }
            RawKind::Leaf {
                type_name,
                params,
                ports,
            } => self.leaf(raw, tree, type_name, params, ports, &path, scopes, loc),
            RawKind::Subtree {
                tree: target,
                ports,
                ..
            } => self.subtree(raw, tree, target, ports, &path, scopes, stack, depth, loc),
        }
    }

    /// A leaf, its port keys resolved through the subtree scopes.
    #[allow(clippy::too_many_arguments)]
    fn leaf(
        &mut self,
        raw: &'a RawNode,
        tree: &'a RawTree,
        type_name: &String,
        params: &BTreeMap<String, Value>,
        ports: &BTreeMap<String, RawPort>,
        path: &str,
        scopes: &mut [Scope<'a>],
        loc: SourceLoc,
    ) -> Option<NodeDef> {
        let mut out = BTreeMap::new();
        let mut ok = true;
        for (pname, port) in ports {
            let b = match &port.binding {
                RawBinding::Literal(v) => PortBinding::Literal(v.clone()),
                RawBinding::Key(k) => match Self::resolve(k, scopes) {
                    Resolved::Key(k) => {
                        self.record(&k, port.spec.ty, &tree.file, port.span, path);
                        PortBinding::Key(k)
                    }
                    Resolved::Literal { value, scope, key } => {
                        let s = &scopes[scope];
                        let Some(r) = s.remap.get(&key) else {
                            ok = false;
                            continue;
                        };
                        // Either mistake is shown against where the key is bound.
                        let literal = if port.spec.dir != PortDir::In {
                            Err((
                                Diagnostic::error(format!(
                                    "subtree port `{key}` of `{}` is given a literal, but port `{pname}` of `{type_name}` writes it",
                                    s.tree
                                ))
                                .at(s.file, r.span)
                                .help(format!("bind it to a blackboard key: `{key}: \"{{{key}}}\"`")),
                                "is bound to an output port here",
                            ))
                        } else {
                            literal_for(&port.spec, &value, r.text.as_deref()).map_err(|msg| {
                                (
                                    Diagnostic::error(format!(
                                        "subtree port `{key}` of `{}`: {msg} (port `{pname}` of `{type_name}`)",
                                        s.tree
                                    ))
                                    .at(s.file, r.span),
                                    "is used here",
                                )
                            })
                        };
                        match literal {
                            Ok(v) => PortBinding::Literal(v),
                            Err((d, what)) => {
                                self.diags.push(d.related(
                                    format!("`{{{key}}}` {what}"),
                                    &tree.file,
                                    port.span,
                                    Some(path),
                                ));
                                ok = false;
                                continue;
                            }
                        }
                    }
                },
            };
            out.insert(pname.clone(), b);
        }
        ok.then(|| NodeDef {
            kind: NodeKind::Leaf {
                type_name: type_name.clone(),
                params: params.clone(),
                ports: out,
            },
            name: raw.name.clone(),
            children: Vec::new(),
            loc,
        })
    }

    /// A subtree: the named tree expanded under a new scope, and every
    /// remapped key checked to be used by it.
    #[allow(clippy::too_many_arguments)]
    fn subtree(
        &mut self,
        raw: &'a RawNode,
        tree: &'a RawTree,
        target: &String,
        ports: &'a BTreeMap<String, RawRemap>,
        path: &str,
        scopes: &mut Vec<Scope<'a>>,
        stack: &mut Vec<String>,
        depth: usize,
        loc: SourceLoc,
    ) -> Option<NodeDef> {
        // Cycles were reported from the reference graph already.
        if stack.iter().any(|t| t == target) {
            return None;
        }
        let sub = self.raw.get(target)?;
        let mut remap = BTreeMap::new();
        for (k, r) in ports {
            let b = match &r.binding {
                RawBinding::Literal(v) => PortBinding::Literal(v.clone()),
                RawBinding::Key(pk) => match Self::resolve(pk, scopes) {
                    Resolved::Key(k2) => PortBinding::Key(k2),
                    Resolved::Literal { value, .. } => PortBinding::Literal(value),
                },
            };
            remap.insert(k.clone(), b);
        }
        scopes.push(Scope {
            tree: &sub.name,
            remap: ports,
            file: &tree.file,
            used: BTreeSet::new(),
        });
        stack.push(target.clone());
        let child = self.node(&sub.root, sub, path, scopes, stack, depth + 1);
        stack.pop();
        let scope = scopes.pop()?;
        if child.is_some() {
            for (k, r) in ports {
                if !scope.used.contains(k) {
                    let used: Vec<&String> = scope.used.iter().collect();
                    let mut d = Diagnostic::error(format!(
                        "subtree `{target}` has no port bound to `{{{k}}}`"
                    ))
                    .at(&tree.file, r.key_span)
                    .node(path)
                    .suggest(did_you_mean(k, used.iter().map(|s| s.as_str())));
                    if !used.is_empty() {
                        d = d.note(format!(
                            "keys used in `{target}`: {}",
                            canopy_diag::quoted_list(&used)
                        ));
                    }
                    self.diags.push(d);
                }
            }
        }
        let child = child?;
        Some(NodeDef {
            kind: NodeKind::Control(ControlKind::Subtree {
                tree: target.clone(),
                remap,
            }),
            name: raw.name.clone(),
            children: vec![child],
            loc,
        })
    }
}
