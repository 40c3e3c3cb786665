//! One run's LLM services: order and decisions through one client and one
//! log, against the test kit's mission server answering well or badly.

use canopy_nodes::domain::Order;
use canopy_nodes::history::HistoryFacts;
use canopy_nodes::llm::{ApiKey, FaultKind, LlmConfig, LlmLog, LlmServices, LlmSettings};
use canopy_nodes::policy::{validate, DecisionInput};
use canopy_nodes::semantic_map::SemanticMap;
use canopy_testkit::oracle::mission_handler;
use canopy_testkit::ChatServer;
use std::path::Path;

const KEY: &str = "sk-services-SECRET-998877";

fn services(url: &str, log: LlmLog) -> LlmServices {
    let s = LlmSettings {
        timeout_s: Some(0.5),
        max_retries: Some(0),
        deadline_s: Some(2.0),
        ..LlmSettings::default()
    };
    let cfg = LlmConfig::build(url, "mission-model", ApiKey::new(KEY), &s).unwrap();
    LlmServices::new(Some(cfg), log).unwrap()
}

fn run(svc: &LlmServices) -> Vec<bool> {
    let order = svc
        .order_parser()
        .parse_blocking("bring two hamburgers and one emergency medicine", 0.0)
        .order
        .unwrap();
    assert_eq!(
        order,
        Order {
            hamburger: 2,
            iced_coffee: 0,
            hot_coffee: 0,
            medicine: 1
        }
    );
    let map = SemanticMap::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/original/semantic_map.json"
    )))
    .unwrap();
    let mut policy = svc.policy();
    let mut fell_back = Vec::new();
    for j in map.junctions.iter().filter(|j| !j.pairs().is_empty()) {
        let input = DecisionInput {
            order,
            junction: j.clone(),
            map: map.clone(),
            facts: HistoryFacts::default(),
            pose: None,
        };
        // As a leaf does: start, then poll until ready.
        let mut pending = policy.start(&input, 1.0);
        let out = loop {
            if let std::task::Poll::Ready(o) = pending.poll() {
                break o;
            }
            std::thread::sleep(std::time::Duration::from_millis(2));
        };
        let d = out.decision.unwrap();
        validate(&d.action, &input.junction, &input.order).unwrap();
        fell_back.push(out.fault.is_some());
    }
    assert!(!svc.in_flight());
    fell_back
}

#[test]
fn a_server_that_answers_well() {
    let order = r#"{"hamburger": 2, "iced_coffee": 0, "hot_coffee": 0, "medicine": 1}"#;
    let server = ChatServer::with_handler(mission_handler(order.into(), |_| false));
    let dir = tempfile::tempdir().unwrap();
    let svc = services(
        &server.base_url(),
        LlmLog::create(&dir.path().join("llm_log.jsonl")).unwrap(),
    );
    let fb = run(&svc);
    assert!(fb.iter().all(|f| !f));
    let s = svc.summary();
    assert_eq!(s.order_exchanges, 1);
    assert_eq!(s.decision_exchanges as usize, fb.len());
    assert_eq!(s.fallbacks, 0);
    assert!(s.faults.is_empty());
    assert!(s.agreement_rate.unwrap() > 0.5);
    assert!(svc.describe().contains("mission-model"));
    assert!(!svc.describe().contains(KEY));
    let text = std::fs::read_to_string(dir.path().join("llm_log.jsonl")).unwrap();
    assert_eq!(text.lines().count(), 1 + fb.len());
    assert!(!text.contains(KEY));
}

#[test]
fn a_server_that_answers_badly_half_the_time() {
    let order = r#"{"hamburger": 2, "iced_coffee": 0, "hot_coffee": 0, "medicine": 1}"#;
    let server = ChatServer::with_handler(mission_handler(order.into(), |n| n % 2 == 1));
    let svc = services(&server.base_url(), LlmLog::memory());
    let fb = run(&svc);
    let s = svc.summary();
    assert!(s.fallbacks >= 2, "{s:?}");
    assert_eq!(s.fallbacks as usize, fb.iter().filter(|f| **f).count());
    assert_eq!(s.faults.values().sum::<u32>(), s.fallbacks);
    assert!(s.valid >= 2, "{s:?}");
}

#[test]
fn offline_services_fall_back_and_say_so() {
    let svc = LlmServices::new(None, LlmLog::memory()).unwrap();
    assert!(!svc.has_endpoint());
    assert!(svc.describe().contains("no LLM endpoint"));
    let fb = run(&svc);
    assert!(fb.iter().all(|f| *f));
    let s = svc.summary();
    assert_eq!(s.calls, 0);
    assert_eq!(
        s.faults.get(&FaultKind::NotConfigured).copied(),
        Some(s.exchanges)
    );
}
