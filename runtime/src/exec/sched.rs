//! Per-tick bookkeeping: which nodes run, which were ticked this tick, who
//! holds each exclusive channel; halting; the claim arbiter leaves see.

use crate::leaf::{Blackboard, Channel, ClaimArbiter, Ctx, Leaf, Status, TickError};

use super::NodeMeta;

/// How a node's status is found and how it is halted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Role {
    /// A registered leaf or a built-in one (`wait`): ticked through [`Leaf`].
    Leaf,
    /// A runtime-implemented node ticking nested bonsai trees (index into
    /// the boundary table); reports its own status.
    Boundary(u32),
    /// A node bonsai runs natively; its trace status derives from the last
    /// child it visited.
    Derived(Map),
    /// A stateless node the handler evaluates itself by ticking its
    /// children (decorators over an action, condition-only guards): no
    /// nested tree, nothing to reset, no allocation.
    Inline(Inline),
}

/// What an inline node computes from its children.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Inline {
    /// First non-Success child decides (sequence kinds).
    Sequence,
    /// First non-Failure child decides (fallback kinds).
    Fallback,
    /// Condition, then-branch, optional else-branch.
    IfThenElse,
    /// One child, status mapped (decorators, subtree).
    Map(Map),
}

/// How a native node's status follows from its last visited child's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Map {
    Same,
    Invert,
    ForceSuccess,
    ForceFailure,
}

impl Map {
    pub(crate) fn apply(self, s: Status) -> Status {
        match (self, s) {
            (_, Status::Running) => Status::Running,
            (Map::Same, s) => s,
            (Map::Invert, Status::Success) => Status::Failure,
            (Map::Invert, _) => Status::Success,
            (Map::ForceSuccess, _) => Status::Success,
            (Map::ForceFailure, _) => Status::Failure,
        }
    }
}

/// One exclusive channel's state.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ChannelState {
    pub(crate) channel: Channel,
    /// The leaf that commands it while it keeps running.
    pub(crate) holder: Option<u32>,
    /// The last leaf that claimed it, and in which tick (epoch).
    pub(crate) last: Option<(u32, u64)>,
}

/// Mutable state of the tick in progress, kept apart from the leaves so a
/// leaf being ticked and the arbiter it calls can borrow disjoint parts.
pub(crate) struct Sched {
    /// Tick counter, from 1 (0 in `stamp` means "never ticked").
    pub(crate) epoch: u64,
    pub(crate) now: f64,
    pub(crate) dt: f64,
    /// Time of the last tick, once there was one.
    pub(crate) last_now: Option<f64>,
    /// `running[id]`: the node returned Running the last time it was ticked
    /// and has not been halted since.
    pub(crate) running: Vec<bool>,
    /// `stamp[id]`: the epoch in which the node was last ticked.
    pub(crate) stamp: Vec<u64>,
    /// The running nodes, in the order they started.
    pub(crate) running_list: Vec<u32>,
    pub(crate) channels: Vec<ChannelState>,
    /// Leaves halted during this tick (or by `halt_all`), in order.
    pub(crate) halted: Vec<u32>,
    /// `hstamp[id]`: the epoch in which the leaf was last halted.
    pub(crate) hstamp: Vec<u64>,
    /// Leaves halted this tick and then ticked again in it (the halt came
    /// before their visit), in order.
    pub(crate) restarted: Vec<u32>,
    /// The first error of this tick; once set, no more leaves are ticked.
    pub(crate) error: Option<TickError>,
    /// Whether trace statuses are collected.
    pub(crate) tracing: bool,
    /// Trace: each node's status this tick, valid where `tstamp == epoch`.
    pub(crate) tstatus: Vec<Status>,
    pub(crate) tstamp: Vec<u64>,
    /// Trace: nodes with a status this tick.
    pub(crate) visited: Vec<u32>,
}

impl Sched {
    pub(crate) fn new(n: usize) -> Sched {
        Sched {
            epoch: 0,
            now: 0.0,
            dt: 0.0,
            last_now: None,
            running: vec![false; n],
            stamp: vec![0; n],
            running_list: Vec::with_capacity(n),
            channels: Vec::with_capacity(4),
            halted: Vec::with_capacity(n),
            hstamp: vec![0; n],
            restarted: Vec::with_capacity(n),
            error: None,
            tracing: false,
            tstatus: vec![Status::Failure; n],
            tstamp: vec![0; n],
            visited: Vec::with_capacity(n),
        }
    }

    /// Sets the time of the tick or halt in progress; time never goes back.
    pub(crate) fn set_time(&mut self, now: f64) {
        let last = self.last_now;
        let now = match last {
            _ if !now.is_finite() => last.unwrap_or(0.0),
            Some(l) if now < l => l,
            _ => now,
        };
        self.dt = last.map_or(0.0, |l| now - l);
        self.now = now;
    }

    pub(crate) fn remove_running(&mut self, id: u32) {
        if let Some(k) = self.running_list.iter().position(|&r| r == id) {
            self.running_list.remove(k);
        }
        self.running[id as usize] = false;
    }

    pub(crate) fn release_channels(&mut self, id: u32) {
        for c in &mut self.channels {
            if c.holder == Some(id) {
                c.holder = None;
            }
        }
    }

    /// Trace: sets a node's status for this tick.
    #[inline]
    pub(crate) fn mark(&mut self, id: u32, s: Status) {
        let i = id as usize;
        self.tstatus[i] = s;
        if self.tstamp[i] != self.epoch {
            self.tstamp[i] = self.epoch;
            self.visited.push(id);
        }
    }

    fn set_error(&mut self, e: TickError) {
        if self.error.is_none() {
            self.error = Some(e);
        }
    }
}

/// Halts one running node: a leaf is told (`on_halted`), a boundary just
/// stops (its nested trees are reset when it next starts).
#[allow(clippy::too_many_arguments)]
pub(crate) fn halt_node<C>(
    leaves: &mut [Option<Box<dyn Leaf<C>>>],
    sched: &mut Sched,
    nodes: &[NodeMeta],
    roles: &[Role],
    id: u32,
    env: &mut C,
    bb: &mut Blackboard,
) {
    sched.remove_running(id);
    if roles[id as usize] != Role::Leaf {
        return;
    }
    sched.release_channels(id);
    sched.halted.push(id);
    sched.hstamp[id as usize] = sched.epoch;
    if let Some(mut leaf) = leaves[id as usize].take() {
        let path = nodes[id as usize].path.as_str();
        let mut arb = HaltArbiter {
            error: &mut sched.error,
            path,
        };
        let mut ctx = Ctx {
            env,
            bb,
            now: sched.now,
            dt: sched.dt,
            path,
            claims: &mut arb,
        };
        leaf.on_halted(&mut ctx);
        leaves[id as usize] = Some(leaf);
    }
}

/// The arbiter a leaf sees while it is ticked.
pub(crate) struct Arbiter<'x, C> {
    pub(crate) leaves: &'x mut [Option<Box<dyn Leaf<C>>>],
    pub(crate) sched: &'x mut Sched,
    pub(crate) nodes: &'x [NodeMeta],
    pub(crate) roles: &'x [Role],
    pub(crate) me: u32,
    /// The leaf is being started (`on_start`), not continued.
    pub(crate) starting: bool,
}

/// Whether nodes `a` and `b` are in different children of a `parallel`
/// (their lowest common ancestor is one): concurrent branches, whatever
/// order the parallel ticks them in.
pub(crate) fn concurrent(nodes: &[NodeMeta], a: u32, b: u32) -> bool {
    let mut p = nodes[a as usize].parent;
    while let Some(i) = p {
        let n = &nodes[i as usize];
        if n.id <= b && b < n.end {
            return n.kind == "parallel";
        }
        p = n.parent;
    }
    false
}

impl<C> Arbiter<'_, C> {
    fn violation(&mut self, channel: Channel, first: u32) -> TickError {
        let e = TickError::ExclusiveViolation {
            channel: channel.0,
            first: self.nodes[first as usize].path.clone(),
            second: self.nodes[self.me as usize].path.clone(),
        };
        self.sched.set_error(e.clone());
        e
    }
}

impl<C> ClaimArbiter<C> for Arbiter<'_, C> {
    fn claim(
        &mut self,
        channel: Channel,
        env: &mut C,
        bb: &mut Blackboard,
        _now: f64,
    ) -> Result<(), TickError> {
        let epoch = self.sched.epoch;
        let me = self.me;
        let k = match self
            .sched
            .channels
            .iter()
            .position(|c| c.channel == channel)
        {
            Some(k) => k,
            None => {
                self.sched.channels.push(ChannelState {
                    channel,
                    holder: None,
                    last: None,
                });
                self.sched.channels.len() - 1
            }
        };
        let ch = self.sched.channels[k];
        if let Some(h) = ch
            .holder
            .filter(|&h| h != me && self.sched.running[h as usize])
        {
            if self.sched.stamp[h as usize] == epoch || concurrent(self.nodes, h, me) {
                // Ticked this tick and still running, or a concurrent
                // parallel branch that will be: two live commanders.
                return Err(self.violation(channel, h));
            }
            // Preemption: the old holder's branch is being left; it stops
            // before the new one commands.
            halt_node(self.leaves, self.sched, self.nodes, self.roles, h, env, bb);
        } else if let Some((l, _)) = ch.last.filter(|&(l, at)| l != me && at == epoch) {
            // `l` commanded earlier in this tick and no longer runs. A halt
            // is a stop, not a command; a finish hands over only to a leaf
            // that starts after it, in sequence order.
            let finished = self.sched.hstamp[l as usize] != epoch;
            if finished && (!self.starting || concurrent(self.nodes, l, me)) {
                return Err(self.violation(channel, l));
            }
        }
        let c = &mut self.sched.channels[k];
        c.holder = Some(me);
        c.last = Some((me, epoch));
        Ok(())
    }

    fn fail(&mut self, message: String) {
        let path = self.nodes[self.me as usize].path.clone();
        self.sched.set_error(TickError::Leaf { path, message });
    }
}

/// The arbiter a leaf sees in `on_halted`: a halted leaf is releasing its
/// channels, so its claims succeed without taking anything.
pub(crate) struct HaltArbiter<'x> {
    pub(crate) error: &'x mut Option<TickError>,
    pub(crate) path: &'x str,
}

impl<C> ClaimArbiter<C> for HaltArbiter<'_> {
    fn claim(
        &mut self,
        _channel: Channel,
        _env: &mut C,
        _bb: &mut Blackboard,
        _now: f64,
    ) -> Result<(), TickError> {
        Ok(())
    }

    fn fail(&mut self, message: String) {
        if self.error.is_none() {
            *self.error = Some(TickError::Leaf {
                path: self.path.to_string(),
                message,
            });
        }
    }
}
