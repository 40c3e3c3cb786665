trees:
  main:
    if_then_else:
      - ok: {}
