//! The leaf interface: what a registered node type implements, and the
//! context it sees during a tick.
//!
//! A leaf has the shape of BehaviorTree.CPP's `StatefulActionNode`:
//! [`Leaf::on_start`] when it is ticked while idle, [`Leaf::on_running`] on
//! every later tick while it keeps returning `Running`, and
//! [`Leaf::on_halted`] when the runtime stops it early. The runtime halts a
//! leaf that was Running last tick and is not ticked this tick, before that
//! tick ends; that covers a reactive parent switching branch, a timeout
//! firing, a parallel finishing and the root being restarted.
//!
//! # Exclusive channels
//! An actuator that only one leaf may command at a time (the base) is an
//! exclusive [`Channel`]. Commanding it takes a [`Claim`], which only
//! [`Ctx::claim`] gives and which cannot outlive the tick (the embedding
//! program's actuator API asks for it). The arbiter's rules:
//! - two leaves command a channel in one tick only when the first finished
//!   before the second *started* in sequence order (a sequence handing the
//!   base from one leaf to the next). Anything else is an error naming both
//!   node paths ([`TickError::ExclusiveViolation`]): a second claim while
//!   the holder still runs and was ticked this tick, a claim by a leaf that
//!   was already running when another leaf commanded this tick, and any
//!   claim between concurrent branches of a `parallel` (whatever order the
//!   parallel ticks them in);
//! - if the channel's holder from an earlier tick is still Running, has not
//!   been ticked yet this tick and is not a concurrent `parallel` branch of
//!   the claimant, its branch is being left: the runtime halts it *before*
//!   the claim returns, so the old holder's stop reaches the actuator before
//!   the new holder's first command;
//! - a holder releases the channel when it finishes or is halted.
//!
//! A leaf claims in every tick it commands; claims in `on_halted` always
//! succeed (a halted leaf is stopping, not taking over).

use crate::ir::Value;
use crate::registry::BbType;
use std::any::Any;
use std::marker::PhantomData;

/// The result of ticking a node.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Status {
    Success,
    Failure,
    Running,
}

/// A registered node type's behaviour, over environment `C`.
pub trait Leaf<C>: Send {
    /// Ticked while idle (first tick, or after it finished or was halted).
    fn on_start(&mut self, ctx: &mut Ctx<'_, C>) -> Status;

    /// Ticked again after it returned `Running`. Conditions never return
    /// `Running`, so the default (start again) serves them.
    fn on_running(&mut self, ctx: &mut Ctx<'_, C>) -> Status {
        self.on_start(ctx)
    }

    /// Stopped early while Running: undo what it commanded (zero velocity,
    /// cancel a request). Must not fail.
    fn on_halted(&mut self, _ctx: &mut Ctx<'_, C>) {}
}

/// An exclusive actuator, named for diagnostics (e.g. `"base"`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Channel(pub &'static str);

/// Proof that the leaf being ticked (or halted) may command `channel` in
/// this tick. Only [`Ctx::claim`] makes one, and its lifetime is the
/// tick's, so a leaf cannot keep it for a later tick: an actuator API that
/// takes `&Claim` can only be driven by the channel's current holder.
#[derive(Debug)]
pub struct Claim<'t> {
    channel: Channel,
    _tick: PhantomData<&'t mut ()>,
}

impl Claim<'_> {
    /// The channel this claim is for.
    pub fn channel(&self) -> Channel {
        self.channel
    }
}

/// Errors raised while ticking.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TickError {
    #[error("two leaves command `{channel}` in one tick: `{first}` and `{second}`")]
    ExclusiveViolation {
        channel: &'static str,
        first: String,
        second: String,
    },
    #[error("leaf `{path}` failed: {message}")]
    Leaf { path: String, message: String },
    /// The trace sink could not write (disk full, closed pipe).
    #[error("cannot write the tick trace: {message}")]
    Trace { message: String },
    /// A broken executor invariant; a bug in canopy, reported instead of a panic.
    #[error("internal error at `{path}`: {message}")]
    Internal { path: String, message: String },
}

/// Errors raised while building a leaf from its configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BuildError {
    #[error("{path}: parameter `{param}`: {message}")]
    Param {
        path: String,
        param: String,
        message: String,
    },
    #[error("{path}: port `{port}`: {message}")]
    Port {
        path: String,
        port: String,
        message: String,
    },
    #[error("{path}: {message}")]
    Other { path: String, message: String },
    #[error("{path}: unknown leaf type `{type_name}` (not in the registry)")]
    UnknownLeaf { path: String, type_name: String },
    #[error("blackboard entry `{key}` has two types: {first_type} at `{first_path}` and {second_type} at `{second_path}`")]
    BlackboardConflict {
        key: String,
        first_path: String,
        first_type: String,
        second_path: String,
        second_type: String,
    },
}

/// Where an input port reads from.
#[derive(Clone, Debug)]
pub(crate) enum InSrc<T> {
    Slot(u32),
    Literal(T),
    Unbound,
}

/// A typed input port handle, resolved at build time (no string lookups
/// during a tick).
#[derive(Clone, Debug)]
pub struct InPort<T> {
    pub(crate) src: InSrc<T>,
}

/// A typed output port handle.
#[derive(Clone, Debug)]
pub struct OutPort<T> {
    pub(crate) slot: Option<u32>,
    pub(crate) _t: PhantomData<fn(T)>,
}

impl<T> OutPort<T> {
    /// Whether the port is bound to a blackboard entry.
    pub fn is_bound(&self) -> bool {
        self.slot.is_some()
    }
}

/// Blackboard values carry their type's serialiser for the trace.
pub trait BbValue: Any + Send + Clone + serde::Serialize {}
impl<T: Any + Send + Clone + serde::Serialize> BbValue for T {}

/// The blackboard a tree's ports read and write. Keys are resolved to slots
/// when the tree is built.
pub struct Blackboard {
    pub(crate) keys: Vec<String>,
    pub(crate) types: Vec<BbType>,
    pub(crate) slots: Vec<Option<Box<dyn Any + Send>>>,
    /// Slots written since the last tick ended, in first-write order (for
    /// the trace); each slot at most once, so it never outgrows its capacity.
    pub(crate) written: Vec<u32>,
    /// `written_flag[slot]`: the slot is already in `written`.
    pub(crate) written_flag: Vec<bool>,
}

impl Blackboard {
    /// An empty blackboard with one slot per key (slot `i` holds `keys[i]`).
    pub(crate) fn with_slots(keys: Vec<String>, types: Vec<BbType>) -> Blackboard {
        let n = keys.len();
        Blackboard {
            keys,
            types,
            slots: (0..n).map(|_| None).collect(),
            written: Vec::with_capacity(n),
            written_flag: vec![false; n],
        }
    }

    /// Forgets which slots were written (called when a tick has been traced).
    pub(crate) fn clear_written(&mut self) {
        for &s in &self.written {
            self.written_flag[s as usize] = false;
        }
        self.written.clear();
    }

    /// The declared type of every slot, in slot order.
    pub fn types(&self) -> &[BbType] {
        &self.types
    }

    /// The value of a slot as the trace shows it (`None` when unset).
    pub fn json(&self, slot: u32) -> Option<serde_json::Value> {
        let v: &(dyn Any + Send) = self.slots.get(slot as usize)?.as_deref()?;
        Some((self.types[slot as usize].to_json)(v))
    }

    /// Reads an entry by key (for tests and for the mission glue; leaves use
    /// their port handles).
    pub fn get_by_key<T: Any>(&self, key: &str) -> Option<&T> {
        let i = self.keys.iter().position(|k| k == key)?;
        self.slots[i].as_ref()?.downcast_ref::<T>()
    }

    /// Writes an entry by key; returns false when the key does not exist or
    /// holds another type.
    pub fn set_by_key<T: BbValue>(&mut self, key: &str, value: T) -> bool {
        let Some(i) = self.keys.iter().position(|k| k == key) else {
            return false;
        };
        if (self.types[i].type_id)() != std::any::TypeId::of::<T>() {
            return false;
        }
        self.write(i as u32, value);
        true
    }

    pub(crate) fn read<T: Any>(&self, slot: u32) -> Option<&T> {
        self.slots.get(slot as usize)?.as_ref()?.downcast_ref::<T>()
    }

    pub(crate) fn write<T: BbValue>(&mut self, slot: u32, value: T) {
        let s = &mut self.slots[slot as usize];
        match s.as_mut().and_then(|b| b.downcast_mut::<T>()) {
            // In place: steady-state writes of an existing entry allocate nothing.
            Some(existing) => *existing = value,
            None => *s = Some(Box::new(value)),
        }
        let flag = &mut self.written_flag[slot as usize];
        if !*flag {
            *flag = true;
            self.written.push(slot);
        }
    }

    /// Every key, in slot order.
    pub fn keys(&self) -> &[String] {
        &self.keys
    }

    /// How many entries hold a value. An entry's first value is boxed (one
    /// allocation per entry per run); later writes of the same type reuse
    /// the box.
    pub fn entries_set(&self) -> usize {
        self.slots.iter().filter(|s| s.is_some()).count()
    }
}

/// What a leaf sees while it is ticked or halted.
pub struct Ctx<'a, C> {
    /// The environment the leaves act on (robot, services).
    pub env: &'a mut C,
    pub(crate) bb: &'a mut Blackboard,
    pub(crate) now: f64,
    pub(crate) dt: f64,
    pub(crate) path: &'a str,
    pub(crate) claims: &'a mut dyn ClaimArbiter<C>,
}

/// Implemented by the executor: grants exclusive channels (and halts a
/// preempted holder, which needs the environment).
pub(crate) trait ClaimArbiter<C> {
    fn claim(
        &mut self,
        channel: Channel,
        env: &mut C,
        bb: &mut Blackboard,
        now: f64,
    ) -> Result<(), TickError>;

    /// Records that the current leaf hit an unrecoverable error: the tick
    /// returns [`TickError::Leaf`] once the traversal unwinds.
    fn fail(&mut self, message: String);

    /// Records why the current leaf fails this tick (for the trace).
    fn reason(&mut self, _reason: &str) {}
}

impl<'a, C> Ctx<'a, C> {
    /// Time of this tick on the injected clock, seconds.
    pub fn now(&self) -> f64 {
        self.now
    }

    /// Time since the previous tick, seconds.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// This node's path, e.g. `main > reactive_sequence[1] > tag_approach`.
    pub fn node_path(&self) -> &str {
        self.path
    }

    /// Reads an input port: the bound entry, the literal, or `None` when the
    /// entry is unset or the port unbound.
    pub fn get<'p, T: Any>(&'p self, port: &'p InPort<T>) -> Option<&'p T> {
        match &port.src {
            InSrc::Slot(s) => self.bb.read::<T>(*s),
            InSrc::Literal(v) => Some(v),
            InSrc::Unbound => None,
        }
    }

    /// Writes an output port (a no-op when the port is unbound).
    pub fn set<T: BbValue>(&mut self, port: &OutPort<T>, value: T) {
        if let Some(s) = port.slot {
            self.bb.write(s, value);
        }
    }

    /// Says why this leaf fails this tick (a task failure: "tag lost at
    /// 0.53 m"). The leaf then returns `Status::Failure`; the reason goes
    /// into this tick's trace line (`reasons`), where `canopy trace show`
    /// and `transitions` print it. A reason given by a leaf that does not
    /// fail in the same tick is dropped. Costs nothing when not tracing.
    pub fn fail_reason(&mut self, reason: &str) {
        self.claims.reason(reason);
    }

    /// Claims an exclusive channel for this tick; see the module docs.
    /// The claim is what the channel's actuator API asks for.
    pub fn claim(&mut self, channel: Channel) -> Result<Claim<'a>, TickError> {
        self.claims.claim(channel, self.env, self.bb, self.now)?;
        Ok(Claim {
            channel,
            _tick: PhantomData,
        })
    }

    /// Reports an unrecoverable error of this leaf (a broken environment,
    /// not a task failure, which is `Status::Failure`): the tick stops
    /// ticking leaves, halts what runs and returns [`TickError::Leaf`].
    /// The leaf should return `Status::Failure` after calling it.
    pub fn fail(&mut self, message: impl Into<String>) {
        self.claims.fail(message.into());
    }
}

/// A port as resolved for one leaf instance.
#[derive(Clone, Debug)]
pub struct ResolvedPort {
    pub slot: Option<u32>,
    pub literal: Option<Value>,
    pub ty: BbType,
}

/// The validated configuration a factory builds a leaf from.
pub struct LeafConfig {
    pub type_name: String,
    pub path: String,
    pub params: std::collections::BTreeMap<String, Value>,
    pub ports: std::collections::BTreeMap<String, ResolvedPort>,
}

impl LeafConfig {
    /// A parameter's value (the loader fills in defaults).
    pub fn value(&self, name: &str) -> Result<&Value, BuildError> {
        self.param(name)
    }

    fn param(&self, name: &str) -> Result<&Value, BuildError> {
        self.params.get(name).ok_or_else(|| BuildError::Param {
            path: self.path.clone(),
            param: name.to_string(),
            message: "not declared by this leaf type".into(),
        })
    }

    fn wrong(&self, name: &str, want: &str) -> BuildError {
        BuildError::Param {
            path: self.path.clone(),
            param: name.into(),
            message: format!("expected {want}"),
        }
    }

    pub fn f64(&self, name: &str) -> Result<f64, BuildError> {
        match self.param(name)? {
            Value::Float(v) => Ok(*v),
            Value::Int(v) => Ok(*v as f64),
            _ => Err(self.wrong(name, "a number")),
        }
    }

    pub fn i64(&self, name: &str) -> Result<i64, BuildError> {
        match self.param(name)? {
            Value::Int(v) => Ok(*v),
            _ => Err(self.wrong(name, "an integer")),
        }
    }

    pub fn bool(&self, name: &str) -> Result<bool, BuildError> {
        match self.param(name)? {
            Value::Bool(v) => Ok(*v),
            _ => Err(self.wrong(name, "a boolean")),
        }
    }

    pub fn str(&self, name: &str) -> Result<&str, BuildError> {
        match self.param(name)? {
            Value::Str(v) => Ok(v),
            _ => Err(self.wrong(name, "a string")),
        }
    }

    fn port(&self, name: &str) -> Option<&ResolvedPort> {
        self.ports.get(name)
    }

    /// An input port handle. Unbound optional ports give a handle that reads `None`.
    pub fn input<T: Any + Clone>(&self, name: &str) -> Result<InPort<T>, BuildError> {
        let perr = |m: &str| BuildError::Port {
            path: self.path.clone(),
            port: name.into(),
            message: m.into(),
        };
        let Some(p) = self.port(name) else {
            return Ok(InPort {
                src: InSrc::Unbound,
            });
        };
        if (p.ty.type_id)() != std::any::TypeId::of::<T>() {
            return Err(perr(&format!(
                "declared as {} but read as another type",
                p.ty.name
            )));
        }
        if let Some(s) = p.slot {
            return Ok(InPort {
                src: InSrc::Slot(s),
            });
        }
        if let Some(lit) = &p.literal {
            let conv =
                p.ty.from_literal
                    .ok_or_else(|| perr("this type has no literal form"))?;
            let boxed =
                conv(lit).ok_or_else(|| perr("literal does not convert to the port's type"))?;
            let v = (boxed as Box<dyn Any>)
                .downcast::<T>()
                .map_err(|_| perr("literal converted to the wrong type"))?;
            return Ok(InPort {
                src: InSrc::Literal(*v),
            });
        }
        Ok(InPort {
            src: InSrc::Unbound,
        })
    }

    /// An output port handle. Unbound optional ports give a handle whose writes are dropped.
    pub fn output<T: Any>(&self, name: &str) -> Result<OutPort<T>, BuildError> {
        let Some(p) = self.port(name) else {
            return Ok(OutPort {
                slot: None,
                _t: PhantomData,
            });
        };
        if (p.ty.type_id)() != std::any::TypeId::of::<T>() {
            return Err(BuildError::Port {
                path: self.path.clone(),
                port: name.into(),
                message: format!("declared as {} but written as another type", p.ty.name),
            });
        }
        Ok(OutPort {
            slot: p.slot,
            _t: PhantomData,
        })
    }
}

/// Declares a [`BbType`] for a serialisable type with no literal form.
#[macro_export]
macro_rules! bb_type {
    ($t:ty) => {
        $crate::bb_type!(@with $t, None)
    };
    ($t:ty, $lit:expr) => {
        $crate::bb_type!(@with $t, Some($lit))
    };
    (@with $t:ty, $from_literal:expr) => {
        $crate::registry::BbType {
            name: stringify!($t),
            type_id: || std::any::TypeId::of::<$t>(),
            to_json: |v| {
                v.downcast_ref::<$t>()
                    .and_then(|v| serde_json::to_value(v).ok())
                    .unwrap_or(serde_json::Value::Null)
            },
            from_literal: $from_literal,
        }
    };
}
