//! Planar geometry: points, wall segments, axis-aligned boxes, ray casts and
//! footprint collision tests. Everything the sensors and the kinematics need,
//! allocation-free.

use nalgebra::{Point2, UnitComplex, Vector2};
use serde::{Deserialize, Serialize};

/// A point or vector in the world plane, metres.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vec2 {
    pub x: f64,
    pub y: f64,
}

impl Vec2 {
    pub const fn new(x: f64, y: f64) -> Vec2 {
        Vec2 { x, y }
    }

    /// The unit vector at angle `a` (radians, CCW from +x).
    pub fn from_angle(a: f64) -> Vec2 {
        let (s, c) = a.sin_cos();
        Vec2 { x: c, y: s }
    }

    pub fn plus(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }

    pub fn minus(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }

    pub fn scale(self, k: f64) -> Vec2 {
        Vec2::new(self.x * k, self.y * k)
    }

    pub fn dot(self, o: Vec2) -> f64 {
        self.x * o.x + self.y * o.y
    }

    /// The z component of the 3-D cross product.
    pub fn cross(self, o: Vec2) -> f64 {
        self.x * o.y - self.y * o.x
    }

    pub fn norm(self) -> f64 {
        self.x.hypot(self.y)
    }

    pub fn dist(self, o: Vec2) -> f64 {
        self.minus(o).norm()
    }

    /// Rotated by `a` radians CCW (nalgebra's unit complex: `cos a · x −
    /// sin a · y`, `sin a · x + cos a · y`, the formula this always used).
    pub fn rotate(self, a: f64) -> Vec2 {
        (UnitComplex::new(a) * Vector2::from(self)).into()
    }

    /// The angle of the vector, radians in (−π, π].
    pub fn angle(self) -> f64 {
        self.y.atan2(self.x)
    }
}

impl From<Vec2> for Vector2<f64> {
    fn from(v: Vec2) -> Vector2<f64> {
        Vector2::new(v.x, v.y)
    }
}

impl From<Vector2<f64>> for Vec2 {
    fn from(v: Vector2<f64>) -> Vec2 {
        Vec2::new(v.x, v.y)
    }
}

impl From<Point2<f64>> for Vec2 {
    fn from(p: Point2<f64>) -> Vec2 {
        Vec2::new(p.x, p.y)
    }
}

impl From<[f64; 2]> for Vec2 {
    fn from(a: [f64; 2]) -> Vec2 {
        Vec2::new(a[0], a[1])
    }
}

/// The parameter range `(t0, t1)` ⊆ [0, 1] of the segment `a`–`b` inside
/// `zone` (Liang–Barsky), if any. A segment parallel to a side (within
/// 1e-12) counts as inside it up to `slack` beyond it.
pub fn clip_segment(a: Vec2, b: Vec2, zone: &Aabb, slack: f64) -> Option<(f64, f64)> {
    let d = b.minus(a);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-d.x, a.x - zone.min.x),
        (d.x, zone.max.x - a.x),
        (-d.y, a.y - zone.min.y),
        (d.y, zone.max.y - a.y),
    ] {
        if p.abs() < 1e-12 {
            if q < -slack {
                return None;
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
    (t0 <= t1).then_some((t0, t1))
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut r = a.rem_euclid(two_pi);
    if r > std::f64::consts::PI {
        r -= two_pi;
    }
    r
}

/// A wall segment (one face of a block, a side of the arena, or a thin wall).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub a: Vec2,
    pub b: Vec2,
}

impl Segment {
    pub const fn new(a: Vec2, b: Vec2) -> Segment {
        Segment { a, b }
    }

    pub fn length(&self) -> f64 {
        self.a.dist(self.b)
    }

    /// Distance along the ray `origin + t·dir` (`dir` unit length) to this
    /// segment, if the ray hits it at `t >= 0`.
    #[inline]
    pub fn ray_hit(&self, origin: Vec2, dir: Vec2) -> Option<f64> {
        let e = self.b.minus(self.a);
        let denom = dir.cross(e);
        if denom.abs() < 1e-12 {
            return None;
        }
        let w = self.a.minus(origin);
        let t = w.cross(e) / denom;
        let u = w.cross(dir) / denom;
        if t >= 0.0 && (-1e-12..=1.0 + 1e-12).contains(&u) {
            Some(t)
        } else {
            None
        }
    }

    /// Whether the open segment `p`–`q` crosses this one (touching at an end
    /// point counts).
    pub fn intersects(&self, p: Vec2, q: Vec2) -> bool {
        let d1 = orient(p, q, self.a);
        let d2 = orient(p, q, self.b);
        let d3 = orient(self.a, self.b, p);
        let d4 = orient(self.a, self.b, q);
        if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
            && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
        {
            return true;
        }
        (d1 == 0.0 && on_segment(p, q, self.a))
            || (d2 == 0.0 && on_segment(p, q, self.b))
            || (d3 == 0.0 && on_segment(self.a, self.b, p))
            || (d4 == 0.0 && on_segment(self.a, self.b, q))
    }

    /// Shortest distance from `p` to the segment.
    pub fn distance_to(&self, p: Vec2) -> f64 {
        let e = self.b.minus(self.a);
        let l2 = e.dot(e);
        if l2 == 0.0 {
            return p.dist(self.a);
        }
        let t = (p.minus(self.a).dot(e) / l2).clamp(0.0, 1.0);
        p.dist(self.a.plus(e.scale(t)))
    }

    /// Axis-aligned bounds.
    pub fn bounds(&self) -> Aabb {
        Aabb {
            min: Vec2::new(self.a.x.min(self.b.x), self.a.y.min(self.b.y)),
            max: Vec2::new(self.a.x.max(self.b.x), self.a.y.max(self.b.y)),
        }
    }
}

fn orient(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    b.minus(a).cross(c.minus(a))
}

fn on_segment(a: Vec2, b: Vec2, p: Vec2) -> bool {
    p.x >= a.x.min(b.x) && p.x <= a.x.max(b.x) && p.y >= a.y.min(b.y) && p.y <= a.y.max(b.y)
}

/// An axis-aligned rectangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: Vec2,
    pub max: Vec2,
}

impl Aabb {
    pub fn new(min: Vec2, max: Vec2) -> Aabb {
        Aabb { min, max }
    }

    pub fn width(&self) -> f64 {
        self.max.x - self.min.x
    }

    pub fn height(&self) -> f64 {
        self.max.y - self.min.y
    }

    pub fn center(&self) -> Vec2 {
        Vec2::new(
            (self.min.x + self.max.x) * 0.5,
            (self.min.y + self.max.y) * 0.5,
        )
    }

    /// Closed containment.
    pub fn contains(&self, p: Vec2) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }

    /// Strict interior containment.
    pub fn contains_strict(&self, p: Vec2) -> bool {
        p.x > self.min.x && p.x < self.max.x && p.y > self.min.y && p.y < self.max.y
    }

    /// Whether the interiors overlap (touching edges do not count).
    pub fn overlaps(&self, o: &Aabb) -> bool {
        self.min.x < o.max.x && o.min.x < self.max.x && self.min.y < o.max.y && o.min.y < self.max.y
    }

    /// Distance from `p` to the rectangle (0 inside).
    pub fn distance_to(&self, p: Vec2) -> f64 {
        let dx = (self.min.x - p.x).max(0.0).max(p.x - self.max.x);
        let dy = (self.min.y - p.y).max(0.0).max(p.y - self.max.y);
        dx.hypot(dy)
    }

    /// The four sides, counter-clockwise from the bottom edge.
    pub fn edges(&self) -> [Segment; 4] {
        let a = self.min;
        let b = Vec2::new(self.max.x, self.min.y);
        let c = self.max;
        let d = Vec2::new(self.min.x, self.max.y);
        [
            Segment::new(a, b),
            Segment::new(b, c),
            Segment::new(c, d),
            Segment::new(d, a),
        ]
    }

    /// Grown by `m` on every side.
    pub fn inflate(&self, m: f64) -> Aabb {
        Aabb::new(
            Vec2::new(self.min.x - m, self.min.y - m),
            Vec2::new(self.max.x + m, self.max.y + m),
        )
    }
}

/// A rectangular robot footprint at a pose: centre, heading, half extents
/// (`hl` along the heading, `hw` across it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obb {
    pub c: Vec2,
    pub yaw: f64,
    pub hl: f64,
    pub hw: f64,
}

impl Obb {
    /// Corners, counter-clockwise from front-left.
    pub fn corners(&self) -> [Vec2; 4] {
        let f = Vec2::from_angle(self.yaw);
        let l = Vec2::new(-f.y, f.x);
        let fl = f.scale(self.hl);
        let lw = l.scale(self.hw);
        [
            self.c.plus(fl).plus(lw),
            self.c.minus(fl).plus(lw),
            self.c.minus(fl).minus(lw),
            self.c.plus(fl).minus(lw),
        ]
    }

    /// Whether the footprint's interior overlaps the box (separating axis test).
    pub fn overlaps_aabb(&self, b: &Aabb) -> bool {
        let corners = self.corners();
        // Box axes.
        let (mut lo_x, mut hi_x, mut lo_y, mut hi_y) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for p in &corners {
            lo_x = lo_x.min(p.x);
            hi_x = hi_x.max(p.x);
            lo_y = lo_y.min(p.y);
            hi_y = hi_y.max(p.y);
        }
        if hi_x <= b.min.x || lo_x >= b.max.x || hi_y <= b.min.y || lo_y >= b.max.y {
            return false;
        }
        // Footprint axes.
        let f = Vec2::from_angle(self.yaw);
        let l = Vec2::new(-f.y, f.x);
        let bc = [
            b.min,
            Vec2::new(b.max.x, b.min.y),
            b.max,
            Vec2::new(b.min.x, b.max.y),
        ];
        for (axis, half) in [(f, self.hl), (l, self.hw)] {
            let centre = self.c.dot(axis);
            let (mut lo, mut hi) = (f64::MAX, f64::MIN);
            for p in &bc {
                let d = p.dot(axis);
                lo = lo.min(d);
                hi = hi.max(d);
            }
            if hi <= centre - half || lo >= centre + half {
                return false;
            }
        }
        true
    }

    /// Whether a segment passes through the footprint's interior.
    pub fn overlaps_segment(&self, s: &Segment) -> bool {
        // Into the footprint frame, then clip against the box (Liang–Barsky).
        let a = s.a.minus(self.c).rotate(-self.yaw);
        let b = s.b.minus(self.c).rotate(-self.yaw);
        let d = b.minus(a);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (p, q) in [
            (-d.x, a.x + self.hl),
            (d.x, self.hl - a.x),
            (-d.y, a.y + self.hw),
            (d.y, self.hw - a.y),
        ] {
            if p == 0.0 {
                if q <= 0.0 {
                    return false;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
                if t0 >= t1 {
                    return false;
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_hits_segment_at_known_distance() {
        let s = Segment::new(Vec2::new(2.0, -1.0), Vec2::new(2.0, 1.0));
        let t = s.ray_hit(Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0));
        assert!((t.unwrap() - 2.0).abs() < 1e-12);
        assert!(s
            .ray_hit(Vec2::new(0.0, 0.0), Vec2::new(-1.0, 0.0))
            .is_none());
        assert!(s
            .ray_hit(Vec2::new(0.0, 0.0), Vec2::from_angle(1.0))
            .is_none());
    }

    #[test]
    fn footprint_vs_box() {
        let b = Aabb::new(Vec2::new(1.0, -1.0), Vec2::new(2.0, 1.0));
        let mut r = Obb {
            c: Vec2::new(0.5, 0.0),
            yaw: 0.0,
            hl: 0.4,
            hw: 0.2,
        };
        assert!(!r.overlaps_aabb(&b));
        r.c.x = 0.7;
        assert!(r.overlaps_aabb(&b));
        // Rotated 90°: the long side now points along y, so it clears again.
        r.yaw = std::f64::consts::FRAC_PI_2;
        assert!(!r.overlaps_aabb(&b));
        r.c.x = 0.85;
        assert!(r.overlaps_aabb(&b));
    }

    #[test]
    fn footprint_vs_segment() {
        let r = Obb {
            c: Vec2::new(0.0, 0.0),
            yaw: 0.3,
            hl: 0.2,
            hw: 0.1,
        };
        let far = Segment::new(Vec2::new(0.5, -1.0), Vec2::new(0.5, 1.0));
        let near = Segment::new(Vec2::new(0.15, -1.0), Vec2::new(0.15, 1.0));
        assert!(!r.overlaps_segment(&far));
        assert!(r.overlaps_segment(&near));
    }

    #[test]
    fn angles_wrap() {
        assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-12);
    }
}
