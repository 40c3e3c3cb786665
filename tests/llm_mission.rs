//! Whole missions with `--policy llm` against the testkit's scripted
//! OpenAI-compatible server: answering well, answering badly half the time,
//! and no endpoint at all. Every case must still complete the mission.

mod common;

use canopy::mission::{MissionConfig, PolicyChoice, RunOptions, Summary};
use canopy_testkit::oracle::mission_handler;
use canopy_testkit::ChatServer;
use std::path::PathBuf;
use std::process::Command;

const ORDER: &str = "bring two hamburgers and one emergency medicine";
const ORDER_JSON: &str = r#"{"hamburger": 2, "iced_coffee": 0, "hot_coffee": 0, "medicine": 1}"#;

fn config(url: Option<String>) -> MissionConfig {
    MissionConfig {
        tree: common::repo().join("trees/shopping_mission.yaml"),
        order: ORDER.into(),
        policy: PolicyChoice::Llm,
        llm_url: url,
        llm_model: Some("scripted".into()),
        seed: 4,
        ..MissionConfig::default()
    }
}

fn run(cfg: MissionConfig, out: Option<PathBuf>) -> Summary {
    common::mission(
        cfg,
        RunOptions {
            out,
            trace: false,
            progress: false,
            ..RunOptions::default()
        },
    )
}

#[test]
fn a_model_that_answers_well_completes_the_mission_and_agrees_with_the_rules() {
    let server = ChatServer::with_handler(mission_handler(ORDER_JSON.into(), |_| false));
    let dir = tempfile::tempdir().unwrap();
    let s = run(
        config(Some(server.base_url())),
        Some(dir.path().to_path_buf()),
    );
    assert!(s.success, "{} {:?}", s.reason, s.failures);
    assert_eq!(s.order["hamburger"], 2);
    assert_eq!(s.order["medicine"], 1);
    assert!(s.llm_endpoint);
    // The order and the junction decisions while shopping went to the model;
    // once the order is complete the rule policy leads back without a call.
    assert!(
        s.llm_calls >= 2 && s.llm_calls <= s.decisions,
        "{} calls, {} decisions",
        s.llm_calls,
        s.decisions
    );
    assert!(server.request_count() >= s.llm_calls as usize);
    assert_eq!(s.policy_fallbacks, 0, "faults: {:?}", s.llm_faults);
    assert_eq!(s.agreement_rate, Some(1.0));
    // Every exchange is in the LLM log, one JSON line each.
    let log = std::fs::read_to_string(dir.path().join("llm_log.jsonl")).unwrap();
    assert_eq!(log.lines().count() as u32, s.llm_exchanges);
    for l in log.lines() {
        let v: serde_json::Value = serde_json::from_str(l).unwrap();
        assert!(v.get("rule_answer").is_some(), "{v}");
    }
}

#[test]
fn a_model_that_answers_badly_half_the_time_still_completes_through_the_fallback() {
    let server = ChatServer::with_handler(mission_handler(ORDER_JSON.into(), |n| n % 2 == 1));
    let s = run(config(Some(server.base_url())), None);
    assert!(s.success, "{} {:?}", s.reason, s.failures);
    assert!(s.llm_calls > 0);
    assert!(
        s.policy_fallbacks > 0,
        "no fallback counted; faults {:?}",
        s.llm_faults
    );
    assert!(!s.llm_faults.is_empty());
}

#[test]
fn without_an_endpoint_the_llm_policy_completes_on_the_rules_and_says_so() {
    let s = run(config(None), None);
    assert!(s.success, "{}", s.reason);
    assert!(!s.llm_endpoint);
    assert_eq!(s.llm_calls, 0);
    // Every decision while shopping fell back; after the last item the rule
    // policy answers by design (no fallback, no call).
    assert!(
        s.policy_fallbacks > 0 && s.policy_fallbacks < s.decisions,
        "{} fallbacks, {} decisions",
        s.policy_fallbacks,
        s.decisions
    );
    assert!(
        s.llm_faults.contains_key("not_configured"),
        "{:?}",
        s.llm_faults
    );

    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_canopy"))
        .args([
            "run",
            "--policy",
            "llm",
            "--no-trace",
            "--order",
            ORDER,
            "--seed",
            "4",
            "--out",
        ])
        .arg(dir.path())
        .env_remove("CANOPY_LLM_URL")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stdout}\n{stderr}");
    assert!(stderr.contains("no LLM endpoint configured"), "{stderr}");
    assert!(stdout.contains("rule policy fallback"), "{stdout}");
}

/// While a request is in flight, simulated time runs no faster than wall
/// time: a model that takes 0.6 s per reply is still in time for the tree's
/// 30 s decision timeout. Without the pacing the simulator would run those
/// 30 s in milliseconds, the timeout would fire and every decision would
/// come from the rule fallback.
#[test]
fn a_slow_model_is_waited_for_in_real_time() {
    let good = mission_handler(ORDER_JSON.into(), |_| false);
    let server = ChatServer::with_handler(move |req, n| {
        canopy_testkit::Reply::delayed(std::time::Duration::from_millis(600), good(req, n))
    });
    let s = run(config(Some(server.base_url())), None);
    assert!(s.success, "{} {:?}", s.reason, s.failures);
    assert!(s.decisions > 0);
    assert_eq!(s.policy_fallbacks, 0, "faults {:?}", s.llm_faults);
    assert!(s.llm_faults.is_empty(), "{:?}", s.llm_faults);
    assert_eq!(s.agreement_rate, Some(1.0));
}
