//! [`LlmServices`]: what one run shares between its LLM leaves — at most
//! one client (one worker thread) and one log — and what the mission runner
//! asks of it (pacing while a request is in flight, the summary).

use super::client::{LlmClient, LlmClientError};
use super::config::LlmConfig;
use super::decision::LlmPolicy;
use super::log::{LlmLog, LlmSummary, SharedLlmLog};
use super::order::LlmOrderParser;
use std::sync::Arc;

/// The LLM side of a run. Cheap to clone (shared handles).
#[derive(Clone, Debug)]
pub struct LlmServices {
    /// The shared client (`None`: no endpoint; the llm policy and parser
    /// fall back to the rules).
    pub client: Option<Arc<LlmClient>>,
    /// The shared log (`llm_log.jsonl`, or memory only).
    pub log: SharedLlmLog,
}

impl LlmServices {
    /// Services for `config` (`None`: no endpoint; every answer comes from
    /// the rule parser / rule policy, logged as `not_configured`).
    pub fn new(config: Option<LlmConfig>, log: LlmLog) -> Result<LlmServices, LlmClientError> {
        let client = config.map(LlmClient::new).transpose()?.map(Arc::new);
        Ok(LlmServices {
            client,
            log: log.shared(),
        })
    }

    /// No endpoint, log in memory.
    pub fn offline() -> LlmServices {
        LlmServices {
            client: None,
            log: LlmLog::memory().shared(),
        }
    }

    /// Whether an endpoint is configured.
    pub fn has_endpoint(&self) -> bool {
        self.client.is_some()
    }

    /// The shared client, if any.
    pub fn client(&self) -> Option<&Arc<LlmClient>> {
        self.client.as_ref()
    }

    /// The shared log.
    pub fn log(&self) -> &SharedLlmLog {
        &self.log
    }

    /// A `llm` policy for a `decide_next_action` leaf.
    pub fn policy(&self) -> LlmPolicy {
        LlmPolicy::new(self.client.clone(), self.log.clone())
    }

    /// An order parser for a `parse_order {source: llm}` leaf.
    pub fn order_parser(&self) -> LlmOrderParser {
        LlmOrderParser::new(self.client.clone(), self.log.clone())
    }

    /// A request is running: the simulator must not advance simulated time
    /// faster than wall time now.
    pub fn in_flight(&self) -> bool {
        self.client.as_ref().is_some_and(|c| c.in_flight())
    }

    /// The counters for the run summary.
    pub fn summary(&self) -> LlmSummary {
        match self.log.lock() {
            Ok(l) => l.summary().clone(),
            Err(p) => p.into_inner().summary().clone(),
        }
    }

    /// The first error writing `llm_log.jsonl`, if any.
    pub fn log_write_error(&self) -> Option<String> {
        match self.log.lock() {
            Ok(l) => l.write_error().map(str::to_owned),
            Err(p) => p.into_inner().write_error().map(str::to_owned),
        }
    }

    /// One line for the user: where the LLM is, or that the fallback answers.
    pub fn describe(&self) -> String {
        match &self.client {
            Some(c) => format!(
                "LLM policy: model {} at {} (deadline {:.1} s; faults fall back to the rule policy)",
                c.config().model,
                c.config().endpoint_for_log(),
                c.config().deadline.as_secs_f64()
            ),
            None => "no LLM endpoint configured (--llm-url or CANOPY_LLM_URL): the rule policy and the rule order parser answer instead".to_owned(),
        }
    }
}
