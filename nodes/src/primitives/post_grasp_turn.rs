//! `post_grasp_turn`: after shopping, turn away from the store, opposite to
//! the side `enter_store` found it on (none: right), closed-loop on odometry.

use super::{Maneuver, MotionSeq, Segment};
use crate::domain::Direction;
use crate::env::Env;
use crate::registry::in_port;
use crate::types::DIRECTION;
use canopy_port::Robot;
use canopy_runtime::{leaf_params, leaf_spec, Ctx, InPort};

/// Signed turn angle (CCW +) away from `side`: left → turn right; right,
/// straight or unknown → turn right, then left for right.
pub fn post_grasp_angle(side: Option<Direction>, degrees: f64) -> f64 {
    let a = degrees.to_radians();
    match side {
        Some(Direction::Right) => a,
        _ => -a,
    }
}

leaf_params! {
    /// Parameters of `post_grasp_turn`.
    pub struct PostGraspTurnParams {
        /// turn angle, degrees (SIM launch 90)
        pub degrees: f64 = 90.0, 0.0..=360.0;
        /// turn rate, rad/s
        pub speed: f64 = 0.6, 0.01..=3.0;
    }
}

/// The `post_grasp_turn` primitive.
pub struct PostGraspTurn {
    p: PostGraspTurnParams,
    side: InPort<Direction>,
}

impl Maneuver for PostGraspTurn {
    leaf_spec! {
        PostGraspTurnParams, "post_grasp_turn", "Turn away from the store: opposite to the side enter_store found it on (unknown: right)";
        build |p, cfg| Ok(PostGraspTurn { p, side: cfg.input("side")? });
        in_port("side", DIRECTION, Some("store_side"), "side the store was found on")
    }

    fn plan<R: Robot>(&self, ctx: &mut Ctx<'_, Env<R>>) -> Result<MotionSeq, &'static str> {
        let side = ctx.get(&self.side).copied();
        Ok(MotionSeq::new(&[Segment::Turn {
            angle: post_grasp_angle(side, self.p.degrees),
            speed: self.p.speed,
        }]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turns_opposite_to_the_store_side() {
        assert!(post_grasp_angle(Some(Direction::Left), 90.0) < 0.0);
        assert!(post_grasp_angle(Some(Direction::Right), 90.0) > 0.0);
        assert!(post_grasp_angle(None, 90.0) < 0.0);
        assert!((post_grasp_angle(None, 90.0).abs() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}
