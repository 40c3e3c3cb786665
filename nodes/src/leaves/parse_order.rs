//! `parse_order`: order text → counts, by the built-in rule parser or by
//! the LLM (non-blocking, falling back to the rules on any fault). Sets the
//! environment's order, writes the order file and logs the text.
//!
//! The text comes from the `text` parameter when the tree gives one (a
//! literal in the tree wins over the run's order), else the `text_in` port,
//! else the text the robot received (`/input_order_list`). No text, or an
//! order that names nothing, is a Failure.

use super::PolicyPort;
use crate::domain::Order;
use crate::env::Env;
use crate::history::EventKind;
use crate::llm::{LlmOrderParser, PendingOrder};
use crate::order::parse_order_text;
use crate::registry::{in_port, out_port, sparam};
use crate::types::{ORDER, STRING};
use canopy_port::Robot;
use canopy_runtime::{
    BuildError, Ctx, InPort, Leaf, LeafCategory, LeafConfig, NodeSpec, OutPort, PortSpec, Status,
};
use std::task::Poll;

/// The `parse_order` leaf.
pub struct ParseOrderLeaf {
    source: PolicyPort,
    text_param: String,
    text_in: InPort<String>,
    order_out: OutPort<Order>,
    pending: Option<(PendingOrder, String)>,
}

impl ParseOrderLeaf {
    pub fn from_config(cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(ParseOrderLeaf {
            source: PolicyPort::from_config(cfg, "source")?,
            text_param: cfg.str("text")?.to_string(),
            text_in: cfg.input("text_in")?,
            order_out: cfg.output("order")?,
            pending: None,
        })
    }

    fn accept<R: Robot>(
        &mut self,
        ctx: &mut Ctx<'_, Env<R>>,
        text: String,
        order: Order,
    ) -> Status {
        ctx.env.order.set(order);
        ctx.env.order_text = Some(text.clone());
        ctx.env.save_order();
        let now = ctx.now();
        ctx.env.record_event(now, EventKind::OrderReceived { text });
        ctx.set(&self.order_out, order);
        Status::Success
    }

    fn reject<R: Robot>(&mut self, ctx: &mut Ctx<'_, Env<R>>, why: &str) -> Status {
        crate::env::leaf_failed(ctx, why);
        Status::Failure
    }
}

impl<R: Robot> Leaf<Env<R>> for ParseOrderLeaf {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        let text = match ctx.get(&self.text_in) {
            _ if !self.text_param.trim().is_empty() => Some(self.text_param.clone()),
            Some(t) if !t.trim().is_empty() => Some(t.clone()),
            _ => ctx
                .env
                .robot
                .take_order_text()
                .or_else(|| ctx.env.order_text.clone()),
        };
        let Some(text) = text else {
            return self.reject(ctx, "no order text (port, parameter or robot)");
        };
        let llm = match self.source.is_llm(ctx) {
            Ok(llm) => llm,
            Err(why) => return self.reject(ctx, &why),
        };
        if llm {
            let parser = LlmOrderParser::new(ctx.env.llm_client.clone(), ctx.env.llm_log.clone());
            let p = parser.start(&text, ctx.now());
            self.pending = Some((p, text));
            return self.on_running(ctx);
        }
        match parse_order_text(&text) {
            Ok(parsed) => self.accept(ctx, text, parsed.order),
            Err(e) => self.reject(ctx, &e.to_string()),
        }
    }

    fn on_running(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        let Some((p, _)) = self.pending.as_mut() else {
            return Status::Failure;
        };
        match p.poll() {
            Poll::Pending => Status::Running,
            Poll::Ready(outcome) => {
                let text = self.pending.take().map(|(_, t)| t).unwrap_or_default();
                match outcome.order {
                    Ok(order) => self.accept(ctx, text, order),
                    Err(e) => self.reject(ctx, &e.to_string()),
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
        type_name: "parse_order",
        category: LeafCategory::Action,
        doc: "Parse the order text (rule parser or LLM with rule fallback), set the order, write the order file",
        params: vec![
            sparam("text", "", &[], "the order text; when given it wins over the text_in port (the run's --order) and the robot's"),
        ],
        ports: vec![
            PortSpec {
                choices: &super::POLICIES,
                ..in_port(
                    "source",
                    STRING,
                    Some("policy"),
                    "who reads the text: rule (the built-in parser) or llm (rule fallback); unset: rule",
                )
            },
            in_port("text_in", STRING, Some("order_text"), "the order text"),
            out_port("order", ORDER, Some("order"), "the parsed counts"),
        ],
    }
}
