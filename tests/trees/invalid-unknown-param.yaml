trees:
  main:
    move_to: { goal: 1.0, sped: 0.5 }
