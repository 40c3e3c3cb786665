//! `tag_approach` (paper Alg. 1): gated P-control on the nearest AprilTag's
//! (x, z, yaw) until all three are within tolerance, then a final forward
//! advance closed-loop on odometry.
//!
//! Success is a status (the original's edge-triggered `/successful_mark`
//! is gone); a tag unseen for `timeout` seconds is a Failure, and the last
//! tag distance goes to the `tag_distance` port so the tree can tell "lost
//! far" (go back to exploring) from "lost near" (try again). `target_id`
//! restricts the approach to one tag (the original follows any tag). The
//! nearest tag (min z) is chosen when the approach starts and followed while
//! it stays in view.
//!
//! **Obstacle check** (issue 12, "pinned against a wall"): before each
//! command the local costmap is read along the commanded translation; when
//! the footprint has less than `clearance` of room that way (a noisy tag
//! pose or a target beside a wall drives the base into it, and a simulator
//! or a bumper stops it there for good), the approach does not push on: it
//! escapes (backs off along the costmap's free side, as the `escape` leaf)
//! and then re-plans from the tag, at most `max_escapes` times; one more
//! block fails it ("approach blocked by an obstacle") so that the tree's
//! recovery takes over. Without a fresh costmap there is nothing to check
//! and the approach goes on as before.

use super::escape::{free_room, Escape, EscapeParams};
use super::{drive, odom, sat, stop, Advance, BaseClaim, Drive, Motion, Primitive};
use crate::env::Env;
use crate::registry::out_port;
use crate::types::{F64, I64};
use canopy_port::{Robot, TagDetection, Twist};
use canopy_runtime::{leaf_params, leaf_spec, BuildError, Ctx, LeafConfig, OutPort, Status};

leaf_params! {
    /// Parameters of `tag_approach` (defaults: the original's SIM launch).
    #[derive(Copy)]
    pub struct TagApproachParams {
        /// wanted tag depth z, m
        pub target_distance: f64 = 0.32, 0.0..=5.0;
        /// wanted tag lateral x, m
        pub target_sideways: f64 = 0.0, -1.0..=1.0;
        /// gain on x error
        pub k_side: f64 = 0.8, 0.0..=20.0;
        /// gain on z error
        pub k_forward: f64 = 0.8, 0.0..=20.0;
        /// gain on yaw error
        pub k_yaw: f64 = 5.0, 0.0..=20.0;
        /// lateral speed limit, m/s
        pub max_side: f64 = 0.75, 0.0..=2.0;
        /// forward speed limit, m/s
        pub max_forward: f64 = 0.6, 0.0..=2.0;
        /// yaw rate limit, rad/s
        pub max_yaw: f64 = 3.8, 0.0..=6.0;
        /// x tolerance, m
        pub tol_x: f64 = 0.01, 0.0..=1.0;
        /// z tolerance, m
        pub tol_z: f64 = 0.02, 0.0..=1.0;
        /// yaw tolerance, rad
        pub tol_yaw: f64 = 0.02, 0.0..=1.0;
        /// final forward advance once aligned, m (0: none, as SIM)
        pub advance_distance: f64 = 0.0, 0.0..=5.0;
        /// speed of the final advance, m/s
        pub advance_speed: f64 = 0.0, 0.0..=2.0;
        /// fail when no tag was seen for this long, s
        pub timeout: f64 = 0.5, 0.01..=60.0;
        /// approach only this tag id (-1: the nearest tag)
        pub target_id: Option<u32> = None, -1..=1_000_000;
        /// consecutive in-tolerance frames before success
        pub stable_frames: u32 = 1, 1..=1000;
        /// fail when not converged after this long, s
        pub max_duration: f64 = 30.0, 0.1..=3600.0;
        /// read the costmap along each command and escape rather than drive into an obstacle
        pub obstacle_check: bool = true;
        /// least room beyond the footprint along the commanded motion, m
        pub clearance: f64 = 0.03, 0.0..=1.0;
        /// footprint length (the base), m
        pub length: f64 = 0.32, 0.05..=3.0;
        /// footprint width (the base), m
        pub width: f64 = 0.28, 0.05..=3.0;
        /// costmap value counted as an obstacle
        pub obstacle_threshold: i64 = 50, 1..=100;
        /// ignore a costmap older than this, s
        pub costmap_timeout: f64 = 1.0, 0.05..=60.0;
        /// escapes per approach before a block fails it (0: fail at once)
        pub max_escapes: u32 = 2, 0..=20;
        /// how far each escape moves off, m
        pub escape_distance: f64 = 0.25, 0.01..=2.0;
    }
}

/// Whether a translation `(vx, vy)` (robot frame) runs the footprint into
/// an obstacle on the costmap `map`: less than `clearance` of room along it.
pub fn blocked(p: &TagApproachParams, map: &canopy_port::Costmap, vx: f64, vy: f64) -> bool {
    if vx.hypot(vy) < 1e-9 {
        return false;
    }
    let room = free_room(
        map,
        vy.atan2(vx),
        p.length * 0.5,
        p.width * 0.5,
        p.obstacle_threshold,
        p.clearance + map.resolution,
    );
    room < p.clearance
}

/// What the P-controller commands for one detection (Alg. 1's three branches).
/// `None` means every error is within tolerance.
pub fn approach_command(p: &TagApproachParams, d: &TagDetection) -> Option<Twist> {
    let ex = d.x - p.target_sideways;
    let ez = d.z - p.target_distance;
    let eyaw = d.yaw;
    let x_out = ex.abs() > p.tol_x;
    let z_out = ez.abs() > p.tol_z;
    let yaw_out = eyaw.abs() > p.tol_yaw;
    if !(x_out || z_out || yaw_out) {
        return None;
    }
    let wz = if yaw_out {
        sat(p.k_yaw * eyaw, p.max_yaw)
    } else {
        0.0
    };
    if x_out || z_out {
        // Each axis is zero inside its own tolerance (the original's gating).
        let vy = if x_out {
            sat(-p.k_side * ex, p.max_side)
        } else {
            0.0
        };
        let vx = if z_out {
            sat(p.k_forward * ez, p.max_forward)
        } else {
            0.0
        };
        Some(Twist::new(vx, vy, wz))
    } else {
        // Position fine, yaw not: rotate only.
        Some(Twist::new(0.0, 0.0, wz))
    }
}

/// The nearest detection (min z) in a frame, optionally of one id.
pub fn nearest_tag(frame: &[TagDetection], id: Option<u32>) -> Option<TagDetection> {
    frame
        .iter()
        .filter(|d| id.is_none_or(|w| w == d.id))
        .min_by(|a, b| a.z.total_cmp(&b.z))
        .copied()
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Aligning,
    Advancing(Advance),
    /// Blocked: moving off along the free side, then aligning again.
    Escaping,
}

/// The `tag_approach` primitive: the approach's state and its ports.
#[derive(Clone, Debug)]
pub struct TagApproach {
    pub params: TagApproachParams,
    phase: Phase,
    last_seq: Option<u64>,
    /// Last used detection and when it was captured.
    last: Option<(f64, TagDetection)>,
    stable: u32,
    started_at: f64,
    /// The escape run when blocked, and how many this approach ran.
    escape: Escape,
    escapes: u32,
    /// Why it failed, when it did.
    pub failure: Option<&'static str>,
    distance_out: OutPort<f64>,
    id_out: OutPort<i64>,
}

impl TagApproach {
    fn publish<R: Robot>(&self, ctx: &mut Ctx<'_, Env<R>>) {
        if let Some(z) = self.last_distance() {
            ctx.set(&self.distance_out, z);
        }
        if let Some(id) = self.last_id() {
            ctx.set(&self.id_out, i64::from(id));
        }
    }

    fn escape_params(&self) -> EscapeParams {
        let p = &self.params;
        EscapeParams {
            distance: p.escape_distance,
            length: p.length,
            width: p.width,
            obstacle_threshold: p.obstacle_threshold,
            costmap_timeout: p.costmap_timeout,
            ..EscapeParams::default()
        }
    }

    /// Whether the command runs into an obstacle on a fresh costmap.
    fn runs_into_obstacle<R: Robot>(&self, env: &Env<R>, cmd: Twist, now: f64) -> bool {
        let p = &self.params;
        p.obstacle_check
            && super::fresh_costmap(env, now, p.costmap_timeout)
                .is_some_and(|m| blocked(p, m, cmd.vx, cmd.vy))
    }

    /// Distance (z) of the last tracked tag, if one was seen in this run.
    pub fn last_distance(&self) -> Option<f64> {
        self.last.map(|(_, d)| d.z)
    }

    /// Id of the last tracked tag.
    pub fn last_id(&self) -> Option<u32> {
        self.last.map(|(_, d)| d.id)
    }

    fn fail(&mut self, r: &'static str) -> Status {
        self.failure = Some(r);
        Status::Failure
    }

    /// Reads the newest tag frame: the tracked tag (or the nearest, the
    /// wanted id, when none is tracked yet); whether it was a fresh sighting.
    fn track<R: Robot>(&mut self, env: &mut Env<R>) -> bool {
        let p = self.params;
        env.observe_tags();
        let mut fresh = false;
        if let Some(f) = env.robot.tags() {
            if self.last_seq != Some(f.seq) {
                self.last_seq = Some(f.seq);
                // Stay on the tag being tracked while it is in view: two tags
                // of one board at equal depth would otherwise swap as the
                // nearest with noise, and the lateral target would jump.
                // A frame without the tracked tag (dropout) is no sighting:
                // falling back to the other tag would swap targets on every
                // dropped frame; the timeout below covers a real loss.
                let pick = match self.last.map(|(_, d)| d.id) {
                    Some(id) => nearest_tag(&f.data, Some(id)),
                    None => nearest_tag(&f.data, p.target_id),
                };
                if let Some(d) = pick {
                    self.last = Some((f.stamp, d));
                    fresh = true;
                }
            }
        }
        fresh
    }
}

impl Primitive for TagApproach {
    leaf_spec! {
        TagApproachParams, "tag_approach", "Alg. 1: P-control on the nearest AprilTag's (x, z, yaw) to the target pose, then a forward advance; fails when the tag is lost";
        out_port("tag_distance", F64, Some("tag_distance"), "z of the last tracked tag, m");
        out_port("tag_id", I64, None, "id of the last tracked tag")
    }

    fn build(params: TagApproachParams, cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(TagApproach {
            params,
            phase: Phase::Aligning,
            last_seq: None,
            last: None,
            stable: 0,
            started_at: 0.0,
            escape: Escape::new(EscapeParams::default()),
            escapes: 0,
            failure: None,
            distance_out: cfg.output("tag_distance")?,
            id_out: cfg.output("tag_id")?,
        })
    }

    /// Starts over.
    fn reset(&mut self, now: f64) {
        self.phase = Phase::Aligning;
        self.last_seq = None;
        self.last = None;
        self.stable = 0;
        self.started_at = now;
        self.escapes = 0;
        self.failure = None;
    }

    fn tick<R: Robot>(&mut self, env: &mut Env<R>, base: &BaseClaim<'_>, now: f64) -> Status {
        let p = self.params;
        if let Phase::Advancing(mut a) = self.phase {
            let m = a.step(odom(env), now);
            self.phase = Phase::Advancing(a);
            return match drive(env, base, m) {
                Drive::Moving => Status::Running,
                Drive::Done => Status::Success,
                Drive::Failed(r) => self.fail(r),
            };
        }
        if self.phase == Phase::Escaping {
            // Keep the tag tracked while escaping (else it reads as lost).
            self.track(env);
            if now - self.started_at > p.max_duration {
                stop(env, base);
                return self.fail("approach did not converge");
            }
            match self.escape.tick(env, base, now) {
                Status::Running => return Status::Running,
                // Freed, or as free as it gets: re-plan from the tag.
                _ => {
                    stop(env, base);
                    self.phase = Phase::Aligning;
                    self.stable = 0;
                    return Status::Running;
                }
            }
        }
        let fresh = self.track(env);
        // Tag unseen for longer than the timeout (from the start when never seen).
        let seen_at = self.last.map_or(self.started_at, |(t, _)| t);
        if now - seen_at > p.timeout {
            stop(env, base);
            return self.fail("tag lost");
        }
        if now - self.started_at > p.max_duration {
            stop(env, base);
            return self.fail("approach did not converge");
        }
        let Some((_, d)) = self.last else {
            // Not seen yet: hold still while waiting (bounded by the timeout above).
            stop(env, base);
            return Status::Running;
        };
        match approach_command(&p, &d) {
            Some(cmd) if self.runs_into_obstacle(env, cmd, now) => {
                stop(env, base);
                self.stable = 0;
                if self.escapes >= p.max_escapes {
                    return self.fail("approach blocked by an obstacle");
                }
                self.escapes += 1;
                self.escape = Escape::away_from(self.escape_params(), cmd.vy.atan2(cmd.vx));
                self.escape.begin(now);
                self.phase = Phase::Escaping;
                Status::Running
            }
            Some(cmd) => {
                self.stable = 0;
                env.robot.command_velocity(base, cmd);
                Status::Running
            }
            None => {
                stop(env, base);
                if fresh {
                    self.stable += 1;
                }
                if self.stable < p.stable_frames.max(1) {
                    return Status::Running;
                }
                let v = p.advance_speed.abs().min(p.max_forward);
                if p.advance_distance > 0.0 && v > 0.0 {
                    let mut a = Advance::with_default_timeout(p.advance_distance, v, now);
                    match a.step(odom(env), now) {
                        Motion::Cmd(c) => {
                            env.robot.command_velocity(base, c);
                            self.phase = Phase::Advancing(a);
                            Status::Running
                        }
                        Motion::Done => Status::Success,
                        Motion::Failed(r) => self.fail(r),
                    }
                } else {
                    Status::Success
                }
            }
        }
    }

    fn failure(&self) -> Option<&'static str> {
        self.failure
    }

    fn after<R: Robot>(&mut self, ctx: &mut Ctx<'_, Env<R>>, _: Status) {
        self.publish(ctx);
    }

    fn halted<R: Robot>(&mut self, ctx: &mut Ctx<'_, Env<R>>) {
        self.publish(ctx);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(x: f64, z: f64, yaw: f64) -> TagDetection {
        TagDetection {
            id: 1,
            x,
            z,
            yaw,
            ..Default::default()
        }
    }

    #[test]
    fn gating_follows_the_three_branches() {
        let p = TagApproachParams::default();
        // Everything in tolerance.
        assert_eq!(approach_command(&p, &det(0.005, 0.33, 0.01)), None);
        // Only yaw out: rotate only.
        let c = approach_command(&p, &det(0.0, 0.32, 0.1)).unwrap();
        assert_eq!((c.vx, c.vy), (0.0, 0.0));
        assert!((c.wz - 0.5).abs() < 1e-12);
        // Tag to the right and far: move right (vy < 0) and forward.
        let c = approach_command(&p, &det(0.2, 1.0, 0.0)).unwrap();
        assert!(c.vy < 0.0 && c.vx > 0.0 && c.wz == 0.0);
        // Only z out: x stays zero inside its tolerance.
        let c = approach_command(&p, &det(0.005, 0.2, 0.0)).unwrap();
        assert_eq!(c.vy, 0.0);
        assert!(c.vx < 0.0);
    }

    #[test]
    fn commands_saturate() {
        let p = TagApproachParams::default();
        let c = approach_command(&p, &det(-5.0, 9.0, 3.0)).unwrap();
        assert_eq!(c.vx, p.max_forward);
        assert_eq!(c.vy, p.max_side);
        assert_eq!(c.wz, p.max_yaw);
    }

    #[test]
    fn tracks_the_nearest_tag_or_the_wanted_id() {
        let mut a = det(0.0, 0.9, 0.0);
        a.id = 7;
        let b = det(0.0, 0.4, 0.0);
        assert_eq!(nearest_tag(&[a, b], None).unwrap().id, 1);
        assert_eq!(nearest_tag(&[a, b], Some(7)).unwrap().id, 7);
        assert_eq!(nearest_tag(&[a, b], Some(9)), None);
    }
}
