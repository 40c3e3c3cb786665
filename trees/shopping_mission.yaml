# yaml-language-server: $schema=tree-language.schema.json
# The shopping mission: parse the order, then run the MainController
# (main_controller.yaml) until the robot stopped in the pickup zone with
# every item collected. `canopy run` with no arguments runs this tree.
include: [main_controller.yaml]
main_tree: shopping_mission
trees:
  shopping_mission:
    sequence:
      # The order text comes from `canopy run --order` (the blackboard entry
      # order_text), else from the robot's /input_order_list. Its `source`
      # port reads the run's {policy}: llm under --policy llm (the rule
      # parser answers on any LLM fault).
      - parse_order: { name: parse_order, text_in: "{order_text}" }
      - subtree: main_controller
      # Finish only with everything collected (the robot's own count of
      # verified grasps; canopy run checks the simulator's ground truth).
      - order_complete: { name: everything_collected }
