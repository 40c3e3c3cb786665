//! Ultralytics' letterbox: scale to fit the model input keeping the aspect
//! ratio, bilinear resize (OpenCV's `INTER_LINEAR` sampling: pixel centres
//! aligned), pad to the input size with grey 114 centred, and the inverse
//! mapping of boxes (`scale_boxes`).

use crate::RgbFrame;
use canopy_port::BBox;

/// Grey of the padding, as ultralytics (114/255).
pub const PAD_GREY: u8 = 114;

/// How a frame was fitted into the model input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Letterbox {
    /// Input pixels per frame pixel.
    pub scale: f64,
    /// Padding left and above, input pixels.
    pub pad_x: f64,
    pub pad_y: f64,
    /// The frame's size.
    pub src_w: u32,
    pub src_h: u32,
}

impl Letterbox {
    /// The geometry of fitting a `src_w`×`src_h` frame into `dst_w`×`dst_h`
    /// exactly as ultralytics' `LetterBox(auto=False, scaleup=True)`.
    pub fn fit(src_w: u32, src_h: u32, dst_w: u32, dst_h: u32) -> Letterbox {
        let r = (dst_h as f64 / src_h as f64).min(dst_w as f64 / src_w as f64);
        let (nw, nh) = unpadded(src_w, src_h, r);
        let dw = (dst_w as f64 - nw as f64) / 2.0;
        let dh = (dst_h as f64 - nh as f64) / 2.0;
        Letterbox {
            scale: r,
            pad_x: round_half_even(dw - 0.1),
            pad_y: round_half_even(dh - 0.1),
            src_w,
            src_h,
        }
    }

    /// A box in input pixels mapped back to frame pixels, clipped to the frame.
    pub fn to_frame(&self, b: BBox) -> BBox {
        let f = |v: f64, pad: f64, max: u32| ((v - pad) / self.scale).clamp(0.0, max as f64);
        BBox {
            x1: f(b.x1, self.pad_x, self.src_w),
            y1: f(b.y1, self.pad_y, self.src_h),
            x2: f(b.x2, self.pad_x, self.src_w),
            y2: f(b.y2, self.pad_y, self.src_h),
        }
    }

    /// A box in frame pixels mapped into input pixels.
    pub fn to_input(&self, b: BBox) -> BBox {
        BBox {
            x1: b.x1 * self.scale + self.pad_x,
            y1: b.y1 * self.scale + self.pad_y,
            x2: b.x2 * self.scale + self.pad_x,
            y2: b.y2 * self.scale + self.pad_y,
        }
    }
}

/// The resized size before padding (Python's `int(round(w * r))`).
fn unpadded(w: u32, h: u32, r: f64) -> (u32, u32) {
    (
        round_half_even(w as f64 * r).max(1.0) as u32,
        round_half_even(h as f64 * r).max(1.0) as u32,
    )
}

/// Python's `round` (half to even), which ultralytics' arithmetic uses.
fn round_half_even(v: f64) -> f64 {
    let r = v.round();
    if (v - v.trunc()).abs() == 0.5 && r % 2.0 != 0.0 {
        r - v.signum()
    } else {
        r
    }
}

/// Letterboxes `src` into `out`, a `[3, dst_h, dst_w]` planar RGB tensor of
/// values 0–1 (the model input without its batch axis).
///
/// # Panics
/// Never on input; `out` is resized to fit.
pub fn letterbox(src: RgbFrame<'_>, dst_w: u32, dst_h: u32, out: &mut Vec<f32>) -> Letterbox {
    let lb = Letterbox::fit(src.width, src.height, dst_w, dst_h);
    let (nw, nh) = unpadded(src.width, src.height, lb.scale);
    let (dw, dh) = (dst_w as usize, dst_h as usize);
    let plane = dw * dh;
    out.clear();
    out.resize(plane * 3, PAD_GREY as f32 / 255.0);
    let (px, py) = (lb.pad_x as usize, lb.pad_y as usize);
    let (sw, sh) = (src.width as usize, src.height as usize);
    // Per output column: the two source columns and the weight of the right
    // one (OpenCV: x = (dx + 0.5) * sw / nw - 0.5, clamped at the borders).
    let fx = sw as f64 / nw as f64;
    let fy = sh as f64 / nh as f64;
    let cols: Vec<(usize, usize, f32)> = (0..nw as usize).map(|dx| tap(dx, fx, sw)).collect();
    const K: f32 = 1.0 / 255.0;
    for dy in 0..(nh as usize).min(dh.saturating_sub(py)) {
        let (y0, y1, wy) = tap(dy, fy, sh);
        let r0 = &src.data[y0 * sw * 3..(y0 + 1) * sw * 3];
        let r1 = &src.data[y1 * sw * 3..(y1 + 1) * sw * 3];
        let row = (py + dy) * dw + px;
        for (dx, &(x0, x1, wx)) in cols.iter().enumerate().take(dw.saturating_sub(px)) {
            for c in 0..3 {
                let a = r0[x0 * 3 + c] as f32;
                let b = r0[x1 * 3 + c] as f32;
                let d = r1[x0 * 3 + c] as f32;
                let e = r1[x1 * 3 + c] as f32;
                let top = a + (b - a) * wx;
                let bot = d + (e - d) * wx;
                out[c * plane + row + dx] = (top + (bot - top) * wy) * K;
            }
        }
    }
    lb
}

fn tap(d: usize, f: f64, n: usize) -> (usize, usize, f32) {
    let s = ((d as f64 + 0.5) * f - 0.5).max(0.0);
    let i = (s.floor() as usize).min(n - 1);
    let j = (i + 1).min(n - 1);
    (i, j, (s - i as f64).clamp(0.0, 1.0) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geometry_matches_ultralytics() {
        // 960x540 into 640x640: r = 2/3, 640x360, 140 px above and below.
        let lb = Letterbox::fit(960, 540, 640, 640);
        assert!((lb.scale - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!((lb.pad_x, lb.pad_y), (0.0, 140.0));
        // 640x480 into 384x640 (h, w): r = 0.8, 512x384, 64 px each side.
        let lb = Letterbox::fit(640, 480, 640, 384);
        assert_eq!((lb.scale, lb.pad_x, lb.pad_y), (0.8, 64.0, 0.0));
        // Odd padding: 641 wide into 640 at r = 640/641: 1 row short.
        let lb = Letterbox::fit(100, 51, 64, 64);
        // 64x33 (32.64 rounds to 33), dh = 15.5 -> top round(15.4) = 15.
        assert_eq!(lb.pad_y, 15.0);
    }

    #[test]
    fn round_trip() {
        let lb = Letterbox::fit(960, 540, 640, 384);
        let b = BBox {
            x1: 10.0,
            y1: 20.5,
            x2: 300.0,
            y2: 500.0,
        };
        let r = lb.to_frame(lb.to_input(b));
        for (u, v) in [(r.x1, b.x1), (r.y1, b.y1), (r.x2, b.x2), (r.y2, b.y2)] {
            assert!((u - v).abs() < 1e-9, "{u} vs {v}");
        }
    }

    #[test]
    fn pixels_land_where_the_geometry_says() {
        // A 4x2 frame, left half black, right half white, into 8x8: r = 2,
        // 8x4 centred with 2 rows of grey above.
        let mut data = vec![0u8; 4 * 2 * 3];
        for y in 0..2 {
            for x in 2..4 {
                for c in 0..3 {
                    data[(y * 4 + x) * 3 + c] = 255;
                }
            }
        }
        let mut out = Vec::new();
        let lb = letterbox(RgbFrame::new(4, 2, &data).unwrap(), 8, 8, &mut out);
        assert_eq!(lb.pad_y, 2.0);
        let at = |x: usize, y: usize| out[y * 8 + x];
        assert!((at(0, 0) - 114.0 / 255.0).abs() < 1e-6);
        assert_eq!(at(0, 3), 0.0);
        assert_eq!(at(7, 3), 1.0);
        assert!((at(0, 7) - 114.0 / 255.0).abs() < 1e-6);
    }
}
