//! The full-knowledge bound: the shortest route that fills an order and
//! ends in the pickup zone, planned with everything the world file knows
//! (corridor graph, store positions, stock). For evaluation only: no
//! policy may use it, since a robot knows none of this.
//!
//! ```
//! use canopy_sim::{builtin_world, oracle};
//! let world = builtin_world().unwrap();
//! // hamburger, iced_coffee, hot_coffee, medicine (world::ITEMS order).
//! let route = oracle::shortest_fill_route(&world, &[3, 2, 3, 1]).unwrap();
//! assert!((route.distance_m - 10.25).abs() < 1e-6);
//! println!("{}", route.render());
//! ```
//!
//! # The corridor graph ([`CorridorGraph::from_world`])
//! - **Junctions** are the world's junctions. Two junctions are joined by a
//!   corridor edge when the straight segment between them (and two copies
//!   offset by a quarter of the robot width) crosses no wall and passes no
//!   third junction (within [`JUNCTION_TOL_M`]).
//! - **Stubs**: from each junction, a compass direction with no edge along
//!   it but at least [`MIN_STUB_M`] of free corridor gets a dead-end edge to
//!   [`STUB_CLEARANCE_M`] short of the wall (how the top corridor of the
//!   paper's mall is reached).
//! - **Attachments**: the start and every store entrance are projected onto
//!   the nearest edge (at most [`MAX_ATTACH_M`] away), splitting it. The
//!   route counts corridor centre-line length only: the legs from the
//!   centre line into a store and back are the same for every policy.
//! - **Pickup**: the first point of any edge inside the pickup zone.
//!
//! # The route
//! An exact search over (position, set of stores visited): a visit takes
//! `min(stock, still wanted)` of every item, so what remains depends only
//! on the set; only visits that take something are expanded. The start
//! heading is ignored (the bound lets the robot turn at once), so the
//! route is a lower bound on any policy's centre-line distance.
//!
//! The time is an estimate from [`TimeModel`]: driving at the cruise speed
//! plus a fixed cost per store visit and per item grasped.
//!
//! # The ahead-first bound ([`shortest_fill_route_ahead`])
//! A second, clearly weaker-premised bound: the robot first drives straight
//! ahead from the start, along its heading, to the first junction on that
//! line (every shipped tree does: nothing is known, so nothing can be
//! decided, before the first board), then takes the full-knowledge route
//! from there. It still knows the whole mall after that first leg, so it is
//! a lower bound on any policy run by those trees; the gap between it and
//! [`shortest_fill_route`] is what the start heading alone costs.

use crate::geom::{clip_segment, Aabb, Vec2};
use crate::world::{World, ITEMS};
use petgraph::algo::{astar, dijkstra};
use petgraph::graph::{NodeIndex, UnGraph};
use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};
use std::f64::consts::FRAC_PI_2;

/// A third junction this close to a segment splits it (m).
pub const JUNCTION_TOL_M: f64 = 0.3;
/// The least free length for a dead-end stub (m).
pub const MIN_STUB_M: f64 = 0.6;
/// How far short of the wall a stub ends (m).
pub const STUB_CLEARANCE_M: f64 = 0.3;
/// The farthest a start or store entrance may lie from the corridor graph (m).
pub const MAX_ATTACH_M: f64 = 1.0;
/// The most search states before [`OracleError::TooLarge`].
pub const MAX_STATES: usize = 2_000_000;

/// The time estimate's parameters (defaults from the shipped trees'
/// primitives: wall-avoid cruise 0.25 m/s; pre-enter, enter and post-grasp
/// turn ≈ 16 s a store; ≈ 5.5 s a grasp).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeModel {
    pub cruise_mps: f64,
    pub per_store_s: f64,
    pub per_item_s: f64,
}

impl Default for TimeModel {
    fn default() -> Self {
        TimeModel {
            cruise_mps: 0.25,
            per_store_s: 16.0,
            per_item_s: 5.5,
        }
    }
}

/// Why no route exists.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum OracleError {
    #[error("the world has no junctions: there is no corridor graph to plan on")]
    NoJunctions,
    #[error(
        "the start ({x:.2}, {y:.2}) is more than {MAX_ATTACH_M} m from every corridor of the graph"
    )]
    StartOffGraph { x: f64, y: f64 },
    #[error(
        "the order cannot be filled from the stores reachable from the start: missing {missing}"
    )]
    Unfillable { missing: String },
    #[error("no corridor reachable from the start enters the pickup zone")]
    PickupUnreachable,
    #[error("the search exceeded {MAX_STATES} states (too many useful stores for an exact route)")]
    TooLarge,
    #[error("no junction lies straight ahead of the start (within {JUNCTION_TOL_M} m of its heading line, along a free corridor)")]
    NoJunctionAhead,
}

/// What a node of the corridor graph is.
#[derive(Clone, Debug, PartialEq)]
pub enum NodeKind {
    /// A world junction (its name).
    Junction(String),
    /// The dead end of a stub.
    StubEnd,
    /// The robot's start, projected onto the graph.
    Start,
    /// A store's entrance projected onto the graph (index into `World::stores`).
    Store(usize),
    /// Where an edge enters the pickup zone.
    PickupEntry,
}

/// A node: what it is and where.
#[derive(Clone, Debug, PartialEq)]
pub struct GraphNode {
    pub kind: NodeKind,
    pub pos: [f64; 2],
}

/// The corridor graph of a world (module docs), edge weights in metres.
#[derive(Clone, Debug)]
pub struct CorridorGraph {
    pub graph: UnGraph<GraphNode, f64>,
    pub start: NodeIndex,
    /// Per store (index into `World::stores`): its node, if it attached.
    pub stores: Vec<Option<NodeIndex>>,
    /// Every pickup entry node.
    pub pickup: Vec<NodeIndex>,
}

fn arr(p: Vec2) -> [f64; 2] {
    [p.x, p.y]
}

/// Distance from `p` to segment `a`–`b` and the parameter of the foot (0..1).
fn project(p: Vec2, a: Vec2, b: Vec2) -> (f64, f64) {
    let ab = b.minus(a);
    let l2 = ab.dot(ab);
    if l2 <= 1e-12 {
        return (p.dist(a), 0.0);
    }
    let t = (p.minus(a).dot(ab) / l2).clamp(0.0, 1.0);
    (p.dist(a.plus(ab.scale(t))), t)
}

/// The parameter range (t0, t1) ⊆ [0, 1] of `a`–`b` inside `zone`, if any.
fn clip(a: Vec2, b: Vec2, zone: &Aabb) -> Option<(f64, f64)> {
    clip_segment(a, b, zone, 0.0)
}

/// A corridor segment before splitting: its ends with their node kinds.
type RawSegment = (Vec2, NodeKind, Vec2, NodeKind);

/// The points attached to each segment: (parameter along it, point, kind).
type Attachments = Vec<Vec<(f64, Vec2, NodeKind)>>;

/// Whether a robot of footprint width `4 * offset` drives from `a` to `b`:
/// the centre line and both lines `offset` beside it are clear.
fn corridor_free(world: &World, offset: f64, a: Vec2, b: Vec2) -> bool {
    let n = b.minus(a);
    let len = n.norm();
    if len < 1e-9 {
        return false;
    }
    let side = Vec2::new(-n.y / len, n.x / len).scale(offset);
    !world.segment_blocked(a, b)
        && !world.segment_blocked(a.plus(side), b.plus(side))
        && !world.segment_blocked(a.minus(side), b.minus(side))
}

impl CorridorGraph {
    /// Builds the graph of `world` (module docs).
    pub fn from_world(world: &World) -> Result<CorridorGraph, OracleError> {
        if world.junctions.is_empty() {
            return Err(OracleError::NoJunctions);
        }
        let mut segs = junction_segments(world);
        stub_segments(world, &mut segs);
        let attach = attachments(world, &segs)?;
        let start = Vec2::new(world.start.x, world.start.y);
        let (graph, start_node, stores, pickup) = chain_graph(world, &segs, &attach);
        let start = start_node.ok_or(OracleError::StartOffGraph {
            x: start.x,
            y: start.y,
        })?;
        Ok(CorridorGraph {
            graph,
            start,
            stores,
            pickup,
        })
    }
}

/// A segment between every two junctions in line of sight with a clear
/// corridor and no third junction on the way.
fn junction_segments(world: &World) -> Vec<RawSegment> {
    let jpos: Vec<Vec2> = world.junctions.iter().map(|j| j.pos).collect();
    let offset = world.spec.robot.width * 0.25;
    let mut segs: Vec<RawSegment> = Vec::new();
    for i in 0..jpos.len() {
        for j in i + 1..jpos.len() {
            let (a, b) = (jpos[i], jpos[j]);
            let through = (0..jpos.len()).any(|k| {
                k != i && k != j && {
                    let (d, t) = project(jpos[k], a, b);
                    d < JUNCTION_TOL_M && t > 0.0 && t < 1.0
                }
            });
            if !through && corridor_free(world, offset, a, b) {
                segs.push((
                    a,
                    NodeKind::Junction(world.junctions[i].name.clone()),
                    b,
                    NodeKind::Junction(world.junctions[j].name.clone()),
                ));
            }
        }
    }
    segs
}

/// Dead-end stubs: along each axis direction from a junction that no
/// segment covers, as far as the wall ahead allows.
fn stub_segments(world: &World, segs: &mut Vec<RawSegment>) {
    let offset = world.spec.robot.width * 0.25;
    for (i, j) in world.junctions.iter().enumerate() {
        let p = j.pos;
        for k in 0..4 {
            let dir = k as f64 * FRAC_PI_2;
            let u = Vec2::from_angle(dir);
            let covered = segs.iter().any(|(a, _, b, _)| {
                let other = if a.dist(p) < 1e-9 {
                    *b
                } else if b.dist(p) < 1e-9 {
                    *a
                } else {
                    return false;
                };
                let w = other.minus(p);
                w.dot(u) / w.norm() > 0.985
            });
            if covered {
                continue;
            }
            let r = world.ray_distance(p, dir);
            if !r.is_finite() || r < MIN_STUB_M {
                continue;
            }
            let end = p.plus(u.scale(r - STUB_CLEARANCE_M));
            if corridor_free(world, offset, p, end) {
                segs.push((
                    p,
                    NodeKind::Junction(world.junctions[i].name.clone()),
                    end,
                    NodeKind::StubEnd,
                ));
            }
        }
    }
}

/// Attaches the start and the store entrances to their nearest segment.
fn attachments(world: &World, segs: &[RawSegment]) -> Result<Attachments, OracleError> {
    let mut attach: Attachments = vec![Vec::new(); segs.len()];
    let nearest = |p: Vec2| {
        segs.iter()
            .enumerate()
            .map(|(i, (a, _, b, _))| {
                let (d, t) = project(p, *a, *b);
                (i, d, t)
            })
            .min_by(|x, y| x.1.total_cmp(&y.1))
    };
    let start = Vec2::new(world.start.x, world.start.y);
    match nearest(start) {
        Some((i, d, t)) if d <= MAX_ATTACH_M => {
            let (a, _, b, _) = &segs[i];
            attach[i].push((t, a.plus(b.minus(*a).scale(t)), NodeKind::Start));
        }
        _ => {
            return Err(OracleError::StartOffGraph {
                x: start.x,
                y: start.y,
            })
        }
    }
    for (si, s) in world.stores.iter().enumerate() {
        if let Some((i, d, t)) = nearest(s.entrance) {
            if d <= MAX_ATTACH_M {
                let (a, _, b, _) = &segs[i];
                attach[i].push((t, a.plus(b.minus(*a).scale(t)), NodeKind::Store(si)));
            }
        }
    }
    Ok(attach)
}

/// The graph, the start node, each store's node and the pickup entries.
type Chained = (
    UnGraph<GraphNode, f64>,
    Option<NodeIndex>,
    Vec<Option<NodeIndex>>,
    Vec<NodeIndex>,
);

/// Builds the graph: shared junction nodes, a chain per segment through its
/// attached points, and a pickup entry node where a piece enters the zone.
fn chain_graph(world: &World, segs: &[RawSegment], attach: &Attachments) -> Chained {
    let mut graph: UnGraph<GraphNode, f64> = UnGraph::new_undirected();
    let mut junction_nodes: HashMap<String, NodeIndex> = HashMap::new();
    let mut node_of = |g: &mut UnGraph<GraphNode, f64>, p: Vec2, k: &NodeKind| match k {
        NodeKind::Junction(n) => *junction_nodes.entry(n.clone()).or_insert_with(|| {
            g.add_node(GraphNode {
                kind: k.clone(),
                pos: arr(p),
            })
        }),
        _ => g.add_node(GraphNode {
            kind: k.clone(),
            pos: arr(p),
        }),
    };
    let mut start_node = None;
    let mut stores = vec![None; world.stores.len()];
    let mut pickup = Vec::new();
    for (i, (a, ka, b, kb)) in segs.iter().enumerate() {
        let na = node_of(&mut graph, *a, ka);
        let nb = node_of(&mut graph, *b, kb);
        let mut chain: Vec<(f64, Vec2, NodeIndex)> = vec![(0.0, *a, na)];
        let mut pts = attach[i].clone();
        pts.sort_by(|x, y| x.0.total_cmp(&y.0));
        for (t, p, k) in pts {
            let n = node_of(&mut graph, p, &k);
            match k {
                NodeKind::Start => start_node = Some(n),
                NodeKind::Store(si) => stores[si] = Some(n),
                _ => {}
            }
            chain.push((t, p, n));
        }
        chain.push((1.0, *b, nb));
        for w in chain.windows(2) {
            let (p, q) = (w[0].1, w[1].1);
            graph.add_edge(w[0].2, w[1].2, p.dist(q));
            // The pickup zone entered along this piece, from either end.
            if let Some((t0, t1)) = clip(p, q, &world.pickup) {
                let len = p.dist(q);
                for (from, t) in [(w[0].2, t0), (w[1].2, 1.0 - t1)] {
                    let at = if from == w[0].2 {
                        p.plus(q.minus(p).scale(t0))
                    } else {
                        p.plus(q.minus(p).scale(t1))
                    };
                    let e = graph.add_node(GraphNode {
                        kind: NodeKind::PickupEntry,
                        pos: arr(at),
                    });
                    graph.add_edge(from, e, t * len);
                    pickup.push(e);
                }
            }
        }
    }
    (graph, start_node, stores, pickup)
}

/// One store visit of the route.
#[derive(Clone, Debug, PartialEq)]
pub struct OracleStop {
    /// The store's name in the world file.
    pub store: String,
    /// Its type (`cafe`, ...).
    pub kind: String,
    /// Where the route passes it on the corridor centre line.
    pub at: [f64; 2],
    /// Items taken there, in [`ITEMS`] order.
    pub takes: [u32; 4],
    /// Route distance from the start to this stop, m.
    pub distance_m: f64,
}

/// The shortest route that fills the order and ends in the pickup zone.
#[derive(Clone, Debug, PartialEq)]
pub struct OracleRoute {
    /// Corridor centre-line length, m (the bound).
    pub distance_m: f64,
    /// Estimated mission time, s ([`TimeModel`]).
    pub time_s: f64,
    /// Stores in visiting order.
    pub stops: Vec<OracleStop>,
    /// The route as a polyline from the start to the pickup entry.
    pub waypoints: Vec<[f64; 2]>,
    /// Where the route enters the pickup zone.
    pub pickup_at: [f64; 2],
}

impl OracleRoute {
    /// A few lines for people: distance, time, then each stop.
    pub fn render(&self) -> String {
        let mut s = format!(
            "oracle route: {:.2} m, about {:.0} s, {} store(s)\n",
            self.distance_m,
            self.time_s,
            self.stops.len()
        );
        for (i, st) in self.stops.iter().enumerate() {
            let takes: Vec<String> = ITEMS
                .iter()
                .zip(st.takes)
                .filter(|(_, n)| *n > 0)
                .map(|(c, n)| format!("{n} {}", c.label()))
                .collect();
            s.push_str(&format!(
                "  {}. {} ({}) at ({:.2}, {:.2}), {:.2} m: {}\n",
                i + 1,
                st.store,
                st.kind,
                st.at[0],
                st.at[1],
                st.distance_m,
                takes.join(", ")
            ));
        }
        s.push_str(&format!(
            "  pickup zone at ({:.2}, {:.2}), {:.2} m\n",
            self.pickup_at[0], self.pickup_at[1], self.distance_m
        ));
        s
    }
}

/// [`shortest_fill_route_with`] with the default [`TimeModel`].
pub fn shortest_fill_route(world: &World, want: &[u32; 4]) -> Result<OracleRoute, OracleError> {
    shortest_fill_route_with(world, want, &TimeModel::default())
}

/// The first junction straight ahead of the start: within
/// [`JUNCTION_TOL_M`] of the heading line, in front, reached along a free
/// corridor; its index in `World::junctions` and the distance to it.
pub fn first_junction_ahead(world: &World) -> Option<(usize, f64)> {
    let s = Vec2::new(world.start.x, world.start.y);
    let u = Vec2::from_angle(world.start.yaw);
    let offset = world.spec.robot.width * 0.25;
    world
        .junctions
        .iter()
        .enumerate()
        .filter_map(|(i, j)| {
            let w = j.pos.minus(s);
            let along = w.dot(u);
            let across = (w.norm().powi(2) - along * along).max(0.0).sqrt();
            (along > 1e-6 && across < JUNCTION_TOL_M).then_some((i, along))
        })
        .filter(|&(i, _)| corridor_free(world, offset, s, world.junctions[i].pos))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// The ahead-first bound (module docs): drive from the start to
/// [`first_junction_ahead`], then [`shortest_fill_route`] from there. The
/// returned route starts at the start; its distance, time, stop distances
/// and waypoints include the first leg.
pub fn shortest_fill_route_ahead(
    world: &World,
    want: &[u32; 4],
) -> Result<OracleRoute, OracleError> {
    let time = TimeModel::default();
    let (j, ahead) = first_junction_ahead(world).ok_or(OracleError::NoJunctionAhead)?;
    let mut from_there = world.clone();
    let p = world.junctions[j].pos;
    from_there.start.x = p.x;
    from_there.start.y = p.y;
    let mut r = shortest_fill_route_with(&from_there, want, &time)?;
    r.distance_m += ahead;
    r.time_s += ahead / time.cruise_mps.max(1e-6);
    for st in &mut r.stops {
        st.distance_m += ahead;
    }
    r.waypoints.insert(0, [world.start.x, world.start.y]);
    Ok(r)
}

#[derive(Clone, Copy, PartialEq)]
struct State {
    cost: f64,
    /// Index into the key list (0 = start), or `usize::MAX` for "done".
    at: usize,
    mask: u128,
}

impl Eq for State {}
impl Ord for State {
    fn cmp(&self, o: &Self) -> Ordering {
        // Min-heap on cost; ties broken deterministically.
        o.cost
            .total_cmp(&self.cost)
            .then_with(|| o.at.cmp(&self.at))
            .then_with(|| o.mask.cmp(&self.mask))
    }
}
impl PartialOrd for State {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// The shortest route that fills `want` (counts in [`ITEMS`] order:
/// hamburger, iced_coffee, hot_coffee, medicine) and ends in the pickup
/// zone, with the time estimated by `time`. An empty order is the shortest
/// way into the pickup zone.
pub fn shortest_fill_route_with(
    world: &World,
    want: &[u32; 4],
    time: &TimeModel,
) -> Result<OracleRoute, OracleError> {
    let cg = CorridorGraph::from_world(world)?;
    let fill = Fill::new(world, &cg, want)?;
    fill.check_fillable()?;
    let (done, parent) = fill.search()?;
    let seq = visiting_order(&parent, done.mask);
    Ok(fill.route(&seq, done.cost, time))
}

/// The search over (last key visited, set of stores visited) states.
struct Fill<'a> {
    world: &'a World,
    cg: &'a CorridorGraph,
    want: &'a [u32; 4],
    /// Key nodes: the start, then every attached store that sells
    /// something wanted (with its store index).
    keys: Vec<(NodeIndex, Option<usize>)>,
    /// Graph distances from each key to every node.
    dists: Vec<HashMap<NodeIndex, f64>>,
    /// From each key to the nearest pickup entry.
    to_pickup: Vec<f64>,
}

/// Each state's predecessor on its best path.
type Parents = HashMap<(usize, u128), (usize, u128)>;

impl<'a> Fill<'a> {
    fn new(
        world: &'a World,
        cg: &'a CorridorGraph,
        want: &'a [u32; 4],
    ) -> Result<Fill<'a>, OracleError> {
        let g = &cg.graph;
        let mut keys: Vec<(NodeIndex, Option<usize>)> = vec![(cg.start, None)];
        for (si, n) in cg.stores.iter().enumerate() {
            if let Some(n) = n {
                let stock = world.stores[si].inventory;
                if (0..4).any(|i| want[i] > 0 && stock[i] > 0) {
                    keys.push((*n, Some(si)));
                }
            }
        }
        if keys.len() - 1 > 128 {
            return Err(OracleError::TooLarge);
        }
        let dists: Vec<HashMap<NodeIndex, f64>> = keys
            .iter()
            .map(|(n, _)| dijkstra(g, *n, None, |e| *e.weight()).into_iter().collect())
            .collect();
        let to_pickup: Vec<f64> = dists
            .iter()
            .map(|d| {
                cg.pickup
                    .iter()
                    .filter_map(|p| d.get(p))
                    .fold(f64::INFINITY, |a, &b| a.min(b))
            })
            .collect();
        Ok(Fill {
            world,
            cg,
            want,
            keys,
            dists,
            to_pickup,
        })
    }

    fn stock_of(&self, k: usize) -> [u32; 4] {
        self.keys[k]
            .1
            .map_or([0; 4], |si| self.world.stores[si].inventory)
    }

    /// What is still wanted after visiting the stores in `mask`.
    fn remaining(&self, mask: u128) -> [u32; 4] {
        let mut have = [0u32; 4];
        for k in 1..self.keys.len() {
            if mask & (1u128 << (k - 1)) != 0 {
                let s = self.stock_of(k);
                for i in 0..4 {
                    have[i] = have[i].saturating_add(s[i]);
                }
            }
        }
        let mut r = [0u32; 4];
        for i in 0..4 {
            r[i] = self.want[i].saturating_sub(have[i]);
        }
        r
    }

    /// Fillable at all (from stores reachable from the start), and the
    /// pickup zone reachable?
    fn check_fillable(&self) -> Result<(), OracleError> {
        let keys = &self.keys;
        let all: u128 = (1..keys.len())
            .filter(|&k| self.dists[0].contains_key(&keys[k].0))
            .fold(0, |m, k| m | (1u128 << (k - 1)));
        let r = self.remaining(all);
        if r.iter().any(|&n| n > 0) {
            let missing: Vec<String> = ITEMS
                .iter()
                .zip(r)
                .filter(|(_, n)| *n > 0)
                .map(|(c, n)| format!("{n} {}", c.label()))
                .collect();
            return Err(OracleError::Unfillable {
                missing: missing.join(", "),
            });
        }
        if !self.to_pickup[0].is_finite() && keys.len() == 1 {
            return Err(OracleError::PickupUnreachable);
        }
        Ok(())
    }

    /// Dijkstra over the states; the first "done" state popped is the best.
    fn search(&self) -> Result<(State, Parents), OracleError> {
        let mut f = Frontier::default();
        f.heap.push(State {
            cost: 0.0,
            at: 0,
            mask: 0,
        });
        f.best.insert((0, 0), 0.0);
        let mut states = 0usize;
        loop {
            let Some(s) = f.heap.pop() else {
                return Err(OracleError::PickupUnreachable);
            };
            if s.at == usize::MAX {
                return Ok((s, f.parent));
            }
            if f.best.get(&(s.at, s.mask)).is_some_and(|&c| c < s.cost) {
                continue;
            }
            states += 1;
            if states > MAX_STATES {
                return Err(OracleError::TooLarge);
            }
            self.expand(&s, &mut f);
        }
    }

    /// The successors of `s`: the pickup zone once the order is filled,
    /// else every unvisited store that has something still wanted.
    fn expand(&self, s: &State, f: &mut Frontier) {
        let from = (s.at, s.mask);
        let r = self.remaining(s.mask);
        if r.iter().all(|&n| n == 0) {
            let c = s.cost + self.to_pickup[s.at];
            if c.is_finite() {
                f.offer(
                    from,
                    State {
                        cost: c,
                        at: usize::MAX,
                        mask: s.mask,
                    },
                );
            }
            return;
        }
        for (k, key_node) in self.keys.iter().enumerate().skip(1) {
            let bit = 1u128 << (k - 1);
            if s.mask & bit != 0 {
                continue;
            }
            let stock = self.stock_of(k);
            if !(0..4).any(|i| r[i] > 0 && stock[i] > 0) {
                continue;
            }
            let Some(&d) = self.dists[s.at].get(&key_node.0) else {
                continue;
            };
            f.offer(
                from,
                State {
                    cost: s.cost + d,
                    at: k,
                    mask: s.mask | bit,
                },
            );
        }
    }

    /// The route through the stores `seq` (key indices) into the pickup
    /// zone: legs along the graph for the waypoints and each stop's
    /// distance, what each stop takes, and the time estimate.
    fn route(&self, seq: &[usize], distance_m: f64, time: &TimeModel) -> OracleRoute {
        let (g, cg, world) = (&self.cg.graph, self.cg, self.world);
        let leg = |a: NodeIndex, goal: &dyn Fn(NodeIndex) -> bool| {
            astar(g, a, goal, |e| *e.weight(), |_| 0.0)
        };
        let mut waypoints: Vec<[f64; 2]> = vec![g[cg.start].pos];
        let mut stops = Vec::new();
        let mut at = cg.start;
        let mut dist = 0.0;
        let mut rem = *self.want;
        for &k in seq {
            let target = self.keys[k].0;
            if let Some((c, path)) = leg(at, &|n| n == target) {
                dist += c;
                waypoints.extend(path.iter().skip(1).map(|n| g[*n].pos));
            }
            let si = self.keys[k].1.unwrap_or(0);
            let st = &world.stores[si];
            let mut takes = [0u32; 4];
            for i in 0..4 {
                takes[i] = rem[i].min(st.inventory[i]);
                rem[i] -= takes[i];
            }
            stops.push(OracleStop {
                store: st.name.clone(),
                kind: st.kind.label().to_string(),
                at: g[target].pos,
                takes,
                distance_m: dist,
            });
            at = target;
        }
        let mut pickup_at = g[at].pos;
        if let Some((c, path)) = leg(at, &|n| cg.pickup.contains(&n)) {
            dist += c;
            waypoints.extend(path.iter().skip(1).map(|n| g[*n].pos));
            if let Some(last) = path.last() {
                pickup_at = g[*last].pos;
            }
        }
        let items: u32 = self.want.iter().sum();
        let time_s = dist / time.cruise_mps.max(1e-6)
            + time.per_store_s * stops.len() as f64
            + time.per_item_s * f64::from(items);
        OracleRoute {
            distance_m,
            time_s,
            stops,
            waypoints,
            pickup_at,
        }
    }
}

/// The open states of the search, each state's best cost and parent.
#[derive(Default)]
struct Frontier {
    best: HashMap<(usize, u128), f64>,
    parent: Parents,
    heap: BinaryHeap<State>,
}

impl Frontier {
    /// Queues `next` (reached from state `from`) if it beats its best cost.
    fn offer(&mut self, from: (usize, u128), next: State) {
        let key = (next.at, next.mask);
        if self.best.get(&key).is_none_or(|&b| next.cost < b) {
            self.best.insert(key, next.cost);
            self.parent.insert(key, from);
            self.heap.push(next);
        }
    }
}

/// Walks the parents back from the done state: the stores' key indices in
/// visiting order.
fn visiting_order(parent: &Parents, done_mask: u128) -> Vec<usize> {
    let mut seq: Vec<usize> = Vec::new();
    let mut cur = (usize::MAX, done_mask);
    while let Some(&p) = parent.get(&cur) {
        if p.0 != 0 || p.1 != 0 {
            seq.push(p.0);
        }
        cur = p;
        if cur == (0, 0) {
            break;
        }
    }
    seq.reverse();
    seq
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_segment_into_box() {
        let zone = Aabb::new(Vec2::new(0.0, 1.0), Vec2::new(1.0, 2.0));
        let (t0, t1) = clip(Vec2::new(0.5, 0.0), Vec2::new(0.5, 4.0), &zone).unwrap();
        assert!((t0 - 0.25).abs() < 1e-12 && (t1 - 0.5).abs() < 1e-12);
        assert!(clip(Vec2::new(2.0, 0.0), Vec2::new(2.0, 4.0), &zone).is_none());
    }
}
