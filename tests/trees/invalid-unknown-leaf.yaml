trees:
  main:
    sequence:
      - ok: {}
      - repeat:
          count: 2
          child:
            sequence:
              - ok: {}
              - ok: {}
              - move_too: { goal: 1.0 }
