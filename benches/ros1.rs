//! canopy on ROS 1, measured over loopback against a real master
//! (Debian's `rosmaster`, scripts/setup/ros1.sh):
//!
//! 1. **latency**: a local grid that blocks the way arrives → the
//!    `/cmd_vel` it causes, with `canopy ros1 run --rate 100` on real time
//!    (p50/p99 over many trials; each trial re-opens the gate so wall_avoid
//!    starts in FORWARD again): the first command that no longer drives
//!    forward (wall_avoid stops on the tick that sees the block). The first
//!    turning command is reported too: wall_avoid turns from standstill on
//!    the tick after, so it comes one period later by design. Measured with
//!    the default tick on input (the grid's arrival is ticked on at once)
//!    and, for comparison, with periodic ticks only;
//! 2. **tick jitter** at 100 Hz: |interval − 10 ms| between consecutive
//!    `/cmd_vel` messages while driving with periodic ticks only (one per
//!    tick; transport included), and how late the periodic ticks started
//!    inside the node with tick on input (`tick_lateness_ms` of its
//!    summary.json);
//! 3. **mission over ROS at full speed**: `canopy ros1 sim --lockstep` +
//!    `canopy ros1 run` on `/clock` (the clock advances as the controller
//!    ticks), ROS time, wall time and real-time factor, beside `canopy run`
//!    on the same world, seed and tick rate.
//!
//! `cargo bench --bench ros1` (release); `-- latency` for figures 1 and 2
//! only. `CANOPY_BIN=PATH` measures another build of canopy (two builds in
//! one sitting), `CANOPY_BENCH_OUT=DIR` keeps the nodes' logs and run
//! files. A custom harness: the figures are distributions of events, not
//! of a closure's run time. Sensors are fed
//! like a robot's: pose at 50 Hz, the local grid at 20 Hz.

use canopy_bridge_ros1::contract;
use canopy_bridge_ros1::msgs::{geometry_msgs, nav_msgs, std_msgs};
use canopy_port::{Costmap, Pose2D};
use std::net::{TcpListener, TcpStream};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The binary under test: `CANOPY_BIN` (to compare two builds in one
/// sitting), else the one cargo built.
fn canopy() -> String {
    std::env::var("CANOPY_BIN").unwrap_or_else(|_| env!("CARGO_BIN_EXE_canopy").to_string())
}

struct Kill(Child);

impl Drop for Kill {
    fn drop(&mut self) {
        // A node that already exited must not be signalled: its pid may be
        // gone (kill would complain on stderr in the middle of the report).
        if let Ok(Some(_)) = self.0.try_wait() {
            return;
        }
        let _ = Command::new("kill")
            .args(["-TERM", &self.0.id().to_string()])
            .stderr(Stdio::null())
            .status();
        let t = Instant::now();
        while t.elapsed() < Duration::from_secs(5) {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn master() -> (String, Kill) {
    let port = TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("free port");
    let child = Command::new("rosmaster")
        .args(["--core", "-p", &port.to_string()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("rosmaster (scripts/setup/ros1.sh)");
    let k = Kill(child);
    let t = Instant::now();
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "rosmaster did not start"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    (format!("http://127.0.0.1:{port}/"), k)
}

fn spawn(uri: &str, args: &[&str], log: &Path) -> Kill {
    let f = std::fs::File::create(log).expect("log");
    let child = Command::new(canopy())
        .args(args)
        .env("ROS_MASTER_URI", uri)
        .env("ROS_HOSTNAME", "127.0.0.1")
        .stdout(f.try_clone().expect("log"))
        .stderr(f)
        .spawn()
        .expect("canopy");
    Kill(child)
}

fn pct(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let i = ((v.len() as f64 - 1.0) * p).round() as usize;
    v[i.min(v.len() - 1)]
}

fn grid(blocked: bool) -> Costmap {
    // The original's grid: 200x200 of 0.1 m, robot at cell (50, 100).
    let mut data = vec![0i8; 200 * 200];
    if blocked {
        for row in 95..=105 {
            for col in 52..=56 {
                data[row * 200 + col] = 100;
            }
        }
    }
    Costmap {
        width: 200,
        height: 200,
        resolution: 0.1,
        origin_x: -5.05,
        origin_y: -10.05,
        data,
    }
}

/// A bare TCPROS subscriber of `/cmd_vel`: one thread, stamping each
/// message as its bytes come off the socket. Beside the rosrust
/// subscriber (whose socket-reading thread hands a message through two
/// more threads before the callback runs), it shows what the node itself
/// puts on the wire, as a base driver reading its socket would see it.
mod probe {
    use std::io::{Read, Write};
    use std::net::TcpStream;
    use std::sync::{Arc, Mutex};
    use std::time::Instant;

    fn xmlrpc(uri: &str, method: &str, params: &str) -> std::io::Result<String> {
        let hostport = uri
            .trim_start_matches("http://")
            .trim_end_matches('/')
            .to_string();
        let body = format!(
            "<?xml version=\"1.0\"?><methodCall><methodName>{method}</methodName><params>{params}</params></methodCall>"
        );
        let mut s = TcpStream::connect(&hostport)?;
        write!(
            s,
            "POST /RPC2 HTTP/1.1\r\nHost: {hostport}\r\nContent-Type: text/xml\r\nConnection: close\r\nContent-Length: {}\r\n\r\n{body}",
            body.len()
        )?;
        let mut out = String::new();
        s.read_to_string(&mut out)?;
        Ok(out)
    }

    fn string(v: &str) -> String {
        format!("<param><value><string>{v}</string></value></param>")
    }

    /// The text between `a` and the next `b` after byte `from`.
    fn between<'t>(t: &'t str, from: usize, a: &str, b: &str) -> Option<(&'t str, usize)> {
        let i = t[from..].find(a)? + from + a.len();
        let j = t[i..].find(b)? + i;
        Some((&t[i..j], j))
    }

    /// Subscribes `node`'s `topic` of type `T` directly; every message goes
    /// into `out` as (arrival, linear.x, angular.z) (a Twist's first and
    /// last float).
    pub fn twists<T: rosrust::Message>(
        master: &str,
        node: &str,
        topic: &str,
        out: Arc<Mutex<Vec<(Instant, f64, f64)>>>,
    ) -> Result<(), String> {
        let me = "/canopy_bench_probe";
        let r = xmlrpc(master, "lookupNode", &(string(me) + &string(node)))
            .map_err(|e| e.to_string())?;
        let uri = r
            .rfind("http://")
            .and_then(|i| r[i..].find('<').map(|j| &r[i..i + j]))
            .ok_or(format!("lookupNode {node}: {r}"))?;
        let protos = "<param><value><array><data><value><array><data><value><string>TCPROS</string></value></data></array></value></data></array></value></param>";
        let r = xmlrpc(uri, "requestTopic", &(string(me) + &string(topic) + protos))
            .map_err(|e| e.to_string())?;
        let at = r.find("TCPROS").ok_or(format!("requestTopic: {r}"))?;
        let (host, at) = between(&r, at + 6, "<string>", "</string>").ok_or("no host")?;
        let port = between(&r, at, "<i4>", "</i4>")
            .or_else(|| between(&r, at, "<int>", "</int>"))
            .and_then(|(p, _)| p.trim().parse::<u16>().ok())
            .ok_or(format!("no port: {r}"))?;
        let mut s = TcpStream::connect((host, port)).map_err(|e| e.to_string())?;
        let mut hdr = Vec::new();
        for f in [
            format!("callerid={me}"),
            format!("topic={topic}"),
            format!("md5sum={}", T::md5sum()),
            format!("type={}", T::msg_type()),
            "tcp_nodelay=1".to_string(),
        ] {
            hdr.extend_from_slice(&(f.len() as u32).to_le_bytes());
            hdr.extend_from_slice(f.as_bytes());
        }
        let mut msg = (hdr.len() as u32).to_le_bytes().to_vec();
        msg.extend(hdr);
        s.write_all(&msg).map_err(|e| e.to_string())?;
        let mut len = [0u8; 4];
        s.read_exact(&mut len).map_err(|e| e.to_string())?;
        let mut resp = vec![0u8; u32::from_le_bytes(len) as usize];
        s.read_exact(&mut resp).map_err(|e| e.to_string())?;
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            while s.read_exact(&mut len).is_ok() {
                buf.resize(u32::from_le_bytes(len) as usize, 0);
                if s.read_exact(&mut buf).is_err() || buf.len() < 48 {
                    break;
                }
                let t = Instant::now();
                let f = |i: usize| {
                    let mut b = [0u8; 8];
                    b.copy_from_slice(&buf[i..i + 8]);
                    f64::from_le_bytes(b)
                };
                if let Ok(mut v) = out.lock() {
                    v.push((t, f(0), f(40)));
                }
            }
        });
        Ok(())
    }
}

/// What one session of `canopy ros1 run --rate 100` measured.
struct Session {
    latency_ms: Vec<f64>,
    /// To the first turning command (one tick after the stop).
    turn_latency_ms: Vec<f64>,
    jitter_ms: Vec<f64>,
    /// The same intervals at the bare socket ([`probe`]).
    socket_jitter_ms: Vec<f64>,
    trials: usize,
    /// The node's own summary.json after SIGTERM.
    summary: serde_json::Value,
}

/// Figures 1 and 2: one session of `canopy ros1 run --rate 100`, with
/// `_tick_on_input:=` as given.
fn latency_and_jitter(uri: &str, dir: &Path, tick_on_input: bool) -> Session {
    let name = if tick_on_input {
        "on-input"
    } else {
        "periodic"
    };
    let out = dir.join(format!("run-{name}"));
    let run = spawn(
        uri,
        &[
            "ros1",
            "run",
            "--rate",
            "100",
            "--order",
            "1 hamburger",
            "--no-trace",
            "--quiet",
            "--out",
            out.to_str().unwrap_or_default(),
            if tick_on_input {
                "_tick_on_input:=true"
            } else {
                "_tick_on_input:=false"
            },
        ],
        &dir.join(format!("run-{name}.log")),
    );
    let twists: Arc<Mutex<Vec<(Instant, f64, f64)>>> = Arc::default();
    let t2 = twists.clone();
    let _sub = rosrust::subscribe("/cmd_vel", 100, move |m: geometry_msgs::Twist| {
        if let Ok(mut v) = t2.lock() {
            v.push((Instant::now(), m.linear.x, m.angular.z));
        }
    })
    .expect("subscribe");
    let mut gate =
        rosrust::publish::<std_msgs::Int32>("/activate_main_controller", 10).expect("pub");
    gate.set_latching(true);
    let pose_pub = rosrust::publish::<geometry_msgs::PoseStamped>("/orb_slam3/pose_corrected", 10)
        .expect("pub");
    let grid_pub =
        rosrust::publish::<nav_msgs::OccupancyGrid>("/map/local_map/obstacle", 10).expect("pub");
    let free = grid(false);
    let blocked = grid(true);
    let blocked_now = Arc::new(Mutex::new(false));
    // Pose at 50 Hz and the grid at 20 Hz, in a thread, like a robot.
    let b2 = blocked_now.clone();
    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let s2 = stop.clone();
    let feeder = std::thread::spawn(move || {
        let mut k = 0u64;
        while !s2.load(std::sync::atomic::Ordering::Relaxed) {
            let st = rosrust::now();
            if k.is_multiple_of(2) {
                let mut p = geometry_msgs::PoseStamped::default();
                p.header.stamp = st;
                p.pose = contract::pose3d(Pose2D::default());
                let _ = pose_pub.send(p);
            }
            if k.is_multiple_of(5) {
                let b = b2.lock().map(|b| *b).unwrap_or(false);
                let _ = grid_pub.send(contract::grid_of(
                    if b { &blocked } else { &free },
                    st,
                    "camera_link",
                ));
            }
            k += 1;
            std::thread::sleep(Duration::from_millis(10));
        }
    });
    // Wait for the node.
    let t = Instant::now();
    while !rosrust::topics().is_ok_and(|ts| ts.iter().any(|x| x.name == "/canopy/status")) {
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "canopy ros1 run did not come up"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let raw: Arc<Mutex<Vec<(Instant, f64, f64)>>> = Arc::default();
    // The master may still name the previous session's node for a moment.
    let t = Instant::now();
    while let Err(e) =
        probe::twists::<geometry_msgs::Twist>(uri, "/canopy", "/cmd_vel", raw.clone())
    {
        if t.elapsed() > Duration::from_secs(10) {
            eprintln!("the socket probe of /cmd_vel failed: {e}");
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_millis(500));
    let block_pub =
        rosrust::publish::<nav_msgs::OccupancyGrid>("/map/local_map/obstacle", 10).expect("pub");
    let blocked_msg = grid(true);
    let mut lat = Vec::new();
    let mut lat_turn = Vec::new();
    let mut jitter = Vec::new();
    let mut socket_jitter = Vec::new();
    let trials = 150;
    for _ in 0..trials {
        if let Ok(mut b) = blocked_now.lock() {
            *b = false;
        }
        // Let a free grid arrive before the gate opens.
        std::thread::sleep(Duration::from_millis(50));
        let _ = gate.send(contract::int_msg(1));
        // Drive forward for a while (the jitter sample).
        let t_on = Instant::now();
        loop {
            std::thread::sleep(Duration::from_millis(5));
            let moving = twists
                .lock()
                .map(|v| {
                    v.iter()
                        .rev()
                        .take(20)
                        .filter(|t| t.0 > t_on && t.1 > 0.0)
                        .count()
                })
                .unwrap_or(0);
            if moving >= 20 || t_on.elapsed() > Duration::from_secs(3) {
                break;
            }
        }
        for (src, out) in [(&twists, &mut jitter), (&raw, &mut socket_jitter)] {
            if let Ok(v) = src.lock() {
                let fwd: Vec<Instant> = v
                    .iter()
                    .filter(|t| t.0 > t_on && t.1 > 0.0)
                    .map(|t| t.0)
                    .collect();
                for w in fwd.windows(2) {
                    out.push(((w[1] - w[0]).as_secs_f64() - 0.01).abs() * 1e3);
                }
            }
        }
        // The stimulus: a blocked grid, published now.
        let mut g = contract::grid_of(&blocked_msg, rosrust::now(), "camera_link");
        g.header.stamp = rosrust::now();
        // Only a trial that was driving forward measures anything.
        let driving = twists
            .lock()
            .ok()
            .and_then(|v| v.last().map(|t| t.1 > 0.0))
            .unwrap_or(false);
        if !driving {
            let _ = gate.send(contract::int_msg(0));
            std::thread::sleep(Duration::from_millis(60));
            continue;
        }
        let t0 = Instant::now();
        let _ = block_pub.send(g);
        // The feeder keeps the way blocked from now on (after the stimulus).
        if let Ok(mut b) = blocked_now.lock() {
            *b = true;
        }
        // The reaction: the first command that no longer drives forward
        // (wall_avoid stops on the tick that sees the block), and the
        // first turning one (the tick after: it turns from standstill).
        let (mut stop_at, mut turn_at) = (None, None);
        while t0.elapsed() < Duration::from_millis(500) && turn_at.is_none() {
            if let Ok(v) = twists.lock() {
                let after = v.iter().filter(|t| t.0 > t0);
                for t in after {
                    if stop_at.is_none() && t.1 == 0.0 {
                        stop_at = Some(*t);
                    }
                    if turn_at.is_none() && t.1 == 0.0 && t.2 != 0.0 {
                        turn_at = Some(*t);
                    }
                }
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        if let Some(t) = stop_at {
            lat.push((t.0 - t0).as_secs_f64() * 1e3);
        }
        if let Some(t) = turn_at {
            lat_turn.push((t.0 - t0).as_secs_f64() * 1e3);
        }
        let _ = gate.send(contract::int_msg(0));
        std::thread::sleep(Duration::from_millis(60));
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let _ = feeder.join();
    // SIGTERM: the node writes its summary and exits.
    drop(run);
    Session {
        latency_ms: lat,
        turn_latency_ms: lat_turn,
        jitter_ms: jitter,
        socket_jitter_ms: socket_jitter,
        trials,
        summary: read_json(&out.join("summary.json")),
    }
}

fn read_json(p: &Path) -> serde_json::Value {
    std::fs::read_to_string(p)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default()
}

/// `n=.. p50 .. p99 .. max ..` of `v`, in ms.
fn dist(v: &mut [f64]) -> String {
    format!(
        "n={} p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        v.len(),
        pct(v, 0.5),
        pct(v, 0.99),
        pct(v, 1.0)
    )
}

const ORDER: &str = "3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine";

/// Figure 3: the default mission over ROS with the simulator in lockstep
/// (`/clock` at full speed), beside `canopy run` on the same world and seed.
fn mission(uri: &str, dir: &Path, seed: u64) {
    let sim_dir = dir.join(format!("sim-{seed}"));
    let run_dir = dir.join(format!("mission-{seed}"));
    let seed_s = seed.to_string();
    let sim = spawn(
        uri,
        &[
            "ros1",
            "sim",
            "--lockstep",
            "--seed",
            &seed_s,
            "--out",
            sim_dir.to_str().unwrap_or_default(),
        ],
        &dir.join(format!("sim-{seed}.log")),
    );
    std::thread::sleep(Duration::from_secs(1));
    let mut run = spawn(
        uri,
        &[
            "ros1",
            "run",
            "--order",
            ORDER,
            "--quiet",
            "--no-trace",
            "--out",
            run_dir.to_str().unwrap_or_default(),
            "_start_active:=true",
        ],
        &dir.join(format!("mission-{seed}.log")),
    );
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(600) {
        if let Ok(Some(_)) = run.0.try_wait() {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    drop(run);
    drop(sim);
    let s = read_json(&run_dir.join("summary.json"));
    let truth = read_json(&sim_dir.join("ground_truth.json"));
    println!(
        "mission over ROS, /clock at full speed (ros1 sim --lockstep, seed {seed}, 20 Hz): success {} (ground truth: at pickup {}, carried {}), {:.1} s ROS time in {:.2} s wall = {:.1}x real time, {} ticks, {} lockstep messages lost",
        s["success"],
        truth["in_pickup_zone"],
        truth["carried"],
        s["ros_time_s"].as_f64().unwrap_or(f64::NAN),
        s["wall_time_s"].as_f64().unwrap_or(f64::NAN),
        s["real_time_factor"].as_f64().unwrap_or(f64::NAN),
        s["ticks"],
        s["lockstep_lost"],
    );
    if s.is_null() {
        println!(
            "  (no summary.json: see {})",
            dir.join(format!("mission-{seed}.log")).display()
        );
    }
}

/// `canopy run` on the built-in simulator, no ROS.
fn plain(dir: &Path, seed: u64) {
    let out = Command::new(canopy())
        .args([
            "run",
            "--json",
            "--no-trace",
            "--quiet",
            "--order",
            ORDER,
            "--seed",
        ])
        .arg(seed.to_string())
        .arg("--out")
        .arg(dir.join(format!("plain-{seed}")))
        .output()
        .expect("canopy run");
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_default();
    println!(
        "canopy run (no ROS, same world and seed {seed}, 20 Hz): success {}, {:.1} s simulated in {:.3} s wall = {:.0}x real time, {} ticks",
        s["success"],
        s["sim_time_s"].as_f64().unwrap_or(f64::NAN),
        s["wall_time_s"].as_f64().unwrap_or(f64::NAN),
        s["real_time_factor"].as_f64().unwrap_or(f64::NAN),
        s["ticks"],
    );
}

fn main() {
    // `cargo bench` passes --bench; `cargo test --benches` passes nothing
    // useful: run only when benchmarking.
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    // `CANOPY_BENCH_OUT=DIR` keeps the nodes' logs and run files there.
    let tmp = tempfile::tempdir().expect("tempdir");
    let keep = std::env::var_os("CANOPY_BENCH_OUT").map(std::path::PathBuf::from);
    let dir = keep.as_deref().unwrap_or(tmp.path());
    let _ = std::fs::create_dir_all(dir);
    // `cargo bench --bench ros1 -- latency`: figures 1 and 2 only.
    let only_latency = std::env::args().any(|a| a == "latency");
    let (uri, _m) = master();
    std::env::set_var("ROS_MASTER_URI", &uri);
    std::env::set_var("ROS_HOSTNAME", "127.0.0.1");
    rosrust::try_init_with_options("canopy_bench", false).expect("rosrust init");
    let mut on = latency_and_jitter(&uri, dir, true);
    let mut periodic = latency_and_jitter(&uri, dir, false);
    println!(
        "ros1 latency, blocked grid -> the /cmd_vel it causes (the stop; --rate 100, real time, loopback), tick on input (default): {} [{} trials]",
        dist(&mut on.latency_ms),
        on.trials
    );
    println!(
        "ros1 latency, blocked grid -> first turning /cmd_vel (wall_avoid turns on the tick after it stops), tick on input: {}",
        dist(&mut on.turn_latency_ms)
    );
    println!(
        "ros1 latency, same, periodic ticks only (_tick_on_input:=false): {} [{} trials]",
        dist(&mut periodic.latency_ms),
        periodic.trials
    );
    println!(
        "ros1 tick jitter at 100 Hz, |/cmd_vel interval - 10 ms| while driving, periodic ticks only: {}",
        dist(&mut periodic.jitter_ms)
    );
    println!(
        "ros1 tick jitter at 100 Hz, the same intervals read off the socket (a bare TCPROS subscriber, one thread): {}",
        dist(&mut periodic.socket_jitter_ms)
    );
    let l = &on.summary["tick_lateness_ms"];
    println!(
        "ros1 tick lateness at 100 Hz inside the node (periodic ticks, tick on input on): n={} p50 {} ms, p99 {} ms, max {} ms ({} ticks on input)",
        l["n"], l["p50"], l["p99"], l["max"], on.summary["input_ticks"]
    );
    let l = &periodic.summary["tick_lateness_ms"];
    println!(
        "ros1 tick lateness at 100 Hz inside the node (periodic ticks only): n={} p50 {} ms, p99 {} ms, max {} ms",
        l["n"], l["p50"], l["p99"], l["max"]
    );
    if only_latency {
        return;
    }
    for seed in [1, 2] {
        plain(dir, seed);
        mission(&uri, dir, seed);
    }
}
