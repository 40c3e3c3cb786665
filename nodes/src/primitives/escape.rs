//! `escape`: get a pinned robot free. Straight back is not always free (a
//! robot pinned in a corner, or with a wall behind it after a turn), and a
//! turn sweeps the footprint into the wall it is against, so the escape
//! reads the local costmap: of the directions back, back-left, back-right,
//! left and right (the base is holonomic), it drives along the one with the
//! most free room beyond the footprint, closed-loop on odometry, until it
//! has moved `distance` or the room along that direction drops below
//! `clearance`. The caller then re-plans (the recovery goes back to
//! exploring). Run inside a primitive whose motion was blocked
//! ([`Escape::away_from`]), it first tries straight away from that motion.
//!
//! Success once it moved at least `min_distance`; Failure when no direction
//! has room, the costmap is missing or stale, or after `timeout`.

use super::{odom, BaseClaim, Primitive};
use crate::env::Env;
use canopy_port::{Costmap, Pose2D, Robot, Twist};
use canopy_runtime::{leaf_params, leaf_spec, Ctx, Status};
use nalgebra::{UnitComplex, Vector2};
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
    let dir = UnitComplex::new(theta);
    let (c, s) = (dir.cos_angle(), dir.sin_angle());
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
            // (t along the direction, o across it) in the robot frame.
            let q = dir * Vector2::new(t, o);
            let (x, y) = (q.x, q.y);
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

/// Robot-frame bearing of the nearest costmap cell at or above `threshold`
/// within `radius` of the robot (cell centres); `None` when there is none.
pub fn nearest_obstacle(map: &Costmap, threshold: i64, radius: f64) -> Option<f64> {
    if map.resolution <= 0.0 {
        return None;
    }
    let res = map.resolution;
    let (c0, r0) = map.cell_of(-radius, -radius);
    let (c1, r1) = map.cell_of(radius, radius);
    let mut best: Option<(f64, f64)> = None;
    for row in r0..=r1 {
        for col in c0..=c1 {
            if map.get(col, row).is_none_or(|v| i64::from(v) < threshold) {
                continue;
            }
            let x = map.origin_x + (col as f64 + 0.5) * res;
            let y = map.origin_y + (row as f64 + 0.5) * res;
            let d = x.hypot(y);
            if d <= radius && best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, y.atan2(x)));
            }
        }
    }
    best.map(|(_, b)| b)
}

leaf_params! {
    /// Parameters of `escape`.
    #[derive(Copy)]
    pub struct EscapeParams {
        /// how far to move away, m
        pub distance: f64 = 0.25, 0.01..=5.0;
        /// least motion that counts as freed, m
        pub min_distance: f64 = 0.05, 0.0..=5.0;
        /// speed, m/s
        pub speed: f64 = 0.2, 0.01..=1.0;
        /// stop when the room ahead along the escape falls below this, m
        pub clearance: f64 = 0.03, 0.0..=1.0;
        /// costmap value counted as an obstacle
        pub obstacle_threshold: i64 = 50, 1..=100;
        /// room kept between the footprint and a wall along the escape, m
        pub margin: f64 = 0.02, 0.0..=0.5;
        /// footprint length (the base), m
        pub length: f64 = 0.32, 0.05..=3.0;
        /// footprint width (the base), m
        pub width: f64 = 0.28, 0.05..=3.0;
        /// fail after this long, s
        pub timeout: f64 = 5.0, 0.1..=60.0;
        /// fail when the costmap is older than this, s
        pub costmap_timeout: f64 = 1.0, 0.05..=60.0;
    }
}

/// The `escape` primitive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Escape {
    p: EscapeParams,
    started_at: f64,
    start: Option<Pose2D>,
    theta: Option<f64>,
    /// The direction (robot frame) it should rather take when that has the
    /// room: away from a motion that was blocked.
    prefer: Option<f64>,
    failure: Option<&'static str>,
}

impl Escape {
    /// An escape with parameters `p`, for a primitive that runs one inside
    /// itself (`tag_approach`); [`Escape::begin`] starts it.
    pub fn new(p: EscapeParams) -> Escape {
        Escape {
            p,
            started_at: 0.0,
            start: None,
            theta: None,
            prefer: None,
            failure: None,
        }
    }

    /// An escape that moves straight away from the blocked robot-frame
    /// direction `blocked` when that way has room for the whole `distance`
    /// (else as [`Escape::new`]: the roomiest side).
    pub fn away_from(p: EscapeParams, blocked: f64) -> Escape {
        Escape {
            prefer: Some(blocked + PI),
            ..Escape::new(p)
        }
    }

    /// Starts a run at time `now`.
    pub fn begin(&mut self, now: f64) {
        self.started_at = now;
        self.start = None;
        self.theta = None;
        self.failure = None;
    }

    /// Success when it moved far enough to count as freed, else why not.
    fn end(&mut self, moved: f64, why: &'static str) -> Status {
        if moved + 1e-9 >= self.p.min_distance {
            Status::Success
        } else {
            self.failure = Some(why);
            Status::Failure
        }
    }

    /// The escape direction and its free room: the one chosen, else the
    /// roomiest; `None` without a fresh costmap.
    fn room<R: Robot>(&self, env: &Env<R>, now: f64) -> Option<(f64, f64)> {
        let p = &self.p;
        let (hl, hw) = (p.length * 0.5, p.width * 0.5);
        let m = super::fresh_costmap(env, now, p.costmap_timeout)?;
        let max = p.distance + p.clearance + p.margin;
        let room_of = |t: f64| free_room(m, t, hl, hw, p.obstacle_threshold, max) - p.margin;
        if let (None, Some(away)) = (self.theta, self.prefer) {
            let r = room_of(away);
            if r >= p.distance {
                return Some((away, r));
            }
        }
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
}

impl Primitive for Escape {
    leaf_spec! {
        EscapeParams, "escape", "Back off along the costmap's free side (back, back-left, back-right, left or right: the most room), closed-loop on odometry";
        build |p, _| Ok(Escape::new(p))
    }

    fn start<R: Robot>(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Result<(), &'static str> {
        self.begin(ctx.now());
        Ok(())
    }

    fn tick<R: Robot>(&mut self, env: &mut Env<R>, base: &BaseClaim<'_>, now: f64) -> Status {
        let Some(pose) = odom(env) else {
            self.failure = Some("no odometry");
            return Status::Failure;
        };
        let start = *self.start.get_or_insert(pose);
        let moved = (pose.x - start.x).hypot(pose.y - start.y);
        if moved >= self.p.distance {
            return Status::Success;
        }
        if now - self.started_at > self.p.timeout {
            return self.end(moved, "escape timed out");
        }
        let Some((theta, free)) = self.room(env, now) else {
            return self.end(moved, "no fresh costmap to escape by");
        };
        if free < self.p.clearance {
            return self.end(moved, "no free side to escape to");
        }
        self.theta = Some(theta);
        let v = self.p.speed;
        env.robot
            .command_velocity(base, Twist::new(v * theta.cos(), v * theta.sin(), 0.0));
        Status::Running
    }

    fn failure(&self) -> Option<&'static str> {
        self.failure
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 1 m × 1 m costmap around the robot, 0.1 m cells, with the cells
    /// of a wall along y = `wall_y` occupied.
    fn map_with_wall(wall_y: f64) -> Costmap {
        let mut m = Costmap {
            width: 11,
            height: 11,
            resolution: 0.1,
            origin_x: -0.55,
            origin_y: -0.55,
            data: vec![0; 121],
        };
        let (_, row) = m.cell_of(0.0, wall_y);
        for col in 0..11 {
            m.data[row as usize * 11 + col] = 100;
        }
        m
    }

    #[test]
    fn the_nearest_obstacle_is_found_by_its_bearing() {
        let m = map_with_wall(0.2);
        let b = nearest_obstacle(&m, 50, 0.32).expect("the wall is near");
        assert!((b - FRAC_PI_2).abs() < 1e-9, "{b}");
        assert_eq!(nearest_obstacle(&map_with_wall(0.5), 50, 0.32), None);
    }
}
