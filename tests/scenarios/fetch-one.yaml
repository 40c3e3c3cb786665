# yaml-language-server: $schema=scenario.schema.json
# The fetch-one mission (trees/fetch_one.yaml): the order written in the
# tree ("one medicine") is parsed for real; one junction leads into the
# pharmacy (scripted visit), the grasp is scripted too, so the order stays
# open and the mission keeps cycling; the final order check is not reached.
rate_hz: 20
max_ticks: 80
substitute:
  - match: { leaf: main_gate_open }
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
    writes: { action: "left---pharmacy" }
  - match: { leaf: pre_enter }
    running_for: 1
  - match: { leaf: enter_store }
    running_for: 2
  - match: { leaf: grasp }
    running_for: 2
  - match: { leaf: post_grasp_turn }
    running_for: 1
expect:
  status: running
  reached: [parse_order, store_visit, grasp]
  not_reached: [item_collected, pickup, recovery]
  blackboard: { order: { hamburger: 0, iced_coffee: 0, hot_coffee: 0, medicine: 1 } }
