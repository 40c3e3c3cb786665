//! [`HistoryFacts`]: the bounded summary of a history that policies use.

use super::event::{Event, EventKind};
use crate::domain::{Direction, Item, NextAction, Order, Poi, Target};
use crate::semantic_map::StoreInstance;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet, VecDeque};

/// How many recent decisions [`HistoryFacts`] keeps by default.
pub const RECENT_DECISIONS: usize = 8;

/// One recent decision, oldest first in [`HistoryFacts::recent_decisions`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecentDecision {
    pub junction: String,
    pub action: NextAction,
}

/// A branch taken at a junction: how often, and when last (in decision order).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriedBranch {
    pub junction: String,
    pub direction: Direction,
    pub times: u32,
    /// Sequence number of the latest decision or entry that took it.
    pub last_seq: u64,
}

/// The bounded summary of a history that policies (and the LLM prompt) use.
///
/// Its size grows with the map (at most one entry per junction direction),
/// never with the length of the run: `recent_decisions` is a fixed-size window.
///
/// - A store instance `(junction, direction, store)` is **visited** once a
///   decision chose to enter it or a store entry names it (successful or not:
///   a store that could not be entered is not retried forever).
/// - A branch `(junction, direction)` is **tried** once a decision took it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HistoryFacts {
    pub visited_instances: BTreeSet<StoreInstance>,
    pub tried_branches: Vec<TriedBranch>,
    pub recent_decisions: VecDeque<RecentDecision>,
    pub recent_capacity: usize,
    /// Visits per junction name.
    pub junction_visits: BTreeMap<String, u32>,
    pub decisions: u32,
    pub store_entries: u32,
    pub failed_store_entries: u32,
    pub grasps_succeeded: u32,
    pub grasps_failed: u32,
    /// Items collected so far (from `Collected` events).
    pub collected: Order,
    /// The latest junction visited, if any.
    pub last_junction: Option<String>,
    /// Store visits per instance, and whether the latest left wanted
    /// stock behind (see [`HistoryFacts::may_revisit`]).
    pub visits: Vec<VisitFacts>,
    /// The instance being visited (between its entry and its end).
    current_visit: Option<StoreInstance>,
    /// `decisions` when the mission last made progress toward the order: a
    /// junction seen for the first time (a new name at a new place, more
    /// than [`SAME_PLACE_M`] from every junction seen), a store entered, an
    /// item grasped or collected, a new order received.
    pub decisions_at_progress: u32,
    /// Centres of the junctions seen (one per place, whatever the approach
    /// heading): a record of a junction approached from a new side is no
    /// new place.
    #[serde(default)]
    pub places: Vec<(f64, f64)>,
    seq: u64,
}

/// A record's junction centre lies this far ahead of its pose (where the
/// tag approach stops), m.
pub const RECORD_STAND_OFF_M: f64 = 0.45;

/// Two junction centres closer than this are one place, m.
pub const SAME_PLACE_M: f64 = 0.7;

/// Decisions without progress (no new junction, store entry or item)
/// after which the rule policy's progress watchdog takes over.
pub const WATCHDOG_DECISIONS: u32 = 16;

/// What the history says of the visits to one store instance.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct VisitFacts {
    pub instance: StoreInstance,
    /// Successful entries.
    pub entries: u32,
    /// Items the latest visit collected.
    pub collected_last: u32,
    /// The latest visit left wanted stock behind (cut short or gave up).
    pub left_stock: bool,
}

/// How many times the rule policy enters one store instance at most.
pub const MAX_VISITS_PER_INSTANCE: u32 = 3;

impl Default for HistoryFacts {
    fn default() -> Self {
        HistoryFacts::with_capacity(RECENT_DECISIONS)
    }
}

impl HistoryFacts {
    /// Empty facts keeping `recent` decisions.
    pub fn with_capacity(recent: usize) -> Self {
        HistoryFacts {
            visited_instances: BTreeSet::new(),
            tried_branches: Vec::new(),
            recent_decisions: VecDeque::new(),
            recent_capacity: recent,
            junction_visits: BTreeMap::new(),
            decisions: 0,
            store_entries: 0,
            failed_store_entries: 0,
            grasps_succeeded: 0,
            grasps_failed: 0,
            collected: Order::default(),
            last_junction: None,
            visits: Vec::new(),
            current_visit: None,
            decisions_at_progress: 0,
            places: Vec::new(),
            seq: 0,
        }
    }

    /// Facts of a whole event list.
    pub fn from_events(events: &[Event]) -> Self {
        let mut f = HistoryFacts::default();
        for e in events {
            f.apply(e);
        }
        f
    }

    fn try_branch(&mut self, junction: &str, direction: Direction) {
        self.seq += 1;
        let seq = self.seq;
        match self
            .tried_branches
            .iter_mut()
            .find(|b| b.junction == junction && b.direction == direction)
        {
            Some(b) => {
                b.times += 1;
                b.last_seq = seq;
            }
            None => self.tried_branches.push(TriedBranch {
                junction: junction.to_string(),
                direction,
                times: 1,
                last_seq: seq,
            }),
        }
    }

    /// Updates the facts with one event.
    pub fn apply(&mut self, ev: &Event) {
        match &ev.kind {
            EventKind::JunctionVisit { junction, pose, .. } => {
                let n = self.junction_visits.entry(junction.clone()).or_insert(0);
                *n += 1;
                let c = pose.ahead(pose.yaw, RECORD_STAND_OFF_M);
                let new_place = self
                    .places
                    .iter()
                    .all(|&(x, y)| (x - c.x).hypot(y - c.y) > SAME_PLACE_M);
                if new_place {
                    self.places.push((c.x, c.y));
                }
                if *n == 1 && new_place {
                    self.decisions_at_progress = self.decisions;
                }
                self.last_junction = Some(junction.clone());
            }
            EventKind::Decision {
                junction, action, ..
            } => {
                self.decisions += 1;
                self.try_branch(junction, action.direction);
                if let Target::Store(s) = action.target {
                    self.visited_instances.insert(StoreInstance {
                        junction: junction.clone(),
                        direction: action.direction,
                        poi: Poi::Store(s),
                    });
                }
                if self.recent_capacity > 0 {
                    if self.recent_decisions.len() == self.recent_capacity {
                        self.recent_decisions.pop_front();
                    }
                    self.recent_decisions.push_back(RecentDecision {
                        junction: junction.clone(),
                        action: *action,
                    });
                }
            }
            EventKind::StoreEntry {
                junction,
                direction,
                store,
                success,
                ..
            } => {
                self.store_entries += 1;
                if !success {
                    self.failed_store_entries += 1;
                }
                let inst = StoreInstance {
                    junction: junction.clone(),
                    direction: *direction,
                    poi: Poi::Store(*store),
                };
                self.visited_instances.insert(inst.clone());
                if *success {
                    self.decisions_at_progress = self.decisions;
                    let i = match self.visits.iter().position(|v| v.instance == inst) {
                        Some(i) => i,
                        None => {
                            self.visits.push(VisitFacts {
                                instance: inst.clone(),
                                entries: 0,
                                collected_last: 0,
                                left_stock: false,
                            });
                            self.visits.len() - 1
                        }
                    };
                    let v = &mut self.visits[i];
                    v.entries += 1;
                    v.collected_last = 0;
                    v.left_stock = false;
                    self.current_visit = Some(inst);
                } else {
                    self.current_visit = None;
                }
            }
            EventKind::Grasp { success, .. } => {
                if *success {
                    self.decisions_at_progress = self.decisions;
                    self.grasps_succeeded += 1;
                } else {
                    self.grasps_failed += 1;
                }
            }
            EventKind::Collected { items } => {
                if !items.is_complete() {
                    self.decisions_at_progress = self.decisions;
                }
                for i in Item::ALL {
                    let c = self.collected.get_mut(i);
                    *c = c.saturating_add(items.get(i));
                }
                let cur = self.current_visit.as_ref();
                if let Some(v) = self.visits.iter_mut().find(|v| Some(&v.instance) == cur) {
                    v.collected_last = v.collected_last.saturating_add(items.total());
                }
            }
            EventKind::VisitEnded { shelf_done } => {
                if let Some(c) = self.current_visit.take() {
                    if let Some(v) = self.visits.iter_mut().find(|v| v.instance == c) {
                        v.left_stock = !shelf_done;
                    }
                }
            }
            // A new order starts a new mission: the watchdog starts over.
            EventKind::OrderReceived { .. } => self.decisions_at_progress = self.decisions,
        }
    }

    /// Whether the instance was visited.
    pub fn is_visited(&self, junction: &str, direction: Direction, poi: Poi) -> bool {
        self.visited_instances.contains(&StoreInstance {
            junction: junction.to_string(),
            direction,
            poi,
        })
    }

    /// Decisions taken since the last progress toward the order.
    pub fn decisions_without_progress(&self) -> u32 {
        self.decisions.saturating_sub(self.decisions_at_progress)
    }

    /// Whether the progress watchdog has tripped: [`WATCHDOG_DECISIONS`]
    /// decisions with no new junction, store entry or grasped item.
    pub fn stalled(&self) -> bool {
        self.decisions_without_progress() >= WATCHDOG_DECISIONS
    }

    /// Whether a visited instance may be entered again: its latest visit
    /// left wanted stock behind (cut short, or gave up on items it saw),
    /// and it was entered fewer than [`MAX_VISITS_PER_INSTANCE`] times.
    pub fn may_revisit(&self, junction: &str, direction: Direction, poi: Poi) -> bool {
        let key = StoreInstance {
            junction: junction.to_string(),
            direction,
            poi,
        };
        self.visits
            .iter()
            .find(|v| v.instance == key)
            .is_some_and(|v| v.left_stock && v.entries < MAX_VISITS_PER_INSTANCE)
    }

    /// The tried-branch record of `(junction, direction)`, if it was taken.
    pub fn tried(&self, junction: &str, direction: Direction) -> Option<&TriedBranch> {
        self.tried_branches
            .iter()
            .find(|b| b.junction == junction && b.direction == direction)
    }
}
