trees:
  main:
    sequence: &s
      - ok: {}
  other: *s
