trees:
  main:
    subtree: a
  a:
    sequence:
      - ok: {}
      - subtree: b
  b:
    fallback:
      - subtree: { tree: a }
