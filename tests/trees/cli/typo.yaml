trees:
  main:
    reactive_sequence:
      - wait: { seconds: 0.1 }
      - repeat:
          child:
            sequnce:
              - wait: { seconds: 0.5 }
