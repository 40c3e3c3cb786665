//! `pickup`: the terminal move. Drive forward into the pickup zone (the
//! open area at the end of the branch the decision chose) until the wall
//! ahead is `stop_distance` away on the costmap, turn in place as the
//! original PK does, and stop. Success once stopped there.
//!
//! The original's cue ("costmap all zeros for 3 frames") relied on its
//! point-cloud cutoff hiding near walls (bug 19); this one reads the real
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
//! `confirm: false` turns the check off (worlds with an unmarked zone).

use super::wall_avoid::dist_ahead;
use super::{claim_base, halt_stop, odom, stop, BaseClaim, Motion, Turn};
use crate::env::Env;
use crate::registry::{bparam, fparam, iparam};
use canopy_port::{DetClass, Detection, Pose2D, Robot, Twist};
use canopy_runtime::{BuildError, Ctx, Leaf, LeafCategory, LeafConfig, NodeSpec, Status};

/// Parameters (defaults: the original's SIM launch where it has them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PickupParams {
    pub forward_speed: f64,
    pub stop_distance: f64,
    pub max_scan_distance: f64,
    pub lateral_width: f64,
    pub obstacle_threshold: i64,
    pub rotate_degrees: f64,
    pub rotate_speed: f64,
    pub max_distance: f64,
    pub timeout: f64,
    pub costmap_timeout: f64,
    /// Require the pickup sign at the wall.
    pub confirm: bool,
    pub confirm_frames: u32,
    pub confirm_min_px: f64,
    pub confirm_wait: f64,
    pub min_confidence: f64,
}

impl Default for PickupParams {
    fn default() -> Self {
        PickupParams {
            forward_speed: 0.3,
            stop_distance: 0.35,
            max_scan_distance: 0.7,
            lateral_width: 0.3,
            obstacle_threshold: 50,
            rotate_degrees: 220.0,
            rotate_speed: 0.6,
            max_distance: 8.0,
            timeout: 60.0,
            costmap_timeout: 1.0,
            confirm: true,
            confirm_frames: 3,
            confirm_min_px: 80.0,
            confirm_wait: 5.0,
            min_confidence: 0.3,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Forward,
    /// Stopped at the wall, waiting for the pickup sign.
    Confirming {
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
            confirmed: false,
            failure: None,
        }
    }

    pub fn reset(&mut self, now: f64) {
        self.phase = Phase::Forward;
        self.start = None;
        self.started_at = now;
        self.last_pose = None;
        self.last_sign_seq = None;
        self.sightings = 0;
        self.approach_sightings = 0;
        self.confirmed = false;
        self.failure = None;
    }

    /// Whether the latest sign frame (taken at or after `since`, each once)
    /// shows the pickup sign; `None` when there is no new frame.
    fn watch_sign<R: Robot>(&mut self, env: &Env<R>, since: f64) -> Option<bool> {
        let p = self.params;
        let f = env.robot.sign_detections()?;
        if self.last_sign_seq == Some(f.seq) || f.stamp < since {
            return None;
        }
        self.last_sign_seq = Some(f.seq);
        Some(shows_pickup_sign(
            &f.data,
            p.confirm_min_px,
            p.min_confidence,
        ))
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

    /// One tick; commands the base (the caller has claimed it).
    pub fn tick<R: Robot>(&mut self, env: &mut Env<R>, base: &BaseClaim<'_>, now: f64) -> Status {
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
            Phase::Forward => {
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
                if p.confirm && d.is_some() && self.watch_sign(env, self.started_at) == Some(true) {
                    self.approach_sightings += 1;
                }
                if d.is_some_and(|d| d <= p.stop_distance) {
                    stop(env, base);
                    self.phase = if p.confirm {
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
                    Some(d) => {
                        (p.forward_speed * (d - p.stop_distance) / 0.2).clamp(0.05, p.forward_speed)
                    }
                    None => p.forward_speed,
                };
                env.robot.command_velocity(base, Twist::new(v, 0.0, 0.0));
                Status::Running
            }
            Phase::Confirming { since } => {
                stop(env, base);
                let need = p.confirm_frames.max(1);
                match self.watch_sign(env, since) {
                    Some(true) => self.sightings += 1,
                    // Too close to read: the approach's sightings decide.
                    Some(false) if self.approach_sightings >= need => self.sightings = need,
                    _ => {}
                }
                if self.sightings >= need {
                    self.confirmed = true;
                    self.phase = self.after_stop(now);
                    return Status::Running;
                }
                if now - since > p.confirm_wait {
                    // Nothing readable at the wall (no frame, or none with
                    // the sign): the approach's sightings decide.
                    if self.approach_sightings >= need {
                        self.confirmed = true;
                        self.phase = self.after_stop(now);
                        return Status::Running;
                    }
                    return self
                        .fail("pickup zone not confirmed: no pickup sign in view at the wall");
                }
                Status::Running
            }
            Phase::Rotate(mut t) => match t.step(Some(pose.yaw), now) {
                Motion::Cmd(c) => {
                    env.robot.command_velocity(base, c);
                    self.phase = Phase::Rotate(t);
                    Status::Running
                }
                Motion::Done => {
                    stop(env, base);
                    self.phase = Phase::Settling { since: now };
                    self.last_pose = Some(pose);
                    Status::Running
                }
                Motion::Failed(r) => {
                    stop(env, base);
                    self.fail(r)
                }
            },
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
}

/// The `pickup` leaf.
pub struct PickupLeaf {
    core: Pickup,
}

impl PickupLeaf {
    pub fn from_config(cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(PickupLeaf {
            core: Pickup::new(PickupParams {
                forward_speed: cfg.f64("forward_speed")?,
                stop_distance: cfg.f64("stop_distance")?,
                max_scan_distance: cfg.f64("max_scan_distance")?,
                lateral_width: cfg.f64("lateral_width")?,
                obstacle_threshold: cfg.i64("obstacle_threshold")?,
                rotate_degrees: cfg.f64("rotate_degrees")?,
                rotate_speed: cfg.f64("rotate_speed")?,
                max_distance: cfg.f64("max_distance")?,
                timeout: cfg.f64("timeout")?,
                costmap_timeout: cfg.f64("costmap_timeout")?,
                confirm: cfg.bool("confirm")?,
                confirm_frames: cfg.i64("confirm_frames")?.clamp(1, 1000) as u32,
                confirm_min_px: cfg.f64("confirm_min_px")?,
                confirm_wait: cfg.f64("confirm_wait")?,
                min_confidence: cfg.f64("min_confidence")?,
            }),
        })
    }
}

impl<R: Robot> Leaf<Env<R>> for PickupLeaf {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        self.core.reset(ctx.now());
        self.on_running(ctx)
    }

    fn on_running(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        let Some(base) = claim_base(ctx) else {
            return Status::Failure;
        };
        let now = ctx.now();
        let s = self.core.tick(ctx.env, &base, now);
        if s != Status::Running {
            stop(ctx.env, &base);
        }
        if s == Status::Failure {
            crate::env::leaf_failed(ctx, self.core.failure.unwrap_or("failed"));
        }
        s
    }

    fn on_halted(&mut self, ctx: &mut Ctx<'_, Env<R>>) {
        halt_stop(ctx);
    }
}

/// The registry entry.
pub fn spec() -> NodeSpec {
    NodeSpec {
        type_name: "pickup",
        category: LeafCategory::Action,
        doc: "Drive into the pickup zone until the far wall is close on the costmap, confirm the zone by its pickup sign, turn as the original, stop; Success when stopped there",
        params: vec![
            fparam("forward_speed", 0.3, 0.01, 1.0, "forward speed, m/s"),
            fparam("stop_distance", 0.35, 0.0, 5.0, "stop when the wall ahead is this close, m"),
            fparam("max_scan_distance", 0.7, 0.0, 10.0, "length of the forward scan window, m"),
            fparam("lateral_width", 0.3, 0.0, 2.0, "width of the forward scan window, m"),
            iparam("obstacle_threshold", 50, 1, 100, "costmap value counted as an obstacle"),
            fparam("rotate_degrees", 220.0, -360.0, 360.0, "turn in place once stopped, degrees (CCW +; 0: none)"),
            fparam("rotate_speed", 0.6, 0.01, 3.0, "turn rate, rad/s"),
            fparam("max_distance", 8.0, 0.1, 100.0, "fail when no wall was reached after this far, m"),
            fparam("timeout", 60.0, 1.0, 3600.0, "fail after this long, s"),
            fparam("costmap_timeout", 1.0, 0.05, 60.0, "fail when the costmap is older than this, s"),
            bparam("confirm", true, "at the wall, require the pickup zone's sign (fail: pickup zone not confirmed)"),
            iparam("confirm_frames", 3, 1, 1000, "sign frames at the wall with the pickup sign that confirm the zone"),
            fparam("confirm_min_px", 80.0, 1.0, 2000.0, "least height of a pickup icon that counts as the zone's sign (not a board's icon), px"),
            fparam("confirm_wait", 5.0, 0.0, 60.0, "how long to wait at the wall for the sign, s"),
            fparam("min_confidence", 0.3, 0.0, 1.0, "ignore icon detections below this confidence"),
        ],
        ports: vec![],
    }
}
