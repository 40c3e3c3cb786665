//! The executor: a loaded tree, built over bonsai-bt, ticked on an
//! injected clock.
//!
//! # How a tree maps onto bonsai
//! `sequence`, `fallback` and their reactive forms, `inverter`,
//! `force_success`, `force_failure` and `if_then_else` are bonsai's own
//! nodes (`Sequence`, `Select`, `.memory(false)`, `Invert`,
//! `AlwaysSucceed`, `If`); `subtree` is transparent. Leaves are bonsai
//! actions whose id indexes the node table. `parallel`, `timeout`, `retry`
//! and `repeat` are *boundary* nodes: a bonsai action whose handler ticks a
//! nested bonsai tree per child, implemented here because bonsai lacks them
//! or does not halt (its `Timeout` abandons a running child without telling
//! it). `wait` is a built-in leaf on the injected clock.
//!
//! bonsai's reactive nodes re-create each child's state on every tick: a
//! composite child would allocate and restart from scratch each tick. Each
//! composite child of a reactive node is therefore wrapped in a boundary
//! node too, which keeps its state and costs no allocation while it runs.
//! Nodes that keep no state of their own are evaluated *inline* by the
//! handler instead (no bonsai state, nothing to reset): a decorator over an
//! action, and any guard made only of condition leaves under sequence,
//! fallback, if_then_else, decorator and subtree kinds (conditions never
//! run, so memory makes no difference there).
//!
//! # Halting
//! A node that returned Running and is not ticked in the next tick is
//! halted before that tick returns. Boundary nodes halt their running
//! descendants at once when they finish (a parallel reaching a threshold, a
//! timeout firing); a nested tree whose root finishes halts whatever still
//! runs below it; the root finishing, an error, and [`Tree::halt_all`]
//! halt everything. Halting a leaf calls [`Leaf::on_halted`]; its next tick
//! calls [`Leaf::on_start`] again.
//!
//! `retry` and `repeat` start the next attempt or iteration on the next
//! tick, never twice in one tick: every node is ticked at most once per
//! tick, and `repeat` forever over an instant child cannot hang a tick.
//!
//! # Cost
//! A tick with tracing off does no allocation in steady state (a running
//! leaf, nothing advancing): per-node state lives in vectors sized at build,
//! "ticked this tick" is a per-node epoch stamp.

mod build;
mod runner;
mod sched;

pub use runner::{RunEnd, RunReport, Runner, Step};

use bonsai_bt::{Event, UpdateArgs, BT};

use crate::ir::{OnFinish, SourceLoc};
use crate::leaf::{Blackboard, Leaf, Status, TickError};
use crate::trace::writer::{BbWrites, TickView, TraceSink};
use crate::trace::{EndRecord, EndStatus, Header, NodeInfo, FORMAT, VERSION};
use sched::{halt_node, Arbiter, Inline, Role, Sched};

/// The action id of the internal "always fail" node that stands for a
/// missing `else` branch of `if_then_else`.
const FAIL_ACTION: u32 = u32::MAX;

/// One node of the expanded tree, as the node table of the trace shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeMeta {
    /// Preorder index over the expanded main tree; the root is 0.
    pub id: u32,
    pub parent: Option<u32>,
    /// A control keyword (`sequence`, `wait`, ...), or `action` /
    /// `condition` for a registered leaf.
    pub kind: &'static str,
    /// The registered leaf type, for leaves.
    pub leaf_type: Option<String>,
    /// The user-given `name:`.
    pub name: Option<String>,
    /// E.g. `main > reactive_sequence[1] > repeat > sequence[2] > subtree`:
    /// the tree name, each ancestor as `keyword[i]` (`i` the child index,
    /// none for single-child kinds), then the node's name or keyword.
    pub path: String,
    pub loc: SourceLoc,
    /// One past the last id of this node's subtree: its descendants are
    /// `id + 1 .. end`.
    pub end: u32,
    /// Blackboard keys this leaf's output ports write.
    pub writes: Vec<String>,
}

impl NodeMeta {
    /// The node as the trace header lists it.
    pub fn to_trace(&self) -> NodeInfo {
        NodeInfo {
            id: self.id,
            parent: self.parent,
            kind: self.kind.to_string(),
            leaf_type: self.leaf_type.clone(),
            name: self.name.clone(),
            path: self.path.clone(),
            file: self.loc.file.display().to_string(),
            line: self.loc.line,
            col: self.loc.col,
            writes: self.writes.clone(),
        }
    }
}

/// What one tick did to the tree as a whole.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TickOutcome {
    /// The root is still running.
    Running,
    /// The root finished and the tree restarts it on the next tick
    /// ([`OnFinish::Restart`], a controller).
    Restarting(Status),
    /// The root finished and the run is over ([`OnFinish::End`], a
    /// mission); later ticks return this again and tick nothing.
    Finished(Status),
}

impl TickOutcome {
    /// The root's status this tick.
    pub fn status(self) -> Status {
        match self {
            TickOutcome::Running => Status::Running,
            TickOutcome::Restarting(s) | TickOutcome::Finished(s) => s,
        }
    }
}

/// What the trace header records about the run besides the tree.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceMeta {
    /// Free-form run configuration (tree file, world, order, policy...).
    pub config: serde_json::Value,
    pub seed: u64,
    pub rate_hz: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum BoundaryKind {
    /// Keeps a reactive node's composite child alive across ticks.
    Wrapper,
    Parallel {
        success: u32,
        failure: u32,
    },
    Timeout {
        seconds: f64,
    },
    Retry {
        attempts: u32,
    },
    Repeat {
        count: Option<u32>,
    },
}

/// A boundary node's state.
pub(crate) struct Boundary {
    kind: BoundaryKind,
    /// Its children's nested trees: `bts[first .. first + len]`.
    first: u32,
    len: u32,
    /// When it started (timeout).
    started: f64,
    /// Failed attempts (retry) or finished iterations (repeat).
    count: u32,
    successes: u32,
    failures: u32,
    /// Parallel: which children finished, and how.
    done: Vec<Option<Status>>,
}

impl Boundary {
    pub(crate) fn new(kind: BoundaryKind, first: u32, len: u32) -> Boundary {
        let done = match kind {
            BoundaryKind::Parallel { .. } => vec![None; len as usize],
            _ => Vec::new(),
        };
        Boundary {
            kind,
            first,
            len,
            started: 0.0,
            count: 0,
            successes: 0,
            failures: 0,
            done,
        }
    }
}

#[derive(Clone, Debug)]
enum Phase {
    Active,
    Ended(Status),
    Failed(TickError),
}

struct TraceState {
    sink: Box<dyn TraceSink>,
    /// The tick's `(id, status)` list, reused.
    nodes: Vec<(u32, Status)>,
    ended: bool,
}

/// A per-tick hook: called once at the end of every traced tick with the
/// environment; what it returns goes on the tick line as `robot` (see
/// [`crate::trace::TickRecord::robot`]). The runtime never looks inside.
pub type TickProbe<C> = Box<dyn FnMut(&C, &TickInfo<'_>) -> Option<serde_json::Value> + Send>;

/// What the executor knows about the tick a [`TickProbe`] is called for.
pub struct TickInfo<'a> {
    /// Tick number, from 0 (as in the trace).
    pub tick: u64,
    /// Time of the tick.
    pub t: f64,
    channels: &'a [sched::ChannelState],
}

impl TickInfo<'_> {
    /// The leaf (node id) that claimed exclusive channel `name` most
    /// recently, in this tick or earlier; `None` if no leaf ever did.
    pub fn commander(&self, name: &str) -> Option<u32> {
        self.channels
            .iter()
            .find(|c| c.channel.0 == name)
            .and_then(|c| c.last.map(|(leaf, _)| leaf))
    }
}

/// A runnable tree over environment `C`.
pub struct Tree<C> {
    main: String,
    on_finish: OnFinish,
    nodes: Vec<NodeMeta>,
    roles: Vec<Role>,
    /// Children of node `i`: `kid_list[kid_start[i] .. kid_start[i + 1]]`.
    kid_start: Vec<u32>,
    kid_list: Vec<u32>,
    /// `parent` as a plain index (`u32::MAX` for the root), for the trace walk.
    parent_ix: Vec<u32>,
    root_bt: Option<BT<u32, ()>>,
    /// The root tree must be reset before the next tick (it finished or was halted).
    root_stale: bool,
    bts: Vec<Option<BT<u32, ()>>>,
    /// `bt_used[k]`: nested tree `k` was ticked since its last reset.
    bt_used: Vec<bool>,
    /// The node at the root of each nested tree.
    bt_root: Vec<u32>,
    boundaries: Vec<Boundary>,
    leaves: Vec<Option<Box<dyn Leaf<C>>>>,
    sched: Sched,
    bb: Blackboard,
    trace: Option<TraceState>,
    probe: Option<TickProbe<C>>,
    phase: Phase,
    /// The tree sources' digest, for the trace header.
    tree_hash: Option<String>,
}

impl<C> Tree<C> {
    /// The name of the tree being run.
    pub fn name(&self) -> &str {
        &self.main
    }

    /// Whether the tree ends or restarts when its root finishes.
    pub fn on_finish(&self) -> OnFinish {
        self.on_finish
    }

    /// The node table (index = node id).
    pub fn nodes(&self) -> &[NodeMeta] {
        &self.nodes
    }

    /// The digest of the tree sources it was built from
    /// ([`crate::ir::TreeSet::digest`]).
    pub fn tree_hash(&self) -> Option<&str> {
        self.tree_hash.as_deref()
    }

    /// The node with this path, if any.
    pub fn node_by_path(&self, path: &str) -> Option<&NodeMeta> {
        self.nodes.iter().find(|n| n.path == path)
    }

    pub fn blackboard(&self) -> &Blackboard {
        &self.bb
    }

    /// For the embedding program's glue (initial entries, reading results).
    /// Entries written here appear in the next tick's trace line.
    pub fn blackboard_mut(&mut self) -> &mut Blackboard {
        &mut self.bb
    }

    /// Ticks done so far.
    pub fn ticks(&self) -> u64 {
        self.sched.epoch
    }

    /// Whether an [`OnFinish::End`] tree has finished (or a tick failed).
    pub fn is_finished(&self) -> bool {
        !matches!(self.phase, Phase::Active)
    }

    /// Ids of the nodes that are Running now, in the order they started.
    pub fn running(&self) -> &[u32] {
        &self.sched.running_list
    }

    /// The trace header for this tree.
    pub fn trace_header(&self, meta: &TraceMeta) -> Header {
        Header {
            format: FORMAT.to_string(),
            version: VERSION,
            main: self.main.clone(),
            nodes: self.nodes.iter().map(NodeMeta::to_trace).collect(),
            config: meta.config.clone(),
            seed: meta.seed,
            rate_hz: meta.rate_hz,
            tree_hash: self.tree_hash.clone(),
        }
    }

    /// Starts tracing into `sink`: writes the header now, then one line per
    /// tick. Replaces (and drops) a previous sink.
    pub fn set_trace(
        &mut self,
        mut sink: Box<dyn TraceSink>,
        meta: &TraceMeta,
    ) -> Result<(), TickError> {
        sink.header(&self.trace_header(meta)).map_err(trace_err)?;
        self.trace = Some(TraceState {
            sink,
            nodes: Vec::with_capacity(self.nodes.len()),
            ended: false,
        });
        self.sched.tracing = true;
        Ok(())
    }

    /// Sets the hook whose value each traced tick line carries as `robot`
    /// (the probe is not called while no trace is attached).
    pub fn set_tick_probe(&mut self, probe: TickProbe<C>) {
        self.probe = Some(probe);
    }

    /// Stops tracing and hands the sink back.
    pub fn take_trace(&mut self) -> Option<Box<dyn TraceSink>> {
        self.sched.tracing = false;
        self.trace.take().map(|t| t.sink)
    }

    /// Ticks the root once at time `now` (seconds on the injected clock;
    /// `dt` is the difference to the previous tick, and time never goes
    /// back). Leaves that ran last tick and were not ticked now are halted
    /// before this returns.
    ///
    /// On an error (an exclusive-channel violation, a leaf's
    /// [`crate::Ctx::fail`], the trace sink failing) everything running is
    /// halted, the trace gets the tick and an `error` end line, and this and
    /// every later tick return the error.
    pub fn tick(&mut self, env: &mut C, now: f64) -> Result<TickOutcome, TickError> {
        match &self.phase {
            Phase::Active => {}
            Phase::Ended(s) => return Ok(TickOutcome::Finished(*s)),
            Phase::Failed(e) => return Err(e.clone()),
        }
        self.sched.set_time(now);
        self.sched.last_now = Some(self.sched.now);
        self.sched.epoch += 1;

        let status = self.tick_root(env);
        if status == Status::Running && self.sched.error.is_none() {
            self.sweep(env);
        }
        if status != Status::Running || self.sched.error.is_some() {
            // Also when the sweep itself failed (an `on_halted` error):
            // every leaf is halted, whatever one of them does.
            self.halt_everything(env);
        }
        let error = self.sched.error.take();
        let outcome = match (&error, status) {
            (Some(_), _) => None,
            (None, Status::Running) => Some(TickOutcome::Running),
            (None, s) => Some(match self.on_finish {
                OnFinish::End => TickOutcome::Finished(s),
                OnFinish::Restart => TickOutcome::Restarting(s),
            }),
        };
        let robot = match (&mut self.probe, &self.trace) {
            (Some(probe), Some(tr)) if !tr.ended => probe(
                env,
                &TickInfo {
                    tick: self.sched.epoch - 1,
                    t: self.sched.now,
                    channels: &self.sched.channels,
                },
            ),
            _ => None,
        };
        let traced = self.write_tick(robot.as_ref());
        self.end_tick();
        if let Some(e) = error {
            self.phase = Phase::Failed(e.clone());
            // The run failed; a trace error on top of it adds nothing.
            let _ = self.write_end(EndStatus::Error, Some(e.to_string()));
            return Err(e);
        }
        traced?;
        let outcome = outcome.unwrap_or(TickOutcome::Running);
        if let TickOutcome::Finished(s) = outcome {
            self.phase = Phase::Ended(s);
            let end = match s {
                Status::Success => EndStatus::Success,
                _ => EndStatus::Failure,
            };
            self.write_end(end, None)?;
        }
        Ok(outcome)
    }

    /// Halts every running node (end of a mission, Ctrl-C, a test that
    /// stops early) and resets the tree: a later tick starts the root
    /// afresh. An attached trace gets its end line (`halted`, with the
    /// leaves halted) unless it already has one.
    pub fn halt_all(&mut self, env: &mut C, now: f64) -> Result<(), TickError> {
        self.sched.set_time(now);
        self.halt_everything(env);
        self.root_stale = true;
        if !matches!(self.phase, Phase::Failed(_)) {
            self.phase = Phase::Active;
        }
        let err = self.sched.error.take();
        let traced = self.write_end(EndStatus::Halted, None);
        self.sched.halted.clear();
        match err {
            Some(e) => Err(e),
            None => traced,
        }
    }

    fn event(&self) -> Event {
        UpdateArgs { dt: self.sched.dt }.into()
    }

    fn tick_root(&mut self, env: &mut C) -> Status {
        let Some(mut bt) = self.root_bt.take() else {
            self.internal(0, "the root tree is missing");
            return Status::Failure;
        };
        if self.root_stale || bt.is_finished() {
            bt.reset_bt();
            self.root_stale = false;
        }
        let ev = self.event();
        let r = bt.tick(&ev, &mut |a, _| {
            (to_bonsai(self.visit(*a.action, env)), a.dt)
        });
        self.root_bt = Some(bt);
        match r {
            Some((s, _)) => {
                let s = from_bonsai(s);
                if s != Status::Running {
                    self.root_stale = true;
                }
                s
            }
            None => {
                self.internal(0, "the root tree was ticked after it finished");
                Status::Failure
            }
        }
    }

    /// The action handler: ticks node `id` (a leaf or a boundary node).
    fn visit(&mut self, id: u32, env: &mut C) -> Status {
        if id == FAIL_ACTION {
            return Status::Failure;
        }
        if self.sched.error.is_some() {
            return Status::Failure;
        }
        let i = id as usize;
        let was_running = self.sched.running[i];
        if !was_running && self.sched.starts_action[i] {
            // Halt before start: an action starting under a reactive
            // fallback preempts the lower-priority branch that runs.
            self.halt_preempted(i, env);
            if self.sched.error.is_some() {
                return Status::Failure;
            }
        }
        self.sched.stamp[i] = self.sched.epoch;
        if self.sched.tracing && self.sched.hstamp[i] == self.sched.epoch {
            // Halted earlier in this tick, ticked again now.
            self.sched.restarted.push(id);
        }
        let s = match self.roles[i] {
            Role::Leaf => self.tick_leaf(i, was_running, env),
            Role::Boundary(b) => self.tick_boundary(i, b as usize, was_running, env),
            Role::Inline(k) => self.tick_inline(i, k, env),
            Role::Derived(_) => {
                self.internal(i, "a native node was ticked as an action");
                Status::Failure
            }
        };
        let is_leaf = self.roles[i] == Role::Leaf;
        if !was_running && s == Status::Running {
            // A reactive parent now runs this branch: the later ones it
            // ran before are dropped (a reactive_sequence re-ticks its
            // earlier children; one that starts running drops the rest).
            self.halt_later_siblings(i, env);
        }
        match (was_running, s == Status::Running) {
            (false, true) if !self.sched.running[i] => {
                self.sched.running[i] = true;
                self.sched.running_list.push(id);
            }
            (true, false) => {
                self.sched.remove_running(id);
                if is_leaf {
                    self.sched.release_channels(id);
                }
            }
            (false, false) if is_leaf => self.sched.release_channels(id),
            _ => {}
        }
        if self.sched.tracing {
            self.record(id, s);
        }
        s
    }

    fn tick_leaf(&mut self, i: usize, was_running: bool, env: &mut C) -> Status {
        let Some(mut leaf) = self.leaves[i].take() else {
            self.internal(i, "leaf instance missing (re-entrant tick?)");
            return Status::Failure;
        };
        let (now, dt) = (self.sched.now, self.sched.dt);
        let reasons_before = self.sched.reasons.len();
        let s = {
            let mut arb = Arbiter {
                leaves: &mut self.leaves,
                sched: &mut self.sched,
                nodes: &self.nodes,
                roles: &self.roles,
                me: i as u32,
                starting: !was_running,
            };
            let mut ctx = crate::leaf::Ctx {
                env,
                bb: &mut self.bb,
                now,
                dt,
                path: &self.nodes[i].path,
                claims: &mut arb,
            };
            if was_running {
                leaf.on_running(&mut ctx)
            } else {
                leaf.on_start(&mut ctx)
            }
        };
        self.leaves[i] = Some(leaf);
        if s != Status::Failure {
            // A reason explains a failure; a leaf that did not fail has none.
            self.sched.reasons.truncate(reasons_before);
        }
        s
    }

    fn tick_boundary(&mut self, i: usize, b: usize, was_running: bool, env: &mut C) -> Status {
        if !was_running {
            self.start_boundary(b);
        }
        let (kind, first, len) = {
            let bd = &self.boundaries[b];
            (bd.kind, bd.first as usize, bd.len as usize)
        };
        match kind {
            BoundaryKind::Wrapper => self.tick_bt(first, env),
            BoundaryKind::Timeout { seconds } => {
                let elapsed = self.sched.now - self.boundaries[b].started;
                if elapsed + build::TIME_EPS >= seconds {
                    // Fires before the child is ticked again: the child
                    // runs `seconds`, not one tick more, and is halted now.
                    self.halt_below(i, env);
                    return Status::Failure;
                }
                self.tick_bt(first, env)
            }
            BoundaryKind::Retry { attempts } => match self.tick_bt(first, env) {
                Status::Failure => {
                    let bd = &mut self.boundaries[b];
                    bd.count += 1;
                    if bd.count >= attempts {
                        Status::Failure
                    } else {
                        Status::Running
                    }
                }
                s => s,
            },
            BoundaryKind::Repeat { count } => match self.tick_bt(first, env) {
                Status::Success => {
                    let bd = &mut self.boundaries[b];
                    bd.count += 1;
                    match count {
                        Some(n) if bd.count >= n => Status::Success,
                        _ => Status::Running,
                    }
                }
                s => s,
            },
            BoundaryKind::Parallel { success, failure } => {
                for k in 0..len {
                    if self.boundaries[b].done[k].is_some() {
                        continue;
                    }
                    let s = self.tick_bt(first + k, env);
                    let bd = &mut self.boundaries[b];
                    match s {
                        Status::Running => continue,
                        Status::Success => bd.successes += 1,
                        Status::Failure => bd.failures += 1,
                    }
                    bd.done[k] = Some(s);
                    let verdict = if bd.successes >= success {
                        Some(Status::Success)
                    } else if bd.failures >= failure {
                        Some(Status::Failure)
                    } else {
                        None
                    };
                    if let Some(v) = verdict {
                        self.halt_below(i, env);
                        return v;
                    }
                }
                let bd = &self.boundaries[b];
                let open = bd.done.iter().filter(|d| d.is_none()).count() as u32;
                if bd.successes + open < success {
                    // The success threshold can no longer be reached.
                    self.halt_below(i, env);
                    Status::Failure
                } else {
                    Status::Running
                }
            }
        }
    }

    fn tick_inline(&mut self, i: usize, kind: Inline, env: &mut C) -> Status {
        let (lo, hi) = (self.kid_start[i] as usize, self.kid_start[i + 1] as usize);
        match kind {
            Inline::Sequence => self.tick_kids(lo..hi, Status::Success, env),
            Inline::Fallback => self.tick_kids(lo..hi, Status::Failure, env),
            Inline::IfThenElse => match self.visit(self.kid_list[lo], env) {
                Status::Success => self.visit(self.kid_list[lo + 1], env),
                Status::Failure if hi - lo > 2 => self.visit(self.kid_list[lo + 2], env),
                s => s,
            },
            Inline::Map(m) => {
                let s = self.visit(self.kid_list[lo], env);
                m.apply(s)
            }
        }
    }

    /// Ticks the kids in `range` in order while each returns `go_on` (a
    /// sequence: Success, a fallback: Failure); the first other status is
    /// the answer, else `go_on`.
    fn tick_kids(&mut self, range: std::ops::Range<usize>, go_on: Status, env: &mut C) -> Status {
        for j in range {
            let s = self.visit(self.kid_list[j], env);
            if s != go_on {
                return s;
            }
        }
        go_on
    }

    fn start_boundary(&mut self, b: usize) {
        let now = self.sched.now;
        let bd = &mut self.boundaries[b];
        bd.started = now;
        bd.count = 0;
        bd.successes = 0;
        bd.failures = 0;
        bd.done.fill(None);
        let (first, len) = (bd.first as usize, bd.len as usize);
        for k in first..first + len {
            if self.bt_used[k] {
                if let Some(bt) = self.bts[k].as_mut() {
                    bt.reset_bt();
                }
                self.bt_used[k] = false;
            }
        }
    }

    /// Ticks nested tree `k` (taken out of its slot while it runs).
    fn tick_bt(&mut self, k: usize, env: &mut C) -> Status {
        let root = self.bt_root[k] as usize;
        let Some(mut bt) = self.bts[k].take() else {
            self.internal(root, "nested tree missing (re-entrant tick?)");
            return Status::Failure;
        };
        if bt.is_finished() {
            bt.reset_bt();
        }
        self.bt_used[k] = true;
        let ev = self.event();
        let r = bt.tick(&ev, &mut |a, _| {
            (to_bonsai(self.visit(*a.action, env)), a.dt)
        });
        self.bts[k] = Some(bt);
        let s = match r {
            Some((s, _)) => from_bonsai(s),
            None => {
                self.internal(root, "nested tree ticked after it finished");
                Status::Failure
            }
        };
        if s != Status::Running {
            // Its root finished: nothing below it may keep running.
            self.halt_range(root as u32, self.nodes[root].end, env);
        }
        s
    }

    /// Before action `i` starts: under each `reactive_fallback` ancestor,
    /// the branches after the one holding `i` are of lower priority and are
    /// left if `i` runs, so their running nodes are halted first (they
    /// restart if `i`'s branch fails at once).
    fn halt_preempted(&mut self, i: usize, env: &mut C) {
        if self.sched.running_list.is_empty() {
            return;
        }
        let mut c = i;
        let mut p = self.parent_ix[i];
        while p != u32::MAX {
            let pi = p as usize;
            if self.nodes[pi].kind == "reactive_fallback" {
                self.halt_range(self.nodes[c].end, self.nodes[pi].end, env);
            }
            c = pi;
            p = self.parent_ix[pi];
        }
    }

    /// Node `i` started running: under its nearest reactive ancestor, the
    /// branches after the one holding `i` are no longer run.
    fn halt_later_siblings(&mut self, i: usize, env: &mut C) {
        let mut c = i;
        let mut p = self.parent_ix[i];
        while p != u32::MAX {
            let pi = p as usize;
            if matches!(
                self.nodes[pi].kind,
                "reactive_fallback" | "reactive_sequence"
            ) {
                self.halt_range(self.nodes[c].end, self.nodes[pi].end, env);
                return;
            }
            c = pi;
            p = self.parent_ix[pi];
        }
    }

    /// Halts the running descendants of node `i`.
    fn halt_below(&mut self, i: usize, env: &mut C) {
        self.halt_range(i as u32 + 1, self.nodes[i].end, env);
    }

    /// Halts running nodes with ids in `lo..hi`, in the order they started.
    fn halt_range(&mut self, lo: u32, hi: u32, env: &mut C) {
        let mut k = 0;
        while k < self.sched.running_list.len() {
            let id = self.sched.running_list[k];
            if id >= lo && id < hi {
                self.halt_one(id, env);
            } else {
                k += 1;
            }
        }
    }

    /// End of tick: halts running nodes that were not ticked.
    fn sweep(&mut self, env: &mut C) {
        let epoch = self.sched.epoch;
        let mut k = 0;
        while k < self.sched.running_list.len() {
            let id = self.sched.running_list[k];
            if self.sched.stamp[id as usize] != epoch {
                self.halt_one(id, env);
            } else {
                k += 1;
            }
        }
    }

    fn halt_everything(&mut self, env: &mut C) {
        while let Some(&id) = self.sched.running_list.first() {
            self.halt_one(id, env);
        }
    }

    fn halt_one(&mut self, id: u32, env: &mut C) {
        halt_node(
            &mut self.leaves,
            &mut self.sched,
            &self.nodes,
            &self.roles,
            id,
            env,
            &mut self.bb,
        );
    }

    fn internal(&mut self, i: usize, message: &str) {
        if self.sched.error.is_none() {
            self.sched.error = Some(TickError::Internal {
                path: self
                    .nodes
                    .get(i)
                    .map(|n| n.path.clone())
                    .unwrap_or_default(),
                message: message.to_string(),
            });
        }
    }

    /// Trace: the node's status, and its native ancestors' derived ones.
    fn record(&mut self, id: u32, s: Status) {
        self.sched.mark(id, s);
        let mut s = s;
        let mut p = self.parent_ix[id as usize];
        while p != u32::MAX {
            match self.roles[p as usize] {
                Role::Derived(m) => {
                    s = m.apply(s);
                    self.sched.mark(p, s);
                    p = self.parent_ix[p as usize];
                }
                _ => break,
            }
        }
    }

    fn write_tick(&mut self, robot: Option<&serde_json::Value>) -> Result<(), TickError> {
        let Some(tr) = self.trace.as_mut().filter(|t| !t.ended) else {
            return Ok(());
        };
        let sched = &mut self.sched;
        sched.visited.sort_unstable();
        tr.nodes.clear();
        tr.nodes.extend(
            sched
                .visited
                .iter()
                .map(|&id| (id, sched.tstatus[id as usize])),
        );
        self.bb.written.sort_unstable();
        let view = TickView {
            tick: sched.epoch - 1,
            t: sched.now,
            nodes: &tr.nodes,
            halted: &sched.halted,
            reasons: &sched.reasons,
            restarted: &sched.restarted,
            bb: BbWrites {
                bb: &self.bb,
                slots: &self.bb.written,
            },
            robot,
        };
        let r = tr.sink.tick(&view);
        r.map_err(|e| self.trace_failed(e))
    }

    fn write_end(&mut self, status: EndStatus, message: Option<String>) -> Result<(), TickError> {
        let Some(tr) = self.trace.as_mut().filter(|t| !t.ended) else {
            return Ok(());
        };
        tr.ended = true;
        let end = EndRecord {
            tick: self.sched.epoch.saturating_sub(1),
            t: self.sched.now,
            status,
            halted: self.sched.halted.clone(),
            message,
        };
        let r = tr.sink.end(&end);
        r.map_err(|e| self.trace_failed(e))
    }

    /// A sink that failed once is dropped: the run may go on untraced.
    fn trace_failed(&mut self, e: std::io::Error) -> TickError {
        self.trace = None;
        self.sched.tracing = false;
        trace_err(e)
    }

    fn end_tick(&mut self) {
        self.sched.visited.clear();
        self.sched.halted.clear();
        self.sched.reasons.clear();
        self.sched.restarted.clear();
        self.bb.clear_written();
    }
}

#[inline(always)]
fn to_bonsai(s: Status) -> bonsai_bt::Status {
    match s {
        Status::Success => bonsai_bt::Status::Success,
        Status::Failure => bonsai_bt::Status::Failure,
        Status::Running => bonsai_bt::Status::Running,
    }
}

#[inline(always)]
fn from_bonsai(s: bonsai_bt::Status) -> Status {
    match s {
        bonsai_bt::Status::Success => Status::Success,
        bonsai_bt::Status::Failure => Status::Failure,
        bonsai_bt::Status::Running => Status::Running,
    }
}

fn trace_err(e: std::io::Error) -> TickError {
    TickError::Trace {
        message: e.to_string(),
    }
}
