//! The test kit's stand-in model reads canopy's real decision prompts and
//! answers by the stated rules: its answers always pass validation and
//! mostly match the rule policy. Whole-mission tests rely on it as the
//! server that "answers well".

use canopy_nodes::domain::{NextAction, Order, StoreType, Target};
use canopy_nodes::history::{EventKind, HistoryClock, HistoryFacts};
use canopy_nodes::llm::{check_reply, decision_prompt};
use canopy_nodes::policy::{DecisionInput, Policy, RulePolicy};
use canopy_nodes::semantic_map::SemanticMap;
use canopy_testkit::oracle::decision_reply;
use std::path::Path;

fn map() -> SemanticMap {
    SemanticMap::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/original/semantic_map.json"
    )))
    .unwrap()
}

fn o(h: u32, ic: u32, hc: u32, m: u32) -> Order {
    Order::new(h, ic, hc, m)
}

#[test]
fn oracle_answers_are_valid_and_mostly_the_rules() {
    let map = map();
    let clock = HistoryClock::new(0.0);
    let mut some_visited = HistoryFacts::default();
    let first = &map.junctions[0];
    for (d, p) in first.pairs() {
        if let canopy_nodes::domain::Poi::Store(s) = p {
            some_visited.apply(&clock.event(
                1.0,
                EventKind::Decision {
                    junction: first.name.clone(),
                    action: NextAction::new(d, Target::Store(s)),
                    policy: "rule".into(),
                    reason: String::new(),
                },
            ));
        }
    }
    let mut total = 0;
    let mut agree = 0;
    for j in &map.junctions {
        if j.pairs().is_empty() {
            continue;
        }
        for order in [
            Order::EXAMPLE,
            o(1, 0, 0, 0),
            o(0, 0, 0, 1),
            o(0, 2, 0, 0),
            Order::default(),
        ] {
            for facts in [HistoryFacts::default(), some_visited.clone()] {
                let input = DecisionInput {
                    order,
                    junction: j.clone(),
                    map: map.clone(),
                    facts,
                    pose: None,
                };
                let prompt = decision_prompt(&input);
                let reply = decision_reply(&prompt.user)
                    .unwrap_or_else(|| panic!("oracle could not read:\n{}", prompt.user));
                let action = check_reply(&reply, &input).unwrap_or_else(|f| {
                    panic!("oracle answer {reply} invalid ({f}) for:\n{}", prompt.user)
                });
                let rule = RulePolicy::default().decide(&input).unwrap().action;
                total += 1;
                if rule == action {
                    agree += 1;
                }
            }
        }
    }
    assert!(total >= 30, "{total}");
    assert!(
        agree * 10 >= total * 8,
        "oracle agrees with rule on {agree}/{total}"
    );
}

#[test]
fn oracle_enters_a_useful_store_here() {
    let map = map();
    let j = map
        .junctions
        .iter()
        .find(|j| j.poi_pairs.iter().any(|p| p.ends_with("hamburger_store")))
        .unwrap()
        .clone();
    let input = DecisionInput {
        order: o(2, 0, 0, 0),
        junction: j.clone(),
        map: map.clone(),
        facts: HistoryFacts::default(),
        pose: None,
    };
    let reply = decision_reply(&decision_prompt(&input).user).unwrap();
    let a = check_reply(&reply, &input).unwrap();
    assert_eq!(a.target, Target::Store(StoreType::HamburgerStore));
    assert!(j
        .pois_in(a.direction)
        .contains(&canopy_nodes::domain::Poi::Store(StoreType::HamburgerStore)));
    assert_eq!(decision_reply("not a prompt"), None);
}
