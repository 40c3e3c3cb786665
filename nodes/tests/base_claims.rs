//! One writer to the base with the real leaves: a "safety stop" written as
//! a second writer is refused at once (naming both leaves), and the way to
//! write one (a gate that halts the driver, then `stop_base`) works.

mod primitive_common;

use canopy_runtime::{TickError, TickOutcome};
use primitive_common::*;

/// The issue-9 bypass: `stop_base` commands zero and finishes every tick
/// beside a driver under a `parallel`. On main the driver drove 2.49 m in
/// 10 s with no error in one order, and failed after a tick in the other.
#[test]
fn a_stop_beside_a_driver_under_a_parallel_is_refused_in_either_order() {
    let stopper = "
        - repeat:
            child:
              sequence:
                - main_gate_open: {}
                - stop_base: {}";
    let driver = "
        - wall_avoid: {}";
    for (first, second, a, b) in [
        (stopper, driver, "stop_base", "wall_avoid"),
        (driver, stopper, "wall_avoid", "stop_base"),
    ] {
        let body = format!("parallel:\n  success_threshold: 2\n  children:{first}{second}");
        let body = body.replace("\n        ", "\n    ");
        let mut s = Scene::new(&body, ideal_sim());
        let now = s.now();
        let err = s.tree.tick(&mut s.env, now).unwrap_err();
        let TickError::ExclusiveViolation {
            channel,
            first,
            second,
        } = &err
        else {
            panic!("not a violation: {err}");
        };
        assert_eq!(*channel, "base");
        assert!(first.ends_with(a), "{err}");
        assert!(second.ends_with(b), "{err}");
        assert!(s.tree.running().is_empty(), "everything is halted");
    }
}

/// The safety stop without two writers: a reactive gate in front of the
/// driver, and `stop_base` as the fallback. Closing the gate halts the
/// driver (which stops the base) before `stop_base` runs; reopening it
/// restarts the driver. No tick fails.
#[test]
fn a_gate_halts_the_driver_and_stops_the_base() {
    let body = "
repeat:
  child:
    reactive_fallback:
      - reactive_sequence:
          - tag_far: { threshold: 0.5, distance: \"{gate}\" }
          - wall_avoid: {}
      - stop_base: {}";
    let mut s = Scene::new(body, ideal_sim());
    let open = |s: &mut Scene, v: bool| {
        let d: f64 = if v { 1.0 } else { 0.0 };
        assert!(s.tree.blackboard_mut().set_by_key("gate", d));
    };
    open(&mut s, true);
    for _ in 0..20 {
        assert_eq!(s.tick(), TickOutcome::Running);
    }
    assert!(
        s.last_cmd().is_some_and(|c| !c.is_zero()),
        "the driver drives"
    );
    open(&mut s, false);
    let before = s.env.robot.cmds.len();
    for _ in 0..20 {
        assert_eq!(s.tick(), TickOutcome::Running);
    }
    assert!(
        s.env.robot.cmds[before..].iter().all(|(_, c)| c.is_zero()),
        "only stops while the gate is closed"
    );
    assert!(s.env.robot.sim.ground_truth().velocity.vx.abs() < 1e-6);
    open(&mut s, true);
    for _ in 0..5 {
        assert_eq!(s.tick(), TickOutcome::Running);
    }
    assert!(s.last_cmd().is_some_and(|c| !c.is_zero()), "driving again");
}
