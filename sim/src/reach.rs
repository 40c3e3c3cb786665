//! Reachability on a 0.05 m grid of the arena with the walls inflated by the
//! robot's radius: used to check that every store and the pickup zone can be
//! reached from the start.

use crate::geom::{Aabb, Vec2};
use crate::world::World;
use std::collections::VecDeque;

const RES: f64 = 0.05;

/// The free cells of a world for a disc of some radius.
pub struct Reach {
    origin: Vec2,
    w: usize,
    h: usize,
    blocked: Vec<bool>,
}

/// The cells reached from one start cell.
pub struct Component {
    seen: Vec<bool>,
}

impl Reach {
    /// Rasterises the inflated walls of `world`.
    pub fn new(world: &World, radius: f64) -> Reach {
        let a = world.arena;
        let w = ((a.width() / RES).ceil() as usize).clamp(1, 20_000);
        let h = ((a.height() / RES).ceil() as usize).clamp(1, 20_000);
        let mut r = Reach {
            origin: a.min,
            w,
            h,
            blocked: vec![false; w * h],
        };
        // Arena border.
        for row in 0..h {
            for col in 0..w {
                let c = r.center(col, row);
                if c.x - a.min.x < radius
                    || a.max.x - c.x < radius
                    || c.y - a.min.y < radius
                    || a.max.y - c.y < radius
                {
                    r.blocked[row * w + col] = true;
                }
            }
        }
        for b in &world.blocks {
            r.fill(&b.inflate(radius), |_| true);
        }
        for s in &world.thin_walls {
            let bb = s.bounds().inflate(radius);
            let seg = *s;
            r.fill(&bb, |p| seg.distance_to(p) < radius);
        }
        r
    }

    fn center(&self, col: usize, row: usize) -> Vec2 {
        Vec2::new(
            self.origin.x + (col as f64 + 0.5) * RES,
            self.origin.y + (row as f64 + 0.5) * RES,
        )
    }

    fn cell(&self, p: Vec2) -> Option<usize> {
        let col = ((p.x - self.origin.x) / RES).floor();
        let row = ((p.y - self.origin.y) / RES).floor();
        if col < 0.0 || row < 0.0 || col >= self.w as f64 || row >= self.h as f64 {
            return None;
        }
        Some(row as usize * self.w + col as usize)
    }

    fn fill(&mut self, bb: &Aabb, pred: impl Fn(Vec2) -> bool) {
        let c0 = ((bb.min.x - self.origin.x) / RES).floor().max(0.0) as usize;
        let r0 = ((bb.min.y - self.origin.y) / RES).floor().max(0.0) as usize;
        let c1 = (((bb.max.x - self.origin.x) / RES).ceil().max(0.0) as usize).min(self.w);
        let r1 = (((bb.max.y - self.origin.y) / RES).ceil().max(0.0) as usize).min(self.h);
        for row in r0..r1 {
            for col in c0..c1 {
                let c = self.center(col, row);
                if bb.contains(c) && pred(c) {
                    self.blocked[row * self.w + col] = true;
                }
            }
        }
    }

    /// Flood fill from the cell of `from` (empty if it is blocked).
    pub fn component_of(&self, from: Vec2) -> Component {
        let mut seen = vec![false; self.w * self.h];
        let Some(start) = self.cell(from) else {
            return Component { seen };
        };
        if self.blocked[start] {
            return Component { seen };
        }
        let mut q = VecDeque::new();
        seen[start] = true;
        q.push_back(start);
        while let Some(i) = q.pop_front() {
            let (col, row) = (i % self.w, i / self.w);
            let mut visit = |j: usize| {
                if !self.blocked[j] && !seen[j] {
                    seen[j] = true;
                    q.push_back(j);
                }
            };
            if col > 0 {
                visit(i - 1);
            }
            if col + 1 < self.w {
                visit(i + 1);
            }
            if row > 0 {
                visit(i - self.w);
            }
            if row + 1 < self.h {
                visit(i + self.w);
            }
        }
        Component { seen }
    }

    /// Whether `p` lies in the component.
    pub fn contains(&self, c: &Component, p: Vec2) -> bool {
        self.cell(p).is_some_and(|i| c.seen[i])
    }

    /// Whether any cell of `area` lies in the component.
    pub fn contains_any(&self, c: &Component, area: &Aabb) -> bool {
        let mut y = area.min.y + RES * 0.5;
        while y < area.max.y {
            let mut x = area.min.x + RES * 0.5;
            while x < area.max.x {
                if self.contains(c, Vec2::new(x, y)) {
                    return true;
                }
                x += RES;
            }
            y += RES;
        }
        false
    }

    /// Whether `to` can be reached from `from`.
    pub fn connected(&self, from: Vec2, to: Vec2) -> bool {
        let c = self.component_of(from);
        self.contains(&c, to)
    }
}
