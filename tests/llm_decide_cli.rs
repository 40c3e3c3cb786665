//! `canopy decide --policy llm` against a scripted OpenAI-compatible server
//! on loopback, and without an endpoint (rule fallback with a note).

use canopy_testkit::{ChatServer, Reply};
use std::process::Command;

const KEY: &str = "sk-cli-SECRET-5566778899";

fn map() -> String {
    concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/nodes/tests/fixtures/original/semantic_map.json"
    )
    .to_owned()
}

fn decide(extra: &[&str]) -> (i32, serde_json::Value, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_canopy"));
    cmd.args(["decide", "--map", &map(), "--junction", "2"])
        .args(["--order", "two hamburgers", "--policy", "llm", "--json"])
        .args(extra)
        .env_remove("CANOPY_LLM_URL")
        .env_remove("CANOPY_LLM_MODEL")
        .env_remove("OPENAI_API_KEY")
        .env("CANOPY_LLM_API_KEY", KEY);
    let out = cmd.output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        !stdout.contains(KEY) && !stderr.contains(KEY),
        "key printed"
    );
    let v = serde_json::from_str(stdout.trim()).unwrap_or(serde_json::Value::Null);
    (out.status.code().unwrap_or(-1), v, stderr)
}

#[test]
fn llm_answer_is_used_when_valid() {
    let server = ChatServer::scripted(vec![Reply::content("1|||2")]);
    let url = server.base_url();
    let (rc, v, err) = decide(&["--llm-url", &url, "--llm-model", "cli-model"]);
    assert_eq!(rc, 0, "{err}");
    assert_eq!(v["policy"], "llm");
    assert_eq!(v["code"], "1|||2");
    assert_eq!(v["target"], "hamburger_store");
    assert!(v["reason"].as_str().unwrap().starts_with("[llm]"), "{v}");
    assert!(err.contains("cli-model"), "{err}");
    let req = &server.requests()[0];
    assert_eq!(req.json().unwrap()["model"], "cli-model");
    assert_eq!(
        req.header("authorization"),
        Some(format!("Bearer {KEY}").as_str())
    );
}

#[test]
fn invalid_llm_answer_falls_back_to_rule() {
    let server = ChatServer::scripted(vec![Reply::content("9|||9")]);
    let url = server.base_url();
    let (rc, v, err) = decide(&["--llm-url", &url]);
    assert_eq!(rc, 0, "{err}");
    assert_eq!(v["code"], "1|||2");
    let reason = v["reason"].as_str().unwrap();
    assert!(
        reason.starts_with("[llm-fallback: invalid_code]"),
        "{reason}"
    );
}

#[test]
fn no_endpoint_uses_rule_with_a_note() {
    let (rc, v, err) = decide(&[]);
    assert_eq!(rc, 0, "{err}");
    assert_eq!(v["policy"], "rule");
    assert_eq!(v["code"], "1|||2");
    assert!(err.contains("no LLM endpoint configured"), "{err}");
}

#[test]
fn bad_llm_url_is_bad_input() {
    let (rc, _, err) = decide(&["--llm-url", "ftp://example.com/v1"]);
    assert_eq!(rc, 2);
    assert!(err.contains("http or https"), "{err}");
}
