//! The detector: an ONNX session with its checked input/output layout and
//! class names, and the whole frame → detections path.

use crate::decode::{decode, nms, Layout, RawDetection};
use crate::depth::{back_project, median_depth, DepthFrame, Intrinsics};
use crate::letterbox::{letterbox, Letterbox};
use crate::names::{class_of, parse_labels, parse_names, required_classes};
use crate::{runtime, PerceptionError, RgbFrame};
use canopy_port::{DetClass, Detection};
use ort::session::builder::GraphOptimizationLevel;
use ort::session::Session;
use ort::value::{TensorRef, ValueType};
use std::path::{Path, PathBuf};

/// How a detector is loaded and thresholds its output.
#[derive(Clone, Debug, PartialEq)]
pub struct DetectorConfig {
    /// Lowest class score kept (ultralytics' `conf`; the original used 0.25).
    pub conf: f32,
    /// NMS overlap above which a box of the same class is dropped (`iou`).
    pub iou: f64,
    /// Most detections kept per frame (`max_det`).
    pub max_det: usize,
    /// A labels file that names the classes instead of the model's metadata.
    pub labels: Option<PathBuf>,
    /// Classes the model must have (mapped through [`class_of`]).
    pub required: Vec<DetClass>,
    /// ONNX Runtime intra-op threads (0: the runtime's default).
    pub threads: usize,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        DetectorConfig {
            conf: 0.25,
            iou: 0.45,
            max_det: 300,
            labels: None,
            required: required_classes(),
            threads: 1,
        }
    }
}

impl DetectorConfig {
    fn validate(&self) -> Result<(), PerceptionError> {
        if !(self.conf.is_finite() && (0.0..=1.0).contains(&self.conf)) {
            return Err(PerceptionError::Config(format!(
                "confidence threshold must be in 0..1, got {}",
                self.conf
            )));
        }
        if !(self.iou.is_finite() && (0.0..=1.0).contains(&self.iou)) {
            return Err(PerceptionError::Config(format!(
                "NMS IoU threshold must be in 0..1, got {}",
                self.iou
            )));
        }
        if self.max_det == 0 {
            return Err(PerceptionError::Config(
                "max detections must be at least 1".into(),
            ));
        }
        Ok(())
    }
}

/// What the loader learnt about a model.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelInfo {
    pub path: PathBuf,
    /// Input tensor name and size (width, height).
    pub input: String,
    pub width: u32,
    pub height: u32,
    pub output: String,
    pub layout: Layout,
    /// Anchors per frame (0: dynamic, known per frame).
    pub anchors: usize,
    /// The model's class names, index = class channel.
    pub names: Vec<String>,
    /// canopy's class of each channel (`None`: a class canopy does not use).
    pub classes: Vec<Option<DetClass>>,
    /// Where the names came from (`metadata` or the labels file).
    pub names_from: String,
}

/// ultralytics' `imgsz` metadata, `[h, w]` (or one number), as (h, w).
fn parse_imgsz(t: &str) -> Option<(u32, u32)> {
    let v: Vec<u32> = t
        .trim()
        .trim_start_matches('[')
        .trim_end_matches(']')
        .split(',')
        .map(|p| p.trim().parse().ok())
        .collect::<Option<_>>()?;
    match v.as_slice() {
        [s] if *s > 0 => Some((*s, *s)),
        [h, w] if *h > 0 && *w > 0 => Some((*h, *w)),
        _ => None,
    }
}

fn model_err(path: &Path, message: String) -> PerceptionError {
    PerceptionError::Model {
        path: path.to_path_buf(),
        message,
    }
}

fn shape_err(path: &Path, message: String) -> PerceptionError {
    PerceptionError::Shape {
        path: path.to_path_buf(),
        message,
    }
}

/// The class names of `cfg.labels`, when given.
fn read_labels(cfg: &DetectorConfig) -> Result<Option<Vec<String>>, PerceptionError> {
    let Some(lp) = &cfg.labels else {
        return Ok(None);
    };
    let text = std::fs::read_to_string(lp).map_err(|e| PerceptionError::Labels {
        path: lp.clone(),
        message: e.to_string(),
    })?;
    parse_labels(&text)
        .map(Some)
        .map_err(|message| PerceptionError::Labels {
            path: lp.clone(),
            message,
        })
}

/// An ONNX Runtime session of the model file.
fn open_session(path: &Path, cfg: &DetectorConfig) -> Result<Session, PerceptionError> {
    let mut b = Session::builder()
        .and_then(|b| b.with_optimization_level(GraphOptimizationLevel::Level3))
        .map_err(|e| model_err(path, e.to_string()))?;
    if cfg.threads > 0 {
        b = b
            .with_intra_threads(cfg.threads)
            .map_err(|e| model_err(path, e.to_string()))?;
    }
    b.commit_from_file(path)
        .map_err(|e| model_err(path, format!("not a loadable ONNX model: {e}")))
}

/// The input's name and size (width, height): `[1,3,H,W]` float, or a
/// dynamic export sized by its `imgsz` metadata.
fn input_size(session: &Session, path: &Path) -> Result<(String, u32, u32), PerceptionError> {
    if session.inputs.len() != 1 {
        return Err(shape_err(
            path,
            format!(
                "expected one input (images [1,3,H,W]), found {}",
                session.inputs.len()
            ),
        ));
    }
    let inp = &session.inputs[0];
    let d: &[i64] = match &inp.input_type {
        ValueType::Tensor { ty, shape, .. } if *ty == ort::tensor::TensorElementType::Float32 => {
            shape
        }
        other => {
            return Err(shape_err(
                path,
                format!(
                    "input `{}` is {other:?}; expected a float32 tensor [1, 3, H, W]",
                    inp.name
                ),
            ))
        }
    };
    let (iw, ih) = match d {
        [b, 3, h, w] if (*b == 1 || *b == -1) && *h > 0 && *w > 0 => (*w as u32, *h as u32),
        // A dynamic export: the size it was exported at.
        [b, 3, h, w] if (*b == 1 || *b == -1) && (*h <= 0 || *w <= 0) => {
            let meta = session
                .metadata()
                .map_err(|e| model_err(path, e.to_string()))?;
            let sz = meta
                .custom("imgsz")
                .map_err(|e| model_err(path, e.to_string()))?
                .and_then(|t| parse_imgsz(&t));
            match sz {
                Some((mh, mw)) => (
                    if *w > 0 { *w as u32 } else { mw },
                    if *h > 0 { *h as u32 } else { mh },
                ),
                None => {
                    return Err(shape_err(
                        path,
                        format!(
                            "input `{}` has dynamic shape {d:?} and no `imgsz` metadata to size it",
                            inp.name
                        ),
                    ))
                }
            }
        }
        _ => {
            return Err(shape_err(
                path,
                format!(
                    "input `{}` has shape {d:?}; expected [1, 3, H, W] (RGB, fixed size)",
                    inp.name
                ),
            ))
        }
    };
    Ok((inp.name.clone(), iw, ih))
}

/// The first output's name and shape (float32).
fn output_shape(session: &Session, path: &Path) -> Result<(String, Vec<i64>), PerceptionError> {
    let Some(out) = session.outputs.first() else {
        return Err(shape_err(path, "the model has no output".into()));
    };
    match &out.output_type {
        ValueType::Tensor { ty, shape, .. } if *ty == ort::tensor::TensorElementType::Float32 => {
            Ok((out.name.clone(), shape.to_vec()))
        }
        other => Err(shape_err(
            path,
            format!(
                "output `{}` is {other:?}; expected a float32 tensor [1, 4+nc, N]",
                out.name
            ),
        )),
    }
}

/// The class names of the model's `names` metadata.
fn metadata_names(session: &Session, path: &Path) -> Result<Vec<String>, PerceptionError> {
    let meta = session
        .metadata()
        .map_err(|e| model_err(path, e.to_string()))?;
    let text = meta
        .custom("names")
        .map_err(|e| model_err(path, e.to_string()))?;
    let names_err = |message: String| PerceptionError::Names {
        path: path.to_path_buf(),
        message,
    };
    match text {
        None => Err(names_err(
            "the model has no `names` metadata; give a labels file (--labels)".into(),
        )),
        Some(t) => parse_names(&t).map_err(names_err),
    }
}

/// The output layout and anchor count (0: dynamic) of an output of shape
/// `oshape` with `nc` classes.
fn layout_of(
    oshape: &[i64],
    nc: usize,
    name: &str,
    path: &Path,
) -> Result<(Layout, usize), PerceptionError> {
    let f = 4 + nc as i64;
    let (layout, anchors) = match oshape {
        [1 | -1, a, n] if *a == f && *n != f => (Layout::FieldsFirst, (*n).max(0)),
        [1 | -1, n, a] if *a == f => (Layout::AnchorsFirst, (*n).max(0)),
        [1 | -1, a, n] if *a == f && *n == f => (Layout::FieldsFirst, *n),
        _ => {
            return Err(shape_err(
                path,
                format!(
                "output `{name}` has shape {oshape:?}; with {nc} classes expected [1, {f}, N] or [1, N, {f}] \
                 (a YOLO11 detect export; do the names match the model?)"
            ),
            ))
        }
    };
    Ok((layout, anchors as usize))
}

/// A loaded YOLO11 detector.
pub struct Detector {
    session: Session,
    info: ModelInfo,
    cfg: DetectorConfig,
    input: Vec<f32>,
    raw: Vec<RawDetection>,
    depth_scratch: Vec<f32>,
}

impl std::fmt::Debug for Detector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Detector")
            .field("info", &self.info)
            .finish()
    }
}

/// A frame's detections in frame pixels, with model class indices.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameDetections {
    pub letterbox: Letterbox,
    pub raw: Vec<RawDetection>,
}

impl Detector {
    /// Loads and checks a model: the file, the runtime, the input
    /// (`[1,3,H,W]` float), the output (`[1,4+nc,N]` or `[1,N,4+nc]` float),
    /// the class names (metadata `names` or `cfg.labels`) and that they
    /// cover `cfg.required`.
    pub fn load(path: &Path, cfg: DetectorConfig) -> Result<Detector, PerceptionError> {
        cfg.validate()?;
        if !path.is_file() {
            return Err(PerceptionError::ModelMissing(path.to_path_buf()));
        }
        // Labels are read before the runtime so their errors come first.
        let labels = read_labels(&cfg)?;
        runtime::init()?;
        let session = open_session(path, &cfg)?;
        let (input, iw, ih) = input_size(&session, path)?;
        let (output, oshape) = output_shape(&session, path)?;
        let (names, names_from) = match labels {
            Some(n) => {
                let from = cfg
                    .labels
                    .as_ref()
                    .map_or(String::new(), |p| p.display().to_string());
                (n, format!("labels file {from}"))
            }
            None => (metadata_names(&session, path)?, "metadata".into()),
        };
        let (layout, anchors) = layout_of(&oshape, names.len(), &output, path)?;
        let classes: Vec<Option<DetClass>> = names.iter().map(|n| class_of(n)).collect();
        let missing: Vec<String> = cfg
            .required
            .iter()
            .filter(|c| !classes.contains(&Some(**c)))
            .map(|c| c.label().to_string())
            .collect();
        if !missing.is_empty() {
            return Err(PerceptionError::MissingClasses {
                path: path.to_path_buf(),
                missing,
            });
        }
        let info = ModelInfo {
            path: path.to_path_buf(),
            input,
            width: iw,
            height: ih,
            output,
            layout,
            anchors,
            names,
            classes,
            names_from,
        };
        Ok(Detector {
            session,
            input: Vec::with_capacity(3 * iw as usize * ih as usize),
            info,
            cfg,
            raw: Vec::new(),
            depth_scratch: Vec::new(),
        })
    }

    pub fn info(&self) -> &ModelInfo {
        &self.info
    }

    pub fn config(&self) -> &DetectorConfig {
        &self.cfg
    }

    /// Runs the model on one frame: letterbox, inference, decoding, NMS,
    /// boxes mapped back to frame pixels.
    pub fn detect_raw(&mut self, frame: RgbFrame<'_>) -> Result<FrameDetections, PerceptionError> {
        let (w, h) = (self.info.width, self.info.height);
        let lb = letterbox(frame, w, h, &mut self.input);
        // A view of the reused input buffer: no 3-MB allocation (and its
        // page faults) per frame.
        let tensor =
            TensorRef::from_array_view(([1usize, 3, h as usize, w as usize], &self.input[..]))
                .map_err(|e| PerceptionError::Run(e.to_string()))?;
        let nc = self.info.names.len();
        let outputs = self
            .session
            .run(ort::inputs![self.info.input.as_str() => tensor])
            .map_err(|e| PerceptionError::Run(e.to_string()))?;
        let (shape, out) = outputs[0]
            .try_extract_tensor::<f32>()
            .map_err(|e| PerceptionError::Run(e.to_string()))?;
        let dims: &[i64] = shape;
        let n = match (self.info.layout, dims) {
            (Layout::FieldsFirst, [1, a, n]) if *a as usize == 4 + nc => *n as usize,
            (Layout::AnchorsFirst, [1, n, a]) if *a as usize == 4 + nc => *n as usize,
            _ => usize::MAX,
        };
        if n == usize::MAX
            || (self.info.anchors > 0 && n != self.info.anchors)
            || out.len() != (4 + nc) * n
        {
            return Err(PerceptionError::Run(format!(
                "output has shape {dims:?}, not the layout the model declared ({:?}, {} anchors)",
                self.info.layout, self.info.anchors
            )));
        }
        decode(out, self.info.layout, nc, n, self.cfg.conf, &mut self.raw);
        drop(outputs);
        nms(&mut self.raw, self.cfg.iou, self.cfg.max_det);
        let raw = self
            .raw
            .iter()
            .map(|d| RawDetection {
                bbox: lb.to_frame(d.bbox),
                ..*d
            })
            .collect();
        Ok(FrameDetections { letterbox: lb, raw })
    }

    /// Detections of canopy's classes (other classes dropped), with 3-D
    /// points when a depth frame and intrinsics are given.
    pub fn detect(
        &mut self,
        frame: RgbFrame<'_>,
        depth: Option<(&DepthFrame<'_>, &Intrinsics)>,
    ) -> Result<Vec<Detection>, PerceptionError> {
        let fd = self.detect_raw(frame)?;
        let mut out = Vec::with_capacity(fd.raw.len());
        for d in fd.raw {
            let Some(class) = self.info.classes.get(d.class).copied().flatten() else {
                continue;
            };
            let point = depth.and_then(|(df, k)| {
                median_depth(df, &d.bbox, &mut self.depth_scratch)
                    .map(|z| back_project(&d.bbox, z, k))
            });
            out.push(Detection {
                class,
                confidence: d.confidence,
                bbox: d.bbox,
                point,
                track_id: None,
            });
        }
        Ok(out)
    }
}
