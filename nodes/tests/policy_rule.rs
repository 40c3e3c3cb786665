//! The rule policy against hand-worked junction cases.
//!
//! The single decisions are a case table, `tests/cases/policy_rule.yaml`
//! (each expected answer worked out by hand from the rules in
//! `policy/rule.rs`; its notes show the sums), with every decision in full
//! in `policy_rule.out.json` (`CANOPY_BLESS=1` rewrites it). Here: the
//! sequences (re-entry bounds, the watchdog), errors and properties.

mod common;

use canopy_nodes::domain::{Direction, NextAction, Order, Target};
use canopy_nodes::history::{EventKind, HistoryFacts};
use canopy_nodes::policy::{validate, Decision, DecisionInput, Policy, PolicyError, RulePolicy};
use canopy_nodes::semantic_map::{JunctionRecord, RobotPose2d, SemanticMap};
use canopy_port::Pose2D;
use common::{act, authors_events, authors_map, facts_of, junction as j, took};
use serde::Deserialize;

/// Decides at `here` (the first junction of `all`), validated.
fn decide_with(
    all: Vec<JunctionRecord>,
    o: Order,
    facts: HistoryFacts,
    pose: Option<Pose2D>,
) -> Decision {
    let input = DecisionInput {
        order: o,
        junction: all[0].clone(),
        map: SemanticMap { junctions: all },
        facts,
        pose,
    };
    let d = RulePolicy::default().decide(&input).unwrap();
    validate(&d.action, &input.junction, &input.order).unwrap();
    assert_eq!(d.code, d.action.code());
    d
}

fn rule_of(d: &Decision) -> &str {
    let end = d.reason.find(']').unwrap();
    &d.reason[1..end]
}

fn order(h: u32, ic: u32, hc: u32, m: u32) -> Order {
    Order::new(h, ic, hc, m)
}

// ---------------------------------------------------------------- the table

/// A junction of a case: `[name, x, y, yaw, pairs]`, or placed by distance
/// and bearing (degrees) from the origin, facing 0.
#[derive(Deserialize)]
#[serde(untagged)]
enum CaseJunction {
    At(String, f64, f64, f64, Vec<String>),
    Polar {
        name: String,
        polar: [f64; 2],
        pairs: Vec<String>,
    },
}

impl CaseJunction {
    fn record(&self) -> JunctionRecord {
        fn pairs(p: &[String]) -> Vec<&str> {
            p.iter().map(String::as_str).collect()
        }
        match self {
            CaseJunction::At(name, x, y, yaw, p) => j(name, *x, *y, *yaw, &pairs(p)),
            CaseJunction::Polar {
                name,
                polar,
                pairs: p,
            } => {
                let [r, deg] = *polar;
                let a = deg.to_radians();
                j(name, r * a.cos(), r * a.sin(), 0.0, &pairs(p))
            }
        }
    }
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct Expect {
    action: Option<String>,
    code: Option<String>,
    rule: Option<String>,
    #[serde(default)]
    reason_has: Vec<String>,
    not_direction: Option<Direction>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    #[serde(default)]
    #[allow(dead_code)]
    note: String,
    #[serde(default)]
    map: Vec<CaseJunction>,
    /// A junction of the authors' map instead of `map`.
    authors: Option<String>,
    order: [u32; 4],
    /// `took JUNCTION ACTION` lines.
    #[serde(default)]
    history: Vec<String>,
    #[serde(default)]
    authors_history: bool,
    pose: Option<[f64; 3]>,
    expect: Expect,
}

common::named!(Case);

/// The authors' log as facts. It logged hundreds of decisions without a
/// new junction or item (the wandering the progress watchdog now stops):
/// the cases check the rules beneath the watchdog, so it starts over.
fn authors_facts() -> HistoryFacts {
    let mut f = HistoryFacts::from_events(&authors_events());
    assert!(f.stalled(), "the authors' log ends stalled");
    f.decisions_at_progress = f.decisions;
    f
}

impl Case {
    fn input(&self) -> DecisionInput {
        let (junction, map) = match &self.authors {
            Some(at) => {
                let map = authors_map();
                let here = map
                    .get(at)
                    .unwrap_or_else(|| panic!("no {at} in the authors' map"));
                (here.clone(), map)
            }
            None => {
                let all: Vec<JunctionRecord> = self.map.iter().map(CaseJunction::record).collect();
                (all[0].clone(), SemanticMap { junctions: all })
            }
        };
        let facts = if self.authors_history {
            authors_facts()
        } else {
            facts_of(
                self.history
                    .iter()
                    .map(
                        |line| match line.split_whitespace().collect::<Vec<_>>()[..] {
                            ["took", at, a] => took(at, a),
                            _ => panic!("history line {line:?}: want `took JUNCTION ACTION`"),
                        },
                    )
                    .collect(),
            )
        };
        let [h, ic, hc, m] = self.order;
        DecisionInput {
            order: Order::new(h, ic, hc, m),
            junction,
            map,
            facts,
            pose: self.pose.map(|[x, y, yaw]| Pose2D { x, y, yaw }),
        }
    }

    fn check(&self, d: &Decision) -> Result<(), String> {
        let e = &self.expect;
        let want = |what: &str, ok: bool| {
            common::ensure(ok, || {
                format!("{what}: got {} ({:?}) {}", d.action, d.code, d.reason)
            })
        };
        if let Some(a) = &e.action {
            want(&format!("action {a}"), d.action == act(a))?;
        }
        if let Some(c) = &e.code {
            want(&format!("code {c}"), &d.code == c)?;
        }
        if let Some(r) = &e.rule {
            want(&format!("rule {r}"), rule_of(d) == r)?;
        }
        for part in &e.reason_has {
            want(
                &format!("reason with {part:?}"),
                d.reason.contains(part.as_str()),
            )?;
        }
        if let Some(dir) = e.not_direction {
            want(
                &format!("a direction other than {dir}"),
                d.action.direction != dir,
            )?;
        }
        Ok(())
    }
}

#[test]
fn the_hand_worked_cases() {
    let cases: Vec<Case> = common::load_cases("policy_rule.yaml");
    let mut out = serde_json::Map::new();
    let n = common::run_cases(&cases, |c| {
        let input = c.input();
        let d = RulePolicy::default()
            .decide(&input)
            .map_err(|e| format!("no decision: {e}"))?;
        validate(&d.action, &input.junction, &input.order).map_err(|e| format!("{e}"))?;
        common::ensure(d.code == d.action.code(), || {
            format!("code {} for {}", d.code, d.action)
        })?;
        out.insert(
            c.name.clone(),
            serde_json::json!({"action": d.action.to_string(), "code": d.code, "reason": d.reason}),
        );
        c.check(&d)
    });
    assert_eq!(n, 42, "cases in policy_rule.yaml");
    let text = serde_json::to_string_pretty(&out).unwrap() + "\n";
    common::check_expected("policy_rule.out.json", &text);
}

// ------------------------------------------------------------ sequences

/// A visit to (junction_1, left, cafe): entered, `got` items collected,
/// then the grasp ended with `shelf_done`.
fn cafe_visit(got: u32, shelf_done: bool) -> Vec<EventKind> {
    use canopy_nodes::domain::StoreType;
    vec![
        took("junction_1", "left---cafe"),
        EventKind::StoreEntry {
            junction: "junction_1".into(),
            direction: Direction::Left,
            store: StoreType::Cafe,
            success: true,
            missed: false,
        },
        EventKind::Collected {
            items: order(0, 0, got, 0),
        },
        EventKind::VisitEnded { shelf_done },
    ]
}

fn cafe_map() -> Vec<JunctionRecord> {
    vec![
        j(
            "junction_1",
            0.0,
            0.0,
            0.0,
            &["left --- cafe", "straight --- pharmacy"],
        ),
        j("junction_2", 3.0, 0.0, 0.0, &["left --- hamburger_store"]),
    ]
}

/// A visit of junction `name` (the pose does not matter to the rule).
/// A visit of the junction `name`; `junction_N` stands 3N m east of the
/// origin (one place per name: the watchdog counts new places).
fn visit(name: &str) -> EventKind {
    let n: f64 = name.trim_start_matches("junction_").parse().unwrap_or(0.0);
    EventKind::JunctionVisit {
        junction: name.into(),
        pose: RobotPose2d {
            x: 3.0 * n,
            ..RobotPose2d::default()
        },
        pairs: vec![],
    }
}

/// The decision with the order complete and no pose, after `events`, at
/// the first junction of `map`.
fn decide_homeward(map: &[JunctionRecord], events: &[EventKind]) -> Decision {
    decide_with(
        map.to_vec(),
        order(0, 0, 0, 0),
        facts_of(events.to_vec()),
        None,
    )
}

/// junction_1 of the homeward tests: pharmacy left, cafe straight on, at
/// the origin facing east.
fn pharmacy_cafe_junction() -> JunctionRecord {
    j(
        "junction_1",
        0.0,
        0.0,
        0.0,
        &["left --- pharmacy", "straight --- cafe"],
    )
}

#[test]
fn a_store_whose_visit_left_wanted_stock_is_entered_again_a_bounded_number_of_times() {
    // The visit was cut short (a grasp failure or timeout) with coffee wanted.
    let d = decide_with(
        cafe_map(),
        order(0, 0, 2, 0),
        facts_of(cafe_visit(1, false)),
        None,
    );
    assert_eq!(d.action, act("left---cafe"));
    assert!(
        d.reason.contains("left wanted stock behind"),
        "{}",
        d.reason
    );
    // An unvisited useful store wins over a return.
    let d = decide_with(
        cafe_map(),
        order(1, 0, 2, 0),
        facts_of(cafe_visit(1, false)),
        None,
    );
    assert_eq!(d.action.target, Target::Continue, "{}", d.reason);
    assert!(d.reason.contains("hamburger_store"), "{}", d.reason);
    // A visit that looked over the whole shelf is final.
    let d = decide_with(
        cafe_map(),
        order(0, 0, 2, 0),
        facts_of(cafe_visit(1, true)),
        None,
    );
    assert_ne!(d.action.target, act("left---cafe").target, "{}", d.reason);
    // Bounded: after MAX_VISITS_PER_INSTANCE cut-short visits, no more.
    let max = canopy_nodes::history::MAX_VISITS_PER_INSTANCE;
    let events: Vec<EventKind> = (0..max).flat_map(|_| cafe_visit(0, false)).collect();
    let facts = facts_of(events);
    assert_eq!(facts.visits[0].entries, max);
    let d = decide_with(cafe_map(), order(0, 0, 2, 0), facts, None);
    assert_ne!(d.action, act("left---cafe"), "{}", d.reason);
}

#[test]
fn the_progress_watchdog_breaks_a_loop_around_a_block() {
    // The order is complete; junction_5 (signed pickup) lies ahead-left of
    // junction_1, so the heading rule says left, which leads around the block.
    let map = vec![
        pharmacy_cafe_junction(),
        j("junction_5", 3.0, 3.0, 0.0, &["left --- pickup"]),
    ];
    let lap = |events: &mut Vec<EventKind>| {
        for name in ["junction_1", "junction_2", "junction_3", "junction_4"] {
            events.push(visit(name));
            events.push(took(name, "left---continue"));
        }
    };
    let mut events = Vec::new();
    lap(&mut events);
    let d = decide_homeward(&map, &events);
    assert_eq!(rule_of(&d), "head-to-pickup", "{}", d.reason);
    assert_eq!(d.action, act("left---continue"));
    // Four more laps: 16 decisions with no new junction, store or item.
    for _ in 0..4 {
        lap(&mut events);
    }
    let facts = facts_of(events.clone());
    assert!(
        facts.stalled(),
        "{} decisions without progress",
        facts.decisions_without_progress()
    );
    let d = decide_homeward(&map, &events);
    assert_eq!(rule_of(&d), "watchdog", "{}", d.reason);
    assert_eq!(
        d.action,
        act("straight---continue"),
        "the branch never taken"
    );
    // A known junction approached from another side (a new record, the
    // same place) is no progress.
    events.push(EventKind::JunctionVisit {
        junction: "junction_2_from_the_south".into(),
        pose: RobotPose2d {
            x: 6.45,
            y: -0.45,
            yaw: std::f64::consts::FRAC_PI_2,
            ..RobotPose2d::default()
        },
        pairs: vec![],
    });
    let d = decide_homeward(&map, &events);
    assert_eq!(rule_of(&d), "watchdog", "{}", d.reason);
    // Progress (a new junction) resets it.
    events.push(visit("junction_6"));
    let d = decide_homeward(&map, &events);
    assert_eq!(rule_of(&d), "head-to-pickup", "{}", d.reason);
}

// ---------------------------------------------------------------- errors

#[test]
fn a_junction_without_pairs_is_an_error() {
    let input = DecisionInput {
        order: Order::EXAMPLE,
        junction: j("junction_1", 0.0, 0.0, 0.0, &[]),
        map: SemanticMap::new(),
        facts: HistoryFacts::default(),
        pose: None,
    };
    assert_eq!(
        RulePolicy::default().decide(&input),
        Err(PolicyError::NoPairs {
            junction: "junction_1".into()
        })
    );
}

// ------------------------------------------------- the authors' own files

#[test]
fn every_authors_junction_and_many_orders_give_valid_actions() {
    let map = authors_map();
    let facts = [HistoryFacts::default(), authors_facts()];
    let orders = [
        Order::EXAMPLE,
        Order::default(),
        order(1, 0, 0, 0),
        order(0, 0, 0, 5),
        order(0, 2, 0, 0),
    ];
    for jr in &map.junctions {
        for f in &facts {
            for o in &orders {
                let input = DecisionInput {
                    order: *o,
                    junction: jr.clone(),
                    map: map.clone(),
                    facts: f.clone(),
                    pose: None,
                };
                let d = RulePolicy::default().decide(&input).unwrap();
                validate(&d.action, jr, o).unwrap();
                if !o.is_complete() {
                    assert_ne!(d.action.target, Target::Pickup);
                } else {
                    assert!(!matches!(d.action.target, Target::Store(_)));
                }
            }
        }
    }
}

mod properties {
    use super::*;
    use canopy_nodes::domain::Poi;
    use canopy_nodes::semantic_map::format_pair;
    use proptest::prelude::*;

    fn poi() -> impl Strategy<Value = Poi> {
        prop::sample::select(vec![
            Poi::Pickup,
            Poi::Store(canopy_nodes::domain::StoreType::Cafe),
            Poi::Store(canopy_nodes::domain::StoreType::Pharmacy),
            Poi::Store(canopy_nodes::domain::StoreType::HamburgerStore),
            Poi::Store(canopy_nodes::domain::StoreType::ConvenienceStore),
        ])
    }

    fn record(i: usize) -> impl Strategy<Value = JunctionRecord> {
        (
            proptest::collection::vec((prop::sample::select(Direction::ALL.to_vec()), poi()), 1..4),
            -5.0f64..5.0,
            -5.0f64..5.0,
            -4.0f64..4.0,
        )
            .prop_map(move |(pairs, x, y, yaw)| {
                let mut p: Vec<String> = pairs.iter().map(|&(d, q)| format_pair(d, q)).collect();
                p.sort();
                p.dedup();
                JunctionRecord {
                    name: format!("junction_{}", i + 1),
                    poi_pairs: p,
                    created_at_unix: 0.0,
                    robot_pose_2d: RobotPose2d { x, y, z: 0.0, yaw },
                    tag_ids: Vec::new(),
                }
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 400, rng_algorithm: proptest::test_runner::RngAlgorithm::ChaCha, rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed), ..ProptestConfig::default() })]

        /// Any map, order and history: a valid action, never pickup while
        /// shopping, never a store once complete, never a visited store.
        #[test]
        fn always_a_valid_action(
            recs in (1usize..6).prop_flat_map(|n| (0..n).map(record).collect::<Vec<_>>()),
            counts in proptest::collection::vec(0u32..3, 4),
            tried in proptest::collection::vec((0usize..6, prop::sample::select(Direction::ALL.to_vec()), any::<bool>()), 0..10),
        ) {
            let o = order(counts[0], counts[1], counts[2], counts[3]);
            let kinds: Vec<EventKind> = tried
                .iter()
                .filter_map(|&(ji, d, enter)| {
                    let jr = recs.get(ji)?;
                    let target = match jr.pois_in(d).first() {
                        Some(Poi::Store(s)) if enter => Target::Store(*s),
                        _ => Target::Continue,
                    };
                    Some(EventKind::Decision {
                        junction: jr.name.clone(),
                        action: NextAction::new(d, target),
                        policy: "rule".into(),
                        reason: String::new(),
                    })
                })
                .collect();
            let facts = facts_of(kinds);
            let input = DecisionInput {
                order: o,
                junction: recs[0].clone(),
                map: SemanticMap { junctions: recs.clone() },
                facts: facts.clone(),
                pose: None,
            };
            let d = RulePolicy::default().decide(&input).unwrap();
            prop_assert_eq!(validate(&d.action, &recs[0], &o), Ok(()));
            if let Target::Store(s) = d.action.target {
                prop_assert!(!facts.is_visited(&recs[0].name, d.action.direction, Poi::Store(s)));
            }
            prop_assert!(d.reason.starts_with('['));
        }
    }
}

/// The homeward search (issue 12, mechanism 6): with the order complete,
/// no pickup point mapped and every branch here taken, the rule heads for
/// the nearest junction that still has an untried branch rather than
/// rotating through branches already driven; the progress watchdog takes
/// over when that stalls, and says so in the reason.
#[test]
fn the_homeward_search_heads_for_the_nearest_untried_branch() {
    // Facing east at junction_1. Its branches: left (north) and straight
    // (east), both taken. junction_2 (2.5 m north) still has an untried
    // branch; so has junction_3, farther (5 m east).
    let map = vec![
        pharmacy_cafe_junction(),
        j(
            "junction_2",
            0.0,
            2.5,
            1.57,
            &["left --- cafe", "right --- pharmacy"],
        ),
        j("junction_3", 5.0, 0.0, 0.0, &["straight --- cafe"]),
    ];
    let mut events = vec![
        visit("junction_1"),
        took("junction_1", "straight---continue"),
        visit("junction_3"),
        visit("junction_2"),
        took("junction_2", "right---continue"),
        visit("junction_1"),
        took("junction_1", "left---continue"),
        visit("junction_1"),
    ];
    // The frontier rule heads for `branch` (the junction's, written as the
    // reason does) by taking `action` here.
    let assert_frontier = |events: &[EventKind], action: &str, branch: &str| {
        let d = decide_homeward(&map, events);
        assert_eq!(rule_of(&d), "explore-frontier", "{}", d.reason);
        assert_eq!(d.action, act(action), "{}", d.reason);
        assert!(d.reason.contains(branch), "{}", d.reason);
    };
    assert_frontier(&events, "left---continue", "(junction_2, left)");
    // junction_2's last branch taken: junction_3's is the nearest left.
    events.push(took("junction_2", "left---continue"));
    assert_frontier(&events, "straight---continue", "(junction_3, straight)");
    // Every branch of the map taken: rotate through the ones here.
    events.push(took("junction_3", "straight---continue"));
    let d = decide_homeward(&map, &events);
    assert_eq!(rule_of(&d), "explore-least-recent", "{}", d.reason);
    // No progress for 16 decisions: the watchdog, recorded in the reason.
    events.pop();
    for _ in 0..8 {
        events.push(took("junction_1", "left---continue"));
        events.push(took("junction_1", "left---continue"));
    }
    assert!(facts_of(events.clone()).stalled());
    let d = decide_homeward(&map, &events);
    assert_eq!(rule_of(&d), "watchdog", "{}", d.reason);
    assert!(d.reason.contains("searching for pickup"), "{}", d.reason);
    assert_eq!(
        d.action,
        act("straight---continue"),
        "the branch taken least"
    );
}

#[test]
fn pickup_avoidance_lapses_once_the_watchdog_trips() {
    // Shopping, no useful store known: the rule keeps out of the pickup
    // branch while rotating through the others. A store on the zone's
    // corridor (or a junction reached only through it) is then never found,
    // so once 16 decisions brought nothing new the pickup branch is explored.
    let map = vec![j(
        "junction_1",
        0.0,
        0.0,
        0.0,
        &["left --- pickup", "right --- pharmacy"],
    )];
    let mut events = Vec::new();
    for _ in 0..(canopy_nodes::history::WATCHDOG_DECISIONS - 1) {
        events.push(took("junction_1", "right---continue"));
    }
    let facts = facts_of(events.clone());
    assert!(!facts.stalled());
    let d = decide_with(map.clone(), order(1, 0, 0, 0), facts, None);
    assert_eq!(rule_of(&d), "explore-least-recent", "{}", d.reason);
    assert_eq!(d.action, act("right---continue"), "{}", d.reason);
    assert!(
        d.reason.contains("pickup directions avoided"),
        "{}",
        d.reason
    );

    events.push(took("junction_1", "right---continue"));
    let facts = facts_of(events);
    assert!(facts.stalled());
    let d = decide_with(map, order(1, 0, 0, 0), facts, None);
    assert_eq!(rule_of(&d), "explore-untried", "{}", d.reason);
    assert_eq!(
        d.action,
        act("left---continue"),
        "through the pickup branch, never `pickup` while shopping: {}",
        d.reason
    );
    assert!(d.reason.contains("watchdog has tripped"), "{}", d.reason);
}
