# Several independent problems: all are reported, in file order.
trees:
  main:
    sequence:
      - move_to: { goal: 1.0, speed: -1 }
      - detect: { threshold: high }
      - wait: { seconds: -2 }
      - timeout: { seconds: 1, child: { fallbak: [ok: {}] } }
