//! The event record and the run's single clock.

use crate::domain::{Direction, Item, NextAction, Order, StoreType};
use crate::semantic_map::RobotPose2d;
use serde::{Deserialize, Serialize};

/// What happened.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EventKind {
    /// The user's order text arrived.
    OrderReceived { text: String },
    /// The robot stopped at a junction and mapped it.
    JunctionVisit {
        junction: String,
        pose: RobotPose2d,
        /// Pair strings as in the map, `"left --- pharmacy"`.
        pairs: Vec<String>,
    },
    /// A policy chose the next action at a junction.
    Decision {
        junction: String,
        action: NextAction,
        policy: String,
        reason: String,
    },
    /// The robot tried to enter a store.
    StoreEntry {
        junction: String,
        direction: Direction,
        store: StoreType,
        success: bool,
        /// A failed entry whose scans saw the store's icon nowhere: the
        /// store lies further on, and the robot ends facing along the
        /// branch (absent in older histories: false).
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        missed: bool,
    },
    /// One grasp attempt (success = verified: the object is gone from the shelf).
    Grasp { item: Item, success: bool },
    /// Items collected in one store visit.
    Collected { items: Order },
    /// A store visit's grasping ended. `shelf_done`: the whole shelf was
    /// looked over and nothing wanted was in sight; false when the visit
    /// was cut short (a failure, a timeout, a halt) or gave up on wanted
    /// items, i.e. wanted stock may be left there.
    VisitEnded { shelf_done: bool },
}

/// One history event on the run's single clock.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Robot time, seconds since the run started.
    pub t: f64,
    /// Wall-clock unix time: run start + `t`.
    pub unix: f64,
    #[serde(flatten)]
    pub kind: EventKind,
}

/// The run's clock: robot time plus the wall-clock time of the run start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HistoryClock {
    pub run_start_unix: f64,
}

impl HistoryClock {
    /// `run_start_unix` is read once, outside any tick, by the run's owner.
    pub fn new(run_start_unix: f64) -> Self {
        HistoryClock { run_start_unix }
    }

    /// An event at robot time `t`.
    pub fn event(&self, t: f64, kind: EventKind) -> Event {
        Event {
            t,
            unix: self.run_start_unix + t,
            kind,
        }
    }
}
