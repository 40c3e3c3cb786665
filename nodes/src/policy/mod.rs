//! Junction decisions: the types every policy shares, the validation of an
//! action against the junction, and the [`Policy`] trait.
//!
//! A policy gets a [`DecisionInput`] (remaining order, the current junction,
//! the semantic map, the bounded [`HistoryFacts`], optionally the robot
//! pose) and returns a [`Decision`]: a [`NextAction`] (the original
//! `/next_controller_action`, e.g. `right---pharmacy`), its paper code
//! `<d>|||<a>` and a reason.
//!
//! # Validity ([`validate`])
//!
//! An action is valid at a junction for a remaining order when:
//! 1. its direction has at least one POI pair at the junction;
//! 2. a store target (`<dir>---<store>`) names a store signed in that
//!    direction, and the order is not complete (there is nothing to buy);
//! 3. a pickup target (`<dir>---pickup`) is taken only in a direction
//!    signed `pickup`, and only when every count is zero. While items
//!    remain, `<dir>---continue` in the same direction is always the
//!    alternative, so "pickup while shopping" is never necessary and always
//!    invalid;
//! 4. `continue` is valid in any available direction (going down a pickup
//!    corridor while shopping is discouraged by the policies, not forbidden).
//!
//! # The code form
//!
//! `<d>|||<a>`: d 1 left, 2 straight, 3 right; a 1 convenience_store,
//! 2 hamburger_store, 3 pharmacy, 4 cafe, 5 continue *or* pickup.
//! [`resolve_code`] turns a code back into an action the way the original
//! decision node did: a 5 in a direction signed `pickup` means pickup when
//! the order is complete, otherwise continue.

pub mod graph;
pub mod rule;

use crate::domain::{Direction, NextAction, Order, Poi, StoreType, Target};
use crate::history::HistoryFacts;
use crate::semantic_map::{JunctionRecord, SemanticMap};
use canopy_port::Pose2D;
use serde::{Deserialize, Serialize};

pub use graph::GraphPolicy;
pub use rule::RulePolicy;

/// Everything a policy may use to decide at one junction. Owned, so it can
/// be moved to a worker thread (the LLM policy runs off the tick thread).
#[derive(Clone, Debug, PartialEq)]
pub struct DecisionInput {
    /// What is still to collect.
    pub order: Order,
    /// The junction the robot stands at (as merged into the map).
    pub junction: JunctionRecord,
    /// The whole semantic map (contains `junction`).
    pub map: SemanticMap,
    /// The bounded summary of the history.
    pub facts: HistoryFacts,
    /// The robot's pose now, if known; else the junction's recorded pose is used.
    pub pose: Option<Pose2D>,
}

impl DecisionInput {
    /// The pose the heading rule works from: the robot's if known, else the junction's.
    pub fn reference_pose(&self) -> Pose2D {
        self.pose.unwrap_or_else(|| self.junction.pose())
    }
}

/// A policy's answer.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Decision {
    pub action: NextAction,
    /// `<d>|||<a>`, e.g. `3|||3`.
    pub code: String,
    /// Which rule fired, in words.
    pub reason: String,
}

impl Decision {
    pub fn new(action: NextAction, reason: impl Into<String>) -> Self {
        Decision {
            action,
            code: action.code(),
            reason: reason.into(),
        }
    }
}

/// Why an action is not valid at a junction.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum InvalidAction {
    #[error("junction {junction} has no direction-POI pairs")]
    NoPairs { junction: String },
    #[error("direction {direction} does not exist at {junction} (available: {available})")]
    DirectionUnavailable {
        junction: String,
        direction: Direction,
        available: String,
    },
    #[error("{direction} at {junction} leads to {present}, not {requested}")]
    StoreMismatch {
        junction: String,
        direction: Direction,
        requested: StoreType,
        present: String,
    },
    #[error("the order is complete: entering {store} is pointless; only pickup or continue")]
    StoreWhenComplete { store: StoreType },
    #[error("{direction} at {junction} does not lead to the pickup point")]
    PickupNotThere {
        junction: String,
        direction: Direction,
    },
    #[error("pickup while items remain ({remaining}); continue instead")]
    PickupWhileShopping { remaining: String },
    #[error("malformed action code {raw:?}: expected <1|2|3>|||<1..5>")]
    MalformedCode { raw: String },
}

fn list<T: std::fmt::Display>(v: &[T]) -> String {
    if v.is_empty() {
        "none".into()
    } else {
        v.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Checks `action` against the junction and the remaining order (rules in
/// the module docs).
pub fn validate(
    action: &NextAction,
    junction: &JunctionRecord,
    order: &Order,
) -> Result<(), InvalidAction> {
    let dirs = junction.directions();
    if dirs.is_empty() {
        return Err(InvalidAction::NoPairs {
            junction: junction.name.clone(),
        });
    }
    if !dirs.contains(&action.direction) {
        return Err(InvalidAction::DirectionUnavailable {
            junction: junction.name.clone(),
            direction: action.direction,
            available: list(&dirs),
        });
    }
    let pois = junction.pois_in(action.direction);
    match action.target {
        Target::Store(s) => {
            if !pois.contains(&Poi::Store(s)) {
                return Err(InvalidAction::StoreMismatch {
                    junction: junction.name.clone(),
                    direction: action.direction,
                    requested: s,
                    present: list(&pois),
                });
            }
            if order.is_complete() {
                return Err(InvalidAction::StoreWhenComplete { store: s });
            }
        }
        Target::Pickup => {
            if !pois.contains(&Poi::Pickup) {
                return Err(InvalidAction::PickupNotThere {
                    junction: junction.name.clone(),
                    direction: action.direction,
                });
            }
            if !order.is_complete() {
                return Err(InvalidAction::PickupWhileShopping {
                    remaining: order.to_string(),
                });
            }
        }
        Target::Continue => {}
    }
    Ok(())
}

/// Parses `<d>|||<a>` strictly (surrounding whitespace allowed, nothing else).
pub fn parse_code(raw: &str) -> Result<(Direction, u8), InvalidAction> {
    let bad = || InvalidAction::MalformedCode {
        raw: raw.chars().take(64).collect(),
    };
    let (d, a) = raw.trim().split_once("|||").ok_or_else(bad)?;
    let one_digit = |s: &str| -> Option<u8> {
        let s = s.trim();
        (s.len() == 1).then(|| s.parse::<u8>().ok()).flatten()
    };
    let d = one_digit(d)
        .and_then(Direction::from_code)
        .ok_or_else(bad)?;
    let a = one_digit(a)
        .filter(|a| (1..=5).contains(a))
        .ok_or_else(bad)?;
    Ok((d, a))
}

/// Turns a code into a validated action at `junction`: store codes 1–4 as
/// such; 5 is pickup when the direction is signed `pickup` and the order is
/// complete, otherwise continue.
pub fn resolve_code(
    raw: &str,
    junction: &JunctionRecord,
    order: &Order,
) -> Result<NextAction, InvalidAction> {
    let (d, a) = parse_code(raw)?;
    let target = match StoreType::from_code(a) {
        Some(s) => Target::Store(s),
        None if order.is_complete() && junction.is_pickup_direction(d) => Target::Pickup,
        None => Target::Continue,
    };
    let action = NextAction::new(d, target);
    validate(&action, junction, order)?;
    Ok(action)
}

/// A policy failed to produce an action.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PolicyError {
    /// The junction has no pairs: no action can be valid. The caller falls
    /// back (e.g. `straight---continue` through the mapping-failure branch).
    #[error("junction {junction} has no direction-POI pairs: no valid action exists")]
    NoPairs { junction: String },
    /// The policy produced an action that failed validation.
    #[error("invalid action: {0}")]
    Invalid(#[from] InvalidAction),
    /// The policy's backend failed (network, model, ...).
    #[error("policy backend failed: {message}")]
    Backend { message: String },
}

/// A junction policy. `rule` (deterministic, [`RulePolicy`]), `graph`
/// (shortest paths on the topological map, [`GraphPolicy`]) and `llm`
/// implement it; callers validate nothing themselves: a policy returns only
/// actions that pass [`validate`].
pub trait Policy {
    /// The name used on the command line and in logs (`rule`, `graph`, `llm`).
    fn name(&self) -> &str;

    /// Decides the next action at `input.junction`.
    fn decide(&mut self, input: &DecisionInput) -> Result<Decision, PolicyError>;
}

/// The policies this crate builds by name (the CLI's `--policy`).
pub fn builtin(name: &str) -> Option<Box<dyn Policy + Send>> {
    match name {
        "rule" => Some(Box::new(RulePolicy::default())),
        // Without a topological map the graph policy plans on the semantic
        // map alone (every path through an untried branch).
        "graph" => Some(Box::new(GraphPolicy::default())),
        _ => None,
    }
}
