//! `semantic_mapping`, `parse_order`, `decide_next_action` and the
//! conditions in the simulated mall, with the run's files.

mod primitive_common;

use canopy_nodes::domain::{Direction, NextAction, Order, StoreType, Target};
use canopy_nodes::history::{read_jsonl, EventKind};
use canopy_nodes::semantic_map::SemanticMap;
use canopy_runtime::Status;
use canopy_sim::builtin_world;
use primitive_common::*;
use std::f64::consts::FRAC_PI_2;

/// In front of SB09 (0, 0.629), facing north, as after the approach.
fn at_sb09(s: &mut Scene) {
    s.place(0.0, 0.31, FRAC_PI_2);
}

#[test]
fn maps_the_junction_writes_the_map_and_logs_the_visit() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = Scene::new_in("semantic_mapping: {}", ideal_sim(), dir.path());
    at_sb09(&mut s);
    let t0 = s.now();
    s.run_to(10.0, Status::Success, "");
    // The window is 2.2 s and the base held still.
    assert!(
        s.now() - t0 >= 2.2 - 1e-9 && s.now() - t0 < 2.4,
        "{}",
        s.now() - t0
    );
    assert!(s.env.robot.cmds.iter().all(|(_, c)| c.is_zero()));
    // Files are written by the writer thread: wait for it, as a run's end does.
    s.env.flush_files();
    let map = SemanticMap::load(&dir.path().join("semantic_map.json")).unwrap();
    assert_eq!(map.len(), 1);
    let j = &map.junctions[0];
    assert_eq!(j.name, "junction_1");
    assert_eq!(
        j.poi_pairs,
        ["left --- convenience_store", "right --- pharmacy"]
    );
    assert!((j.robot_pose_2d.y - 0.31).abs() < 1e-6);
    assert_eq!(
        s.entry::<String>("junction"),
        Some("junction_1".to_string())
    );
    assert_eq!(
        s.env.mission.current_junction.as_deref(),
        Some("junction_1")
    );
    assert_eq!(s.env.mission.last_mapping_end, Some(s.now() - TICK));
    let events = read_jsonl(&dir.path().join("history.jsonl")).unwrap();
    assert!(matches!(
        &events[0].kind,
        EventKind::JunctionVisit { junction, pairs, .. }
            if junction == "junction_1" && pairs.len() == 2
    ));
}

#[test]
fn a_revisit_of_the_same_junction_and_heading_merges() {
    let mut s = Scene::new("semantic_mapping: {}", ideal_sim());
    at_sb09(&mut s);
    assert_eq!(s.run(10.0), Some(Status::Success));
    // Back a little later from 0.1 m to the side, 5° off: the same junction.
    let mut s2 = Scene::new("semantic_mapping: {}", ideal_sim());
    s2.env.mission.map = s.env.mission.map.clone();
    s2.place(0.1, 0.3, FRAC_PI_2 + 0.087);
    assert_eq!(s2.run(10.0), Some(Status::Success));
    assert_eq!(s2.env.mission.map.len(), 1);
    assert_eq!(
        s2.env.mission.current_junction.as_deref(),
        Some("junction_1")
    );
    // The same junction read from the east (SB11, read heading W): a new record.
    let mut s3 = Scene::new("semantic_mapping: {}", ideal_sim());
    s3.env.mission.map = s2.env.mission.map.clone();
    s3.place(0.44, 0.75, std::f64::consts::PI);
    s3.run_to(10.0, Status::Success, "");
    assert_eq!(s3.env.mission.map.len(), 2);
    let j2 = &s3.env.mission.map.junctions[1];
    assert_eq!(j2.name, "junction_2");
    assert_eq!(
        j2.poi_pairs,
        ["left --- cafe", "straight --- convenience_store"]
    );
}

/// Junction identity by tag ids (issue 12, mechanism 3): the board's record
/// was anchored 0.6 m off (odometry drift, or another standoff), so the pose
/// rule alone makes a second record of the same board; its AprilTags say it
/// is the same one.
#[test]
fn a_drifted_revisit_of_the_same_board_merges_by_its_tags() {
    let mut s = Scene::new("semantic_mapping: {}", ideal_sim());
    at_sb09(&mut s);
    assert_eq!(s.run(10.0), Some(Status::Success));
    let tags = s.env.mission.map.junctions[0].tag_ids.clone();
    assert!(!tags.is_empty(), "the board's tags key the record");
    // SB09's tags, and no tag of another board.
    let world = builtin_world().unwrap();
    let sb09 = world.boards.iter().position(|b| b.name == "SB09").unwrap();
    let want: Vec<u32> = world
        .tags
        .iter()
        .filter(|t| t.board == sb09)
        .map(|t| t.id)
        .collect();
    assert!(
        tags.iter().all(|t| want.contains(t)),
        "{tags:?} vs {want:?}"
    );
    let mut drifted = s.env.mission.map.clone();
    drifted.junctions[0].robot_pose_2d.x += 0.6;
    let mut s2 = Scene::new("semantic_mapping: {}", ideal_sim());
    s2.env.mission.map = drifted.clone();
    at_sb09(&mut s2);
    assert_eq!(s2.run(10.0), Some(Status::Success));
    assert_eq!(s2.env.mission.map.len(), 1, "{:?}", s2.env.mission.map);
    assert_eq!(
        s2.env.mission.current_junction.as_deref(),
        Some("junction_1")
    );
    // The anchor pose stays the first one.
    assert!((s2.env.mission.map.junctions[0].robot_pose_2d.x - 0.6).abs() < 1e-9);
    // The same scene with tags off (tag_range 0): the pose fallback.
    let mut s3 = Scene::new("semantic_mapping: { tag_range: 0.0 }", ideal_sim());
    s3.env.mission.map = drifted;
    at_sb09(&mut s3);
    assert_eq!(s3.run(10.0), Some(Status::Success));
    assert_eq!(s3.env.mission.map.len(), 2);
    // A record with tags is never merged into by pose from another board:
    // SB09's record moved onto SB11's reading spot stays apart from SB11.
    let mut m = s.env.mission.map.clone();
    m.junctions[0].robot_pose_2d = canopy_nodes::semantic_map::RobotPose2d {
        x: 0.44,
        y: 0.75,
        z: 0.0,
        yaw: std::f64::consts::PI,
    };
    let mut s4 = Scene::new("semantic_mapping: {}", ideal_sim());
    s4.env.mission.map = m;
    s4.place(0.44, 0.75, std::f64::consts::PI);
    assert_eq!(s4.run(10.0), Some(Status::Success));
    assert_eq!(s4.env.mission.map.len(), 2);
    assert_eq!(
        s4.env.mission.current_junction.as_deref(),
        Some("junction_2")
    );
}

#[test]
fn fails_cleanly_when_nothing_is_seen() {
    // Facing the east wall of the x = 0 corridor.
    let mut s = Scene::ideal_at("semantic_mapping: {}", [0.0, -1.0, 0.0]);
    assert_eq!(s.run(10.0), Some(Status::Failure));
    assert_eq!(s.env.record.counters.mapping_failures, 1);
    assert!(s.env.mission.map.is_empty());
    // Still starts the cooldown, after at most max_duration.
    let end = s.env.mission.last_mapping_end.expect("cooldown started");
    assert!(end <= 3.0 + TICK, "{end}");
}

#[test]
fn parse_then_map_then_decide_with_the_rule_policy() {
    let dir = tempfile::tempdir().unwrap();
    let body = "sequence:
  - parse_order: { text: \"one box of medicine please\" }
  - semantic_mapping: {}
  - decide_next_action: { policy: rule, reason: \"{reason}\" }
";
    let mut s = Scene::new_in(body, ideal_sim(), dir.path());
    at_sb09(&mut s);
    s.run_to(10.0, Status::Success, "");
    let a = s.entry::<NextAction>("next_action").expect("decided");
    assert_eq!(
        a,
        NextAction::new(Direction::Right, Target::Store(StoreType::Pharmacy))
    );
    assert_eq!(
        s.env.mission.order.requested,
        Some(Order {
            medicine: 1,
            ..Order::default()
        })
    );
    s.env.flush_files();
    let file = std::fs::read_to_string(dir.path().join("order.json")).unwrap();
    assert!(file.contains("\"medicine\": 1"), "{file}");
    let events = read_jsonl(&dir.path().join("history.jsonl")).unwrap();
    let kinds: Vec<&str> = events
        .iter()
        .map(|e| match &e.kind {
            EventKind::OrderReceived { .. } => "order",
            EventKind::JunctionVisit { .. } => "visit",
            EventKind::Decision { .. } => "decision",
            _ => "other",
        })
        .collect();
    assert_eq!(kinds, ["order", "visit", "decision"]);
    assert_eq!(s.env.record.counters.decisions, 1);
}

#[test]
fn llm_policy_without_an_endpoint_falls_back_to_the_rule() {
    let body = "sequence:
  - parse_order: { source: llm, text: \"2 burgers\" }
  - semantic_mapping: {}
  - decide_next_action: { policy: llm }
";
    let mut s = Scene::new(body, ideal_sim());
    at_sb09(&mut s);
    s.run_to(10.0, Status::Success, "");
    assert_eq!(s.env.mission.order.remaining.hamburger, 2);
    assert!(s.env.record.policy_fallbacks >= 1);
    assert!(s.entry::<NextAction>("next_action").is_some());
}

#[test]
fn parse_order_fails_on_an_empty_order() {
    let mut s = Scene::new("parse_order: { text: \"nothing, thanks\" }", ideal_sim());
    assert_eq!(s.run(1.0), Some(Status::Failure));
    assert!(s.env.mission.order.requested.is_none());
    // No text at all.
    let mut s = Scene::new("parse_order: {}", ideal_sim());
    assert_eq!(s.run(1.0), Some(Status::Failure));
}

#[test]
fn conditions_read_the_robot_memory_and_ports() {
    // A tag ahead (SB09) is recent; facing a wall it is not.
    let mut s = Scene::new("tag_recent: {}", ideal_sim());
    at_sb09(&mut s);
    assert_eq!(s.run(1.0), Some(Status::Success));
    let mut s = Scene::ideal_at("tag_recent: {}", [0.0, -1.0, 0.0]);
    assert_eq!(s.run(1.0), Some(Status::Failure));

    // Unknown distance counts as far; a near tag is not far.
    let mut s = Scene::ideal_at("tag_far: {}", [0.0, -1.0, 0.0]);
    assert_eq!(s.run(1.0), Some(Status::Success));
    let mut s = Scene::new("tag_far: { threshold: 0.4 }", ideal_sim());
    at_sb09(&mut s);
    assert_eq!(s.run(1.0), Some(Status::Failure));

    // No order yet: not complete; cooldown elapsed without a mapping.
    let mut s = Scene::new("order_complete: {}", ideal_sim());
    assert_eq!(s.run(1.0), Some(Status::Failure));
    let mut s = Scene::new("cooldown_elapsed: {}", ideal_sim());
    assert_eq!(s.run(1.0), Some(Status::Success));
    let mut s = Scene::new("cooldown_elapsed: { cooldown: 3.0 }", ideal_sim());
    s.env.mission.last_mapping_end = Some(0.0);
    assert_eq!(s.run(1.0), Some(Status::Failure));

    // The next action's target kind.
    for (action, kind, want) in [
        ("left---pharmacy", "store", Status::Success),
        ("left---pharmacy", "pickup", Status::Failure),
        ("right---pickup", "pickup", Status::Success),
        ("straight---continue", "continue", Status::Success),
    ] {
        let body = format!(
            "sequence:\n  - set_next_action: {{ action: \"{action}\" }}\n  - next_action_is: {{ target: {kind} }}"
        );
        let mut s = Scene::new(&body, ideal_sim());
        assert_eq!(s.run(1.0), Some(want), "{action} is {kind}");
    }

    // base_not_turning follows wall_avoid's state port.
    let mut s = Scene::new("base_not_turning: {}", ideal_sim());
    assert_eq!(s.run(1.0), Some(Status::Success));
}

#[test]
fn the_policy_port_follows_the_runs_policy_entry() {
    // Unbound, the port reads {policy}: set to llm (no endpoint), the
    // decision goes through the LLM layer and falls back to the rule.
    let body = "sequence:
  - parse_order: { text: \"2 burgers\" }
  - semantic_mapping: {}
  - decide_next_action: {}
";
    // The run with the entry set to `policy` (None: unset), which must end
    // with `want`.
    let run = |policy: Option<&str>, want| {
        let mut s = Scene::new(body, ideal_sim());
        if let Some(p) = policy {
            s.set_entry("policy", p);
        }
        at_sb09(&mut s);
        s.run_to(10.0, want, policy.unwrap_or("unset"));
        s
    };
    let s = run(Some("llm"), Status::Success);
    assert_eq!(
        s.env.record.policy_fallbacks, 1,
        "the decision went through the LLM layer"
    );
    // Unset, it is the rule policy: no fallback.
    let s = run(None, Status::Success);
    assert_eq!(s.env.record.policy_fallbacks, 0);
    // An entry that is neither rule nor llm is a failure naming it.
    let s = run(Some("gpt"), Status::Failure);
    s.assert_failed_with("policy `gpt`");
}

#[test]
fn a_policy_literal_other_than_rule_or_llm_does_not_build() {
    let text = "trees:\n  main:\n    decide_next_action: { policy: rulez }\n";
    let reg = canopy_nodes::registry::registry::<Rec>();
    let set = canopy_runtime::loader::load_str(std::path::Path::new("t.yaml"), text, &reg)
        .expect("loads: the port takes any string literal");
    let err = canopy_runtime::Tree::build(&set, &reg)
        .err()
        .expect("build must fail");
    assert!(
        err.to_string()
            .contains("expected `rule`, `graph` or `llm`"),
        "{err}"
    );
}
