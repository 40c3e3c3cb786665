//! `enter_store` in the simulated mall: finds a store on either side of the
//! corridor (scanning when it is not straight ahead), faces it, centres on
//! its icon, reports the side; fails after two missed scans.

mod primitive_common;

use canopy_nodes::domain::Direction;
use canopy_runtime::Status;
use primitive_common::*;
use std::f64::consts::{FRAC_PI_2, PI};

fn side(s: &Scene) -> Option<Direction> {
    s.entry::<Direction>("store_side")
}

/// Runs `body` from `(x, y, yaw)`: it must succeed within 60 s.
fn enters(body: &str, x: f64, y: f64, yaw: f64) -> Scene {
    let mut s = Scene::ideal_at(body, [x, y, yaw]);
    s.run_to(60.0, Status::Success, body);
    s
}

/// The store was found on `want_side`; the robot faces `want_yaw`, centred
/// on the icon at `icon_y`.
fn assert_centred(s: &Scene, want_side: Direction, want_yaw: f64, icon_y: f64) {
    assert_eq!(side(s), Some(want_side));
    let p = s.truth();
    assert!(
        wrap(p.yaw - want_yaw).abs() < 0.03,
        "faces {want_yaw}: {p:?}"
    );
    assert!((p.y - icon_y).abs() < 0.04, "centred on the icon: {p:?}");
}

#[test]
fn finds_a_store_on_the_left() {
    // cafe_blue hangs at (-0.749, -0.7) facing E: ahead-left of a robot
    // going north in the x = 0 corridor, outside the camera's half FOV.
    let s = enters("enter_store: { store: cafe }", 0.0, -1.6, FRAC_PI_2);
    assert_centred(&s, Direction::Left, PI, -0.7);
    // In a 1.5 m corridor the store front is already within
    // front_standoff: no closing in.
    assert!(s.truth().x.abs() < 0.03, "{:?}", s.truth());
    assert_eq!(s.env.record.counters.stores_entered, 1);
    assert_eq!(s.env.robot.sim.ground_truth().collisions, 0);
}

#[test]
fn finds_a_store_on_the_right() {
    // phar_white hangs at (0.749, -1.3) facing W.
    let s = enters("enter_store: { store: pharmacy }", 0.0, -2.0, FRAC_PI_2);
    assert_centred(&s, Direction::Right, 0.0, -1.3);
    assert_eq!(s.env.robot.sim.ground_truth().collisions, 0);
}

#[test]
fn finds_a_store_ahead_without_scanning_and_takes_the_store_from_the_action() {
    // Going south in the x = 0 corridor at y = -0.2: phar_white is ahead-left.
    let s = enters(
        "sequence:\n  - set_next_action: { action: \"left---pharmacy\" }\n  - enter_store: {}",
        0.0,
        -0.2,
        -FRAC_PI_2,
    );
    assert_centred(&s, Direction::Left, 0.0, -1.3);
}

#[test]
fn fails_after_two_missed_scans() {
    // No hamburger store in the x = 0 corridor.
    let mut s = Scene::ideal_at(
        "enter_store: { store: hamburger_store }",
        [0.0, -1.6, FRAC_PI_2],
    );
    s.run_to_stopped_failure(120.0, "not found");
    // Between the two scans it drove on at least forward_distance (1.5 m,
    // to y = -0.1) and stopped where the corridor ends (J5's board ahead
    // within board_stop), short of the junction at y = 0.75; it ends
    // facing along the corridor again, so a tree can drive on.
    let y = s.truth().y;
    assert!((-0.12..0.3).contains(&y), "{:?}", s.truth());
    assert!(
        wrap(s.truth().yaw - FRAC_PI_2).abs() < 0.03,
        "{:?}",
        s.truth()
    );
    assert_eq!(s.env.record.counters.stores_entered, 0);
    // A miss: the `missed` port says so, and `store_missed` answers it.
    assert_eq!(s.entry::<bool>("store_missed"), Some(true));
}

/// The `missed` port is false from the start of every entry, and stays
/// false when the entry fails in any other way than a missed scan.
#[test]
fn only_a_missed_scan_is_a_miss() {
    // A miss first, then an entry that fails at once (no store to enter):
    // the second must not inherit the first's `missed`.
    let mut s = Scene::ideal_at(
        "sequence:\n  - force_success:\n      child: { enter_store: { store: hamburger_store } }\n  - store_missed: {}\n  - set_next_action: { action: \"left---continue\" }\n  - enter_store: {}",
        [0.0, -1.6, FRAC_PI_2],
    );
    s.run_to_stopped_failure(120.0, "no store to enter");
    assert_eq!(s.entry::<bool>("store_missed"), Some(false));
    // Found: false too.
    let s = enters("enter_store: { store: cafe }", 0.0, -1.6, FRAC_PI_2);
    assert_eq!(s.entry::<bool>("store_missed"), Some(false));
}

#[test]
fn fails_at_once_without_a_store_to_enter() {
    let mut s = Scene::new(
        "sequence:\n  - set_next_action: { action: \"left---continue\" }\n  - enter_store: {}",
        ideal_sim(),
    );
    assert_eq!(s.run(1.0), Some(Status::Failure));
}

/// The strafe's distance bound is on strafing blind, not on following the
/// icon in view: odometry that over-reads distance (the `odom_drift`
/// fault's scale error, a third too much in some seeds) ended the strafe
/// short of a store 1.65 m down the corridor whose icon was already in
/// view. Here the bound is 1.4 m, the store 1.65 m away and in view for
/// the last half metre: it is reached.
#[test]
fn a_store_in_view_is_followed_past_the_blind_strafe_bound() {
    // After "right --- hamburger_store" at J1: facing north on x = -2;
    // burger_red hangs at (-1.251, -1.0) facing W.
    let s = enters(
        "enter_store: { store: hamburger_store, max_strafe_distance: 1.4 }",
        -2.0,
        -2.65,
        FRAC_PI_2,
    );
    assert_centred(&s, Direction::Right, 0.0, -1.0);
    assert_eq!(s.env.robot.sim.ground_truth().collisions, 0);
}

/// The drive-on after a missed scan steers by the costmap alone: when the
/// costmap stops coming (here one frame every 100 s) it stops and fails
/// instead of driving on blind, as `wall_avoid` does.
#[test]
fn the_drive_on_stops_when_the_costmap_goes_stale() {
    let world = canopy_sim::builtin_world().expect("the built-in world loads");
    let mut cfg = canopy_sim::SimConfig::ideal(&world);
    cfg.sensors.costmap.rate = 0.01;
    let mut s = Scene::new(
        "enter_store: { store: hamburger_store }",
        canopy_sim::Sim::new(world, cfg),
    );
    s.place(0.0, -1.6, FRAC_PI_2);
    s.run_to_stopped_failure(120.0, "costmap stale");
    // It failed where the first scan ended, before driving on.
    assert!((s.truth().y - (-1.6)).abs() < 0.05, "{:?}", s.truth());
    assert_eq!(s.entry::<bool>("store_missed"), Some(false));
}
