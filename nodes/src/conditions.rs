//! Conditions the trees branch on. Each answers at once (Success or
//! Failure, never Running) from the robot, the environment's memory or a
//! port, and commands nothing.
//!
//! | leaf | Success when |
//! |---|---|
//! | `main_gate_open` | the operator's main gate is on |
//! | `tag_recent` | a tag (or `target_id`) was seen within `tag_timeout` |
//! | `tag_far` | the last tag distance is above `threshold` (or unknown) |
//! | `base_not_turning` | `wall_avoid`'s state is FORWARD (or unset) |
//! | `cooldown_elapsed` | `cooldown` seconds passed since the last mapping ended |
//! | `order_complete` | an order is known and nothing is left to collect |
//! | `next_action_is` | the next action's target is of kind `target` |

use crate::domain::{NextAction, Target};
use crate::env::Env;
use crate::registry::{fparam, in_port, iparam, sparam_required};
use crate::types::{WallState, F64, NEXT_ACTION, WALL_STATE};
use canopy_port::Robot;
use canopy_runtime::{BuildError, Ctx, InPort, Leaf, LeafCategory, LeafConfig, NodeSpec, Status};

fn status(b: bool) -> Status {
    if b {
        Status::Success
    } else {
        Status::Failure
    }
}

fn cond(type_name: &'static str, doc: &'static str) -> NodeSpec {
    NodeSpec {
        type_name,
        category: LeafCategory::Condition,
        doc,
        params: vec![],
        ports: vec![],
    }
}

/// `main_gate_open`.
pub struct MainGateOpen;

impl<R: Robot> Leaf<Env<R>> for MainGateOpen {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        status(ctx.env.robot.main_gate())
    }
}

pub fn main_gate_open_spec() -> NodeSpec {
    cond(
        "main_gate_open",
        "Success while the operator's main gate is on",
    )
}

/// `tag_recent`.
pub struct TagRecent {
    pub tag_timeout: f64,
    pub target_id: Option<u32>,
}

impl TagRecent {
    pub fn from_config(cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(TagRecent {
            tag_timeout: cfg.f64("tag_timeout")?,
            target_id: u32::try_from(cfg.i64("target_id")?).ok(),
        })
    }
}

impl<R: Robot> Leaf<Env<R>> for TagRecent {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        ctx.env.observe_tags();
        let now = ctx.now();
        status(
            ctx.env
                .tags
                .last_seen(self.target_id)
                .is_some_and(|(t, _)| now - t <= self.tag_timeout),
        )
    }
}

pub fn tag_recent_spec() -> NodeSpec {
    NodeSpec {
        params: vec![
            fparam(
                "tag_timeout",
                0.5,
                0.0,
                60.0,
                "how recent a sighting counts, s",
            ),
            iparam("target_id", -1, -1, 1_000_000, "only this tag id (-1: any)"),
        ],
        ..cond(
            "tag_recent",
            "Success when an AprilTag was seen within tag_timeout",
        )
    }
}

/// `tag_far`.
pub struct TagFar {
    pub threshold: f64,
    distance: InPort<f64>,
}

impl TagFar {
    pub fn from_config(cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(TagFar {
            threshold: cfg.f64("threshold")?,
            distance: cfg.input("distance")?,
        })
    }
}

impl<R: Robot> Leaf<Env<R>> for TagFar {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        // The port (the approach's last tracked tag) first, else the tag memory.
        let d = match ctx.get(&self.distance) {
            Some(d) => Some(*d),
            None => {
                ctx.env.observe_tags();
                ctx.env.tags.last_seen(None).map(|(_, z)| z)
            }
        };
        // Unknown counts as far, as the original MC.
        status(d.is_none_or(|d| d > self.threshold))
    }
}

pub fn tag_far_spec() -> NodeSpec {
    NodeSpec {
        params: vec![fparam(
            "threshold",
            0.4,
            0.0,
            10.0,
            "tag_lost_far_threshold, m (SIM launch 0.4)",
        )],
        ports: vec![in_port(
            "distance",
            F64,
            Some("tag_distance"),
            "last tag distance (tag_approach's output)",
        )],
        ..cond(
            "tag_far",
            "Success when the last tag distance is above threshold or unknown",
        )
    }
}

/// `base_not_turning`.
pub struct BaseNotTurning {
    state: InPort<WallState>,
}

impl BaseNotTurning {
    pub fn from_config(cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(BaseNotTurning {
            state: cfg.input("state")?,
        })
    }
}

impl<R: Robot> Leaf<Env<R>> for BaseNotTurning {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        status(!ctx.get(&self.state).is_some_and(|s| s.is_turning()))
    }
}

pub fn base_not_turning_spec() -> NodeSpec {
    NodeSpec {
        ports: vec![in_port(
            "state",
            WALL_STATE,
            Some("wall_state"),
            "wall_avoid's state port",
        )],
        ..cond(
            "base_not_turning",
            "Success when wall_avoid is in FORWARD (or has not run)",
        )
    }
}

/// `cooldown_elapsed`.
pub struct CooldownElapsed {
    pub cooldown: f64,
}

impl<R: Robot> Leaf<Env<R>> for CooldownElapsed {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        let now = ctx.now();
        status(
            ctx.env
                .last_mapping_end
                .is_none_or(|t| now - t >= self.cooldown),
        )
    }
}

pub fn cooldown_elapsed_spec() -> NodeSpec {
    NodeSpec {
        params: vec![fparam(
            "cooldown",
            3.0,
            0.0,
            600.0,
            "approach_cooldown since the last mapping ended, s",
        )],
        ..cond(
            "cooldown_elapsed",
            "Success when cooldown seconds passed since the last mapping window ended",
        )
    }
}

/// `order_complete`.
pub struct OrderComplete;

impl<R: Robot> Leaf<Env<R>> for OrderComplete {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        status(ctx.env.order.is_complete())
    }
}

pub fn order_complete_spec() -> NodeSpec {
    cond(
        "order_complete",
        "Success when an order is known and every item was collected",
    )
}

/// What `next_action_is` compares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TargetKind {
    Store,
    Continue,
    Pickup,
}

impl TargetKind {
    pub fn matches(self, t: Target) -> bool {
        matches!(
            (self, t),
            (TargetKind::Store, Target::Store(_))
                | (TargetKind::Continue, Target::Continue)
                | (TargetKind::Pickup, Target::Pickup)
        )
    }
}

/// `next_action_is`.
pub struct NextActionIs {
    pub target: TargetKind,
    action: InPort<NextAction>,
}

impl NextActionIs {
    pub fn from_config(cfg: &LeafConfig) -> Result<Self, BuildError> {
        let target = match cfg.str("target")? {
            "store" => TargetKind::Store,
            "continue" => TargetKind::Continue,
            "pickup" => TargetKind::Pickup,
            other => {
                return Err(BuildError::Param {
                    path: cfg.path.clone(),
                    param: "target".into(),
                    message: format!("`{other}` is not one of store, continue, pickup"),
                })
            }
        };
        Ok(NextActionIs {
            target,
            action: cfg.input("action")?,
        })
    }
}

impl<R: Robot> Leaf<Env<R>> for NextActionIs {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        status(
            ctx.get(&self.action)
                .is_some_and(|a| self.target.matches(a.target)),
        )
    }
}

pub fn next_action_is_spec() -> NodeSpec {
    NodeSpec {
        params: vec![sparam_required(
            "target",
            &["store", "continue", "pickup"],
            "the kind of target to test for",
        )],
        ports: vec![in_port(
            "action",
            NEXT_ACTION,
            Some("next_action"),
            "the junction decision",
        )],
        ..cond(
            "next_action_is",
            "Success when the next action's target is a store, continue or pickup as asked",
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::StoreType;

    #[test]
    fn target_kinds_match_their_targets() {
        assert!(TargetKind::Store.matches(Target::Store(StoreType::Cafe)));
        assert!(!TargetKind::Store.matches(Target::Pickup));
        assert!(TargetKind::Pickup.matches(Target::Pickup));
        assert!(TargetKind::Continue.matches(Target::Continue));
        assert!(!TargetKind::Continue.matches(Target::Store(StoreType::Pharmacy)));
    }
}
