# wall_avoid runs 3 ticks; tag_approach fails, so the fallback backs up
# (2 ticks Running); stop_base runs for real and succeeds. Counting ticks
# from 1 (the trace numbers them from 0):
#   1-3 wall_avoid R | 4 wall_avoid S, tag_approach F, backup R
#   5 backup R | 6 backup S, stop_base S -> success
rate_hz: 20
max_ticks: 100
seed: 1
substitute:
  - match: { leaf: wall_avoid }
    running_for: 3
  - match: { path: "fallback[0] > tag_approach" }
    script: [failure]
  - match: { leaf: backup }
    running_for: 2
expect:
  status: success
  reached: [backup, stop_base]
  ticks_at_most: 6
