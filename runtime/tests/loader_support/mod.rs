//! A small registry of instrumented test leaves for the loader tests.
//!
//! The leaves count their ticks in a shared counter so a test can tell the
//! tree was built from them; the loader itself only reads their specs.

#![allow(dead_code)]

use canopy_runtime::ir::Value;
use canopy_runtime::registry::{
    BbType, LeafCategory, NodeSpec, ParamSpec, ParamType, PortDir, PortSpec, Registry,
};
use canopy_runtime::{bb_type, Ctx, Leaf, Status};
use std::any::Any;

/// A blob with no literal form.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Blob(pub Vec<u8>);

fn f64_lit(v: &Value) -> Option<Box<dyn Any + Send>> {
    match v {
        Value::Float(f) => Some(Box::new(*f)),
        Value::Int(i) => Some(Box::new(*i as f64)),
        _ => None,
    }
}

fn i64_lit(v: &Value) -> Option<Box<dyn Any + Send>> {
    match v {
        Value::Int(i) => Some(Box::new(*i)),
        _ => None,
    }
}

fn bool_lit(v: &Value) -> Option<Box<dyn Any + Send>> {
    match v {
        Value::Bool(b) => Some(Box::new(*b)),
        _ => None,
    }
}

fn string_lit(v: &Value) -> Option<Box<dyn Any + Send>> {
    match v {
        Value::Str(s) => Some(Box::new(s.clone())),
        _ => None,
    }
}

pub fn f64_ty() -> BbType {
    bb_type!(f64, f64_lit)
}
pub fn i64_ty() -> BbType {
    bb_type!(i64, i64_lit)
}
pub fn bool_ty() -> BbType {
    bb_type!(bool, bool_lit)
}
pub fn string_ty() -> BbType {
    bb_type!(String, string_lit)
}
pub fn blob_ty() -> BbType {
    bb_type!(Blob)
}

/// Succeeds at once.
struct Instant;

impl Leaf<u64> for Instant {
    fn on_start(&mut self, ctx: &mut Ctx<'_, u64>) -> Status {
        *ctx.env += 1;
        Status::Success
    }
}

fn port(
    name: &'static str,
    dir: PortDir,
    ty: BbType,
    required: bool,
    default_key: Option<&'static str>,
) -> PortSpec {
    PortSpec {
        name,
        dir,
        ty,
        required,
        default_key,
        doc: "a test port",
        choices: &[],
    }
}

fn param(
    name: &'static str,
    ty: ParamType,
    default: Option<Value>,
    doc: &'static str,
) -> ParamSpec {
    ParamSpec {
        name,
        ty,
        default,
        doc,
    }
}

/// An action leaf's spec with only ports.
fn action_without_params(
    type_name: &'static str,
    doc: &'static str,
    ports: Vec<PortSpec>,
) -> NodeSpec {
    NodeSpec {
        type_name,
        category: LeafCategory::Action,
        doc,
        params: vec![],
        ports,
    }
}

/// The test registry, over an environment that counts ticks.
pub fn registry() -> Registry<u64> {
    let mut r = Registry::new();
    let specs = vec![
        NodeSpec {
            type_name: "move_to",
            category: LeafCategory::Action,
            doc: "Drives to a goal distance.",
            params: vec![
                param(
                    "speed",
                    ParamType::Float {
                        min: Some(0.0),
                        max: Some(2.0),
                    },
                    Some(Value::Float(1.0)),
                    "Speed, m/s.",
                ),
                param(
                    "mode",
                    ParamType::Str {
                        choices: Some(&["fast", "slow"]),
                    },
                    Some(Value::Str("fast".into())),
                    "Driving mode.",
                ),
                param(
                    "attempts",
                    ParamType::Int {
                        min: Some(1),
                        max: Some(10),
                    },
                    Some(Value::Int(3)),
                    "Tries before failing.",
                ),
                param(
                    "verbose",
                    ParamType::Bool,
                    Some(Value::Bool(false)),
                    "Log more.",
                ),
            ],
            ports: vec![
                port("goal", PortDir::In, f64_ty(), true, None),
                port("reached", PortDir::Out, bool_ty(), false, None),
            ],
        },
        NodeSpec {
            type_name: "detect",
            category: LeafCategory::Condition,
            doc: "Whether something is seen.",
            params: vec![param(
                "threshold",
                ParamType::Float {
                    min: Some(0.0),
                    max: Some(1.0),
                },
                None,
                "Confidence threshold.",
            )],
            ports: vec![port(
                "target",
                PortDir::Out,
                string_ty(),
                false,
                Some("target"),
            )],
        },
        NodeSpec {
            type_name: "say",
            category: LeafCategory::Action,
            doc: "Says something.",
            params: vec![param(
                "text",
                ParamType::Str { choices: None },
                None,
                "What to say.",
            )],
            ports: vec![port("message", PortDir::In, string_ty(), false, None)],
        },
        action_without_params(
            "count",
            "Counts into an integer.",
            vec![
                port("n", PortDir::Out, i64_ty(), true, None),
                port("total", PortDir::InOut, i64_ty(), false, None),
            ],
        ),
        action_without_params(
            "read_blob",
            "Reads a blob.",
            vec![port("data", PortDir::In, blob_ty(), true, None)],
        ),
        NodeSpec {
            type_name: "ok",
            category: LeafCategory::Condition,
            doc: "Always succeeds.",
            params: vec![],
            ports: vec![],
        },
    ];
    for s in specs {
        r.register(s, Box::new(|_| Ok(Box::new(Instant) as Box<dyn Leaf<u64>>)));
    }
    r
}
