//! `pickup`: the terminal move. Drive forward into the pickup zone (the
//! open area at the end of the branch the decision chose) until the wall
//! ahead is `stop_distance` away on the costmap, turn in place as the
//! original PK does, and stop. Success once stopped there.
//!
//! The original's cue ("costmap all zeros for 3 frames") relied on its
//! point-cloud cutoff hiding near walls (bug 19); this one reads the real
//! distance ahead, and fails after `max_distance` or `timeout`.

use super::wall_avoid::dist_ahead;
use super::{claim_base, halt_stop, odom, stop, BaseClaim, Motion, Turn};
use crate::env::Env;
use crate::registry::{fparam, iparam};
use canopy_port::{Pose2D, Robot, Twist};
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
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Forward,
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
    /// Why it failed, when it did.
    pub failure: Option<&'static str>,
}

impl Pickup {
    pub fn new(params: PickupParams) -> Self {
        Pickup {
            params,
            phase: Phase::Forward,
            start: None,
            started_at: 0.0,
            last_pose: None,
            failure: None,
        }
    }

    pub fn reset(&mut self, now: f64) {
        self.phase = Phase::Forward;
        self.start = None;
        self.started_at = now;
        self.last_pose = None;
        self.failure = None;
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
                if d.is_some_and(|d| d <= p.stop_distance) {
                    stop(env, base);
                    self.phase = if p.rotate_degrees.abs() > 0.0 {
                        Phase::Rotate(Turn::with_default_timeout(
                            p.rotate_degrees.to_radians(),
                            p.rotate_speed,
                            now,
                        ))
                    } else {
                        Phase::Settling { since: now }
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
            let path = ctx.node_path().to_string();
            ctx.env
                .note_failure(&path, self.core.failure.unwrap_or("failed"));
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
        doc: "Drive into the pickup zone until the far wall is close on the costmap, turn as the original, stop; Success when stopped",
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
        ],
        ports: vec![],
    }
}
