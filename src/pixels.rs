//! The pixel path of a mission (`canopy run --perception onnx`): the
//! simulator renders each sign-camera and object-camera frame
//! ([`canopy_sim::camera`]) and this detector turns it into the
//! [`Detection`]s the leaves read, through a YOLO11 ONNX model
//! ([`canopy_perception::Detector`]). The sign stream carries arrows and
//! POI icons (boards and store fronts), the object stream graspable items
//! with 3-D points from the depth image and track ids, as the synthetic
//! streams do.

use crate::mission::PerceptionSpec;
use canopy_perception::track::Tracker;
use canopy_perception::{
    DepthFrame, Detector, DetectorConfig, Intrinsics, PerceptionError, RgbFrame,
};
use canopy_port::Detection;
use canopy_sim::camera::{Frame, FrameDetector};

/// Largest movement of an item between two object frames (15 Hz) that
/// keeps its track id, m.
pub const TRACK_STEP: f64 = 0.04;

/// A [`FrameDetector`] over an ONNX model.
pub struct OnnxFrameDetector {
    det: Detector,
    tracker: Tracker,
    /// Frames whose inference failed (they count as empty frames).
    pub failures: u64,
}

impl OnnxFrameDetector {
    /// Loads and checks the model of `spec`.
    pub fn load(spec: &PerceptionSpec) -> Result<OnnxFrameDetector, PerceptionError> {
        let cfg = DetectorConfig {
            conf: spec.conf,
            iou: spec.iou,
            labels: spec.labels.clone(),
            ..DetectorConfig::default()
        };
        Ok(OnnxFrameDetector {
            det: Detector::load(&spec.model, cfg)?,
            tracker: Tracker::new(TRACK_STEP),
            failures: 0,
        })
    }

    fn run(&mut self, f: &Frame, with_depth: bool) -> Vec<Detection> {
        let Ok(rgb) = RgbFrame::new(f.width, f.height, &f.rgb) else {
            self.failed("the rendered frame has the wrong size");
            return Vec::new();
        };
        let k = Intrinsics {
            fx: f.focal,
            fy: f.focal,
            cx: f.cx,
            cy: f.cy,
        };
        let depth = DepthFrame {
            width: f.width,
            height: f.height,
            data: &f.depth,
        };
        let d = if with_depth && !f.depth.is_empty() {
            Some((&depth, &k))
        } else {
            None
        };
        match self.det.detect(rgb, d) {
            Ok(v) => v,
            Err(e) => {
                self.failed(&e.to_string());
                Vec::new()
            }
        }
    }

    fn failed(&mut self, why: &str) {
        if self.failures == 0 {
            eprintln!("warning: perception: {why} (such frames count as empty)");
        }
        self.failures += 1;
    }
}

impl FrameDetector for OnnxFrameDetector {
    fn sign_frame(&mut self, frame: &Frame) -> Vec<Detection> {
        let mut v = self.run(frame, false);
        v.retain(|d| d.class.is_direction() || d.class.is_poi());
        v
    }

    fn object_frame(&mut self, frame: &Frame) -> Vec<Detection> {
        let mut v = self.run(frame, true);
        // A grasp needs a point: items without a depth reading are dropped.
        v.retain(|d| d.class.is_item() && d.point.is_some());
        self.tracker.update(&mut v);
        v
    }
}
