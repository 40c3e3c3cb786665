//! Parsing and validating one tree definition into a raw node tree (before
//! subtree expansion). Every problem becomes a diagnostic; parsing goes on
//! past errors so one run reports as many as it can.

use super::{key_of, MAX_TREE_DEPTH};
use crate::ir::{
    control_spec, is_control, Arity, ControlDefault, ControlKind, ControlParam, ControlParamType,
    ControlSpec, Value, CONTROLS,
};
use crate::registry::{NodeSpec, ParamSpec, ParamType, PortDir, PortSpec, Registry};
use canopy_diag::{
    did_you_mean, found_text, quoted_list, unknown_key, wrong_type, Diagnostic, SourceFile, Span,
    Yaml,
};
use std::collections::{BTreeMap, BTreeSet};

/// A port binding or subtree remap value as written (keys not yet
/// resolved through subtree scopes).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum RawBinding {
    Key(String),
    Literal(Value),
}

#[derive(Clone, Debug)]
pub(crate) struct RawPort {
    pub binding: RawBinding,
    /// The value's span (or the node's, for a default key).
    pub span: Span,
    pub spec: PortSpec,
}

#[derive(Clone, Debug)]
pub(crate) struct RawRemap {
    pub key_span: Span,
    pub binding: RawBinding,
    pub span: Span,
    /// The scalar as written, for literal conversion.
    pub text: Option<String>,
}

#[derive(Clone, Debug)]
pub(crate) enum RawKind {
    Control(ControlKind),
    Subtree {
        tree: String,
        tree_span: Span,
        ports: BTreeMap<String, RawRemap>,
    },
    Leaf {
        type_name: String,
        params: BTreeMap<String, Value>,
        ports: BTreeMap<String, RawPort>,
    },
    /// Could not be understood; already reported.
    Invalid,
}

#[derive(Clone, Debug)]
pub(crate) struct RawNode {
    pub kind: RawKind,
    pub keyword: String,
    pub name: Option<String>,
    /// The kind key.
    pub span: Span,
    pub children: Vec<RawNode>,
    /// The path within its own tree definition.
    pub path: String,
}

impl RawNode {
    fn invalid(span: Span, path: String) -> RawNode {
        RawNode {
            kind: RawKind::Invalid,
            keyword: String::new(),
            name: None,
            span,
            children: Vec::new(),
            path,
        }
    }

    pub fn indexes_children(&self) -> bool {
        matches!(&self.kind, RawKind::Control(k) if k.spec().indexes_children())
    }

    /// What the node is called in paths (see `loader::path::label`).
    pub fn label(&self) -> &str {
        if let Some(n) = self.name.as_deref() {
            return n;
        }
        match &self.kind {
            RawKind::Subtree { tree, .. } => tree,
            _ => &self.keyword,
        }
    }

    pub fn child_segment(&self, i: usize) -> String {
        if self.indexes_children() {
            format!("{}[{i}]", self.label())
        } else {
            self.label().to_string()
        }
    }
}

/// Parses the nodes of one file's trees.
pub(crate) struct NodeParser<'a, C> {
    pub reg: &'a Registry<C>,
    pub file: &'a SourceFile,
    pub tree_names: &'a BTreeSet<String>,
    pub diags: &'a mut Vec<Diagnostic>,
}

impl<'a, C> NodeParser<'a, C> {
    fn err(&mut self, d: Diagnostic, path: &str) {
        self.diags.push(d.node(path));
    }

    fn at(&self, msg: impl Into<String>, span: Span) -> Diagnostic {
        Diagnostic::error(msg).at(self.file, span)
    }

    /// Parses the node `y`, whose path prefix (ancestors) is `prefix`.
    pub fn node(&mut self, y: &Yaml, prefix: &str, depth: usize) -> RawNode {
        let Some(map) = y.as_map() else {
            let path = format!("{prefix} > ?");
            let mut d = wrong_type(self.file, y, "node", "a mapping with one key, its kind");
            if let Some(s) = y.as_str() {
                if self.is_kind(s) {
                    d = d.help(format!("write `{s}: {{}}`"));
                }
            }
            self.err(d, &path);
            return RawNode::invalid(y.span, path);
        };
        let Some((key, value)) = map.first() else {
            let path = format!("{prefix} > ?");
            let d = self
                .at(
                    "empty node: a node is a mapping with one key, its kind",
                    y.span,
                )
                .help("write e.g. `sequence: [...]` or `<leaf_type>: {}`");
            self.err(d, &path);
            return RawNode::invalid(y.span, path);
        };
        let keyword = key.text.as_str();
        // The own segment needs the name; read it first where it can be.
        let name = value
            .as_map()
            .and_then(|_| value.get("name"))
            .and_then(|n| n.scalar_text());
        // An unnamed subtree is called by the tree it runs.
        let subtree_target = (keyword == "subtree")
            .then(|| {
                value
                    .as_str()
                    .or_else(|| value.get("tree").and_then(|t| t.as_str()))
            })
            .flatten();
        let path = format!("{prefix} > {}", name.or(subtree_target).unwrap_or(keyword));
        if map.len() > 1 {
            let (extra, _) = &map[1];
            let mut d = self.at(
                format!(
                    "a node has exactly one key, its kind; found `{}` and `{}`",
                    keyword, extra.text
                ),
                extra.span,
            );
            let is_param = self
                .reg
                .spec(keyword)
                .is_some_and(|s| s.params.iter().any(|p| p.name == extra.text))
                || self
                    .reg
                    .spec(keyword)
                    .is_some_and(|s| s.ports.iter().any(|p| p.name == extra.text));
            d = if is_param {
                d.help(format!(
                    "indent `{}` under `{keyword}:` (or write `{keyword}: {{ {}: ... }}`)",
                    extra.text, extra.text
                ))
            } else {
                d.help("put each node in its own list item (`- kind: ...`)")
            };
            self.err(d, &path);
        }
        if depth > MAX_TREE_DEPTH {
            let d = self.at(
                format!("tree nesting deeper than {MAX_TREE_DEPTH} levels"),
                key.span,
            );
            self.err(d, &path);
            return RawNode::invalid(key.span, path);
        }
        let mut node = RawNode {
            kind: RawKind::Invalid,
            keyword: keyword.to_string(),
            name: None,
            span: key.span,
            children: Vec::new(),
            path: path.clone(),
        };
        if let Some(spec) = control_spec(keyword) {
            self.control(&mut node, spec, value, depth);
        } else if let Some(spec) = self.reg.spec(keyword) {
            let spec = spec.clone();
            self.leaf(&mut node, &spec, value, &path);
        } else {
            let candidates: Vec<&str> = CONTROLS
                .iter()
                .map(|c| c.keyword)
                .chain(self.reg.type_names())
                .collect();
            let sugg = did_you_mean(keyword, candidates.iter().copied());
            let control = sugg.as_deref().is_some_and(is_control);
            let msg = if control {
                format!("unknown node kind `{keyword}`")
            } else {
                format!("unknown leaf type `{keyword}`")
            };
            let d = self
                .at(msg, key.span)
                .suggest(sugg)
                .note("`canopy nodes` lists every control kind and leaf type");
            self.err(d, &path);
        }
        node
    }

    fn is_kind(&self, s: &str) -> bool {
        is_control(s) || self.reg.spec(s).is_some()
    }

    /// `- a` list, or `{name: ..., children: [...]}`.
    fn children_form(
        &mut self,
        value: &Yaml,
        keyword: &str,
        path: &str,
        depth: usize,
        extra_keys: &[&str],
    ) -> (Option<String>, Vec<RawNode>) {
        if let Some(items) = value.as_seq() {
            return (None, self.child_list(items, path, depth));
        }
        if value.as_map().is_some() {
            let mut allowed = vec!["name", "children"];
            allowed.extend_from_slice(extra_keys);
            self.check_keys(value, &allowed, path);
            let name = self.name(value, path);
            return match value.get("children") {
                Some(c) => match c.as_seq() {
                    Some(items) => (name, self.child_list(items, path, depth)),
                    None => {
                        let d = wrong_type(self.file, c, "`children`", "a list of nodes");
                        self.err(d, path);
                        (name, Vec::new())
                    }
                },
                None => {
                    let d = canopy_diag::missing_key(self.file, value, "children", "key")
                        .note(format!("`{keyword}` takes a list of children"));
                    self.err(d, path);
                    (name, Vec::new())
                }
            };
        }
        let d = wrong_type(
            self.file,
            value,
            &format!("`{keyword}`"),
            "a list of child nodes (or `{ name: ..., children: [...] }`)",
        );
        self.err(d, path);
        (None, Vec::new())
    }

    /// The children of the composite at `path` (whose last segment is
    /// the composite's label).
    fn child_list(&mut self, items: &[Yaml], path: &str, depth: usize) -> Vec<RawNode> {
        items
            .iter()
            .enumerate()
            .map(|(i, item)| self.node(item, &format!("{path}[{i}]"), depth + 1))
            .collect()
    }

    /// A control or decorator node, read as its [`ControlSpec`] says.
    fn control(&mut self, node: &mut RawNode, spec: &ControlSpec, value: &Yaml, depth: usize) {
        let path = node.path.clone();
        let names: Vec<&str> = spec.params.iter().map(|p| p.name).collect();
        let keyword = spec.keyword;
        match spec.arity {
            Arity::Tree => return self.subtree(node, value, &path),
            Arity::Children { .. } => {
                let (name, children) = self.children_form(value, keyword, &path, depth, &names);
                node.name = name;
                if children_given(value) {
                    self.check_count(spec, children.len(), node.span, &path);
                }
                node.children = children;
            }
            Arity::Child { bare } => {
                // `{child: X}` / `{name: n, child: X}` or the child node itself.
                let wrapped = value
                    .as_map()
                    .is_some_and(|m| m.iter().any(|(k, _)| k.text == "child" || k.text == "name"));
                if bare && !wrapped {
                    node.children = vec![self.node(value, &path, depth + 1)];
                } else if self.decorator(node, value, &names, depth).is_none() {
                    return;
                }
            }
            Arity::Leaf => {
                if value.as_map().is_none() {
                    let fields: Vec<String> = spec
                        .params
                        .iter()
                        .map(|p| format!("{}: {}", p.name, placeholder(p)))
                        .collect();
                    let expected = format!("a mapping `{{ {} }}`", fields.join(", "));
                    let d = wrong_type(self.file, value, &format!("`{keyword}`"), &expected);
                    self.err(d, &path);
                    return;
                }
                let mut allowed = vec!["name"];
                allowed.extend_from_slice(&names);
                self.check_keys(value, &allowed, &path);
                node.name = self.name(value, &path);
            }
        }
        let n = node.children.len();
        let mut args = [None; MAX_CONTROL_PARAMS];
        let mut ok = spec.params.len() <= MAX_CONTROL_PARAMS;
        for (p, arg) in spec.params.iter().zip(args.iter_mut()) {
            let given = value.get(p.name).is_some();
            let v = self.control_param(value, p, n, &path);
            if v.is_none() && (given || p.default == ControlDefault::Required) {
                ok = false;
            }
            *arg = v.or(match p.default {
                ControlDefault::One => Some(1.0),
                ControlDefault::AllChildren => Some(n.max(1) as f64),
                ControlDefault::Required | ControlDefault::Absent => None,
            });
        }
        node.kind = match spec.build {
            Some(build) if ok => RawKind::Control(build(&args[..spec.params.len()])),
            _ => RawKind::Invalid,
        };
    }

    /// Reports a child count outside the kind's arity.
    fn check_count(&mut self, spec: &ControlSpec, n: usize, span: Span, path: &str) {
        let Arity::Children {
            min,
            max,
            roles,
            note,
        } = spec.arity
        else {
            return;
        };
        if n >= min && max.is_none_or(|m| n <= m) {
            return;
        }
        let keyword = spec.keyword;
        let d = match max {
            None if n == 0 => self.at(format!("`{keyword}` has no children"), span),
            None => self.at(
                format!("`{keyword}` takes at least {min} children, found {n}"),
                span,
            ),
            Some(m) => {
                let range = if m == min + 1 {
                    format!("{min} or {m}")
                } else {
                    format!("{min} to {m}")
                };
                let d = self.at(
                    format!("`{keyword}` takes {range} children ({roles}), found {n}"),
                    span,
                );
                if note.is_empty() {
                    d
                } else {
                    d.note(note)
                }
            }
        };
        self.err(d, path);
    }

    /// One parameter of a control node; `None` when absent or wrong
    /// (reported).
    fn control_param(
        &mut self,
        map: &Yaml,
        p: &ControlParam,
        children: usize,
        path: &str,
    ) -> Option<f64> {
        let required = p.default == ControlDefault::Required;
        let v = self.field(map, p.name, required, path)?;
        let (range, shown_max, note) = match p.ty {
            ControlParamType::Seconds { zero_ok } => return self.seconds(v, p.name, path, zero_ok),
            ControlParamType::Count => ((1, u32::MAX as i64), None, None),
            ControlParamType::Threshold => (
                (1, children.max(1) as i64),
                Some(children as i64),
                Some(format!("the parallel has {children} children")),
            ),
        };
        self.int_value(v, p.name, range, shown_max, note, path)
            .map(|i| i as f64)
    }

    /// `map`'s `key`; its absence reported when `required`.
    fn field<'y>(
        &mut self,
        map: &'y Yaml,
        key: &str,
        required: bool,
        path: &str,
    ) -> Option<&'y Yaml> {
        let v = map.get(key);
        if v.is_none() && required {
            let d = canopy_diag::missing_key(self.file, map, key, "key");
            self.err(d, path);
        }
        v
    }

    /// An integer in `range`; out of it, the error shows `min` and
    /// `shown_max` as the bounds and says `note`.
    fn int_value(
        &mut self,
        v: &Yaml,
        key: &str,
        (min, max): (i64, i64),
        shown_max: Option<i64>,
        note: Option<String>,
        path: &str,
    ) -> Option<i64> {
        let read = v.as_i64().map(|i| {
            if (min..=max).contains(&i) {
                return Ok(i);
            }
            let d = canopy_diag::out_of_range(
                self.file,
                v,
                &format!("`{key}`"),
                i,
                Some(min),
                shown_max,
            );
            Err(Box::new(match note {
                Some(n) => d.note(n),
                None => d,
            }))
        });
        self.scalar(read, v, key, "an integer", path)
    }

    /// `x` when inside the declared bounds, else `None` with the error.
    fn in_bounds<T: PartialOrd + Copy + std::fmt::Display>(
        &mut self,
        v: &Yaml,
        what: &str,
        x: T,
        (min, max): (Option<T>, Option<T>),
        path: &str,
    ) -> Option<T> {
        if min.is_some_and(|m| x < m) || max.is_some_and(|m| x > m) {
            let d = canopy_diag::out_of_range(self.file, v, what, x, min, max);
            self.err(d, path);
            return None;
        }
        Some(x)
    }

    /// What a scalar reader found: the value, or the diagnostic of a value
    /// out of range (boxed: only the error path pays for its size); `None`,
    /// not a `what` at all.
    fn scalar<T>(
        &mut self,
        read: Option<Result<T, Box<Diagnostic>>>,
        v: &Yaml,
        key: &str,
        what: &str,
        path: &str,
    ) -> Option<T> {
        let d = match read {
            Some(Ok(x)) => return Some(x),
            Some(Err(d)) => *d,
            None => wrong_type(self.file, v, &format!("`{key}`"), what),
        };
        self.err(d, path);
        None
    }

    /// `{child: X, name: n, <extra>...}`; returns the mapping for the
    /// caller to read its own fields from.
    fn decorator<'y>(
        &mut self,
        node: &mut RawNode,
        value: &'y Yaml,
        extra: &[&str],
        depth: usize,
    ) -> Option<&'y Yaml> {
        let path = node.path.clone();
        let keyword = node.keyword.clone();
        if value.as_map().is_none() {
            let d = wrong_type(
                self.file,
                value,
                &format!("`{keyword}`"),
                &format!(
                    "a mapping `{{ {}child: <node> }}`",
                    extra
                        .iter()
                        .map(|e| format!("{e}: ..., "))
                        .collect::<String>()
                ),
            );
            self.err(d, &path);
            return None;
        }
        let mut allowed = vec!["name", "child"];
        allowed.extend_from_slice(extra);
        self.check_keys(value, &allowed, &path);
        node.name = self.name(value, &path);
        match value.get("child") {
            Some(c) => {
                node.children = vec![self.node(c, &path, depth + 1)];
            }
            None => {
                let d = canopy_diag::missing_key(self.file, value, "child", "key")
                    .note(format!("`{keyword}` decorates exactly one child node"));
                self.err(d, &path);
            }
        }
        Some(value)
    }

    /// Seconds: finite and above 0 (or at least 0 with `zero_ok`).
    fn seconds(&mut self, v: &Yaml, key: &str, path: &str, zero_ok: bool) -> Option<f64> {
        let read = v.as_f64().map(|s| {
            if s.is_finite() && (s > 0.0 || (zero_ok && s == 0.0)) {
                return Ok(s);
            }
            let bound = if zero_ok {
                "at least 0"
            } else {
                "greater than 0"
            };
            Err(Box::new(self.at(
                format!("`{key}`: {s} is out of range (must be finite and {bound})"),
                v.span,
            )))
        });
        self.scalar(read, v, key, "a number", path)
    }

    fn subtree(&mut self, node: &mut RawNode, value: &Yaml, path: &str) {
        let (tree_node, ports) = if value.as_map().is_some() {
            self.check_keys(value, &["name", "tree", "ports"], path);
            node.name = self.name(value, path);
            let Some(t) = value.get("tree") else {
                let d = canopy_diag::missing_key(self.file, value, "tree", "key");
                self.err(d, path);
                return;
            };
            (t, value.get("ports"))
        } else {
            (value, None)
        };
        let Some(tree) = tree_node.as_str() else {
            let d = wrong_type(
                self.file,
                tree_node,
                "`subtree`",
                "a tree name (or `{ tree: NAME, ports: {...} }`)",
            );
            self.err(d, path);
            return;
        };
        if !self.tree_names.contains(tree) {
            let d = self
                .at(format!("undefined subtree `{tree}`"), tree_node.span)
                .suggest(did_you_mean(tree, self.tree_names.iter()))
                .note(format!(
                    "trees defined: {}",
                    quoted_list(&self.tree_names.iter().collect::<Vec<_>>())
                ));
            self.err(d, path);
            return;
        }
        let mut remap = BTreeMap::new();
        if let Some(p) = ports {
            match p.as_map() {
                Some(entries) => {
                    for (k, v) in entries {
                        if !valid_key(&k.text) {
                            let d = self
                                .at(
                                    format!("`{}` is not a valid blackboard key name", k.text),
                                    k.span,
                                )
                                .note(
                                    "keys are letters, digits and `_`, not starting with a digit",
                                );
                            self.err(d, path);
                            continue;
                        }
                        if let Some(binding) = self.binding(v, &format!("port `{}`", k.text), path)
                        {
                            remap.insert(
                                k.text.clone(),
                                RawRemap {
                                    key_span: k.span,
                                    binding,
                                    span: v.span,
                                    text: v.scalar_text().map(str::to_string),
                                },
                            );
                        }
                    }
                }
                None => {
                    let d = wrong_type(
                        self.file,
                        p,
                        "`ports`",
                        "a mapping `{ subtree_key: \"{parent_key}\" | literal }`",
                    );
                    self.err(d, path);
                }
            }
        }
        node.kind = RawKind::Subtree {
            tree: tree.to_string(),
            tree_span: tree_node.span,
            ports: remap,
        };
    }

    /// A `"{key}"` or a literal scalar.
    fn binding(&mut self, v: &Yaml, what: &str, path: &str) -> Option<RawBinding> {
        if let Some(s) = v.as_scalar() {
            if s.is_null() {
                let d = wrong_type(self.file, v, what, "`\"{key}\"` or a literal value");
                self.err(d, path);
                return None;
            }
            if s.quoted || v.as_str().is_some() {
                match key_of(&s.raw) {
                    Some(Ok(k)) => return Some(RawBinding::Key(k)),
                    Some(Err(())) => {
                        let d = self
                            .at(
                                format!("{what}: `{}` is not a valid blackboard key", s.raw),
                                v.span,
                            )
                            .note("write `\"{name}\"`: letters, digits and `_`, not starting with a digit");
                        self.err(d, path);
                        return None;
                    }
                    None => {}
                }
            }
            return scalar_value(v).map(RawBinding::Literal);
        }
        let mut d = wrong_type(self.file, v, what, "`\"{key}\"` or a literal value");
        if let Some(m) = v.as_map() {
            if m.len() == 1 && m[0].1.is_null() {
                d = d.help(format!(
                    "unquoted braces are a YAML mapping: write `\"{{{}}}\"` in quotes",
                    m[0].0.text
                ));
            }
        }
        self.err(d, path);
        None
    }

    fn leaf(&mut self, node: &mut RawNode, spec: &NodeSpec, value: &Yaml, path: &str) {
        let empty = Vec::new();
        let entries: &[(canopy_diag::Key, Yaml)] = if value.is_null() {
            &empty
        } else if let Some(m) = value.as_map() {
            m
        } else {
            let d = wrong_type(
                self.file,
                value,
                &format!("arguments of `{}`", spec.type_name),
                "a mapping of parameters and ports (`{}` for none)",
            )
            .help(format!(
                "write `{}: {{}}` or `{}: {{ param: value }}`",
                spec.type_name, spec.type_name
            ));
            self.err(d, path);
            return;
        };
        let mut allowed: Vec<&str> = vec!["name"];
        allowed.extend(spec.params.iter().map(|p| p.name));
        allowed.extend(spec.ports.iter().map(|p| p.name));
        let mut ok = true;
        for (k, _) in entries {
            if !allowed.contains(&k.text.as_str()) {
                let mut d = unknown_key(self.file, k, &allowed, "parameter");
                d.message = format!("`{}` has no parameter or port `{}`", spec.type_name, k.text);
                self.err(d, path);
                ok = false;
            }
        }
        node.name = self.name(value, path);
        let mut params = BTreeMap::new();
        for p in &spec.params {
            match value.get(p.name) {
                Some(v) => match self.param(spec, p, v, path) {
                    Some(val) => {
                        params.insert(p.name.to_string(), val);
                    }
                    None => ok = false,
                },
                None => match &p.default {
                    Some(d) => {
                        params.insert(p.name.to_string(), d.clone());
                    }
                    None => {
                        let d = self
                            .at(
                                format!(
                                    "missing required parameter `{}` of `{}`",
                                    p.name, spec.type_name
                                ),
                                node.span,
                            )
                            .note(format!("`{}`: {}", p.name, p.doc));
                        self.err(d, path);
                        ok = false;
                    }
                },
            }
        }
        let mut ports = BTreeMap::new();
        for p in &spec.ports {
            match value.get(p.name) {
                Some(v) => match self.port(spec, p, v, path) {
                    Some(b) => {
                        ports.insert(
                            p.name.to_string(),
                            RawPort {
                                binding: b,
                                span: v.span,
                                spec: p.clone(),
                            },
                        );
                    }
                    None => ok = false,
                },
                None => {
                    if let Some(k) = p.default_key {
                        ports.insert(
                            p.name.to_string(),
                            RawPort {
                                binding: RawBinding::Key(k.to_string()),
                                span: node.span,
                                spec: p.clone(),
                            },
                        );
                    } else if p.required {
                        let d = self
                            .at(
                                format!(
                                    "missing required port `{}` of `{}`",
                                    p.name, spec.type_name
                                ),
                                node.span,
                            )
                            .help(format!("bind it: `{}: \"{{{}}}\"`", p.name, p.name))
                            .note(format!("`{}` ({}): {}", p.name, p.ty.name, p.doc));
                        self.err(d, path);
                        ok = false;
                    }
                }
            }
        }
        if ok {
            node.kind = RawKind::Leaf {
                type_name: spec.type_name.to_string(),
                params,
                ports,
            };
        }
    }

    pub(crate) fn param(
        &mut self,
        spec: &NodeSpec,
        p: &ParamSpec,
        v: &Yaml,
        path: &str,
    ) -> Option<Value> {
        let what = format!("parameter `{}` of `{}`", p.name, spec.type_name);
        let bound_key = v.as_str().and_then(key_of).is_some_and(|k| k.is_ok());
        let wrong = |this: &mut Self, expected: &str| {
            let mut d = wrong_type(this.file, v, &what, expected);
            if bound_key {
                d = d.note(
                    "parameters are fixed when the tree loads; only ports bind blackboard entries",
                );
            }
            this.err(d, path);
            None
        };
        match &p.ty {
            ParamType::Bool => match v.as_bool() {
                Some(b) => Some(Value::Bool(b)),
                None => wrong(self, "a boolean (`true` or `false`)"),
            },
            ParamType::Int { min, max } => match v.as_i64() {
                Some(i) => self
                    .in_bounds(v, &what, i, (*min, *max), path)
                    .map(Value::Int),
                None if v.as_f64().is_some() => {
                    let d = wrong_type(self.file, v, &what, "an integer")
                        .help("write a whole number, without a decimal point");
                    self.err(d, path);
                    None
                }
                None => wrong(self, "an integer"),
            },
            ParamType::Float { min, max } => match v.as_f64() {
                Some(f) if f.is_nan() => {
                    let d = self.at(format!("{what}: NaN is not allowed"), v.span);
                    self.err(d, path);
                    None
                }
                Some(f) => self
                    .in_bounds(v, &what, f, (*min, *max), path)
                    .map(Value::Float),
                None => wrong(self, "a number"),
            },
            ParamType::Str { choices } => {
                let Some(s) = v.as_str() else {
                    let mut d = wrong_type(self.file, v, &what, "a string");
                    if let Some(t) = v.scalar_text().filter(|_| !v.is_null()) {
                        d = d.help(format!("write it in quotes: `\"{t}\"`"));
                    }
                    self.err(d, path);
                    return None;
                };
                if bound_key {
                    let d = self
                        .at(
                            format!("{what}: parameters cannot be bound to the blackboard (`{s}`)"),
                            v.span,
                        )
                        .note("parameters are fixed when the tree loads; only ports bind blackboard entries");
                    self.err(d, path);
                    return None;
                }
                if let Some(ch) = choices {
                    if !ch.contains(&s) {
                        let d = self
                            .at(
                                format!("{what}: `{s}` is not one of the accepted values"),
                                v.span,
                            )
                            .suggest(did_you_mean(s, ch.iter().copied()))
                            .note(format!("expected one of: {}", quoted_list(ch)));
                        self.err(d, path);
                        return None;
                    }
                }
                Some(Value::Str(s.to_string()))
            }
        }
    }

    fn port(&mut self, spec: &NodeSpec, p: &PortSpec, v: &Yaml, path: &str) -> Option<RawBinding> {
        let what = format!("port `{}` of `{}`", p.name, spec.type_name);
        let b = self.binding(v, &what, path)?;
        if let RawBinding::Literal(lit) = &b {
            if p.dir != PortDir::In {
                let d = self
                    .at(
                        format!(
                            "{what} is an output: it must be bound to a blackboard key, not a literal ({})",
                            found_text(v)
                        ),
                        v.span,
                    )
                    .help(format!("write `{}: \"{{{}}}\"`", p.name, p.name));
                self.err(d, path);
                return None;
            }
            match literal_for(p, lit, v.scalar_text()) {
                Ok(l) => return Some(RawBinding::Literal(l)),
                Err(msg) => {
                    let d = self.at(format!("{what}: {msg}"), v.span);
                    self.err(d, path);
                    return None;
                }
            }
        }
        Some(b)
    }

    /// The `name:` of a node, checked to be a string.
    fn name(&mut self, value: &Yaml, path: &str) -> Option<String> {
        let n = value.get("name")?;
        match n.scalar_text().filter(|_| !n.is_null()) {
            Some(s) if s.contains(crate::loader::path::NAME_FORBIDDEN) => {
                let d = canopy_diag::Diagnostic::error(format!(
                    "a name cannot contain `>` or `/` (they separate node paths): `{s}`"
                ))
                .at(self.file, n.span);
                self.err(d, path);
                None
            }
            Some(s) if !s.is_empty() => Some(s.to_string()),
            _ => {
                let d = wrong_type(self.file, n, "`name`", "a non-empty string");
                self.err(d, path);
                None
            }
        }
    }

    fn check_keys(&mut self, value: &Yaml, allowed: &[&str], path: &str) {
        if let Some(m) = value.as_map() {
            for (k, _) in m {
                if !allowed.contains(&k.text.as_str()) {
                    let d = unknown_key(self.file, k, allowed, "key");
                    self.err(d, path);
                }
            }
        }
    }
}

/// The most parameters a control kind takes.
const MAX_CONTROL_PARAMS: usize = 2;

/// How a parameter's value is written in a form (`{ seconds: S }`).
fn placeholder(p: &ControlParam) -> &'static str {
    match p.ty {
        ControlParamType::Seconds { .. } => "S",
        ControlParamType::Count | ControlParamType::Threshold => "N",
    }
}

/// Whether the children were given as a (possibly empty) list, either
/// directly or under `children:`; other shapes are reported as such, not
/// as "no children".
fn children_given(value: &Yaml) -> bool {
    value.as_seq().is_some() || value.get("children").is_some_and(|c| c.as_seq().is_some())
}

/// Whether `k` is a valid blackboard key name.
pub(crate) fn valid_key(k: &str) -> bool {
    let mut chars = k.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// A scalar as a literal [`Value`]: quoted → string; else bool, int,
/// float, string. `None` for null and collections.
pub(crate) fn scalar_value(v: &Yaml) -> Option<Value> {
    let s = v.as_scalar()?;
    if s.quoted {
        return Some(Value::Str(s.raw.clone()));
    }
    if s.is_null() {
        return None;
    }
    if let Some(b) = s.as_bool() {
        return Some(Value::Bool(b));
    }
    if let Some(i) = s.as_i64() {
        return Some(Value::Int(i));
    }
    if let Some(f) = s.as_f64() {
        return Some(Value::Float(f));
    }
    Some(Value::Str(s.raw.clone()))
}

/// Checks that a literal converts to the port's type; tries the typed
/// reading first, then the scalar's text as a string (`"5"` for a string
/// port written `5`).
pub(crate) fn literal_for(p: &PortSpec, lit: &Value, text: Option<&str>) -> Result<Value, String> {
    let Some(conv) = p.ty.from_literal else {
        return Err(format!(
            "type `{}` has no literal form: bind it to a blackboard key like `\"{{{}}}\"`",
            p.ty.name, p.name
        ));
    };
    if conv(lit).is_some() {
        return Ok(lit.clone());
    }
    if let Some(t) = text {
        let s = Value::Str(t.to_string());
        if &s != lit && conv(&s).is_some() {
            return Ok(s);
        }
    }
    Err(format!(
        "the literal `{}` does not convert to type `{}`",
        text.map(str::to_string)
            .unwrap_or_else(|| format!("{lit:?}")),
        p.ty.name
    ))
}
