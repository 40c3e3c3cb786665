trees:
  main:
    sequence:
      - count: { n: "{value}" }
      - subtree: { tree: use_it, ports: { x: "{value}" } }
  use_it:
    move_to: { goal: "{x}" }
