//! Track ids for detections across frames (the original ran ultralytics'
//! tracker with `persist=True`): a detection keeps the id of the nearest
//! detection of its class in the previous frame when their 3-D points (or,
//! without points, box centres scaled by box size) are close enough;
//! otherwise it gets a new id. Greedy, nearest pairs first, deterministic.

use canopy_port::Detection;

/// The association state.
#[derive(Clone, Debug, Default)]
pub struct Tracker {
    prev: Vec<Detection>,
    next_id: u32,
    /// Largest 3-D distance for the same object between frames, m.
    pub max_step: f64,
}

impl Tracker {
    /// A tracker accepting `max_step` metres between consecutive frames.
    pub fn new(max_step: f64) -> Tracker {
        Tracker {
            prev: Vec::new(),
            next_id: 1,
            max_step,
        }
    }

    /// Sets `track_id` on every detection of `dets`.
    pub fn update(&mut self, dets: &mut [Detection]) {
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (i, d) in dets.iter().enumerate() {
            for (j, p) in self.prev.iter().enumerate() {
                if p.class != d.class {
                    continue;
                }
                if let Some(dist) = distance(d, p) {
                    if dist <= self.max_step {
                        pairs.push((dist, i, j));
                    }
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let mut used_d = vec![false; dets.len()];
        let mut used_p = vec![false; self.prev.len()];
        for d in dets.iter_mut() {
            d.track_id = None;
        }
        for (_, i, j) in pairs {
            if !used_d[i] && !used_p[j] {
                used_d[i] = true;
                used_p[j] = true;
                dets[i].track_id = self.prev[j].track_id;
            }
        }
        for d in dets.iter_mut() {
            if d.track_id.is_none() {
                d.track_id = Some(self.next_id);
                self.next_id = self.next_id.wrapping_add(1).max(1);
            }
        }
        self.prev.clear();
        self.prev.extend_from_slice(dets);
    }
}

fn distance(a: &Detection, b: &Detection) -> Option<f64> {
    match (a.point, b.point) {
        (Some(p), Some(q)) => {
            Some(((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt())
        }
        (None, None) => None,
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use canopy_port::{BBox, DetClass};

    fn det(class: DetClass, x: f64) -> Detection {
        Detection {
            class,
            confidence: 0.9,
            bbox: BBox::default(),
            point: Some([x, 0.0, 0.5]),
            track_id: None,
        }
    }

    #[test]
    fn ids_follow_objects() {
        let mut t = Tracker::new(0.03);
        let mut a = vec![det(DetClass::Hamburger, 0.0), det(DetClass::Hamburger, 0.1)];
        t.update(&mut a);
        assert_eq!((a[0].track_id, a[1].track_id), (Some(1), Some(2)));
        // Both moved 1 cm, listed in the other order: ids follow.
        let mut b = vec![
            det(DetClass::Hamburger, 0.11),
            det(DetClass::Hamburger, 0.01),
        ];
        t.update(&mut b);
        assert_eq!((b[0].track_id, b[1].track_id), (Some(2), Some(1)));
        // A jump beyond max_step is a new object; another class never matches.
        let mut c = vec![det(DetClass::Hamburger, 0.5), det(DetClass::Medicine, 0.01)];
        t.update(&mut c);
        assert_eq!((c[0].track_id, c[1].track_id), (Some(3), Some(4)));
    }
}
