//! Spatial indexes of a world's content (R*-trees from `rstar`), so that
//! sensing and collision checks cost what is near the robot, not what the
//! whole mall holds.
//!
//! Queries return indices into the [`World`](crate::World)'s lists **in
//! list order**: the sensors draw their noise per visible thing in that
//! order, so a run with the index is the same run, draw for draw, as one
//! that scans every list.

use crate::geom::{Aabb, Vec2};
use rstar::primitives::{GeomWithData, Rectangle};
use rstar::{RTree, AABB};

/// Points (tags, boards, store fronts, signs, objects) by list index.
#[derive(Clone, Debug, Default)]
pub struct PointIndex(RTree<GeomWithData<[f64; 2], usize>>);

impl PointIndex {
    /// Bulk-loads the points, each keyed by its position in `ps`.
    pub fn new(ps: impl Iterator<Item = Vec2>) -> PointIndex {
        PointIndex(RTree::bulk_load(
            ps.enumerate()
                .map(|(i, p)| GeomWithData::new([p.x, p.y], i))
                .collect(),
        ))
    }

    /// Indices of the points in the square of half side `r` around `p`,
    /// ascending, into `out` (cleared first).
    pub fn near(&self, p: Vec2, r: f64, out: &mut Vec<usize>) {
        out.clear();
        let env = AABB::from_corners([p.x - r, p.y - r], [p.x + r, p.y + r]);
        out.extend(self.0.locate_in_envelope(&env).map(|g| g.data));
        out.sort_unstable();
    }
}

/// Axis-aligned boxes (blocks, the bounds of thin walls) by list index.
#[derive(Clone, Debug, Default)]
pub struct BoxIndex(RTree<GeomWithData<Rectangle<[f64; 2]>, usize>>);

impl BoxIndex {
    /// Bulk-loads the boxes, each keyed by its position in `bs`.
    pub fn new(bs: impl Iterator<Item = Aabb>) -> BoxIndex {
        BoxIndex(RTree::bulk_load(
            bs.enumerate()
                .map(|(i, b)| {
                    GeomWithData::new(
                        Rectangle::from_corners([b.min.x, b.min.y], [b.max.x, b.max.y]),
                        i,
                    )
                })
                .collect(),
        ))
    }

    /// Indices of the boxes that meet `b` (touching counts), in no
    /// particular (but a deterministic) order.
    pub fn meeting_iter<'a>(&'a self, b: &Aabb) -> impl Iterator<Item = usize> + 'a {
        let env = AABB::from_corners([b.min.x, b.min.y], [b.max.x, b.max.y]);
        self.0.locate_in_envelope_intersecting(&env).map(|g| g.data)
    }

    /// Indices of the boxes that meet `b` (touching counts), ascending,
    /// into `out` (cleared first).
    pub fn meeting(&self, b: &Aabb, out: &mut Vec<usize>) {
        out.clear();
        let env = AABB::from_corners([b.min.x, b.min.y], [b.max.x, b.max.y]);
        out.extend(self.0.locate_in_envelope_intersecting(&env).map(|g| g.data));
        out.sort_unstable();
    }
}

/// The indexes of a world's static content.
#[derive(Clone, Debug, Default)]
pub struct WorldIndex {
    pub blocks: BoxIndex,
    pub thin_walls: BoxIndex,
    pub tags: PointIndex,
    pub boards: PointIndex,
    pub stores: PointIndex,
    pub pickup_signs: PointIndex,
    /// The largest tag side in the world, m: it bounds how far any tag can
    /// be read (the range scales with the side, `TagConfig` docs).
    pub max_tag_size: f64,
    /// The most sign detections one frame can hold (an arrow and its icon
    /// per arrow, every store front and pickup sign, a false positive), so
    /// a frame's buffer is reserved once and never grows.
    pub max_sign_detections: usize,
}

impl WorldIndex {
    /// Indexes `world`'s blocks, thin walls, tags, boards, store fronts and
    /// pickup signs.
    pub fn new(world: &crate::World) -> WorldIndex {
        WorldIndex {
            blocks: BoxIndex::new(world.blocks.iter().copied()),
            thin_walls: BoxIndex::new(world.thin_walls.iter().map(|s| s.bounds())),
            tags: PointIndex::new(world.tags.iter().map(|t| t.center)),
            boards: PointIndex::new(world.boards.iter().map(|b| b.center)),
            stores: PointIndex::new(world.stores.iter().map(|s| s.pos)),
            pickup_signs: PointIndex::new(world.pickup_signs.iter().map(|s| s.pos)),
            max_tag_size: world.tags.iter().map(|t| t.size).fold(0.0, f64::max),
            max_sign_detections: world
                .boards
                .iter()
                .map(|b| 2 * b.arrows.len())
                .sum::<usize>()
                + world.stores.len()
                + world.pickup_signs.len()
                + 1,
        }
    }
}

/// The box of half side `r` around `p`.
pub fn square(p: Vec2, r: f64) -> Aabb {
    Aabb {
        min: Vec2::new(p.x - r, p.y - r),
        max: Vec2::new(p.x + r, p.y + r),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The index finds exactly what a scan of the lists finds, in list order.
    #[test]
    fn queries_equal_full_scans() {
        let p = crate::gen::GenParams::new(6, 6, 3);
        let text = crate::gen::generate_yaml(&p).unwrap();
        let w = crate::world::load_str("g", &text).unwrap();
        assert!(!w.pickup_signs.is_empty());
        let mut got = Vec::new();
        for i in 0..40 {
            let c = Vec2::new(
                w.arena.min.x + (w.arena.max.x - w.arena.min.x) * (i as f64 * 0.618).fract(),
                w.arena.min.y + (w.arena.max.y - w.arena.min.y) * (i as f64 * 0.382).fract(),
            );
            let r = 0.5 + (i % 5) as f64;
            let sq = square(c, r);
            w.index.tags.near(c, r, &mut got);
            let want: Vec<usize> = (0..w.tags.len())
                .filter(|&k| sq.contains(w.tags[k].center))
                .collect();
            assert_eq!(got, want);
            w.index.blocks.meeting(&sq, &mut got);
            let want: Vec<usize> = (0..w.blocks.len())
                .filter(|&k| {
                    let b = &w.blocks[k];
                    b.min.x <= sq.max.x
                        && sq.min.x <= b.max.x
                        && b.min.y <= sq.max.y
                        && sq.min.y <= b.max.y
                })
                .collect();
            assert_eq!(got, want);
        }
    }
}
