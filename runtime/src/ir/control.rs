//! The control and decorator kinds as data: one [`ControlSpec`] per kind
//! (keyword, arity, parameters, docs). The loader parses from it, the
//! schema writer and the docs generator describe from it, and
//! [`ControlKind::keyword`] reads it, so a kind is written down once.

use super::ControlKind;

/// How many children a kind takes and how they are written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arity {
    /// A list of `min..=max` children: `kind: [child, ...]` or
    /// `{ name, children, <params> }`. Paths index these children.
    Children {
        min: usize,
        max: Option<usize>,
        /// What the children are, in order, when their number is bounded
        /// (`condition, then, else`), for the count error.
        roles: &'static str,
        /// Said when the count is wrong and some children are optional.
        note: &'static str,
    },
    /// Exactly one child under `child:` (`{ child, name, <params> }`);
    /// with `bare`, the child node may also be written directly.
    Child { bare: bool },
    /// No children, only parameters (`{ name, <params> }`).
    Leaf,
    /// The named tree, expanded in place (`subtree`).
    Tree,
}

/// The type of a control kind's parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControlParamType {
    /// A whole number from 1 to `u32::MAX`.
    Count,
    /// A number of children, from 1 to the node's child count.
    Threshold,
    /// Seconds of tree time: finite and greater than 0 (or at least 0
    /// with `zero_ok`).
    Seconds { zero_ok: bool },
}

/// What a parameter is when the file does not give it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControlDefault {
    /// It must be given.
    Required,
    /// Absent (the kind has a meaning for "not given": `repeat` forever).
    Absent,
    /// One.
    One,
    /// The number of children.
    AllChildren,
}

/// One parameter of a control kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ControlParam {
    pub name: &'static str,
    pub ty: ControlParamType,
    pub default: ControlDefault,
    /// Short description (overrides and their errors name it).
    pub doc: &'static str,
}

/// The parameter values of one node, in the order of
/// [`ControlSpec::params`]; `None` where absent.
pub type ControlArgs<'a> = &'a [Option<f64>];

/// One control or decorator kind.
#[derive(Clone, Copy, Debug)]
pub struct ControlSpec {
    /// The keyword used in tree files.
    pub keyword: &'static str,
    pub arity: Arity,
    pub params: &'static [ControlParam],
    /// How it is written (for the docs).
    pub form: &'static str,
    /// What it does.
    pub doc: &'static str,
    /// The kind from checked parameter values (`None` for `subtree`,
    /// which the loader builds from the tree it names).
    pub build: Option<fn(ControlArgs) -> ControlKind>,
}

impl ControlSpec {
    /// Whether paths index this kind's children (composites) or not
    /// (decorators and subtrees, which have exactly one child).
    pub fn indexes_children(&self) -> bool {
        matches!(self.arity, Arity::Children { .. })
    }
}

/// Any number of children, at least one.
const LIST: Arity = Arity::Children {
    min: 1,
    max: None,
    roles: "",
    note: "",
};

/// One child, optionally written bare.
const BARE: Arity = Arity::Child { bare: true };

/// One child under `child:`, beside the parameters.
const WRAPPED: Arity = Arity::Child { bare: false };

const fn spec(
    keyword: &'static str,
    arity: Arity,
    params: &'static [ControlParam],
    form: &'static str,
    doc: &'static str,
    build: fn(ControlArgs) -> ControlKind,
) -> ControlSpec {
    ControlSpec {
        keyword,
        arity,
        params,
        form,
        doc,
        build: Some(build),
    }
}

const fn param(
    name: &'static str,
    ty: ControlParamType,
    default: ControlDefault,
    doc: &'static str,
) -> ControlParam {
    ControlParam {
        name,
        ty,
        default,
        doc,
    }
}

fn count(a: ControlArgs, i: usize) -> u32 {
    a.get(i).copied().flatten().unwrap_or(1.0) as u32
}

fn seconds(a: ControlArgs) -> f64 {
    a.first().copied().flatten().unwrap_or(0.0)
}

use ControlDefault::{Absent, AllChildren, One, Required};
use ControlParamType::{Count, Seconds, Threshold};

/// Every control and decorator kind, in the order the docs list them.
pub static CONTROLS: &[ControlSpec] = &[
    spec(
        "sequence",
        LIST,
        &[],
        "`sequence: [child, ...]` or `{ name, children }`",
        "Ticks children in order; fails at the first failure, succeeds when all succeed. A running child is resumed on the next tick (earlier children are not re-ticked).",
        |_| ControlKind::Sequence,
    ),
    spec(
        "reactive_sequence",
        LIST,
        &[],
        "`reactive_sequence: [child, ...]` or `{ name, children }`",
        "Like `sequence`, but re-ticks every child from the first on each tick; a child that fails halts the running one.",
        |_| ControlKind::ReactiveSequence,
    ),
    spec(
        "fallback",
        LIST,
        &[],
        "`fallback: [child, ...]` or `{ name, children }`",
        "Ticks children in order until one succeeds; fails when all fail. A running child is resumed on the next tick.",
        |_| ControlKind::Fallback,
    ),
    spec(
        "reactive_fallback",
        LIST,
        &[],
        "`reactive_fallback: [child, ...]` or `{ name, children }`",
        "Like `fallback`, but re-ticks from the first child on each tick; a higher-priority child that succeeds halts the running one.",
        |_| ControlKind::ReactiveFallback,
    ),
    spec(
        "parallel",
        LIST,
        &[
            param("success_threshold", Threshold, AllChildren, "children that must succeed"),
            param("failure_threshold", Threshold, One, "children whose failure fails the node"),
        ],
        "`parallel: { success_threshold: N, failure_threshold: M, children: [...] }` (or a plain list)",
        "Ticks all children each tick; succeeds once N succeeded (default: all), fails once M failed (default: 1); the others are halted. Thresholds are 1..=number of children.",
        |a| ControlKind::Parallel {
            success_threshold: count(a, 0) as usize,
            failure_threshold: count(a, 1) as usize,
        },
    ),
    spec(
        "inverter",
        BARE,
        &[],
        "`inverter: <child>` or `{ child, name }`",
        "Success becomes Failure and Failure becomes Success; Running stays.",
        |_| ControlKind::Inverter,
    ),
    spec(
        "force_success",
        BARE,
        &[],
        "`force_success: <child>` or `{ child, name }`",
        "Success once the child finishes, whatever its result.",
        |_| ControlKind::ForceSuccess,
    ),
    spec(
        "force_failure",
        BARE,
        &[],
        "`force_failure: <child>` or `{ child, name }`",
        "Failure once the child finishes, whatever its result.",
        |_| ControlKind::ForceFailure,
    ),
    spec(
        "timeout",
        WRAPPED,
        &[param("seconds", Seconds { zero_ok: false }, Required, "seconds before the child is halted")],
        "`timeout: { seconds: S, child }`",
        "Fails, halting the child, once the child has been running S seconds (S > 0) of tree time.",
        |a| ControlKind::Timeout { seconds: seconds(a) },
    ),
    spec(
        "retry",
        WRAPPED,
        &[param("attempts", Count, Required, "attempts in all")],
        "`retry: { attempts: N, child }`",
        "Re-runs a failing child up to N times in all (N >= 1); fails when the last attempt fails.",
        |a| ControlKind::Retry { attempts: count(a, 0) },
    ),
    spec(
        "repeat",
        WRAPPED,
        &[param("count", Count, Absent, "iterations in all")],
        "`repeat: { count: N, child }` (`count` optional: forever)",
        "Re-runs a succeeding child N times in all (N >= 1), or forever; fails as soon as the child fails.",
        |a| ControlKind::Repeat {
            count: a.first().copied().flatten().map(|c| c as u32),
        },
    ),
    spec(
        "wait",
        Arity::Leaf,
        &[param("seconds", Seconds { zero_ok: true }, Required, "seconds to wait")],
        "`wait: { seconds: S }`",
        "Running for S seconds of tree time (S >= 0), then Success.",
        |a| ControlKind::Wait { seconds: seconds(a) },
    ),
    spec(
        "if_then_else",
        Arity::Children {
            min: 2,
            max: Some(3),
            roles: "condition, then, else",
            note: "with 2 children the else branch is Failure",
        },
        &[],
        "`if_then_else: [condition, then, else]` (else optional)",
        "Ticks the condition; then the then-branch on Success, the else-branch (or Failure) on Failure.",
        |_| ControlKind::IfThenElse,
    ),
    ControlSpec {
        keyword: "subtree",
        arity: Arity::Tree,
        params: &[],
        form: "`subtree: NAME` or `{ tree: NAME, ports: { key: \"{parent_key}\" | literal } }`",
        doc: "Runs the tree NAME in place. `ports` renames the subtree's blackboard keys to the parent's (or gives input ports a literal); keys not listed are shared under the same name.",
        build: None,
    },
];

/// The spec of the kind written `keyword`, if it is a control kind.
pub fn control_spec(keyword: &str) -> Option<&'static ControlSpec> {
    CONTROLS.iter().find(|c| c.keyword == keyword)
}

/// Whether `keyword` names a control or decorator kind.
pub fn is_control(keyword: &str) -> bool {
    control_spec(keyword).is_some()
}

impl ControlKind {
    /// This kind's entry in [`CONTROLS`].
    pub fn spec(&self) -> &'static ControlSpec {
        // The one place the enum meets the table; a test checks each
        // index against the kind the entry builds.
        let i = match self {
            ControlKind::Sequence => 0,
            ControlKind::ReactiveSequence => 1,
            ControlKind::Fallback => 2,
            ControlKind::ReactiveFallback => 3,
            ControlKind::Parallel { .. } => 4,
            ControlKind::Inverter => 5,
            ControlKind::ForceSuccess => 6,
            ControlKind::ForceFailure => 7,
            ControlKind::Timeout { .. } => 8,
            ControlKind::Retry { .. } => 9,
            ControlKind::Repeat { .. } => 10,
            ControlKind::Wait { .. } => 11,
            ControlKind::IfThenElse => 12,
            ControlKind::Subtree { .. } => 13,
        };
        &CONTROLS[i]
    }

    /// The keyword used in tree files.
    pub fn keyword(&self) -> &'static str {
        self.spec().keyword
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_entry_builds_its_own_kind() {
        let args = [Some(2.0), Some(1.0)];
        for (i, c) in CONTROLS.iter().enumerate() {
            let kind = match c.build {
                Some(b) => b(&args),
                None => ControlKind::Subtree {
                    tree: "t".into(),
                    remap: Default::default(),
                },
            };
            assert!(std::ptr::eq(kind.spec(), &CONTROLS[i]), "{}", c.keyword);
            assert_eq!(kind.keyword(), c.keyword);
            assert_eq!(control_spec(c.keyword).map(|s| s.keyword), Some(c.keyword));
        }
        let mut words: Vec<&str> = CONTROLS.iter().map(|c| c.keyword).collect();
        words.sort();
        words.dedup();
        assert_eq!(words.len(), CONTROLS.len(), "keywords are unique");
    }
}
