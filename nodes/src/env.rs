//! The environment every leaf acts on: the robot plus the mission services
//! the leaves share (output files, order state, tag memory, counters).
//!
//! The runtime's executor hands `&mut Env<R>` to each leaf it ticks
//! (`ctx.env`). Services that need an out directory write nothing when the
//! environment was built without one ([`Env::new`]), so unit tests and
//! `canopy decide` need no files.

use crate::domain::Order;
use crate::files::{FileError, FileQueue};
use crate::history::{EventKind, HistoryClock, HistoryFacts, HistoryWriter};
use crate::llm::{LlmLog, LlmServices};
use crate::semantic_map::SemanticMap;
use crate::topo_map::TopoMap;
use canopy_port::{DetClass, PortError, Robot, Stamped, TagDetection, Twist};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Where a run writes its files (README.md, "What a run writes").
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct OutPaths {
    /// The run directory; `None` writes nothing.
    pub dir: Option<PathBuf>,
}

impl OutPaths {
    /// Paths under `dir`.
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        OutPaths {
            dir: Some(dir.into()),
        }
    }

    fn file(&self, name: &str) -> Option<PathBuf> {
        self.dir.as_ref().map(|d| d.join(name))
    }

    /// `semantic_map.json` (original format).
    pub fn semantic_map(&self) -> Option<PathBuf> {
        self.file("semantic_map.json")
    }

    /// `topo_map.json`, beside the semantic map.
    pub fn topo_map(&self) -> Option<PathBuf> {
        self.file(crate::topo_map::TOPO_MAP_FILE)
    }

    /// `history.jsonl`.
    pub fn history(&self) -> Option<PathBuf> {
        self.file("history.jsonl")
    }

    /// The text rendering of the history (original line formats).
    pub fn history_text(&self) -> Option<PathBuf> {
        self.file("historical_robot_trajectory.json")
    }

    /// `order.json` (the original `target_object_grasping.json` format).
    pub fn order(&self) -> Option<PathBuf> {
        self.file("order.json")
    }

    /// `llm_log.jsonl`.
    pub fn llm_log(&self) -> Option<PathBuf> {
        self.file("llm_log.jsonl")
    }
}

/// What the leaves remember of the AprilTag stream between ticks: the port
/// only gives the latest frame, but "a tag was seen within `tag_timeout`"
/// and "the last tag was far" need memory across frames.
#[derive(Clone, Debug, Default)]
pub struct TagMemory {
    last_seq: Option<u64>,
    /// Per tag id: (stamp last seen, z then).
    seen: BTreeMap<u32, (f64, f64)>,
    /// The nearest tag (min z) of the latest non-empty frame: (stamp, detection).
    nearest: Option<(f64, TagDetection)>,
}

impl TagMemory {
    /// Takes in a frame if it is new (by `seq`).
    pub fn ingest(&mut self, frame: &Stamped<Vec<TagDetection>>) {
        if self.last_seq == Some(frame.seq) {
            return;
        }
        self.last_seq = Some(frame.seq);
        let mut best: Option<TagDetection> = None;
        for d in &frame.data {
            self.seen.insert(d.id, (frame.stamp, d.z));
            if best.is_none_or(|b| d.z < b.z) {
                best = Some(*d);
            }
        }
        if let Some(b) = best {
            self.nearest = Some((frame.stamp, b));
        }
    }

    /// Stamp and z of the last sighting of `id` (`None`: any tag).
    pub fn last_seen(&self, id: Option<u32>) -> Option<(f64, f64)> {
        match id {
            Some(id) => self.seen.get(&id).copied(),
            None => self.nearest.map(|(t, d)| (t, d.z)),
        }
    }

    /// The nearest tag of the latest frame that had one.
    pub fn nearest(&self) -> Option<(f64, TagDetection)> {
        self.nearest
    }

    /// Forgets everything (a new run).
    pub fn clear(&mut self) {
        *self = TagMemory::default();
    }
}

/// The order as the mission sees it: what was asked, what is still
/// wanted, what was collected (verified grasps only).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OrderState {
    /// `None` until an order was parsed or given.
    pub requested: Option<Order>,
    pub remaining: Order,
    pub collected: Order,
}

impl OrderState {
    /// Starts a new order.
    pub fn set(&mut self, order: Order) {
        self.requested = Some(order);
        self.remaining = order;
        self.collected = Order::default();
    }

    /// Every requested item collected (false while no order is known).
    pub fn is_complete(&self) -> bool {
        self.requested.is_some() && self.remaining.is_complete()
    }
}

/// Counters for the run summary.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Counters {
    /// Recovery branches taken (counted by the `note_recovery` leaf).
    pub recoveries: u32,
    /// `start_grasp` calls.
    pub grasp_attempts: u32,
    /// Grasps the gripper reported failed, or that verification rejected.
    pub grasp_failures: u32,
    /// Grasps verified (object gone) and decremented from the order.
    pub grasps_verified: u32,
    /// `enter_store` successes.
    pub stores_entered: u32,
    /// `semantic_mapping` successes.
    pub junctions_mapped: u32,
    /// `semantic_mapping` windows that saw nothing usable.
    pub mapping_failures: u32,
    /// Decisions made by `decide_next_action`.
    pub decisions: u32,
    /// Primitive failures (timeouts, lost sensors, ...).
    pub primitive_failures: u32,
    /// History events recorded ([`Env::record_event`]).
    pub history_events: u32,
}

/// Proof that the leaf being ticked holds the base channel in this tick:
/// made only from a runtime [`Claim`](canopy_runtime::Claim) of
/// [`BASE`](crate::primitives::BASE) (see
/// [`claim_base`](crate::primitives::claim_base)), it cannot outlive the
/// tick. [`RobotHandle::command_velocity`] asks for it, so only the base's
/// current holder can command velocity.
#[derive(Debug)]
pub struct BaseClaim<'t> {
    _claim: canopy_runtime::Claim<'t>,
}

impl<'t> BaseClaim<'t> {
    /// The base claim in `claim`, if it is a claim of the base.
    pub fn new(claim: canopy_runtime::Claim<'t>) -> Option<Self> {
        (claim.channel() == crate::primitives::BASE).then_some(BaseClaim { _claim: claim })
    }
}

/// The key to the robot itself, for the program that owns the run (steps a
/// simulator, stops the base after an error): made only by the
/// constructors that return it ([`Env::with_owner`],
/// [`Env::with_out_dir`]), never by a leaf.
#[derive(Debug)]
pub struct Owner {
    _private: (),
}

/// The robot as leaves see it: every reading (through `Deref`), the
/// gripper and the order text, and velocity only with a [`BaseClaim`].
///
/// A leaf cannot command the base without claiming it:
/// ```compile_fail
/// use canopy_nodes::env::Env;
/// use canopy_port::{Robot, Twist};
/// fn drive<R: Robot>(env: &mut Env<R>) {
///     env.robot.command_velocity(Twist::new(0.3, 0.0, 0.0));
/// }
/// ```
/// nor reach the robot itself:
/// ```compile_fail
/// use canopy_nodes::env::Env;
/// use canopy_port::{Robot, Twist};
/// fn drive<R: Robot>(env: &mut Env<R>) {
///     let r: &mut R = &mut env.robot;
///     r.command_velocity(Twist::new(0.3, 0.0, 0.0));
/// }
/// ```
/// nor keep a claim for a later tick:
/// ```compile_fail
/// use canopy_nodes::env::{BaseClaim, Env};
/// use canopy_nodes::primitives::claim_base;
/// use canopy_port::Robot;
/// use canopy_runtime::{Ctx, Leaf, Status};
/// struct Hoarder(Option<BaseClaim<'static>>);
/// impl<R: Robot> Leaf<Env<R>> for Hoarder {
///     fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
///         self.0 = claim_base(ctx);
///         Status::Success
///     }
/// }
/// ```
/// The claimed path compiles:
/// ```
/// use canopy_nodes::env::Env;
/// use canopy_nodes::primitives::claim_base;
/// use canopy_port::{Robot, Twist};
/// use canopy_runtime::{Ctx, Status};
/// fn drive<R: Robot>(ctx: &mut Ctx<'_, Env<R>>) -> Status {
///     let Some(base) = claim_base(ctx) else {
///         return Status::Failure;
///     };
///     ctx.env.robot.command_velocity(&base, Twist::new(0.3, 0.0, 0.0));
///     Status::Running
/// }
/// ```
pub struct RobotHandle<R>(R);

impl<R> std::ops::Deref for RobotHandle<R> {
    type Target = R;
    fn deref(&self) -> &R {
        &self.0
    }
}

impl<R: Robot> RobotHandle<R> {
    /// Commands the base; `_base` proves this leaf holds it this tick.
    pub fn command_velocity(&mut self, _base: &BaseClaim<'_>, cmd: Twist) {
        self.0.command_velocity(cmd);
    }

    /// See [`Robot::start_grasp`].
    pub fn start_grasp(&mut self, class: DetClass, point: [f64; 3]) -> Result<(), PortError> {
        self.0.start_grasp(class, point)
    }

    /// See [`Robot::reset_gripper`].
    pub fn reset_gripper(&mut self) {
        self.0.reset_gripper();
    }

    /// See [`Robot::take_order_text`].
    pub fn take_order_text(&mut self) -> Option<String> {
        self.0.take_order_text()
    }
}

/// The environment of the leaves, grouped by what they touch: the robot
/// (through its handle), the mission's state, the run's record, and the
/// LLM services.
pub struct Env<R> {
    /// The robot, through the port only; commanding the base takes a
    /// [`BaseClaim`], full access an [`Owner`] key.
    pub robot: RobotHandle<R>,
    /// What the mission knows and decides from.
    pub mission: MissionState,
    /// What the run records for its summary and files.
    pub record: RunRecord,
    /// The LLM endpoint and log the LLM leaves share.
    pub llm: LlmServices,
}

/// The mission's state: the order, the maps and what the leaves remember
/// between ticks.
#[derive(Default)]
pub struct MissionState {
    /// The order and what was collected.
    pub order: OrderState,
    /// Latest order text received (from a port, a parameter or the robot).
    pub order_text: Option<String>,
    /// AprilTag memory across frames.
    pub tags: TagMemory,
    /// The semantic map (a run may start from an existing one).
    pub map: SemanticMap,
    /// The topological map, built from the history events as they are
    /// recorded (a run may start from an existing one).
    pub topo: TopoMap,
    /// The bounded facts of the history so far (kept with or without a file).
    pub facts: HistoryFacts,
    /// The junction the robot last mapped (its map name, `junction_3`).
    pub current_junction: Option<String>,
    /// When the last mapping window ended (starts the approach cooldown).
    pub last_mapping_end: Option<f64>,
}

/// The run's record: where files go, the history writer, counters and
/// the failures for the summary.
pub struct RunRecord {
    /// Where files go.
    pub out: OutPaths,
    /// The run's clock for history events.
    pub clock: HistoryClock,
    /// `history.jsonl`, when writing files.
    pub history: Option<HistoryWriter>,
    /// The writer thread every run file goes through (`None`: no out
    /// directory). Its failures reach `io_errors` through
    /// [`Env::collect_file_errors`].
    pub files: Option<FileQueue>,
    /// Summary counters.
    pub counters: Counters,
    /// Why primitives failed, latest last (bounded, for the summary; the
    /// trace keeps every one, in the tick where it happened).
    pub failures: Vec<String>,
    /// Failure reasons dropped from `failures` (the oldest go first).
    pub failures_dropped: u32,
    /// File writes that failed (the run goes on; the summary reports them).
    pub io_errors: Vec<String>,
    /// Decisions that were meant to come from the LLM but came from the rules.
    pub policy_fallbacks: u32,
}

impl Default for RunRecord {
    fn default() -> Self {
        RunRecord {
            out: OutPaths::default(),
            clock: HistoryClock::new(0.0),
            history: None,
            files: None,
            counters: Counters::default(),
            failures: Vec::new(),
            failures_dropped: 0,
            io_errors: Vec::new(),
            policy_fallbacks: 0,
        }
    }
}

/// Records why the leaf being ticked fails: in this tick's trace line
/// (`reasons`, see `canopy_runtime::Ctx::fail_reason`) and in the run's
/// failure list ([`Env::note_failure`]). The leaf then returns
/// `Status::Failure`.
pub fn leaf_failed<R: Robot>(ctx: &mut canopy_runtime::Ctx<'_, Env<R>>, reason: &str) {
    ctx.fail_reason(reason);
    let path = ctx.node_path().to_string();
    ctx.env.note_failure(&path, reason);
}

/// The most failure reasons kept.
const MAX_FAILURES: usize = 64;

impl<R> Env<R> {
    /// The robot itself, for the run's owner (between ticks).
    pub fn robot_mut(&mut self, _owner: &Owner) -> &mut R {
        &mut self.robot.0
    }

    /// Gives the robot back.
    pub fn into_robot(self) -> R {
        self.robot.0
    }
}

impl<R: Robot> Env<R> {
    /// An environment that writes no files, with the key to its robot.
    pub fn with_owner(robot: R) -> (Self, Owner) {
        (Env::new(robot), Owner { _private: () })
    }

    /// Stops the base outside any tick (after a tick error, on Ctrl-C).
    pub fn stop_base(&mut self, _owner: &Owner) {
        self.robot.0.command_velocity(Twist::ZERO);
    }

    /// An environment that writes no files.
    pub fn new(robot: R) -> Self {
        Env {
            robot: RobotHandle(robot),
            mission: MissionState::default(),
            record: RunRecord::default(),
            llm: LlmServices::offline(),
        }
    }

    /// An environment writing the run's files into `dir` (created if
    /// needed): `history.jsonl` and `llm_log.jsonl` are created at once, the
    /// map and order files when first written. `run_start_unix` (read once
    /// by the run's owner, never inside a tick) anchors the history clock.
    pub fn with_out_dir(
        robot: R,
        dir: &Path,
        run_start_unix: f64,
    ) -> Result<(Self, Owner), EnvError> {
        std::fs::create_dir_all(dir).map_err(|e| EnvError::OutDir {
            path: dir.to_path_buf(),
            message: e.to_string(),
        })?;
        let mut env = Env::new(robot);
        env.record.out = OutPaths::new(dir);
        env.record.clock = HistoryClock::new(run_start_unix);
        let files = FileQueue::start().map_err(|e| EnvError::File(e.to_string()))?;
        if let (Some(p), Some(text)) = (env.record.out.history(), env.record.out.history_text()) {
            env.record.history = Some(
                HistoryWriter::create(&p, env.record.clock)
                    .and_then(|w| w.with_text(&text))
                    .and_then(|w| w.queued(&files))
                    .map_err(|e| EnvError::File(e.to_string()))?,
            );
        }
        env.record.files = Some(files);
        if let Some(p) = env.record.out.llm_log() {
            let mut log = LlmLog::create(&p).map_err(|e| EnvError::File(e.to_string()))?;
            if let Some(files) = &env.record.files {
                log = log
                    .queued(files)
                    .map_err(|e| EnvError::File(e.to_string()))?;
            }
            env.llm.log = log.shared();
        }
        Ok((env, Owner { _private: () }))
    }

    /// Records a history event at robot time `t`: into the facts, and into
    /// `history.jsonl` when writing files (a write error is kept, not fatal).
    pub fn record_event(&mut self, t: f64, kind: EventKind) {
        let ev = self.record.clock.event(t, kind);
        self.record.counters.history_events += 1;
        self.mission.facts.apply(&ev);
        if self.mission.topo.apply(&ev) {
            self.save_topo();
        }
        if let Some(w) = self.record.history.as_mut() {
            if let Err(e) = w.record(t, ev.kind) {
                self.note_io_error(e.to_string());
            }
        }
    }

    /// Replaces a run file with `bytes`, fsync'ed: through the writer
    /// thread when there is one (the tick goes on at once), else directly.
    fn replace_file(&mut self, path: PathBuf, bytes: Result<Vec<u8>, FileError>) {
        let result = bytes.and_then(|b| match &self.record.files {
            Some(q) => {
                q.replace(path, b, true);
                Ok(())
            }
            None => crate::files::write_atomic(&path, &b),
        });
        if let Err(e) = result {
            self.note_io_error(e.to_string());
        }
    }

    /// Saves the semantic map into the out directory (no-op without one).
    pub fn save_map(&mut self) {
        if let Some(p) = self.record.out.semantic_map() {
            let bytes = crate::files::json_bytes(&p, &self.mission.map);
            self.replace_file(p, bytes);
        }
    }

    /// Saves the topological map into the out directory (no-op without one).
    pub fn save_topo(&mut self) {
        if let Some(p) = self.record.out.topo_map() {
            let bytes = crate::files::json_bytes(&p, &self.mission.topo);
            self.replace_file(p, bytes);
        }
    }

    /// Writes the remaining order into the out directory's order file.
    pub fn save_order(&mut self) {
        if let Some(p) = self.record.out.order() {
            let bytes = crate::order::order_file_bytes(&self.mission.order.remaining);
            self.replace_file(p, Ok(bytes));
        }
    }

    /// Waits until every queued file write is done, then takes its
    /// failures into `io_errors` (the end of a run, a signal).
    pub fn flush_files(&mut self) {
        if let Some(q) = &self.record.files {
            q.flush();
        }
        self.collect_file_errors();
    }

    /// Takes the writer thread's failures so far into `io_errors`
    /// (between ticks; a failed write is never silent).
    pub fn collect_file_errors(&mut self) {
        let errors = match &self.record.files {
            Some(q) => q.take_errors(),
            None => return,
        };
        for e in errors {
            self.note_io_error(e);
        }
    }

    /// Takes in the latest tag frame (cheap when it was seen already).
    pub fn observe_tags(&mut self) {
        if let Some(f) = self.robot.tags() {
            self.mission.tags.ingest(f);
        }
    }

    /// Records why a primitive failed (`path`: the node path), stamped
    /// with the robot time: `t=12.35 main > ... > enter_store: <reason>`.
    pub fn note_failure(&mut self, path: &str, reason: &str) {
        self.record.counters.primitive_failures += 1;
        if self.record.failures.len() >= MAX_FAILURES {
            self.record.failures.remove(0);
            self.record.failures_dropped += 1;
        }
        let t = self.robot.now();
        self.record
            .failures
            .push(format!("t={t:.2} {path}: {reason}"));
    }

    /// Records a recovery (`note_recovery`) beside the failures it
    /// recovers from, stamped and bounded like them:
    /// `t=12.35 main > ... > note_recovery: recovery: <reason>`. A node
    /// whose own name already says so (`recovery`, `recover_x`) is not
    /// followed by a second `recovery:`.
    pub fn note_recovery(&mut self, path: &str, reason: &str) {
        self.record.counters.recoveries += 1;
        if self.record.failures.len() >= MAX_FAILURES {
            self.record.failures.remove(0);
            self.record.failures_dropped += 1;
        }
        let last = path.rsplit(" > ").next().unwrap_or(path);
        let named = last.to_ascii_lowercase().starts_with("recover");
        let t = self.robot.now();
        self.record.failures.push(match (named, reason.is_empty()) {
            (true, false) => format!("t={t:.2} {path}: {reason}"),
            (true, true) => format!("t={t:.2} {path}"),
            (false, _) => format!("t={t:.2} {path}: recovery: {reason}"),
        });
    }

    /// Records a failed file write.
    pub fn note_io_error(&mut self, message: String) {
        if self.record.io_errors.len() < MAX_FAILURES {
            self.record.io_errors.push(message);
        }
    }
}

/// Errors setting up an environment.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    #[error("cannot create the output directory {path}: {message}")]
    OutDir { path: PathBuf, message: String },
    #[error("{0}")]
    File(String),
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A tag detection at depth `z` (the other leaves' tests use it too).
    pub(crate) fn tag(id: u32, z: f64) -> TagDetection {
        TagDetection {
            id,
            z,
            ..Default::default()
        }
    }

    #[test]
    fn tag_memory_keeps_the_nearest_and_ignores_repeated_frames() {
        let mut m = TagMemory::default();
        m.ingest(&Stamped {
            seq: 1,
            stamp: 1.0,
            data: vec![tag(3, 0.9), tag(4, 0.5)],
        });
        assert_eq!(m.last_seen(None), Some((1.0, 0.5)));
        assert_eq!(m.last_seen(Some(3)), Some((1.0, 0.9)));
        // An empty frame keeps the memory.
        m.ingest(&Stamped {
            seq: 2,
            stamp: 1.1,
            data: vec![],
        });
        assert_eq!(m.last_seen(None), Some((1.0, 0.5)));
        // The same seq again is ignored even with other content.
        m.ingest(&Stamped {
            seq: 2,
            stamp: 9.0,
            data: vec![tag(1, 0.1)],
        });
        assert_eq!(m.last_seen(Some(1)), None);
    }

    #[test]
    fn order_state_is_complete_only_once_an_order_is_known() {
        let mut s = OrderState::default();
        assert!(!s.is_complete());
        s.set(Order::default());
        assert!(s.is_complete());
        s.set(Order::EXAMPLE);
        assert!(!s.is_complete());
    }
}
