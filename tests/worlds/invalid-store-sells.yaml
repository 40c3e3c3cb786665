# A pharmacy does not sell hamburgers.
name: case
arena: { min: [-2.0, -2.0], max: [2.0, 2.0] }
blocks:
  - { name: B, min: [-0.5, -0.5], max: [0.5, 0.5] }
junctions:
  - { name: J, pos: [-1.25, -1.25], kind: L }
stores:
  - name: pharmacy_1
    type: pharmacy
    pos: [0.0, -0.501]
    facing: S
    entrance: [0.0, -1.0]
    inventory: { medicine: 1, hamburger: 2 }
pickup: { min: [-2.0, 1.25], max: [2.0, 2.0] }
start: { pos: [-1.25, 0.0], heading: S }
