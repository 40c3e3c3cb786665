//! `pre_enter`, `post_grasp_turn`, `backup` and `pickup` in the simulated
//! mall: closed-loop on odometry, ending where they should.

mod primitive_common;

use canopy_port::Pose2D;
use canopy_runtime::Status;
use primitive_common::*;
use std::f64::consts::{FRAC_PI_2, PI};

/// `pre_enter` (with `params`) after the decision `action`, from `at`: it
/// must succeed within 20 s; the pose it ended at.
fn pre_enter(action: &str, params: &str, at: [f64; 3]) -> Pose2D {
    let body = format!(
        "sequence:\n  - set_next_action: {{ action: \"{action}\" }}\n  - pre_enter: {{ {params} }}"
    );
    let mut s = Scene::ideal_at(&body, at);
    assert_eq!(s.run(20.0), Some(Status::Success), "{body}");
    s.truth()
}

#[test]
fn pre_enter_advances_then_turns_toward_the_decision() {
    // At J5 after the approach to SB09 (0, 0.629), facing north.
    let p = pre_enter("right---pharmacy", "", [0.0, 0.31, FRAC_PI_2]);
    assert!((p.y - 0.81).abs() < 0.02 && p.x.abs() < 0.02, "{p:?}");
    assert!(wrap(p.yaw).abs() < 0.02, "faces east: {p:?}");

    let p = pre_enter(
        "left---continue",
        "forward_distance: 0.3, rotation_angle_deg: 90.0",
        [0.0, 0.31, FRAC_PI_2],
    );
    assert!((p.y - 0.61).abs() < 0.02, "{p:?}");
    assert!(wrap(p.yaw - PI).abs() < 0.02, "faces west: {p:?}");

    let p = pre_enter("straight---continue", "", [0.0, -2.0, FRAC_PI_2]);
    assert!(
        (p.y + 1.5).abs() < 0.02 && wrap(p.yaw - FRAC_PI_2).abs() < 0.02,
        "{p:?}"
    );
}

#[test]
fn pre_enter_fails_without_an_action() {
    let mut s = Scene::new("pre_enter: {}", ideal_sim());
    assert_eq!(s.run(2.0), Some(Status::Failure));
    s.assert_failed_with("no next action");
}

#[test]
fn post_grasp_turn_turns_away_from_the_store_side() {
    for (side, expect) in [("left", -FRAC_PI_2), ("right", FRAC_PI_2)] {
        let body = format!("post_grasp_turn: {{ side: \"{side}\" }}");
        let mut s = Scene::ideal_at(&body, [0.0, -1.0, PI]);
        assert_eq!(s.run(20.0), Some(Status::Success), "{side}");
        let turned = wrap(s.truth().yaw - PI);
        assert!((turned - expect).abs() < 0.02, "{side}: turned {turned}");
    }
    // No side known: right, as the original.
    let mut s = Scene::ideal_at("post_grasp_turn: {}", [0.0, -1.0, 0.0]);
    assert_eq!(s.run(20.0), Some(Status::Success));
    assert!(
        (wrap(s.truth().yaw) + FRAC_PI_2).abs() < 0.02,
        "{:?}",
        s.truth()
    );
}

#[test]
fn backup_backs_up_its_distance() {
    let mut s = Scene::ideal_at("backup: { distance: 1.0 }", [0.0, -1.0, FRAC_PI_2]);
    assert_eq!(s.run(20.0), Some(Status::Success));
    let p = s.truth();
    assert!((p.y + 2.0).abs() < 0.02 && p.x.abs() < 0.02, "{p:?}");
    assert_eq!(s.env.robot.sim.ground_truth().collisions, 0);
}

#[test]
fn pickup_drives_into_the_zone_and_stops() {
    // After SB02's "straight --- pickup" at J4: heading north on x = -2.
    let mut s = Scene::ideal_at("pickup: {}", [-2.0, 1.2, FRAC_PI_2]);
    s.run_to(60.0, Status::Success, "");
    let gt = s.env.robot.sim.ground_truth();
    assert!(gt.in_pickup_zone, "{:?}", gt.pose);
    assert_eq!(gt.collisions, 0);
    assert!(gt.velocity.is_zero(), "{:?}", gt.velocity);
    // Stopped stop_distance (0.35 m) short of the pickup wall, then turned 220°.
    assert!((3.5 - gt.pose.y - 0.35).abs() < 0.08, "{:?}", gt.pose);
    assert!(
        (wrap(gt.pose.yaw - FRAC_PI_2) - wrap(220f64.to_radians())).abs() < 0.03,
        "{:?}",
        gt.pose
    );
}

/// Pickup confirmation (issue 12, mechanism 5): a wall outside the pickup
/// zone stops the drive, but without the zone's pickup sign in view the
/// leaf fails instead of reporting Success there.
#[test]
fn pickup_at_a_wall_outside_the_zone_is_not_confirmed() {
    // Heading south on x = -2: the wall ahead is the mall's south wall.
    let mut s = Scene::ideal_at("pickup: {}", [-2.0, -1.0, -FRAC_PI_2]);
    assert_eq!(s.run(60.0), Some(Status::Failure));
    let gt = s.env.robot.sim.ground_truth();
    assert!(!gt.in_pickup_zone, "{:?}", gt.pose);
    assert!(gt.velocity.is_zero());
    s.assert_failed_with("pickup zone not confirmed");
    // It did reach the wall: without the check it stops there with Success.
    let mut s = Scene::ideal_at("pickup: { confirm: false }", [-2.0, -1.0, -FRAC_PI_2]);
    assert_eq!(s.run(60.0), Some(Status::Success));
    assert!(!s.env.robot.sim.ground_truth().in_pickup_zone);
}

/// The free-side escape (issue 12, mechanism 2): with a wall right behind
/// the base, backing off straight goes nowhere; `escape` reads the costmap
/// and moves off along the free side.
#[test]
fn escape_moves_off_along_the_free_side_when_the_back_is_walled() {
    // Facing north at the south wall of the mall (y = -3.5), 0.03 m of room
    // behind the base; the corridor runs east-west here.
    let y0 = -3.5 + 0.16 + 0.03;
    let mut s = Scene::ideal_at(
        "timeout: { seconds: 3, child: { backup: { distance: 0.25, speed: 0.2 } } }",
        [0.0, y0, FRAC_PI_2],
    );
    s.run(5.0);
    let p = s.truth();
    assert!((p.x.hypot(p.y - y0)) < 0.05, "backup got out: {p:?}");
    let mut s = Scene::ideal_at(
        "escape: { distance: 0.25, speed: 0.2 }",
        [0.0, y0, FRAC_PI_2],
    );
    let before = s.env.robot.sim.ground_truth().collisions;
    s.run_to(10.0, Status::Success, "");
    let p = s.truth();
    assert!(p.x.abs() >= 0.2, "moved sideways off the wall: {p:?}");
    assert!(p.y >= y0 - 0.02, "{p:?}");
    assert_eq!(s.env.robot.sim.ground_truth().collisions, before);
    assert!(
        s.last_cmd().is_some_and(|c| c.is_zero()),
        "stopped at the end"
    );
}

#[test]
fn halted_motions_stop_the_base_within_one_tick() {
    for body in [
        "timeout: { seconds: 0.5, child: { backup: { distance: 2.0 } } }",
        "timeout: { seconds: 0.5, child: { post_grasp_turn: {} } }",
        "timeout: { seconds: 0.5, child: { pickup: {} } }",
        "timeout: { seconds: 0.5, child: { escape: { distance: 2.0 } } }",
        "timeout: { seconds: 0.5, child: { sequence: [ { set_next_action: { action: \"left---continue\" } }, { pre_enter: {} } ] } }",
    ] {
        let mut s = Scene::ideal_at(body, [0.0, -1.0, FRAC_PI_2]);
        let t = s.run_until_halted(40, body);
        assert!(
            s.env.robot.cmds.iter().any(|(_, c)| !c.is_zero()),
            "{body}: never moved"
        );
        s.assert_stopped_at(t, body);
    }
}
