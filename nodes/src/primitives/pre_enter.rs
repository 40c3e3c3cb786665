//! `pre_enter`: after a junction decision, drive forward a little, then
//! turn toward the chosen branch (original PE), closed-loop on odometry.
//! Unlike the original it reports failure (no action, no odometry, a
//! motion timeout).

use super::{Maneuver, MotionSeq, Segment};
use crate::domain::{Direction, NextAction};
use crate::env::Env;
use crate::registry::in_port;
use crate::types::NEXT_ACTION;
use canopy_port::Robot;
use canopy_runtime::{leaf_params, leaf_spec, Ctx, InPort};

leaf_params! {
    /// Parameters of `pre_enter` (defaults: the original's SIM launch).
    pub struct PreEnterParams {
        /// forward advance before the turn, m
        pub forward_distance: f64 = 0.5, 0.0..=5.0;
        /// forward speed, m/s
        pub forward_speed: f64 = 0.25, 0.01..=1.0;
        /// turn rate, rad/s
        pub rotation_speed: f64 = 0.5, 0.01..=3.0;
        /// turn for left/right, degrees
        pub rotation_angle_deg: f64 = 90.0, 0.0..=180.0;
    }
}

/// The motion for a branch: forward, then the turn (none for straight).
pub fn pre_enter_plan(p: &PreEnterParams, dir: Direction) -> MotionSeq {
    let fwd = Segment::Advance {
        distance: p.forward_distance,
        speed: p.forward_speed,
    };
    let angle = p.rotation_angle_deg.to_radians();
    match dir {
        Direction::Straight => MotionSeq::new(&[fwd]),
        Direction::Left => MotionSeq::new(&[
            fwd,
            Segment::Turn {
                angle,
                speed: p.rotation_speed,
            },
        ]),
        Direction::Right => MotionSeq::new(&[
            fwd,
            Segment::Turn {
                angle: -angle,
                speed: p.rotation_speed,
            },
        ]),
    }
}

/// The `pre_enter` primitive.
pub struct PreEnter {
    p: PreEnterParams,
    action: InPort<NextAction>,
}

impl Maneuver for PreEnter {
    leaf_spec! {
        PreEnterParams, "pre_enter", "Forward a little, then turn toward the next action's direction (closed-loop on odometry)";
        build |p, cfg| Ok(PreEnter { p, action: cfg.input("action")? });
        in_port("action", NEXT_ACTION, Some("next_action"), "the junction decision; its direction is taken")
    }

    fn plan<R: Robot>(&self, ctx: &mut Ctx<'_, Env<R>>) -> Result<MotionSeq, &'static str> {
        let a = ctx
            .get(&self.action)
            .copied()
            .ok_or("no next action to pre-enter for")?;
        Ok(pre_enter_plan(&self.p, a.direction))
    }
}
