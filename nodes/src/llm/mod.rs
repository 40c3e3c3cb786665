//! The LLM decision layer: order parsing and junction decisions over an
//! OpenAI-compatible Chat Completions API, validated, bounded in time and
//! never trusted.
//!
//! - [`config`]: where the endpoint is and how long to wait (tree
//!   parameters, CLI flags, environment); the API key never leaves the
//!   `Authorization` header.
//! - [`client`]: the non-blocking client (`start` / `poll` / `cancel` /
//!   `in_flight`), requests on a worker thread, retries with backoff,
//!   timeouts and a hard deadline.
//! - [`decision`]: junction decisions `<d>|||<a>`: bounded prompt, strict
//!   parsing, validation, rule fallback.
//! - [`order`]: order text → counts with a JSON Schema, validated, rule
//!   parser fallback (never all zeros).
//! - [`services`]: one run's client + log, shared by its leaves; pacing
//!   (`in_flight`) and the summary for the mission runner.
//! - [`log`]: `llm_log.jsonl` records, fault kinds and the run summary.
//! - [`template`]: chat-template tokens in replies.
//!
//! The model only ever chooses among discrete, validated answers; every
//! fault falls back to the deterministic rule parser or policy, and every
//! exchange is logged with the rule answer for comparison.
//!
//! # Wiring into leaves
//!
//! One run holds at most one [`LlmClient`] (`Arc`, one worker thread) and
//! one [`SharedLlmLog`]; [`LlmServices`] bundles them (the environment's
//! `llm` group). A leaf follows the start / poll / cancel shape, so the
//! tick never blocks; `crate::leaves::PendingLeaf` holds that lifecycle
//! (Running while the request is pending, cancel on halt), and the leaf
//! only writes how it asks and what it does with the answer
//! (`crate::leaves::Asking`):
//!
//! ```text
//! // decide_next_action { policy: llm }
//! fn ask(&mut self, ctx) -> Ask<PendingDecision, String> {
//!     let input = DecisionInput { /* order, junction, map, facts, pose */ };
//!     Ask::Wait(policy.start(&input, ctx.now()), junction) // LlmPolicy
//! }
//! fn answer(&mut self, ctx, out: DecisionOutcome, junction) -> Status {
//!     if out.source == AnswerSource::Fallback { /* count a policy fallback */ }
//!     match out.decision { Ok(d) => { /* write d.action */ Status::Success }
//!                          Err(_) => Status::Failure } // no pairs: no valid action
//! }
//! ```
//!
//! `parse_order { source: llm }` is the same with [`LlmOrderParser`] and
//! [`PendingOrder`]. While [`LlmClient::in_flight`] holds, the simulator
//! must not run simulated time faster than wall time; the run summary
//! takes [`LlmSummary`] from the log.

pub mod client;
pub mod config;
pub mod decision;
pub mod log;
pub mod order;
pub mod services;
pub mod template;

pub use client::{
    ChatMessage, ChatRequest, Exchange, LlmClient, LlmClientError, StructuredOutput, Ticket,
};
pub use config::{ApiKey, LlmConfig, LlmConfigError, LlmSettings};
pub use decision::{
    check_reply, decision_prompt, decision_prompt_with, decision_response_format, decision_schema,
    parse_reply, valid_replies, AnswerSource, DecisionOutcome, DecisionPrompt, LlmPolicy,
    PendingDecision, SUGGESTION_CHARS,
};
pub use log::{
    Fault, FaultKind, LlmLog, LlmLogError, LlmLogRecord, LlmSummary, Purpose, SharedLlmLog,
};
pub use order::{
    check_order_reply, order_response_format, order_schema, order_user_message, reconcile,
    LlmOrderParser, NoOrder, OrderOutcome, OrderSource, PendingOrder, Reconciled,
};
pub use services::LlmServices;
