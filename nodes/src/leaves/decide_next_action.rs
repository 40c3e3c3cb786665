//! `decide_next_action`: the junction decision from a policy. `rule` and
//! `graph` (planning on the environment's topological map) are synchronous; `llm` starts a non-blocking request and stays Running until
//! it ends (always with a valid decision: the rule policy's on any fault);
//! halting it cancels the request.
//!
//! Reads the current junction (port, else the last mapped one), the map,
//! the remaining order and the history facts from the environment; writes
//! the action to the `action` port and logs the decision.

use super::{fail, Ask, Asking, PendingLeaf, PolicyKind, PolicyPort};
use crate::domain::NextAction;
use crate::env::Env;
use crate::history::EventKind;
use crate::llm::{AnswerSource, DecisionOutcome, LlmPolicy, PendingDecision};
use crate::policy::{Decision, DecisionInput, GraphPolicy, Policy, RulePolicy};
use crate::primitives::odom;
use crate::registry::{in_port, out_port};
use crate::types::{NEXT_ACTION, STRING};
use canopy_port::Robot;
use canopy_runtime::{leaf_spec, BuildError, Ctx, InPort, LeafConfig, OutPort, PortSpec, Status};

/// The `decide_next_action` leaf.
pub struct DecideNextAction {
    policy: PolicyPort,
    junction_in: InPort<String>,
    action_out: OutPort<NextAction>,
    reason_out: OutPort<String>,
    rule: RulePolicy,
}

/// The leaf as the tree runs it (an LLM decision is a pending request).
pub type DecideNextActionLeaf<R> = PendingLeaf<DecideNextAction, R>;

impl DecideNextAction {
    fn accept<R: Robot>(
        &mut self,
        ctx: &mut Ctx<'_, Env<R>>,
        junction: String,
        d: Decision,
        policy: &str,
    ) -> Status {
        ctx.env.record.counters.decisions += 1;
        let now = ctx.now();
        ctx.env.record_event(
            now,
            EventKind::Decision {
                junction,
                action: d.action,
                policy: policy.to_string(),
                reason: d.reason.clone(),
            },
        );
        ctx.set(&self.action_out, d.action);
        ctx.set(&self.reason_out, d.reason);
        Status::Success
    }

    fn decided<R: Robot>(
        &mut self,
        ctx: &mut Ctx<'_, Env<R>>,
        name: String,
        d: Result<Decision, impl std::fmt::Display>,
        policy: &str,
    ) -> Status {
        match d {
            Ok(d) => self.accept(ctx, name, d, policy),
            Err(e) => fail(ctx, &e.to_string()),
        }
    }
}

impl<R: Robot> Asking<R> for DecideNextAction {
    leaf_spec! {
        (), "decide_next_action", "Decide <direction>---<target> at the current junction with the rule, graph or llm policy";
        PortSpec { choices: &super::POLICIES, ..in_port("policy", STRING, Some("policy"), "rule (Alg. 4, deterministic), graph (shortest paths on the topological map) or llm (the model, validated, rule fallback); unset: rule") };
        in_port("junction", STRING, Some("junction"), "the junction (default: the last mapped)");
        out_port("action", NEXT_ACTION, Some("next_action"), "the decision");
        out_port("reason", STRING, None, "why (the rule that fired)")
    }
    type Request = PendingDecision;
    type Key = String;

    fn build(_: (), cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(DecideNextAction {
            policy: PolicyPort::from_config(cfg, "policy")?,
            junction_in: cfg.input("junction")?,
            action_out: cfg.output("action")?,
            reason_out: cfg.output("reason")?,
            rule: RulePolicy::default(),
        })
    }

    fn ask(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Ask<PendingDecision, String> {
        let name = ctx
            .get(&self.junction_in)
            .cloned()
            .or_else(|| ctx.env.mission.current_junction.clone());
        let Some(name) = name else {
            return Ask::Done(fail(ctx, "no current junction to decide at"));
        };
        let Some(junction) = ctx.env.mission.map.get(&name).cloned() else {
            return Ask::Done(fail(ctx, "the current junction is not in the semantic map"));
        };
        let input = DecisionInput {
            order: ctx.env.mission.order.remaining,
            junction,
            map: ctx.env.mission.map.clone(),
            facts: ctx.env.mission.facts.clone(),
            pose: odom(ctx.env),
        };
        let kind = match self.policy.kind(ctx) {
            Ok(k) => k,
            Err(why) => return Ask::Done(fail(ctx, &why)),
        };
        let d = match kind {
            PolicyKind::Graph => {
                let d = GraphPolicy::new(ctx.env.mission.topo.clone()).decide(&input);
                return Ask::Done(self.decided(ctx, name, d, "graph"));
            }
            PolicyKind::Llm => {
                let mut policy =
                    LlmPolicy::new(ctx.env.llm.client.clone(), ctx.env.llm.log.clone());
                // The graph policy's plan, as one fact of the prompt.
                let plan = GraphPolicy::new(ctx.env.mission.topo.clone()).plan(&input);
                policy.set_suggestion(plan.ok().flatten().map(|p| Decision::new(p.action, p.why)));
                return Ask::Wait(policy.start(&input, ctx.now()), name);
            }
            PolicyKind::Rule => self.rule.decide(&input),
        };
        Ask::Done(self.decided(ctx, name, d, "rule"))
    }

    fn answer(
        &mut self,
        ctx: &mut Ctx<'_, Env<R>>,
        outcome: DecisionOutcome,
        name: String,
    ) -> Status {
        if outcome.source == AnswerSource::Fallback {
            ctx.env.record.policy_fallbacks += 1;
        }
        self.decided(ctx, name, outcome.decision, "llm")
    }
}
