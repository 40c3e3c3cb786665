trees:
  main:
    sequence:
      - detect: {}
