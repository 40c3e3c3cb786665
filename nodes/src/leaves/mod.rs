//! Mission leaves that are not motions: semantic mapping, order parsing,
//! the junction decision, and small bookkeeping leaves the trees use.

pub mod bookkeeping;
pub mod decide_next_action;
pub mod parse_order;
pub mod semantic_mapping;

use canopy_runtime::ir::Value;
use canopy_runtime::{BuildError, Ctx, InPort, LeafConfig};

/// A `policy` input port: `rule` or `llm`. A tree writes a literal where it
/// must be one or the other (the rule fallback of the MainController); left
/// unbound it reads the run's `{policy}` entry, which `canopy run --policy`
/// sets. Unset reads as `rule`, the offline default.
pub(crate) struct PolicyPort {
    port: InPort<String>,
}

/// The values a policy port accepts.
pub(crate) const POLICIES: [&str; 2] = ["rule", "llm"];

impl PolicyPort {
    /// Resolves the port, rejecting a literal that is neither `rule` nor `llm`
    /// before the first tick.
    pub(crate) fn from_config(cfg: &LeafConfig, name: &str) -> Result<Self, BuildError> {
        if let Some(lit) = cfg.ports.get(name).and_then(|p| p.literal.as_ref()) {
            if !matches!(lit, Value::Str(s) if POLICIES.contains(&s.as_str())) {
                return Err(BuildError::Port {
                    path: cfg.path.clone(),
                    port: name.to_string(),
                    message: match lit {
                        Value::Str(s) => format!("expected `rule` or `llm`, found `{s}`"),
                        other => format!("expected `rule` or `llm`, found {other:?}"),
                    },
                });
            }
        }
        Ok(PolicyPort {
            port: cfg.input(name)?,
        })
    }

    /// Whether this tick's answer comes from the model; an entry holding
    /// anything but `rule`/`llm` is an error the leaf reports as Failure.
    pub(crate) fn is_llm<C>(&self, ctx: &Ctx<'_, C>) -> Result<bool, String> {
        match ctx.get(&self.port).map(String::as_str) {
            None | Some("rule") => Ok(false),
            Some("llm") => Ok(true),
            Some(other) => Err(format!("policy `{other}`: expected `rule` or `llm`")),
        }
    }
}
