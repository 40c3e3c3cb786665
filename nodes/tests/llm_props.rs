//! Property tests: whatever the model replies, the parsed answer is either
//! a fault or an action that passes validation (decisions), or four counts
//! within 0..=20, not all zero (orders). Seeded, so runs are reproducible.

use canopy_nodes::domain::{Item, Order, MAX_COUNT};
use canopy_nodes::history::HistoryFacts;
use canopy_nodes::llm::{check_order_reply, check_reply, FaultKind};
use canopy_nodes::policy::{validate, DecisionInput};
use canopy_nodes::semantic_map::{JunctionRecord, SemanticMap};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

const PAIRS: [&str; 8] = [
    "left --- convenience_store",
    "left --- pickup",
    "straight --- hamburger_store",
    "straight --- cafe",
    "right --- pharmacy",
    "right --- pickup",
    "left --- cafe",
    "straight --- pickup",
];

fn junction(mask: u8) -> JunctionRecord {
    let pairs: Vec<&str> = PAIRS
        .iter()
        .enumerate()
        .filter(|(i, _)| mask & (1 << i) != 0)
        .map(|(_, p)| *p)
        .collect();
    serde_json::from_value(serde_json::json!({
        "name": "junction_1", "poi_pairs": pairs, "created_at_unix": 0.0,
        "robot_pose_2d": {"x": 0.0, "y": 0.0, "z": 0.0, "yaw": 0.0}
    }))
    .unwrap()
}

fn runner() -> TestRunner {
    TestRunner::new_with_rng(
        Config {
            cases: 512,
            ..Config::default()
        },
        TestRng::from_seed(RngAlgorithm::ChaCha, &[7; 32]),
    )
}

#[test]
fn any_decision_reply_is_a_fault_or_a_valid_action() {
    let reply = prop_oneof![
        "[0-9]\\|\\|\\|[0-9]",
        "[ \n]{0,2}[0-9]\\|\\|\\|[0-9][ \n]{0,2}",
        "[0-9|a-z \n]{0,10}",
        any::<String>(),
    ];
    let strategy = (reply, 1u8..=255, 0u32..3, 0u32..2);
    runner()
        .run(&strategy, |(raw, mask, h, m)| {
            let j = junction(mask);
            let input = DecisionInput {
                order: Order {
                    hamburger: h,
                    iced_coffee: 0,
                    hot_coffee: 0,
                    medicine: m,
                },
                junction: j.clone(),
                map: SemanticMap { junctions: vec![j] },
                facts: HistoryFacts::default(),
                pose: None,
            };
            match check_reply(&raw, &input) {
                Ok(a) => {
                    prop_assert!(validate(&a, &input.junction, &input.order).is_ok());
                    prop_assert_eq!(raw.trim().len(), 5);
                }
                Err(f) => prop_assert!(matches!(
                    f.kind,
                    FaultKind::Malformed
                        | FaultKind::InvalidCode
                        | FaultKind::InvalidDirection
                        | FaultKind::StoreMismatch
                        | FaultKind::StoreWhenComplete
                        | FaultKind::PickupWhileShopping
                )),
            }
            Ok(())
        })
        .unwrap();
}

#[test]
fn any_order_reply_is_a_fault_or_bounded_counts() {
    let value = prop_oneof![
        (-5i64..30).prop_map(|n| serde_json::json!(n)),
        Just(serde_json::json!(2.5)),
        Just(serde_json::json!("3")),
        Just(serde_json::json!(null)),
    ];
    let key = prop_oneof![
        Just("hamburger".to_owned()),
        Just("iced_coffee".to_owned()),
        Just("hot_coffee".to_owned()),
        Just("medicine".to_owned()),
        "[a-z_]{1,8}",
    ];
    let strategy = proptest::collection::btree_map(key, value, 0..6);
    runner()
        .run(&strategy, |m| {
            let raw = serde_json::to_string(&m).unwrap();
            match check_order_reply(&raw) {
                Ok(o) => {
                    prop_assert!(!o.is_complete());
                    for i in Item::ALL {
                        prop_assert!(o.get(i) <= MAX_COUNT);
                        prop_assert_eq!(
                            m.get(i.key()).and_then(|v| v.as_u64()),
                            Some(u64::from(o.get(i)))
                        );
                    }
                    prop_assert_eq!(m.len(), 4);
                }
                Err(f) => prop_assert!(matches!(
                    f.kind,
                    FaultKind::SchemaInvalid | FaultKind::EmptyOrder
                )),
            }
            Ok(())
        })
        .unwrap();
}
