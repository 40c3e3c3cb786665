trees:
  main:
    move_to: { speed: 1.0 }
