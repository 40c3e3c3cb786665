//! The history: one clock, JSON Lines, the original text form, facts.

use canopy_nodes::domain::{Direction, Item, NextAction, Order, Poi, StoreType, Target};
use canopy_nodes::history::{
    parse_text_log, read_any, read_jsonl, render_line, render_text, Event, EventKind, HistoryClock,
    HistoryFacts, HistoryWriter,
};
use canopy_nodes::semantic_map::RobotPose2d;
use chrono::FixedOffset;
use std::path::Path;

const AUTHORS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/original/historical_robot_trajectory.json"
);

fn utc() -> FixedOffset {
    FixedOffset::east_opt(0).unwrap()
}

fn visit(j: &str, x: f64, y: f64, yaw: f64, pairs: &[&str]) -> EventKind {
    EventKind::JunctionVisit {
        junction: j.into(),
        pose: RobotPose2d { x, y, z: 0.0, yaw },
        pairs: pairs.iter().map(|s| s.to_string()).collect(),
    }
}

fn decision(j: &str, d: Direction, t: Target) -> EventKind {
    EventKind::Decision {
        junction: j.into(),
        action: NextAction::new(d, t),
        policy: "rule".into(),
        reason: "r".into(),
    }
}

#[test]
fn renders_the_original_line_formats() {
    // 2025-12-26T12:29:03Z = 1766752143.
    let clock = HistoryClock::new(1766752143.0);
    let ev = clock.event(
        0.4,
        visit(
            "junction_1",
            0.012510634435305281,
            0.3058010681384641,
            1.5510477148395008,
            &["left --- convenience_store", "right --- pharmacy"],
        ),
    );
    assert_eq!(
        render_line(&ev, utc()).unwrap(),
        "[2025-12-26T12:29:03] the robot has stopped at junction 1 (pose: x=0.013, y=0.306, yaw=1.551), and it observes: left --- convenience_store; right --- pharmacy."
    );
    let line = |k| render_line(&clock.event(2.0, k), utc()).unwrap();
    assert_eq!(
        line(decision("junction_1", Direction::Left, Target::Store(StoreType::ConvenienceStore))),
        "[2025-12-26T12:29:05] the robot is turning to the left, and then enter the convenience_store."
    );
    assert_eq!(
        line(decision(
            "junction_1",
            Direction::Straight,
            Target::Continue
        )),
        "[2025-12-26T12:29:05] the robot is going straight forward, and then just continue."
    );
    assert_eq!(
        line(decision("junction_1", Direction::Right, Target::Pickup)),
        "[2025-12-26T12:29:05] the robot is turning to the right, and then enter the pickup."
    );
    let items = Order {
        hamburger: 1,
        medicine: 2,
        ..Order::default()
    };
    assert_eq!(
        line(EventKind::Collected { items }),
        "[2025-12-26T12:29:05] the robot successfully retrieved 1 hamburger, 2 medicine."
    );
    // One clock: a decision 2 s after the visit is stamped 2 s later, never 1970.
    assert!(line(decision("j", Direction::Left, Target::Continue)).starts_with("[2025-12-26"));
    // Events the original never wrote have no text form.
    assert!(render_line(
        &clock.event(
            1.0,
            EventKind::Grasp {
                item: Item::Hamburger,
                success: true
            }
        ),
        utc()
    )
    .is_none());
    // The offset shifts the local time.
    let kst = FixedOffset::east_opt(9 * 3600).unwrap();
    assert!(render_line(&ev, kst)
        .unwrap()
        .starts_with("[2025-12-26T21:29:03]"));
}

/// `ev` is a decision at `junction` to take `action`.
fn assert_decision(ev: &Event, junction: &str, action: &str) {
    match &ev.kind {
        EventKind::Decision {
            junction: j,
            action: a,
            ..
        } => assert_eq!((j.as_str(), a.to_string().as_str()), (junction, action)),
        other => panic!("{other:?}"),
    }
}

#[test]
fn reads_the_authors_text_log() {
    let text = std::fs::read_to_string(AUTHORS).unwrap();
    let log = parse_text_log(&text);
    let lines = text.lines().count();
    assert_eq!(lines, 2746);
    assert_eq!(log.events.len() + log.warnings.len(), lines);
    assert!(
        log.warnings.is_empty(),
        "{:?}",
        &log.warnings[..3.min(log.warnings.len())]
    );
    match &log.events[0].kind {
        EventKind::JunctionVisit {
            junction,
            pose,
            pairs,
        } => {
            assert_eq!(junction, "junction_1");
            assert_eq!((pose.x, pose.y, pose.yaw), (0.013, 0.306, 1.551));
            assert_eq!(pairs, &["left --- convenience_store", "right --- pharmacy"]);
        }
        other => panic!("{other:?}"),
    }
    assert_decision(&log.events[1], "junction_1", "left---convenience_store");
    let facts = HistoryFacts::from_events(&log.events);
    // Each "enter the …" line is a visited instance.
    let enters = text.matches("and then enter the").count();
    assert_eq!(enters, 10);
    assert!(facts.visited_instances.len() <= enters);
    assert!(facts.is_visited(
        "junction_4",
        Direction::Straight,
        Poi::Store(StoreType::Cafe)
    ));
    assert!(facts.is_visited(
        "junction_1",
        Direction::Left,
        Poi::Store(StoreType::ConvenienceStore)
    ));
    assert!(!facts.is_visited("junction_7", Direction::Left, Poi::Store(StoreType::Cafe)));
    assert_eq!(
        facts.decisions as usize,
        text.matches("the robot is ").count()
    );
    assert!(facts.tried("junction_1", Direction::Right).is_some());
    // Bounded: the facts do not grow with the 318 KB log.
    assert_eq!(facts.recent_decisions.len(), 8);
    assert!(facts.tried_branches.len() <= 14 * 3);
    let facts_json = serde_json::to_string(&facts).unwrap();
    assert!(facts_json.len() < 8_000, "{}", facts_json.len());
}

#[test]
fn malformed_text_lines_become_warnings() {
    let text = "\
the robot is turning to the left, and then just continue.
[2025-12-26T12:29:03] the robot is turning to the left, and then just continue.
[2025-12-26T12:29:03] the robot has stopped at junction 1 (pose: x=0.013, y=0.306, yaw=1.551), and it observes: left --- convenience_store.
[2025-13-45T99:29:03] the robot is turning to the left, and then just continue.
[2025-12-26T12:29:04] the robot has stopped at junction 2 (pose: x=abc, y=0.306, yaw=1.551), and it observes: left --- cafe.
[2025-12-26T12:29:05] the robot will move 'up', and then just continue.
[2025-12-26T12:29:06] the robot will move 'right', and then enter the cafe.
[2025-12-26T12:29:07] (next_controller_action malformed) raw: 9|||9
[2025-12-26T12:29:08] The robot receives a command from the user: two burgers
[2025-12-26T12:29:09] the robot successfully retrieved 1 hamburger, 2 medicine.
[2025-12-26T12:29:10] the robot successfully retrieved 1 pizza.
[2025-12-26T12:29:11] the robot is turning to the left, and then enter the bakery.
[2025-12-26T12:29:12] the robot has stopped at junction 3 (pose: x=1, y=2), and it observes: left --- cafe.
[2025-12-26T12:29:1
garbage ] [ ) (pose: observes:
\u{1F354}\u{1F354}
";
    let log = parse_text_log(text);
    let warned: Vec<usize> = log.warnings.iter().map(|w| w.line).collect();
    assert_eq!(warned, vec![1, 2, 4, 5, 6, 8, 11, 12, 13, 14, 15, 16]);
    assert_eq!(log.events.len(), 4);
    assert_decision(&log.events[1], "junction_1", "right---cafe");
    assert!(
        matches!(&log.events[2].kind, EventKind::OrderReceived { text } if text == "two burgers")
    );
    assert!(matches!(&log.events[3].kind, EventKind::Collected { items } if items.medicine == 2));
}

#[test]
fn text_rendering_round_trips_through_the_parser() {
    let clock = HistoryClock::new(1766752143.0);
    let kinds = vec![
        visit(
            "junction_1",
            0.0125,
            0.3058,
            1.551,
            &["left --- cafe", "right --- pickup"],
        ),
        decision(
            "junction_1",
            Direction::Left,
            Target::Store(StoreType::Cafe),
        ),
        EventKind::Collected {
            items: Order {
                iced_coffee: 2,
                ..Order::default()
            },
        },
        visit("junction_2", -1.5, 0.77, -3.1, &["straight --- pharmacy"]),
        decision("junction_2", Direction::Straight, Target::Continue),
    ];
    let events: Vec<Event> = kinds
        .into_iter()
        .enumerate()
        .map(|(i, k)| clock.event(i as f64 * 10.0, k))
        .collect();
    let text = render_text(&events, utc());
    let back = parse_text_log(&text);
    assert!(back.warnings.is_empty(), "{:?}", back.warnings);
    assert_eq!(back.events.len(), events.len());
    for (a, b) in events.iter().zip(&back.events) {
        assert_eq!(a.unix.floor(), b.unix);
        match (&a.kind, &b.kind) {
            (
                EventKind::Decision {
                    action: x,
                    junction: jx,
                    ..
                },
                EventKind::Decision {
                    action: y,
                    junction: jy,
                    ..
                },
            ) => {
                assert_eq!((x, jx), (y, jy));
            }
            (
                EventKind::JunctionVisit {
                    junction: jx,
                    pairs: px,
                    ..
                },
                EventKind::JunctionVisit {
                    junction: jy,
                    pairs: py,
                    ..
                },
            ) => {
                assert_eq!((jx, px), (jy, py));
            }
            (x, y) => assert_eq!(x, y),
        }
    }
}

#[test]
fn jsonl_round_trip_and_flush_per_event() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("history.jsonl");
    let mut w = HistoryWriter::create(&p, HistoryClock::new(1_000_000.0)).unwrap();
    let kinds = vec![
        EventKind::OrderReceived {
            text: "two burgers \"and\" meds\n".into(),
        },
        visit("junction_1", 0.1, 0.2, 0.3, &["left --- hamburger_store"]),
        decision(
            "junction_1",
            Direction::Left,
            Target::Store(StoreType::HamburgerStore),
        ),
        EventKind::StoreEntry {
            junction: "junction_1".into(),
            direction: Direction::Left,
            store: StoreType::HamburgerStore,
            success: true,
            missed: false,
        },
        EventKind::Grasp {
            item: Item::Hamburger,
            success: false,
        },
        EventKind::Grasp {
            item: Item::Hamburger,
            success: true,
        },
        EventKind::Collected {
            items: Order {
                hamburger: 1,
                ..Order::default()
            },
        },
    ];
    let mut written = Vec::new();
    for (i, k) in kinds.into_iter().enumerate() {
        written.push(w.record(1.5 * i as f64, k).unwrap());
        // Flushed: the file holds every event so far while the writer lives.
        assert_eq!(read_jsonl(&p).unwrap().len(), i + 1);
    }
    assert_eq!(written[3].unix, 1_000_000.0 + 4.5);
    let back = read_jsonl(&p).unwrap();
    assert_eq!(back, written);
    let f = w.facts();
    assert_eq!(
        (f.grasps_failed, f.grasps_succeeded, f.collected.hamburger),
        (1, 1, 1)
    );
    assert_eq!(f, &HistoryFacts::from_events(&back));
    // read_any recognises JSON Lines.
    assert_eq!(read_any(&p).unwrap().events, written);
    // The text form of this history names the visit and the decision.
    let text = render_text(&back, utc());
    assert!(text.contains("enter the hamburger_store."), "{text}");
}

#[test]
fn jsonl_reader_drops_a_torn_last_line_and_names_bad_lines() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("history.jsonl");
    let good = r#"{"t":1.0,"unix":2.0,"kind":"grasp","item":"medicine","success":true}"#;
    std::fs::write(&p, format!("{good}\n{{\"t\":2.0,\"un")).unwrap();
    assert_eq!(read_jsonl(&p).unwrap().len(), 1);
    std::fs::write(&p, format!("{good}\n{{bad}}\n{good}\n")).unwrap();
    let e = read_jsonl(&p).unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("history.jsonl"), "{e}");
}

#[test]
fn read_any_recognises_the_text_log() {
    let log = read_any(Path::new(AUTHORS)).unwrap();
    assert_eq!(log.events.len(), 2746);
}

#[test]
fn facts_bound_recent_decisions_and_track_branches() {
    let clock = HistoryClock::new(0.0);
    let mut events = Vec::new();
    for i in 0..100 {
        let d = Direction::ALL[i % 3];
        events.push(clock.event(i as f64, decision("junction_1", d, Target::Continue)));
    }
    let f = HistoryFacts::from_events(&events);
    assert_eq!(f.recent_decisions.len(), 8);
    assert_eq!(f.decisions, 100);
    assert_eq!(f.tried_branches.len(), 3);
    assert_eq!(f.tried("junction_1", Direction::Left).unwrap().times, 34);
    // i = 97 straight, 98 right, 99 left: left is the most recent branch.
    let last = |d| f.tried("junction_1", d).unwrap().last_seq;
    assert!(last(Direction::Left) > last(Direction::Right));
    assert!(last(Direction::Right) > last(Direction::Straight));
    assert!(f.visited_instances.is_empty());
}

#[test]
fn a_resumed_history_rebuilds_its_facts_and_appends() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("history.jsonl");
    let clock = HistoryClock::new(50.0);
    {
        let mut w = HistoryWriter::create(&p, clock).unwrap();
        w.record(
            1.0,
            decision(
                "junction_1",
                Direction::Left,
                Target::Store(StoreType::Cafe),
            ),
        )
        .unwrap();
    }
    let mut w = HistoryWriter::open_append(&p, clock).unwrap();
    assert!(w
        .facts()
        .is_visited("junction_1", Direction::Left, Poi::Store(StoreType::Cafe)));
    w.record(
        2.0,
        decision("junction_2", Direction::Straight, Target::Continue),
    )
    .unwrap();
    assert_eq!(read_jsonl(&p).unwrap().len(), 2);
    assert_eq!(w.facts().decisions, 2);
    // A missing file starts empty.
    let w = HistoryWriter::open_append(&dir.path().join("new.jsonl"), clock).unwrap();
    assert_eq!(w.facts().decisions, 0);
}
