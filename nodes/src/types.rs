//! Blackboard value types of the leaf library and their [`BbType`]
//! declarations (what the registry puts in each [`PortSpec`]).
//!
//! Literal forms (what a tree file may write for an input port):
//! numbers for `f64`/`i64`, booleans, strings, a direction label
//! (`left`), an action in topic form (`left---pharmacy`).
//!
//! [`PortSpec`]: canopy_runtime::PortSpec

use crate::domain::{Direction, NextAction, Order};
use canopy_runtime::ir::Value;
use canopy_runtime::BbType;
use serde::{Deserialize, Serialize};
use std::any::Any;

/// The wall avoider's state, as the original `/wall_avoider_state` topic
/// reports it (`FORWARD`, `FIRST_TURN`, `SECOND_TURN`), plus the third
/// turn canopy adds when the 180° re-check is still blocked.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "SCREAMING_SNAKE_CASE")]
pub enum WallState {
    /// Driving forward (also: idle, not running).
    #[default]
    Forward,
    /// The first (90°) turn, including the re-check after it.
    FirstTurn,
    /// The turn-around (180°), including the re-check after it.
    SecondTurn,
    /// The last 90° turn when the turn-around still faced a wall.
    ThirdTurn,
}

impl WallState {
    /// Whether the base is turning (any state but `Forward`).
    pub fn is_turning(self) -> bool {
        self != WallState::Forward
    }

    /// The original topic string.
    pub fn label(self) -> &'static str {
        match self {
            WallState::Forward => "FORWARD",
            WallState::FirstTurn => "FIRST_TURN",
            WallState::SecondTurn => "SECOND_TURN",
            WallState::ThirdTurn => "THIRD_TURN",
        }
    }
}

fn boxed<T: Any + Send>(v: T) -> Box<dyn Any + Send> {
    Box::new(v)
}

fn lit_f64(v: &Value) -> Option<Box<dyn Any + Send>> {
    match v {
        Value::Float(f) => Some(boxed(*f)),
        Value::Int(i) => Some(boxed(*i as f64)),
        _ => None,
    }
}

fn lit_i64(v: &Value) -> Option<Box<dyn Any + Send>> {
    match v {
        Value::Int(i) => Some(boxed(*i)),
        _ => None,
    }
}

fn lit_bool(v: &Value) -> Option<Box<dyn Any + Send>> {
    match v {
        Value::Bool(b) => Some(boxed(*b)),
        _ => None,
    }
}

fn lit_string(v: &Value) -> Option<Box<dyn Any + Send>> {
    match v {
        Value::Str(s) => Some(boxed(s.clone())),
        _ => None,
    }
}

fn lit_direction(v: &Value) -> Option<Box<dyn Any + Send>> {
    match v {
        Value::Str(s) => Direction::from_label(&s.trim().to_lowercase()).map(boxed),
        _ => None,
    }
}

fn lit_next_action(v: &Value) -> Option<Box<dyn Any + Send>> {
    match v {
        Value::Str(s) => NextAction::parse_topic(s).map(boxed),
        _ => None,
    }
}

fn lit_wall_state(v: &Value) -> Option<Box<dyn Any + Send>> {
    match v {
        Value::Str(s) => [
            WallState::Forward,
            WallState::FirstTurn,
            WallState::SecondTurn,
            WallState::ThirdTurn,
        ]
        .into_iter()
        .find(|w| w.label().eq_ignore_ascii_case(s.trim()))
        .map(boxed),
        _ => None,
    }
}

/// `f64` (distances, times); literal: a number.
pub const F64: BbType = canopy_runtime::bb_type!(f64, lit_f64);
/// `i64` (counts, ids); literal: an integer.
pub const I64: BbType = canopy_runtime::bb_type!(i64, lit_i64);
/// `bool`; literal: `true`/`false`.
pub const BOOL: BbType = canopy_runtime::bb_type!(bool, lit_bool);
/// `String` (order text, junction names); literal: a string.
pub const STRING: BbType = canopy_runtime::bb_type!(String, lit_string);
/// [`Order`] counts; no literal form.
pub const ORDER: BbType = canopy_runtime::bb_type!(Order);
/// [`Direction`]; literal: `left`, `straight` or `right`.
pub const DIRECTION: BbType = canopy_runtime::bb_type!(Direction, lit_direction);
/// [`NextAction`]; literal: the topic form, e.g. `left---pharmacy`.
pub const NEXT_ACTION: BbType = canopy_runtime::bb_type!(NextAction, lit_next_action);
/// [`WallState`]; literal: `FORWARD`, `FIRST_TURN`, ...
pub const WALL_STATE: BbType = canopy_runtime::bb_type!(WallState, lit_wall_state);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn literals_convert_to_their_types() {
        let f = (F64.from_literal.unwrap())(&Value::Int(2)).unwrap();
        assert_eq!(*f.downcast::<f64>().unwrap(), 2.0);
        let a =
            (NEXT_ACTION.from_literal.unwrap())(&Value::Str("Left --- Pharmacy".into())).unwrap();
        assert_eq!(
            a.downcast::<NextAction>().unwrap().to_string(),
            "left---pharmacy"
        );
        assert!((DIRECTION.from_literal.unwrap())(&Value::Str("up".into())).is_none());
        let w = (WALL_STATE.from_literal.unwrap())(&Value::Str("first_turn".into())).unwrap();
        assert_eq!(*w.downcast::<WallState>().unwrap(), WallState::FirstTurn);
        assert!(ORDER.from_literal.is_none());
    }

    #[test]
    fn trace_serialisation_uses_the_original_forms() {
        let v = (WALL_STATE.to_json)(&WallState::SecondTurn);
        assert_eq!(v, serde_json::json!("SECOND_TURN"));
        let o = (ORDER.to_json)(&Order::EXAMPLE);
        assert_eq!(o["hot_coffee"], 3);
    }
}
