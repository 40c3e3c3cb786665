trees:
  main:
    move_to: { goal: {distance} }
