# The same mission where the approach succeeds: backup is never reached,
# so `reached: [backup]` fails.
rate_hz: 20
max_ticks: 100
substitute:
  - match: { leaf: wall_avoid }
    running_for: 3
  - match: { leaf: tag_approach }
    running_for: 1
  - match: { leaf: backup }
    script: [success]
expect:
  status: success
  reached: [backup]
  not_reached: ["fallback[1] > backup"]
