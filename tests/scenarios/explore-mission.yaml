# yaml-language-server: $schema=scenario.schema.json
# The exploration mission (trees/explore_mission.yaml): signboards are
# mapped one after another with no decision and no store; when the
# exploration time is up, the robot heads home: the rule policy (scripted
# here) says "pickup" and the robot drives into the pickup zone.
rate_hz: 20
max_time: 480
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
    running_for: 20
  - match: { leaf: semantic_mapping }
    running_for: 40
  - match: { leaf: pre_enter }
    running_for: 20
  - match: { leaf: decide_next_action }
    running_for: 1
    writes: { action: "right---pickup" }
  - match: { leaf: pickup }
    running_for: 10
expect:
  status: success
  reached: [map_junction, map_signboard, pass_junction, return_home, heading_for_pickup, pickup]
  not_reached: [store_visit, rule_fallback]
  blackboard: { next_action: { direction: right, target: pickup } }
