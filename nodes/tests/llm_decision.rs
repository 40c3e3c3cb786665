//! Junction decisions by LLM against a scripted OpenAI-compatible server:
//! every scripted fault ends in a valid action within the deadline, logged
//! with the right fault kind; the prompt stays bounded.

mod common;

use canopy_nodes::domain::{Direction, NextAction, Order, StoreType, Target};
use canopy_nodes::history::{EventKind, HistoryClock, HistoryFacts};
use canopy_nodes::llm::{
    check_reply, decision_prompt, parse_reply, AnswerSource, ApiKey, FaultKind, LlmClient,
    LlmConfig, LlmLog, LlmLogRecord, LlmPolicy, LlmSettings, Purpose, SharedLlmLog,
};
use canopy_nodes::policy::{validate, DecisionInput, PolicyError};
use canopy_nodes::semantic_map::{JunctionRecord, SemanticMap};
use canopy_testkit::{refused_base_url, ChatServer, Reply};
use common::ReplySpec;
use serde::Deserialize;
use serde_json::json;
use std::sync::Arc;
use std::time::Duration;

const KEY: &str = "sk-decision-SECRET-fedcba9876543210";

fn junction(name: &str, pairs: &[&str], x: f64, y: f64, yaw: f64) -> JunctionRecord {
    serde_json::from_value(json!({
        "name": name,
        "poi_pairs": pairs,
        "created_at_unix": 1766719743.0,
        "robot_pose_2d": {"x": x, "y": y, "z": 0.0, "yaw": yaw}
    }))
    .unwrap()
}

fn order(h: u32, ic: u32, hc: u32, m: u32) -> Order {
    Order::new(h, ic, hc, m)
}

/// junction_2 of the authors' map: left hamburger_store, right pickup.
fn input(o: Order) -> DecisionInput {
    let j1 = junction(
        "junction_1",
        &["left --- convenience_store", "right --- pharmacy"],
        0.0,
        0.3,
        1.55,
    );
    let j2 = junction(
        "junction_2",
        &["left --- hamburger_store", "right --- pickup"],
        -1.55,
        0.77,
        -3.1,
    );
    DecisionInput {
        order: o,
        junction: j2.clone(),
        map: SemanticMap {
            junctions: vec![j1, j2],
        },
        facts: HistoryFacts::default(),
        pose: None,
    }
}

fn settings() -> LlmSettings {
    LlmSettings {
        connect_timeout_s: Some(0.3),
        timeout_s: Some(0.3),
        max_retries: Some(1),
        backoff_base_s: Some(0.01),
        backoff_cap_s: Some(0.05),
        retry_after_cap_s: Some(0.05),
        deadline_s: Some(1.5),
        ..LlmSettings::default()
    }
}

/// A policy against a server scripted with `replies`, logging to memory.
fn scripted(replies: Vec<Reply>) -> (ChatServer, LlmPolicy, SharedLlmLog, LlmConfig) {
    let log = LlmLog::memory().shared();
    let server = ChatServer::scripted(replies);
    let (p, cfg) = policy(&server.base_url(), &log);
    (server, p, log, cfg)
}

fn policy(url: &str, log: &SharedLlmLog) -> (LlmPolicy, LlmConfig) {
    let cfg = LlmConfig::build(url, "test-model", ApiKey::new(KEY), &settings()).unwrap();
    let client = Arc::new(LlmClient::new(cfg.clone()).unwrap());
    (LlmPolicy::new(Some(client), log.clone()), cfg)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    replies: Vec<ReplySpec>,
    fault: Option<FaultKind>,
    source: AnswerSource,
    action: String,
}

common::named!(Case);

fn act(d: Direction, t: Target) -> NextAction {
    NextAction::new(d, t)
}

#[test]
fn every_reply_ends_in_a_valid_action_with_the_right_fault() {
    let cases: Vec<Case> = common::load_cases("llm_decision.yaml");
    let n = common::run_cases(&cases, |c| {
        let action = common::act(&c.action);
        let (server, mut p, log, cfg) = scripted(c.replies.iter().map(ReplySpec::reply).collect());
        let i = input(order(2, 0, 0, 1));
        let (out, elapsed) = common::decide_polling(&mut p, &i, 12.5);
        let d = out.decision.as_ref().map_err(|e| e.to_string())?;
        assert_eq!(d.action, action);
        assert_eq!(d.code, action.code());
        validate(&d.action, &i.junction, &i.order).map_err(|e| format!("invalid action {e}"))?;
        assert_eq!(out.source, c.source);
        assert_eq!(out.fault.as_ref().map(|f| f.kind), c.fault);
        assert!(
            elapsed < cfg.deadline + Duration::from_secs(2),
            "took {elapsed:?}"
        );
        // Logged, with the right fault.
        let l = log.lock().unwrap();
        assert_eq!(l.records().len(), 1);
        let r = &l.records()[0];
        assert_eq!(r.purpose, Purpose::Decision);
        assert_eq!(r.fault, c.fault);
        assert_eq!(r.valid, c.source == AnswerSource::Llm);
        assert_eq!(r.fallback_used, c.source == AnswerSource::Fallback);
        assert_eq!(r.answer.as_deref(), Some(c.action.as_str()));
        assert_eq!(r.junction.as_deref(), Some("junction_2"));
        assert_eq!(r.model, "test-model");
        assert_eq!(
            r.endpoint,
            format!("{}/chat/completions", server.base_url())
        );
        assert_eq!(r.time_s, 12.5);
        assert!(r.attempts >= 1);
        assert!(r.latency_ms.is_some());
        let rule = r.rule_answer.clone().unwrap();
        assert_eq!(
            r.agrees,
            r.valid && r.answer.as_deref() == Some(rule.as_str())
        );
        assert_eq!(out.record.as_ref(), Some(r));
        Ok(())
    });
    assert_eq!(n, 18, "cases in llm_decision.yaml");
}

#[test]
fn agreement_is_recorded() {
    let (_server, mut p, log, _) = scripted(vec![Reply::content("1|||2"), Reply::content("1|||5")]);
    let i = input(order(2, 0, 0, 1));
    let (a, _) = common::decide_polling(&mut p, &i, 12.5);
    let (b, _) = common::decide_polling(&mut p, &i, 12.5);
    assert!(a.record.unwrap().agrees);
    let rb = b.record.unwrap();
    assert!(rb.valid && !rb.agrees);
    assert_eq!(rb.rule_answer.as_deref(), Some("left---hamburger_store"));
    assert_eq!(rb.parsed.as_deref(), Some("left---continue"));
    let s = log.lock().unwrap().summary().clone();
    assert_eq!(s.decision_exchanges, 2);
    assert_eq!(s.compared, 2);
    assert_eq!(s.agreements, 1);
    assert_eq!(s.agreement_rate, Some(0.5));
    assert_eq!(s.fallbacks, 0);
}

#[test]
fn connection_refused_falls_back() {
    let log = LlmLog::memory().shared();
    let (mut p, cfg) = policy(&refused_base_url(), &log);
    let i = input(order(2, 0, 0, 1));
    let (out, elapsed) = common::decide_polling(&mut p, &i, 12.5);
    assert_eq!(out.source, AnswerSource::Fallback);
    assert_eq!(out.fault.unwrap().kind, FaultKind::Connect);
    let d = out.decision.unwrap();
    assert!(
        d.reason.starts_with("[llm-fallback: connect]"),
        "{}",
        d.reason
    );
    assert_eq!(d.action.to_string(), "left---hamburger_store");
    assert!(elapsed < cfg.deadline + Duration::from_secs(2));
    assert_eq!(log.lock().unwrap().records()[0].http_status, None);
}

/// A server that answers after 5 s, and a client for it (a 10 s request
/// timeout) that gives up after `deadline_s`.
fn slow_server(deadline_s: f64) -> (ChatServer, Arc<LlmClient>) {
    let server = ChatServer::scripted(vec![Reply::delayed(
        Duration::from_secs(5),
        Reply::content("1|||2"),
    )]);
    let s = LlmSettings {
        timeout_s: Some(10.0),
        deadline_s: Some(deadline_s),
        ..settings()
    };
    let cfg = LlmConfig::build(&server.base_url(), "m", None, &s).unwrap();
    (server, Arc::new(LlmClient::new(cfg).unwrap()))
}

#[test]
fn deadline_gives_the_rule_answer() {
    let log = LlmLog::memory().shared();
    let (_server, client) = slow_server(0.4);
    let mut p = LlmPolicy::new(Some(client), log.clone());
    let (out, elapsed) = common::decide_polling(&mut p, &input(order(1, 0, 0, 0)), 12.5);
    assert_eq!(out.fault.unwrap().kind, FaultKind::Deadline);
    assert_eq!(out.source, AnswerSource::Fallback);
    assert!(out.decision.is_ok());
    assert!(elapsed < Duration::from_secs(3), "{elapsed:?}");
}

#[test]
fn no_endpoint_uses_the_rule_policy_and_says_so() {
    let log = LlmLog::memory().shared();
    let mut p = LlmPolicy::new(None, log.clone());
    assert!(!p.has_endpoint());
    let (out, _) = common::decide_polling(&mut p, &input(order(2, 0, 0, 1)), 12.5);
    assert_eq!(out.source, AnswerSource::Fallback);
    assert_eq!(out.fault.unwrap().kind, FaultKind::NotConfigured);
    assert_eq!(
        out.decision.unwrap().action.to_string(),
        "left---hamburger_store"
    );
    let l = log.lock().unwrap();
    assert_eq!(l.records()[0].attempts, 0);
    assert_eq!(l.summary().calls, 0);
    assert_eq!(l.summary().fallbacks, 1);
}

#[test]
fn junction_without_pairs_asks_nothing() {
    let (server, mut p, log, _) = scripted(vec![Reply::content("1|||2")]);
    let mut i = input(order(1, 0, 0, 0));
    i.junction = junction("junction_9", &[], 5.0, 5.0, 0.0);
    let (out, _) = common::decide_polling(&mut p, &i, 12.5);
    assert!(matches!(out.decision, Err(PolicyError::NoPairs { .. })));
    assert_eq!(server.request_count(), 0);
    assert!(log.lock().unwrap().records().is_empty());
}

#[test]
fn a_complete_order_asks_nothing_and_the_rules_lead_back() {
    // Whatever the model would say (a store, a wrong turn), it is not asked:
    // the rule policy leads back to the pickup.
    for reply in ["1|||2", "1|||5", "3|||5"] {
        let (server, mut p, log, _) = scripted(vec![Reply::content(reply)]);
        let i = input(order(0, 0, 0, 0));
        let (out, _) = common::decide_polling(&mut p, &i, 12.5);
        assert_eq!(out.source, AnswerSource::Rule);
        let d = out.decision.as_ref().unwrap();
        assert_eq!(d.action, act(Direction::Right, Target::Pickup));
        assert_eq!(out.decision, p.start(&i, 0.0).rule_answer().clone());
        assert_eq!(server.request_count(), 0);
        assert!(log.lock().unwrap().records().is_empty());
    }
}

#[test]
fn cancel_aborts_and_logs() {
    let log = LlmLog::memory().shared();
    let (_server, client) = slow_server(10.0);
    let mut p = LlmPolicy::new(Some(client.clone()), log.clone());
    let mut pending = p.start(&input(order(1, 0, 0, 0)), 0.0);
    assert!(client.in_flight());
    assert!(pending.poll().is_pending());
    pending.cancel();
    assert!(!client.in_flight());
    let l = log.lock().unwrap();
    assert_eq!(l.records()[0].fault, Some(FaultKind::Cancelled));
    assert_eq!(l.records()[0].answer, None);
}

#[test]
fn request_carries_the_rules_and_the_situation() {
    let (server, mut p, log, _) = scripted(vec![Reply::content("1|||2")]);
    let mut i = input(order(2, 0, 0, 1));
    let clock = HistoryClock::new(0.0);
    i.facts.apply(&clock.event(
        1.0,
        EventKind::Decision {
            junction: "junction_1".into(),
            action: NextAction::new(Direction::Right, Target::Store(StoreType::Pharmacy)),
            policy: "rule".into(),
            reason: "test".into(),
        },
    ));
    common::decide_polling(&mut p, &i, 12.5);
    let req = &server.requests()[0];
    let body = req.json().unwrap();
    assert_eq!(body["max_tokens"], 160);
    // Constrained to the junction's valid replies (llm_structured.rs has more).
    assert_eq!(body["response_format"]["type"], "json_schema");
    let sys = req.message("system").unwrap();
    assert!(sys.contains("<DIRECTION>|||<STORE_ACTION>"));
    assert!(sys.contains("1 = left, 2 = straight, 3 = right"));
    let user = req.message("user").unwrap();
    assert!(user.contains("hamburger=2, iced_coffee=0, hot_coffee=0, medicine=1"));
    assert!(user.contains("Current junction: junction_2"));
    assert!(user.contains("1 left: hamburger_store (code 2)"), "{user}");
    assert!(user.contains("3 right: pickup"), "{user}");
    assert!(user.contains("junction_1"));
    assert!(user.contains("junction_1/right/pharmacy"), "{user}");
    assert!(user.contains("junction_1 right---pharmacy"), "{user}");
    // The log's hash and size are the prompt's.
    let r: LlmLogRecord = log.lock().unwrap().records()[0].clone();
    let prompt = decision_prompt(&i);
    assert_eq!(r.prompt_chars, prompt.chars());
    assert_eq!(r.prompt_sha256.len(), 64);
    assert_eq!(prompt.system, sys);
    assert_eq!(prompt.user, user);
}

#[test]
fn strict_parsing() {
    assert_eq!(parse_reply("1|||2").unwrap(), (Direction::Left, 2));
    assert_eq!(parse_reply(" 3|||5 \n").unwrap(), (Direction::Right, 5));
    for bad in [
        "",
        "1||2",
        "1 ||| 2",
        "12|||2",
        "1|||2.",
        "`1|||2`",
        "1|||",
        "|||2",
        "a|||b",
        "1|||2\n1|||3",
        "１|||２",
    ] {
        assert_eq!(
            parse_reply(bad).unwrap_err().kind,
            FaultKind::Malformed,
            "{bad:?}"
        );
    }
    for bad in ["0|||1", "4|||1", "1|||0", "1|||6", "9|||9"] {
        assert_eq!(
            parse_reply(bad).unwrap_err().kind,
            FaultKind::InvalidCode,
            "{bad:?}"
        );
    }
    // Pickup only through a pickup direction after shopping; only pickup
    // branches left → continuing through one is allowed while shopping.
    let mut i = input(order(1, 0, 0, 0));
    i.junction = junction("junction_7", &["straight --- pickup"], 0.0, 2.0, 0.0);
    assert_eq!(
        check_reply("2|||5", &i).unwrap(),
        NextAction::new(Direction::Straight, Target::Continue)
    );
    i.order = Order::default();
    assert_eq!(
        check_reply("2|||5", &i).unwrap(),
        NextAction::new(Direction::Straight, Target::Pickup)
    );
}

#[test]
fn log_file_lines_and_no_key() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("llm_log.jsonl");
    let log = LlmLog::create(&path).unwrap().shared();
    let server = ChatServer::scripted(vec![
        Reply::content("1|||2"),
        Reply::content("nonsense"),
        Reply::Status(500),
    ]);
    let (mut p, _) = policy(&server.base_url(), &log);
    let i = input(order(2, 0, 0, 1));
    for _ in 0..3 {
        common::decide_polling(&mut p, &i, 12.5);
    }
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3);
    let mut faults = Vec::new();
    for l in &lines {
        assert!(!l.contains(KEY) && !l.contains("SECRET"), "key in log: {l}");
        let v: serde_json::Value = serde_json::from_str(l).unwrap();
        for k in [
            "time_s",
            "wall_unix",
            "purpose",
            "junction",
            "model",
            "endpoint",
            "prompt_chars",
            "prompt_sha256",
            "latency_ms",
            "attempts",
            "http_status",
            "raw_reply",
            "parsed",
            "valid",
            "fault",
            "fault_detail",
            "fallback_used",
            "rule_answer",
            "answer",
            "agrees",
        ] {
            assert!(v.get(k).is_some(), "missing {k} in {l}");
        }
        assert_eq!(v["purpose"], "decision");
        faults.push(v["fault"].clone());
    }
    assert_eq!(
        faults,
        vec![json!(null), json!("malformed"), json!("http_status")]
    );
    let l = log.lock().unwrap();
    let s = l.summary();
    assert_eq!(s.calls, 3);
    assert_eq!(s.fallbacks, 2);
    assert_eq!(s.valid, 1);
    assert_eq!(s.faults.get(&FaultKind::Malformed), Some(&1));
    assert_eq!(s.faults.get(&FaultKind::HttpStatus), Some(&1));
    assert_eq!(s.http_attempts, 1 + 1 + 2);
    assert!(l.write_error().is_none());
    // The summary serialises with snake_case fault names.
    let sj = serde_json::to_value(s).unwrap();
    assert_eq!(sj["faults"]["http_status"], 1);
    // Nothing else that is printed carries the key.
    let dbg = format!("{p:?} {:?}", *l);
    assert!(!dbg.contains(KEY));
}

/// A long mission over a complete map: the prompt grows while the map
/// grows, then stays flat however many junctions the robot visits (unlike
/// the original's text history, which grows with every line).
#[test]
fn prompt_size_levels_off() {
    let full: Vec<JunctionRecord> = vec![
        junction(
            "junction_1",
            &["left --- convenience_store", "right --- pharmacy"],
            0.0,
            0.3,
            1.55,
        ),
        junction(
            "junction_2",
            &["left --- hamburger_store", "right --- pickup"],
            -1.55,
            0.77,
            -3.1,
        ),
        junction(
            "junction_3",
            &["left --- convenience_store"],
            -2.0,
            -2.3,
            -1.57,
        ),
        junction(
            "junction_4",
            &["left --- pharmacy", "straight --- cafe"],
            -0.45,
            -2.75,
            0.0,
        ),
        junction(
            "junction_5",
            &["left --- hamburger_store"],
            1.55,
            -2.77,
            0.02,
        ),
        junction("junction_6", &["right --- cafe"], 2.0, -2.3, 1.57),
        junction("junction_7", &["straight --- pickup"], 2.0, 0.63, 1.57),
        junction(
            "junction_8",
            &["left --- cafe", "straight --- convenience_store"],
            0.12,
            0.75,
            3.1,
        ),
    ];
    let clock = HistoryClock::new(1766719743.0);
    let mut facts = HistoryFacts::default();
    let mut map = SemanticMap::default();
    let mut events = Vec::new();
    let mut sizes = Vec::new();
    let visits = 400;
    let push = |facts: &mut HistoryFacts, events: &mut Vec<_>, t: f64, kind: EventKind| {
        let e = clock.event(t, kind);
        facts.apply(&e);
        events.push(e);
    };
    for k in 0..visits {
        let j = full[(k * 3) % full.len()].clone();
        if map.get(&j.name).is_none() {
            map.junctions.push(j.clone());
        }
        let t = k as f64 * 20.0;
        push(
            &mut facts,
            &mut events,
            t,
            EventKind::JunctionVisit {
                junction: j.name.clone(),
                pose: j.robot_pose_2d,
                pairs: j.poi_pairs.clone(),
            },
        );
        let i = DecisionInput {
            order: order(3, 2, 3, 1),
            junction: j.clone(),
            map: map.clone(),
            facts: facts.clone(),
            pose: None,
        };
        sizes.push(decision_prompt(&i).chars());
        let dirs = j.directions();
        let d = dirs[k % dirs.len()];
        push(
            &mut facts,
            &mut events,
            t,
            EventKind::Decision {
                junction: j.name.clone(),
                action: NextAction::new(d, Target::Continue),
                policy: "llm".into(),
                reason: "test".into(),
            },
        );
    }
    // The map is complete after the first 8 visits; tried branches and the
    // recent-decision window fill within a few dozen more.
    let settled = sizes[40..80].iter().copied().max().unwrap();
    let late = sizes[80..].iter().copied().max().unwrap();
    assert!(
        late <= settled + 16,
        "prompt kept growing: max {settled} over visits 40..80, {late} afterwards"
    );
    assert!(sizes[0] < settled, "the prompt grows with the map");
    assert!(*sizes.iter().max().unwrap() < 8000);
    // The original's text history for the same run grows without bound.
    let text =
        canopy_nodes::history::render_text(&events, chrono::FixedOffset::east_opt(0).unwrap());
    assert!(
        text.len() > 20 * late,
        "text history {} vs prompt {late}",
        text.len()
    );
}
