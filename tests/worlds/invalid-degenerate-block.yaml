# A block with no width.
name: case
arena: { min: [-2.0, -2.0], max: [2.0, 2.0] }
blocks:
  - { name: A, min: [0.5, -0.5], max: [0.5, 0.5] }
pickup: { min: [-2.0, 1.25], max: [2.0, 2.0] }
start: { pos: [-1.25, 0.0], heading: S }
