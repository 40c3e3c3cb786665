//! The `graph` policy: shortest paths over the [`TopoMap`] to the best next
//! goal, answered as the same `<direction>---<target>` as every policy.
//!
//! # Goals, in tiers (the first tier with a reachable goal wins)
//! While shopping (items remain):
//! 1. `graph-store`: every store instance of the semantic map whose type
//!    sells a wanted item (score > 0, [`WeightTable`]), never entered
//!    (from this record) and not failed ([`GraphParams::max_failures`]).
//!    Another record's view of a store that failed or was entered already
//!    (same type, estimated positions within [`GraphParams::same_store_m`])
//!    costs [`GraphParams::fail_penalty_m`] or
//!    [`GraphParams::revisit_penalty_m`] more. Stores that save no later
//!    visit may be deferred to tier 3 (see *Visits saved*).
//! 2. `graph-explore`: the nearest frontier (untried signed branch) not
//!    signed `pickup`.
//! 3. `graph-store`: the stores deferred from tier 1.
//! 4. `graph-reenter`: an instance entered once whose visit collected an
//!    item still wanted (the grasp takes what is in view; more may be left).
//! 5. `graph-explore`: a frontier signed `pickup`.
//! 6. `graph-store`: stores left out of tier 1 because a visit from
//!    another record (same type, estimated within
//!    [`GraphParams::same_store_m`]) looked the whole shelf over
//!    (`shelf_done`): it saw none of what is still wanted, which was wanted
//!    then too.
//!
//! With every item collected: `graph-pickup`, every record with a
//! direction signed `pickup`; else the nearest frontier.
//!
//! A frontier whose next junction (one median edge along the branch) is a
//! junction mapped already, seen from another side, costs one median edge
//! more ([`GraphParams::known_junction_m`]): it mostly drives known ground.
//!
//! # Visits saved
//! Each store visit costs far more than the metres it drives (entering,
//! the shelf scan, backing out: about 40 s, [`GraphParams::visit_cost_m`]),
//! so a goal is also judged by the store visits it saves. With the weight
//! table read as a stock prior (a weight of 1: the store can supply all
//! that is wanted of that item; a partial weight: one unit; 0: none),
//! [`visits_needed`] is the fewest store visits that complete the remaining
//! order; a store's *gain* is how many fewer are needed after visiting it.
//! Only store types the map signs somewhere, or that fully supply some
//! item (the dedicated stores), are counted on. A store with gain 0 costs
//! [`GraphParams::visit_cost_m`] more. When every known store has gain 0
//! and would leave some of its own items wanted (a convenience store
//! offering one of two hot coffees, when a cafe would supply both anyway)
//! and one is here, they are deferred while this junction has an untried
//! branch (tier 3 after exploring): each deferral drives a new branch.
//!
//! # Costs
//! Dijkstra (petgraph) over the driven edges from the current record, edge
//! weights the measured odometry distances. A record's branch driven only
//! from another record of the same junction (another approach heading,
//! centres within [`GraphParams::same_junction_m`]) that leaves in the
//! same world direction counts as driven: the same corridor. A goal with
//! no driven path is costed through a frontier: reach the frontier's
//! record, assume one edge of the median measured length in the branch's
//! world direction, then the straight-line distance to the goal's
//! junction, plus [`GraphParams::unknown_penalty_m`] — an estimate, said
//! as such in the reason. The cheapest goal wins; ties go to the higher
//! score, then to the current junction, then straight > left > right, then
//! map order.
//!
//! # The answer
//! A goal here: `<dir>---<store>` / `<dir>---pickup` / `<dir>---continue`.
//! A goal elsewhere: the first direction of its path, `<dir>---continue`.
//! With nothing to plan on (no goal, no frontier reachable), the rule
//! policy answers and the reason says so. Every reason starts with the
//! rule that fired (`[graph-store]`, `[graph-explore]`, `[graph-reenter]`,
//! `[graph-pickup]`, `[graph-fallback]`) and gives the path and why; [`GraphPolicy::plan`]
//! returns the same plan as data.

use super::rule::{RulePolicy, WeightTable, PREFERENCE};
use super::{validate, Decision, DecisionInput, Policy, PolicyError};
use crate::domain::{Direction, Item, NextAction, Poi, StoreType, Target};
use crate::semantic_map::{JunctionRecord, RobotPose2d};
use crate::topo_map::{branch_heading, TopoMap};
use petgraph::algo::{astar, dijkstra};
use petgraph::graph::{DiGraph, NodeIndex};
use serde::Serialize;
use std::collections::HashMap;

/// Tunables of the graph policy (defaults suit the shipped trees' motions).
#[derive(Clone, Debug, PartialEq)]
pub struct GraphParams {
    /// Added per failed entry into the same store (same type, estimated
    /// within `same_store_m`) from another record, m.
    pub fail_penalty_m: f64,
    /// Failed entries after which an instance is given up (a failed entry
    /// from the same record fails the same way).
    pub max_failures: u32,
    /// Added for another record's view of a store entered already, m (it
    /// may show what the first view missed, but a fresh store is better).
    pub revisit_penalty_m: f64,
    /// From a record's pose to its junction's centre along the heading, m
    /// (the tag approach stops this far before the junction).
    pub stand_off_m: f64,
    /// From the junction centre to a store's estimated position along its branch, m.
    pub store_offset_m: f64,
    /// Two instances of one store type estimated this close are one store, m.
    pub same_store_m: f64,
    /// The assumed length of an undriven edge before any edge is measured, m.
    pub default_edge_m: f64,
    /// Added to any cost that goes through an undriven branch, m.
    pub unknown_penalty_m: f64,
    /// What one store visit costs beyond its corridor metres, as metres
    /// (entry, shelf scan, backing out: about 40 s at the tag-approach
    /// pace). A store that saves no later visit costs this much more.
    pub visit_cost_m: f64,
    /// An untried branch whose next junction (one median edge on) lies
    /// this close to a mapped junction's centre leads to known ground: it
    /// costs one median edge more, m.
    pub known_junction_m: f64,
    /// Two records whose junction centres lie this close are one junction
    /// approached from different sides: a branch driven from one, leaving
    /// in the same world direction, is driven for the other too, m.
    pub same_junction_m: f64,
}

impl Default for GraphParams {
    fn default() -> Self {
        GraphParams {
            fail_penalty_m: 8.0,
            max_failures: 1,
            revisit_penalty_m: 4.0,
            stand_off_m: crate::history::RECORD_STAND_OFF_M,
            store_offset_m: 1.0,
            same_store_m: 0.6,
            default_edge_m: 2.5,
            unknown_penalty_m: 1.0,
            visit_cost_m: 6.0,
            known_junction_m: 1.0,
            same_junction_m: crate::history::SAME_PLACE_M,
        }
    }
}

/// What a plan is heading for.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum GoalKind {
    /// Enter this store instance.
    Store {
        junction: String,
        direction: Direction,
        store: StoreType,
    },
    /// Go to the pickup point this way.
    Pickup {
        junction: String,
        direction: Direction,
    },
    /// Try this untried branch.
    Frontier {
        junction: String,
        direction: Direction,
    },
}

impl GoalKind {
    fn junction(&self) -> &str {
        match self {
            GoalKind::Store { junction, .. }
            | GoalKind::Pickup { junction, .. }
            | GoalKind::Frontier { junction, .. } => junction,
        }
    }

    fn direction(&self) -> Direction {
        match self {
            GoalKind::Store { direction, .. }
            | GoalKind::Pickup { direction, .. }
            | GoalKind::Frontier { direction, .. } => *direction,
        }
    }

    fn describe(&self) -> String {
        match self {
            GoalKind::Store {
                junction,
                direction,
                store,
            } => format!("store ({junction}, {direction}, {store})"),
            GoalKind::Pickup {
                junction,
                direction,
            } => format!("pickup ({junction}, {direction})"),
            GoalKind::Frontier {
                junction,
                direction,
            } => format!("untried branch ({junction}, {direction})"),
        }
    }
}

/// One step of a path: at `junction`, take `direction`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanStep {
    pub junction: String,
    pub direction: Direction,
    /// The measured length of that edge, m (`None`: an undriven branch).
    pub distance_m: Option<f64>,
}

/// The graph policy's plan at one junction.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Plan {
    pub goal: GoalKind,
    /// From the current junction to the goal's junction (empty: it is here),
    /// then, for an estimated cost, the frontier step.
    pub path: Vec<PlanStep>,
    /// Path length (+ penalties), m.
    pub cost_m: f64,
    /// The cost goes through an undriven branch (an estimate).
    pub estimated: bool,
    /// The goal's score for the remaining order (0 for pickup and frontiers).
    pub score: f64,
    /// How many goals were costed.
    pub candidates: usize,
    /// The action the plan implies here.
    pub action: NextAction,
    /// Why, in words (the decision's reason).
    pub why: String,
}

/// The graph policy (module docs). Holds the topological map it plans on.
#[derive(Clone, Debug, Default)]
pub struct GraphPolicy {
    pub topo: TopoMap,
    pub weights: WeightTable,
    pub params: GraphParams,
}

struct Candidate {
    goal: GoalKind,
    cost: f64,
    /// For a cost through an undriven branch: that branch (record, direction).
    via: Option<(String, Direction)>,
    score: f64,
    /// Store visits saved (stores only; 0 otherwise).
    gain: u32,
    /// A store whose shelf a visit from another record looked over
    /// completely (the last resort, [`GraphPolicy::store_candidates`]).
    exhausted: bool,
    here: bool,
    map_index: usize,
}

struct Costs {
    g: DiGraph<String, (f64, Direction)>,
    index: HashMap<String, NodeIndex>,
    cur: NodeIndex,
    dist: HashMap<NodeIndex, f64>,
    edge_len: f64,
    /// Per record, its branches driven: its own edges and those driven
    /// from another record of the same junction ([`GraphPolicy::transferred`]).
    driven: HashMap<String, Vec<Direction>>,
}

/// The most store visits [`visits_needed`] counts (an order needing more
/// is "at least this many").
pub const MAX_VISITS: u32 = 8;

/// What one visit of `store` is expected to supply of `item` when `want`
/// are wanted: the weight table read as a stock prior (weight >= 1: all of
/// it; a partial weight: one unit; 0: none).
pub fn expected_supply(weights: &WeightTable, store: StoreType, item: Item, want: u32) -> u32 {
    let w = weights.weight(store, item);
    if w >= 1.0 {
        want
    } else if w > 0.0 {
        want.min(1)
    } else {
        0
    }
}

fn remaining_after(weights: &WeightTable, store: StoreType, rem: [u32; 4]) -> [u32; 4] {
    let mut out = rem;
    for (k, &i) in Item::ALL.iter().enumerate() {
        out[k] -= expected_supply(weights, store, i, rem[k]);
    }
    out
}

/// The fewest visits of stores of `types` ([`expected_supply`] each) that
/// complete `rem` (counts in [`Item::ALL`] order), at most [`MAX_VISITS`].
pub fn visits_needed(weights: &WeightTable, types: &[StoreType], rem: [u32; 4]) -> u32 {
    let mut level = vec![rem];
    let mut seen = std::collections::HashSet::from([rem]);
    for depth in 0..MAX_VISITS {
        if level.iter().any(|r| r.iter().all(|&n| n == 0)) {
            return depth;
        }
        let mut next = Vec::new();
        for r in &level {
            for &s in types {
                let after = remaining_after(weights, s, *r);
                if after != *r && seen.insert(after) {
                    next.push(after);
                }
            }
        }
        if next.is_empty() {
            return MAX_VISITS;
        }
        level = next;
    }
    MAX_VISITS
}

/// Store visits saved by visiting `store` now, with stores of `types`
/// available: [`visits_needed`] before minus after (0: the order needs as
/// many visits afterwards).
pub fn visit_gain(
    weights: &WeightTable,
    types: &[StoreType],
    store: StoreType,
    order: &crate::domain::Order,
) -> u32 {
    let rem: [u32; 4] = std::array::from_fn(|k| order.get(Item::ALL[k]));
    let after = remaining_after(weights, store, rem);
    if after == rem {
        return 0;
    }
    visits_needed(weights, types, rem).saturating_sub(visits_needed(weights, types, after))
}

/// Whether a visit of `store` leaves some of the wanted items it sells
/// still wanted ([`expected_supply`] short of the order): a store of a type
/// that supplies them all is needed anyway.
pub fn leaves_own_items(
    weights: &WeightTable,
    store: StoreType,
    order: &crate::domain::Order,
) -> bool {
    Item::ALL.iter().any(|&i| {
        let want = order.get(i);
        want > 0
            && weights.weight(store, i) > 0.0
            && expected_supply(weights, store, i, want) < want
    })
}

/// The store types a plan may count on: those the map signs somewhere,
/// and every type that fully supplies some item (the weight table's
/// dedicated stores, which every order's items have). A generalist seen
/// nowhere yet is not counted on.
fn plannable_types(
    weights: &WeightTable,
    map: &crate::semantic_map::SemanticMap,
    here: &JunctionRecord,
) -> Vec<StoreType> {
    StoreType::ALL
        .iter()
        .copied()
        .filter(|&s| {
            Item::ALL.iter().any(|&i| weights.weight(s, i) >= 1.0)
                || std::iter::once(here)
                    .chain(map.junctions.iter())
                    .any(|j| j.pairs().iter().any(|&(_, p)| p == Poi::Store(s)))
        })
        .collect()
}

fn pref_rank(d: Direction) -> usize {
    PREFERENCE.iter().position(|&p| p == d).unwrap_or(3)
}

impl GraphPolicy {
    /// A graph policy planning on `topo`.
    pub fn new(topo: TopoMap) -> Self {
        GraphPolicy {
            topo,
            ..GraphPolicy::default()
        }
    }

    /// The junction's centre: the stand-off ahead of where it was mapped.
    fn centre(&self, pose: RobotPose2d) -> (f64, f64) {
        let c = pose.ahead(pose.yaw, self.params.stand_off_m);
        (c.x, c.y)
    }

    /// The point `dist` beyond the centre of `r` along its branch `d`.
    fn beyond(&self, r: &JunctionRecord, d: Direction, dist: f64) -> (f64, f64) {
        let (x, y) = self.centre(r.robot_pose_2d);
        let heading = branch_heading(r.robot_pose_2d.yaw, d);
        let centre = RobotPose2d {
            x,
            y,
            z: 0.0,
            yaw: heading,
        };
        let p = centre.ahead(heading, dist);
        (p.x, p.y)
    }

    /// Where the store behind `(record, d)` probably is.
    fn store_estimate(&self, r: &JunctionRecord, d: Direction) -> (f64, f64) {
        self.beyond(r, d, self.params.store_offset_m)
    }

    /// An edge driven from another record of the same junction as `r`
    /// (centres within [`GraphParams::same_junction_m`]) leaving in the
    /// world direction of `r`'s branch `d` (within 30°): the corridor is
    /// the same whichever side the robot came from.
    fn transferred(&self, r: &JunctionRecord, d: Direction) -> Option<&crate::topo_map::TopoEdge> {
        let (cx, cy) = self.centre(r.robot_pose_2d);
        let heading = branch_heading(r.robot_pose_2d.yaw, d);
        self.topo
            .edges
            .iter()
            .filter(|e| e.from != r.name)
            .filter(|e| {
                self.topo.nodes.get(&e.from).is_some_and(|q| {
                    let (qx, qy) = self.centre(q.pose);
                    (qx - cx).hypot(qy - cy) <= self.params.same_junction_m
                        && crate::semantic_map::wrap_angle(
                            branch_heading(q.pose.yaw, e.direction) - heading,
                        )
                        .abs()
                            < std::f64::consts::FRAC_PI_6
                })
            })
            .min_by(|a, b| a.distance_m.total_cmp(&b.distance_m))
    }

    fn costs(&self, input: &DecisionInput) -> Costs {
        let mut g: DiGraph<String, (f64, Direction)> = DiGraph::new();
        let mut index: HashMap<String, NodeIndex> = HashMap::new();
        let names = std::iter::once(input.junction.name.clone())
            .chain(input.map.junctions.iter().map(|j| j.name.clone()))
            .chain(self.topo.nodes.keys().cloned());
        for n in names {
            index
                .entry(n.clone())
                .or_insert_with(|| g.add_node(n.clone()));
        }
        let mut lens = Vec::new();
        for e in &self.topo.edges {
            if let (Some(&a), Some(&b)) = (index.get(&e.from), index.get(&e.to)) {
                g.add_edge(a, b, (e.distance_m, e.direction));
                lens.push(e.distance_m);
            }
        }
        // Each record's driven branches, with the edges of those driven
        // only from another side of the same junction.
        let mut driven: HashMap<String, Vec<Direction>> = HashMap::new();
        for (_, r) in Self::records(input) {
            for d in r.directions() {
                if self.topo.edge(&r.name, d).is_none() {
                    let Some(e) = self.transferred(r, d) else {
                        continue;
                    };
                    if let (Some(&a), Some(&b)) = (index.get(&r.name), index.get(&e.to)) {
                        g.add_edge(a, b, (e.distance_m, d));
                    }
                }
                driven.entry(r.name.clone()).or_default().push(d);
            }
        }
        lens.sort_by(f64::total_cmp);
        let edge_len = lens
            .get(lens.len() / 2)
            .copied()
            .unwrap_or(self.params.default_edge_m);
        let cur = index[&input.junction.name];
        let dist: HashMap<NodeIndex, f64> = dijkstra(&g, cur, None, |e| e.weight().0)
            .into_iter()
            .collect();
        Costs {
            g,
            index,
            cur,
            dist,
            edge_len,
            driven,
        }
    }

    fn records(input: &DecisionInput) -> Vec<(usize, &JunctionRecord)> {
        let others = input
            .map
            .junctions
            .iter()
            .filter(|j| j.name != input.junction.name)
            .enumerate()
            .map(|(i, j)| (i + 1, j));
        std::iter::once((0, &input.junction))
            .chain(others)
            .collect()
    }

    /// Untried branches of every record, as (record, direction).
    fn frontiers<'a>(
        input: &'a DecisionInput,
        c: &Costs,
    ) -> Vec<(usize, &'a JunctionRecord, Direction)> {
        let mut out = Vec::new();
        for (i, r) in Self::records(input) {
            for d in r.directions() {
                if !c.driven.get(&r.name).is_some_and(|v| v.contains(&d)) {
                    out.push((i, r, d));
                }
            }
        }
        out
    }

    /// The cost of reaching record `target`: driven path, else through the
    /// best frontier (an estimate).
    fn reach(
        &self,
        input: &DecisionInput,
        c: &Costs,
        target: &JunctionRecord,
        shopping: bool,
    ) -> Option<(f64, Option<(String, Direction)>)> {
        if let Some(&t) = c.index.get(&target.name) {
            if let Some(&d) = c.dist.get(&t) {
                return Some((d, None));
            }
        }
        let (tx, ty) = self.centre(target.robot_pose_2d);
        let mut best: Option<(f64, (String, Direction))> = None;
        for (_, r, d) in Self::frontiers(input, c) {
            if shopping && r.is_pickup_direction(d) {
                continue;
            }
            let Some(&a) = c.index.get(&r.name) else {
                continue;
            };
            let Some(&to_a) = c.dist.get(&a) else {
                continue;
            };
            let (px, py) = self.beyond(r, d, c.edge_len);
            let cost = to_a + c.edge_len + (tx - px).hypot(ty - py) + self.params.unknown_penalty_m;
            if best.as_ref().is_none_or(|b| cost < b.0) {
                best = Some((cost, (r.name.clone(), d)));
            }
        }
        best.map(|(cost, via)| (cost, Some(via)))
    }

    /// Store goals. `reentry == false`: instances never entered, failed
    /// fewer than `max_failures` times, with the penalties for the same
    /// store (by estimated position) failed or entered from another record.
    /// `reentry == true`: instances entered once whose visit collected an
    /// item that is still wanted (the shelf may hold more than was in view).
    fn store_candidates(&self, input: &DecisionInput, c: &Costs, reentry: bool) -> Vec<Candidate> {
        let records = Self::records(input);
        // Instances entered or failed, by type and estimated position.
        let mut entered: Vec<(StoreType, (f64, f64))> = Vec::new();
        let mut failed: Vec<(StoreType, (f64, f64))> = Vec::new();
        for &(_, r) in &records {
            for (d, p) in r.pairs() {
                let Poi::Store(s) = p else { continue };
                let outcome = self.topo.store(&r.name, d, s);
                let pos = self.store_estimate(r, d);
                if outcome.is_some_and(|o| o.entered > 0)
                    || (outcome.is_none() && input.facts.is_visited(&r.name, d, p))
                {
                    entered.push((s, pos));
                }
                if outcome.is_some_and(|o| o.failed > 0) {
                    failed.push((s, pos));
                }
            }
        }
        // The same store visited from another record, its whole shelf
        // looked over (`shelf_done`): it had none in sight of any item
        // wanted then, and what is wanted now was wanted then.
        let exhausted: Vec<(StoreType, (f64, f64))> = input
            .facts
            .visits
            .iter()
            .filter(|v| v.entries > 0 && !v.left_stock)
            .filter_map(|v| {
                let Poi::Store(s) = v.instance.poi else {
                    return None;
                };
                let (_, r) = records
                    .iter()
                    .find(|(_, r)| r.name == v.instance.junction)?;
                Some((s, self.store_estimate(r, v.instance.direction)))
            })
            .collect();
        let near = |list: &[(StoreType, (f64, f64))], s: StoreType, (x, y): (f64, f64)| {
            list.iter()
                .filter(|&&(ls, (lx, ly))| {
                    ls == s && (lx - x).hypot(ly - y) <= self.params.same_store_m
                })
                .count() as f64
        };
        let types = plannable_types(&self.weights, &input.map, &input.junction);
        let mut out = Vec::new();
        for &(map_index, r) in &records {
            for (d, p) in r.pairs() {
                let Poi::Store(s) = p else { continue };
                let score = self.weights.score(s, &input.order);
                if score <= 0.0 {
                    continue;
                }
                let outcome = self.topo.store(&r.name, d, s);
                if outcome.is_some_and(|o| o.failed >= self.params.max_failures) {
                    continue;
                }
                let was_entered = outcome.is_some_and(|o| o.entered > 0)
                    || (outcome.is_none() && input.facts.is_visited(&r.name, d, p));
                let penalty = if reentry {
                    let useful = outcome.is_some_and(|o| {
                        o.entered == 1
                            && Item::ALL
                                .iter()
                                .any(|&i| o.collected.get(i) > 0 && input.order.get(i) > 0)
                    });
                    if !useful {
                        continue;
                    }
                    0.0
                } else {
                    if was_entered {
                        continue;
                    }
                    let pos = self.store_estimate(r, d);
                    near(&failed, s, pos) * self.params.fail_penalty_m
                        + near(&entered, s, pos) * self.params.revisit_penalty_m
                };
                let Some((cost, via)) = self.reach(input, c, r, true) else {
                    continue;
                };
                let gain = visit_gain(&self.weights, &types, s, &input.order);
                out.push(Candidate {
                    goal: GoalKind::Store {
                        junction: r.name.clone(),
                        direction: d,
                        store: s,
                    },
                    cost: cost
                        + penalty
                        + if gain == 0 {
                            self.params.visit_cost_m
                        } else {
                            0.0
                        },
                    via,
                    score,
                    gain,
                    exhausted: near(&exhausted, s, self.store_estimate(r, d)) > 0.0,
                    here: map_index == 0,
                    map_index,
                });
            }
        }
        out
    }

    fn pickup_candidates(&self, input: &DecisionInput, c: &Costs) -> Vec<Candidate> {
        let mut out = Vec::new();
        for (map_index, r) in Self::records(input) {
            for d in r.directions() {
                if !r.is_pickup_direction(d) {
                    continue;
                }
                let Some((cost, via)) = self.reach(input, c, r, false) else {
                    continue;
                };
                out.push(Candidate {
                    goal: GoalKind::Pickup {
                        junction: r.name.clone(),
                        direction: d,
                    },
                    cost,
                    via,
                    score: 0.0,
                    gain: 0,
                    exhausted: false,
                    here: map_index == 0,
                    map_index,
                });
            }
        }
        out
    }

    /// Untried branches; while shopping, `to_pickup` selects those signed
    /// `pickup` (the last resort) or the others.
    fn frontier_candidates(
        &self,
        input: &DecisionInput,
        c: &Costs,
        shopping: bool,
        to_pickup: bool,
    ) -> Vec<Candidate> {
        let mut out = Vec::new();
        let records = Self::records(input);
        for (map_index, r, d) in Self::frontiers(input, c) {
            let Some(&a) = c.index.get(&r.name) else {
                continue;
            };
            let Some(&cost) = c.dist.get(&a) else {
                continue;
            };
            if shopping && r.is_pickup_direction(d) != to_pickup {
                continue;
            }
            // A branch whose next junction (one median edge on) is mapped
            // already, seen from another side, mostly drives known ground.
            let (nx, ny) = self.beyond(r, d, c.edge_len);
            let known = records.iter().any(|(_, o)| {
                let (ox, oy) = self.centre(o.robot_pose_2d);
                (ox - nx).hypot(oy - ny) <= self.params.known_junction_m
            });
            out.push(Candidate {
                goal: GoalKind::Frontier {
                    junction: r.name.clone(),
                    direction: d,
                },
                cost: cost + if known { c.edge_len } else { 0.0 },
                via: None,
                score: 0.0,
                gain: 0,
                exhausted: false,
                here: map_index == 0,
                map_index,
            });
        }
        out
    }

    /// The path of driven edges from the current record to `target`.
    fn path_to(&self, c: &Costs, target: &str) -> Option<Vec<PlanStep>> {
        let &t = c.index.get(target)?;
        let (_, nodes) = astar(&c.g, c.cur, |n| n == t, |e| e.weight().0, |_| 0.0)?;
        let mut steps = Vec::new();
        for w in nodes.windows(2) {
            let e =
                c.g.edges_connecting(w[0], w[1])
                    .min_by(|a, b| a.weight().0.total_cmp(&b.weight().0))?;
            steps.push(PlanStep {
                junction: c.g[w[0]].clone(),
                direction: e.weight().1,
                distance_m: Some(e.weight().0),
            });
        }
        Some(steps)
    }

    fn best(mut v: Vec<Candidate>) -> Option<(Candidate, usize)> {
        let n = v.len();
        v.sort_by(|a, b| {
            a.cost
                .total_cmp(&b.cost)
                .then(b.gain.cmp(&a.gain))
                .then(b.score.total_cmp(&a.score))
                .then(b.here.cmp(&a.here))
                .then(pref_rank(a.goal.direction()).cmp(&pref_rank(b.goal.direction())))
                .then(a.map_index.cmp(&b.map_index))
        });
        v.into_iter().next().map(|c| (c, n))
    }

    /// The tiers of goals, first non-empty wins: goals proper, then
    /// exploration, then (shopping) re-entering a store that had some of
    /// it, then branches to pickup. Each: rule, context, candidates.
    fn tiers(
        &self,
        input: &DecisionInput,
        c: &Costs,
    ) -> Vec<(&'static str, String, Vec<Candidate>)> {
        let shopping = !input.order.is_complete();
        let remaining = input.order.summary();
        if shopping {
            let (exhausted, mut stores): (Vec<Candidate>, Vec<Candidate>) = self
                .store_candidates(input, c, false)
                .into_iter()
                .partition(|c| c.exhausted);
            let untried_here = Self::frontiers(input, c)
                .iter()
                .any(|&(i, r, d)| i == 0 && !r.is_pickup_direction(d));
            let partial = |c: &Candidate| match &c.goal {
                GoalKind::Store { store, .. } => {
                    c.gain == 0 && leaves_own_items(&self.weights, *store, &input.order)
                }
                _ => false,
            };
            // Defer only when every known store is such a partial one and
            // one of them is here: exploring this junction's untried branch
            // is the one-step look-ahead (going to another partial store
            // instead would only defer there again).
            let defer = untried_here
                && !stores.is_empty()
                && stores.iter().all(partial)
                && stores.iter().any(|c| c.here);
            let deferred = if defer {
                std::mem::take(&mut stores)
            } else {
                Vec::new()
            };
            let store_context = format!("the remaining {remaining}");
            let explore_context = if deferred.is_empty() {
                format!("no known store can still supply the remaining {remaining}")
            } else {
                format!(
                    "the known store(s) for the remaining {remaining} ({}) would save no later visit and leave some of their items wanted; explore the untried branch here first (the next board may sign a store that saves the visit)",
                    deferred
                        .iter()
                        .map(|c| c.goal.describe())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            };
            vec![
                ("graph-store", store_context, stores),
                (
                    "graph-explore",
                    explore_context,
                    self.frontier_candidates(input, c, true, false),
                ),
                (
                    "graph-store",
                    format!("nothing better is known for the remaining {remaining}"),
                    deferred,
                ),
                (
                    "graph-reenter",
                    format!(
                        "no known store or untried branch is left for the remaining {remaining}; a store entered once had some"
                    ),
                    self.store_candidates(input, c, true),
                ),
                (
                    "graph-explore",
                    format!(
                        "nothing else is left for the remaining {remaining}: a branch signed pickup"
                    ),
                    self.frontier_candidates(input, c, true, true),
                ),
                (
                    "graph-store",
                    format!(
                        "nothing else is left for the remaining {remaining}: a store whose shelf was looked over from another side"
                    ),
                    exhausted,
                ),
            ]
        } else {
            vec![
                (
                    "graph-pickup",
                    "every item is collected".to_string(),
                    self.pickup_candidates(input, c),
                ),
                (
                    "graph-explore",
                    "every item is collected but no pickup point is known".to_string(),
                    self.frontier_candidates(input, c, false, false),
                ),
            ]
        }
    }

    /// The plan's route as text: `junction_1 -left-> junction_4`, ending in
    /// `?` through an untried branch.
    fn route_text(path: &[PlanStep], frontier: bool, goal_junction: &str) -> String {
        if path.is_empty() {
            return "it is here".to_string();
        }
        let mut s = String::new();
        for st in path {
            s.push_str(&format!("{} -{}-> ", st.junction, st.direction));
        }
        if frontier {
            s.push('?');
        } else {
            s.push_str(goal_junction);
        }
        s
    }

    /// The plan at `input.junction`; `None` when there is nothing to plan
    /// on (no goal and no reachable frontier).
    pub fn plan(&self, input: &DecisionInput) -> Result<Option<Plan>, PolicyError> {
        let j = &input.junction;
        if j.directions().is_empty() {
            return Err(PolicyError::NoPairs {
                junction: j.name.clone(),
            });
        }
        let c = self.costs(input);
        let mut found = None;
        for (rule, context, cands) in self.tiers(input, &c) {
            if let Some((cand, n)) = Self::best(cands) {
                found = Some((cand, n, rule, context));
                break;
            }
        }
        let Some((chosen, n, rule, context)) = found else {
            return Ok(None);
        };
        let goal_junction = chosen.goal.junction().to_string();
        // The junction the driven path leads to: the goal's, or the frontier's.
        let (path_end, frontier) = match &chosen.via {
            Some((r, d)) => (r.clone(), Some(*d)),
            None => (goal_junction.clone(), None),
        };
        let mut path = if path_end == j.name {
            Vec::new()
        } else {
            self.path_to(&c, &path_end).unwrap_or_default()
        };
        if let Some(d) = frontier {
            path.push(PlanStep {
                junction: path_end.clone(),
                direction: d,
                distance_m: None,
            });
        }
        let action = match path.first() {
            Some(step) => NextAction::new(step.direction, Target::Continue),
            None => {
                let d = chosen.goal.direction();
                match &chosen.goal {
                    GoalKind::Store { store, .. } => NextAction::new(d, Target::Store(*store)),
                    GoalKind::Pickup { .. } => NextAction::new(d, Target::Pickup),
                    GoalKind::Frontier { .. } => NextAction::new(d, Target::Continue),
                }
            }
        };
        let route = Self::route_text(&path, frontier.is_some(), &goal_junction);
        let how = if chosen.estimated() {
            format!(
                "an estimated {:.1} m through the untried branch (the goal has no driven path yet)",
                chosen.cost
            )
        } else {
            format!("{:.1} m driven-edge cost", chosen.cost)
        };
        let score = if chosen.score > 0.0 {
            format!(", score {}", chosen.score)
        } else {
            String::new()
        };
        let why = format!(
            "[{rule}] {context}: the cheapest of {n} goal(s) is {}{score}, {how}; path: {route}; take {}",
            chosen.goal.describe(),
            action,
        );
        Ok(Some(Plan {
            goal: chosen.goal.clone(),
            path,
            cost_m: chosen.cost,
            estimated: chosen.estimated(),
            score: chosen.score,
            candidates: n,
            action,
            why,
        }))
    }
}

impl Candidate {
    fn estimated(&self) -> bool {
        self.via.is_some()
    }
}

impl Policy for GraphPolicy {
    fn name(&self) -> &str {
        "graph"
    }

    fn decide(&mut self, input: &DecisionInput) -> Result<Decision, PolicyError> {
        let why = match self.plan(input)? {
            Some(p) => match validate(&p.action, &input.junction, &input.order) {
                Ok(()) => return Ok(Decision::new(p.action, p.why)),
                // A topological map from another run may name a branch this
                // record does not sign.
                Err(e) => format!("the plan's action {} is not valid here ({e})", p.action),
            },
            None => "no goal and no untried branch reachable on the topological map".to_string(),
        };
        let mut rule = RulePolicy {
            weights: self.weights.clone(),
        };
        let r = rule.decide(input)?;
        Ok(Decision::new(
            r.action,
            format!("[graph-fallback] {why}; rule policy: {}", r.reason),
        ))
    }
}
