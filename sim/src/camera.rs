//! The simulated cameras as images: a column ray-caster over the 2-D world
//! with walls, floor and ceiling, and vertical "billboards" for signboards
//! (arrow and icon glyphs), AprilTags, store fronts, shelves and items.
//! RGB8 for both cameras, and metric depth (optical z) for the object
//! camera, with the intrinsics of [`CameraConfig`].
//!
//! Glyphs are drawn exactly where the synthetic detector puts its boxes
//! (`sensors::ARROW_HALF`, `sensors::ROW_OFFSET`, store fronts, items), each
//! class in its own saturated hue ([`glyph_colour`]) with a pictogram in a
//! darker shade of the same hue, so a hue-keyed detector can find them
//! (docs/perception.md). Lighting varies along the corridors; the image
//! faults (`image_noise`, `blur`, `exposure`, `occlusion`) are seeded.

use crate::config::CameraConfig;
use crate::faults::Faults;
use crate::geom::{Segment, Vec2};
use crate::sensors::{Camera, ARROW_HALF, ITEM_HALF, ROW_OFFSET};
use crate::world::{Object, World};
use canopy_port::{DetClass, Detection, Pose2D};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Height of walls (and of the ceiling), m.
pub const WALL_HEIGHT: f64 = 1.2;
/// Depth reported where nothing is hit within [`MAX_RANGE`], m (0 = none).
pub const MAX_RANGE: f64 = 12.0;
/// Brightness of a glyph's pictogram relative to its field.
pub const PICTOGRAM_SHADE: f64 = 0.55;
/// Brightest channel of a glyph's field (headroom for lighting).
pub const GLYPH_LEVEL: f64 = 0.9;

/// The hue pattern of a class's glyph: channel values in steps of 0.5 of
/// the brightest channel, one channel at 1 and one at 0, so any two classes
/// differ by at least 0.5 in a channel. `None` for AprilTags (drawn as tags).
pub fn glyph_colour(c: DetClass) -> Option<[f64; 3]> {
    Some(match c {
        DetClass::Left => [1.0, 0.0, 0.0],
        DetClass::Right => [0.0, 0.0, 1.0],
        DetClass::Straight => [0.0, 1.0, 0.0],
        DetClass::Pickup => [1.0, 1.0, 0.0],
        DetClass::Cafe => [1.0, 0.5, 0.0],
        DetClass::ConvenienceStore => [0.0, 1.0, 1.0],
        DetClass::HamburgerStore => [1.0, 0.0, 1.0],
        DetClass::Pharmacy => [0.0, 1.0, 0.5],
        DetClass::Hamburger => [1.0, 0.0, 0.5],
        DetClass::IcedCoffee => [0.0, 0.5, 1.0],
        DetClass::HotCoffee => [0.5, 0.0, 1.0],
        DetClass::Medicine => [0.5, 1.0, 0.0],
        DetClass::Apriltag => return None,
    })
}

/// A rendered frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// RGB8, row-major.
    pub rgb: Vec<u8>,
    /// Optical-frame depth per pixel, m (0: no reading); empty when the
    /// camera has no depth.
    pub depth: Vec<f32>,
    /// Pinhole intrinsics, px.
    pub focal: f64,
    pub cx: f64,
    pub cy: f64,
}

/// Detects objects in rendered frames (the pixel path of a mission). The
/// simulator calls it once per camera frame; it returns detections in
/// frame pixels (object-camera ones with 3-D points from `frame.depth`).
pub trait FrameDetector: Send {
    /// The sign camera's frame (RGB only).
    fn sign_frame(&mut self, frame: &Frame) -> Vec<Detection>;
    /// The object camera's frame (RGB and depth).
    fn object_frame(&mut self, frame: &Frame) -> Vec<Detection>;
}

#[derive(Clone, Copy, Debug)]
enum Skin {
    Board { board: usize },
    BoardBack,
    Tag { id: u32 },
    Panel { class: DetClass },
    Shelf,
}

/// A vertical textured rectangle: centre, unit axis (texture s grows
/// along it), half width, z range.
#[derive(Clone, Copy, Debug)]
struct Billboard {
    c: Vec2,
    axis: Vec2,
    half_w: f64,
    z0: f64,
    z1: f64,
    skin: Skin,
}

/// One image column's ray and wall.
#[derive(Clone, Copy, Debug)]
struct Column {
    /// Ray direction, unnormalised (its parameter is the optical depth).
    dir: Vec2,
    /// Optical depth of the nearest wall (∞: none).
    zw: f64,
    /// Rows (pixel-centre coordinates) where the wall starts and ends.
    v_top: f64,
    v_bot: f64,
    ceiling: [u8; 3],
    /// The wall's dark foot strip and the wall above it.
    foot: [u8; 3],
    wall: [u8; 3],
}

/// Columns between exact re-seeds of the floor-lighting rotation.
const RESEED: usize = 64;

/// Reusable buffers of the renderer (no allocation per frame once warm).
#[derive(Clone, Debug, Default)]
pub struct Renderer {
    near: Vec<Segment>,
    bills: Vec<Billboard>,
    hits: Vec<(f64, usize, f64)>,
    cols: Vec<Column>,
    floor_light: Vec<f64>,
    scratch: Vec<u8>,
}

/// `(v * 255).round().clamp(0, 255) as u8` without the library calls
/// (`round` is one on x86-64's baseline): round half away from zero,
/// exact for the non-negative range that matters.
#[inline]
fn to_u8(v: f64) -> u8 {
    let x = v * 255.0;
    // NaN too.
    if x.is_nan() || x <= 0.0 {
        return 0;
    }
    if x >= 255.0 {
        return 255;
    }
    let t = x as u32;
    (t + u32::from(x - t as f64 >= 0.5)) as u8
}

/// `x.floor() as i64` without the library call (exact for |x| < 2^52).
#[inline]
fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    t - i64::from((t as f64) > x)
}

/// Corridor lighting: a slow variation with position, 0.8–1.0.
fn light(p: Vec2) -> f64 {
    0.9 + 0.1 * (1.3 * p.x).cos() * (1.1 * p.y + 0.5).cos()
}

impl Renderer {
    pub fn new() -> Renderer {
        Renderer::default()
    }

    /// Renders camera `cfg` on a robot at `pose` into `out` (depth too when
    /// `with_depth`). `objects` are the items still on the shelves.
    ///
    /// Two passes: one ray per column finds the wall (its depth, the rows
    /// where it starts and ends, its colours), then the rows are filled in
    /// memory order (ceiling and floor depths are the same along a row;
    /// the floor's lighting is stepped along the row by rotation instead of
    /// two cosines per pixel); the billboards go on top, column by column.
    #[allow(clippy::too_many_arguments)]
    pub fn render(
        &mut self,
        world: &World,
        objects: &[Object],
        pose: Pose2D,
        cfg: &CameraConfig,
        with_depth: bool,
        faults: &Faults,
        rng: &mut ChaCha8Rng,
        out: &mut Frame,
    ) {
        let cam = Camera::at(pose, cfg);
        let (w, h) = (cfg.width as usize, cfg.height as usize);
        out.width = cfg.width;
        out.height = cfg.height;
        out.focal = cam.focal;
        out.cx = cam.cx;
        out.cy = cam.cy;
        // Every pixel is written below: no clearing needed.
        out.rgb.resize(w * h * 3, 0);
        out.depth.clear();
        if with_depth {
            out.depth.resize(w * h, 0.0);
        }
        crate::sensors::cull(world, cam.pos, MAX_RANGE, &mut self.near);
        self.collect(world, objects, &cam);
        self.cast_columns(&cam, w);
        self.fill_rows(&cam, w, h, with_depth, out);
        self.paint_billboards(world, &cam, w, h, with_depth, out);
        self.apply_faults(out, faults, rng);
    }

    /// Pass 1: each column's ray, nearest wall, wall rows and colours.
    fn cast_columns(&mut self, cam: &Camera, w: usize) {
        let f = cam.focal;
        let hc = cam.mount_height;
        self.cols.clear();
        for u in 0..w {
            let a = (u as f64 + 0.5 - cam.cx) / f;
            // Unnormalised: the ray parameter is the optical depth z.
            let dir = cam.fwd.plus(cam.right.scale(a));
            let mut zw = f64::INFINITY;
            for s in &self.near {
                if let Some(t) = s.ray_hit(cam.pos, dir) {
                    if t < zw {
                        zw = t;
                    }
                }
            }
            let wall_hit = cam.pos.plus(dir.scale(zw.min(MAX_RANGE)));
            let wall_light = light(wall_hit) / (1.0 + 0.06 * zw.min(MAX_RANGE));
            let ceiling = [0.86, 0.86, 0.88].map(|c| to_u8(c * wall_light.max(0.8)));
            let foot = [0.40, 0.38, 0.36].map(|c| to_u8(c * wall_light));
            let wall = [0.80, 0.77, 0.72].map(|c| to_u8(c * wall_light));
            self.cols.push(Column {
                dir,
                zw,
                v_top: cam.cy - f * (WALL_HEIGHT - hc) / zw,
                v_bot: cam.cy + f * hc / zw,
                ceiling,
                foot,
                wall,
            });
        }
    }

    /// Pass 2: ceiling, wall and floor, row by row.
    fn fill_rows(&mut self, cam: &Camera, w: usize, h: usize, with_depth: bool, out: &mut Frame) {
        let f = cam.focal;
        let hc = cam.mount_height;
        let depth_of = |z: f64| {
            if z.is_finite() && z <= MAX_RANGE {
                z as f32
            } else {
                0.0
            }
        };
        let min_bot = self
            .cols
            .iter()
            .map(|c| c.v_bot)
            .fold(f64::INFINITY, f64::min);
        for v in 0..h {
            let vc = v as f64 + 0.5;
            let z_ceil = f * (WALL_HEIGHT - hc) / (cam.cy - vc);
            let z_floor = f * hc / (vc - cam.cy);
            let has_floor = vc > min_bot;
            let floor_fall = 1.0 + 0.04 * z_floor;
            if has_floor {
                self.floor_light_row(cam, z_floor, w);
            }
            let row = &mut out.rgb[v * w * 3..(v + 1) * w * 3];
            for (u, c) in self.cols.iter().enumerate() {
                let (px, z) = if vc < c.v_top {
                    (c.ceiling, z_ceil)
                } else if vc > c.v_bot {
                    let p = cam.pos.plus(c.dir.scale(z_floor));
                    let tile = (floor_i64(p.x / 0.5) + floor_i64(p.y / 0.5)) & 1;
                    let g = if tile == 0 { 0.50 } else { 0.44 };
                    let k = self.floor_light[u] / floor_fall;
                    let grey = to_u8(g * k);
                    ([grey, grey, to_u8((g + 0.03) * k)], z_floor)
                } else {
                    let zh = hc - (vc - cam.cy) * c.zw / f;
                    (if zh < 0.06 { c.foot } else { c.wall }, c.zw)
                };
                row[u * 3..u * 3 + 3].copy_from_slice(&px);
                if with_depth {
                    out.depth[v * w + u] = depth_of(z);
                }
            }
        }
    }

    /// [`light`] at the floor point of every column of a row at depth `z`.
    /// The point moves linearly along the row, so both cosines are stepped
    /// by a rotation, re-seeded every [`RESEED`] columns (error ~1e-14).
    fn floor_light_row(&mut self, cam: &Camera, z: f64, w: usize) {
        self.floor_light.clear();
        let f = cam.focal;
        // p(u) = pos + z (fwd + right (u + 0.5 - cx) / f).
        let dx = 1.3 * z * cam.right.x / f;
        let dy = 1.1 * z * cam.right.y / f;
        let (sdx, cdx) = dx.sin_cos();
        let (sdy, cdy) = dy.sin_cos();
        let (mut ca, mut sa, mut cb, mut sb) = (0.0, 0.0, 0.0, 0.0);
        for u in 0..w {
            if u % RESEED == 0 {
                let p = cam.pos.plus(self.cols[u].dir.scale(z));
                (sa, ca) = (1.3 * p.x).sin_cos();
                (sb, cb) = (1.1 * p.y + 0.5).sin_cos();
            }
            self.floor_light.push(0.9 + 0.1 * ca * cb);
            (ca, sa) = (ca * cdx - sa * sdx, sa * cdx + ca * sdx);
            (cb, sb) = (cb * cdy - sb * sdy, sb * cdy + cb * sdy);
        }
    }

    /// Pass 3: billboards in front of the wall, far to near, per column.
    fn paint_billboards(
        &mut self,
        world: &World,
        cam: &Camera,
        w: usize,
        h: usize,
        with_depth: bool,
        out: &mut Frame,
    ) {
        let f = cam.focal;
        let hc = cam.mount_height;
        if self.bills.is_empty() {
            return;
        }
        for (u, col) in self.cols.iter().enumerate() {
            let (dir, zw) = (col.dir, col.zw);
            self.hits.clear();
            for (k, b) in self.bills.iter().enumerate() {
                let seg = Segment::new(
                    b.c.minus(b.axis.scale(b.half_w)),
                    b.c.plus(b.axis.scale(b.half_w)),
                );
                if let Some(t) = seg.ray_hit(cam.pos, dir) {
                    if t > 1e-3 && t < zw {
                        let p = cam.pos.plus(dir.scale(t));
                        let s = (p.minus(seg.a).dot(b.axis) / (2.0 * b.half_w)).clamp(0.0, 1.0);
                        self.hits.push((t, k, s));
                    }
                }
            }
            self.hits.sort_by(|x, y| y.0.total_cmp(&x.0));
            for &(t, k, s) in &self.hits {
                let b = self.bills[k];
                let vt = (cam.cy + f * (hc - b.z1) / t).max(0.0);
                let vb = (cam.cy + f * (hc - b.z0) / t).min(h as f64);
                if vb <= vt {
                    continue;
                }
                let lk = light(b.c) / (1.0 + 0.03 * t);
                for v in (vt.round() as usize)..(vb.round() as usize).min(h) {
                    let z = hc - (v as f64 + 0.5 - cam.cy) * t / f;
                    let r = ((b.z1 - z) / (b.z1 - b.z0)).clamp(0.0, 1.0);
                    let col = texel(world, &b.skin, s, r);
                    let i = (v * w + u) * 3;
                    out.rgb[i] = to_u8(col[0] * lk);
                    out.rgb[i + 1] = to_u8(col[1] * lk);
                    out.rgb[i + 2] = to_u8(col[2] * lk);
                    if with_depth {
                        out.depth[v * w + u] = t as f32;
                    }
                }
            }
        }
    }

    fn collect(&mut self, world: &World, objects: &[Object], cam: &Camera) {
        self.bills.clear();
        let visible = |c: Vec2, r: f64| {
            let d = c.minus(cam.pos);
            d.norm() < MAX_RANGE && d.dot(cam.fwd) > -r
        };
        for (i, b) in world.boards.iter().enumerate() {
            if !visible(b.center, b.width) {
                continue;
            }
            let normal = Vec2::from_angle(b.read_heading + std::f64::consts::PI);
            let front = normal.dot(cam.pos.minus(b.center)) > 0.0;
            let right = b.right();
            self.bills.push(Billboard {
                c: b.center,
                axis: right,
                half_w: b.width * 0.5,
                z0: b.z - b.height * 0.5,
                z1: b.z + b.height * 0.5,
                skin: if front {
                    Skin::Board { board: i }
                } else {
                    Skin::BoardBack
                },
            });
        }
        for t in &world.tags {
            if !visible(t.center, t.size) {
                continue;
            }
            let normal = Vec2::from_angle(t.read_heading + std::f64::consts::PI);
            if normal.dot(cam.pos.minus(t.center)) <= 0.0 {
                continue;
            }
            let right = Vec2::from_angle(t.read_heading - std::f64::consts::FRAC_PI_2);
            // A white margin of a quarter tag around the black-bordered code.
            let m = t.size * 1.5;
            self.bills.push(Billboard {
                c: t.center.plus(normal.scale(0.001)),
                axis: right,
                half_w: m * 0.5,
                z0: t.z - m * 0.5,
                z1: t.z + m * 0.5,
                skin: Skin::Tag { id: t.id },
            });
        }
        for st in &world.stores {
            let out_n = Vec2::from_angle(st.facing);
            if !visible(st.pos, st.sign_width) || out_n.dot(cam.pos.minus(st.pos)) <= 0.0 {
                continue;
            }
            let along = Vec2::new(out_n.y, -out_n.x);
            self.bills.push(Billboard {
                c: st.pos.plus(out_n.scale(0.005)),
                axis: along,
                half_w: st.sign_width * 0.5,
                z0: st.sign_z - st.sign_height * 0.5,
                z1: st.sign_z + st.sign_height * 0.5,
                skin: Skin::Panel { class: st.kind },
            });
            let sh = &st.shelf;
            self.bills.push(Billboard {
                c: sh.center,
                axis: along,
                half_w: sh.width * 0.5,
                z0: 0.0,
                z1: (sh.z - ITEM_HALF.1 - 0.005).max(0.01),
                skin: Skin::Shelf,
            });
        }
        // The pickup zone's signs, drawn like a store's sign panel with the
        // pickup icon (the synthetic detector reports them as `pickup`).
        for ps in &world.pickup_signs {
            let out_n = Vec2::from_angle(ps.facing);
            if !visible(ps.pos, ps.width) || out_n.dot(cam.pos.minus(ps.pos)) <= 0.0 {
                continue;
            }
            self.bills.push(Billboard {
                c: ps.pos.plus(out_n.scale(0.005)),
                axis: Vec2::new(out_n.y, -out_n.x),
                half_w: ps.width * 0.5,
                z0: ps.z - ps.height * 0.5,
                z1: ps.z + ps.height * 0.5,
                skin: Skin::Panel {
                    class: DetClass::Pickup,
                },
            });
        }
        for ob in objects {
            if !visible(ob.pos, ITEM_HALF.0) {
                continue;
            }
            // Items face the camera, as the synthetic detector's boxes do.
            self.bills.push(Billboard {
                c: ob.pos,
                axis: cam.right,
                half_w: ITEM_HALF.0,
                z0: ob.z - ITEM_HALF.1,
                z1: ob.z + ITEM_HALF.1,
                skin: Skin::Panel { class: ob.class },
            });
        }
    }

    fn apply_faults(&mut self, out: &mut Frame, faults: &Faults, rng: &mut ChaCha8Rng) {
        let (w, h) = (out.width as usize, out.height as usize);
        // Every draw happens whatever the settings, so one seed's stream is
        // the same across fault levels.
        let gain = 1.0 + faults.exposure * (2.0 * rng.gen::<f64>() - 1.0);
        let occ = rng.gen::<f64>() < faults.occlusion;
        let ow = rng.gen_range(0.1..0.4) * w as f64;
        let oh = rng.gen_range(0.2..0.7) * h as f64;
        let ox = rng.gen::<f64>() * (w as f64 - ow);
        let oy = rng.gen::<f64>() * (h as f64 - oh);
        if faults.exposure > 0.0 {
            let g = gain.max(0.05);
            for p in out.rgb.iter_mut() {
                *p = (*p as f64 * g).round().clamp(0.0, 255.0) as u8;
            }
        }
        if occ {
            // Something dark and near passes in front of the lens.
            for y in oy as usize..((oy + oh) as usize).min(h) {
                for x in ox as usize..((ox + ow) as usize).min(w) {
                    let i = (y * w + x) * 3;
                    out.rgb[i..i + 3].copy_from_slice(&[38, 34, 30]);
                    if !out.depth.is_empty() {
                        out.depth[y * w + x] = 0.25;
                    }
                }
            }
        }
        let noise_seed: u64 = rng.gen();
        let r = faults.blur.round() as usize;
        if r > 0 {
            box_blur(&mut out.rgb, &mut self.scratch, w, h, r);
        }
        if faults.image_noise > 0.0 {
            add_noise(&mut out.rgb, faults.image_noise * 255.0, noise_seed);
        }
    }
}

/// Adds zero-mean noise of standard deviation `sd` (levels) to every byte.
///
/// Per byte, one SplitMix64 step from `seed` (one draw of the camera's
/// generator per frame) gives four 16-bit uniforms whose centred sum is
/// scaled to unit variance (Irwin–Hall, n = 4: close to Gaussian, tails cut
/// at ±3.46 σ). A cryptographic generator per byte made one noisy frame
/// cost about a second in test builds; this is a few integer operations.
fn add_noise(rgb: &mut [u8], sd: f64, seed: u64) {
    let mut state = seed;
    // Sum of four U(0, 1) has mean 2 and variance 1/3.
    let k = sd * 3f64.sqrt() / 65536.0;
    for p in rgb.iter_mut() {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        let sum = (z & 0xFFFF) + ((z >> 16) & 0xFFFF) + ((z >> 32) & 0xFFFF) + (z >> 48);
        let g = (sum as f64 + 2.0) * k - 2.0 * 65536.0 * k;
        *p = (*p as f64 + g).round().clamp(0.0, 255.0) as u8;
    }
}

/// A separable box blur of radius `r` (window 2r+1), edges clamped.
fn box_blur(rgb: &mut [u8], tmp: &mut Vec<u8>, w: usize, h: usize, r: usize) {
    tmp.clear();
    tmp.resize(rgb.len(), 0);
    let n = (2 * r + 1) as u32;
    for y in 0..h {
        for c in 0..3 {
            let at = |x: isize| rgb[(y * w + x.clamp(0, w as isize - 1) as usize) * 3 + c] as u32;
            let mut sum: u32 = (-(r as isize)..=r as isize).map(at).sum();
            for x in 0..w {
                tmp[(y * w + x) * 3 + c] = ((sum + n / 2) / n) as u8;
                sum += at(x as isize + r as isize + 1);
                sum -= at(x as isize - r as isize);
            }
        }
    }
    for x in 0..w {
        for c in 0..3 {
            let at = |y: isize| tmp[(y.clamp(0, h as isize - 1) as usize * w + x) * 3 + c] as u32;
            let mut sum: u32 = (-(r as isize)..=r as isize).map(at).sum();
            for y in 0..h {
                rgb[(y * w + x) * 3 + c] = ((sum + n / 2) / n) as u8;
                sum += at(y as isize + r as isize + 1);
                sum -= at(y as isize - r as isize);
            }
        }
    }
}

/// 5x5 letters of the icon pictograms, rows top down, bit 4 = left.
fn letter(c: DetClass) -> [u8; 5] {
    match c {
        DetClass::Pickup => [0b11110, 0b10001, 0b11110, 0b10000, 0b10000], // P
        DetClass::Cafe => [0b01111, 0b10000, 0b10000, 0b10000, 0b01111],   // C
        DetClass::ConvenienceStore => [0b01111, 0b10000, 0b01110, 0b00001, 0b11110], // S
        DetClass::HamburgerStore => [0b10001, 0b10001, 0b11111, 0b10001, 0b10001], // H
        DetClass::Pharmacy => [0b00100, 0b00100, 0b11111, 0b00100, 0b00100], // +
        DetClass::Hamburger => [0b11110, 0b10001, 0b11110, 0b10001, 0b11110], // B
        DetClass::IcedCoffee => [0b11111, 0b00100, 0b00100, 0b00100, 0b11111], // I
        DetClass::HotCoffee => [0b11111, 0b00100, 0b00100, 0b00100, 0b00100], // T
        DetClass::Medicine => [0b10001, 0b11011, 0b10101, 0b10001, 0b10001], // M
        _ => [0; 5],
    }
}

/// Whether texture point (s, r) of a glyph of `c` is in its pictogram.
fn pictogram(c: DetClass, s: f64, r: f64) -> bool {
    match c {
        DetClass::Left | DetClass::Right => {
            let s = if c == DetClass::Right { 1.0 - s } else { s };
            let head = (0.08..0.45).contains(&s) && (r - 0.5).abs() <= 0.42 * (s - 0.08) / 0.37;
            let shaft = (0.45..0.92).contains(&s) && (r - 0.5).abs() <= 0.14;
            head || shaft
        }
        DetClass::Straight => {
            let head = (0.08..0.5).contains(&r) && (s - 0.5).abs() <= 0.24 * (r - 0.08) / 0.42;
            let shaft = (0.5..0.92).contains(&r) && (s - 0.5).abs() <= 0.07;
            head || shaft
        }
        _ => {
            // The letter in the middle 60% (square cells on wide glyphs too).
            let (x, y) = ((s - 0.2) / 0.6, (r - 0.2) / 0.6);
            if !(0.0..1.0).contains(&x) || !(0.0..1.0).contains(&y) {
                return false;
            }
            let row = letter(c)[(y * 5.0) as usize];
            row & (0b10000 >> ((x * 5.0) as usize)) != 0
        }
    }
}

fn glyph_texel(c: DetClass, s: f64, r: f64) -> [f64; 3] {
    let Some(base) = glyph_colour(c) else {
        return [0.5, 0.5, 0.5];
    };
    let k = if pictogram(c, s, r) {
        GLYPH_LEVEL * PICTOGRAM_SHADE
    } else {
        GLYPH_LEVEL
    };
    base.map(|v| v * k)
}

fn texel(world: &World, skin: &Skin, s: f64, r: f64) -> [f64; 3] {
    const WHITE: [f64; 3] = [0.94, 0.94, 0.93];
    match *skin {
        Skin::BoardBack => [0.55, 0.55, 0.56],
        Skin::Shelf => {
            if r < 0.08 {
                [0.62, 0.46, 0.30]
            } else {
                [0.46, 0.33, 0.22]
            }
        }
        Skin::Panel { class } => glyph_texel(class, s, r),
        Skin::Tag { id } => {
            // Margin, black border, 4x4 code from the id, as a tag family
            // would lay it out (not a decodable AprilTag).
            let (x, y) = ((s - 1.0 / 6.0) * 1.5, (r - 1.0 / 6.0) * 1.5);
            if !(0.0..1.0).contains(&x) || !(0.0..1.0).contains(&y) {
                return WHITE;
            }
            let (cx, cy) = ((x * 6.0) as u32, (y * 6.0) as u32);
            if cx == 0 || cy == 0 || cx == 5 || cy == 5 {
                return [0.05, 0.05, 0.05];
            }
            let bit = (cy - 1) * 4 + (cx - 1);
            let code = id.wrapping_mul(2_654_435_761) ^ 0x5a5a;
            if code >> bit & 1 == 1 {
                [0.05, 0.05, 0.05]
            } else {
                WHITE
            }
        }
        Skin::Board { board } => {
            let b = &world.boards[board];
            let x = (s - 0.5) * b.width;
            let z = (0.5 - r) * b.height;
            if (b.width * 0.5 - x.abs()) < 0.003 || (b.height * 0.5 - z.abs()) < 0.003 {
                return [0.25, 0.25, 0.27];
            }
            for a in &b.arrows {
                for (class, zc) in [(a.dir, ROW_OFFSET), (a.poi, -ROW_OFFSET)] {
                    let gx = (x - a.slot) / (2.0 * ARROW_HALF.0) + 0.5;
                    let gr = (zc - z) / (2.0 * ARROW_HALF.1) + 0.5;
                    if (0.0..1.0).contains(&gx) && (0.0..1.0).contains(&gr) {
                        return glyph_texel(class, gx, gr);
                    }
                }
            }
            WHITE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::add_noise;

    #[test]
    fn image_noise_has_the_asked_spread_and_is_seeded() {
        let mut a = vec![128u8; 300_000];
        add_noise(&mut a, 10.0, 42);
        let n = a.len() as f64;
        let mean = a.iter().map(|&v| v as f64).sum::<f64>() / n;
        let var = a.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n;
        assert!((mean - 128.0).abs() < 0.1, "mean {mean}");
        // Rounding to levels adds 1/12 to the variance.
        assert!((var.sqrt() - 10.0).abs() < 0.2, "sd {}", var.sqrt());
        let mut b = vec![128u8; 300_000];
        add_noise(&mut b, 10.0, 42);
        assert_eq!(a, b);
        add_noise(&mut b, 10.0, 43);
        assert_ne!(a, b);
    }
}
