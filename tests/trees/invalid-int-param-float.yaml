trees:
  main:
    move_to: { goal: 1.0, attempts: 2.5 }
