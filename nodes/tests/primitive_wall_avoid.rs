//! `wall_avoid` in simulated scenes: turns at a wall, re-checks after each
//! turn (also after the 180° turn the original never re-checked), turns
//! either way as configured, never collides, and stops when halted.

mod primitive_common;

use canopy_nodes::types::WallState;
use canopy_runtime::TickOutcome;
use primitive_common::*;
use std::f64::consts::{FRAC_PI_2, PI};

/// A 1 m wide corridor, closed at the north end (y = 2): a dead end.
const DEAD_END: &str = "
name: dead_end
arena: { min: [-0.5, -2.0], max: [0.5, 2.0] }
pickup: { min: [-0.5, -2.0], max: [0.5, -1.5] }
start: { pos: [0.0, -1.0], heading: N }
";

/// The same corridor with a side branch to the east at its north end.
const DEAD_END_EAST_OPEN: &str = "
name: dead_end_east
arena: { min: [-0.5, -2.0], max: [2.5, 2.0] }
blocks:
  - { name: B, min: [0.5, -2.0], max: [2.5, 1.0] }
pickup: { min: [-0.5, -2.0], max: [0.5, -1.5] }
start: { pos: [0.0, -1.0], heading: N }
";

fn state(s: &Scene) -> WallState {
    s.entry::<WallState>("wall_state").unwrap_or_default()
}

/// Runs `secs` and returns the distinct states in the order they occurred.
fn states_over(s: &mut Scene, secs: f64) -> Vec<WallState> {
    let mut seen = vec![state(s)];
    let end = s.now() + secs;
    while s.now() < end {
        let out = s.tick();
        assert_eq!(
            out,
            TickOutcome::Running,
            "wall_avoid never finishes: {:?} {:?} at {:?}",
            seen,
            s.env.record.failures,
            s.truth()
        );
        let st = state(s);
        if seen.last() != Some(&st) {
            seen.push(st);
        }
    }
    seen
}

#[test]
fn turns_at_a_dead_end_rechecks_and_leaves_the_way_it_came() {
    let mut s = Scene::new("wall_avoid: {}", ideal_sim_of(DEAD_END));
    let mut seen = vec![state(&s)];
    // Until the avoider drives forward again after its turns.
    let ok = s.run_until(60.0, |s| {
        let st = state(s);
        if seen.last() != Some(&st) {
            seen.push(st);
        }
        seen.len() == 5
    });
    assert!(ok, "{seen:?} {:?}", s.env.record.failures);
    // Left (blocked) → turn around (re-checked: blocked) → 90° back → forward.
    assert_eq!(
        seen,
        [
            WallState::Forward,
            WallState::FirstTurn,
            WallState::SecondTurn,
            WallState::ThirdTurn,
            WallState::Forward
        ]
    );
    // Facing south, the way it came, short of the end wall.
    let p = s.truth();
    assert!(wrap(p.yaw + FRAC_PI_2).abs() < 0.03, "{p:?}");
    assert!(p.y > 1.3 && p.y < 1.6, "{p:?}");
    let y0 = p.y;
    states_over(&mut s, 2.0);
    assert!(s.truth().y < y0 - 0.3, "drives back: {:?}", s.truth());
    assert_eq!(s.env.robot.sim.ground_truth().collisions, 0);
}

#[test]
fn turn_around_is_rechecked_and_taken_when_open() {
    let mut s = Scene::new("wall_avoid: {}", ideal_sim_of(DEAD_END_EAST_OPEN));
    // Drive to y ≈ 1.5: left (west) is a wall 0.5 m away, the east branch is open.
    let seen = states_over(&mut s, 30.0);
    assert_eq!(
        &seen[..4],
        &[
            WallState::Forward,
            WallState::FirstTurn,
            WallState::SecondTurn,
            WallState::Forward
        ],
        "{seen:?}"
    );
    assert!(!seen.contains(&WallState::ThirdTurn), "{seen:?}");
    let p = s.truth();
    assert!(p.x > 0.8, "went east: {p:?} {seen:?}");
    assert!(wrap(p.yaw).abs() < 0.05, "{p:?}");
    assert_eq!(s.env.robot.sim.ground_truth().collisions, 0);
}

#[test]
fn turn_side_is_a_parameter() {
    let mut s = Scene::new(
        "wall_avoid: { turn_direction: right }",
        ideal_sim_of(DEAD_END_EAST_OPEN),
    );
    // Turning right first finds the east branch open at once.
    let seen = states_over(&mut s, 20.0);
    assert_eq!(
        &seen[..3],
        &[WallState::Forward, WallState::FirstTurn, WallState::Forward],
        "{seen:?}"
    );
    assert!(s.truth().x > 0.8, "{:?}", s.truth());
}

#[test]
fn explores_the_mall_without_collisions_and_turns_left_at_the_t() {
    let mut s = Scene::new("wall_avoid: {}", ideal_sim());
    // Start (0, -2) facing N; the N block face is at y = 1.5.
    let mut turned_at = None;
    let end = s.now() + 30.0;
    while s.now() < end {
        s.tick();
        if turned_at.is_none() && state(&s) == WallState::FirstTurn {
            turned_at = Some(s.truth());
        }
    }
    let p = turned_at.expect("turned at the wall");
    // The turn started about safe_distance (0.5 m) before the wall.
    assert!((1.5 - p.y - 0.5).abs() < 0.12, "{p:?}");
    let gt = s.env.robot.sim.ground_truth();
    assert_eq!(gt.collisions, 0);
    // Went west (left) along y = 0.75 after the turn.
    assert!(gt.pose.x < -0.5, "{:?}", gt.pose);
}

#[test]
fn a_halted_wall_avoider_stops_the_base_within_one_tick() {
    let mut s = Scene::new(
        "timeout: { seconds: 1.0, child: { wall_avoid: {} } }",
        ideal_sim(),
    );
    let t = s.run_until_halted(40, "wall_avoid");
    s.assert_stopped_at(t, "wall_avoid");
    assert_eq!(state(&s), WallState::Forward);
    // And the base really stops (acceleration-limited) soon after.
    s.env.robot_mut(&s.owner).sim.run_for(0.3);
    let v = s.env.robot.sim.ground_truth().velocity;
    assert!(v.is_zero(), "{v:?}");
    let _ = PI;
}

/// Pinned against a wall (issue 12, mechanism 2): at the dead end with the
/// base 0.02 m off the west wall, the left turn sweeps the footprint's
/// corner into that wall and cannot finish. Backing off straight does not
/// help (the wall is beside the base, not ahead); moving off away from the
/// nearest obstacle on the costmap (east) frees the turn, and the avoider
/// goes on (turn around, back the way it came) instead of failing.
#[test]
fn a_turn_pinned_by_a_wall_beside_the_base_moves_off_it_and_goes_on() {
    let mut s = Scene::new("wall_avoid: {}", ideal_sim_of(DEAD_END));
    s.place(-0.5 + 0.14 + 0.02, 2.0 - 0.45, FRAC_PI_2);
    let mut seen = vec![state(&s)];
    let ok = s.run_until(60.0, |s| {
        let st = state(s);
        if seen.last() != Some(&st) {
            seen.push(st);
        }
        seen.len() == 5 || !s.env.record.failures.is_empty()
    });
    assert!(
        ok && s.env.record.failures.is_empty(),
        "{seen:?} {:?}",
        s.env.record.failures
    );
    assert_eq!(seen.last(), Some(&WallState::Forward), "{seen:?}");
    let p = s.truth();
    assert!(p.x > -0.5 + 0.14 + 0.15, "moved off the west wall: {p:?}");
    assert!(
        wrap(p.yaw + FRAC_PI_2).abs() < 0.03,
        "heads back south: {p:?}"
    );
}
