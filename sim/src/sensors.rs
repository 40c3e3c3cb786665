//! Sensor synthesis from the world geometry: the local costmap (ray casting),
//! AprilTag poses, signboard and store-front boxes, item boxes with 3-D
//! points. Each function fills a reused output buffer.

use crate::config::{CameraConfig, CostmapConfig, ObjectConfig, SignConfig, TagConfig};
use crate::faults::Faults;
use crate::geom::{wrap_angle, Segment, Vec2};
use crate::world::{Object, World};
use canopy_port::{occupancy, BBox, Costmap, DetClass, Detection, Pose2D, TagDetection};
use nalgebra::{UnitComplex, Vector2};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// A standard normal sample (Box–Muller; two uniforms per call keeps the
/// stream's consumption fixed whatever the caller does with the value).
pub(crate) fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.gen::<f64>().max(1e-300);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A pinhole camera at a robot pose.
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    pub pos: Vec2,
    pub yaw: f64,
    pub fwd: Vec2,
    pub right: Vec2,
    pub mount_height: f64,
    pub focal: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: f64,
    pub height: f64,
    pub half_hfov: f64,
    pub half_vfov: f64,
}

impl Camera {
    /// The camera `cfg` on a robot at `pose`.
    pub fn at(pose: Pose2D, cfg: &CameraConfig) -> Camera {
        let fwd = Vec2::from_angle(pose.yaw);
        let right = Vec2::new(fwd.y, -fwd.x);
        let focal = cfg.focal_px();
        Camera {
            pos: Vec2::new(pose.x, pose.y).plus(fwd.scale(cfg.mount_forward)),
            yaw: pose.yaw,
            fwd,
            right,
            mount_height: cfg.mount_height,
            focal,
            cx: cfg.width as f64 * 0.5,
            cy: cfg.height as f64 * 0.5,
            width: cfg.width as f64,
            height: cfg.height as f64,
            half_hfov: cfg.hfov_deg.to_radians() * 0.5,
            half_vfov: cfg.vfov() * 0.5,
        }
    }

    /// A world point (plane position, height) in the optical frame
    /// (x right, y down, z forward).
    pub fn optical(&self, p: Vec2, z: f64) -> [f64; 3] {
        let d = p.minus(self.pos);
        [d.dot(self.right), self.mount_height - z, d.dot(self.fwd)]
    }

    /// The inverse of [`Camera::optical`]: (plane position, height).
    pub fn world(&self, o: [f64; 3]) -> (Vec2, f64) {
        (
            self.pos
                .plus(self.right.scale(o[0]))
                .plus(self.fwd.scale(o[2])),
            self.mount_height - o[1],
        )
    }

    /// Pixel of an optical-frame point in front of the camera.
    pub fn project(&self, o: [f64; 3]) -> Option<(f64, f64)> {
        if o[2] <= 1e-6 {
            return None;
        }
        Some((
            self.cx + self.focal * o[0] / o[2],
            self.cy + self.focal * o[1] / o[2],
        ))
    }

    /// Whether an optical point lies inside the field of view.
    pub fn in_fov(&self, o: [f64; 3]) -> bool {
        o[2] > 1e-6
            && o[0].atan2(o[2]).abs() <= self.half_hfov + 1e-12
            && o[1].atan2(o[2]).abs() <= self.half_vfov + 1e-12
    }

    /// The pixel box of a vertical rectangle centred at (`c`, `z`), spanning
    /// `half_w` along `axis` and `half_h` in height; clipped to the image.
    /// `None` when it is behind the camera, its centre is off the image, or
    /// it is smaller than `min_px`.
    pub fn rect_box(
        &self,
        c: Vec2,
        z: f64,
        axis: Vec2,
        half_w: f64,
        half_h: f64,
        min_px: f64,
    ) -> Option<BBox> {
        let (mut x1, mut y1, mut x2, mut y2) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for (sw, sh) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let p = c.plus(axis.scale(sw * half_w));
            let (u, v) = self.project(self.optical(p, z + sh * half_h))?;
            x1 = x1.min(u);
            x2 = x2.max(u);
            y1 = y1.min(v);
            y2 = y2.max(v);
        }
        let (uc, vc) = ((x1 + x2) * 0.5, (y1 + y2) * 0.5);
        if uc < 0.0 || uc >= self.width || vc < 0.0 || vc >= self.height {
            return None;
        }
        let b = BBox {
            x1: x1.max(0.0),
            y1: y1.max(0.0),
            x2: x2.min(self.width),
            y2: y2.min(self.height),
        };
        if (b.x2 - b.x1).min(b.y2 - b.y1) < min_px {
            return None;
        }
        Some(b)
    }
}

/// Whether the sight line `a`–`b` crosses a wall of `segs`.
fn occluded(segs: &[Segment], a: Vec2, b: Vec2) -> bool {
    segs.iter().any(|s| s.intersects(a, b))
}

/// Fills `near` with the wall surfaces within `range` of `p` that `p` can
/// see: the arena sides, the thin walls, and the block faces whose outside
/// `p` is on (a sight line into a convex block always crosses such a face
/// first, so occlusion tests lose nothing).
pub(crate) fn cull(world: &World, p: Vec2, range: f64, near: &mut Vec<Segment>) {
    near.clear();
    for s in world.arena.edges() {
        if s.bounds().distance_to(p) <= range {
            near.push(s);
        }
    }
    // Only the blocks and thin walls the index finds near `p`; the order
    // of `near` does not matter to its users (occlusion, nearest hits).
    let area = crate::index::square(p, range);
    for b in world
        .index
        .blocks
        .meeting_iter(&area)
        .map(|i| &world.blocks[i])
    {
        if b.distance_to(p) > range {
            continue;
        }
        // Edges run counter-clockwise: the outside is to their right.
        for s in b.edges() {
            let outside = s.b.minus(s.a).cross(p.minus(s.a)) < 0.0;
            if outside && s.bounds().distance_to(p) <= range {
                near.push(s);
            }
        }
    }
    for s in world
        .index
        .thin_walls
        .meeting_iter(&area)
        .map(|i| &world.thin_walls[i])
    {
        if s.bounds().distance_to(p) <= range {
            near.push(*s);
        }
    }
}

/// Prepares an empty costmap grid of the configured shape.
pub fn costmap_shell(cfg: &CostmapConfig) -> Costmap {
    let [rc, rr] = cfg.robot_cell.unwrap_or([cfg.width / 2, cfg.height / 2]);
    Costmap {
        width: cfg.width,
        height: cfg.height,
        resolution: cfg.resolution,
        origin_x: -(rc as f64 + 0.5) * cfg.resolution,
        origin_y: -(rr as f64 + 0.5) * cfg.resolution,
        data: vec![occupancy::UNKNOWN; cfg.width as usize * cfg.height as usize],
    }
}

/// The local costmap synthesiser: rays at fixed robot-frame angles, and a
/// table of every grid cell in range with its distance and nearest ray.
///
/// Per frame it intersects each ray with the nearby walls, then marks a cell
/// free when its centre is nearer than the hit of its ray and of both
/// neighbouring rays (so cells at a shadow's edge stay unknown rather than
/// being called free), and marks the cell holding each hit point occupied.
/// Everything else (behind walls, out of range, in the blind zone) stays
/// unknown. The grid is in the robot frame, so the table never changes.
#[derive(Clone, Debug)]
pub struct CostmapCaster {
    cfg: CostmapConfig,
    /// (cos, sin) of each ray's robot-frame angle.
    rays: Vec<(f64, f64)>,
    full: bool,
    /// (cell index, nearest ray, centre distance).
    cells: Vec<(u32, u32, f64)>,
    /// Per-frame: segment constants and the hit distance of each ray.
    segs: Vec<RaySeg>,
    hits: Vec<f64>,
}

/// Per-frame constants of one wall segment for rays from a fixed origin:
/// `w = a - o`, `e = b - a`, `w × e`.
#[derive(Clone, Copy, Debug, Default)]
struct RaySeg {
    wx: f64,
    wy: f64,
    ex: f64,
    ey: f64,
    wxe: f64,
}

impl CostmapCaster {
    /// Builds the ray and cell tables for `cfg` (and the grid of `shell`).
    pub fn new(cfg: &CostmapConfig) -> CostmapCaster {
        let shell = costmap_shell(cfg);
        let res = cfg.resolution;
        let fov = cfg.fov_deg.to_radians().min(std::f64::consts::TAU);
        let full = fov >= std::f64::consts::TAU - 1e-9;
        // 1.5 rays per cell width at the range limit.
        let n = ((fov * cfg.range / res) * 1.5).ceil();
        // Unvalidated (programmatic) settings must not panic: fall back to 8.
        let n = if n.is_finite() {
            n.clamp(8.0, 200_000.0) as usize
        } else {
            8
        };
        let step = fov / n as f64;
        let start = if full { 0.0 } else { -fov * 0.5 + step * 0.5 };
        let rays = (0..n)
            .map(|i| {
                let (s, c) = (start + i as f64 * step).sin_cos();
                (c, s)
            })
            .collect();
        let mut cells = Vec::new();
        for row in 0..shell.height {
            for col in 0..shell.width {
                let x = shell.origin_x + (col as f64 + 0.5) * res;
                let y = shell.origin_y + (row as f64 + 0.5) * res;
                let d = x.hypot(y);
                if d > cfg.range || d < cfg.min_range {
                    continue;
                }
                let a = y.atan2(x);
                let k = if full {
                    (a.rem_euclid(std::f64::consts::TAU) / step).round() as i64
                } else {
                    if a.abs() > fov * 0.5 {
                        continue;
                    }
                    ((a - start) / step).round() as i64
                };
                let k = k.rem_euclid(n as i64) as u32;
                cells.push((row * shell.width + col, k, d));
            }
        }
        CostmapCaster {
            cfg: cfg.clone(),
            rays,
            full,
            cells,
            segs: Vec::new(),
            hits: vec![f64::INFINITY; n],
        }
    }

    /// Room for `segments` wall segments (the world's count), so a cast
    /// never grows its buffers.
    pub fn reserve(&mut self, segments: usize) {
        self.segs.reserve(segments);
    }

    /// An empty grid of the configured shape.
    pub fn shell(&self) -> Costmap {
        costmap_shell(&self.cfg)
    }

    /// Ray-casts the walls `near` (world frame) seen from `pose` into `out`.
    pub fn cast(&mut self, near: &[Segment], pose: Pose2D, out: &mut Costmap) {
        out.data.fill(occupancy::UNKNOWN);
        self.segs.clear();
        // `near` is bounded by the world's segments ([`Self::reserve`]).
        self.segs.reserve(near.len());
        for sg in near {
            let (wx, wy) = (sg.a.x - pose.x, sg.a.y - pose.y);
            let (ex, ey) = (sg.b.x - sg.a.x, sg.b.y - sg.a.y);
            self.segs.push(RaySeg {
                wx,
                wy,
                ex,
                ey,
                wxe: wx * ey - wy * ex,
            });
        }
        let heading = UnitComplex::new(pose.yaw);
        let min_range = self.cfg.min_range;
        for (k, &(c, s)) in self.rays.iter().enumerate() {
            // World direction of the ray.
            let d = heading * Vector2::new(c, s);
            let (dx, dy) = (d.x, d.y);
            let mut hit = f64::INFINITY;
            for g in &self.segs {
                // t = (w × e) / (d × e), u = (w × d) / (d × e), with the
                // range checks done before the division.
                let den = dx * g.ey - dy * g.ex;
                let wxd = g.wx * dy - g.wy * dx;
                let ok = if den > 1e-12 {
                    g.wxe >= 0.0 && wxd >= 0.0 && wxd <= den
                } else if den < -1e-12 {
                    g.wxe <= 0.0 && wxd <= 0.0 && wxd >= den
                } else {
                    false
                };
                if ok {
                    let t = g.wxe / den;
                    if t < hit {
                        hit = t;
                    }
                }
            }
            // An obstacle inside the blind zone hides the whole ray.
            self.hits[k] = if hit < min_range { -1.0 } else { hit };
        }
        let n = self.hits.len();
        for &(idx, k, d) in &self.cells {
            let k = k as usize;
            let prev = if k == 0 {
                if self.full {
                    self.hits[n - 1]
                } else {
                    self.hits[0]
                }
            } else {
                self.hits[k - 1]
            };
            let next = if k + 1 == n {
                if self.full {
                    self.hits[0]
                } else {
                    self.hits[k]
                }
            } else {
                self.hits[k + 1]
            };
            if d < self.hits[k].min(prev).min(next) {
                out.data[idx as usize] = occupancy::FREE;
            }
        }
        let res = out.resolution;
        let (w, h) = (out.width as i64, out.height as i64);
        for (k, &(c, s)) in self.rays.iter().enumerate() {
            let t = self.hits[k];
            if t < min_range || t > self.cfg.range {
                continue;
            }
            // The hit point in the robot frame, nudged into the wall.
            let t = t + 1e-9;
            let col = ((t * c - out.origin_x) / res).floor() as i64;
            let row = ((t * s - out.origin_y) / res).floor() as i64;
            if col >= 0 && row >= 0 && col < w && row < h {
                out.data[(row * w + col) as usize] = occupancy::OCCUPIED;
            }
        }
    }
}

/// One-shot ray cast (builds the tables each call; the simulator keeps a
/// [`CostmapCaster`] instead).
pub fn cast_costmap(near: &[Segment], pose: Pose2D, cfg: &CostmapConfig, out: &mut Costmap) {
    CostmapCaster::new(cfg).cast(near, pose, out);
}

/// Per-frame fault state the sensor functions need.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct FrameFaults {
    /// All tags lost this frame (a burst is running).
    pub tag_burst: bool,
}

/// Tags visible from `cam` into `out`, sorted by id.
#[allow(clippy::too_many_arguments)]
pub(crate) fn detect_tags(
    world: &World,
    near: &[Segment],
    cam: &Camera,
    cfg: &TagConfig,
    faults: &Faults,
    ff: FrameFaults,
    rng: &mut ChaCha8Rng,
    scratch: &mut Vec<usize>,
    out: &mut Vec<TagDetection>,
) {
    out.clear();
    // Room for every tag at once: a frame never grows the buffer (the
    // zero-allocation tick covers the simulator's steps too).
    out.reserve(world.tags.len());
    let cos_inc = cfg.max_incidence_deg.to_radians().cos();
    let p_drop = 1.0 - (1.0 - cfg.dropout) * (1.0 - faults.tag_dropout);
    let noise_k = 1.0 + faults.pose_noise;
    // A tag at depth `range` inside the field of view lies within
    // `range / cos` of the camera; twice the range covers any lens. The
    // range grows with the tag's side, so the largest side bounds it.
    let max_scale = (world.index.max_tag_size / crate::config::REFERENCE_TAG_SIZE).max(1.0);
    world
        .index
        .tags
        .near(cam.pos, 2.0 * cfg.range * max_scale + 0.1, scratch);
    for tag in scratch.iter().map(|&i| &world.tags[i]) {
        let o = cam.optical(tag.center, tag.z);
        // The tag's side scales what the detector can do (TagConfig docs).
        let scale = tag.size / crate::config::REFERENCE_TAG_SIZE;
        if o[2] < cfg.min_range || o[2] > cfg.range * scale || !cam.in_fov(o) {
            continue;
        }
        let normal = Vec2::from_angle(tag.read_heading + std::f64::consts::PI);
        let to_cam = cam.pos.minus(tag.center);
        let d = to_cam.norm();
        if d <= 1e-9 || normal.dot(to_cam) / d < cos_inc {
            continue;
        }
        if occluded(near, cam.pos, tag.center) {
            continue;
        }
        // Draws happen for every visible tag, whatever the outcome, so the
        // stream stays aligned across fault settings of the same seed.
        let u: f64 = rng.gen();
        let n = [gauss(rng), gauss(rng), gauss(rng), gauss(rng)];
        if ff.tag_burst || u < p_drop {
            continue;
        }
        let sp = cfg.position_sigma * o[2] * noise_k / scale + faults.pose_noise * 0.005;
        let sy = cfg.yaw_sigma * noise_k + faults.pose_noise * 0.02;
        out.push(TagDetection {
            id: tag.id,
            x: o[0] + sp * n[0],
            y: o[1] + sp * n[1],
            z: o[2] + sp * n[2],
            yaw: wrap_angle(tag.read_heading - cam.yaw + sy * n[3]),
            size: tag.size,
        });
    }
}

const POIS: [DetClass; 5] = [
    DetClass::Pickup,
    DetClass::Cafe,
    DetClass::ConvenienceStore,
    DetClass::HamburgerStore,
    DetClass::Pharmacy,
];

fn swapped(c: DetClass, rng: &mut ChaCha8Rng) -> DetClass {
    let others: Vec<DetClass> = POIS.iter().copied().filter(|p| *p != c).collect();
    others[rng.gen_range(0..others.len())]
}

fn jitter(b: BBox, s: f64, rng: &mut ChaCha8Rng, cam: &Camera) -> BBox {
    let n = [gauss(rng), gauss(rng), gauss(rng), gauss(rng)];
    if s == 0.0 {
        return b;
    }
    let x1 = (b.x1 + s * n[0]).clamp(0.0, cam.width);
    let y1 = (b.y1 + s * n[1]).clamp(0.0, cam.height);
    let x2 = (b.x2 + s * n[2]).clamp(0.0, cam.width);
    let y2 = (b.y2 + s * n[3]).clamp(0.0, cam.height);
    BBox {
        x1: x1.min(x2),
        y1: y1.min(y2),
        x2: x1.max(x2),
        y2: y1.max(y2),
    }
}

fn confidence(dist: f64, cos_inc: f64, rng: &mut ChaCha8Rng) -> f32 {
    let c = 0.95 - 0.08 * dist - 0.15 * (1.0 - cos_inc) + 0.02 * (rng.gen::<f64>() - 0.5);
    c.clamp(0.3, 0.99) as f32
}

/// Arrow and icon half extents on a board (width, height), m. Each arrow
/// sits in the upper half of its slot, its icon right below it, so the
/// nearest icon in pixels is the arrow's own.
pub const ARROW_HALF: (f64, f64) = (0.022, 0.012);
/// Vertical offset of arrow (+) and icon (−) centres from the board centre, m.
pub const ROW_OFFSET: f64 = 0.0155;

/// Whether `board` faces `cam` within the sign camera's range and incidence
/// and is not occluded: `(distance, cosine of incidence)` when it is.
pub(crate) fn board_in_view(
    near: &[Segment],
    cam: &Camera,
    cfg: &SignConfig,
    board: &crate::world::Board,
) -> Option<(f64, f64)> {
    let cos_lim = cfg.max_incidence_deg.to_radians().cos();
    let to_cam = cam.pos.minus(board.center);
    let d = to_cam.norm();
    if d > cfg.range || d <= 1e-9 {
        return None;
    }
    let normal = Vec2::from_angle(board.read_heading + std::f64::consts::PI);
    let cos_inc = normal.dot(to_cam) / d;
    if cos_inc < cos_lim || occluded(near, cam.pos, board.center) {
        return None;
    }
    Some((d, cos_inc))
}

/// Signboard arrows/icons and store fronts visible from `cam` into `out`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn detect_signs(
    world: &World,
    near: &[Segment],
    cam: &Camera,
    cfg: &SignConfig,
    faults: &Faults,
    rng: &mut ChaCha8Rng,
    scratch: &mut Vec<usize>,
    out: &mut Vec<Detection>,
) {
    out.clear();
    // Room for the most a frame can hold: reserved once, never grown.
    out.reserve(world.index.max_sign_detections);
    let shot = SignShot {
        near,
        cam,
        cfg,
        faults,
        cos_lim: cfg.max_incidence_deg.to_radians().cos(),
    };
    world.index.boards.near(cam.pos, cfg.range + 0.01, scratch);
    for board in scratch.iter().map(|&i| &world.boards[i]) {
        let Some((d, cos_inc)) = board_in_view(near, cam, cfg, board) else {
            continue;
        };
        let right = board.right();
        for a in &board.arrows {
            let c = board.center.plus(right.scale(a.slot));
            for (class, z) in [(a.dir, board.z + ROW_OFFSET), (a.poi, board.z - ROW_OFFSET)] {
                let b = cam.rect_box(c, z, right, ARROW_HALF.0, ARROW_HALF.1, cfg.min_box_px);
                shot.push(rng, out, (d, cos_inc), b, class);
            }
        }
    }
    // Store fronts and signs sit 0.02 m in front of their position.
    world.index.stores.near(cam.pos, cfg.range + 0.05, scratch);
    for st in scratch.iter().map(|&i| &world.stores[i]) {
        let out_n = Vec2::from_angle(st.facing);
        let face = st.pos.plus(out_n.scale(0.02));
        let sign = (st.pos, st.sign_z, st.sign_width, st.sign_height);
        shot.wall_sign(rng, out, face, out_n, sign, st.kind);
    }
    // The pickup zone's signs: the same model as a store front.
    world
        .index
        .pickup_signs
        .near(cam.pos, cfg.range + 0.05, scratch);
    for ps in scratch.iter().map(|&i| &world.pickup_signs[i]) {
        let out_n = Vec2::from_angle(ps.facing);
        let sign = (ps.pos, ps.z, ps.width, ps.height);
        shot.wall_sign(rng, out, ps.pos, out_n, sign, DetClass::Pickup);
    }
    false_positive(
        cam,
        faults,
        rng,
        out,
        &[
            DetClass::Left,
            DetClass::Right,
            DetClass::Straight,
            DetClass::Pickup,
            DetClass::Cafe,
            DetClass::ConvenienceStore,
            DetClass::HamburgerStore,
            DetClass::Pharmacy,
        ],
        false,
    );
}

/// One sign camera frame: what every sign box of it needs.
struct SignShot<'a> {
    near: &'a [Segment],
    cam: &'a Camera,
    cfg: &'a SignConfig,
    faults: &'a Faults,
    /// Cosine of the largest readable incidence.
    cos_lim: f64,
}

impl SignShot<'_> {
    /// A sign on a wall whose face is at `face` looking along `out_n`:
    /// `(centre, height, width, box height)` of its panel, of class `class`.
    fn wall_sign(
        &self,
        rng: &mut ChaCha8Rng,
        out: &mut Vec<Detection>,
        face: Vec2,
        out_n: Vec2,
        (pos, z, width, height): (Vec2, f64, f64, f64),
        class: DetClass,
    ) {
        let (cam, cfg) = (self.cam, self.cfg);
        let to_cam = cam.pos.minus(face);
        let d = to_cam.norm();
        if d > cfg.range || d <= 1e-9 {
            return;
        }
        let cos_inc = out_n.dot(to_cam) / d;
        if cos_inc < self.cos_lim || occluded(self.near, cam.pos, face) {
            return;
        }
        let along = Vec2::new(out_n.y, -out_n.x);
        let b = cam.rect_box(pos, z, along, width * 0.5, height * 0.5, cfg.min_box_px);
        self.push(rng, out, (d, cos_inc), b, class);
    }

    /// One box seen at `(distance, cosine of incidence)`: its draws (made
    /// whether or not it is kept, so the stream stays aligned across fault
    /// settings), corner noise, then the miss and swap faults.
    fn push(
        &self,
        rng: &mut ChaCha8Rng,
        out: &mut Vec<Detection>,
        (d, cos_inc): (f64, f64),
        b: Option<BBox>,
        class: DetClass,
    ) {
        let u: f64 = rng.gen();
        let us: f64 = rng.gen();
        let conf = confidence(d, cos_inc, rng);
        let Some(b) = b else {
            return;
        };
        let b = jitter(b, self.cfg.box_sigma_px, rng, self.cam);
        if u < self.faults.detection_miss {
            return;
        }
        let class = if class.is_poi() && us < self.faults.detection_swap {
            swapped(class, rng)
        } else {
            class
        };
        out.push(Detection {
            class,
            confidence: conf,
            bbox: b,
            point: None,
            track_id: None,
        });
    }
}

fn false_positive(
    cam: &Camera,
    faults: &Faults,
    rng: &mut ChaCha8Rng,
    out: &mut Vec<Detection>,
    classes: &[DetClass],
    with_point: bool,
) {
    let u: f64 = rng.gen();
    if u >= faults.false_positive {
        return;
    }
    let class = classes[rng.gen_range(0..classes.len())];
    let s = rng.gen_range(12.0..60.0);
    let x = rng.gen_range(0.0..(cam.width - s).max(1.0));
    let y = rng.gen_range(0.0..(cam.height - s).max(1.0));
    let bbox = BBox {
        x1: x,
        y1: y,
        x2: x + s,
        y2: y + s,
    };
    let point = with_point.then(|| {
        let z = rng.gen_range(0.3..1.2);
        let (uc, vc) = bbox.center();
        [
            (uc - cam.cx) * z / cam.focal,
            (vc - cam.cy) * z / cam.focal,
            z,
        ]
    });
    out.push(Detection {
        class,
        confidence: rng.gen_range(0.3..0.5) as f32,
        bbox,
        point,
        track_id: with_point.then_some(1_000_000 + rng.gen_range(0..1000)),
    });
}

/// Item half extents (width, height), m.
pub const ITEM_HALF: (f64, f64) = (0.03, 0.04);

/// Items on shelves visible from `cam` into `out` (box, 3-D point, track id).
#[allow(clippy::too_many_arguments)]
pub(crate) fn detect_objects(
    objects: &[Object],
    candidates: &[usize],
    near: &[Segment],
    cam: &Camera,
    cfg: &ObjectConfig,
    faults: &Faults,
    rng: &mut ChaCha8Rng,
    out: &mut Vec<Detection>,
) {
    out.clear();
    // Every object and a false positive: reserved once, never grown.
    out.reserve(objects.len() + 1);
    for ob in candidates.iter().map(|&i| &objects[i]) {
        let o = cam.optical(ob.pos, ob.z);
        if o[2] < cfg.min_range || o[2] > cfg.range || !cam.in_fov(o) {
            continue;
        }
        if occluded(near, cam.pos, ob.pos) {
            continue;
        }
        let u: f64 = rng.gen();
        let n = [gauss(rng), gauss(rng), gauss(rng)];
        let conf = confidence(o[2], 1.0, rng);
        let Some(b) = cam.rect_box(ob.pos, ob.z, cam.right, ITEM_HALF.0, ITEM_HALF.1, 2.0) else {
            continue;
        };
        if u < faults.detection_miss {
            continue;
        }
        let s = cfg.point_sigma * o[2];
        out.push(Detection {
            class: ob.class,
            confidence: conf,
            bbox: b,
            point: Some([o[0] + s * n[0], o[1] + s * n[1], o[2] + s * n[2]]),
            track_id: Some(ob.id),
        });
    }
    false_positive(cam, faults, rng, out, &crate::world::ITEMS, true);
}
