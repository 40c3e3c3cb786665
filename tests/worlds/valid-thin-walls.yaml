# Thin walls, degrees for headings, hand-placed objects, sensor and fault
# settings.
name: thin
arena: { min: [-3.0, -2.0], max: [3.0, 2.0] }
walls:
  - { from: [0.0, -2.0], to: [0.0, 0.5] }
junctions:
  - { name: J, pos: [0.0, 1.25] }
signboards:
  - name: SB
    pos: [-0.121, 1.25]
    read_heading: 0
    arrows:
      - { dir: right, poi: pharmacy, tag: 7 }
      - { dir: straight, poi: pickup, tag: 8 }
stores:
  - name: pharmacy_1
    type: pharmacy
    pos: [0.001, -1.0]
    facing: E
    entrance: [0.5, -1.0]
    inventory: { medicine: 2 }
objects:
  - { class: medicine, pos: [0.06, -1.0], store: pharmacy_1 }
pickup: { min: [2.0, -2.0], max: [3.0, 2.0] }
start: { pos: [-1.5, 0.0], heading: 90 }
sensors:
  costmap: { rate: 5, range: 2.0, fov_deg: 90 }
  tags: { dropout: 0.05 }
faults: { tag_dropout: 0.1, stuck: 2 }
