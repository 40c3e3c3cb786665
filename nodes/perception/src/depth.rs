//! 3-D points of detections from an aligned depth image: the median valid
//! depth inside the box, back-projected through the box centre with the
//! pinhole intrinsics (the original's `/yolo_rs/depth_xyz`, camera optical
//! frame: x right, y down, z forward).

use canopy_port::BBox;

/// Pinhole intrinsics of the depth-aligned colour image, pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

/// A depth image aligned with the colour image: metres, row-major; 0, NaN
/// or negative mean "no reading".
#[derive(Clone, Copy, Debug)]
pub struct DepthFrame<'a> {
    pub width: u32,
    pub height: u32,
    pub data: &'a [f32],
}

/// The share of the box (centred, per side) whose depths are used: the
/// inner half, so the background at the box edges does not pull the median.
pub const INNER: f64 = 0.5;

/// The median valid depth in the inner part of `b` (clipped to the
/// image), or `None` when it holds no valid reading.
pub fn median_depth(depth: &DepthFrame<'_>, b: &BBox, scratch: &mut Vec<f32>) -> Option<f64> {
    let (w, h) = (depth.width as f64, depth.height as f64);
    if depth.data.len() != depth.width as usize * depth.height as usize {
        return None;
    }
    let (cx, cy) = b.center();
    let hw = (b.x2 - b.x1).max(0.0) * INNER * 0.5;
    let hh = (b.y2 - b.y1).max(0.0) * INNER * 0.5;
    let x0 = (cx - hw).floor().clamp(0.0, w - 1.0) as usize;
    let x1 = (cx + hw).ceil().clamp(x0 as f64 + 1.0, w) as usize;
    let y0 = (cy - hh).floor().clamp(0.0, h - 1.0) as usize;
    let y1 = (cy + hh).ceil().clamp(y0 as f64 + 1.0, h) as usize;
    scratch.clear();
    for y in y0..y1 {
        let row = &depth.data[y * depth.width as usize..(y + 1) * depth.width as usize];
        scratch.extend(
            row[x0..x1]
                .iter()
                .copied()
                .filter(|d| d.is_finite() && *d > 0.0),
        );
    }
    if scratch.is_empty() {
        return None;
    }
    let mid = scratch.len() / 2;
    let (_, m, _) = scratch.select_nth_unstable_by(mid, f32::total_cmp);
    Some(*m as f64)
}

/// The optical-frame point of the box centre at depth `z`.
pub fn back_project(b: &BBox, z: f64, k: &Intrinsics) -> [f64; 3] {
    let (u, v) = b.center();
    [(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_the_inner_box() {
        // 10x10 at 2 m, a 4x4 patch at 0.5 m in the middle, one hole.
        let mut d = vec![2.0f32; 100];
        for y in 3..7 {
            for x in 3..7 {
                d[y * 10 + x] = 0.5;
            }
        }
        d[4 * 10 + 4] = 0.0;
        let f = DepthFrame {
            width: 10,
            height: 10,
            data: &d,
        };
        let b = BBox {
            x1: 1.0,
            y1: 1.0,
            x2: 9.0,
            y2: 9.0,
        };
        let mut s = Vec::new();
        assert_eq!(median_depth(&f, &b, &mut s), Some(0.5));
        let k = Intrinsics {
            fx: 100.0,
            fy: 100.0,
            cx: 5.0,
            cy: 5.0,
        };
        assert_eq!(back_project(&b, 0.5, &k), [0.0, 0.0, 0.5]);
        let b2 = BBox {
            x1: 5.0,
            y1: 3.0,
            x2: 9.0,
            y2: 9.0,
        };
        let p = back_project(&b2, 2.0, &k);
        assert!((p[0] - 0.04).abs() < 1e-12 && (p[1] - 0.02).abs() < 1e-12);
        let empty = vec![0.0f32; 100];
        let f = DepthFrame {
            width: 10,
            height: 10,
            data: &empty,
        };
        assert_eq!(median_depth(&f, &b, &mut s), None);
    }
}
