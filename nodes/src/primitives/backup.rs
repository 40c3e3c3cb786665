//! `backup`: drive backward a distance, closed-loop on odometry (the REAL
//! stack's POST_GRASP_BACKUP, which was open-loop: −0.25 m/s for 4 s).

use super::{BaseClaim, MotionSeq, Primitive, Segment};
use crate::env::Env;
use canopy_port::Robot;
use canopy_runtime::{leaf_params, BuildError, Ctx, LeafConfig, Status};

leaf_params! {
    /// Parameters of `backup`.
    pub struct BackupParams {
        /// how far to back up, m
        pub distance: f64 = 1.0, 0.0..=10.0;
        /// backward speed, m/s
        pub speed: f64 = 0.25, 0.01..=1.0;
    }
}

/// The `backup` primitive.
pub struct Backup {
    p: BackupParams,
    seq: MotionSeq,
}

impl Primitive for Backup {
    type Params = BackupParams;
    const NAME: &'static str = "backup";
    const DOC: &'static str = "Drive backward a distance, closed-loop on odometry";

    fn build(p: BackupParams, _: &LeafConfig) -> Result<Self, BuildError> {
        Ok(Backup {
            p,
            seq: MotionSeq::default(),
        })
    }

    fn start<R: Robot>(&mut self, _: &mut Ctx<'_, Env<R>>) -> Result<(), &'static str> {
        let (distance, speed) = (-self.p.distance.abs(), self.p.speed);
        self.seq = MotionSeq::new(&[Segment::Advance { distance, speed }]);
        Ok(())
    }

    fn tick<R: Robot>(&mut self, env: &mut Env<R>, base: &BaseClaim<'_>, now: f64) -> Status {
        self.seq.tick(env, base, now)
    }

    fn failure(&self) -> Option<&'static str> {
        self.seq.failure
    }
}
