//! The graph policy's suggestion in the LLM prompt: one bounded fact, and
//! the log says whether the model followed it (a scripted
//! OpenAI-compatible server answers).

mod common;

use canopy_nodes::domain::{Direction, NextAction, Order, StoreType, Target};
use canopy_nodes::history::HistoryFacts;
use canopy_nodes::llm::{ApiKey, LlmClient, LlmConfig, LlmLog, LlmPolicy, LlmSettings};
use canopy_nodes::policy::{Decision, DecisionInput};
use canopy_nodes::semantic_map::{JunctionRecord, SemanticMap};
use canopy_testkit::{ChatServer, Reply};
use serde_json::json;
use std::sync::Arc;

fn input() -> DecisionInput {
    let j: JunctionRecord = serde_json::from_value(json!({
        "name": "junction_2",
        "poi_pairs": ["left --- hamburger_store", "right --- pickup"],
        "created_at_unix": 1766719743.0,
        "robot_pose_2d": {"x": -1.55, "y": 0.77, "z": 0.0, "yaw": -3.1}
    }))
    .unwrap();
    DecisionInput {
        order: Order {
            hamburger: 2,
            medicine: 1,
            ..Order::default()
        },
        junction: j.clone(),
        map: SemanticMap { junctions: vec![j] },
        facts: HistoryFacts::default(),
        pose: None,
    }
}

fn policy(url: &str) -> (LlmPolicy, canopy_nodes::llm::SharedLlmLog) {
    let settings = LlmSettings {
        timeout_s: Some(2.0),
        deadline_s: Some(5.0),
        max_retries: Some(0),
        ..LlmSettings::default()
    };
    let cfg = LlmConfig::build(url, "test-model", ApiKey::new("sk-test"), &settings).unwrap();
    let log = LlmLog::memory().shared();
    let client = Arc::new(LlmClient::new(cfg).unwrap());
    (LlmPolicy::new(Some(client), log.clone()), log)
}

#[test]
fn the_prompt_carries_the_suggestion_and_the_log_says_whether_it_was_followed() {
    let server = ChatServer::scripted(vec![
        Reply::content("1|||2"),
        Reply::content("1|||5"),
        Reply::content("1|||2"),
    ]);
    let (mut p, _log) = policy(&server.base_url());
    let i = input();
    let suggestion = Decision::new(
        NextAction::new(Direction::Left, Target::Store(StoreType::HamburgerStore)),
        format!(
            "[graph-store] the cheapest goal is here; {}",
            "x".repeat(5000)
        ),
    );
    p.set_suggestion(Some(suggestion));
    let followed = common::decide_polling(&mut p, &i, 1.0).0.record.unwrap();
    assert_eq!(
        followed.suggestion.as_deref(),
        Some("left---hamburger_store")
    );
    assert_eq!(followed.followed_suggestion, Some(true));
    let ignored = common::decide_polling(&mut p, &i, 1.0).0.record.unwrap();
    assert!(ignored.valid);
    assert_eq!(ignored.followed_suggestion, Some(false));

    let reqs = server.requests();
    let user = reqs[0].message("user").unwrap();
    assert!(
        user.contains("Planner suggestion") && user.contains("1|||2 = left---hamburger_store"),
        "{user}"
    );
    // Bounded: the 5000-character reason is cut.
    let xs = user.matches('x').count();
    assert!(xs <= canopy_nodes::llm::SUGGESTION_CHARS, "{xs}");
    // The suggestion sits before the answer instruction, which stays last.
    assert!(user
        .trim_end()
        .ends_with("Answer with <DIRECTION>|||<STORE_ACTION> only."));

    // Without a suggestion: no such line, nothing logged about it.
    p.set_suggestion(None);
    let plain = common::decide_polling(&mut p, &i, 1.0).0.record.unwrap();
    assert_eq!((plain.suggestion, plain.followed_suggestion), (None, None));
    let user = server.requests()[2].message("user").unwrap();
    assert!(!user.contains("Planner suggestion"));
}
