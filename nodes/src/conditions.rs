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
//! | `store_missed` | the last `enter_store` found no icon on either scan |
//! | `cooldown_elapsed` | `cooldown` seconds passed since the last mapping ended |
//! | `order_complete` | an order is known and nothing is left to collect |
//! | `next_action_is` | the next action's target is of kind `target` |

use crate::domain::{NextAction, Target};
use crate::env::Env;
use crate::registry::in_port;
use crate::types::{WallState, BOOL, F64, NEXT_ACTION, WALL_STATE};
use canopy_port::Robot;
use canopy_runtime::{leaf_params, leaf_spec, param_choices, Condition, Ctx, InPort};

/// `main_gate_open`.
pub struct MainGateOpen;

impl<R: Robot> Condition<Env<R>> for MainGateOpen {
    leaf_spec! {
        unit MainGateOpen, "main_gate_open", "Success while the operator's main gate is on"
    }
    fn check(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> bool {
        ctx.env.robot.main_gate()
    }
}

leaf_params! {
    /// Parameters of `tag_recent`.
    pub struct TagRecentParams {
        /// how recent a sighting counts, s
        pub tag_timeout: f64 = 0.5, 0.0..=60.0;
        /// only this tag id (-1: any)
        pub target_id: Option<u32> = None, -1..=1_000_000;
    }
}

/// `tag_recent`.
pub struct TagRecent(pub TagRecentParams);

impl<R: Robot> Condition<Env<R>> for TagRecent {
    leaf_spec! {
        TagRecentParams, "tag_recent", "Success when an AprilTag was seen within tag_timeout";
        build |p, _| Ok(TagRecent(p))
    }
    fn check(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> bool {
        ctx.env.observe_tags();
        let now = ctx.now();
        ctx.env
            .mission
            .tags
            .last_seen(self.0.target_id)
            .is_some_and(|(t, _)| now - t <= self.0.tag_timeout)
    }
}

leaf_params! {
    /// Parameters of `tag_far`.
    pub struct TagFarParams {
        /// tag_lost_far_threshold, m (SIM launch 0.4)
        pub threshold: f64 = 0.4, 0.0..=10.0;
    }
}

/// `tag_far`.
pub struct TagFar {
    pub threshold: f64,
    distance: InPort<f64>,
}

impl<R: Robot> Condition<Env<R>> for TagFar {
    leaf_spec! {
        TagFarParams, "tag_far", "Success when the last tag distance is above threshold or unknown";
        build |p, cfg| Ok(TagFar { threshold: p.threshold, distance: cfg.input("distance")? });
        in_port("distance", F64, Some("tag_distance"), "last tag distance (tag_approach's output)")
    }
    fn check(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> bool {
        // The port (the approach's last tracked tag) first, else the tag memory.
        let d = match ctx.get(&self.distance) {
            Some(d) => Some(*d),
            None => {
                ctx.env.observe_tags();
                ctx.env.mission.tags.last_seen(None).map(|(_, z)| z)
            }
        };
        // Unknown counts as far, as the original MC.
        d.is_none_or(|d| d > self.threshold)
    }
}

/// `base_not_turning`.
pub struct BaseNotTurning {
    state: InPort<WallState>,
}

impl<R: Robot> Condition<Env<R>> for BaseNotTurning {
    leaf_spec! {
        (), "base_not_turning", "Success when wall_avoid is in FORWARD (or has not run)";
        build |_, cfg| Ok(BaseNotTurning { state: cfg.input("state")? });
        in_port("state", WALL_STATE, Some("wall_state"), "wall_avoid's state port")
    }
    fn check(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> bool {
        !ctx.get(&self.state).is_some_and(|s| s.is_turning())
    }
}

/// `store_missed`: the store is not on this corridor. A board signs what
/// an exit *leads to*, so a signed store may lie beyond the next junction;
/// `enter_store` then finds its icon on neither scan and ends facing along
/// the corridor, where driving on reaches the next board, which signs the
/// store again. Failing to enter for any other reason (a strafe blocked,
/// a timeout) is not a miss.
pub struct StoreMissed {
    missed: InPort<bool>,
}

impl<R: Robot> Condition<Env<R>> for StoreMissed {
    leaf_spec! {
        (), "store_missed", "Success when the last enter_store found the store's icon on neither scan (the store lies further on)";
        build |_, cfg| Ok(StoreMissed { missed: cfg.input("missed")? });
        in_port("missed", BOOL, Some("store_missed"), "enter_store's missed port")
    }
    fn check(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> bool {
        ctx.get(&self.missed).copied().unwrap_or(false)
    }
}

leaf_params! {
    /// Parameters of `cooldown_elapsed`.
    pub struct CooldownParams {
        /// approach_cooldown since the last mapping ended, s
        pub cooldown: f64 = 3.0, 0.0..=600.0;
    }
}

/// `cooldown_elapsed`.
pub struct CooldownElapsed {
    pub cooldown: f64,
}

impl<R: Robot> Condition<Env<R>> for CooldownElapsed {
    leaf_spec! {
        CooldownParams, "cooldown_elapsed", "Success when cooldown seconds passed since the last mapping window ended";
        build |p, _| Ok(CooldownElapsed { cooldown: p.cooldown })
    }
    fn check(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> bool {
        let now = ctx.now();
        ctx.env
            .mission
            .last_mapping_end
            .is_none_or(|t| now - t >= self.cooldown)
    }
}

/// `order_complete`.
pub struct OrderComplete;

impl<R: Robot> Condition<Env<R>> for OrderComplete {
    leaf_spec! {
        unit OrderComplete, "order_complete", "Success when an order is known and every item was collected"
    }
    fn check(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> bool {
        ctx.env.mission.order.is_complete()
    }
}

param_choices! {
    /// What `next_action_is` compares.
    #[derive(Default)]
    pub enum TargetKind {
        #[default]
        Store = "store",
        Continue = "continue",
        Pickup = "pickup",
    }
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

leaf_params! {
    /// Parameters of `next_action_is`.
    pub struct NextActionIsParams {
        /// the kind of target to test for
        pub target: TargetKind = required;
    }
}

/// `next_action_is`.
pub struct NextActionIs {
    pub target: TargetKind,
    action: InPort<NextAction>,
}

impl<R: Robot> Condition<Env<R>> for NextActionIs {
    leaf_spec! {
        NextActionIsParams, "next_action_is", "Success when the next action's target is a store, continue or pickup as asked";
        build |p, cfg| Ok(NextActionIs { target: p.target, action: cfg.input("action")? });
        in_port("action", NEXT_ACTION, Some("next_action"), "the junction decision")
    }
    fn check(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> bool {
        ctx.get(&self.action)
            .is_some_and(|a| self.target.matches(a.target))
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
