trees:
  main:
    sequence:
      - move_to:
        goal: 1.0
