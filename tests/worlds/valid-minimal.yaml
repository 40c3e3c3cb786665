# The smallest useful world: one block in a square arena, one junction with
# a signboard, one store, the pickup zone along the top.
name: minimal
arena: { min: [-2.0, -2.0], max: [2.0, 2.0] }
blocks:
  - { name: B, min: [-0.5, -0.5], max: [0.5, 0.5] }
junctions:
  - { name: J, pos: [-1.25, -1.25], kind: L }
signboards:
  - name: SB
    pos: [-1.25, -1.129]
    read_heading: S
    arrows:
      - { dir: left, poi: cafe, tag: 1 }
stores:
  - name: cafe_1
    type: cafe
    pos: [0.0, -0.501]
    facing: S
    entrance: [0.0, -1.0]
    inventory: { iced_coffee: 2, hot_coffee: 2 }
pickup: { min: [-2.0, 1.25], max: [2.0, 2.0] }
start: { pos: [-1.25, 0.0], heading: S }
