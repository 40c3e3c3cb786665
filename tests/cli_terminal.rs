//! What a person at a terminal sees versus a pipe: colour only on a
//! terminal (a real pseudo-terminal from util-linux `script`), none with
//! `NO_COLOR` or when piped; the live progress line of `canopy run`; a
//! closed stdout pipe ends a run quietly with its files complete; and the
//! summary's failure list reads cleanly.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const ESC: &str = "\u{1b}[";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_canopy")
}

fn canopy_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(bin());
    c.args(args).current_dir(root());
    c.env_remove("NO_COLOR")
        .env_remove("CLICOLOR_FORCE")
        .env_remove("CLICOLOR");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("canopy runs")
}

/// Runs `canopy args` on a pseudo-terminal (stdout and stderr both),
/// returning what the terminal showed.
fn on_terminal(args: &[&str], env: &[(&str, &str)]) -> String {
    let quoted: Vec<String> = std::iter::once(bin())
        .chain(args.iter().copied())
        .map(|a| format!("'{}'", a.replace('\'', "'\\''")))
        .collect();
    let mut c = Command::new("script");
    c.args(["-qefc", &quoted.join(" "), "/dev/null"])
        .current_dir(root())
        .stdin(Stdio::null());
    c.env_remove("NO_COLOR")
        .env_remove("CLICOLOR_FORCE")
        .env_remove("CLICOLOR");
    c.env("TERM", "xterm-256color");
    for (k, v) in env {
        c.env(k, v);
    }
    let o = c
        .output()
        .unwrap_or_else(|e| panic!("util-linux `script` is needed for a terminal ({e})"));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

fn a_run(dir: &Path, extra: &[&str]) -> PathBuf {
    let out = dir.join("run");
    let mut args = vec!["run", "-q", "--out"];
    let o = s(&out);
    args.push(&o);
    args.extend_from_slice(extra);
    let r = canopy_env(&args, &[]);
    assert!(
        r.status.code().is_some(),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    out
}

#[test]
fn colour_on_a_terminal_only_and_never_with_no_color() {
    let dir = tempfile::tempdir().unwrap();
    let run = a_run(dir.path(), &["--max-time", "30"]);
    let trace = s(&run.join("trace.jsonl"));
    let commands: [Vec<&str>; 3] = [
        vec!["trace", "show", &trace],
        vec!["trace", "transitions", &trace, "--node", "approach"],
        vec!["trace", "stats", &trace],
    ];
    for args in &commands {
        let piped = canopy_env(args, &[]);
        assert!(piped.status.success(), "{args:?}");
        let text = String::from_utf8_lossy(&piped.stdout);
        assert!(text.contains("success"), "{args:?}: {text}");
        assert!(!text.contains(ESC), "{args:?} piped: colour in\n{text}");

        let tty = on_terminal(args, &[]);
        assert!(
            tty.contains(&format!("{ESC}32m")) || tty.contains(";32m"),
            "{args:?} on a terminal: no green in\n{tty}"
        );
        let tty_no = on_terminal(args, &[("NO_COLOR", "1")]);
        assert!(tty_no.contains("success"), "{args:?}: {tty_no}");
        assert!(
            !tty_no.contains(ESC),
            "{args:?} NO_COLOR: colour in\n{tty_no}"
        );
        let forced = canopy_env(args, &[("CLICOLOR_FORCE", "1"), ("NO_COLOR", "1")]);
        assert!(
            !String::from_utf8_lossy(&forced.stdout).contains(ESC),
            "NO_COLOR wins"
        );
    }
    // The run summary's verdict, and check's diagnostics.
    let tty = on_terminal(
        &[
            "run",
            "-q",
            "--max-time",
            "5",
            "--out",
            &s(&dir.path().join("r2")),
        ],
        &[],
    );
    assert!(tty.contains("FAILED"), "{tty}");
    assert!(tty.contains(ESC), "{tty}");
    let tty = on_terminal(&["check", "tests/trees/invalid-unknown-kind.yaml"], &[]);
    assert!(
        tty.contains(&format!("{ESC}1m{ESC}31merror:")) || tty.contains("31m"),
        "{tty}"
    );
    let piped = canopy_env(&["check", "tests/trees/invalid-unknown-kind.yaml"], &[]);
    assert!(!String::from_utf8_lossy(&piped.stderr).contains(ESC));
}

#[test]
fn a_long_run_shows_a_live_progress_line_on_a_terminal_only() {
    let dir = tempfile::tempdir().unwrap();
    // The line is redrawn every 0.2 s of wall time, so the run must last
    // several of those: an order the mall cannot fill (it holds 6
    // medicines) runs to the 600 s bound, about a second in a debug build.
    let args = [
        "run",
        "--order",
        "9 medicines",
        "--max-time",
        "600",
        "--out",
        &s(&dir.path().join("a")),
    ];
    let tty = on_terminal(&args, &[]);
    assert!(
        tty.contains("\r  t = "),
        "no progress line on a terminal:\n{tty:?}"
    );
    assert!(
        tty.contains("collected 0/9") || tty.contains("collected "),
        "{tty:?}"
    );
    // Erased before the summary.
    assert!(tty.contains("\r\u{1b}[K"), "{tty:?}");
    let piped = canopy_env(
        &[
            "run",
            "--max-time",
            "120",
            "--out",
            &s(&dir.path().join("b")),
        ],
        &[],
    );
    let err = String::from_utf8_lossy(&piped.stderr);
    assert!(!err.contains("t = "), "progress line on a pipe: {err:?}");
    let quiet = on_terminal(
        &[
            "run",
            "-q",
            "--max-time",
            "120",
            "--out",
            &s(&dir.path().join("c")),
        ],
        &[],
    );
    assert!(
        !quiet.contains("\r  t = "),
        "--quiet shows progress: {quiet:?}"
    );
}

#[test]
fn a_closed_stdout_pipe_ends_a_run_quietly_with_its_files_complete() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let snap = dir.path().join("end.png");
    let mut child = Command::new(bin())
        .args(["run", "--out", &s(&out), "--snapshot", &s(&snap)])
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // `| head -0`: the reader goes away before the program writes.
    drop(child.stdout.take());
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let status = child.wait().unwrap();
    assert!(!err.contains("panicked"), "{err}");
    assert!(!err.contains("Broken pipe"), "{err}");
    use std::os::unix::process::ExitStatusExt;
    assert!(
        status.signal() == Some(libc_sigpipe()) || status.code() == Some(0),
        "{status:?}: {err}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "success");
    assert!(
        snap.is_file(),
        "the snapshot is drawn before stdout is written"
    );
    let trace = std::fs::read_to_string(out.join("trace.jsonl")).unwrap();
    assert!(trace
        .lines()
        .last()
        .unwrap_or_default()
        .contains("\"type\":\"end\""));
}

fn libc_sigpipe() -> i32 {
    13
}

#[test]
fn recoveries_in_the_summary_are_stamped_and_say_recovery_once() {
    let dir = tempfile::tempdir().unwrap();
    let run = a_run(
        dir.path(),
        &["--fault", "tag_dropout=0.9", "--max-time", "60"],
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert!(summary["recoveries"].as_u64().unwrap_or(0) > 0, "{summary}");
    let failures: Vec<&str> = summary["failures"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|f| f.as_str())
        .collect();
    assert!(
        failures.iter().any(|f| f.contains("recover")),
        "{failures:?}"
    );
    for f in &failures {
        assert!(f.starts_with("t="), "unstamped: {f}");
        assert!(!f.contains("recovery: recovery:"), "repeated prefix: {f}");
    }
}
