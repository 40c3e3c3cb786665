//! The primitives chained as the MainController uses them, at the first
//! junction of the default mall: explore until a tag is seen, approach,
//! map, decide (rule), pre-enter, enter the store, grasp, turn away, back up.

mod primitive_common;

use canopy_nodes::domain::{Direction, Order};
use canopy_runtime::Status;
use primitive_common::*;

const CHAIN: &str = "sequence:
  - parse_order: { text: \"one box of medicine\" }
  <to the decision>
  - enter_store: {}
  - grasp: {}
  - post_grasp_turn: {}
  - backup: { distance: 0.5 }
";

#[test]
fn one_junction_one_store_one_item() {
    for (seed, noisy) in [(0, false), (1, true), (2, true)] {
        let sim = if noisy { noisy_sim(seed) } else { ideal_sim() };
        let mut s = Scene::new(&with_decision_front(CHAIN), sim);
        s.run_to(180.0, Status::Success, &format!("seed {seed}"));
        assert_eq!(
            s.env.mission.order.remaining,
            Order::default(),
            "seed {seed}"
        );
        assert_eq!(s.env.mission.order.collected.medicine, 1);
        assert_eq!(s.env.record.counters.junctions_mapped, 1);
        assert_eq!(s.env.record.counters.stores_entered, 1);
        let side = s.entry::<Direction>("store_side");
        assert_eq!(
            side,
            Some(Direction::Left),
            "phar_red is north of the y = 0.75 corridor"
        );
        let gt = s.env.robot.sim.ground_truth();
        assert_eq!(gt.collisions, 0, "seed {seed}");
        assert_eq!(gt.carried[3], 1, "seed {seed}");
    }
}
