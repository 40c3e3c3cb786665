//! Validation of actions against a junction, and the `<d>|||<a>` code form.

use canopy_nodes::domain::{Direction, NextAction, Order, StoreType};
use canopy_nodes::policy::{parse_code, resolve_code, validate, InvalidAction};
use canopy_nodes::semantic_map::{JunctionRecord, RobotPose2d};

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
const DONE: Order = Order {
    hamburger: 0,
    iced_coffee: 0,
    hot_coffee: 0,
    medicine: 0,
};

#[test]
fn valid_actions() {
    let j = junction(&["left --- pharmacy", "right --- pickup"]);
    for (a, o) in [
        ("left---pharmacy", SHOPPING),
        ("left---continue", SHOPPING),
        ("right---continue", SHOPPING), // discouraged, not forbidden
        ("right---pickup", DONE),
        ("left---continue", DONE),
    ] {
        assert_eq!(validate(&act(a), &j, &o), Ok(()), "{a}");
    }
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
    // A store in the pickup direction is a mismatch too.
    assert!(matches!(
        validate(&act("right---pharmacy"), &j, &SHOPPING),
        Err(InvalidAction::StoreMismatch { .. })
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
        validate(&act("right---pickup"), &j, &SHOPPING),
        Err(InvalidAction::PickupWhileShopping { .. })
    ));
    assert!(matches!(
        validate(&act("left---pickup"), &j, &DONE),
        Err(InvalidAction::PickupNotThere {
            direction: Direction::Left,
            ..
        })
    ));
}

#[test]
fn a_junction_without_pairs_has_no_valid_action() {
    let j = junction(&[]);
    assert!(matches!(
        validate(&act("straight---continue"), &j, &SHOPPING),
        Err(InvalidAction::NoPairs { .. })
    ));
}

#[test]
fn merged_junctions_may_sign_two_pois_in_one_direction() {
    let j = junction(&["left --- cafe", "left --- pharmacy"]);
    assert_eq!(validate(&act("left---cafe"), &j, &SHOPPING), Ok(()));
    assert_eq!(validate(&act("left---pharmacy"), &j, &SHOPPING), Ok(()));
}

#[test]
fn codes_parse_strictly() {
    assert_eq!(parse_code("3|||3"), Ok((Direction::Right, 3)));
    assert_eq!(parse_code(" 2|||5\n"), Ok((Direction::Straight, 5)));
    for bad in [
        "",
        "9|||9",
        "0|||1",
        "1|||0",
        "1|||6",
        "1||1",
        "1|||",
        "|||1",
        "a|||b",
        "12|||1",
        "1|||12",
        "1|||2|||3",
        "left|||1",
        "1 ||| 2 extra",
        "-1|||2",
        "１|||２",
    ] {
        assert!(
            matches!(parse_code(bad), Err(InvalidAction::MalformedCode { .. })),
            "{bad:?} accepted"
        );
    }
}

#[test]
fn code_5_means_pickup_only_in_a_pickup_direction_with_the_order_complete() {
    let j = junction(&["left --- pharmacy", "right --- pickup"]);
    assert_eq!(resolve_code("3|||5", &j, &DONE), Ok(act("right---pickup")));
    assert_eq!(
        resolve_code("3|||5", &j, &SHOPPING),
        Ok(act("right---continue"))
    );
    assert_eq!(resolve_code("1|||5", &j, &DONE), Ok(act("left---continue")));
    assert_eq!(
        resolve_code("1|||3", &j, &SHOPPING),
        Ok(act("left---pharmacy"))
    );
    assert!(matches!(
        resolve_code("1|||4", &j, &SHOPPING),
        Err(InvalidAction::StoreMismatch { .. })
    ));
    assert!(matches!(
        resolve_code("2|||5", &j, &SHOPPING),
        Err(InvalidAction::DirectionUnavailable { .. })
    ));
    // An action's own code resolves back to it.
    for a in ["left---pharmacy", "left---continue", "right---continue"] {
        assert_eq!(resolve_code(&act(a).code(), &j, &SHOPPING), Ok(act(a)));
    }
    assert_eq!(
        resolve_code(&act("right---pickup").code(), &j, &DONE),
        Ok(act("right---pickup"))
    );
}
