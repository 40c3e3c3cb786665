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
use crate::registry::out_port;
use crate::types::NEXT_ACTION;
use canopy_port::Robot;
use canopy_runtime::{
    leaf_params, leaf_spec, BuildError, Ctx, Leaf, LeafConfig, LeafType, OutPort, Status,
};

/// `start_cooldown`.
pub struct StartCooldown;

impl<R: Robot> Leaf<Env<R>> for StartCooldown {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        ctx.env.mission.last_mapping_end = Some(ctx.now());
        Status::Success
    }
}

impl<R: Robot + 'static> LeafType<Env<R>> for StartCooldown {
    leaf_spec! {
        unit StartCooldown, "start_cooldown", "Start the approach cooldown now (cooldown_elapsed counts from here)"
    }
}

leaf_params! {
    /// Parameters of `note_recovery`.
    pub struct NoteRecoveryParams {
        /// what is being recovered from
        pub reason: String = "";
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

impl<R: Robot + 'static> LeafType<Env<R>> for NoteRecovery {
    leaf_spec! {
        NoteRecoveryParams, "note_recovery", "Count a recovery for the run summary (put it at the start of a recovery branch)";
        build |p, _| Ok(NoteRecovery { reason: p.reason })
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

impl<R: Robot + 'static> LeafType<Env<R>> for StopBase {
    leaf_spec! {
        unit StopBase, "stop_base", "Command zero velocity to the base"
    }
}

leaf_params! {
    /// Parameters of `set_next_action`.
    pub struct SetNextActionParams {
        /// the action in topic form, <direction>---<target>
        pub action: String = required;
    }
}

/// `set_next_action`.
pub struct SetNextAction {
    action: NextAction,
    out: OutPort<NextAction>,
}

impl<R: Robot> Leaf<Env<R>> for SetNextAction {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        ctx.set(&self.out, self.action);
        Status::Success
    }
}

impl<R: Robot + 'static> LeafType<Env<R>> for SetNextAction {
    leaf_spec! {
        SetNextActionParams, "set_next_action", "Write a fixed next action (e.g. left---continue) to the next_action entry";
        out_port("out", NEXT_ACTION, Some("next_action"), "where the action goes")
    }
    fn build(p: SetNextActionParams, cfg: &LeafConfig) -> Result<Self, BuildError> {
        let action = NextAction::parse_topic(&p.action).ok_or_else(|| BuildError::Param {
            path: cfg.path.clone(),
            param: "action".into(),
            message: format!("`{}` is not an action like `left---continue`", p.action),
        })?;
        Ok(SetNextAction {
            action,
            out: cfg.output("out")?,
        })
    }
}
