//! Shared helpers for the executor tests: IR builders (no loader needed),
//! instrumented mock leaves in the style of BehaviorTree.CPP's tests, and a
//! registry of them.
#![allow(dead_code)]

use std::collections::BTreeMap;

use canopy_runtime::ir::{ControlKind, NodeDef, OnFinish, PortBinding, Value};
use canopy_runtime::{
    bb_type, BuildError, Channel, Ctx, InPort, Leaf, LeafCategory, LeafConfig, OutPort, ParamSpec,
    ParamType, PortDir, PortSpec, Registry, Status, TickError, TickOutcome,
};

pub use canopy_runtime::testing::{
    control, factory, leaf, named, register_flag_condition, spec, str_param, tree_set,
};

pub const BASE: Channel = Channel("base");

/// Per-leaf call counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    pub start: u32,
    pub running: u32,
    pub halted: u32,
}

/// The environment the mock leaves act on: an event log, call counters,
/// condition flags, and values the readers saw.
#[derive(Debug, Default)]
pub struct Env {
    pub log: Vec<String>,
    pub counts: BTreeMap<String, Counts>,
    pub flags: BTreeMap<String, bool>,
    pub seen: Vec<(String, Option<i64>)>,
}

impl Env {
    pub fn event(&mut self, who: &str, what: &str) {
        self.log.push(format!("{who}:{what}"));
        let c = self.counts.entry(who.to_string()).or_default();
        match what {
            "start" => c.start += 1,
            "running" => c.running += 1,
            "halted" => c.halted += 1,
            _ => {}
        }
    }

    pub fn counts(&self, who: &str) -> Counts {
        self.counts.get(who).copied().unwrap_or_default()
    }

    pub fn set_flag(&mut self, name: &str, v: bool) {
        self.flags.insert(name.to_string(), v);
    }

    /// Takes the log so far.
    pub fn take_log(&mut self) -> Vec<String> {
        std::mem::take(&mut self.log)
    }
}

pub fn seq(c: Vec<NodeDef>) -> NodeDef {
    control(ControlKind::Sequence, c)
}
pub fn rseq(c: Vec<NodeDef>) -> NodeDef {
    control(ControlKind::ReactiveSequence, c)
}
pub fn fallback(c: Vec<NodeDef>) -> NodeDef {
    control(ControlKind::Fallback, c)
}
pub fn rfallback(c: Vec<NodeDef>) -> NodeDef {
    control(ControlKind::ReactiveFallback, c)
}
pub fn parallel(success: usize, failure: usize, c: Vec<NodeDef>) -> NodeDef {
    control(
        ControlKind::Parallel {
            success_threshold: success,
            failure_threshold: failure,
        },
        c,
    )
}
pub fn inverter(c: NodeDef) -> NodeDef {
    control(ControlKind::Inverter, vec![c])
}
pub fn force_success(c: NodeDef) -> NodeDef {
    control(ControlKind::ForceSuccess, vec![c])
}
pub fn force_failure(c: NodeDef) -> NodeDef {
    control(ControlKind::ForceFailure, vec![c])
}
pub fn timeout(seconds: f64, c: NodeDef) -> NodeDef {
    control(ControlKind::Timeout { seconds }, vec![c])
}
pub fn retry(attempts: u32, c: NodeDef) -> NodeDef {
    control(ControlKind::Retry { attempts }, vec![c])
}
pub fn repeat(count: Option<u32>, c: NodeDef) -> NodeDef {
    control(ControlKind::Repeat { count }, vec![c])
}
pub fn wait(seconds: f64) -> NodeDef {
    control(ControlKind::Wait { seconds }, vec![])
}
pub fn if_then_else(c: Vec<NodeDef>) -> NodeDef {
    control(ControlKind::IfThenElse, c)
}
/// A `subtree` node as the loader leaves it: one child, the expanded tree.
pub fn subtree(tree: &str, remap: &[(&str, &str)], child: NodeDef) -> NodeDef {
    control(
        ControlKind::Subtree {
            tree: tree.to_string(),
            remap: remap
                .iter()
                .map(|(k, v)| (k.to_string(), PortBinding::Key(v.to_string())))
                .collect(),
        },
        vec![child],
    )
}

/// A reactive fallback that switches to `urgent` while `flag` holds: its
/// first branch is `branch` (a [`seq`] or an [`rseq`]) of the condition and
/// `urgent`, its second `otherwise`.
pub fn guarded_switch(
    flag: &str,
    branch: fn(Vec<NodeDef>) -> NodeDef,
    urgent: NodeDef,
    otherwise: NodeDef,
) -> NodeDef {
    rfallback(vec![branch(vec![cond(flag), urgent]), otherwise])
}

fn s(v: &str) -> Value {
    Value::Str(v.to_string())
}

fn scripted(name: &str, script: &str, claim: bool) -> NodeDef {
    let params = [
        ("name", s(name)),
        ("script", s(script)),
        ("claim", Value::Bool(claim)),
    ];
    named(leaf("mock", &params, &[]), name)
}

/// A scripted action named `name`: each tick (start or running) returns the
/// next status of `script` (`"R,R,S"`; the last one repeats).
pub fn mock(name: &str, script: &str) -> NodeDef {
    scripted(name, script, false)
}

/// Like [`mock`], but claims the base (and logs `name:cmd`) every tick.
pub fn mover(name: &str, script: &str) -> NodeDef {
    scripted(name, script, true)
}

/// A condition: Success while `env.flags[flag]` is true.
pub fn cond(flag: &str) -> NodeDef {
    named(leaf("cond", &[("flag", s(flag))], &[]), flag)
}

/// Writes `value` to its `out` port, bound to `{key}`.
pub fn writer(name: &str, key: &str, value: i64) -> NodeDef {
    named(
        leaf(
            "writer",
            &[("value", Value::Int(value))],
            &[("out", PortBinding::Key(key.to_string()))],
        ),
        name,
    )
}

/// Reads its `in` port (a key or a literal) into `env.seen`.
pub fn reader(name: &str, binding: PortBinding) -> NodeDef {
    named(leaf("reader", &[], &[("in", binding)]), name)
}

fn parse_script(cfg: &LeafConfig) -> Result<Vec<Status>, BuildError> {
    let text = cfg.str("script")?;
    let mut out = Vec::new();
    for part in text.split(',') {
        out.push(match part.trim() {
            "S" => Status::Success,
            "F" => Status::Failure,
            "R" => Status::Running,
            other => {
                return Err(BuildError::Param {
                    path: cfg.path.clone(),
                    param: "script".into(),
                    message: format!("`{other}` is not S, F or R"),
                })
            }
        });
    }
    Ok(out)
}

struct Mock {
    name: String,
    script: Vec<Status>,
    pos: usize,
    claim: bool,
}

impl Mock {
    fn step(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
        if self.claim {
            match ctx.claim(BASE) {
                Ok(_) => ctx.env.event(&self.name, "cmd"),
                Err(_) => return Status::Failure,
            }
        }
        let s = self.script[self.pos.min(self.script.len() - 1)];
        self.pos += 1;
        s
    }
}

impl Leaf<Env> for Mock {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
        ctx.env.event(&self.name, "start");
        self.step(ctx)
    }
    fn on_running(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
        ctx.env.event(&self.name, "running");
        self.step(ctx)
    }
    fn on_halted(&mut self, ctx: &mut Ctx<'_, Env>) {
        ctx.env.event(&self.name, "halted");
    }
}

struct Cond {
    flag: String,
}

impl Leaf<Env> for Cond {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
        ctx.env.event(&self.flag, "start");
        if ctx.env.flags.get(&self.flag).copied().unwrap_or(false) {
            Status::Success
        } else {
            Status::Failure
        }
    }
}

struct Writer {
    out: OutPort<i64>,
    value: i64,
}

impl Leaf<Env> for Writer {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
        ctx.set(&self.out, self.value);
        Status::Success
    }
}

struct Reader {
    name: String,
    input: InPort<i64>,
}

impl Leaf<Env> for Reader {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
        let v = ctx.get(&self.input).copied();
        ctx.env.seen.push((self.name.clone(), v));
        Status::Success
    }
}

pub fn i64_type() -> canopy_runtime::BbType {
    bb_type!(i64, |v| match v {
        Value::Int(i) => Some(Box::new(*i)),
        _ => None,
    })
}

pub fn f64_type() -> canopy_runtime::BbType {
    bb_type!(f64)
}

pub fn registry() -> Registry<Env> {
    let mut r = Registry::new();
    r.register(
        spec(
            "mock",
            LeafCategory::Action,
            vec![
                str_param("name"),
                str_param("script"),
                ParamSpec {
                    name: "claim",
                    ty: ParamType::Bool,
                    default: Some(Value::Bool(false)),
                    doc: "claims the base each tick",
                },
            ],
            vec![],
        ),
        factory(|cfg| {
            Ok(Box::new(Mock {
                name: cfg.str("name")?.to_string(),
                script: parse_script(cfg)?,
                pos: 0,
                claim: cfg.bool("claim")?,
            }))
        }),
    );
    register_flag_condition(&mut r, "cond", |flag| Cond { flag });
    r.register(
        spec(
            "writer",
            LeafCategory::Action,
            vec![ParamSpec {
                name: "value",
                ty: ParamType::Int {
                    min: None,
                    max: None,
                },
                default: None,
                doc: "value written",
            }],
            vec![PortSpec {
                name: "out",
                dir: PortDir::Out,
                ty: i64_type(),
                required: true,
                default_key: None,
                doc: "where",
                choices: &[],
            }],
        ),
        factory(|cfg| {
            Ok(Box::new(Writer {
                out: cfg.output("out")?,
                value: cfg.i64("value")?,
            }))
        }),
    );
    r.register(
        spec(
            "reader",
            LeafCategory::Condition,
            vec![],
            vec![PortSpec {
                name: "in",
                dir: PortDir::In,
                ty: i64_type(),
                required: true,
                default_key: None,
                doc: "what",
                choices: &[],
            }],
        ),
        factory(|cfg| {
            Ok(Box::new(Reader {
                name: cfg.path.rsplit(" > ").next().unwrap_or("").to_string(),
                input: cfg.input("in")?,
            }))
        }),
    );
    r.register(
        spec(
            "speed_writer",
            LeafCategory::Action,
            vec![],
            vec![PortSpec {
                name: "out",
                dir: PortDir::Out,
                ty: f64_type(),
                required: true,
                default_key: None,
                doc: "where",
                choices: &[],
            }],
        ),
        factory(|cfg| {
            let out: OutPort<f64> = cfg.output("out")?;
            struct W(OutPort<f64>);
            impl Leaf<Env> for W {
                fn on_start(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
                    ctx.set(&self.0, 1.5);
                    Status::Success
                }
            }
            Ok(Box::new(W(out)))
        }),
    );
    r
}

/// A built tree, its environment, and a 20 Hz clock.
pub struct Rig {
    pub tree: canopy_runtime::Tree<Env>,
    pub env: Env,
    pub ticks: u64,
}

impl Rig {
    pub fn new(root: NodeDef, on_finish: OnFinish) -> Rig {
        let set = tree_set(root, on_finish);
        let tree = canopy_runtime::Tree::build(&set, &registry())
            .unwrap_or_else(|e| panic!("build failed: {e}"));
        Rig {
            tree,
            env: Env::default(),
            ticks: 0,
        }
    }

    /// A rig whose tree ends when its root finishes.
    pub fn ended(root: NodeDef) -> Rig {
        Rig::new(root, OnFinish::End)
    }

    /// A rig whose tree restarts its root when it finishes.
    pub fn restarting(root: NodeDef) -> Rig {
        Rig::new(root, OnFinish::Restart)
    }

    /// Ticks `n` times (each must not error), whatever they return.
    pub fn tick_n(&mut self, n: usize) {
        for _ in 0..n {
            self.tick();
        }
    }

    /// The next `n` ticks each leave the tree running.
    pub fn assert_running(&mut self, n: usize) {
        for k in 0..n {
            let at = self.ticks;
            assert_eq!(self.tick(), TickOutcome::Running, "tick {at} ({k} of {n})");
        }
    }

    /// Drops the log so far, ticks once, and returns that tick's log.
    pub fn next_tick_log(&mut self) -> Vec<String> {
        self.env.take_log();
        self.tick();
        self.env.take_log()
    }

    /// The log since it was last taken is `want`.
    pub fn assert_log(&mut self, want: &[&str]) {
        assert_eq!(self.env.take_log(), want);
    }

    /// `who`'s call counts are `want`; `why` says what that shows.
    pub fn assert_counts(&self, who: &str, want: Counts, why: &str) {
        assert_eq!(self.env.counts(who), want, "{who}: {why}");
    }

    /// The next tick fails: the leaf at `second` claimed the base that the
    /// one at `first` held (paths). The error, for more checks.
    pub fn assert_base_violation(&mut self, first: &str, second: &str) -> TickError {
        let err = self.try_tick().expect_err("a violation");
        assert_eq!(
            err,
            TickError::ExclusiveViolation {
                channel: "base",
                first: first.into(),
                second: second.into(),
            }
        );
        err
    }

    /// The time of the next tick: tick `k` runs at `k / 20` s.
    pub fn now(&self) -> f64 {
        self.ticks as f64 / 20.0
    }

    pub fn tick(&mut self) -> canopy_runtime::TickOutcome {
        let now = self.now();
        let out = self
            .tree
            .tick(&mut self.env, now)
            .unwrap_or_else(|e| panic!("tick {} failed: {e}", self.ticks));
        self.ticks += 1;
        out
    }

    pub fn try_tick(&mut self) -> Result<canopy_runtime::TickOutcome, canopy_runtime::TickError> {
        let now = self.now();
        let out = self.tree.tick(&mut self.env, now);
        self.ticks += 1;
        out
    }

    /// Id of the node whose path ends with `suffix` (exactly one must).
    pub fn id(&self, suffix: &str) -> u32 {
        let hits: Vec<_> = self
            .tree
            .nodes()
            .iter()
            .filter(|n| n.path.ends_with(suffix))
            .collect();
        assert_eq!(hits.len(), 1, "`{suffix}` matches {} nodes", hits.len());
        hits[0].id
    }
}
