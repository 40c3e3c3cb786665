//! `wall_avoid` (paper Alg. 2): drive forward on the local costmap; at a
//! wall turn 90°, re-check, turn around if still blocked, re-check again
//! (which the original skips), and as a last resort turn the final 90°
//! (back the other way, to face where it came from).
//!
//! It never succeeds: it runs until a reactive parent interrupts it (the
//! MainController does so when a tag is seen), and fails when the costmap
//! goes stale, a turn times out, or the robot is boxed in. Its state
//! (`FORWARD`, `FIRST_TURN`, ...) goes to the `state` port so a "not
//! turning" condition can read it.

use super::escape::{nearest_obstacle, Escape, EscapeParams};
use super::{drive, odom, stop, BaseClaim, Drive, Primitive, Turn};
use crate::env::Env;
use crate::registry::out_port;
use crate::types::{WallState, WALL_STATE};
use canopy_port::{Costmap, Robot, Twist};
use canopy_runtime::{
    leaf_params, leaf_spec, param_choices, BuildError, Ctx, LeafConfig, OutPort, Status,
};
use std::f64::consts::{FRAC_PI_2, PI};

param_choices! {
    /// Which way `wall_avoid` turns at a wall.
    pub enum TurnDirection {
        /// Counter-clockwise, as the SIM launch.
        Left = "left",
        Right = "right",
    }
}

leaf_params! {
    /// Parameters of `wall_avoid` (defaults: the original's SIM launch).
    #[derive(Copy)]
    pub struct WallAvoidParams {
        /// forward speed, m/s
        pub forward_speed: f64 = 0.25, 0.0..=1.0;
        /// turn rate, rad/s
        pub rotation_speed: f64 = 0.4, 0.01..=3.0;
        /// first turn, rad (SIM launch 1.5708)
        pub rotation_angle: f64 = FRAC_PI_2, 0.0..=3.2;
        /// turn-around when the first turn is blocked, rad
        pub turn_around_angle: f64 = PI, 0.0..=6.3;
        /// turn when an obstacle is this close ahead, m
        pub safe_distance: f64 = 0.5, 0.0..=5.0;
        /// length of the forward scan window, m
        pub max_scan_distance: f64 = 0.7, 0.0..=10.0;
        /// width of the forward scan window, m
        pub lateral_width: f64 = 0.15, 0.0..=2.0;
        /// costmap value counted as an obstacle
        pub obstacle_threshold: i64 = 50, 1..=100;
        /// which way to turn at a wall
        pub turn_direction: TurnDirection = (TurnDirection::Left);
        /// fail when the costmap is older than this, s
        pub costmap_timeout: f64 = 1.0, 0.05..=60.0;
    }
}

/// Minimum obstacle distance in the forward corridor slice of the costmap,
/// or `None` when the slice is clear.
///
/// The original's window: columns from the robot's cell forward over
/// `max_scan_distance`, rows ± max(1, lateral_width/res/2) around it;
/// distance = (column − robot column)·res over cells ≥ `threshold`. Fixed
/// here: the whole `max_scan_distance` is scanned (the original's int
/// truncation stopped at 0.6 m of 0.7), and a hit at distance 0.0 counts.
pub fn dist_ahead(
    map: &Costmap,
    max_scan_distance: f64,
    lateral_width: f64,
    threshold: i64,
) -> Option<f64> {
    if map.resolution <= 0.0 || map.width == 0 || map.height == 0 {
        return None;
    }
    let res = map.resolution;
    let (cx, cy) = map.cell_of(0.0, 0.0);
    // A small epsilon so 0.7/0.1 = 6.9999… still reaches 7 cells.
    let n = (max_scan_distance / res + 1e-6).floor().max(0.0) as i64;
    let half = ((lateral_width / res / 2.0 + 1e-6).floor() as i64).max(1);
    let mut best: Option<f64> = None;
    for row in (cy - half)..=(cy + half) {
        for col in cx..=(cx + n) {
            match map.get(col, row) {
                Some(v) if i64::from(v) >= threshold => {
                    let d = (col - cx) as f64 * res;
                    if best.is_none_or(|b| d < b) {
                        best = Some(d);
                    }
                    // Farther cells of this row cannot be nearer.
                    break;
                }
                _ => {}
            }
        }
    }
    best
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Forward,
    Turning(Turn),
    /// A turn that could not finish (the footprint sweeps into the wall the
    /// robot is pinned against): move off, away from the nearest obstacle
    /// on the costmap when that way is free (straight back does not free a
    /// turn blocked by a wall beside the base), else along the roomiest
    /// side, then turn the `remaining` angle.
    BackOff {
        esc: Escape,
        remaining: f64,
    },
    /// Stopped after a turn, waiting for a costmap taken after `since`.
    Checking {
        since: f64,
    },
}

/// The `wall_avoid` primitive: the state machine and its `state` port.
#[derive(Clone, Debug)]
pub struct WallAvoid {
    pub params: WallAvoidParams,
    state: WallState,
    phase: Phase,
    started_at: f64,
    /// Why it failed, when it did.
    pub failure: Option<&'static str>,
    /// The current turn already backed off once.
    backed_off: bool,
    state_out: OutPort<WallState>,
}

/// How far a pinned turn backs off, m, and at what speed, m/s.
const BACK_OFF_M: f64 = 0.2;
const BACK_OFF_SPEED: f64 = 0.15;
/// Obstacles this close to the base centre are what pins a turn, m (the
/// footprint's half diagonal plus a costmap cell).
const PINNING_RADIUS_M: f64 = 0.32;

impl WallAvoid {
    /// The state for the `state` port.
    pub fn state(&self) -> WallState {
        self.state
    }

    fn turn_sign(&self) -> f64 {
        match self.params.turn_direction {
            TurnDirection::Left => 1.0,
            TurnDirection::Right => -1.0,
        }
    }

    fn start_turn(&mut self, state: WallState, angle: f64, now: f64) {
        self.state = state;
        self.backed_off = false;
        let a = angle * self.turn_sign();
        self.phase = Phase::Turning(Turn::with_default_timeout(
            a,
            self.params.rotation_speed,
            now,
        ));
    }

    fn fail(&mut self, reason: &'static str) -> Status {
        self.failure = Some(reason);
        Status::Failure
    }
}

impl Primitive for WallAvoid {
    leaf_spec! {
        WallAvoidParams, "wall_avoid", "Alg. 2: forward on the local costmap, turn 90° at a wall, re-check, turn around, re-check; Running until interrupted";
        out_port("state", WALL_STATE, Some("wall_state"), "FORWARD / FIRST_TURN / SECOND_TURN / THIRD_TURN")
    }

    fn build(params: WallAvoidParams, cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(WallAvoid {
            params,
            state: WallState::Forward,
            phase: Phase::Forward,
            started_at: 0.0,
            failure: None,
            backed_off: false,
            state_out: cfg.output("state")?,
        })
    }

    /// Back to FORWARD (gate off / halted / restarted).
    fn reset(&mut self, now: f64) {
        self.state = WallState::Forward;
        self.phase = Phase::Forward;
        self.started_at = now;
        self.failure = None;
    }

    fn tick<R: Robot>(&mut self, env: &mut Env<R>, base: &BaseClaim<'_>, now: f64) -> Status {
        let p = self.params;
        // The newest costmap and whether it is fresh enough to act on.
        let (dist, stamp) = match env.robot.costmap() {
            Some(m) => (
                dist_ahead(
                    &m.data,
                    p.max_scan_distance,
                    p.lateral_width,
                    p.obstacle_threshold,
                ),
                Some(m.stamp),
            ),
            None => (None, None),
        };
        let fresh = stamp.is_some_and(|s| now - s <= p.costmap_timeout);
        if !fresh {
            stop(env, base);
            if now - stamp.unwrap_or(self.started_at).max(self.started_at) > p.costmap_timeout {
                return self.fail("costmap stale");
            }
            return Status::Running;
        }
        match self.phase {
            Phase::Forward => {
                if dist.is_some_and(|d| d <= p.safe_distance) {
                    stop(env, base);
                    self.start_turn(WallState::FirstTurn, p.rotation_angle, now);
                } else {
                    env.robot
                        .command_velocity(base, Twist::new(p.forward_speed, 0.0, 0.0));
                }
                Status::Running
            }
            Phase::Turning(mut t) => {
                let m = t.step(odom(env).map(|o| o.yaw), now);
                self.phase = Phase::Turning(t);
                match drive(env, base, m) {
                    Drive::Moving => Status::Running,
                    Drive::Done => {
                        self.phase = Phase::Checking { since: now };
                        Status::Running
                    }
                    Drive::Failed(r) if self.backed_off => self.fail(r),
                    Drive::Failed(_) => {
                        self.backed_off = true;
                        let ep = EscapeParams {
                            distance: BACK_OFF_M,
                            speed: BACK_OFF_SPEED,
                            obstacle_threshold: p.obstacle_threshold,
                            costmap_timeout: p.costmap_timeout,
                            ..EscapeParams::default()
                        };
                        let pinned_by = env.robot.costmap().and_then(|m| {
                            nearest_obstacle(&m.data, p.obstacle_threshold, PINNING_RADIUS_M)
                        });
                        let mut esc = match pinned_by {
                            Some(b) => Escape::away_from(ep, b),
                            None => Escape::new(ep),
                        };
                        esc.begin(now);
                        self.phase = Phase::BackOff {
                            esc,
                            remaining: t.remaining(),
                        };
                        Status::Running
                    }
                }
            }
            Phase::BackOff { mut esc, remaining } => {
                let st = esc.tick(env, base, now);
                self.phase = Phase::BackOff { esc, remaining };
                match st {
                    Status::Running => Status::Running,
                    Status::Success => {
                        stop(env, base);
                        self.phase = Phase::Turning(Turn::with_default_timeout(
                            remaining,
                            p.rotation_speed,
                            now,
                        ));
                        Status::Running
                    }
                    Status::Failure => {
                        stop(env, base);
                        self.fail("turn timed out, and backing off failed")
                    }
                }
            }
            Phase::Checking { since } => {
                stop(env, base);
                // Only a costmap captured after the turn stopped tells what is ahead now.
                if stamp.is_none_or(|s| s <= since) {
                    if now - since > p.costmap_timeout {
                        return self.fail("no costmap after the turn");
                    }
                    return Status::Running;
                }
                // Any hit in the scan window counts as blocked, as the original re-check.
                let blocked = dist.is_some();
                match (self.state, blocked) {
                    (_, false) => {
                        self.state = WallState::Forward;
                        self.phase = Phase::Forward;
                    }
                    (WallState::FirstTurn, true) => {
                        self.start_turn(WallState::SecondTurn, p.turn_around_angle, now)
                    }
                    // After 90° + 180° one way the robot faces the other side;
                    // the way it came is 90° back the other way.
                    (WallState::SecondTurn, true) => {
                        self.start_turn(WallState::ThirdTurn, -p.rotation_angle, now)
                    }
                    (_, true) => return self.fail("boxed in: blocked in every direction"),
                }
                Status::Running
            }
        }
    }

    fn failure(&self) -> Option<&'static str> {
        self.failure
    }

    fn after<R: Robot>(&mut self, ctx: &mut Ctx<'_, Env<R>>, status: Status) {
        if status == Status::Failure {
            self.reset(ctx.now());
        }
        ctx.set(&self.state_out, self.state());
    }

    fn halted<R: Robot>(&mut self, ctx: &mut Ctx<'_, Env<R>>) {
        self.reset(ctx.now());
        ctx.set(&self.state_out, WallState::Forward);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The original's grid: 200×200 of 0.1 m, origin (−5.05, −10.05).
    fn grid() -> Costmap {
        Costmap {
            width: 200,
            height: 200,
            resolution: 0.1,
            origin_x: -5.05,
            origin_y: -10.05,
            data: vec![0; 200 * 200],
        }
    }

    fn set(m: &mut Costmap, x: f64, y: f64, v: i8) {
        let (c, r) = m.cell_of(x, y);
        m.data[(r as usize) * 200 + c as usize] = v;
    }

    #[test]
    fn scans_the_full_window_and_counts_zero_distance() {
        let mut m = grid();
        assert_eq!(dist_ahead(&m, 0.7, 0.15, 50), None);
        // 0.7 m ahead: the original missed it (int(0.7/0.1) = 6).
        set(&mut m, 0.72, 0.0, 100);
        let d = dist_ahead(&m, 0.7, 0.15, 50).unwrap();
        assert!((d - 0.7).abs() < 1e-9, "{d}");
        // Below the threshold does not count.
        set(&mut m, 0.3, 0.0, 40);
        assert!((dist_ahead(&m, 0.7, 0.15, 50).unwrap() - 0.7).abs() < 1e-9);
        // The robot's own cell: distance 0.0 is a hit, not "nothing".
        set(&mut m, 0.0, 0.0, 97);
        assert_eq!(dist_ahead(&m, 0.7, 0.15, 50), Some(0.0));
    }

    #[test]
    fn window_is_three_rows_wide_with_launch_values() {
        let mut m = grid();
        set(&mut m, 0.3, 0.1, 100); // one row left: inside
        assert!(dist_ahead(&m, 0.7, 0.15, 50).is_some());
        let mut m = grid();
        set(&mut m, 0.3, 0.2, 100); // two rows left: outside
        assert_eq!(dist_ahead(&m, 0.7, 0.15, 50), None);
        // Behind the robot never counts.
        let mut m = grid();
        set(&mut m, -0.3, 0.0, 100);
        assert_eq!(dist_ahead(&m, 0.7, 0.15, 50), None);
    }

    #[test]
    fn degenerate_grids_are_clear() {
        let m = Costmap::default();
        assert_eq!(dist_ahead(&m, 0.7, 0.15, 50), None);
    }
}
