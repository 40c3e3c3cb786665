//! Stable diagnostic codes: a short kebab-case name per kind of problem,
//! for `canopy check --format json|short`, editors and tests (which match
//! codes, not prose). A diagnostic built with an explicit
//! [`crate::Diagnostic::code`] keeps it; the others are classified here
//! from their message, which every producer words the same way.

/// `(code, what it means, message pattern)`; the first pattern that the
/// message contains wins, so specific ones come first.
pub const CODES: &[(&str, &str, &str)] = &[
    (
        "yaml-syntax",
        "the file is not valid YAML",
        "YAML syntax error",
    ),
    (
        "yaml-duplicate-key",
        "a mapping has the same key twice",
        "duplicate key",
    ),
    (
        "unknown-kind",
        "a node kind that does not exist",
        "unknown node kind",
    ),
    (
        "unknown-leaf",
        "a leaf type the registry does not have",
        "unknown leaf type",
    ),
    (
        "unknown-param",
        "a parameter or port the node does not declare",
        "has no parameter",
    ),
    ("unknown-key", "a key that is not accepted here", "unknown "),
    ("missing-key", "a required key is missing", "missing "),
    ("out-of-range", "a number outside its range", "out of range"),
    (
        "bad-choice",
        "a string outside a parameter's choices",
        "is not one of the accepted values",
    ),
    (
        "undefined-subtree",
        "a subtree names no tree",
        "undefined subtree",
    ),
    (
        "subtree-cycle",
        "subtrees that reach themselves",
        "subtree cycle",
    ),
    (
        "unused-remap",
        "a subtree port remap the subtree never uses",
        "has no port bound to",
    ),
    (
        "include-cycle",
        "files that include themselves",
        "include cycle",
    ),
    (
        "include-missing",
        "an include file that cannot be read",
        "missing include file",
    ),
    (
        "duplicate-tree",
        "two trees with one name",
        "duplicate tree name",
    ),
    ("duplicate-name", "two things with one name", "duplicate"),
    (
        "bb-type-conflict",
        "a blackboard key bound with two types",
        "type conflict",
    ),
    (
        "bb-bad-key",
        "a malformed blackboard key",
        "not a valid blackboard key",
    ),
    (
        "output-literal",
        "an output port given a literal",
        "is an output",
    ),
    (
        "bad-literal",
        "a literal that does not convert to the port's type",
        "literal",
    ),
    (
        "child-count",
        "a node with the wrong number of children",
        "child",
    ),
    ("too-deep", "nesting beyond the limit", "deeper than"),
    ("too-big", "more nodes or files than the limit", "more than"),
    ("no-main-tree", "no tree to run", "main_tree"),
    ("bad-name", "a name that cannot be used", "name"),
    ("wrong-type", "a value of the wrong type", "expected "),
    ("unreadable", "a file that cannot be read", "cannot read"),
];

/// The code for a diagnostic message without an explicit one (`other` when
/// no pattern matches).
pub fn classify(message: &str) -> &'static str {
    CODES
        .iter()
        .find(|(_, _, pat)| message.contains(pat))
        .map(|(c, _, _)| *c)
        .unwrap_or("other")
}
