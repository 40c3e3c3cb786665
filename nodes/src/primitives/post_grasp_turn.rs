//! `post_grasp_turn`: after shopping, turn away from the store, opposite to
//! the side `enter_store` found it on (none: right), closed-loop on odometry.

use super::{halt_stop, MotionSeq, Segment};
use crate::domain::Direction;
use crate::env::Env;
use crate::registry::{fparam, in_port};
use crate::types::DIRECTION;
use canopy_port::Robot;
use canopy_runtime::{BuildError, Ctx, InPort, Leaf, LeafCategory, LeafConfig, NodeSpec, Status};

/// Signed turn angle (CCW +) away from `side`: left → turn right; right,
/// straight or unknown → turn right, then left for right.
pub fn post_grasp_angle(side: Option<Direction>, degrees: f64) -> f64 {
    let a = degrees.to_radians();
    match side {
        Some(Direction::Right) => a,
        _ => -a,
    }
}

/// The `post_grasp_turn` leaf.
pub struct PostGraspTurnLeaf {
    degrees: f64,
    speed: f64,
    side: InPort<Direction>,
    seq: MotionSeq,
}

impl PostGraspTurnLeaf {
    pub fn from_config(cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(PostGraspTurnLeaf {
            degrees: cfg.f64("degrees")?,
            speed: cfg.f64("speed")?,
            side: cfg.input("side")?,
            seq: MotionSeq::default(),
        })
    }
}

impl<R: Robot> Leaf<Env<R>> for PostGraspTurnLeaf {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        let side = ctx.get(&self.side).copied();
        self.seq = MotionSeq::new(&[Segment::Turn {
            angle: post_grasp_angle(side, self.degrees),
            speed: self.speed,
        }]);
        self.on_running(ctx)
    }

    fn on_running(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        self.seq.tick_leaf(ctx)
    }

    fn on_halted(&mut self, ctx: &mut Ctx<'_, Env<R>>) {
        halt_stop(ctx);
    }
}

/// The registry entry.
pub fn spec() -> NodeSpec {
    NodeSpec {
        type_name: "post_grasp_turn",
        category: LeafCategory::Action,
        doc: "Turn away from the store: opposite to the side enter_store found it on (unknown: right)",
        params: vec![
            fparam("degrees", 90.0, 0.0, 360.0, "turn angle, degrees (SIM launch 90)"),
            fparam("speed", 0.6, 0.01, 3.0, "turn rate, rad/s"),
        ],
        ports: vec![in_port(
            "side",
            DIRECTION,
            Some("store_side"),
            "side the store was found on",
        )],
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
