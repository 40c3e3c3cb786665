//! `pickup`'s zone confirmation (issue 12): the sign that confirms the zone
//! must be on the wall the robot stopped at, and a detector that misses the
//! sign in most frames still confirms a real zone by looking again.

mod primitive_common;

use canopy_runtime::Status;
use primitive_common::*;
use std::f64::consts::FRAC_PI_2;

/// A robot sent off course (drifting odometry turned it 23° right of the
/// x = 2 corridor) drives at the mall's east wall below the zone; on the
/// way, the zone's signs on the north wall 1.6 m off are in view. They are
/// not on the wall it stops at, so the zone is not confirmed there.
#[test]
fn a_zone_sign_across_the_corridor_does_not_confirm_another_wall() {
    let run = |body: &str| {
        let mut s = Scene::ideal_at(body, [2.17, 1.23, 1.174]);
        let status = s.run(60.0);
        (status, s)
    };
    let (status, s) = run("pickup: {}");
    let gt = s.env.robot.sim.ground_truth();
    assert!(!gt.in_pickup_zone, "{:?}", gt.pose);
    assert_eq!(status, Some(Status::Failure), "{:?}", gt.pose);
    s.assert_failed_with("pickup zone not confirmed");
    // The contrast: a sign at any distance counting (no wall check) takes
    // that wall for the zone.
    let (status, s) = run("pickup: { sign_distance_tolerance: 5.0 }");
    assert_eq!(status, Some(Status::Success));
    assert!(!s.env.robot.sim.ground_truth().in_pickup_zone);
}

/// With the sign missed in 60 % of the frames the final approach sees it
/// too rarely; backing off to read it confirms the real zone.
#[test]
fn heavy_detection_misses_still_confirm_the_zone_by_looking_again() {
    let outcome = |body: &str, seed: u64| {
        let mut s = Scene::new(body, detection_miss_sim(0.6, seed));
        // After SB02's "straight --- pickup" at J4: heading north on x = -2.
        s.place(-2.0, 1.2, FRAC_PI_2);
        let status = s.run(90.0);
        let gt = s.env.robot.sim.ground_truth();
        (status, gt.in_pickup_zone, gt.collisions)
    };
    let seeds = 1..=8u64;
    for seed in seeds.clone() {
        let (status, in_zone, collisions) = outcome("pickup: {}", seed);
        assert_eq!(status, Some(Status::Success), "seed {seed}");
        assert!(in_zone, "seed {seed}");
        assert_eq!(collisions, 0, "seed {seed}");
    }
    // The contrast: without the second look some seeds fail in the zone.
    let failed = seeds
        .filter(|&seed| outcome("pickup: { read_backoff: 0.0 }", seed).0 != Some(Status::Success))
        .count();
    assert!(failed > 0, "the approach alone confirmed every seed");
}
