rate_hz: 10
substitue:
  - match: { leaf: act }
    script: [success]
substitute:
  - match: { path: "sequence[7] > act" }
    script: [sucess]
  - match: { leaf: dcide }
    running_for: 2
expect:
  status: succes
