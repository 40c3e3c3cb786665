rate_hz: 10
substitute:
  - match: { path: "sequence[0] > akt" }
    script: [success]
  - match: { path: "act" }
    script: [success]
expect:
  reached: ["sequence[3] > pikup"]
  blackboard: { next_actoin: x }
