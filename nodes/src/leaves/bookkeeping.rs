//! Small bookkeeping leaves for the trees: they answer at once.
//!
//! - `start_cooldown`: starts the approach cooldown now (as a mapping end).
//! - `note_recovery {reason}`: counts a recovery for the summary.
//! - `stop_base`: commands zero velocity (claims the base).
//! - `set_next_action {action}`: writes a fixed action (e.g. the REAL
//!   stack's mapping-failure fallback `left---continue`) to a port.

use crate::domain::NextAction;
use crate::env::Env;
use crate::primitives::{claim_base, stop};
use crate::registry::{out_port, sparam, sparam_required};
use crate::types::NEXT_ACTION;
use canopy_port::Robot;
use canopy_runtime::{BuildError, Ctx, Leaf, LeafCategory, LeafConfig, NodeSpec, OutPort, Status};

/// `start_cooldown`.
pub struct StartCooldown;

impl<R: Robot> Leaf<Env<R>> for StartCooldown {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        ctx.env.last_mapping_end = Some(ctx.now());
        Status::Success
    }
}

pub fn start_cooldown_spec() -> NodeSpec {
    NodeSpec {
        type_name: "start_cooldown",
        category: LeafCategory::Action,
        doc: "Start the approach cooldown now (cooldown_elapsed counts from here)",
        params: vec![],
        ports: vec![],
    }
}

/// `note_recovery`.
pub struct NoteRecovery {
    pub reason: String,
}

impl<R: Robot> Leaf<Env<R>> for NoteRecovery {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        // Kept with the failures so the summary tells what was recovered from.
        let path = ctx.node_path().to_string();
        ctx.env.note_recovery(&path, &self.reason);
        Status::Success
    }
}

pub fn note_recovery_spec() -> NodeSpec {
    NodeSpec {
        type_name: "note_recovery",
        category: LeafCategory::Action,
        doc: "Count a recovery for the run summary (put it at the start of a recovery branch)",
        params: vec![sparam("reason", "", &[], "what is being recovered from")],
        ports: vec![],
    }
}

/// `stop_base`.
pub struct StopBase;

impl<R: Robot> Leaf<Env<R>> for StopBase {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        let Some(base) = claim_base(ctx) else {
            return Status::Failure;
        };
        stop(ctx.env, &base);
        Status::Success
    }
}

pub fn stop_base_spec() -> NodeSpec {
    NodeSpec {
        type_name: "stop_base",
        category: LeafCategory::Action,
        doc: "Command zero velocity to the base",
        params: vec![],
        ports: vec![],
    }
}

/// `set_next_action`.
pub struct SetNextAction {
    action: NextAction,
    out: OutPort<NextAction>,
}

impl SetNextAction {
    pub fn from_config(cfg: &LeafConfig) -> Result<Self, BuildError> {
        let raw = cfg.str("action")?;
        let action = NextAction::parse_topic(raw).ok_or_else(|| BuildError::Param {
            path: cfg.path.clone(),
            param: "action".into(),
            message: format!("`{raw}` is not an action like `left---continue`"),
        })?;
        Ok(SetNextAction {
            action,
            out: cfg.output("out")?,
        })
    }
}

impl<R: Robot> Leaf<Env<R>> for SetNextAction {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        ctx.set(&self.out, self.action);
        Status::Success
    }
}

pub fn set_next_action_spec() -> NodeSpec {
    NodeSpec {
        type_name: "set_next_action",
        category: LeafCategory::Action,
        doc: "Write a fixed next action (e.g. left---continue) to the next_action entry",
        params: vec![sparam_required(
            "action",
            &[],
            "the action in topic form, <direction>---<target>",
        )],
        ports: vec![out_port(
            "out",
            NEXT_ACTION,
            Some("next_action"),
            "where the action goes",
        )],
    }
}
