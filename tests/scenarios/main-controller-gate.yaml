# yaml-language-server: $schema=scenario.schema.json
# The MainController while exploring: no tag in view, so wall_avoid drives
# (scripted: it never finishes by itself). At tick 5 the main gate closes:
# the reactive root fails at once and wall_avoid is halted (it must stop
# the base), before any approach starts.
rate_hz: 20
max_ticks: 400
substitute:
  - match: { leaf: main_gate_open }
    script: [success, success, success, success, success, failure]
  - match: { leaf: order_complete }
    script: [failure]
  - match: { leaf: tag_recent }
    script: [failure]
  - match: { path: "explore[1] > wall_avoid" }
    running_for: 100000
expect:
  status: failure
  reached: [tag_in_view, "explore[1] > wall_avoid"]
  halted: ["explore[1] > wall_avoid"]
  not_reached: [approach, mapping, recovery]
  ticks_at_most: 6
  ticks_at_least: 6
