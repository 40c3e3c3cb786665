//! `canopy ros1 run`: a mission tree (by default the whole MainController
//! and every skill) as one ROS node over [`RosRobot`].
//!
//! The loop ticks the tree at `--rate` on ROS time (sim time under
//! `/use_sim_time`: a simulator publishing `/clock` faster than real time
//! runs it faster). Nothing is ticked while the main gate
//! (`/activate_main_controller`) is 0; 0 halts every leaf and sends one
//! zero Twist; 1 restarts the tree from the top. SIGINT/SIGTERM halt the
//! tree, send a zero Twist, write the run files and exit 0.
//!
//! Private parameters override tree parameters (`~wall_avoid/forward_speed`
//! for every `wall_avoid`, `~NODE_NAME/PARAM` for one node), checked with
//! the tree file's rules; a bad one exits 2 before anything moves.

use super::{fail2, fail2_diags};
use crate::cli::run::TreeArgs;
use crate::mission::config::{shipped, DEFAULT_TREE};
use crate::mission::PolicyChoice;
use canopy_bridge_ros1::config::{apply_tree_overrides, split_params};
use canopy_bridge_ros1::outputs::{JunctionMarker, Outputs};
use canopy_bridge_ros1::{contract, gated, node, RosRobot};
use canopy_nodes::domain::{Direction, Item, NextAction, Order};
use canopy_nodes::env::{Env, Owner};
use canopy_nodes::llm::{LlmClient, LlmConfig, LlmSettings};
use canopy_nodes::semantic_map::SemanticMap;
use canopy_port::Robot;
use canopy_runtime::exec::{TickOutcome, TraceMeta, Tree};
use canopy_runtime::trace::writer::JsonlWriter;
use canopy_runtime::{Registry, Status};
use clap::Args;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Run a mission tree as one ROS node.
#[derive(Args, Debug)]
#[command(after_help = "\
Examples:
  canopy ros1 run --order '3 hamburgers and 1 medicine' --out runs/ros1
  canopy ros1 run --tree trees/ros1/main_controller_gated.yaml
  canopy ros1 run /cmd_vel:=/nexus/cmd_vel _wall_avoid/forward_speed:=0.3 _start_active:=true
  canopy ros1 run --set approach/tag_approach.timeout=30 _tick_on_input:=false

The node waits for /activate_main_controller 1 (or _start_active:=true) and,
without --order, for a text on /input_order_list.

Exit codes: 0 the tree succeeded or a signal stopped the node, 1 the tree
failed, 2 bad input (tree, parameters, arguments) or no ROS master.")]
pub struct Cmd {
    /// The tree, --set, the policy and the map, as for `canopy run`; the
    /// private ROS parameters override the tree after --set.
    #[command(flatten)]
    pub tree_args: TreeArgs,
    /// The order text [default: the first /input_order_list message].
    #[arg(long, value_name = "TEXT")]
    pub order: Option<String>,
    /// Tick rate, Hz.
    #[arg(long, value_name = "HZ", default_value_t = 20.0)]
    pub rate: f64,
    /// Run directory [default: runs/ros1-<timestamp>/].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Bound on ROS time since the gate opened, s.
    #[arg(long, value_name = "S", default_value_t = 1800.0)]
    pub max_time: f64,
    /// Do not write trace.jsonl.
    #[arg(long)]
    pub no_trace: bool,
    /// No progress lines on stderr.
    #[arg(long, short)]
    pub quiet: bool,
    #[command(flatten)]
    pub pixels: super::detect::RunPixels,
    /// ROS arguments: remappings (from:=to), _param:=value, __name:=NAME.
    #[arg(
        value_name = "ROS_ARGS",
        trailing_var_arg = true,
        allow_hyphen_values = true
    )]
    pub ros_args: Vec<String>,
}

/// `summary.json` of a ROS run (no ground truth: the robot's own view).
#[derive(Clone, Debug, Serialize)]
pub struct RosSummary {
    /// The vocabulary of every `--json` output (docs/json-output.md):
    /// `running` while the node runs, `interrupted` when stopped first.
    pub status: &'static str,
    pub success: bool,
    pub reason: String,
    pub finished: bool,
    /// ROS time since the gate opened.
    pub ros_time_s: f64,
    /// Wall time since the gate opened.
    pub wall_time_s: f64,
    pub real_time_factor: f64,
    pub ticks: u64,
    pub rate_hz: f64,
    pub sim_time: bool,
    pub order: Option<BTreeMap<&'static str, u32>>,
    pub collected_believed: BTreeMap<&'static str, u32>,
    pub junctions_mapped: u32,
    pub stores_entered: u32,
    pub decisions: u32,
    pub recoveries: u32,
    pub primitive_failures: u32,
    pub malformed: BTreeMap<String, u64>,
    pub watchdog_trips: u64,
    pub stale_ticks: u64,
    /// Ticks run on an input's arrival, between the periodic ones.
    pub input_ticks: u64,
    pub tick_on_input: bool,
    /// Messages a lockstep barrier gave up waiting for.
    pub lockstep_lost: u64,
    /// How late the periodic ticks started (real time only), ms.
    pub tick_lateness_ms: Option<LatenessSummary>,
    pub tree_overrides: usize,
    pub failures: Vec<String>,
    pub io_errors: Vec<String>,
    pub tree: String,
    pub policy: &'static str,
    /// `--perception onnx`: frames per camera (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub perception: Option<serde_json::Value>,
}

/// Percentiles of `Lateness`.
#[derive(Clone, Debug, Serialize)]
pub struct LatenessSummary {
    pub n: u64,
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
}

/// How late each periodic tick started, in bins of 10 µs up to 100 ms (a
/// fixed table: no allocation per tick).
struct Lateness {
    bins: Vec<u32>,
    n: u64,
    max: f64,
}

impl Lateness {
    const BIN_MS: f64 = 0.01;

    fn new() -> Lateness {
        Lateness {
            bins: vec![0; 10_000],
            n: 0,
            max: 0.0,
        }
    }

    fn add(&mut self, ms: f64) {
        let ms = ms.max(0.0);
        let i = ((ms / Self::BIN_MS) as usize).min(self.bins.len() - 1);
        self.bins[i] += 1;
        self.n += 1;
        self.max = self.max.max(ms);
    }

    fn pct(&self, p: f64) -> f64 {
        let want = ((self.n as f64) * p).ceil().max(1.0) as u64;
        let mut acc = 0u64;
        for (i, &c) in self.bins.iter().enumerate() {
            acc += c as u64;
            if acc >= want {
                return ((i + 1) as f64 * Self::BIN_MS).min(self.max);
            }
        }
        self.max
    }

    fn summary(&self) -> Option<LatenessSummary> {
        (self.n > 0).then(|| LatenessSummary {
            n: self.n,
            p50: self.pct(0.5),
            p99: self.pct(0.99),
            max: self.max,
        })
    }
}

fn order_map(o: &Order) -> BTreeMap<&'static str, u32> {
    Item::ALL.iter().map(|i| (i.key(), o.get(*i))).collect()
}

fn default_out() -> PathBuf {
    let stamp = chrono::Utc::now().format("%Y%m%d-%H%M%S").to_string();
    PathBuf::from("runs").join(format!("ros1-{stamp}"))
}

/// The blackboard types the gated ROS leaves exchange with canopy-nodes'.
pub struct NodesTypes;

impl gated::GatedTypes for NodesTypes {
    type Action = NextAction;
    type Side = Direction;
    const ACTION: canopy_runtime::BbType = canopy_nodes::types::NEXT_ACTION;
    const SIDE: canopy_runtime::BbType = canopy_nodes::types::DIRECTION;
    fn action_parts(a: &NextAction) -> (String, String) {
        (
            a.direction.label().to_string(),
            a.target.label().to_string(),
        )
    }
    fn parse_action(s: &str) -> Option<NextAction> {
        NextAction::parse_topic(s)
    }
    fn parse_side(s: &str) -> Option<Direction> {
        Direction::from_label(&s.trim().to_lowercase())
    }
}

/// The registry of `canopy ros1 run`: every canopy-nodes leaf over the ROS
/// robot, plus the gated ROS leaves (`ros_gated_skill`, `ros_topic_is`).
pub fn registry() -> Registry<Env<RosRobot>> {
    let mut reg = canopy_nodes::registry::registry::<RosRobot>();
    gated::register::<NodesTypes, _>(&mut reg);
    reg
}

struct Run {
    tree: Tree<Env<RosRobot>>,
    env: Env<RosRobot>,
    /// The key to the robot (syncing it, stopping the base).
    owner: Owner,
    out: PathBuf,
    rate: f64,
    sim_time: bool,
    overrides: usize,
    stale_ticks: u64,
    input_ticks: u64,
    tick_on_input: bool,
    tree_path: PathBuf,
    policy: PolicyChoice,
    t_gate: Option<f64>,
    /// Wall time the gate first opened.
    wall_gate: Option<Instant>,
    lateness: Lateness,
    /// Each activation of the gate after a halt is traced into its own
    /// file (`trace.1.jsonl`, ...): halting ends a trace.
    trace_meta: Option<TraceMeta>,
    segments: u32,
    /// The in-process detector (`--perception onnx`).
    pixels: Option<super::detect::InProcess>,
}

fn attach_trace(
    tree: &mut Tree<Env<RosRobot>>,
    path: &std::path::Path,
    meta: &TraceMeta,
) -> Result<(), String> {
    let f = File::create(path).map_err(|e| format!("create {}: {e}", path.display()))?;
    tree.set_trace(Box::new(JsonlWriter::new(BufWriter::new(f))), meta)
        .map_err(|e| e.to_string())
}

impl Run {
    fn summary(&self, success: bool, finished: bool, reason: &str) -> RosSummary {
        let env = &self.env;
        let ros_t = self.t_gate.map_or(0.0f64, |t| env.robot.now() - t).max(0.0);
        let wall = self.wall_gate.map_or(0.0, |t| t.elapsed().as_secs_f64());
        let c = env.record.counters;
        RosSummary {
            status: match (success, finished) {
                (true, _) => crate::status::SUCCESS,
                (false, true) => crate::status::FAILURE,
                (false, false) if reason == "in progress" => crate::status::RUNNING,
                (false, false) => crate::status::INTERRUPTED,
            },
            success,
            reason: reason.to_string(),
            finished,
            ros_time_s: ros_t,
            wall_time_s: wall,
            real_time_factor: if wall > 0.0 { ros_t / wall } else { 0.0 },
            ticks: self.tree.ticks(),
            rate_hz: self.rate,
            sim_time: self.sim_time,
            order: env.mission.order.requested.as_ref().map(order_map),
            collected_believed: order_map(&env.mission.order.collected),
            junctions_mapped: c.junctions_mapped,
            stores_entered: c.stores_entered,
            decisions: c.decisions,
            recoveries: c.recoveries,
            primitive_failures: c.primitive_failures,
            malformed: env.robot.malformed().counts(),
            watchdog_trips: env.robot.watchdog_trips(),
            stale_ticks: self.stale_ticks,
            input_ticks: self.input_ticks,
            tick_on_input: self.tick_on_input,
            lockstep_lost: env.robot.lockstep_lost(),
            tick_lateness_ms: self.lateness.summary(),
            tree_overrides: self.overrides,
            failures: env.record.failures.clone(),
            io_errors: env.record.io_errors.clone(),
            tree: self.tree_path.display().to_string(),
            policy: self.policy.label(),
            perception: self.pixels.as_ref().map(|p| p.stats()),
        }
    }

    fn write_summary(&self, s: &RosSummary) {
        let _ = canopy_nodes::files::write_json_atomic(&self.out.join("summary.json"), s);
    }

    /// Everything a run leaves: map, order, text history, summary.
    fn finish(&mut self, s: &RosSummary) {
        if self.env.mission.order.requested.is_some() {
            self.env.save_order();
        }
        self.env.save_map();
        // The writer thread's queue reaches the disk before the history is read back.
        self.env.flush_files();
        if let (Some(src), Some(dst)) = (
            self.env.record.out.history(),
            self.env.record.out.history_text(),
        ) {
            if let Ok(events) = canopy_nodes::history::read_jsonl(&src) {
                let utc = chrono::FixedOffset::east_opt(0);
                if let Some(utc) = utc {
                    let text = canopy_nodes::history::render_text(&events, utc);
                    let _ = canopy_nodes::files::write_atomic(&dst, text.as_bytes());
                }
            }
        }
        // Flush the trace: dropping the sink flushes its buffer.
        drop(self.tree.take_trace());
        self.write_summary(s);
    }
}

fn markers(map: &SemanticMap) -> Vec<JunctionMarker> {
    map.junctions
        .iter()
        .map(|j| JunctionMarker {
            name: j.name.clone(),
            x: j.robot_pose_2d.x,
            y: j.robot_pose_2d.y,
            label: j.poi_pairs.join("; "),
        })
        .collect()
}

fn ros_args_ok(args: &[String]) -> Result<(), String> {
    match args.iter().find(|a| !a.contains(":=")) {
        Some(a) => Err(format!(
            "unexpected argument `{a}` (ROS arguments have the form from:=to or _param:=value)"
        )),
        None => Ok(()),
    }
}

/// What `run` checks and loads before it connects to ROS.
struct Loaded {
    reg: Registry<Env<RosRobot>>,
    set: canopy_runtime::ir::TreeSet,
    /// Overrides `--set` applied.
    n_set: usize,
    tree_path: PathBuf,
    map: Option<SemanticMap>,
    llm_client: Option<Arc<LlmClient>>,
    models: Option<super::detect::RunModels>,
}

pub fn run(cmd: Cmd) -> ExitCode {
    let loaded = match load(&cmd) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let (mut run, outputs, stop, parses_order) = match connect(&cmd, loaded) {
        Ok(x) => x,
        Err(code) => return code,
    };
    run.write_summary(&run.summary(false, false, "in progress"));
    if !cmd.quiet {
        eprintln!(
            "canopy ros1 run: {} ({} Hz{}, {} time, {} tree override(s)) -> {}; waiting for /activate_main_controller 1",
            run.tree_path.display(),
            cmd.rate,
            if run.tick_on_input { " and on input" } else { "" },
            if run.sim_time { "sim" } else { "ROS" },
            run.overrides,
            run.out.display()
        );
    }
    let (success, finished, reason) = main_loop(&mut run, &outputs, &stop, &cmd, parses_order);
    let now = run.env.robot.ros_now();
    let _ = run.tree.halt_all(&mut run.env, now);
    run.env.robot_mut(&run.owner).stop_now();
    let s = run.summary(success, finished, &reason);
    run.finish(&s);
    if !cmd.quiet {
        eprintln!(
            "canopy ros1 run: {}: {reason} ({} ticks, {:.1} s ROS time in {:.1} s wall); files in {}",
            if success { "SUCCEEDED" } else if finished { "FAILED" } else { "stopped" },
            s.ticks,
            s.ros_time_s,
            s.wall_time_s,
            run.out.display()
        );
    }
    // Let the last zero Twist and latched outputs reach subscribers.
    std::thread::sleep(Duration::from_millis(100));
    if success || !finished {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// Everything checked before the node connects: arguments, the model, the
/// tree with `--set`, the map and the LLM configuration (exit 2 on any).
fn load(cmd: &Cmd) -> Result<Loaded, ExitCode> {
    ros_args_ok(&cmd.ros_args).map_err(fail2)?;
    if !(cmd.rate.is_finite() && cmd.rate > 0.0 && cmd.rate <= 1000.0) {
        return Err(fail2(format!(
            "--rate must be in (0, 1000] Hz, got {}",
            cmd.rate
        )));
    }
    if !(cmd.max_time.is_finite() && cmd.max_time > 0.0) {
        return Err(fail2(format!(
            "--max-time must be positive, got {}",
            cmd.max_time
        )));
    }
    // The model is checked before anything connects.
    let models = cmd.pixels.load().map_err(fail2)?;
    let tree_path = cmd
        .tree_args
        .tree
        .clone()
        .unwrap_or_else(|| shipped(DEFAULT_TREE));
    let reg = registry();
    let mut set =
        canopy_runtime::loader::load_file(&tree_path, &reg).map_err(|d| fail2_diags(&d))?;
    let n_set = {
        use canopy_runtime::loader::overrides;
        overrides::parse_all(&cmd.tree_args.set, "--set")
            .and_then(|o| overrides::apply_counted(&mut set, &o, &reg))
            .map_err(|d| fail2_diags(&d))?
    };
    if let Some(o) = &cmd.order {
        canopy_nodes::order::parse_order_text(o).map_err(|e| fail2(format!("--order: {e}")))?;
    }
    let map = match &cmd.tree_args.map {
        None => None,
        Some(p) => Some(
            SemanticMap::load(p)
                .map_err(|e| fail2(format!("semantic map {}: {e}", p.display())))?,
        ),
    };
    Ok(Loaded {
        reg,
        set,
        n_set,
        tree_path,
        map,
        llm_client: llm_client(cmd)?,
        models,
    })
}

/// The LLM client of `--policy llm` (none for the other policies).
fn llm_client(cmd: &Cmd) -> Result<Option<Arc<LlmClient>>, ExitCode> {
    if cmd.tree_args.policy != PolicyChoice::Llm {
        return Ok(None);
    }
    let settings = LlmSettings {
        url: cmd.tree_args.llm_url.clone(),
        model: cmd.tree_args.llm_model.clone(),
        ..LlmSettings::default()
    };
    match LlmConfig::from_env_and(&settings) {
        Err(e) => Err(fail2(format!("LLM configuration: {e}"))),
        Ok(None) => Ok(None),
        Ok(Some(c)) => LlmClient::new(c)
            .map(|c| Some(Arc::new(c)))
            .map_err(|e| fail2(format!("LLM configuration: {e}"))),
    }
}

/// Connects: the node, its parameters (bad ones stop here, before anything
/// is advertised or moves), the tree, the robot, the outputs and the run
/// directory. (run, outputs, stop flag, whether the tree parses the order)
fn connect(
    cmd: &Cmd,
    loaded: Loaded,
) -> Result<(Run, Outputs, Arc<std::sync::atomic::AtomicBool>, bool), ExitCode> {
    let Loaded {
        reg,
        mut set,
        n_set,
        tree_path,
        map,
        llm_client,
        models,
    } = loaded;
    node::init("canopy").map_err(fail2)?;
    let stop = node::stop_flag().map_err(fail2)?;
    let params = node::private_params().map_err(fail2)?;
    let (bcfg, overrides) = split_params(&params)
        .map_err(|errs| fail2(canopy_bridge_ros1::BridgeError::Params(errs)))?;
    let n_over = apply_tree_overrides(&mut set, &reg, &overrides)
        .map_err(|errs| fail2_diags(&errs))?
        + n_set;
    let mut tree =
        Tree::build(&set, &reg).map_err(|e| fail2(format!("cannot build the tree: {e}")))?;
    let parses_order = tree
        .nodes()
        .iter()
        .any(|n| n.leaf_type.as_deref() == Some("parse_order"));
    let sim_time = node::use_sim_time();
    node::wait_for_clock(&stop, Duration::from_secs(30)).map_err(fail2)?;
    let tick_on_input = bcfg.tick_on_input.unwrap_or(!sim_time);
    let (robot, pixels) = super::detect::connect_robot(bcfg, models).map_err(fail2)?;
    let outputs = Outputs::advertise().map_err(fail2)?;
    let out = cmd.out.clone().unwrap_or_else(default_out);
    let unix = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64());
    let (mut env, owner) = Env::with_out_dir(robot, &out, unix).map_err(fail2)?;
    env.mission.order_text = cmd.order.clone();
    env.llm.client = llm_client;
    if let Some(m) = map {
        env.mission.map = m;
        env.save_map();
    }
    {
        let bb = tree.blackboard_mut();
        bb.set_by_key("policy", cmd.tree_args.policy.label().to_string());
        if let Some(o) = &cmd.order {
            bb.set_by_key("order_text", o.clone());
        }
    }
    let trace_meta = TraceMeta {
        config: serde_json::json!({
            "tree": tree_path.display().to_string(),
            "ros1": true,
            "order": cmd.order,
            "policy": cmd.tree_args.policy.label(),
            "rate_hz": cmd.rate,
            "sim_time": sim_time,
            "tick_on_input": tick_on_input,
            "set": cmd.tree_args.set,
            "perception": cmd.pixels.model.as_ref().map(|m| m.display().to_string()),
            "overrides": overrides.iter().map(|p| format!("~{}={:?}", p.name, p.value)).collect::<Vec<_>>(),
        }),
        seed: 0,
        rate_hz: cmd.rate,
    };
    if !cmd.no_trace {
        attach_trace(&mut tree, &out.join("trace.jsonl"), &trace_meta).map_err(fail2)?;
    }
    let run = Run {
        tree,
        env,
        owner,
        out,
        rate: cmd.rate,
        sim_time,
        overrides: n_over,
        stale_ticks: 0,
        input_ticks: 0,
        tick_on_input,
        tree_path,
        policy: cmd.tree_args.policy,
        t_gate: None,
        wall_gate: None,
        lateness: Lateness::new(),
        trace_meta: (!cmd.no_trace).then_some(trace_meta),
        segments: 0,
        pixels,
    };
    Ok((run, outputs, stop, parses_order))
}

/// The rate limit of ticks on input, a token bucket: a message is ticked
/// on at once unless [`InputBudget::BURST`] input ticks came within the
/// last few milliseconds; on average at most one a millisecond, so a flood
/// of messages cannot take the node's time from its periodic ticks.
/// Periodic ticks cost nothing (an input just after one is not held back).
pub(super) struct InputBudget {
    tokens: f64,
    at: Instant,
}

impl InputBudget {
    const BURST: f64 = 4.0;
    const EVERY: Duration = Duration::from_millis(1);

    pub(super) fn new() -> InputBudget {
        InputBudget {
            tokens: Self::BURST,
            at: Instant::now(),
        }
    }

    fn refill(&mut self) {
        let now = Instant::now();
        let gained = (now - self.at).as_secs_f64() / Self::EVERY.as_secs_f64();
        self.tokens = (self.tokens + gained).min(Self::BURST);
        self.at = now;
    }

    /// `None`: an input tick may run now; else when it may.
    pub(super) fn ready_at(&mut self) -> Option<Instant> {
        self.refill();
        (self.tokens < 1.0).then(|| self.at + Self::EVERY.mul_f64(1.0 - self.tokens))
    }

    /// An input tick ran.
    pub(super) fn spend(&mut self) {
        self.refill();
        self.tokens -= 1.0;
    }
}

/// Sleeps until the next periodic tick is due (`to_due` s of ROS time
/// away), until `gap` (when a waiting input may be ticked on, see
/// [`InputBudget`]), or any event.
///
/// On sim time the clock's next step wakes it. On real time ROS time is
/// wall time: it sleeps to the absolute deadline, and the last moments are
/// yielded rather than slept ([`canopy_bridge_ros1::lockstep::Wake::wait_until`]),
/// so a periodic tick starts on time and its lateness never delays the next.
pub(super) fn wait_for_tick(
    robot: &RosRobot,
    ev: canopy_bridge_ros1::lockstep::Events,
    to_due: f64,
    sim_time: bool,
    gap: Option<Instant>,
) {
    if sim_time {
        let t = gap.map_or(Duration::from_millis(10), |g| {
            g.saturating_duration_since(Instant::now())
        });
        robot.wait(ev, t);
        return;
    }
    let to_due = Duration::from_secs_f64(to_due.max(0.0));
    if to_due > Duration::from_millis(100) && gap.is_none() {
        // Far off: sleep in steps (ROS time may be set back or forth).
        robot.wait(ev, Duration::from_millis(100));
        return;
    }
    let mut deadline = Instant::now() + to_due.min(Duration::from_millis(100));
    if let Some(g) = gap {
        deadline = deadline.min(g);
    }
    robot.wait_until(ev, deadline);
}

/// The loop's state between iterations.
struct LoopState {
    active: bool,
    halted: bool,
    published_junctions: u32,
    published_decisions: u32,
    last_status: f64,
    waiting_logged: bool,
    last_progress: Instant,
}

/// Ticks until the tree finishes, a signal, or the time bound:
/// (success, finished, reason).
///
/// Periodic ticks are due every `1/rate` s of ROS time. The loop sleeps on
/// the robot's wake-up (every callback notifies it), so under
/// `~tick_on_input` a message is ticked on as soon as it arrives (rate-limited,
/// [`InputBudget`]), and under `/use_sim_time` a tick follows
/// the `/clock` step that makes it due. With a simulator in lockstep
/// (`canopy ros1 sim --lockstep`) a due tick also waits for the frames of
/// its instant, and each is announced on `/canopy/tick_done`.
fn main_loop(
    run: &mut Run,
    outputs: &Outputs,
    stop: &std::sync::atomic::AtomicBool,
    cmd: &Cmd,
    parses_order: bool,
) -> (bool, bool, String) {
    use canopy_bridge_ros1::lockstep::EPS;
    let period = 1.0 / cmd.rate;
    let on_input = run.tick_on_input;
    let mut st = LoopState {
        active: run.env.robot.main_gate(),
        halted: false,
        published_junctions: run.env.record.counters.junctions_mapped,
        published_decisions: run.env.record.counters.decisions,
        last_status: f64::NEG_INFINITY,
        waiting_logged: false,
        last_progress: Instant::now(),
    };
    let mut next = run.env.robot.ros_now();
    let mut inputs_seen = run.env.robot.events().inputs;
    let mut budget = InputBudget::new();
    // When the last tick was announced (lockstep), to say it again to a
    // simulator that connects later: announcements are not latched.
    let mut announced: Option<Instant> = None;
    let (mut first, started) = (true, Instant::now());
    loop {
        if node::should_stop(stop) {
            return (false, false, "stopped by a signal".into());
        }
        let ev = run.env.robot.events();
        let now = run.env.robot.ros_now();
        let due = now + EPS >= next;
        let input = on_input && ev.inputs != inputs_seen;
        let input_at = if input { budget.ready_at() } else { None };
        let input_due = input && input_at.is_none();
        if !(due || input_due) {
            if run.sim_time && announced.is_some_and(|at| at.elapsed() > Duration::from_millis(100))
            {
                run.env.robot.tick_done(next);
                announced = Some(Instant::now());
            }
            wait_for_tick(&run.env.robot, ev, next - now, run.sim_time, input_at);
            continue;
        }
        // A lockstep simulator announces itself while it holds the clock:
        // on sim time the first tick waits a moment for it, so that tick
        // too sees the frames of its instant.
        if due
            && first
            && run.sim_time
            && !run.env.robot.lockstep_peer()
            && started.elapsed() < Duration::from_millis(500)
        {
            run.env.robot.wait(ev, Duration::from_millis(20));
            continue;
        }
        first = false;
        if due && !run.env.robot_mut(&run.owner).lockstep_ready(next) {
            run.env.robot.wait(ev, Duration::from_millis(5));
            continue;
        }
        inputs_seen = ev.inputs;
        if !due {
            budget.spend();
            run.input_ticks += 1;
        } else if !run.sim_time {
            // ROS time is wall time here: how late this tick starts.
            let late = run.env.robot.ros_now() - next;
            run.lateness.add(late * 1e3);
        }
        let r = step(run, outputs, cmd, parses_order, now, &mut st);
        if due {
            next += period;
            if next <= now + EPS {
                // Late by a period or more: skip the missed ticks.
                next = now + period;
            }
            // Only a node on sim time can be in lockstep with a simulator.
            if run.sim_time {
                run.env.robot.tick_done(next);
                announced = Some(Instant::now());
            }
        }
        if let Some(r) = r {
            return r;
        }
    }
}

/// One pass at ROS time `now`: gate events, status, and a tick while the
/// gate is open. `Some` when the run ends.
fn step(
    run: &mut Run,
    outputs: &Outputs,
    cmd: &Cmd,
    parses_order: bool,
    now: f64,
    st: &mut LoopState,
) -> Option<(bool, bool, String)> {
    let env = &mut run.env;
    env.robot_mut(&run.owner).sync(now);
    for on in env.robot_mut(&run.owner).take_gate_events() {
        if on {
            // 1: activate and reset (a running mission starts over).
            if !run.tree.running().is_empty() {
                let _ = run.tree.halt_all(env, now);
                st.halted = true;
            }
            if st.halted {
                st.halted = false;
                if let Some(meta) = &run.trace_meta {
                    run.segments += 1;
                    let p = run.out.join(format!("trace.{}.jsonl", run.segments));
                    if let Err(e) = attach_trace(&mut run.tree, &p, meta) {
                        env.note_io_error(e);
                    }
                }
            }
            st.active = true;
            run.t_gate.get_or_insert(now);
            run.wall_gate.get_or_insert_with(Instant::now);
        } else if st.active {
            // 0: every skill halted and one zero Twist at once.
            let _ = run.tree.halt_all(env, now);
            env.robot_mut(&run.owner).stop_now();
            st.active = false;
            st.halted = true;
        }
    }
    if st.active && run.t_gate.is_none() {
        run.t_gate = Some(now);
        run.wall_gate = Some(Instant::now());
    }
    if now - st.last_status >= 0.5 {
        st.last_status = now;
        let active_path = run
            .tree
            .running()
            .last()
            .and_then(|id| run.tree.nodes().get(*id as usize))
            .map(|n| n.path.clone());
        let status = serde_json::json!({
            "t": now,
            "active": st.active,
            "node": active_path,
            "last_failure": env.record.failures.last(),
            "stale_inputs": env.robot.stale_inputs(),
            "malformed": env.robot.malformed().total(),
            "watchdog_trips": env.robot.watchdog_trips(),
        });
        outputs.status(&status.to_string());
    }
    if !st.active {
        return None;
    }
    let no_order = parses_order && cmd.order.is_none() && env.mission.order.requested.is_none();
    if no_order && !env.robot.has_order_text() {
        if !st.waiting_logged && !cmd.quiet {
            eprintln!("canopy ros1 run: gate open; waiting for an order on /input_order_list");
            st.waiting_logged = true;
        }
        return None;
    }
    let t_run = now - run.t_gate.unwrap_or(now);
    if t_run >= cmd.max_time {
        return Some((
            false,
            true,
            format!("time limit of {} s reached", cmd.max_time),
        ));
    }
    if !env.robot.stale_inputs().is_empty() {
        run.stale_ticks += 1;
    }
    let outcome = run.tree.tick(env, now);
    env.robot.ticked();
    if env.record.counters.junctions_mapped != st.published_junctions {
        st.published_junctions = env.record.counters.junctions_mapped;
        if let Some(j) = env
            .mission
            .current_junction
            .as_deref()
            .and_then(|n| env.mission.map.get(n))
        {
            if let Ok(text) = serde_json::to_string(j) {
                outputs.semantic_entry(&text);
            }
        }
        outputs.markers(
            &markers(&env.mission.map),
            contract::time_of(now + env.robot.epoch()),
        );
    }
    if env.record.counters.decisions != st.published_decisions {
        st.published_decisions = env.record.counters.decisions;
        if let Some(a) = run
            .tree
            .blackboard()
            .get_by_key::<NextAction>("next_action")
        {
            outputs.next_action(&a.to_string());
        }
    }
    if !cmd.quiet && st.last_progress.elapsed() > Duration::from_secs(5) {
        st.last_progress = Instant::now();
        eprintln!(
            "  t = {:7.1} s  collected {}  junctions {}",
            t_run,
            env.mission.order.collected.total(),
            env.record.counters.junctions_mapped
        );
    }
    match outcome {
        Err(e) => Some((false, true, format!("tick error: {e}"))),
        Ok(TickOutcome::Finished(s)) => {
            let ok = s == Status::Success;
            let why = if ok {
                "the tree succeeded".to_string()
            } else {
                format!(
                    "the tree failed{}",
                    env.record
                        .failures
                        .last()
                        .map(|f| format!(" (last failure: {f})"))
                        .unwrap_or_default()
                )
            };
            Some((ok, true, why))
        }
        Ok(_) => None,
    }
}
