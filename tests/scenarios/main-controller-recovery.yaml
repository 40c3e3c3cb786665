# yaml-language-server: $schema=scenario.schema.json
# Alg. 3: STORE_ENTERING fails → WALL_AVOID. Here the store icon is never
# found: the junction cycle fails, the recovery branch counts itself,
# stops the base and drives on with the wall avoider, and the next cycle
# explores again. A grasp is never attempted.
rate_hz: 20
max_ticks: 200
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
    writes: { action: "right---cafe" }
  - match: { leaf: pre_enter }
    running_for: 1
  - match: { leaf: enter_store }
    running_for: 5
    then: failure
  - match: { path: recovery_explore }
    running_for: 10
  - match: { leaf: stop_base }
    running_for: 0
expect:
  status: running
  reached: [enter_store, recovery, recovery_explore]
  not_reached: [grasp, post_grasp_turn, pickup]
