# yaml-language-server: $schema=tree-language.schema.json
# The MainController of the paper (Alg. 3, original-stack §3 "MC") as a
# behavior tree. Each FSM state is a named node, so the tick trace shows
# the controller's state as the node that is Running:
#
#   Alg. 3 state        tree node (name:)            leaf
#   ----------------    -------------------------    ----------------------
#   gate g_m            main_gate                    main_gate_open
#   WALL_AVOID          explore                      wall_avoid
#   APRILTAG_APPROACH   approach                     tag_approach
#   SEMANTIC_MAPPING    mapping                      semantic_mapping
#   WAIT_NEXT_ACTION    wait_next_action             decide_next_action
#   STORE_PRE_ENTER     pre_enter                    pre_enter
#   STORE_ENTERING      enter_store                  enter_store
#   OBJECT_GRASPING     grasp                        grasp
#   POST_GRASP_TURN     post_grasp_turn              post_grasp_turn
#   PICKUP_STATE        pickup                       pickup (terminal)
#
# Where the original waits forever (there are no timeouts in any of its
# waiting states), every wait here is bounded: a `timeout` or the leaf's own
# timeout, and a failure leads to a recovery branch that counts itself
# (note_recovery) and goes back to exploring, as Alg. 3 does on failure.
#
# Parameters are the original SIM launch values unless a comment says why
# not. Like the SIM stack, the post-grasp turn goes straight on to
# WALL_AVOID: the REAL stack's POST_GRASP_BACKUP (1 m backward after the
# turn) is left out, because after the turn the robot faces along the
# corridor, so backing up only re-drives the stretch it came along (2 m a
# store; docs/graph-policy.md). A deployment that wants it adds
# `- backup: { distance: 1.0, speed: 0.25 }` after `post_grasp_turn`.
#
# decide_next_action's `policy` port is left unbound where the run chooses:
# it reads the `{policy}` entry that `canopy run --policy rule|graph|llm`
# sets; the recovery branch writes `policy: rule` to stay deterministic.

main_tree: main_controller
trees:
  # The whole controller. Success when the robot stopped in the pickup
  # zone (PICKUP_STATE is terminal); Failure only when the overall bound
  # runs out or the pickup failed on every try.
  main_controller:
    reactive_sequence:
      # Alg. 3 line 3: with the main gate off everything is disabled and
      # the base stopped. The reactive parent re-checks the gate every
      # tick; closing it halts whatever runs (each primitive stops the base
      # when halted) and re-opening restarts from exploring.
      - main_gate_open: { name: main_gate }
      - timeout:
          name: mission_bound
          seconds: 1500
          child:
            # A pickup that fails (the wall reached is not the zone) sends
            # the controller back to shopping; each try starts over here.
            retry:
              name: deliver
              attempts: 5
              child:
                sequence:
                  # Junction cycles until the policy sends the robot to pickup
                  # with the order complete ("mission done", checked every tick
                  # by the reactive fallback).
                  - reactive_fallback:
                      name: shop_until_done
                      children:
                        - sequence:
                            name: mission_done
                            children:
                              - order_complete: {}
                              - next_action_is: { target: pickup }
                        - repeat:
                            name: junction_cycles
                            child:
                              fallback:
                                - subtree: junction_cycle
                                - subtree: recover_to_exploring
                  # STORE_PRE_ENTER → PICKUP_STATE (terminal).
                  - fallback:
                      name: pickup_or_shop_on
                      children:
                        - subtree: go_to_pickup
                        - subtree: recover_from_pickup

  # One junction: explore → approach → map → decide → pre-enter → dispatch.
  # Success when the cycle completed (continue, or a store visit done);
  # Failure sends the controller to recover_to_exploring.
  junction_cycle:
    sequence:
      - subtree: explore_until_tag
      - subtree: approach_tag
      - semantic_mapping:
          name: mapping
          duration: 2.2          # semantic_mapping_duration
          max_duration: 3.0      # the original SIM window waits forever for a first arrow (bug 3)
      - subtree: wait_next_action
      - subtree: dispatch

  # WALL_AVOID: drive the corridors with Alg. 2 until all three hold: a tag
  # was seen within tag_timeout, the avoider is not turning (state
  # FORWARD), and approach_cooldown has passed since the last mapping.
  # The condition sequence is re-checked every tick ahead of wall_avoid;
  # when it succeeds, wall_avoid is halted (and stops the base).
  explore_until_tag:
    timeout:
      name: explore_bound
      seconds: 240
      child:
        reactive_fallback:
          name: explore
          children:
            - sequence:
                name: tag_in_view
                children:
                  - tag_recent: { tag_timeout: 0.5 }
                  - base_not_turning: { state: "{wall_state}" }
                  - cooldown_elapsed: { cooldown: 3.0 }
            - wall_avoid:
                forward_speed: 0.25
                rotation_speed: 0.4
                safe_distance: 0.5
                max_scan_distance: 0.6    # window 0-0.6 m (original-stack §3 WA)
                lateral_width: 0.3        # 3 cells wide
                turn_direction: left
                state: "{wall_state}"

  # APRILTAG_APPROACH (Alg. 1). The tag lost: when the last distance was
  # beyond tag_lost_far_threshold (or unknown), give up → back to
  # exploring; when it was near, re-acquire, at most 3 more times.
  approach_tag:
    fallback:
      name: approach
      children:
        - tag_approach:
            target_distance: 0.32
            timeout: 0.5
            max_duration: 30
            tag_distance: "{tag_distance}"
        - sequence:
            name: tag_lost
            children:
              - inverter:
                  name: lost_near
                  child: { tag_far: { threshold: 0.4, distance: "{tag_distance}" } }
              - note_recovery: { name: reacquire_tag, reason: "tag lost near the board: re-acquire" }
              - retry:
                  name: reacquire
                  attempts: 3
                  child:
                    sequence:
                      - wait: { seconds: 0.3 }
                      - tag_approach:
                          target_distance: 0.32
                          timeout: 0.5
                          max_duration: 30
                          tag_distance: "{tag_distance}"

  # WAIT_NEXT_ACTION: the policy answers (rule: at once; llm: a request in
  # flight, the tick goes on). Bounded at 30 s of robot time; on a timeout
  # or any failure the rule policy decides instead.
  wait_next_action:
    fallback:
      name: wait_next_action
      children:
        - timeout:
            seconds: 30
            child:
              decide_next_action: { action: "{next_action}" }   # policy: the run's {policy}
        - sequence:
            name: decision_recovery
            children:
              - note_recovery: { reason: "no valid decision in time: rule policy" }
              - decide_next_action: { name: rule_fallback, policy: rule, action: "{next_action}" }

  # STORE_PRE_ENTER, then act on the target. pre_enter failing is a cycle
  # failure (→ WALL_AVOID in Alg. 3).
  dispatch:
    sequence:
      - timeout:
          seconds: 20
          child:
            pre_enter: { name: pre_enter, action: "{next_action}" }
      - fallback:
          name: on_target
          children:
            # continue → WALL_AVOID (the next cycle).
            - next_action_is: { target: continue }
            # store → enter, grasp, post-grasp turn.
            - sequence:
                name: store_visit
                children:
                  - next_action_is: { target: store }
                  - subtree: visit_store
            # pickup: nothing more here; with the order complete the
            # controller's mission_done takes over on the next tick. An
            # early "pickup" (an LLM ignoring the rules) acts as continue.
            - next_action_is: { target: pickup }

  # STORE_ENTERING → OBJECT_GRASPING → POST_GRASP_TURN. A grasp that fails
  # or times out still turns away from the shelf before the failure is
  # reported, so the robot always leaves facing along the corridor.
  #
  # A board signs the store an exit *leads to*, which may lie beyond the
  # next junction. Then neither of enter_store's scans sees its icon and
  # the leaf ends facing along the corridor: that is not a failed cycle
  # (recover_to_exploring: back off, wander, then WALL_AVOID) but a reason
  # to drive on, and the next board signs the store again. Any other
  # failure to enter is a cycle failure.
  visit_store:
    fallback:
      name: visit_or_drive_on
      children:
        - sequence:
            name: store_visit_steps
            children:
              - timeout:
                  seconds: 60
                  child:
                    enter_store:
                      name: enter_store
                      action: "{next_action}"
                      side: "{store_side}"
                      missed: "{store_missed}"
              - fallback:
                  name: grasp_or_give_up
                  children:
                    - grasp: { name: grasp, timeout: 120 }
                    - note_recovery: { reason: "grasp failed or timed out: leaving the store" }
              - post_grasp_turn: { name: post_grasp_turn, degrees: 90, speed: 0.6, side: "{store_side}" }
        - store_missed: { name: store_further_on, missed: "{store_missed}" }

  # A failed cycle: count it, stop, and drive on with the wall avoider for
  # a few seconds so the same failing tag does not grab the robot at once.
  recover_to_exploring:
    sequence:
      - note_recovery: { name: recovery, reason: "junction cycle failed: back to exploring" }
      - stop_base: {}
      # Escape first: a robot pinned against a wall cannot turn away from
      # it (the footprint sweeps into the wall); moving off along the
      # costmap's free side (back, back-left, back-right, left or right)
      # frees it, then exploring re-plans.
      - force_success:
          child:
            timeout:
              seconds: 3
              child:
                escape: { name: recovery_back_off, distance: 0.25, speed: 0.2 }
      # 8 s: a 90° turn at the avoider's 0.4 rad/s takes about 4.5 s; a
      # shorter bound cut turns short and left the robot facing a wall at
      # an angle for the next cycle.
      - force_success:
          child:
            timeout:
              seconds: 8
              child:
                wall_avoid: { name: recovery_explore, state: "{wall_state}" }

  # STORE_PRE_ENTER toward the pickup direction, then PICKUP_STATE: drive
  # in, confirm the zone by its sign, stop, Success (terminal: nothing after
  # it). A failure is not retried from where the robot stands (against a
  # wall, pre_enter's advance only pushes into it): recover_from_pickup
  # sends the controller back to shopping.
  go_to_pickup:
    sequence:
      - timeout:
          seconds: 20
          child:
            pre_enter: { name: pickup_pre_enter, action: "{next_action}" }
      - pickup: { name: pickup }

  # The pickup failed (the wall reached is not the zone: a misread board,
  # drifted odometry; or the pre-enter was blocked). Count it, forget the
  # pickup decision (else mission_done would send the robot straight back
  # to the same wall), move off the wall and explore on; the next junction
  # decides again (with the order complete the policy heads for the pickup).
  # Always Failure, so that the `deliver` retry starts over.
  recover_from_pickup:
    inverter:
      child:
        sequence:
          - note_recovery: { name: pickup_recovery, reason: "pickup failed: back to exploring" }
          - set_next_action: { name: forget_pickup, action: "straight---continue" }
          - stop_base: {}
          - force_success:
              child:
                timeout:
                  seconds: 3
                  child:
                    escape: { name: pickup_back_off, distance: 0.25, speed: 0.2 }
          - force_success:
              child:
                timeout:
                  seconds: 8
                  child:
                    wall_avoid: { name: pickup_explore, state: "{wall_state}" }
