//! The topological map and the graph policy: building from recorded
//! histories (canopy's and the authors' text log), shortest-path choices on
//! hand-built maps with known answers, frontier choice, replanning after a
//! failed store, the pickup, and the file.

use canopy_nodes::domain::{Direction, NextAction, Order, StoreType, Target};
use canopy_nodes::history::{parse_text_log, Event, EventKind, HistoryClock, HistoryFacts};
use canopy_nodes::policy::graph::{GoalKind, GraphPolicy, Plan};
use canopy_nodes::policy::{validate, DecisionInput, Policy};
use canopy_nodes::semantic_map::{JunctionRecord, RobotPose2d, SemanticMap};
use canopy_nodes::topo_map::{drive_distance, TopoMap, TopoMapError};
use std::f64::consts::{FRAC_PI_2, PI};
use std::path::Path;

const HISTORY: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/original/historical_robot_trajectory.json"
);

use Direction::{Left, Right, Straight};

fn pose(x: f64, y: f64, yaw: f64) -> RobotPose2d {
    RobotPose2d { x, y, z: 0.0, yaw }
}

fn j(name: &str, p: RobotPose2d, pairs: &[&str]) -> JunctionRecord {
    let mut v: Vec<String> = pairs.iter().map(|s| s.to_string()).collect();
    v.sort();
    JunctionRecord {
        name: name.into(),
        poi_pairs: v,
        created_at_unix: 0.0,
        robot_pose_2d: p,
        tag_ids: Vec::new(),
    }
}

/// A record taken at the origin facing north, where most of these malls
/// start.
fn at_origin_north(name: &str, pairs: &[&str]) -> JunctionRecord {
    j(name, pose(0.0, 0.0, FRAC_PI_2), pairs)
}

fn visit(t: f64, r: &JunctionRecord) -> Event {
    HistoryClock::new(0.0).event(
        t,
        EventKind::JunctionVisit {
            junction: r.name.clone(),
            pose: r.robot_pose_2d,
            pairs: r.poi_pairs.clone(),
        },
    )
}

fn decision(t: f64, junction: &str, d: Direction, target: Target) -> Event {
    HistoryClock::new(0.0).event(
        t,
        EventKind::Decision {
            junction: junction.into(),
            action: NextAction::new(d, target),
            policy: "test".into(),
            reason: String::new(),
        },
    )
}

fn entry(t: f64, junction: &str, d: Direction, s: StoreType, ok: bool) -> Event {
    entry_missed(t, junction, d, s, ok, false)
}

fn entry_missed(
    t: f64,
    junction: &str,
    d: Direction,
    s: StoreType,
    ok: bool,
    missed: bool,
) -> Event {
    HistoryClock::new(0.0).event(
        t,
        EventKind::StoreEntry {
            junction: junction.into(),
            direction: d,
            store: s,
            success: ok,
            missed,
        },
    )
}

fn order(h: u32, ic: u32, hc: u32, m: u32) -> Order {
    Order::new(h, ic, hc, m)
}

fn input(
    here: &JunctionRecord,
    all: &[JunctionRecord],
    o: Order,
    events: &[Event],
) -> DecisionInput {
    DecisionInput {
        order: o,
        junction: here.clone(),
        map: SemanticMap {
            junctions: all.to_vec(),
        },
        facts: HistoryFacts::from_events(events),
        pose: None,
    }
}

fn decide(topo: &TopoMap, inp: &DecisionInput) -> (NextAction, String) {
    let mut g = GraphPolicy::new(topo.clone());
    let d = g.decide(inp).unwrap();
    validate(&d.action, &inp.junction, &inp.order).unwrap();
    (d.action, d.reason)
}

/// The plan of a fresh graph policy over `topo` (which must find one).
fn plan_of(topo: &TopoMap, inp: &DecisionInput) -> Plan {
    GraphPolicy::new(topo.clone())
        .plan(inp)
        .unwrap()
        .expect("a plan")
}

/// Driving on through branch `d`.
fn go(d: Direction) -> NextAction {
    NextAction::new(d, Target::Continue)
}

/// Entering the store `s` down branch `d`.
fn enter(d: Direction, s: StoreType) -> NextAction {
    NextAction::new(d, Target::Store(s))
}

/// The goal of entering `store` down `junction`'s branch `direction`.
fn store_goal(junction: &str, direction: Direction, store: StoreType) -> GoalKind {
    GoalKind::Store {
        junction: junction.into(),
        direction,
        store,
    }
}

/// The goal of trying `junction`'s untried branch `direction`.
fn frontier_goal(junction: &str, direction: Direction) -> GoalKind {
    GoalKind::Frontier {
        junction: junction.into(),
        direction,
    }
}

/// [`decide`] at `here` with order `o` and no history.
fn decide_at(
    topo: &TopoMap,
    here: &JunctionRecord,
    all: &[JunctionRecord],
    o: Order,
) -> (NextAction, String) {
    decide(topo, &input(here, all, o, &[]))
}

/// The plan's goal is `want`.
fn assert_goal(p: &Plan, want: GoalKind) {
    assert_eq!(p.goal, want, "{}", p.why);
}

fn near(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

#[test]
fn drive_distance_is_forward_plus_lateral_in_the_first_heading() {
    // Facing north, 0.5 m on, turn left, 2 m west: 0.5 + 2.
    let a = pose(0.0, 0.0, FRAC_PI_2);
    let b = pose(-2.0, 0.5, PI);
    assert!(near(drive_distance(a, b), 2.5));
    assert!(near(
        drive_distance(pose(0.0, 0.0, 0.0), pose(3.0, 0.0, 0.0)),
        3.0
    ));
}

#[test]
fn a_recorded_history_becomes_nodes_edges_and_frontiers() {
    let a = at_origin_north("junction_1", &["left --- cafe", "right --- pharmacy"]);
    let b = j(
        "junction_2",
        pose(-2.0, 0.45, PI),
        &["left --- pickup", "straight --- hamburger_store"],
    );
    let c = j(
        "junction_3",
        pose(-2.45, -3.0, -FRAC_PI_2),
        &["left --- cafe"],
    );
    let ev = vec![
        visit(10.0, &a),
        decision(10.0, "junction_1", Left, Target::Store(StoreType::Cafe)),
        entry(20.0, "junction_1", Left, StoreType::Cafe, true),
        visit(50.0, &b),
        decision(50.0, "junction_2", Left, Target::Continue),
        visit(70.0, &c),
    ];
    let m = TopoMap::from_events(&ev);
    assert_eq!(m.nodes.len(), 3);
    assert_eq!(m.edges.len(), 2);
    let e1 = m.edge("junction_1", Left).unwrap();
    assert_eq!(e1.to, "junction_2");
    assert!(near(e1.distance_m, 0.45 + 2.0));
    assert_eq!(e1.time_s, Some(40.0));
    assert!(e1.via_store);
    let e2 = m.edge("junction_2", Left).unwrap();
    assert_eq!(e2.to, "junction_3");
    // Facing west: forward 0.45, lateral 3.45.
    assert!(near(e2.distance_m, 0.45 + 3.45));
    assert!(!e2.via_store);
    let f: Vec<(String, Direction)> = m
        .frontiers
        .iter()
        .map(|f| (f.from.clone(), f.direction))
        .collect();
    assert_eq!(
        f,
        [
            ("junction_1".to_string(), Right),
            ("junction_2".to_string(), Straight),
            ("junction_3".to_string(), Left)
        ]
    );
    let s = m.store("junction_1", Left, StoreType::Cafe).unwrap();
    assert_eq!((s.entered, s.failed), (1, 0));
}

#[test]
fn the_authors_text_log_gives_transitions_with_distances_but_no_times() {
    let text = std::fs::read_to_string(HISTORY).unwrap();
    let log = parse_text_log(&text);
    let m = TopoMap::from_events(&log.events);
    // The authors' run mapped junctions 1..; every decision line followed
    // by a junction line is a transition.
    assert!(m.nodes.len() >= 9, "{}", m.nodes.len());
    assert!(m.edges.len() >= 8, "{}", m.edges.len());
    // junction 5 (1.556, -2.776, yaw 0.020) -left-> junction 6 (2.014, 0.307):
    // forward ≈ 0.52, lateral ≈ 3.07 in junction 5's heading.
    let e = m.edge("junction_5", Left).expect("junction_5 left");
    assert_eq!(e.to, "junction_6");
    let want = drive_distance(pose(1.556, -2.776, 0.020), pose(2.014, 0.307, 1.570));
    assert!((e.distance_m - want).abs() < 1e-9 && (3.4..3.8).contains(&e.distance_m));
    // junction 1 -left (into the convenience store on the way)-> junction 2.
    let e = m.edge("junction_1", Left).unwrap();
    assert_eq!(e.to, "junction_2");
    // Decision lines are stamped on the ROS clock (1970), junction lines on
    // the wall clock (docs/original-stack.md O1): no edge time is believable.
    assert!(m.edges.iter().all(|e| e.time_s.is_none()));
    // Every edge joins known nodes, at most one per branch.
    for (i, e) in m.edges.iter().enumerate() {
        assert!(m.nodes.contains_key(&e.from) && m.nodes.contains_key(&e.to));
        assert!(!m.edges[..i]
            .iter()
            .any(|o| o.from == e.from && o.direction == e.direction));
    }
}

#[test]
fn driving_that_disagrees_replaces_the_edge() {
    let a = j("junction_1", pose(0.0, 0.0, 0.0), &["left --- cafe"]);
    let b = j(
        "junction_2",
        pose(2.0, 2.0, FRAC_PI_2),
        &["straight --- pickup"],
    );
    let c = j(
        "junction_9",
        pose(2.6, 2.0, FRAC_PI_2),
        &["straight --- pickup"],
    );
    let ev = vec![
        visit(0.0, &a),
        decision(0.0, "junction_1", Left, Target::Continue),
        visit(10.0, &b),
        decision(10.0, "junction_2", Straight, Target::Pickup),
        visit(20.0, &a),
        decision(20.0, "junction_1", Left, Target::Continue),
        visit(30.0, &b),
    ];
    let mut m = TopoMap::from_events(&ev);
    assert_eq!(m.edge("junction_1", Left).unwrap().times, 2);
    assert_eq!(m.forgotten, 0);
    // Same branch, another junction (a misread or a drifted merge).
    for e in [
        visit(40.0, &a),
        decision(40.0, "junction_1", Left, Target::Continue),
        visit(50.0, &c),
    ] {
        m.apply(&e);
    }
    let e = m.edge("junction_1", Left).unwrap();
    assert_eq!((e.to.as_str(), e.times), ("junction_9", 1));
    assert_eq!(m.forgotten, 1);
    assert_eq!(m.edges.iter().filter(|e| e.from == "junction_1").count(), 1);
}

#[test]
fn a_failed_store_entry_is_no_transition() {
    let a = j("junction_1", pose(0.0, 0.0, 0.0), &["left --- cafe"]);
    let b = j("junction_2", pose(2.0, 2.0, FRAC_PI_2), &["left --- cafe"]);
    let m = TopoMap::from_events(&[
        visit(0.0, &a),
        decision(0.0, "junction_1", Left, Target::Store(StoreType::Cafe)),
        entry(5.0, "junction_1", Left, StoreType::Cafe, false),
        visit(30.0, &b),
    ]);
    assert!(m.edges.is_empty());
    assert_eq!(
        m.store("junction_1", Left, StoreType::Cafe).unwrap().failed,
        1
    );
}

/// A miss (the store's icon on neither scan: it lies further on) ends
/// facing along the branch and the tree drives on, so the next junction
/// is where the branch leads: the transition is kept, the failure counted.
#[test]
fn a_missed_store_entry_is_still_the_transition() {
    let a = j("junction_1", pose(0.0, 0.0, 0.0), &["left --- cafe"]);
    let b = j("junction_2", pose(0.5, 2.5, FRAC_PI_2), &["left --- cafe"]);
    let m = TopoMap::from_events(&[
        visit(0.0, &a),
        decision(0.0, "junction_1", Left, Target::Store(StoreType::Cafe)),
        entry_missed(25.0, "junction_1", Left, StoreType::Cafe, false, true),
        visit(31.0, &b),
    ]);
    let e = m.edge("junction_1", Left).expect("the driven branch");
    assert_eq!(e.to, "junction_2");
    assert!(e.via_store);
    assert_eq!((e.distance_m * 10.0).round(), 30.0);
    let o = m.store("junction_1", Left, StoreType::Cafe).unwrap();
    assert_eq!((o.entered, o.failed), (0, 1));
}

/// A hand-built mall of records (headings matter, positions only for
/// estimates): A here; A-left->B 2 m, A-right->C 5 m, B-straight->D 2 m,
/// C-left->D 1 m; D signs a hamburger store on its right.
fn diamond(ab: f64) -> (Vec<JunctionRecord>, TopoMap) {
    let a = at_origin_north("A", &["left --- cafe", "right --- pharmacy"]);
    let b = j("B", pose(-2.0, 0.5, PI), &["straight --- cafe"]);
    let c = j("C", pose(2.0, 0.5, 0.0), &["left --- cafe"]);
    let d = j(
        "D",
        pose(0.0, 3.0, FRAC_PI_2),
        &["right --- hamburger_store"],
    );
    let all = vec![a, b, c, d];
    let mut m = TopoMap::new();
    for r in &all {
        m.apply(&visit(0.0, r));
    }
    for (from, dir, to, len) in [
        ("A", Left, "B", ab),
        ("A", Right, "C", 5.0),
        ("B", Straight, "D", 2.0),
        ("C", Left, "D", 1.0),
    ] {
        m.edges.push(canopy_nodes::topo_map::TopoEdge {
            from: from.into(),
            direction: dir,
            to: to.into(),
            distance_m: len,
            time_s: None,
            times: 1,
            via_store: false,
        });
    }
    (all, m)
}

/// One junction approached from two sides is two records; a branch driven
/// from one (east, from the record facing east) is the same corridor for
/// the other (its right, facing north): the plan drives it as measured,
/// and it is not an untried branch.
#[test]
fn a_branch_driven_from_another_side_of_the_junction_is_known() {
    let a = at_origin_north("A", &["right --- cafe"]);
    // The same junction centre (0, 0.45), approached heading east.
    let a2 = j("A2", pose(-0.45, 0.45, 0.0), &["straight --- pharmacy"]);
    let b = j("B", pose(2.05, 0.45, 0.0), &["left --- hamburger_store"]);
    let all = vec![a, a2, b];
    let m = TopoMap::from_events(&[
        visit(0.0, &all[1]),
        decision(0.0, "A2", Straight, Target::Continue),
        visit(10.0, &all[2]),
        visit(20.0, &all[0]),
    ]);
    assert_eq!(m.edge("A2", Straight).map(|e| e.to.as_str()), Some("B"));
    assert!(m.edge("A", Right).is_none());
    let inp = input(&all[0], &all, order(2, 0, 0, 0), &[]);
    let p = plan_of(&m, &inp);
    assert!(!p.estimated, "{}", p.why);
    assert_eq!(p.path.len(), 1, "{}", p.why);
    assert_eq!(
        (p.path[0].junction.as_str(), p.path[0].direction),
        ("A", Right)
    );
    assert!(
        (p.path[0].distance_m.unwrap() - 2.5).abs() < 1e-9,
        "{:?}",
        p.path
    );
    assert_eq!(p.action, go(Right), "{}", p.why);
    // Without the junction merge the same plan is an estimate through an
    // untried branch.
    let mut g = GraphPolicy::new(m.clone());
    g.params.same_junction_m = 0.0;
    let p = g.plan(&inp).unwrap().expect("a plan");
    assert!(p.estimated, "{}", p.why);
}

#[test]
fn the_shortest_driven_path_wins() {
    // A→B→D 2 + 2 = 4 < A→C→D 5 + 1 = 6: take left.
    let (all, m) = diamond(2.0);
    let inp = input(&all[0], &all, order(2, 0, 0, 0), &[]);
    let (a, why) = decide(&m, &inp);
    assert_eq!(a, go(Left), "{why}");
    assert!(why.starts_with("[graph-store]"), "{why}");
    assert!(why.contains("A -left-> B -straight-> D"), "{why}");
    let plan = plan_of(&m, &inp);
    assert!(near(plan.cost_m, 4.0) && !plan.estimated);
    assert_eq!(plan.goal, store_goal("D", Right, StoreType::HamburgerStore));
    // A longer A→B (10 + 2 = 12 > 6): take right.
    let (all, m) = diamond(10.0);
    let (a, why) = decide_at(&m, &all[0], &all, order(2, 0, 0, 0));
    assert_eq!(a, go(Right), "{why}");
    assert!(why.contains("A -right-> C -left-> D"), "{why}");
    // At D itself: enter.
    let (a, _) = decide_at(&m, &all[3], &all, order(2, 0, 0, 0));
    assert_eq!(a, enter(Right, StoreType::HamburgerStore));
}

#[test]
fn a_store_here_beats_a_store_further_on_and_score_breaks_cost_ties() {
    let (all, m) = diamond(2.0);
    // Coffee and medicine wanted: both stores of A are here (cost 0); the
    // cafe scores 2, the pharmacy 1.
    let (a, _) = decide_at(&m, &all[0], &all, order(0, 1, 1, 1));
    assert_eq!(a, enter(Left, StoreType::Cafe));
}

#[test]
fn frontier_choice_when_no_known_store_can_supply() {
    // Nothing sells medicine except A's pharmacy; entered already.
    let (all, mut m) = diamond(2.0);
    m.apply(&entry(1.0, "A", Right, StoreType::Pharmacy, true));
    // Remove A-right so A has an untried branch: the nearest frontier is here.
    m.edges.retain(|e| !(e.from == "A" && e.direction == Right));
    let (a, why) = decide_at(&m, &all[0], &all, order(0, 0, 0, 1));
    assert_eq!(a, go(Right), "{why}");
    assert!(why.starts_with("[graph-explore]"), "{why}");
    // With every branch of A, B and C driven, the only untried branch is
    // D's right (4 m away through B): go there.
    let (all, mut m) = diamond(2.0);
    m.apply(&entry(1.0, "A", Right, StoreType::Pharmacy, true));
    let inp = input(&all[0], &all, order(0, 0, 0, 1), &[]);
    let plan = plan_of(&m, &inp);
    assert_eq!(plan.goal, frontier_goal("D", Right));
    assert_eq!(plan.action, go(Left));
}

fn edge(m: &mut TopoMap, from: &str, d: Direction, to: &str, len: f64) {
    m.edges.push(canopy_nodes::topo_map::TopoEdge {
        from: from.into(),
        direction: d,
        to: to.into(),
        distance_m: len,
        time_s: None,
        times: 1,
        via_store: false,
    });
}

#[test]
fn replanning_after_a_failed_store() {
    // The diamond, plus E (reached by C-straight, 1 m) whose straight
    // hamburger store is estimated where D's is: D's centre (0, 3.45) + 1 m
    // east = (1, 3.45); E faces west from (2.45, 3.45): centre (2, 3.45),
    // straight → (1, 3.45). And F, a hamburger store 8 m past B.
    let (mut all, mut m) = diamond(2.0);
    let e = j("E", pose(2.45, 3.45, PI), &["straight --- hamburger_store"]);
    let f = j("F", pose(-6.0, 0.5, PI), &["left --- hamburger_store"]);
    all[2] = j(
        "C",
        pose(2.0, 0.5, 0.0),
        &["left --- cafe", "straight --- cafe"],
    );
    all.push(e.clone());
    all.push(f.clone());
    m.apply(&visit(0.0, &e));
    m.apply(&visit(0.0, &f));
    m.apply(&visit(0.0, &all[2]));
    edge(&mut m, "C", Straight, "E", 1.0);
    edge(&mut m, "B", Left, "F", 8.0);
    let inp = input(&all[0], &all, order(2, 0, 0, 0), &[]);
    let goal = |m: &TopoMap| plan_of(m, &inp);
    let store = |j: &str, d| store_goal(j, d, StoreType::HamburgerStore);
    // D (4 m) first, E (6 m) next, F (10 m) last.
    assert_eq!(goal(&m).goal, store("D", Right));
    // D's entry fails: D is given up; E looks at the same store, 6 + 8 m
    // penalty = 14 m > F's 10 m: F.
    m.apply(&entry(9.0, "D", Right, StoreType::HamburgerStore, false));
    let p = goal(&m);
    assert_goal(&p, store("F", Left));
    assert!(near(p.cost_m, 10.0));
    assert_eq!(p.action, go(Left));
    // F fails too: E, with its penalty, is all that is left.
    m.apply(&entry(19.0, "F", Left, StoreType::HamburgerStore, false));
    let p = goal(&m);
    assert_goal(&p, store("E", Straight));
    assert!(near(p.cost_m, 14.0));
    assert_eq!(p.action, go(Right));
}

/// A visit that looked the whole shelf over (`shelf_done`) saw none of
/// what is still wanted: the same store seen from another record (E's
/// straight, estimated where D's right is) cannot supply it either, so an
/// untried branch comes first, and the store only when nothing else is
/// left. (Re-entering it from each new record, one record per approach
/// heading, looped a 6 x 2 mall past its time bound.)
#[test]
fn a_store_whose_shelf_was_looked_over_is_the_last_resort() {
    let (mut all, mut m) = diamond(2.0);
    let e = j("E", pose(2.45, 3.45, PI), &["straight --- hamburger_store"]);
    all[2] = j(
        "C",
        pose(2.0, 0.5, 0.0),
        &["left --- cafe", "straight --- cafe"],
    );
    all.push(e.clone());
    m.apply(&visit(0.0, &e));
    m.apply(&visit(0.0, &all[2]));
    edge(&mut m, "C", Straight, "E", 1.0);
    let hamburger = StoreType::HamburgerStore;
    let events = vec![
        decision(1.0, "D", Right, Target::Store(hamburger)),
        entry(5.0, "D", Right, hamburger, true),
        HistoryClock::new(0.0).event(30.0, EventKind::VisitEnded { shelf_done: true }),
    ];
    for ev in &events {
        m.apply(ev);
    }
    let inp = input(&all[0], &all, order(2, 0, 0, 0), &events);
    let p = plan_of(&m, &inp);
    assert!(
        matches!(p.goal, GoalKind::Frontier { .. }),
        "an untried branch first: {}",
        p.why
    );
    // Every branch driven: E's view of the store is all that is left.
    edge(&mut m, "D", Right, "E", 2.0);
    edge(&mut m, "E", Straight, "D", 2.0);
    let p = plan_of(&m, &inp);
    assert_goal(&p, store_goal("E", Straight, hamburger));
    assert!(p.why.contains("looked over from another side"), "{}", p.why);
    // A visit cut short (wanted stock may be left) is no such evidence:
    // E's view competes as a fresh store again.
    let mut events = events;
    events[2] = HistoryClock::new(0.0).event(30.0, EventKind::VisitEnded { shelf_done: false });
    let inp = input(&all[0], &all, order(2, 0, 0, 0), &events);
    let p = plan_of(&m, &inp);
    assert_goal(&p, store_goal("E", Straight, hamburger));
    assert!(
        p.why.starts_with("[graph-store] the remaining"),
        "{}",
        p.why
    );
}

#[test]
fn a_store_that_had_some_is_reentered_when_nothing_else_is_left() {
    // One record, its only branch driven (a loop back to itself), its cafe
    // entered once and one hot coffee collected; one more is wanted.
    let a = j("A", pose(0.0, 0.0, 0.0), &["left --- cafe"]);
    let all = vec![a.clone()];
    let mut ev = vec![
        visit(0.0, &a),
        decision(0.0, "A", Left, Target::Store(StoreType::Cafe)),
        entry(5.0, "A", Left, StoreType::Cafe, true),
        HistoryClock::new(0.0).event(
            9.0,
            EventKind::Collected {
                items: order(0, 0, 1, 0),
            },
        ),
        visit(30.0, &a),
    ];
    let mut m = TopoMap::from_events(&ev);
    assert_eq!(
        m.store("A", Left, StoreType::Cafe).unwrap().collected,
        order(0, 0, 1, 0)
    );
    let inp = input(&a, &all, order(0, 0, 1, 0), &ev);
    let (act, why) = decide(&m, &inp);
    assert_eq!(act, enter(Left, StoreType::Cafe), "{why}");
    assert!(why.starts_with("[graph-reenter]"), "{why}");
    // Not for an item it never had, and only once more.
    let inp_iced = input(&a, &all, order(0, 1, 0, 0), &ev);
    let (act, _) = decide(&m, &inp_iced);
    assert_eq!(act, go(Left));
    ev.push(entry(40.0, "A", Left, StoreType::Cafe, true));
    m.apply(&ev[ev.len() - 1]);
    let inp = input(&a, &all, order(0, 0, 1, 0), &ev);
    let (act, why) = decide(&m, &inp);
    assert_eq!(act, go(Left), "{why}");
    assert!(why.starts_with("[graph-fallback]"), "{why}");
}

#[test]
fn another_view_of_an_entered_store_costs_a_penalty() {
    // The cafe behind A's left was entered. A's junction centre is
    // (0, 0.45), the cafe estimated 1 m west: (-1, 0.45). C2 approaches the
    // same corridor facing east from (-2.45, 0.45): centre (-2, 0.45), its
    // straight cafe estimated at (-1, 0.45): the same store, seen from the
    // other side (it may show what the first view missed): cost 0 + 4 m.
    let a = at_origin_north("A", &["left --- cafe"]);
    let c2 = j(
        "C2",
        pose(-2.45, 0.45, 0.0),
        &["straight --- cafe", "left --- pickup"],
    );
    let all = vec![c2.clone(), a.clone()];
    let mut m = TopoMap::new();
    m.apply(&visit(0.0, &a));
    m.apply(&entry(1.0, "A", Left, StoreType::Cafe, true));
    m.apply(&visit(5.0, &c2));
    let inp = input(&c2, &all, order(0, 1, 0, 0), &[]);
    let p = plan_of(&m, &inp);
    assert!(near(p.cost_m, 4.0), "{}", p.why);
    assert_eq!(p.action, enter(Straight, StoreType::Cafe));
    // Another cafe 3 m away, fresh, wins over the second view.
    let b = j("B", pose(-2.45, 3.45, 0.0), &["right --- cafe"]);
    let all = vec![c2.clone(), a.clone(), b.clone()];
    m.apply(&visit(6.0, &b));
    edge(&mut m, "C2", Straight, "B", 3.0);
    let (act, why) = decide_at(&m, &c2, &all, order(0, 1, 0, 0));
    assert_eq!(act, go(Straight), "{why}");
    assert!(why.contains("(B, right, cafe)"), "{why}");
}

#[test]
fn the_pickup_when_the_order_is_complete() {
    let (mut all, m) = diamond(2.0);
    all[3] = j("D", pose(0.0, 3.0, FRAC_PI_2), &["straight --- pickup"]);
    let (a, why) = decide_at(&m, &all[0], &all, order(0, 0, 0, 0));
    assert_eq!(a, go(Left), "{why}");
    assert!(why.starts_with("[graph-pickup]"), "{why}");
    let (a, _) = decide_at(&m, &all[3], &all, order(0, 0, 0, 0));
    assert_eq!(a, NextAction::new(Straight, Target::Pickup));
}

#[test]
fn a_goal_with_no_driven_path_is_estimated_through_a_frontier() {
    // No edges at all: the hamburger store at D is costed through one of
    // A's untried branches, an estimate the reason says is one.
    let (all, _) = diamond(2.0);
    let mut m = TopoMap::new();
    for r in &all {
        m.apply(&visit(0.0, r));
    }
    let inp = input(&all[0], &all, order(1, 0, 0, 0), &[]);
    let plan = plan_of(&m, &inp);
    assert!(plan.estimated);
    assert_eq!(plan.action.target, Target::Continue);
    let (_, why) = decide(&m, &inp);
    assert!(why.contains("estimated"), "{why}");
}

#[test]
fn the_file_round_trips_and_bad_files_are_located_errors() {
    let (_, m) = diamond(2.0);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("topo_map.json");
    m.save(&p).unwrap();
    let back = TopoMap::load(&p).unwrap();
    assert_eq!(back.edges, m.edges);
    assert_eq!(back.nodes, m.nodes);
    assert_eq!(
        TopoMap::path_beside(&dir.path().join("semantic_map.json")),
        p
    );

    std::fs::write(&p, "{\"version\": 1, \"nodes\": {}, \"edges\": [").unwrap();
    match TopoMap::load(&p) {
        Err(TopoMapError::Json(j)) => assert_eq!(j.line, 1),
        other => panic!("{other:?}"),
    }
    let mut bad = m.clone();
    bad.edges[0].to = "nowhere".into();
    std::fs::write(&p, serde_json::to_string(&bad).unwrap()).unwrap();
    let e = TopoMap::load(&p).unwrap_err().to_string();
    assert!(e.contains("nowhere") && e.contains("not a node"), "{e}");
    let e = TopoMap::load(Path::new("/nonexistent/topo_map.json"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/topo_map.json"), "{e}");
}

#[test]
fn visits_needed_and_the_gain_of_a_store_on_known_orders() {
    use canopy_nodes::policy::graph::{leaves_own_items, visits_needed};
    use canopy_nodes::policy::rule::WeightTable;
    let w = WeightTable::default();
    let all = StoreType::ALL;
    let visit_gain =
        |w: &WeightTable, s, o: &Order| canopy_nodes::policy::graph::visit_gain(w, &all, s, o);
    let visits_needed = |w: &WeightTable, r| visits_needed(w, &all, r);
    // The original's order: a hamburger store, a cafe and one more for the
    // medicine (a pharmacy, or a convenience store's one unit).
    assert_eq!(visits_needed(&w, [3, 2, 3, 1]), 3);
    assert_eq!(visits_needed(&w, [0, 0, 0, 0]), 0);
    // One of each: a convenience store alone.
    assert_eq!(visits_needed(&w, [1, 1, 1, 1]), 1);
    // Three medicines: a pharmacy (a convenience store would take three visits).
    assert_eq!(visits_needed(&w, [0, 0, 0, 3]), 1);
    // Each store of the original's order saves one of the three visits.
    for s in [
        StoreType::HamburgerStore,
        StoreType::Cafe,
        StoreType::Pharmacy,
        StoreType::ConvenienceStore,
    ] {
        assert_eq!(visit_gain(&w, s, &Order::EXAMPLE), 1, "{s}");
    }
    // One iced and two hot coffees: a cafe supplies all; a convenience
    // store one of each, after which a second visit is still needed.
    assert_eq!(visit_gain(&w, StoreType::Cafe, &order(0, 1, 2, 0)), 1);
    assert_eq!(
        visit_gain(&w, StoreType::ConvenienceStore, &order(0, 1, 2, 0)),
        0
    );
    assert_eq!(
        visit_gain(&w, StoreType::ConvenienceStore, &order(0, 1, 1, 0)),
        1
    );
    assert_eq!(visit_gain(&w, StoreType::Pharmacy, &order(0, 1, 2, 0)), 0);
    // A hamburger and a medicine: a convenience store would do both, so a
    // hamburger store saves nothing when one is counted on, and one visit
    // when only the dedicated stores are.
    assert_eq!(
        visit_gain(&w, StoreType::HamburgerStore, &order(1, 0, 0, 1)),
        0
    );
    let dedicated = [
        StoreType::HamburgerStore,
        StoreType::Cafe,
        StoreType::Pharmacy,
    ];
    assert_eq!(
        canopy_nodes::policy::graph::visit_gain(
            &w,
            &dedicated,
            StoreType::HamburgerStore,
            &order(1, 0, 0, 1)
        ),
        1
    );
    // Partial supply of its own items: a convenience store for two hot
    // coffees, not for one; a cafe never.
    assert!(leaves_own_items(
        &w,
        StoreType::ConvenienceStore,
        &order(0, 1, 2, 0)
    ));
    assert!(!leaves_own_items(
        &w,
        StoreType::ConvenienceStore,
        &order(0, 1, 1, 0)
    ));
    assert!(!leaves_own_items(&w, StoreType::Cafe, &order(0, 3, 4, 0)));
}

#[test]
fn a_store_here_that_saves_no_visit_gives_way_to_an_untried_branch_once() {
    // One iced and two hot coffees wanted; A signs a convenience store
    // (one of each: a cafe would still be needed) down its only branch.
    let a = j(
        "A",
        pose(0.0, 0.0, -FRAC_PI_2),
        &["left --- convenience_store"],
    );
    let all = vec![a.clone()];
    let m = TopoMap::from_events(&[visit(0.0, &a)]);
    let (act, why) = decide_at(&m, &a, &all, order(0, 1, 2, 0));
    assert_eq!(act, go(Left), "{why}");
    assert!(why.starts_with("[graph-explore]"), "{why}");
    assert!(why.contains("would save no later visit"), "{why}");
    // When it saves a visit (one of each wanted), it is entered.
    let (act, why) = decide_at(&m, &a, &all, order(0, 1, 1, 0));
    assert_eq!(act, enter(Left, StoreType::ConvenienceStore), "{why}");
    // Once the branch was driven (back at A with nothing better found), it
    // is entered after all.
    let mut m2 = m.clone();
    edge(&mut m2, "A", Left, "A", 9.0);
    let (act, why) = decide_at(&m2, &a, &all, order(0, 1, 2, 0));
    assert_eq!(act, enter(Left, StoreType::ConvenienceStore), "{why}");
    // A cafe the next junction signs is taken instead: B, reached from A's
    // left, signs a cafe straight on; from B it is entered.
    let b = j("B", pose(2.0, -0.45, 0.0), &["straight --- cafe"]);
    let all = vec![b.clone(), a.clone()];
    let mut m3 = m.clone();
    m3.apply(&visit(1.0, &b));
    edge(&mut m3, "A", Left, "B", 2.0);
    let (act, why) = decide_at(&m3, &b, &all, order(0, 1, 2, 0));
    assert_eq!(act, enter(Straight, StoreType::Cafe), "{why}");
}

#[test]
fn a_store_that_saves_a_visit_beats_a_nearer_one_that_saves_none() {
    // Two coffees wanted (1 iced, 2 hot). Here, a convenience store (saves
    // no visit: +6 m); 2 m on, a cafe (saves one): the cafe, 2 m < 6 m.
    let a = at_origin_north(
        "A",
        &["left --- convenience_store", "straight --- pharmacy"],
    );
    let b = j("B", pose(0.0, 2.0, FRAC_PI_2), &["right --- cafe"]);
    let all = vec![a.clone(), b.clone()];
    let mut m = TopoMap::from_events(&[visit(0.0, &a), visit(1.0, &b)]);
    edge(&mut m, "A", Straight, "B", 2.0);
    edge(&mut m, "A", Left, "A", 9.0);
    let inp = input(&a, &all, order(0, 1, 2, 0), &[]);
    let plan = plan_of(&m, &inp);
    assert_goal(&plan, store_goal("B", Right, StoreType::Cafe));
    assert_eq!(plan.action, go(Straight));
    // With the cafe 7 m on, the convenience store here (6 m) is cheaper.
    let mut m = TopoMap::from_events(&[visit(0.0, &a), visit(1.0, &b)]);
    edge(&mut m, "A", Straight, "B", 7.0);
    edge(&mut m, "A", Left, "A", 9.0);
    let plan = plan_of(&m, &inp);
    assert_eq!(
        plan.action,
        enter(Left, StoreType::ConvenienceStore),
        "{}",
        plan.why
    );
}

#[test]
fn an_untried_branch_into_a_mapped_junction_costs_one_edge_more() {
    // Order complete, no pickup signed. A (facing north at the origin,
    // centre (0, 0.45)) has two untried branches: left leads (one median
    // edge, 2 m, west) to (-2, 0.45), where B, mapped from another side,
    // has its centre; right leads to (2, 0.45), where nothing is mapped.
    // Straight > left > right would pick left; the known ground costs 2 m
    // more, so right.
    let a = at_origin_north("A", &["left --- cafe", "right --- pharmacy"]);
    // B faces south from (-2, 0.9): its centre is (-2, 0.45).
    let b = j("B", pose(-2.0, 0.9, -FRAC_PI_2), &["straight --- cafe"]);
    let c = j("C", pose(5.0, 5.0, 0.0), &["left --- cafe"]);
    let all = vec![a.clone(), b.clone(), c.clone()];
    let mut m = TopoMap::from_events(&[visit(0.0, &b), visit(1.0, &c), visit(2.0, &a)]);
    edge(&mut m, "B", Straight, "C", 2.0);
    edge(&mut m, "C", Left, "A", 2.0);
    let inp = input(&a, &all, order(0, 0, 0, 0), &[]);
    let plan = plan_of(&m, &inp);
    assert_goal(&plan, frontier_goal("A", Right));
    // Without B the tie goes to left (straight > left > right).
    let all = vec![a.clone(), c.clone()];
    let m = TopoMap::from_events(&[visit(1.0, &c), visit(2.0, &a)]);
    let inp = input(&a, &all, order(0, 0, 0, 0), &[]);
    let plan = plan_of(&m, &inp);
    assert_eq!(plan.action, go(Left), "{}", plan.why);
}

#[test]
fn a_new_mission_keeps_the_mall_and_forgets_the_previous_missions_visits() {
    let (all, mut m) = diamond(2.0);
    m.apply(&entry(1.0, "D", Right, StoreType::HamburgerStore, true));
    m.apply(&entry(2.0, "A", Left, StoreType::Cafe, false));
    let fresh = m.clone().for_new_mission();
    assert_eq!(
        (fresh.nodes.len(), fresh.edges.len()),
        (m.nodes.len(), m.edges.len())
    );
    assert!(fresh.store("D", Right, StoreType::HamburgerStore).is_none());
    assert_eq!(fresh.store("A", Left, StoreType::Cafe).unwrap().failed, 1);
    // The first run entered D's hamburger store; the new mission plans to it again.
    let inp = input(&all[0], &all, order(2, 0, 0, 0), &[]);
    let plan = plan_of(&fresh, &inp);
    assert_goal(&plan, store_goal("D", Right, StoreType::HamburgerStore));
}
