trees:
  main:
    move_to: { goal: far away }
