//! Gated ROS skills as tree leaves, the way BehaviorTree.ROS wraps actions.
//!
//! `ros_gated_skill` drives an external ROS skill node through the
//! original stack's protocol (original-stack §1, docs/ros1.md): on start it
//! publishes the optional argument (latched, e.g. `["cafe"]` on
//! `/entering_store_target_label`) and then the gate (Int32 `1`, or a
//! String trigger such as the next action's direction on
//! `/activate_pre_entering`; latched like the original's). It succeeds on
//! the first message on the success topic *after* the gate went up whose
//! value is in `success_values` (`*`: any value the `result` port can
//! parse), fails on one in `failure_values`, and fails at `timeout`.
//! Values outside both lists are ignored (the original's approacher sends
//! 0 while not aligned, and only on change). Halting, success and failure
//! publish `gate_off` (nothing when empty: a String trigger has no off).
//!
//! `ros_topic_is` is the matching condition: the latest String on a topic,
//! not older than `max_age`, is one of `values` (e.g. `/wall_avoider_state`
//! is `FORWARD`).
//!
//! The leaves need only the runtime's leaf API, not the leaf library: the
//! blackboard types of the `action`, `result` and `side` ports come from
//! the caller through [`GatedTypes`] (the CLI passes canopy-nodes'
//! `NextAction` and `Direction`). Topics are connected when the leaf is
//! built if rosrust is initialised (so latched gates and success topics are
//! wired before the first tick), else at its first start (`canopy check`
//! builds trees without ROS).

use crate::contract;
use crate::msgs::std_msgs;
use canopy_runtime::registry::{in_port, out_port};
use canopy_runtime::{
    leaf_params, BbType, BuildError, Condition, ConditionLeaf, Ctx, InPort, Leaf, LeafConfig,
    LeafType, OutPort, PortSpec, Registry, Status,
};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// The blackboard types the gated leaves exchange with the rest of a tree.
pub trait GatedTypes: 'static {
    /// The next action (`left---cafe`).
    type Action: canopy_runtime::leaf::BbValue;
    /// A side (`left`/`right`).
    type Side: canopy_runtime::leaf::BbValue;
    const ACTION: BbType;
    const SIDE: BbType;
    /// (direction, target) labels of an action, for the templates.
    fn action_parts(a: &Self::Action) -> (String, String);
    /// An action from a topic value (`left---hamburger_store`).
    fn parse_action(s: &str) -> Option<Self::Action>;
    /// A side from a topic value.
    fn parse_side(s: &str) -> Option<Self::Side>;
}

/// The messages seen on one String/Int32 topic, numbered.
#[derive(Default)]
struct TopicLog {
    seq: u64,
    last: Option<(u64, String, f64)>,
    recent: std::collections::VecDeque<(u64, String)>,
}

type Shared<T> = Arc<Mutex<T>>;
type Links = (Option<Shared<TopicLog>>, Option<Shared<TopicLog>>);

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// One subscription and one publisher per (topic, type) in the process,
/// shared by every leaf that names it (rosrust allows one of each).
#[derive(Default)]
struct Hub {
    subs: HashMap<String, (Shared<TopicLog>, rosrust::Subscriber)>,
    int_pubs: HashMap<String, rosrust::Publisher<std_msgs::Int32>>,
    str_pubs: HashMap<String, rosrust::Publisher<std_msgs::String>>,
}

fn hub() -> &'static Mutex<Hub> {
    static HUB: OnceLock<Mutex<Hub>> = OnceLock::new();
    HUB.get_or_init(|| Mutex::new(Hub::default()))
}

canopy_runtime::param_choices! {
    /// The message type of a gate or result topic.
    pub enum MsgType {
        /// `std_msgs/Int32`.
        Int32 = "int32",
        /// `std_msgs/String`.
        Str = "string",
    }
}

fn subscribe(topic: &str, ty: MsgType) -> Result<Shared<TopicLog>, String> {
    let mut h = lock(hub());
    if let Some((log, _)) = h.subs.get(topic) {
        return Ok(log.clone());
    }
    let log: Shared<TopicLog> = Arc::default();
    let l2 = log.clone();
    let push = move |v: String| {
        let mut l = lock(&l2);
        l.seq += 1;
        let n = l.seq;
        l.last = Some((n, v.clone(), contract::secs(rosrust::now())));
        l.recent.push_back((n, v));
        if l.recent.len() > 64 {
            l.recent.pop_front();
        }
    };
    let sub = match ty {
        MsgType::Int32 => rosrust::subscribe(topic, 10, move |m: std_msgs::Int32| {
            push(m.data.to_string())
        }),
        MsgType::Str => rosrust::subscribe(topic, 10, move |m: std_msgs::String| push(m.data)),
    }
    .map_err(|e| format!("subscribe {topic}: {e}"))?;
    h.subs.insert(topic.to_string(), (log.clone(), sub));
    Ok(log)
}

fn send(topic: &str, ty: MsgType, value: &str) -> Result<(), String> {
    let mut h = lock(hub());
    match ty {
        MsgType::Int32 => {
            let v: i32 = value
                .trim()
                .parse()
                .map_err(|_| format!("`{value}` is not an Int32 for {topic}"))?;
            if !h.int_pubs.contains_key(topic) {
                let p = crate::robot::publisher::<std_msgs::Int32>(topic, true)
                    .map_err(|e| e.to_string())?;
                h.int_pubs.insert(topic.to_string(), p);
            }
            if let Some(p) = h.int_pubs.get(topic) {
                p.send(contract::int_msg(v)).map_err(|e| e.to_string())?;
            }
        }
        MsgType::Str => {
            if !h.str_pubs.contains_key(topic) {
                let p = crate::robot::publisher::<std_msgs::String>(topic, true)
                    .map_err(|e| e.to_string())?;
                h.str_pubs.insert(topic.to_string(), p);
            }
            if let Some(p) = h.str_pubs.get(topic) {
                p.send(contract::string_msg(value))
                    .map_err(|e| e.to_string())?;
            }
        }
    }
    Ok(())
}

fn advertise(topic: &str, ty: MsgType) -> Result<(), String> {
    let mut h = lock(hub());
    match ty {
        MsgType::Int32 if !h.int_pubs.contains_key(topic) => {
            let p = crate::robot::publisher::<std_msgs::Int32>(topic, true)
                .map_err(|e| e.to_string())?;
            h.int_pubs.insert(topic.to_string(), p);
        }
        MsgType::Str if !h.str_pubs.contains_key(topic) => {
            let p = crate::robot::publisher::<std_msgs::String>(topic, true)
                .map_err(|e| e.to_string())?;
            h.str_pubs.insert(topic.to_string(), p);
        }
        _ => {}
    }
    Ok(())
}

fn list(s: &str) -> Vec<String> {
    s.split(',')
        .map(|v| v.trim().to_string())
        .filter(|v| !v.is_empty())
        .collect()
}

leaf_params! {
    /// Parameters of `ros_gated_skill`.
    pub struct GatedParams {
        /// the skill's gate topic, e.g. /activate_entering_store
        pub gate_topic: String = required;
        /// message type of the gate (std_msgs/Int32 or String)
        pub gate_type: MsgType = (MsgType::Int32);
        /// value that starts the skill; $direction and $target come from the action port
        pub gate_on: String = "1";
        /// value that stops it (published when halted or done; empty: none)
        pub gate_off: String = "0";
        /// optional String argument topic, published (latched) before the gate, e.g. /entering_store_target_label
        pub arg_topic: String = "";
        /// the argument; $direction and $target come from the action port, e.g. ["$target"]
        pub arg_value: String = "";
        /// the skill's result topic (empty: the skill runs until halted, or for `duration`)
        pub success_topic: String = "";
        /// message type of the result topic
        pub success_type: MsgType = (MsgType::Int32);
        /// comma-separated values that mean success (`*`: any value the result port parses)
        pub success_values: String = "1";
        /// comma-separated values that mean failure (others are ignored)
        pub failure_values: String = "";
        /// optional String topic whose latest value since the gate goes to the side port, e.g. /previous_turn_direction
        pub side_topic: String = "";
        /// lower the gate after this many seconds while still waiting for the result (0: keep it up)
        pub gate_duration: f64 = 0.0, 0.0..=3600.0;
        /// without a success topic: succeed after this many seconds (0: run until halted)
        pub duration: f64 = 0.0, 0.0..=3600.0;
        /// fail when no result came in this many seconds
        pub timeout: f64 = 60.0, 0.01..=86400.0;
    }
}

struct Params {
    gate_topic: String,
    gate_type: MsgType,
    gate_on: String,
    gate_off: String,
    arg_topic: String,
    arg_value: String,
    success_topic: String,
    success_type: MsgType,
    success: Vec<String>,
    failure: Vec<String>,
    side_topic: String,
    gate_duration: f64,
    duration: f64,
    timeout: f64,
}

/// `ros_gated_skill`.
pub struct RosGatedSkill<T: GatedTypes> {
    p: Params,
    action: InPort<T::Action>,
    result: OutPort<T::Action>,
    side: OutPort<T::Side>,
    /// (success topic, side topic) logs, once connected.
    connected: Option<Links>,
    started: f64,
    baseline: u64,
    side_baseline: u64,
    gate_up: bool,
}

impl<T: GatedTypes, C: 'static> LeafType<C> for RosGatedSkill<T> {
    type Params = GatedParams;
    const NAME: &'static str = "ros_gated_skill";
    const DOC: &'static str = "Drive an external ROS skill node: publish its gate (and argument), succeed or fail on its success topic, gate off when halted";

    fn ports() -> Vec<PortSpec> {
        vec![
            in_port(
                "action",
                T::ACTION,
                None,
                "the next action, for the $direction/$target templates",
            ),
            out_port(
                "result",
                T::ACTION,
                None,
                "the result message parsed as a next action (with success_values: \"*\")",
            ),
            out_port("side", T::SIDE, None, "the side read on side_topic"),
        ]
    }

    fn build(g: GatedParams, cfg: &LeafConfig) -> Result<Self, BuildError> {
        let p = Params {
            gate_topic: g.gate_topic,
            gate_type: g.gate_type,
            gate_on: g.gate_on,
            gate_off: g.gate_off,
            arg_topic: g.arg_topic,
            arg_value: g.arg_value,
            success_topic: g.success_topic,
            success_type: g.success_type,
            success: list(&g.success_values),
            failure: list(&g.failure_values),
            side_topic: g.side_topic,
            gate_duration: g.gate_duration,
            duration: g.duration,
            timeout: g.timeout,
        };
        let bad = |param: &str, message: String| BuildError::Param {
            path: cfg.path.clone(),
            param: param.to_string(),
            message,
        };
        for (name, t) in [
            ("gate_topic", &p.gate_topic),
            ("arg_topic", &p.arg_topic),
            ("success_topic", &p.success_topic),
            ("side_topic", &p.side_topic),
        ] {
            let named = t.starts_with('/')
                || t.starts_with('~')
                || t.chars().next().is_some_and(|c| c.is_ascii_alphabetic());
            if !t.is_empty() && !named {
                return Err(bad(name, format!("`{t}` is not a ROS topic name")));
            }
        }
        if p.gate_topic.is_empty() {
            return Err(bad("gate_topic", "must name a topic".into()));
        }
        if p.gate_type == MsgType::Int32 {
            for (name, v) in [("gate_on", &p.gate_on), ("gate_off", &p.gate_off)] {
                if !v.is_empty() && v.trim().parse::<i32>().is_err() {
                    return Err(bad(
                        name,
                        format!("`{v}` is not an Int32 (gate_type is int32)"),
                    ));
                }
            }
        }
        if !p.success_topic.is_empty() && p.success.is_empty() {
            return Err(bad("success_values", "must list at least one value".into()));
        }
        let mut leaf = RosGatedSkill {
            p,
            action: cfg.input("action")?,
            result: cfg.output("result")?,
            side: cfg.output("side")?,
            connected: None,
            started: 0.0,
            baseline: 0,
            side_baseline: 0,
            gate_up: false,
        };
        if rosrust::is_initialized() {
            leaf.connect().map_err(|m| bad("gate_topic", m))?;
        }
        Ok(leaf)
    }
}

impl<T: GatedTypes> RosGatedSkill<T> {
    fn connect(&mut self) -> Result<(), String> {
        if self.connected.is_some() {
            return Ok(());
        }
        advertise(&self.p.gate_topic, self.p.gate_type)?;
        if !self.p.arg_topic.is_empty() {
            advertise(&self.p.arg_topic, MsgType::Str)?;
        }
        let success = if self.p.success_topic.is_empty() {
            None
        } else {
            Some(subscribe(&self.p.success_topic, self.p.success_type)?)
        };
        let side = if self.p.side_topic.is_empty() {
            None
        } else {
            Some(subscribe(&self.p.side_topic, MsgType::Str)?)
        };
        self.connected = Some((success, side));
        Ok(())
    }

    fn fill(&self, template: &str, a: Option<&T::Action>) -> String {
        let (d, t) = a.map(T::action_parts).unwrap_or_default();
        template.replace("$direction", &d).replace("$target", &t)
    }

    fn lower<C>(&mut self, ctx: &mut Ctx<'_, C>) {
        if self.gate_up && !self.p.gate_off.is_empty() {
            if let Err(e) = send(&self.p.gate_topic, self.p.gate_type, &self.p.gate_off) {
                ctx.fail(format!("gate off on {}: {e}", self.p.gate_topic));
            }
        }
        self.gate_up = false;
    }
}

fn seq_of(log: &Option<Shared<TopicLog>>) -> u64 {
    log.as_ref().map_or(0, |l| lock(l).seq)
}

impl<T: GatedTypes, C> Leaf<C> for RosGatedSkill<T> {
    fn on_start(&mut self, ctx: &mut Ctx<'_, C>) -> Status {
        if let Err(e) = self.connect() {
            ctx.fail(e);
            return Status::Failure;
        }
        let (success, side) = self.connected.clone().unwrap_or_default();
        self.baseline = seq_of(&success);
        self.side_baseline = seq_of(&side);
        self.started = ctx.now();
        let action = ctx.get(&self.action).cloned();
        if !self.p.arg_topic.is_empty() {
            let v = self.fill(&self.p.arg_value, action.as_ref());
            if let Err(e) = send(&self.p.arg_topic, MsgType::Str, &v) {
                ctx.fail(e);
                return Status::Failure;
            }
        }
        let on = self.fill(&self.p.gate_on, action.as_ref());
        if on.trim().is_empty() {
            return Status::Failure;
        }
        if let Err(e) = send(&self.p.gate_topic, self.p.gate_type, &on) {
            ctx.fail(e);
            return Status::Failure;
        }
        self.gate_up = true;
        self.on_running(ctx)
    }

    fn on_running(&mut self, ctx: &mut Ctx<'_, C>) -> Status {
        let elapsed = ctx.now() - self.started;
        let (success, side) = self.connected.clone().unwrap_or_default();
        if let Some(l) = &side {
            let l = lock(l);
            if let Some((n, v, _)) = &l.last {
                if *n > self.side_baseline {
                    if let Some(s) = T::parse_side(v.trim()) {
                        ctx.set(&self.side, s);
                    }
                }
            }
        }
        let Some(log) = success else {
            if self.p.duration > 0.0 && elapsed >= self.p.duration {
                self.lower(ctx);
                return Status::Success;
            }
            return Status::Running;
        };
        let news: Vec<(u64, String)> = {
            let l = lock(&log);
            l.recent
                .iter()
                .filter(|(n, _)| *n > self.baseline)
                .cloned()
                .collect()
        };
        for (n, v) in news {
            self.baseline = n;
            let v = v.trim();
            if self.p.failure.iter().any(|f| f == v) {
                self.lower(ctx);
                return Status::Failure;
            }
            let any = self.p.success.iter().any(|s| s == "*");
            if any || self.p.success.iter().any(|s| s == v) {
                if self.result.is_bound() {
                    match T::parse_action(v) {
                        Some(a) => ctx.set(&self.result, a),
                        // An out-of-contract result (unknown action) is skipped.
                        None if any => continue,
                        None => {}
                    }
                }
                self.lower(ctx);
                return Status::Success;
            }
        }
        if self.p.gate_duration > 0.0 && elapsed >= self.p.gate_duration && self.gate_up {
            self.lower(ctx);
        }
        if elapsed >= self.p.timeout {
            self.lower(ctx);
            return Status::Failure;
        }
        Status::Running
    }

    fn on_halted(&mut self, ctx: &mut Ctx<'_, C>) {
        self.lower(ctx);
    }
}

leaf_params! {
    /// Parameters of `ros_topic_is`.
    pub struct TopicIsParams {
        /// a std_msgs/String topic, e.g. /wall_avoider_state
        pub topic: String = required;
        /// comma-separated accepted values, e.g. FORWARD
        pub values: String = required;
        /// the value must be this fresh, s (ROS time)
        pub max_age: f64 = 1.0, 0.0..=3600.0;
    }
}

/// `ros_topic_is`.
pub struct RosTopicIs {
    topic: String,
    values: Vec<String>,
    max_age: f64,
    log: Option<Shared<TopicLog>>,
}

impl<C> Condition<C> for RosTopicIs {
    type Params = TopicIsParams;
    const NAME: &'static str = "ros_topic_is";
    const DOC: &'static str = "Success when the latest String on a ROS topic is one of `values` and not older than `max_age`";

    fn build(p: TopicIsParams, cfg: &LeafConfig) -> Result<Self, BuildError> {
        let mut leaf = RosTopicIs {
            topic: p.topic,
            values: list(&p.values),
            max_age: p.max_age,
            log: None,
        };
        if rosrust::is_initialized() {
            leaf.log = Some(subscribe(&leaf.topic, MsgType::Str).map_err(|message| {
                BuildError::Param {
                    path: cfg.path.clone(),
                    param: "topic".into(),
                    message,
                }
            })?);
        }
        Ok(leaf)
    }

    fn check(&mut self, ctx: &mut Ctx<'_, C>) -> bool {
        if self.log.is_none() {
            match subscribe(&self.topic, MsgType::Str) {
                Ok(l) => self.log = Some(l),
                Err(e) => {
                    ctx.fail(e);
                    return false;
                }
            }
        }
        let Some(l) = &self.log else {
            return false;
        };
        let now = contract::secs(rosrust::now());
        lock(l).last.as_ref().is_some_and(|(_, v, at)| {
            now - at <= self.max_age && self.values.iter().any(|x| x == v.trim())
        })
    }
}

/// Registers `ros_gated_skill` and `ros_topic_is` into a registry over any
/// context.
pub fn register<T: GatedTypes, C: 'static>(reg: &mut Registry<C>) {
    reg.add::<RosGatedSkill<T>>();
    reg.add::<ConditionLeaf<RosTopicIs>>();
}
