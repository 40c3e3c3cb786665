//! `canopy detect`: run a YOLO11 ONNX model on pictures (PNG or JPEG) and
//! print, or write as JSON, what it finds; `--annotate` draws the boxes.
//!
//! Exit codes: 0 the model ran on every image, 2 bad input (a missing or
//! unreadable image or model, a model of the wrong shape, no ONNX Runtime).

use canopy_perception::decode::RawDetection;
use canopy_perception::{Detector, DetectorConfig, RgbFrame};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

const AFTER: &str = "\
Examples:
  canopy detect frame.png --model yolo11.onnx
  canopy detect a.jpg b.png --model yolo11.onnx --json
  canopy detect frame.png --model m.onnx --annotate boxes.png
  canopy camera --pose 0,-1.2,90 --out frame.png && canopy detect frame.png --model m.onnx

The model is an ultralytics YOLO11 detect export (input [1,3,H,W], output
[1,4+nc,N] or [1,N,4+nc], class names in its `names` metadata or --labels).
ONNX Runtime comes from ORT_DYLIB_PATH or the onnxruntime Python wheel
(pip install onnxruntime). docs/perception.md has the details.

Exit codes: 0 done, 2 bad input.";

/// Run a YOLO11 ONNX detector on images.
#[derive(Args, Debug, Clone)]
#[command(after_help = AFTER)]
pub struct Cmd {
    /// PNG or JPEG images.
    #[arg(required = true, value_name = "IMAGE")]
    pub images: Vec<PathBuf>,
    /// YOLO11 ONNX detect model.
    #[arg(long, value_name = "FILE")]
    pub model: PathBuf,
    /// Class names, one a line, instead of the model's `names` metadata.
    #[arg(long, value_name = "FILE")]
    pub labels: Option<PathBuf>,
    /// Confidence threshold.
    #[arg(long, value_name = "P", default_value_t = 0.25)]
    pub conf: f32,
    /// NMS IoU threshold.
    #[arg(long, value_name = "P", default_value_t = 0.45)]
    pub iou: f64,
    /// Print JSON (one array, an entry per image) instead of text.
    #[arg(long)]
    pub json: bool,
    /// Write the image with its boxes drawn here (PNG); with several
    /// images, each gets `<OUT stem>_<image stem>.png`.
    #[arg(long, value_name = "OUT.png")]
    pub annotate: Option<PathBuf>,
}

/// The largest image file `canopy detect` reads (a 4K PNG is far below).
const MAX_IMAGE_BYTES: u64 = 256 * 1024 * 1024;

fn bad(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {msg}");
    ExitCode::from(2)
}

pub fn run(cmd: Cmd) -> ExitCode {
    // Every image is checked first: nothing runs on a bad command line.
    let mut images = Vec::new();
    for p in &cmd.images {
        // A device or a huge file is refused before decoding (the decoder's
        // own limits then bound the pixels).
        if let Err(e) = canopy_diag::check_input_file(p, MAX_IMAGE_BYTES) {
            return bad(format!("image: {e}"));
        }
        match image::open(p) {
            Ok(i) => images.push(i.to_rgb8()),
            Err(e) => return bad(format!("image {}: {e}", p.display())),
        }
    }
    let cfg = DetectorConfig {
        conf: cmd.conf,
        iou: cmd.iou,
        labels: cmd.labels.clone(),
        // Any model may be tried on pictures, whatever its classes.
        required: Vec::new(),
        ..DetectorConfig::default()
    };
    let mut det = match Detector::load(&cmd.model, cfg) {
        Ok(d) => d,
        Err(e) => return bad(e),
    };
    let mut all = Vec::new();
    for (path, img) in cmd.images.iter().zip(&images) {
        let frame = match RgbFrame::new(img.width(), img.height(), img.as_raw()) {
            Ok(f) => f,
            Err(e) => return bad(format!("image {}: {e}", path.display())),
        };
        let t0 = std::time::Instant::now();
        let found = match det.detect_raw(frame) {
            Ok(f) => f.raw,
            Err(e) => return bad(format!("image {}: {e}", path.display())),
        };
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let names = &det.info().names;
        if cmd.json {
            all.push(serde_json::json!({
                "image": path.display().to_string(),
                "width": img.width(),
                "height": img.height(),
                "detections": found.iter().map(|d| serde_json::json!({
                    "class": d.class,
                    "label": names.get(d.class).cloned().unwrap_or_default(),
                    "confidence": d.confidence,
                    "box": [d.bbox.x1, d.bbox.y1, d.bbox.x2, d.bbox.y2],
                })).collect::<Vec<_>>(),
            }));
        } else {
            println!(
                "{}: {} detection{} ({}x{}, {ms:.1} ms)",
                path.display(),
                found.len(),
                if found.len() == 1 { "" } else { "s" },
                img.width(),
                img.height()
            );
            for d in &found {
                println!(
                    "  {:<18} {:.2}  [{:.1}, {:.1}, {:.1}, {:.1}]",
                    names.get(d.class).map_or("?", |s| s.as_str()),
                    d.confidence,
                    d.bbox.x1,
                    d.bbox.y1,
                    d.bbox.x2,
                    d.bbox.y2
                );
            }
        }
        if let Some(out) = &cmd.annotate {
            let target = annotate_path(out, path, cmd.images.len() > 1);
            let mut pic = img.clone();
            draw_boxes(&mut pic, &found);
            if let Err(e) = pic.save_with_format(&target, image::ImageFormat::Png) {
                return bad(format!("cannot write {}: {e}", target.display()));
            }
            if !cmd.json {
                println!("  annotated: {}", target.display());
            }
        }
    }
    if cmd.json {
        match serde_json::to_string_pretty(&all) {
            Ok(j) => println!("{j}"),
            Err(e) => return bad(e),
        }
    }
    ExitCode::SUCCESS
}

fn annotate_path(out: &Path, image: &Path, many: bool) -> PathBuf {
    if !many {
        return out.to_path_buf();
    }
    let stem = out
        .file_stem()
        .map_or("annotated".into(), |s| s.to_string_lossy().into_owned());
    let img = image
        .file_stem()
        .map_or("image".into(), |s| s.to_string_lossy().into_owned());
    out.with_file_name(format!("{stem}_{img}.png"))
}

/// A distinct colour per class index.
fn class_colour(c: usize) -> [u8; 3] {
    const P: [[u8; 3]; 8] = [
        [255, 64, 64],
        [64, 160, 255],
        [64, 220, 64],
        [255, 200, 0],
        [255, 64, 255],
        [0, 230, 230],
        [255, 128, 0],
        [160, 96, 255],
    ];
    P[c % P.len()]
}

/// Draws each box as a 2-px outline with a black inner line, so it shows
/// on any background; a filled tab in the class colour marks its top-left.
pub fn draw_boxes(img: &mut image::RgbImage, dets: &[RawDetection]) {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let mut put = |x: i64, y: i64, c: [u8; 3]| {
        if x >= 0 && y >= 0 && x < w && y < h {
            img.put_pixel(x as u32, y as u32, image::Rgb(c));
        }
    };
    for d in dets {
        let c = class_colour(d.class);
        let (x1, y1) = (d.bbox.x1.floor() as i64, d.bbox.y1.floor() as i64);
        let (x2, y2) = (d.bbox.x2.ceil() as i64 - 1, d.bbox.y2.ceil() as i64 - 1);
        for (k, col) in [(-2, c), (-1, c), (0, [0, 0, 0])] {
            for x in (x1 + k)..=(x2 - k) {
                put(x, y1 + k, col);
                put(x, y2 - k, col);
            }
            for y in (y1 + k)..=(y2 - k) {
                put(x1 + k, y, col);
                put(x2 - k, y, col);
            }
        }
        for y in (y1 - 8)..(y1 - 2) {
            for x in (x1 - 2)..(x1 + 8) {
                put(x, y, c);
            }
        }
    }
}
