//! `grasp` (original OG): collect every wanted item visible in this store.
//!
//! 1. **Select**: among fresh object detections (new frames, a 3-D point
//!    within `max_range` of the camera, seen in `min_hits` frames), the
//!    first item in order-file key order that is still wanted, nearest
//!    instance first. The leaf starts within reach of its own shelf, so a
//!    farther item stands on another store's shelf (across the corridor,
//!    or up it past a block's corner, where chasing it clipped the
//!    corner). The hits are counted over the last `hit_window` frames, not
//!    in a row: a detector that misses an item in some frames (the
//!    `detection_miss` fault, a real detector's flicker) still confirms it,
//!    where a run of `min_hits` frames in a row would rarely happen and the
//!    shelf would look empty. Nothing wanted in sight for `select_timeout`: **scan** the shelf sideways — the object camera
//!    sees about ±0.17 m of a 0.8 m shelf at the grasp standoff — by
//!    moving to the nearest unscanned of `scan_stations` lateral stations
//!    spread over ±`scan_half_width` of where the leaf started, looking
//!    again at each; every station scanned → back up
//!    `search_backup_distance` once and look again; still nothing →
//!    Success (the store is done). A station is scanned once nothing wanted
//!    was in sight there, so the shelf is covered once per visit.
//! 2. **Approach** the instance's 3-D point (EMA-smoothed): vx on depth
//!    toward `target_depth`, vy on lateral x toward `target_x`, each with a
//!    dead band (tolerance), a minimum and a maximum speed; `stable_cycles`
//!    fresh in-tolerance frames in a row → grasp. The instance unseen for
//!    `detection_timeout` → select again. The base commanded but not moving
//!    for `stall_timeout` (pinned against a wall on the way) → that
//!    instance counts an attempt and the leaf selects again, instead of
//!    pushing into the wall until the leaf's timeout.
//! 3. **Grasp**: `robot.start_grasp(class, point)`, hold the base still,
//!    wait for the gripper (`grasp_timeout`).
//! 4. **Verify**: the object must be gone (no detection of its class within
//!    `removal_region` of the grasped point, and its track id absent) in
//!    `verify_absent_cycles` consecutive fresh frames within
//!    `verify_timeout`. Only then the order count drops (and the order file
//!    is rewritten). A failed or unverified grasp is retried, up to
//!    `max_attempts` per instance; an instance past its limit is skipped.
//!
//! Fixes of the original: no success without a grasp (docs/original-stack.md O10), no
//! decrement when the detection stream merely goes silent (O11), a
//! bounded wait on the arm, and an overall `timeout`.

use super::{
    class_item, drive, in_heading_frame, item_class, odom, sat, stop, Advance, BaseClaim, Drive,
    Primitive,
};
use crate::domain::{Item, Order};
use crate::env::Env;
use crate::history::EventKind;
use crate::registry::out_port;
use crate::types::I64;
use canopy_port::{DetClass, Detection, GripperState, Robot, Twist};
use canopy_runtime::{leaf_params, leaf_spec, BuildError, Ctx, LeafConfig, OutPort, Status};

leaf_params! {
    /// Parameters of `grasp` (defaults: the original OG's).
    #[derive(Copy)]
    pub struct GraspParams {
        /// wanted object depth (camera z), m
        pub target_depth: f64 = 0.24, 0.05..=2.0;
        /// wanted object lateral x, m
        pub target_x: f64 = 0.0, -0.5..=0.5;
        /// lateral tolerance, m
        pub x_tolerance: f64 = 0.005, 0.0..=0.2;
        /// depth tolerance, m
        pub z_tolerance: f64 = 0.01, 0.0..=0.2;
        /// gain on lateral error
        pub kp_x: f64 = 1.5, 0.0..=20.0;
        /// gain on depth error
        pub kp_z: f64 = 1.2, 0.0..=20.0;
        /// forward speed limit, m/s
        pub max_vx: f64 = 0.2, 0.0..=1.0;
        /// lateral speed limit, m/s
        pub max_vy: f64 = 0.2, 0.0..=1.0;
        /// smallest forward speed outside tolerance, m/s
        pub min_vx: f64 = 0.03, 0.0..=1.0;
        /// smallest lateral speed outside tolerance, m/s
        pub min_vy: f64 = 0.03, 0.0..=1.0;
        /// smooth the object point with an EMA
        pub use_ema: bool = true;
        /// EMA weight of the newest point
        pub ema_alpha: f64 = 0.3, 0.0..=1.0;
        /// reselect when the target is unseen this long, s
        pub detection_timeout: f64 = 0.5, 0.05..=10.0;
        /// in-tolerance frames in a row before grasping
        pub stable_cycles: u32 = 5, 1..=1000;
        /// longest wait for the gripper, s
        pub grasp_timeout: f64 = 8.0, 0.1..=120.0;
        /// frames in a row without the object to verify a grasp
        pub verify_absent_cycles: u32 = 8, 1..=1000;
        /// fail the verification after this long, s
        pub verify_timeout: f64 = 2.0, 0.1..=60.0;
        /// a detection this close to the grasped point means it is still there, m
        pub removal_region: f64 = 0.06, 0.0..=1.0;
        /// grasp attempts per instance before skipping it
        pub max_attempts: u32 = 3, 1..=100;
        /// frames an instance must be seen in before it is selected
        pub min_hits: u32 = 3, 1..=64;
        /// min_hits are counted over this many latest frames (equal to min_hits: in a row)
        pub hit_window: u32 = 10, 1..=64;
        /// look this long for a wanted item before the search backup, s
        pub select_timeout: f64 = 1.0, 0.05..=60.0;
        /// back up this far to look again, m (SIM launch)
        pub search_backup_distance: f64 = 0.05, 0.0..=2.0;
        /// search backup speed, m/s
        pub search_backup_speed: f64 = 0.1, 0.01..=1.0;
        /// lateral stations of the shelf scan (1: no scan)
        pub scan_stations: u32 = 3, 1..=16;
        /// outermost scan stations' offset from the start, m
        pub scan_half_width: f64 = 0.25, 0.0..=2.0;
        /// lateral speed of the shelf scan, m/s
        pub scan_speed: f64 = 0.15, 0.01..=1.0;
        /// ignore detections below this confidence
        pub min_confidence: f64 = 0.3, 0.0..=1.0;
        /// ignore objects farther than this from the camera (another store's shelf), m
        pub max_range: f64 = 1.2, 0.1..=10.0;
        /// fail after this long in one store, s
        pub timeout: f64 = 120.0, 1.0..=3600.0;
        /// an approach that moved the base less than 1 cm in this long is blocked, s
        pub stall_timeout: f64 = 1.5, 0.1..=60.0;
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
    Select {
        since: f64,
        backed_up: bool,
    },
    SearchBackup(Advance),
    /// Moving sideways to scan station `station`.
    ScanMove {
        station: usize,
        deadline: f64,
    },
    Approach {
        stable: u32,
    },
    WaitGripper {
        since: f64,
    },
    Verify {
        since: f64,
        absent: u32,
    },
}

impl Phase {
    /// Choosing a target afresh from `now` (no search backup done yet).
    fn select(now: f64) -> Phase {
        Phase::Select {
            since: now,
            backed_up: false,
        }
    }
}

/// What the leaf remembers of one instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Instance {
    class: DetClass,
    track: Option<u32>,
    /// The frames it was seen in, newest in bit 0 (bit k: `k` frames
    /// before `last_seq`).
    seen: u64,
    attempts: u32,
    last_seq: u64,
}

/// The `grasp` primitive: the grasping state machine, its port and the
/// visit's history records.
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
    /// Where the leaf started (odometry), the frame of the shelf scan.
    origin: Option<canopy_port::Pose2D>,
    /// Scan stations where nothing wanted was in sight (at most 16).
    scanned: u16,
    /// While approaching: since when, and from where, the base has not
    /// moved (a wall it is pinned against stops it for good).
    stall: Option<(f64, canopy_port::Pose2D)>,
    collected_out: OutPort<i64>,
}

/// What every phase of a tick works with: the environment, the base, the
/// time, and whether the newest object frame is new.
struct Step<'a, 'b, R: Robot> {
    env: &'a mut Env<R>,
    base: &'a BaseClaim<'b>,
    frame_new: bool,
    now: f64,
}

/// The most scan stations a leaf keeps track of.
const MAX_STATIONS: u32 = 16;

impl Grasp {
    fn stations(&self) -> usize {
        self.params.scan_stations.clamp(1, MAX_STATIONS) as usize
    }

    /// Lateral offset of station `i` from the origin (left +), m.
    fn station_offset(&self, i: usize) -> f64 {
        let n = self.stations();
        if n <= 1 {
            return 0.0;
        }
        let w = self.params.scan_half_width.abs();
        -w + 2.0 * w * i as f64 / (n - 1) as f64
    }

    /// The robot's lateral offset from the origin along the origin's left.
    fn lateral<R: Robot>(&self, env: &Env<R>) -> Option<f64> {
        let (o, p) = (self.origin?, odom(env)?);
        Some(in_heading_frame(o.yaw, p.x - o.x, p.y - o.y).y)
    }

    /// Marks the station the robot stands at as scanned; returns the
    /// nearest station still to scan.
    fn next_station<R: Robot>(&mut self, env: &Env<R>) -> Option<usize> {
        let y = self.lateral(env)?;
        let n = self.stations();
        let here = (0..n).min_by(|&a, &b| {
            (self.station_offset(a) - y)
                .abs()
                .total_cmp(&(self.station_offset(b) - y).abs())
        })?;
        // Within half a station spacing (or there is one station).
        let spacing = if n > 1 {
            2.0 * self.params.scan_half_width.abs() / (n - 1) as f64
        } else {
            f64::INFINITY
        };
        if (self.station_offset(here) - y).abs() <= 0.5 * spacing + 1e-9 {
            self.scanned |= 1 << here;
        }
        (0..n)
            .filter(|i| self.scanned & (1 << i) == 0)
            .min_by(|&a, &b| {
                (self.station_offset(a) - y)
                    .abs()
                    .total_cmp(&(self.station_offset(b) - y).abs())
            })
    }

    fn fail(&mut self, r: &'static str) -> Status {
        self.failure = Some(r);
        Status::Failure
    }

    /// Whether the approach has commanded motion for `stall_timeout`
    /// without the base moving 1 cm (odometry); tracks the stall.
    fn stalled<R: Robot>(&mut self, env: &Env<R>, now: f64) -> bool {
        let Some(pose) = odom(env) else {
            return false;
        };
        match self.stall {
            Some((since, at)) if (pose.x - at.x).hypot(pose.y - at.y) < 0.01 => {
                now - since > self.params.stall_timeout
            }
            _ => {
                self.stall = Some((now, pose));
                false
            }
        }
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
                    seen: 0,
                    attempts: 0,
                    last_seq: u64::MAX,
                });
                self.instances.len() - 1
            }
        };
        &mut self.instances[i]
    }

    fn usable(&self, d: &Detection) -> bool {
        // Declared as f64 (the tree language has one number type),
        // compared as the detector's f32.
        d.confidence >= self.params.min_confidence as f32
            && d.point.is_some_and(|p| {
                p.iter().all(|v| v.is_finite())
                    && (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() <= self.params.max_range
            })
    }

    /// One more attempt on `t`'s instance; past `max_attempts` it is given up.
    fn count_attempt(&mut self, t: Target) {
        let max = self.params.max_attempts;
        let inst = self.instance_mut(t.class, t.track);
        inst.attempts += 1;
        if inst.attempts >= max {
            self.abandoned += 1;
        }
    }

    /// Back to choosing a target, from `now`.
    fn reselect(&mut self, now: f64) -> Status {
        self.phase = Phase::select(now);
        Status::Running
    }

    /// A failed or unverified attempt on the current target.
    fn attempt_failed<R: Robot>(&mut self, env: &mut Env<R>, now: f64) {
        env.record.counters.grasp_failures += 1;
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
            self.count_attempt(t);
        }
        self.phase = Phase::select(now);
    }

    /// Stopped, choosing the next wanted instance in sight; none for
    /// `select_timeout`: scan the shelf, back up once, or end the visit.
    fn select<R: Robot>(&mut self, s: Step<'_, '_, R>, since: f64, backed_up: bool) -> Status {
        let p = self.params;
        stop(s.env, s.base);
        let remaining = s.env.mission.order.remaining;
        if remaining.is_complete() {
            return Status::Success;
        }
        if s.frame_new {
            if let Some(t) = self.pick(s.env, remaining, s.now) {
                self.target = Some(t);
                self.stall = None;
                self.phase = Phase::Approach { stable: 0 };
                return Status::Running;
            }
        }
        if s.now - since < p.select_timeout {
            return Status::Running;
        }
        if !backed_up {
            if let Some(station) = self.next_station(s.env) {
                let far = (self.station_offset(station) - self.lateral(s.env).unwrap_or(0.0)).abs();
                let speed = p.scan_speed.max(0.01);
                self.phase = Phase::ScanMove {
                    station,
                    deadline: s.now + far / speed * 2.0 + 2.0,
                };
                return Status::Running;
            }
        }
        if !backed_up && p.search_backup_distance > 0.0 {
            self.phase = Phase::SearchBackup(Advance::with_default_timeout(
                -p.search_backup_distance,
                p.search_backup_speed,
                s.now,
            ));
            return Status::Running;
        }
        // Nothing more wanted here.
        if self.abandoned > 0 && self.collected.is_complete() {
            return self.fail("every wanted item here failed to grasp");
        }
        Status::Success
    }

    /// Backing up once to look again.
    fn search_backup<R: Robot>(&mut self, s: Step<'_, '_, R>, mut a: Advance) -> Status {
        let m = a.step(odom(s.env), s.now);
        self.phase = Phase::SearchBackup(a);
        match drive(s.env, s.base, m) {
            Drive::Moving => Status::Running,
            Drive::Done => {
                self.phase = Phase::Select {
                    since: s.now,
                    backed_up: true,
                };
                Status::Running
            }
            Drive::Failed(r) => self.fail(r),
        }
    }

    /// Moving sideways to a scan station.
    fn scan_move<R: Robot>(&mut self, s: Step<'_, '_, R>, station: usize, deadline: f64) -> Status {
        let p = self.params;
        let Some(y) = self.lateral(s.env) else {
            stop(s.env, s.base);
            return self.fail("no odometry for the shelf scan");
        };
        let err = self.station_offset(station) - y;
        // A blocked side (the simulator refuses a colliding step)
        // ends the move where it is: that station is as far as
        // the shelf can be seen from.
        if err.abs() <= 0.01 || s.now > deadline {
            stop(s.env, s.base);
            if s.now > deadline {
                self.scanned |= 1 << station;
            }
            return self.reselect(s.now);
        }
        let speed = p.scan_speed.max(0.01);
        let vy = (2.0 * err).clamp(-speed, speed);
        let vy = if vy.abs() < 0.03 {
            0.03 * err.signum()
        } else {
            vy
        };
        s.env
            .robot
            .command_velocity(s.base, Twist::new(0.0, vy, 0.0));
        Status::Running
    }

    /// Approaching the target's point; in tolerance long enough: grasp.
    fn approach<R: Robot>(&mut self, s: Step<'_, '_, R>, stable: u32) -> Status {
        let p = self.params;
        let Some(mut t) = self.target else {
            return self.reselect(s.now);
        };
        let mut fresh = false;
        if s.frame_new {
            if let Some(d) = self.track(s.env, &t) {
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
                    t.seen_at = s.now;
                    fresh = true;
                }
            }
        }
        self.target = Some(t);
        if s.now - t.seen_at > p.detection_timeout {
            stop(s.env, s.base);
            self.target = None;
            return self.reselect(s.now);
        }
        match grasp_approach_command(&p, t.point) {
            Some(c) => {
                if self.stalled(s.env, s.now) {
                    // Pinned against a wall on the way (the simulator, or a
                    // bumper, refuses the motion): this instance cannot be
                    // reached from here. Count it as an attempt, so that it
                    // is given up after max_attempts and the visit records
                    // stock left behind, and choose again.
                    stop(s.env, s.base);
                    self.stall = None;
                    self.target = None;
                    self.count_attempt(t);
                    return self.reselect(s.now);
                }
                s.env.robot.command_velocity(s.base, c);
                self.phase = Phase::Approach { stable: 0 };
                Status::Running
            }
            None => {
                stop(s.env, s.base);
                self.stall = None;
                let stable = if fresh { stable + 1 } else { stable };
                if stable < p.stable_cycles.max(1) {
                    self.phase = Phase::Approach { stable };
                    return Status::Running;
                }
                s.env.record.counters.grasp_attempts += 1;
                match s.env.robot.start_grasp(t.class, t.point) {
                    Ok(()) => {
                        self.phase = Phase::WaitGripper { since: s.now };
                    }
                    Err(_) => self.attempt_failed(s.env, s.now),
                }
                Status::Running
            }
        }
    }

    /// Holding still while the arm works.
    fn wait_gripper<R: Robot>(&mut self, s: Step<'_, '_, R>, since: f64) -> Status {
        let p = self.params;
        // The base must stay still while the arm works.
        stop(s.env, s.base);
        match s.env.robot.gripper() {
            GripperState::Succeeded => {
                s.env.robot.reset_gripper();
                self.phase = Phase::Verify {
                    since: s.now,
                    absent: 0,
                };
            }
            GripperState::Failed => {
                s.env.robot.reset_gripper();
                self.attempt_failed(s.env, s.now);
            }
            GripperState::Busy | GripperState::Idle => {
                if s.now - since > p.grasp_timeout {
                    s.env.robot.reset_gripper();
                    self.attempt_failed(s.env, s.now);
                }
            }
        }
        Status::Running
    }

    /// Checking the grasped object is gone before the order count drops.
    fn verify<R: Robot>(&mut self, s: Step<'_, '_, R>, since: f64, absent: u32) -> Status {
        let p = self.params;
        stop(s.env, s.base);
        let Some(t) = self.target else {
            return self.reselect(s.now);
        };
        let mut absent = absent;
        if s.frame_new {
            let gone = s.env.robot.object_detections().is_some_and(|f| {
                !f.data.iter().any(|d| {
                    d.class == t.class
                        && (t.track.is_some() && d.track_id == t.track
                            || d.point.is_some_and(|q| {
                                (q[0] - t.point[0]).hypot(q[2] - t.point[2]) <= p.removal_region
                            }))
                })
            });
            absent = if gone { absent + 1 } else { 0 };
        }
        if absent >= p.verify_absent_cycles.max(1) {
            if let Some(item) = class_item(t.class) {
                let c = s.env.mission.order.remaining.get_mut(item);
                *c = c.saturating_sub(1);
                *s.env.mission.order.collected.get_mut(item) += 1;
                *self.collected.get_mut(item) += 1;
                s.env.record.counters.grasps_verified += 1;
                s.env.record_event(
                    s.now,
                    EventKind::Grasp {
                        item,
                        success: true,
                    },
                );
                s.env.save_order();
            }
            self.target = None;
            return self.reselect(s.now);
        }
        if s.now - since > p.verify_timeout {
            // The gripper said yes but the object is still there.
            self.attempt_failed(s.env, s.now);
            return Status::Running;
        }
        self.phase = Phase::Verify { since, absent };
        Status::Running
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
                // Shift the history by the frames since its last sighting.
                let gap = seq.wrapping_sub(inst.last_seq);
                inst.seen = if inst.seen == 0 || gap >= 64 {
                    1
                } else {
                    (inst.seen << gap) | 1
                };
                inst.last_seq = seq;
            }
        }
        let window = p.hit_window.clamp(1, 64);
        let mask = if window >= 64 {
            u64::MAX
        } else {
            (1u64 << window) - 1
        };
        let need = p.min_hits.clamp(1, window);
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
                        .is_some_and(|x| {
                            (x.seen & mask).count_ones() >= need && x.attempts < p.max_attempts
                        })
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

impl Grasp {
    /// `shelf_done`: the leaf succeeded having looked over the whole shelf
    /// without giving up on a wanted item (else the policy may come back).
    fn finish<R: Robot>(&mut self, ctx: &mut Ctx<'_, Env<R>>, shelf_done: bool) {
        let c = self.collected;
        ctx.set(&self.collected_out, i64::from(c.total()));
        let now = ctx.now();
        if !c.is_complete() {
            ctx.env.record_event(now, EventKind::Collected { items: c });
        }
        let shelf_done = shelf_done && self.abandoned == 0;
        ctx.env
            .record_event(now, EventKind::VisitEnded { shelf_done });
    }
}

impl Primitive for Grasp {
    leaf_spec! {
        GraspParams, "grasp", "Approach each wanted item by its 3-D point, grasp, verify it is gone, decrement the order; Success when nothing wanted is left in sight";
        out_port("collected", I64, None, "items verified in this store visit")
    }

    fn build(params: GraspParams, cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(Grasp {
            params,
            phase: Phase::select(0.0),
            target: None,
            instances: Vec::with_capacity(16),
            last_seq: None,
            started_at: 0.0,
            collected: Order::default(),
            abandoned: 0,
            failure: None,
            origin: None,
            scanned: 0,
            stall: None,
            collected_out: cfg.output("collected")?,
        })
    }

    fn reset(&mut self, now: f64) {
        self.phase = Phase::select(now);
        self.target = None;
        self.instances.clear();
        self.last_seq = None;
        self.started_at = now;
        self.collected = Order::default();
        self.abandoned = 0;
        self.failure = None;
        self.origin = None;
        self.scanned = 0;
        self.stall = None;
    }

    fn tick<R: Robot>(&mut self, env: &mut Env<R>, base: &BaseClaim<'_>, now: f64) -> Status {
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
        if self.origin.is_none() {
            self.origin = odom(env);
        }
        let step = Step {
            env,
            base,
            frame_new,
            now,
        };
        match self.phase {
            Phase::Select { since, backed_up } => self.select(step, since, backed_up),
            Phase::ScanMove { station, deadline } => self.scan_move(step, station, deadline),
            Phase::SearchBackup(a) => self.search_backup(step, a),
            Phase::Approach { stable } => self.approach(step, stable),
            Phase::WaitGripper { since } => self.wait_gripper(step, since),
            Phase::Verify { since, absent } => self.verify(step, since, absent),
        }
    }

    fn failure(&self) -> Option<&'static str> {
        self.failure
    }

    fn after<R: Robot>(&mut self, ctx: &mut Ctx<'_, Env<R>>, status: Status) {
        if status != Status::Running {
            self.finish(ctx, status == Status::Success);
        }
    }

    fn halted<R: Robot>(&mut self, ctx: &mut Ctx<'_, Env<R>>) {
        // Cancels an arm motion in progress.
        if ctx.env.robot.gripper() == GripperState::Busy {
            ctx.env.robot.reset_gripper();
        }
        self.finish(ctx, false);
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
