# yaml-language-server: $schema=../tree-language.schema.json
# The MainController alone (paper Alg. 3, original-stack §3 "MC") over the
# original skill nodes' exact topics (§1): canopy takes the place of
# main_controller_node and drives the authors' (or canopy's own,
# `canopy ros1 skill`) wall avoider, AprilTag approacher, semantic mapper +
# decision maker, pre-entering, store entering, grasping and pickup nodes
# through their gates. Run it with
#
#   canopy ros1 run --tree trees/ros1/main_controller_gated.yaml
#
# What the MC itself does stays here: it reads /tag_detections (tag seen
# within tag_timeout), /wall_avoider_state, and turns after the grasp on
# /cmd_vel. Unlike the original, every wait is bounded (timeouts), and a
# failure goes back to exploring (note_recovery counts it).

main_tree: main_controller_gated
trees:
  main_controller_gated:
    reactive_sequence:
      - main_gate_open: { name: main_gate }
      - sequence:
          - reactive_fallback:
              name: shop_until_pickup
              children:
                # The decision maker sent the robot to pickup.
                - next_action_is: { name: mission_done, target: pickup }
                - repeat:
                    name: junction_cycles
                    child:
                      fallback:
                        - subtree: gated_cycle
                        - sequence:
                            name: recover
                            children:
                              - note_recovery: { reason: "gated cycle failed: back to exploring" }
                              - stop_base: {}
                              - start_cooldown: {}
          - subtree: gated_pickup

  gated_cycle:
    sequence:
      # WALL_AVOID until a tag was seen within tag_timeout, the avoider
      # drives FORWARD, and approach_cooldown has passed.
      - reactive_fallback:
          name: explore
          children:
            - sequence:
                name: tag_in_view
                children:
                  - tag_recent: { tag_timeout: 0.5 }
                  - ros_topic_is: { topic: /wall_avoider_state, values: FORWARD, max_age: 1.0 }
                  - cooldown_elapsed: { cooldown: 3.0 }
            - ros_gated_skill:
                name: wall_avoider
                gate_topic: /activate_wall_avoider
                timeout: 600
      # APRILTAG_APPROACH: /successful_mark 1 (sent on change only; 0 means
      # "not aligned yet", not a failure).
      - ros_gated_skill:
          name: apriltag_approach
          gate_topic: /activate_apriltag_approacher
          success_topic: /successful_mark
          success_values: "1"
          timeout: 30
      # SEMANTIC_MAPPING for semantic_mapping_duration, then WAIT_NEXT_ACTION
      # for the decision maker's /next_controller_action (kept if it came
      # during the window, as the original keeps a pending action).
      - ros_gated_skill:
          name: mapping_and_decision
          gate_topic: /detecting_sign
          gate_duration: 2.2
          success_topic: /next_controller_action
          success_type: string
          success_values: "*"
          result: "{next_action}"
          timeout: 40
      - start_cooldown: {}
      - fallback:
          name: dispatch
          children:
            # pickup: mission_done takes over on the next tick.
            - next_action_is: { target: pickup }
            - sequence:
                - subtree: gated_pre_enter
                - fallback:
                    - next_action_is: { target: continue }
                    - subtree: gated_store_visit

  # STORE_PRE_ENTER: the direction as a String trigger; "success" (latched).
  gated_pre_enter:
    ros_gated_skill:
      name: pre_enter
      gate_topic: /activate_pre_entering
      gate_type: string
      gate_on: "$direction"
      gate_off: ""
      success_topic: /pre_entering_finished
      success_type: string
      success_values: success
      action: "{next_action}"
      timeout: 20

  # STORE_ENTERING → OBJECT_GRASPING → POST_GRASP_TURN.
  gated_store_visit:
    sequence:
      - ros_gated_skill:
          name: enter_store
          gate_topic: /activate_entering_store
          arg_topic: /entering_store_target_label
          arg_value: '["$target"]'
          success_topic: /successful_mark_entering_store
          success_type: string
          success_values: success
          failure_values: failed
          side_topic: /previous_turn_direction
          side: "{store_side}"
          action: "{next_action}"
          timeout: 120
      - ros_gated_skill:
          name: object_grasping
          gate_topic: /activate_object_approaching_grasping_node
          success_topic: /multi_object_task_success
          success_values: "1"
          timeout: 300
      # The MC's own turn, away from the store side (none: right).
      - post_grasp_turn: { name: post_grasp_turn, degrees: 90, speed: 0.6, side: "{store_side}" }

  # STORE_PRE_ENTER toward pickup, then PICKUP_STATE (terminal: the pickup
  # node has no success topic; the mission ends after it ran 20 s).
  gated_pickup:
    sequence:
      - subtree: gated_pre_enter
      - ros_gated_skill:
          name: pickup
          gate_topic: /activate_object_pickup
          gate_off: ""
          duration: 20
          timeout: 60
