//! Scaffolding shared by the tests against a real ROS 1 master
//! (tests/ros1.rs, tests/ros1_detect.rs): Debian's `rosmaster` on a free
//! port per test, stopped with SIGTERM; child processes stopped with
//! SIGTERM (then killed) when dropped. A missing master is a failure
//! (scripts/setup/ros1.sh installs it).

// Each test crate uses its own subset.
#![allow(dead_code)]

use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The tests of one crate run one at a time: they measure timings, and two
/// cores are all CI has.
pub static SERIAL: Mutex<()> = Mutex::new(());

/// Debian's Python, where rospy and the ROS tools live.
pub const PY: &str = "/usr/bin/python3";

/// The binary under test.
pub fn canopy() -> &'static str {
    env!("CARGO_BIN_EXE_canopy")
}

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Sends SIGTERM (ROS nodes flush and exit on it).
pub fn sigterm(child: &Child) {
    let _ = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status();
}

/// Waits up to `limit` for the child to exit.
pub fn wait_exit(child: &mut Child, limit: Duration) -> Option<ExitStatus> {
    let t = Instant::now();
    while t.elapsed() < limit {
        if let Ok(Some(s)) = child.try_wait() {
            return Some(s);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    None
}

/// A child process stopped with SIGTERM (then killed) when dropped.
pub struct Proc(pub Child);

impl Proc {
    /// SIGTERM, up to 10 s for it to exit, then SIGKILL; its status.
    pub fn stop(&mut self) -> Option<ExitStatus> {
        if let Ok(Some(s)) = self.0.try_wait() {
            return Some(s);
        }
        sigterm(&self.0);
        if let Some(s) = wait_exit(&mut self.0, Duration::from_secs(10)) {
            return Some(s);
        }
        let _ = self.0.kill();
        self.0.wait().ok()
    }

    /// Waits up to `limit` for it to exit.
    pub fn wait(&mut self, limit: Duration) -> Option<ExitStatus> {
        wait_exit(&mut self.0, limit)
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.stop();
    }
}

/// A rosmaster on a free port, stopped when dropped.
pub struct Master {
    pub uri: String,
    _proc: Proc,
}

impl Master {
    /// Starts `rosmaster --core` and waits until it listens.
    pub fn start(log: &Path) -> Master {
        let port = TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .map(|a| a.port())
            .expect("a free port");
        let out = std::fs::File::create(log).expect("master log");
        let child = Command::new("rosmaster")
            .args(["--core", "-p", &port.to_string()])
            .stdout(out.try_clone().expect("log"))
            .stderr(out)
            .spawn()
            .expect("rosmaster must be installed (scripts/setup/ros1.sh)");
        let p = Proc(child);
        let t = Instant::now();
        while TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(
                t.elapsed() < Duration::from_secs(20),
                "rosmaster did not listen on port {port}"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        Master {
            uri: format!("http://127.0.0.1:{port}/"),
            _proc: p,
        }
    }

    /// A command pointed at this master.
    pub fn cmd(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("ROS_MASTER_URI", &self.uri)
            .env("ROS_HOSTNAME", "127.0.0.1")
            .env("ROS_LOG_DIR", std::env::temp_dir().join("canopy-ros-logs"));
        c
    }

    /// Starts `program` against this master, stdout and stderr into `log`.
    pub fn spawn(&self, program: &str, args: &[&str], log: &Path) -> Proc {
        let out = std::fs::File::create(log).expect("log file");
        let child = self
            .cmd(program)
            .args(args)
            .stdout(out.try_clone().expect("log"))
            .stderr(out)
            .stdin(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {program}: {e}"));
        Proc(child)
    }
}

/// A log's text ("" when missing).
pub fn log_of(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_default()
}

/// A JSON file, or a panic naming it.
pub fn read_json(p: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}\n{text}", p.display()))
}
