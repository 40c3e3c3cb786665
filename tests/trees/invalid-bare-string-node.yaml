trees:
  main:
    sequence:
      - ok
