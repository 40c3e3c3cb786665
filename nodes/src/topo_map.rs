//! The topological map: how the junctions of the semantic map connect, as
//! the robot actually drove them.
//!
//! - **Nodes** are junction records, named and keyed exactly as the
//!   semantic map keys them (the name in each `JunctionVisit` event), with
//!   the record's pose and its signed directions. A record is a junction
//!   *as approached with one heading*, so `left`/`straight`/`right` mean
//!   one thing at a node and a path is a sequence of directions to take.
//! - **Edges** are transitions driven: a decision at node A took direction
//!   d (to continue, or into a store on the way) and the next junction
//!   mapped was B. The distance is the odometry displacement between the
//!   two records' poses measured along A's heading and across it
//!   (`|forward| + |lateral|`: corridors meet at right angles, so this is
//!   the length of the straight or one-turn path the robot drives); the
//!   time is robot time from the decision to the arrival, kept only when
//!   both stamps are on one plausible clock (the authors' text log mixes
//!   two: docs/original-stack.md O1).
//! - **Frontiers** are signed directions of a node that no edge leaves by
//!   yet (untried branches).
//! - **Store outcomes** count successful and failed entries per store
//!   instance `(junction, direction, store)`.
//!
//! Driving that disagrees with an edge replaces it (A–d led to B, now it
//! led to C: the old edge is forgotten and `forgotten` counts it), so a
//! merge error of the semantic map under odometry drift, or a misread
//! board, does not leave a wrong edge behind. A failed store entry drops
//! the pending transition (the recovery that follows is not where d
//! leads), except a miss (`missed`: the store's icon was on neither scan,
//! it lies further on): the robot ends facing along the branch and the
//! tree drives on to the next board, so that junction is where d leads.
//!
//! The file (`topo_map.json`, beside `semantic_map.json`, replaced
//! atomically) is this struct as JSON; [`TopoMap::load`] checks it.

use crate::domain::{Direction, Item, Order, StoreType, Target};
use crate::files::{self, FileError};
use crate::history::{Event, EventKind};
use crate::semantic_map::{parse_pair, wrap_angle, RobotPose2d};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The file name, beside `semantic_map.json`.
pub const TOPO_MAP_FILE: &str = "topo_map.json";

/// The file format version this code writes and reads.
pub const TOPO_MAP_VERSION: u32 = 1;

/// The longest plausible transition time, s: a longer one (or a negative
/// one) comes from mixed clocks and is not kept.
pub const MAX_EDGE_TIME_S: f64 = 3600.0;

/// A junction record of the semantic map, as a node.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TopoNode {
    /// The record's pose (the robot's when it first mapped it).
    pub pose: RobotPose2d,
    /// Directions signed at the record, left, straight, right order.
    pub directions: Vec<Direction>,
    /// How often the robot mapped it.
    pub visits: u32,
}

/// A driven transition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TopoEdge {
    pub from: String,
    pub direction: Direction,
    pub to: String,
    /// Odometry distance (module docs), m; the mean over the drives.
    pub distance_m: f64,
    /// Robot time of the latest drive, s, when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_s: Option<f64>,
    /// How often it was driven with this outcome.
    pub times: u32,
    /// The latest drive went through a store visit on the way.
    #[serde(default)]
    pub via_store: bool,
}

/// An untried branch.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Frontier {
    pub from: String,
    pub direction: Direction,
}

/// Entries into one store instance.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct StoreOutcome {
    pub junction: String,
    pub direction: Direction,
    pub store: StoreType,
    pub entered: u32,
    pub failed: u32,
    /// Items collected in its visits (`Collected` events after an entry).
    #[serde(default)]
    pub collected: Order,
}

/// A decision waiting for the junction it leads to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pending {
    pub from: String,
    pub direction: Direction,
    pub t: f64,
    pub via_store: bool,
}

/// The topological map (module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TopoMap {
    pub version: u32,
    /// By junction name.
    pub nodes: BTreeMap<String, TopoNode>,
    /// At most one per (from, direction).
    pub edges: Vec<TopoEdge>,
    /// Derived from nodes and edges; written for readers of the file.
    #[serde(default)]
    pub frontiers: Vec<Frontier>,
    #[serde(default)]
    pub stores: Vec<StoreOutcome>,
    /// Edges replaced because driving disagreed.
    #[serde(default)]
    pub forgotten: u32,
    /// The latest decision, not yet resolved by an arrival.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pending: Option<Pending>,
    /// The store outcome the next `Collected` event belongs to.
    #[serde(skip)]
    inside: Option<usize>,
}

impl Default for TopoMap {
    fn default() -> Self {
        TopoMap {
            version: TOPO_MAP_VERSION,
            nodes: BTreeMap::new(),
            edges: Vec::new(),
            frontiers: Vec::new(),
            stores: Vec::new(),
            forgotten: 0,
            pending: None,
            inside: None,
        }
    }
}

/// A topo-map file that could not be read.
#[derive(Debug, thiserror::Error)]
pub enum TopoMapError {
    #[error(transparent)]
    File(#[from] FileError),
    /// Not a readable input file (a device, too large, not UTF-8).
    #[error("topological map: {0}")]
    Read(#[from] canopy_diag::ReadError),
    #[error("topological map {0}")]
    Json(crate::files::JsonSyntaxError),
    #[error("topological map {path}: {message}")]
    Invalid { path: PathBuf, message: String },
}

/// Odometry distance from pose `a` to pose `b` along a's heading and across it.
pub fn drive_distance(a: RobotPose2d, b: RobotPose2d) -> f64 {
    // The offset in a's frame: (forward, lateral).
    let v = a
        .isometry()
        .rotation
        .inverse_transform_vector(&Vector2::new(b.x - a.x, b.y - a.y));
    v.x.abs() + v.y.abs()
}

/// The world heading of branch `d` at a record with heading `yaw`.
pub fn branch_heading(yaw: f64, d: Direction) -> f64 {
    wrap_angle(yaw + d.turn_angle())
}

impl TopoMap {
    pub fn new() -> Self {
        TopoMap::default()
    }

    /// The map of a whole event list (a recorded history).
    pub fn from_events(events: &[Event]) -> Self {
        let mut m = TopoMap::default();
        for e in events {
            m.apply(e);
        }
        m
    }

    /// The edge leaving `from` by `d`, if driven.
    pub fn edge(&self, from: &str, d: Direction) -> Option<&TopoEdge> {
        self.edges
            .iter()
            .find(|e| e.from == from && e.direction == d)
    }

    /// The store instance's outcome record, if it was ever entered.
    pub fn store(&self, junction: &str, d: Direction, s: StoreType) -> Option<&StoreOutcome> {
        self.stores
            .iter()
            .find(|o| o.junction == junction && o.direction == d && o.store == s)
    }

    /// Updates the map with one event; returns whether the map changed.
    pub fn apply(&mut self, ev: &Event) -> bool {
        match &ev.kind {
            EventKind::JunctionVisit {
                junction,
                pose,
                pairs,
            } => {
                let mut dirs: Vec<Direction> = pairs
                    .iter()
                    .filter_map(|p| parse_pair(p))
                    .map(|(d, _)| d)
                    .collect();
                dirs.sort_by_key(|d| Direction::ALL.iter().position(|x| x == d));
                dirs.dedup();
                let node = self
                    .nodes
                    .entry(junction.clone())
                    .or_insert_with(|| TopoNode {
                        pose: *pose,
                        directions: Vec::new(),
                        visits: 0,
                    });
                node.visits += 1;
                self.inside = None;
                for d in dirs {
                    if !node.directions.contains(&d) {
                        node.directions.push(d);
                    }
                }
                node.directions
                    .sort_by_key(|d| Direction::ALL.iter().position(|x| x == d));
                if let Some(p) = self.pending.take() {
                    self.arrive(p, junction, *pose, ev.t);
                }
                self.refresh_frontiers();
                true
            }
            EventKind::Decision {
                junction, action, ..
            } => {
                self.pending = match action.target {
                    // Pickup ends the mission: no junction follows.
                    Target::Pickup => None,
                    t => Some(Pending {
                        from: junction.clone(),
                        direction: action.direction,
                        t: ev.t,
                        via_store: matches!(t, Target::Store(_)),
                    }),
                };
                false
            }
            EventKind::StoreEntry {
                junction,
                direction,
                store,
                success,
                missed,
            } => {
                let i = match self.stores.iter().position(|o| {
                    o.junction == *junction && o.direction == *direction && o.store == *store
                }) {
                    Some(i) => i,
                    None => {
                        self.stores.push(StoreOutcome {
                            junction: junction.clone(),
                            direction: *direction,
                            store: *store,
                            entered: 0,
                            failed: 0,
                            collected: Order::default(),
                        });
                        self.stores.len() - 1
                    }
                };
                if *success {
                    self.stores[i].entered += 1;
                    self.inside = Some(i);
                } else {
                    self.stores[i].failed += 1;
                    self.inside = None;
                    // A miss ends facing along the branch, and the tree
                    // drives on: the next junction is where the branch
                    // leads. What follows any other failed entry is a
                    // recovery, not the branch.
                    if !missed {
                        self.pending = None;
                    }
                }
                true
            }
            EventKind::Collected { items } => {
                let Some(o) = self.inside.and_then(|i| self.stores.get_mut(i)) else {
                    return false;
                };
                for it in Item::ALL {
                    let c = o.collected.get_mut(it);
                    *c = c.saturating_add(items.get(it));
                }
                true
            }
            _ => false,
        }
    }

    fn arrive(&mut self, p: Pending, to: &str, to_pose: RobotPose2d, t: f64) {
        let Some(from) = self.nodes.get(&p.from) else {
            return;
        };
        let distance = drive_distance(from.pose, to_pose);
        let dt = t - p.t;
        let time = (dt.is_finite() && (0.0..=MAX_EDGE_TIME_S).contains(&dt)).then_some(dt);
        match self
            .edges
            .iter()
            .position(|e| e.from == p.from && e.direction == p.direction)
        {
            Some(i) if self.edges[i].to == to => {
                let e = &mut self.edges[i];
                let n = f64::from(e.times);
                e.distance_m = (e.distance_m * n + distance) / (n + 1.0);
                e.times += 1;
                if time.is_some() {
                    e.time_s = time;
                }
                e.via_store = p.via_store;
            }
            found => {
                if let Some(i) = found {
                    // Driving disagrees with the edge: forget it.
                    self.edges.remove(i);
                    self.forgotten += 1;
                }
                self.edges.push(TopoEdge {
                    from: p.from,
                    direction: p.direction,
                    to: to.to_string(),
                    distance_m: distance,
                    time_s: time,
                    times: 1,
                    via_store: p.via_store,
                });
            }
        }
    }

    fn refresh_frontiers(&mut self) {
        let mut f = Vec::new();
        for (name, n) in &self.nodes {
            for &d in &n.directions {
                if self.edge(name, d).is_none() {
                    f.push(Frontier {
                        from: name.clone(),
                        direction: d,
                    });
                }
            }
        }
        self.frontiers = f;
    }

    /// Parses a map from JSON text; `path` names the source in errors.
    pub fn from_json_str(text: &str, path: &Path) -> Result<Self, TopoMapError> {
        let mut m: TopoMap = serde_json::from_str(text)
            .map_err(|e| TopoMapError::Json(crate::files::JsonSyntaxError::new(path, &e)))?;
        let invalid = |message: String| TopoMapError::Invalid {
            path: path.to_path_buf(),
            message,
        };
        if m.version != TOPO_MAP_VERSION {
            return Err(invalid(format!(
                "version {} (this canopy reads version {TOPO_MAP_VERSION})",
                m.version
            )));
        }
        for (name, n) in &m.nodes {
            let p = n.pose;
            if ![p.x, p.y, p.yaw].iter().all(|v| v.is_finite()) {
                return Err(invalid(format!("node {name}: non-finite pose")));
            }
        }
        for (i, e) in m.edges.iter().enumerate() {
            let what = format!("edge #{i} ({} {} -> {})", e.from, e.direction, e.to);
            if !m.nodes.contains_key(&e.from) || !m.nodes.contains_key(&e.to) {
                return Err(invalid(format!(
                    "{what}: names a junction that is not a node"
                )));
            }
            if !(e.distance_m.is_finite() && e.distance_m >= 0.0) {
                return Err(invalid(format!("{what}: distance must be a number >= 0")));
            }
            if m.edges[..i]
                .iter()
                .any(|o| o.from == e.from && o.direction == e.direction)
            {
                return Err(invalid(format!(
                    "{what}: a second edge for the same branch"
                )));
            }
        }
        m.refresh_frontiers();
        Ok(m)
    }

    /// The map as a new mission starts from it (`--map`): junctions, driven
    /// edges and failed store entries describe the mall and are kept; what
    /// the previous mission entered and collected, and its pending
    /// decision, describe that mission (a new one finds the shelves
    /// stocked again), so they are cleared. Planning on them made a
    /// resumed run skip every store the first run had entered.
    pub fn for_new_mission(mut self) -> Self {
        for s in &mut self.stores {
            s.entered = 0;
            s.collected = Order::default();
        }
        self.stores.retain(|s| s.failed > 0);
        self.pending = None;
        self.inside = None;
        self
    }

    /// Loads a map file.
    pub fn load(path: &Path) -> Result<Self, TopoMapError> {
        // The limits tree and world files have (a device, a huge file).
        let text = files::read_text(path)?;
        Self::from_json_str(&text, path)
    }

    /// Writes the map, atomically.
    pub fn save(&self, path: &Path) -> Result<(), FileError> {
        files::write_json_atomic(path, self)
    }

    /// The `topo_map.json` that belongs with a semantic map file.
    pub fn path_beside(semantic_map: &Path) -> PathBuf {
        semantic_map.with_file_name(TOPO_MAP_FILE)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Poses over the whole plane and every heading, with the special values.
    fn poses(n: usize) -> Vec<RobotPose2d> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        let special = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            std::f64::consts::PI,
            -std::f64::consts::PI,
        ];
        let mut v: Vec<RobotPose2d> = special
            .iter()
            .flat_map(|&a| {
                special.iter().map(move |&b| RobotPose2d {
                    x: a,
                    y: b,
                    z: 0.0,
                    yaw: a,
                })
            })
            .collect();
        v.extend((0..n).map(|_| RobotPose2d {
            x: rng.gen_range(-50.0..50.0),
            y: rng.gen_range(-50.0..50.0),
            z: 0.0,
            yaw: rng.gen_range(-7.0..7.0),
        }));
        v
    }

    /// nalgebra's rotation gives the very bits of the hand-written one it
    /// replaced (traces depend on them).
    #[test]
    fn drive_distance_is_bit_identical_to_the_hand_written_rotation() {
        let ps = poses(5000);
        for (a, b) in ps.iter().zip(ps.iter().rev()) {
            let (dx, dy) = (b.x - a.x, b.y - a.y);
            let (s, c) = a.yaw.sin_cos();
            let old = (c * dx + s * dy).abs() + (-s * dx + c * dy).abs();
            assert_eq!(
                drive_distance(*a, *b).to_bits(),
                old.to_bits(),
                "{a:?} {b:?}"
            );
        }
    }

    #[test]
    fn a_point_ahead_is_bit_identical_to_the_hand_written_one() {
        for p in poses(5000) {
            for (yaw, dist) in [(p.yaw, 0.35), (p.yaw + 1.0, 2.0), (p.yaw, 0.0)] {
                let (s, c) = yaw.sin_cos();
                let q = p.ahead(yaw, dist);
                let (x, y) = (p.x + c * dist, p.y + s * dist);
                // Equal as numbers (a zero's sign may differ: the points
                // only enter distances).
                assert!(
                    q.x == x && q.y == y,
                    "{p:?} {yaw} {dist}: {q:?} vs ({x}, {y})"
                );
                if x != 0.0 && y != 0.0 {
                    assert_eq!((q.x.to_bits(), q.y.to_bits()), (x.to_bits(), y.to_bits()));
                }
            }
        }
    }
}
