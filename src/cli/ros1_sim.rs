//! `canopy ros1 sim`: the built-in simulator as a ROS node.
//!
//! It lives in the CLI, not in the bridge, so the bridge never depends on
//! the simulator: this module joins `canopy-sim` (the world) and the
//! bridge's message conversions (the topic contract).
//!
//! Publishes, stamped with simulated time, in the original frames:
//! `/clock` (every physics step), `/odom` and `/orb_slam3/pose_corrected`,
//! `/map/local_map/obstacle` (the original's 200x200 grid of 0.1 m, robot at
//! cell (50, 100), frame `camera_link`), `/tag_detections`, `/yolo_rs/xy`
//! (z = box height), `/yolo_usb/detections_2d`, `/yolo_rs/depth_xyz`
//! (`class:track_id`) with `/yolo_rs/object_detected`, and
//! `/grasping_success_mark` (latched) after a grasp triggered by
//! `/activate_object_grasping`. Obeys `/cmd_vel` (the base stops by itself
//! when commands go stale). Ground truth goes to `/canopy_sim/ground_truth`
//! (JSON, for evaluation only) and, with `--out`, to `ground_truth.json`.
//!
//! With `--lockstep` the clock advances only as the controller ticks
//! (`canopy_bridge_ros1::lockstep`): a mission on sim time runs as fast as
//! both nodes can go, and each tick sees the sensor frames of its instant.

// Messages are filled field by field from a default, like their definitions.
#![allow(clippy::field_reassign_with_default)]

use super::fail2;
use canopy_bridge_ros1::contract::{self, topics};
use canopy_bridge_ros1::lockstep::{self, Announce, Barrier, Counts, Hello, Wake};
use canopy_bridge_ros1::msgs::{apriltag_ros, geometry_msgs, nav_msgs, rosgraph_msgs, std_msgs};
use canopy_bridge_ros1::node;
use canopy_bridge_ros1::robot::publisher;
use canopy_port::{GripperState, Robot, Twist};
use canopy_sim::{Sim, SimConfig};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Run the built-in simulator as a ROS node.
#[derive(Args, Debug)]
#[command(after_help = "\
Examples:
  canopy ros1 sim                         # the default mall, real time
  canopy ros1 sim --speed 20 --seed 3     # 20x real time
  canopy ros1 sim --world my_mall.yaml --out runs/sim1
  canopy ros1 sim --lockstep              # /clock as fast as canopy ros1 run ticks

Sets /use_sim_time to true (unless --no-sim-time) before it publishes /clock.
With --lockstep, /clock advances only once the controller (canopy ros1 run)
has ticked and its commands have arrived: it holds at the first step, without
a sensor frame, until a controller has connected both ways (a handshake: the
same world and seed then give the same run), and runs at --speed (default 1)
if the controller goes quiet for 2 s, until it ticks again.

Exit codes: 0 done or stopped by a signal, 1 ground_truth.json not written,
2 bad input or no ROS master.")]
pub struct Cmd {
    /// World file [default: the built-in mall].
    #[arg(long, value_name = "FILE")]
    pub world: Option<PathBuf>,
    /// Seed of every noise source.
    #[arg(long, value_name = "N", default_value_t = 1, allow_hyphen_values = true, value_parser = crate::cli::run::parse_seed)]
    pub seed: u64,
    /// Simulated seconds per wall second [default: 1 = real time; with
    /// --lockstep and a controller ticking, no limit].
    #[arg(long, value_name = "X")]
    pub speed: Option<f64>,
    /// Advance /clock in lockstep with `canopy ros1 run` (see below).
    #[arg(long)]
    pub lockstep: bool,
    /// A fault knob, NAME=VALUE (repeatable).
    #[arg(long = "fault", value_name = "NAME=VALUE")]
    pub faults: Vec<String>,
    /// Stop after this much simulated time, s.
    #[arg(long, value_name = "S", default_value_t = 3600.0)]
    pub max_time: f64,
    /// Write ground_truth.json here at the end.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Do not set /use_sim_time.
    #[arg(long)]
    pub no_sim_time: bool,
    /// ROS arguments: remappings (from:=to), _param:=value, __name:=NAME.
    #[arg(
        value_name = "ROS_ARGS",
        trailing_var_arg = true,
        allow_hyphen_values = true
    )]
    pub ros_args: Vec<String>,
}

fn ros_args_ok(args: &[String]) -> Result<(), String> {
    match args.iter().find(|a| !a.contains(":=")) {
        Some(a) => Err(format!(
            "unexpected argument `{a}` (ROS arguments have the form from:=to or _param:=value)"
        )),
        None => Ok(()),
    }
}

/// A publisher whose messages are counted (the lockstep barrier).
struct Out<T: rosrust::Message> {
    p: rosrust::Publisher<T>,
    topic: &'static str,
    sent: Counts,
}

impl<T: rosrust::Message> Out<T> {
    fn new(
        topic: &'static str,
        latched: bool,
        sent: &Counts,
    ) -> Result<Self, canopy_bridge_ros1::BridgeError> {
        sent.track(topic);
        Ok(Out {
            p: publisher(topic, latched)?,
            topic,
            sent: sent.clone(),
        })
    }

    fn send(&self, m: T) {
        let _ = self.p.send(m);
        self.sent.add(self.topic);
    }
}

struct Pubs {
    clock: rosrust::Publisher<rosgraph_msgs::Clock>,
    step: rosrust::Publisher<std_msgs::String>,
    odom: Out<nav_msgs::Odometry>,
    pose: Out<geometry_msgs::PoseStamped>,
    costmap: Out<nav_msgs::OccupancyGrid>,
    tags: Out<apriltag_ros::AprilTagDetectionArray>,
    xy: Out<geometry_msgs::PointStamped>,
    det2d: Out<std_msgs::String>,
    depth: Out<geometry_msgs::PointStamped>,
    detected: Out<std_msgs::Int32>,
    grasp_ok: Out<std_msgs::Int32>,
    truth: rosrust::Publisher<std_msgs::String>,
}

impl Pubs {
    /// Each sensor topic (contract name) and the nodes it reaches now.
    fn sensors(&self) -> Vec<(&'static str, Vec<String>)> {
        fn of<T: rosrust::Message>(o: &Out<T>) -> (&'static str, Vec<String>) {
            (o.topic, o.p.subscriber_names())
        }
        vec![
            of(&self.odom),
            of(&self.pose),
            of(&self.costmap),
            of(&self.tags),
            of(&self.xy),
            of(&self.det2d),
            of(&self.depth),
            of(&self.detected),
            of(&self.grasp_ok),
        ]
    }
}

fn pubs(sent: &Counts) -> Result<Pubs, canopy_bridge_ros1::BridgeError> {
    Ok(Pubs {
        clock: publisher(topics::CLOCK, false)?,
        step: publisher(lockstep::topics::SIM_STEP, false)?,
        odom: Out::new(topics::ODOMETRY, false, sent)?,
        pose: Out::new(topics::POSE, false, sent)?,
        costmap: Out::new(topics::COSTMAP, false, sent)?,
        tags: Out::new(topics::TAGS, false, sent)?,
        xy: Out::new(topics::SIGNS_XY, false, sent)?,
        det2d: Out::new(topics::SIGNS_2D, false, sent)?,
        depth: Out::new(topics::OBJECTS, false, sent)?,
        detected: Out::new(topics::OBJECT_DETECTED, false, sent)?,
        grasp_ok: Out::new(topics::GRASP_SUCCESS, true, sent)?,
        truth: publisher(topics::GROUND_TRUTH, true)?,
    })
}

/// What the world may do next in lockstep.
#[derive(Clone, Debug, PartialEq)]
enum Turn {
    /// A step: the controller has ticked.
    Step,
    /// Wait: no controller has ticked yet, so the run starts from the same
    /// world state whenever it comes.
    Hold,
    /// Free-running: the controller went quiet.
    Free,
    /// A controller asks for the start-up handshake.
    Hello(Announce, Hello),
}

/// The simulator's side of the lockstep: the controller's latest
/// announcement, and what arrived from it.
struct Lockstep {
    /// A controller has announced a tick (before that the clock holds).
    seen_peer: bool,
    tick: Arc<Mutex<Option<(Announce, Instant)>>>,
    received: Counts,
    wake: Arc<Wake>,
    barrier: Barrier,
    /// The controller the start-up handshake completed with.
    synced: Option<String>,
    /// When the latest hello taken up arrived (each is taken up once).
    hello_at: Option<Instant>,
}

impl Lockstep {
    /// The controller's announcement and when it came, while it is alive.
    fn peer(&self) -> Option<(Announce, Instant)> {
        self.tick
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .as_ref()
            .filter(|(_, at)| at.elapsed() < lockstep::PEER_TIMEOUT)
            .cloned()
    }

    /// Waits until the world may step from `t`: the controller's next tick
    /// is later and its commands have arrived. `Free`: the controller went
    /// quiet, step freely; `Hold`: none has ticked yet (waited 100 ms);
    /// `Hello`: a controller waits for the start-up handshake.
    fn wait_turn(&mut self, t: f64, stop: &std::sync::atomic::AtomicBool) -> Turn {
        let t_in = Instant::now();
        loop {
            let seen = self.wake.events();
            let Some((a, at)) = self.peer() else {
                if self.seen_peer {
                    return Turn::Free;
                }
                if node::should_stop(stop) || t_in.elapsed() > Duration::from_millis(100) {
                    return Turn::Hold;
                }
                self.wake.wait(seen, Duration::from_millis(10));
                continue;
            };
            self.seen_peer = true;
            if let Some(h) = a.hello.clone() {
                if self.synced.is_none() && self.hello_at != Some(at) {
                    self.hello_at = Some(at);
                    return Turn::Hello(a, h);
                }
            }
            if t + lockstep::EPS < a.t && self.barrier.ready(&a.sent, &self.received.snapshot()) {
                return Turn::Step;
            }
            if node::should_stop(stop) {
                return Turn::Free;
            }
            self.wake.wait(seen, Duration::from_millis(10));
        }
    }

    /// Completes the handshake with the controller of `a` when its outputs
    /// reach this node and every publisher of an input it subscribes
    /// reaches it; the controller's messages are counted from its hello.
    fn try_sync(&mut self, a: &Announce, h: &Hello, p: &Pubs) -> bool {
        if !h.outputs_connected || a.node.is_empty() {
            return false;
        }
        if !p
            .sensors()
            .iter()
            .all(|(topic, names)| !h.inputs.iter().any(|i| i == topic) || names.contains(&a.node))
        {
            return false;
        }
        self.barrier = Barrier::default();
        self.barrier.ready(&a.sent, &self.received.snapshot());
        self.synced = Some(a.node.clone());
        true
    }
}

fn truth_json(sim: &Sim) -> serde_json::Value {
    let t = sim.ground_truth();
    let carried: serde_json::Map<String, serde_json::Value> = canopy_sim::world::ITEMS
        .iter()
        .zip(t.carried)
        .map(|(c, n)| (c.label().to_string(), serde_json::json!(n)))
        .collect();
    serde_json::json!({
        "sim_time_s": sim.time(),
        "pose": [t.pose.x, t.pose.y, t.pose.yaw],
        "carried": carried,
        "in_pickup_zone": t.in_pickup_zone,
        "collisions": t.collisions,
        "distance_m": t.distance,
        "grasps_attempted": t.grasps_attempted,
        "grasps_succeeded": t.grasps_succeeded,
    })
}

/// The world of `cmd`: its file, seed and faults, sensors as the original's.
fn load(cmd: &Cmd) -> Result<Sim, ExitCode> {
    ros_args_ok(&cmd.ros_args).map_err(fail2)?;
    if let Some(x) = cmd.speed.filter(|x| !(x.is_finite() && *x > 0.0)) {
        return Err(fail2(format!("--speed must be a positive number, got {x}")));
    }
    let world = crate::mission::load_world(cmd.world.as_deref()).map_err(fail2)?;
    let mut settings = Vec::new();
    for f in &cmd.faults {
        settings.push(canopy_sim::parse_fault(f).map_err(fail2)?);
    }
    let faults = crate::mission::faults_for(&world, &settings).map_err(fail2)?;
    let mut cfg = SimConfig::for_world(&world).with_seed(cmd.seed);
    cfg.faults = faults;
    // The original's local grid: 200x200 cells of 0.1 m, robot at (50, 100).
    cfg.sensors.costmap.width = 200;
    cfg.sensors.costmap.height = 200;
    cfg.sensors.costmap.resolution = 0.1;
    cfg.sensors.costmap.robot_cell = Some([50, 100]);
    Ok(Sim::new(world, cfg))
}

/// What the simulator receives: the base command, arm triggers, the
/// controller's lockstep announcements.
struct Inputs {
    cmd_in: Arc<Mutex<Option<Twist>>>,
    grasp_in: Arc<Mutex<u32>>,
    bad: canopy_bridge_ros1::robot::Malformed,
    ls: Lockstep,
    _subs: Vec<rosrust::Subscriber>,
}

fn subscribe() -> Result<Inputs, ExitCode> {
    let cmd_in: Arc<Mutex<Option<Twist>>> = Arc::new(Mutex::new(None));
    let grasp_in: Arc<Mutex<u32>> = Arc::new(Mutex::new(0));
    let bad = canopy_bridge_ros1::robot::Malformed::default();
    let ls = Lockstep {
        seen_peer: false,
        tick: Arc::default(),
        received: Counts::default(),
        wake: Wake::new(),
        barrier: Barrier::default(),
        synced: None,
        hello_at: None,
    };
    ls.received.track(topics::CMD_VEL);
    ls.received.track(topics::GRASP_TRIGGER);
    let (c2, b2) = (cmd_in.clone(), bad.clone());
    let (r2, w2) = (ls.received.clone(), ls.wake.clone());
    let s1 = rosrust::subscribe(topics::CMD_VEL, 10, move |m: geometry_msgs::Twist| {
        match contract::twist_of(&m) {
            Ok(t) => *c2.lock().unwrap_or_else(|p| p.into_inner()) = Some(t),
            Err(e) => b2.note(topics::CMD_VEL, &e),
        }
        r2.add(topics::CMD_VEL);
        w2.input();
    });
    let (g2, b3) = (grasp_in.clone(), bad.clone());
    let (r3, w3) = (ls.received.clone(), ls.wake.clone());
    let s2 = rosrust::subscribe(topics::GRASP_TRIGGER, 10, move |m: std_msgs::Int32| {
        if m.data == 1 {
            *g2.lock().unwrap_or_else(|p| p.into_inner()) += 1;
        } else {
            b3.note(
                topics::GRASP_TRIGGER,
                &contract::ContractError::Bad(format!("value {} (expected 1)", m.data)),
            );
        }
        r3.add(topics::GRASP_TRIGGER);
        w3.input();
    });
    let (t4, w4) = (ls.tick.clone(), ls.wake.clone());
    let s3 = rosrust::subscribe(
        lockstep::topics::TICK_DONE,
        10,
        move |m: std_msgs::String| {
            if let Some(a) = Announce::parse(&m.data) {
                *t4.lock().unwrap_or_else(|p| p.into_inner()) = Some((a, Instant::now()));
                w4.other();
            }
        },
    );
    let (Ok(s1), Ok(s2), Ok(s3)) = (s1, s2, s3) else {
        return Err(fail2(
            "cannot subscribe to /cmd_vel, /activate_object_grasping or /canopy/tick_done",
        ));
    };
    Ok(Inputs {
        cmd_in,
        grasp_in,
        bad,
        ls,
        _subs: vec![s1, s2, s3],
    })
}

/// The sequence numbers of the frames published last, per sensor.
#[derive(Default)]
struct Published {
    odom: Option<u64>,
    cost: Option<u64>,
    tags: Option<u64>,
    signs: Option<u64>,
    obj: Option<u64>,
}

/// Publishes every sensor frame newer than `seen`, stamped with its time.
fn publish_frames(sim: &Sim, p: &Pubs, seen: &mut Published) {
    if let Some(o) = sim.odometry() {
        if seen.odom != Some(o.seq) {
            seen.odom = Some(o.seq);
            let st = contract::time_of(o.stamp);
            let mut m = nav_msgs::Odometry::default();
            m.header.stamp = st;
            m.header.frame_id = "odom".into();
            m.child_frame_id = "base_link".into();
            m.pose.pose = contract::pose3d(o.data);
            p.odom.send(m);
            let mut ps = geometry_msgs::PoseStamped::default();
            ps.header.stamp = st;
            ps.header.frame_id = "world".into();
            ps.pose = contract::pose3d(o.data);
            p.pose.send(ps);
        }
    }
    if let Some(c) = sim.costmap() {
        if seen.cost != Some(c.seq) {
            seen.cost = Some(c.seq);
            p.costmap.send(contract::grid_of(
                &c.data,
                contract::time_of(c.stamp),
                "camera_link",
            ));
        }
    }
    if let Some(f) = sim.tags() {
        if seen.tags != Some(f.seq) {
            seen.tags = Some(f.seq);
            p.tags.send(contract::tag_array_of(
                &f.data,
                contract::time_of(f.stamp),
                "camera_color_optical_frame",
            ));
        }
    }
    if let Some(f) = sim.sign_detections() {
        if seen.signs != Some(f.seq) {
            seen.signs = Some(f.seq);
            let st = contract::time_of(f.stamp);
            for d in &f.data {
                p.xy.send(contract::point_of_sign(d, st));
            }
            p.det2d
                .send(contract::string_msg(contract::text_of_2d(&f.data)));
        }
    }
    if let Some(f) = sim.object_detections() {
        if seen.obj != Some(f.seq) {
            seen.obj = Some(f.seq);
            let st = contract::time_of(f.stamp);
            let mut any = false;
            for d in f.data.iter().filter(|d| d.class.is_item()) {
                if let Some(m) = contract::point_of_object(d, st) {
                    p.depth.send(m);
                    any = true;
                }
            }
            p.detected.send(contract::int_msg(any as i32));
        }
    }
}

/// Applies what arrived: the latest base command, and a grasp on a
/// trigger. Whether a grasp is under way.
fn apply_inputs(sim: &mut Sim, inputs: &Inputs, grasping: bool) -> bool {
    if let Some(t) = inputs
        .cmd_in
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .take()
    {
        sim.command_velocity(t);
    }
    let triggers = std::mem::take(&mut *inputs.grasp_in.lock().unwrap_or_else(|p| p.into_inner()));
    if triggers == 0 || sim.gripper() == GripperState::Busy {
        return grasping;
    }
    // The trigger carries nothing: grasp the item the gripper is aligned
    // with, the most central one of the latest frame.
    let target = sim.object_detections().and_then(|f| {
        f.data
            .iter()
            .filter(|d| d.class.is_item() && d.point.is_some())
            .min_by(|a, b| {
                let ax = a.point.map_or(f64::INFINITY, |p| p[0].abs());
                let bx = b.point.map_or(f64::INFINITY, |p| p[0].abs());
                ax.total_cmp(&bx)
            })
            .map(|d| (d.class, d.point.unwrap_or([0.0; 3])))
    });
    match target {
        Some((class, point)) => sim.start_grasp(class, point).is_ok(),
        None => grasping,
    }
}

fn mode_line(cmd: &Cmd) -> String {
    format!(
        "canopy ros1 sim: {} {}",
        cmd.world
            .as_ref()
            .map_or("the built-in mall".to_string(), |p| p.display().to_string()),
        match (cmd.lockstep, cmd.speed) {
            (true, Some(x)) => format!("in lockstep with the controller, at most {x}x real time"),
            (true, None) =>
                "in lockstep with the controller (no faster than real time while it is quiet)"
                    .into(),
            (false, x) => format!("at {}x real time", x.unwrap_or(1.0)),
        }
    )
}

pub fn run(cmd: Cmd) -> ExitCode {
    let mut sim = match load(&cmd) {
        Ok(s) => s,
        Err(code) => return code,
    };
    if let Err(e) = node::init("canopy_sim") {
        return fail2(e);
    }
    let stop = match node::stop_flag() {
        Ok(f) => f,
        Err(e) => return fail2(e),
    };
    if !cmd.no_sim_time {
        if let Some(p) = rosrust::param("/use_sim_time") {
            if let Err(e) = p.set(&true) {
                return fail2(format!("cannot set /use_sim_time: {e}"));
            }
        }
    }
    let sent = Counts::default();
    let p = match pubs(&sent) {
        Ok(p) => p,
        Err(e) => return fail2(e),
    };
    let mut inputs = match subscribe() {
        Ok(i) => i,
        Err(code) => return code,
    };
    eprintln!("{}", mode_line(&cmd));
    simulate(&cmd, &mut sim, &p, &sent, &mut inputs, &stop);
    let truth = truth_json(&sim);
    let _ = p.truth.send(contract::string_msg(truth.to_string()));
    if let Some(dir) = &cmd.out {
        let mut j = truth.clone();
        j["malformed"] = serde_json::json!(inputs.bad.counts());
        if let Err(e) = std::fs::create_dir_all(dir)
            .map_err(|e| e.to_string())
            .and_then(|_| {
                canopy_nodes::files::write_json_atomic(&dir.join("ground_truth.json"), &j)
                    .map_err(|e| e.to_string())
            })
        {
            eprintln!("error: cannot write ground_truth.json: {e}");
            return ExitCode::from(1);
        }
    }
    // Give subscribers a moment to take the last latched message.
    std::thread::sleep(Duration::from_millis(100));
    ExitCode::SUCCESS
}

/// Steps the world until a signal or `--max-time`: obeys the inputs,
/// publishes the frames and `/clock`, paces or keeps lockstep.
fn simulate(
    cmd: &Cmd,
    sim: &mut Sim,
    p: &Pubs,
    sent: &Counts,
    inputs: &mut Inputs,
    stop: &std::sync::atomic::AtomicBool,
) {
    let me = rosrust::name();
    let announce = |t: f64, extra: Announce| {
        let a = Announce {
            t,
            sent: sent.snapshot(),
            node: me.clone(),
            ..extra
        };
        let _ = p.step.send(contract::string_msg(a.to_json()));
    };
    // Pacing: `speed` x wall time, measured from the last change of mode
    // (a lockstep run that falls back must not race to catch up).
    let mut pace_from = (Instant::now(), 0.0f64);
    let mut was_locked = false;
    let mut seen = Published::default();
    let mut last_truth = -1.0;
    let mut grasping = false;
    while !node::should_stop(stop) && sim.time() < cmd.max_time {
        let turn = if cmd.lockstep && sim.time() > 0.0 {
            inputs.ls.wait_turn(sim.time(), stop)
        } else {
            Turn::Free
        };
        match turn {
            Turn::Hold => {
                // /clock is not latched: say the held time again for a
                // controller that starts now, and that this node is in
                // lockstep (its first tick waits for the handshake).
                let _ = p.clock.send(rosgraph_msgs::Clock {
                    clock: contract::time_of(sim.time()),
                });
                announce(sim.time(), Announce::default());
                continue;
            }
            Turn::Hello(a, h) => {
                if inputs.ls.try_sync(&a, &h, p) {
                    // The frames of this instant, to a controller that
                    // receives every one of them; then say so.
                    let since = sent.snapshot();
                    publish_frames(sim, p, &mut seen);
                    announce(
                        sim.time(),
                        Announce {
                            synced: a.node.clone(),
                            since: Some(since),
                            ..Announce::default()
                        },
                    );
                }
                continue;
            }
            Turn::Step | Turn::Free => {}
        }
        let locked = turn == Turn::Step;
        if locked != was_locked {
            was_locked = locked;
            pace_from = (Instant::now(), sim.time());
        }
        grasping = apply_inputs(sim, inputs, grasping);
        // In lockstep the first step's frames wait for the handshake: a
        // controller connecting now would get some of them, or none.
        let first_held = cmd.lockstep && sim.time() == 0.0;
        sim.step();
        let t = sim.time();
        if grasping && sim.gripper() != GripperState::Busy {
            grasping = false;
            if sim.gripper() == GripperState::Succeeded {
                p.grasp_ok.send(contract::int_msg(1));
            }
            sim.reset_gripper();
        }
        if !first_held {
            publish_frames(sim, p, &mut seen);
        }
        // The clock after the step's sensor frames, so a node that wakes
        // on it has (almost always) got them; in lockstep, then the counts
        // that make "almost" sure.
        let _ = p.clock.send(rosgraph_msgs::Clock {
            clock: contract::time_of(t),
        });
        if locked
            && inputs
                .ls
                .peer()
                .is_some_and(|(a, _)| t + lockstep::EPS >= a.t)
        {
            announce(t, Announce::default());
        }
        if t - last_truth >= 0.5 {
            last_truth = t;
            let _ = p
                .truth
                .send(contract::string_msg(truth_json(sim).to_string()));
        }
        // Pace simulated time to `speed` x wall time (in lockstep only when
        // --speed is given: the controller sets the pace).
        let speed = match (locked, cmd.speed) {
            (true, None) => None,
            (_, x) => Some(x.unwrap_or(1.0)),
        };
        if let Some(x) = speed {
            let due = Duration::from_secs_f64((t - pace_from.1) / x);
            let el = pace_from.0.elapsed();
            if due > el {
                std::thread::sleep(due - el);
            }
        }
    }
}
