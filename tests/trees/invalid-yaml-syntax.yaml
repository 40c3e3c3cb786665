trees:
  main:
    sequence:
      - ok: {}
      - detect: { threshold: 0.5
      - ok: {}
