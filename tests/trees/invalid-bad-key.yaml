trees:
  main:
    move_to: { goal: "{two words}" }
