//! `escape`: get a pinned robot free. Straight back is not always free (a
//! robot pinned in a corner, or with a wall behind it after a turn), and a
//! turn sweeps the footprint into the wall it is against, so the escape
//! reads the local costmap: of the directions back, back-left, back-right,
//! left and right (the base is holonomic), it drives along the one with the
//! most free room beyond the footprint, closed-loop on odometry, until it
//! has moved `distance` or the room along that direction drops below
//! `clearance`. The caller then re-plans (the recovery goes back to
//! exploring).
//!
//! Success once it moved at least `min_distance`; Failure when no direction
//! has room, the costmap is missing or stale, or after `timeout`.

use super::{claim_base, halt_stop, odom, stop};
use crate::env::Env;
use crate::registry::{fparam, iparam};
use canopy_port::{Costmap, Pose2D, Robot, Twist};
use canopy_runtime::{BuildError, Ctx, Leaf, LeafCategory, LeafConfig, NodeSpec, Status};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// Escape directions in the robot frame (radians, CCW from forward), in
/// preference order for ties: straight back first.
pub const DIRECTIONS: [f64; 5] = [PI, 3.0 * FRAC_PI_4, -3.0 * FRAC_PI_4, FRAC_PI_2, -FRAC_PI_2];

/// Free room along robot-frame direction `theta` beyond a footprint of
/// half length `hl` and half width `hw`: the distance to the first cell at
/// or above `threshold` in a strip as wide as the footprint (less a cell)
/// across that direction, less the footprint's extent along it; `max` when
/// nothing is hit within `max`.
pub fn free_room(map: &Costmap, theta: f64, hl: f64, hw: f64, threshold: i64, max: f64) -> f64 {
    if map.resolution <= 0.0 || map.width == 0 || map.height == 0 {
        return 0.0;
    }
    let (c, s) = (theta.cos(), theta.sin());
    let res = map.resolution;
    let extent = c.abs() * hl + s.abs() * hw;
    // The strip is a cell narrower than the footprint: a wall the base is
    // touching on its side (quantised into the next cell) is beside the
    // path, not on it.
    let across = (s.abs() * hl + c.abs() * hw - res).max(0.0);
    let lanes = ((across / res).ceil() as i64).max(1);
    let mut t = 0.0;
    while t <= extent + max {
        for k in -lanes..=lanes {
            let o = k as f64 * across / lanes as f64;
            let (x, y) = (t * c - o * s, t * s + o * c);
            let (col, row) = map.cell_of(x, y);
            // Off the map counts as unknown: free.
            if map.get(col, row).is_some_and(|v| i64::from(v) >= threshold) {
                return (t - extent).max(0.0);
            }
        }
        t += res * 0.5;
    }
    max
}

/// The `escape` leaf.
pub struct EscapeLeaf {
    distance: f64,
    min_distance: f64,
    speed: f64,
    clearance: f64,
    threshold: i64,
    margin: f64,
    length: f64,
    width: f64,
    timeout: f64,
    costmap_timeout: f64,
    started_at: f64,
    start: Option<Pose2D>,
    theta: Option<f64>,
}

impl EscapeLeaf {
    pub fn from_config(cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(EscapeLeaf {
            distance: cfg.f64("distance")?,
            min_distance: cfg.f64("min_distance")?,
            speed: cfg.f64("speed")?,
            clearance: cfg.f64("clearance")?,
            threshold: cfg.i64("obstacle_threshold")?,
            margin: cfg.f64("margin")?,
            length: cfg.f64("length")?,
            width: cfg.f64("width")?,
            timeout: cfg.f64("timeout")?,
            costmap_timeout: cfg.f64("costmap_timeout")?,
            started_at: 0.0,
            start: None,
            theta: None,
        })
    }

    fn end<R: Robot>(&mut self, ctx: &mut Ctx<'_, Env<R>>, moved: f64, why: &str) -> Status {
        if moved + 1e-9 >= self.min_distance {
            Status::Success
        } else {
            crate::env::leaf_failed(ctx, why);
            Status::Failure
        }
    }
}

impl<R: Robot> Leaf<Env<R>> for EscapeLeaf {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        self.started_at = ctx.now();
        self.start = None;
        self.theta = None;
        self.on_running(ctx)
    }

    fn on_running(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        let Some(base) = claim_base(ctx) else {
            return Status::Failure;
        };
        let now = ctx.now();
        let Some(pose) = odom(ctx.env) else {
            stop(ctx.env, &base);
            crate::env::leaf_failed(ctx, "no odometry");
            return Status::Failure;
        };
        let start = *self.start.get_or_insert(pose);
        let moved = (pose.x - start.x).hypot(pose.y - start.y);
        if moved >= self.distance {
            stop(ctx.env, &base);
            return Status::Success;
        }
        if now - self.started_at > self.timeout {
            stop(ctx.env, &base);
            return self.end(ctx, moved, "escape timed out");
        }
        let (hl, hw) = (self.length * 0.5, self.width * 0.5);
        let room = match ctx.env.robot.costmap() {
            Some(m) if now - m.stamp <= self.costmap_timeout => {
                let max = self.distance + self.clearance + self.margin;
                let room_of =
                    |t: f64| free_room(&m.data, t, hl, hw, self.threshold, max) - self.margin;
                match self.theta {
                    Some(t) => Some((t, room_of(t))),
                    None => DIRECTIONS
                        .iter()
                        .map(|&t| (t, room_of(t)))
                        // The first of equals: straight back wins ties.
                        .fold(None, |best: Option<(f64, f64)>, c| match best {
                            Some(b) if b.1 >= c.1 - 1e-9 => Some(b),
                            _ => Some(c),
                        }),
                }
            }
            _ => None,
        };
        let Some((theta, free)) = room else {
            stop(ctx.env, &base);
            return self.end(ctx, moved, "no fresh costmap to escape by");
        };
        if free < self.clearance {
            stop(ctx.env, &base);
            return self.end(ctx, moved, "no free side to escape to");
        }
        self.theta = Some(theta);
        let v = self.speed;
        ctx.env
            .robot
            .command_velocity(&base, Twist::new(v * theta.cos(), v * theta.sin(), 0.0));
        Status::Running
    }

    fn on_halted(&mut self, ctx: &mut Ctx<'_, Env<R>>) {
        halt_stop(ctx);
    }
}

/// The registry entry.
pub fn spec() -> NodeSpec {
    NodeSpec {
        type_name: "escape",
        category: LeafCategory::Action,
        doc: "Back off along the costmap's free side (back, back-left, back-right, left or right: the most room), closed-loop on odometry",
        params: vec![
            fparam("distance", 0.25, 0.01, 5.0, "how far to move away, m"),
            fparam("min_distance", 0.05, 0.0, 5.0, "least motion that counts as freed, m"),
            fparam("speed", 0.2, 0.01, 1.0, "speed, m/s"),
            fparam("clearance", 0.03, 0.0, 1.0, "stop when the room ahead along the escape falls below this, m"),
            iparam("obstacle_threshold", 50, 1, 100, "costmap value counted as an obstacle"),
            fparam("margin", 0.02, 0.0, 0.5, "room kept between the footprint and a wall along the escape, m"),
            fparam("length", 0.32, 0.05, 3.0, "footprint length (the base), m"),
            fparam("width", 0.28, 0.05, 3.0, "footprint width (the base), m"),
            fparam("timeout", 5.0, 0.1, 60.0, "fail after this long, s"),
            fparam("costmap_timeout", 1.0, 0.05, 60.0, "fail when the costmap is older than this, s"),
        ],
        ports: vec![],
    }
}
