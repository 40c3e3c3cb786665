//! World files: the YAML format, loading with located diagnostics, and the
//! validated [`World`] the simulator runs on.
//!
//! # Format (every section but `name`, `arena`, `pickup` and `start` optional)
//!
//! ```yaml
//! name: mall
//! arena: { min: [-2.75, -3.5], max: [2.75, 3.5] }   # outer walls
//! blocks:                                           # solid rectangles
//!   - { name: SW, min: [-1.25, -2.0], max: [-0.75, 0.0] }
//! walls:                                            # thin walls
//!   - { from: [0, 0], to: [1, 0] }
//! junctions:
//!   - { name: J1, pos: [-2.0, -2.75], kind: L }     # kind: L, T, X, end
//! tag_size: 0.021                                   # default AprilTag side, m
//! signboards:
//!   - name: SB01
//!     pos: [-2.0, -2.629]
//!     read_heading: S            # N, E, S, W or degrees CCW from +x
//!     junction: J1               # default: the nearest junction
//!     arrows:
//!       - { dir: left, poi: convenience_store, tag: 1 }
//! stores:
//!   - name: burger_red
//!     type: hamburger_store
//!     pos: [-1.251, -1.0]        # the store front, on a wall face
//!     facing: W                  # where the front looks
//!     entrance: [-1.75, -1.0]    # a free point in the corridor
//!     shelf: { pos: [-1.30, -1.02], width: 0.4 }
//!     inventory: { hamburger: 2 }
//! objects:                       # hand-placed items (part of the inventory)
//!   - { class: hamburger, pos: [-1.302, -1.030], store: burger_red }
//! pickup: { min: [-2.75, 2.75], max: [2.75, 3.5] }
//! start: { pos: [0.0, -2.0], heading: N }
//! robot: { ... }     # see RobotConfig
//! sensors: { ... }   # see SensorConfig
//! faults: { ... }    # see Faults
//! ```
//!
//! A store's inventory is the number of each item on its shelf. Objects
//! listed under `objects` are placed exactly; the rest of the inventory is
//! laid out along the shelf, `shelf.spacing` apart, nearest the centre first.

use crate::config::{RobotConfig, SensorConfig};
use crate::faults::Faults;
use crate::geom::{wrap_angle, Aabb, Obb, Segment, Vec2};
use canopy_diag::{did_you_mean, Diagnostic, SourceFile, Span, Yaml};
use canopy_port::{DetClass, Pose2D};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::collections::BTreeMap;
use std::f64::consts::{FRAC_PI_2, PI};
use std::path::Path;

// ---------------------------------------------------------------------------
// The file format.

/// A heading in the plane, radians CCW from +x. Written in files as a
/// compass letter (`N` = +y, `E` = +x, `S`, `W`) or as degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Heading(pub f64);

impl Heading {
    pub const N: Heading = Heading(FRAC_PI_2);
    pub const E: Heading = Heading(0.0);
    pub const S: Heading = Heading(-FRAC_PI_2);
    pub const W: Heading = Heading(PI);

    /// The compass letter, when the heading is one.
    pub fn compass(self) -> Option<&'static str> {
        let a = wrap_angle(self.0);
        [("E", 0.0), ("N", FRAC_PI_2), ("W", PI), ("S", -FRAC_PI_2)]
            .into_iter()
            .find(|(_, v)| (wrap_angle(a - v)).abs() < 1e-9)
            .map(|(n, _)| n)
    }
}

impl Serialize for Heading {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.compass() {
            Some(c) => s.serialize_str(c),
            None => s.serialize_f64(self.0.to_degrees()),
        }
    }
}

impl<'de> Deserialize<'de> for Heading {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Heading, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = Heading;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a heading: N, E, S, W or degrees")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Heading, E> {
                match v {
                    "N" => Ok(Heading::N),
                    "E" => Ok(Heading::E),
                    "S" => Ok(Heading::S),
                    "W" => Ok(Heading::W),
                    _ => Err(E::custom(format!(
                        "unknown heading `{v}`, expected N, E, S, W or degrees"
                    ))),
                }
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Heading, E> {
                if v.is_finite() {
                    Ok(Heading(wrap_angle(v.to_radians())))
                } else {
                    Err(E::custom("a heading must be a finite number of degrees"))
                }
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Heading, E> {
                self.visit_f64(v as f64)
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Heading, E> {
                self.visit_f64(v as f64)
            }
        }
        d.deserialize_any(V)
    }
}

/// An axis-aligned rectangle `{ min: [x, y], max: [x, y] }`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RectSpec {
    pub min: [f64; 2],
    pub max: [f64; 2],
}

impl RectSpec {
    pub fn aabb(&self) -> Aabb {
        Aabb::new(self.min.into(), self.max.into())
    }
}

/// A solid block (the walls around it are its four faces).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BlockSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    pub min: [f64; 2],
    pub max: [f64; 2],
}

/// A thin wall from one point to another.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    pub from: [f64; 2],
    pub to: [f64; 2],
}

/// A junction: where corridors meet (signboards belong to one).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JunctionSpec {
    pub name: String,
    pub pos: [f64; 2],
    /// Informational shape: `L`, `T`, `X` or `end`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(schema_with = "crate::schema::junction_kind")]
    pub kind: Option<String>,
}

/// One arrow of a signboard: its direction, the POI icon under it, and the
/// AprilTag in its slot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ArrowSpec {
    /// `left`, `straight` or `right`, as read facing the board.
    #[schemars(schema_with = "crate::schema::direction")]
    pub dir: String,
    /// `pickup`, `cafe`, `convenience_store`, `hamburger_store`, `pharmacy`.
    #[schemars(schema_with = "crate::schema::poi")]
    pub poi: String,
    /// AprilTag id in this arrow's slot.
    pub tag: u32,
    /// Slot offset along the board to the reader's right, m (default by
    /// direction: left −0.0655, straight 0.0112, right 0.0879).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slot: Option<f64>,
}

/// A signboard hanging at a junction, read by a robot with heading
/// `read_heading`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SignboardSpec {
    pub name: String,
    pub pos: [f64; 2],
    pub read_heading: Heading,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub junction: Option<String>,
    /// Height of the board centre, m.
    #[serde(default = "d_board_z")]
    pub height: f64,
    /// Board width, m.
    #[serde(default = "d_board_w")]
    pub width: f64,
    /// Board height (vertical extent), m.
    #[serde(default = "d_board_h")]
    pub board_height: f64,
    /// Height of the tag centres, m.
    #[serde(default = "d_tag_z")]
    pub tag_height: f64,
    /// Tag side; default the world's `tag_size`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tag_size: Option<f64>,
    pub arrows: Vec<ArrowSpec>,
}

fn d_board_z() -> f64 {
    0.405
}
fn d_board_w() -> f64 {
    0.23
}
fn d_board_h() -> f64 {
    0.062
}
fn d_tag_z() -> f64 {
    0.325
}
fn d_tag_size() -> f64 {
    0.021
}
fn d_shelf_w() -> f64 {
    0.4
}
fn d_shelf_spacing() -> f64 {
    0.08
}
fn d_shelf_z() -> f64 {
    0.25
}
fn d_sign_w() -> f64 {
    0.4
}
fn d_sign_h() -> f64 {
    0.3
}
fn d_sign_z() -> f64 {
    0.2
}

/// The shelf (table) in front of a store front holding its items.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ShelfSpec {
    /// Centre of the shelf's front line, m.
    pub pos: [f64; 2],
    /// Length along the store front, m.
    #[serde(default = "d_shelf_w")]
    pub width: f64,
    /// Gap between auto-placed items, m.
    #[serde(default = "d_shelf_spacing")]
    pub spacing: f64,
    /// Height of the items' centres, m.
    #[serde(default = "d_shelf_z")]
    pub height: f64,
}

/// A store: its front (with the type icon), entrance, shelf and stock.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StoreSpec {
    pub name: String,
    /// `cafe`, `convenience_store`, `hamburger_store` or `pharmacy`.
    #[serde(rename = "type")]
    #[schemars(schema_with = "crate::schema::store_type")]
    pub kind: String,
    /// Centre of the store front on a wall face.
    pub pos: [f64; 2],
    /// The direction the front looks (out into the corridor).
    pub facing: Heading,
    /// A free point in front of the store.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub entrance: Option<[f64; 2]>,
    /// Store-front plane: width, height and centre height, m.
    #[serde(default = "d_sign_w")]
    pub sign_width: f64,
    #[serde(default = "d_sign_h")]
    pub sign_height: f64,
    #[serde(default = "d_sign_z")]
    pub sign_z: f64,
    /// Default: 0.06 m out from the front, 0.4 m wide.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shelf: Option<ShelfSpec>,
    /// Items on the shelf: `{ hamburger: 2, ... }`.
    #[serde(default)]
    #[schemars(schema_with = "crate::schema::inventory")]
    pub inventory: BTreeMap<String, u32>,
}

/// A hand-placed item on a store's shelf.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// `hamburger`, `iced_coffee`, `hot_coffee` or `medicine`.
    #[schemars(schema_with = "crate::schema::item")]
    pub class: String,
    pub pos: [f64; 2],
    pub store: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<f64>,
}

/// The robot's start pose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StartSpec {
    pub pos: [f64; 2],
    pub heading: Heading,
}

/// A whole world file, as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WorldFile {
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    pub arena: RectSpec,
    #[serde(default)]
    pub blocks: Vec<BlockSpec>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub walls: Vec<WallSpec>,
    #[serde(default)]
    pub junctions: Vec<JunctionSpec>,
    #[serde(default = "d_tag_size")]
    pub tag_size: f64,
    #[serde(default)]
    pub signboards: Vec<SignboardSpec>,
    #[serde(default)]
    pub stores: Vec<StoreSpec>,
    #[serde(default)]
    pub objects: Vec<ObjectSpec>,
    pub pickup: RectSpec,
    pub start: StartSpec,
    #[serde(default)]
    pub robot: RobotConfig,
    #[serde(default)]
    pub sensors: SensorConfig,
    #[serde(default)]
    pub faults: Faults,
    /// Where a mission in this world takes its sign and item detections
    /// from (default: the synthetic boxes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub perception: Option<PerceptionSpec>,
}

/// The detector of a world's missions.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum DetectorKind {
    /// Boxes synthesised from the geometry (fast).
    #[default]
    Synthetic,
    /// Rendered camera frames through a YOLO11 ONNX model.
    Onnx,
}

/// `perception:` of a world file (docs/world-format.md): the pixel path
/// as the world's default for `canopy run` (its flags override it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PerceptionSpec {
    pub detector: DetectorKind,
    /// The model file, relative to the world file's directory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// A labels file (one class name a line), relative like `model`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub labels: Option<String>,
    /// Confidence threshold, 0..=1.
    #[serde(default = "d_conf")]
    pub conf: f64,
    /// NMS IoU threshold, 0..=1.
    #[serde(default = "d_iou")]
    pub iou: f64,
}

fn d_conf() -> f64 {
    0.25
}

fn d_iou() -> f64 {
    0.45
}

// ---------------------------------------------------------------------------
// The validated world.

/// A junction.
#[derive(Clone, Debug, PartialEq)]
pub struct Junction {
    pub name: String,
    pub pos: Vec2,
}

/// One arrow of a board, resolved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arrow {
    /// [`DetClass::Left`], [`DetClass::Straight`] or [`DetClass::Right`].
    pub dir: DetClass,
    /// A POI class.
    pub poi: DetClass,
    pub tag: u32,
    /// Offset along the board to the reader's right, m.
    pub slot: f64,
}

impl Arrow {
    /// The world heading the arrow points to for a reader with heading `read`.
    pub fn world_heading(&self, read: f64) -> f64 {
        match self.dir {
            DetClass::Left => wrap_angle(read + FRAC_PI_2),
            DetClass::Right => wrap_angle(read - FRAC_PI_2),
            _ => wrap_angle(read),
        }
    }
}

/// A signboard, resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Board {
    pub name: String,
    pub center: Vec2,
    /// Height of the board centre, m.
    pub z: f64,
    /// The heading of a robot that faces the board squarely.
    pub read_heading: f64,
    pub width: f64,
    pub height: f64,
    /// Index into [`World::junctions`].
    pub junction: usize,
    pub arrows: Vec<Arrow>,
}

impl Board {
    /// Unit vector to the reader's right along the board.
    pub fn right(&self) -> Vec2 {
        Vec2::from_angle(self.read_heading - FRAC_PI_2)
    }
}

/// An AprilTag on a board.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tag {
    pub id: u32,
    pub center: Vec2,
    pub z: f64,
    /// Heading of a robot facing the tag squarely.
    pub read_heading: f64,
    pub size: f64,
    /// Index into [`World::boards`].
    pub board: usize,
}

/// A store's shelf.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shelf {
    pub center: Vec2,
    pub width: f64,
    pub spacing: f64,
    pub z: f64,
}

/// A store, resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Store {
    pub name: String,
    /// A store POI class (not pickup).
    pub kind: DetClass,
    pub pos: Vec2,
    /// The heading the front looks along.
    pub facing: f64,
    pub entrance: Vec2,
    pub sign_width: f64,
    pub sign_height: f64,
    pub sign_z: f64,
    pub shelf: Shelf,
    /// Stock per item, in [`ITEMS`] order.
    pub inventory: [u32; 4],
}

/// A pickup sign: the pickup icon (the detector's `pickup` class) on a
/// wall face inside the pickup zone, as the zone's own marking (the
/// original world's "pickup_wall"). Derived from the world: every wall face
/// that bounds the zone carries one every [`PICKUP_SIGN_SPACING_M`]
/// ([`pickup_signs`]), so a robot driving at any wall of the zone sees one
/// on its approach. The signs are apart, not a band: a detector finds a
/// sign by its edges, and panels edge to edge have none between them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PickupSign {
    /// Centre, just in front of the wall face.
    pub pos: Vec2,
    /// The heading the sign looks along (into the zone).
    pub facing: f64,
    pub width: f64,
    pub height: f64,
    pub z: f64,
}

/// The largest distance between pickup sign centres along a wall of the
/// zone, m (twice a sign's width: a sign's width of wall between signs).
pub const PICKUP_SIGN_SPACING_M: f64 = 0.8;

/// The pickup signs of a world with wall surfaces `segments`, free space
/// `is_free` and pickup zone `zone`: the part of every wall segment inside
/// the zone, on the side facing free space in the zone, gets signs at most
/// [`PICKUP_SIGN_SPACING_M`] apart (the store-sign size and height).
pub fn pickup_signs(
    segments: &[Segment],
    zone: &Aabb,
    is_free: impl Fn(Vec2) -> bool,
) -> Vec<PickupSign> {
    let mut out = Vec::new();
    for s in segments {
        // Clip the segment to the zone (parametric, Liang–Barsky).
        let d = s.b.minus(s.a);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        let mut inside = true;
        for (p, q) in [
            (-d.x, s.a.x - zone.min.x),
            (d.x, zone.max.x - s.a.x),
            (-d.y, s.a.y - zone.min.y),
            (d.y, zone.max.y - s.a.y),
        ] {
            if p.abs() < 1e-12 {
                if q < -1e-9 {
                    inside = false;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
        let len = d.norm() * (t1 - t0);
        if !inside || len < 0.1 {
            continue;
        }
        let (a, u) = (s.a.plus(d.scale(t0)), d.scale(1.0 / d.norm()));
        let n = ((len / PICKUP_SIGN_SPACING_M).ceil() as usize).max(1);
        for k in 0..n {
            let c = a.plus(u.scale(len * (k as f64 + 0.5) / n as f64));
            for normal in [Vec2::new(-u.y, u.x), Vec2::new(u.y, -u.x)] {
                let front = c.plus(normal.scale(0.1));
                if zone.contains(front) && is_free(front) {
                    out.push(PickupSign {
                        pos: c.plus(normal.scale(0.02)),
                        facing: normal.y.atan2(normal.x),
                        width: d_sign_w(),
                        height: d_sign_h(),
                        z: d_sign_z(),
                    });
                }
            }
        }
    }
    out
}

/// An item on a shelf.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Object {
    /// Stable id (the detector's track id).
    pub id: u32,
    pub class: DetClass,
    pub pos: Vec2,
    pub z: f64,
    /// Index into [`World::stores`].
    pub store: usize,
}

/// The four graspable items, in the order file's key order.
pub const ITEMS: [DetClass; 4] = [
    DetClass::Hamburger,
    DetClass::IcedCoffee,
    DetClass::HotCoffee,
    DetClass::Medicine,
];

/// The four store types.
pub const STORE_TYPES: [DetClass; 4] = [
    DetClass::ConvenienceStore,
    DetClass::HamburgerStore,
    DetClass::Pharmacy,
    DetClass::Cafe,
];

/// The index of an item class in [`ITEMS`].
pub fn item_index(c: DetClass) -> Option<usize> {
    ITEMS.iter().position(|i| *i == c)
}

/// The items a store type sells (original-stack §3, DM).
pub fn sells(store: DetClass, item: DetClass) -> bool {
    match store {
        DetClass::ConvenienceStore => item.is_item(),
        DetClass::HamburgerStore => item == DetClass::Hamburger,
        DetClass::Cafe => matches!(item, DetClass::IcedCoffee | DetClass::HotCoffee),
        DetClass::Pharmacy => item == DetClass::Medicine,
        _ => false,
    }
}

/// A loaded, validated world.
#[derive(Clone, Debug)]
pub struct World {
    /// The file as written (defaults filled in).
    pub spec: WorldFile,
    pub arena: Aabb,
    pub blocks: Vec<Aabb>,
    /// Thin walls.
    pub thin_walls: Vec<Segment>,
    /// Every wall surface: arena sides, block faces, thin walls.
    pub segments: Vec<Segment>,
    pub junctions: Vec<Junction>,
    pub boards: Vec<Board>,
    /// Every tag, sorted by id.
    pub tags: Vec<Tag>,
    pub stores: Vec<Store>,
    /// Every item on every shelf (hand-placed first, then auto-placed).
    pub objects: Vec<Object>,
    pub pickup: Aabb,
    /// The pickup zone's signs ([`pickup_signs`]).
    pub pickup_signs: Vec<PickupSign>,
    pub start: Pose2D,
    /// Spatial indexes of the lists above (built once, when loaded; call
    /// [`World::reindex`] after changing the lists).
    pub index: crate::index::WorldIndex,
}

impl World {
    /// Rebuilds [`World::index`] from the lists (after a program changed
    /// them: queries of a stale index miss or name the wrong things).
    pub fn reindex(&mut self) {
        self.index = crate::index::WorldIndex::new(self);
    }

    /// Whether `p` lies in free space (inside the arena, outside every block,
    /// not on a thin wall).
    pub fn is_free(&self, p: Vec2) -> bool {
        self.arena.contains_strict(p)
            && !self.blocks.iter().any(|b| b.contains(p))
            && !self.thin_walls.iter().any(|w| w.distance_to(p) < 1e-6)
    }

    /// Whether the robot footprint at `pose` overlaps a wall.
    pub fn footprint_collides(&self, pose: Pose2D, length: f64, width: f64) -> bool {
        let fp = Obb {
            c: Vec2::new(pose.x, pose.y),
            yaw: pose.yaw,
            hl: length * 0.5,
            hw: width * 0.5,
        };
        footprint_collides(&fp, &self.arena, &self.blocks, &self.thin_walls)
    }

    /// Whether the straight segment `a`–`b` crosses a wall.
    pub fn segment_blocked(&self, a: Vec2, b: Vec2) -> bool {
        self.segments.iter().any(|s| s.intersects(a, b))
    }

    /// Distance from `p` along heading `dir` to the first wall (∞ if none).
    pub fn ray_distance(&self, p: Vec2, dir: f64) -> f64 {
        let d = Vec2::from_angle(dir);
        self.segments
            .iter()
            .filter_map(|s| s.ray_hit(p, d))
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether a disc of `radius` can travel through free space from `from`
    /// to `to` (a 0.05 m grid search over the inflated walls).
    pub fn reachable(&self, from: Vec2, to: Vec2, radius: f64) -> bool {
        crate::reach::Reach::new(self, radius).connected(from, to)
    }

    /// The world as YAML (its spec), loadable again.
    pub fn to_yaml(&self) -> String {
        to_yaml(&self.spec)
    }

    /// The store with this name.
    pub fn store(&self, name: &str) -> Option<&Store> {
        self.stores.iter().find(|s| s.name == name)
    }
}

/// Serialises a world spec as YAML. Serialising plain data cannot fail;
/// an error would be a bug in the types, reported in the text.
pub fn to_yaml(spec: &WorldFile) -> String {
    match serde_yaml::to_string(spec) {
        Ok(s) => compact_points(&s),
        Err(e) => format!("# cannot serialise world: {e}\n"),
    }
}

/// Rewrites serde_yaml's block sequences of two or three plain numbers
/// (`pos:\n  - 1.0\n  - 2.0`) as flow sequences (`pos: [1.0, 2.0]`), the
/// way people write points.
fn compact_points(text: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        if line.trim_end().ends_with(':') && !line.trim_start().starts_with('#') {
            let indent = line.len() - line.trim_start().len();
            // serde_yaml indents a nested sequence at the key's level, or
            // two deeper when the key itself follows a `- `.
            let mut items = Vec::new();
            let mut j = i + 1;
            let mut item_indent = None;
            while j < lines.len() {
                let l = lines[j];
                let ind = l.len() - l.trim_start().len();
                let Some(v) = l.trim_start().strip_prefix("- ") else {
                    break;
                };
                if ind < indent || item_indent.is_some_and(|k| k != ind) {
                    break;
                }
                if v.parse::<f64>().is_err() {
                    items.clear();
                    break;
                }
                item_indent = Some(ind);
                items.push(v.trim());
                j += 1;
            }
            let next_is_item = lines.get(j).is_some_and(|l| {
                let ind = l.len() - l.trim_start().len();
                Some(ind) == item_indent && l.trim_start().starts_with("- ")
            });
            if (2..=3).contains(&items.len()) && !next_is_item {
                out.push_str(line.trim_end());
                out.push_str(" [");
                out.push_str(&items.join(", "));
                out.push_str("]\n");
                i = j;
                continue;
            }
        }
        out.push_str(line);
        out.push('\n');
        i += 1;
    }
    out
}

pub(crate) fn footprint_collides(
    fp: &Obb,
    arena: &Aabb,
    blocks: &[Aabb],
    thin: &[Segment],
) -> bool {
    if fp.corners().iter().any(|c| !arena.contains_strict(*c)) {
        return true;
    }
    blocks.iter().any(|b| fp.overlaps_aabb(b)) || thin.iter().any(|s| fp.overlaps_segment(s))
}

// ---------------------------------------------------------------------------
// Loading.

/// Loads and validates a world file. Every problem found is returned as a
/// located diagnostic (`file:line:col`, node path, did-you-mean).
pub fn load_file(path: impl AsRef<Path>) -> Result<World, Vec<Diagnostic>> {
    let path = path.as_ref();
    let file =
        SourceFile::read(path).map_err(|e| vec![Diagnostic::error(e.to_string()).in_file(path)])?;
    load_source(&file)
}

/// Validates a world file without keeping the world (`canopy check`).
pub fn check_file(path: impl AsRef<Path>) -> Result<(), Vec<Diagnostic>> {
    load_file(path).map(|_| ())
}

/// Loads a world from text; `name` is the path shown in diagnostics.
pub fn load_str(name: &str, text: &str) -> Result<World, Vec<Diagnostic>> {
    let file = SourceFile::new(name, text);
    load_source(&file)
}

/// Loads a world from a source file.
pub fn load_source(file: &SourceFile) -> Result<World, Vec<Diagnostic>> {
    let doc = canopy_diag::yaml::parse(file).map_err(|d| vec![d])?;
    let spec: WorldFile = match serde_yaml::from_str(&file.text) {
        Ok(s) => s,
        Err(e) => return Err(vec![serde_diagnostic(file, &doc, &e)]),
    };
    match crate::validate::build(spec) {
        Ok(w) => Ok(w),
        Err(issues) => {
            let mut diags: Vec<Diagnostic> = issues
                .into_iter()
                .map(|i| i.into_diagnostic(file, &doc))
                .collect();
            canopy_diag::sort_dedup(&mut diags);
            canopy_diag::cap_per_file(&mut diags);
            Err(diags)
        }
    }
}

/// Builds a world straight from a spec (the generator), with the problems
/// as plain messages `path: message`.
pub fn from_spec(spec: WorldFile) -> Result<World, Vec<String>> {
    crate::validate::build(spec).map_err(|is| {
        is.into_iter()
            .map(|i| format!("{}: {}", i.path_text(), i.message))
            .collect()
    })
}

/// Turns a serde_yaml error into a diagnostic: the path becomes the node
/// path, `unknown field`/`unknown variant` get a did-you-mean.
fn serde_diagnostic(file: &SourceFile, doc: &Yaml, e: &serde_yaml::Error) -> Diagnostic {
    let mut msg = e.to_string();
    if let Some(i) = msg.find(" at line ") {
        msg.truncate(i);
    }
    // serde_yaml prefixes the path: `stores[0].entrance: invalid type ...`.
    let mut node = None;
    if let Some((p, rest)) = msg.split_once(": ") {
        if !p.is_empty() && !p.contains(' ') && !p.contains('`') {
            node = Some(p.to_string());
            msg = rest.to_string();
        }
    }
    // Rust type names mean little to someone editing a world file.
    for (rust, plain) in [
        ("expected f64", "expected a number"),
        ("expected u32", "expected a whole number >= 0"),
        ("expected u64", "expected a whole number >= 0"),
        ("expected a string", "expected a name (a string)"),
    ] {
        if msg.ends_with(rust) {
            msg = format!("{}{plain}", &msg[..msg.len() - rust.len()]);
        }
    }
    let mut d = Diagnostic::error(msg.clone());
    let offset = e.location().map(|l| l.index()).unwrap_or(0);
    let mut span = Span::point(offset.min(file.text.len()));
    // Unknown keys: point at the key itself and suggest the closest one.
    if let Some(field) = between(&msg, "unknown field `", "`") {
        let expected = expected_list(&msg);
        d = d.suggest(did_you_mean(&field, expected.iter().map(String::as_str)));
        if let Some(s) = find_key_span(doc, node.as_deref(), &field) {
            span = s;
        }
    } else if let Some(var) = between(&msg, "unknown variant `", "`") {
        let expected = expected_list(&msg);
        d = d.suggest(did_you_mean(&var, expected.iter().map(String::as_str)));
    } else if let Some(field) = between(&msg, "missing field `", "`") {
        let target = match node.as_deref() {
            Some(p) => find_node(doc, p),
            None => Some(doc),
        };
        if let Some(s) = target {
            span = s.head_span();
        }
        let example = match field.as_str() {
            "start" => Some("start: { pos: [x, y], heading: N }"),
            "arena" | "pickup" => Some("{ min: [x, y], max: [x, y] }"),
            "name" => Some("name: my_world"),
            _ => None,
        };
        if let Some(e) = example {
            d = d.help(format!("add `{field}`, e.g. `{e}`"));
        }
    }
    d = d.at(file, span);
    if let Some(n) = node {
        d = d.node(n);
    }
    d
}

fn between(s: &str, a: &str, b: &str) -> Option<String> {
    let i = s.find(a)? + a.len();
    let j = s[i..].find(b)? + i;
    Some(s[i..j].to_string())
}

/// The names in "expected one of `a`, `b`" or "expected `a`".
fn expected_list(msg: &str) -> Vec<String> {
    let Some(i) = msg.find("expected") else {
        return Vec::new();
    };
    msg[i..]
        .split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

/// Resolves a serde-style path (`stores[0].shelf`) to a node.
pub(crate) fn find_node<'a>(doc: &'a Yaml, path: &str) -> Option<&'a Yaml> {
    let mut cur = doc;
    for part in path.split('.') {
        let (key, idxs) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !key.is_empty() {
            cur = cur.get(key)?;
        }
        for idx in idxs.split('[').filter(|s| !s.is_empty()) {
            let n: usize = idx.trim_end_matches(']').parse().ok()?;
            cur = cur.as_seq()?.get(n)?;
        }
    }
    Some(cur)
}

fn find_key_span(doc: &Yaml, node: Option<&str>, key: &str) -> Option<Span> {
    let map = match node {
        Some(p) => find_node(doc, p)?,
        None => doc,
    };
    map.entry(key).map(|(k, _)| k.span)
}

// ---------------------------------------------------------------------------
// Built-in worlds.

/// The text of the default world, `sim/worlds/mall.yaml`.
pub const MALL_YAML: &str = include_str!("../worlds/mall.yaml");

/// The paper's mall (the embedded default world).
///
/// The embedded file is checked by the test suite, so a failure here is a
/// build defect; it is still returned as diagnostics rather than a panic.
pub fn builtin_world() -> Result<World, Vec<Diagnostic>> {
    load_str("<builtin>/mall.yaml", MALL_YAML)
}
