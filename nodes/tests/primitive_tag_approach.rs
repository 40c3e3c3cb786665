//! `tag_approach` in the simulated mall: converges within its tolerances
//! from lateral, range and yaw offsets; fails when no tag is in view; a
//! halted approach stops the base within one tick.

mod primitive_common;

use canopy_port::Robot;
use canopy_runtime::Status;
use primitive_common::*;
use std::f64::consts::FRAC_PI_2;

/// SB09 hangs at (0, 0.629), read heading N: a robot at (0, y) facing N
/// sees its tags 15 and 16 ahead.
const SB09_Y: f64 = 0.629;

/// The approach converged: the tracked tag is within tolerance in the
/// newest (noise-free) frame, and the truth agrees.
fn assert_converged(s: &Scene, tol_x: f64, tol_z: f64, tol_yaw: f64) {
    let f = s
        .env
        .robot
        .tags()
        .map(|f| f.data.clone())
        .unwrap_or_default();
    let id = s.entry::<i64>("tag_id").expect("tag_id written");
    let d = f
        .iter()
        .find(|d| i64::from(d.id) == id)
        .unwrap_or_else(|| panic!("tag {id} not in view at the end: {f:?}"));
    assert!(d.x.abs() <= tol_x + 1e-3, "x {}", d.x);
    assert!((d.z - 0.32).abs() <= tol_z + 1e-3, "z {}", d.z);
    assert!(d.yaw.abs() <= tol_yaw + 1e-3, "yaw {}", d.yaw);
    // Truth: facing north, 0.32 m short of the board.
    let p = s.truth();
    assert!(wrap(p.yaw - FRAC_PI_2).abs() <= tol_yaw + 2e-3, "{p:?}");
    assert!((SB09_Y - p.y - 0.32).abs() < 0.03, "{p:?}");
}

fn approach(x: f64, y: f64, yaw: f64) -> Scene {
    let mut s = Scene::ideal_at(
        "tag_approach: { tag_id: \"{tag_id}\", max_duration: 60.0 }",
        [x, y, yaw],
    );
    let st = s.run(60.0);
    assert_eq!(st, Some(Status::Success), "from ({x}, {y}, {yaw})");
    s
}

#[test]
fn converges_from_a_lateral_offset() {
    let s = approach(0.15, -0.1, FRAC_PI_2);
    assert_converged(&s, 0.01, 0.02, 0.02);
}

#[test]
fn converges_from_range() {
    let s = approach(0.02, -0.9, FRAC_PI_2);
    assert_converged(&s, 0.01, 0.02, 0.02);
}

#[test]
fn converges_from_a_yaw_offset() {
    let s = approach(-0.05, 0.0, FRAC_PI_2 + 0.35);
    assert_converged(&s, 0.01, 0.02, 0.02);
    let s = approach(0.05, 0.0, FRAC_PI_2 - 0.35);
    assert_converged(&s, 0.01, 0.02, 0.02);
}

#[test]
fn converges_with_sensor_noise() {
    for seed in [1, 2, 3] {
        let mut s = Scene::new(
            "tag_approach: { tag_id: \"{tag_id}\", max_duration: 60.0 }",
            noisy_sim(seed),
        );
        s.place(0.12, -0.4, FRAC_PI_2 + 0.2);
        assert_eq!(s.run(60.0), Some(Status::Success), "seed {seed}");
        let p = s.truth();
        assert!(wrap(p.yaw - FRAC_PI_2).abs() < 0.05, "seed {seed}: {p:?}");
        assert!((SB09_Y - p.y - 0.32).abs() < 0.05, "seed {seed}: {p:?}");
    }
}

#[test]
fn fails_when_no_tag_is_in_view() {
    // Facing the east wall of the x = 0 corridor: no signboard in view.
    let mut s = Scene::ideal_at(
        "tag_approach: { tag_distance: \"{tag_distance}\" }",
        [0.0, -1.0, 0.0],
    );
    s.run_to_stopped_failure(5.0, "tag lost");
    // Failed within the detection timeout (0.5 s) plus a tick or two.
    assert!(s.now() <= 0.7, "{}", s.now());
}

#[test]
fn reports_the_last_tag_distance() {
    let mut s = Scene::ideal_at(
        "timeout: { seconds: 0.3, child: { tag_approach: { tag_distance: \"{tag_distance}\" } } }",
        [0.0, -0.6, FRAC_PI_2],
    );
    assert_eq!(s.run(5.0), Some(Status::Failure));
    let z = s
        .entry::<f64>("tag_distance")
        .expect("tag_distance written");
    // Started 1.23 m from the board and moved toward it for 0.3 s.
    assert!(z > 0.5 && z < 1.3, "{z}");
}

#[test]
fn a_halted_approach_stops_the_base_within_one_tick() {
    let mut s = Scene::ideal_at(
        "timeout: { seconds: 0.5, child: { tag_approach: {} } }",
        [0.1, -0.8, FRAC_PI_2],
    );
    let t = s.run_until_halted(40, "tag_approach");
    assert!(
        s.env.robot.cmds.iter().any(|(_, c)| !c.is_zero()),
        "the approach never moved"
    );
    // The tick that halted the approach sent the stop.
    s.assert_stopped_at(t, "tag_approach");
}

/// A 0.5 m wide corridor (0.11 m either side of the base) with a board
/// straight ahead.
const NARROW: &str = "
name: narrow
arena: { min: [-0.25, -2.0], max: [0.25, 2.0] }
junctions:
  - { name: J, pos: [0.0, 0.8], kind: T }
signboards:
  - name: SB1
    pos: [0.0, 1.0]
    read_heading: N
    junction: J
    arrows:
      - { dir: straight, poi: cafe, tag: 1 }
pickup: { min: [-0.25, -2.0], max: [0.25, -1.5] }
start: { pos: [0.0, 0.0], heading: N }
";

/// Pinned against a wall (issue 12, mechanism 2): a target pose beside a
/// wall (here the tag wanted 0.15 m to the right in a corridor with 0.11 m
/// beside the base) drives the base into the wall, where a real base (or
/// the simulator) stops for good. With the obstacle check the approach
/// stops short, escapes away from the wall and re-plans; while the target
/// stays behind the wall it ends as blocked, never touching it.
#[test]
fn an_approach_into_a_wall_escapes_instead_of_pushing_on() {
    let run = |extra: &str| {
        let body = format!(
            "tag_approach: {{ tag_id: \"{{tag_id}}\", target_sideways: 0.15, max_duration: 20.0{extra} }}"
        );
        let mut s = Scene::new(&body, ideal_sim_of(NARROW));
        s.place(0.0, 0.3, FRAC_PI_2);
        let status = s.run(30.0);
        (status, s)
    };
    let (status, s) = run("");
    let gt = s.env.robot.sim.ground_truth();
    assert_eq!(status, Some(Status::Failure), "{:?}", gt.pose);
    assert_eq!(gt.collisions, 0, "{:?}", gt.pose);
    s.assert_failed_with("approach blocked by an obstacle");
    // Before that it escaped twice (backed off along the free side: the
    // corridor behind) and re-planned; the approach itself only drives
    // forward from here.
    let escapes = s
        .env
        .robot
        .cmds
        .windows(2)
        .filter(|w| w[0].1.vx >= 0.0 && w[1].1.vx < 0.0)
        .count();
    assert_eq!(escapes, 2);
    // The contrast: without the check it pushes into the wall.
    let (_, s) = run(", obstacle_check: false");
    let gt = s.env.robot.sim.ground_truth();
    assert!(gt.collisions > 0, "never reached the wall: {:?}", gt.pose);
}
