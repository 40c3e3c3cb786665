# yaml-language-server: $schema=scenario.schema.json
# The MainController (trees/main_controller.yaml) through a junction whose
# decision is a store: pre-enter, enter the store, grasp, turn away from
# the store side, and start the next cycle (exploring again).
# The order is never complete here, so the run ends at the tick limit
# with the controller still running.
rate_hz: 20
max_ticks: 60
substitute:
  - match: { leaf: main_gate_open }
    script: [success]
  - match: { leaf: order_complete }
    script: [failure]
  - match: { leaf: tag_recent }
    script: [success]
  - match: { leaf: base_not_turning }
    script: [success]
  - match: { leaf: cooldown_elapsed }
    script: [success]
  - match: { leaf: tag_approach }
    running_for: 2
  - match: { leaf: semantic_mapping }
    running_for: 3
  - match: { leaf: decide_next_action }
    running_for: 1
    writes: { action: "left---pharmacy" }
  - match: { leaf: pre_enter }
    running_for: 1
  - match: { leaf: enter_store }
    running_for: 4
    writes: { side: left }
  - match: { leaf: grasp }
    running_for: 5
  - match: { leaf: post_grasp_turn }
    running_for: 3
expect:
  status: running
  reached: [store_visit, enter_store, grasp, post_grasp_turn]
  not_reached: [recovery, rule_fallback, pickup, decision_recovery]
  blackboard: { next_action: { direction: left, target: { store: pharmacy } }, store_side: left }
