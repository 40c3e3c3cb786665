//! Node paths, as shown in diagnostics, traces and scenario files.
//!
//! A path is the tree name, then each ancestor as `keyword[i]` (`i` the
//! 0-based index of the child descended into; no index below a single-child
//! decorator or a subtree), then the node's own keyword, or its `name:`
//! when it has one:
//!
//! ```text
//! main > reactive_sequence[1] > repeat > sequence[2] > subtree
//! ```

use crate::ir::{ControlKind, NodeDef, NodeKind};

/// Whether children of this kind are indexed in paths (composites) or not
/// (decorators and subtrees, which have exactly one child).
pub fn indexes_children(kind: &NodeKind) -> bool {
    matches!(
        kind,
        NodeKind::Control(
            ControlKind::Sequence
                | ControlKind::ReactiveSequence
                | ControlKind::Fallback
                | ControlKind::ReactiveFallback
                | ControlKind::Parallel { .. }
                | ControlKind::IfThenElse
        )
    )
}

/// The segment a parent contributes when descending into child `index`.
pub fn ancestor_segment(parent: &NodeDef, index: usize) -> String {
    if indexes_children(&parent.kind) {
        format!("{}[{index}]", parent.keyword())
    } else {
        parent.keyword().to_string()
    }
}

/// The last segment: the node's `name:` when given, else its keyword.
pub fn own_segment(node: &NodeDef) -> &str {
    node.name.as_deref().unwrap_or_else(|| node.keyword())
}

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
