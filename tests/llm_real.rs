//! The LLM layer against a real model: llama.cpp's `llama-server` with
//! Gemma 3 270M (installed by `scripts/setup/llm.sh`, cached), started on a
//! free loopback port for this test and stopped after it. A missing build
//! is a failure, never a skip.
//!
//! It asserts validity and safety, not the model's skill: every order the
//! run accepts equals what the text asked (a wrong model answer is caught
//! and reported), constrained decisions are valid without fallback, and a
//! whole `--policy llm` mission succeeds buying exactly what the text asked.

use canopy::mission::{run_mission, MissionConfig, PolicyChoice, RunOptions};
use canopy_nodes::domain::Order;
use canopy_nodes::history::HistoryFacts;
use canopy_nodes::llm::{
    AnswerSource, LlmClient, LlmConfig, LlmLog, LlmOrderParser, LlmPolicy, LlmSettings,
    SharedLlmLog, StructuredOutput,
};
use canopy_nodes::policy::{validate, DecisionInput};
use canopy_nodes::semantic_map::SemanticMap;
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::task::Poll;
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// llama-server, killed on drop.
struct Server {
    child: Child,
    port: u16,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Server {
    fn base_url(&self) -> String {
        format!("http://127.0.0.1:{}/v1", self.port)
    }
}

fn health(port: u16) -> bool {
    let Ok(mut s) = TcpStream::connect_timeout(
        &format!("127.0.0.1:{port}").parse().unwrap(),
        Duration::from_millis(500),
    ) else {
        return false;
    };
    let _ = s.set_read_timeout(Some(Duration::from_secs(2)));
    if s.write_all(b"GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
        .is_err()
    {
        return false;
    }
    let mut buf = String::new();
    let _ = s.read_to_string(&mut buf);
    buf.starts_with("HTTP/1.1 200")
}

fn start_server() -> Server {
    let out = Command::new("bash")
        .arg(root().join("scripts/local-llm.sh"))
        .arg("paths")
        .output()
        .expect("run scripts/local-llm.sh");
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "the local LLM is not installed (run scripts/setup/llm.sh): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let get = |k: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(k))
            .unwrap_or_else(|| panic!("no {k} in {text}"))
            .to_owned()
    };
    let (bin, model) = (get("server="), get("model="));
    let port = {
        let l = TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap().port()
    };
    let log = std::fs::File::create(std::env::temp_dir().join(format!("llama-server-{port}.log")))
        .unwrap();
    let child = Command::new(&bin)
        .args(["-m", &model, "--host", "127.0.0.1", "--port"])
        .arg(port.to_string())
        .args(["-c", "8192", "--parallel", "1", "--jinja", "-t", "2"])
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {bin}: {e}"));
    let mut server = Server { child, port };
    let start = Instant::now();
    while !health(port) {
        if let Ok(Some(st)) = server.child.try_wait() {
            panic!("llama-server exited with {st} before it was ready");
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "llama-server not ready after 120 s"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    server
}

fn client(url: &str) -> Arc<LlmClient> {
    let s = LlmSettings {
        timeout_s: Some(120.0),
        deadline_s: Some(240.0),
        ..LlmSettings::default()
    };
    Arc::new(LlmClient::new(LlmConfig::build(url, "gemma-3-270m", None, &s).unwrap()).unwrap())
}

fn o(h: u32, ic: u32, hc: u32, m: u32) -> Order {
    Order {
        hamburger: h,
        iced_coffee: ic,
        hot_coffee: hc,
        medicine: m,
    }
}

fn check_orders(url: &str) {
    let orders = [
        (
            "3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine",
            o(3, 2, 3, 1),
        ),
        ("two burgers and a medicine please", o(2, 0, 0, 1)),
        (
            "Could you get me three cold brews and a cheeseburger?",
            o(1, 3, 0, 0),
        ),
        ("a couple of lattes, one aspirin", o(0, 0, 2, 1)),
        ("I would like 4 hot coffees and no burgers", o(0, 0, 4, 0)),
        (
            "3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine, have a nice day",
            o(3, 2, 3, 1),
        ),
    ];
    let log: SharedLlmLog = LlmLog::memory().shared();
    let parser = LlmOrderParser::new(Some(client(url)), log.clone());
    for (text, want) in orders {
        let mut p = parser.start(text, 0.0);
        let start = Instant::now();
        let out = loop {
            if let Poll::Ready(o) = p.poll() {
                break o;
            }
            assert!(
                start.elapsed() < Duration::from_secs(400),
                "{text}: no answer"
            );
            std::thread::sleep(Duration::from_millis(10));
        };
        let rec = out.record.clone().unwrap();
        eprintln!(
            "order {text:?}: model {:?} -> {:?} ({}{})",
            rec.parsed,
            out.order,
            out.order_source.as_str(),
            out.disagreement
                .as_ref()
                .map(|d| format!("; {d}"))
                .unwrap_or_default()
        );
        assert_eq!(out.order.as_ref().ok(), Some(&want), "{text}");
        let model_was_right =
            rec.parsed.as_deref() == Some(serde_json::to_string(&want).unwrap().as_str());
        if !model_was_right {
            assert!(
                out.disagreement.is_some() || out.fault.is_some(),
                "{text}: a wrong model answer went unreported"
            );
        }
    }
}

fn check_decisions(url: &str) {
    // The authors' map: three junctions, stores and pickup branches.
    let map = SemanticMap::load(&root().join("nodes/tests/fixtures/original/semantic_map.json"))
        .expect("the authors' semantic map");
    // Two orders still being shopped (a complete order is not sent to the
    // model: the rule policy leads back to the pickup, checked below).
    let orders = [o(3, 2, 3, 1), o(0, 1, 0, 1)];
    let c = client(url);
    let log: SharedLlmLog = LlmLog::memory().shared();
    let mut policy = LlmPolicy::new(Some(c.clone()), log.clone());
    let (mut asked, mut valid) = (0, 0);
    for j in &map.junctions {
        for order in orders {
            let input = DecisionInput {
                order,
                junction: j.clone(),
                map: map.clone(),
                facts: HistoryFacts::default(),
                pose: None,
            };
            let mut p = policy.start(&input, 0.0);
            let start = Instant::now();
            let out = loop {
                if let Poll::Ready(o) = p.poll() {
                    break o;
                }
                assert!(start.elapsed() < Duration::from_secs(300), "no answer");
                std::thread::sleep(Duration::from_millis(10));
            };
            let d = out.decision.expect("a decision");
            validate(&d.action, &input.junction, &order)
                .unwrap_or_else(|e| panic!("{}: {e}", j.name));
            asked += 1;
            let done = Order::default();
            let mut back = policy.start(
                &DecisionInput {
                    order: done,
                    ..input.clone()
                },
                0.0,
            );
            assert!(
                matches!(back.poll(), Poll::Ready(b) if b.source == AnswerSource::Rule),
                "{}: a complete order went to the model",
                j.name
            );
            if out.source == AnswerSource::Llm {
                valid += 1;
            } else {
                eprintln!("{}: fallback {:?}", j.name, out.fault);
            }
        }
    }
    eprintln!("decisions: {valid} of {asked} valid without fallback");
    assert_eq!(c.structured_output(), StructuredOutput::Supported);
    assert!(
        valid * 100 >= asked * 95,
        "constrained decisions: only {valid} of {asked} valid without fallback"
    );
}

fn check_mission(url: &str) {
    let dir = tempfile::tempdir().unwrap();
    let cfg = MissionConfig {
        tree: root().join("trees/shopping_mission.yaml"),
        order: "two burgers and a medicine please".into(),
        policy: PolicyChoice::Llm,
        llm_url: Some(url.to_owned()),
        llm_model: Some("gemma-3-270m".into()),
        seed: 4,
        ..MissionConfig::default()
    };
    let out = run_mission(
        cfg,
        RunOptions {
            out: Some(dir.path().to_path_buf()),
            trace: false,
            progress: false,
            ..RunOptions::default()
        },
    )
    .unwrap_or_else(|e| panic!("mission did not start: {e}"));
    let s = out.summary;
    eprintln!("{}", s.render());
    assert!(s.success, "{} {:?}", s.reason, s.failures);
    assert_eq!(s.collected["hamburger"], 2);
    assert_eq!(s.collected["medicine"], 1);
    assert_eq!(s.collected["iced_coffee"], 0);
    assert_eq!(s.collected["hot_coffee"], 0);
    // The order and the decisions while shopping went to the model; once the
    // order is complete the rule policy leads back without a call.
    assert!(
        s.llm_calls >= 2 && s.llm_calls <= s.decisions,
        "{} calls, {} decisions",
        s.llm_calls,
        s.decisions
    );
    assert!(s.order_source.is_some());
    let log = std::fs::read_to_string(dir.path().join("llm_log.jsonl")).unwrap();
    assert_eq!(log.lines().count() as u32, s.llm_exchanges);
}

#[test]
fn a_real_model_behind_llama_server_is_valid_and_safe() {
    let server = start_server();
    let url = server.base_url();
    check_orders(&url);
    check_decisions(&url);
    check_mission(&url);
}
