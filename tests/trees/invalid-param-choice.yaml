trees:
  main:
    move_to: { goal: 1.0, mode: fsat }
