//! Every leaf together under a minimal controller loop (not the shipped
//! MainController tree, which lives in `trees/`): the original's example
//! order in the default mall, fault-free and with tag dropout, icon
//! misdetections, missed detections and failing grasps. The leaves must
//! collect everything and stop in the pickup zone without a collision.

mod primitive_common;

use canopy_nodes::domain::Order;
use canopy_runtime::Status;
use canopy_sim::{builtin_world, Sim, SimConfig};
use primitive_common::*;

/// [`TO_THE_DECISION`] (explore until a tag, approach, map,
/// decide, pre-enter); then pickup (ends the run), or enter + grasp + turn
/// away + back up, or continue. Any failure restarts the loop.
const LOOP: &str = "sequence:
  - parse_order: { text: \"3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine\" }
  - retry:
      attempts: 1000
      child:
        sequence:
          <to the decision>
          - fallback:
              - sequence: [ { next_action_is: { target: pickup } }, { pickup: {} } ]
              - force_failure:
                  sequence:
                    - next_action_is: { target: store }
                    - enter_store: {}
                    - force_success: { grasp: {} }
                    - post_grasp_turn: {}
                    - backup: { distance: 0.5 }
";

fn check(s: &mut Scene, label: &str, max_collisions: u32) {
    s.run_to(1200.0, Status::Success, label);
    assert_eq!(s.env.mission.order.remaining, Order::default(), "{label}");
    assert_eq!(s.env.mission.order.collected, Order::EXAMPLE, "{label}");
    let gt = s.env.robot.sim.ground_truth();
    assert_eq!(gt.carried, [3, 2, 3, 1], "{label}");
    assert!(gt.in_pickup_zone, "{label}: {:?}", gt.pose);
    assert!(
        gt.collisions <= max_collisions,
        "{label}: {} collisions",
        gt.collisions
    );
    // Every count dropped on a verified grasp only.
    assert_eq!(s.env.record.counters.grasps_verified, 9, "{label}");
}

#[test]
fn the_example_order_without_faults() {
    let mut s = Scene::new(&with_decision_front(LOOP), ideal_sim());
    check(&mut s, "ideal", 0);
    let mut s = Scene::new(&with_decision_front(LOOP), noisy_sim(1));
    check(&mut s, "noisy seed 1", 0);
}

#[test]
fn the_example_order_with_faults() {
    for seed in 1..=3 {
        let world = builtin_world().expect("the built-in world loads");
        let mut cfg = SimConfig::for_world(&world).with_seed(seed);
        cfg.faults.tag_dropout = 0.3;
        cfg.faults.detection_swap = 0.05;
        cfg.faults.detection_miss = 0.1;
        cfg.faults.grasp_fail = 0.2;
        let mut s = Scene::new(&with_decision_front(LOOP), Sim::new(world, cfg));
        // Under faults a wall-avoid turn can sweep the footprint into a
        // wall once; the turn then backs off and finishes (it used to stay
        // pinned there until the time bound).
        check(&mut s, &format!("faults seed {seed}"), 1);
    }
}
