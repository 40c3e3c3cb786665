# Passes: explore is scripted by path, decide by leaf type; approach and
# pickup run for real. Tick by tick (10 Hz; counting from 1, the trace
# numbers ticks from 0):
#   1-2 explore R | 3 explore S, approach R | 4 approach R
#   5 approach S, decide R | 6 decide R | 7 decide S (writes), pickup R
#   8 pickup S -> root success
rate_hz: 10
max_ticks: 50
seed: 3
blackboard: { policy: rule }
substitute:
  - match: { path: "sequence[0] > act" }
    script: [running, running, success]
  - match: { leaf: decide }
    running_for: 2
    then: success
    writes: { out: "left---cafe" }
expect:
  status: success
  reached: ["sequence[3] > act", "decide"]
  not_halted: ["sequence[1] > act"]
  ticks_at_most: 8
  ticks_at_least: 8
  blackboard: { next_action: "left---cafe", policy: rule }
