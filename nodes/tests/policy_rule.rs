//! The rule policy against hand-worked junction cases.
//!
//! Each expected answer below was worked out by hand from the rules in
//! `policy/rule.rs` (scores, tie-breaks, bearings); the comments show the sums.

use canopy_nodes::domain::{Direction, NextAction, Order, Target};
use canopy_nodes::history::{parse_text_log, EventKind, HistoryClock, HistoryFacts};
use canopy_nodes::policy::{validate, Decision, DecisionInput, Policy, PolicyError, RulePolicy};
use canopy_nodes::semantic_map::{JunctionRecord, RobotPose2d, SemanticMap};
use canopy_port::Pose2D;
use std::f64::consts::{FRAC_PI_2, PI};
use std::path::Path;

const MAP: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/original/semantic_map.json"
);
const HISTORY: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/original/historical_robot_trajectory.json"
);

fn j(name: &str, x: f64, y: f64, yaw: f64, pairs: &[&str]) -> JunctionRecord {
    let mut p: Vec<String> = pairs.iter().map(|s| s.to_string()).collect();
    p.sort();
    JunctionRecord {
        name: name.into(),
        poi_pairs: p,
        created_at_unix: 0.0,
        robot_pose_2d: RobotPose2d { x, y, z: 0.0, yaw },
        tag_ids: Vec::new(),
    }
}

fn order(h: u32, ic: u32, hc: u32, m: u32) -> Order {
    Order {
        hamburger: h,
        iced_coffee: ic,
        hot_coffee: hc,
        medicine: m,
    }
}

/// Decides at `here` (the first junction of `all`).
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

fn decide(all: Vec<JunctionRecord>, o: Order) -> Decision {
    decide_with(all, o, HistoryFacts::default(), None)
}

fn rule_of(d: &Decision) -> &str {
    let end = d.reason.find(']').unwrap();
    &d.reason[1..end]
}

fn act(s: &str) -> NextAction {
    NextAction::parse_topic(s).unwrap()
}

fn facts_of(kinds: Vec<EventKind>) -> HistoryFacts {
    let clock = HistoryClock::new(0.0);
    let events: Vec<_> = kinds
        .into_iter()
        .enumerate()
        .map(|(i, k)| clock.event(i as f64, k))
        .collect();
    HistoryFacts::from_events(&events)
}

fn took(junction: &str, a: &str) -> EventKind {
    EventKind::Decision {
        junction: junction.into(),
        action: act(a),
        policy: "rule".into(),
        reason: String::new(),
    }
}

// ---------------------------------------------------------------- enter here

#[test]
fn enters_a_useful_store_at_this_junction() {
    let d = decide(
        vec![j(
            "junction_1",
            0.0,
            0.0,
            0.0,
            &["left --- hamburger_store", "right --- pharmacy"],
        )],
        order(2, 0, 0, 0),
    );
    assert_eq!(d.action, act("left---hamburger_store"));
    assert_eq!(d.code, "1|||2");
    assert_eq!(rule_of(&d), "enter-here");
}

#[test]
fn equal_scores_prefer_the_store_here() {
    // Cafe here (score 2) and a cafe 1 m away (score 2): tie-break (a).
    let d = decide(
        vec![
            j("junction_1", 0.0, 0.0, 0.0, &["right --- cafe"]),
            j("junction_2", 1.0, 0.0, 0.0, &["straight --- cafe"]),
        ],
        order(0, 1, 1, 0),
    );
    assert_eq!(d.action, act("right---cafe"));
    assert_eq!(d.code, "3|||4");
}

#[test]
fn a_higher_score_elsewhere_beats_a_store_here() {
    // Convenience here: 0.5 × 3 = 1.5; hamburger store ahead: 1 × 3 = 3.
    let d = decide(
        vec![
            j(
                "junction_1",
                0.0,
                0.0,
                0.0,
                &["left --- convenience_store", "straight --- pharmacy"],
            ),
            j("junction_2", 3.0, 0.0, 0.0, &["left --- hamburger_store"]),
        ],
        order(3, 0, 0, 0),
    );
    assert_eq!(d.action, act("straight---continue"));
    assert_eq!(rule_of(&d), "head-to-store");
    assert!(
        d.reason.contains("(junction_2, left, hamburger_store)"),
        "{}",
        d.reason
    );
}

#[test]
fn convenience_store_serves_everything_at_half_weight() {
    // Only medicine wanted; no pharmacy known: convenience (0.5) is useful.
    let d = decide(
        vec![j(
            "junction_1",
            0.0,
            0.0,
            0.0,
            &["left --- cafe", "right --- convenience_store"],
        )],
        order(0, 0, 0, 1),
    );
    assert_eq!(d.action, act("right---convenience_store"));
}

#[test]
fn a_visited_instance_is_not_entered_again() {
    let facts = facts_of(vec![took("junction_1", "left---hamburger_store")]);
    let d = decide_with(
        vec![
            j(
                "junction_1",
                0.0,
                0.0,
                0.0,
                &["left --- hamburger_store", "right --- pharmacy"],
            ),
            j("junction_2", 0.0, -3.0, 0.0, &["left --- hamburger_store"]),
        ],
        order(1, 0, 0, 0),
        facts,
        None,
    );
    // junction_2 lies at bearing −90° → right.
    assert_eq!(d.action, act("right---continue"));
    assert!(d.reason.contains("junction_2"), "{}", d.reason);
}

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
    use canopy_nodes::semantic_map::RobotPose2d as P;
    let visit = |name: &str| EventKind::JunctionVisit {
        junction: name.into(),
        pose: P::default(),
        pairs: vec![],
    };
    // The order is complete; junction_5 (signed pickup) lies ahead-left of
    // junction_1, so the heading rule says left, which leads around the block.
    let map = vec![
        j(
            "junction_1",
            0.0,
            0.0,
            0.0,
            &["left --- pharmacy", "straight --- cafe"],
        ),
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
    let d = decide_with(
        map.clone(),
        order(0, 0, 0, 0),
        facts_of(events.clone()),
        None,
    );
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
    let d = decide_with(map.clone(), order(0, 0, 0, 0), facts, None);
    assert_eq!(rule_of(&d), "watchdog", "{}", d.reason);
    assert_eq!(
        d.action,
        act("straight---continue"),
        "the branch never taken"
    );
    // Progress (a new junction) resets it.
    events.push(visit("junction_6"));
    let d = decide_with(map, order(0, 0, 0, 0), facts_of(events), None);
    assert_eq!(rule_of(&d), "head-to-pickup", "{}", d.reason);
}

// ------------------------------------------------------------- heading rule

/// A four-way junction at the origin facing `yaw`, and one hamburger store at (x, y).
fn heading_case(yaw: f64, x: f64, y: f64) -> Decision {
    decide(
        vec![
            j(
                "junction_1",
                0.0,
                0.0,
                yaw,
                &[
                    "left --- pharmacy",
                    "right --- pharmacy",
                    "straight --- pharmacy",
                ],
            ),
            j("junction_2", x, y, 0.0, &["left --- hamburger_store"]),
        ],
        order(1, 0, 0, 0),
    )
}

#[test]
fn heading_rule_straight_left_right() {
    assert_eq!(
        heading_case(0.0, 3.0, 0.5).action,
        act("straight---continue")
    ); // +9.5°
    assert_eq!(heading_case(0.0, 0.0, 3.0).action, act("left---continue")); // +90°
    assert_eq!(heading_case(0.0, 0.0, -3.0).action, act("right---continue")); // −90°
    let (c29, s29) = (29f64.to_radians().cos(), 29f64.to_radians().sin());
    let (c31, s31) = (31f64.to_radians().cos(), 31f64.to_radians().sin());
    assert_eq!(
        heading_case(0.0, 3.0 * c29, 3.0 * s29).action,
        act("straight---continue")
    );
    assert_eq!(
        heading_case(0.0, 3.0 * c31, 3.0 * s31).action,
        act("left---continue")
    );
    assert_eq!(
        heading_case(0.0, 3.0 * c31, -3.0 * s31).action,
        act("right---continue")
    );
    assert_eq!(
        heading_case(0.0, 3.0 * c29, -3.0 * s29).action,
        act("straight---continue")
    );
    let d = heading_case(0.0, 0.0, 3.0);
    assert_eq!(rule_of(&d), "head-to-store");
    assert!(d.reason.contains("+90°"), "{}", d.reason);
}

#[test]
fn heading_rule_behind_goes_by_the_sign() {
    assert_eq!(heading_case(0.0, -3.0, 0.1).action, act("left---continue")); // +178°
    assert_eq!(
        heading_case(0.0, -3.0, -0.1).action,
        act("right---continue")
    ); // −178°
}

#[test]
fn heading_rule_is_relative_to_the_heading_and_wraps() {
    // Facing +y: a target at −x is 90° to the left.
    assert_eq!(
        heading_case(FRAC_PI_2, -3.0, 0.0).action,
        act("left---continue")
    );
    // Facing west (yaw 3.0): a target at bearing −3.0 is 0.28 rad (16°) to the left: straight.
    let (x, y) = (3.0 * (-3.0f64).cos(), 3.0 * (-3.0f64).sin());
    assert_eq!(heading_case(3.0, x, y).action, act("straight---continue"));
    // Facing −π (same as π): a target at +y is 90° to the right.
    assert_eq!(heading_case(-PI, 0.0, 3.0).action, act("right---continue"));
}

#[test]
fn the_robot_pose_overrides_the_junction_pose() {
    let all = vec![
        j(
            "junction_1",
            0.0,
            0.0,
            0.0,
            &[
                "left --- pharmacy",
                "right --- pharmacy",
                "straight --- pharmacy",
            ],
        ),
        j("junction_2", 0.0, 3.0, 0.0, &["left --- hamburger_store"]),
    ];
    // The junction faces +x (target left), but the robot actually faces +y.
    let d = decide_with(
        all,
        order(1, 0, 0, 0),
        HistoryFacts::default(),
        Some(Pose2D {
            x: 0.0,
            y: 0.0,
            yaw: FRAC_PI_2,
        }),
    );
    assert_eq!(d.action, act("straight---continue"));
}

#[test]
fn a_co_located_record_uses_the_world_direction_of_its_branch() {
    // The same junction mapped facing π: its right branch points to +y
    // (π − π/2), which is 90° left of a robot facing +x.
    let d = decide(
        vec![
            j(
                "junction_1",
                0.0,
                0.0,
                0.0,
                &["left --- pharmacy", "right --- pharmacy"],
            ),
            j("junction_2", 0.1, 0.0, PI, &["right --- hamburger_store"]),
        ],
        order(1, 0, 0, 0),
    );
    assert_eq!(d.action, act("left---continue"));
}

#[test]
fn tie_break_nearest_junction_then_direction_order() {
    // Two cafes of equal score: the nearer junction wins.
    let d = decide(
        vec![
            j(
                "junction_1",
                0.0,
                0.0,
                0.0,
                &["left --- pharmacy", "right --- pharmacy"],
            ),
            j("junction_2", 0.0, -5.0, 0.0, &["left --- cafe"]),
            j("junction_3", 0.0, 2.0, 0.0, &["left --- cafe"]),
        ],
        order(0, 1, 0, 0),
    );
    assert!(
        d.reason.contains("(junction_3, left, cafe)"),
        "{}",
        d.reason
    );
    assert_eq!(d.action, act("left---continue"));
    // Two cafes at one junction: straight before left before right.
    let d = decide(
        vec![
            j(
                "junction_1",
                0.0,
                0.0,
                0.0,
                &["left --- pharmacy", "straight --- pharmacy"],
            ),
            j(
                "junction_2",
                3.0,
                0.0,
                0.0,
                &["left --- cafe", "right --- cafe", "straight --- cafe"],
            ),
        ],
        order(0, 0, 1, 0),
    );
    assert!(
        d.reason.contains("(junction_2, straight, cafe)"),
        "{}",
        d.reason
    );
    assert_eq!(d.action, act("straight---continue"));
}

// -------------------------------------------------------------- exploration

#[test]
fn no_branch_toward_the_target_falls_back_to_an_untried_branch() {
    // The target is straight ahead but this junction has only left and right.
    let d = decide(
        vec![
            j(
                "junction_1",
                0.0,
                0.0,
                0.0,
                &["left --- pharmacy", "right --- pharmacy"],
            ),
            j("junction_2", 3.0, 0.0, 0.0, &["left --- hamburger_store"]),
        ],
        order(1, 0, 0, 0),
    );
    assert_eq!(d.action, act("left---continue"));
    assert_eq!(rule_of(&d), "explore-untried");
    assert!(d.reason.contains("no straight branch"), "{}", d.reason);
}

#[test]
fn untried_branches_straight_then_left_then_right_then_least_recent() {
    let here = || {
        vec![j(
            "junction_1",
            0.0,
            0.0,
            0.0,
            &[
                "left --- pharmacy",
                "right --- cafe",
                "straight --- pharmacy",
            ],
        )]
    };
    let hamburgers = order(2, 0, 0, 0); // nothing useful is known
    let d = decide(here(), hamburgers);
    assert_eq!(
        (d.action, rule_of(&d)),
        (act("straight---continue"), "explore-untried")
    );
    let f = facts_of(vec![took("junction_1", "straight---continue")]);
    assert_eq!(
        decide_with(here(), hamburgers, f, None).action,
        act("left---continue")
    );
    let f = facts_of(vec![
        took("junction_1", "straight---continue"),
        took("junction_1", "left---continue"),
    ]);
    assert_eq!(
        decide_with(here(), hamburgers, f, None).action,
        act("right---continue")
    );
    // All tried: the least recently taken (left, then straight, then right → left).
    let f = facts_of(vec![
        took("junction_1", "left---continue"),
        took("junction_1", "straight---continue"),
        took("junction_1", "right---continue"),
    ]);
    let d = decide_with(here(), hamburgers, f, None);
    assert_eq!(
        (d.action, rule_of(&d)),
        (act("left---continue"), "explore-least-recent")
    );
    // Branches tried at other junctions do not count here.
    let f = facts_of(vec![took("junction_9", "straight---continue")]);
    assert_eq!(
        decide_with(here(), hamburgers, f, None).action,
        act("straight---continue")
    );
}

// ---------------------------------------------------------------- pickup

#[test]
fn pickup_directions_are_avoided_while_shopping() {
    let d = decide(
        vec![j(
            "junction_1",
            0.0,
            0.0,
            0.0,
            &["straight --- pickup", "right --- pharmacy"],
        )],
        order(1, 0, 0, 0),
    );
    assert_eq!(d.action, act("right---continue"));
    assert!(
        d.reason.contains("pickup directions avoided"),
        "{}",
        d.reason
    );
    // Also when the bearing to the target points down the pickup branch.
    let d = decide(
        vec![
            j(
                "junction_1",
                0.0,
                0.0,
                0.0,
                &["straight --- pickup", "left --- pharmacy"],
            ),
            j("junction_2", 3.0, 0.0, 0.0, &["left --- hamburger_store"]),
        ],
        order(1, 0, 0, 0),
    );
    assert_eq!(d.action, act("left---continue"));
    assert!(
        d.reason.contains("avoided while items remain"),
        "{}",
        d.reason
    );
}

#[test]
fn only_pickup_here_while_shopping_passes_through_with_continue() {
    let d = decide(
        vec![j("junction_1", 0.0, 0.0, 0.0, &["left --- pickup"])],
        order(1, 0, 0, 0),
    );
    assert_eq!(d.action, act("left---continue"));
    assert_eq!(d.code, "1|||5");
    assert_eq!(rule_of(&d), "pickup-only");
}

#[test]
fn pickup_once_the_order_is_complete() {
    let d = decide(
        vec![j(
            "junction_1",
            0.0,
            0.0,
            0.0,
            &["right --- pickup", "left --- hamburger_store"],
        )],
        Order::default(),
    );
    assert_eq!(d.action, act("right---pickup"));
    assert_eq!(d.code, "3|||5");
    assert_eq!(rule_of(&d), "pickup-here");
}

#[test]
fn complete_order_heads_for_the_nearest_pickup_junction() {
    let d = decide(
        vec![
            j(
                "junction_1",
                0.0,
                0.0,
                0.0,
                &["left --- cafe", "right --- pharmacy"],
            ),
            j("junction_2", 0.0, 5.0, 0.0, &["left --- pickup"]),
            j("junction_3", 0.0, -2.0, 0.0, &["straight --- pickup"]),
        ],
        Order::default(),
    );
    assert_eq!(d.action, act("right---continue"));
    assert_eq!(rule_of(&d), "head-to-pickup");
    assert!(d.reason.contains("junction_3"), "{}", d.reason);
    // No pickup known: explore, never a store.
    let d = decide(
        vec![j(
            "junction_1",
            0.0,
            0.0,
            0.0,
            &["left --- cafe", "straight --- pharmacy"],
        )],
        Order::default(),
    );
    assert_eq!(d.action, act("straight---continue"));
    assert_eq!(rule_of(&d), "explore-untried");
}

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

fn authors_map() -> SemanticMap {
    SemanticMap::load(Path::new(MAP)).unwrap()
}

fn authors_facts() -> HistoryFacts {
    let log = parse_text_log(&std::fs::read_to_string(HISTORY).unwrap());
    let mut f = HistoryFacts::from_events(&log.events);
    // The authors' robot logged hundreds of decisions without a new
    // junction or item (the wandering the progress watchdog now stops):
    // these cases check the rules beneath the watchdog, so it starts over.
    assert!(f.stalled(), "the authors' log ends stalled");
    f.decisions_at_progress = f.decisions;
    f
}

fn decide_authors(junction: &str, o: Order, facts: HistoryFacts) -> Decision {
    let map = authors_map();
    let input = DecisionInput {
        order: o,
        junction: map.get(junction).unwrap().clone(),
        map,
        facts,
        pose: None,
    };
    RulePolicy::default().decide(&input).unwrap()
}

#[test]
fn authors_map_fresh_start_at_junction_1() {
    // Scores for (3, 2, 3, 1): cafe 5, convenience 4.5, hamburger 3, pharmacy 1.
    // Cafes at junction_4/7/9/13, none here; nearest to junction_1 is
    // junction_7 (0.628 m; junction_13 is 0.633 m). Bearing 46.7°, heading
    // 88.9° → Δ −42° → right, which junction_1 has.
    let d = decide_authors("junction_1", Order::EXAMPLE, HistoryFacts::default());
    assert_eq!(d.action, act("right---continue"));
    assert!(
        d.reason.contains("(junction_7, left, cafe)"),
        "{}",
        d.reason
    );
    assert!(d.reason.contains("-42°"), "{}", d.reason);
}

#[test]
fn authors_map_enters_the_cafe_at_junction_4() {
    // Cafe straight at junction_4 ties with the other cafes at score 5: here wins.
    let d = decide_authors("junction_4", Order::EXAMPLE, HistoryFacts::default());
    assert_eq!(d.action, act("straight---cafe"));
    assert_eq!(d.code, "2|||4");
}

#[test]
fn authors_history_marks_the_cafe_at_junction_4_visited() {
    // The log entered (junction_4, straight, cafe) and (junction_9, right, cafe).
    // Left: junction_7 (3.63 m) and junction_13 (3.50 m) → junction_13,
    // bearing 90.0°, heading −0.9° → Δ +91° → left.
    let d = decide_authors("junction_4", Order::EXAMPLE, authors_facts());
    assert_eq!(d.action, act("left---continue"));
    assert!(
        d.reason.contains("(junction_13, right, cafe)"),
        "{}",
        d.reason
    );
}

#[test]
fn authors_history_at_junction_10_and_junction_8() {
    // junction_10 faces west (−179.6°); nearest unvisited cafe junction_7 at
    // bearing 90.0° → Δ −90.4° → right.
    let d = decide_authors("junction_10", Order::EXAMPLE, authors_facts());
    assert_eq!(d.action, act("right---continue"));
    assert!(d.reason.contains("junction_7"), "{}", d.reason);
    // One hamburger left; junction_8's own hamburger store was entered, so
    // head for junction_5 (3.52 m, bearing −90°, heading 0.3°) → right, past it.
    let d = decide_authors("junction_8", order(1, 0, 0, 0), authors_facts());
    assert_eq!(d.action, act("right---continue"));
    assert!(
        d.reason.contains("(junction_5, left, hamburger_store)"),
        "{}",
        d.reason
    );
}

#[test]
fn authors_map_pickup_when_complete() {
    assert_eq!(
        decide_authors("junction_12", Order::default(), HistoryFacts::default()).action,
        act("straight---pickup")
    );
    assert_eq!(
        decide_authors("junction_2", Order::default(), HistoryFacts::default()).code,
        "3|||5"
    );
    // From junction_1 the nearest pickup junction is junction_8 (1.60 m vs
    // 1.63 m for junction_2): bearing 15.7°, heading 88.9° → Δ −73° → right.
    let d = decide_authors("junction_1", Order::default(), HistoryFacts::default());
    assert_eq!(d.action, act("right---continue"));
    assert!(d.reason.contains("junction_8"), "{}", d.reason);
    // While shopping, junction_12's pickup branch is avoided.
    let d = decide_authors("junction_12", order(0, 0, 0, 1), HistoryFacts::default());
    assert_ne!(d.action.direction, Direction::Straight);
}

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
