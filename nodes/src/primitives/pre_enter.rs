//! `pre_enter`: after a junction decision, drive forward a little, then
//! turn toward the chosen branch (original PE), closed-loop on odometry.
//! Unlike the original it reports failure (no action, no odometry, a
//! motion timeout).

use super::{halt_stop, MotionSeq, Segment};
use crate::domain::{Direction, NextAction};
use crate::env::Env;
use crate::registry::{fparam, in_port};
use crate::types::NEXT_ACTION;
use canopy_port::Robot;
use canopy_runtime::{BuildError, Ctx, InPort, Leaf, LeafCategory, LeafConfig, NodeSpec, Status};

/// Parameters (defaults: the original's SIM launch).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreEnterParams {
    pub forward_distance: f64,
    pub forward_speed: f64,
    pub rotation_speed: f64,
    pub rotation_angle_deg: f64,
}

impl Default for PreEnterParams {
    fn default() -> Self {
        PreEnterParams {
            forward_distance: 0.5,
            forward_speed: 0.25,
            rotation_speed: 0.5,
            rotation_angle_deg: 90.0,
        }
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

/// The `pre_enter` leaf.
pub struct PreEnterLeaf {
    params: PreEnterParams,
    action: InPort<NextAction>,
    seq: MotionSeq,
}

impl PreEnterLeaf {
    pub fn from_config(cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(PreEnterLeaf {
            params: PreEnterParams {
                forward_distance: cfg.f64("forward_distance")?,
                forward_speed: cfg.f64("forward_speed")?,
                rotation_speed: cfg.f64("rotation_speed")?,
                rotation_angle_deg: cfg.f64("rotation_angle_deg")?,
            },
            action: cfg.input("action")?,
            seq: MotionSeq::default(),
        })
    }
}

impl<R: Robot> Leaf<Env<R>> for PreEnterLeaf {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        let Some(a) = ctx.get(&self.action).copied() else {
            let path = ctx.node_path().to_string();
            ctx.env
                .note_failure(&path, "no next action to pre-enter for");
            return Status::Failure;
        };
        self.seq = pre_enter_plan(&self.params, a.direction);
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
        type_name: "pre_enter",
        category: LeafCategory::Action,
        doc: "Forward a little, then turn toward the next action's direction (closed-loop on odometry)",
        params: vec![
            fparam("forward_distance", 0.5, 0.0, 5.0, "forward advance before the turn, m"),
            fparam("forward_speed", 0.25, 0.01, 1.0, "forward speed, m/s"),
            fparam("rotation_speed", 0.5, 0.01, 3.0, "turn rate, rad/s"),
            fparam("rotation_angle_deg", 90.0, 0.0, 180.0, "turn for left/right, degrees"),
        ],
        ports: vec![in_port(
            "action",
            NEXT_ACTION,
            Some("next_action"),
            "the junction decision; its direction is taken",
        )],
    }
}
