//! `decide_next_action`: the junction decision from a policy. `rule` and
//! `graph` (planning on the environment's topological map) are synchronous; `llm` starts a non-blocking request and stays Running until
//! it ends (always with a valid decision: the rule policy's on any fault);
//! halting it cancels the request.
//!
//! Reads the current junction (port, else the last mapped one), the map,
//! the remaining order and the history facts from the environment; writes
//! the action to the `action` port and logs the decision.

use super::{PolicyKind, PolicyPort};
use crate::domain::NextAction;
use crate::env::Env;
use crate::history::EventKind;
use crate::llm::{AnswerSource, LlmPolicy, PendingDecision};
use crate::policy::{Decision, DecisionInput, GraphPolicy, Policy, RulePolicy};
use crate::primitives::odom;
use crate::registry::{in_port, out_port};
use crate::types::{NEXT_ACTION, STRING};
use canopy_port::Robot;
use canopy_runtime::{
    BuildError, Ctx, InPort, Leaf, LeafCategory, LeafConfig, NodeSpec, OutPort, PortSpec, Status,
};
use std::task::Poll;

/// The `decide_next_action` leaf.
pub struct DecideNextActionLeaf {
    policy: PolicyPort,
    junction_in: InPort<String>,
    action_out: OutPort<NextAction>,
    reason_out: OutPort<String>,
    rule: RulePolicy,
    pending: Option<(PendingDecision, String)>,
}

impl DecideNextActionLeaf {
    pub fn from_config(cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(DecideNextActionLeaf {
            policy: PolicyPort::from_config(cfg, "policy")?,
            junction_in: cfg.input("junction")?,
            action_out: cfg.output("action")?,
            reason_out: cfg.output("reason")?,
            rule: RulePolicy::default(),
            pending: None,
        })
    }

    fn fail<R: Robot>(&mut self, ctx: &mut Ctx<'_, Env<R>>, why: &str) -> Status {
        crate::env::leaf_failed(ctx, why);
        Status::Failure
    }

    fn accept<R: Robot>(
        &mut self,
        ctx: &mut Ctx<'_, Env<R>>,
        junction: String,
        d: Decision,
        policy: &str,
    ) -> Status {
        ctx.env.counters.decisions += 1;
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
}

impl<R: Robot> Leaf<Env<R>> for DecideNextActionLeaf {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        let name = ctx
            .get(&self.junction_in)
            .cloned()
            .or_else(|| ctx.env.current_junction.clone());
        let Some(name) = name else {
            return self.fail(ctx, "no current junction to decide at");
        };
        let Some(junction) = ctx.env.map.get(&name).cloned() else {
            return self.fail(ctx, "the current junction is not in the semantic map");
        };
        let input = DecisionInput {
            order: ctx.env.order.remaining,
            junction,
            map: ctx.env.map.clone(),
            facts: ctx.env.facts.clone(),
            pose: odom(ctx.env),
        };
        let kind = match self.policy.kind(ctx) {
            Ok(k) => k,
            Err(why) => return self.fail(ctx, &why),
        };
        if kind == PolicyKind::Graph {
            let mut graph = GraphPolicy::new(ctx.env.topo.clone());
            return match graph.decide(&input) {
                Ok(d) => self.accept(ctx, name, d, "graph"),
                Err(e) => self.fail(ctx, &e.to_string()),
            };
        }
        if kind == PolicyKind::Llm {
            let mut policy = LlmPolicy::new(ctx.env.llm_client.clone(), ctx.env.llm_log.clone());
            // The graph policy's plan, as one fact of the prompt.
            let plan = GraphPolicy::new(ctx.env.topo.clone()).plan(&input);
            policy.set_suggestion(plan.ok().flatten().map(|p| Decision::new(p.action, p.why)));
            let p = policy.start(&input, ctx.now());
            self.pending = Some((p, name));
            return self.on_running(ctx);
        }
        match self.rule.decide(&input) {
            Ok(d) => self.accept(ctx, name, d, "rule"),
            Err(e) => self.fail(ctx, &e.to_string()),
        }
    }

    fn on_running(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        let Some((p, _)) = self.pending.as_mut() else {
            return Status::Failure;
        };
        match p.poll() {
            Poll::Pending => Status::Running,
            Poll::Ready(outcome) => {
                let name = self.pending.take().map(|(_, n)| n).unwrap_or_default();
                if outcome.source == AnswerSource::Fallback {
                    ctx.env.policy_fallbacks += 1;
                }
                match outcome.decision {
                    Ok(d) => self.accept(ctx, name, d, "llm"),
                    Err(e) => self.fail(ctx, &e.to_string()),
                }
            }
        }
    }

    fn on_halted(&mut self, _ctx: &mut Ctx<'_, Env<R>>) {
        if let Some((p, _)) = self.pending.take() {
            p.cancel();
        }
    }
}

/// The registry entry.
pub fn spec() -> NodeSpec {
    NodeSpec {
        type_name: "decide_next_action",
        category: LeafCategory::Action,
        doc: "Decide <direction>---<target> at the current junction with the rule, graph or llm policy",
        params: vec![],
        ports: vec![
            PortSpec {
                choices: &super::POLICIES,
                ..in_port(
                    "policy",
                    STRING,
                    Some("policy"),
                    "rule (Alg. 4, deterministic), graph (shortest paths on the topological map) or llm (the model, validated, rule fallback); unset: rule",
                )
            },
            in_port(
                "junction",
                STRING,
                Some("junction"),
                "the junction (default: the last mapped)",
            ),
            out_port("action", NEXT_ACTION, Some("next_action"), "the decision"),
            out_port("reason", STRING, None, "why (the rule that fired)"),
        ],
    }
}
