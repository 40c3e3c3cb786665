//! The ROS detector against a real master (as tests/ros1.rs: Debian's
//! `rosmaster` on a free port per test, rospy scripts under tests/ros1/
//! run by /usr/bin/python3): frames the simulator renders are published
//! as `sensor_msgs/Image` + `CameraInfo` by a rospy script, and what comes
//! back is checked as the original's consumers read it.
//!
//! - `canopy ros1 detect`: `/yolo_rs/xy` (frame_id = class, box centre,
//!   z = box height, image stamp), `/yolo_rs/depth_xyz` (`class:track_id`,
//!   metres, optical frame), `/yolo_rs/object_detected`, the annotated
//!   image; rgb8/bgr8 colour, 16UC1 (mm) and 32FC1 (m) depth, a depth image
//!   of half the colour size; malformed messages counted per topic, the
//!   node still answering afterwards.
//! - `canopy ros1 run --perception onnx`: the model in-process on the sign
//!   camera's images reads a signboard into the semantic map, and the
//!   detection topics are not subscribed.
//!
//! Needs `source scripts/setup/perception.sh` (models, ORT_DYLIB_PATH) and
//! scripts/setup/ros1.sh; anything missing is a failure.

use canopy_perception::{DepthFrame, Detector, DetectorConfig, Intrinsics, RgbFrame};
use canopy_port::{DetClass, Detection, Pose2D, Robot};
use canopy_sim::camera::Frame;
use canopy_sim::geom::Vec2;
use canopy_sim::{builtin_world, Sim, SimConfig};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

mod ros1_common;
use ros1_common::*;

fn models() -> PathBuf {
    let dir = std::env::var_os("CANOPY_PERCEPTION_MODELS")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo().join("target/perception-models"));
    assert!(
        dir.join("glyph.onnx").is_file(),
        "test models missing in {}: run `source scripts/setup/perception.sh`",
        dir.display()
    );
    dir
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> String {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p.display().to_string()
}

fn bgr(rgb: &[u8]) -> Vec<u8> {
    rgb.chunks_exact(3)
        .flat_map(|p| [p[2], p[1], p[0]])
        .collect()
}

/// The depth image at half size (every other pixel: exact samples).
fn half(f: &Frame) -> (u32, u32, Vec<f32>) {
    let (w, h) = (f.width / 2, f.height / 2);
    let mut out = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            out.push(f.depth[((2 * y) * f.width + 2 * x) as usize]);
        }
    }
    (w, h, out)
}

fn k_of(focal: f64, cx: f64, cy: f64) -> serde_json::Value {
    serde_json::json!([focal, 0.0, cx, 0.0, focal, cy, 0.0, 0.0, 1.0])
}

fn detector() -> Detector {
    let cfg = DetectorConfig {
        required: Vec::new(),
        ..DetectorConfig::default()
    };
    Detector::load(&models().join("glyph.onnx"), cfg).unwrap()
}

fn detect(det: &mut Detector, f: &Frame, depth: bool) -> Vec<Detection> {
    let rgb = RgbFrame::new(f.width, f.height, &f.rgb).unwrap();
    let k = Intrinsics {
        fx: f.focal,
        fy: f.focal,
        cx: f.cx,
        cy: f.cy,
    };
    let d = DepthFrame {
        width: f.width,
        height: f.height,
        data: &f.depth,
    };
    det.detect(rgb, depth.then_some((&d, &k))).unwrap()
}

fn at(v: &serde_json::Value, stamp: f64) -> Vec<serde_json::Value> {
    v.as_array()
        .unwrap()
        .iter()
        .filter(|m| (m["stamp"].as_f64().unwrap() - stamp).abs() < 1e-6)
        .cloned()
        .collect()
}

/// A board facing the robot from `dist` m and the shelf of a store from
/// 0.35 m, in the built-in mall.
fn poses(sim: &Sim) -> (Pose2D, Pose2D) {
    let w = sim.world();
    let b = &w.boards[1];
    let n = Vec2::from_angle(b.read_heading + std::f64::consts::PI);
    let p = b.center.plus(n.scale(1.0));
    let board = Pose2D {
        x: p.x,
        y: p.y,
        yaw: b.read_heading,
    };
    let st = &w.stores[0];
    let q = st
        .shelf
        .center
        .plus(Vec2::from_angle(st.facing).scale(0.35));
    let shelf = Pose2D {
        x: q.x,
        y: q.y,
        yaw: st.facing + std::f64::consts::PI,
    };
    (board, shelf)
}

#[test]
fn ros1_detect_publishes_the_original_yolo_topics_from_camera_images() {
    let _g = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let world = builtin_world().unwrap();
    let mut sim = Sim::new(world.clone(), SimConfig::ideal(&world));
    let (board_pose, shelf_pose) = poses(&sim);
    let sign_cam = sim.config().sensors.sign_camera.clone();
    let obj_cam = sim.config().sensors.object_camera.clone();

    // Frame A: a signboard, rgb8 + 16UC1 depth (mm) at full size. Boards
    // only: store fronts half hidden by shelves are not signboards.
    let mut boards_only = world.clone();
    boards_only.stores.clear();
    boards_only.objects.clear();
    boards_only.pickup_signs.clear();
    boards_only.reindex();
    let mut sim_a = Sim::new(boards_only.clone(), SimConfig::ideal(&boards_only));
    sim_a.set_pose(board_pose);
    let fa = sim_a.render(&sign_cam, true);
    let truth_a: Vec<Detection> = sim_a
        .sign_detections()
        .map(|f| f.data.clone())
        .unwrap_or_default();
    // Frame B: a shelf, bgr8 + 32FC1 depth (m) at half size, its own K.
    sim.set_pose(shelf_pose);
    let fb = sim.render(&obj_cam, true);
    let truth_b: Vec<Detection> = sim
        .object_detections()
        .map(|f| f.data.clone())
        .unwrap_or_default();
    assert!(truth_a.iter().filter(|d| d.class.is_direction()).count() >= 2);
    assert!(truth_b.len() >= 2, "expected items in view: {truth_b:?}");

    let mm: Vec<u8> = fa
        .depth
        .iter()
        .flat_map(|m| ((m * 1000.0).round().clamp(0.0, 65535.0) as u16).to_le_bytes())
        .collect();
    let (hw, hh, hd) = half(&fb);
    let hd_bytes: Vec<u8> = hd.iter().flat_map(|v| v.to_le_bytes()).collect();
    let grey = vec![128u8; 64 * 48 * 3];
    let frames = serde_json::json!([
        {
            "stamp": 100.0,
            "color": {"file": write(d, "a.rgb", &fa.rgb), "width": fa.width, "height": fa.height,
                      "encoding": "rgb8", "step": fa.width * 3},
            "depth": {"file": write(d, "a.d16", &mm), "width": fa.width, "height": fa.height,
                      "encoding": "16UC1", "step": fa.width * 2},
            "info": {"width": fa.width, "height": fa.height, "K": k_of(fa.focal, fa.cx, fa.cy)},
        },
        {
            "stamp": 101.0,
            "color": {"file": write(d, "b.bgr", &bgr(&fb.rgb)), "width": fb.width, "height": fb.height,
                      "encoding": "bgr8", "step": fb.width * 3},
            "depth": {"file": write(d, "b.d32", &hd_bytes), "width": hw, "height": hh,
                      "encoding": "32FC1", "step": hw * 4},
            "info": {"width": hw, "height": hh,
                     "K": k_of(fb.focal / 2.0, (fb.cx + 0.5) / 2.0 - 0.5, (fb.cy + 0.5) / 2.0 - 0.5)},
        },
        {
            "stamp": 101.5,
            "color": {"file": write(d, "c.rgb", &grey), "width": 64, "height": 48,
                      "encoding": "rgb8", "step": 192},
            "depth": {"file": write(d, "c.d16", &vec![0u8; 64 * 48 * 2]), "width": 64, "height": 48,
                      "encoding": "16UC1", "step": 128},
        },
    ]);
    let bad_img = |enc: &str, w: u32, h: u32, step: u32, n: usize, name: &str| {
        serde_json::json!({"file": write(d, name, &vec![0u8; n]), "width": w, "height": h,
                           "encoding": enc, "step": step})
    };
    let malformed = serde_json::json!([
        {"topic": "color", "stamp": 102.0, "image": bad_img("yuv422", 4, 2, 8, 16, "m1")},
        {"topic": "color", "stamp": 102.1, "image": bad_img("rgb8", 4, 2, 12, 20, "m2")},
        {"topic": "depth", "stamp": 102.2, "image": bad_img("8UC3", 4, 2, 12, 24, "m3")},
        {"topic": "info", "stamp": 102.3, "info": {"width": 4, "height": 2, "K": vec![0.0; 9]}},
    ]);
    let manifest = serde_json::json!({
        "topics": {"color": "/front/image", "depth": "/front/depth", "info": "/front/info"},
        "status_topic": "/detector/status",
        "frames": frames,
        "malformed": malformed,
        "again_stamp": 103.0,
    });
    let man = d.join("manifest.json");
    std::fs::write(&man, manifest.to_string()).unwrap();

    let master = Master::start(&d.join("master.log"));
    let model = models().join("glyph.onnx");
    let det_log = d.join("detect.log");
    let mut node = master.spawn(
        canopy(),
        &[
            "ros1",
            "detect",
            "--model",
            model.to_str().unwrap(),
            "__name:=detector",
            "/camera/color/image_raw:=/front/image",
            "/camera/depth/image_raw:=/front/depth",
            "/camera/depth/camera_info:=/front/info",
        ],
        &det_log,
    );
    let result = d.join("result.json");
    let py_log = d.join("camera_pub.log");
    let mut py = master.spawn(
        PY,
        &[
            repo().join("tests/ros1/camera_pub.py").to_str().unwrap(),
            man.to_str().unwrap(),
            result.to_str().unwrap(),
        ],
        &py_log,
    );
    let st = py.wait(Duration::from_secs(180));
    assert!(
        st.is_some_and(|s| s.success()),
        "camera_pub.py: {st:?}\n{}\ndetector:\n{}",
        log_of(&py_log),
        log_of(&det_log)
    );
    let st = node.stop();
    assert!(st.is_some_and(|s| s.success()), "detector exit {st:?}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&result).unwrap()).unwrap();
    let mut det = detector();

    // Frame A: every box the model finds, at exactly its centre and height,
    // stamped with the image's stamp; the signboard's arrows and icons
    // within 4 px of the simulator's own boxes.
    let want_a = detect(&mut det, &fa, false);
    let xy_a = at(&r["xy"], 100.0);
    assert_eq!(xy_a.len(), want_a.len(), "{xy_a:?}\nwant {want_a:?}");
    for (m, w) in xy_a.iter().zip(&want_a) {
        let (u, v) = w.bbox.center();
        assert_eq!(m["frame_id"].as_str().unwrap(), w.class.label());
        assert_eq!(m["x"].as_f64().unwrap(), u);
        assert_eq!(m["y"].as_f64().unwrap(), v);
        assert_eq!(m["z"].as_f64().unwrap(), w.bbox.y2 - w.bbox.y1);
    }
    let mut centre_err = Vec::new();
    for t in truth_a
        .iter()
        .filter(|t| t.class.is_direction() || t.class.is_poi())
    {
        let (u, v) = t.bbox.center();
        let best = xy_a
            .iter()
            .filter(|m| m["frame_id"] == t.class.label())
            .map(|m| (m["x"].as_f64().unwrap() - u).hypot(m["y"].as_f64().unwrap() - v))
            .fold(f64::INFINITY, f64::min);
        assert!(
            best <= 4.0,
            "{:?} at ({u:.1}, {v:.1}): nearest {best:.1} px",
            t.class
        );
        centre_err.push(best);
    }
    // Board boxes carry depth: the board is 1 m away along the optical axis.
    let dz_a = at(&r["depth_xyz"], 100.0);
    let arrows: Vec<&serde_json::Value> = dz_a
        .iter()
        .filter(|m| {
            let id = m["frame_id"].as_str().unwrap();
            ["left:", "right:", "straight:"]
                .iter()
                .any(|p| id.starts_with(p))
        })
        .collect();
    assert!(!arrows.is_empty(), "{dz_a:?}");
    for m in &arrows {
        let z = m["z"].as_f64().unwrap();
        assert!((z - 1.0).abs() < 0.08, "arrow depth {z}: {m}");
    }

    // Frame B (bgr8, half-size 32FC1 depth with its own K): each item in
    // view as `class:track_id` within 2 cm of the simulator's true point.
    let dz_b = at(&r["depth_xyz"], 101.0);
    let mut point_err = Vec::new();
    for t in &truth_b {
        let p = t.point.unwrap();
        let best = dz_b
            .iter()
            .filter(|m| {
                let id = m["frame_id"].as_str().unwrap();
                let (label, track) = id.split_once(':').expect("class:track_id");
                track.parse::<u32>().expect("a numeric track id");
                label == t.class.label()
            })
            .map(|m| {
                let q = [
                    m["x"].as_f64().unwrap(),
                    m["y"].as_f64().unwrap(),
                    m["z"].as_f64().unwrap(),
                ];
                ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt()
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            best < 0.02,
            "{:?} at {p:?}: nearest {best:.3} m\n{dz_b:?}",
            t.class
        );
        point_err.push(best);
    }
    // The same frame's boxes on /yolo_rs/xy, as the model finds them in RGB.
    let want_b = detect(&mut det, &fb, false);
    assert_eq!(at(&r["xy"], 101.0).len(), want_b.len());
    // Frame C (grey, no depth readings): nothing, and object_detected 0.
    assert!(at(&r["xy"], 101.5).is_empty() && at(&r["depth_xyz"], 101.5).is_empty());
    let od: Vec<i64> = r["object_detected"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_i64().unwrap())
        .collect();
    assert_eq!(od, vec![1, 1, 0, 1], "object_detected per frame");
    // One annotated rgb8 image per frame, at the colour size.
    let ann = r["annotated"].as_array().unwrap();
    assert_eq!(ann.len(), 4);
    assert_eq!(ann[1]["encoding"], "rgb8");
    assert_eq!(ann[1]["width"].as_u64(), Some(fb.width as u64));
    assert_eq!(
        ann[1]["bytes"].as_u64(),
        Some(fb.width as u64 * fb.height as u64 * 3)
    );
    // After the malformed messages the first frame again: the same boxes.
    let again = at(&r["xy"], 103.0);
    assert_eq!(again.len(), xy_a.len());
    // Malformed messages counted per topic (the names the node subscribed).
    let status = r["status"].as_array().unwrap().last().unwrap();
    let bad = &status["malformed"];
    assert_eq!(bad["/camera/color/image_raw"].as_u64(), Some(2), "{status}");
    assert_eq!(bad["/camera/depth/image_raw"].as_u64(), Some(1), "{status}");
    assert_eq!(
        bad["/camera/depth/camera_info"].as_u64(),
        Some(1),
        "{status}"
    );
    assert_eq!(status["frames"].as_u64(), Some(4), "{status}");
    assert_eq!(status["frames_with_depth"].as_u64(), Some(4), "{status}");
    let log = log_of(&det_log);
    assert!(
        log.contains("yuv422") && log.contains("needs 24 bytes"),
        "{log}"
    );
    println!(
        "ros1 detect: {} boxes on frame A (centre error vs the simulator mean {:.2} px), \
         item points error mean {:.1} mm over {} items",
        xy_a.len(),
        centre_err.iter().sum::<f64>() / centre_err.len() as f64,
        1e3 * point_err.iter().sum::<f64>() / point_err.len() as f64,
        point_err.len()
    );
}

#[test]
fn ros1_run_with_the_model_in_process_reads_a_signboard_from_images() {
    let _g = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let world = builtin_world().unwrap();
    let mut sim = Sim::new(world.clone(), SimConfig::ideal(&world));
    let (pose, _) = poses(&sim);
    sim.set_pose(pose);
    let cam = sim.config().sensors.sign_camera.clone();
    let f = sim.render(&cam, false);
    let board = &world.boards[1];
    let mut want: Vec<String> = board
        .arrows
        .iter()
        .map(|a| format!("{} --- {}", a.dir.label(), a.poi.label()))
        .collect();
    want.sort();
    assert!(board.arrows.iter().all(|a| a.dir != DetClass::Apriltag));

    let manifest = serde_json::json!({
        "mode": "stream",
        "rate": 10,
        "topics": {"color": "/sign_camera/image_raw"},
        "pose": {"x": pose.x, "y": pose.y, "qz": (pose.yaw / 2.0).sin(), "qw": (pose.yaw / 2.0).cos()},
        "frames": [{
            "color": {"file": write(d, "s.rgb", &f.rgb), "width": f.width, "height": f.height,
                      "encoding": "rgb8", "step": f.width * 3},
        }],
    });
    let man = d.join("manifest.json");
    std::fs::write(&man, manifest.to_string()).unwrap();
    let tree = d.join("read_sign.yaml");
    std::fs::write(
        &tree,
        "main_tree: read_sign\ntrees:\n  read_sign:\n    semantic_mapping:\n      name: mapping\n      duration: 2.0\n      max_duration: 8.0\n",
    )
    .unwrap();
    let master = Master::start(&d.join("master.log"));
    let py_log = d.join("camera_pub.log");
    let _py = master.spawn(
        PY,
        &[
            repo().join("tests/ros1/camera_pub.py").to_str().unwrap(),
            man.to_str().unwrap(),
            d.join("sent.json").to_str().unwrap(),
        ],
        &py_log,
    );
    let out = d.join("run");
    let run_log = d.join("run.log");
    let model = models().join("glyph.onnx");
    let mut run = master.spawn(
        canopy(),
        &[
            "ros1",
            "run",
            "--tree",
            tree.to_str().unwrap(),
            "--perception",
            "onnx",
            "--model",
            model.to_str().unwrap(),
            "--order",
            "1 hamburger",
            "--out",
            out.to_str().unwrap(),
            "_start_active:=true",
        ],
        &run_log,
    );
    // While it runs: the controller subscribes the camera, not /yolo_rs/xy.
    let t = Instant::now();
    let mut info = String::new();
    while t.elapsed() < Duration::from_secs(30) {
        let o = master
            .cmd("rostopic")
            .args(["info", "/sign_camera/image_raw"])
            .output()
            .unwrap();
        info = String::from_utf8_lossy(&o.stdout).to_string();
        if info.contains("/canopy") {
            break;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    assert!(info.contains("/canopy"), "{info}\n{}", log_of(&run_log));
    let o = master
        .cmd("rostopic")
        .args(["info", "/yolo_rs/xy"])
        .output()
        .unwrap();
    let xy = String::from_utf8_lossy(&o.stdout);
    let subs = xy.split("Subscribers:").nth(1).unwrap_or("");
    assert!(!subs.contains("/canopy"), "{xy}");

    let st = run.wait(Duration::from_secs(90));
    assert!(
        st.is_some_and(|s| s.success()),
        "ros1 run: {st:?}\n{}\n{}",
        log_of(&run_log),
        log_of(&py_log)
    );
    let map: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("semantic_map.json")).unwrap())
            .unwrap();
    let text = map.to_string();
    let pairs: Vec<String> = map
        .as_array()
        .and_then(|a| a.first())
        .and_then(|j| j["poi_pairs"].as_array())
        .unwrap_or_else(|| panic!("no junction in {text}"))
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    assert_eq!(pairs, want, "{text}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let frames = s["perception"]["sign_camera"]["frames"]
        .as_u64()
        .unwrap_or(0);
    assert!(frames >= 2, "{s}");
    assert!(s["success"].as_bool().unwrap(), "{s}");
    println!(
        "ros1 run --perception onnx: {} sign frames, {:.0} ms per inference, pairs {pairs:?}",
        frames,
        s["perception"]["sign_camera"]["mean_inference_ms"]
            .as_f64()
            .unwrap_or(0.0)
    );
}
