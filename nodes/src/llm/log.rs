//! The LLM log (`llm_log.jsonl`): one JSON line per exchange, appended and
//! flushed as it happens, plus the counters the run summary reports.
//!
//! A record never holds the API key: the endpoint is written without user
//! info, and the key only ever lives in a request header.

use crate::files::{FileQueue, JsonlWriter};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, VecDeque};
use std::path::Path;
use std::sync::{Arc, Mutex};

/// Why an exchange did not give a usable answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// No endpoint configured: the fallback answered without a call.
    NotConfigured,
    /// An attempt ran past the per-request (total) timeout.
    Timeout,
    /// The TCP/TLS connection could not be made (refused, unreachable,
    /// connect timeout).
    Connect,
    /// A non-2xx status other than 429.
    HttpStatus,
    /// HTTP 429.
    RateLimited,
    /// The response started but the connection closed before its body ended.
    ClosedMidResponse,
    /// Another transport error (e.g. closed before any response byte).
    Transport,
    /// A 2xx body that is not a chat completion (bad JSON, no content, too large).
    BadResponse,
    /// A chat completion with an empty `choices` array.
    EmptyChoices,
    /// A reply made only of chat-template tokens (`<end_of_turn>`,
    /// `<|im_end|>user`, ...): the server's chat template does not fit the
    /// model, or the model ended its turn at once.
    TemplateTokens,
    /// A decision reply that is not exactly `<digit>|||<digit>` (or the
    /// structured `{"decision": "<digit>|||<digit>"}`).
    Malformed,
    /// A decision reply with a direction code outside 1..=3 or an action
    /// code outside 1..=5.
    InvalidCode,
    /// The direction does not exist at this junction.
    InvalidDirection,
    /// The store action does not match the POI in that direction.
    StoreMismatch,
    /// Entering a store when nothing is left to buy.
    StoreWhenComplete,
    /// Heading for the pickup point while items remain and another branch exists.
    PickupWhileShopping,
    /// A decision the policy validator rejects for another reason.
    InvalidAction,
    /// An order reply that does not satisfy the order JSON Schema.
    SchemaInvalid,
    /// An order reply with every count zero (the original sent the robot straight
    /// to pickup on one: docs/original-stack.md O8).
    EmptyOrder,
    /// A schema-valid order the text does not support (an item never
    /// mentioned, a number that does not appear, or a disagreement with a
    /// rule parse that understood every word); see [`crate::llm::order`].
    OrderDisagreement,
    /// The overall decision deadline passed before an answer.
    Deadline,
    /// The request was cancelled (the leaf was halted).
    Cancelled,
}

impl FaultKind {
    /// The snake_case name used in the log and the summary.
    pub fn as_str(self) -> &'static str {
        match self {
            FaultKind::NotConfigured => "not_configured",
            FaultKind::Timeout => "timeout",
            FaultKind::Connect => "connect",
            FaultKind::HttpStatus => "http_status",
            FaultKind::RateLimited => "rate_limited",
            FaultKind::ClosedMidResponse => "closed_mid_response",
            FaultKind::Transport => "transport",
            FaultKind::BadResponse => "bad_response",
            FaultKind::EmptyChoices => "empty_choices",
            FaultKind::TemplateTokens => "template_tokens",
            FaultKind::Malformed => "malformed",
            FaultKind::InvalidCode => "invalid_code",
            FaultKind::InvalidDirection => "invalid_direction",
            FaultKind::StoreMismatch => "store_mismatch",
            FaultKind::StoreWhenComplete => "store_when_complete",
            FaultKind::PickupWhileShopping => "pickup_while_shopping",
            FaultKind::InvalidAction => "invalid_action",
            FaultKind::SchemaInvalid => "schema_invalid",
            FaultKind::EmptyOrder => "empty_order",
            FaultKind::OrderDisagreement => "order_disagreement",
            FaultKind::Deadline => "deadline",
            FaultKind::Cancelled => "cancelled",
        }
    }
}

impl std::fmt::Display for FaultKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A fault and a short human-readable detail (never containing the key).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Fault {
    pub kind: FaultKind,
    pub detail: String,
}

impl Fault {
    /// A fault of this kind.
    pub fn new(kind: FaultKind, detail: impl Into<String>) -> Fault {
        Fault {
            kind,
            detail: detail.into(),
        }
    }
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.kind, self.detail)
    }
}

/// What an exchange was for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Purpose {
    Order,
    Decision,
}

/// One line of `llm_log.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LlmLogRecord {
    /// Time on the run's injected clock (sim or ROS time), seconds.
    pub time_s: f64,
    /// Wall-clock start of the exchange, Unix seconds (null when no request
    /// was sent).
    pub wall_unix: Option<f64>,
    pub purpose: Purpose,
    /// The junction the decision was for (decisions only).
    pub junction: Option<String>,
    pub model: String,
    /// `{base}/chat/completions`, without user info; never the key.
    pub endpoint: String,
    /// Characters in the prompt (system + user message).
    pub prompt_chars: usize,
    /// SHA-256 (hex) of the prompt, see [`prompt_digest`].
    pub prompt_sha256: String,
    /// From the first request byte to the last reply byte (or the fault).
    pub latency_ms: Option<f64>,
    /// HTTP attempts made (retries included).
    pub attempts: u32,
    /// Status of the last HTTP response, null when none arrived.
    pub http_status: Option<u16>,
    /// The model's reply text (or the error body), truncated.
    pub raw_reply: Option<String>,
    /// What the reply parsed to (`left---pharmacy`, or the order JSON), if it parsed.
    pub parsed: Option<String>,
    /// The reply parsed and passed validation.
    pub valid: bool,
    pub fault: Option<FaultKind>,
    pub fault_detail: Option<String>,
    /// The answer used came from the deterministic fallback.
    pub fallback_used: bool,
    /// The deterministic policy's (or rule parser's) own answer.
    pub rule_answer: Option<String>,
    /// The answer used.
    pub answer: Option<String>,
    /// The valid LLM answer equals the rule answer (false when the LLM
    /// gave no valid answer).
    pub agrees: bool,
    /// The graph policy's suggestion the prompt carried (decisions only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suggestion: Option<String>,
    /// Whether the model's valid answer was the suggestion (absent when
    /// there was no suggestion or no valid answer).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub followed_suggestion: Option<bool>,
    /// The request that answered carried `response_format` (structured
    /// output); false in text mode.
    #[serde(default)]
    pub structured: bool,
    /// Orders only: whose counts were used, `llm` (the model's, checked
    /// against the text), `rule` (the rule parser's) or `rule+llm` (the
    /// rule parse with gaps filled by the model); see [`crate::llm::order`].
    #[serde(default)]
    pub order_source: Option<String>,
    /// Orders only: where the model's counts were not used and why.
    #[serde(default)]
    pub order_disagreement: Option<String>,
}

/// The prompt's size in characters and its SHA-256 (hex). The hashed text
/// is the system message, a blank line, and the user message.
pub fn prompt_digest(system: &str, user: &str) -> (usize, String) {
    let mut h = Sha256::new();
    h.update(system.as_bytes());
    h.update(b"\n\n");
    h.update(user.as_bytes());
    let hex = h
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect::<String>();
    (system.chars().count() + 2 + user.chars().count(), hex)
}

/// Counters for the run summary.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LlmSummary {
    /// Exchanges logged (order + decision), including fallbacks without a call.
    pub exchanges: u32,
    /// Exchanges that sent at least one HTTP request.
    pub calls: u32,
    /// HTTP attempts, retries included.
    pub http_attempts: u32,
    pub order_exchanges: u32,
    pub decision_exchanges: u32,
    /// Exchanges whose LLM answer was valid and used.
    pub valid: u32,
    /// Exchanges answered by the fallback.
    pub fallbacks: u32,
    /// Faults by kind (snake_case names).
    pub faults: BTreeMap<FaultKind, u32>,
    /// Exchanges with both a valid LLM answer and a rule answer.
    pub compared: u32,
    /// Of those, how many agreed.
    pub agreements: u32,
    /// agreements / compared; null when nothing was compared.
    pub agreement_rate: Option<f64>,
    /// Decision exchanges whose model answer was valid and used.
    #[serde(default)]
    pub decision_valid: u32,
    /// Decision exchanges that sent a request (not cancelled): the
    /// denominator of [`LlmSummary::decision_valid_rate`].
    #[serde(default)]
    pub decision_calls: u32,
    /// decision_valid / decision_calls; null without decision calls.
    #[serde(default)]
    pub decision_valid_rate: Option<f64>,
    /// Decision exchanges with a valid model answer and a rule answer.
    #[serde(default)]
    pub decision_compared: u32,
    /// Of those, how many chose what the rule policy chose.
    #[serde(default)]
    pub decision_agreements: u32,
    /// Decision exchanges halted before the answer (the tree's bound on
    /// the wait ran out, or the mission ended): sent, never answered.
    #[serde(default)]
    pub decision_halted: u32,
    /// Answers that came from structured-output (JSON Schema) requests.
    #[serde(default)]
    pub structured_answers: u32,
    /// Latency of the exchanges that sent a request, median, ms.
    #[serde(default)]
    pub latency_p50_ms: Option<f64>,
    /// Latency, 95th percentile (nearest rank), ms.
    #[serde(default)]
    pub latency_p95_ms: Option<f64>,
    /// Whose order counts were used (the last order exchange).
    #[serde(default)]
    pub order_source: Option<String>,
    /// Why the model's order counts were not used, if they were not.
    #[serde(default)]
    pub order_disagreement: Option<String>,
    /// Latencies kept for the percentiles (the first [`MAX_LATENCIES`]).
    #[serde(skip)]
    latencies_ms: Vec<f64>,
}

/// Latencies kept for the summary's percentiles.
pub const MAX_LATENCIES: usize = 100_000;

/// The nearest-rank percentile `p` (0..=100) of `v`.
fn percentile(v: &[f64], p: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let rank = ((p / 100.0) * s.len() as f64).ceil().max(1.0) as usize;
    s.get(rank.min(s.len()) - 1).copied()
}

impl LlmSummary {
    /// The latency of each exchange that sent a request, in log order, ms
    /// (the first [`MAX_LATENCIES`]): what the percentiles are taken over,
    /// kept so that figures over many runs pool exchanges, not medians.
    pub fn latencies_ms(&self) -> &[f64] {
        &self.latencies_ms
    }

    /// Counts one record.
    pub fn add(&mut self, r: &LlmLogRecord) {
        self.exchanges += 1;
        if r.attempts > 0 {
            self.calls += 1;
        }
        self.http_attempts += r.attempts;
        match r.purpose {
            Purpose::Order => self.order_exchanges += 1,
            Purpose::Decision => self.decision_exchanges += 1,
        }
        if r.valid && !r.fallback_used {
            self.valid += 1;
        }
        if r.fallback_used {
            self.fallbacks += 1;
        }
        if let Some(k) = r.fault {
            *self.faults.entry(k).or_insert(0) += 1;
        }
        if r.valid && r.rule_answer.is_some() {
            self.compared += 1;
            if r.agrees {
                self.agreements += 1;
            }
        }
        self.agreement_rate =
            (self.compared > 0).then(|| f64::from(self.agreements) / f64::from(self.compared));
        if r.purpose == Purpose::Decision && r.attempts > 0 {
            self.decision_calls += 1;
            if r.valid && !r.fallback_used {
                self.decision_valid += 1;
            }
            self.decision_valid_rate =
                Some(f64::from(self.decision_valid) / f64::from(self.decision_calls));
        }
        if r.purpose == Purpose::Decision && r.fault == Some(FaultKind::Cancelled) {
            self.decision_halted += 1;
        }
        if r.purpose == Purpose::Decision && r.valid && r.rule_answer.is_some() {
            self.decision_compared += 1;
            if r.agrees {
                self.decision_agreements += 1;
            }
        }
        if r.valid && r.structured {
            self.structured_answers += 1;
        }
        if let (Some(ms), true) = (r.latency_ms, r.attempts > 0) {
            if self.latencies_ms.len() < MAX_LATENCIES {
                self.latencies_ms.push(ms);
                self.latency_p50_ms = percentile(&self.latencies_ms, 50.0);
                self.latency_p95_ms = percentile(&self.latencies_ms, 95.0);
            }
        }
        if r.purpose == Purpose::Order && r.order_source.is_some() {
            self.order_source = r.order_source.clone();
            self.order_disagreement = r.order_disagreement.clone();
        }
    }
}

/// Errors opening or writing the log file.
#[derive(Debug, thiserror::Error)]
pub enum LlmLogError {
    #[error("LLM log: {0}")]
    File(#[from] crate::files::FileError),
}

/// Records kept in memory by default (the file keeps every one).
pub const DEFAULT_MEMORY_RECORDS: usize = 256;

/// The LLM log of one run: appends each record to `llm_log.jsonl` (one
/// `write` per line, so a killed run leaves whole lines; through the run's
/// writer thread once [`LlmLog::queued`], so a tick that records an answer
/// never waits on the disk) and keeps the
/// summary and the latest records in memory — at most
/// [`DEFAULT_MEMORY_RECORDS`] (or the capacity given), so a long run's memory
/// stays flat; the summary counts every record.
#[derive(Debug)]
pub struct LlmLog {
    file: Option<JsonlWriter>,
    records: VecDeque<LlmLogRecord>,
    capacity: usize,
    /// Records dropped from memory (still in the file, still counted).
    dropped: u64,
    summary: LlmSummary,
    /// The first write error, kept so a failing disk does not stop the robot.
    write_error: Option<String>,
}

impl Default for LlmLog {
    fn default() -> LlmLog {
        LlmLog {
            file: None,
            records: VecDeque::new(),
            capacity: DEFAULT_MEMORY_RECORDS,
            dropped: 0,
            summary: LlmSummary::default(),
            write_error: None,
        }
    }
}

/// The log, shared by the order and decision leaves of a run.
pub type SharedLlmLog = Arc<Mutex<LlmLog>>;

impl LlmLog {
    /// A log kept in memory only.
    pub fn memory() -> LlmLog {
        LlmLog::default()
    }

    /// A log appending to `path` (created if missing).
    pub fn create(path: &Path) -> Result<LlmLog, LlmLogError> {
        Ok(LlmLog {
            file: Some(JsonlWriter::open_append(path)?),
            ..LlmLog::default()
        })
    }

    /// From now on records go to the file through `queue` (in order, whole
    /// lines; a failed write is reported by the queue, in the run's
    /// `io_errors`).
    pub fn queued(mut self, queue: &FileQueue) -> Result<LlmLog, LlmLogError> {
        if let Some(w) = self.file.take() {
            self.file = Some(w.queued(queue)?);
        }
        Ok(self)
    }

    /// The file the log appends to, if any.
    pub fn path(&self) -> Option<&Path> {
        self.file.as_ref().map(JsonlWriter::path)
    }

    /// The same log keeping at most `n` records in memory (at least 1).
    pub fn with_memory_capacity(mut self, n: usize) -> LlmLog {
        self.capacity = n.max(1);
        while self.records.len() > self.capacity {
            self.records.pop_front();
            self.dropped += 1;
        }
        self
    }

    /// Wraps the log for sharing between leaves.
    pub fn shared(self) -> SharedLlmLog {
        Arc::new(Mutex::new(self))
    }

    /// Appends one record (and counts it).
    pub fn append(&mut self, record: LlmLogRecord) {
        if let Some(w) = &mut self.file {
            if let Err(e) = w.append(&record) {
                self.write_error.get_or_insert_with(|| e.to_string());
            }
        }
        self.summary.add(&record);
        if self.records.len() >= self.capacity {
            self.records.pop_front();
            self.dropped += 1;
        }
        self.records.push_back(record);
    }

    /// The latest records, oldest first (at most the memory capacity; the
    /// file has them all).
    pub fn records(&self) -> &VecDeque<LlmLogRecord> {
        &self.records
    }

    /// Records no longer kept in memory.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// The counters so far.
    pub fn summary(&self) -> &LlmSummary {
        &self.summary
    }

    /// The first write error, if any line could not be written.
    pub fn write_error(&self) -> Option<&str> {
        self.write_error.as_deref()
    }
}

/// Appends to a shared log; a poisoned lock (a panicking leaf elsewhere)
/// still records.
pub(crate) fn append_shared(log: &SharedLlmLog, record: LlmLogRecord) {
    match log.lock() {
        Ok(mut l) => l.append(record),
        Err(p) => p.into_inner().append(record),
    }
}

/// Cuts long text for the log at a char boundary.
pub(crate) fn truncate(s: &str, max_chars: usize) -> String {
    match s.char_indices().nth(max_chars) {
        Some((i, _)) => format!("{}…", &s[..i]),
        None => s.to_owned(),
    }
}
