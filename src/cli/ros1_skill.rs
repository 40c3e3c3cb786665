//! `canopy ros1 skill NAME`: one of canopy's primitives as a gated ROS node
//! speaking the original skill node's gate and success topics
//! (original-stack §1), so each of the authors' Python skill nodes can be
//! replaced alone, or all of them with canopy's gated MainController
//! (`trees/ros1/main_controller_gated.yaml`) on top.
//!
//! Each skill is a one-leaf tree of canopy-nodes' leaf over [`RosRobot`];
//! private parameters override the leaf's parameters as under
//! `canopy ros1 run` (`_wall_avoid/forward_speed:=0.3`). A rising gate (or a
//! trigger) starts the leaf, gate 0 halts it (the base stops), the result
//! goes out on the success topic, and the node waits for the next gate.
//! Unlike the original nodes, failures are reported (`failed`) where the
//! success topic is a String.

use super::run::{registry, InputBudget};
use super::{fail2, fail2_diags};
use canopy_bridge_ros1::config::{apply_tree_overrides, split_params};
use canopy_bridge_ros1::lockstep::{Wake, EPS};
use canopy_bridge_ros1::msgs::std_msgs;
use canopy_bridge_ros1::robot::publisher;
use canopy_bridge_ros1::{contract, node, BridgeConfig, RosRobot};
use canopy_nodes::domain::{Direction, NextAction, StoreType, Target};
use canopy_nodes::env::{Env, Owner};
use canopy_nodes::types::WallState;
use canopy_runtime::exec::{TickOutcome, Tree};
use canopy_runtime::Status;
use clap::{Args, ValueEnum};
use std::collections::VecDeque;
use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// The skills, named as the original's nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Skill {
    /// wall_avoid on /activate_wall_avoider; /wall_avoider_state at 10 Hz.
    WallAvoider,
    /// tag_approach on /activate_apriltag_approacher → /successful_mark 1 (0 on failure).
    ApriltagApproacher,
    /// semantic_mapping + the rule decision on /detecting_sign 1 →
    /// /semantic_mapping_entries and /next_controller_action (mapper and decision maker).
    SemanticMapping,
    /// pre_enter on the /activate_pre_entering trigger → /pre_entering_finished.
    PreEntering,
    /// enter_store on /activate_entering_store with /entering_store_target_label →
    /// /previous_turn_direction and /successful_mark_entering_store.
    EnteringStore,
    /// grasp on /activate_object_approaching_grasping_node → /multi_object_task_success 1.
    ObjectGrasping,
    /// pickup on /activate_object_pickup (terminal; no success topic, as the original).
    ObjectPickup,
}

/// Run one of canopy's primitives as a gated ROS skill node.
#[derive(Args, Debug)]
#[command(after_help = "\
Examples:
  canopy ros1 skill wall-avoider
  canopy ros1 skill entering-store _enter_store/side_speed:=0.2
  canopy ros1 skill object-grasping --order '2 hamburgers'

It acts on a gate (and, on real time, on every input: _tick_on_input:=false
for periodic ticks only) as it arrives, and ticks at --rate between.

Exit codes: 0 stopped by a signal, 2 bad input or no ROS master.")]
pub struct Cmd {
    /// Which skill.
    #[arg(value_enum)]
    pub skill: Skill,
    /// The order (object-grasping, semantic-mapping) [default: /input_order_list].
    #[arg(long, value_name = "TEXT")]
    pub order: Option<String>,
    /// The shared order file (original `target_object_grasping.json` format):
    /// read when the gate rises, written by object-grasping when it finishes,
    /// so the decision maker sees what the grasping node collected.
    #[arg(long, value_name = "FILE")]
    pub order_file: Option<std::path::PathBuf>,
    /// Tick rate, Hz.
    #[arg(long, value_name = "HZ", default_value_t = 20.0)]
    pub rate: f64,
    /// ROS arguments: remappings (from:=to), _param:=value, __name:=NAME.
    #[arg(
        value_name = "ROS_ARGS",
        trailing_var_arg = true,
        allow_hyphen_values = true
    )]
    pub ros_args: Vec<String>,
}

struct Proto {
    node: &'static str,
    tree: &'static str,
    gate: &'static str,
    /// The gate is a String trigger (a direction), not Int32.
    string_gate: bool,
    success: &'static str,
    string_success: bool,
}

fn proto(s: Skill) -> Proto {
    let p = |node, tree, gate, string_gate, success, string_success| Proto {
        node,
        tree,
        gate,
        string_gate,
        success,
        string_success,
    };
    match s {
        Skill::WallAvoider => p("wall_avoider", "wall_avoid: { state: \"{wall_state}\" }", "/activate_wall_avoider", false, "", false),
        Skill::ApriltagApproacher => p("apriltag_approacher", "tag_approach: { target_distance: 0.32, timeout: 0.5 }", "/activate_apriltag_approacher", false, "/successful_mark", false),
        Skill::SemanticMapping => p(
            "semantic_mapper",
            "sequence: [ { semantic_mapping: { max_duration: 3.0 } }, { decide_next_action: { policy: rule, action: \"{next_action}\" } } ]",
            "/detecting_sign",
            false,
            "/next_controller_action",
            true,
        ),
        Skill::PreEntering => p("pre_entering", "pre_enter: { action: \"{next_action}\" }", "/activate_pre_entering", true, "/pre_entering_finished", true),
        Skill::EnteringStore => p(
            "entering_store",
            "enter_store: { action: \"{next_action}\", side: \"{store_side}\" }",
            "/activate_entering_store",
            false,
            "/successful_mark_entering_store",
            true,
        ),
        Skill::ObjectGrasping => p("object_grasping", "grasp: { timeout: 120 }", "/activate_object_approaching_grasping_node", false, "/multi_object_task_success", false),
        Skill::ObjectPickup => p("object_pickup", "pickup: {}", "/activate_object_pickup", false, "", false),
    }
}

fn wall_label(s: WallState) -> &'static str {
    match s {
        WallState::Forward => "FORWARD",
        WallState::FirstTurn => "FIRST_TURN",
        WallState::SecondTurn | WallState::ThirdTurn => "SECOND_TURN",
    }
}

/// Messages of one topic, as text, in arrival order.
type Queue = Arc<Mutex<VecDeque<String>>>;

/// Subscribes `topic` into a queue; every message wakes the loop as an
/// input.
fn queue<T: rosrust::Message, F>(
    topic: &'static str,
    wake: &Arc<Wake>,
    f: F,
) -> Result<(Queue, rosrust::Subscriber), String>
where
    F: Fn(T) -> String + Send + 'static,
{
    let q: Arc<Mutex<VecDeque<String>>> = Arc::default();
    let (q2, w) = (q.clone(), wake.clone());
    let sub = rosrust::subscribe(topic, 10, move |m: T| {
        q2.lock().unwrap_or_else(|p| p.into_inner()).push_back(f(m));
        w.input();
    })
    .map_err(|e| format!("subscribe {topic}: {e}"))?;
    Ok((q, sub))
}

fn drain(q: &Queue) -> Vec<String> {
    q.lock()
        .unwrap_or_else(|p| p.into_inner())
        .drain(..)
        .collect()
}

/// The store label list (`["cafe"]`) as a target.
fn label_target(s: &str) -> Option<Target> {
    let v: Vec<String> = serde_json::from_str(s).ok()?;
    let l = v.first()?.trim().to_lowercase();
    StoreType::ALL
        .iter()
        .find(|t| t.label() == l)
        .map(|t| Target::Store(*t))
}

/// The skill's side of the original protocol: the gate and label queues
/// it reads, the topics it answers on.
struct Io {
    gate_q: Queue,
    label_q: Option<Queue>,
    out_int: Option<rosrust::Publisher<std_msgs::Int32>>,
    out_str: Option<rosrust::Publisher<std_msgs::String>>,
    side_pub: Option<rosrust::Publisher<std_msgs::String>>,
    wa_pub: Option<rosrust::Publisher<std_msgs::String>>,
    entries_pub: Option<rosrust::Publisher<std_msgs::String>>,
    _subs: Vec<rosrust::Subscriber>,
}

fn io(skill: Skill, pr: &Proto, wake: &Arc<Wake>) -> Result<Io, String> {
    let (gate_q, gs) = if pr.string_gate {
        queue(pr.gate, wake, |m: std_msgs::String| m.data)?
    } else {
        queue(pr.gate, wake, |m: std_msgs::Int32| m.data.to_string())?
    };
    let mut subs = vec![gs];
    let label_q = if skill == Skill::EnteringStore {
        let (q, s) = queue(
            "/entering_store_target_label",
            wake,
            |m: std_msgs::String| m.data,
        )?;
        subs.push(s);
        Some(q)
    } else {
        None
    };
    // Outputs of the protocol (latched as the original's, except the
    // approacher's mark and the state stream).
    let latched = !matches!(skill, Skill::ApriltagApproacher);
    let out_int = if pr.success.is_empty() || pr.string_success {
        None
    } else {
        publisher::<std_msgs::Int32>(pr.success, latched).ok()
    };
    let out_str = if pr.string_success && !pr.success.is_empty() {
        publisher::<std_msgs::String>(pr.success, skill != Skill::SemanticMapping).ok()
    } else {
        None
    };
    let side_pub = (skill == Skill::EnteringStore)
        .then(|| publisher::<std_msgs::String>("/previous_turn_direction", true).ok())
        .flatten();
    let wa_pub = (skill == Skill::WallAvoider)
        .then(|| publisher::<std_msgs::String>("/wall_avoider_state", false).ok())
        .flatten();
    let entries_pub = (skill == Skill::SemanticMapping)
        .then(|| publisher::<std_msgs::String>("/semantic_mapping_entries", true).ok())
        .flatten();
    Ok(Io {
        gate_q,
        label_q,
        out_int,
        out_str,
        side_pub,
        wa_pub,
        entries_pub,
        _subs: subs,
    })
}

/// A skill node between ticks.
struct Node {
    cmd: Cmd,
    pr: Proto,
    tree: Tree<Env<RosRobot>>,
    env: Env<RosRobot>,
    owner: Owner,
    io: Io,
    running: bool,
    target: Option<Target>,
    last_state: f64,
}

pub fn run(cmd: Cmd) -> ExitCode {
    let (mut n, stop, on_input) = match start(cmd) {
        Ok(x) => x,
        Err(code) => return code,
    };
    eprintln!(
        "canopy ros1 skill {}: waiting on {}{}",
        n.pr.node,
        n.pr.gate,
        if on_input { " (ticks on input)" } else { "" }
    );
    // Periodic passes at --rate on ROS time; with tick on input (default on
    // real time) a message is acted on as it arrives, as under `ros1 run`.
    let period = 1.0 / n.cmd.rate;
    let sim_time = node::use_sim_time();
    let mut next = n.env.robot.ros_now();
    let mut inputs_seen = n.env.robot.events().inputs;
    let mut budget = InputBudget::new();
    while !node::should_stop(&stop) {
        let ev = n.env.robot.events();
        let now = n.env.robot.ros_now();
        let due = now + EPS >= next;
        let input = on_input && ev.inputs != inputs_seen;
        let input_at = if input { budget.ready_at() } else { None };
        if !(due || input && input_at.is_none()) {
            super::run::wait_for_tick(&n.env.robot, ev, next - now, sim_time, input_at);
            continue;
        }
        inputs_seen = ev.inputs;
        if due {
            next = (next + period).max(now);
        } else {
            budget.spend();
        }
        n.pass(now);
    }
    let now = n.env.robot.ros_now();
    let _ = n.tree.halt_all(&mut n.env, now);
    n.env.robot_mut(&n.owner).stop_now();
    std::thread::sleep(Duration::from_millis(100));
    ExitCode::SUCCESS
}

/// Checks the command, builds the one-leaf tree with the private
/// parameters, connects (exit 2 on anything bad). (node, stop flag,
/// whether it ticks on input)
fn start(cmd: Cmd) -> Result<(Node, Arc<std::sync::atomic::AtomicBool>, bool), ExitCode> {
    if let Some(a) = cmd.ros_args.iter().find(|a| !a.contains(":=")) {
        return Err(fail2(format!(
            "unexpected argument `{a}` (ROS arguments have the form from:=to or _param:=value)"
        )));
    }
    if !(cmd.rate.is_finite() && cmd.rate > 0.0 && cmd.rate <= 1000.0) {
        return Err(fail2(format!(
            "--rate must be in (0, 1000] Hz, got {}",
            cmd.rate
        )));
    }
    let order = match cmd
        .order
        .as_deref()
        .map(canopy_nodes::order::parse_order_text)
    {
        None => None,
        Some(Ok(p)) => Some(p.order),
        Some(Err(e)) => return Err(fail2(format!("--order: {e}"))),
    };
    let pr = proto(cmd.skill);
    let reg = registry();
    let src = format!(
        "main_tree: {0}\ntrees:\n  {0}:\n    {1}\n",
        pr.node, pr.tree
    );
    let mut set = canopy_runtime::loader::load_str(std::path::Path::new("<skill>"), &src, &reg)
        .map_err(|d| fail2_diags(&d))?;
    node::init(pr.node).map_err(fail2)?;
    let stop = node::stop_flag().map_err(fail2)?;
    let params = node::private_params().map_err(fail2)?;
    let (mut bcfg, overrides): (BridgeConfig, _) = split_params(&params)
        .map_err(|errs| fail2(canopy_bridge_ros1::BridgeError::Params(errs)))?;
    bcfg.start_active = true;
    apply_tree_overrides(&mut set, &reg, &overrides).map_err(|errs| fail2_diags(&errs))?;
    let tree =
        Tree::build(&set, &reg).map_err(|e| fail2(format!("cannot build the skill: {e}")))?;
    node::wait_for_clock(&stop, Duration::from_secs(30)).map_err(fail2)?;
    let on_input = bcfg.tick_on_input.unwrap_or(!node::use_sim_time());
    let robot = RosRobot::connect(bcfg).map_err(fail2)?;
    let io = io(cmd.skill, &pr, &robot.waker()).map_err(fail2)?;
    let (mut env, owner) = Env::with_owner(robot);
    if let Some(o) = order {
        env.mission.order.set(o);
    }
    let n = Node {
        cmd,
        pr,
        tree,
        env,
        owner,
        io,
        running: false,
        target: None,
        last_state: f64::NEG_INFINITY,
    };
    Ok((n, stop, on_input))
}

impl Node {
    /// One pass at ROS time `now`: what arrived, the gate, the state
    /// stream, and a tick while the skill runs.
    fn pass(&mut self, now: f64) {
        self.env.robot_mut(&self.owner).sync(now);
        while let Some(t) = self.env.robot.take_order_text() {
            if let Ok(p) = canopy_nodes::order::parse_order_text(&t) {
                self.env.mission.order.set(p.order);
            }
        }
        if let Some(q) = &self.io.label_q {
            for l in drain(q) {
                match label_target(&l) {
                    Some(t) => self.target = Some(t),
                    None => eprintln!(
                        "warning: malformed message on /entering_store_target_label: `{l}`"
                    ),
                }
            }
        }
        for g in drain(&self.io.gate_q) {
            self.gate(&g.trim().to_lowercase(), now);
        }
        if let Some(p) = &self.io.wa_pub {
            if now - self.last_state >= 0.1 {
                self.last_state = now;
                let s = self
                    .tree
                    .blackboard()
                    .get_by_key::<WallState>("wall_state")
                    .copied()
                    .unwrap_or_default();
                let _ = p.send(contract::string_msg(wall_label(s)));
            }
        }
        if !self.running {
            return;
        }
        let out = self.tree.tick(&mut self.env, now);
        self.env.robot.ticked();
        let status = match out {
            Ok(TickOutcome::Finished(s)) | Ok(TickOutcome::Restarting(s)) => s,
            Ok(_) => return,
            Err(e) => {
                eprintln!("warning: {}: {e}", self.pr.node);
                Status::Failure
            }
        };
        self.report(status == Status::Success);
        let _ = self.tree.halt_all(&mut self.env, now);
        self.env.robot_mut(&self.owner).stop_now();
        self.running = false;
    }

    /// One gate message (lower-cased).
    fn gate(&mut self, g: &str, now: f64) {
        let pr = &self.pr;
        if pr.string_gate {
            // A direction trigger; ignored while busy, as the original.
            let Some(d) = Direction::from_label(g) else {
                eprintln!("warning: malformed message on {}: `{g}`", pr.gate);
                return;
            };
            if !self.running {
                let a = NextAction {
                    direction: d,
                    target: Target::Continue,
                };
                self.tree.blackboard_mut().set_by_key("next_action", a);
                self.running = true;
            }
        } else if g == "1" {
            if self.running {
                return;
            }
            if let Some(f) = self.cmd.order_file.as_deref().filter(|f| f.exists()) {
                match canopy_nodes::order::read_order_file(f) {
                    Ok(o) if self.env.mission.order.requested.is_some() => {
                        self.env.mission.order.remaining = o
                    }
                    Ok(o) => self.env.mission.order.set(o),
                    Err(e) => eprintln!("warning: order file: {e}"),
                }
            }
            if self.cmd.skill == Skill::EnteringStore {
                let Some(t) = self.target else {
                    eprintln!(
                        "warning: {} 1 without a /entering_store_target_label",
                        pr.gate
                    );
                    return;
                };
                let a = NextAction {
                    direction: Direction::Straight,
                    target: t,
                };
                self.tree.blackboard_mut().set_by_key("next_action", a);
            }
            self.running = true;
        } else if self.running && self.cmd.skill != Skill::SemanticMapping {
            // Gate 0: stop (the mapper finishes its window instead).
            let _ = self.tree.halt_all(&mut self.env, now);
            self.env.robot_mut(&self.owner).stop_now();
            self.running = false;
        }
    }

    /// The result on the original's topics.
    fn report(&self, ok: bool) {
        let (io, env, bb) = (&self.io, &self.env, self.tree.blackboard());
        match self.cmd.skill {
            Skill::SemanticMapping => {
                if ok {
                    if let (Some(p), Some(j)) = (
                        &io.entries_pub,
                        env.mission
                            .current_junction
                            .as_deref()
                            .and_then(|n| env.mission.map.get(n)),
                    ) {
                        if let Ok(t) = serde_json::to_string(j) {
                            let _ = p.send(contract::string_msg(t));
                        }
                    }
                    if let (Some(p), Some(a)) =
                        (&io.out_str, bb.get_by_key::<NextAction>("next_action"))
                    {
                        let _ = p.send(contract::string_msg(a.to_string()));
                    }
                }
            }
            Skill::EnteringStore => {
                if ok {
                    if let (Some(p), Some(d)) =
                        (&io.side_pub, bb.get_by_key::<Direction>("store_side"))
                    {
                        let _ = p.send(contract::string_msg(d.label()));
                    }
                }
                if let Some(p) = &io.out_str {
                    let _ = p.send(contract::string_msg(if ok { "success" } else { "failed" }));
                }
            }
            _ => {
                if let Some(p) = &io.out_str {
                    let _ = p.send(contract::string_msg(if ok { "success" } else { "failed" }));
                }
                if let Some(p) = &io.out_int {
                    let _ = p.send(contract::int_msg(ok as i32));
                }
            }
        }
        if self.cmd.skill == Skill::ObjectGrasping {
            if let Some(f) = &self.cmd.order_file {
                if let Err(e) =
                    canopy_nodes::order::write_order_file(f, &env.mission.order.remaining)
                {
                    eprintln!("warning: order file: {e}");
                }
            }
        }
    }
}
