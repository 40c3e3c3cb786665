//! The node registry: each leaf type declares its parameters and ports with
//! types, defaults and one-line docs. The registry is the single source of
//! truth for validation, for `canopy schema`, and for the language reference.

use crate::ir::Value;
use crate::leaf::{BuildError, Leaf, LeafConfig};
use crate::params::ParamsProbe;
use std::any::Any;
use std::collections::BTreeMap;

/// The type of a parameter, with its admissible range.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamType {
    Bool,
    Int {
        min: Option<i64>,
        max: Option<i64>,
    },
    Float {
        min: Option<f64>,
        max: Option<f64>,
    },
    /// A string, optionally restricted to `choices`.
    Str {
        choices: Option<&'static [&'static str]>,
    },
}

/// One declared parameter of a leaf type.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamSpec {
    pub name: &'static str,
    pub ty: ParamType,
    /// `None`: the parameter is required.
    pub default: Option<Value>,
    pub doc: &'static str,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PortDir {
    In,
    Out,
    InOut,
}

/// Converts a tree-file literal into a blackboard value of one type.
pub type LiteralFn = fn(&Value) -> Option<Box<dyn Any + Send>>;

/// The value type behind a blackboard port: a name for diagnostics and
/// schema, and the erased operations the runtime needs.
#[derive(Clone, Copy)]
pub struct BbType {
    /// Shown to users, e.g. `Order`, `f64`, `NextAction`.
    pub name: &'static str,
    pub type_id: fn() -> std::any::TypeId,
    /// Serialises a value of this type for the tick trace.
    pub to_json: fn(&dyn Any) -> serde_json::Value,
    /// Converts a literal written in a tree file (input ports only), or
    /// `None` when this type has no literal form.
    pub from_literal: Option<LiteralFn>,
}

impl std::fmt::Debug for BbType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name)
    }
}

impl PartialEq for BbType {
    fn eq(&self, other: &Self) -> bool {
        (self.type_id)() == (other.type_id)()
    }
}

/// One declared port of a leaf type.
#[derive(Clone, Debug, PartialEq)]
pub struct PortSpec {
    pub name: &'static str,
    pub dir: PortDir,
    pub ty: BbType,
    /// A required port must be bound in the tree file.
    pub required: bool,
    /// Blackboard key used when the port is not bound (`"{key}"` form without
    /// braces), e.g. `next_action`; `None` leaves the port unbound.
    pub default_key: Option<&'static str>,
    pub doc: &'static str,
    /// The literals a tree may write (an input port of a string type);
    /// empty: any literal of the type. The schema offers them as an enum.
    pub choices: &'static [&'static str],
}

/// Actions do things over time; conditions answer at once.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LeafCategory {
    Action,
    Condition,
}

/// Everything known about a leaf type except how to build it.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeSpec {
    pub type_name: &'static str,
    pub category: LeafCategory,
    /// One line.
    pub doc: &'static str,
    pub params: Vec<ParamSpec>,
    pub ports: Vec<PortSpec>,
}

/// Builds a leaf instance from its validated configuration.
pub type Factory<C> =
    Box<dyn Fn(&LeafConfig) -> Result<Box<dyn Leaf<C>>, BuildError> + Send + Sync>;

/// All leaf types a tree may use, for an environment type `C` (the context
/// the leaves act on: a robot, a test double, ...).
pub struct Registry<C> {
    entries: BTreeMap<&'static str, (NodeSpec, Factory<C>, Option<ParamsProbe>)>,
}

impl<C> Default for Registry<C> {
    fn default() -> Self {
        Registry {
            entries: BTreeMap::new(),
        }
    }
}

impl<C> Registry<C> {
    pub fn new() -> Self {
        Self::default()
    }

    /// Registers a leaf type. A second registration of the same name
    /// replaces the first (tests use this to substitute leaves).
    /// Prefer [`Registry::add`] with a [`LeafType`](crate::params::LeafType),
    /// which declares the spec and the factory together.
    pub fn register(&mut self, spec: NodeSpec, factory: Factory<C>) {
        self.entries.insert(spec.type_name, (spec, factory, None));
    }

    /// [`Registry::register`] with the probe that reads the leaf's params
    /// struct (what [`Registry::add`] keeps for the defaults test).
    pub(crate) fn register_probed(
        &mut self,
        spec: NodeSpec,
        factory: Factory<C>,
        probe: ParamsProbe,
    ) {
        self.entries
            .insert(spec.type_name, (spec, factory, Some(probe)));
    }

    pub fn spec(&self, type_name: &str) -> Option<&NodeSpec> {
        self.entries.get(type_name).map(|(s, _, _)| s)
    }

    pub fn factory(&self, type_name: &str) -> Option<&Factory<C>> {
        self.entries.get(type_name).map(|(_, f, _)| f)
    }

    /// The parameters a leaf type registered with [`Registry::add`] reads
    /// from `cfg` (`None`: its params struct's `Default`), as values in
    /// declaration order; `None` for a type registered by hand.
    pub fn params_probe(&self, type_name: &str) -> Option<ParamsProbe> {
        self.entries.get(type_name).and_then(|(_, _, p)| *p)
    }

    /// Every spec, sorted by type name.
    pub fn specs(&self) -> impl Iterator<Item = &NodeSpec> {
        self.entries.values().map(|(s, _, _)| s)
    }

    pub fn type_names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.entries.keys().copied()
    }
}

// Builders for the specs leaves declare (canopy-nodes and the ROS bridge).

/// A float parameter with a default and an inclusive range.
pub fn fparam(
    name: &'static str,
    default: f64,
    min: f64,
    max: f64,
    doc: &'static str,
) -> ParamSpec {
    ParamSpec {
        name,
        ty: ParamType::Float {
            min: Some(min),
            max: Some(max),
        },
        default: Some(Value::Float(default)),
        doc,
    }
}

/// An integer parameter with a default and an inclusive range.
pub fn iparam(
    name: &'static str,
    default: i64,
    min: i64,
    max: i64,
    doc: &'static str,
) -> ParamSpec {
    ParamSpec {
        name,
        ty: ParamType::Int {
            min: Some(min),
            max: Some(max),
        },
        default: Some(Value::Int(default)),
        doc,
    }
}

/// A boolean parameter with a default.
pub fn bparam(name: &'static str, default: bool, doc: &'static str) -> ParamSpec {
    ParamSpec {
        name,
        ty: ParamType::Bool,
        default: Some(Value::Bool(default)),
        doc,
    }
}

/// A string parameter with a default, restricted to `choices` when not empty.
pub fn sparam(
    name: &'static str,
    default: &str,
    choices: &'static [&'static str],
    doc: &'static str,
) -> ParamSpec {
    ParamSpec {
        name,
        ty: ParamType::Str {
            choices: if choices.is_empty() {
                None
            } else {
                Some(choices)
            },
        },
        default: Some(Value::Str(default.to_string())),
        doc,
    }
}

/// A required string parameter restricted to `choices` when not empty.
pub fn sparam_required(
    name: &'static str,
    choices: &'static [&'static str],
    doc: &'static str,
) -> ParamSpec {
    ParamSpec {
        default: None,
        ..sparam(name, "", choices, doc)
    }
}

/// The port builders: one signature and body, a direction each.
macro_rules! port_builders {
    ($($(#[$doc:meta])* $name:ident => $dir:ident;)*) => {$(
        $(#[$doc])*
        pub fn $name(
            name: &'static str,
            ty: BbType,
            default_key: Option<&'static str>,
            doc: &'static str,
        ) -> PortSpec {
            PortSpec {
                name,
                dir: PortDir::$dir,
                ty,
                required: false,
                default_key,
                doc,
                choices: &[],
            }
        }
    )*};
}

port_builders! {
    /// An optional input port, bound to `default_key` when the tree leaves it out.
    in_port => In;
    /// An optional output port, bound to `default_key` when the tree leaves it out.
    out_port => Out;
}
