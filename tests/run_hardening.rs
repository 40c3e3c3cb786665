//! `canopy run` / `canopy replay` files and secrets: a reused `--out` is
//! refused (`--force` clears it), a killed run leaves current files, a
//! signal stops the run cleanly with exit 130, a failed summary write is
//! reported, URL credentials are never recorded, and replay contacts only
//! an endpoint named on its own command line.

mod common;
use canopy_testkit::oracle::mission_handler;
use canopy_testkit::ChatServer;
use common::{canopy, command as cmd, text};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

fn p(d: &Path) -> String {
    d.display().to_string()
}

fn read_json(p: &Path) -> serde_json::Value {
    let t = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&t).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn lines(p: &Path) -> usize {
    std::fs::read_to_string(p).map_or(0, |t| t.lines().count())
}

/// Starts a full default mission (long enough to be caught mid-run) and
/// waits until its trace is well under way.
fn start_long_run(out: &Path) -> Child {
    let mut child = cmd(&["run", "--quiet", "--out", &p(out)])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn canopy");
    let trace = out.join("trace.jsonl");
    for _ in 0..600 {
        if std::fs::metadata(&trace).map_or(0, |m| m.len()) > 200_000 {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        child.try_wait().expect("try_wait").is_none(),
        "the run ended before the test could act on it"
    );
    child
}

#[test]
fn a_reused_out_directory_is_refused_and_force_clears_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let args = ["run", "--quiet", "--max-time", "20", "--out", &p(&out)];
    let o = canopy(&args);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let history = lines(&out.join("history.jsonl"));
    assert!(history > 0);
    let o = canopy(&args);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(
        err.contains("not empty") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(lines(&out.join("history.jsonl")), history, "untouched");
    let mut forced = args.to_vec();
    forced.push("--force");
    let o = canopy(&forced);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    assert_eq!(
        lines(&out.join("history.jsonl")),
        history,
        "one run's history, not two appended"
    );
    // A file where the directory should be is bad input too.
    let file = dir.path().join("file");
    std::fs::write(&file, "x").unwrap();
    let o = canopy(&["run", "--quiet", "--max-time", "1", "--out", &p(&file)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
}

#[test]
fn a_killed_run_leaves_a_current_summary_and_text_history() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("killed");
    let mut child = start_long_run(&out);
    child.kill().ok();
    child.wait().ok();
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["reason"], "in progress");
    let trace_ticks = lines(&out.join("trace.jsonl")) as u64 - 1;
    let ticks = s["ticks"].as_u64().unwrap();
    // Rewritten once per simulated second (20 ticks); on main it stayed
    // at the start's `ticks: 0`.
    assert!(
        ticks > 0 && ticks + 41 >= trace_ticks,
        "summary at {ticks} ticks, trace at {trace_ticks}"
    );
    assert!(s["sim_time_s"].as_f64().unwrap() > 0.0);
    // The text history is appended per event, like history.jsonl (on main
    // it was written only at the end).
    let events = lines(&out.join("history.jsonl"));
    assert!(events > 0);
    assert!(lines(&out.join("historical_robot_trajectory.json")) > 0);
}

#[test]
fn sigterm_halts_the_tree_flushes_every_file_and_exits_130() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("term");
    let mut child = start_long_run(&out);
    let st = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(st.success());
    let status = child.wait().expect("wait");
    assert_eq!(status.code(), Some(130));
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["reason"], "interrupted");
    assert_eq!(s["success"], false);
    let trace = std::fs::read_to_string(out.join("trace.jsonl")).unwrap();
    let last: serde_json::Value = serde_json::from_str(trace.lines().last().unwrap()).unwrap();
    assert_eq!(last["type"], "end");
    assert_eq!(last["status"], "halted");
    assert!(
        !last["halted"].as_array().unwrap().is_empty(),
        "the running leaves were halted: {last}"
    );
    // Ticks in the summary are the trace's.
    assert_eq!(
        s["ticks"].as_u64().unwrap(),
        trace.lines().count() as u64 - 2
    );
    read_json(&out.join("semantic_map.json"));
    read_json(&out.join("order.json"));
}

#[test]
fn a_failed_summary_write_is_reported_with_a_nonzero_exit() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("nosummary");
    let child = start_long_run(&out);
    // summary.json becomes a directory: every later replacement fails
    // (rename onto a directory is refused). The run replaces the file
    // periodically, so one may land between our remove and create: retry.
    let summary = out.join("summary.json");
    let mut made = false;
    for _ in 0..100 {
        let _ = std::fs::remove_file(&summary);
        match std::fs::create_dir(&summary) {
            Ok(()) => {
                made = true;
                break;
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => panic!("cannot create {}: {e}", summary.display()),
        }
    }
    assert!(made, "the run kept replacing summary.json");
    let o = child.wait_with_output().expect("wait");
    assert_ne!(o.status.code(), Some(0));
    let err = text(&o.stderr);
    assert!(err.contains("cannot write the run summary"), "{err}");
}

#[test]
fn credentials_in_the_llm_url_are_never_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("secret");
    let url = "http://alice:KEY-IN-USERINFO@127.0.0.1:9/v1?api_key=KEY-IN-QUERY";
    let o = canopy(&[
        "run",
        "--quiet",
        "--policy",
        "llm",
        "--llm-url",
        url,
        "--max-time",
        "5",
        "--out",
        &p(&out),
    ]);
    assert!(o.status.code().is_some(), "{}", text(&o.stderr));
    let mut seen = vec![text(&o.stdout), text(&o.stderr)];
    for e in std::fs::read_dir(&out).unwrap().flatten() {
        seen.push(text(&std::fs::read(e.path()).unwrap()));
    }
    for s in &seen {
        assert!(
            !s.contains("KEY-IN-USERINFO") && !s.contains("alice"),
            "{s}"
        );
        assert!(!s.contains("KEY-IN-QUERY"), "{s}");
    }
    let header = std::fs::read_to_string(out.join("trace.jsonl")).unwrap();
    assert!(
        header.contains("127.0.0.1:9"),
        "the endpoint itself is kept"
    );
}

#[test]
fn replay_never_contacts_the_endpoint_a_trace_names() {
    let order = r#"{"hamburger": 3, "iced_coffee": 1, "hot_coffee": 0, "medicine": 1}"#;
    let server = ChatServer::with_handler(mission_handler(order.into(), |_| false));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("llm");
    let o = canopy(&[
        "run",
        "--quiet",
        "--policy",
        "llm",
        "--llm-url",
        &server.base_url(),
        "--max-time",
        "40",
        "--out",
        &p(&out),
    ]);
    assert!(o.status.code().is_some(), "{}", text(&o.stderr));
    let before = server.request_count();
    assert!(before > 0, "the run itself used the model");
    // The user's key in the environment, and CANOPY_LLM_URL pointing at
    // the same server: replay still sends nothing.
    let o = cmd(&[
        "replay",
        &p(&out.join("trace.jsonl")),
        "--out",
        &p(&dir.path().join("replayed")),
    ])
    .env("CANOPY_LLM_API_KEY", "sk-users-own-key")
    .env("CANOPY_LLM_URL", server.base_url())
    .output()
    .unwrap();
    assert!(o.status.code().is_some(), "{}", text(&o.stderr));
    assert_eq!(server.request_count(), before, "no request from replay");
    assert!(server.requests().iter().all(|r| r
        .header("authorization")
        .is_none_or(|a| !a.contains("sk-users-own-key"))));
}

#[test]
fn a_runs_files_go_through_the_writer_thread_which_reports_its_counters() {
    // Every tick line, history event and map replacement is a job on the
    // writer thread (ticks never wait on the disk); the summary says how
    // many there were, how often the bounded queue made a writer wait
    // (back-pressure) and how many failed. The trace is complete at exit.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("queued");
    let o = canopy(&["run", "--quiet", "--max-time", "30", "--out", &p(&out)]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let s = read_json(&out.join("summary.json"));
    let fw = &s["file_writes"];
    let trace_lines = lines(&out.join("trace.jsonl")) as u64;
    let events = lines(&out.join("history.jsonl")) as u64;
    assert!(events > 0);
    let jobs = fw["jobs"].as_u64().unwrap();
    assert!(
        jobs >= trace_lines + events,
        "{jobs} jobs for {trace_lines} trace lines and {events} events"
    );
    assert!(fw["waits"].as_u64().is_some(), "{fw}");
    assert_eq!(fw["failed"], 0, "{fw}");
    assert_eq!(s["io_errors"].as_array().map(Vec::len), Some(0), "{s}");
    let trace = std::fs::read_to_string(out.join("trace.jsonl")).unwrap();
    let last: serde_json::Value = serde_json::from_str(trace.lines().last().unwrap()).unwrap();
    assert_eq!(last["type"], "end", "the queue was flushed before exit");
    let temps: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp."))
        .collect();
    assert!(temps.is_empty(), "{temps:?}");
}
