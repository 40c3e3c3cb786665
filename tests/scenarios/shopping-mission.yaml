# yaml-language-server: $schema=scenario.schema.json
# The shipped shopping mission (trees/shopping_mission.yaml): the order is
# parsed, the MainController runs one junction that decides "pickup" with
# the order complete, and the final order check succeeds.
rate_hz: 20
max_ticks: 400
substitute:
  - match: { leaf: parse_order }
    running_for: 1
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
    writes: { action: "left---pickup" }
  - match: { leaf: pre_enter }
    running_for: 1
  - match: { leaf: pickup }
    running_for: 2
expect:
  status: success
  reached: [parse_order, mapping, pickup, everything_collected]
  not_reached: [store_visit, recovery]
  blackboard: { next_action: { direction: left, target: pickup } }
