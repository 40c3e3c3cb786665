//! The tree-file loader: YAML text to a validated [`TreeSet`].
//!
//! Loading checks everything before the first tick (syntax, kinds, leaves,
//! parameters, ports, child counts, subtrees and their cycles, includes and
//! theirs, blackboard types, nesting depth) and reports every problem it
//! finds as a [`Diagnostic`] with `file:line:col`, the node path and the
//! source line. The language is described in `docs/tree-language.md`.

mod expand;
mod node;
pub(crate) use node::scalar_value;
pub mod overrides;
pub mod path;

use crate::ir::{OnFinish, TreeSet};
use crate::registry::Registry;
use canopy_diag::{
    did_you_mean, quoted_list, unknown_key, wrong_type, Diagnostic, SourceFile, Span, Yaml,
};
use node::{NodeParser, RawKind, RawNode};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The deepest a tree may nest, counting every node from the root, with
/// subtrees expanded.
pub const MAX_TREE_DEPTH: usize = 64;

/// At most this many nodes in all trees of one load, subtrees expanded.
pub const MAX_EXPANDED_NODES: usize = 100_000;

/// At most this many files (entry and includes) per load.
pub const MAX_FILES: usize = 256;

/// Top-level keys of a tree file.
pub const TOP_LEVEL_KEYS: &[&str] = &["trees", "include", "main_tree"];

/// Loads a tree file and its includes.
pub fn load_file<C>(path: &Path, registry: &Registry<C>) -> Result<TreeSet, Vec<Diagnostic>> {
    let file =
        SourceFile::read(path).map_err(|e| vec![Diagnostic::error(e.to_string()).in_file(path)])?;
    load_source(file, registry)
}

/// Loads tree text held in memory; `path` names it in diagnostics and
/// anchors relative includes (which are read from disk).
pub fn load_str<C>(
    path: &Path,
    text: &str,
    registry: &Registry<C>,
) -> Result<TreeSet, Vec<Diagnostic>> {
    load_source(SourceFile::new(path, text), registry)
}

/// Loads an already-read source file.
pub fn load_source<C>(
    file: Arc<SourceFile>,
    registry: &Registry<C>,
) -> Result<TreeSet, Vec<Diagnostic>> {
    let mut l = Loader {
        reg: registry,
        diags: Vec::new(),
        files: Vec::new(),
        loaded: BTreeSet::new(),
        trees: BTreeMap::new(),
        main_tree: None,
    };
    let canon = std::fs::canonicalize(&file.path).unwrap_or_else(|_| file.path.clone());
    l.loaded.insert(canon.clone());
    let mut stack = vec![(canon, file.path.clone())];
    l.visit(file, &mut stack, true);
    l.finish()
}

/// Nodes in a raw tree, the root included (iterative: any depth).
fn count_nodes(root: &RawNode) -> usize {
    let mut n = 0;
    let mut stack = vec![root];
    while let Some(r) = stack.pop() {
        n += 1;
        stack.extend(r.children.iter());
    }
    n
}

/// `"{key}"` → `Some(Ok(key))`; a string in braces that is not a valid key
/// → `Some(Err(()))`; anything else (a literal) → `None`.
pub(crate) fn key_of(s: &str) -> Option<Result<String, ()>> {
    let inner = s.strip_prefix('{')?.strip_suffix('}')?;
    if node::valid_key(inner) {
        Some(Ok(inner.to_string()))
    } else {
        Some(Err(()))
    }
}

/// The [`TreeSet::digest`] of the files read.
fn digest(files: &[Arc<SourceFile>]) -> String {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    for f in files {
        h.update((f.text.len() as u64).to_le_bytes());
        h.update(f.text.as_bytes());
    }
    let hex: String = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
    format!("sha256:{hex}")
}

/// One tree definition as found in a file.
struct TreeEntry {
    file: Arc<SourceFile>,
    key_span: Span,
    root: Yaml,
    on_finish: OnFinish,
}

/// A parsed tree definition, ready to expand.
pub(crate) struct RawTree {
    pub name: String,
    pub file: Arc<SourceFile>,
    pub loc_file: Arc<PathBuf>,
    pub key_span: Span,
    pub root: RawNode,
    pub on_finish: OnFinish,
}

struct Loader<'r, C> {
    reg: &'r Registry<C>,
    diags: Vec<Diagnostic>,
    files: Vec<Arc<SourceFile>>,
    /// Canonical paths already read.
    loaded: BTreeSet<PathBuf>,
    trees: BTreeMap<String, TreeEntry>,
    main_tree: Option<(String, Span, Arc<SourceFile>)>,
}

impl<C> Loader<'_, C> {
    fn visit(&mut self, file: Arc<SourceFile>, stack: &mut Vec<(PathBuf, PathBuf)>, entry: bool) {
        self.files.push(file.clone());
        let doc = match canopy_diag::yaml::parse(&file) {
            Ok(d) => d,
            Err(d) => {
                self.diags.push(d);
                return;
            }
        };
        let Some(top) = doc.as_map() else {
            let what = if doc.is_null() {
                "this file is empty"
            } else {
                "found something else"
            };
            self.diags.push(
                Diagnostic::error(format!(
                    "a tree file is a mapping with a `trees:` key; {what}"
                ))
                .at(&file, doc.head_span())
                .help("start with `trees:` and one `name: <node>` entry per tree"),
            );
            return;
        };
        let mut unknown = false;
        for (k, _) in top {
            if !TOP_LEVEL_KEYS.contains(&k.text.as_str()) {
                unknown = true;
                self.diags
                    .push(unknown_key(&file, k, TOP_LEVEL_KEYS, "top-level key"));
            }
        }
        if !unknown && doc.get("trees").is_none() && doc.get("include").is_none() {
            self.diags.push(
                Diagnostic::error("a tree file needs a `trees:` (or `include:`) key")
                    .at(&file, doc.head_span()),
            );
        }
        if let Some(m) = doc.get("main_tree") {
            match m.as_str() {
                Some(s) if entry => self.main_tree = Some((s.to_string(), m.span, file.clone())),
                Some(_) => {}
                None => self
                    .diags
                    .push(wrong_type(&file, m, "`main_tree`", "a tree name")),
            }
        }
        if let Some(t) = doc.get("trees") {
            self.trees_of(&file, t);
        }
        if let Some(inc) = doc.get("include") {
            let Some(items) = inc.as_seq() else {
                self.diags.push(
                    wrong_type(&file, inc, "`include`", "a list of file paths")
                        .help("write `include: [other.yaml]`"),
                );
                return;
            };
            for item in items {
                self.include(&file, item, stack);
            }
        }
    }

    fn include(
        &mut self,
        file: &Arc<SourceFile>,
        item: &Yaml,
        stack: &mut Vec<(PathBuf, PathBuf)>,
    ) {
        let Some(rel) = item.as_str() else {
            self.diags
                .push(wrong_type(file, item, "include", "a file path"));
            return;
        };
        let base = file.path.parent().unwrap_or(Path::new(""));
        let target = base.join(rel);
        let canon = match std::fs::canonicalize(&target) {
            Ok(c) => c,
            Err(e) => {
                self.diags.push(
                    Diagnostic::error(format!("missing include file `{}`: {e}", target.display()))
                        .at(file, item.span)
                        .note("include paths are relative to the including file"),
                );
                return;
            }
        };
        if let Some(i) = stack.iter().position(|(c, _)| *c == canon) {
            let chain: Vec<String> = stack[i..]
                .iter()
                .map(|(_, p)| p.display().to_string())
                .chain(std::iter::once(target.display().to_string()))
                .collect();
            self.diags.push(
                Diagnostic::error(format!("include cycle: {}", chain.join(" -> ")))
                    .at(file, item.span),
            );
            return;
        }
        if !self.loaded.insert(canon.clone()) {
            return; // already read through another include
        }
        if self.files.len() >= MAX_FILES {
            self.diags.push(
                Diagnostic::error(format!("more than {MAX_FILES} files included"))
                    .at(file, item.span),
            );
            return;
        }
        let inc = match SourceFile::read(&target) {
            Ok(f) => f,
            Err(e) => {
                self.diags
                    .push(Diagnostic::error(e.to_string()).at(file, item.span));
                return;
            }
        };
        stack.push((canon, target));
        self.visit(inc, stack, false);
        stack.pop();
    }

    fn trees_of(&mut self, file: &Arc<SourceFile>, t: &Yaml) {
        let Some(entries) = t.as_map() else {
            self.diags.push(
                wrong_type(file, t, "`trees`", "a mapping of tree names to nodes")
                    .help("write `trees:` then `  name:` and the tree's root node below it"),
            );
            return;
        };
        for (k, v) in entries {
            if let Some(first) = self.trees.get(&k.text) {
                self.diags.push(
                    Diagnostic::error(format!("duplicate tree name `{}`", k.text))
                        .at(file, k.span)
                        .related("first defined here", &first.file, first.key_span, None),
                );
                continue;
            }
            if !node::valid_key(&k.text) {
                self.diags.push(
                    Diagnostic::error(format!("`{}` is not a valid tree name", k.text))
                        .at(file, k.span)
                        .note("tree names are letters, digits and `_`, not starting with a digit"),
                );
                continue;
            }
            // Long form: `{ on_finish: end|restart, root: <node> }`.
            let long = v.as_map().is_some_and(|m| {
                m.iter()
                    .any(|(k, _)| k.text == "root" || k.text == "on_finish")
            });
            let (root, on_finish) = if long {
                for (kk, _) in v.as_map().unwrap_or(&[]) {
                    if kk.text != "root" && kk.text != "on_finish" {
                        self.diags.push(
                            unknown_key(file, kk, &["root", "on_finish"], "tree key")
                                .node(k.text.clone()),
                        );
                    }
                }
                let on_finish = match v.get("on_finish") {
                    None => OnFinish::End,
                    Some(o) => match o.as_str() {
                        Some("end") => OnFinish::End,
                        Some("restart") => OnFinish::Restart,
                        _ => {
                            let text = o.scalar_text().unwrap_or("");
                            self.diags.push(
                                Diagnostic::error(format!(
                                    "`on_finish`: expected `end` or `restart`, found {}",
                                    canopy_diag::found_text(o)
                                ))
                                .at(file, o.span)
                                .node(k.text.clone())
                                .suggest(did_you_mean(text, ["end", "restart"])),
                            );
                            OnFinish::End
                        }
                    },
                };
                match v.get("root") {
                    Some(r) => (r.clone(), on_finish),
                    None => {
                        self.diags.push(
                            canopy_diag::missing_key(file, v, "root", "key").node(k.text.clone()),
                        );
                        continue;
                    }
                }
            } else {
                (v.clone(), OnFinish::End)
            };
            self.trees.insert(
                k.text.clone(),
                TreeEntry {
                    file: file.clone(),
                    key_span: k.span,
                    root,
                    on_finish,
                },
            );
        }
    }

    fn finish(mut self) -> Result<TreeSet, Vec<Diagnostic>> {
        let names: BTreeSet<String> = self.trees.keys().cloned().collect();
        let mut raw = BTreeMap::new();
        let mut loc_files: BTreeMap<PathBuf, Arc<PathBuf>> = BTreeMap::new();
        for (name, t) in &self.trees {
            let mut p = NodeParser {
                reg: self.reg,
                file: &t.file,
                tree_names: &names,
                diags: &mut self.diags,
            };
            let root = p.node(&t.root, name, 1);
            let loc_file = loc_files
                .entry(t.file.path.clone())
                .or_insert_with(|| Arc::new(t.file.path.clone()))
                .clone();
            raw.insert(
                name.clone(),
                RawTree {
                    name: name.clone(),
                    file: t.file.clone(),
                    loc_file,
                    key_span: t.key_span,
                    root,
                    on_finish: t.on_finish,
                },
            );
        }
        // Nodes written out, before any expansion: a file with too many of
        // them is said to be too large as written (the expansion's bound
        // below speaks of subtrees used many times, which would mislead).
        let written: usize = raw.values().map(|t| count_nodes(&t.root)).sum();
        if written > MAX_EXPANDED_NODES {
            let mut d = Diagnostic::error(format!(
                "the trees define {written} nodes, more than the {MAX_EXPANDED_NODES} one load may hold"
            ))
            .help("split the mission into smaller trees, and reuse parts with `subtree`");
            if let Some(t) = raw.values().next() {
                d = d.at(&t.file, t.key_span);
            }
            return Err(vec![d]);
        }
        self.cycles(&raw);
        let mut trees = BTreeMap::new();
        {
            let mut ex = expand::Expander::new(&raw, &mut self.diags);
            for name in raw.keys() {
                if let Some(t) = ex.tree(name) {
                    trees.insert(name.clone(), t);
                }
            }
        }
        let main = self.pick_main();
        let mut diags = self.diags;
        // Deterministic: by file (in reading order), line, column, message;
        // the same problem seen through several subtree expansions once.
        let order: BTreeMap<PathBuf, usize> = self
            .files
            .iter()
            .enumerate()
            .map(|(i, f)| (f.path.clone(), i))
            .rev()
            .collect();
        diags.sort_by(|a, b| {
            let ka = (
                order.get(&a.file).copied().unwrap_or(usize::MAX),
                a.line,
                a.col,
                &a.message,
            );
            let kb = (
                order.get(&b.file).copied().unwrap_or(usize::MAX),
                b.line,
                b.col,
                &b.message,
            );
            ka.cmp(&kb)
        });
        diags.dedup_by(|a, b| {
            a.file == b.file && a.line == b.line && a.col == b.col && a.message == b.message
        });
        canopy_diag::cap_per_file(&mut diags);
        match main {
            Some(main) if diags.is_empty() => Ok(TreeSet {
                trees,
                main,
                files: self.files.iter().map(|f| f.path.clone()).collect(),
                digest: Some(digest(&self.files)),
            }),
            _ => Err(diags),
        }
    }

    fn pick_main(&mut self) -> Option<String> {
        let entry = self.files.first()?.clone();
        if let Some((name, span, file)) = &self.main_tree {
            if self.trees.contains_key(name) {
                return Some(name.clone());
            }
            self.diags.push(
                Diagnostic::error(format!("`main_tree`: no tree named `{name}`"))
                    .at(file, *span)
                    .suggest(did_you_mean(name, self.trees.keys()))
                    .note(format!(
                        "trees defined: {}",
                        quoted_list(&self.trees.keys().collect::<Vec<_>>())
                    )),
            );
            return None;
        }
        if self.trees.contains_key("main") {
            return Some("main".into());
        }
        if self.trees.len() == 1 {
            return self.trees.keys().next().cloned();
        }
        if self.diags.is_empty() {
            let msg = if self.trees.is_empty() {
                "no trees defined".to_string()
            } else {
                format!(
                    "which tree runs? there is no tree named `main` and no `main_tree:` (trees: {})",
                    quoted_list(&self.trees.keys().collect::<Vec<_>>())
                )
            };
            self.diags.push(
                Diagnostic::error(msg)
                    .at(&entry, Span::point(0))
                    .help("add `main_tree: <name>` at the top level"),
            );
        }
        None
    }

    /// Reports each cycle of subtree references once, at the reference that
    /// closes it.
    fn cycles(&mut self, raw: &BTreeMap<String, RawTree>) {
        #[derive(Clone, Copy, PartialEq)]
        enum Mark {
            New,
            Active,
            Done,
        }
        struct Ref<'a> {
            target: &'a str,
            span: Span,
            path: &'a str,
        }
        fn refs<'a>(n: &'a RawNode, out: &mut Vec<Ref<'a>>) {
            if let RawKind::Subtree {
                tree, tree_span, ..
            } = &n.kind
            {
                out.push(Ref {
                    target: tree,
                    span: *tree_span,
                    path: &n.path,
                });
            }
            for c in &n.children {
                refs(c, out);
            }
        }
        let graph: BTreeMap<&str, Vec<Ref<'_>>> = raw
            .iter()
            .map(|(k, t)| {
                let mut v = Vec::new();
                refs(&t.root, &mut v);
                (k.as_str(), v)
            })
            .collect();
        let mut mark: BTreeMap<&str, Mark> = graph.keys().map(|k| (*k, Mark::New)).collect();
        // Iterative DFS: (tree, next edge index).
        for start in graph.keys() {
            if mark[start] != Mark::New {
                continue;
            }
            let mut stack: Vec<(&str, usize)> = vec![(start, 0)];
            mark.insert(start, Mark::Active);
            while let Some((node, i)) = stack.last().copied() {
                let edges = &graph[node];
                if i >= edges.len() {
                    mark.insert(node, Mark::Done);
                    stack.pop();
                    continue;
                }
                if let Some(top) = stack.last_mut() {
                    top.1 += 1;
                }
                let e = &edges[i];
                match mark.get(e.target).copied() {
                    Some(Mark::New) => {
                        mark.insert(e.target, Mark::Active);
                        stack.push((e.target, 0));
                    }
                    Some(Mark::Active) => {
                        let from = stack.iter().position(|(t, _)| *t == e.target).unwrap_or(0);
                        let chain: Vec<&str> = stack[from..]
                            .iter()
                            .map(|(t, _)| *t)
                            .chain(std::iter::once(e.target))
                            .collect();
                        let file = &raw[node].file;
                        self.diags.push(
                            Diagnostic::error(format!("subtree cycle: {}", chain.join(" -> ")))
                                .at(file, e.span)
                                .node(e.path),
                        );
                    }
                    _ => {}
                }
            }
        }
    }
}
