# The store's entrance is walled off from the start.
name: case
arena: { min: [-2.0, -2.0], max: [2.0, 2.0] }
walls:
  - { from: [0.5, -2.0], to: [0.5, 2.0] }
stores:
  - name: cafe_1
    type: cafe
    pos: [2.0, 0.0]
    facing: W
    entrance: [1.5, 0.0]
    inventory: { hot_coffee: 1 }
pickup: { min: [-2.0, 1.25], max: [0.0, 2.0] }
start: { pos: [-1.25, 0.0], heading: S }
