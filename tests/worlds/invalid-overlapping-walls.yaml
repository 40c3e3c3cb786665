# Two thin walls on the same line, overlapping.
name: case
arena: { min: [-2.0, -2.0], max: [2.0, 2.0] }
walls:
  - { from: [0.0, -2.0], to: [0.0, 0.0] }
  - { from: [0.0, -0.5], to: [0.0, 1.0] }
pickup: { min: [-2.0, 1.25], max: [2.0, 2.0] }
start: { pos: [-1.25, 0.0], heading: S }
