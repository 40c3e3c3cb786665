//! `grasp` (original OG): collect every wanted item visible in this store.
//!
//! 1. **Select**: among fresh object detections (new frames, a 3-D point,
//!    seen in `min_hits` frames), the first item in order-file key order
//!    that is still wanted, nearest instance first. Nothing wanted in sight
//!    for `select_timeout`: back up `search_backup_distance` once and look
//!    again; still nothing → Success (the store is done).
//! 2. **Approach** the instance's 3-D point (EMA-smoothed): vx on depth
//!    toward `target_depth`, vy on lateral x toward `target_x`, each with a
//!    dead band (tolerance), a minimum and a maximum speed; `stable_cycles`
//!    fresh in-tolerance frames in a row → grasp. The instance unseen for
//!    `detection_timeout` → select again.
//! 3. **Grasp**: `robot.start_grasp(class, point)`, hold the base still,
//!    wait for the gripper (`grasp_timeout`).
//! 4. **Verify**: the object must be gone (no detection of its class within
//!    `removal_region` of the grasped point, and its track id absent) in
//!    `verify_absent_cycles` consecutive fresh frames within
//!    `verify_timeout`. Only then the order count drops (and the order file
//!    is rewritten). A failed or unverified grasp is retried, up to
//!    `max_attempts` per instance; an instance past its limit is skipped.
//!
//! Fixes of the original: no success without a grasp (bug 10), no
//! decrement when the detection stream merely goes silent (bug 11), a
//! bounded wait on the arm, and an overall `timeout`.

use super::{
    claim_base, class_item, halt_stop, item_class, odom, sat, stop, Advance, BaseClaim, Motion,
};
use crate::domain::{Item, Order};
use crate::env::Env;
use crate::history::EventKind;
use crate::registry::{bparam, fparam, iparam, out_port};
use crate::types::I64;
use canopy_port::{DetClass, Detection, GripperState, Robot, Twist};
use canopy_runtime::{BuildError, Ctx, Leaf, LeafCategory, LeafConfig, NodeSpec, OutPort, Status};

/// Parameters (defaults: the original OG's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GraspParams {
    pub target_depth: f64,
    pub target_x: f64,
    pub x_tolerance: f64,
    pub z_tolerance: f64,
    pub kp_x: f64,
    pub kp_z: f64,
    pub max_vx: f64,
    pub max_vy: f64,
    pub min_vx: f64,
    pub min_vy: f64,
    pub use_ema: bool,
    pub ema_alpha: f64,
    pub detection_timeout: f64,
    pub stable_cycles: u32,
    pub grasp_timeout: f64,
    pub verify_absent_cycles: u32,
    pub verify_timeout: f64,
    pub removal_region: f64,
    pub max_attempts: u32,
    pub min_hits: u32,
    pub select_timeout: f64,
    pub search_backup_distance: f64,
    pub search_backup_speed: f64,
    pub min_confidence: f32,
    pub timeout: f64,
}

impl Default for GraspParams {
    fn default() -> Self {
        GraspParams {
            target_depth: 0.24,
            target_x: 0.0,
            x_tolerance: 0.005,
            z_tolerance: 0.01,
            kp_x: 1.5,
            kp_z: 1.2,
            max_vx: 0.2,
            max_vy: 0.2,
            min_vx: 0.03,
            min_vy: 0.03,
            use_ema: true,
            ema_alpha: 0.3,
            detection_timeout: 0.5,
            stable_cycles: 5,
            grasp_timeout: 8.0,
            verify_absent_cycles: 8,
            verify_timeout: 2.0,
            removal_region: 0.06,
            max_attempts: 3,
            min_hits: 3,
            select_timeout: 1.0,
            search_backup_distance: 0.05,
            search_backup_speed: 0.1,
            min_confidence: 0.3,
            timeout: 120.0,
        }
    }
}

/// The original's dead-band P term: 0 inside `tol`, else `k·e` with its
/// magnitude raised to `min` and capped at `max`.
pub fn deadband(k: f64, e: f64, tol: f64, min: f64, max: f64) -> f64 {
    if e.abs() <= tol {
        return 0.0;
    }
    let v = (k * e.abs()).max(min).min(max);
    v * e.signum()
}

/// The approach command toward an object at optical point `p`
/// (x right, z forward); `None` when within both tolerances.
pub fn grasp_approach_command(params: &GraspParams, p: [f64; 3]) -> Option<Twist> {
    let ex = params.target_x - p[0];
    let ez = params.target_depth - p[2];
    let vx = deadband(
        params.kp_z,
        -ez,
        params.z_tolerance,
        params.min_vx,
        params.max_vx,
    );
    let vy = deadband(
        params.kp_x,
        ex,
        params.x_tolerance,
        params.min_vy,
        params.max_vy,
    );
    if vx == 0.0 && vy == 0.0 {
        None
    } else {
        Some(Twist::new(
            sat(vx, params.max_vx),
            sat(vy, params.max_vy),
            0.0,
        ))
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Target {
    class: DetClass,
    track: Option<u32>,
    point: [f64; 3],
    seen_at: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Select { since: f64, backed_up: bool },
    SearchBackup(Advance),
    Approach { stable: u32 },
    WaitGripper { since: f64 },
    Verify { since: f64, absent: u32 },
}

/// What the leaf remembers of one instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Instance {
    class: DetClass,
    track: Option<u32>,
    hits: u32,
    attempts: u32,
    last_seq: u64,
}

/// The grasping state machine.
#[derive(Clone, Debug)]
pub struct Grasp {
    pub params: GraspParams,
    phase: Phase,
    target: Option<Target>,
    instances: Vec<Instance>,
    last_seq: Option<u64>,
    started_at: f64,
    /// Items verified in this store visit.
    pub collected: Order,
    /// Instances given up after `max_attempts`.
    pub abandoned: u32,
    /// Why it failed, when it did.
    pub failure: Option<&'static str>,
}

impl Grasp {
    pub fn new(params: GraspParams) -> Self {
        Grasp {
            params,
            phase: Phase::Select {
                since: 0.0,
                backed_up: false,
            },
            target: None,
            instances: Vec::with_capacity(16),
            last_seq: None,
            started_at: 0.0,
            collected: Order::default(),
            abandoned: 0,
            failure: None,
        }
    }

    pub fn reset(&mut self, now: f64) {
        self.phase = Phase::Select {
            since: now,
            backed_up: false,
        };
        self.target = None;
        self.instances.clear();
        self.last_seq = None;
        self.started_at = now;
        self.collected = Order::default();
        self.abandoned = 0;
        self.failure = None;
    }

    fn fail(&mut self, r: &'static str) -> Status {
        self.failure = Some(r);
        Status::Failure
    }

    fn instance_mut(&mut self, class: DetClass, track: Option<u32>) -> &mut Instance {
        let i = match self
            .instances
            .iter()
            .position(|x| x.class == class && x.track == track)
        {
            Some(i) => i,
            None => {
                self.instances.push(Instance {
                    class,
                    track,
                    hits: 0,
                    attempts: 0,
                    last_seq: u64::MAX,
                });
                self.instances.len() - 1
            }
        };
        &mut self.instances[i]
    }

    fn usable(&self, d: &Detection) -> bool {
        d.confidence >= self.params.min_confidence
            && d.point.is_some_and(|p| p.iter().all(|v| v.is_finite()))
    }

    /// A failed or unverified attempt on the current target.
    fn attempt_failed<R: Robot>(&mut self, env: &mut Env<R>, now: f64) {
        env.counters.grasp_failures += 1;
        if let Some(t) = self.target.take() {
            if let Some(item) = class_item(t.class) {
                env.record_event(
                    now,
                    EventKind::Grasp {
                        item,
                        success: false,
                    },
                );
            }
            let max = self.params.max_attempts;
            let inst = self.instance_mut(t.class, t.track);
            inst.attempts += 1;
            if inst.attempts >= max {
                self.abandoned += 1;
            }
        }
        self.phase = Phase::Select {
            since: now,
            backed_up: false,
        };
    }

    /// One tick; commands the base (the caller has claimed it).
    pub fn tick<R: Robot>(&mut self, env: &mut Env<R>, base: &BaseClaim<'_>, now: f64) -> Status {
        let p = self.params;
        if now - self.started_at > p.timeout {
            stop(env, base);
            if matches!(self.phase, Phase::WaitGripper { .. }) {
                env.robot.reset_gripper();
            }
            return self.fail("grasping timed out");
        }
        // The newest frame, if new.
        let frame_new = match env.robot.object_detections() {
            Some(f) if self.last_seq != Some(f.seq) => {
                self.last_seq = Some(f.seq);
                true
            }
            _ => false,
        };
        match self.phase {
            Phase::Select { since, backed_up } => {
                stop(env, base);
                let remaining = env.order.remaining;
                if remaining.is_complete() {
                    return Status::Success;
                }
                if frame_new {
                    if let Some(t) = self.pick(env, remaining, now) {
                        self.target = Some(t);
                        self.phase = Phase::Approach { stable: 0 };
                        return Status::Running;
                    }
                }
                if now - since < p.select_timeout {
                    return Status::Running;
                }
                if !backed_up && p.search_backup_distance > 0.0 {
                    self.phase = Phase::SearchBackup(Advance::with_default_timeout(
                        -p.search_backup_distance,
                        p.search_backup_speed,
                        now,
                    ));
                    return Status::Running;
                }
                // Nothing more wanted here.
                if self.abandoned > 0 && self.collected.is_complete() {
                    return self.fail("every wanted item here failed to grasp");
                }
                Status::Success
            }
            Phase::SearchBackup(mut a) => match a.step(odom(env), now) {
                Motion::Cmd(c) => {
                    env.robot.command_velocity(base, c);
                    self.phase = Phase::SearchBackup(a);
                    Status::Running
                }
                Motion::Done => {
                    stop(env, base);
                    self.phase = Phase::Select {
                        since: now,
                        backed_up: true,
                    };
                    Status::Running
                }
                Motion::Failed(r) => {
                    stop(env, base);
                    self.fail(r)
                }
            },
            Phase::Approach { stable } => {
                let Some(mut t) = self.target else {
                    self.phase = Phase::Select {
                        since: now,
                        backed_up: false,
                    };
                    return Status::Running;
                };
                let mut fresh = false;
                if frame_new {
                    if let Some(d) = self.track(env, &t) {
                        if let Some(pt) = d.point {
                            t.point = if p.use_ema {
                                let a = p.ema_alpha.clamp(0.0, 1.0);
                                [
                                    a * pt[0] + (1.0 - a) * t.point[0],
                                    a * pt[1] + (1.0 - a) * t.point[1],
                                    a * pt[2] + (1.0 - a) * t.point[2],
                                ]
                            } else {
                                pt
                            };
                            t.seen_at = now;
                            fresh = true;
                        }
                    }
                }
                self.target = Some(t);
                if now - t.seen_at > p.detection_timeout {
                    stop(env, base);
                    self.target = None;
                    self.phase = Phase::Select {
                        since: now,
                        backed_up: false,
                    };
                    return Status::Running;
                }
                match grasp_approach_command(&p, t.point) {
                    Some(c) => {
                        env.robot.command_velocity(base, c);
                        self.phase = Phase::Approach { stable: 0 };
                        Status::Running
                    }
                    None => {
                        stop(env, base);
                        let stable = if fresh { stable + 1 } else { stable };
                        if stable < p.stable_cycles.max(1) {
                            self.phase = Phase::Approach { stable };
                            return Status::Running;
                        }
                        env.counters.grasp_attempts += 1;
                        match env.robot.start_grasp(t.class, t.point) {
                            Ok(()) => {
                                self.phase = Phase::WaitGripper { since: now };
                            }
                            Err(_) => self.attempt_failed(env, now),
                        }
                        Status::Running
                    }
                }
            }
            Phase::WaitGripper { since } => {
                // The base must stay still while the arm works.
                stop(env, base);
                match env.robot.gripper() {
                    GripperState::Succeeded => {
                        env.robot.reset_gripper();
                        self.phase = Phase::Verify {
                            since: now,
                            absent: 0,
                        };
                    }
                    GripperState::Failed => {
                        env.robot.reset_gripper();
                        self.attempt_failed(env, now);
                    }
                    GripperState::Busy | GripperState::Idle => {
                        if now - since > p.grasp_timeout {
                            env.robot.reset_gripper();
                            self.attempt_failed(env, now);
                        }
                    }
                }
                Status::Running
            }
            Phase::Verify { since, absent } => {
                stop(env, base);
                let Some(t) = self.target else {
                    self.phase = Phase::Select {
                        since: now,
                        backed_up: false,
                    };
                    return Status::Running;
                };
                let mut absent = absent;
                if frame_new {
                    let gone = env.robot.object_detections().is_some_and(|f| {
                        !f.data.iter().any(|d| {
                            d.class == t.class
                                && (t.track.is_some() && d.track_id == t.track
                                    || d.point.is_some_and(|q| {
                                        (q[0] - t.point[0]).hypot(q[2] - t.point[2])
                                            <= p.removal_region
                                    }))
                        })
                    });
                    absent = if gone { absent + 1 } else { 0 };
                }
                if absent >= p.verify_absent_cycles.max(1) {
                    if let Some(item) = class_item(t.class) {
                        let c = env.order.remaining.get_mut(item);
                        *c = c.saturating_sub(1);
                        *env.order.collected.get_mut(item) += 1;
                        *self.collected.get_mut(item) += 1;
                        env.counters.grasps_verified += 1;
                        env.record_event(
                            now,
                            EventKind::Grasp {
                                item,
                                success: true,
                            },
                        );
                        env.save_order();
                    }
                    self.target = None;
                    self.phase = Phase::Select {
                        since: now,
                        backed_up: false,
                    };
                    return Status::Running;
                }
                if now - since > p.verify_timeout {
                    // The gripper said yes but the object is still there.
                    self.attempt_failed(env, now);
                    return Status::Running;
                }
                self.phase = Phase::Verify { since, absent };
                Status::Running
            }
        }
    }

    /// Updates instance hit counts from the newest frame and picks a target.
    fn pick<R: Robot>(&mut self, env: &Env<R>, remaining: Order, now: f64) -> Option<Target> {
        let f = env.robot.object_detections()?;
        let seq = f.seq;
        let p = self.params;
        // Count hits (one per frame per instance). The first 32 usable
        // detections of a frame are considered: a fixed array keeps the tick
        // free of allocation, and a shelf in view never holds more.
        let mut dets: [Option<Detection>; 32] = [None; 32];
        for (slot, d) in dets
            .iter_mut()
            .zip(f.data.iter().filter(|d| self.usable(d)))
        {
            *slot = Some(*d);
        }
        for d in dets.iter().flatten() {
            if !d.class.is_item() {
                continue;
            }
            let inst = self.instance_mut(d.class, d.track_id);
            if inst.last_seq != seq {
                inst.hits = if inst.last_seq.wrapping_add(1) == seq || inst.hits == 0 {
                    inst.hits + 1
                } else {
                    1
                };
                inst.last_seq = seq;
            }
        }
        for item in Item::ALL {
            if remaining.get(item) == 0 {
                continue;
            }
            let class = item_class(item);
            let best = dets
                .iter()
                .flatten()
                .filter(|d| d.class == class)
                .filter(|d| {
                    self.instances
                        .iter()
                        .find(|x| x.class == class && x.track == d.track_id)
                        .is_some_and(|x| x.hits >= p.min_hits.max(1) && x.attempts < p.max_attempts)
                })
                .min_by(|a, b| {
                    let za = a.point.map_or(f64::INFINITY, |q| q[2]);
                    let zb = b.point.map_or(f64::INFINITY, |q| q[2]);
                    za.total_cmp(&zb)
                });
            if let Some(d) = best {
                let point = d.point?;
                return Some(Target {
                    class,
                    track: d.track_id,
                    point,
                    seen_at: now,
                });
            }
        }
        None
    }

    /// The detection of the tracked instance in the newest frame.
    fn track<R: Robot>(&self, env: &Env<R>, t: &Target) -> Option<Detection> {
        let f = env.robot.object_detections()?;
        if t.track.is_some() {
            if let Some(d) = f
                .data
                .iter()
                .find(|d| d.class == t.class && d.track_id == t.track && self.usable(d))
            {
                return Some(*d);
            }
            return None;
        }
        // No tracker: the same class nearest the last point.
        f.data
            .iter()
            .filter(|d| d.class == t.class && self.usable(d))
            .filter_map(|d| {
                d.point
                    .map(|q| ((q[0] - t.point[0]).hypot(q[2] - t.point[2]), d))
            })
            .filter(|(e, _)| *e <= 0.1)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, d)| *d)
    }
}

/// The `grasp` leaf.
pub struct GraspLeaf {
    core: Grasp,
    collected_out: OutPort<i64>,
}

impl GraspLeaf {
    pub fn from_config(cfg: &LeafConfig) -> Result<Self, BuildError> {
        let u = |name: &str| -> Result<u32, BuildError> {
            Ok(cfg.i64(name)?.clamp(0, i64::from(u32::MAX)) as u32)
        };
        Ok(GraspLeaf {
            core: Grasp::new(GraspParams {
                target_depth: cfg.f64("target_depth")?,
                target_x: cfg.f64("target_x")?,
                x_tolerance: cfg.f64("x_tolerance")?,
                z_tolerance: cfg.f64("z_tolerance")?,
                kp_x: cfg.f64("kp_x")?,
                kp_z: cfg.f64("kp_z")?,
                max_vx: cfg.f64("max_vx")?,
                max_vy: cfg.f64("max_vy")?,
                min_vx: cfg.f64("min_vx")?,
                min_vy: cfg.f64("min_vy")?,
                use_ema: cfg.bool("use_ema")?,
                ema_alpha: cfg.f64("ema_alpha")?,
                detection_timeout: cfg.f64("detection_timeout")?,
                stable_cycles: u("stable_cycles")?,
                grasp_timeout: cfg.f64("grasp_timeout")?,
                verify_absent_cycles: u("verify_absent_cycles")?,
                verify_timeout: cfg.f64("verify_timeout")?,
                removal_region: cfg.f64("removal_region")?,
                max_attempts: u("max_attempts")?,
                min_hits: u("min_hits")?,
                select_timeout: cfg.f64("select_timeout")?,
                search_backup_distance: cfg.f64("search_backup_distance")?,
                search_backup_speed: cfg.f64("search_backup_speed")?,
                min_confidence: cfg.f64("min_confidence")? as f32,
                timeout: cfg.f64("timeout")?,
            }),
            collected_out: cfg.output("collected")?,
        })
    }

    fn finish<R: Robot>(&mut self, ctx: &mut Ctx<'_, Env<R>>) {
        let c = self.core.collected;
        ctx.set(&self.collected_out, i64::from(c.total()));
        if !c.is_complete() {
            let now = ctx.now();
            ctx.env.record_event(now, EventKind::Collected { items: c });
        }
    }
}

impl<R: Robot> Leaf<Env<R>> for GraspLeaf {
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
        match s {
            Status::Running => {}
            Status::Success => {
                stop(ctx.env, &base);
                self.finish(ctx);
            }
            Status::Failure => {
                stop(ctx.env, &base);
                let path = ctx.node_path().to_string();
                ctx.env
                    .note_failure(&path, self.core.failure.unwrap_or("failed"));
                self.finish(ctx);
            }
        }
        s
    }

    fn on_halted(&mut self, ctx: &mut Ctx<'_, Env<R>>) {
        halt_stop(ctx);
        // Cancels an arm motion in progress.
        if ctx.env.robot.gripper() == GripperState::Busy {
            ctx.env.robot.reset_gripper();
        }
        self.finish(ctx);
    }
}

/// The registry entry.
pub fn spec() -> NodeSpec {
    NodeSpec {
        type_name: "grasp",
        category: LeafCategory::Action,
        doc: "Approach each wanted item by its 3-D point, grasp, verify it is gone, decrement the order; Success when nothing wanted is left in sight",
        params: vec![
            fparam("target_depth", 0.24, 0.05, 2.0, "wanted object depth (camera z), m"),
            fparam("target_x", 0.0, -0.5, 0.5, "wanted object lateral x, m"),
            fparam("x_tolerance", 0.005, 0.0, 0.2, "lateral tolerance, m"),
            fparam("z_tolerance", 0.01, 0.0, 0.2, "depth tolerance, m"),
            fparam("kp_x", 1.5, 0.0, 20.0, "gain on lateral error"),
            fparam("kp_z", 1.2, 0.0, 20.0, "gain on depth error"),
            fparam("max_vx", 0.2, 0.0, 1.0, "forward speed limit, m/s"),
            fparam("max_vy", 0.2, 0.0, 1.0, "lateral speed limit, m/s"),
            fparam("min_vx", 0.03, 0.0, 1.0, "smallest forward speed outside tolerance, m/s"),
            fparam("min_vy", 0.03, 0.0, 1.0, "smallest lateral speed outside tolerance, m/s"),
            bparam("use_ema", true, "smooth the object point with an EMA"),
            fparam("ema_alpha", 0.3, 0.0, 1.0, "EMA weight of the newest point"),
            fparam("detection_timeout", 0.5, 0.05, 10.0, "reselect when the target is unseen this long, s"),
            iparam("stable_cycles", 5, 1, 1000, "in-tolerance frames in a row before grasping"),
            fparam("grasp_timeout", 8.0, 0.1, 120.0, "longest wait for the gripper, s"),
            iparam("verify_absent_cycles", 8, 1, 1000, "frames in a row without the object to verify a grasp"),
            fparam("verify_timeout", 2.0, 0.1, 60.0, "fail the verification after this long, s"),
            fparam("removal_region", 0.06, 0.0, 1.0, "a detection this close to the grasped point means it is still there, m"),
            iparam("max_attempts", 3, 1, 100, "grasp attempts per instance before skipping it"),
            iparam("min_hits", 3, 1, 100, "frames an instance must be seen in before it is selected"),
            fparam("select_timeout", 1.0, 0.05, 60.0, "look this long for a wanted item before the search backup, s"),
            fparam("search_backup_distance", 0.05, 0.0, 2.0, "back up this far to look again, m (SIM launch)"),
            fparam("search_backup_speed", 0.1, 0.01, 1.0, "search backup speed, m/s"),
            fparam("min_confidence", 0.3, 0.0, 1.0, "ignore detections below this confidence"),
            fparam("timeout", 120.0, 1.0, 3600.0, "fail after this long in one store, s"),
        ],
        ports: vec![out_port("collected", I64, None, "items verified in this store visit")],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deadband_has_a_floor_and_a_cap() {
        assert_eq!(deadband(1.5, 0.004, 0.005, 0.03, 0.2), 0.0);
        assert_eq!(deadband(1.5, 0.01, 0.005, 0.03, 0.2), 0.03);
        assert_eq!(deadband(1.5, -1.0, 0.005, 0.03, 0.2), -0.2);
        assert!((deadband(1.5, 0.1, 0.005, 0.03, 0.2) - 0.15).abs() < 1e-12);
    }

    #[test]
    fn approach_drives_toward_the_object() {
        let p = GraspParams::default();
        // Far and to the right: forward and right (vy < 0).
        let c = grasp_approach_command(&p, [0.1, 0.0, 0.6]).unwrap();
        assert!(c.vx > 0.0 && c.vy < 0.0 && c.wz == 0.0);
        // Too close: back off.
        assert!(grasp_approach_command(&p, [0.0, 0.0, 0.1]).unwrap().vx < 0.0);
        assert_eq!(grasp_approach_command(&p, [0.002, 0.0, 0.245]), None);
    }
}
