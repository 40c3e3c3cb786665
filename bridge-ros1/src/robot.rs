//! [`RosRobot`]: the robot port over ROS topics.
//!
//! Subscriber callbacks (rosrust's threads) convert each message into port
//! types and put it in a shared inbox; [`RosRobot::sync`], called by the
//! runner between ticks, copies the inbox into the snapshot the port's
//! readers return, so a tick sees one consistent state and never waits on a
//! lock held by the network. Malformed or out-of-contract messages are
//! counted per topic and logged with the topic name; they never reach a
//! leaf and never stop the node.
//!
//! Times: every port time is ROS time (sim time under `/use_sim_time`)
//! minus the ROS time at which the robot was created.

use crate::config::{BridgeConfig, PoseSource, SignSource};
use crate::contract::{self, topics, ContractError};
use crate::lockstep::{self, Announce, Barrier, Counts, Events, Wake};
use crate::msgs::{apriltag_ros, geometry_msgs, nav_msgs, rosgraph_msgs, std_msgs};
use crate::watchdog::Watchdog;
use crate::BridgeError;
use canopy_port::{
    CameraInfo, Costmap, DetClass, Detection, GripperState, PortError, Pose2D, Robot, Stamped,
    TagDetection, Twist,
};
use std::collections::{BTreeMap, VecDeque};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// Malformed-message counts per topic, shared with the callbacks.
#[derive(Clone, Default)]
pub struct Malformed(Arc<Mutex<BTreeMap<String, u64>>>);

impl Malformed {
    /// Counts and logs one bad message.
    pub fn note(&self, topic: &str, why: &ContractError) {
        let n = {
            let mut m = lock(&self.0);
            let n = m.entry(topic.to_string()).or_insert(0);
            *n += 1;
            *n
        };
        // The first few and then every 100th: a flood must not flood the log.
        if n <= 5 || n % 100 == 0 {
            eprintln!("warning: malformed message on {topic} (#{n}): {why}");
        }
    }

    /// The counts so far.
    pub fn counts(&self) -> BTreeMap<String, u64> {
        lock(&self.0).clone()
    }

    /// All bad messages so far.
    pub fn total(&self) -> u64 {
        lock(&self.0).values().sum()
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// One detector stream being assembled into frames: the boxes that share
/// a stamp form one frame.
#[derive(Default)]
struct FrameBuf {
    stamp: f64,
    dets: Vec<Detection>,
    /// Bumped on every change.
    version: u64,
    /// ROS time of the last message.
    recv_at: f64,
}

impl FrameBuf {
    fn add(&mut self, stamp: f64, d: Option<Detection>, now: f64) {
        if stamp != self.stamp {
            self.stamp = stamp;
            self.dets.clear();
        }
        if let Some(d) = d {
            self.dets.push(d);
        }
        self.version += 1;
        self.recv_at = now;
    }

    fn replace(&mut self, stamp: f64, dets: Vec<Detection>, now: f64) {
        self.stamp = stamp;
        self.dets = dets;
        self.version += 1;
        self.recv_at = now;
    }
}

#[derive(Default)]
struct Inbox {
    gate_events: Vec<bool>,
    orders: VecDeque<String>,
    pose: Option<(f64, Pose2D)>,
    pose_n: u64,
    costmap: Option<(f64, Costmap)>,
    costmap_n: u64,
    tags: Option<(f64, Vec<TagDetection>)>,
    tags_n: u64,
    signs: FrameBuf,
    objects: FrameBuf,
    grasp_success: u64,
}

fn stamp_or(h: &std_msgs::Header) -> f64 {
    let s = contract::secs(h.stamp);
    if s > 0.0 {
        s
    } else {
        contract::secs(rosrust::now())
    }
}

/// Detection frames handed to a [`RosRobot`] in-process; each call is one
/// camera frame (`stamp`: the image's ROS time, s), replacing the last.
#[derive(Clone)]
pub struct DetectionFeed(Arc<Mutex<Inbox>>);

impl DetectionFeed {
    /// One sign-camera frame (arrows, POI icons).
    pub fn signs(&self, stamp: f64, dets: Vec<Detection>) {
        let now = contract::secs(rosrust::now());
        lock(&self.0).signs.replace(stamp, dets, now);
    }

    /// One object-camera frame (items with 3-D points).
    pub fn objects(&self, stamp: f64, dets: Vec<Detection>) {
        let now = contract::secs(rosrust::now());
        lock(&self.0).objects.replace(stamp, dets, now);
    }
}

/// Where the lockstep start-up handshake stands.
#[derive(Default)]
struct SyncState {
    done: bool,
    /// When the first hello went out, and the latest.
    since: Option<Instant>,
    hello_at: Option<Instant>,
}

/// The robot port over ROS topics.
pub struct RosRobot {
    cfg: BridgeConfig,
    inbox: Arc<Mutex<Inbox>>,
    malformed: Malformed,
    t0: f64,
    now: f64,
    gate: bool,
    pending_gate: Vec<bool>,
    orders: VecDeque<String>,
    odom: Option<Stamped<Pose2D>>,
    seen_pose: u64,
    costmap: Option<Stamped<Costmap>>,
    seen_costmap: u64,
    tags: Option<Stamped<Vec<TagDetection>>>,
    seen_tags: u64,
    signs: Option<Stamped<Vec<Detection>>>,
    seen_signs: u64,
    objects: Option<Stamped<Vec<Detection>>>,
    seen_objects: u64,
    gripper: GripperState,
    grasp_started: f64,
    grasp_baseline: u64,
    stale: Vec<&'static str>,
    last_cmd: Twist,
    cmd_pub: rosrust::Publisher<geometry_msgs::Twist>,
    grasp_pub: rosrust::Publisher<std_msgs::Int32>,
    watchdog: Watchdog,
    /// Notified by every callback: the runner sleeps on it.
    wake: Arc<Wake>,
    /// Messages received per input topic (contract names), for lockstep.
    received: Counts,
    /// Messages sent per output topic (`/cmd_vel`, the arm trigger).
    sent: Counts,
    /// The simulator's latest lockstep announcement and when it came.
    sim_step: Arc<Mutex<Option<(Announce, Instant)>>>,
    barrier: Barrier,
    /// The lockstep start-up handshake.
    sync: SyncState,
    /// The latest `/clock` (s), read by our own subscription: rosrust's
    /// clock is updated on another thread and may lag behind the wake-up.
    clock: Arc<Mutex<f64>>,
    tick_done_pub: rosrust::Publisher<std_msgs::String>,
    _subs: Vec<rosrust::Subscriber>,
}

/// What every input subscription shares: the inbox its callback fills,
/// the malformed-message counter, the lockstep counts and the runner's
/// wake-up.
struct Inputs<'a> {
    inbox: &'a Arc<Mutex<Inbox>>,
    malformed: &'a Malformed,
    received: &'a Counts,
    wake: &'a Arc<Wake>,
}

impl Inputs<'_> {
    /// Subscribes to an input: every message is counted (lockstep) and
    /// wakes the runner once `f` has taken it in.
    fn sub<T, F>(&self, topic: &'static str, f: F) -> Result<rosrust::Subscriber, BridgeError>
    where
        T: rosrust::Message,
        F: Fn(T) + Send + 'static,
    {
        let (rx, w) = (self.received.clone(), self.wake.clone());
        rx.track(topic);
        rosrust::subscribe(topic, 10, move |m: T| {
            f(m);
            rx.add(topic);
            w.input();
        })
        .map_err(|e| BridgeError::Ros(format!("subscribe {topic}: {e}")))
    }
}

/// A publisher (`latched` as the contract says).
pub fn publisher<T: rosrust::Message>(
    topic: &str,
    latched: bool,
) -> Result<rosrust::Publisher<T>, BridgeError> {
    let mut p = rosrust::publish(topic, 10)
        .map_err(|e| BridgeError::Ros(format!("advertise {topic}: {e}")))?;
    p.set_latching(latched);
    Ok(p)
}

/// The lockstep subscriptions' state: the peer's latest announcement, the clock.
type LockstepInputs = (
    Arc<Mutex<Option<(Announce, Instant)>>>,
    Arc<Mutex<f64>>,
    Vec<rosrust::Subscriber>,
);

/// Subscribes to every input but the detectors (gate, order, pose, grid,
/// tags, arm) and, with `detection_topics`, to those too.
fn subscribe_inputs(
    cfg: &BridgeConfig,
    detection_topics: bool,
    w: &Inputs<'_>,
) -> Result<Vec<rosrust::Subscriber>, BridgeError> {
    let (inbox, malformed) = (w.inbox, w.malformed);
    let mut subs = Vec::new();
    let (ib, bad) = (inbox.clone(), malformed.clone());
    subs.push(
        w.sub(topics::MAIN_GATE, move |m: std_msgs::Int32| match m.data {
            0 | 1 => lock(&ib).gate_events.push(m.data == 1),
            v => bad.note(
                topics::MAIN_GATE,
                &ContractError::Bad(format!("gate value {v} (expected 0 or 1)")),
            ),
        })?,
    );
    let (ib, bad) = (inbox.clone(), malformed.clone());
    subs.push(w.sub(
        topics::ORDER,
        move |m: std_msgs::String| match contract::order_of(&m) {
            Ok(t) => lock(&ib).orders.push_back(t),
            Err(e) => bad.note(topics::ORDER, &e),
        },
    )?);
    let (ib, bad) = (inbox.clone(), malformed.clone());
    match cfg.pose_source {
        PoseSource::Odometry => subs.push(w.sub(
            topics::ODOMETRY,
            move |m: nav_msgs::Odometry| match contract::pose2d(&m.pose.pose) {
                Ok(p) => {
                    let mut i = lock(&ib);
                    i.pose = Some((stamp_or(&m.header), p));
                    i.pose_n += 1;
                }
                Err(e) => bad.note(topics::ODOMETRY, &e),
            },
        )?),
        PoseSource::PoseStamped => {
            subs.push(w.sub(topics::POSE, move |m: geometry_msgs::PoseStamped| {
                match contract::pose2d(&m.pose) {
                    Ok(p) => {
                        let mut i = lock(&ib);
                        i.pose = Some((stamp_or(&m.header), p));
                        i.pose_n += 1;
                    }
                    Err(e) => bad.note(topics::POSE, &e),
                }
            })?)
        }
    }
    let (ib, bad) = (inbox.clone(), malformed.clone());
    subs.push(w.sub(
        topics::COSTMAP,
        move |m: nav_msgs::OccupancyGrid| match contract::costmap_of(&m) {
            Ok(c) => {
                let mut i = lock(&ib);
                i.costmap = Some((stamp_or(&m.header), c));
                i.costmap_n += 1;
            }
            Err(e) => bad.note(topics::COSTMAP, &e),
        },
    )?);
    let (ib, bad) = (inbox.clone(), malformed.clone());
    subs.push(w.sub(
        topics::TAGS,
        move |m: apriltag_ros::AprilTagDetectionArray| match contract::tags_of(&m) {
            Ok(t) => {
                let mut i = lock(&ib);
                i.tags = Some((stamp_or(&m.header), t));
                i.tags_n += 1;
            }
            Err(e) => bad.note(topics::TAGS, &e),
        },
    )?);
    if detection_topics {
        subs.extend(detection_inputs(cfg, w)?);
    }
    let (ib, bad) = (inbox.clone(), malformed.clone());
    subs.push(w.sub(
        topics::GRASP_SUCCESS,
        move |m: std_msgs::Int32| match m.data {
            1 => lock(&ib).grasp_success += 1,
            v => bad.note(
                topics::GRASP_SUCCESS,
                &ContractError::Bad(format!("value {v} (the arm only ever sends 1)")),
            ),
        },
    )?);
    Ok(subs)
}

/// The detectors' topics: signboards (as `~sign_source` says) and objects.
fn detection_inputs(
    cfg: &BridgeConfig,
    w: &Inputs<'_>,
) -> Result<Vec<rosrust::Subscriber>, BridgeError> {
    let (inbox, malformed) = (w.inbox, w.malformed);
    let mut subs = Vec::new();
    let (ib, bad) = (inbox.clone(), malformed.clone());
    match cfg.sign_source {
        SignSource::Xy | SignSource::CenterPoint => {
            let topic = if cfg.sign_source == SignSource::Xy {
                topics::SIGNS_XY
            } else {
                topics::SIGNS_CENTER
            };
            subs.push(w.sub(topic, move |m: geometry_msgs::PointStamped| {
                match contract::sign_of_point(&m) {
                    Ok(d) => {
                        let now = contract::secs(rosrust::now());
                        lock(&ib).signs.add(stamp_or(&m.header), Some(d), now);
                    }
                    Err(e) => bad.note(topic, &e),
                }
            })?);
        }
        SignSource::Detections2d => {
            subs.push(w.sub(topics::SIGNS_2D, move |m: std_msgs::String| {
                match contract::signs_of_2d(&m.data, &DetClass::ALL) {
                    Ok(d) => {
                        let now = contract::secs(rosrust::now());
                        lock(&ib).signs.replace(now, d, now);
                    }
                    Err(e) => bad.note(topics::SIGNS_2D, &e),
                }
            })?);
        }
    }
    let (ib, bad) = (inbox.clone(), malformed.clone());
    subs.push(
        w.sub(
            topics::OBJECTS,
            move |m: geometry_msgs::PointStamped| match contract::object_of_point(&m) {
                Ok(d) => {
                    let now = contract::secs(rosrust::now());
                    lock(&ib).objects.add(stamp_or(&m.header), Some(d), now);
                }
                Err(e) => bad.note(topics::OBJECTS, &e),
            },
        )?,
    );
    let (ib, bad) = (inbox.clone(), malformed.clone());
    subs.push(w.sub(
        topics::OBJECT_DETECTED,
        move |m: std_msgs::Int32| match m.data {
            0 => {
                let now = contract::secs(rosrust::now());
                lock(&ib).objects.replace(now, Vec::new(), now);
            }
            1 => {}
            v => bad.note(
                topics::OBJECT_DETECTED,
                &ContractError::Bad(format!("value {v} (expected 0 or 1)")),
            ),
        },
    )?);
    Ok(subs)
}

/// The lockstep peer's announcements and our own view of `/clock`
/// (both wake the runner, neither is an input).
fn subscribe_lockstep(wake: &Arc<Wake>) -> Result<LockstepInputs, BridgeError> {
    let mut subs = Vec::new();
    let sim_step: Arc<Mutex<Option<(Announce, Instant)>>> = Arc::default();
    let (st, w) = (sim_step.clone(), wake.clone());
    subs.push(
        rosrust::subscribe(
            lockstep::topics::SIM_STEP,
            10,
            move |m: std_msgs::String| {
                if let Some(a) = Announce::parse(&m.data) {
                    *lock(&st) = Some((a, Instant::now()));
                    w.other();
                }
            },
        )
        .map_err(|e| BridgeError::Ros(format!("subscribe {}: {e}", lockstep::topics::SIM_STEP)))?,
    );
    let clock = Arc::new(Mutex::new(0.0f64));
    let (c2, w) = (clock.clone(), wake.clone());
    subs.push(
        rosrust::subscribe(topics::CLOCK, 10, move |m: rosgraph_msgs::Clock| {
            let t = contract::secs(m.clock);
            {
                let mut c = lock(&c2);
                *c = c.max(t);
            }
            w.other();
        })
        .map_err(|e| BridgeError::Ros(format!("subscribe {}: {e}", topics::CLOCK)))?,
    );
    Ok((sim_step, clock, subs))
}

impl RosRobot {
    /// Subscribes to every input and advertises `/cmd_vel` and the arm
    /// trigger (rosrust must be initialised).
    pub fn connect(cfg: BridgeConfig) -> Result<RosRobot, BridgeError> {
        Self::connect_with(cfg, true)
    }

    /// As [`RosRobot::connect`], but the sign and object detections come
    /// from the returned feed (a detector in the same process, `canopy ros1
    /// run --perception onnx`) instead of the detection topics, which are
    /// not subscribed.
    pub fn connect_fed(cfg: BridgeConfig) -> Result<(RosRobot, DetectionFeed), BridgeError> {
        let r = Self::connect_with(cfg, false)?;
        let feed = DetectionFeed(r.inbox.clone());
        Ok((r, feed))
    }

    fn connect_with(cfg: BridgeConfig, detection_topics: bool) -> Result<RosRobot, BridgeError> {
        let inbox = Arc::new(Mutex::new(Inbox::default()));
        let malformed = Malformed::default();
        let wake = Wake::new();
        let received = Counts::default();
        let mut subs = subscribe_inputs(
            &cfg,
            detection_topics,
            &Inputs {
                inbox: &inbox,
                malformed: &malformed,
                received: &received,
                wake: &wake,
            },
        )?;
        let (sim_step, clock, more) = subscribe_lockstep(&wake)?;
        subs.extend(more);
        let sent = Counts::default();
        sent.track(topics::CMD_VEL);
        sent.track(topics::GRASP_TRIGGER);
        let cmd_pub = publisher::<geometry_msgs::Twist>(topics::CMD_VEL, false)?;
        let grasp_pub = publisher::<std_msgs::Int32>(topics::GRASP_TRIGGER, false)?;
        let tick_done_pub = publisher::<std_msgs::String>(lockstep::topics::TICK_DONE, false)?;
        let watchdog = Watchdog::start(cmd_pub.clone(), cfg.watchdog_timeout, sent.clone());
        let t0 = contract::secs(rosrust::now());
        Ok(RosRobot {
            gate: cfg.start_active,
            cfg,
            inbox,
            malformed,
            t0,
            now: 0.0,
            pending_gate: Vec::new(),
            orders: VecDeque::new(),
            odom: None,
            seen_pose: 0,
            costmap: None,
            seen_costmap: 0,
            tags: None,
            seen_tags: 0,
            signs: None,
            seen_signs: 0,
            objects: None,
            seen_objects: 0,
            gripper: GripperState::Idle,
            grasp_started: 0.0,
            grasp_baseline: 0,
            stale: Vec::new(),
            last_cmd: Twist::ZERO,
            cmd_pub,
            grasp_pub,
            watchdog,
            wake,
            received,
            sent,
            sim_step,
            barrier: Barrier::default(),
            sync: SyncState::default(),
            clock,
            tick_done_pub,
            _subs: subs,
        })
    }

    /// The settings in force.
    pub fn config(&self) -> &BridgeConfig {
        &self.cfg
    }

    /// ROS time (s) that port time 0 stands for.
    pub fn epoch(&self) -> f64 {
        self.t0
    }

    /// Port time now, read from ROS (not the snapshot).
    pub fn ros_now(&self) -> f64 {
        contract::secs(rosrust::now()).max(*lock(&self.clock)) - self.t0
    }

    /// Every wake-up event so far (inputs, clock steps, announcements).
    pub fn events(&self) -> Events {
        self.wake.events()
    }

    /// Sleeps until an event newer than `seen`, or `timeout`.
    pub fn wait(&self, seen: Events, timeout: Duration) -> Events {
        self.wake.wait(seen, timeout)
    }

    /// Sleeps until the wall-clock `deadline` or an event newer than
    /// `seen` ([`Wake::wait_until`]: no wake-up latency at the deadline).
    pub fn wait_until(&self, seen: Events, deadline: Instant) -> Events {
        self.wake.wait_until(seen, deadline)
    }

    /// The wake-up this robot's loop sleeps on, for a node's own
    /// subscriptions (a skill's gate) to notify as inputs.
    pub fn waker(&self) -> Arc<Wake> {
        self.wake.clone()
    }

    /// Whether a simulator runs in lockstep with this node (it announced
    /// a step within [`lockstep::PEER_TIMEOUT`]).
    pub fn lockstep_peer(&self) -> bool {
        lock(&self.sim_step)
            .as_ref()
            .is_some_and(|(_, at)| at.elapsed() < lockstep::PEER_TIMEOUT)
    }

    /// Whether the tick due at port time `due` may run: without a lockstep
    /// peer, always; with one, once the simulator has reached `due` and
    /// every message it sent until then has arrived.
    pub fn lockstep_ready(&mut self, due: f64) -> bool {
        let step = lock(&self.sim_step).clone();
        let peer = step
            .as_ref()
            .is_some_and(|(_, at)| at.elapsed() < lockstep::PEER_TIMEOUT);
        self.watchdog.hold(peer);
        let Some((a, _)) = step.filter(|_| peer) else {
            return true;
        };
        if !self.synced(&a) {
            return false;
        }
        a.t + lockstep::EPS >= due + self.t0
            && self.barrier.ready(&a.sent, &self.received.snapshot())
    }

    /// The start-up handshake ([`lockstep`]): whether the simulator that
    /// announced `a` has synchronised with this node; until then a
    /// [`lockstep::Hello`] goes out every 20 ms. After
    /// [`lockstep::SYNC_TIMEOUT`] it gives up (and counts from the next
    /// announcement, as with a peer that joins late).
    fn synced(&mut self, a: &Announce) -> bool {
        if self.sync.done {
            return true;
        }
        let me = rosrust::name();
        let since = *self.sync.since.get_or_insert_with(Instant::now);
        if a.synced == me {
            self.sync.done = true;
            // Counted from what the simulator had sent before its first
            // frames: every later message is waited for.
            self.barrier = Barrier::default();
            let base = a.since.clone().unwrap_or_default();
            self.barrier.ready(&base, &self.received.snapshot());
            return true;
        }
        if since.elapsed() > lockstep::SYNC_TIMEOUT {
            eprintln!(
                "warning: lockstep: no start-up handshake with {} within {} s; going on without it",
                if a.node.is_empty() {
                    "the simulator"
                } else {
                    &a.node
                },
                lockstep::SYNC_TIMEOUT.as_secs()
            );
            self.sync.done = true;
            self.barrier = Barrier::default();
            return true;
        }
        if self
            .sync
            .hello_at
            .is_none_or(|t| t.elapsed() >= Duration::from_millis(20))
        {
            self.sync.hello_at = Some(Instant::now());
            let reaches = |names: Vec<String>| names.contains(&a.node);
            let hello = Announce {
                // The simulator's own time: a hello never lets it step.
                t: a.t,
                sent: self.sent.snapshot(),
                node: me,
                hello: Some(lockstep::Hello {
                    inputs: self.received.snapshot().into_keys().collect(),
                    outputs_connected: !a.node.is_empty()
                        && reaches(self.cmd_pub.subscriber_names())
                        && reaches(self.grasp_pub.subscriber_names())
                        && reaches(self.tick_done_pub.subscriber_names()),
                }),
                ..Announce::default()
            };
            let _ = self
                .tick_done_pub
                .send(contract::string_msg(hello.to_json()));
        }
        false
    }

    /// Messages a lockstep barrier took as lost.
    pub fn lockstep_lost(&self) -> u64 {
        self.barrier.lost_total
    }

    /// Announces, after a tick, the port time the next one is due and the
    /// messages sent so far ([`lockstep`]).
    pub fn tick_done(&self, next: f64) {
        let a = Announce {
            t: next + self.t0,
            sent: self.sent.snapshot(),
            node: rosrust::name(),
            ..Announce::default()
        };
        let _ = self.tick_done_pub.send(contract::string_msg(a.to_json()));
    }

    /// Takes in everything that arrived; `now` is port time.
    pub fn sync(&mut self, now: f64) {
        self.now = now;
        let t0 = self.t0;
        let ft = self.cfg.frame_timeout;
        let mut guard = lock(&self.inbox);
        let i = &mut *guard;
        self.pending_gate.append(&mut i.gate_events);
        self.orders.extend(i.orders.drain(..));
        if i.pose_n != self.seen_pose {
            self.seen_pose = i.pose_n;
            if let Some((s, p)) = i.pose {
                self.odom = Some(Stamped {
                    seq: i.pose_n,
                    stamp: s - t0,
                    data: p,
                });
            }
        }
        if i.costmap_n != self.seen_costmap {
            self.seen_costmap = i.costmap_n;
            if let Some((s, c)) = &i.costmap {
                self.costmap = Some(Stamped {
                    seq: i.costmap_n,
                    stamp: s - t0,
                    data: c.clone(),
                });
            }
        }
        if i.tags_n != self.seen_tags {
            self.seen_tags = i.tags_n;
            if let Some((s, t)) = &i.tags {
                self.tags = Some(Stamped {
                    seq: i.tags_n,
                    stamp: s - t0,
                    data: t.clone(),
                });
            }
        }
        for (buf, seen, out) in [
            (&mut i.signs, &mut self.seen_signs, &mut self.signs),
            (&mut i.objects, &mut self.seen_objects, &mut self.objects),
        ] {
            // A detector that went quiet saw nothing: an empty frame, once.
            if now + t0 - buf.recv_at > ft && !buf.dets.is_empty() {
                buf.replace(now + t0, Vec::new(), now + t0);
            }
            if buf.version != *seen {
                *seen = buf.version;
                let seq = out.as_ref().map_or(0, |f| f.seq + 1);
                *out = Some(Stamped {
                    seq,
                    stamp: buf.stamp - t0,
                    data: buf.dets.clone(),
                });
            }
        }
        if self.gripper == GripperState::Busy {
            if i.grasp_success > self.grasp_baseline {
                self.gripper = GripperState::Succeeded;
            } else if now - self.grasp_started > self.cfg.grasp_timeout {
                self.gripper = GripperState::Failed;
            }
        }
        drop(guard);
        self.stale.clear();
        let age = |s: Option<f64>| s.map_or(f64::INFINITY, |s| now - s);
        if age(self.odom.as_ref().map(|o| o.stamp)) > self.cfg.max_age_pose {
            self.stale.push("pose");
        }
        if age(self.costmap.as_ref().map(|o| o.stamp)) > self.cfg.max_age_costmap {
            self.stale.push("costmap");
        }
    }

    /// Gate transitions since the last call (true = 1, false = 0), in order.
    pub fn take_gate_events(&mut self) -> Vec<bool> {
        let ev = std::mem::take(&mut self.pending_gate);
        if let Some(&last) = ev.last() {
            self.gate = last;
        }
        ev
    }

    /// Whether an order text is waiting.
    pub fn has_order_text(&self) -> bool {
        !self.orders.is_empty()
    }

    /// Required inputs that are stale now (`pose`, `costmap`); while any
    /// is, every velocity command is replaced by zero.
    pub fn stale_inputs(&self) -> &[&'static str] {
        &self.stale
    }

    /// Malformed-message counts.
    pub fn malformed(&self) -> &Malformed {
        &self.malformed
    }

    /// Publishes one zero Twist at once (gate off, shutdown).
    pub fn stop_now(&mut self) {
        self.last_cmd = Twist::ZERO;
        self.watchdog.commanded(false);
        let _ = self.cmd_pub.send(contract::twist_msg(Twist::ZERO));
        self.sent.add(topics::CMD_VEL);
    }

    /// Tells the watchdog a tick happened.
    pub fn ticked(&self) {
        self.watchdog.tick();
    }

    /// Times the watchdog zeroed `/cmd_vel`.
    pub fn watchdog_trips(&self) -> u64 {
        self.watchdog.trips()
    }

    /// The last command sent.
    pub fn last_command(&self) -> Twist {
        self.last_cmd
    }
}

impl Robot for RosRobot {
    fn now(&self) -> f64 {
        self.now
    }

    fn main_gate(&self) -> bool {
        self.gate
    }

    fn odometry(&self) -> Option<Stamped<Pose2D>> {
        self.odom.clone()
    }

    fn costmap(&self) -> Option<&Stamped<Costmap>> {
        self.costmap.as_ref()
    }

    fn tags(&self) -> Option<&Stamped<Vec<TagDetection>>> {
        self.tags.as_ref()
    }

    fn sign_camera(&self) -> CameraInfo {
        self.cfg.sign_camera
    }

    fn sign_detections(&self) -> Option<&Stamped<Vec<Detection>>> {
        self.signs.as_ref()
    }

    fn object_camera(&self) -> CameraInfo {
        self.cfg.object_camera
    }

    fn object_detections(&self) -> Option<&Stamped<Vec<Detection>>> {
        self.objects.as_ref()
    }

    /// Publishes on `/cmd_vel`: zero while a required input is stale or a
    /// component is not finite.
    fn command_velocity(&mut self, cmd: Twist) {
        let ok = [cmd.vx, cmd.vy, cmd.wz].iter().all(|v| v.is_finite());
        let cmd = if ok && self.stale.is_empty() {
            cmd
        } else {
            Twist::ZERO
        };
        self.last_cmd = cmd;
        self.watchdog.commanded(!cmd.is_zero());
        let _ = self.cmd_pub.send(contract::twist_msg(cmd));
        self.sent.add(topics::CMD_VEL);
    }

    /// Sends `/activate_object_grasping` 1; the outcome is the next
    /// `/grasping_success_mark` 1, or a failure after `~grasp_timeout`.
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
        self.grasp_baseline = lock(&self.inbox).grasp_success;
        self.grasp_pub
            .send(contract::int_msg(1))
            .map_err(|e| PortError::Disconnected(e.to_string()))?;
        self.sent.add(topics::GRASP_TRIGGER);
        self.gripper = GripperState::Busy;
        self.grasp_started = self.now;
        Ok(())
    }

    fn gripper(&self) -> GripperState {
        self.gripper
    }

    fn reset_gripper(&mut self) {
        self.gripper = GripperState::Idle;
    }

    fn take_order_text(&mut self) -> Option<String> {
        self.orders.pop_front()
    }
}
