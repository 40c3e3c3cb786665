trees:
  main:
    sequence:
      - subtree: l1
  l1:
    inverter:
      inverter:
        inverter:
          inverter:
            inverter:
              inverter:
                subtree: l2
  l2:
    inverter:
      inverter:
        inverter:
          inverter:
            inverter:
              inverter:
                subtree: l3
  l3:
    inverter:
      inverter:
        inverter:
          inverter:
            inverter:
              inverter:
                subtree: l4
  l4:
    inverter:
      inverter:
        inverter:
          inverter:
            inverter:
              inverter:
                subtree: l5
  l5:
    inverter:
      inverter:
        inverter:
          inverter:
            inverter:
              inverter:
                subtree: l6
  l6:
    inverter:
      inverter:
        inverter:
          inverter:
            inverter:
              inverter:
                subtree: l7
  l7:
    inverter:
      inverter:
        inverter:
          inverter:
            inverter:
              inverter:
                subtree: l8
  l8:
    inverter:
      inverter:
        inverter:
          inverter:
            inverter:
              inverter:
                subtree: l9
  l9:
    inverter:
      inverter:
        inverter:
          inverter:
            inverter:
              inverter:
                subtree: l10
  l10:
    inverter:
      inverter:
        inverter:
          inverter:
            inverter:
              inverter:
                subtree: l11
  l11:
    inverter:
      inverter:
        inverter:
          inverter:
            inverter:
              inverter:
                subtree: l12
  l12:
    ok: {}
