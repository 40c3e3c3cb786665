trees:
  main:
    reactive_sequence:
      - ok: {}
      - sequnce:
          - ok: {}
