//! Node paths, as shown in diagnostics, traces and scenario files.
//!
//! A path is the tree name, then each ancestor's *label* followed by `[i]`
//! (`i` the 0-based index of the child descended into; no index below a
//! single-child decorator or a subtree), then the node's own label. A
//! node's label is its `name:` when it has one; for an unnamed `subtree`,
//! the name of the tree it runs; otherwise its keyword (the positional
//! fallback for unnamed nodes). This is BehaviorTree.CPP's `fullPath()`
//! idea: named nodes and subtrees read as words.
//!
//! ```text
//! main > reactive_sequence[1] > repeat > sequence[2] > approach > fallback[0] > tag_approach
//! shopping_mission > mission_bound > shop_until_done[1] > approach > tag_approach
//! ```
//!
//! Node names may not contain `>` or `/`, the path separators a query may
//! use (see `canopy_runtime::trace::analyze::resolve_path`).

use crate::ir::{ControlKind, NodeDef, NodeKind};

/// Whether children of this kind are indexed in paths (composites) or not
/// (decorators and subtrees, which have exactly one child).
pub fn indexes_children(kind: &NodeKind) -> bool {
    matches!(kind, NodeKind::Control(c) if c.spec().indexes_children())
}

/// What a node is called in paths: its `name:`, else (a subtree) the tree
/// it runs, else its keyword.
pub fn label(node: &NodeDef) -> &str {
    if let Some(n) = node.name.as_deref() {
        return n;
    }
    match &node.kind {
        NodeKind::Control(ControlKind::Subtree { tree, .. }) => tree,
        _ => node.keyword(),
    }
}

/// The segment a parent contributes when descending into child `index`.
pub fn ancestor_segment(parent: &NodeDef, index: usize) -> String {
    if indexes_children(&parent.kind) {
        format!("{}[{index}]", label(parent))
    } else {
        label(parent).to_string()
    }
}

/// The last segment: the node's [`label`].
pub fn own_segment(node: &NodeDef) -> &str {
    label(node)
}

/// The characters a node name may not contain: they separate path segments.
pub const NAME_FORBIDDEN: &[char] = &['>', '/'];

/// Calls `f(node, path)` for every node of a tree rooted at `root` of the
/// tree `tree`, depth first, parents before children.
pub fn walk(tree: &str, root: &NodeDef, f: &mut dyn FnMut(&NodeDef, &str)) {
    fn go(node: &NodeDef, prefix: &str, f: &mut dyn FnMut(&NodeDef, &str)) {
        let path = format!("{prefix} > {}", own_segment(node));
        f(node, &path);
        for (i, c) in node.children.iter().enumerate() {
            let child_prefix = format!("{prefix} > {}", ancestor_segment(node, i));
            go(c, &child_prefix, f);
        }
    }
    go(root, tree, f);
}
