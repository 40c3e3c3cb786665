//! Decoding a YOLO11 output tensor: the best class of each anchor, a
//! confidence threshold, boxes from centre/size to corners, per-class
//! non-maximum suppression (ultralytics' `non_max_suppression` with
//! `agnostic=False`).

use canopy_port::BBox;

/// Where the anchors run in the output tensor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// `[1, 4+nc, N]`: ultralytics' export (one row per box field).
    FieldsFirst,
    /// `[1, N, 4+nc]`: the transposed export (one row per anchor).
    AnchorsFirst,
}

/// One decoded box, in model-input pixels until mapped back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawDetection {
    /// Index into the model's class names.
    pub class: usize,
    pub confidence: f32,
    pub bbox: BBox,
}

/// Every anchor of `out` (`n` anchors of `4 + nc` fields in `layout`)
/// whose best class score reaches `conf`, in anchor order, into `dets`.
pub fn decode(
    out: &[f32],
    layout: Layout,
    nc: usize,
    n: usize,
    conf: f32,
    dets: &mut Vec<RawDetection>,
) {
    dets.clear();
    let f = 4 + nc;
    if out.len() < f * n {
        return;
    }
    match layout {
        Layout::FieldsFirst => {
            // Scan the class rows first (contiguous), then fetch the boxes
            // of the few anchors that pass.
            let mut best = vec![(0.0f32, 0usize); n];
            for c in 0..nc {
                let row = &out[(4 + c) * n..(5 + c) * n];
                for (b, &s) in best.iter_mut().zip(row) {
                    if s > b.0 {
                        *b = (s, c);
                    }
                }
            }
            for (i, &(s, c)) in best.iter().enumerate() {
                if s >= conf && s > 0.0 {
                    let g = |k: usize| out[k * n + i] as f64;
                    dets.push(RawDetection {
                        class: c,
                        confidence: s,
                        bbox: corners(g(0), g(1), g(2), g(3)),
                    });
                }
            }
        }
        Layout::AnchorsFirst => {
            for i in 0..n {
                let row = &out[i * f..(i + 1) * f];
                let (mut s, mut c) = (0.0f32, 0usize);
                for (k, &v) in row[4..].iter().enumerate() {
                    if v > s {
                        s = v;
                        c = k;
                    }
                }
                if s >= conf && s > 0.0 {
                    let g = |k: usize| row[k] as f64;
                    dets.push(RawDetection {
                        class: c,
                        confidence: s,
                        bbox: corners(g(0), g(1), g(2), g(3)),
                    });
                }
            }
        }
    }
}

fn corners(cx: f64, cy: f64, w: f64, h: f64) -> BBox {
    BBox {
        x1: cx - w * 0.5,
        y1: cy - h * 0.5,
        x2: cx + w * 0.5,
        y2: cy + h * 0.5,
    }
}

/// Intersection over union of two boxes (0 for degenerate ones).
pub fn iou(a: &BBox, b: &BBox) -> f64 {
    let iw = (a.x2.min(b.x2) - a.x1.max(b.x1)).max(0.0);
    let ih = (a.y2.min(b.y2) - a.y1.max(b.y1)).max(0.0);
    let inter = iw * ih;
    let area = |r: &BBox| (r.x2 - r.x1).max(0.0) * (r.y2 - r.y1).max(0.0);
    let union = area(a) + area(b) - inter;
    if union <= 0.0 {
        0.0
    } else {
        inter / union
    }
}

/// Per-class NMS in place: highest confidence first (ties: anchor order),
/// a box is dropped when it overlaps a kept box of its class by more than
/// `iou_thres`; at most `max_det` survive. The result is sorted by
/// confidence, highest first.
pub fn nms(dets: &mut Vec<RawDetection>, iou_thres: f64, max_det: usize) {
    // Stable sort keeps anchor order among equal scores: deterministic.
    dets.sort_by(|a, b| b.confidence.total_cmp(&a.confidence));
    let mut kept: Vec<RawDetection> = Vec::with_capacity(dets.len().min(max_det));
    for d in dets.iter() {
        if kept.len() >= max_det {
            break;
        }
        if kept
            .iter()
            .all(|k| k.class != d.class || iou(&k.bbox, &d.bbox) <= iou_thres)
        {
            kept.push(*d);
        }
    }
    *dets = kept;
}
