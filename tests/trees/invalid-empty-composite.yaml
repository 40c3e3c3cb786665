trees:
  main:
    sequence:
      - fallback: []
