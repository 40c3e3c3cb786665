# yaml-language-server: $schema=tree-language.schema.json
# Explore and map the mall without shopping: what editing a tree buys.
# The same skills as the shopping mission (the subtrees of
# main_controller.yaml), arranged differently:
#   1. for a bounded time, follow the corridors with the wall avoider and
#      stop at every signboard to map it (no decisions, no stores);
#   2. then go home: with no order the rule policy heads for the pickup
#      point, junction by junction, and the robot stops in the pickup zone.
# The result is semantic_map.json; a later `canopy run --map FILE` starts
# shopping with the mall already known.
include: [main_controller.yaml]
main_tree: explore_mission
trees:
  explore_mission:
    reactive_sequence:
      # The operator's main gate, as in the MainController.
      - main_gate_open: { name: main_gate }
      - sequence:
          - force_success:
              child:
                timeout:
                  name: exploration_time
                  seconds: 420
                  child:
                    repeat:
                      name: map_junctions
                      child:
                        fallback:
                          - sequence:
                              name: map_junction
                              children:
                                - subtree: explore_until_tag
                                - subtree: approach_tag
                                - semantic_mapping: { name: map_signboard, duration: 2.2, max_duration: 3.0 }
                                # No decision: carry on past the junction and let the
                                # wall avoider choose the branch (left-hand rule).
                                - set_next_action: { action: "straight---continue", out: "{next_action}" }
                                - timeout:
                                    seconds: 20
                                    child:
                                      pre_enter: { name: pass_junction, action: "{next_action}" }
                          - subtree: recover_to_exploring
          # Home: junction cycles with the rule policy until it says
          # "pickup", then the pickup; one that fails (not the zone) goes
          # back to the junction cycles.
          - retry:
              name: go_home
              attempts: 5
              child:
                sequence:
                  - reactive_fallback:
                      name: return_home
                      children:
                        - next_action_is: { name: heading_for_pickup, target: pickup }
                        - repeat:
                            child:
                              fallback:
                                - subtree: junction_cycle
                                - subtree: recover_to_exploring
                  - fallback:
                      - subtree: go_to_pickup
                      - subtree: recover_from_pickup
