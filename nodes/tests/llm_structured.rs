//! Constrained junction decisions: the request carries a JSON Schema whose
//! enum is the junction's valid replies; a server that rejects
//! `response_format` is asked in text mode, and the client remembers it;
//! replies of chat-template tokens only are classified as such.

mod common;

use canopy_nodes::domain::Order;
use canopy_nodes::history::HistoryFacts;
use canopy_nodes::llm::{
    check_reply, valid_replies, AnswerSource, ApiKey, FaultKind, LlmClient, LlmConfig, LlmLog,
    LlmOrderParser, LlmPolicy, LlmSettings, SharedLlmLog, StructuredOutput,
};
use canopy_nodes::policy::DecisionInput;
use canopy_nodes::semantic_map::{JunctionRecord, SemanticMap};
use canopy_testkit::{ChatServer, RecordedRequest, Reply};
use serde_json::{json, Value};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn junction(name: &str, pairs: &[&str]) -> JunctionRecord {
    serde_json::from_value(json!({
        "name": name,
        "poi_pairs": pairs,
        "created_at_unix": 1766719743.0,
        "robot_pose_2d": {"x": -1.55, "y": 0.77, "z": 0.0, "yaw": -3.1}
    }))
    .unwrap()
}

fn input(o: Order) -> DecisionInput {
    let j = junction(
        "junction_2",
        &[
            "left --- hamburger_store",
            "straight --- pharmacy",
            "right --- pickup",
        ],
    );
    DecisionInput {
        order: o,
        junction: j.clone(),
        map: SemanticMap { junctions: vec![j] },
        facts: HistoryFacts::default(),
        pose: None,
    }
}

fn shopping() -> Order {
    Order::new(2, 0, 0, 1)
}

fn client(url: &str) -> Arc<LlmClient> {
    let s = LlmSettings {
        timeout_s: Some(2.0),
        max_retries: Some(1),
        backoff_base_s: Some(0.01),
        deadline_s: Some(5.0),
        ..LlmSettings::default()
    };
    let cfg = LlmConfig::build(url, "m", ApiKey::new("k"), &s).unwrap();
    Arc::new(LlmClient::new(cfg).unwrap())
}

fn schema_enum(req: &RecordedRequest) -> Option<Vec<String>> {
    let v = req.json()?;
    let e = v.pointer("/response_format/json_schema/schema/properties/decision/enum")?;
    Some(
        e.as_array()?
            .iter()
            .filter_map(Value::as_str)
            .map(str::to_owned)
            .collect(),
    )
}

#[test]
fn the_schema_enum_is_exactly_the_valid_replies() {
    let i = input(shopping());
    let valid = valid_replies(&i);
    // Left: the hamburger store or continue; straight: the pharmacy or
    // continue; right is signed pickup while items remain: never.
    assert_eq!(valid, vec!["1|||2", "1|||5", "2|||3", "2|||5"]);
    for d in 1..=3u8 {
        for a in 0..=9u8 {
            let r = format!("{d}|||{a}");
            assert_eq!(
                check_reply(&r, &i).is_ok(),
                valid.contains(&r),
                "{r} and the enum disagree"
            );
        }
    }
    // Order complete: the pickup branch (5) and no store.
    let done = input(Order::default());
    assert_eq!(valid_replies(&done), vec!["1|||5", "2|||5", "3|||5"]);
}

#[test]
fn a_structured_reply_is_parsed_and_logged_as_structured() {
    let server = ChatServer::scripted(vec![Reply::content(r#"{"decision": "1|||2"}"#)]);
    let log: SharedLlmLog = LlmLog::memory().shared();
    let c = client(&server.base_url());
    let mut p = LlmPolicy::new(Some(c.clone()), log.clone());
    let out = common::decide_polling(&mut p, &input(shopping()), 1.0).0;
    assert_eq!(out.source, AnswerSource::Llm, "{:?}", out.fault);
    assert_eq!(
        out.decision.unwrap().action.to_string(),
        "left---hamburger_store"
    );
    let reqs = server.requests();
    assert_eq!(
        schema_enum(&reqs[0]),
        Some(vec![
            "1|||2".into(),
            "1|||5".into(),
            "2|||3".into(),
            "2|||5".into()
        ])
    );
    let v = reqs[0].json().unwrap();
    assert_eq!(v["response_format"]["type"], "json_schema");
    assert_eq!(v["messages"][0]["role"], "system");
    assert_eq!(v["messages"][1]["role"], "user");
    assert!(reqs[0]
        .message("user")
        .unwrap()
        .contains("1|||2 = left, enter hamburger_store"));
    assert_eq!(c.structured_output(), StructuredOutput::Supported);
    let l = log.lock().unwrap();
    assert!(l.records()[0].structured);
    assert!(l.records()[0].valid);
    assert_eq!(l.summary().decision_valid_rate, Some(1.0));
}

#[test]
fn a_server_without_structured_output_is_asked_in_text_mode_once_detected() {
    // Rejects any request with response_format, as some servers do.
    let server = ChatServer::with_handler(|req, _| {
        if req
            .json()
            .is_some_and(|v| v.get("response_format").is_some())
        {
            Reply::Status(400)
        } else {
            Reply::content("2|||5")
        }
    });
    let log: SharedLlmLog = LlmLog::memory().shared();
    let c = client(&server.base_url());
    let mut p = LlmPolicy::new(Some(c.clone()), log.clone());
    let first = common::decide_polling(&mut p, &input(shopping()), 1.0).0;
    assert_eq!(first.source, AnswerSource::Llm, "{:?}", first.fault);
    assert_eq!(server.request_count(), 2, "one rejected, one in text mode");
    assert_eq!(c.structured_output(), StructuredOutput::Unsupported);
    // Later requests go in text mode directly, orders included.
    let second = common::decide_polling(&mut p, &input(shopping()), 1.0).0;
    assert_eq!(second.source, AnswerSource::Llm);
    assert_eq!(server.request_count(), 3);
    let reqs = server.requests();
    assert!(reqs[2].json().unwrap().get("response_format").is_none());
    let parser = LlmOrderParser::new(Some(c.clone()), log.clone());
    let mut po = parser.start("two burgers", 2.0);
    let start = Instant::now();
    while po.poll().is_pending() {
        assert!(start.elapsed() < Duration::from_secs(20));
        std::thread::sleep(Duration::from_millis(2));
    }
    assert_eq!(server.request_count(), 4);
    assert!(server.requests()[3]
        .json()
        .unwrap()
        .get("response_format")
        .is_none());
    let l = log.lock().unwrap();
    assert!(!l.records()[0].structured);
    assert_eq!(l.records()[0].attempts, 2);
}

#[test]
fn a_rejected_request_that_fails_in_text_mode_too_leaves_support_unknown() {
    // A 400 for another reason (a bad model name, say): text mode fails as
    // well, so nothing is concluded about structured output.
    let server = ChatServer::scripted(vec![Reply::Status(400)]);
    let log: SharedLlmLog = LlmLog::memory().shared();
    let c = client(&server.base_url());
    let mut p = LlmPolicy::new(Some(c.clone()), log.clone());
    let out = common::decide_polling(&mut p, &input(shopping()), 1.0).0;
    assert_eq!(out.source, AnswerSource::Fallback);
    assert_eq!(out.fault.unwrap().kind, FaultKind::HttpStatus);
    assert_eq!(c.structured_output(), StructuredOutput::Unknown);
}

#[test]
fn replies_of_template_tokens_only_are_classified_as_such() {
    for raw in [
        "<|im_end|>user",
        "<end_of_turn>",
        "<start_of_turn>user\n<end_of_turn>",
    ] {
        let server = ChatServer::scripted(vec![Reply::content(raw)]);
        let log: SharedLlmLog = LlmLog::memory().shared();
        let mut p = LlmPolicy::new(Some(client(&server.base_url())), log.clone());
        let out = common::decide_polling(&mut p, &input(shopping()), 1.0).0;
        assert_eq!(out.source, AnswerSource::Fallback, "{raw:?}");
        assert_eq!(
            out.fault.unwrap().kind,
            FaultKind::TemplateTokens,
            "{raw:?}"
        );
        let l = log.lock().unwrap();
        assert_eq!(l.records()[0].fault, Some(FaultKind::TemplateTokens));
        assert!(l.records()[0].fallback_used);
    }
    // A valid answer with a trailing end-of-turn token is still the answer.
    let server = ChatServer::scripted(vec![Reply::content("1|||2<end_of_turn>")]);
    let log: SharedLlmLog = LlmLog::memory().shared();
    let mut p = LlmPolicy::new(Some(client(&server.base_url())), log.clone());
    let out = common::decide_polling(&mut p, &input(shopping()), 1.0).0;
    assert_eq!(out.source, AnswerSource::Llm, "{:?}", out.fault);
}

#[test]
fn malformed_structured_replies_fall_back() {
    for raw in [
        r#"{"decision": "3|||5"}"#,
        r#"{"decision": 15}"#,
        r#"{"decision": "1|||2", "x": 1}"#,
        r#"{"choice": "1|||2"}"#,
        r#"{"decision": "1|||2""#,
    ] {
        let server = ChatServer::scripted(vec![Reply::content(raw)]);
        let log: SharedLlmLog = LlmLog::memory().shared();
        let mut p = LlmPolicy::new(Some(client(&server.base_url())), log.clone());
        let out = common::decide_polling(&mut p, &input(shopping()), 1.0).0;
        assert_eq!(out.source, AnswerSource::Fallback, "{raw}");
        assert!(out.decision.is_ok(), "{raw}");
    }
}
