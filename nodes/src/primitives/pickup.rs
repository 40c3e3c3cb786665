//! `pickup`: the terminal move. Drive forward into the pickup zone (the
//! open area at the end of the branch the decision chose) until the wall
//! ahead is `stop_distance` away on the costmap, turn in place as the
//! original PK does, and stop. Success once stopped there.
//!
//! The original's cue ("costmap all zeros for 3 frames") relied on its
//! point-cloud cutoff hiding near walls (docs/original-stack.md O19); this one reads the real
//! distance ahead, and fails after `max_distance` or `timeout`.
//!
//! **Zone confirmation**: any wall stops the drive, so stopping proves
//! nothing (a misread board sends the robot to a wall that is not the
//! pickup zone). The zone is marked by its own sign, the detector's
//! `pickup` class at sign size: stopped at the wall, the leaf holds still
//! until the sign camera has shown a pickup icon at least `confirm_min_px`
//! tall (a sign within about 1.7 m, not the small icon of a junction board)
//! in `confirm_frames` frames, and fails ("pickup zone not confirmed") when
//! that has not happened within `confirm_wait`. Counting frames rather than
//! a run of them keeps the check sure under heavy detection misses. A real
//! detector does not find a sign that fills the whole view (as the zone's
//! sign does from the stop distance), so sightings during the final
//! approach count too: frames taken while the wall ahead is on the costmap.
//! Once a frame at the wall shows no pickup icon (or `confirm_wait` passes
//! with no frame that shows one), `confirm_frames` such approach sightings
//! confirm the zone; a wall without the sign has neither.
//!
//! **The sign must be on the wall ahead**: a zone sign seen across the zone
//! from a wall outside it (the robot sent off course by drifting
//! odometry) proves nothing. A sign's distance follows from its box height
//! (`sign_height` through the camera's focal length) and bearing; it counts
//! only when that distance is within `sign_distance_tolerance` of the wall
//! ahead on the costmap. A box cut by the image edge only bounds the
//! distance from above; it counts when that bound reaches the wall.
//!
//! **Looking again**: when neither the approach nor the wall confirmed the
//! zone (a detector missing the sign in most frames), the leaf backs off
//! `read_backoff` to where a sign on the wall is readable, holds still up
//! to `confirm_wait` counting the sightings, and with `confirm_frames` of
//! them drives back to the wall; without, it fails.
//! `confirm: false` turns the check off (worlds with an unmarked zone).

use super::enter_store::pixel_bearing;
use super::wall_avoid::dist_ahead;
use super::{drive, odom, stop, Advance, BaseClaim, Drive, Primitive, Turn};
use crate::env::Env;
use canopy_port::{CameraInfo, DetClass, Detection, Pose2D, Robot, Twist};
use canopy_runtime::{leaf_params, leaf_spec, Status};

leaf_params! {
    /// Parameters of `pickup` (defaults: the original's SIM launch where it has them).
    #[derive(Copy)]
    pub struct PickupParams {
        /// forward speed, m/s
        pub forward_speed: f64 = 0.3, 0.01..=1.0;
        /// stop when the wall ahead is this close, m
        pub stop_distance: f64 = 0.35, 0.0..=5.0;
        /// length of the forward scan window, m
        pub max_scan_distance: f64 = 0.7, 0.0..=10.0;
        /// width of the forward scan window, m
        pub lateral_width: f64 = 0.3, 0.0..=2.0;
        /// costmap value counted as an obstacle
        pub obstacle_threshold: i64 = 50, 1..=100;
        /// turn in place once stopped, degrees (CCW +; 0: none)
        pub rotate_degrees: f64 = 220.0, -360.0..=360.0;
        /// turn rate, rad/s
        pub rotate_speed: f64 = 0.6, 0.01..=3.0;
        /// fail when no wall was reached after this far, m (a climb into the zone can be a long corridor)
        pub max_distance: f64 = 20.0, 0.1..=100.0;
        /// fail after this long, s (enough for `max_distance` at `forward_speed`)
        pub timeout: f64 = 120.0, 1.0..=3600.0;
        /// fail when the costmap is older than this, s
        pub costmap_timeout: f64 = 1.0, 0.05..=60.0;
        /// at the wall, require the pickup zone's sign (fail: pickup zone not confirmed)
        pub confirm: bool = true;
        /// sign frames at the wall with the pickup sign that confirm the zone
        pub confirm_frames: u32 = 3, 1..=1000;
        /// least height of a pickup icon that counts as the zone's sign (not a board's icon), px
        pub confirm_min_px: f64 = 80.0, 1.0..=2000.0;
        /// how long to wait at the wall for the sign, s
        pub confirm_wait: f64 = 5.0, 0.0..=60.0;
        /// ignore icon detections below this confidence
        pub min_confidence: f64 = 0.3, 0.0..=1.0;
        /// height of the zone's sign panel, m (its distance from its box height)
        pub sign_height: f64 = 0.3, 0.01..=5.0;
        /// a sign counts when its distance is this close to the wall ahead's, m
        pub sign_distance_tolerance: f64 = 0.35, 0.0..=5.0;
        /// not confirmed at the wall: back off this far to read its sign, m (0: fail at once)
        pub read_backoff: f64 = 0.45, 0.0..=2.0;
        /// speed of that back-off, m/s
        pub read_speed: f64 = 0.2, 0.01..=1.0;
    }
}

/// How far the costmap is read ahead for the distance of a sign's wall, m.
const SIGN_WALL_SCAN_M: f64 = 2.5;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Forward,
    /// Stopped at the wall, waiting for the pickup sign.
    Confirming {
        since: f64,
    },
    /// Not confirmed at the wall: backing off to read its sign.
    BackOff(Advance),
    /// Backed off, holding still and counting sightings of the sign.
    Reading {
        since: f64,
    },
    Rotate(Turn),
    /// Stopped; waiting until odometry shows the base at rest.
    Settling {
        since: f64,
    },
}

/// The pickup move's state.
#[derive(Clone, Debug)]
pub struct Pickup {
    pub params: PickupParams,
    phase: Phase,
    start: Option<Pose2D>,
    started_at: f64,
    last_pose: Option<Pose2D>,
    last_sign_seq: Option<u64>,
    /// Sign frames since the wall stop with the pickup sign in view.
    sightings: u32,
    /// Sign frames with the pickup sign in view while the wall ahead was on
    /// the costmap (the final approach).
    approach_sightings: u32,
    /// Sign frames with the pickup sign on the wall ahead while reading.
    read_sightings: u32,
    /// Whether the zone was confirmed at the wall.
    pub confirmed: bool,
    /// Why it failed, when it did.
    pub failure: Option<&'static str>,
}

/// Whether a sign frame shows the pickup zone's sign: a `pickup` icon at
/// least `min_px` tall with at least `min_conf` confidence.
pub fn shows_pickup_sign(dets: &[Detection], min_px: f64, min_conf: f64) -> bool {
    dets.iter().any(|d| {
        d.class == DetClass::Pickup
            && f64::from(d.confidence) >= min_conf
            && d.bbox.y2 - d.bbox.y1 >= min_px
    })
}

/// Whether a sign frame shows the pickup zone's sign on the wall ahead, at
/// `wall` m on the costmap: a `pickup` icon as [`shows_pickup_sign`] asks,
/// whose distance along the heading (from its box height, a panel
/// `sign_height` m tall seen through `cam`, and its bearing) is within `tol`
/// of the wall's. A box cut by the top or bottom of the image is taller
/// than it looks, so its distance is only an upper bound: it counts when
/// that bound is not short of the wall.
pub fn shows_pickup_sign_at(
    dets: &[Detection],
    cam: &CameraInfo,
    wall: f64,
    p: &PickupParams,
) -> bool {
    let half_w = f64::from(cam.width) * 0.5;
    let focal = half_w / (cam.hfov * 0.5).tan().max(1e-9);
    dets.iter().any(|d| {
        if !shows_pickup_sign(std::slice::from_ref(d), p.confirm_min_px, p.min_confidence) {
            return false;
        }
        let h = d.bbox.y2 - d.bbox.y1;
        let (u, _) = d.bbox.center();
        let along = focal * p.sign_height / h.max(1.0) * pixel_bearing(cam, u).cos();
        let cut = d.bbox.y1 <= 0.5 || d.bbox.y2 >= f64::from(cam.height) - 0.5;
        if cut {
            along >= wall - p.sign_distance_tolerance
        } else {
            (along - wall).abs() <= p.sign_distance_tolerance
        }
    })
}

impl Pickup {
    pub fn new(params: PickupParams) -> Self {
        Pickup {
            params,
            phase: Phase::Forward,
            start: None,
            started_at: 0.0,
            last_pose: None,
            last_sign_seq: None,
            sightings: 0,
            approach_sightings: 0,
            read_sightings: 0,
            confirmed: false,
            failure: None,
        }
    }

    /// Whether the latest sign frame (taken at or after `since`, each once)
    /// shows the pickup sign on the wall `wall` m ahead; `None` when there
    /// is no new frame.
    fn watch_sign<R: Robot>(
        &mut self,
        env: &Env<R>,
        since: f64,
        wall: Option<f64>,
    ) -> Option<bool> {
        let f = env.robot.sign_detections()?;
        if self.last_sign_seq == Some(f.seq) || f.stamp < since {
            return None;
        }
        self.last_sign_seq = Some(f.seq);
        let Some(wall) = wall else {
            return Some(false);
        };
        Some(shows_pickup_sign_at(
            &f.data,
            &env.robot.sign_camera(),
            wall,
            &self.params,
        ))
    }

    /// The wall straight ahead on the costmap, read far enough for a sign
    /// seen from the read-back pose; `None` without a fresh costmap or wall.
    fn wall_ahead<R: Robot>(&self, env: &Env<R>, now: f64) -> Option<f64> {
        let p = self.params;
        let m = super::fresh_costmap(env, now, p.costmap_timeout)?;
        dist_ahead(m, SIGN_WALL_SCAN_M, p.lateral_width, p.obstacle_threshold)
    }

    /// After the wall stop (or the confirmation): turn, or settle.
    fn after_stop(&mut self, now: f64) -> Phase {
        let p = self.params;
        if p.rotate_degrees.abs() > 0.0 {
            Phase::Rotate(Turn::with_default_timeout(
                p.rotate_degrees.to_radians(),
                p.rotate_speed,
                now,
            ))
        } else {
            Phase::Settling { since: now }
        }
    }

    fn fail(&mut self, r: &'static str) -> Status {
        self.failure = Some(r);
        Status::Failure
    }

    /// [`Phase::Forward`]: drive on, slowing as the wall ahead nears, until
    /// it is `stop_distance` away (counting sign sightings on the way).
    fn forward<R: Robot>(
        &mut self,
        env: &mut Env<R>,
        base: &BaseClaim<'_>,
        now: f64,
        pose: Pose2D,
        start: Pose2D,
    ) -> Status {
        let p = self.params;
        let Some(m) = env.robot.costmap() else {
            stop(env, base);
            if now - self.started_at > p.costmap_timeout {
                return self.fail("no costmap");
            }
            return Status::Running;
        };
        if now - m.stamp > p.costmap_timeout {
            stop(env, base);
            return self.fail("costmap stale");
        }
        let d = dist_ahead(
            &m.data,
            p.max_scan_distance,
            p.lateral_width,
            p.obstacle_threshold,
        );
        if p.confirm
            && !self.confirmed
            && d.is_some()
            && self.watch_sign(env, self.started_at, d) == Some(true)
        {
            self.approach_sightings += 1;
        }
        if d.is_some_and(|d| d <= p.stop_distance) {
            stop(env, base);
            self.phase = if p.confirm && !self.confirmed {
                Phase::Confirming { since: now }
            } else {
                self.after_stop(now)
            };
            return Status::Running;
        }
        let travelled = (pose.x - start.x).hypot(pose.y - start.y);
        if travelled > p.max_distance {
            stop(env, base);
            return self.fail("no wall within max_distance");
        }
        // Slow down as the wall nears so the stop is clean.
        let v = match d {
            Some(d) => (p.forward_speed * (d - p.stop_distance) / 0.2).clamp(0.05, p.forward_speed),
            None => p.forward_speed,
        };
        env.robot.command_velocity(base, Twist::new(v, 0.0, 0.0));
        Status::Running
    }

    /// [`Phase::Confirming`]: stopped at the wall, count the frames that
    /// show the zone's sign; without enough, back off and read again.
    fn confirming<R: Robot>(
        &mut self,
        env: &mut Env<R>,
        base: &BaseClaim<'_>,
        now: f64,
        since: f64,
    ) -> Status {
        let p = self.params;
        stop(env, base);
        let need = p.confirm_frames.max(1);
        let wall = self.wall_ahead(env, now);
        match self.watch_sign(env, since, wall) {
            Some(true) => self.sightings += 1,
            // Too close to read: the approach's sightings decide.
            Some(false) if self.approach_sightings >= need => self.sightings = need,
            _ => {}
        }
        let waited = now - since > p.confirm_wait;
        // Nothing readable at the wall in time (no frame, or none with the
        // sign): the approach's sightings decide.
        if self.sightings >= need || (waited && self.approach_sightings >= need) {
            self.confirmed = true;
            self.phase = self.after_stop(now);
            return Status::Running;
        }
        if waited {
            // Too close to read the wall's sign: look again from
            // where it is readable.
            if p.read_backoff > 0.0 {
                self.phase = Phase::BackOff(Advance::with_default_timeout(
                    -p.read_backoff,
                    p.read_speed,
                    now,
                ));
                return Status::Running;
            }
            return self.fail("pickup zone not confirmed: no pickup sign in view at the wall");
        }
        Status::Running
    }

    /// [`Phase::Reading`]: backed off, look for the sign on the wall ahead;
    /// seen, drive back to the wall (confirmed).
    fn reading<R: Robot>(
        &mut self,
        env: &mut Env<R>,
        base: &BaseClaim<'_>,
        now: f64,
        since: f64,
        pose: Pose2D,
    ) -> Status {
        let p = self.params;
        stop(env, base);
        let wall = self.wall_ahead(env, now);
        if self.watch_sign(env, since, wall) == Some(true) {
            self.read_sightings += 1;
        }
        if self.read_sightings >= p.confirm_frames.max(1) {
            // Confirmed: back to the wall, then turn and stop.
            self.confirmed = true;
            self.start = Some(pose);
            self.phase = Phase::Forward;
            return Status::Running;
        }
        if now - since > p.confirm_wait {
            return self.fail("pickup zone not confirmed: no pickup sign on the wall ahead");
        }
        Status::Running
    }
}

impl Primitive for Pickup {
    leaf_spec! {
        PickupParams, "pickup", "Drive into the pickup zone until the far wall is close on the costmap, confirm the zone by its pickup sign, turn as the original, stop; Success when stopped there";
        build |p, _| Ok(Pickup::new(p))
    }

    fn reset(&mut self, now: f64) {
        self.phase = Phase::Forward;
        self.start = None;
        self.started_at = now;
        self.last_pose = None;
        self.last_sign_seq = None;
        self.sightings = 0;
        self.approach_sightings = 0;
        self.read_sightings = 0;
        self.confirmed = false;
        self.failure = None;
    }

    fn tick<R: Robot>(&mut self, env: &mut Env<R>, base: &BaseClaim<'_>, now: f64) -> Status {
        let p = self.params;
        if now - self.started_at > p.timeout {
            stop(env, base);
            return self.fail("pickup timed out");
        }
        let Some(pose) = odom(env) else {
            stop(env, base);
            return self.fail("no odometry");
        };
        let start = *self.start.get_or_insert(pose);
        match self.phase {
            Phase::Forward => self.forward(env, base, now, pose, start),
            Phase::Confirming { since } => self.confirming(env, base, now, since),
            Phase::BackOff(mut a) => {
                let m = a.step(Some(pose), now);
                self.phase = Phase::BackOff(a);
                match drive(env, base, m) {
                    Drive::Moving => Status::Running,
                    // Blocked behind: read from where it got to.
                    Drive::Done | Drive::Failed(_) => {
                        self.phase = Phase::Reading { since: now };
                        Status::Running
                    }
                }
            }
            Phase::Reading { since } => self.reading(env, base, now, since, pose),
            Phase::Rotate(mut t) => {
                let m = t.step(Some(pose.yaw), now);
                self.phase = Phase::Rotate(t);
                match drive(env, base, m) {
                    Drive::Moving => Status::Running,
                    Drive::Done => {
                        self.phase = Phase::Settling { since: now };
                        self.last_pose = Some(pose);
                        Status::Running
                    }
                    Drive::Failed(r) => self.fail(r),
                }
            }
            Phase::Settling { since } => {
                stop(env, base);
                let last = self.last_pose.replace(pose);
                let moved = last.map_or(f64::INFINITY, |l| {
                    (pose.x - l.x).hypot(pose.y - l.y) + (pose.yaw - l.yaw).abs()
                });
                if moved < 1e-4 && now > since {
                    Status::Success
                } else {
                    Status::Running
                }
            }
        }
    }

    fn failure(&self) -> Option<&'static str> {
        self.failure
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use canopy_port::BBox;

    /// The sign camera of the simulated robot: 960×540, 69.4° wide.
    fn cam() -> CameraInfo {
        CameraInfo {
            width: 960,
            height: 540,
            hfov: 69.4f64.to_radians(),
        }
    }

    fn sign(u: f64, y1: f64, y2: f64) -> Detection {
        Detection {
            class: DetClass::Pickup,
            confidence: 0.9,
            bbox: BBox {
                x1: u - 50.0,
                y1,
                x2: u + 50.0,
                y2,
            },
            point: None,
            track_id: None,
        }
    }

    #[test]
    fn a_sign_counts_only_at_the_distance_of_the_wall_ahead() {
        let p = PickupParams::default();
        let f = 480.0 / (34.7f64.to_radians()).tan();
        // A 0.3 m panel 0.5 m ahead, centred: on the wall 0.5 m ahead.
        let h = f * 0.3 / 0.5;
        let near = sign(480.0, 100.0, 100.0 + h);
        assert!(shows_pickup_sign_at(&[near], &cam(), 0.5, &p));
        // The same box with the wall ahead 1.5 m off: not on that wall.
        assert!(!shows_pickup_sign_at(&[near], &cam(), 1.5, &p));
        // 1.6 m off, 25° to the side, with a wall 0.4 m ahead: across the
        // corridor, not on the wall ahead (tall enough to pass the size test).
        let h = f * 0.3 / 1.6;
        let u = 480.0 - f * 25f64.to_radians().tan();
        let far = sign(u, 200.0, 200.0 + h);
        assert!(h >= p.confirm_min_px);
        assert!(!shows_pickup_sign_at(&[far], &cam(), 0.4, &p));
        assert!(shows_pickup_sign_at(&[far], &cam(), 1.45, &p));
        // Cut by the bottom of the image: taller than it looks, so only an
        // upper bound on the distance; it counts for a wall that near.
        let cut = sign(480.0, 170.0, 540.0);
        assert!(shows_pickup_sign_at(&[cut], &cam(), 0.3, &p));
        // A junction board's small pickup icon never counts.
        let small = sign(480.0, 200.0, 230.0);
        assert!(!shows_pickup_sign_at(&[small], &cam(), 0.3, &p));
    }
}
