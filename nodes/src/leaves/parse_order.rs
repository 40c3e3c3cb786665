//! `parse_order`: order text → counts, by the built-in rule parser or by
//! the LLM (non-blocking, falling back to the rules on any fault). Sets the
//! environment's order, writes the order file and logs the text.
//!
//! The text comes from the `text` parameter when the tree gives one (a
//! literal in the tree wins over the run's order), else the `text_in` port,
//! else the text the robot received (`/input_order_list`). No text, or an
//! order that names nothing, is a Failure.

use super::{fail, Ask, Asking, PendingLeaf, PolicyPort};
use crate::domain::Order;
use crate::env::Env;
use crate::history::EventKind;
use crate::llm::{LlmOrderParser, OrderOutcome, PendingOrder};
use crate::order::parse_order_text;
use crate::registry::{in_port, out_port};
use crate::types::{ORDER, STRING};
use canopy_port::Robot;
use canopy_runtime::{
    leaf_params, leaf_spec, BuildError, Ctx, InPort, LeafConfig, OutPort, PortSpec, Status,
};

leaf_params! {
    /// Parameters of `parse_order`.
    pub struct ParseOrderParams {
        /// the order text; when given it wins over the text_in port (the run's --order) and the robot's
        pub text: String = "";
    }
}

/// The `parse_order` leaf.
pub struct ParseOrder {
    source: PolicyPort,
    text_param: String,
    text_in: InPort<String>,
    order_out: OutPort<Order>,
}

/// The leaf as the tree runs it (an LLM parse is a pending request).
pub type ParseOrderLeaf<R> = PendingLeaf<ParseOrder, R>;

impl ParseOrder {
    fn accept<R: Robot>(
        &mut self,
        ctx: &mut Ctx<'_, Env<R>>,
        text: String,
        order: Order,
    ) -> Status {
        ctx.env.mission.order.set(order);
        ctx.env.mission.order_text = Some(text.clone());
        ctx.env.save_order();
        let now = ctx.now();
        ctx.env.record_event(now, EventKind::OrderReceived { text });
        ctx.set(&self.order_out, order);
        Status::Success
    }
}

impl<R: Robot> Asking<R> for ParseOrder {
    leaf_spec! {
        ParseOrderParams, "parse_order", "Parse the order text (rule parser or LLM with rule fallback), set the order, write the order file";
        PortSpec { choices: &super::POLICIES, ..in_port("source", STRING, Some("policy"), "who reads the text: rule (the built-in parser) or llm (rule fallback); unset: rule") };
        in_port("text_in", STRING, Some("order_text"), "the order text");
        out_port("order", ORDER, Some("order"), "the parsed counts")
    }
    type Request = PendingOrder;
    type Key = String;

    fn build(p: ParseOrderParams, cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(ParseOrder {
            source: PolicyPort::from_config(cfg, "source")?,
            text_param: p.text,
            text_in: cfg.input("text_in")?,
            order_out: cfg.output("order")?,
        })
    }

    fn ask(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Ask<PendingOrder, String> {
        let text = match ctx.get(&self.text_in) {
            _ if !self.text_param.trim().is_empty() => Some(self.text_param.clone()),
            Some(t) if !t.trim().is_empty() => Some(t.clone()),
            _ => ctx
                .env
                .robot
                .take_order_text()
                .or_else(|| ctx.env.mission.order_text.clone()),
        };
        let Some(text) = text else {
            return Ask::Done(fail(ctx, "no order text (port, parameter or robot)"));
        };
        let llm = match self.source.is_llm(ctx) {
            Ok(llm) => llm,
            Err(why) => return Ask::Done(fail(ctx, &why)),
        };
        if llm {
            let parser = LlmOrderParser::new(ctx.env.llm.client.clone(), ctx.env.llm.log.clone());
            return Ask::Wait(parser.start(&text, ctx.now()), text);
        }
        Ask::Done(match parse_order_text(&text) {
            Ok(parsed) => self.accept(ctx, text, parsed.order),
            Err(e) => fail(ctx, &e.to_string()),
        })
    }

    fn answer(&mut self, ctx: &mut Ctx<'_, Env<R>>, outcome: OrderOutcome, text: String) -> Status {
        match outcome.order {
            Ok(order) => self.accept(ctx, text, order),
            Err(e) => fail(ctx, &e.to_string()),
        }
    }
}
