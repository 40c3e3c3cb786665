//! `enter_store` (original ES): find the target store's icon with the sign
//! camera, turn to face it, strafe until it is centred in the image.
//!
//! 1. Look straight ahead; if the icon is not seen, look left by
//!    `scan_angle_deg`, then right by the same, then turn back. After a
//!    first full miss drive on along the corridor (straight, kept in the
//!    middle between the walls on the costmap), watching: at least
//!    `forward_distance`, and on while the corridor goes on (no board
//!    within `board_stop` ahead, no wall within `front_standoff`), at most
//!    `search_distance`. The icon beside the corridor ahead (at least
//!    `watch_min_bearing_deg` off the heading) stops the advance early.
//!    Then scan once more; a second miss is a Failure. A store farther
//!    along a long corridor than the sign camera reaches from the junction
//!    is found this way; the original's fixed 1.5 m advance never reached
//!    it.
//! 2. The side is where the icon lies relative to the corridor's heading
//!    (the odometry's when the leaf started, or when the drive-on stopped)
//!    (left/right); it goes to the `side` port.
//! 3. Turn to face that side: `full_angle_deg` from that heading,
//!    closed-loop on odometry.
//! 4. Strafe (mecanum vy) until the icon's image x is within
//!    `center_tolerance` px of the image centre; while the icon is out of
//!    view, strafe toward the side where it must be. `sideways_timeout`
//!    and `max_strafe_distance` (since the icon was last seen) bound it, and a wall closer than
//!    `side_clearance` beside the base ends it (Failure) rather than a
//!    collision. A sighting that would reverse the strafe far from the image
//!    centre is another store of the same type farther away and is ignored.
//! 5. Close in: a store front farther than `front_standoff` ahead on the
//!    costmap (a corridor wider than the original's 1.5 m leaves the shelf
//!    out of the object camera's reach from the corridor's middle) is
//!    approached to that distance, at most `max_approach`. In a 1.5 m
//!    corridor the front is already that close and the robot stays put.
//!
//! A *miss* (the icon on neither scan: `store icon not found`) sets the
//! `missed` port. The robot then faces along the corridor again, and a
//! board's sign names the store an exit leads to, so the store lies
//! further on: the shipped tree drives on (`store_missed`) instead of
//! recovering.
//!
//! Signboards carry the same icon classes as store fronts: icons smaller
//! than `min_box_px` or with an arrow right above them are ignored.
//!
//! Fixes of the original (docs/original-stack.md O15): a look counts only frames captured after
//! the robot stopped in that pose, and only new frames (by `seq`), never
//! detections up to 2.5 s old taken during a rotation; the label comes from
//! a typed port, not unguarded JSON.

use super::{
    drive, fresh_costmap, motion_timeout, odom, stop, store_class, wrap_angle, Advance, BaseClaim,
    Drive, Primitive, Turn,
};
use crate::domain::{Direction, NextAction, StoreType, Target};
use crate::env::Env;
use crate::history::EventKind;
use crate::registry::{in_port, out_port};
use crate::types::{BOOL, DIRECTION, NEXT_ACTION};
use canopy_port::{CameraInfo, DetClass, Detection, Pose2D, Robot, Twist};
use canopy_runtime::{
    leaf_params, leaf_spec, BuildError, Ctx, InPort, LeafConfig, OutPort, Status,
};

leaf_params! {
    /// Parameters of `enter_store` (defaults: the original's SIM launch;
    /// code values where the launch sets none).
    #[derive(Copy)]
    pub struct EnterStoreParams {
        /// centred when the icon is this close to the image centre, px
        pub center_tolerance: f64 = 20.0, 1.0..=500.0;
        /// turn rate, rad/s
        pub rotation_speed: f64 = 0.5, 0.01..=3.0;
        /// speed of the advance after a missed scan, m/s
        pub forward_speed: f64 = 0.5, 0.01..=1.0;
        /// strafe speed, m/s
        pub side_speed: f64 = 0.3, 0.01..=1.0;
        /// look left and right by this much, degrees
        pub scan_angle_deg: f64 = 45.0, 0.0..=90.0;
        /// turn to face the store, from the start heading, degrees
        pub full_angle_deg: f64 = 90.0, 0.0..=180.0;
        /// advance at least this far after the first missed scan, m
        pub forward_distance: f64 = 1.5, 0.0..=5.0;
        /// advance at most this far after the first missed scan, m
        pub search_distance: f64 = 12.0, 0.0..=100.0;
        /// the advance goes past `forward_distance` only while no board (AprilTag) is this near, m
        pub board_stop: f64 = 2.0, 0.0..=20.0;
        /// while advancing, an icon at least this far off the heading is beside the corridor (one dead ahead lies beyond it), degrees
        pub watch_min_bearing_deg: f64 = 10.0, 0.0..=90.0;
        /// how long each look waits for a fresh sighting, s
        pub det_timeout: f64 = 0.5, 0.05..=10.0;
        /// fail when not centred after strafing this long, s
        pub sideways_timeout: f64 = 15.0, 0.5..=120.0;
        /// ignore icon detections below this confidence
        pub min_confidence: f64 = 0.3, 0.0..=1.0;
        /// ignore icon boxes shorter than this (signboard icons), px
        pub min_box_px: f64 = 30.0, 0.0..=2000.0;
        /// fail after strafing this far without a sighting of the icon, m
        pub max_strafe_distance: f64 = 2.0, 0.1..=20.0;
        /// fail rather than strafe closer than this to a wall beside the base, m
        pub side_clearance: f64 = 0.3, 0.0..=2.0;
        /// once centred, close in until the store front ahead is this near (costmap, base centre), m
        pub front_standoff: f64 = 0.8, 0.1..=5.0;
        /// the longest such approach, m
        pub max_approach: f64 = 1.5, 0.0..=10.0;
        /// speed of that approach, m/s
        pub approach_speed: f64 = 0.2, 0.01..=1.0;
        /// fail the drive-on or the close-in when the costmap is older than this, s
        pub costmap_timeout: f64 = 1.0, 0.05..=60.0;
    }
}

/// Bearing of image column `u` from the optical axis, radians, left +.
pub fn pixel_bearing(cam: &CameraInfo, u: f64) -> f64 {
    let half_w = cam.width as f64 * 0.5;
    let f = half_w / (cam.hfov * 0.5).tan().max(1e-9);
    ((half_w - u) / f).atan()
}

/// The best store-front detection of `class` in a frame: the largest box
/// at least `min_box_px` tall that is not a signboard icon. Signboards
/// carry the same icon classes, each icon right below its arrow, so an
/// icon with an arrow box just above it is a signboard's, not a store's.
pub fn best_detection(
    dets: &[Detection],
    class: DetClass,
    min_conf: f32,
    min_box_px: f64,
) -> Option<Detection> {
    let under_arrow = |d: &Detection| {
        let (u, v) = d.bbox.center();
        let h = d.bbox.y2 - d.bbox.y1;
        let w = d.bbox.x2 - d.bbox.x1;
        dets.iter().any(|a| {
            let (ua, va) = a.bbox.center();
            a.class.is_direction() && (ua - u).abs() <= w.max(1.0) && va < v && v - va <= 3.0 * h
        })
    };
    dets.iter()
        .filter(|d| d.class == class && d.confidence >= min_conf)
        .filter(|d| d.bbox.y2 - d.bbox.y1 >= min_box_px)
        .filter(|d| !under_arrow(d))
        .max_by(|a, b| {
            let area = |d: &Detection| (d.bbox.x2 - d.bbox.x1) * (d.bbox.y2 - d.bbox.y1);
            area(a).total_cmp(&area(b))
        })
        .copied()
}

/// Distance to the nearest obstacle beside the base on the costmap (left
/// when `left`), over the band |x| ≤ `half_length`; `None` when clear.
pub fn side_clearance(
    map: &canopy_port::Costmap,
    left: bool,
    half_length: f64,
    threshold: i64,
) -> Option<f64> {
    if map.resolution <= 0.0 {
        return None;
    }
    let res = map.resolution;
    let (cx, cy) = map.cell_of(0.0, 0.0);
    let half = (half_length / res).round() as i64;
    let step: i64 = if left { 1 } else { -1 };
    for k in 1..(map.height as i64) {
        let row = cy + step * k;
        if map.get(cx, row).is_none() {
            break;
        }
        if ((cx - half)..=(cx + half))
            .any(|col| map.get(col, row).is_some_and(|v| i64::from(v) >= threshold))
        {
            return Some(k as f64 * res);
        }
    }
    None
}

/// Lateral command that centres an icon at column `u` (image width `w`):
/// move right (vy < 0) when the icon is right of centre; slows within four
/// tolerances of the centre. `None` when centred.
pub fn centering_command(u: f64, w: f64, tol: f64, speed: f64) -> Option<f64> {
    let err = u - w * 0.5;
    if err.abs() <= tol {
        return None;
    }
    let k = (err.abs() / (4.0 * tol.max(1.0))).clamp(0.15, 1.0);
    Some(-err.signum() * speed * k)
}

/// The failure of a scan that saw the icon on neither look: the store is
/// not on this corridor (the leaf ends facing along it).
pub const NOT_FOUND: &str = "store icon not found";

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    /// Stopped, looking at frames captured after `since`.
    Look { since: f64 },
    /// Turning between looks (scan), then look again.
    ScanTurn(Turn),
    /// Driving on along the corridor after a first full miss from `from`
    /// (odometry, taken at its first tick), watching frames captured after
    /// `since`, until `deadline`.
    Forward {
        from: Option<Pose2D>,
        since: f64,
        deadline: f64,
    },
    /// Turning to face the store.
    Face(Turn),
    /// Strafing to centre the icon.
    Strafe { since: f64 },
    /// Centred: closing in on the store front.
    Close(Advance),
}

/// The store-entry state.
#[derive(Clone, Debug)]
pub struct EnterStore {
    pub params: EnterStoreParams,
    /// The icon looked for.
    pub target: DetClass,
    phase: Phase,
    /// 0 look ahead, 1 look left, 2 look right, 3 turning back.
    stage: u8,
    misses: u8,
    /// Heading when the leaf started (the corridor heading).
    start_yaw: Option<f64>,
    last_seq: Option<u64>,
    side: Option<Direction>,
    /// Predicted side of the icon once facing the wall (+1 left, −1 right),
    /// for strafing while it is out of view.
    blind_dir: f64,
    /// While strafing: when the icon was last seen, and the command then.
    last_seen: Option<(f64, f64)>,
    /// Where the strafe started, or the icon was last seen in it.
    strafe_origin: Option<canopy_port::Pose2D>,
    /// Why it failed, when it did.
    pub failure: Option<&'static str>,
}

impl EnterStore {
    pub fn new(params: EnterStoreParams, target: DetClass) -> Self {
        EnterStore {
            params,
            target,
            phase: Phase::Look { since: 0.0 },
            stage: 0,
            misses: 0,
            start_yaw: None,
            last_seq: None,
            side: None,
            blind_dir: -1.0,
            last_seen: None,
            strafe_origin: None,
            failure: None,
        }
    }

    /// Starts over, looking for `target`.
    pub fn reset(&mut self, target: DetClass, now: f64) {
        *self = EnterStore::new(self.params, target);
        self.phase = Phase::Look { since: now };
    }

    /// The side the store was found on, once known.
    pub fn side(&self) -> Option<Direction> {
        self.side
    }

    fn fail(&mut self, r: &'static str) -> Status {
        self.failure = Some(r);
        Status::Failure
    }

    /// A new frame captured after `since` showing the target, if any.
    fn fresh_sighting<R: Robot>(&mut self, env: &Env<R>, since: f64) -> Option<Detection> {
        let f = env.robot.sign_detections()?;
        if self.last_seq == Some(f.seq) || f.stamp <= since {
            return None;
        }
        self.last_seq = Some(f.seq);
        best_detection(
            &f.data,
            self.target,
            // Declared as f64 (the tree language has one number type),
            // compared as the detector's f32.
            self.params.min_confidence as f32,
            self.params.min_box_px,
        )
    }

    fn scan_turn(&mut self, angle_deg: f64, now: f64) {
        self.phase = Phase::ScanTurn(Turn::with_default_timeout(
            angle_deg.to_radians(),
            self.params.rotation_speed,
            now,
        ));
    }

    /// One tick; commands the base (the caller has claimed it).
    pub fn tick<R: Robot>(&mut self, env: &mut Env<R>, base: &BaseClaim<'_>, now: f64) -> Status {
        let Some(pose) = odom(env) else {
            stop(env, base);
            return self.fail("no odometry");
        };
        let start_yaw = *self.start_yaw.get_or_insert(pose.yaw);
        match self.phase {
            Phase::Look { since } => self.look(env, base, since, pose, start_yaw, now),
            Phase::ScanTurn(mut t) => {
                let m = t.step(Some(pose.yaw), now);
                self.phase = Phase::ScanTurn(t);
                match drive(env, base, m) {
                    Drive::Moving => Status::Running,
                    Drive::Done => self.scan_turned(now),
                    Drive::Failed(r) => self.fail(r),
                }
            }
            Phase::Forward {
                from,
                since,
                deadline,
            } => {
                let from = from.unwrap_or(pose);
                self.phase = Phase::Forward {
                    from: Some(from),
                    since,
                    deadline,
                };
                self.advance(env, base, from, (since, deadline), pose, now)
            }
            Phase::Face(mut t) => {
                let m = t.step(Some(pose.yaw), now);
                self.phase = Phase::Face(t);
                match drive(env, base, m) {
                    Drive::Moving => Status::Running,
                    Drive::Done => {
                        self.phase = Phase::Strafe { since: now };
                        self.strafe_origin = Some(pose);
                        Status::Running
                    }
                    Drive::Failed(r) => self.fail(r),
                }
            }
            Phase::Strafe { since } => self.strafe(env, base, since, pose, now),
            Phase::Close(mut a) => {
                let m = a.step(Some(pose), now);
                self.phase = Phase::Close(a);
                match drive(env, base, m) {
                    Drive::Moving => Status::Running,
                    Drive::Done => {
                        stop(env, base);
                        Status::Success
                    }
                    Drive::Failed(r) => self.fail(r),
                }
            }
        }
    }

    /// Stopped, looking: a sighting gives the side and starts the turn to
    /// face it; a look without one moves the scan on.
    fn look<R: Robot>(
        &mut self,
        env: &mut Env<R>,
        base: &BaseClaim<'_>,
        since: f64,
        pose: Pose2D,
        start_yaw: f64,
        now: f64,
    ) -> Status {
        let p = self.params;
        let cam = env.robot.sign_camera();
        stop(env, base);
        if let Some(d) = self.fresh_sighting(env, since) {
            let (u, _) = d.bbox.center();
            let bearing = wrap_angle(pose.yaw - start_yaw) + pixel_bearing(&cam, u);
            let side = if bearing >= 0.0 {
                Direction::Left
            } else {
                Direction::Right
            };
            self.side = Some(side);
            let sgn = if side == Direction::Left { 1.0 } else { -1.0 };
            let goal = start_yaw + sgn * p.full_angle_deg.to_radians();
            self.blind_dir = (bearing - sgn * p.full_angle_deg.to_radians()).signum();
            self.phase = Phase::Face(Turn::with_default_timeout(
                wrap_angle(goal - pose.yaw),
                p.rotation_speed,
                now,
            ));
            return Status::Running;
        }
        if now - since < p.det_timeout {
            return Status::Running;
        }
        // Nothing in this look: next step of the scan.
        match self.stage {
            0 => {
                self.stage = 1;
                self.scan_turn(p.scan_angle_deg, now);
            }
            1 => {
                self.stage = 2;
                self.scan_turn(-2.0 * p.scan_angle_deg, now);
            }
            _ => {
                self.stage = 3;
                self.scan_turn(p.scan_angle_deg, now);
            }
        }
        Status::Running
    }

    /// A scan turn ended: look again, or after a full miss advance once
    /// (a second full miss fails).
    fn scan_turned(&mut self, now: f64) -> Status {
        if self.stage < 3 {
            self.phase = Phase::Look { since: now };
            return Status::Running;
        }
        // Back at the start heading after a full miss.
        self.misses += 1;
        if self.misses >= 2 {
            return self.fail(NOT_FOUND);
        }
        self.stage = 0;
        let p = self.params;
        let reach = p.search_distance.max(p.forward_distance);
        self.phase = Phase::Forward {
            from: None,
            since: now,
            deadline: now + motion_timeout(reach, p.forward_speed),
        };
        Status::Running
    }

    /// Driving on after a first miss: stop for the icon beside the
    /// corridor ahead, or where the corridor ends, and scan again there.
    ///
    /// Straight on with no turn command, centred between the side walls
    /// on the costmap (the base strafes), never holding an odometry
    /// heading: odometry whose heading drifts with distance (the
    /// `odom_drift` fault) would steer a long drive into a wall.
    fn advance<R: Robot>(
        &mut self,
        env: &mut Env<R>,
        base: &BaseClaim<'_>,
        from: Pose2D,
        (since, deadline): (f64, f64),
        pose: Pose2D,
        now: f64,
    ) -> Status {
        let p = self.params;
        let cam = env.robot.sign_camera();
        // No turn since it started: the bearing in the image is the
        // bearing from the corridor's heading.
        let beside = self.fresh_sighting(env, since).is_some_and(|d| {
            pixel_bearing(&cam, d.bbox.center().0).abs() >= p.watch_min_bearing_deg.to_radians()
        });
        let driven = (pose.x - from.x).hypot(pose.y - from.y);
        // The drive-on steers by the costmap alone: without a fresh one it
        // would drive blind.
        let Some(map) = fresh_costmap(env, now, p.costmap_timeout) else {
            stop(env, base);
            return self.fail(COSTMAP_STALE);
        };
        let corridor_ends = driven >= p.forward_distance && {
            let board_near = env
                .robot
                .tags()
                .is_some_and(|f| f.data.iter().any(|t| t.z <= p.board_stop));
            let wall_near = crate::primitives::wall_avoid::dist_ahead(
                map,
                p.front_standoff,
                FRONT_BAND_M,
                FRONT_THRESHOLD,
            )
            .is_some();
            board_near || wall_near
        };
        if beside || corridor_ends || driven >= p.search_distance {
            stop(env, base);
            // The scan that follows turns from here: the heading now is
            // the corridor's (the odometry's may have drifted from the
            // one the leaf started with).
            self.start_yaw = Some(pose.yaw);
            self.phase = Phase::Look { since: now };
            return Status::Running;
        }
        if now > deadline {
            stop(env, base);
            return self.fail("advance timed out");
        }
        let vy = centring_command(map);
        env.robot
            .command_velocity(base, Twist::new(p.forward_speed, vy, 0.0));
        Status::Running
    }

    /// Facing the store: strafe until the icon is centred.
    fn strafe<R: Robot>(
        &mut self,
        env: &mut Env<R>,
        base: &BaseClaim<'_>,
        since: f64,
        pose: Pose2D,
        now: f64,
    ) -> Status {
        let p = self.params;
        let cam = env.robot.sign_camera();
        if now - since > p.sideways_timeout {
            stop(env, base);
            return self.fail("could not centre on the store icon");
        }
        let origin = *self.strafe_origin.get_or_insert(pose);
        if (pose.x - origin.x).hypot(pose.y - origin.y) > p.max_strafe_distance {
            stop(env, base);
            return self.fail("strafed max_strafe_distance without centring the icon");
        }
        if let Some(d) = self.fresh_sighting(env, since) {
            let (u, _) = d.bbox.center();
            let err = u - cam.width as f64 * 0.5;
            // A sighting that would reverse the strafe far from the
            // centre is another store of the same type down the
            // corridor, not an overshoot of this one: ignore it.
            let reverses = -err.signum() != self.blind_dir && err.abs() > 4.0 * p.center_tolerance;
            if !reverses {
                return match centering_command(
                    u,
                    cam.width as f64,
                    p.center_tolerance,
                    p.side_speed,
                ) {
                    Some(vy) => {
                        self.blind_dir = vy.signum();
                        self.last_seen = Some((now, vy));
                        // The distance bound is on strafing blind: a
                        // store in view is followed however far it is
                        // (odometry that over-reads distance would
                        // otherwise end the strafe short of it).
                        self.strafe_origin = Some(pose);
                        env.robot.command_velocity(base, Twist::new(0.0, vy, 0.0));
                        Status::Running
                    }
                    None => self.centred(env, base, now),
                };
            }
        }
        // No sighting this tick: keep the last command while the
        // sighting is recent; otherwise strafe toward where the icon
        // should be (its predicted bearing once facing the wall).
        let vy = match self.last_seen {
            Some((t, vy)) if now - t <= p.det_timeout => vy,
            _ => self.blind_dir * p.side_speed,
        };
        // Never strafe into a wall: the costmap beside the base.
        let blocked = env.robot.costmap().is_some_and(|m| {
            side_clearance(&m.data, vy > 0.0, 0.2, 50).is_some_and(|d| d <= p.side_clearance)
        });
        if blocked {
            stop(env, base);
            return self.fail("blocked sideways before the icon was centred");
        }
        env.robot.command_velocity(base, Twist::new(0.0, vy, 0.0));
        Status::Running
    }

    /// Centred on the icon: done when the store front is within
    /// `front_standoff` (or not on the costmap at all), else close in.
    fn centred<R: Robot>(&mut self, env: &mut Env<R>, base: &BaseClaim<'_>, now: f64) -> Status {
        stop(env, base);
        let p = self.params;
        // Never close in on a store front the costmap no longer shows.
        let Some(map) = fresh_costmap(env, now, p.costmap_timeout) else {
            return self.fail(COSTMAP_STALE);
        };
        let ahead = crate::primitives::wall_avoid::dist_ahead(
            map,
            p.front_standoff + p.max_approach,
            FRONT_BAND_M,
            FRONT_THRESHOLD,
        );
        match ahead {
            Some(d) if d > p.front_standoff => {
                let goal = (d - p.front_standoff).min(p.max_approach);
                self.phase =
                    Phase::Close(Advance::with_default_timeout(goal, p.approach_speed, now));
                Status::Running
            }
            _ => Status::Success,
        }
    }
}

/// Lateral command toward the middle between the walls beside the base,
/// m/s (left +); 0 with a wall on one side only (a junction, a store's
/// recess), where the middle is unknown.
fn centring_command(map: &canopy_port::Costmap) -> f64 {
    let left = side_clearance(map, true, 0.2, FRONT_THRESHOLD);
    let right = side_clearance(map, false, 0.2, FRONT_THRESHOLD);
    match (left, right) {
        (Some(l), Some(r)) => (CENTRING_GAIN * (l - r) * 0.5).clamp(-CENTRING_MAX, CENTRING_MAX),
        _ => 0.0,
    }
}

/// Why a drive on the costmap stopped: its latest frame is too old.
const COSTMAP_STALE: &str = "costmap stale";

/// Gain of [`centring_command`], 1/s, and its largest command, m/s.
const CENTRING_GAIN: f64 = 1.0;
const CENTRING_MAX: f64 = 0.15;

/// Width of the costmap band ahead in which the store front is measured, m.
const FRONT_BAND_M: f64 = 0.3;
/// Costmap cost from which a cell is the store front.
const FRONT_THRESHOLD: i64 = 50;

/// The `enter_store` primitive: the entry state, its ports and its
/// history record.
pub struct EnterStoreLeaf {
    core: EnterStore,
    store_param: Option<StoreType>,
    action: InPort<NextAction>,
    side_out: OutPort<Direction>,
    missed_out: OutPort<bool>,
    /// The store and direction of this entry (for the history).
    entry: Option<(StoreType, Option<Direction>)>,
}

impl EnterStoreLeaf {
    fn record<R: Robot>(&mut self, ctx: &mut Ctx<'_, Env<R>>, success: bool, missed: bool) {
        let Some((store, dir)) = self.entry.take() else {
            return;
        };
        if success {
            ctx.env.record.counters.stores_entered += 1;
        }
        let junction = ctx.env.mission.current_junction.clone().unwrap_or_default();
        let now = ctx.now();
        ctx.env.record_event(
            now,
            EventKind::StoreEntry {
                junction,
                direction: dir.unwrap_or(Direction::Straight),
                store,
                success,
                missed,
            },
        );
    }
}

/// The `store` parameter: empty, or a store type's label.
fn store_param(cfg: &LeafConfig, store: &str) -> Result<Option<StoreType>, BuildError> {
    if store.is_empty() {
        return Ok(None);
    }
    StoreType::from_label(store)
        .map(Some)
        .ok_or_else(|| BuildError::Param {
            path: cfg.path.clone(),
            param: "store".into(),
            message: format!("`{store}` is not a store type"),
        })
}

leaf_params! {
    /// Parameters of the `enter_store` leaf: the store, then the motion's.
    pub struct EnterStoreLeafParams {
        /// store type to enter (empty: the next action's store)
        pub store: String = "";
    }
}

impl Primitive for EnterStoreLeaf {
    leaf_spec! {
        (EnterStoreLeafParams, EnterStoreParams), "enter_store", "Scan for the target store's icon (driving on along the corridor after a first miss), turn to face it, strafe until centred, close in to the store front; reports the side it was found on";
        build |(leaf, motion), cfg| Ok(EnterStoreLeaf {
            core: EnterStore::new(motion, DetClass::Cafe),
            store_param: store_param(cfg, &leaf.store)?,
            action: cfg.input("action")?,
            side_out: cfg.output("side")?,
            missed_out: cfg.output("missed")?,
            entry: None,
        });
        in_port("action", NEXT_ACTION, Some("next_action"), "the junction decision naming the store");
        out_port("side", DIRECTION, Some("store_side"), "side the store was found on (left/right)");
        out_port("missed", BOOL, Some("store_missed"), "true when it failed because neither scan saw the icon (false from its start)")
    }

    fn start<R: Robot>(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Result<(), &'static str> {
        // Before anything can fail: a miss is this entry's, never an earlier one's.
        ctx.set(&self.missed_out, false);
        let action = ctx.get(&self.action).copied();
        let store = self.store_param.or(match action.map(|a| a.target) {
            Some(Target::Store(s)) => Some(s),
            _ => None,
        });
        let store = store.ok_or("no store to enter (next action is not a store)")?;
        self.entry = Some((store, action.map(|a| a.direction)));
        self.core.reset(store_class(store), ctx.now());
        Ok(())
    }

    fn tick<R: Robot>(&mut self, env: &mut Env<R>, base: &BaseClaim<'_>, now: f64) -> Status {
        self.core.tick(env, base, now)
    }

    fn failure(&self) -> Option<&'static str> {
        self.core.failure
    }

    fn after<R: Robot>(&mut self, ctx: &mut Ctx<'_, Env<R>>, status: Status) {
        if let Some(side) = self.core.side() {
            ctx.set(&self.side_out, side);
        }
        if status != Status::Running {
            let missed = status == Status::Failure && self.core.failure == Some(NOT_FOUND);
            if missed {
                ctx.set(&self.missed_out, true);
            }
            self.record(ctx, status == Status::Success, missed);
        }
    }

    fn halted<R: Robot>(&mut self, _: &mut Ctx<'_, Env<R>>) {
        self.entry = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> CameraInfo {
        CameraInfo {
            width: 960,
            height: 540,
            hfov: 69.4f64.to_radians(),
        }
    }

    /// A 3 m x 3 m costmap around the base (5 cm cells) with a wall along
    /// y = `left` (when given) and y = -`right` (when given).
    fn corridor(left: Option<f64>, right: Option<f64>) -> canopy_port::Costmap {
        let (n, res) = (60u32, 0.05);
        let mut m = canopy_port::Costmap {
            width: n,
            height: n,
            resolution: res,
            origin_x: -1.5,
            origin_y: -1.5,
            data: vec![0; (n * n) as usize],
        };
        for y in [left, right.map(|r| -r)].into_iter().flatten() {
            let (_, row) = m.cell_of(0.0, y);
            for col in 0..n as usize {
                m.data[row as usize * n as usize + col] = 100;
            }
        }
        m
    }

    #[test]
    fn driving_on_keeps_to_the_middle_between_two_walls_only() {
        // Nearer the right wall: move left, and back the other way.
        assert!(centring_command(&corridor(Some(1.0), Some(0.5))) > 0.0);
        assert!(centring_command(&corridor(Some(0.5), Some(1.0))) < 0.0);
        // Centred, or a wall on one side only (a junction): no command.
        assert!(centring_command(&corridor(Some(0.75), Some(0.75))).abs() < 0.03);
        assert_eq!(centring_command(&corridor(Some(0.5), None)), 0.0);
        // Bounded.
        assert!(centring_command(&corridor(Some(1.4), Some(0.1))) <= CENTRING_MAX);
    }

    #[test]
    fn pixel_bearing_is_left_positive() {
        let c = cam();
        assert!(pixel_bearing(&c, 100.0) > 0.0);
        assert!(pixel_bearing(&c, 900.0) < 0.0);
        assert!(pixel_bearing(&c, 480.0).abs() < 1e-12);
        assert!((pixel_bearing(&c, 0.0) - 34.7f64.to_radians()).abs() < 1e-9);
    }

    #[test]
    fn centering_moves_toward_the_icon_and_stops_inside_tolerance() {
        // Icon right of centre: move right (vy < 0).
        assert!(centering_command(700.0, 960.0, 20.0, 0.3).unwrap() < 0.0);
        assert!(centering_command(100.0, 960.0, 20.0, 0.3).unwrap() > 0.0);
        assert_eq!(centering_command(490.0, 960.0, 20.0, 0.3), None);
        // Slower near the centre, never above the speed.
        let near = centering_command(510.0, 960.0, 20.0, 0.3).unwrap().abs();
        let far = centering_command(900.0, 960.0, 20.0, 0.3).unwrap().abs();
        assert!(near < far && far <= 0.3);
    }
}
