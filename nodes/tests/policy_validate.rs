//! Validation of actions against a junction, and the `<d>|||<a>` code form.

mod common;

use canopy_nodes::domain::{Direction, NextAction, Order, StoreType};
use canopy_nodes::policy::{parse_code, resolve_code, validate, InvalidAction};
use canopy_nodes::semantic_map::{JunctionRecord, RobotPose2d};
use serde::Deserialize;

fn junction(pairs: &[&str]) -> JunctionRecord {
    JunctionRecord {
        name: "junction_1".into(),
        poi_pairs: pairs.iter().map(|s| s.to_string()).collect(),
        created_at_unix: 0.0,
        robot_pose_2d: RobotPose2d::default(),
        tag_ids: Vec::new(),
    }
}

fn act(s: &str) -> NextAction {
    NextAction::parse_topic(s).unwrap()
}

const SHOPPING: Order = Order::EXAMPLE;
const DONE: Order = Order::new(0, 0, 0, 0);

/// `tests/cases/policy_validate.yaml`.
fn cases() -> serde_yaml::Mapping {
    common::load_cases("policy_validate.yaml")
}

fn order_named(name: &str) -> Order {
    match name {
        "shopping" => SHOPPING,
        "done" => DONE,
        _ => panic!("order {name:?}: want shopping or done"),
    }
}

/// `ok`, or the variant name of the error (its `Debug` form begins with it).
fn outcome<T>(r: Result<T, InvalidAction>, ok: impl FnOnce(T) -> String) -> String {
    match r {
        Ok(v) => ok(v),
        Err(e) => {
            let d = format!("{e:?}");
            d.split([' ', '{', '('])
                .next()
                .unwrap_or_default()
                .to_string()
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ValidateCase {
    name: String,
    pairs: Option<Vec<String>>,
    action: String,
    order: String,
    expect: String,
}

common::named!(ValidateCase, ResolveCase);

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ResolveCase {
    name: String,
    code: String,
    order: String,
    expect: String,
}

fn default_pairs() -> Vec<String> {
    vec!["left --- pharmacy".into(), "right --- pickup".into()]
}

#[test]
fn validation_cases() {
    let cases: Vec<ValidateCase> = serde_yaml::from_value(cases()["validate"].clone()).unwrap();
    let n = common::run_cases(&cases, |c| {
        let pairs = c.pairs.clone().unwrap_or_else(default_pairs);
        let j = junction(&pairs.iter().map(String::as_str).collect::<Vec<_>>());
        let got = outcome(
            validate(&act(&c.action), &j, &order_named(&c.order)),
            |()| "ok".into(),
        );
        common::ensure(got == c.expect, || format!("got {got}"))
    });
    assert_eq!(n, 10, "validate cases in policy_validate.yaml");
}

#[test]
fn resolve_cases() {
    let cases: Vec<ResolveCase> = serde_yaml::from_value(cases()["resolve"].clone()).unwrap();
    let j = junction(&["left --- pharmacy", "right --- pickup"]);
    let n = common::run_cases(&cases, |c| {
        let got = outcome(resolve_code(&c.code, &j, &order_named(&c.order)), |a| {
            a.to_string()
        });
        common::ensure(got == c.expect, || format!("got {got}"))
    });
    assert_eq!(n, 6, "resolve cases in policy_validate.yaml");
}

#[test]
fn direction_must_exist() {
    let j = junction(&["left --- pharmacy", "right --- pickup"]);
    let e = validate(&act("straight---continue"), &j, &SHOPPING).unwrap_err();
    assert_eq!(
        e,
        InvalidAction::DirectionUnavailable {
            junction: "junction_1".into(),
            direction: Direction::Straight,
            available: "left, right".into(),
        }
    );
    assert!(e.to_string().contains("available: left, right"), "{e}");
}

#[test]
fn store_must_match_the_poi_in_that_direction() {
    let j = junction(&["left --- pharmacy", "right --- pickup"]);
    let e = validate(&act("left---cafe"), &j, &SHOPPING).unwrap_err();
    assert!(matches!(
        e,
        InvalidAction::StoreMismatch { requested: StoreType::Cafe, ref present, .. } if present == "pharmacy"
    ));
}

#[test]
fn no_store_once_complete_and_no_pickup_while_shopping() {
    let j = junction(&["left --- pharmacy", "right --- pickup"]);
    assert_eq!(
        validate(&act("left---pharmacy"), &j, &DONE),
        Err(InvalidAction::StoreWhenComplete {
            store: StoreType::Pharmacy
        })
    );
    assert!(matches!(
        validate(&act("left---pickup"), &j, &DONE),
        Err(InvalidAction::PickupNotThere {
            direction: Direction::Left,
            ..
        })
    ));
}

#[test]
fn codes_parse_strictly() {
    assert_eq!(parse_code("3|||3"), Ok((Direction::Right, 3)));
    assert_eq!(parse_code(" 2|||5\n"), Ok((Direction::Straight, 5)));
    let bad: Vec<String> = serde_yaml::from_value(cases()["malformed_codes"].clone()).unwrap();
    assert_eq!(bad.len(), 16);
    for bad in &bad {
        assert!(
            matches!(parse_code(bad), Err(InvalidAction::MalformedCode { .. })),
            "{bad:?} accepted"
        );
    }
}

#[test]
fn an_actions_own_code_resolves_back_to_it() {
    let j = junction(&["left --- pharmacy", "right --- pickup"]);
    for a in ["left---pharmacy", "left---continue", "right---continue"] {
        assert_eq!(resolve_code(&act(a).code(), &j, &SHOPPING), Ok(act(a)));
    }
    assert_eq!(
        resolve_code(&act("right---pickup").code(), &j, &DONE),
        Ok(act("right---pickup"))
    );
}
