//! Mission leaves that are not motions: semantic mapping, order parsing,
//! the junction decision, and small bookkeeping leaves the trees use.

pub mod bookkeeping;
pub mod decide_next_action;
pub mod parse_order;
pub mod semantic_mapping;

use crate::env::Env;
use crate::llm::{DecisionOutcome, OrderOutcome, PendingDecision, PendingOrder};
use canopy_port::Robot;
use canopy_runtime::ir::Value;
use canopy_runtime::{leaf_spec, BuildError, Ctx, InPort, Leaf, LeafConfig, LeafType, Status};
use std::task::Poll;

/// Records why the leaf fails (trace and the run's failure list) and
/// returns `Failure`.
pub(crate) fn fail<R: Robot>(ctx: &mut Ctx<'_, Env<R>>, why: &str) -> Status {
    crate::env::leaf_failed(ctx, why);
    Status::Failure
}

/// A request a leaf waits on without blocking the tick (an LLM exchange).
pub trait Request: Send + 'static {
    /// What it ends with.
    type Outcome;
    /// The outcome once it ended; never blocks.
    fn poll(&mut self) -> Poll<Self::Outcome>;
    /// Gives it up (the leaf was halted).
    fn cancel(self);
}

/// The LLM exchanges are requests through their own `poll` and `cancel`.
macro_rules! llm_request {
    ($($t:ident => $outcome:ty),*) => {$(
        impl Request for $t {
            type Outcome = $outcome;
            fn poll(&mut self) -> Poll<$outcome> {
                $t::poll(self)
            }
            fn cancel(self) {
                $t::cancel(self)
            }
        }
    )*};
}

llm_request!(PendingDecision => DecisionOutcome, PendingOrder => OrderOutcome);

/// How an [`Asking`] leaf's start went.
pub enum Ask<Q, K> {
    /// Answered at once.
    Done(Status),
    /// Waiting on `Q`; `K` is what the answer needs kept meanwhile.
    Wait(Q, K),
}

/// A leaf that answers at once or starts a [`Request`] and waits on it;
/// [`PendingLeaf`] runs the wait (Running while pending, cancel on halt).
pub trait Asking<R: Robot>: Send + Sized + 'static {
    leaf_spec! { declare }
    /// The request it may wait on.
    type Request: Request;
    /// What the answer needs from the start (the junction, the text).
    type Key: Send + 'static;
    /// Answers, or starts the request.
    fn ask(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Ask<Self::Request, Self::Key>;
    /// The request ended.
    fn answer(
        &mut self,
        ctx: &mut Ctx<'_, Env<R>>,
        outcome: <Self::Request as Request>::Outcome,
        key: Self::Key,
    ) -> Status;
}

/// The tree leaf of an [`Asking`] leaf.
pub struct PendingLeaf<T: Asking<R>, R: Robot> {
    leaf: T,
    pending: Option<(T::Request, T::Key)>,
    _robot: std::marker::PhantomData<fn() -> R>,
}

impl<R: Robot, T: Asking<R>> Leaf<Env<R>> for PendingLeaf<T, R> {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        match self.leaf.ask(ctx) {
            Ask::Done(s) => s,
            Ask::Wait(q, k) => {
                self.pending = Some((q, k));
                self.on_running(ctx)
            }
        }
    }

    fn on_running(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        let Some((q, _)) = self.pending.as_mut() else {
            return Status::Failure;
        };
        match q.poll() {
            Poll::Pending => Status::Running,
            Poll::Ready(outcome) => match self.pending.take() {
                Some((_, key)) => self.leaf.answer(ctx, outcome, key),
                None => Status::Failure,
            },
        }
    }

    fn on_halted(&mut self, _ctx: &mut Ctx<'_, Env<R>>) {
        if let Some((q, _)) = self.pending.take() {
            q.cancel();
        }
    }
}

impl<R: Robot + 'static, T: Asking<R>> LeafType<Env<R>> for PendingLeaf<T, R> {
    leaf_spec! { forward T }
    fn build(params: T::Params, cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(PendingLeaf {
            leaf: T::build(params, cfg)?,
            pending: None,
            _robot: std::marker::PhantomData,
        })
    }
}

/// A `policy` input port: `rule`, `graph` or `llm`. A tree writes a
/// literal where it must be one (the rule fallback of the MainController);
/// left unbound it reads the run's `{policy}` entry, which `canopy run
/// --policy` sets. Unset reads as `rule`, the offline default.
pub(crate) struct PolicyPort {
    port: InPort<String>,
}

/// The values a policy port accepts.
pub(crate) const POLICIES: [&str; 3] = ["rule", "graph", "llm"];

const EXPECTED: &str = "expected `rule`, `graph` or `llm`";

/// Which policy a port names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum PolicyKind {
    Rule,
    Graph,
    Llm,
}

impl PolicyPort {
    /// Resolves the port, rejecting a literal that names no policy before
    /// the first tick.
    pub(crate) fn from_config(cfg: &LeafConfig, name: &str) -> Result<Self, BuildError> {
        if let Some(lit) = cfg.ports.get(name).and_then(|p| p.literal.as_ref()) {
            if !matches!(lit, Value::Str(s) if POLICIES.contains(&s.as_str())) {
                return Err(BuildError::Port {
                    path: cfg.path.clone(),
                    port: name.to_string(),
                    message: match lit {
                        Value::Str(s) => format!("{EXPECTED}, found `{s}`"),
                        other => format!("{EXPECTED}, found {other:?}"),
                    },
                });
            }
        }
        Ok(PolicyPort {
            port: cfg.input(name)?,
        })
    }

    /// The policy this tick's answer comes from; an entry holding anything
    /// else is an error the leaf reports as Failure.
    pub(crate) fn kind<C>(&self, ctx: &Ctx<'_, C>) -> Result<PolicyKind, String> {
        match ctx.get(&self.port).map(String::as_str) {
            None | Some("rule") => Ok(PolicyKind::Rule),
            Some("graph") => Ok(PolicyKind::Graph),
            Some("llm") => Ok(PolicyKind::Llm),
            Some(other) => Err(format!("policy `{other}`: {EXPECTED}")),
        }
    }

    /// Whether this tick's answer comes from the model (`graph` plans
    /// junctions only: everything else it leaves to the rules).
    pub(crate) fn is_llm<C>(&self, ctx: &Ctx<'_, C>) -> Result<bool, String> {
        Ok(self.kind(ctx)? == PolicyKind::Llm)
    }
}
