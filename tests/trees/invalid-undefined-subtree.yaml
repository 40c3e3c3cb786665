trees:
  main:
    sequence:
      - subtree: aproach
  approach:
    ok: {}
