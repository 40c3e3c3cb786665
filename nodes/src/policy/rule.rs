//! The `rule` policy: the paper's Algorithm 4 ("LLM navigation rule"),
//! evaluated deterministically.
//!
//! The original system prompt is not public; these rules are canopy's
//! statement of Algorithm 4 and of the paper's section "Navigation policy
//! over the semantic map". Every decision's reason starts with the name of
//! the rule that fired, in brackets.
//!
//! # Inputs
//! - **Store instances**: every `(junction, direction, store)` triple of the
//!   semantic map; the current junction's pairs are taken from the input's
//!   junction record.
//! - **Visited instances** and **tried branches**: from [`HistoryFacts`]
//!   (an instance is visited once a decision chose to enter it or an entry
//!   was attempted; a branch is tried once a decision took it).
//! - **Weights** (item–store table, [`WeightTable::default`]):
//!   hamburger_store: hamburger 1; cafe: iced_coffee 1, hot_coffee 1;
//!   pharmacy: medicine 1; convenience_store: every item 0.5.
//!   score(store) = Σ weight(store, item) × remaining(item).
//! - **Reference pose**: the robot's pose if given, else the junction's
//!   recorded pose; its yaw is the current heading.
//!
//! # Rules, in order
//! When every count is zero (shopping finished):
//! 1. `pickup-here`: a direction here is signed `pickup` → `<dir>---pickup`
//!    (several: straight > left > right).
//! 2. `head-to-pickup`: otherwise the nearest other junction with a pickup
//!    pair is the target; the **heading rule** gives a direction; if it
//!    exists here → `<dir>---continue`.
//! 3. otherwise the homeward search: an untried branch here
//!    (`explore-untried`); every branch here tried → `explore-frontier`:
//!    the nearest other mapped junction (by distance from the reference
//!    pose; ties in map order) with a signed branch its record never took,
//!    reached with the heading rule, if that direction exists here; else
//!    rules 6–7. Rotating through branches already driven (rule 7) re-drives
//!    the same loops while untried branches wait elsewhere; the progress
//!    watchdog takes over from `explore-frontier` too.
//!
//! While items remain (shopping):
//! 4. `enter-here` / the argmax: among unvisited instances with score > 0,
//!    take the highest score; ties go (a) to an instance at the current
//!    junction, (b) then to the junction nearest the reference pose,
//!    (c) then by direction straight > left > right, (d) then map order.
//!    If it is at the current junction → `<dir>---<store>`.
//! 5. `head-to-store`: otherwise head toward its junction with the heading
//!    rule → `<dir>---continue`, if that direction exists here and is not a
//!    pickup direction (pickup avoidance; see below).
//! 6. `explore-untried`: otherwise (no useful store known, or no branch
//!    toward it) an untried branch of this junction, straight > left > right.
//! 7. `explore-least-recent`: every branch tried → the one taken least
//!    recently (ties straight > left > right), so repeated visits rotate
//!    through the branches instead of looping on one.
//! 8. `pickup-only`: while shopping, directions signed `pickup` are avoided
//!    in rules 5–7 whenever another direction exists; if pickup directions are
//!    all there is, go through one with `continue` (never `pickup` while
//!    shopping). Avoidance lapses while the progress watchdog is tripped
//!    (below): a store on the zone's corridor, or a junction reached only
//!    through it, is otherwise never found.
//!
//! A visited instance is entered again only when its latest visit left
//! wanted stock behind (the grasp leaf was cut short or gave up on wanted
//! items it saw: [`HistoryFacts::may_revisit`]), at most
//! [`crate::history::MAX_VISITS_PER_INSTANCE`] times, and only when no
//! unvisited useful instance is known (rule 4 ranks unvisited first). A
//! visit that scanned the whole shelf collected every wanted object there.
//!
//! **Progress watchdog**: after [`crate::history::WATCHDOG_DECISIONS`]
//! decisions with no new junction (a new place: a known junction
//! approached from another side is a new record, not progress), no store
//! entered and no item grasped,
//! rules 2, 3 (`explore-frontier`) and 5 (heading toward a target, which
//! can circle a block when the bearing keeps pointing across it) give way
//! to `watchdog`: the branch here taken least often, then least recently,
//! pickup directions included. While it is tripped, rules 6–7 include
//! pickup directions too. Rules 1 and 4 (pickup or a store right here)
//! still come first; the reason, recorded in the history, starts with
//! `[watchdog]`.
//!
//! **Heading rule**: bearing β from the reference pose to the target
//! junction's pose; Δ = wrap(β − heading). |Δ| ≤ π/6 → straight,
//! Δ > π/6 → left, Δ < −π/6 → right. When the target record lies within
//! 0.3 m of the reference pose (the same junction mapped from another
//! heading), the bearing is instead the world direction of the target's
//! branch: target yaw + that branch's turn angle.
//!
//! A junction with no pairs at all gives [`PolicyError::NoPairs`]; the
//! caller falls back. Every returned action passes [`validate`].

use super::{validate, Decision, DecisionInput, Policy, PolicyError};
use crate::domain::{Direction, Item, NextAction, Order, Poi, StoreType, Target};
use crate::history::HistoryFacts;
use crate::semantic_map::{wrap_angle, JunctionRecord, MERGE_DIST_M};
use canopy_port::Pose2D;
use std::f64::consts::FRAC_PI_6;

/// Direction preference for ties and exploration: straight > left > right.
pub const PREFERENCE: [Direction; 3] = [Direction::Straight, Direction::Left, Direction::Right];

fn pref_rank(d: Direction) -> usize {
    PREFERENCE
        .iter()
        .position(|&p| p == d)
        .unwrap_or(PREFERENCE.len())
}

/// How useful each store type is for each item.
#[derive(Clone, Debug, PartialEq)]
pub struct WeightTable {
    /// `weights[store][item]`, indexed by `StoreType::ALL` and `Item::ALL` order.
    pub weights: [[f64; 4]; 4],
}

impl Default for WeightTable {
    fn default() -> Self {
        let mut w = [[0.0; 4]; 4];
        for (si, s) in StoreType::ALL.iter().enumerate() {
            for (ii, i) in Item::ALL.iter().enumerate() {
                w[si][ii] = match (s, i) {
                    (StoreType::HamburgerStore, Item::Hamburger) => 1.0,
                    (StoreType::Cafe, Item::IcedCoffee | Item::HotCoffee) => 1.0,
                    (StoreType::Pharmacy, Item::Medicine) => 1.0,
                    (StoreType::ConvenienceStore, _) => 0.5,
                    _ => 0.0,
                };
            }
        }
        WeightTable { weights: w }
    }
}

impl WeightTable {
    pub fn weight(&self, store: StoreType, item: Item) -> f64 {
        let si = StoreType::ALL.iter().position(|&s| s == store).unwrap_or(0);
        let ii = Item::ALL.iter().position(|&i| i == item).unwrap_or(0);
        self.weights[si][ii]
    }

    /// Σ weight × remaining count.
    pub fn score(&self, store: StoreType, order: &Order) -> f64 {
        Item::ALL
            .iter()
            .map(|&i| self.weight(store, i) * f64::from(order.get(i)))
            .sum()
    }
}

/// The deterministic Algorithm 4 policy (rules in the module docs).
#[derive(Clone, Debug, Default)]
pub struct RulePolicy {
    pub weights: WeightTable,
}

/// The direction the heading rule gives for a relative bearing Δ.
pub fn heading_direction(delta: f64) -> Direction {
    let d = wrap_angle(delta);
    if d.abs() <= FRAC_PI_6 {
        Direction::Straight
    } else if d > 0.0 {
        Direction::Left
    } else {
        Direction::Right
    }
}

/// Δ from the reference pose toward `target` (see the heading rule); for a
/// co-located record, toward its branch `via` (if given).
pub fn relative_bearing(from: Pose2D, target: &JunctionRecord, via: Option<Direction>) -> f64 {
    let t = target.pose();
    let (dx, dy) = (t.x - from.x, t.y - from.y);
    let world = if dx.hypot(dy) > MERGE_DIST_M {
        dy.atan2(dx)
    } else {
        t.yaw + via.map_or(0.0, Direction::turn_angle)
    };
    wrap_angle(world - from.yaw)
}

struct Candidate<'a> {
    junction: &'a JunctionRecord,
    direction: Direction,
    store: StoreType,
    score: f64,
    here: bool,
    dist: f64,
    map_index: usize,
    /// Visited before; its latest visit left wanted stock behind.
    revisit: bool,
}

fn dist(a: Pose2D, b: Pose2D) -> f64 {
    (a.x - b.x).hypot(a.y - b.y)
}

impl RulePolicy {
    fn candidates<'a>(&self, input: &'a DecisionInput) -> Vec<Candidate<'a>> {
        let here = &input.junction;
        let from = input.reference_pose();
        let mut out = Vec::new();
        // The current junction first (its record in the input is authoritative),
        // then every other junction of the map.
        let others = input
            .map
            .junctions
            .iter()
            .filter(|j| j.name != here.name)
            .enumerate()
            .map(|(i, j)| (i + 1, j));
        for (map_index, j) in std::iter::once((0, here)).chain(others) {
            for (d, p) in j.pairs() {
                let Poi::Store(s) = p else { continue };
                let score = self.weights.score(s, &input.order);
                let visited = input.facts.is_visited(&j.name, d, p);
                if score <= 0.0 || visited && !input.facts.may_revisit(&j.name, d, p) {
                    continue;
                }
                out.push(Candidate {
                    junction: j,
                    direction: d,
                    store: s,
                    score,
                    here: map_index == 0,
                    dist: dist(from, j.pose()),
                    map_index,
                    revisit: visited,
                });
            }
        }
        out
    }

    fn best<'a>(&self, input: &'a DecisionInput) -> Option<Candidate<'a>> {
        let mut c = self.candidates(input);
        c.sort_by(|a, b| {
            a.revisit
                .cmp(&b.revisit)
                .then(b.score.total_cmp(&a.score))
                .then(b.here.cmp(&a.here))
                .then(a.dist.total_cmp(&b.dist))
                .then(pref_rank(a.direction).cmp(&pref_rank(b.direction)))
                .then(a.map_index.cmp(&b.map_index))
        });
        c.into_iter().next()
    }
}

/// Whether pickup directions are avoided: while shopping, until the progress
/// watchdog trips. Avoidance keeps the robot out of the zone's corridor while
/// items remain, but a store on that corridor, or a junction reached only
/// through it, is then never found: after [`crate::history::WATCHDOG_DECISIONS`]
/// decisions without progress the rotation through the other branches has
/// shown it leads nowhere new.
fn avoid_pickup(facts: &HistoryFacts, shopping: bool) -> bool {
    shopping && !facts.stalled()
}

/// Directions here allowed for moving on: while pickup is avoided, pickup
/// directions are dropped if anything else exists.
fn movable(j: &JunctionRecord, avoid_pickup: bool) -> Vec<Direction> {
    let dirs = j.directions();
    if !avoid_pickup {
        return dirs;
    }
    let non_pickup: Vec<Direction> = dirs
        .iter()
        .copied()
        .filter(|&d| !j.is_pickup_direction(d))
        .collect();
    if non_pickup.is_empty() {
        dirs
    } else {
        non_pickup
    }
}

fn by_preference(mut v: Vec<Direction>) -> Vec<Direction> {
    v.sort_by_key(|&d| pref_rank(d));
    v
}

/// The progress watchdog: the branch here taken least often (then least
/// recently, then straight > left > right), pickup directions included
/// ([`avoid_pickup`]). Heading greedily toward a target can circle a block forever;
/// the least-taken branch always leads somewhere not yet driven through.
fn watchdog(j: &JunctionRecord, facts: &HistoryFacts, why: &str) -> Decision {
    let allowed = by_preference(j.directions());
    let d = allowed
        .iter()
        .copied()
        .min_by_key(|&d| {
            let b = facts.tried(&j.name, d);
            (
                b.map_or(0, |b| b.times),
                b.map_or(0, |b| b.last_seq),
                pref_rank(d),
            )
        })
        .unwrap_or(Direction::Straight);
    Decision::new(
        NextAction::new(d, Target::Continue),
        format!(
            "[watchdog] {} decisions without a new junction, store or item ({why}); take {d}, the branch taken least often here",
            facts.decisions_without_progress()
        ),
    )
}

/// The mapped junction nearest `from` (other than the current one) with a
/// signed branch its record never took: `(record, branch, distance)`; ties
/// in map order. A record of the same junction from another heading counts
/// (its untried branch is then a world direction from here).
fn nearest_frontier(
    input: &DecisionInput,
    from: Pose2D,
) -> Option<(&JunctionRecord, Direction, f64)> {
    input
        .map
        .junctions
        .iter()
        .filter(|o| o.name != input.junction.name)
        .filter_map(|o| {
            by_preference(o.directions())
                .into_iter()
                .find(|&d| input.facts.tried(&o.name, d).is_none())
                .map(|d| (o, d, dist(from, o.pose())))
        })
        .min_by(|a, b| a.2.total_cmp(&b.2))
}

/// Rules 6–8: exploration at the current junction.
fn explore(j: &JunctionRecord, facts: &HistoryFacts, shopping: bool, why: &str) -> Decision {
    let avoid = avoid_pickup(facts, shopping);
    let allowed = by_preference(movable(j, avoid));
    let only_pickup = avoid && allowed.iter().all(|&d| j.is_pickup_direction(d));
    let untried: Vec<Direction> = allowed
        .iter()
        .copied()
        .filter(|&d| facts.tried(&j.name, d).is_none())
        .collect();
    let (d, rule, how) = if let Some(&d) = untried.first() {
        (
            d,
            "explore-untried",
            "the first untried branch (straight > left > right)",
        )
    } else {
        // `allowed` is never empty: the caller checked the junction has pairs.
        let d = allowed
            .iter()
            .copied()
            .min_by_key(|&d| {
                (
                    facts.tried(&j.name, d).map_or(0, |b| b.last_seq),
                    pref_rank(d),
                )
            })
            .unwrap_or(Direction::Straight);
        (
            d,
            "explore-least-recent",
            "every branch was tried; the one taken least recently",
        )
    };
    if only_pickup {
        return Decision::new(
            NextAction::new(d, Target::Continue),
            format!(
                "[pickup-only] {why}; only pickup directions exist here, so pass through {d} and continue ({how})"
            ),
        );
    }
    let avoided = if avoid && allowed.len() < j.directions().len() {
        "; pickup directions avoided while items remain"
    } else if shopping && !avoid && j.directions().iter().any(|&d| j.is_pickup_direction(d)) {
        "; pickup directions allowed: the progress watchdog has tripped"
    } else {
        ""
    };
    Decision::new(
        NextAction::new(d, Target::Continue),
        format!("[{rule}] {why}; take {d}: {how}{avoided}"),
    )
}

impl RulePolicy {
    fn decide_inner(&self, input: &DecisionInput) -> Result<Decision, PolicyError> {
        let j = &input.junction;
        if j.directions().is_empty() {
            return Err(PolicyError::NoPairs {
                junction: j.name.clone(),
            });
        }
        let from = input.reference_pose();
        Ok(if input.order.is_complete() {
            self.homeward(input, from)
        } else {
            self.shopping(input, from)
        })
    }

    /// Rules 1–3: every item is collected, so to the pickup point.
    fn homeward(&self, input: &DecisionInput, from: Pose2D) -> Decision {
        let j = &input.junction;
        let facts = &input.facts;
        // Rule 1.
        if let Some(&d) = by_preference(j.directions())
            .iter()
            .find(|&&d| j.is_pickup_direction(d))
        {
            return Decision::new(
                NextAction::new(d, Target::Pickup),
                format!("[pickup-here] every item is collected and {d} leads to the pickup point"),
            );
        }
        // Rule 2.
        let target = input
            .map
            .junctions
            .iter()
            .filter(|o| o.name != j.name && o.has_pickup())
            .min_by(|a, b| dist(from, a.pose()).total_cmp(&dist(from, b.pose())));
        if let Some(t) = target {
            let via = by_preference(t.directions())
                .into_iter()
                .find(|&d| t.is_pickup_direction(d));
            let delta = relative_bearing(from, t, via);
            let d = heading_direction(delta);
            if facts.stalled() {
                return watchdog(j, facts, &format!("heading for pickup at {}", t.name));
            }
            if j.directions().contains(&d) {
                return Decision::new(
                    NextAction::new(d, Target::Continue),
                    format!(
                        "[head-to-pickup] every item is collected; the nearest junction signed pickup is {} (relative bearing {:+.0}°), so head {d}",
                        t.name,
                        delta.to_degrees()
                    ),
                );
            }
            return explore(
                j,
                facts,
                false,
                &format!(
                    "every item is collected; the pickup junction {} lies {d} (relative bearing {:+.0}°) but there is no {d} branch here",
                    t.name,
                    delta.to_degrees()
                ),
            );
        }
        self.search_home(input, from)
    }

    /// Rule 3, the homeward search with no pickup point mapped: an untried
    /// branch here first (it is the nearest); else head for the nearest
    /// mapped junction that still has an untried branch (`explore-frontier`)
    /// instead of rotating through branches already driven, which re-drives
    /// the same loops; the progress watchdog takes over when that stalls.
    fn search_home(&self, input: &DecisionInput, from: Pose2D) -> Decision {
        let j = &input.junction;
        let facts = &input.facts;
        let why = "every item is collected but no pickup point is mapped yet";
        let untried_here = j
            .directions()
            .iter()
            .any(|&d| facts.tried(&j.name, d).is_none());
        if untried_here {
            return explore(j, facts, false, why);
        }
        let Some((t, via, dist_m)) = nearest_frontier(input, from) else {
            return explore(
                j,
                facts,
                false,
                &format!("{why}, and every signed branch of the map was tried"),
            );
        };
        if facts.stalled() {
            return watchdog(
                j,
                facts,
                &format!(
                    "searching for pickup toward the untried branch ({}, {via})",
                    t.name
                ),
            );
        }
        let delta = relative_bearing(from, t, Some(via));
        let d = heading_direction(delta);
        let target = format!(
            "the nearest untried branch is ({}, {via}), {dist_m:.1} m away (relative bearing {:+.0}°)",
            t.name,
            delta.to_degrees()
        );
        if j.directions().contains(&d) {
            return Decision::new(
                NextAction::new(d, Target::Continue),
                format!(
                    "[explore-frontier] {why}; every branch here was tried; {target}, so head {d}"
                ),
            );
        }
        explore(
            j,
            facts,
            false,
            &format!("{why}; {target}, but there is no {d} branch here"),
        )
    }

    /// Rules 4–5: a store for the remaining items, here or toward it.
    fn shopping(&self, input: &DecisionInput, from: Pose2D) -> Decision {
        let j = &input.junction;
        let facts = &input.facts;
        let remaining = input.order.summary();
        // Rule 4.
        let Some(best) = self.best(input) else {
            return explore(
                j,
                facts,
                true,
                &format!("no unvisited store in the map is useful for the remaining {remaining}"),
            );
        };
        let what = format!(
            "the best {} store instance for the remaining {remaining} is ({}, {}, {}) with score {}",
            if best.revisit {
                "(visited, but its last visit left wanted stock behind)"
            } else {
                "unvisited"
            },
            best.junction.name,
            best.direction,
            best.store,
            best.score
        );
        if best.here {
            return Decision::new(
                NextAction::new(best.direction, Target::Store(best.store)),
                format!("[enter-here] {what}, at this junction: enter it"),
            );
        }
        // Rule 5 (after the watchdog).
        if facts.stalled() {
            return watchdog(j, facts, &format!("heading for {}", best.junction.name));
        }
        let delta = relative_bearing(from, best.junction, Some(best.direction));
        let d = heading_direction(delta);
        let bearing = format!("relative bearing {:+.0}°", delta.to_degrees());
        if !j.directions().contains(&d) {
            return explore(
                j,
                facts,
                true,
                &format!("{what}; it lies {d} ({bearing}) but there is no {d} branch here"),
            );
        }
        if j.is_pickup_direction(d) && movable(j, true).iter().any(|&m| m != d) {
            return explore(
                j,
                facts,
                true,
                &format!("{what}; it lies {d} ({bearing}), which leads to pickup: avoided while items remain"),
            );
        }
        Decision::new(
            NextAction::new(d, Target::Continue),
            format!("[head-to-store] {what}; head {d} toward it ({bearing})"),
        )
    }
}

impl Policy for RulePolicy {
    fn name(&self) -> &str {
        "rule"
    }

    fn decide(&mut self, input: &DecisionInput) -> Result<Decision, PolicyError> {
        let d = self.decide_inner(input)?;
        validate(&d.action, &input.junction, &input.order)?;
        Ok(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heading_rule_boundaries() {
        assert_eq!(heading_direction(0.0), Direction::Straight);
        assert_eq!(heading_direction(FRAC_PI_6), Direction::Straight);
        assert_eq!(heading_direction(-FRAC_PI_6), Direction::Straight);
        assert_eq!(heading_direction(FRAC_PI_6 + 1e-6), Direction::Left);
        assert_eq!(heading_direction(-FRAC_PI_6 - 1e-6), Direction::Right);
        assert_eq!(heading_direction(3.0), Direction::Left);
        assert_eq!(heading_direction(-3.0), Direction::Right);
    }

    #[test]
    fn weight_table_scores() {
        let w = WeightTable::default();
        let o = Order::EXAMPLE; // 3, 2, 3, 1
        assert_eq!(w.score(StoreType::HamburgerStore, &o), 3.0);
        assert_eq!(w.score(StoreType::Cafe, &o), 5.0);
        assert_eq!(w.score(StoreType::Pharmacy, &o), 1.0);
        assert_eq!(w.score(StoreType::ConvenienceStore, &o), 4.5);
    }
}
