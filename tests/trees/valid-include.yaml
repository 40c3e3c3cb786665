include: [lib/common.yaml]
trees:
  main:
    sequence:
      - subtree: common_approach
      - subtree: { tree: common_speak, ports: { words: "hello there" } }
