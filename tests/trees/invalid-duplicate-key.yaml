trees:
  main:
    move_to: { goal: 1.0, goal: 2.0 }
