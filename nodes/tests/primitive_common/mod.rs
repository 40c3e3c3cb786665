//! Shared scene driver of the primitive tests: a tree of one primitive (or
//! a few nodes) over the built-in simulator, ticked at 20 Hz while the
//! simulator steps at its own 100 Hz.
#![allow(dead_code)]

use canopy_nodes::env::{Env, Owner};
use canopy_nodes::registry::registry;
use canopy_port::{
    CameraInfo, Costmap, DetClass, Detection, GripperState, PortError, Pose2D, Robot, Stamped,
    TagDetection, Twist,
};
use canopy_runtime::{Status, TickOutcome, Tree};
use canopy_sim::{builtin_world, Sim, SimConfig};
use std::path::Path;

/// Tick period of the tests, s (20 Hz, the runtime's default rate).
pub const TICK: f64 = 0.05;

/// The simulator with every velocity command recorded.
pub struct Rec {
    pub sim: Sim,
    /// Commands in order, with the sim time they were sent at.
    pub cmds: Vec<(f64, Twist)>,
}

impl Robot for Rec {
    fn now(&self) -> f64 {
        self.sim.now()
    }
    fn main_gate(&self) -> bool {
        self.sim.main_gate()
    }
    fn odometry(&self) -> Option<Stamped<Pose2D>> {
        self.sim.odometry()
    }
    fn costmap(&self) -> Option<&Stamped<Costmap>> {
        self.sim.costmap()
    }
    fn tags(&self) -> Option<&Stamped<Vec<TagDetection>>> {
        self.sim.tags()
    }
    fn sign_camera(&self) -> CameraInfo {
        self.sim.sign_camera()
    }
    fn sign_detections(&self) -> Option<&Stamped<Vec<Detection>>> {
        self.sim.sign_detections()
    }
    fn object_camera(&self) -> CameraInfo {
        self.sim.object_camera()
    }
    fn object_detections(&self) -> Option<&Stamped<Vec<Detection>>> {
        self.sim.object_detections()
    }
    fn command_velocity(&mut self, cmd: Twist) {
        self.cmds.push((self.sim.now(), cmd));
        self.sim.command_velocity(cmd);
    }
    fn start_grasp(&mut self, class: DetClass, point: [f64; 3]) -> Result<(), PortError> {
        self.sim.start_grasp(class, point)
    }
    fn gripper(&self) -> GripperState {
        self.sim.gripper()
    }
    fn reset_gripper(&mut self) {
        self.sim.reset_gripper()
    }
    fn take_order_text(&mut self) -> Option<String> {
        self.sim.take_order_text()
    }
}

/// The default mall with noise-free sensors and no faults.
pub fn ideal_sim() -> Sim {
    let world = builtin_world().expect("the built-in world loads");
    let cfg = SimConfig::ideal(&world);
    Sim::new(world, cfg)
}

/// The default mall with its own (noisy) sensor settings and `seed`.
pub fn noisy_sim(seed: u64) -> Sim {
    let world = builtin_world().expect("the built-in world loads");
    Sim::from_world(world, seed)
}

/// A tree over the simulator and the environment it acts on.
pub struct Scene {
    pub tree: Tree<Env<Rec>>,
    pub env: Env<Rec>,
    /// The key to the robot (placing it, stepping the simulator).
    pub owner: Owner,
    pub ticks: u64,
}

impl Scene {
    /// `body`: the YAML of the main tree's root node (indented by the caller
    /// as a block under `main:`).
    pub fn new(body: &str, sim: Sim) -> Scene {
        let (env, owner) = Env::with_owner(Rec {
            sim,
            cmds: Vec::new(),
        });
        Scene {
            tree: build_tree(body),
            env,
            owner,
            ticks: 0,
        }
    }

    /// [`Scene::new`] over the noise-free default mall ([`ideal_sim`]), the
    /// robot placed at `[x, y, yaw]`.
    pub fn ideal_at(body: &str, [x, y, yaw]: [f64; 3]) -> Scene {
        let mut s = Scene::new(body, ideal_sim());
        s.place(x, y, yaw);
        s
    }

    /// Like [`Scene::new`], writing the run's files into `dir`.
    pub fn new_in(body: &str, sim: Sim, dir: &Path) -> Scene {
        let (env, owner) = Env::with_out_dir(
            Rec {
                sim,
                cmds: Vec::new(),
            },
            dir,
            1_766_700_000.0,
        )
        .expect("out dir");
        Scene {
            tree: build_tree(body),
            env,
            owner,
            ticks: 0,
        }
    }

    /// Puts the robot at `pose` (odometry follows).
    pub fn place(&mut self, x: f64, y: f64, yaw: f64) {
        self.env
            .robot_mut(&self.owner)
            .sim
            .set_pose(Pose2D { x, y, yaw });
    }

    pub fn now(&self) -> f64 {
        self.env.robot.sim.time()
    }

    /// One tick, then the simulator runs one tick period.
    pub fn tick(&mut self) -> TickOutcome {
        let now = self.now();
        let out = self
            .tree
            .tick(&mut self.env, now)
            .unwrap_or_else(|e| panic!("tick error at {now}: {e}"));
        self.ticks += 1;
        self.env.robot_mut(&self.owner).sim.run_for(TICK);
        out
    }

    /// Ticks until the tree finishes or `max_s` of sim time passed.
    pub fn run(&mut self, max_s: f64) -> Option<Status> {
        let end = self.now() + max_s;
        while self.now() < end {
            if let TickOutcome::Finished(s) = self.tick() {
                return Some(s);
            }
        }
        None
    }

    /// Ticks until the tree finishes (at most `max_s`) and asserts it ended
    /// with `want`, listing the recorded failures when not; `what` labels
    /// the run in that message ("" when the test has a single run).
    pub fn run_to(&mut self, max_s: f64, want: Status, what: &str) {
        let got = self.run(max_s);
        assert_eq!(
            got,
            Some(want),
            "{what}: {:?} at {:?}",
            self.env.record.failures,
            self.truth()
        );
    }

    /// Asserts that some recorded failure mentions `needle`.
    pub fn assert_failed_with(&self, needle: &str) {
        let failures = &self.env.record.failures;
        assert!(
            failures.iter().any(|f| f.contains(needle)),
            "no failure mentions {needle:?}: {failures:?}"
        );
    }

    /// The blackboard entry `key`, when it holds a `T`.
    pub fn entry<T: std::any::Any + Clone>(&self, key: &str) -> Option<T> {
        self.tree.blackboard().get_by_key::<T>(key).cloned()
    }

    /// Ticks until the tree fails (at most `max_s`), which it must do with a
    /// recorded failure that mentions `needle`, leaving the base stopped.
    pub fn run_to_stopped_failure(&mut self, max_s: f64, needle: &str) {
        self.run_to(max_s, Status::Failure, needle);
        self.assert_failed_with(needle);
        let last = self.last_cmd();
        assert!(
            last.is_none_or(|c| c.is_zero()),
            "{needle}: left at {last:?}"
        );
    }

    /// Sets the blackboard entry `key` (which the tree must declare).
    pub fn set_entry(&mut self, key: &str, value: &str) {
        assert!(
            self.tree
                .blackboard_mut()
                .set_by_key(key, value.to_string()),
            "no blackboard entry {key}"
        );
    }

    /// Ticks until `pred` holds (checked after each tick) or `max_s` passed.
    pub fn run_until(&mut self, max_s: f64, mut pred: impl FnMut(&Scene) -> bool) -> bool {
        let end = self.now() + max_s;
        while self.now() < end {
            if let TickOutcome::Finished(_) = self.tick() {
                return pred(self);
            }
            if pred(self) {
                return true;
            }
        }
        false
    }

    /// Ticks (at most `max_ticks`) until the tree ends, which must be a
    /// failure (the timeout halting the primitive): the time of the tick
    /// that ended it. `what` names the scene in failures.
    pub fn run_until_halted(&mut self, max_ticks: usize, what: &str) -> f64 {
        for _ in 0..max_ticks {
            let t = self.now();
            if let TickOutcome::Finished(st) = self.tick() {
                assert_eq!(st, Status::Failure, "{what}");
                return t;
            }
        }
        panic!("{what}: the timeout never fired in {max_ticks} ticks");
    }

    /// The last command sent is a stop, sent by the tick at `t`.
    pub fn assert_stopped_at(&self, t: f64, what: &str) {
        let (at, last) = *self.env.robot.cmds.last().expect("a command was sent");
        assert!(
            last.is_zero() && (at - t).abs() < 1e-9,
            "{what}: {last:?} at {at}, halted {t}"
        );
    }

    /// The true pose.
    pub fn truth(&self) -> Pose2D {
        self.env.robot.sim.ground_truth().pose
    }

    /// The last command sent to the base.
    pub fn last_cmd(&self) -> Option<Twist> {
        self.env.robot.cmds.last().map(|c| c.1)
    }
}

/// Loads and builds a tree whose main root is `body`.
pub fn build_tree(body: &str) -> Tree<Env<Rec>> {
    let text = format!("trees:\n  main:\n{}", indent(body, 4));
    let reg = registry::<Rec>();
    let set = canopy_runtime::loader::load_str(Path::new("scene.yaml"), &text, &reg)
        .unwrap_or_else(|d| panic!("tree does not load: {d:?}\n{text}"));
    Tree::build(&set, &reg).unwrap_or_else(|e| panic!("tree does not build: {e}"))
}

/// The front of the controller loop, as YAML sequence items: explore until
/// a tag is seen (not turning, not in cooldown), approach it, map the
/// junction, decide, pre-enter.
pub const TO_THE_DECISION: &str = "\
- reactive_fallback:
    - sequence: [ { tag_recent: {} }, { base_not_turning: {} }, { cooldown_elapsed: {} } ]
    - wall_avoid: {}
- tag_approach: {}
- semantic_mapping: {}
- decide_next_action: {}
- pre_enter: {}
";

/// `yaml` with each line `<to the decision>` replaced by
/// [`TO_THE_DECISION`], indented as that line was.
pub fn with_decision_front(yaml: &str) -> String {
    yaml.lines()
        .map(|l| match l.trim_start() {
            "<to the decision>" => indent(TO_THE_DECISION, l.len() - l.trim_start().len()),
            _ => format!("{l}\n"),
        })
        .collect()
}

/// `s` with every line indented by `n` spaces.
pub fn indent(s: &str, n: usize) -> String {
    let pad = " ".repeat(n);
    s.lines().map(|l| format!("{pad}{l}\n")).collect::<String>()
}

/// Wraps an angle into (−π, π].
pub fn wrap(a: f64) -> f64 {
    canopy_nodes::primitives::wrap_angle(a)
}

/// A noise-free simulator of a world given as YAML text.
pub fn ideal_sim_of(yaml: &str) -> Sim {
    let world = canopy_sim::world::load_str("test-world.yaml", yaml)
        .unwrap_or_else(|d| panic!("test world does not load: {d:?}"));
    let cfg = SimConfig::ideal(&world);
    Sim::new(world, cfg)
}

/// The default mall, noise-free, with `grasp_fail` set and `seed`.
pub fn grasp_fail_sim(grasp_fail: f64, seed: u64) -> Sim {
    let world = builtin_world().expect("the built-in world loads");
    let mut cfg = SimConfig::ideal(&world).with_seed(seed);
    cfg.faults.grasp_fail = grasp_fail;
    Sim::new(world, cfg)
}

/// The default mall, noise-free but for `detection_miss` (the probability a
/// sign, icon or item is missed in a frame), with `seed`.
pub fn detection_miss_sim(miss: f64, seed: u64) -> Sim {
    let world = builtin_world().expect("the built-in world loads");
    let mut cfg = SimConfig::ideal(&world).with_seed(seed);
    cfg.faults.detection_miss = miss;
    Sim::new(world, cfg)
}
