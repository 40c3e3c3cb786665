trees:
  main:
    move_to: { goal: 1.0, speed: 5.0, attempts: 0 }
