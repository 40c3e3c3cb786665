//! Issue 9 item 16: the in-memory LLM log is bounded; a base URL's query
//! string (`?api-version=`) reaches the server; `Retry-After` given as an
//! HTTP date is honoured. (The blocking `decide` is gone: see the
//! `compile_fail` examples on `LlmPolicy`.)

use canopy_nodes::llm::client::parse_retry_after_at;
use canopy_nodes::llm::log::DEFAULT_MEMORY_RECORDS;
use canopy_nodes::llm::{
    ChatMessage, ChatRequest, LlmClient, LlmConfig, LlmLog, LlmLogRecord, LlmSettings, Purpose,
};
use canopy_testkit::{ChatServer, Reply};
use std::task::Poll;
use std::time::{Duration, Instant, SystemTime};

fn record(i: usize) -> LlmLogRecord {
    LlmLogRecord {
        time_s: i as f64,
        wall_unix: Some(1.0),
        purpose: Purpose::Decision,
        junction: Some(format!("junction_{i}")),
        model: "m".into(),
        endpoint: "http://h/v1/chat/completions".into(),
        prompt_chars: 3000,
        prompt_sha256: "0".repeat(64),
        latency_ms: Some(i as f64),
        attempts: 1,
        http_status: Some(200),
        raw_reply: Some("x".repeat(500)),
        parsed: None,
        valid: true,
        fault: None,
        fault_detail: None,
        fallback_used: false,
        rule_answer: Some("left---continue".into()),
        answer: Some("left---continue".into()),
        agrees: true,
        structured: true,
        order_source: None,
        order_disagreement: None,
        suggestion: None,
        followed_suggestion: None,
    }
}

#[test]
fn the_in_memory_log_keeps_the_latest_records_and_counts_them_all() {
    let mut log = LlmLog::memory();
    for i in 0..10_000 {
        log.append(record(i));
    }
    assert_eq!(log.records().len(), DEFAULT_MEMORY_RECORDS);
    assert_eq!(log.dropped(), (10_000 - DEFAULT_MEMORY_RECORDS) as u64);
    // The newest are kept, oldest first.
    assert_eq!(log.records().back().map(|r| r.time_s), Some(9_999.0));
    assert_eq!(
        log.records().front().map(|r| r.time_s),
        Some((10_000 - DEFAULT_MEMORY_RECORDS) as f64)
    );
    // The summary still counts every record.
    let s = log.summary();
    assert_eq!(s.exchanges, 10_000);
    assert_eq!(s.decision_calls, 10_000);
    assert_eq!(s.latency_p50_ms, Some(4_999.0));
    assert_eq!(s.latency_p95_ms, Some(9_499.0));

    let mut small = LlmLog::memory().with_memory_capacity(3);
    for i in 0..5 {
        small.append(record(i));
    }
    assert_eq!(small.records().len(), 3);
    assert_eq!(small.summary().exchanges, 5);
}

#[test]
fn the_file_log_keeps_every_record_while_memory_stays_bounded() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("llm_log.jsonl");
    let mut log = LlmLog::create(&path).unwrap().with_memory_capacity(10);
    for i in 0..500 {
        log.append(record(i));
    }
    assert_eq!(log.records().len(), 10);
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(text.lines().count(), 500);
}

#[test]
fn a_queued_log_writes_every_record_in_order_through_the_writer_thread() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("llm_log.jsonl");
    let queue = canopy_nodes::files::FileQueue::start().unwrap();
    let mut log = LlmLog::create(&path).unwrap().queued(&queue).unwrap();
    assert_eq!(log.path(), Some(path.as_path()));
    for i in 0..50 {
        log.append(record(i));
    }
    queue.flush();
    let text = std::fs::read_to_string(&path).unwrap();
    let times: Vec<f64> = text
        .lines()
        .map(|l| serde_json::from_str::<LlmLogRecord>(l).unwrap().time_s)
        .collect();
    assert_eq!(times, (0..50).map(|i| i as f64).collect::<Vec<_>>());
    assert!(log.write_error().is_none());
    assert!(queue.take_errors().is_empty());
}

fn wait(client: &LlmClient, t: &canopy_nodes::llm::Ticket) -> canopy_nodes::llm::Exchange {
    let start = Instant::now();
    loop {
        if let Poll::Ready(ex) = client.poll(t) {
            return ex;
        }
        assert!(start.elapsed() < Duration::from_secs(20), "never finished");
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn request() -> ChatRequest {
    ChatRequest {
        messages: vec![ChatMessage::system("s"), ChatMessage::user("u")],
        max_tokens: 8,
        response_format: None,
    }
}

#[test]
fn a_query_string_in_the_base_url_reaches_the_server() {
    let server = ChatServer::scripted(vec![Reply::content("2|||5")]);
    let url = format!("{}?api-version=2024-06-01", server.base_url());
    let cfg = LlmConfig::build(&url, "m", None, &LlmSettings::default()).unwrap();
    assert_eq!(
        cfg.endpoint(),
        format!(
            "{}/chat/completions?api-version=2024-06-01",
            server.base_url()
        )
    );
    let client = LlmClient::new(cfg).unwrap();
    let t = client.start(request());
    let ex = wait(&client, &t);
    assert_eq!(ex.content.as_deref(), Ok("2|||5"));
    let reqs = server.requests();
    assert_eq!(reqs.len(), 1);
    assert_eq!(reqs[0].path, "/v1/chat/completions");
    assert_eq!(reqs[0].query.as_deref(), Some("api-version=2024-06-01"));

    // A pasted full endpoint keeps its query too; secret-looking values are
    // not shown in logs.
    let cfg = LlmConfig::build(
        "https://x.example/openai/deployments/d/chat/completions?api-version=1&api_key=SECRET",
        "m",
        None,
        &LlmSettings::default(),
    )
    .unwrap();
    assert_eq!(cfg.base_url, "https://x.example/openai/deployments/d");
    assert_eq!(
        cfg.endpoint(),
        "https://x.example/openai/deployments/d/chat/completions?api-version=1&api_key=SECRET"
    );
    let shown = cfg.endpoint_for_log();
    assert!(!shown.contains("SECRET"), "{shown}");
    assert!(shown.contains("api-version=1"), "{shown}");
}

#[test]
fn retry_after_as_an_http_date_is_the_wait_until_then() {
    let at = httpdate::parse_http_date("Wed, 21 Oct 2015 07:28:00 GMT").unwrap();
    let now = at - Duration::from_secs(3);
    assert_eq!(
        parse_retry_after_at("Wed, 21 Oct 2015 07:28:00 GMT", now),
        Some(Duration::from_secs(3))
    );
    // The two obsolete HTTP-date forms.
    assert_eq!(
        parse_retry_after_at("Wednesday, 21-Oct-15 07:28:00 GMT", now),
        Some(Duration::from_secs(3))
    );
    assert_eq!(
        parse_retry_after_at("Wed Oct 21 07:28:00 2015", now),
        Some(Duration::from_secs(3))
    );
    // A date in the past: retry now.
    assert_eq!(
        parse_retry_after_at("Wed, 21 Oct 2015 07:28:00 GMT", at + Duration::from_secs(9)),
        Some(Duration::ZERO)
    );
    assert_eq!(
        parse_retry_after_at(" 2.5 ", now),
        Some(Duration::from_millis(2500))
    );
    assert_eq!(parse_retry_after_at("soon", now), None);
    assert_eq!(parse_retry_after_at("-1", now), None);
}

#[test]
fn a_rate_limit_with_an_http_date_waits_until_that_date() {
    // The date is two whole seconds ahead (HTTP dates have 1 s resolution),
    // the backoff would be 10 ms: a retry before one second means the date
    // was ignored.
    let when = SystemTime::now() + Duration::from_secs(2);
    let server = ChatServer::scripted(vec![
        Reply::RateLimited {
            retry_after: httpdate::fmt_http_date(when),
        },
        Reply::content("ok"),
    ]);
    let s = LlmSettings {
        max_retries: Some(1),
        backoff_base_s: Some(0.01),
        backoff_cap_s: Some(0.01),
        retry_after_cap_s: Some(5.0),
        deadline_s: Some(10.0),
        ..LlmSettings::default()
    };
    let cfg = LlmConfig::build(&server.base_url(), "m", None, &s).unwrap();
    let client = LlmClient::new(cfg).unwrap();
    let start = Instant::now();
    let t = client.start(request());
    let ex = wait(&client, &t);
    assert_eq!(ex.content.as_deref(), Ok("ok"));
    assert_eq!(ex.attempts, 2);
    assert!(
        start.elapsed() >= Duration::from_millis(1000),
        "retried after {:?}",
        start.elapsed()
    );
}
