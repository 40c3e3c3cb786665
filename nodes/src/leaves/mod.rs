//! Mission leaves that are not motions: semantic mapping, order parsing,
//! the junction decision, and small bookkeeping leaves the trees use.

pub mod bookkeeping;
pub mod decide_next_action;
pub mod parse_order;
pub mod semantic_mapping;

use canopy_runtime::ir::Value;
use canopy_runtime::{BuildError, Ctx, InPort, LeafConfig};

/// A `policy` input port: `rule`, `graph` or `llm`. A tree writes a
/// literal where it must be one (the rule fallback of the MainController);
/// left unbound it reads the run's `{policy}` entry, which `canopy run
/// --policy` sets. Unset reads as `rule`, the offline default.
pub(crate) struct PolicyPort {
    port: InPort<String>,
}

/// The values a policy port accepts.
pub(crate) const POLICIES: [&str; 3] = ["rule", "graph", "llm"];

const EXPECTED: &str = "expected `rule`, `graph` or `llm`";

/// Which policy a port names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum PolicyKind {
    Rule,
    Graph,
    Llm,
}

impl PolicyPort {
    /// Resolves the port, rejecting a literal that names no policy before
    /// the first tick.
    pub(crate) fn from_config(cfg: &LeafConfig, name: &str) -> Result<Self, BuildError> {
        if let Some(lit) = cfg.ports.get(name).and_then(|p| p.literal.as_ref()) {
            if !matches!(lit, Value::Str(s) if POLICIES.contains(&s.as_str())) {
                return Err(BuildError::Port {
                    path: cfg.path.clone(),
                    port: name.to_string(),
                    message: match lit {
                        Value::Str(s) => format!("{EXPECTED}, found `{s}`"),
                        other => format!("{EXPECTED}, found {other:?}"),
                    },
                });
            }
        }
        Ok(PolicyPort {
            port: cfg.input(name)?,
        })
    }

    /// The policy this tick's answer comes from; an entry holding anything
    /// else is an error the leaf reports as Failure.
    pub(crate) fn kind<C>(&self, ctx: &Ctx<'_, C>) -> Result<PolicyKind, String> {
        match ctx.get(&self.port).map(String::as_str) {
            None | Some("rule") => Ok(PolicyKind::Rule),
            Some("graph") => Ok(PolicyKind::Graph),
            Some("llm") => Ok(PolicyKind::Llm),
            Some(other) => Err(format!("policy `{other}`: {EXPECTED}")),
        }
    }

    /// Whether this tick's answer comes from the model (`graph` plans
    /// junctions only: everything else it leaves to the rules).
    pub(crate) fn is_llm<C>(&self, ctx: &Ctx<'_, C>) -> Result<bool, String> {
        Ok(self.kind(ctx)? == PolicyKind::Llm)
    }
}
