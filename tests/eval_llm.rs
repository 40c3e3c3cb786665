//! The LLM figures of `canopy eval` (docs/eval.md, "LLM figures") through
//! the binary, against the testkit's OpenAI-compatible server: a model that
//! answers like the rule policy, except every fourth decision, which it
//! answers with prose. Every figure is checked against what the server saw,
//! so the values are exact; and the simulator's pacing holds in eval (while
//! a request is in flight, simulated time follows wall time).

use canopy::eval::{Record, Report};
use canopy_testkit::oracle::{decision_reply, is_order_request};
use canopy_testkit::{ChatServer, Reply};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

const ORDER: &str = "bring two hamburgers and one emergency medicine";
const ORDER_JSON: &str = r#"{"hamburger": 2, "iced_coffee": 0, "hot_coffee": 0, "medicine": 1}"#;
/// Every reply waits this long, so each exchange's latency is at least it.
const DELAY: Duration = Duration::from_millis(40);

#[test]
fn eval_reports_exact_llm_figures_per_episode_and_pooled() {
    let decisions = Arc::new(AtomicUsize::new(0));
    let bad = Arc::new(AtomicUsize::new(0));
    let (d, b) = (decisions.clone(), bad.clone());
    let server = ChatServer::with_handler(move |req, _| {
        let inner = if is_order_request(req) {
            Reply::content(ORDER_JSON)
        } else if d.fetch_add(1, Ordering::SeqCst) % 4 == 3 {
            b.fetch_add(1, Ordering::SeqCst);
            Reply::content("I would turn left and look for the burger place.")
        } else {
            match req.message("user").as_deref().and_then(decision_reply) {
                Some(a) => Reply::content(a),
                None => Reply::Status(400),
            }
        };
        Reply::delayed(DELAY, inner)
    });
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("eval");
    let o = Command::new(env!("CARGO_BIN_EXE_canopy"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["eval", "--seeds", "2", "--orders", ORDER])
        .args([
            "--policy",
            "rule",
            "--policy",
            "llm",
            "--llm-model",
            "scripted",
        ])
        .args(["--llm-url", &server.base_url(), "--out"])
        .arg(&out)
        .output()
        .expect("run canopy eval");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let report: Report =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let records: Vec<Record> = std::fs::read_to_string(out.join("episodes.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    // With an llm policy the episodes run one at a time unless --jobs says
    // otherwise: they share the model server.
    assert_eq!(report.throughput.as_ref().unwrap().jobs, 1);

    let requests = server.requests();
    let orders = requests.iter().filter(|r| is_order_request(r)).count() as u32;
    let asked = decisions.load(Ordering::SeqCst) as u32;
    let prose = bad.load(Ordering::SeqCst) as u32;
    assert_eq!(orders, 2, "one order request per llm episode");
    assert!(asked >= 4 && prose >= 1, "{asked} decisions, {prose} prose");
    assert_eq!(requests.len() as u32, orders + asked, "no retries expected");

    let llm: Vec<&Record> = records.iter().filter(|r| r.policy == "llm").collect();
    let rule: Vec<&Record> = records.iter().filter(|r| r.policy == "rule").collect();
    assert_eq!((llm.len(), rule.len()), (2, 2));
    assert!(rule.iter().all(|r| r.llm.is_none()));
    let mut sums = [0u32; 5];
    for r in &llm {
        assert!(r.success, "{}: {}", r.id, r.reason);
        let f = r.llm.as_ref().expect("llm figures");
        assert_eq!(f.decisions, r.decisions);
        assert!(f.model_decisions <= f.decisions);
        assert_eq!(f.exchanges, f.model_decisions + 1, "{}", r.id);
        assert_eq!(f.latencies_ms.len() as u32, f.exchanges);
        assert!(
            f.latencies_ms
                .iter()
                .all(|&ms| ms >= DELAY.as_secs_f64() * 1000.0),
            "{:?}",
            f.latencies_ms
        );
        assert_eq!(
            f.valid_rate,
            Some(f64::from(f.valid_decisions) / f64::from(f.model_decisions))
        );
        assert_eq!(f.order_source.as_deref(), Some("llm"));
        assert_eq!(f.order_disagreement, None);
        let malformed = f.faults.get("malformed").copied().unwrap_or(0);
        assert_eq!(
            f.valid_decisions + malformed,
            f.model_decisions,
            "{:?}",
            f.faults
        );
        sums[0] += f.model_decisions;
        sums[1] += f.valid_decisions;
        sums[2] += f.rule_compared;
        sums[3] += f.rule_agreements;
        sums[4] += malformed;
        // Pacing: the simulator never ran ahead of the wall clock while a
        // request was in flight, so the episode's wall time covers the
        // time spent waiting for the model.
        let waited: f64 = f.latencies_ms.iter().sum::<f64>() / 1000.0;
        assert!(
            r.wall_time_s >= waited,
            "{}: {} s wall, {waited} s waiting",
            r.id,
            r.wall_time_s
        );
    }
    assert_eq!(sums[0], asked);
    assert_eq!(sums[1], asked - prose);
    assert_eq!(sums[4], prose);
    // The scripted model answers like the rule policy when it answers.
    assert_eq!((sums[2], sums[3]), (asked - prose, asked - prose));

    // Pooled, per policy and per group.
    let m = report.policies["llm"]
        .llm
        .as_ref()
        .expect("pooled llm figures");
    assert_eq!((m.episodes, m.successes), (2, 2));
    assert_eq!(
        (m.model_decisions, m.valid_decisions),
        (asked, asked - prose)
    );
    assert_eq!(
        m.valid_rate,
        Some(f64::from(asked - prose) / f64::from(asked))
    );
    assert_eq!(m.agreement_rate, Some(1.0));
    assert_eq!(m.latency_ms.n as u32, orders + asked);
    assert_eq!(m.wall_time_s.n, 2);
    assert_eq!(m.decisions_per_mission.n, 2);
    assert_eq!(m.order_sources.get("llm"), Some(&2));
    assert!(report.policies["rule"].llm.is_none());
    assert_eq!(report.llm_runs.len(), 2);
    let g = report.groups.iter().find(|g| g.policy == "llm").unwrap();
    assert_eq!(g.metrics.llm.as_ref(), Some(m));

    // The text report says the same.
    assert!(
        stdout.contains("LLM figures [llm]: 2 episodes, mission success 2/2"),
        "{stdout}"
    );
    let valid_line = format!(
        "valid without fallback: {}/{} = {:.1}%",
        asked - prose,
        asked,
        100.0 * f64::from(asked - prose) / f64::from(asked)
    );
    assert!(
        stdout.contains(&valid_line),
        "{valid_line} not in\n{stdout}"
    );
    assert!(stdout.contains("LLM figures per episode:"), "{stdout}");
    for r in &llm {
        assert!(stdout.contains(&r.id), "{} not in\n{stdout}", r.id);
    }
}

#[test]
fn simulated_time_follows_wall_time_while_a_request_is_in_flight_in_eval() {
    // A model that takes 0.5 s per answer. Without pacing the simulator
    // would run at thousands of times real time while it waits (tens of
    // simulated minutes per answer); with it, the wait costs the mission
    // about as much simulated time as it took.
    let slow = ChatServer::with_handler(|req, _| {
        let inner = if is_order_request(req) {
            Reply::content(ORDER_JSON)
        } else {
            match req.message("user").as_deref().and_then(decision_reply) {
                Some(a) => Reply::content(a),
                None => Reply::Status(400),
            }
        };
        Reply::delayed(Duration::from_millis(500), inner)
    });
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("eval");
    let o = Command::new(env!("CARGO_BIN_EXE_canopy"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["eval", "--seeds", "1", "--orders", ORDER, "--quiet"])
        .args([
            "--policy",
            "rule",
            "--policy",
            "llm",
            "--llm-model",
            "scripted",
        ])
        .args(["--llm-url", &slow.base_url(), "--out"])
        .arg(&out)
        .output()
        .expect("run canopy eval");
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let records: Vec<Record> = std::fs::read_to_string(out.join("episodes.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let rule = records.iter().find(|r| r.policy == "rule").unwrap();
    let llm = records.iter().find(|r| r.policy == "llm").unwrap();
    let f = llm.llm.as_ref().unwrap();
    let waited: f64 = f.latencies_ms.iter().sum::<f64>() / 1000.0;
    assert!(
        llm.success && rule.success,
        "{} / {}",
        llm.reason,
        rule.reason
    );
    assert!(waited >= 0.5 * f64::from(f.exchanges), "{waited}");
    // The model answers as the rules do, so the two missions drive the same
    // route; the llm one also waited, in simulated time no more than the
    // wall time it waited (plus a tick per exchange and slack for noise).
    let extra = llm.sim_time_s - rule.sim_time_s;
    eprintln!(
        "rule {:.1} s, llm {:.1} s sim; {waited:.1} s waiting over {} exchanges",
        rule.sim_time_s, llm.sim_time_s, f.exchanges
    );
    assert!(
        extra <= 2.0 * waited + 30.0,
        "the llm episode took {extra:.1} s more simulated time than the rule one after {waited:.1} s of waiting: the simulator ran ahead of the wall clock"
    );
}

#[test]
fn eval_set_overrides_every_episode_and_a_bad_one_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let run = |set: &str, out: &str| {
        Command::new(env!("CARGO_BIN_EXE_canopy"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args([
                "eval",
                "--seeds",
                "1",
                "--max-time",
                "5",
                "--quiet",
                "--set",
                set,
            ])
            .arg("--out")
            .arg(dir.path().join(out))
            .output()
            .expect("run canopy eval")
    };
    let o = run("wait_next_action/timeout.seconds=300", "good");
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let sweep = std::fs::read_to_string(dir.path().join("good/sweep.json")).unwrap();
    assert!(
        sweep.contains("wait_next_action/timeout.seconds=300"),
        "{sweep}"
    );
    let o = run("no_such_node.seconds=3", "bad");
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no_such_node"), "{err}");
}
