# yaml-language-server: $schema=scenario.schema.json
# The MainController (trees/main_controller.yaml) through one junction
# whose decision is "go to pickup" with the order complete: the robot
# approaches the tag, maps, decides, pre-enters, and drives into the
# pickup zone. The robot-facing leaves are scripted; the blackboard
# conditions (next_action_is) run for real on what decide_next_action wrote.
rate_hz: 20
max_ticks: 400
seed: 1
substitute:
  - match: { leaf: main_gate_open }
    script: [success]
  - match: { leaf: order_complete }
    script: [success]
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
    writes: { action: "straight---pickup" }
  - match: { leaf: pre_enter }
    running_for: 1
  - match: { leaf: pickup }
    running_for: 2
expect:
  status: success
  reached: [mapping, wait_next_action, pickup_pre_enter, pickup]
  not_reached: [wall_avoid, store_visit, recovery, rule_fallback]
  ticks_at_most: 20
  # The decision is written at tick 6; at tick 7 the reactive mission_done
  # check succeeds ahead of the junction cycle, halting the cycle's
  # pre_enter (the pickup branch has its own, pickup_pre_enter).
  halted: ["timeout > pre_enter"]
  not_halted: [pickup_pre_enter, pickup]
