//! `backup`: drive backward a distance, closed-loop on odometry (the REAL
//! stack's POST_GRASP_BACKUP, which was open-loop: −0.25 m/s for 4 s).

use super::{halt_stop, MotionSeq, Segment};
use crate::env::Env;
use crate::registry::fparam;
use canopy_port::Robot;
use canopy_runtime::{BuildError, Ctx, Leaf, LeafCategory, LeafConfig, NodeSpec, Status};

/// The `backup` leaf.
pub struct BackupLeaf {
    distance: f64,
    speed: f64,
    seq: MotionSeq,
}

impl BackupLeaf {
    pub fn from_config(cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(BackupLeaf {
            distance: cfg.f64("distance")?,
            speed: cfg.f64("speed")?,
            seq: MotionSeq::default(),
        })
    }
}

impl<R: Robot> Leaf<Env<R>> for BackupLeaf {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        self.seq = MotionSeq::new(&[Segment::Advance {
            distance: -self.distance.abs(),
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
        type_name: "backup",
        category: LeafCategory::Action,
        doc: "Drive backward a distance, closed-loop on odometry",
        params: vec![
            fparam("distance", 1.0, 0.0, 10.0, "how far to back up, m"),
            fparam("speed", 0.25, 0.01, 1.0, "backward speed, m/s"),
        ],
        ports: vec![],
    }
}
