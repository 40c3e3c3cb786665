//! canopy-perception: from pixels to the [`canopy_port::Detection`]s the
//! leaves consume.
//!
//! - [`Detector`]: a YOLO11 ONNX model as ultralytics exports it (input
//!   `[1,3,H,W]` RGB 0–1, output `[1,4+nc,N]` or `[1,N,4+nc]` with boxes as
//!   centre x, centre y, width, height in input pixels, then one score per
//!   class), run through ONNX Runtime ([`runtime`] finds the shared library);
//! - [`letterbox`](mod@letterbox): ultralytics' preprocessing (aspect kept, grey 114
//!   padding, centred, bilinear resize) and the inverse box mapping;
//! - [`decode`](mod@decode): confidence threshold, best class per anchor and per-class
//!   NMS;
//! - [`depth`]: the median depth in a box back-projected with the camera
//!   intrinsics (the original's `/yolo_rs/depth_xyz`);
//! - [`names`]: class names from the model's metadata (ultralytics' Python
//!   dict text) or a labels file, mapped onto canopy's classes;
//! - [`track`]: track ids for item detections across frames.
//!
//! This crate knows neither the simulator nor ROS: it takes RGB8 frames
//! ([`RgbFrame`]) and depth frames ([`depth::DepthFrame`]) from anyone.
//! docs/perception.md is the user's guide.

pub mod decode;
pub mod depth;
pub mod detector;
pub mod error;
pub mod letterbox;
pub mod names;
pub mod runtime;
pub mod track;

pub use decode::{decode, nms, Layout, RawDetection};
pub use depth::{DepthFrame, Intrinsics};
pub use detector::{Detector, DetectorConfig, ModelInfo};
pub use error::PerceptionError;
pub use letterbox::{letterbox, Letterbox};

/// An RGB8 image borrowed from its owner: row-major, 3 bytes per pixel,
/// no row padding.
#[derive(Clone, Copy, Debug)]
pub struct RgbFrame<'a> {
    pub width: u32,
    pub height: u32,
    pub data: &'a [u8],
}

impl<'a> RgbFrame<'a> {
    /// Checks that `data` holds `width * height * 3` bytes.
    pub fn new(width: u32, height: u32, data: &'a [u8]) -> Result<Self, PerceptionError> {
        let need = width as usize * height as usize * 3;
        if width == 0 || height == 0 || data.len() != need {
            return Err(PerceptionError::Frame(format!(
                "an RGB frame of {width}x{height} needs {need} bytes, got {}",
                data.len()
            )));
        }
        Ok(RgbFrame {
            width,
            height,
            data,
        })
    }
}
