//! The mission runner: builds the simulator, the leaves' environment and
//! the tree, then steps the simulator at its physics rate and ticks the
//! tree at 20 Hz on simulated time until the tree finishes or the time
//! bound is reached. The success judgement comes from the simulator's
//! ground truth, never from what the robot believes.
//!
//! Files (all under the run directory; docs/execution.md, "`canopy run` and its files"):
//! `trace.jsonl` (flushed per tick), `history.jsonl` and `llm_log.jsonl`
//! and `historical_robot_trajectory.json` (appended per line by the leaves),
//! `semantic_map.json`, `topo_map.json`, `order.json` and `summary.json`
//! (replaced atomically; stale temp files of a killed run are removed by the next
//! write). `summary.json` is written at the start ("in progress"), again
//! every simulated second with current counters, and at the end, so a
//! killed run leaves a valid, current one. Whatever ends the run (the tree,
//! a tick error, the time bound, [`RunOptions::interrupt`]), the tree is
//! halted and the base stopped.
//! `--map FILE` resumes from that semantic map and from the
//! `topo_map.json` beside it, if there is one.
//!
//! LLM pacing: while an LLM request is in flight, simulated time advances
//! no faster than wall time (the robot would wait for the model too); the
//! wall clock is read here, between ticks, never inside one.

pub mod config;
pub mod robot_trace;
pub mod summary;

pub use config::{
    HeaderConfigError, MissionConfig, PerceptionSpec, PolicyChoice, DEFAULT_ORDER, TICK_HZ,
};
pub use summary::Summary;

use canopy_diag::Diagnostic;
use canopy_nodes::domain::{Item, Order};
use canopy_nodes::env::{Env, Owner};
use canopy_nodes::llm::{LlmClient, LlmConfig, LlmSettings};
use canopy_nodes::semantic_map::SemanticMap;
use canopy_nodes::topo_map::TopoMap;
use canopy_runtime::exec::{TickOutcome, TraceMeta, Tree};
use canopy_runtime::trace::writer::JsonlWriter;
use canopy_runtime::{Registry, Status};
use canopy_sim::{Faults, Sim, SimConfig, World};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The leaves' environment over the simulator.
pub type SimEnv = Env<Sim>;

/// The summary's `reason` while the run goes on.
pub(crate) const IN_PROGRESS: &str = "in progress";

/// How often the in-progress summary is rewritten: once per simulated second.
const SUMMARY_EVERY_TICKS: u64 = TICK_HZ as u64;

/// The semantic map a run starts from, and the topological map saved
/// beside it when there is one.
fn load_maps(
    map_path: Option<&Path>,
) -> Result<(Option<SemanticMap>, Option<TopoMap>), MissionError> {
    let map = match map_path {
        None => None,
        Some(p) => Some(SemanticMap::load(p).map_err(|e| MissionError::Map {
            path: p.to_path_buf(),
            message: e.to_string(),
        })?),
    };
    // The topological map saved beside the semantic map, when there is one.
    let topo = match map_path {
        None => None,
        Some(p) => {
            let t = TopoMap::path_beside(p);
            if t.is_file() {
                Some(
                    TopoMap::load(&t)
                        .map_err(|e| MissionError::Map {
                            path: t.clone(),
                            message: e.to_string(),
                        })?
                        .for_new_mission(),
                )
            } else {
                None
            }
        }
    };
    Ok((map, topo))
}

/// Why a mission could not start (bad input: exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    #[error("{}", canopy_diag::render_all(.0))]
    Tree(Vec<Diagnostic>),
    #[error("{}", canopy_diag::render_all(.0))]
    World(Vec<Diagnostic>),
    #[error("{0}")]
    Fault(#[from] canopy_sim::FaultError),
    #[error("cannot build the tree: {0}")]
    Build(#[from] canopy_runtime::BuildError),
    #[error("order: {0}")]
    Order(String),
    /// `message` names the file already.
    #[error("{message}")]
    Map { path: PathBuf, message: String },
    #[error("LLM configuration: {0}")]
    Llm(String),
    #[error("{0}")]
    Io(String),
    #[error("bad configuration: {0}")]
    Config(String),
    #[error("perception: {0}")]
    Perception(String),
}

impl MissionError {
    /// The error as the CLI prints it: located diagnostics as rendered
    /// (each with its own `error:`), any other error after `error: `; no
    /// trailing newline.
    pub fn report(&self) -> String {
        match self {
            MissionError::Tree(d) | MissionError::World(d) => {
                canopy_diag::render_all(d).trim_end().to_string()
            }
            other => format!("error: {}", other.to_string().trim_end()),
        }
    }
}

/// Where a run writes and how much it records.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// The run directory; `None` writes no files at all (tests, benches).
    pub out: Option<PathBuf>,
    /// Write `trace.jsonl` (needs `out`).
    pub trace: bool,
    /// Print a progress line on stderr now and then.
    pub progress: bool,
    /// Whether `CANOPY_LLM_URL` may name the endpoint when the
    /// configuration names none (`canopy run`: yes; `canopy replay`: no,
    /// it contacts only an endpoint named on its own command line).
    pub llm_url_from_env: bool,
    /// Set (by a signal handler) to stop the run: the tree is halted, the
    /// base stopped, every file flushed, and the summary says `interrupted`.
    pub interrupt: Option<Arc<AtomicBool>>,
}

/// The summary's `reason` of a run stopped by Ctrl-C or SIGTERM.
pub const INTERRUPTED: &str = "interrupted";

/// Makes `dir` ready to be a run directory: created when missing, refused
/// when it holds anything (a reused directory would mix two runs' files)
/// unless `force`, which empties it first.
pub fn prepare_out_dir(dir: &Path, force: bool) -> Result<(), MissionError> {
    let io = |what: &str, e: std::io::Error| {
        MissionError::Io(format!("{what} the run directory {}: {e}", dir.display()))
    };
    match std::fs::symlink_metadata(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(io("cannot read", e)),
        Ok(m) if !m.is_dir() => {
            return Err(MissionError::Config(format!(
                "--out {} exists and is not a directory",
                dir.display()
            )))
        }
        Ok(_) => {
            let entries: Vec<_> = std::fs::read_dir(dir)
                .map_err(|e| io("cannot list", e))?
                .flatten()
                .collect();
            if !entries.is_empty() && !force {
                return Err(MissionError::Config(format!(
                    "the run directory {} is not empty ({} entries): a second run there would mix \
                     its files with the first's; choose another --out, or pass --force to clear it",
                    dir.display(),
                    entries.len()
                )));
            }
            for e in entries {
                let p = e.path();
                let r = match e.file_type() {
                    Ok(t) if t.is_dir() => std::fs::remove_dir_all(&p),
                    _ => std::fs::remove_file(&p),
                };
                r.map_err(|err| io(&format!("cannot clear {} in", p.display()), err))?;
            }
        }
    }
    std::fs::create_dir_all(dir).map_err(|e| io("cannot create", e))
}

/// The leaf registry every mission uses.
pub fn registry() -> Registry<SimEnv> {
    canopy_nodes::registry::registry::<Sim>()
}

/// Loads the world: the built-in mall, or a file.
pub fn load_world(path: Option<&Path>) -> Result<World, MissionError> {
    match path {
        None => canopy_sim::builtin_world().map_err(MissionError::World),
        Some(p) => canopy_sim::world::load_file(p).map_err(MissionError::World),
    }
}

/// The world's faults with the command-line settings on top.
pub fn faults_for(world: &World, settings: &[(String, f64)]) -> Result<Faults, MissionError> {
    let mut f = world.spec.faults.clone();
    for (name, v) in settings {
        f.set(name, *v)?;
    }
    f.validate()?;
    Ok(f)
}

/// A mission ready to run: everything loaded and checked.
pub struct Mission {
    pub config: MissionConfig,
    pub tree: Tree<SimEnv>,
    pub env: SimEnv,
    /// The key to the simulator (stepping it, stopping the base).
    owner: Owner,
    opts: RunOptions,
    requested: Order,
    /// Whether the tree has a `parse_order` leaf.
    parses_order: bool,
    started: Instant,
}

/// How a run ended.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub summary: Summary,
    /// The run directory, when files were written.
    pub out: Option<PathBuf>,
    /// Stopped by [`RunOptions::interrupt`].
    pub interrupted: bool,
    /// The final `summary.json` could not be written (the run's result is
    /// then only what was printed).
    pub summary_error: Option<String>,
    /// The LLM log's counters, with every exchange's latency (what
    /// `canopy eval` pools over episodes).
    pub llm: canopy_nodes::llm::LlmSummary,
}

impl Mission {
    /// Loads the tree, world, order and map; builds the simulator, the
    /// environment and the tree; opens the output files.
    pub fn prepare(config: MissionConfig, opts: RunOptions) -> Result<Mission, MissionError> {
        if !(config.max_time.is_finite() && config.max_time > 0.0) {
            return Err(MissionError::Config(format!(
                "--max-time must be a positive number of seconds, got {}",
                config.max_time
            )));
        }
        let reg = registry();
        let mut set =
            canopy_runtime::loader::load_file(&config.tree, &reg).map_err(MissionError::Tree)?;
        if !config.set.is_empty() {
            use canopy_runtime::loader::overrides;
            let o = overrides::parse_all(&config.set, "--set").map_err(MissionError::Tree)?;
            overrides::apply(&mut set, &o, &reg).map_err(MissionError::Tree)?;
        }
        let world = load_world(config.world.as_deref())?;
        let faults = faults_for(&world, &config.faults)?;
        // The order is checked here so a bad one is bad input (exit 2);
        // the tree's parse_order leaf parses it again as the mission's
        // first step.
        let parsed = canopy_nodes::order::parse_order_text(&config.order)
            .map_err(|e| MissionError::Order(e.to_string()))?;
        let requested = parsed.order;
        let (map, topo) = load_maps(config.map.as_deref())?;
        let llm_client = match config.policy {
            PolicyChoice::Rule | PolicyChoice::Graph => None,
            PolicyChoice::Llm => {
                let settings = LlmSettings {
                    url: config.llm_url.clone(),
                    model: config.llm_model.clone(),
                    ..LlmSettings::default()
                };
                let from_env = opts.llm_url_from_env;
                let cfg = LlmConfig::from_lookup(&settings, |k| {
                    if k == canopy_nodes::llm::config::ENV_URL && !from_env {
                        return None;
                    }
                    std::env::var(k).ok()
                })
                .map_err(|e| MissionError::Llm(e.to_string()))?;
                match cfg {
                    None => None,
                    Some(c) => Some(Arc::new(
                        LlmClient::new(c).map_err(|e| MissionError::Llm(e.to_string()))?,
                    )),
                }
            }
        };

        let mut tree = Tree::build(&set, &reg)?;
        let parses_order = tree
            .nodes()
            .iter()
            .any(|n| n.leaf_type.as_deref() == Some("parse_order"));
        let mut sim_cfg = SimConfig::for_world(&world).with_seed(config.seed);
        sim_cfg.faults = faults;
        let mut sim = Sim::new(world, sim_cfg);
        if let Some(p) = &config.perception {
            // Loaded (and checked) before anything moves.
            let d = crate::pixels::OnnxFrameDetector::load(p)
                .map_err(|e| MissionError::Perception(e.to_string()))?;
            sim.set_frame_detector(Box::new(d));
        }
        sim.push_order_text(config.order.clone());

        let started = Instant::now();
        let (mut env, owner) = match &opts.out {
            None => Env::with_owner(sim),
            Some(dir) => {
                let unix = std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0.0, |d| d.as_secs_f64());
                Env::with_out_dir(sim, dir, unix).map_err(|e| MissionError::Io(e.to_string()))?
            }
        };
        if let Some(dir) = &opts.out {
            // The world as run, so pictures of the run need nothing outside
            // the run directory (docs/pictures.md).
            let path = dir.join("world.yaml");
            canopy_nodes::files::write_atomic(&path, env.robot.world().to_yaml().as_bytes())
                .map_err(|e| MissionError::Io(format!("write {}: {e}", path.display())))?;
        }
        env.mission.order_text = Some(config.order.clone());
        env.llm.client = llm_client;
        if let Some(m) = map {
            env.mission.map = m;
            env.save_map();
        }
        if let Some(t) = topo {
            env.mission.topo = t;
            // A decision left pending in another run leads nowhere in this one.
            env.mission.topo.pending = None;
            env.save_topo();
        }
        seed_blackboard(&mut tree, &config);

        if opts.trace {
            if let Some(dir) = &opts.out {
                let path = dir.join("trace.jsonl");
                // The tick hands its line to the writer thread: byte for
                // byte the same file, in the same order.
                let f = match &env.record.files {
                    Some(q) => canopy_nodes::files::QueuedFile::create(&path, q),
                    None => Err(canopy_nodes::files::FileError::new(
                        "create",
                        &path,
                        std::io::Error::other("no writer thread"),
                    )),
                }
                .map_err(|e| MissionError::Io(e.to_string()))?;
                let meta = TraceMeta {
                    config: config.to_json(),
                    seed: config.seed,
                    rate_hz: TICK_HZ,
                };
                tree.set_trace(Box::new(JsonlWriter::new(f)), &meta)
                    .map_err(|e| MissionError::Io(e.to_string()))?;
                tree.set_tick_probe(robot_trace::probe());
            }
        }
        let m = Mission {
            config,
            tree,
            env,
            owner,
            opts,
            requested,
            parses_order,
            started,
        };
        m.write_summary(&m.summary(false, IN_PROGRESS, 0.0), false)
            .map_err(MissionError::Io)?;
        Ok(m)
    }

    /// Runs to the end and writes the summary.
    pub fn run(mut self) -> Outcome {
        let period = 1.0 / TICK_HZ;
        let steps = self.steps_per_tick();
        let mut last_progress = Instant::now();
        let mut progress_shown = false;
        // Wall-clock anchor for LLM pacing: (wall instant, sim time) when a
        // request was first seen in flight.
        let mut pace: Option<(Instant, f64)> = None;
        let interrupt = self.opts.interrupt.clone();
        let mut interrupted = false;
        let (success, reason) = loop {
            let now = self.env.robot.time();
            if interrupt.as_ref().is_some_and(|f| f.load(Ordering::SeqCst)) {
                let _ = self.tree.halt_all(&mut self.env, now);
                interrupted = true;
                break (false, INTERRUPTED.to_string());
            }
            if now >= self.config.max_time {
                let _ = self.tree.halt_all(&mut self.env, now);
                break (
                    false,
                    format!("time limit of {} s reached", self.config.max_time),
                );
            }
            match self.step(steps) {
                Err(e) => break (false, format!("tick error: {e}")),
                Ok(TickOutcome::Finished(s)) => {
                    let tree_ok = s == Status::Success;
                    break self.judge(tree_ok);
                }
                Ok(_) => {}
            }
            if self.tree.ticks().is_multiple_of(SUMMARY_EVERY_TICKS) {
                // A killed run leaves counters at most a simulated second old.
                self.env.collect_file_errors();
                let s = self.summary(false, IN_PROGRESS, now);
                if let Err(e) = self.queue_summary(&s) {
                    self.env.note_io_error(e);
                }
            }
            let busy = self.env.llm.client.as_ref().is_some_and(|c| c.in_flight());
            if busy {
                let sim_now = self.env.robot.time();
                let (w0, s0) = *pace.get_or_insert((Instant::now(), sim_now));
                let ahead = (sim_now - s0) - w0.elapsed().as_secs_f64();
                if ahead > 0.0 {
                    std::thread::sleep(Duration::from_secs_f64(ahead.min(period)));
                }
            } else {
                pace = None;
            }
            if self.opts.progress && last_progress.elapsed() > Duration::from_millis(200) {
                last_progress = Instant::now();
                let c = self.env.mission.order.collected;
                let running = self
                    .tree
                    .running()
                    .last()
                    .map(|&id| {
                        let n = &self.tree.nodes()[id as usize];
                        n.name
                            .clone()
                            .or(n.leaf_type.clone())
                            .unwrap_or(n.kind.to_string())
                    })
                    .unwrap_or_default();
                // One line redrawn in place (`\r`, erase to the end).
                eprint!(
                    "\r  t = {:7.1} s of {:.0}  collected {}/{}  junctions {}  running {}\x1b[K",
                    self.env.robot.time(),
                    self.config.max_time,
                    c.total(),
                    self.requested().total(),
                    self.env.record.counters.junctions_mapped,
                    running
                );
                progress_shown = true;
            }
        };
        if progress_shown {
            eprint!("\r\x1b[K");
        }
        // Whatever ended the run (the tree, a tick error, the time bound,
        // a signal), the base is left stopped.
        self.env.stop_base(&self.owner);
        // Files the leaves may not have written (no decision, no LLM).
        if self.opts.out.is_some() {
            if self.env.mission.order.requested.is_some() {
                self.env.save_order();
            }
            self.env.save_map();
            self.env.save_topo();
        }
        // The trace's end line and every queued write reach the disk
        // before the final summary, written here directly so that its own
        // failure is known (exit 1).
        drop(self.tree.take_trace());
        self.env.flush_files();
        let sim_time = self.env.robot.time();
        let summary = self.summary(success, &reason, sim_time);
        let summary_error = self.write_summary(&summary, true).err();
        let llm = match self.env.llm.log.lock() {
            Ok(l) => l.summary().clone(),
            Err(p) => p.into_inner().summary().clone(),
        };
        Outcome {
            summary,
            out: self.opts.out.clone(),
            interrupted,
            summary_error,
            llm,
        }
    }

    /// The simulator steps per tick (the tick period over the physics step).
    pub fn steps_per_tick(&self) -> u64 {
        ((1.0 / TICK_HZ / self.env.robot.physics_dt()).round() as u64).max(1)
    }

    /// One period of the run: ticks the tree at the simulator's time, then
    /// steps the simulator `steps` times (unless the tree finished). The run
    /// loop is this plus the checks between ticks (time bound, interrupt,
    /// summary, pacing); tests drive it directly.
    pub fn step(&mut self, steps: u64) -> Result<TickOutcome, canopy_runtime::TickError> {
        let now = self.env.robot.time();
        let out = self.tree.tick(&mut self.env, now)?;
        if !matches!(out, TickOutcome::Finished(_)) {
            let sim = self.env.robot_mut(&self.owner);
            for _ in 0..steps {
                sim.step();
            }
        }
        Ok(out)
    }

    /// Success from ground truth: every requested item carried and the
    /// robot in the pickup zone.
    fn judge(&self, tree_ok: bool) -> (bool, String) {
        let truth = self.env.robot.ground_truth();
        let mut missing = Vec::new();
        for (i, item) in Item::ALL.iter().enumerate() {
            let want = self.requested().get(*item);
            let have = truth.carried[i];
            if have < want {
                missing.push(format!("{} {}/{}", item.key(), have, want));
            }
        }
        match (missing.is_empty(), truth.in_pickup_zone, tree_ok) {
            (true, true, true) if self.requested().total() == 0 => {
                (true, "nothing to collect; the robot is in the pickup zone".into())
            }
            (true, true, true) => {
                let why = "every item collected and the robot is in the pickup zone";
                (true, why.into())
            }
            (true, true, false) => {
                let why = "the tree failed although the items were delivered";
                (false, why.into())
            }
            (false, _, _) => (
                false,
                format!(
                    "items missing ({}); the tree ended with {}",
                    missing.join(", "),
                    if tree_ok { "success" } else { "failure" }
                ),
            ),
            (true, false, _) => (
                false,
                format!(
                    "every item collected but the robot is not in the pickup zone (tree ended with {})",
                    if tree_ok { "success" } else { "failure" }
                ),
            ),
        }
    }

    fn summary(&self, success: bool, reason: &str, sim_time: f64) -> Summary {
        Summary::collect(self, success, reason, sim_time)
    }

    /// Replaces `summary.json` now (`sync`: forced to disk, for the final one).
    fn write_summary(&self, s: &Summary, sync: bool) -> Result<(), String> {
        let Some(dir) = &self.opts.out else {
            return Ok(());
        };
        let path = dir.join("summary.json");
        let bytes = canopy_nodes::files::json_bytes(&path, s).map_err(|e| e.to_string())?;
        canopy_nodes::files::replace_file(&path, &bytes, sync).map_err(|e| e.to_string())
    }

    /// Queues the in-progress `summary.json` on the writer thread (not
    /// synced: it is replaced every simulated second; a failure comes back
    /// through [`Env::collect_file_errors`]).
    fn queue_summary(&self, s: &Summary) -> Result<(), String> {
        let (Some(dir), Some(q)) = (&self.opts.out, &self.env.record.files) else {
            return self.write_summary(s, false);
        };
        let path = dir.join("summary.json");
        let bytes = canopy_nodes::files::json_bytes(&path, s).map_err(|e| e.to_string())?;
        q.replace(path, bytes, false);
        Ok(())
    }

    /// What the mission must deliver: the order the tree's `parse_order`
    /// leaf set; before it ran, the configuration's order; nothing at all
    /// for a tree without `parse_order` (an exploration mission).
    pub(crate) fn requested(&self) -> Order {
        match self.env.mission.order.requested {
            Some(o) => o,
            None if self.parses_order => self.requested,
            None => Order::default(),
        }
    }

    pub(crate) fn wall_time(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }
}

/// Initial blackboard entries the shipped trees read (absent keys are
/// skipped: a tree that does not use them does not declare them).
fn seed_blackboard(tree: &mut Tree<SimEnv>, config: &MissionConfig) {
    let bb = tree.blackboard_mut();
    bb.set_by_key("policy", config.policy.label().to_string());
    bb.set_by_key("order_text", config.order.clone());
}

/// The entries `seed_blackboard` writes, as literals: `canopy test` seeds
/// a scenario's tree with them so it sees what a run sees.
pub fn initial_entries(config: &MissionConfig) -> Vec<(String, canopy_runtime::ir::Value)> {
    use canopy_runtime::ir::Value;
    vec![
        ("policy".into(), Value::Str(config.policy.label().into())),
        ("order_text".into(), Value::Str(config.order.clone())),
    ]
}

/// Prepares and runs a mission.
pub fn run_mission(config: MissionConfig, opts: RunOptions) -> Result<Outcome, MissionError> {
    Ok(Mission::prepare(config, opts)?.run())
}
