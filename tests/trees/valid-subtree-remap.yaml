main_tree: mission
trees:
  mission:
    on_finish: restart
    root:
      sequence:
        - subtree:
            tree: go
            ports: { where: "{home}", fast: 2.0 }
        - subtree: go
  go:
    sequence:
      - move_to: { goal: "{where}", reached: "{arrived}" }
      - subtree:
          tree: speak
          ports: { msg: "{where_name}" }
      - move_to: { goal: "{fast}" }
  speak:
    say: { text: hi, message: "{msg}" }
