//! `backup`: drive backward a distance, closed-loop on odometry (the REAL
//! stack's POST_GRASP_BACKUP, which was open-loop: −0.25 m/s for 4 s).

use super::{Maneuver, MotionSeq, Segment};
use crate::env::Env;
use canopy_port::Robot;
use canopy_runtime::{leaf_params, leaf_spec, Ctx};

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
pub struct Backup(BackupParams);

impl Maneuver for Backup {
    leaf_spec! {
        BackupParams, "backup", "Drive backward a distance, closed-loop on odometry";
        build |p, _| Ok(Backup(p))
    }

    fn plan<R: Robot>(&self, _: &mut Ctx<'_, Env<R>>) -> Result<MotionSeq, &'static str> {
        let (distance, speed) = (-self.0.distance.abs(), self.0.speed);
        Ok(MotionSeq::new(&[Segment::Advance { distance, speed }]))
    }
}
