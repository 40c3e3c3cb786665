//! The validated world the simulator runs on: resolved boards, tags,
//! stores and items, and the geometric queries over its walls.

use super::file::{d_sign_h, d_sign_w, d_sign_z, WorldFile};
use super::text::to_yaml;
use crate::geom::{clip_segment, wrap_angle, Aabb, Obb, Segment, Vec2};
use canopy_port::{DetClass, Pose2D};
use std::f64::consts::FRAC_PI_2;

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
        // The part inside the zone (a wall along its edge counts, 1 nm of slack).
        let d = s.b.minus(s.a);
        let Some((t0, t1)) = clip_segment(s.a, s.b, zone, 1e-9) else {
            continue;
        };
        let len = d.norm() * (t1 - t0);
        if len < 0.1 {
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
