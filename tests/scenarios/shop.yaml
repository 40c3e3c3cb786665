# A short mission over canopy's real leaf library: the motion primitives
# are scripted by the scenarios, `stop_base` runs for real on the simulator.
trees:
  main:
    sequence:
      - wall_avoid: {}
      - fallback:
          - tag_approach: {}
          - backup: {}
      - stop_base: {}
