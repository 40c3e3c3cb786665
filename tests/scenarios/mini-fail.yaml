# The gate closes at tick 4 while approach runs: approach is halted and the
# root fails; the expectations on status, pickup and the blackboard fail.
rate_hz: 10
max_ticks: 50
blackboard: { policy: rule }
substitute:
  - match: { leaf: check }
    script: [success, success, success, failure]
  - match: { path: "main > reactive_sequence[1] > sequence[0] > act" }
    running_for: 1
expect:
  status: success
  reached: ["sequence[3] > act"]
  halted: ["sequence[1] > act"]
  ticks_at_most: 8
  blackboard: { next_action: "left---cafe" }
