//! The chat client against a scripted OpenAI-compatible server on loopback:
//! request shape, retries, timeouts, the deadline, transport faults,
//! cancellation, and configuration (key redaction included).

mod common;

use common::ReplySpec;
use serde::Deserialize;

use canopy_nodes::llm::{
    ApiKey, ChatMessage, ChatRequest, Exchange, FaultKind, LlmClient, LlmConfig, LlmConfigError,
    LlmSettings,
};
use canopy_testkit::{refused_base_url, ChatServer, Reply};
use serde_json::json;
use std::collections::HashMap;
use std::task::Poll;
use std::time::{Duration, Instant};

const KEY: &str = "sk-test-SECRET-0123456789abcdef";

fn settings() -> LlmSettings {
    LlmSettings {
        connect_timeout_s: Some(0.5),
        timeout_s: Some(0.5),
        max_retries: Some(2),
        backoff_base_s: Some(0.01),
        backoff_cap_s: Some(0.05),
        retry_after_cap_s: Some(0.1),
        deadline_s: Some(3.0),
        ..LlmSettings::default()
    }
}

fn config(url: &str, s: &LlmSettings) -> LlmConfig {
    LlmConfig::build(url, "test-model", ApiKey::new(KEY), s).unwrap()
}

fn request() -> ChatRequest {
    ChatRequest {
        messages: vec![ChatMessage::system("sys"), ChatMessage::user("hello")],
        max_tokens: 16,
        response_format: None,
    }
}

/// Polls until ready; the bound only keeps a broken build from hanging.
fn wait(client: &LlmClient, t: &canopy_nodes::llm::Ticket) -> (Exchange, Duration) {
    let start = Instant::now();
    loop {
        if let Poll::Ready(ex) = client.poll(t) {
            return (ex, start.elapsed());
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "exchange never ended"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn exchange(server_url: &str, s: &LlmSettings) -> (Exchange, Duration, LlmConfig) {
    let cfg = config(server_url, s);
    let client = LlmClient::new(cfg.clone()).unwrap();
    let t = client.start(request());
    let (ex, el) = wait(&client, &t);
    (ex, el, cfg)
}

fn fault(ex: &Exchange) -> FaultKind {
    ex.content.as_ref().unwrap_err().kind
}

#[test]
fn valid_reply_and_request_shape() {
    let server = ChatServer::scripted(vec![Reply::content("2|||5")]);
    let cfg = config(&server.base_url(), &settings());
    let client = LlmClient::new(cfg).unwrap();
    let mut req = request();
    req.response_format = Some(
        json!({"type": "json_schema", "json_schema": {"name": "x", "strict": true, "schema": {}}}),
    );
    let t = client.start(req);
    let (ex, _) = wait(&client, &t);
    assert_eq!(ex.content.as_deref(), Ok("2|||5"));
    assert_eq!(ex.http_status, Some(200));
    assert_eq!(ex.attempts, 1);
    assert!(ex.started_unix.is_some());

    let reqs = server.requests();
    assert_eq!(reqs.len(), 1);
    let r = &reqs[0];
    assert_eq!(r.method, "POST");
    assert_eq!(r.path, "/v1/chat/completions");
    assert_eq!(
        r.header("authorization"),
        Some(format!("Bearer {KEY}").as_str())
    );
    assert_eq!(r.header("content-type"), Some("application/json"));
    let body = r.json().unwrap();
    assert_eq!(body["model"], "test-model");
    assert_eq!(body["temperature"], 0.0);
    assert_eq!(body["max_tokens"], 16);
    assert_eq!(body["stream"], false);
    assert_eq!(
        body["messages"][0],
        json!({"role": "system", "content": "sys"})
    );
    assert_eq!(
        body["messages"][1],
        json!({"role": "user", "content": "hello"})
    );
    assert_eq!(body["response_format"]["type"], "json_schema");
    assert_eq!(r.message("user").as_deref(), Some("hello"));
}

#[test]
fn no_key_sends_no_authorization() {
    let server = ChatServer::scripted(vec![Reply::content("ok")]);
    let cfg = LlmConfig::build(&server.base_url(), "m", None, &settings()).unwrap();
    let client = LlmClient::new(cfg).unwrap();
    let t = client.start(request());
    let (ex, _) = wait(&client, &t);
    assert_eq!(ex.content.as_deref(), Ok("ok"));
    assert!(server.requests()[0].header("authorization").is_none());
    assert!(common::first_request_field(&server, "response_format").is_none());
}

/// What a case of `cases/llm_client.yaml` expects of the exchange.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct ExchangeExpect {
    content: Option<String>,
    fault: Option<FaultKind>,
    /// A status, or `none` for no response.
    http_status: Option<serde_yaml::Value>,
    attempts: Option<u32>,
    requests: Option<usize>,
    raw_has: Option<String>,
    #[serde(default)]
    within_deadline: bool,
    #[serde(default)]
    before_deadline: bool,
    under_s: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ExchangeCase {
    name: String,
    #[serde(default)]
    #[allow(dead_code)]
    note: String,
    #[serde(default)]
    replies: Vec<ReplySpec>,
    #[serde(default)]
    settings: LlmSettings,
    #[serde(default)]
    refused: bool,
    expect: ExchangeExpect,
}

common::named!(ExchangeCase);

#[test]
fn exchanges_retry_time_out_and_fault_as_the_case_file_says() {
    let cases: Vec<ExchangeCase> = common::load_cases("llm_client.yaml");
    let n = common::run_cases(&cases, |c| {
        let server = ChatServer::scripted(c.replies.iter().map(ReplySpec::reply).collect());
        let url = if c.refused {
            refused_base_url()
        } else {
            server.base_url()
        };
        let (ex, el, cfg) = exchange(&url, &settings().overlay(&c.settings));
        let e = &c.expect;
        if let Some(want) = &e.content {
            assert_eq!(ex.content.as_deref(), Ok(want.as_str()));
        }
        if let Some(want) = e.fault {
            assert_eq!(fault(&ex), want);
        }
        match &e.http_status {
            None => {}
            Some(serde_yaml::Value::String(s)) if s == "none" => assert_eq!(ex.http_status, None),
            Some(v) => assert_eq!(ex.http_status, v.as_u64().map(|s| s as u16), "http_status"),
        }
        if let Some(want) = e.attempts {
            assert_eq!(ex.attempts, want, "attempts");
        }
        if let Some(want) = e.requests {
            assert_eq!(server.request_count(), want, "requests");
        }
        if let Some(part) = &e.raw_has {
            assert!(
                ex.raw
                    .as_deref()
                    .unwrap_or_default()
                    .contains(part.as_str()),
                "raw {:?}",
                ex.raw
            );
        }
        if e.within_deadline {
            assert!(el < cfg.deadline + Duration::from_secs(2), "took {el:?}");
        }
        if e.before_deadline {
            assert!(el < cfg.deadline, "waited past the deadline: {el:?}");
        }
        if let Some(s) = e.under_s {
            assert!(
                el < Duration::from_secs_f64(s),
                "deadline not enforced: {el:?}"
            );
        }
        Ok(())
    });
    assert_eq!(n, 11, "cases in llm_client.yaml");
}

#[test]
fn empty_choices_and_bad_bodies() {
    let server = ChatServer::scripted(vec![Reply::EmptyChoices]);
    let (ex, _, _) = exchange(&server.base_url(), &settings());
    assert_eq!(fault(&ex), FaultKind::EmptyChoices);
    assert_eq!(ex.attempts, 1, "a well-formed answer is not retried");

    let server = ChatServer::scripted(vec![Reply::Raw {
        status: 200,
        headers: vec![],
        body: "this is not json".into(),
    }]);
    let (ex, _, _) = exchange(&server.base_url(), &settings());
    assert_eq!(fault(&ex), FaultKind::BadResponse);
    assert_eq!(ex.raw.as_deref(), Some("this is not json"));

    let server = ChatServer::scripted(vec![Reply::Raw {
        status: 200,
        headers: vec![],
        body: json!({"choices": [{"message": {"role": "assistant", "content": null}}]}).to_string(),
    }]);
    let (ex, _, _) = exchange(&server.base_url(), &settings());
    assert_eq!(fault(&ex), FaultKind::BadResponse);
}

#[test]
fn cancel_aborts_and_clears_in_flight() {
    let server = ChatServer::scripted(vec![Reply::delayed(
        Duration::from_secs(5),
        Reply::content("2|||5"),
    )]);
    let mut s = settings();
    s.timeout_s = Some(10.0);
    s.deadline_s = Some(10.0);
    let client = LlmClient::new(config(&server.base_url(), &s)).unwrap();
    assert!(!client.in_flight());
    let t = client.start(request());
    assert!(client.in_flight());
    // Wait until the server holds the request, then cancel.
    let start = Instant::now();
    while server.request_count() == 0 {
        assert!(start.elapsed() < Duration::from_secs(10));
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(matches!(client.poll(&t), Poll::Pending));
    client.cancel(t);
    assert!(!client.in_flight());
}

#[test]
fn several_exchanges_run_concurrently() {
    let server = ChatServer::with_handler(|req, _| {
        let user = req.message("user").unwrap_or_default();
        Reply::content(format!("echo {user}"))
    });
    let client = LlmClient::new(config(&server.base_url(), &settings())).unwrap();
    let tickets: Vec<_> = (0..4)
        .map(|i| {
            client.start(ChatRequest {
                messages: vec![ChatMessage::user(format!("n{i}"))],
                max_tokens: 4,
                response_format: None,
            })
        })
        .collect();
    for (i, t) in tickets.iter().enumerate() {
        let (ex, _) = wait(&client, t);
        assert_eq!(ex.content.unwrap(), format!("echo n{i}"));
    }
    assert!(!client.in_flight());
}

fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
    let m: HashMap<String, String> = pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    move |k| m.get(k).cloned()
}

#[test]
fn config_precedence_and_defaults() {
    // No URL anywhere: no endpoint.
    assert_eq!(
        LlmConfig::from_lookup(&LlmSettings::default(), env(&[("OPENAI_API_KEY", KEY)])).unwrap(),
        None
    );
    // Environment only.
    let c = LlmConfig::from_lookup(
        &LlmSettings::default(),
        env(&[
            ("CANOPY_LLM_URL", "http://localhost:11434/v1/"),
            ("CANOPY_LLM_MODEL", "llama3.2"),
            ("OPENAI_API_KEY", KEY),
        ]),
    )
    .unwrap()
    .unwrap();
    assert_eq!(c.base_url, "http://localhost:11434/v1");
    assert_eq!(c.endpoint(), "http://localhost:11434/v1/chat/completions");
    assert_eq!(c.model, "llama3.2");
    assert_eq!(c.api_key, ApiKey::new(KEY));
    assert_eq!(c.temperature, 0.0);
    // Settings (CLI / tree) win over the environment; CANOPY key over OPENAI key.
    let s = LlmSettings {
        url: Some("https://api.example.com/v1/chat/completions".into()),
        model: Some("gpt-x".into()),
        deadline_s: Some(7.5),
        ..LlmSettings::default()
    };
    let c = LlmConfig::from_lookup(
        &s,
        env(&[
            ("CANOPY_LLM_URL", "http://ignored:1/v1"),
            ("CANOPY_LLM_MODEL", "ignored"),
            ("CANOPY_LLM_API_KEY", "canopy-key"),
            ("OPENAI_API_KEY", KEY),
        ]),
    )
    .unwrap()
    .unwrap();
    assert_eq!(c.base_url, "https://api.example.com/v1");
    assert_eq!(c.model, "gpt-x");
    assert_eq!(c.api_key, ApiKey::new("canopy-key"));
    assert_eq!(c.deadline, Duration::from_secs_f64(7.5));
    // Overlay: the later settings win field by field.
    let tree = LlmSettings {
        model: Some("tree-model".into()),
        timeout_s: Some(4.0),
        ..LlmSettings::default()
    };
    let merged = tree.overlay(&s);
    assert_eq!(merged.model.as_deref(), Some("gpt-x"));
    assert_eq!(merged.timeout_s, Some(4.0));
}

#[test]
fn timeouts_for_a_slow_local_model_come_from_the_environment_below_the_settings() {
    let url = ("CANOPY_LLM_URL", "http://127.0.0.1:8080/v1");
    let c = LlmConfig::from_lookup(
        &LlmSettings::default(),
        env(&[
            url,
            ("CANOPY_LLM_TIMEOUT_S", " 120 "),
            ("CANOPY_LLM_DEADLINE_S", "300"),
        ]),
    )
    .unwrap()
    .unwrap();
    assert_eq!(c.request_timeout, Duration::from_secs(120));
    assert_eq!(c.deadline, Duration::from_secs(300));
    // Explicit settings win; unset variables leave the defaults.
    let s = LlmSettings {
        timeout_s: Some(5.0),
        ..LlmSettings::default()
    };
    let c = LlmConfig::from_lookup(&s, env(&[url, ("CANOPY_LLM_TIMEOUT_S", "120")]))
        .unwrap()
        .unwrap();
    assert_eq!(c.request_timeout, Duration::from_secs(5));
    assert_eq!(c.deadline, Duration::from_secs(20));
    // A bad value names its variable.
    for (k, v) in [
        ("CANOPY_LLM_TIMEOUT_S", "soon"),
        ("CANOPY_LLM_DEADLINE_S", "-1"),
        ("CANOPY_LLM_TIMEOUT_S", "0"),
    ] {
        let e = LlmConfig::from_lookup(&LlmSettings::default(), env(&[url, (k, v)]))
            .unwrap_err()
            .to_string();
        assert!(e.contains(k) && e.contains(v), "{k}={v}: {e}");
    }
}

#[test]
fn config_errors_name_the_setting() {
    let e = LlmConfig::build("ftp://x/v1", "m", None, &LlmSettings::default()).unwrap_err();
    assert!(matches!(e, LlmConfigError::BadUrl { .. }), "{e}");
    let e = LlmConfig::build("not a url", "m", None, &LlmSettings::default()).unwrap_err();
    assert!(matches!(e, LlmConfigError::BadUrl { .. }), "{e}");
    let s = LlmSettings {
        deadline_s: Some(-1.0),
        ..LlmSettings::default()
    };
    let e = LlmConfig::build("http://h/v1", "m", None, &s).unwrap_err();
    assert!(e.to_string().contains("deadline_s"), "{e}");
    let s = LlmSettings {
        temperature: Some(3.0),
        ..LlmSettings::default()
    };
    let e = LlmConfig::build("http://h/v1", "m", None, &s).unwrap_err();
    assert!(e.to_string().contains("temperature"), "{e}");
    let e = LlmConfig::build("http://h/v1", " ", None, &LlmSettings::default()).unwrap_err();
    assert_eq!(e, LlmConfigError::EmptyModel);
    // A key that cannot go in a header: the error does not echo it.
    let bad = "sk-bad\nkey-SECRET";
    let e = LlmConfig::build(
        "http://h/v1",
        "m",
        ApiKey::new(bad),
        &LlmSettings::default(),
    )
    .unwrap_err();
    assert_eq!(e, LlmConfigError::BadKey);
    assert!(!e.to_string().contains("SECRET"));
    // Unknown tree parameters are rejected.
    let e = serde_json::from_value::<LlmSettings>(json!({"urll": "x"})).unwrap_err();
    assert!(e.to_string().contains("urll"));
}

#[test]
fn key_never_printed() {
    let server = ChatServer::scripted(vec![Reply::Status(500)]);
    // User info in the URL is dropped too.
    let url = server
        .base_url()
        .replace("http://", &format!("http://user:{KEY}@"));
    let e = LlmConfig::build("bad://user:SECRETPW@h", "m", None, &settings()).unwrap_err();
    assert!(!e.to_string().contains("SECRETPW"), "{e}");
    let cfg = LlmConfig::build(&url, "m", ApiKey::new(KEY), &settings()).unwrap();
    assert!(!cfg.base_url.contains(KEY));
    let client = LlmClient::new(cfg.clone()).unwrap();
    let t = client.start(request());
    let (ex, _) = wait(&client, &t);
    let f = ex.content.as_ref().unwrap_err();
    for text in [
        format!("{cfg:?}"),
        format!("{client:?}"),
        format!("{:?}", ApiKey::new(KEY).unwrap()),
        format!("{ex:?}"),
        f.to_string(),
        cfg.endpoint(),
    ] {
        assert!(!text.contains(KEY), "key leaked into: {text}");
        assert!(!text.contains("SECRET"), "key leaked into: {text}");
    }
    // It was sent, in the header only.
    assert_eq!(
        server.requests()[0].header("authorization"),
        Some(format!("Bearer {KEY}").as_str())
    );
}

#[test]
fn backoff_doubles_up_to_the_cap() {
    let s = LlmSettings {
        backoff_base_s: Some(0.1),
        backoff_cap_s: Some(0.5),
        ..LlmSettings::default()
    };
    let c = LlmConfig::build("http://h/v1", "m", None, &s).unwrap();
    let ms: Vec<u128> = (0..5).map(|a| c.backoff(a).as_millis()).collect();
    assert_eq!(ms, vec![100, 200, 400, 500, 500]);
}
