//! The camera side of a ROS detector node (`canopy ros1 detect`, and
//! `canopy ros1 run --perception onnx`): `sensor_msgs/Image` and
//! `CameraInfo` in, the original YOLO node's topics out (docs/ros1.md,
//! "Detector").
//!
//! - [`rgb_of`], [`depth_of`], [`pinhole_of`]: checked conversions of the
//!   camera messages (`rgb8`, `bgr8`, `rgba8`, `bgra8`, `mono8`; depth
//!   `16UC1`/`mono16` in millimetres and `32FC1` in metres, either byte
//!   order). Anything out of contract is a [`ContractError`] naming what is
//!   wrong; the subscriber counts and logs it and goes on.
//! - [`subscribe_camera`]: a colour stream with an optional aligned depth
//!   stream and camera info, matched by stamp within a slop (the original
//!   used an approximate-time synchroniser, slop 0.1 s), handed to a
//!   callback one [`CameraFrame`] at a time.
//! - [`YoloOutputs`]: `/yolo_rs/xy`, `/yolo_rs/depth_xyz`,
//!   `/yolo_rs/object_detected` and `/yolo_rs/image_annotated` in the
//!   original's formats ([`contract::point_of_sign`],
//!   [`contract::point_of_object`]), so `canopy ros1 run` and the authors'
//!   nodes read them unchanged.
//!
//! Nothing here runs a model: the CLI joins these to canopy-perception.

// Generated ROS messages have many fields; filling a default one field by
// field reads like the message definition.
#![allow(clippy::field_reassign_with_default)]

use crate::contract::{self, ContractError};
use crate::msgs::{geometry_msgs, sensor_msgs, std_msgs};
use crate::robot::{publisher, Malformed};
use crate::BridgeError;
use canopy_port::Detection;
use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard};

/// Default topic names of the detector.
pub mod topics {
    /// Colour image (the original's camera colour stream).
    pub const COLOR: &str = "/camera/color/image_raw";
    /// Depth image aligned with the colour image.
    pub const DEPTH: &str = "/camera/depth/image_raw";
    /// Intrinsics of the depth (or colour) image.
    pub const INFO: &str = "/camera/depth/camera_info";
    /// The colour image with the boxes drawn (rgb8).
    pub const ANNOTATED: &str = "/yolo_rs/image_annotated";
    pub const XY: &str = crate::contract::topics::SIGNS_XY;
    pub const DEPTH_XYZ: &str = crate::contract::topics::OBJECTS;
    pub const OBJECT_DETECTED: &str = crate::contract::topics::OBJECT_DETECTED;
}

/// Largest image side accepted, px (a bound against absurd headers).
pub const MAX_SIDE: u32 = 8192;

fn bad<T>(msg: impl Into<String>) -> Result<T, ContractError> {
    Err(ContractError::Bad(msg.into()))
}

/// A colour image as tightly packed RGB8.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    pub data: Vec<u8>,
}

/// A depth image in metres (0: no reading).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DepthImage {
    pub width: u32,
    pub height: u32,
    pub data: Vec<f32>,
}

/// Pinhole intrinsics of an image of `width` x `height` px (from `K`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pinhole {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Pinhole {
    /// The same camera at another resolution (a registered image of the
    /// same field of view, e.g. the original's 640x360 depth beside its
    /// 960x540 colour).
    pub fn scaled_to(&self, width: u32, height: u32) -> Pinhole {
        if width == self.width && height == self.height {
            return *self;
        }
        let sx = width as f64 / self.width as f64;
        let sy = height as f64 / self.height as f64;
        Pinhole {
            width,
            height,
            fx: self.fx * sx,
            fy: self.fy * sy,
            // Pixel-centre convention: centres scale about -0.5.
            cx: (self.cx + 0.5) * sx - 0.5,
            cy: (self.cy + 0.5) * sy - 0.5,
        }
    }
}

/// Checks the geometry common to every image: sides, step, data length.
fn geometry(img: &sensor_msgs::Image, bpp: u32) -> Result<usize, ContractError> {
    let (w, h) = (img.width, img.height);
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
        return bad(format!(
            "image of {w}x{h} px (each side must be 1..={MAX_SIDE})"
        ));
    }
    let row = w as u64 * bpp as u64;
    if (img.step as u64) < row {
        return bad(format!(
            "step {} is shorter than a row of {w} px of `{}` ({row} bytes)",
            img.step, img.encoding
        ));
    }
    let need = img.step as u64 * h as u64;
    if img.data.len() as u64 != need {
        return bad(format!(
            "{}x{} `{}` with step {} needs {need} bytes of data, got {}",
            w,
            h,
            img.encoding,
            img.step,
            img.data.len()
        ));
    }
    Ok(img.step as usize)
}

/// A colour image from an Image message (`rgb8`, `bgr8`, `rgba8`,
/// `bgra8`, `mono8`; rows may be padded).
pub fn rgb_of(img: &sensor_msgs::Image) -> Result<RgbImage, ContractError> {
    let enc = img.encoding.trim().to_ascii_lowercase();
    // (bytes per pixel, index of r, g, b)
    let (bpp, ix) = match enc.as_str() {
        "rgb8" => (3, [0, 1, 2]),
        "bgr8" => (3, [2, 1, 0]),
        "rgba8" => (4, [0, 1, 2]),
        "bgra8" => (4, [2, 1, 0]),
        "mono8" | "8uc1" => (1, [0, 0, 0]),
        "" => return bad("colour image without an encoding"),
        other => {
            return bad(format!(
                "colour encoding `{other}` is not supported (rgb8, bgr8, rgba8, bgra8, mono8)"
            ))
        }
    };
    let step = geometry(img, bpp)?;
    let (w, h) = (img.width as usize, img.height as usize);
    let mut data = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        let row = &img.data[y * step..y * step + w * bpp as usize];
        for px in row.chunks_exact(bpp as usize) {
            data.extend_from_slice(&[px[ix[0]], px[ix[1]], px[ix[2]]]);
        }
    }
    Ok(RgbImage {
        width: img.width,
        height: img.height,
        data,
    })
}

/// A depth image in metres from an Image message: `16UC1` (or `mono16`)
/// in millimetres, `32FC1` in metres; `is_bigendian` is honoured. Zero,
/// NaN, infinite and negative values become 0 (no reading).
pub fn depth_of(img: &sensor_msgs::Image) -> Result<DepthImage, ContractError> {
    let enc = img.encoding.trim().to_ascii_uppercase();
    let float = match enc.as_str() {
        "16UC1" | "MONO16" => false,
        "32FC1" => true,
        "" => return bad("depth image without an encoding"),
        other => {
            return bad(format!(
                "depth encoding `{other}` is not supported (16UC1 in mm, 32FC1 in m)"
            ))
        }
    };
    let bpp = if float { 4 } else { 2 };
    let step = geometry(img, bpp)?;
    let big = match img.is_bigendian {
        0 => false,
        1 => true,
        v => return bad(format!("is_bigendian is {v} (expected 0 or 1)")),
    };
    let (w, h) = (img.width as usize, img.height as usize);
    let mut data = Vec::with_capacity(w * h);
    for y in 0..h {
        let row = &img.data[y * step..y * step + w * bpp as usize];
        if float {
            data.extend(row.chunks_exact(4).map(|b| {
                let a = [b[0], b[1], b[2], b[3]];
                let v = if big {
                    f32::from_be_bytes(a)
                } else {
                    f32::from_le_bytes(a)
                };
                if v.is_finite() && v > 0.0 {
                    v
                } else {
                    0.0
                }
            }));
        } else {
            data.extend(row.chunks_exact(2).map(|b| {
                let a = [b[0], b[1]];
                let mm = if big {
                    u16::from_be_bytes(a)
                } else {
                    u16::from_le_bytes(a)
                };
                mm as f32 * 0.001
            }));
        }
    }
    Ok(DepthImage {
        width: img.width,
        height: img.height,
        data,
    })
}

/// The pinhole intrinsics of a CameraInfo (`K`; width and height must be
/// set, `fx`, `fy` positive).
pub fn pinhole_of(m: &sensor_msgs::CameraInfo) -> Result<Pinhole, ContractError> {
    let k = &m.K;
    if m.width == 0 || m.height == 0 || m.width > MAX_SIDE || m.height > MAX_SIDE {
        return bad(format!(
            "camera info of {}x{} px (each side must be 1..={MAX_SIDE})",
            m.width, m.height
        ));
    }
    if !k.iter().all(|v| v.is_finite()) {
        return bad("K has a non-finite entry");
    }
    if !(k[0] > 0.0 && k[4] > 0.0) {
        return bad(format!(
            "K has fx = {}, fy = {} (both must be positive; an uncalibrated camera?)",
            k[0], k[4]
        ));
    }
    Ok(Pinhole {
        width: m.width,
        height: m.height,
        fx: k[0],
        fy: k[4],
        cx: k[2],
        cy: k[5],
    })
}

/// A CameraInfo for a pinhole camera without distortion.
pub fn camera_info_msg(p: &Pinhole, header: std_msgs::Header) -> sensor_msgs::CameraInfo {
    let mut m = sensor_msgs::CameraInfo::default();
    m.header = header;
    m.width = p.width;
    m.height = p.height;
    m.distortion_model = "plumb_bob".into();
    m.D = vec![0.0; 5];
    m.K = [p.fx, 0.0, p.cx, 0.0, p.fy, p.cy, 0.0, 0.0, 1.0];
    m.R = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    m.P = [
        p.fx, 0.0, p.cx, 0.0, 0.0, p.fy, p.cy, 0.0, 0.0, 0.0, 1.0, 0.0,
    ];
    m
}

/// An `rgb8` Image message.
pub fn image_msg(img: &RgbImage, header: std_msgs::Header) -> sensor_msgs::Image {
    let mut m = sensor_msgs::Image::default();
    m.header = header;
    m.width = img.width;
    m.height = img.height;
    m.encoding = "rgb8".into();
    m.is_bigendian = 0;
    m.step = img.width * 3;
    m.data = img.data.clone();
    m
}

/// One colour frame with what belongs to it.
#[derive(Clone, Debug)]
pub struct CameraFrame {
    /// The colour image's header (its stamp is the frame's stamp).
    pub header: std_msgs::Header,
    pub rgb: RgbImage,
    /// The aligned depth image whose stamp is within the slop, if any.
    pub depth: Option<DepthImage>,
    /// The latest camera info, if any came.
    pub info: Option<Pinhole>,
}

/// The topics of one camera.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraTopics {
    pub color: String,
    /// `None`: a colour-only camera (no depth points).
    pub depth: Option<String>,
    pub info: Option<String>,
}

impl Default for CameraTopics {
    fn default() -> Self {
        CameraTopics {
            color: topics::COLOR.into(),
            depth: Some(topics::DEPTH.into()),
            info: Some(topics::INFO.into()),
        }
    }
}

/// How frames were put together, for the node's status.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SyncStats {
    /// Colour frames handed on.
    pub frames: u64,
    /// Of those, frames with a depth image.
    pub with_depth: u64,
    /// Frames handed on without depth although a depth stream delivers
    /// (no depth image within the slop).
    pub unsynced: u64,
}

/// Depth images kept for matching.
const DEPTH_RING: usize = 8;

struct SyncState<F> {
    handler: F,
    depths: VecDeque<(f64, Arc<DepthImage>)>,
    info: Option<Pinhole>,
    /// A colour frame waiting for its depth image.
    pending: Option<(f64, std_msgs::Header, RgbImage)>,
    depth_seen: bool,
    stats: SyncStats,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl<F: FnMut(CameraFrame)> SyncState<F> {
    fn depth_near(&self, stamp: f64, slop: f64) -> Option<Arc<DepthImage>> {
        self.depths
            .iter()
            .map(|(s, d)| ((s - stamp).abs(), d))
            .filter(|(dt, _)| *dt <= slop)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, d)| d.clone())
    }

    fn emit(&mut self, header: std_msgs::Header, rgb: RgbImage, depth: Option<Arc<DepthImage>>) {
        self.stats.frames += 1;
        if depth.is_some() {
            self.stats.with_depth += 1;
        } else if self.depth_seen {
            self.stats.unsynced += 1;
        }
        let frame = CameraFrame {
            header,
            rgb,
            depth: depth.map(|d| Arc::try_unwrap(d).unwrap_or_else(|a| (*a).clone())),
            info: self.info,
        };
        (self.handler)(frame);
    }
}

/// The subscriptions of one camera (dropping it unsubscribes) and its
/// synchronisation counts.
pub struct CameraSubscription {
    stats: Arc<dyn Fn() -> SyncStats + Send + Sync>,
    _subs: Vec<rosrust::Subscriber>,
}

impl CameraSubscription {
    /// How frames were put together so far.
    pub fn stats(&self) -> SyncStats {
        (self.stats)()
    }
}

fn frame_stamp(h: &std_msgs::Header) -> f64 {
    contract::secs(h.stamp)
}

/// Subscribes to a camera: every colour image becomes one [`CameraFrame`]
/// for `handler`, with the depth image whose stamp is nearest within
/// `slop` seconds. A colour image that arrives before its depth image
/// waits for it (at most until the next colour image); with no depth
/// stream delivering, frames go on without depth. Malformed messages are
/// counted in `malformed` under their topic and dropped.
///
/// Queues are one message deep: a detector slower than the camera works
/// on the newest image and skips the rest, as a ROS image node should.
pub fn subscribe_camera<F>(
    cam: &CameraTopics,
    slop: f64,
    malformed: Malformed,
    handler: F,
) -> Result<CameraSubscription, BridgeError>
where
    F: FnMut(CameraFrame) + Send + 'static,
{
    let state = Arc::new(Mutex::new(SyncState {
        handler,
        depths: VecDeque::new(),
        info: None,
        pending: None,
        depth_seen: false,
        stats: SyncStats::default(),
    }));
    let has_depth = cam.depth.is_some();
    let mut subs = Vec::new();
    let sub_err =
        |t: &str, e: rosrust::error::Error| BridgeError::Ros(format!("subscribe {t}: {e}"));

    let (st, bad, topic) = (state.clone(), malformed.clone(), cam.color.clone());
    subs.push(
        rosrust::subscribe(&cam.color, 1, move |m: sensor_msgs::Image| {
            let rgb = match rgb_of(&m) {
                Ok(r) => r,
                Err(e) => return bad.note(&topic, &e),
            };
            let stamp = frame_stamp(&m.header);
            let mut s = lock(&st);
            if !has_depth {
                return s.emit(m.header, rgb, None);
            }
            if let Some(d) = s.depth_near(stamp, slop) {
                return s.emit(m.header, rgb, Some(d));
            }
            // An older frame still waiting goes on without depth.
            if let Some((_, h, r)) = s.pending.take() {
                s.emit(h, r, None);
            }
            if s.depth_seen {
                s.pending = Some((stamp, m.header, rgb));
            } else {
                s.emit(m.header, rgb, None);
            }
        })
        .map_err(|e| sub_err(&cam.color, e))?,
    );
    if let Some(dt) = &cam.depth {
        let (st, bad, topic) = (state.clone(), malformed.clone(), dt.clone());
        subs.push(
            rosrust::subscribe(dt, 2, move |m: sensor_msgs::Image| {
                let d = match depth_of(&m) {
                    Ok(d) => Arc::new(d),
                    Err(e) => return bad.note(&topic, &e),
                };
                let stamp = frame_stamp(&m.header);
                let mut s = lock(&st);
                s.depth_seen = true;
                s.depths.push_back((stamp, d.clone()));
                while s.depths.len() > DEPTH_RING {
                    s.depths.pop_front();
                }
                let waiting = s
                    .pending
                    .as_ref()
                    .is_some_and(|(ps, _, _)| (ps - stamp).abs() <= slop);
                if waiting {
                    if let Some((_, h, r)) = s.pending.take() {
                        s.emit(h, r, Some(d));
                    }
                }
            })
            .map_err(|e| sub_err(dt, e))?,
        );
    }
    if let Some(it) = &cam.info {
        let (st, bad, topic) = (state.clone(), malformed, it.clone());
        subs.push(
            rosrust::subscribe(it, 2, move |m: sensor_msgs::CameraInfo| {
                match pinhole_of(&m) {
                    Ok(p) => lock(&st).info = Some(p),
                    Err(e) => bad.note(&topic, &e),
                }
            })
            .map_err(|e| sub_err(it, e))?,
        );
    }
    let st = state;
    Ok(CameraSubscription {
        stats: Arc::new(move || lock(&st).stats),
        _subs: subs,
    })
}

/// What goes in `z` of a `/yolo_rs/xy` point.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum XyZ {
    /// The box height in px (`canopy ros1 run` reads it for the box size;
    /// the authors' nodes ignore z).
    #[default]
    BoxHeight,
    /// 0, byte for byte the original.
    Zero,
}

/// How `/yolo_rs/depth_xyz` names its points.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DepthFrameId {
    /// `class:track_id`, as the REAL node (what the grasping node needs).
    #[default]
    ClassTrack,
    /// `class`, as the SIM node.
    Class,
}

/// The original YOLO node's outputs.
pub struct YoloOutputs {
    xy: rosrust::Publisher<geometry_msgs::PointStamped>,
    depth_xyz: rosrust::Publisher<geometry_msgs::PointStamped>,
    detected: rosrust::Publisher<std_msgs::Int32>,
    annotated: Option<rosrust::Publisher<sensor_msgs::Image>>,
    pub xy_z: XyZ,
    pub depth_frame_id: DepthFrameId,
}

impl YoloOutputs {
    /// Advertises the topics (the annotated image only when `annotate`).
    pub fn advertise(annotate: bool) -> Result<YoloOutputs, BridgeError> {
        Ok(YoloOutputs {
            xy: publisher(topics::XY, false)?,
            depth_xyz: publisher(topics::DEPTH_XYZ, false)?,
            detected: publisher(topics::OBJECT_DETECTED, false)?,
            annotated: if annotate {
                Some(publisher(topics::ANNOTATED, false)?)
            } else {
                None
            },
            xy_z: XyZ::default(),
            depth_frame_id: DepthFrameId::default(),
        })
    }

    /// Whether the annotated image is published (and worth drawing).
    pub fn annotates(&self) -> bool {
        self.annotated.is_some()
    }

    /// Publishes one frame: every box on `/yolo_rs/xy`, every box with a
    /// 3-D point on `/yolo_rs/depth_xyz` (all stamped with the image's
    /// stamp), then `/yolo_rs/object_detected` 1 when at least one point
    /// went out, else 0 (so a listener knows the frame saw nothing), then
    /// the annotated image. Returns the number of points published.
    pub fn publish(
        &self,
        header: &std_msgs::Header,
        dets: &[Detection],
        annotated: Option<&RgbImage>,
    ) -> usize {
        let stamp = header.stamp;
        for d in dets {
            let mut m = contract::point_of_sign(d, stamp);
            if self.xy_z == XyZ::Zero {
                m.point.z = 0.0;
            }
            m.header.seq = header.seq;
            let _ = self.xy.send(m);
        }
        let mut points = 0;
        for d in dets {
            let d = match self.depth_frame_id {
                DepthFrameId::ClassTrack => *d,
                DepthFrameId::Class => Detection {
                    track_id: None,
                    ..*d
                },
            };
            if let Some(mut m) = contract::point_of_object(&d, stamp) {
                m.header.seq = header.seq;
                let _ = self.depth_xyz.send(m);
                points += 1;
            }
        }
        let _ = self.detected.send(contract::int_msg(i32::from(points > 0)));
        if let (Some(p), Some(img)) = (&self.annotated, annotated) {
            let _ = p.send(image_msg(img, header.clone()));
        }
        points
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(enc: &str, w: u32, h: u32, step: u32, data: Vec<u8>) -> sensor_msgs::Image {
        let mut m = sensor_msgs::Image::default();
        m.encoding = enc.into();
        m.width = w;
        m.height = h;
        m.step = step;
        m.data = data;
        m
    }

    #[test]
    fn colour_encodings_and_padded_rows() {
        // 2x1 px: red, blue; bgr8 with two bytes of row padding.
        let rgb = img("rgb8", 2, 1, 6, vec![255, 0, 0, 0, 0, 255]);
        let bgr = img("bgr8", 2, 1, 8, vec![0, 0, 255, 255, 0, 0, 9, 9]);
        let bgra = img("bgra8", 2, 1, 8, vec![0, 0, 255, 7, 255, 0, 0, 7]);
        let want = vec![255, 0, 0, 0, 0, 255];
        for m in [rgb, bgr, bgra] {
            assert_eq!(rgb_of(&m).unwrap().data, want, "{}", m.encoding);
        }
        let mono = img("mono8", 2, 1, 2, vec![10, 20]);
        assert_eq!(rgb_of(&mono).unwrap().data, vec![10, 10, 10, 20, 20, 20]);
    }

    #[test]
    fn malformed_images_say_what_is_wrong() {
        let e = |m: sensor_msgs::Image| rgb_of(&m).unwrap_err().to_string();
        assert!(e(img("yuv422", 2, 1, 4, vec![0; 4])).contains("yuv422"));
        assert!(e(img("rgb8", 2, 2, 6, vec![0; 11])).contains("needs 12 bytes"));
        assert!(e(img("rgb8", 2, 1, 5, vec![0; 5])).contains("step 5"));
        assert!(e(img("rgb8", 0, 1, 0, vec![])).contains("0x1"));
        assert!(e(img("", 1, 1, 3, vec![0; 3])).contains("without an encoding"));
        assert!(e(img("rgb8", 9000, 1, 27000, vec![0; 27000])).contains("9000x1"));
        let d = |m: sensor_msgs::Image| depth_of(&m).unwrap_err().to_string();
        assert!(d(img("rgb8", 1, 1, 3, vec![0; 3])).contains("depth encoding"));
        assert!(d(img("16UC1", 2, 1, 4, vec![0; 3])).contains("needs 4 bytes"));
        let mut be = img("16UC1", 1, 1, 2, vec![0, 1]);
        be.is_bigendian = 3;
        assert!(d(be).contains("is_bigendian"));
    }

    #[test]
    fn depth_in_mm_and_m_both_byte_orders() {
        let mm = img(
            "16UC1",
            2,
            1,
            4,
            [1234u16, 0].iter().flat_map(|v| v.to_le_bytes()).collect(),
        );
        let v = depth_of(&mm).unwrap().data;
        assert!((v[0] - 1.234).abs() < 1e-6 && v[1] == 0.0);
        let mut mm_be = img("16UC1", 1, 1, 2, 500u16.to_be_bytes().to_vec());
        mm_be.is_bigendian = 1;
        assert!((depth_of(&mm_be).unwrap().data[0] - 0.5).abs() < 1e-6);
        let m = img(
            "32FC1",
            3,
            1,
            12,
            [0.75f32, f32::NAN, -1.0]
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect(),
        );
        assert_eq!(depth_of(&m).unwrap().data, vec![0.75, 0.0, 0.0]);
    }

    #[test]
    fn camera_info_round_trip_and_scaling() {
        let p = Pinhole {
            width: 960,
            height: 540,
            fx: 600.0,
            fy: 600.0,
            cx: 479.5,
            cy: 269.5,
        };
        let m = camera_info_msg(&p, std_msgs::Header::default());
        assert_eq!(pinhole_of(&m).unwrap(), p);
        let s = p.scaled_to(640, 360);
        assert!((s.fx - 400.0).abs() < 1e-9 && (s.cx - 319.5).abs() < 1e-9);
        let mut zero = m.clone();
        zero.K = [0.0; 9];
        assert!(pinhole_of(&zero).unwrap_err().to_string().contains("fx"));
        let mut nan = m;
        nan.K[2] = f64::NAN;
        assert!(pinhole_of(&nan).is_err());
    }
}
