# yaml-language-server: $schema=tree-language.schema.json
# Fetch one item from the nearest suitable store and return: the shopping
# mission with its order written into the tree. Edit `text` to fetch
# something else ("one iced coffee", "a burger"); the MainController is
# unchanged. With one item wanted, the rule policy enters the first store
# it finds signed that sells it (heading for the nearest such store it
# already knows of), then goes straight back to the pickup point.
include: [main_controller.yaml]
main_tree: fetch_one
trees:
  fetch_one:
    sequence:
      # The `text` literal is the order: it wins over the run's --order.
      - parse_order: { name: parse_order, text: "one medicine" }
      - subtree: main_controller
      - order_complete: { name: item_collected }
