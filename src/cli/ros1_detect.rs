//! `canopy ros1 detect`: a YOLO11 ONNX model as a ROS 1 node, in place of
//! the authors' Python detector (`yolo11_3D_ros_node.py` /
//! `yolo_realsense_camera.py`): `sensor_msgs/Image` colour (+ aligned
//! depth + `CameraInfo`) in, `/yolo_rs/xy`, `/yolo_rs/depth_xyz`,
//! `/yolo_rs/object_detected` and `/yolo_rs/image_annotated` out, in the
//! original's formats (docs/ros1.md, "Detector").
//!
//! [`PixelPipeline`] is the frame → detections step shared with `canopy
//! ros1 run --perception onnx`, which runs it in-process on its cameras.
//!
//! Exit codes: 0 stopped by SIGINT/SIGTERM, 2 bad input (model, labels,
//! thresholds, arguments) or no ROS master.

use super::fail2;
use canopy_bridge_ros1::detect::{
    self, CameraFrame, CameraTopics, DepthFrameId, DepthImage, Pinhole, RgbImage, XyZ, YoloOutputs,
};
use canopy_bridge_ros1::node;
use canopy_bridge_ros1::robot::{publisher, Malformed};
use canopy_perception::depth::{back_project, median_depth};
use canopy_perception::track::Tracker;
use canopy_perception::{DepthFrame, Detector, DetectorConfig, Intrinsics, RgbFrame};
use canopy_port::{BBox, Detection};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Largest movement of an object between two frames that keeps its track
/// id, m (as the mission's pixel path).
pub const TRACK_STEP: f64 = crate::pixels::TRACK_STEP;

/// Run a YOLO11 ONNX model as a ROS node (the original's YOLO topics).
#[derive(Args, Debug, Clone)]
#[command(after_help = "\
Examples:
  canopy ros1 detect --model best.onnx
  canopy ros1 detect --model best.onnx /camera/color/image_raw:=/usb_cam/image_raw
  canopy ros1 detect --model best.onnx /camera/depth/image_raw:=/camera/aligned_depth_to_color/image_raw \\
      /camera/depth/camera_info:=/camera/color/camera_info --depth-frame-id class
  rostopic echo /yolo_rs/xy

Subscribes /camera/color/image_raw (rgb8, bgr8, rgba8, bgra8, mono8),
/camera/depth/image_raw (16UC1 mm or 32FC1 m; matched by stamp within
--slop) and /camera/depth/camera_info (K; scaled when the depth image has
another size than the info). Publishes per frame: /yolo_rs/xy (one
PointStamped per box: frame_id = class, x, y = box centre px, z = box
height or 0, stamp = image stamp), /yolo_rs/depth_xyz (XYZ m in the optical
frame for boxes with depth, frame_id `class:track_id` or `class`),
/yolo_rs/object_detected (1 when a point went out, else 0) and
/yolo_rs/image_annotated (rgb8). Remap any of them with from:=to.
Malformed images are counted per topic (~status) and logged; they never
stop the node. docs/ros1.md has the details.

Exit codes: 0 stopped by a signal, 2 bad input or no ROS master.")]
pub struct Cmd {
    /// YOLO11 ONNX detect model.
    #[arg(long, value_name = "FILE")]
    pub model: PathBuf,
    /// Class names, one a line, instead of the model's `names` metadata.
    #[arg(long, value_name = "FILE")]
    pub labels: Option<PathBuf>,
    /// Confidence threshold (the original SIM node used 0.3, its code 0.25).
    #[arg(long, value_name = "P", default_value_t = 0.25)]
    pub conf: f32,
    /// NMS IoU threshold.
    #[arg(long, value_name = "P", default_value_t = 0.45)]
    pub iou: f64,
    /// Largest stamp difference between a colour and its depth image, s.
    #[arg(long, value_name = "S", default_value_t = 0.1)]
    pub slop: f64,
    /// What /yolo_rs/xy carries in z: the box height (px; `canopy ros1 run`
    /// reads it) or 0 (byte for byte the original).
    #[arg(long, value_enum, default_value_t = XyZArg::BoxHeight)]
    pub xy_z: XyZArg,
    /// How /yolo_rs/depth_xyz names points: `class-track` (`class:track_id`,
    /// the REAL node) or `class` (the SIM node).
    #[arg(long, value_enum, default_value_t = DepthIdArg::ClassTrack)]
    pub depth_frame_id: DepthIdArg,
    /// Do not publish /yolo_rs/image_annotated (saves drawing).
    #[arg(long)]
    pub no_annotate: bool,
    /// No progress lines on stderr.
    #[arg(long, short)]
    pub quiet: bool,
    /// ROS arguments: remappings (from:=to), __name:=NAME.
    #[arg(
        value_name = "ROS_ARGS",
        trailing_var_arg = true,
        allow_hyphen_values = true
    )]
    pub ros_args: Vec<String>,
}

/// `--xy-z`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum XyZArg {
    BoxHeight,
    Zero,
}

/// `--depth-frame-id`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum DepthIdArg {
    ClassTrack,
    Class,
}

/// The model and thresholds of a pixel pipeline.
#[derive(Clone, Debug)]
pub struct PipelineSpec {
    pub model: PathBuf,
    pub labels: Option<PathBuf>,
    pub conf: f32,
    pub iou: f64,
    /// Classes the model must have (`canopy ros1 run` needs the trees'
    /// classes; a stand-alone detector needs none).
    pub required: Vec<canopy_port::DetClass>,
}

/// One frame's result.
#[derive(Clone, Debug, Default)]
pub struct FrameResult {
    /// Detections of canopy's classes (points and track ids when depth came).
    pub detections: Vec<Detection>,
    /// The frame with its boxes drawn, when asked for.
    pub annotated: Option<RgbImage>,
}

/// A frame → detections step: the model, the depth lookup (box mapped onto
/// the depth image, median depth, back-projection with the depth image's
/// intrinsics) and the tracker.
pub struct PixelPipeline {
    det: Detector,
    tracker: Tracker,
    depth_scratch: Vec<f32>,
    /// Frames whose inference failed (logged once, counted).
    pub failures: u64,
    /// Frames with depth but no camera info (no points; logged once).
    pub no_info: u64,
    /// Inference time of all frames, s.
    pub busy_s: f64,
    pub frames: u64,
}

/// A box in colour pixels on a depth image of another size (same field of
/// view): edges scale with the image.
fn box_on(b: &BBox, from: (u32, u32), to: (u32, u32)) -> BBox {
    let sx = to.0 as f64 / from.0 as f64;
    let sy = to.1 as f64 / from.1 as f64;
    BBox {
        x1: b.x1 * sx,
        y1: b.y1 * sy,
        x2: b.x2 * sx,
        y2: b.y2 * sy,
    }
}

impl PixelPipeline {
    /// Loads and checks the model (errors name the file and what is wrong).
    pub fn load(spec: &PipelineSpec) -> Result<PixelPipeline, String> {
        let cfg = DetectorConfig {
            conf: spec.conf,
            iou: spec.iou,
            labels: spec.labels.clone(),
            required: spec.required.clone(),
            ..DetectorConfig::default()
        };
        let det = Detector::load(&spec.model, cfg).map_err(|e| e.to_string())?;
        Ok(PixelPipeline {
            det,
            tracker: Tracker::new(TRACK_STEP),
            depth_scratch: Vec::new(),
            failures: 0,
            no_info: 0,
            busy_s: 0.0,
            frames: 0,
        })
    }

    /// The model's class names.
    pub fn names(&self) -> &[String] {
        &self.det.info().names
    }

    /// Runs the model on a frame. Points come from the depth image when
    /// the frame has one and camera info is known: the info is scaled to
    /// the depth image's size (the original indexed its 640x360 depth with
    /// 960x540 colour pixels, docs/original-stack.md O20; here the box is mapped onto the
    /// depth image and back-projected with the depth image's intrinsics).
    pub fn run(&mut self, f: &CameraFrame, annotate: bool) -> FrameResult {
        let t = Instant::now();
        let rgb = match RgbFrame::new(f.rgb.width, f.rgb.height, &f.rgb.data) {
            Ok(r) => r,
            Err(e) => {
                self.failed(&e.to_string());
                return FrameResult::default();
            }
        };
        let fd = match self.det.detect_raw(rgb) {
            Ok(fd) => fd,
            Err(e) => {
                self.failed(&e.to_string());
                return FrameResult::default();
            }
        };
        self.frames += 1;
        let depth: Option<(&DepthImage, Pinhole)> = match (&f.depth, f.info) {
            (Some(d), Some(k)) => Some((d, k.scaled_to(d.width, d.height))),
            (Some(_), None) => {
                if self.no_info == 0 {
                    eprintln!("warning: depth images but no camera info yet: no 3-D points until it comes");
                }
                self.no_info += 1;
                None
            }
            _ => None,
        };
        let info = self.det.info();
        let mut out = FrameResult::default();
        for d in &fd.raw {
            // Classes canopy and the original's nodes do not use are not published.
            let Some(class) = info.classes.get(d.class).copied().flatten() else {
                continue;
            };
            let point = depth.and_then(|(img, k)| {
                let b = box_on(
                    &d.bbox,
                    (f.rgb.width, f.rgb.height),
                    (img.width, img.height),
                );
                let df = DepthFrame {
                    width: img.width,
                    height: img.height,
                    data: &img.data,
                };
                let kk = Intrinsics {
                    fx: k.fx,
                    fy: k.fy,
                    cx: k.cx,
                    cy: k.cy,
                };
                median_depth(&df, &b, &mut self.depth_scratch).map(|z| back_project(&b, z, &kk))
            });
            out.detections.push(Detection {
                class,
                confidence: d.confidence,
                bbox: d.bbox,
                point,
                track_id: None,
            });
        }
        self.tracker.update(&mut out.detections);
        if annotate {
            if let Some(mut pic) =
                image::RgbImage::from_raw(f.rgb.width, f.rgb.height, f.rgb.data.clone())
            {
                crate::cli::detect::draw_boxes(&mut pic, &fd.raw);
                out.annotated = Some(RgbImage {
                    width: f.rgb.width,
                    height: f.rgb.height,
                    data: pic.into_raw(),
                });
            }
        }
        self.busy_s += t.elapsed().as_secs_f64();
        out
    }

    fn failed(&mut self, why: &str) {
        if self.failures < 5 {
            eprintln!("warning: detector: {why} (the frame is skipped)");
        }
        self.failures += 1;
    }
}

/// Counts of a detector node, for `~status` and the exit line.
#[derive(Clone, Copy, Debug, Default)]
struct Counts {
    boxes: u64,
    points: u64,
}

fn check_args(ros_args: &[String]) -> Result<(), String> {
    for a in ros_args {
        if !a.contains(":=") {
            return Err(format!(
                "unexpected argument `{a}` (ROS arguments have the form from:=to)"
            ));
        }
        if a.starts_with('_') && !a.starts_with("__") {
            return Err(format!(
                "`{a}`: canopy ros1 detect takes no private parameters; its settings are flags (see --help)"
            ));
        }
    }
    Ok(())
}

/// Checks the thresholds (also for `canopy ros1 run --perception onnx`).
pub fn check_thresholds(conf: f32, iou: f64, slop: f64) -> Result<(), String> {
    if !(conf.is_finite() && (0.0..=1.0).contains(&conf)) {
        return Err(format!("--conf must be in 0..1, got {conf}"));
    }
    if !(iou.is_finite() && (0.0..=1.0).contains(&iou)) {
        return Err(format!("--iou must be in 0..1, got {iou}"));
    }
    if !(slop.is_finite() && (0.0..=5.0).contains(&slop)) {
        return Err(format!("--slop must be in 0..5 s, got {slop}"));
    }
    Ok(())
}

pub fn run(cmd: Cmd) -> ExitCode {
    if let Err(e) = check_args(&cmd.ros_args) {
        return fail2(e);
    }
    if let Err(e) = check_thresholds(cmd.conf, cmd.iou, cmd.slop) {
        return fail2(e);
    }
    // The model is checked before the node exists: a bad one never
    // appears on the graph.
    let spec = PipelineSpec {
        model: cmd.model.clone(),
        labels: cmd.labels.clone(),
        conf: cmd.conf,
        iou: cmd.iou,
        required: Vec::new(),
    };
    let pipeline = match PixelPipeline::load(&spec) {
        Ok(p) => p,
        Err(e) => return fail2(e),
    };
    if let Err(e) = node::init("yolo11_detector") {
        return fail2(e);
    }
    let stop = match node::stop_flag() {
        Ok(f) => f,
        Err(e) => return fail2(e),
    };
    match node::private_params() {
        Ok(p) if !p.is_empty() => {
            return fail2(format!(
                "canopy ros1 detect takes no private parameters, got ~{} (its settings are flags, see --help)",
                p[0].name
            ))
        }
        Ok(_) => {}
        Err(e) => return fail2(e),
    }
    let mut outputs = match YoloOutputs::advertise(!cmd.no_annotate) {
        Ok(o) => o,
        Err(e) => return fail2(e),
    };
    outputs.xy_z = match cmd.xy_z {
        XyZArg::BoxHeight => XyZ::BoxHeight,
        XyZArg::Zero => XyZ::Zero,
    };
    outputs.depth_frame_id = match cmd.depth_frame_id {
        DepthIdArg::ClassTrack => DepthFrameId::ClassTrack,
        DepthIdArg::Class => DepthFrameId::Class,
    };
    let status = match publisher::<canopy_bridge_ros1::msgs::std_msgs::String>("~status", false) {
        Ok(p) => p,
        Err(e) => return fail2(e),
    };
    let malformed = Malformed::default();
    let pipeline = Arc::new(Mutex::new(pipeline));
    let counts = Arc::new(Mutex::new(Counts::default()));
    let (pl, cn) = (pipeline.clone(), counts.clone());
    let annotate = !cmd.no_annotate;
    let sub = detect::subscribe_camera(
        &CameraTopics::default(),
        cmd.slop,
        malformed.clone(),
        move |f: CameraFrame| {
            let r = lock(&pl).run(&f, annotate);
            let points = outputs.publish(&f.header, &r.detections, r.annotated.as_ref());
            let mut c = lock(&cn);
            c.boxes += r.detections.len() as u64;
            c.points += points as u64;
        },
    );
    let sub = match sub {
        Ok(s) => s,
        Err(e) => return fail2(e),
    };
    if !cmd.quiet {
        let names = lock(&pipeline).names().len();
        eprintln!(
            "canopy ros1 detect: {} ({names} classes, conf {}, iou {}) on {} -> {}, {}, {}",
            cmd.model.display(),
            cmd.conf,
            cmd.iou,
            rosrust::name(),
            detect::topics::XY,
            detect::topics::DEPTH_XYZ,
            detect::topics::OBJECT_DETECTED
        );
    }
    let started = Instant::now();
    let mut last = Instant::now() - Duration::from_secs(1);
    let status_json = || {
        let s = sub.stats();
        let p = lock(&pipeline);
        let c = *lock(&counts);
        serde_json::json!({
            "frames": s.frames,
            "frames_with_depth": s.with_depth,
            "frames_without_matching_depth": s.unsynced,
            "boxes": c.boxes,
            "points": c.points,
            "failed_frames": p.failures,
            "frames_without_camera_info": p.no_info,
            "mean_inference_ms": if p.frames > 0 { 1e3 * p.busy_s / p.frames as f64 } else { 0.0 },
            "malformed": malformed.counts(),
        })
    };
    while !node::should_stop(&stop) {
        if last.elapsed() >= Duration::from_secs(1) {
            last = Instant::now();
            let _ = status.send(canopy_bridge_ros1::contract::string_msg(
                status_json().to_string(),
            ));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    if !cmd.quiet {
        eprintln!(
            "canopy ros1 detect: stopped after {:.1} s: {}",
            started.elapsed().as_secs_f64(),
            status_json()
        );
    }
    ExitCode::SUCCESS
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// Where `canopy ros1 run` takes sign and item detections from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum RunPerception {
    /// The detection topics (/yolo_rs/xy, /yolo_rs/depth_xyz, ...), from a
    /// detector node such as `canopy ros1 detect` or the authors'.
    #[default]
    Topics,
    /// Camera images through --model in this process (the detection topics
    /// are not subscribed).
    Onnx,
}

/// Default camera topics of `canopy ros1 run --perception onnx`.
pub mod run_topics {
    /// The sign camera (colour only).
    pub const SIGN_COLOR: &str = "/sign_camera/image_raw";
    /// The object camera: the detector node's camera topics.
    pub const OBJECT_COLOR: &str = canopy_bridge_ros1::detect::topics::COLOR;
    pub const OBJECT_DEPTH: &str = canopy_bridge_ros1::detect::topics::DEPTH;
    pub const OBJECT_INFO: &str = canopy_bridge_ros1::detect::topics::INFO;
}

/// The pixel-path flags of `canopy ros1 run`.
#[derive(Args, Debug, Clone, Default)]
pub struct RunPixels {
    /// Where sign and item detections come from: `topics` (a detector
    /// node) or `onnx` (camera images through --model in this process:
    /// /sign_camera/image_raw for signs, /camera/color/image_raw +
    /// /camera/depth/image_raw + /camera/depth/camera_info for items).
    #[arg(long, value_enum, default_value_t = RunPerception::Topics)]
    pub perception: RunPerception,
    /// YOLO11 ONNX detect model, for --perception onnx.
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// Class names, one a line, instead of the model's `names` metadata.
    #[arg(long, value_name = "FILE")]
    pub labels: Option<PathBuf>,
    /// Detector confidence threshold, for --perception onnx.
    #[arg(long, value_name = "P", default_value_t = 0.25)]
    pub conf: f32,
    /// Detector NMS IoU threshold, for --perception onnx.
    #[arg(long, value_name = "P", default_value_t = 0.45)]
    pub iou: f64,
    /// Largest stamp difference between a colour and its depth image, s.
    #[arg(long, value_name = "S", default_value_t = 0.1)]
    pub slop: f64,
}

/// The loaded models of `--perception onnx` (one per camera).
pub struct RunModels {
    sign: PixelPipeline,
    object: PixelPipeline,
    slop: f64,
}

impl RunPixels {
    /// Checks the flags and loads the model (twice: each camera has its
    /// own session and tracker). `None` for `--perception topics`.
    pub fn load(&self) -> Result<Option<RunModels>, String> {
        let model = match (self.perception, &self.model) {
            (RunPerception::Topics, None) => {
                if self.labels.is_some() {
                    return Err("--labels needs --perception onnx --model FILE".into());
                }
                return Ok(None);
            }
            (RunPerception::Topics, Some(_)) => {
                return Err("--model is for --perception onnx; add `--perception onnx`".into())
            }
            (RunPerception::Onnx, None) => {
                return Err("--perception onnx needs --model FILE (a YOLO11 ONNX export)".into())
            }
            (RunPerception::Onnx, Some(m)) => m.clone(),
        };
        check_thresholds(self.conf, self.iou, self.slop)?;
        let spec = PipelineSpec {
            model,
            labels: self.labels.clone(),
            conf: self.conf,
            iou: self.iou,
            required: canopy_perception::names::required_classes(),
        };
        Ok(Some(RunModels {
            sign: PixelPipeline::load(&spec)?,
            object: PixelPipeline::load(&spec)?,
            slop: self.slop,
        }))
    }
}

/// The in-process detector of `canopy ros1 run --perception onnx`:
/// dropping it unsubscribes the cameras.
pub struct InProcess {
    sign: detect::CameraSubscription,
    object: detect::CameraSubscription,
    models: [Arc<Mutex<PixelPipeline>>; 2],
}

impl InProcess {
    /// Frames and failures per camera, for `summary.json`.
    pub fn stats(&self) -> serde_json::Value {
        let cam = |s: detect::SyncStats, p: &Arc<Mutex<PixelPipeline>>| {
            let p = lock(p);
            serde_json::json!({
                "frames": s.frames,
                "frames_with_depth": s.with_depth,
                "frames_without_matching_depth": s.unsynced,
                "failed_frames": p.failures,
                "mean_inference_ms": if p.frames > 0 { 1e3 * p.busy_s / p.frames as f64 } else { 0.0 },
            })
        };
        serde_json::json!({
            "sign_camera": cam(self.sign.stats(), &self.models[0]),
            "object_camera": cam(self.object.stats(), &self.models[1]),
        })
    }
}

fn stamp_of(h: &canopy_bridge_ros1::msgs::std_msgs::Header) -> f64 {
    let s = canopy_bridge_ros1::contract::secs(h.stamp);
    if s > 0.0 {
        s
    } else {
        canopy_bridge_ros1::contract::secs(rosrust::now())
    }
}

/// Connects the robot: over the detection topics without models, else fed
/// by the models on the camera topics. A camera image whose size is not
/// the bridge's `~sign_camera` / `~object_camera` size is malformed (the
/// leaves read boxes in those pixels).
pub fn connect_robot(
    cfg: canopy_bridge_ros1::BridgeConfig,
    models: Option<RunModels>,
) -> Result<(canopy_bridge_ros1::RosRobot, Option<InProcess>), String> {
    let Some(m) = models else {
        return canopy_bridge_ros1::RosRobot::connect(cfg)
            .map(|r| (r, None))
            .map_err(|e| e.to_string());
    };
    let (sign_size, object_size) = (cfg.sign_camera, cfg.object_camera);
    let (robot, feed) =
        canopy_bridge_ros1::RosRobot::connect_fed(cfg).map_err(|e| e.to_string())?;
    let malformed = robot.malformed().clone();
    let sign = Arc::new(Mutex::new(m.sign));
    let object = Arc::new(Mutex::new(m.object));
    let sign_topics = CameraTopics {
        color: run_topics::SIGN_COLOR.into(),
        depth: None,
        info: None,
    };
    let size_ok = |f: &CameraFrame, want: canopy_port::CameraInfo, topic: &str, bad: &Malformed| {
        let ok = f.rgb.width == want.width && f.rgb.height == want.height;
        if !ok {
            bad.note(
                topic,
                &canopy_bridge_ros1::contract::ContractError::Bad(format!(
                    "image is {}x{} but the camera is configured as {}x{} (set ~{}/width and ~{}/height)",
                    f.rgb.width,
                    f.rgb.height,
                    want.width,
                    want.height,
                    if topic == run_topics::SIGN_COLOR { "sign_camera" } else { "object_camera" },
                    if topic == run_topics::SIGN_COLOR { "sign_camera" } else { "object_camera" },
                )),
            );
        }
        ok
    };
    let (pl, fd, bad) = (sign.clone(), feed.clone(), malformed.clone());
    let sign_sub = detect::subscribe_camera(&sign_topics, m.slop, malformed.clone(), move |f| {
        if !size_ok(&f, sign_size, run_topics::SIGN_COLOR, &bad) {
            return;
        }
        let mut r = lock(&pl).run(&f, false);
        r.detections
            .retain(|d| d.class.is_direction() || d.class.is_poi());
        fd.signs(stamp_of(&f.header), r.detections);
    })
    .map_err(|e| e.to_string())?;
    let (pl, fd, bad) = (object.clone(), feed, malformed.clone());
    let object_sub =
        detect::subscribe_camera(&CameraTopics::default(), m.slop, malformed, move |f| {
            if !size_ok(&f, object_size, run_topics::OBJECT_COLOR, &bad) {
                return;
            }
            let mut r = lock(&pl).run(&f, false);
            // A grasp needs a point: items without a depth reading are dropped.
            r.detections
                .retain(|d| d.class.is_item() && d.point.is_some());
            fd.objects(stamp_of(&f.header), r.detections);
        })
        .map_err(|e| e.to_string())?;
    Ok((
        robot,
        Some(InProcess {
            sign: sign_sub,
            object: object_sub,
            models: [sign, object],
        }),
    ))
}
