//! The simulator: a holonomic base stepped at a fixed physics rate, sensors
//! produced at their own rates, a gripper, faults, and the ground truth kept
//! apart from what the robot sees. Implements [`canopy_port::Robot`].

use crate::camera::{Frame, FrameDetector, Renderer};
use crate::config::{RobotConfig, SensorConfig};
use crate::faults::{Faults, STUCK_WINDOW, TAG_BURST_MEAN_GAP};
use crate::geom::{wrap_angle, Aabb, Obb, Segment, Vec2};
use crate::index::{square, PointIndex};
use crate::sensors::{self, gauss, Camera, FrameFaults};
use crate::world::{footprint_collides, item_index, Object, World, ITEMS};
use canopy_port::{
    CameraInfo, Costmap, DetClass, Detection, GripperState, PortError, Pose2D, Robot, Stamped,
    TagDetection, Twist,
};
use nalgebra::{Isometry2, Point2, Translation2, UnitComplex, Vector2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::cell::{OnceCell, RefCell};
use std::collections::VecDeque;

/// How far the base must back off a wall before a new contact counts, m.
pub const CONTACT_MARGIN: f64 = 0.02;

/// How a simulation runs: seed, robot, sensors, faults.
#[derive(Clone, Debug, PartialEq)]
pub struct SimConfig {
    /// Seeds every noise source (one ChaCha stream each).
    pub seed: u64,
    pub robot: RobotConfig,
    pub sensors: SensorConfig,
    pub faults: Faults,
}

impl SimConfig {
    /// The world's own robot, sensor and fault settings, seed 0.
    pub fn for_world(world: &World) -> SimConfig {
        SimConfig {
            seed: 0,
            robot: world.spec.robot.clone(),
            sensors: world.spec.sensors.clone(),
            faults: world.spec.faults.clone(),
        }
    }

    /// The world's robot with noise-free sensors and no faults (geometry tests).
    pub fn ideal(world: &World) -> SimConfig {
        SimConfig {
            seed: 0,
            robot: world.spec.robot.clone(),
            sensors: SensorConfig::ideal(),
            faults: Faults::default(),
        }
    }

    pub fn with_seed(mut self, seed: u64) -> SimConfig {
        self.seed = seed;
        self
    }
}

/// What really happened, as opposed to what the robot sensed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GroundTruth {
    /// True pose of the base centre.
    pub pose: Pose2D,
    /// True body-frame velocity.
    pub velocity: Twist,
    /// Path length driven, m.
    pub distance: f64,
    /// Times the base ran into a wall (one per contact episode).
    pub collisions: u32,
    /// Whether the base is pressed against a wall now.
    pub in_contact: bool,
    /// Items stowed by the gripper, in [`ITEMS`] order.
    pub carried: [u32; 4],
    /// Whether the base centre is inside the pickup zone.
    pub in_pickup_zone: bool,
    pub grasps_attempted: u32,
    pub grasps_succeeded: u32,
    /// Whether the `stuck` fault is holding the base now.
    pub stuck: bool,
    /// Signboards that were in the sign camera's view at least once (facing
    /// it, in range, not occluded): the mapping coverage of the run.
    pub signboards_seen: u32,
}

impl GroundTruth {
    /// Items carried, as (item, count) for the counts above zero.
    pub fn carried_items(&self) -> Vec<(DetClass, u32)> {
        ITEMS
            .iter()
            .zip(self.carried)
            .filter(|(_, n)| *n > 0)
            .map(|(c, n)| (*c, n))
            .collect()
    }
}

#[derive(Clone, Debug)]
struct GraspJob {
    /// Index into the remaining objects.
    target: Option<usize>,
    done_at: f64,
    start: Pose2D,
}

/// A stream's schedule: next due time and period.
#[derive(Clone, Copy, Debug)]
struct Schedule {
    next: f64,
    period: f64,
}

impl Schedule {
    fn new(rate: f64) -> Schedule {
        let period = if rate > 0.0 && rate.is_finite() {
            1.0 / rate
        } else {
            f64::INFINITY
        };
        // A disabled stream (rate <= 0) never delivers, not even at t = 0.
        let next = if period.is_finite() {
            0.0
        } else {
            f64::INFINITY
        };
        Schedule { next, period }
    }

    /// Whether the stream is due at `t`; advances past it.
    fn due(&mut self, t: f64) -> bool {
        if t + 1e-9 >= self.next {
            self.next += self.period;
            if self.next <= t {
                self.next = t + self.period;
            }
            true
        } else {
            false
        }
    }
}

struct Rngs {
    tags: ChaCha8Rng,
    signs: ChaCha8Rng,
    objects: ChaCha8Rng,
    odom: ChaCha8Rng,
    grasp: ChaCha8Rng,
    faults: ChaCha8Rng,
    camera: ChaCha8Rng,
}

impl Rngs {
    fn new(seed: u64) -> Rngs {
        let mk = |stream: u64| {
            let mut r = ChaCha8Rng::seed_from_u64(seed);
            r.set_stream(stream);
            r
        };
        Rngs {
            tags: mk(1),
            signs: mk(2),
            objects: mk(3),
            odom: mk(4),
            grasp: mk(5),
            faults: mk(6),
            camera: mk(7),
        }
    }
}

/// The built-in simulator.
pub struct Sim {
    world: World,
    cfg: SimConfig,
    dt: f64,
    steps: u64,
    t: f64,
    truth: GroundTruth,
    cmd: Twist,
    cmd_time: f64,
    odom_pose: Pose2D,
    odom_scale_bias: f64,
    odom_yaw_bias: f64,
    objects: Vec<Object>,
    rng: Rngs,
    // Streams.
    odom_msg: Option<Stamped<Pose2D>>,
    costmap: Option<Stamped<Costmap>>,
    tags: Option<Stamped<Vec<TagDetection>>>,
    signs: Option<Stamped<Vec<Detection>>>,
    objdets: Option<Stamped<Vec<Detection>>>,
    sched_odom: Schedule,
    sched_costmap: Schedule,
    sched_tags: Schedule,
    sched_signs: Schedule,
    sched_objects: Schedule,
    // Faults.
    burst_until: f64,
    next_burst: f64,
    stuck_from: f64,
    stuck_until: f64,
    // Gripper.
    gripper: GripperState,
    job: Option<GraspJob>,
    orders: VecDeque<String>,
    near: Vec<Segment>,
    /// The world's shelf objects by position, keyed by their place in the
    /// world's list; never rebuilt (a grasp must not allocate), so taken
    /// objects are filtered through `object_slot`.
    object_index: PointIndex,
    /// For each of the world's objects, its place in [`Sim::objects`] now
    /// (`None` once taken).
    object_slot: Vec<Option<usize>>,
    /// Index query results (reused: no allocation per frame).
    scratch: Vec<usize>,
    /// Blocks and thin walls near the footprint, for the collision check.
    blocks_near: Vec<Aabb>,
    thin_near: Vec<Segment>,
    caster: sensors::CostmapCaster,
    /// `boards_seen[i]`: board `i` was in the sign camera's view once.
    boards_seen: Vec<bool>,
    /// The pixel path: rendered frames through a detector instead of the
    /// synthetic boxes (`None`: the default, fast path).
    pixels: Option<PixelPath>,
}

/// A detector fed with rendered frames, and the renderer's buffers.
///
/// Frames are captured on the streams' schedules (seq, stamp, pose and the
/// items then on the shelves) but rendered and detected only when a leaf
/// first reads them: most frames of a mission are never looked at, and a
/// frame read later shows exactly what the camera saw at its stamp.
struct PixelPath {
    work: RefCell<PixelWork>,
    signs: Option<Capture>,
    objects: Option<Capture>,
    sign_out: OnceCell<Stamped<Vec<Detection>>>,
    object_out: OnceCell<Stamped<Vec<Detection>>>,
}

struct PixelWork {
    detector: Box<dyn FrameDetector>,
    renderer: Renderer,
    frame: Frame,
    rng: ChaCha8Rng,
    /// Frames rendered and detected so far.
    frames: u64,
}

/// What a camera saw at a frame's stamp.
struct Capture {
    seq: u64,
    stamp: f64,
    pose: Pose2D,
    objects: Vec<Object>,
}

impl Capture {
    /// Frame `seq` at `stamp` from `pose`, with the items on the shelves now.
    fn new(seq: u64, stamp: f64, pose: Pose2D, objects: &[Object]) -> Capture {
        Capture {
            seq,
            stamp,
            pose,
            objects: objects.to_vec(),
        }
    }
}

impl PixelPath {
    fn get<'a>(
        &'a self,
        cell: &'a OnceCell<Stamped<Vec<Detection>>>,
        cap: &Capture,
        world: &World,
        cfg: &SimConfig,
        object: bool,
    ) -> &'a Stamped<Vec<Detection>> {
        cell.get_or_init(|| {
            let mut w = self.work.borrow_mut();
            let w = &mut *w;
            let cam = if object {
                &cfg.sensors.object_camera
            } else {
                &cfg.sensors.sign_camera
            };
            w.renderer.render(
                world,
                &cap.objects,
                cap.pose,
                cam,
                object,
                &cfg.faults,
                &mut w.rng,
                &mut w.frame,
            );
            w.frames += 1;
            let data = if object {
                w.detector.object_frame(&w.frame)
            } else {
                w.detector.sign_frame(&w.frame)
            };
            Stamped {
                seq: cap.seq,
                stamp: cap.stamp,
                data,
            }
        })
    }
}

impl Sim {
    /// A simulator of `world` at its start pose, time 0, with every stream
    /// already holding its first frame.
    pub fn new(world: World, cfg: SimConfig) -> Sim {
        let dt = if cfg.robot.physics_rate > 0.0 && cfg.robot.physics_rate.is_finite() {
            1.0 / cfg.robot.physics_rate
        } else {
            0.01
        };
        let mut rng = Rngs::new(cfg.seed);
        let drift = cfg.faults.odom_drift;
        let odom_scale_bias = drift * gauss(&mut rng.odom);
        let odom_yaw_bias = drift * gauss(&mut rng.odom);
        let (stuck_from, stuck_until) = if cfg.faults.stuck > 0.0 {
            let s = rng.faults.gen_range(STUCK_WINDOW.0..STUCK_WINDOW.1);
            (s, s + cfg.faults.stuck)
        } else {
            (f64::INFINITY, f64::INFINITY)
        };
        let next_burst = if cfg.faults.tag_burst > 0.0 {
            exp_sample(&mut rng.faults, TAG_BURST_MEAN_GAP)
        } else {
            f64::INFINITY
        };
        let start = world.start;
        let objects = world.objects.clone();
        let object_index = PointIndex::new(objects.iter().map(|o| o.pos));
        let object_slot = (0..objects.len()).map(Some).collect();
        let boards_seen = vec![false; world.boards.len()];
        let mut sim = Sim {
            truth: GroundTruth {
                pose: start,
                in_pickup_zone: world.pickup.contains(Vec2::new(start.x, start.y)),
                ..GroundTruth::default()
            },
            dt,
            steps: 0,
            t: 0.0,
            cmd: Twist::ZERO,
            cmd_time: f64::NEG_INFINITY,
            odom_pose: start,
            odom_scale_bias,
            odom_yaw_bias,
            objects,
            boards_seen,
            rng,
            odom_msg: None,
            costmap: None,
            tags: None,
            signs: None,
            objdets: None,
            sched_odom: Schedule::new(cfg.sensors.odometry_rate),
            sched_costmap: Schedule::new(cfg.sensors.costmap.rate),
            sched_tags: Schedule::new(cfg.sensors.tags.rate),
            sched_signs: Schedule::new(cfg.sensors.signs.rate),
            sched_objects: Schedule::new(cfg.sensors.objects.rate),
            burst_until: f64::NEG_INFINITY,
            next_burst,
            stuck_from,
            stuck_until,
            gripper: GripperState::Idle,
            job: None,
            orders: VecDeque::new(),
            near: Vec::with_capacity(world.segments.len()),
            object_index,
            object_slot,
            scratch: Vec::with_capacity(64),
            blocks_near: Vec::with_capacity(16),
            thin_near: Vec::with_capacity(16),
            caster: {
                let mut c = sensors::CostmapCaster::new(&cfg.sensors.costmap);
                c.reserve(world.segments.len());
                c
            },
            pixels: None,
            world,
            cfg,
        };
        sim.sense();
        sim
    }

    /// A simulator with the world's own settings and `seed`.
    pub fn from_world(world: World, seed: u64) -> Sim {
        let cfg = SimConfig::for_world(&world).with_seed(seed);
        Sim::new(world, cfg)
    }

    /// Seconds per physics step.
    pub fn physics_dt(&self) -> f64 {
        self.dt
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Physics steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    pub fn ground_truth(&self) -> &GroundTruth {
        &self.truth
    }

    /// The last velocity command the base received and its time (the
    /// zero twist at −∞ before the first); it holds until replaced or
    /// until it goes stale.
    pub fn last_command(&self) -> (Twist, f64) {
        (self.cmd, self.cmd_time)
    }

    /// Items still on the shelves.
    pub fn objects(&self) -> &[Object] {
        &self.objects
    }

    /// Switches the sign and object detections to the pixel path: from
    /// now on every frame of those streams is rendered
    /// ([`crate::camera::Renderer`]) and handed to `detector`; the image
    /// faults apply. The current frames are replaced at once.
    pub fn set_frame_detector(&mut self, detector: Box<dyn FrameDetector>) {
        let rng = self.rng.camera.clone();
        self.pixels = Some(PixelPath {
            work: RefCell::new(PixelWork {
                detector,
                renderer: Renderer::new(),
                frame: Frame::default(),
                rng,
                frames: 0,
            }),
            signs: None,
            objects: None,
            sign_out: OnceCell::new(),
            object_out: OnceCell::new(),
        });
        self.set_pose(self.truth.pose);
    }

    /// Camera frames rendered and run through the detector so far (the
    /// pixel path renders a frame only when a leaf reads it).
    pub fn frames_detected(&self) -> u64 {
        self.pixels.as_ref().map_or(0, |p| p.work.borrow().frames)
    }

    /// Whether detections come from rendered frames.
    pub fn uses_pixels(&self) -> bool {
        self.pixels.is_some()
    }

    /// Whether the latest sign-camera (`object` false) or object-camera
    /// frame is captured but not yet rendered: on the pixel path a frame is
    /// rendered when a leaf reads it, so an observer (the trace's robot
    /// state) must not read it and make the simulator render frames nobody
    /// looks at. Always false on the synthetic path.
    pub fn frame_pending(&self, object: bool) -> bool {
        self.pixels.as_ref().is_some_and(|px| {
            let (cap, out) = if object {
                (&px.objects, &px.object_out)
            } else {
                (&px.signs, &px.sign_out)
            };
            cap.is_some() && out.get().is_none()
        })
    }

    /// Renders camera `cfg` at the robot's true pose (with depth when
    /// `with_depth`), image faults included; the simulator's own streams
    /// are untouched.
    pub fn render(&mut self, cfg: &crate::config::CameraConfig, with_depth: bool) -> Frame {
        let mut out = Frame::default();
        let mut r = Renderer::new();
        r.render(
            &self.world,
            &self.objects,
            self.truth.pose,
            cfg,
            with_depth,
            &self.cfg.faults,
            &mut self.rng.camera,
            &mut out,
        );
        out
    }

    /// Queues an order text for [`Robot::take_order_text`].
    pub fn push_order_text(&mut self, text: impl Into<String>) {
        self.orders.push_back(text.into());
    }

    /// Moves the robot (teleport; tests and scenario set-up). Odometry is
    /// reset to the same pose and the sensors are refreshed at once.
    pub fn set_pose(&mut self, pose: Pose2D) {
        self.truth.pose = pose;
        self.truth.velocity = Twist::ZERO;
        self.truth.in_pickup_zone = self.world.pickup.contains(Vec2::new(pose.x, pose.y));
        self.odom_pose = pose;
        let t = self.t;
        for s in [
            &mut self.sched_odom,
            &mut self.sched_costmap,
            &mut self.sched_tags,
            &mut self.sched_signs,
            &mut self.sched_objects,
        ] {
            if s.period.is_finite() {
                s.next = t;
            }
        }
        self.sense();
    }

    /// Steps until `t` seconds of simulated time have passed.
    pub fn run_for(&mut self, seconds: f64) {
        let n = (seconds / self.dt).round().max(0.0) as u64;
        for _ in 0..n {
            self.step();
        }
    }

    /// One physics step of [`Sim::physics_dt`], then every sensor that is due.
    pub fn step(&mut self) {
        let dt = self.dt;
        let now = self.t;
        let r = &self.cfg.robot;
        self.truth.stuck = now >= self.stuck_from && now < self.stuck_until;
        let target = if self.truth.stuck || now - self.cmd_time > r.cmd_timeout {
            Twist::ZERO
        } else {
            Twist {
                vx: self.cmd.vx.clamp(-r.max_vx, r.max_vx),
                vy: self.cmd.vy.clamp(-r.max_vy, r.max_vy),
                wz: self.cmd.wz.clamp(-r.max_wz, r.max_wz),
            }
        };
        let v = self.truth.velocity;
        let dv = r.max_accel * dt;
        let dw = r.max_alpha * dt;
        let mut vel = Twist {
            vx: v.vx + (target.vx - v.vx).clamp(-dv, dv),
            vy: v.vy + (target.vy - v.vy).clamp(-dv, dv),
            wz: v.wz + (target.wz - v.wz).clamp(-dw, dw),
        };
        if self.truth.stuck {
            vel = Twist::ZERO;
        }
        let p = self.truth.pose;
        // The body velocity turned into the world at the step's mid heading,
        // then over dt (rotate, then scale: the order the traces record),
        // and the position translated by it. The heading stays a scalar sum:
        // composing rotations would round it differently.
        let mid_yaw = p.yaw + vel.wz * dt * 0.5;
        let d_world: Vector2<f64> = UnitComplex::new(mid_yaw) * Vector2::new(vel.vx, vel.vy) * dt;
        let at = Translation2::new(p.x, p.y) * Point2::from(d_world);
        let next = Pose2D {
            x: at.x,
            y: at.y,
            yaw: wrap_angle(p.yaw + vel.wz * dt),
        };
        let d_world = Vec2::from(d_world);
        let moving = !vel.is_zero();
        let fp = Obb {
            c: Vec2::new(next.x, next.y),
            yaw: next.yaw,
            hl: r.length * 0.5,
            hw: r.width * 0.5,
        };
        if moving && {
            self.walls_near(&fp, CONTACT_MARGIN);
            footprint_collides(&fp, &self.world.arena, &self.blocks_near, &self.thin_near)
        } {
            if !self.truth.in_contact {
                self.truth.collisions += 1;
            }
            self.truth.in_contact = true;
            self.truth.velocity = Twist::ZERO;
        } else {
            if moving && self.truth.in_contact {
                // Contact ends once the base has backed off a little, so
                // creeping along (or against) a wall counts as one contact.
                let clear = Obb {
                    hl: fp.hl + CONTACT_MARGIN,
                    hw: fp.hw + CONTACT_MARGIN,
                    ..fp
                };
                self.truth.in_contact = footprint_collides(
                    &clear,
                    &self.world.arena,
                    &self.blocks_near,
                    &self.thin_near,
                );
            }
            self.truth.velocity = vel;
            self.truth.pose = next;
            let ds = d_world.norm();
            self.truth.distance += ds;
            self.integrate_odometry(vel, dt, ds);
        }
        self.steps += 1;
        self.t = self.steps as f64 * dt;
        let pose = self.truth.pose;
        self.truth.in_pickup_zone = self.world.pickup.contains(Vec2::new(pose.x, pose.y));
        self.update_grasp();
        self.sense();
    }

    fn integrate_odometry(&mut self, vel: Twist, dt: f64, ds: f64) {
        let drift = self.cfg.faults.odom_drift;
        let (scale, yaw_err) = if drift > 0.0 {
            let n1 = gauss(&mut self.rng.odom);
            let n2 = gauss(&mut self.rng.odom);
            (
                1.0 + self.odom_scale_bias + 0.1 * drift * n1,
                (self.odom_yaw_bias + 0.1 * drift * n2) * ds,
            )
        } else {
            (1.0, 0.0)
        };
        let o = self.odom_pose;
        let dyaw = vel.wz * dt + yaw_err;
        // The odometry frame at the step's mid heading applied to the
        // measured body displacement (scaled, then rotated and translated).
        let frame = Isometry2::new(Vector2::new(o.x, o.y), o.yaw + dyaw * 0.5);
        let at = frame * Point2::new(vel.vx * (dt * scale), vel.vy * (dt * scale));
        self.odom_pose = Pose2D {
            x: at.x,
            y: at.y,
            yaw: wrap_angle(o.yaw + dyaw),
        };
    }

    /// Produces every stream that is due now.
    fn sense(&mut self) {
        let t = self.t;
        let pose = self.truth.pose;
        if self.sched_odom.due(t) {
            let n = seq(&self.odom_msg);
            self.odom_msg = Some(Stamped {
                seq: n,
                stamp: t,
                data: self.odom_pose,
            });
        }
        // Tag-loss bursts.
        if t >= self.next_burst {
            self.burst_until = t + self.cfg.faults.tag_burst;
            self.next_burst =
                self.burst_until + exp_sample(&mut self.rng.faults, TAG_BURST_MEAN_GAP);
        }
        let due_c = self.sched_costmap.due(t);
        let due_t = self.sched_tags.due(t);
        let due_s = self.sched_signs.due(t);
        let due_o = self.sched_objects.due(t);
        if !(due_c || due_t || due_s || due_o) {
            return;
        }
        let s = &self.cfg.sensors;
        let range = s
            .costmap
            .range
            .max(s.tags.range)
            .max(s.signs.range)
            .max(s.objects.range)
            + 1.0;
        sensors::cull(
            &self.world,
            Vec2::new(pose.x, pose.y),
            range,
            &mut self.near,
        );
        if due_c {
            self.sense_costmap(t, pose);
        }
        if due_t || due_s {
            let cam = Camera::at(pose, &self.cfg.sensors.sign_camera);
            if due_t {
                self.sense_tags(t, &cam);
            }
            if due_s {
                self.sense_signs(t, pose, &cam);
            }
        }
        if due_o {
            self.sense_objects(t, pose);
        }
    }

    /// The local costmap, cast into the reused message.
    fn sense_costmap(&mut self, t: f64, pose: Pose2D) {
        let n = seq(&self.costmap);
        let msg = self.costmap.get_or_insert_with(|| Stamped {
            seq: 0,
            stamp: t,
            data: self.caster.shell(),
        });
        msg.seq = n;
        msg.stamp = t;
        self.caster.cast(&self.near, pose, &mut msg.data);
    }

    /// The AprilTags the sign camera `cam` sees.
    fn sense_tags(&mut self, t: f64, cam: &Camera) {
        let n = seq(&self.tags);
        let msg = self.tags.get_or_insert_with(Stamped::default);
        msg.seq = n;
        msg.stamp = t;
        let ff = FrameFaults {
            tag_burst: t < self.burst_until,
        };
        sensors::detect_tags(
            &self.world,
            &self.near,
            cam,
            &self.cfg.sensors.tags,
            &self.cfg.faults,
            ff,
            &mut self.rng.tags,
            &mut self.scratch,
            &mut msg.data,
        );
    }

    /// The sign boxes the sign camera `cam` sees (or, on the pixel path,
    /// the capture to render), and the boards seen so far.
    fn sense_signs(&mut self, t: f64, pose: Pose2D, cam: &Camera) {
        let s = &self.cfg.sensors;
        let n = seq(&self.signs);
        let msg = self.signs.get_or_insert_with(Stamped::default);
        msg.seq = n;
        msg.stamp = t;
        if let Some(px) = &mut self.pixels {
            px.signs = Some(Capture::new(n, t, pose, &self.objects));
            px.sign_out = OnceCell::new();
        } else {
            sensors::detect_signs(
                &self.world,
                &self.near,
                cam,
                &s.signs,
                &self.cfg.faults,
                &mut self.rng.signs,
                &mut self.scratch,
                &mut msg.data,
            );
        }
        self.world
            .index
            .boards
            .near(cam.pos, s.signs.range + 0.01, &mut self.scratch);
        for &i in &self.scratch {
            let b = &self.world.boards[i];
            if !self.boards_seen[i]
                && sensors::board_in_view(&self.near, cam, &s.signs, b).is_some()
            {
                self.boards_seen[i] = true;
                self.truth.signboards_seen += 1;
            }
        }
    }

    /// The item boxes the object camera sees (or the capture to render).
    fn sense_objects(&mut self, t: f64, pose: Pose2D) {
        let s = &self.cfg.sensors;
        let cam = Camera::at(pose, &s.object_camera);
        let n = seq(&self.objdets);
        let msg = self.objdets.get_or_insert_with(Stamped::default);
        msg.seq = n;
        msg.stamp = t;
        if let Some(px) = &mut self.pixels {
            px.objects = Some(Capture::new(n, t, pose, &self.objects));
            px.object_out = OnceCell::new();
            return;
        }
        // Twice the range covers any lens (see detect_tags).
        self.object_index
            .near(cam.pos, 2.0 * s.objects.range + 0.1, &mut self.scratch);
        // World ids to places in `objects`; ascending order is kept
        // (taking an object keeps the others' order).
        let slots = &self.object_slot;
        self.scratch.retain_mut(|k| match slots[*k] {
            Some(at) => {
                *k = at;
                true
            }
            None => false,
        });
        sensors::detect_objects(
            &self.objects,
            &self.scratch,
            &self.near,
            &cam,
            &s.objects,
            &self.cfg.faults,
            &mut self.rng.objects,
            &mut msg.data,
        );
    }

    /// Fills the collision buffers with the blocks and thin walls that
    /// could touch `fp` grown by `margin`.
    fn walls_near(&mut self, fp: &Obb, margin: f64) {
        let r = fp.hl.hypot(fp.hw) + margin + 1e-6;
        let area = square(fp.c, r);
        self.blocks_near.clear();
        self.thin_near.clear();
        let idx = &self.world.index;
        self.blocks_near
            .extend(idx.blocks.meeting_iter(&area).map(|i| self.world.blocks[i]));
        self.thin_near.extend(
            idx.thin_walls
                .meeting_iter(&area)
                .map(|i| self.world.thin_walls[i]),
        );
    }

    fn update_grasp(&mut self) {
        let Some(job) = &self.job else {
            return;
        };
        if self.t + 1e-9 < job.done_at {
            return;
        }
        let job = job.clone();
        self.job = None;
        let g = &self.cfg.sensors.grasp;
        let u: f64 = self.rng.grasp.gen();
        let pose = self.truth.pose;
        let moved = Vec2::new(pose.x, pose.y).dist(Vec2::new(job.start.x, job.start.y));
        let ok = match job.target {
            None => false,
            Some(i) => {
                let ob = self.objects[i];
                let cam = Camera::at(pose, &self.cfg.sensors.object_camera);
                let o = cam.optical(ob.pos, ob.z);
                let aligned =
                    o[0].abs() <= g.max_lateral && o[2] >= g.min_depth && o[2] <= g.max_depth;
                let crowd = self
                    .objects
                    .iter()
                    .enumerate()
                    .filter(|(k, other)| *k != i && other.pos.dist(ob.pos) < g.crowd_radius)
                    .count() as i32;
                let p = g.base_success
                    * (1.0 - g.crowd_penalty).powi(crowd)
                    * (1.0 - self.cfg.faults.grasp_fail);
                aligned && moved <= g.max_base_motion && u < p
            }
        };
        if let (true, Some(i)) = (ok, job.target) {
            let ob = self.objects.remove(i);
            for slot in &mut self.object_slot {
                match *slot {
                    Some(at) if at == i => *slot = None,
                    Some(at) if at > i => *slot = Some(at - 1),
                    _ => {}
                }
            }
            if let Some(ix) = item_index(ob.class) {
                self.truth.carried[ix] += 1;
            }
            self.truth.grasps_succeeded += 1;
            self.gripper = GripperState::Succeeded;
        } else {
            self.gripper = GripperState::Failed;
        }
    }
}

/// The seq number the next message of a stream gets.
fn seq<T>(s: &Option<Stamped<T>>) -> u64 {
    s.as_ref().map_or(0, |m| m.seq + 1)
}

fn exp_sample(rng: &mut ChaCha8Rng, mean: f64) -> f64 {
    let u: f64 = rng.gen::<f64>().max(1e-300);
    -mean * u.ln()
}

fn camera_info(c: &crate::config::CameraConfig) -> CameraInfo {
    CameraInfo {
        width: c.width,
        height: c.height,
        hfov: c.hfov_deg.to_radians(),
    }
}

impl Robot for Sim {
    fn now(&self) -> f64 {
        self.t
    }

    fn odometry(&self) -> Option<Stamped<Pose2D>> {
        self.odom_msg.clone()
    }

    fn costmap(&self) -> Option<&Stamped<Costmap>> {
        self.costmap.as_ref()
    }

    fn tags(&self) -> Option<&Stamped<Vec<TagDetection>>> {
        self.tags.as_ref()
    }

    fn sign_camera(&self) -> CameraInfo {
        camera_info(&self.cfg.sensors.sign_camera)
    }

    fn sign_detections(&self) -> Option<&Stamped<Vec<Detection>>> {
        match &self.pixels {
            None => self.signs.as_ref(),
            Some(px) => {
                let cap = px.signs.as_ref()?;
                Some(px.get(&px.sign_out, cap, &self.world, &self.cfg, false))
            }
        }
    }

    fn object_camera(&self) -> CameraInfo {
        camera_info(&self.cfg.sensors.object_camera)
    }

    fn object_detections(&self) -> Option<&Stamped<Vec<Detection>>> {
        match &self.pixels {
            None => self.objdets.as_ref(),
            Some(px) => {
                let cap = px.objects.as_ref()?;
                Some(px.get(&px.object_out, cap, &self.world, &self.cfg, true))
            }
        }
    }

    /// Non-finite components are read as 0 (a bad command stops that axis).
    fn command_velocity(&mut self, cmd: Twist) {
        let f = |v: f64| if v.is_finite() { v } else { 0.0 };
        self.cmd = Twist::new(f(cmd.vx), f(cmd.vy), f(cmd.wz));
        self.cmd_time = self.t;
    }

    /// Aims at the item of `class` nearest `point` (object-camera frame);
    /// the outcome is known [`crate::config::GraspConfig::duration`] later.
    fn start_grasp(&mut self, class: DetClass, point: [f64; 3]) -> Result<(), PortError> {
        if !class.is_item() {
            return Err(PortError::Rejected(format!(
                "`{}` is not a graspable item",
                class.label()
            )));
        }
        if self.gripper == GripperState::Busy {
            return Err(PortError::Rejected("the gripper is busy".into()));
        }
        if !point.iter().all(|v| v.is_finite()) {
            return Err(PortError::Rejected("the grasp point is not finite".into()));
        }
        let pose = self.truth.pose;
        let cam = Camera::at(pose, &self.cfg.sensors.object_camera);
        let (aim, _) = cam.world(point);
        let max_err = self.cfg.sensors.grasp.max_point_error;
        let target = self
            .objects
            .iter()
            .enumerate()
            .filter(|(_, o)| o.class == class)
            .map(|(i, o)| (o.pos.dist(aim), i))
            .filter(|(d, _)| *d <= max_err)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, i)| i);
        self.truth.grasps_attempted += 1;
        self.gripper = GripperState::Busy;
        self.job = Some(GraspJob {
            target,
            done_at: self.t + self.cfg.sensors.grasp.duration,
            start: pose,
        });
        Ok(())
    }

    fn gripper(&self) -> GripperState {
        self.gripper
    }

    /// Also cancels a grasp in progress (a halted grasp leaf).
    fn reset_gripper(&mut self) {
        self.job = None;
        self.gripper = GripperState::Idle;
    }

    fn take_order_text(&mut self) -> Option<String> {
        self.orders.pop_front()
    }
}
