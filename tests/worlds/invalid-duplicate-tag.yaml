# Tag 1 used twice.
name: case
arena: { min: [-2.0, -2.0], max: [2.0, 2.0] }
blocks:
  - { name: B, min: [-0.5, -0.5], max: [0.5, 0.5] }
junctions:
  - { name: J, pos: [-1.25, -1.25], kind: L }
signboards:
  - name: SB1
    pos: [-1.25, -1.129]
    read_heading: S
    arrows:
      - { dir: left, poi: cafe, tag: 1 }
  - name: SB2
    pos: [-1.129, -1.25]
    read_heading: W
    arrows:
      - { dir: right, poi: pickup, tag: 1 }
pickup: { min: [-2.0, 1.25], max: [2.0, 2.0] }
start: { pos: [-1.25, 0.0], heading: S }
