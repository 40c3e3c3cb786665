//! canopy on ROS 1 against a real master: Debian's `rosmaster`, started
//! on a free port per test and stopped with SIGTERM; observers and scripted
//! robots are rospy scripts under tests/ros1/ run by Debian's
//! /usr/bin/python3. A missing master or rospy is a failure, never a skip
//! (scripts/setup/ros1.sh installs them).
//!
//! The tests take one master each and run one at a time (a shared lock):
//! they measure timings, and two cores are all CI has.

use canopy_bridge_ros1::msgs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod ros1_common;
use ros1_common::*;

/// Every line of a JSON Lines file parses.
fn assert_jsonl(p: &Path) -> usize {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let mut n = 0;
    for (i, line) in text.lines().enumerate() {
        serde_json::from_str::<serde_json::Value>(line)
            .unwrap_or_else(|e| panic!("{}:{}: {e}", p.display(), i + 1));
        n += 1;
    }
    n
}

fn gen_apriltag_py(dir: &Path) {
    let ok = Command::new("bash")
        .arg(repo().join("tests/ros1/gen_apriltag_py.sh"))
        .arg(dir)
        .status()
        .expect("bash");
    assert!(ok.success(), "genpy could not generate apriltag_ros");
}

#[test]
fn every_message_md5sum_matches_debian_rospy() {
    use rosrust::Message;
    let ours: Vec<(String, String, String)> = vec![
        (
            msgs::std_msgs::Header::msg_type(),
            msgs::std_msgs::Header::md5sum(),
            msgs::std_msgs::Header::msg_definition(),
        ),
        (
            msgs::std_msgs::String::msg_type(),
            msgs::std_msgs::String::md5sum(),
            msgs::std_msgs::String::msg_definition(),
        ),
        (
            msgs::std_msgs::Int32::msg_type(),
            msgs::std_msgs::Int32::md5sum(),
            msgs::std_msgs::Int32::msg_definition(),
        ),
        (
            msgs::geometry_msgs::Twist::msg_type(),
            msgs::geometry_msgs::Twist::md5sum(),
            msgs::geometry_msgs::Twist::msg_definition(),
        ),
        (
            msgs::geometry_msgs::PointStamped::msg_type(),
            msgs::geometry_msgs::PointStamped::md5sum(),
            msgs::geometry_msgs::PointStamped::msg_definition(),
        ),
        (
            msgs::geometry_msgs::PoseStamped::msg_type(),
            msgs::geometry_msgs::PoseStamped::md5sum(),
            msgs::geometry_msgs::PoseStamped::msg_definition(),
        ),
        (
            msgs::geometry_msgs::PoseWithCovarianceStamped::msg_type(),
            msgs::geometry_msgs::PoseWithCovarianceStamped::md5sum(),
            msgs::geometry_msgs::PoseWithCovarianceStamped::msg_definition(),
        ),
        (
            msgs::nav_msgs::Odometry::msg_type(),
            msgs::nav_msgs::Odometry::md5sum(),
            msgs::nav_msgs::Odometry::msg_definition(),
        ),
        (
            msgs::nav_msgs::OccupancyGrid::msg_type(),
            msgs::nav_msgs::OccupancyGrid::md5sum(),
            msgs::nav_msgs::OccupancyGrid::msg_definition(),
        ),
        (
            msgs::sensor_msgs::Image::msg_type(),
            msgs::sensor_msgs::Image::md5sum(),
            msgs::sensor_msgs::Image::msg_definition(),
        ),
        (
            msgs::sensor_msgs::CameraInfo::msg_type(),
            msgs::sensor_msgs::CameraInfo::md5sum(),
            msgs::sensor_msgs::CameraInfo::msg_definition(),
        ),
        (
            msgs::visualization_msgs::Marker::msg_type(),
            msgs::visualization_msgs::Marker::md5sum(),
            msgs::visualization_msgs::Marker::msg_definition(),
        ),
        (
            msgs::visualization_msgs::MarkerArray::msg_type(),
            msgs::visualization_msgs::MarkerArray::md5sum(),
            msgs::visualization_msgs::MarkerArray::msg_definition(),
        ),
        (
            msgs::rosgraph_msgs::Clock::msg_type(),
            msgs::rosgraph_msgs::Clock::md5sum(),
            msgs::rosgraph_msgs::Clock::msg_definition(),
        ),
        (
            msgs::apriltag_ros::AprilTagDetection::msg_type(),
            msgs::apriltag_ros::AprilTagDetection::md5sum(),
            msgs::apriltag_ros::AprilTagDetection::msg_definition(),
        ),
        (
            msgs::apriltag_ros::AprilTagDetectionArray::msg_type(),
            msgs::apriltag_ros::AprilTagDetectionArray::md5sum(),
            msgs::apriltag_ros::AprilTagDetectionArray::msg_definition(),
        ),
    ];
    // Generated messages are not empty (rosrust builds empty ones when it
    // finds no definitions).
    for (ty, _, def) in &ours {
        assert!(
            def.lines()
                .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
                .count()
                >= 1,
            "{ty} has an empty definition"
        );
    }
    let grid = msgs::nav_msgs::OccupancyGrid::default();
    assert_eq!(grid.info.width, 0, "OccupancyGrid has its fields");
    let gen = tempfile::tempdir().expect("tempdir");
    gen_apriltag_py(gen.path());
    let mut py = Command::new(PY)
        .arg(repo().join("tests/ros1/md5sums.py"))
        .arg(repo().join("bridge-ros1/msg"))
        .env("PYTHONPATH", gen.path())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("Debian's /usr/bin/python3 with genpy (scripts/setup/ros1.sh)");
    {
        let stdin = py.stdin.as_mut().expect("stdin");
        for (ty, _, _) in &ours {
            writeln!(stdin, "{ty}").expect("write");
        }
    }
    let out = py.wait_with_output().expect("md5sums.py");
    assert!(out.status.success(), "md5sums.py failed");
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let theirs: std::collections::BTreeMap<&str, &str> = text
        .lines()
        .filter_map(|l| {
            let mut f = l.split_whitespace();
            Some((f.next()?, f.next()?))
        })
        .collect();
    for (ty, md5, _) in &ours {
        assert_eq!(
            theirs.get(ty.as_str()).copied(),
            Some(md5.as_str()),
            "md5sum of {ty}\n{text}"
        );
    }
    // The ones rospy gets from Debian's packages, not from our files.
    assert!(
        text.contains("nav_msgs/OccupancyGrid") && text.contains("rospy"),
        "{text}"
    );
}

#[test]
fn default_mission_over_ros_succeeds_observed_by_rospy() {
    let _g = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let m = Master::start(&d.join("master.log"));
    let sim_out = d.join("sim");
    let run_out = d.join("run");
    let sim = m.spawn(
        canopy(),
        &[
            "ros1",
            "sim",
            // The clock at full speed, as the controller ticks.
            "--lockstep",
            "--seed",
            "1",
            "--out",
            sim_out.to_str().unwrap_or_default(),
        ],
        &d.join("sim.log"),
    );
    // The simulator sets /use_sim_time and publishes /clock before the
    // controller starts, so the controller runs on sim time.
    let t = Instant::now();
    while !log_of(&d.join("sim.log")).contains("real time") {
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "sim did not start: {}",
            log_of(&d.join("sim.log"))
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(500));
    let mut run = m.spawn(
        canopy(),
        &["ros1", "run", "--out", run_out.to_str().unwrap_or_default()],
        &d.join("run.log"),
    );
    let done = d.join("done");
    let mut obs = m.spawn(
        PY,
        &[
            repo()
                .join("tests/ros1/observer.py")
                .to_str()
                .unwrap_or_default(),
            d.join("obs.json").to_str().unwrap_or_default(),
            "3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine",
            "240",
            done.to_str().unwrap_or_default(),
        ],
        &d.join("obs.log"),
    );
    let status = wait_exit(&mut run.0, Duration::from_secs(240));
    std::fs::write(&done, "done").expect("done file");
    assert!(
        wait_exit(&mut obs.0, Duration::from_secs(20)).is_some(),
        "observer hung"
    );
    drop(sim);
    let status = status
        .unwrap_or_else(|| panic!("ros1 run did not finish:\n{}", log_of(&d.join("run.log"))));
    assert!(
        status.success(),
        "ros1 run failed: {status}\n{}",
        log_of(&d.join("run.log"))
    );

    let s = read_json(&run_out.join("summary.json"));
    assert_eq!(s["success"], true, "{s}");
    assert_eq!(s["sim_time"], true, "the controller ran on /clock: {s}");
    assert_eq!(s["malformed"], serde_json::json!({}), "{s}");
    // Ground truth from the simulator: every item carried, robot at pickup.
    let truth = read_json(&sim_out.join("ground_truth.json"));
    assert_eq!(truth["in_pickup_zone"], true, "{truth}");
    assert_eq!(
        truth["carried"],
        serde_json::json!({"hamburger": 3, "iced_coffee": 2, "hot_coffee": 3, "medicine": 1}),
        "{truth}"
    );
    assert!(
        s["real_time_factor"].as_f64().unwrap_or(0.0) > 3.0,
        "faster than real time: {s}"
    );

    // What the authors' tools see.
    let o = read_json(&d.join("obs.json"));
    assert_eq!(o["action_errors"], serde_json::json!([]), "{o}");
    assert_eq!(o["entry_errors"], serde_json::json!([]), "{o}");
    let actions = o["actions"].as_array().cloned().unwrap_or_default();
    assert!(actions.len() >= 4, "{o}");
    for a in &actions {
        let dir = a[0].as_str().unwrap_or_default();
        let tgt = a[1].as_str().unwrap_or_default();
        assert!(["left", "straight", "right"].contains(&dir), "{a}");
        assert!(
            [
                "convenience_store",
                "hamburger_store",
                "pharmacy",
                "cafe",
                "continue",
                "pickup"
            ]
            .contains(&tgt),
            "{a}"
        );
    }
    assert_eq!(
        actions.last().and_then(|a| a[1].as_str()),
        Some("pickup"),
        "{o}"
    );
    let entries = o["entries"].as_array().cloned().unwrap_or_default();
    assert!(entries.len() >= 4, "{o}");
    assert_eq!(entries[0]["name"], "junction_1");
    // /cmd_vel: at least the tick rate while driving (20 Hz of sim time, faster than real time).
    let rate = o["cmd_vel_rate_hz"].as_f64().unwrap_or(0.0);
    assert!(rate > 60.0, "/cmd_vel at {rate} msg/s");
    assert!(o["cmd_vel_nonzero"].as_u64().unwrap_or(0) > 1000, "{o}");
    let truth_seen = &o["truth"];
    assert_eq!(
        truth_seen["in_pickup_zone"], true,
        "ground truth topic: {o}"
    );
    // The run files are valid.
    assert!(assert_jsonl(&run_out.join("trace.jsonl")) > 100);
    assert_jsonl(&run_out.join("history.jsonl"));
    let map = read_json(&run_out.join("semantic_map.json"));
    assert!(map.as_array().is_some_and(|a| a.len() >= 4), "{map}");
    assert!(log_of(&run_out.join("historical_robot_trajectory.json"))
        .contains("the robot has stopped at junction 1"));
}

#[test]
fn safety_gate_watchdog_staleness_malformed_overrides_remap_and_sigterm() {
    let _g = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let m = Master::start(&d.join("master.log"));
    gen_apriltag_py(&d.join("py"));
    let ready = d.join("ready");
    let pid_file = d.join("pid");
    let report = d.join("report.json");
    let mut robot = {
        let out = std::fs::File::create(d.join("robot.log")).expect("log");
        let child = m
            .cmd(PY)
            .arg(repo().join("tests/ros1/fake_robot.py"))
            .args([&report, &PathBuf::from("/base/cmd_vel"), &pid_file, &ready])
            .env("PYTHONPATH", d.join("py"))
            .stdout(out.try_clone().expect("log"))
            .stderr(out)
            .spawn()
            .expect("python3");
        Proc(child)
    };
    let t = Instant::now();
    while !ready.exists() {
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "fake robot: {}",
            log_of(&d.join("robot.log"))
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let run_out = d.join("run");
    let mut run = m.spawn(
        canopy(),
        &[
            "ros1",
            "run",
            "--out",
            run_out.to_str().unwrap_or_default(),
            // Remapping and private parameters, as roslaunch passes them.
            "/cmd_vel:=/base/cmd_vel",
            "_wall_avoid/forward_speed:=0.15",
            "_max_age/costmap:=0.5",
        ],
        &d.join("run.log"),
    );
    std::fs::write(&pid_file, run.0.id().to_string()).expect("pid");
    let st = wait_exit(&mut robot.0, Duration::from_secs(90));
    assert!(
        st.is_some_and(|s| s.success()),
        "fake robot failed:\n{}\n{}",
        log_of(&d.join("robot.log")),
        log_of(&d.join("run.log"))
    );
    let code = wait_exit(&mut run.0, Duration::from_secs(10));
    let r = read_json(&report);
    let runlog = log_of(&d.join("run.log"));
    assert_eq!(
        code.and_then(|c| c.code()),
        Some(0),
        "SIGTERM is a clean stop\n{runlog}"
    );
    assert_eq!(r["canopy_seen"], true, "{r}");
    // The base really drove: the scripted pose follows /cmd_vel.
    let moved = r["distance_after_motion_m"].as_f64().unwrap_or(0.0);
    assert!(moved > 0.05, "drove {moved} m: {r}");
    // The override reached wall_avoid; the remapped /cmd_vel carried it.
    assert_eq!(
        r["forward_speeds"],
        serde_json::json!([0.15]),
        "{r}\n{runlog}"
    );
    // A stale grid stops the base within its max age (+ a tick).
    let stale = r["stale_zero_after_s"].as_f64().unwrap_or(9.0);
    assert!(stale <= 0.8, "stale grid zeroed after {stale} s: {r}");
    assert_eq!(r["stale_nonzero_late"], 0, "{r}");
    // Gate 0 mid-motion: a zero Twist at once, then only zeros.
    assert_eq!(r["moving_before_gate_off"], true, "{r}");
    let off = r["gate_off_zero_after_s"].as_f64().unwrap_or(9.0);
    assert!(off <= 0.1, "gate off zeroed after {off} s");
    assert_eq!(r["gate_off_nonzero"], 0, "{r}");
    assert_eq!(r["resumed_after_gate_on"], true, "{r}");
    // Ticks stop (the clock stops): the watchdog zeroes within 200 ms.
    assert_eq!(r["moving_before_clock_stop"], true, "{r}");
    let wd = r["watchdog_zero_after_s"].as_f64().unwrap_or(9.0);
    assert!(wd <= 0.2, "watchdog zeroed after {wd} s");
    assert_eq!(r["watchdog_nonzero_after"], 0, "{r}");
    // SIGTERM: halt, zero Twist, files flushed.
    assert_eq!(r["moving_before_sigterm"], true, "{r}");
    assert_eq!(r["sigterm_last_twist_zero"], true, "{r}");
    let s = read_json(&run_out.join("summary.json"));
    assert_eq!(s["reason"], "stopped by a signal", "{s}");
    assert_eq!(
        s["tree_overrides"].as_u64(),
        Some(3),
        "three wall_avoid nodes (explore, recovery_explore, pickup_explore): {s}"
    );
    assert!(s["watchdog_trips"].as_u64().unwrap_or(0) >= 1, "{s}");
    // The first activation's trace ends at the gate-off; the second
    // activation has its own.
    assert!(assert_jsonl(&run_out.join("trace.jsonl")) > 10);
    assert!(assert_jsonl(&run_out.join("trace.1.jsonl")) > 10);
    assert_jsonl(&run_out.join("history.jsonl"));
    // One malformed message on every input was counted (and the node lived).
    let bad = &s["malformed"];
    for topic in [
        "/activate_main_controller",
        "/input_order_list",
        "/orb_slam3/pose_corrected",
        "/map/local_map/obstacle",
        "/tag_detections",
        "/yolo_rs/xy",
        "/yolo_rs/depth_xyz",
        "/yolo_rs/object_detected",
        "/grasping_success_mark",
    ] {
        assert!(
            bad[topic].as_u64().unwrap_or(0) >= 1,
            "{topic} not counted: {bad}"
        );
        assert!(
            runlog.contains(&format!("malformed message on {topic}")),
            "{topic} not logged"
        );
    }
}

#[test]
fn a_bad_ros_parameter_exits_2_before_anything_moves() {
    let _g = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let m = Master::start(&d.join("master.log"));
    for (arg, want) in [
        (
            "_wall_avoid/forward_speed:=9.0",
            "~wall_avoid/forward_speed",
        ),
        (
            "_wall_avoid/forward_sped:=0.2",
            "has no parameter `forward_sped`",
        ),
        ("_no_such_leaf/speed:=0.2", "no node matches `no_such_leaf`"),
        ("_watchdog_timeout:=-1", "~watchdog_timeout"),
    ] {
        let out = m
            .cmd(canopy())
            .args([
                "ros1",
                "run",
                "--out",
                d.join("run").to_str().unwrap_or_default(),
                arg,
            ])
            .output()
            .expect("canopy");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{arg}: {err}");
        assert!(err.contains(want), "{arg}: {err}");
        // Nothing was advertised: the node stopped before /cmd_vel existed.
        assert!(!d.join("run").join("summary.json").exists(), "{arg}");
    }
    // No master at all is an error too (exit 2 with the URI).
    let out = Command::new(canopy())
        .args(["ros1", "run"])
        .env("ROS_MASTER_URI", "http://127.0.0.1:9/")
        .output()
        .expect("canopy");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot reach the ROS master"));
}

/// The gate and result topics canopy published, in order, for one topic.
fn sent(log: &serde_json::Value, topic: &str) -> Vec<serde_json::Value> {
    log.as_array()
        .map(|a| {
            a.iter()
                .filter(|e| e[1] == topic)
                .map(|e| e[2].clone())
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn gated_main_controller_drives_nodes_speaking_the_original_protocol() {
    let _g = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let m = Master::start(&d.join("master.log"));
    gen_apriltag_py(&d.join("py"));
    let report = d.join("skills.json");
    let done = d.join("done");
    let mut skills = {
        let out = std::fs::File::create(d.join("skills.log")).expect("log");
        let child = m
            .cmd(PY)
            .arg(repo().join("tests/ros1/original_skills.py"))
            .args([report.as_os_str(), done.as_os_str(), "120".as_ref()])
            .env("PYTHONPATH", d.join("py"))
            .stdout(out.try_clone().expect("log"))
            .stderr(out)
            .spawn()
            .expect("python3");
        Proc(child)
    };
    std::thread::sleep(Duration::from_secs(2));
    let run_out = d.join("run");
    let tree = repo().join("trees/ros1/main_controller_gated.yaml");
    let mut run = m.spawn(
        canopy(),
        &[
            "ros1",
            "run",
            "--tree",
            tree.to_str().unwrap_or_default(),
            "--out",
            run_out.to_str().unwrap_or_default(),
            "_start_active:=true",
            // By node name: only the pickup node's duration.
            "_pickup/duration:=1.0",
        ],
        &d.join("run.log"),
    );
    let status = wait_exit(&mut run.0, Duration::from_secs(100));
    std::fs::write(&done, "done").expect("done");
    assert!(
        wait_exit(&mut skills.0, Duration::from_secs(10)).is_some(),
        "skills script hung"
    );
    let runlog = log_of(&d.join("run.log"));
    let status = status.unwrap_or_else(|| {
        panic!(
            "gated run did not finish:\n{runlog}\n{}",
            log_of(&d.join("skills.log"))
        )
    });
    assert!(
        status.success(),
        "{status}\n{runlog}\n{}",
        log_of(&d.join("skills.log"))
    );
    let r = read_json(&report);
    let log = &r["log"];
    assert_eq!(r["cycles"], 3, "{r}");
    // The directions as String triggers, the store label as JSON.
    assert_eq!(
        sent(log, "/activate_pre_entering"),
        vec![
            serde_json::json!("left"),
            serde_json::json!("right"),
            serde_json::json!("straight")
        ],
        "{log}"
    );
    assert_eq!(
        sent(log, "/entering_store_target_label"),
        vec![serde_json::json!("[\"cafe\"]")]
    );
    // Each skill gated on, then off on its result (pickup: on, terminal).
    assert_eq!(
        sent(log, "/activate_entering_store"),
        vec![serde_json::json!(1), serde_json::json!(0)]
    );
    assert_eq!(
        sent(log, "/activate_object_approaching_grasping_node"),
        vec![serde_json::json!(1), serde_json::json!(0)]
    );
    assert_eq!(
        sent(log, "/activate_object_pickup"),
        vec![serde_json::json!(1)]
    );
    let at = sent(log, "/activate_apriltag_approacher");
    assert_eq!(at.len(), 6, "three approaches, each on then off: {at:?}");
    let wa = sent(log, "/activate_wall_avoider");
    assert!(wa.iter().filter(|v| **v == 1).count() >= 3, "{wa:?}");
    let sign = sent(log, "/detecting_sign");
    assert_eq!(sign.iter().filter(|v| **v == 1).count(), 3, "{sign:?}");
    // The MainController's own post-grasp turn: away from the store side
    // (left) → clockwise.
    let wz = r["wz"].as_array().cloned().unwrap_or_default();
    assert!(
        !wz.is_empty() && wz.iter().all(|w| w.as_f64().unwrap_or(0.0) < 0.0),
        "{wz:?}"
    );
    let s = read_json(&run_out.join("summary.json"));
    assert_eq!(s["success"], true, "{s}");
    assert_eq!(s["tree_overrides"], 1, "{s}");
}

#[test]
fn gated_main_controller_drives_canopy_skill_nodes_through_a_mission() {
    let _g = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let m = Master::start(&d.join("master.log"));
    let sim_out = d.join("sim");
    let _sim = m.spawn(
        canopy(),
        &[
            "ros1",
            "sim",
            "--speed",
            "6",
            "--out",
            sim_out.to_str().unwrap_or_default(),
        ],
        &d.join("sim.log"),
    );
    let t = Instant::now();
    while !log_of(&d.join("sim.log")).contains("real time") {
        assert!(t.elapsed() < Duration::from_secs(30), "sim did not start");
        std::thread::sleep(Duration::from_millis(50));
    }
    // The shared order file of the original (grasping writes, the
    // decision maker reads).
    let order = d.join("target_object_grasping.json");
    std::fs::write(
        &order,
        r#"{"hamburger": 1, "iced_coffee": 0, "hot_coffee": 0, "medicine": 0}"#,
    )
    .expect("order file");
    let mut skills = Vec::new();
    for s in [
        "wall-avoider",
        "apriltag-approacher",
        "semantic-mapping",
        "pre-entering",
        "entering-store",
        "object-grasping",
        "object-pickup",
    ] {
        skills.push(m.spawn(
            canopy(),
            &[
                "ros1",
                "skill",
                s,
                "--order-file",
                order.to_str().unwrap_or_default(),
            ],
            &d.join(format!("skill-{s}.log")),
        ));
    }
    let t = Instant::now();
    while !std::fs::read_dir(d).is_ok_and(|r| {
        r.filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with("skill-"))
            .all(|e| log_of(&e.path()).contains("waiting on"))
    }) {
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "skill nodes did not start"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let run_out = d.join("run");
    let tree = repo().join("trees/ros1/main_controller_gated.yaml");
    let mut run = m.spawn(
        canopy(),
        &[
            "ros1",
            "run",
            "--tree",
            tree.to_str().unwrap_or_default(),
            "--out",
            run_out.to_str().unwrap_or_default(),
            "_start_active:=true",
            "_pickup/duration:=1.0",
        ],
        &d.join("run.log"),
    );
    let status = wait_exit(&mut run.0, Duration::from_secs(180));
    let runlog = log_of(&d.join("run.log"));
    let status = status.unwrap_or_else(|| panic!("gated run did not finish:\n{runlog}"));
    assert!(status.success(), "{status}\n{runlog}");
    drop(skills);
    drop(_sim);
    let truth = read_json(&sim_out.join("ground_truth.json"));
    assert_eq!(truth["carried"]["hamburger"], 1, "{truth}");
    assert_eq!(truth["in_pickup_zone"], true, "{truth}");
    let left = read_json(&order);
    assert_eq!(
        left["hamburger"], 0,
        "the grasping node wrote the order file: {left}"
    );
}

#[test]
fn roslaunch_starts_sim_and_controller_from_the_package_wrapper() {
    let _g = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let m = Master::start(&d.join("master.log"));
    let out = d.join("run");
    let log = d.join("launch.log");
    let mut launch = {
        let f = std::fs::File::create(&log).expect("log");
        let child = m
            .cmd("roslaunch")
            .args([
                "canopy_ros1",
                "sim_and_controller.launch",
                "speed:=8",
                "order:=1 hamburger and 1 medicine",
            ])
            .arg(format!("out:={}", out.display()))
            .env("ROS_PACKAGE_PATH", repo().join("ros"))
            .env("CANOPY_BIN", canopy())
            .stdout(f.try_clone().expect("log"))
            .stderr(f)
            .spawn()
            .expect("roslaunch (scripts/setup/ros1.sh)");
        Proc(child)
    };
    let t = Instant::now();
    while !log_of(&log).contains("waiting for /activate_main_controller 1") {
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "roslaunch:\n{}",
            log_of(&log)
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let ok = m
        .cmd("rostopic")
        .args([
            "pub",
            "-1",
            "/activate_main_controller",
            "std_msgs/Int32",
            "1",
        ])
        .stdout(Stdio::null())
        .status()
        .expect("rostopic");
    assert!(ok.success());
    // The controller is `required`: roslaunch stops everything when it ends.
    let st = wait_exit(&mut launch.0, Duration::from_secs(200));
    assert!(st.is_some(), "roslaunch did not end:\n{}", log_of(&log));
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["success"], true, "{s}\n{}", log_of(&log));
    assert_eq!(s["sim_time"], true, "{s}");
}

/// One lockstep mission: `canopy ros1 sim --lockstep` + `canopy ros1 run`
/// started active with its order. (summary.json, ground_truth.json, the
/// trace)
fn lockstep_mission(
    m: &Master,
    d: &Path,
    seed: &str,
) -> (serde_json::Value, serde_json::Value, String) {
    let (sim_out, run_out) = (d.join("sim"), d.join("run"));
    let _sim = m.spawn(
        canopy(),
        &[
            "ros1",
            "sim",
            "--lockstep",
            "--seed",
            seed,
            "--out",
            sim_out.to_str().unwrap_or_default(),
        ],
        &d.join("sim.log"),
    );
    // The simulator sets /use_sim_time before the controller reads it.
    let t = Instant::now();
    while !log_of(&d.join("sim.log")).contains("lockstep") {
        assert!(t.elapsed() < Duration::from_secs(30), "sim did not start");
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(300));
    let mut run = m.spawn(
        canopy(),
        &[
            "ros1",
            "run",
            "--order",
            "2 hamburgers and 1 medicine",
            "--out",
            run_out.to_str().unwrap_or_default(),
            "_start_active:=true",
        ],
        &d.join("run.log"),
    );
    let st = wait_exit(&mut run.0, Duration::from_secs(120));
    assert!(
        st.is_some_and(|s| s.success()),
        "lockstep run: {st:?}\n{}\n{}",
        log_of(&d.join("run.log")),
        log_of(&d.join("sim.log"))
    );
    drop(_sim);
    (
        read_json(&run_out.join("summary.json")),
        read_json(&sim_out.join("ground_truth.json")),
        std::fs::read_to_string(run_out.join("trace.jsonl")).unwrap_or_default(),
    )
}

#[test]
fn lockstep_missions_run_at_full_speed_and_repeat_bit_for_bit() {
    let _g = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().expect("tempdir");
    let m = Master::start(&dir.path().join("master.log"));
    let mut runs = Vec::new();
    for k in 0..2 {
        let d = dir.path().join(format!("try{k}"));
        std::fs::create_dir_all(&d).expect("dir");
        let (s, truth, trace) = lockstep_mission(&m, &d, "4");
        assert_eq!(s["success"], true, "{s}");
        assert_eq!(s["sim_time"], true, "{s}");
        assert_eq!(truth["in_pickup_zone"], true, "{truth}");
        assert_eq!(truth["carried"]["hamburger"], 2, "{truth}");
        assert_eq!(truth["carried"]["medicine"], 1, "{truth}");
        // Not paced: the clock advanced as fast as the controller ticked.
        let (ros, wall) = (
            s["ros_time_s"].as_f64().unwrap_or(0.0),
            s["wall_time_s"].as_f64().unwrap_or(f64::INFINITY),
        );
        assert!(ros > wall, "{ros} s ROS time in {wall} s wall: {s}");
        // The watchdog held: the world does not move between ticks.
        assert_eq!(s["watchdog_trips"], 0, "{s}");
        // Every counted message arrived: the barrier never gave up.
        assert_eq!(s["lockstep_lost"], 0, "{s}");
        assert!(trace.lines().count() > 100, "{trace}");
        runs.push((s, truth, trace));
    }
    // Same world and seed: the same run, tick for tick (the start-up
    // handshake leaves nothing to the order in which nodes connect).
    let (a, b) = (&runs[0], &runs[1]);
    assert_eq!(a.0["ticks"], b.0["ticks"], "{}\n{}", a.0, b.0);
    assert_eq!(a.1["pose"], b.1["pose"], "{}\n{}", a.1, b.1);
    if a.2 != b.2 {
        let (la, lb): (Vec<&str>, Vec<&str>) = (a.2.lines().collect(), b.2.lines().collect());
        let i = la
            .iter()
            .zip(&lb)
            .position(|(x, y)| x != y)
            .unwrap_or(la.len().min(lb.len()));
        panic!(
            "the traces differ first at line {}:\n{}\n{}",
            i + 1,
            la.get(i).unwrap_or(&"<end>"),
            lb.get(i).unwrap_or(&"<end>")
        );
    }
}

#[test]
fn a_skill_node_acts_on_its_gate_and_inputs_at_once() {
    let _g = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let m = Master::start(&d.join("master.log"));
    // One periodic pass every 20 s: anything faster is on input.
    let _skill = m.spawn(
        canopy(),
        &[
            "ros1",
            "skill",
            "wall-avoider",
            "--rate",
            "0.05",
            "_max_age/pose:=5",
            "_max_age/costmap:=5",
            "_watchdog_timeout:=30",
        ],
        &d.join("skill.log"),
    );
    let report = d.join("report.json");
    let mut script = m.spawn(
        PY,
        &[
            repo()
                .join("tests/ros1/tick_on_input.py")
                .to_str()
                .unwrap_or_default(),
            report.to_str().unwrap_or_default(),
            "2",
            "/activate_wall_avoider",
            "/wall_avoider_state",
        ],
        &d.join("script.log"),
    );
    let st = wait_exit(&mut script.0, Duration::from_secs(90));
    assert!(
        st.is_some_and(|s| s.success()),
        "script: {}\n{}",
        log_of(&d.join("script.log")),
        log_of(&d.join("skill.log"))
    );
    let r = read_json(&report);
    assert_eq!(r["canopy_seen"], true, "{r}");
    for key in ["forward_after_s", "turn_after_s"] {
        let v = r[key].as_array().cloned().unwrap_or_default();
        assert_eq!(v.len(), 2, "{r}");
        for x in v {
            let s = x.as_f64().unwrap_or(f64::INFINITY);
            assert!(
                s < 2.0,
                "{key}: {s} s\n{r}\n{}",
                log_of(&d.join("skill.log"))
            );
        }
    }
}

#[test]
fn a_message_is_ticked_on_at_once_not_at_the_next_period() {
    let _g = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let m = Master::start(&d.join("master.log"));
    let run_out = d.join("run");
    // One periodic tick every 20 s: anything faster is a tick on input.
    let mut run = m.spawn(
        canopy(),
        &[
            "ros1",
            "run",
            "--rate",
            "0.05",
            "--order",
            "1 hamburger",
            "--no-trace",
            "--out",
            run_out.to_str().unwrap_or_default(),
            "_tick_on_input:=true",
            "_max_age/pose:=5",
            "_max_age/costmap:=5",
            // Ticks come seconds apart here: not a stall.
            "_watchdog_timeout:=30",
        ],
        &d.join("run.log"),
    );
    let report = d.join("report.json");
    let mut script = m.spawn(
        PY,
        &[
            repo()
                .join("tests/ros1/tick_on_input.py")
                .to_str()
                .unwrap_or_default(),
            report.to_str().unwrap_or_default(),
            "3",
        ],
        &d.join("script.log"),
    );
    let st = wait_exit(&mut script.0, Duration::from_secs(90));
    assert!(
        st.is_some_and(|s| s.success()),
        "script: {}\n{}",
        log_of(&d.join("script.log")),
        log_of(&d.join("run.log"))
    );
    sigterm(&run.0);
    assert!(wait_exit(&mut run.0, Duration::from_secs(10)).is_some());
    let r = read_json(&report);
    assert_eq!(r["canopy_seen"], true, "{r}");
    for key in ["forward_after_s", "turn_after_s"] {
        let v = r[key].as_array().cloned().unwrap_or_default();
        assert_eq!(v.len(), 3, "{r}");
        for x in v {
            // Well inside the 20 s period, with room for a loaded machine.
            let s = x.as_f64().unwrap_or(f64::INFINITY);
            assert!(s < 2.0, "{key}: {s} s\n{r}\n{}", log_of(&d.join("run.log")));
        }
    }
    let s = read_json(&run_out.join("summary.json"));
    assert_eq!(s["tick_on_input"], true, "{s}");
    assert!(s["input_ticks"].as_u64().unwrap_or(0) > 3, "{s}");
}

/// What `roslaunch --args NODE` says the node's command line is.
fn launch_args(file: &str, node: &str, args: &[&str]) -> String {
    let out = Command::new("roslaunch")
        .arg("--args")
        .arg(node)
        .arg(repo().join("ros/canopy_ros1/launch").join(file))
        .args(args)
        .env("ROS_PACKAGE_PATH", repo().join("ros"))
        .output()
        .expect("roslaunch must be installed (scripts/setup/ros1.sh)");
    assert!(
        out.status.success(),
        "roslaunch --args {node} {file} {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn launch_files_take_the_lockstep_argument() {
    // Paced by default; lockstep:=true starts the simulator in lockstep,
    // without a pace.
    let sim = "sim_and_controller.launch";
    let paced = launch_args(sim, "/canopy_sim", &[]);
    assert!(paced.contains("ros1 sim --speed 1.0"), "{paced}");
    assert!(!paced.contains("--lockstep"), "{paced}");
    let locked = launch_args(sim, "/canopy_sim", &["lockstep:=true", "seed:=3"]);
    assert!(locked.contains("ros1 sim --lockstep --seed 3"), "{locked}");
    assert!(!locked.contains("--speed"), "{locked}");
    // start_active:=true is the controller's private parameter.
    let out = Command::new("roslaunch")
        .arg("--dump-params")
        .arg(repo().join("ros/canopy_ros1/launch").join(sim))
        .arg("start_active:=true")
        .env("ROS_PACKAGE_PATH", repo().join("ros"))
        .output()
        .expect("roslaunch");
    let params = String::from_utf8_lossy(&out.stdout);
    assert!(params.contains("/canopy/start_active: true"), "{params}");
    let gated = "gated_with_skills.launch";
    let a = launch_args(gated, "/canopy_sim", &["tree:=t.yaml", "lockstep:=true"]);
    assert!(a.contains("ros1 sim --lockstep"), "{a}");
    let a = launch_args(gated, "/canopy_sim", &["tree:=t.yaml"]);
    assert!(a.contains("ros1 sim") && !a.contains("--lockstep"), "{a}");
}
