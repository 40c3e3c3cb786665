trees:
  main:
    move_to: { goal: 1.0, speed: fast }
