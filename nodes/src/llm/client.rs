//! A non-blocking client for the OpenAI-compatible Chat Completions API
//! (`POST {base}/chat/completions`), as served by OpenAI, Ollama, vLLM and
//! llama.cpp's server.
//!
//! Requests run on a tokio runtime owned by the client (one worker thread,
//! `canopy-llm`), never on the tick thread: [`LlmClient::start`] queues an
//! exchange and returns a [`Ticket`]; [`LlmClient::poll`] never blocks;
//! [`LlmClient::cancel`] aborts the task, which drops its connection.
//!
//! An exchange is bounded in time twice: each HTTP attempt has a connect
//! timeout and a total timeout, and the whole exchange (retries and
//! backoff included) has the configured deadline, enforced on the worker,
//! after which the outcome is a [`FaultKind::Deadline`] fault. Attempts are
//! retried, with exponential backoff, on 429 (honouring `Retry-After` up to
//! a cap), 5xx, timeouts and transport errors; never when the remaining
//! time could not cover the wait. `Retry-After` may be seconds or an
//! HTTP date.
//!
//! **Structured output, detected once per client.** A request may carry a
//! `response_format` (a JSON Schema). The first time a server answers such a
//! request with 400, 415, 422 or 501, the client sends the same messages
//! without it; when that succeeds it remembers that the endpoint has no
//! structured output ([`StructuredOutput::Unsupported`]) and sends later
//! requests in text mode directly. Callers parse both forms (see
//! [`Exchange::structured`]).

use super::config::LlmConfig;
use super::log::{truncate, Fault, FaultKind, LlmLogRecord, Purpose};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::HashMap;
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::task::Poll;
use std::time::{Duration, SystemTime, UNIX_EPOCH};
use tokio::sync::oneshot;
use tokio::task::JoinHandle;

/// Largest response body accepted (a chat completion is a few KB).
const MAX_BODY_BYTES: usize = 1 << 20;
/// Longest raw text kept for the log.
const MAX_RAW_CHARS: usize = 2000;

/// One chat message.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChatMessage {
    pub role: String,
    pub content: String,
}

impl ChatMessage {
    pub fn system(content: impl Into<String>) -> ChatMessage {
        ChatMessage {
            role: "system".into(),
            content: content.into(),
        }
    }

    pub fn user(content: impl Into<String>) -> ChatMessage {
        ChatMessage {
            role: "user".into(),
            content: content.into(),
        }
    }
}

/// What to ask; the client adds the model and temperature.
#[derive(Clone, Debug, PartialEq)]
pub struct ChatRequest {
    pub messages: Vec<ChatMessage>,
    pub max_tokens: u32,
    /// `response_format`, e.g. `{"type": "json_schema", "json_schema": {...}}`.
    pub response_format: Option<Value>,
}

/// The request body as sent.
#[derive(Serialize)]
struct WireRequest<'a> {
    model: &'a str,
    messages: &'a [ChatMessage],
    temperature: f64,
    max_tokens: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    response_format: Option<&'a Value>,
    stream: bool,
}

/// The parts of a `chat.completion` we read.
#[derive(Deserialize)]
struct WireResponse {
    choices: Vec<WireChoice>,
}

#[derive(Deserialize)]
struct WireChoice {
    message: WireMessage,
}

#[derive(Deserialize)]
struct WireMessage {
    content: Option<String>,
}

/// How an exchange ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Exchange {
    /// The reply text (`choices[0].message.content`), or why there is none.
    pub content: Result<String, Fault>,
    /// The reply text or error body, truncated, for the log.
    pub raw: Option<String>,
    /// Status of the last HTTP response; `None` when none arrived.
    pub http_status: Option<u16>,
    /// HTTP attempts made.
    pub attempts: u32,
    /// From `start` to the end of the exchange (measured on the worker).
    pub latency: Duration,
    /// Wall-clock start, Unix seconds.
    pub started_unix: Option<f64>,
    /// The answer came from a request that carried `response_format`.
    pub structured: bool,
}

/// The request half of a pending exchange (a decision, an order): the
/// client, the request in flight, and the outcome once it is known, which
/// every later poll answers again.
#[derive(Debug)]
pub(crate) struct Flight<T> {
    pub(crate) client: Option<Arc<LlmClient>>,
    pub(crate) ticket: Option<Ticket>,
    pub(crate) done: Option<T>,
}

impl<T: Clone> Flight<T> {
    /// Nothing asked yet.
    pub(crate) fn new(client: Option<Arc<LlmClient>>) -> Self {
        Flight {
            client,
            ticket: None,
            done: None,
        }
    }

    /// The exchange, once it ended; `Pending` while the request runs and
    /// once the outcome is known (nothing is polled then).
    pub(crate) fn poll(&mut self) -> Poll<Exchange> {
        if self.done.is_some() {
            return Poll::Pending;
        }
        LlmClient::poll_slot(self.client.as_deref(), &mut self.ticket)
    }

    /// The outcome, once known; never blocks.
    pub(crate) fn outcome(&self) -> Poll<T> {
        self.done.clone().map_or(Poll::Pending, Poll::Ready)
    }

    /// Aborts the request in flight; false when the outcome was already
    /// known (nothing to cancel, nothing to log).
    pub(crate) fn cancel(&mut self) -> bool {
        if self.done.is_some() {
            return false;
        }
        LlmClient::cancel_slot(self.client.as_deref(), &mut self.ticket);
        true
    }

    /// The log record's fields that come from the exchange, the client and
    /// the prompt's digest; those of the answer are left empty for the
    /// caller.
    pub(crate) fn record(
        &self,
        ex: &Exchange,
        time_s: f64,
        purpose: Purpose,
        (prompt_chars, prompt_sha256): (usize, String),
    ) -> LlmLogRecord {
        let (model, endpoint) = match &self.client {
            Some(c) => (c.config().model.clone(), c.config().endpoint_for_log()),
            None => (String::new(), String::new()),
        };
        LlmLogRecord {
            time_s,
            wall_unix: ex.started_unix,
            purpose,
            junction: None,
            model,
            endpoint,
            prompt_chars,
            prompt_sha256,
            latency_ms: ex.started_unix.map(|_| ex.latency.as_secs_f64() * 1000.0),
            attempts: ex.attempts,
            http_status: ex.http_status,
            raw_reply: ex.raw.clone(),
            parsed: None,
            valid: false,
            fault: None,
            fault_detail: None,
            fallback_used: false,
            rule_answer: None,
            answer: None,
            agrees: false,
            suggestion: None,
            followed_suggestion: None,
            structured: ex.structured,
            order_source: None,
            order_disagreement: None,
        }
    }
}

impl Exchange {
    /// An exchange that never happened (no endpoint, cancelled).
    pub fn without_request(fault: Fault) -> Exchange {
        Exchange {
            content: Err(fault),
            raw: None,
            http_status: None,
            attempts: 0,
            latency: Duration::ZERO,
            started_unix: None,
            structured: false,
        }
    }
}

/// What the client knows of the endpoint's structured output
/// (`response_format` with a JSON Schema).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StructuredOutput {
    /// Not tried yet.
    Unknown,
    /// A request with `response_format` was answered.
    Supported,
    /// The server rejected `response_format` and answered without it:
    /// requests go in text mode.
    Unsupported,
}

impl StructuredOutput {
    fn from_u8(v: u8) -> StructuredOutput {
        match v {
            1 => StructuredOutput::Supported,
            2 => StructuredOutput::Unsupported,
            _ => StructuredOutput::Unknown,
        }
    }

    fn as_u8(self) -> u8 {
        match self {
            StructuredOutput::Unknown => 0,
            StructuredOutput::Supported => 1,
            StructuredOutput::Unsupported => 2,
        }
    }
}

/// A handle on a started exchange.
#[derive(Debug, PartialEq, Eq, Hash)]
pub struct Ticket(u64);

/// Errors building the client.
#[derive(Debug, thiserror::Error)]
pub enum LlmClientError {
    #[error("cannot start the LLM worker runtime: {0}")]
    Runtime(#[source] std::io::Error),
    #[error("cannot build the HTTP client: {0}")]
    Http(String),
}

struct Pending {
    rx: oneshot::Receiver<Exchange>,
    /// `None` only when the client was already shut down.
    task: Option<JoinHandle<()>>,
}

/// The chat client; share it (`Arc<LlmClient>`) between the leaves of a run.
pub struct LlmClient {
    cfg: Arc<LlmConfig>,
    http: reqwest::Client,
    rt: Option<tokio::runtime::Runtime>,
    pending: Mutex<(u64, HashMap<u64, Pending>)>,
    /// [`StructuredOutput`] as a u8, shared with the worker's tasks.
    structured: Arc<AtomicU8>,
}

impl std::fmt::Debug for LlmClient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LlmClient")
            .field("config", &self.cfg)
            .finish_non_exhaustive()
    }
}

impl LlmClient {
    /// Builds the client and its worker thread.
    pub fn new(cfg: LlmConfig) -> Result<LlmClient, LlmClientError> {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("canopy-llm")
            .enable_io()
            .enable_time()
            .build()
            .map_err(LlmClientError::Runtime)?;
        let http = reqwest::Client::builder()
            .connect_timeout(cfg.connect_timeout)
            .user_agent(concat!("canopy/", env!("CARGO_PKG_VERSION")))
            .build()
            .map_err(|e| LlmClientError::Http(e.without_url().to_string()))?;
        Ok(LlmClient {
            cfg: Arc::new(cfg),
            http,
            rt: Some(rt),
            pending: Mutex::new((0, HashMap::new())),
            structured: Arc::new(AtomicU8::new(StructuredOutput::Unknown.as_u8())),
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &LlmConfig {
        &self.cfg
    }

    /// What the client learned of the endpoint's structured output.
    pub fn structured_output(&self) -> StructuredOutput {
        StructuredOutput::from_u8(self.structured.load(Ordering::Relaxed))
    }

    /// Starts an exchange on the worker; returns at once.
    pub fn start(&self, req: ChatRequest) -> Ticket {
        let (tx, rx) = oneshot::channel();
        let cfg = self.cfg.clone();
        let http = self.http.clone();
        let structured = self.structured.clone();
        let mut guard = lock(&self.pending);
        let (next, map) = &mut *guard;
        let id = *next;
        *next += 1;
        let Some(rt) = &self.rt else {
            // Only during drop; answer with a fault rather than panic.
            let _ = tx.send(Exchange::without_request(Fault::new(
                FaultKind::Cancelled,
                "client shut down",
            )));
            map.insert(id, Pending { rx, task: None });
            return Ticket(id);
        };
        let task = rt.spawn(async move {
            let ex = run_exchange(&http, &cfg, &req, &structured).await;
            let _ = tx.send(ex);
        });
        map.insert(
            id,
            Pending {
                rx,
                task: Some(task),
            },
        );
        Ticket(id)
    }

    /// The outcome, once there is one. Never blocks. After `Ready` the
    /// ticket is spent; polling it again gives a `Cancelled` fault.
    pub fn poll(&self, ticket: &Ticket) -> Poll<Exchange> {
        let mut guard = lock(&self.pending);
        let map = &mut guard.1;
        let Some(p) = map.get_mut(&ticket.0) else {
            return Poll::Ready(Exchange::without_request(Fault::new(
                FaultKind::Cancelled,
                "unknown or spent ticket",
            )));
        };
        match p.rx.try_recv() {
            Ok(ex) => {
                map.remove(&ticket.0);
                Poll::Ready(ex)
            }
            Err(oneshot::error::TryRecvError::Empty) => Poll::Pending,
            Err(oneshot::error::TryRecvError::Closed) => {
                map.remove(&ticket.0);
                Poll::Ready(Exchange::without_request(Fault::new(
                    FaultKind::Cancelled,
                    "the worker task ended without an answer",
                )))
            }
        }
    }

    /// Aborts the exchange (its connection is dropped) and forgets it.
    pub fn cancel(&self, ticket: Ticket) {
        if let Some(t) = lock(&self.pending).1.remove(&ticket.0).and_then(|p| p.task) {
            t.abort();
        }
    }

    /// Polls the request in `ticket` (if any) on `client` (if any): a
    /// request answered clears the ticket; no request in flight answers at
    /// once with a `Cancelled` fault (unreachable by construction in the
    /// pending decisions and orders; answer rather than hang).
    pub(crate) fn poll_slot(
        client: Option<&LlmClient>,
        ticket: &mut Option<Ticket>,
    ) -> Poll<Exchange> {
        let (Some(c), Some(t)) = (client, ticket.as_ref()) else {
            return Poll::Ready(Exchange::without_request(Fault::new(
                FaultKind::Cancelled,
                "no request in flight",
            )));
        };
        let polled = c.poll(t);
        if polled.is_ready() {
            *ticket = None;
        }
        polled
    }

    /// Aborts the request in `ticket`, if any, and clears it.
    pub(crate) fn cancel_slot(client: Option<&LlmClient>, ticket: &mut Option<Ticket>) {
        if let (Some(c), Some(t)) = (client, ticket.take()) {
            c.cancel(t);
        }
    }

    /// Some exchange is still running (not merely waiting to be polled).
    /// The mission runner keeps simulated time from outrunning wall time
    /// while this holds.
    pub fn in_flight(&self) -> bool {
        lock(&self.pending)
            .1
            .values()
            .any(|p| p.task.as_ref().is_some_and(|t| !t.is_finished()))
    }
}

impl Drop for LlmClient {
    fn drop(&mut self) {
        for t in lock(&self.pending).1.drain().filter_map(|(_, p)| p.task) {
            t.abort();
        }
        if let Some(rt) = self.rt.take() {
            rt.shutdown_background();
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// What the attempts learned, kept outside the deadline-bounded future so
/// a deadline fault still reports the attempts and the last status.
#[derive(Default)]
struct Progress {
    attempts: u32,
    http_status: Option<u16>,
    raw: Option<String>,
    last_fault: Option<Fault>,
    /// The last attempt carried `response_format`.
    structured: bool,
}

async fn run_exchange(
    http: &reqwest::Client,
    cfg: &LlmConfig,
    req: &ChatRequest,
    structured: &AtomicU8,
) -> Exchange {
    let started_unix = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .ok()
        .map(|d| d.as_secs_f64());
    let start = tokio::time::Instant::now();
    let deadline = start + cfg.deadline;
    let mut progress = Progress::default();
    let result = tokio::time::timeout_at(
        deadline,
        attempts(http, cfg, req, deadline, structured, &mut progress),
    )
    .await;
    let content = match result {
        Ok(r) => r,
        Err(_) => Err(Fault::new(
            FaultKind::Deadline,
            format!(
                "no answer within the {:.3} s deadline after {} attempt(s){}",
                cfg.deadline.as_secs_f64(),
                progress.attempts,
                progress
                    .last_fault
                    .as_ref()
                    .map(|f| format!(" (last: {f})"))
                    .unwrap_or_default()
            ),
        )),
    };
    Exchange {
        content,
        raw: progress.raw,
        http_status: progress.http_status,
        attempts: progress.attempts,
        latency: start.elapsed(),
        started_unix,
        structured: progress.structured,
    }
}

async fn attempts(
    http: &reqwest::Client,
    cfg: &LlmConfig,
    req: &ChatRequest,
    deadline: tokio::time::Instant,
    structured: &AtomicU8,
    progress: &mut Progress,
) -> Result<String, Fault> {
    let encode = |with_format: bool| {
        let body = WireRequest {
            model: &cfg.model,
            messages: &req.messages,
            temperature: cfg.temperature,
            max_tokens: req.max_tokens,
            response_format: req.response_format.as_ref().filter(|_| with_format),
            stream: false,
        };
        serde_json::to_vec(&body)
            .map_err(|e| Fault::new(FaultKind::Transport, format!("cannot encode request: {e}")))
    };
    let state = || StructuredOutput::from_u8(structured.load(Ordering::Relaxed));
    let mut with_format = req.response_format.is_some()
        && cfg.structured_output
        && state() != StructuredOutput::Unsupported;
    let mut body = encode(with_format)?;
    // Set while the text-mode retry after a rejected `response_format` runs.
    let mut probing = false;
    let mut attempt = 0u32;
    loop {
        progress.attempts += 1;
        progress.structured = with_format;
        let out = attempt_once(http, cfg, &body, progress).await;
        let (fault, retry_after) = match out {
            Ok(content) => {
                if with_format {
                    structured.store(StructuredOutput::Supported.as_u8(), Ordering::Relaxed);
                } else if probing {
                    structured.store(StructuredOutput::Unsupported.as_u8(), Ordering::Relaxed);
                }
                return Ok(content);
            }
            Err(x) => x,
        };
        progress.last_fault = Some(fault.clone());
        if with_format
            && rejects_format(progress.http_status)
            && state() != StructuredOutput::Supported
        {
            // Perhaps the server has no structured output: the same
            // messages in text mode, once, right away.
            with_format = false;
            probing = true;
            body = encode(false)?;
            continue;
        }
        if !retryable(&fault, progress.http_status) || attempt >= cfg.max_retries {
            return Err(fault);
        }
        let wait = match retry_after {
            Some(ra) => ra.min(cfg.retry_after_cap),
            None => cfg.backoff(attempt),
        };
        // A wait that ends at or past the deadline only delays the fallback.
        if tokio::time::Instant::now() + wait >= deadline {
            return Err(fault);
        }
        tokio::time::sleep(wait).await;
        attempt += 1;
    }
}

/// Statuses with which servers refuse a request field they do not know.
fn rejects_format(status: Option<u16>) -> bool {
    matches!(status, Some(400 | 415 | 422 | 501))
}

fn retryable(f: &Fault, status: Option<u16>) -> bool {
    match f.kind {
        FaultKind::RateLimited
        | FaultKind::Timeout
        | FaultKind::Connect
        | FaultKind::Transport
        | FaultKind::ClosedMidResponse => true,
        FaultKind::HttpStatus => status.is_some_and(|s| s >= 500),
        _ => false,
    }
}

/// One HTTP attempt. On failure: the fault and the server's `Retry-After`.
async fn attempt_once(
    http: &reqwest::Client,
    cfg: &LlmConfig,
    body: &[u8],
    progress: &mut Progress,
) -> Result<String, (Fault, Option<Duration>)> {
    let mut rb = http
        .post(cfg.endpoint())
        .timeout(cfg.request_timeout)
        .header(reqwest::header::CONTENT_TYPE, "application/json")
        .header(reqwest::header::ACCEPT, "application/json")
        .body(body.to_vec());
    if let Some(key) = &cfg.api_key {
        if let Ok(mut v) =
            reqwest::header::HeaderValue::from_str(&format!("Bearer {}", key.expose()))
        {
            v.set_sensitive(true);
            rb = rb.header(reqwest::header::AUTHORIZATION, v);
        }
    }
    let mut resp = rb.send().await.map_err(|e| (send_fault(&e), None))?;
    let status = resp.status().as_u16();
    progress.http_status = Some(status);
    let retry_after = resp
        .headers()
        .get(reqwest::header::RETRY_AFTER)
        .and_then(|v| v.to_str().ok())
        .and_then(parse_retry_after);
    let mut bytes = Vec::new();
    loop {
        match resp.chunk().await {
            Ok(Some(c)) => {
                if bytes.len() + c.len() > MAX_BODY_BYTES {
                    return Err((
                        Fault::new(
                            FaultKind::BadResponse,
                            format!("response body over {MAX_BODY_BYTES} bytes"),
                        ),
                        None,
                    ));
                }
                bytes.extend_from_slice(&c);
            }
            Ok(None) => break,
            Err(e) => {
                let kind = if e.is_timeout() {
                    FaultKind::Timeout
                } else {
                    FaultKind::ClosedMidResponse
                };
                return Err((
                    Fault::new(kind, format!("reading the body: {}", error_text(&e))),
                    None,
                ));
            }
        }
    }
    let text = String::from_utf8_lossy(&bytes).into_owned();
    progress.raw = Some(truncate(&text, MAX_RAW_CHARS));
    if status == 429 {
        return Err((
            Fault::new(FaultKind::RateLimited, "HTTP 429 Too Many Requests"),
            retry_after,
        ));
    }
    if !(200..300).contains(&status) {
        return Err((
            Fault::new(FaultKind::HttpStatus, format!("HTTP {status}")),
            retry_after,
        ));
    }
    let parsed: WireResponse = serde_json::from_str(&text).map_err(|e| {
        (
            Fault::new(
                FaultKind::BadResponse,
                format!("not a chat completion: {e}"),
            ),
            None,
        )
    })?;
    let Some(first) = parsed.choices.into_iter().next() else {
        return Err((
            Fault::new(FaultKind::EmptyChoices, "`choices` is empty"),
            None,
        ));
    };
    let Some(content) = first.message.content else {
        return Err((
            Fault::new(
                FaultKind::BadResponse,
                "`choices[0].message.content` is missing or null",
            ),
            None,
        ));
    };
    progress.raw = Some(truncate(&content, MAX_RAW_CHARS));
    Ok(content)
}

fn send_fault(e: &reqwest::Error) -> Fault {
    let kind = if e.is_timeout() {
        FaultKind::Timeout
    } else if e.is_connect() {
        FaultKind::Connect
    } else {
        FaultKind::Transport
    };
    Fault::new(kind, error_text(e))
}

/// The error and its causes, without the URL.
fn error_text(e: &reqwest::Error) -> String {
    use std::error::Error;
    let mut s = e.to_string();
    let mut src = e.source();
    while let Some(c) = src {
        s.push_str(": ");
        s.push_str(&c.to_string());
        src = c.source();
    }
    // reqwest prints the URL; the endpoint is logged separately anyway, and
    // this keeps any secret-looking URL part out of error text.
    match e.url() {
        Some(u) => s.replace(u.as_str(), "<endpoint>"),
        None => s,
    }
}

/// `Retry-After` as seconds (integer or decimal) or as an HTTP date (the
/// wait until then; zero for a date in the past). Capped at a day; the
/// caller caps it further.
pub(crate) fn parse_retry_after(v: &str) -> Option<Duration> {
    parse_retry_after_at(v, SystemTime::now())
}

/// `parse_retry_after` with the current time given.
pub fn parse_retry_after_at(v: &str, now: SystemTime) -> Option<Duration> {
    let v = v.trim();
    let day = Duration::from_secs(86_400);
    if let Ok(secs) = v.parse::<f64>() {
        return (secs.is_finite() && secs >= 0.0)
            .then(|| Duration::from_secs_f64(secs.min(day.as_secs_f64())));
    }
    let at = httpdate::parse_http_date(v).ok()?;
    Some(at.duration_since(now).unwrap_or(Duration::ZERO).min(day))
}
